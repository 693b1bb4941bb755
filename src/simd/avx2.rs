//! AVX2 vectors: eight `f64` lanes in two 256-bit registers, used only through
//! [`super::dispatch`] on [`super::SimdPath::Avx2`].
//!
//! SAFETY (every `unsafe` block here): these functions are `#[inline(always)]` and are only
//! reached from the code `super::dispatch` runs inside `super::run_avx2` (or `run_avx512`), a
//! function compiled with AVX2 that `dispatch` calls only after the CPU was found to have it
//! (`is_x86_feature_detected!`). So the instructions exist wherever they execute, and inlined
//! into that function they are compiled with its features. The loads and stores go through
//! `&[f64; 8]` / `&mut [f64; 8]`, valid for their whole width.
//!
//! Every operation is the IEEE operation `f64` makes (no fused multiply–add), so each lane
//! equals the scalar result bit for bit; `min` and `max` follow [`super::F64x8`]'s NaN rules.

use super::Real;
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Eight `f64` lanes in two AVX2 registers (lanes 0–3, 4–7).
#[derive(Clone, Copy)]
pub(crate) struct F64x4x2(__m256d, __m256d);

/// A lane mask of [`F64x4x2`]: all bits set in a true lane, clear in a false one (as the
/// comparisons produce it, so selects need no conversion).
#[derive(Clone, Copy)]
pub(crate) struct M64x4x2(__m256d, __m256d);

impl F64x4x2 {
    #[inline(always)]
    pub(crate) fn load(a: &[f64; 8]) -> F64x4x2 {
        unsafe {
            F64x4x2(
                _mm256_loadu_pd(a.as_ptr()),
                _mm256_loadu_pd(a.as_ptr().add(4)),
            )
        }
    }
    #[inline(always)]
    pub(crate) fn store(self, a: &mut [f64; 8]) {
        unsafe {
            _mm256_storeu_pd(a.as_mut_ptr(), self.0);
            _mm256_storeu_pd(a.as_mut_ptr().add(4), self.1);
        }
    }
}

impl M64x4x2 {
    /// The mask as eight bits (lane `l` in bit `l`).
    #[inline(always)]
    pub(crate) fn bits(self) -> u8 {
        unsafe { (_mm256_movemask_pd(self.0) | (_mm256_movemask_pd(self.1) << 4)) as u8 }
    }
}

macro_rules! binary {
    ($ty:ident, $tr:ident, $f:ident, $op:ident) => {
        impl $tr for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $f(self, o: $ty) -> $ty {
                unsafe { $ty($op(self.0, o.0), $op(self.1, o.1)) }
            }
        }
    };
}
binary!(F64x4x2, Add, add, _mm256_add_pd);
binary!(F64x4x2, Sub, sub, _mm256_sub_pd);
binary!(F64x4x2, Mul, mul, _mm256_mul_pd);
binary!(F64x4x2, Div, div, _mm256_div_pd);
binary!(M64x4x2, BitAnd, bitand, _mm256_and_pd);
binary!(M64x4x2, BitOr, bitor, _mm256_or_pd);

impl Not for M64x4x2 {
    type Output = M64x4x2;
    #[inline(always)]
    fn not(self) -> M64x4x2 {
        unsafe {
            let ones = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
            M64x4x2(_mm256_xor_pd(self.0, ones), _mm256_xor_pd(self.1, ones))
        }
    }
}

impl Neg for F64x4x2 {
    type Output = F64x4x2;
    #[inline(always)]
    fn neg(self) -> F64x4x2 {
        // Flip the sign bit, as `-x` does for an `f64`.
        unsafe {
            let sign = _mm256_set1_pd(-0.0);
            F64x4x2(_mm256_xor_pd(self.0, sign), _mm256_xor_pd(self.1, sign))
        }
    }
}

macro_rules! cmp {
    ($f:ident, $imm:ident) => {
        #[inline(always)]
        fn $f(self, o: F64x4x2) -> M64x4x2 {
            unsafe {
                M64x4x2(
                    _mm256_cmp_pd::<$imm>(self.0, o.0),
                    _mm256_cmp_pd::<$imm>(self.1, o.1),
                )
            }
        }
    };
}

impl Real for F64x4x2 {
    type Mask = M64x4x2;
    #[inline(always)]
    fn splat(x: f64) -> F64x4x2 {
        unsafe {
            let v = _mm256_set1_pd(x);
            F64x4x2(v, v)
        }
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4x2 {
        unsafe { F64x4x2(_mm256_sqrt_pd(self.0), _mm256_sqrt_pd(self.1)) }
    }
    #[inline(always)]
    fn abs(self) -> F64x4x2 {
        // Clear the sign bit, as `f64::abs` does.
        unsafe {
            let sign = _mm256_set1_pd(-0.0);
            F64x4x2(
                _mm256_andnot_pd(sign, self.0),
                _mm256_andnot_pd(sign, self.1),
            )
        }
    }
    cmp!(gt, _CMP_GT_OQ);
    cmp!(le, _CMP_LE_OQ);
    cmp!(ge, _CMP_GE_OQ);
    cmp!(lt, _CMP_LT_OQ);
    cmp!(eq, _CMP_EQ_OQ);
    cmp!(ne, _CMP_NEQ_UQ);
    #[inline(always)]
    fn is_nan(self) -> M64x4x2 {
        self.ne(self)
    }
    #[inline(always)]
    fn min(self, o: F64x4x2) -> F64x4x2 {
        // `minpd` returns its second operand when either is NaN: with `(o, self)` that is
        // `self` when `o` is NaN, and the blend gives `o` when `self` is NaN.
        unsafe {
            let half = |a: __m256d, b: __m256d| {
                let m = _mm256_min_pd(b, a);
                let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(a, a);
                _mm256_blendv_pd(m, b, nan)
            };
            F64x4x2(half(self.0, o.0), half(self.1, o.1))
        }
    }
    #[inline(always)]
    fn select(m: M64x4x2, a: F64x4x2, b: F64x4x2) -> F64x4x2 {
        // `blendv` takes the second operand where the mask lane's sign bit is set.
        unsafe {
            F64x4x2(
                _mm256_blendv_pd(b.0, a.0, m.0),
                _mm256_blendv_pd(b.1, a.1, m.1),
            )
        }
    }
    #[inline(always)]
    fn max(self, o: F64x4x2) -> F64x4x2 {
        unsafe { F64x4x2(_mm256_max_pd(self.0, o.0), _mm256_max_pd(self.1, o.1)) }
    }
}
