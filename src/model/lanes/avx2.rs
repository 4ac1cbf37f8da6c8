//! Four lanes in AVX2 registers (`__m256d`, `__m256i`), eight as two such halves ([`Avx2x2`]:
//! what eight lanes run on where the CPU has AVX2 but not AVX-512F, two dependency chains in
//! flight) and sixteen as two of those ([`Avx2x4`]).
//!
//! The types are made only inside [`run4`], [`run8`] and [`run16`], which [`super::dispatch`] calls after
//! detecting AVX2 (module doc of [`super`]): every `unsafe` block below calls AVX/AVX2 intrinsics
//! under that invariant, and the table loads read inside their table (see there).

use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Bits, Kernel, Lanes};

/// Runs `kernel` on four AVX2 lanes.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn run4<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Avx2>()
}

/// Runs `kernel` on eight lanes as two AVX2 halves.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn run8<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Avx2x2>()
}

/// Runs `kernel` on sixteen lanes as four AVX2 quarters.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn run16<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Avx2x4>()
}

/// All ones in lane `l` (0..4), zeros elsewhere: the mask of a one-lane blend.
#[inline(always)]
fn lane_mask(l: usize) -> __m256i {
    // SAFETY: AVX2 is present (module doc).
    unsafe { _mm256_cmpeq_epi64(_mm256_set_epi64x(3, 2, 1, 0), _mm256_set1_epi64x(l as i64)) }
}

/// Four `f64` lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx2(__m256d);

/// Four `u64` lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx2Bits(__m256i);

macro_rules! binary {
    ($trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for Avx2 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                // SAFETY: AVX2 is present (module doc).
                Self(unsafe { $intrinsic(self.0, o.0) })
            }
        }
    };
}

binary!(Add, add, _mm256_add_pd);
binary!(Sub, sub, _mm256_sub_pd);
binary!(Mul, mul, _mm256_mul_pd);
binary!(Div, div, _mm256_div_pd);

impl Neg for Avx2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: AVX2 is present (module doc). The sign bit flipped, as scalar negation does.
        Self(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
}

impl Lanes for Avx2 {
    const N: usize = 4;
    type Array = [f64; 4];
    type Bits = Avx2Bits;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        let a: [f64; 4] = std::array::from_fn(f);
        // SAFETY: `[f64; 4]` and `__m256d` are the same 32 bytes of plain data.
        Self(unsafe { std::mem::transmute::<[f64; 4], __m256d>(a) })
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        // SAFETY: as in `from_fn`.
        unsafe { std::mem::transmute::<__m256d, [f64; 4]>(self.0) }
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        let a: &[f64; 4] = s.first_chunk().expect("4 values");
        // SAFETY: AVX2 is present (module doc); `a` holds the 32 bytes read.
        Self(unsafe { _mm256_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        let a: &mut [f64; 4] = s.first_chunk_mut().expect("room for 4 values");
        // SAFETY: AVX2 is present (module doc); `a` holds the 32 bytes written.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn below_mask(self, bound: Self) -> u32 {
        // SAFETY: AVX2 is present (module doc). Ordered less-than: false for NaN.
        unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, bound.0)) as u32 }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn from_bits(b: Avx2Bits) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_castsi256_pd(b.0) })
    }
    #[inline(always)]
    fn with_lane(self, l: usize, x: f64) -> Self {
        // SAFETY: AVX2 is present (module doc). One blend: no round trip through memory.
        Self(unsafe {
            _mm256_blendv_pd(self.0, _mm256_set1_pd(x), _mm256_castsi256_pd(lane_mask(l)))
        })
    }
    #[inline(always)]
    fn gather_pair_low8(table: &[f64; 257], b: Avx2Bits) -> (Self, Self) {
        // Not two `vgatherqpd`: slow on AMD cores (many micro-ops each). Each lane's pair
        // (x_i, x_{i+1}) is one 16-byte load instead, and two unpacks sort the four pairs into
        // the two vectors.
        let i = b.to_array().map(|b| (b & 0xff) as usize);
        // SAFETY: AVX2 is present (module doc); every i is at most 255, so each 16-byte load
        // reads table[i..=i + 1], inside the table.
        unsafe {
            let p = table.as_ptr();
            let a = _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(p.add(i[0]))),
                _mm_loadu_pd(p.add(i[2])),
            );
            let b = _mm256_insertf128_pd::<1>(
                _mm256_castpd128_pd256(_mm_loadu_pd(p.add(i[1]))),
                _mm_loadu_pd(p.add(i[3])),
            );
            // a = (x_i0, x_i0+1, x_i2, x_i2+1), b = (x_i1, x_i1+1, x_i3, x_i3+1).
            (
                Self(_mm256_unpacklo_pd(a, b)),
                Self(_mm256_unpackhi_pd(a, b)),
            )
        }
    }
}

impl Bits for Avx2Bits {
    type Array = [u64; 4];

    #[inline(always)]
    fn splat(x: u64) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_set1_epi64x(x as i64) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self {
        let a: [u64; 4] = std::array::from_fn(f);
        // SAFETY: `[u64; 4]` and `__m256i` are the same 32 bytes of plain data.
        Self(unsafe { std::mem::transmute::<[u64; 4], __m256i>(a) })
    }
    #[inline(always)]
    fn to_array(self) -> [u64; 4] {
        // SAFETY: as in `from_fn`.
        unsafe { std::mem::transmute::<__m256i, [u64; 4]>(self.0) }
    }
    #[inline(always)]
    fn wrapping_add(self, o: Self) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_add_epi64(self.0, o.0) })
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_xor_si256(self.0, o.0) })
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_or_si256(self.0, o.0) })
    }
    #[inline(always)]
    fn shl<const K: i32>(self) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_slli_epi64::<K>(self.0) })
    }
    #[inline(always)]
    fn shr<const K: i32>(self) -> Self {
        // SAFETY: AVX2 is present (module doc).
        Self(unsafe { _mm256_srli_epi64::<K>(self.0) })
    }
    #[inline(always)]
    fn with_lane(self, l: usize, x: u64) -> Self {
        // SAFETY: AVX2 is present (module doc); as `Avx2::with_lane`.
        Self(unsafe { _mm256_blendv_epi8(self.0, _mm256_set1_epi64x(x as i64), lane_mask(l)) })
    }
    #[inline(always)]
    fn rotl<const K: i32>(self) -> Self {
        // SAFETY: AVX2 is present (module doc). Counts in a register (`64 - K` cannot be an
        // immediate of a generic K); LLVM folds the constants into immediate shifts.
        unsafe {
            let left = _mm256_sll_epi64(self.0, _mm_cvtsi32_si128(K));
            let right = _mm256_srl_epi64(self.0, _mm_cvtsi32_si128(64 - K));
            Self(_mm256_or_si256(left, right))
        }
    }
}

pair!(Avx2x2, Avx2x2Bits, Avx2, Avx2Bits, 4, 8);
pair!(Avx2x4, Avx2x4Bits, Avx2x2, Avx2x2Bits, 8, 16);
