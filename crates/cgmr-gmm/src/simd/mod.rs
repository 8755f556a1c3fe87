//! What the vectorised kernels share: the choice of instruction set made at run time, and
//! a branch-free `exp` that vectorises across lanes.

mod f64x4;

#[cfg(target_arch = "x86_64")]
pub(crate) use f64x4::Avx2x4;
pub(crate) use f64x4::{F64x4, Portable4, exp_within_cut};

/// Which build of the vectorised kernels (E- and M-steps, k-means, GMR) runs: the portable one (the crate's baseline target,
/// SSE2 on x86-64) or the very same code compiled with AVX2 and FMA enabled, chosen at run
/// time. The two perform the same IEEE operations in the same order (no `mul_add` is
/// written anywhere in them, and Rust never contracts `a * b + c` into an FMA on its own),
/// so their results are identical bit for bit; only the width of the SIMD registers the
/// lane arrays are mapped to differs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The baseline target's instructions.
    #[default]
    Portable,
    /// AVX2 and FMA, checked at run time.
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// The widest build this CPU can run.
    pub(crate) fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa::Avx2;
        }
        Isa::Portable
    }
}

// The `exp` kernels' range reduction `x = k ln 2 + r` and polynomial, shared.
pub(crate) const LOG2_E: f64 = std::f64::consts::LOG2_E;
// ln 2 split so that `k * LN2_HI` is exact for |k| < 2^11.
pub(crate) const LN2_HI: f64 = 6.931_471_803_691_238e-1;
pub(crate) const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
// Adding 1.5 * 2^52 rounds to an integer held in the low mantissa bits.
pub(crate) const ROUND: f64 = 6_755_399_441_055_744.0;
// Near-minimax (Chebyshev) polynomial of degree 11 on |r| <= ln(2) / 2: error 3e-18.
pub(crate) const EXP_LEADING: f64 = 2.511_003_760_596_377_8e-8;
pub(crate) const EXP_COEFFICIENTS: [f64; 11] = [
    2.763_263_963_904_103e-7,
    2.755_724_091_857_897e-6,
    2.480_148_548_232_849e-5,
    1.984_126_989_004_711_4e-4,
    1.388_888_895_231_477_5e-3,
    8.333_333_333_319_601e-3,
    4.166_666_666_648_809e-2,
    1.666_666_666_666_668e-1,
    5.000_000_000_000_018e-1,
    1.0,
    1.0,
];

/// Below this [`exp_non_positive`] gives exactly 0.
pub(crate) const EXP_FLUSH_BELOW: f64 = -708.0;

/// `exp(x)` for `x <= 0` (including `-inf`), branch-free so that loops over it vectorise;
/// relative error below `1e-15`. Results below `exp(-708)` (about `3e-308`, the edge of
/// the normal range) are flushed to zero: next to the largest term of a log-sum-exp, which
/// is 1, they are far below rounding.
#[inline(always)]
pub(crate) fn exp_non_positive(x: f64) -> f64 {
    exp_non_positive_lanes([x])[0]
}

/// [`exp_non_positive`] of every lane: the one implementation, each step applied lane by
/// lane, so that `L` lanes run as independent SIMD chains.
// Index loops over the lanes keep every step a plain elementwise map.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(crate) fn exp_non_positive_lanes<const L: usize>(x: [f64; L]) -> [f64; L] {
    let mut shifted = [0.0; L];
    let mut r = [0.0; L];
    for l in 0..L {
        let clamped = if x[l] < EXP_FLUSH_BELOW {
            EXP_FLUSH_BELOW
        } else {
            x[l]
        };
        shifted[l] = clamped * LOG2_E + ROUND;
        let k = shifted[l] - ROUND;
        r[l] = (clamped - k * LN2_HI) - k * LN2_LO; // |r| <= ln(2) / 2
    }
    let mut p = [EXP_LEADING; L];
    for coefficient in EXP_COEFFICIENTS {
        for l in 0..L {
            p[l] = p[l] * r[l] + coefficient;
        }
    }
    let mut out = [0.0; L];
    for l in 0..L {
        // 2^k from the integer in the low bits of `shifted`; k is in [-1022, 0] here.
        let scale = f64::from_bits(shifted[l].to_bits().wrapping_add(1023) << 52);
        out[l] = if x[l] < EXP_FLUSH_BELOW {
            0.0
        } else {
            p[l] * scale
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_std() {
        let mut worst: f64 = 0.0;
        for i in 0..=200_000 {
            let x = -708.0 * i as f64 / 200_000.0;
            let expected = x.exp();
            let got = exp_non_positive(x);
            worst = worst.max((got - expected).abs() / expected);
        }
        assert!(worst < 1e-15, "worst relative error {worst:e}");
        assert_eq!(exp_non_positive(0.0), 1.0);
        assert_eq!(exp_non_positive(-708.5), 0.0);
        assert_eq!(exp_non_positive(f64::NEG_INFINITY), 0.0);
        assert!(exp_non_positive(-1e-300) == 1.0);
    }
}
