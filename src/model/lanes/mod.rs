//! Vector lanes: `f64` arithmetic on 1, 2, 4 or 8 independent values at once, one implementation
//! per instruction set, chosen at run time (RustFFT's way: one file per instruction set, behind
//! run-time detection).
//!
//! # What this module owns
//! - [`Lanes`], the operations the batched kernels use on `f64` lanes, and [`Bits`], those on the
//!   64-bit words of the random generator (Xoshiro256++ and the ziggurat's bit manipulation);
//! - their implementations: `f64` itself (one lane, here), [`portable`] (`[f64; N]`, any CPU),
//!   and on x86-64 `sse2` (2 lanes, the baseline), `avx2` (4 lanes, and 8 as two 4-lane halves)
//!   and `avx512` (8 lanes);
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
//! | any | none of the above, or not x86-64 | [`portable::Portable`] |
//!
//! [`Width::detect`] picks 8 lanes where the CPU has AVX-512F, 4 where it has AVX2, else 2.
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

/// The widths the batched kernels run at: orientation runs stepped together per task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Width {
    /// Two lanes (SSE2 on x86-64).
    Two = 2,
    /// Four lanes (AVX2).
    Four = 4,
    /// Eight lanes (AVX-512F; two AVX2 halves where the CPU has AVX2 only).
    Eight = 8,
}

impl Width {
    /// Every width, narrowest first.
    pub const ALL: [Width; 3] = [Width::Two, Width::Four, Width::Eight];

    /// The number of lanes.
    pub fn lanes(self) -> usize {
        self as usize
    }

    /// The lanes of the next batch when `left` runs (at least one) remain: this width's, else
    /// the widest of 8, 4, 2, 1 that `left` fills.
    pub fn batch(self, left: usize) -> usize {
        [8, 4, 2, 1]
            .into_iter()
            .find(|&n| n <= self.lanes() && n <= left)
            .expect("1 fits")
    }

    /// The width of `lanes` lanes, if there is one.
    pub fn from_lanes(lanes: usize) -> Option<Self> {
        Self::ALL.into_iter().find(|w| w.lanes() == lanes)
    }

    /// The widest width whose own instruction set this CPU has: 8 lanes with AVX-512F, 4 with
    /// AVX2, else 2.
    pub fn detect() -> Self {
        match Isa::detect() {
            Isa::Avx512 => Width::Eight,
            Isa::Avx2 => Width::Four,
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
        _ => "portable",
    }
}

/// Runs `kernel` on `lanes` lanes (1, 2, 4 or 8) with the best implementation this CPU has (see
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
        _ => panic!("no kernel for {lanes} lanes: 1, 2, 4 or 8"),
    }
}

/// Runs `kernel` on the portable implementation of `lanes` lanes, whatever the CPU has (to test
/// the instruction-set implementations against it).
///
/// # Panics
/// For a number of lanes other than 1, 2, 4 or 8.
pub fn dispatch_portable<K: Kernel>(lanes: usize, kernel: K) -> K::Output {
    match lanes {
        1 => kernel.run::<portable::Portable<1>>(),
        2 => kernel.run::<portable::Portable<2>>(),
        4 => kernel.run::<portable::Portable<4>>(),
        8 => kernel.run::<portable::Portable<8>>(),
        _ => panic!("no kernel for {lanes} lanes: 1, 2, 4 or 8"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of the traits on awkward values (signed zeros, a subnormal, NaN, huge and
    /// tiny numbers): one row per operation, 8 lanes (the batches of a width side by side), as
    /// bits. Every width must give the rows of `f64`, lane by lane.
    struct Ops {
        a: [f64; 8],
        b: [f64; 8],
    }

    impl Kernel for &Ops {
        type Output = Vec<[u64; 8]>;
        #[inline(always)]
        fn run<V: Lanes>(self) -> Vec<[u64; 8]> {
            let table: [f64; 257] = std::array::from_fn(|i| i as f64 * 0.5 - 3.0);
            let mut rows: Vec<[u64; 8]> = Vec::new();
            for base in (0..8).step_by(V::N) {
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
                let mut stored = [0.0; 8];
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
                rows.resize(results.len(), [0; 8]);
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
            a: [0.0, -0.0, 1.5, -2.25, 5e-324, f64::NAN, 1e300, -7.0],
            b: [-0.0, 3.0, -1e-300, 0.0, 2.0, 1.0, 1e300, -7.0],
        };
        let scalar = dispatch(1, &ops);
        for lanes in [1, 2, 4, 8] {
            let what = format!("{lanes} lanes ({})", implementation(lanes));
            assert_eq!(dispatch(lanes, &ops), scalar, "{what}");
            assert_eq!(dispatch_portable(lanes, &ops), scalar, "{what}, portable");
        }
        // Eight lanes as two AVX2 halves, and four, also where AVX-512F takes eight lanes.
        #[cfg(target_arch = "x86_64")]
        if Isa::detect() != Isa::Baseline {
            // SAFETY: the CPU has AVX2 (detected just above).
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
        assert_eq!(scalar[19], [0, 1, 0, 1, 1, 0, 0, 0]);
        assert_eq!(scalar[0], ops.a.map(f64::to_bits));
        assert_eq!(
            scalar[22],
            ops.b.map(f64::to_bits),
            "with_lane sets its lane"
        );
        assert_eq!(scalar[23], [1; 8], "with_lane keeps the others");
        assert_eq!(
            scalar[24],
            ops.b.map(f64::to_bits),
            "Bits::with_lane sets its lane"
        );
        assert_eq!(scalar[25], [1; 8], "Bits::with_lane keeps the others");
    }

    #[test]
    fn widths_and_detection() {
        assert_eq!(Width::from_lanes(4), Some(Width::Four));
        assert_eq!(Width::from_lanes(3), None);
        // 12 runs at 8 lanes: 8, then 4; 11 at 4 lanes: 4, 4, then 2 and 1.
        assert_eq!((Width::Eight.batch(12), Width::Eight.batch(4)), (8, 4));
        assert_eq!((Width::Four.batch(11), Width::Four.batch(3)), (4, 2));
        assert_eq!((Width::Two.batch(9), Width::Eight.batch(1)), (2, 1));
        let w = Width::detect();
        // The detected width runs on its own instruction set, never on the portable code.
        assert_ne!(w.implementation(), "portable");
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let avx512 = std::arch::is_x86_feature_detected!("avx512f");
            assert_eq!(w == Width::Eight, avx2 && avx512);
            assert_eq!(w == Width::Four, avx2 && !avx512);
        }
    }
}
