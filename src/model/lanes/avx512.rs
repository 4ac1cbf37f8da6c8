//! Eight lanes in AVX-512F registers (`__m512d`, `__m512i`), and sixteen as two such halves
//! ([`Avx512x2`]: two dependency chains in flight, what the CPU's widest default runs on).
//!
//! Selected by [`super::dispatch`] for eight and sixteen lanes where
//! `is_x86_feature_detected!("avx512f")` (and AVX2, which every AVX-512F CPU has) says yes;
//! [`super::Width::detect`] then picks sixteen lanes by default. Elsewhere these widths run on
//! AVX2 halves ([`super::avx2`]) or portably. Only AVX-512F instructions are used (no DQ/VL), and
//! no fused multiply-add.
//!
//! The types are made only inside [`run8`] and [`run16`], which `dispatch` calls after that
//! detection: every `unsafe` block below calls AVX-512F intrinsics under that invariant, and the
//! gather reads inside its table (see there).

use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::{Bits, Kernel, Lanes};

/// Runs `kernel` on eight AVX-512F lanes.
///
/// # Safety
/// The CPU must have AVX-512F.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn run8<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Avx512>()
}

/// Runs `kernel` on sixteen lanes as two AVX-512F halves.
///
/// # Safety
/// The CPU must have AVX-512F.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn run16<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Avx512x2>()
}

pair!(Avx512x2, Avx512x2Bits, Avx512, Avx512Bits, 8, 16);

/// Eight `f64` lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx512(__m512d);

/// Eight `u64` lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx512Bits(__m512i);

macro_rules! binary {
    ($trait:ident, $method:ident, $intrinsic:ident) => {
        impl $trait for Avx512 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                // SAFETY: AVX-512F is present (module doc).
                Self(unsafe { $intrinsic(self.0, o.0) })
            }
        }
    };
}

binary!(Add, add, _mm512_add_pd);
binary!(Sub, sub, _mm512_sub_pd);
binary!(Mul, mul, _mm512_mul_pd);
binary!(Div, div, _mm512_div_pd);

impl Neg for Avx512 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: AVX-512F is present (module doc). The sign bit flipped (an integer xor:
        // the floating-point one needs AVX-512DQ).
        Self(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        })
    }
}

impl Lanes for Avx512 {
    const N: usize = 8;
    type Array = [f64; 8];
    type Bits = Avx512Bits;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        let a: [f64; 8] = std::array::from_fn(f);
        // SAFETY: `[f64; 8]` and `__m512d` are the same 64 bytes of plain data.
        Self(unsafe { std::mem::transmute::<[f64; 8], __m512d>(a) })
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        // SAFETY: as in `from_fn`.
        unsafe { std::mem::transmute::<__m512d, [f64; 8]>(self.0) }
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        let a: &[f64; 8] = s.first_chunk().expect("8 values");
        // SAFETY: AVX-512F is present (module doc); `a` holds the 64 bytes read.
        Self(unsafe { _mm512_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        let a: &mut [f64; 8] = s.first_chunk_mut().expect("room for 8 values");
        // SAFETY: AVX-512F is present (module doc); `a` holds the 64 bytes written.
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn below_mask(self, bound: Self) -> u32 {
        // SAFETY: AVX-512F is present (module doc). Ordered less-than: false for NaN.
        u32::from(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, bound.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_abs_pd(self.0) })
    }
    #[inline(always)]
    fn from_bits(b: Avx512Bits) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_castsi512_pd(b.0) })
    }
    #[inline(always)]
    fn with_lane(self, l: usize, x: f64) -> Self {
        // SAFETY: AVX-512F is present (module doc). One masked move: no round trip through
        // memory, whose reload would wait for the stores of single lanes.
        Self(unsafe { _mm512_mask_mov_pd(self.0, 1 << l, _mm512_set1_pd(x)) })
    }
    #[inline(always)]
    fn gather_pair_low8(table: &[f64; 257], b: Avx512Bits) -> (Self, Self) {
        // SAFETY: AVX-512F is present (module doc); the indices are masked to 0..=255, so the
        // two gathers read table[0..=256], inside the table.
        unsafe {
            let i = _mm512_and_si512(b.0, _mm512_set1_epi64(0xff));
            let p = table.as_ptr();
            (
                Self(_mm512_i64gather_pd::<8>(i, p)),
                Self(_mm512_i64gather_pd::<8>(i, p.add(1))),
            )
        }
    }
}

impl Bits for Avx512Bits {
    type Array = [u64; 8];

    #[inline(always)]
    fn splat(x: u64) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_set1_epi64(x as i64) })
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self {
        let a: [u64; 8] = std::array::from_fn(f);
        // SAFETY: `[u64; 8]` and `__m512i` are the same 64 bytes of plain data.
        Self(unsafe { std::mem::transmute::<[u64; 8], __m512i>(a) })
    }
    #[inline(always)]
    fn to_array(self) -> [u64; 8] {
        // SAFETY: as in `from_fn`.
        unsafe { std::mem::transmute::<__m512i, [u64; 8]>(self.0) }
    }
    #[inline(always)]
    fn wrapping_add(self, o: Self) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_add_epi64(self.0, o.0) })
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_xor_si512(self.0, o.0) })
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_or_si512(self.0, o.0) })
    }
    #[inline(always)]
    fn shl<const K: i32>(self) -> Self {
        // SAFETY: AVX-512F is present (module doc). The count in a register (the immediate form
        // takes a u32 constant); LLVM folds it into an immediate shift.
        Self(unsafe { _mm512_sll_epi64(self.0, _mm_cvtsi32_si128(K)) })
    }
    #[inline(always)]
    fn shr<const K: i32>(self) -> Self {
        // SAFETY: as in `shl`.
        Self(unsafe { _mm512_srl_epi64(self.0, _mm_cvtsi32_si128(K)) })
    }
    #[inline(always)]
    fn rotl<const K: i32>(self) -> Self {
        // SAFETY: AVX-512F is present (module doc).
        Self(unsafe { _mm512_rol_epi64::<K>(self.0) })
    }
    #[inline(always)]
    fn with_lane(self, l: usize, x: u64) -> Self {
        // SAFETY: AVX-512F is present (module doc); as `Avx512::with_lane`.
        Self(unsafe { _mm512_mask_set1_epi64(self.0, 1 << l, x as i64) })
    }
}
