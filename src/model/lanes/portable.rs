//! The portable lanes: `[f64; N]` and `[u64; N]`, element by element in plain Rust. What
//! [`super::dispatch`] runs on CPUs without the instruction sets of the other files, and the
//! reference the tests hold them to.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Bits, Lanes};

/// `N` `f64` lanes as an array.
#[derive(Debug, Clone, Copy)]
pub struct Portable<const N: usize>([f64; N]);

/// `N` `u64` lanes as an array.
#[derive(Debug, Clone, Copy)]
pub struct PortableBits<const N: usize>([u64; N]);

macro_rules! elementwise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for Portable<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                Self(std::array::from_fn(|l| self.0[l] $op o.0[l]))
            }
        }
    };
}

elementwise!(Add, add, +);
elementwise!(Sub, sub, -);
elementwise!(Mul, mul, *);
elementwise!(Div, div, /);

impl<const N: usize> Neg for Portable<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self(self.0.map(|x| -x))
    }
}

impl<const N: usize> Lanes for Portable<N> {
    const N: usize = N;
    type Array = [f64; N];
    type Bits = PortableBits<N>;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; N])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Self(std::array::from_fn(f))
    }
    #[inline(always)]
    fn to_array(self) -> [f64; N] {
        self.0
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        Self(*s.first_chunk().expect("N values"))
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        *s.first_chunk_mut().expect("room for N values") = self.0;
    }
    #[inline(always)]
    fn below_mask(self, bound: Self) -> u32 {
        (0..N).fold(0, |m, l| m | (u32::from(self.0[l] < bound.0[l]) << l))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn from_bits(b: PortableBits<N>) -> Self {
        Self(b.0.map(f64::from_bits))
    }
    #[inline(always)]
    fn gather_pair_low8(table: &[f64; 257], b: PortableBits<N>) -> (Self, Self) {
        let i = b.0.map(|b| (b & 0xff) as usize);
        (Self(i.map(|i| table[i])), Self(i.map(|i| table[i + 1])))
    }
}

impl<const N: usize> Bits for PortableBits<N> {
    type Array = [u64; N];

    #[inline(always)]
    fn splat(x: u64) -> Self {
        Self([x; N])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self {
        Self(std::array::from_fn(f))
    }
    #[inline(always)]
    fn to_array(self) -> [u64; N] {
        self.0
    }
    #[inline(always)]
    fn wrapping_add(self, o: Self) -> Self {
        Self(std::array::from_fn(|l| self.0[l].wrapping_add(o.0[l])))
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        Self(std::array::from_fn(|l| self.0[l] ^ o.0[l]))
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        Self(std::array::from_fn(|l| self.0[l] | o.0[l]))
    }
    #[inline(always)]
    fn shl<const K: i32>(self) -> Self {
        Self(self.0.map(|x| x << K))
    }
    #[inline(always)]
    fn shr<const K: i32>(self) -> Self {
        Self(self.0.map(|x| x >> K))
    }
    #[inline(always)]
    fn rotl<const K: i32>(self) -> Self {
        Self(self.0.map(|x| x.rotate_left(K as u32)))
    }
}
