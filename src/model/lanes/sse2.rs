//! Two lanes in SSE2 registers (`__m128d`, `__m128i`), the x86-64 baseline: every x86-64 CPU has
//! SSE2 and every x86-64 target enables it, so this file needs no run-time detection; its
//! `unsafe` blocks call SSE2 intrinsics, which are always present.

use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Bits, Lanes};

/// Two `f64` lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sse2(__m128d);

/// Two `u64` lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sse2Bits(__m128i);

macro_rules! binary {
    ($trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for Sse2 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                // SAFETY: SSE2 is the x86-64 baseline (module doc).
                Self(unsafe { $intrinsic(self.0, o.0) })
            }
        }
    };
}

binary!(Add, add, _mm_add_pd);
binary!(Sub, sub, _mm_sub_pd);
binary!(Mul, mul, _mm_mul_pd);
binary!(Div, div, _mm_div_pd);

impl Neg for Sse2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // The sign bit flipped, as scalar negation does (not 0 - x, which loses -0).
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_xor_pd(self.0, _mm_set1_pd(-0.0)) })
    }
}

impl Lanes for Sse2 {
    const N: usize = 2;
    type Array = [f64; 2];
    type Bits = Sse2Bits;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_set1_pd(x) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        let a: [f64; 2] = std::array::from_fn(f);
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_setr_pd(a[0], a[1]) })
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 2] {
        // SAFETY: `__m128d` and `[f64; 2]` are the same 16 bytes of plain data.
        unsafe { std::mem::transmute::<__m128d, [f64; 2]>(self.0) }
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        let a: &[f64; 2] = s.first_chunk().expect("2 values");
        // SAFETY: SSE2 is the x86-64 baseline (module doc); `a` holds the 16 bytes read.
        Self(unsafe { _mm_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        let a: &mut [f64; 2] = s.first_chunk_mut().expect("room for 2 values");
        // SAFETY: SSE2 is the x86-64 baseline (module doc); `a` holds the 16 bytes written.
        unsafe { _mm_storeu_pd(a.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn below_mask(self, bound: Self) -> u32 {
        // SAFETY: SSE2 is the x86-64 baseline (module doc). Ordered less-than: false for NaN.
        unsafe { _mm_movemask_pd(_mm_cmplt_pd(self.0, bound.0)) as u32 }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_andnot_pd(_mm_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn from_bits(b: Sse2Bits) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_castsi128_pd(b.0) })
    }
    #[inline(always)]
    fn gather_pair_low8(table: &[f64; 257], b: Sse2Bits) -> (Self, Self) {
        // SSE2 has no gather: each lane's pair (x_i, x_{i+1}) is one 16-byte load, and two
        // unpacks sort the two pairs into the two vectors.
        let i = b.to_array().map(|b| (b & 0xff) as usize);
        // SAFETY: SSE2 is the x86-64 baseline (module doc); every i is at most 255, so each load
        // reads table[i..=i + 1], inside the table.
        unsafe {
            let p = table.as_ptr();
            let (a, b) = (_mm_loadu_pd(p.add(i[0])), _mm_loadu_pd(p.add(i[1])));
            (Self(_mm_unpacklo_pd(a, b)), Self(_mm_unpackhi_pd(a, b)))
        }
    }
}

impl Bits for Sse2Bits {
    type Array = [u64; 2];

    #[inline(always)]
    fn splat(x: u64) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_set1_epi64x(x as i64) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self {
        let a: [u64; 2] = std::array::from_fn(f);
        // SAFETY: `[u64; 2]` and `__m128i` are the same 16 bytes of plain data.
        Self(unsafe { std::mem::transmute::<[u64; 2], __m128i>(a) })
    }
    #[inline(always)]
    fn to_array(self) -> [u64; 2] {
        // SAFETY: as in `from_fn`.
        unsafe { std::mem::transmute::<__m128i, [u64; 2]>(self.0) }
    }
    #[inline(always)]
    fn wrapping_add(self, o: Self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_add_epi64(self.0, o.0) })
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_xor_si128(self.0, o.0) })
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_or_si128(self.0, o.0) })
    }
    #[inline(always)]
    fn shl<const K: i32>(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_slli_epi64::<K>(self.0) })
    }
    #[inline(always)]
    fn shr<const K: i32>(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc).
        Self(unsafe { _mm_srli_epi64::<K>(self.0) })
    }
    #[inline(always)]
    fn rotl<const K: i32>(self) -> Self {
        // SAFETY: SSE2 is the x86-64 baseline (module doc). Shift counts in a register
        // (`64 - K` cannot be an immediate of a generic K); LLVM folds the constant counts into
        // immediate shifts.
        unsafe {
            let left = _mm_sll_epi64(self.0, _mm_cvtsi32_si128(K));
            let right = _mm_srl_epi64(self.0, _mm_cvtsi32_si128(64 - K));
            Self(_mm_or_si128(left, right))
        }
    }
}
