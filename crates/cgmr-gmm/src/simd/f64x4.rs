//! Four `f64` lanes as a small trait, so that a latency-bound kernel (one GMR prediction,
//! one controller tick) is written once and compiled to explicit AVX2 + FMA registers, or
//! to plain arrays on any other CPU.
//!
//! The trait has only what those kernels use. `mul_add` is fused in the AVX2 build (one
//! rounding instead of two) and unfused in the portable one, so the two builds may differ
//! in the last bits; both stay within the error bound each kernel documents.

use super::{EXP_COEFFICIENTS, EXP_LEADING, LN2_HI, LN2_LO, LOG2_E, ROUND};

/// Four `f64` lanes.
pub(crate) trait F64x4: Copy {
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// The lanes of `a`.
    fn load(a: &[f64; 4]) -> Self;
    /// Writes the lanes into `a`.
    fn store(self, a: &mut [f64; 4]);
    /// The lanes as an array.
    fn to_array(self) -> [f64; 4];
    /// Lane-wise `self + b`.
    fn add(self, b: Self) -> Self;
    /// Lane-wise `self - b`.
    fn sub(self, b: Self) -> Self;
    /// Lane-wise `self * b`.
    fn mul(self, b: Self) -> Self;
    /// Lane-wise `self * b + c`, fused where the build has FMA.
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// Lane-wise `if self > b { self } else { b }` (a NaN in `self` never wins).
    fn max_of(self, b: Self) -> Self;
    /// Lane-wise `if self < threshold { 0 } else { value }` (a NaN `self` keeps `value`).
    fn zero_below(self, threshold: f64, value: Self) -> Self;
    /// Whether every lane is `< threshold` (a NaN lane is not).
    fn all_below(self, threshold: f64) -> bool;
    /// Lane-wise `2^k` from `t = k + ROUND` (the integer `k` held in the low mantissa
    /// bits), for `-1022 <= k <= 1023`.
    fn pow2_of_rounded(self) -> Self;
}

/// `exp(x)` for `x` in `[cut, 0]` with relative error below `1e-15` (the shared range
/// reduction and degree-11 polynomial of [`super::exp_non_positive`]), exactly 0 for
/// `x < cut` (including `-inf`), NaN for NaN. Needs `cut >= -708`, so that `2^k` stays
/// normal. Written for latency (one point's handful of components, not a long array): the
/// polynomial by Estrin's scheme, with `mul_add`.
#[inline(always)]
pub(crate) fn exp_within_cut<V: F64x4>(x: V, cut: f64) -> V {
    let t = x.mul_add(V::splat(LOG2_E), V::splat(ROUND));
    let k = t.sub(V::splat(ROUND));
    // r = x - k ln 2, |r| <= ln(2) / 2, in two steps so that `k * LN2_HI` is exact.
    let r = x.sub(k.mul(V::splat(LN2_HI))).sub(k.mul(V::splat(LN2_LO)));
    // Estrin's scheme: c_0 + c_1 r + ... + c_11 r^11 as pairs, quads and octets, a
    // dependency chain of four steps instead of Horner's eleven.
    let c = |i: usize| {
        V::splat(if i == 11 {
            EXP_LEADING
        } else {
            EXP_COEFFICIENTS[10 - i]
        })
    };
    let pair = |i: usize| r.mul_add(c(i + 1), c(i));
    let r2 = r.mul(r);
    let r4 = r2.mul(r2);
    let r8 = r4.mul(r4);
    let low = r2.mul_add(pair(2), pair(0));
    let mid = r2.mul_add(pair(6), pair(4));
    let high = r2.mul_add(pair(10), pair(8));
    let p = r8.mul_add(high, r4.mul_add(mid, low));
    x.zero_below(cut, p.mul(t.pow2_of_rounded()))
}

/// The portable build: plain arrays (the compiler maps them to whatever registers the
/// target has).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Portable4([f64; 4]);

impl Portable4 {
    #[inline(always)]
    fn map2(self, b: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let (a, b) = (self.0, b.0);
        Portable4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
    }
}

impl F64x4 for Portable4 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Portable4([v; 4])
    }
    #[inline(always)]
    fn load(a: &[f64; 4]) -> Self {
        Portable4(*a)
    }
    #[inline(always)]
    fn store(self, a: &mut [f64; 4]) {
        *a = self.0;
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        self.0
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        self.map2(b, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        self.map2(b, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        self.map2(b, |a, b| a * b)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        // Unfused: a software FMA would cost far more than the rounding it saves.
        self.mul(b).add(c)
    }
    #[inline(always)]
    fn max_of(self, b: Self) -> Self {
        self.map2(b, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn zero_below(self, threshold: f64, value: Self) -> Self {
        self.map2(value, |a, v| if a < threshold { 0.0 } else { v })
    }
    #[inline(always)]
    fn all_below(self, threshold: f64) -> bool {
        self.0.iter().all(|&a| a < threshold)
    }
    #[inline(always)]
    fn pow2_of_rounded(self) -> Self {
        let f = |t: f64| f64::from_bits(t.to_bits().wrapping_add(1023) << 52);
        let t = self.0;
        Portable4([f(t[0]), f(t[1]), f(t[2]), f(t[3])])
    }
}

/// The AVX2 + FMA build: one 256-bit register. Only constructed inside functions compiled
/// with `#[target_feature(enable = "avx2,fma")]`, which are only called after
/// [`super::Isa::detect`] found both.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Avx2x4(std::arch::x86_64::__m256d);

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Avx2x4, F64x4};
    use std::arch::x86_64::*;

    // SAFETY (every method): these are only reached from `#[target_feature(enable =
    // "avx2,fma")]` functions that run after `Isa::detect` found AVX2 and FMA; the loads and
    // stores go through references to exactly four `f64`.
    impl F64x4 for Avx2x4 {
        #[inline(always)]
        fn splat(v: f64) -> Self {
            Avx2x4(unsafe { _mm256_set1_pd(v) })
        }
        #[inline(always)]
        fn load(a: &[f64; 4]) -> Self {
            Avx2x4(unsafe { _mm256_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f64; 4]) {
            unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            let mut a = [0.0; 4];
            self.store(&mut a);
            a
        }
        #[inline(always)]
        fn add(self, b: Self) -> Self {
            Avx2x4(unsafe { _mm256_add_pd(self.0, b.0) })
        }
        #[inline(always)]
        fn sub(self, b: Self) -> Self {
            Avx2x4(unsafe { _mm256_sub_pd(self.0, b.0) })
        }
        #[inline(always)]
        fn mul(self, b: Self) -> Self {
            Avx2x4(unsafe { _mm256_mul_pd(self.0, b.0) })
        }
        #[inline(always)]
        fn mul_add(self, b: Self, c: Self) -> Self {
            Avx2x4(unsafe { _mm256_fmadd_pd(self.0, b.0, c.0) })
        }
        #[inline(always)]
        fn max_of(self, b: Self) -> Self {
            // MAXPD returns its second operand unless the first is greater: NaN never wins.
            Avx2x4(unsafe { _mm256_max_pd(self.0, b.0) })
        }
        #[inline(always)]
        fn zero_below(self, threshold: f64, value: Self) -> Self {
            unsafe {
                let below = _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, _mm256_set1_pd(threshold));
                Avx2x4(_mm256_andnot_pd(below, value.0))
            }
        }
        #[inline(always)]
        fn all_below(self, threshold: f64) -> bool {
            unsafe {
                let below = _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, _mm256_set1_pd(threshold));
                _mm256_movemask_pd(below) == 0b1111
            }
        }
        #[inline(always)]
        fn pow2_of_rounded(self) -> Self {
            unsafe {
                let bits = _mm256_castpd_si256(self.0);
                let biased = _mm256_add_epi64(bits, _mm256_set1_epi64x(1023));
                Avx2x4(_mm256_castsi256_pd(_mm256_slli_epi64::<52>(biased)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_exp<V: F64x4>(name: &str) {
        let mut worst: f64 = 0.0;
        for i in 0..=100_000 {
            let base = -40.0 * i as f64 / 100_000.0;
            let x = [base, base * 0.5, base * 0.25, -1e-300 * i as f64];
            let got = exp_within_cut(V::load(&x), -40.0).to_array();
            for (g, x) in got.iter().zip(x) {
                worst = worst.max((g - x.exp()).abs() / x.exp());
            }
        }
        assert!(worst < 1e-15, "{name}: worst relative error {worst:e}");
        let edge = [0.0, -40.0, -40.000001, f64::NEG_INFINITY];
        let got = exp_within_cut(V::load(&edge), -40.0).to_array();
        assert_eq!(got[0], 1.0, "{name}");
        assert!(
            (got[1] - (-40f64).exp()).abs() < 1e-15 * (-40f64).exp(),
            "{name}"
        );
        assert_eq!(got[2..], [0.0, 0.0], "{name}");
        let nan = exp_within_cut(V::splat(f64::NAN), -40.0).to_array();
        assert!(nan.iter().all(|v| v.is_nan()), "{name}");
    }

    #[test]
    fn portable_exp_within_cut_is_accurate() {
        check_exp::<Portable4>("portable");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn check_avx2() {
        check_exp::<Avx2x4>("avx2");
        let (a, b) = (
            Avx2x4::load(&[1.0, f64::NAN, -2.0, 3.0]),
            Avx2x4::splat(0.0),
        );
        let max = a.max_of(b).to_array();
        assert_eq!([max[0], max[2], max[3]], [1.0, 0.0, 3.0]);
        assert_eq!(max[1], 0.0, "NaN never wins");
    }

    #[test]
    fn avx2_exp_within_cut_is_accurate() {
        #[cfg(target_arch = "x86_64")]
        if super::super::Isa::detect() != super::super::Isa::Portable {
            // SAFETY: the CPU has AVX2 and FMA.
            unsafe { check_avx2() }
        }
    }
}
