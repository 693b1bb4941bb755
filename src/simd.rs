//! Explicit vector code for the hot loops, on CPUs with AVX-512 (with portable fallbacks):
//! - [`Real`]: the arithmetic of the far-field closed form (`kernel::far_field`'s `lane`),
//!   for one `f64` and, with AVX-512, for eight at once ([`F64x8`]), so that the one copy of
//!   the formula serves the scalar kernel and the batch kernel;
//! - [`compact`]: the indices of the set flags of a pass over the tracers.
//!
//! Why an explicit vector type: the batch kernel runs 1.1–1.15× faster in 512-bit registers
//! than in the 256-bit ones the compiler prefers on this CPU family, but compiling the whole
//! crate for 512-bit vectors (`-C target-feature=-prefer-256-bit`) slows the fast `D_rr`
//! estimator's folds by up to 14%. [`F64x8`] gives the batch kernel its 512-bit registers alone.
//!
//! Every operation is the IEEE operation of the scalar code (no fused multiply–add, no
//! approximate reciprocal), in the same order, so a vector lane equals the scalar result bit
//! for bit wherever the closed form accepts the lane (pinned by the batch-kernel tests).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Sub};

/// Numbers the closed form is written in: `f64`, or a vector of `f64` lanes with a lane mask.
pub(crate) trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The result of a comparison: `bool`, or one bit per lane.
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask>;
    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `self > o` (false when either is NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// The smaller of the two as [`f64::min`] takes it: a NaN operand gives the other.
    fn min(self, o: Self) -> Self;
    /// `self ≤ o` (false when either is NaN).
    fn le(self, o: Self) -> Self::Mask;
    /// `self ≥ o` (false when either is NaN).
    fn ge(self, o: Self) -> Self::Mask;
    /// `self ≠ o` (true when either is NaN).
    fn ne(self, o: Self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The larger of the two. `f64` follows [`f64::max`] (a NaN operand gives the other); a
    /// vector lane gives `o` when either is NaN (`maxpd`). They agree whenever `o` is not NaN,
    /// as in `segment_min_dist_sq_of` (`o = 0`); where `o` may be NaN (the kernel's scale
    /// window, `o = s²`), a NaN input also makes `r_min` NaN and fails the lane whatever this
    /// returns.
    fn max(self, o: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline(always)]
    fn min(self, o: f64) -> f64 {
        f64::min(self, o)
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    fn ge(self, o: f64) -> bool {
        self >= o
    }
    #[inline(always)]
    fn ne(self, o: f64) -> bool {
        self != o
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
pub(crate) use avx512::F64x8;

/// The indices of the nonzero `flags` (0 or 1), ascending, into the front of `out`; returns how
/// many. Entries of `out` after those are overwritten with unspecified indices.
///
/// # Panics
/// If `out` is shorter than `flags`.
#[inline]
pub(crate) fn compact(flags: &[u8], out: &mut [u32]) -> usize {
    assert!(
        out.len() >= flags.len(),
        "compact: `out` shorter than `flags`"
    );
    #[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
    let (n, done) = avx512::compact_blocks(flags, out);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx512f")))]
    let (n, done) = (0, 0);
    compact_tail(&flags[done..], done, n, out)
}

/// [`compact`]'s scalar loop from flag `done` on, with `n` indices already written: an
/// unconditional store and a conditional advance, so no branch to mispredict.
#[inline(always)]
fn compact_tail(flags: &[u8], done: usize, mut n: usize, out: &mut [u32]) -> usize {
    if flags.is_empty() {
        return n;
    }
    let last = out.len() - 1;
    for (i, &f) in flags.iter().enumerate() {
        out[n.min(last)] = (done + i) as u32;
        n += usize::from(f);
    }
    n
}

#[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
mod avx512 {
    //! SAFETY (every `unsafe` block here): this module is compiled only when the build
    //! targets AVX-512F (`cfg(target_feature = "avx512f")`, which `-C target-cpu=native`
    //! sets on such a CPU), so the binary runs only where these instructions exist; the
    //! loads and stores go through `&[f64; 8]` / `&mut [f64; 8]`, valid for 64 bytes.

    use super::Real;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// [`super::compact`] over whole blocks of 16 flags: each block's mask compresses the
    /// block's indices into the next free entries of `out` (one 64-byte store, so 16 entries
    /// are written from `out[n]`, in bounds because `n` never exceeds the block's start).
    /// Returns the count so far and the flags consumed.
    #[inline(always)]
    pub(super) fn compact_blocks(flags: &[u8], out: &mut [u32]) -> (usize, usize) {
        let blocks = flags.len() / 16;
        let mut n = 0usize;
        let mut idx =
            unsafe { _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15) };
        let step = unsafe { _mm512_set1_epi32(16) };
        for b in 0..blocks {
            let f: &[u8; 16] = flags[16 * b..16 * b + 16].try_into().unwrap();
            let dst: &mut [u32; 16] = (&mut out[n..n + 16]).try_into().unwrap();
            unsafe {
                let wide = _mm512_cvtepu8_epi32(_mm_loadu_si128(f.as_ptr().cast()));
                let m = _mm512_test_epi32_mask(wide, wide);
                let packed = _mm512_maskz_compress_epi32(m, idx);
                _mm512_storeu_si512(dst.as_mut_ptr().cast(), packed);
                n += m.count_ones() as usize;
                idx = _mm512_add_epi32(idx, step);
            }
        }
        (n, 16 * blocks)
    }

    /// Eight `f64` lanes in one AVX-512 register.
    #[derive(Clone, Copy)]
    pub(crate) struct F64x8(__m512d);

    impl F64x8 {
        #[inline(always)]
        pub(crate) fn load(a: &[f64; 8]) -> F64x8 {
            F64x8(unsafe { _mm512_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        pub(crate) fn store(self, a: &mut [f64; 8]) {
            unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) }
        }
    }

    macro_rules! binary {
        ($tr:ident, $f:ident, $op:ident) => {
            impl $tr for F64x8 {
                type Output = F64x8;
                #[inline(always)]
                fn $f(self, o: F64x8) -> F64x8 {
                    F64x8(unsafe { $op(self.0, o.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm512_add_pd);
    binary!(Sub, sub, _mm512_sub_pd);
    binary!(Mul, mul, _mm512_mul_pd);
    binary!(Div, div, _mm512_div_pd);

    impl Neg for F64x8 {
        type Output = F64x8;
        #[inline(always)]
        fn neg(self) -> F64x8 {
            // Flip the sign bit, as `-x` does for an `f64`.
            F64x8(unsafe {
                _mm512_castsi512_pd(_mm512_xor_si512(
                    _mm512_castpd_si512(self.0),
                    _mm512_set1_epi64(i64::MIN),
                ))
            })
        }
    }

    impl Real for F64x8 {
        type Mask = __mmask8;
        #[inline(always)]
        fn splat(x: f64) -> F64x8 {
            F64x8(unsafe { _mm512_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> F64x8 {
            F64x8(unsafe { _mm512_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn abs(self) -> F64x8 {
            F64x8(unsafe { _mm512_abs_pd(self.0) })
        }
        #[inline(always)]
        fn gt(self, o: F64x8) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn min(self, o: F64x8) -> F64x8 {
            // `minpd` returns its second operand when either is NaN: with `(o, self)` that is
            // `self` when `o` is NaN, and the select gives `o` when `self` is NaN.
            unsafe {
                let m = _mm512_min_pd(o.0, self.0);
                let nan = _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(self.0, self.0);
                F64x8(_mm512_mask_blend_pd(nan, m, o.0))
            }
        }
        #[inline(always)]
        fn le(self, o: F64x8) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn ge(self, o: F64x8) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn ne(self, o: F64x8) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn select(m: __mmask8, a: F64x8, b: F64x8) -> F64x8 {
            // `mask_blend` takes the second operand where the mask bit is set.
            F64x8(unsafe { _mm512_mask_blend_pd(m, b.0, a.0) })
        }
        #[inline(always)]
        fn max(self, o: F64x8) -> F64x8 {
            F64x8(unsafe { _mm512_max_pd(self.0, o.0) })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector blocks and the scalar tail together give the ascending set indices, for
    /// every length around the block size and flag densities from none to all.
    #[test]
    fn compact_lists_the_set_flags_in_order() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for len in (0..70).chain([255, 256, 257, 1000]) {
            for density in [0u64, 1, 3, 8] {
                let flags: Vec<u8> = (0..len)
                    .map(|_| {
                        state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                        u8::from((state >> 60) < 2 * density)
                    })
                    .collect();
                let want: Vec<u32> = (0..len as u32)
                    .filter(|&i| flags[i as usize] == 1)
                    .collect();
                let mut out = vec![u32::MAX; len];
                let n = compact(&flags, &mut out);
                assert_eq!(&out[..n], &want[..], "len {len}, density {density}");
            }
        }
    }
}
