//! Vector lanes: `f64` arithmetic on 1, 2, 4, 8 or 16 independent values at once, one implementation
//! per instruction set, chosen at run time (RustFFT's way: one file per instruction set, behind
//! run-time detection).
//!
//! # What this module owns
//! - [`Lanes`], the operations the batched kernels use on `f64` lanes, and [`Bits`], those on the
//!   64-bit words of the random generator (Xoshiro256++ and the ziggurat's bit manipulation);
//! - their implementations: `f64` itself (one lane, here), [`portable`] (`[f64; N]`, any CPU),
//!   and on x86-64 `sse2` (2 lanes, the baseline), `avx2` (4 lanes, 8 as two 4-lane halves and
//!   16 as four) and `avx512` (8 lanes, and 16 as two 8-lane halves); the halves by `pair!`;
//! - [`Width`], the widths a caller may ask for, and [`dispatch`], which runs a generic [`Kernel`]
//!   at a width on the best implementation this CPU has.
//!
//! # Conventions
//! - **Every lane operation is the IEEE operation on each element, exactly as on scalar `f64`**:
//!   `+ - * /` correctly rounded, negation and absolute value by the sign bit, comparisons false
//!   for NaN. No fused multiply-add anywhere (the scalar code has none either, and Rust never
//!   contracts `a * b + c`). A kernel written once over [`Lanes`] therefore gives the same bits in
//!   every lane, at every width, on every machine, as the same code on `f64`.
//! - Masks are `u32` with bit `l` for lane `l`; [`Lanes::ALL`] has every lane's bit.
//! - Lane `l` of a batch is its `l`-th member (orientation run `first + l` in the experiment).
//!
//! # Selection
//! | lanes | CPU feature detected | implementation |
//! |---|---|---|
//! | 1 | - | `f64` |
//! | 2 | x86-64 (SSE2 is its baseline) | `sse2::Sse2` |
//! | 4 | AVX2 | `avx2::Avx2` |
//! | 8 | AVX-512F | `avx512::Avx512` |
//! | 8 | AVX2 without AVX-512F | `avx2::Avx2x2`, two 4-lane halves |
//! | 16 | AVX-512F | `avx512::Avx512x2`, two 8-lane halves |
//! | 16 | AVX2 without AVX-512F | `avx2::Avx2x4`, four 4-lane quarters |
//! | any | none of the above, or not x86-64 | [`portable::Portable`] |
//!
//! [`Width::detect`] picks two registers' worth: 16 lanes where the CPU has AVX-512F, 8 where it
//! has AVX2, else 2. The step of the navigator is a chain of dependent operations, bound by their
//! latency: two independent chains (two registers, interleaved by the compiler) keep the vector
//! units busy where one leaves them waiting (measured in docs/performance.md, seventh step).
//!
//! # No closures for lane arithmetic
//! A closure is a function of its own, compiled for the baseline instruction set whatever the
//! kernel that calls it: an intrinsic in it becomes a call, hundreds per step (it still computes
//! the right bits, at a tenth of the speed). Kernels therefore write their small arrays out,
//! `each3!` for the 3-vectors, and loop over indices elsewhere; closures only move lanes in and
//! out of arrays (`from_fn`, `to_array`, which compile to plain loads and stores).
//!
//! # Why the `unsafe` is sound
//! The kernel is generic; [`dispatch`] monomorphises it for the chosen type inside a function
//! compiled with `#[target_feature(enable = ...)]` for that instruction set, so that LLVM emits
//! its instructions (everything a kernel calls on lanes is `#[inline(always)]`, and so is
//! [`Kernel::run`]). The types of the instruction sets beyond the baseline are private to this
//! module: no code outside it can make one, and inside it they are made only in the functions
//! that [`dispatch`] calls after `is_x86_feature_detected!` said yes. Their methods call the
//! intrinsics under that invariant.

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// `each3!(|i| expr)` is `[expr with i = 0, with i = 1, with i = 2]`, written out: a 3-vector of
/// lane arithmetic without a closure (module doc).
macro_rules! each3 {
    (|$i:ident| $e:expr) => {
        [
            {
                let $i = 0;
                $e
            },
            {
                let $i = 1;
                $e
            },
            {
                let $i = 2;
                $e
            },
        ]
    };
}
pub(crate) use each3;

/// `pair!(Name, NameBits, Half, HalfBits, H, N)` defines `Name`, `N = 2 H` lanes as two halves of
/// the `H`-lane type `Half` (lanes `0..H`, then `H..N`), and `NameBits`, its words. Every
/// operation is the halves' own on each half, so the bits are theirs; what the pair adds is two
/// independent dependency chains in flight, which a step bound by latency needs to fill the
/// vector units (docs/performance.md, seventh step).
macro_rules! pair {
    ($name:ident, $bits:ident, $half:ty, $half_bits:ty, $h:literal, $n:literal) => {
        #[doc = concat!(stringify!($n), " `f64` lanes as two [`", stringify!($half), "`] halves.")]
        #[derive(Debug, Clone, Copy)]
        pub(super) struct $name([$half; 2]);

        #[doc = concat!(stringify!($n), " `u64` lanes as two halves.")]
        #[derive(Debug, Clone, Copy)]
        pub(super) struct $bits([$half_bits; 2]);

        impl std::ops::Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                Self([self.0[0] + o.0[0], self.0[1] + o.0[1]])
            }
        }
        impl std::ops::Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                Self([self.0[0] - o.0[0], self.0[1] - o.0[1]])
            }
        }
        impl std::ops::Mul for $name {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                Self([self.0[0] * o.0[0], self.0[1] * o.0[1]])
            }
        }
        impl std::ops::Div for $name {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                Self([self.0[0] / o.0[0], self.0[1] / o.0[1]])
            }
        }
        impl std::ops::Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                Self([-self.0[0], -self.0[1]])
            }
        }

        impl $crate::model::lanes::Lanes for $name {
            const N: usize = $n;
            type Array = [f64; $n];
            type Bits = $bits;

            #[inline(always)]
            fn splat(x: f64) -> Self {
                Self([<$half>::splat(x); 2])
            }
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
                let a: [f64; $n] = std::array::from_fn(f);
                Self([<$half>::from_fn(|l| a[l]), <$half>::from_fn(|l| a[$h + l])])
            }
            #[inline(always)]
            fn to_array(self) -> [f64; $n] {
                let (lo, hi) = (self.0[0].to_array(), self.0[1].to_array());
                std::array::from_fn(|l| if l < $h { lo[l] } else { hi[l - $h] })
            }
            #[inline(always)]
            fn load(s: &[f64]) -> Self {
                assert!(s.len() >= $n, concat!(stringify!($n), " values"));
                Self([<$half>::load(s), <$half>::load(&s[$h..])])
            }
            #[inline(always)]
            fn store(self, s: &mut [f64]) {
                assert!(
                    s.len() >= $n,
                    concat!("room for ", stringify!($n), " values")
                );
                self.0[0].store(s);
                self.0[1].store(&mut s[$h..]);
            }
            #[inline(always)]
            fn below_mask(self, bound: Self) -> u32 {
                self.0[0].below_mask(bound.0[0]) | (self.0[1].below_mask(bound.0[1]) << $h)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                Self([self.0[0].abs(), self.0[1].abs()])
            }
            #[inline(always)]
            fn from_bits(b: $bits) -> Self {
                Self([<$half>::from_bits(b.0[0]), <$half>::from_bits(b.0[1])])
            }
            #[inline(always)]
            fn with_lane(self, l: usize, x: f64) -> Self {
                let mut halves = self.0;
                halves[l / $h] = halves[l / $h].with_lane(l % $h, x);
                Self(halves)
            }
            #[inline(always)]
            fn gather_pair_low8(table: &[f64; 257], b: $bits) -> (Self, Self) {
                let (a0, a1) = <$half>::gather_pair_low8(table, b.0[0]);
                let (b0, b1) = <$half>::gather_pair_low8(table, b.0[1]);
                (Self([a0, b0]), Self([a1, b1]))
            }
        }

        impl $crate::model::lanes::Bits for $bits {
            type Array = [u64; $n];

            #[inline(always)]
            fn splat(x: u64) -> Self {
                Self([<$half_bits>::splat(x); 2])
            }
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> u64) -> Self {
                let a: [u64; $n] = std::array::from_fn(f);
                Self([
                    <$half_bits>::from_fn(|l| a[l]),
                    <$half_bits>::from_fn(|l| a[$h + l]),
                ])
            }
            #[inline(always)]
            fn to_array(self) -> [u64; $n] {
                let (lo, hi) = (self.0[0].to_array(), self.0[1].to_array());
                std::array::from_fn(|l| if l < $h { lo[l] } else { hi[l - $h] })
            }
            #[inline(always)]
            fn with_lane(self, l: usize, x: u64) -> Self {
                let mut halves = self.0;
                halves[l / $h] = halves[l / $h].with_lane(l % $h, x);
                Self(halves)
            }
            #[inline(always)]
            fn wrapping_add(self, o: Self) -> Self {
                Self([
                    self.0[0].wrapping_add(o.0[0]),
                    self.0[1].wrapping_add(o.0[1]),
                ])
            }
            #[inline(always)]
            fn xor(self, o: Self) -> Self {
                Self([self.0[0].xor(o.0[0]), self.0[1].xor(o.0[1])])
            }
            #[inline(always)]
            fn or(self, o: Self) -> Self {
                Self([self.0[0].or(o.0[0]), self.0[1].or(o.0[1])])
            }
            #[inline(always)]
            fn shl<const K: i32>(self) -> Self {
                Self([self.0[0].shl::<K>(), self.0[1].shl::<K>()])
            }
            #[inline(always)]
            fn shr<const K: i32>(self) -> Self {
                Self([self.0[0].shr::<K>(), self.0[1].shr::<K>()])
            }
            #[inline(always)]
            fn rotl<const K: i32>(self) -> Self {
                Self([self.0[0].rotl::<K>(), self.0[1].rotl::<K>()])
            }
        }
    };
}

pub mod portable;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
#[cfg(target_arch = "x86_64")]
mod sse2;

/// `f64` arithmetic on [`Lanes::N`] independent values at once (see the module doc for the
/// conventions every implementation keeps).
pub trait Lanes:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Number of lanes.
    const N: usize;
    /// The mask with every lane's bit set.
    const ALL: u32 = if Self::N == 32 {
        u32::MAX
    } else {
        (1 << Self::N) - 1
    };
    /// The lanes as an array, lane 0 first.
    type Array: Copy + AsRef<[f64]> + AsMut<[f64]>;
    /// 64-bit words of the same width.
    type Bits: Bits;

    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// Lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// The lanes, lane 0 first.
    fn to_array(self) -> Self::Array;
    /// Lane `l` from `s[l]`, `l < N` (one vector load).
    ///
    /// # Panics
    /// If `s` is shorter than `N`.
    fn load(s: &[f64]) -> Self;
    /// Lane `l` into `s[l]`, `l < N` (one vector store).
    ///
    /// # Panics
    /// If `s` is shorter than `N`.
    fn store(self, s: &mut [f64]);
    /// Bit `l` set where lane `l` is below `bound` (not for NaN).
    fn below_mask(self, bound: Self) -> u32;
    /// `|x|` per lane (the sign bit cleared).
    fn abs(self) -> Self;
    /// The lanes whose bits are `b` (a reinterpretation, no conversion).
    fn from_bits(b: Self::Bits) -> Self;
    /// `(table[i], table[i + 1])` per lane with `i = b & 0xff`: the ziggurat's two abscissae.
    fn gather_pair_low8(table: &[f64; 257], b: Self::Bits) -> (Self, Self);

    /// Lane `l`.
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        self.to_array().as_ref()[l]
    }

    /// The lanes with lane `l` set to `x`, the others kept.
    #[inline(always)]
    fn with_lane(self, l: usize, x: f64) -> Self {
        let mut a = self.to_array();
        a.as_mut()[l] = x;
        Self::from_fn(|i| a.as_ref()[i])
    }

    /// Every lane is below `bound` (false for NaN).
    #[inline(always)]
    fn all_below(self, bound: f64) -> bool {
        self.below_mask(Self::splat(bound)) == Self::ALL
    }

    /// Every lane is below `bound` in magnitude (false for NaN).
    #[inline(always)]
    fn all_abs_below(self, bound: f64) -> bool {
        self.abs().below_mask(Self::splat(bound)) == Self::ALL
    }
}

/// Wrapping 64-bit integer operations on the lanes of a [`Lanes`] type: the words of
/// Xoshiro256++ and the bits of the ziggurat ([`crate::model::rng`]).
pub trait Bits: Copy + Debug {
    /// The lanes as an array, lane 0 first.
    type Array: Copy + AsRef<[u64]> + AsMut<[u64]>;

    /// Every lane `x`.
    fn splat(x: u64) -> Self;
    /// Lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self;
    /// The lanes, lane 0 first.
    fn to_array(self) -> Self::Array;
    /// `a + b` modulo 2^64.
    fn wrapping_add(self, other: Self) -> Self;
    /// `a ^ b`.
    fn xor(self, other: Self) -> Self;
    /// `a | b`.
    fn or(self, other: Self) -> Self;
    /// `a << K`, `0 < K < 64`.
    fn shl<const K: i32>(self) -> Self;
    /// `a >> K` (logical), `0 < K < 64`.
    fn shr<const K: i32>(self) -> Self;
    /// `a.rotate_left(K)`, `0 < K < 64`.
    fn rotl<const K: i32>(self) -> Self;

    /// The lanes with lane `l` set to `x`, the others kept.
    #[inline(always)]
    fn with_lane(self, l: usize, x: u64) -> Self {
        let mut a = self.to_array();
        a.as_mut()[l] = x;
        Self::from_fn(|i| a.as_ref()[i])
    }
}

impl Lanes for f64 {
    const N: usize = 1;
    type Array = [f64; 1];
    type Bits = u64;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 1] {
        [self]
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        s[0]
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[0] = self;
    }
    #[inline(always)]
    fn below_mask(self, bound: Self) -> u32 {
        u32::from(self < bound)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn from_bits(b: u64) -> Self {
        f64::from_bits(b)
    }
    #[inline(always)]
    fn gather_pair_low8(table: &[f64; 257], b: u64) -> (Self, Self) {
        let i = (b & 0xff) as usize;
        (table[i], table[i + 1])
    }
}

impl Bits for u64 {
    type Array = [u64; 1];

    #[inline(always)]
    fn splat(x: u64) -> Self {
        x
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> u64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn to_array(self) -> [u64; 1] {
        [self]
    }
    #[inline(always)]
    fn wrapping_add(self, other: Self) -> Self {
        u64::wrapping_add(self, other)
    }
    #[inline(always)]
    fn xor(self, other: Self) -> Self {
        self ^ other
    }
    #[inline(always)]
    fn or(self, other: Self) -> Self {
        self | other
    }
    #[inline(always)]
    fn shl<const K: i32>(self) -> Self {
        self << K
    }
    #[inline(always)]
    fn shr<const K: i32>(self) -> Self {
        self >> K
    }
    #[inline(always)]
    fn rotl<const K: i32>(self) -> Self {
        self.rotate_left(K as u32)
    }
}

/// A computation written once over [`Lanes`], run by [`dispatch`] at the width it asks for.
pub trait Kernel {
    /// What the computation returns.
    type Output;
    /// Runs the computation on lanes of type `V`. Implementations must be `#[inline(always)]`
    /// (and so must everything they call on lanes), so that the code is compiled inside
    /// [`dispatch`]'s functions for the instruction set of `V`.
    fn run<V: Lanes>(self) -> Self::Output;
}

/// The most lanes of any [`Width`]: the length of the scratch arrays that hold one value per
/// lane of a batch.
pub const MAX_LANES: usize = 16;

/// The widths the batched kernels run at: orientation runs stepped together per task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Width {
    /// Two lanes (SSE2 on x86-64).
    Two = 2,
    /// Four lanes (AVX2).
    Four = 4,
    /// Eight lanes (AVX-512F; two AVX2 halves where the CPU has AVX2 only).
    Eight = 8,
    /// Sixteen lanes (two AVX-512F halves; four AVX2 quarters where the CPU has AVX2 only).
    Sixteen = 16,
}

impl Width {
    /// Every width, narrowest first.
    pub const ALL: [Width; 4] = [Width::Two, Width::Four, Width::Eight, Width::Sixteen];

    /// The number of lanes.
    pub fn lanes(self) -> usize {
        self as usize
    }

    /// The lanes of the next batch when `left` runs (at least one) remain: this width's, else
    /// the widest of 16, 8, 4, 2, 1 that `left` fills.
    pub fn batch(self, left: usize) -> usize {
        [16, 8, 4, 2, 1]
            .into_iter()
            .find(|&n| n <= self.lanes() && n <= left)
            .expect("1 fits")
    }

    /// The width of `lanes` lanes, if there is one.
    pub fn from_lanes(lanes: usize) -> Option<Self> {
        Self::ALL.into_iter().find(|w| w.lanes() == lanes)
    }

    /// The default width of this CPU, two registers of its widest instruction set (module doc):
    /// 16 lanes with AVX-512F, 8 with AVX2, else 2 (one SSE2 register: the portable baseline).
    pub fn detect() -> Self {
        match Isa::detect() {
            Isa::Avx512 => Width::Sixteen,
            Isa::Avx2 => Width::Eight,
            Isa::Baseline => Width::Two,
        }
    }

    /// How `dispatch` runs this width on this CPU, e.g. `"avx2"` or `"avx2 x2"` (for messages and
    /// benchmarks).
    pub fn implementation(self) -> &'static str {
        implementation(self.lanes())
    }
}

/// The instruction sets [`dispatch`] distinguishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    /// SSE2 on x86-64, or any other CPU.
    Baseline,
    Avx2,
    Avx512,
}

impl Isa {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }
}

/// The implementation [`dispatch`] uses for `lanes` lanes on this CPU.
fn implementation(lanes: usize) -> &'static str {
    let isa = Isa::detect();
    match (lanes, isa, cfg!(target_arch = "x86_64")) {
        (1, _, _) => "scalar",
        (2, _, true) => "sse2",
        (4, Isa::Avx2 | Isa::Avx512, true) => "avx2",
        (8, Isa::Avx512, true) => "avx512f",
        (8, Isa::Avx2, true) => "avx2 x2",
        (16, Isa::Avx512, true) => "avx512f x2",
        (16, Isa::Avx2, true) => "avx2 x4",
        _ => "portable",
    }
}

/// Runs `kernel` on `lanes` lanes (1, 2, 4, 8 or 16) with the best implementation this CPU has (see
/// the module doc's table). Every implementation gives the same bits.
///
/// # Panics
/// For any other number of lanes (a programming error).
pub fn dispatch<K: Kernel>(lanes: usize, kernel: K) -> K::Output {
    match lanes {
        1 => kernel.run::<f64>(),
        2 => {
            #[cfg(target_arch = "x86_64")]
            return kernel.run::<sse2::Sse2>();
            #[cfg(not(target_arch = "x86_64"))]
            return kernel.run::<portable::Portable<2>>();
        }
        4 => {
            #[cfg(target_arch = "x86_64")]
            if Isa::detect() != Isa::Baseline {
                // SAFETY: the CPU has AVX2 (detected just above).
                return unsafe { avx2::run4(kernel) };
            }
            kernel.run::<portable::Portable<4>>()
        }
        8 => {
            #[cfg(target_arch = "x86_64")]
            match Isa::detect() {
                // SAFETY: the CPU has AVX-512F (detected just above).
                Isa::Avx512 => return unsafe { avx512::run8(kernel) },
                // SAFETY: the CPU has AVX2 (detected just above).
                Isa::Avx2 => return unsafe { avx2::run8(kernel) },
                Isa::Baseline => {}
            }
            kernel.run::<portable::Portable<8>>()
        }
        16 => {
            #[cfg(target_arch = "x86_64")]
            match Isa::detect() {
                // SAFETY: the CPU has AVX-512F (detected just above).
                Isa::Avx512 => return unsafe { avx512::run16(kernel) },
                // SAFETY: the CPU has AVX2 (detected just above).
                Isa::Avx2 => return unsafe { avx2::run16(kernel) },
                Isa::Baseline => {}
            }
            kernel.run::<portable::Portable<16>>()
        }
        _ => panic!("no kernel for {lanes} lanes: 1, 2, 4, 8 or 16"),
    }
}

/// Runs `kernel` on the portable implementation of `lanes` lanes, whatever the CPU has (to test
/// the instruction-set implementations against it).
///
/// # Panics
/// For a number of lanes other than 1, 2, 4, 8 or 16.
pub fn dispatch_portable<K: Kernel>(lanes: usize, kernel: K) -> K::Output {
    match lanes {
        1 => kernel.run::<portable::Portable<1>>(),
        2 => kernel.run::<portable::Portable<2>>(),
        4 => kernel.run::<portable::Portable<4>>(),
        8 => kernel.run::<portable::Portable<8>>(),
        16 => kernel.run::<portable::Portable<16>>(),
        _ => panic!("no kernel for {lanes} lanes: 1, 2, 4, 8 or 16"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of the traits on awkward values (signed zeros, a subnormal, NaN, huge and
    /// tiny numbers): one row per operation, 16 lanes (the batches of a width side by side), as
    /// bits. Every width must give the rows of `f64`, lane by lane.
    struct Ops {
        a: [f64; MAX_LANES],
        b: [f64; MAX_LANES],
    }

    impl Kernel for &Ops {
        type Output = Vec<[u64; MAX_LANES]>;
        #[inline(always)]
        fn run<V: Lanes>(self) -> Vec<[u64; MAX_LANES]> {
            let table: [f64; 257] = std::array::from_fn(|i| i as f64 * 0.5 - 3.0);
            let mut rows: Vec<[u64; MAX_LANES]> = Vec::new();
            for base in (0..MAX_LANES).step_by(V::N) {
                let a = V::from_fn(|l| self.a[base + l]);
                let b = V::from_fn(|l| self.b[base + l]);
                let ia = <V::Bits as Bits>::from_fn(|l| self.a[base + l].to_bits());
                let ib = <V::Bits as Bits>::from_fn(|l| self.b[base + l].to_bits());
                let (g0, g1) = V::gather_pair_low8(&table, ia);
                let f = |v: V| -> Vec<u64> {
                    v.to_array().as_ref().iter().map(|x| x.to_bits()).collect()
                };
                let i = |v: V::Bits| -> Vec<u64> { v.to_array().as_ref().to_vec() };
                let mask =
                    |m: u32| -> Vec<u64> { (0..V::N).map(|l| u64::from((m >> l) & 1)).collect() };
                let mut stored = [0.0; MAX_LANES];
                V::load(&self.a[base..]).store(&mut stored);
                let results = [
                    stored[..V::N].iter().map(|x| x.to_bits()).collect(),
                    f(a + b),
                    f(a - b),
                    f(a * b),
                    f(a / b),
                    f(-a),
                    f(a.abs()),
                    f(V::splat(self.a[2])),
                    f(V::from_bits(ib)),
                    f(g0),
                    f(g1),
                    i(ia.wrapping_add(ib)),
                    i(ia.xor(ib)),
                    i(ia.or(ib)),
                    i(ia.shl::<17>()),
                    i(ia.shr::<12>()),
                    i(ia.rotl::<23>()),
                    i(ia.rotl::<45>()),
                    i(<V::Bits as Bits>::splat(self.b[6].to_bits())),
                    mask(a.below_mask(b)),
                    mask(a.abs().below_mask(b)),
                    (0..V::N).map(|l| a.lane(l).to_bits()).collect(),
                    (0..V::N)
                        .map(|l| a.with_lane(l, self.b[base + l]).lane(l).to_bits())
                        .collect(),
                    (0..V::N)
                        .map(|l| {
                            let v = a.with_lane(l, 7.0);
                            let same = |m: usize| v.lane(m).to_bits() == a.lane(m).to_bits();
                            u64::from((0..V::N).all(|m| m == l || same(m)))
                        })
                        .collect(),
                    (0..V::N)
                        .map(|l| {
                            ia.with_lane(l, ib.to_array().as_ref()[l])
                                .to_array()
                                .as_ref()[l]
                        })
                        .collect(),
                    (0..V::N)
                        .map(|l| {
                            let (v, old) = (ia.with_lane(l, 7).to_array(), ia.to_array());
                            let kept =
                                (0..V::N).all(|m| m == l || v.as_ref()[m] == old.as_ref()[m]);
                            u64::from(kept)
                        })
                        .collect(),
                ];
                rows.resize(results.len(), [0; MAX_LANES]);
                for (row, r) in rows.iter_mut().zip(results) {
                    row[base..base + V::N].copy_from_slice(&r);
                }
            }
            rows
        }
    }

    #[test]
    fn every_implementation_gives_the_bits_of_f64() {
        let ops = Ops {
            a: [
                0.0,
                -0.0,
                1.5,
                -2.25,
                5e-324,
                f64::NAN,
                1e300,
                -7.0,
                3.0,
                -0.5,
                f64::INFINITY,
                -1e-310,
                2.5,
                0.125,
                -3.75,
                42.0,
            ],
            b: [
                -0.0, 3.0, -1e-300, 0.0, 2.0, 1.0, 1e300, -7.0, 2.0, -0.5, 1.0, 1e-310, -2.5, 0.25,
                3.0, 41.0,
            ],
        };
        let scalar = dispatch(1, &ops);
        for lanes in [1, 2, 4, 8, 16] {
            let what = format!("{lanes} lanes ({})", implementation(lanes));
            assert_eq!(dispatch(lanes, &ops), scalar, "{what}");
            assert_eq!(dispatch_portable(lanes, &ops), scalar, "{what}, portable");
        }
        // Sixteen lanes as four AVX2 quarters, eight as two halves, and four, also where
        // AVX-512F takes eight and sixteen lanes.
        #[cfg(target_arch = "x86_64")]
        if Isa::detect() != Isa::Baseline {
            // SAFETY: the CPU has AVX2 (detected just above).
            assert_eq!(
                unsafe { avx2::run16(&ops) },
                scalar,
                "16 lanes as four AVX2 quarters"
            );
            // SAFETY: as above.
            assert_eq!(
                unsafe { avx2::run8(&ops) },
                scalar,
                "8 lanes as two AVX2 halves"
            );
            // SAFETY: as above.
            assert_eq!(unsafe { avx2::run4(&ops) }, scalar, "4 AVX2 lanes");
        }
        // The reference itself is the plain f64 arithmetic.
        assert_eq!(scalar[1][2], (1.5f64 + -1e-300).to_bits());
        assert_eq!(scalar[5][0], (-0.0f64).to_bits());
        assert_eq!(scalar[19], [0, 1, 0, 1, 1, 0, 0, 0, 0, 0, 0, 1, 0, 1, 1, 0]);
        assert_eq!(scalar[0], ops.a.map(f64::to_bits));
        assert_eq!(
            scalar[22],
            ops.b.map(f64::to_bits),
            "with_lane sets its lane"
        );
        assert_eq!(scalar[23], [1; MAX_LANES], "with_lane keeps the others");
        assert_eq!(
            scalar[24],
            ops.b.map(f64::to_bits),
            "Bits::with_lane sets its lane"
        );
        assert_eq!(
            scalar[25], [1; MAX_LANES],
            "Bits::with_lane keeps the others"
        );
    }

    #[test]
    fn widths_and_detection() {
        assert_eq!(Width::from_lanes(4), Some(Width::Four));
        assert_eq!(Width::from_lanes(3), None);
        // 12 runs at 8 lanes: 8, then 4; 11 at 4 lanes: 4, 4, then 2 and 1; 12 at 16: 8 and 4.
        assert_eq!((Width::Eight.batch(12), Width::Eight.batch(4)), (8, 4));
        assert_eq!(
            (Width::Sixteen.batch(48), Width::Sixteen.batch(12)),
            (16, 8)
        );
        assert_eq!((Width::Four.batch(11), Width::Four.batch(3)), (4, 2));
        assert_eq!((Width::Two.batch(9), Width::Eight.batch(1)), (2, 1));
        let w = Width::detect();
        // The detected width runs on its own instruction set, never on the portable code.
        assert_ne!(w.implementation(), "portable");
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let avx512 = std::arch::is_x86_feature_detected!("avx512f");
            assert_eq!(w == Width::Sixteen, avx2 && avx512);
            assert_eq!(w == Width::Eight, avx2 && !avx512);
        }
    }
}
