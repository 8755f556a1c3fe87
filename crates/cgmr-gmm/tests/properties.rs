//! Property tests: responsibilities of random mixtures anywhere in space, and EM on random
//! small data sets (never a panic, never a NaN).

mod common;

use cgmr_gmm::{Criterion, EmConfig, GaussianMixture, select_components};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// The default configuration, which honours `PROPTEST_CASES`, with failures saved beside
/// this file (`properties.proptest-regressions`, committed) and replayed first.
fn config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

/// Scales from tiny to huge, with exact 1 among them.
fn scale() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(1.0),
        Just(1e-6),
        Just(1e6),
        (-6i32..=6).prop_map(|e| 10f64.powi(e))
    ]
}

/// A random valid mixture: K in 1..=6, d in 1..=4, some weights exactly zero, covariances
/// `s^2 (A A^T + 0.1 I)`, means of magnitude up to `1e3 s`.
fn mixture() -> impl Strategy<Value = GaussianMixture> {
    (1usize..=6, 1usize..=4, scale()).prop_flat_map(|(k, d, s)| {
        (
            prop::collection::vec(prop_oneof![Just(0.0), 0.0..1.0f64], k),
            prop::collection::vec(-1e3..1e3f64, k * d),
            prop::collection::vec(-2.0..2.0f64, k * d * d),
        )
            .prop_map(move |(mut weights, means, a)| {
                let total: f64 = weights.iter().sum();
                if total <= 0.0 {
                    weights[0] = 1.0;
                }
                let total: f64 = weights.iter().sum();
                weights.iter_mut().for_each(|w| *w /= total);
                let means: Vec<f64> = means.iter().map(|m| m * s).collect();
                let mut covariances = Vec::with_capacity(k * d * d);
                for c in 0..k {
                    let a = &a[c * d * d..(c + 1) * d * d];
                    for i in 0..d {
                        for j in 0..d {
                            let v: f64 = (0..d).map(|p| a[i * d + p] * a[j * d + p]).sum();
                            covariances.push(s * s * (v + if i == j { 0.1 } else { 0.0 }));
                        }
                    }
                }
                GaussianMixture::new(d, weights, means, covariances).expect("valid by construction")
            })
    })
}

/// A point for a `d`-dimensional mixture: the origin, far away (1e6 in every coordinate,
/// either sign), or anywhere within 1e3.
fn point(d: usize) -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![
        Just(vec![0.0; d]),
        prop::collection::vec(prop_oneof![Just(1e6), Just(-1e6)], d),
        prop::collection::vec(-1e3..1e3f64, d),
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn responsibilities_are_a_probability_vector(
        (model, x) in mixture().prop_flat_map(|m| { let d = m.dim(); (Just(m), point(d)) })
    ) {
        let mut h = vec![f64::NAN; model.n_components()];
        model.responsibilities(&x, &mut h);
        let sum: f64 = h.iter().sum();
        // K values each rounded once when scaled by 1 / total, then summed: K eps each way.
        let tol = 4.0 * model.n_components() as f64 * f64::EPSILON;
        prop_assert!((sum - 1.0).abs() <= tol, "sum {sum} for {h:?}");
        for (k, v) in h.iter().enumerate() {
            prop_assert!(v.is_finite() && (0.0..=1.0).contains(v), "h[{k}] = {v}");
            if model.weights()[k] == 0.0 {
                prop_assert_eq!(*v, 0.0);
            }
        }
    }

    #[test]
    fn log_density_is_never_nan(
        (model, x) in mixture().prop_flat_map(|m| { let d = m.dim(); (Just(m), point(d)) })
    ) {
        // -inf is allowed where a density underflows past f64's range (a zero weight, or a
        // quadratic form beyond 1e308); NaN never is.
        prop_assert!(!model.log_density(&x).is_nan());
    }
}

/// Sample values with exact zeros, ties and huge/tiny magnitudes.
fn sample_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0..10.0f64,
        1 => Just(0.0),
        1 => Just(1.0),
        1 => prop_oneof![Just(1e-150), Just(-1e-150), Just(1e100), Just(-1e100)],
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn em_never_panics_or_returns_nan(
        (d, n, data, k, reg, seed) in (1usize..=3, 1usize..=30).prop_flat_map(|(d, n)| (
            Just(d),
            Just(n),
            prop::collection::vec(sample_value(), d * n),
            1usize..=n.min(5),
            prop_oneof![Just(0.0), Just(1e-6)],
            any::<u64>(),
        ))
    ) {
        let config = EmConfig::builder(k).reg_covar(reg).seed(seed).build().unwrap();
        if let Ok((model, report)) = config.fit(d, &data) {
            prop_assert_eq!(model.n_components(), k);
            prop_assert!(report.mean_log_likelihood.is_finite());
            prop_assert!(report.lower_bound_history.iter().all(|v| v.is_finite()));
            prop_assert!(report.iterations >= 1 && report.iterations <= 100);
            let sum: f64 = model.weights().iter().sum();
            // K weights each rounded once when normalised, then summed: K eps each way.
            prop_assert!((sum - 1.0).abs() <= 4.0 * k as f64 * f64::EPSILON, "sum {sum}");
            prop_assert!(model.means().iter().chain(model.covariances()).all(|v| v.is_finite()));
        }
        // Every error is a typed `GmmError` by construction; reaching here means no panic.
        let _ = n;
    }
}

/// Raw weights with exact zeros, ties and magnitudes from 1e-12 to 1e12 relative to each
/// other, normalised in floating point as a user (or EM) would: `v_i / sum`.
fn normalised_weights() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(
        prop_oneof![
            4 => 0.0..1.0f64,
            1 => Just(0.0),
            1 => Just(0.5),
            1 => prop_oneof![Just(1e-12), Just(1e12)],
        ],
        1..=15,
    )
    .prop_map(|mut v| {
        if v.iter().all(|w| *w == 0.0) {
            v[0] = 1.0;
        }
        let total: f64 = v.iter().sum();
        v.iter().map(|w| w / total).collect()
    })
}

/// A 1-D mixture with these weights and fixed, distinct components.
fn one_dimensional(weights: Vec<f64>) -> Result<GaussianMixture, cgmr_gmm::GmmError> {
    let k = weights.len();
    let means = (0..k).map(|i| i as f64).collect();
    let covariances = (0..k).map(|i| 1.0 + 0.1 * i as f64).collect();
    GaussianMixture::new(1, weights, means, covariances)
}

proptest! {
    #![proptest_config(config())]

    /// Issue 10 item 5: normalised weights are kept bit for bit, so rebuilding a mixture
    /// from its own parameters and a save/load round trip are exact.
    #[test]
    fn normalised_weights_survive_exactly(weights in normalised_weights()) {
        let model = one_dimensional(weights.clone()).unwrap();
        prop_assert_eq!(model.weights(), &weights[..]);
        let rebuilt = GaussianMixture::from_parameters(model.to_parameters()).unwrap();
        prop_assert_eq!(&rebuilt, &model);
        let loaded = GaussianMixture::from_bytes(&model.to_bytes().unwrap()).unwrap();
        prop_assert_eq!(&loaded, &model);
    }

    /// Weights off by up to 1e-6 (here 0.9e-6, clear of the boundary's rounding) are
    /// renormalised once; the result is then a fixed point.
    #[test]
    fn renormalised_weights_are_a_fixed_point(
        weights in normalised_weights(),
        relative_error in prop_oneof![Just(0.9e-6), Just(-0.9e-6), -0.9e-6..0.9e-6f64],
    ) {
        let off: Vec<f64> = weights.iter().map(|w| w * (1.0 + relative_error)).collect();
        let model = one_dimensional(off).unwrap();
        let sum: f64 = model.weights().iter().sum();
        // Within what normalising in floating point leaves: K eps (see GaussianMixture::new).
        prop_assert!((sum - 1.0).abs() <= model.n_components() as f64 * f64::EPSILON);
        let rebuilt = one_dimensional(model.weights().to_vec()).unwrap();
        prop_assert_eq!(&rebuilt, &model);
    }
}

proptest! {
    #![proptest_config(config())]

    /// Mixtures from EM load back bit for bit, standardised or not.
    #[test]
    fn em_mixtures_round_trip_exactly(
        (d, data, k, seed, standardise) in (1usize..=3, 20usize..=60).prop_flat_map(|(d, n)| (
            Just(d),
            prop::collection::vec(-10.0..10.0f64, d * n),
            1usize..=6,
            any::<u64>(),
            any::<bool>(),
        ))
    ) {
        let config = EmConfig::builder(k).seed(seed).scaling(if standardise { cgmr_gmm::Scaling::PerDimension } else { cgmr_gmm::Scaling::None }).build().unwrap();
        let (model, _) = config.fit(d, &data).unwrap();
        let loaded = GaussianMixture::from_bytes(&model.to_bytes().unwrap()).unwrap();
        prop_assert_eq!(&loaded, &model);
        let rebuilt = GaussianMixture::from_parameters(model.to_parameters()).unwrap();
        prop_assert_eq!(&rebuilt, &model);
    }
}

/// `base` cases at proptest's default of 256, scaled with `PROPTEST_CASES`, for properties
/// that fit many mixtures.
fn scaled_config(base: u32) -> ProptestConfig {
    ProptestConfig {
        cases: cgmr_testkit::cases(base),
        ..config()
    }
}

/// A per-dimension scale from 1e-6 to 1e6 (log-uniform, with the extremes themselves).
fn scale_factor() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(1e-6),
        Just(1e6),
        Just(1.0),
        (-6.0..6.0f64).prop_map(|e| 10f64.powf(e)),
    ]
}

proptest! {
    #![proptest_config(scaled_config(32))]

    /// Issue 9 item 2: with standardisation (the default), fitting data mapped by
    /// `x -> s x + o` (per dimension) gives the same mixture mapped the same way: the same K
    /// by BIC, and parameters that agree to 1e-9 in the data's own units.
    #[test]
    fn standardised_fits_are_scale_free(
        seed in 0u64..1000,
        scales in prop::collection::vec(scale_factor(), 2),
        shifts in prop::collection::vec(-100.0..100.0f64, 2),
    ) {
        let truth = common::three_in_2d();
        let data = truth.sample(240, seed);
        // Offsets of up to 100 spreads: the mapped data keep all but ~7 bits of precision.
        let offsets: Vec<f64> = scales.iter().zip(&shifts).map(|(s, u)| s * u).collect();
        let mapped: Vec<f64> = data
            .chunks_exact(2)
            .flat_map(|x| (0..2).map(|j| scales[j] * x[j] + offsets[j]).collect::<Vec<_>>())
            .collect();
        let em = EmConfig::builder(1).seed(seed).build().unwrap();
        let base = select_components(1..=5, &em, 2, &data, Criterion::Bic).unwrap();
        let other = select_components(1..=5, &em, 2, &mapped, Criterion::Bic).unwrap();
        prop_assert_eq!(base.best_n_components, other.best_n_components);
        let expected = base.best_model.map_affine(&scales, &offsets).unwrap();
        let got = &other.best_model;
        let k = expected.n_components();
        // Weights are scale-free numbers of size <= 1.
        for (a, b) in got.weights().iter().zip(expected.weights()) {
            prop_assert!((a - b).abs() <= 1e-9, "weights {a} vs {b}");
        }
        // In each dimension's own units (divided by s_j), relative to the data's spread
        // there (the base covariance's standard deviation) plus the offset's size.
        for c in 0..k {
            let base_cov = base.best_model.covariance(c);
            for j in 0..2 {
                let spread = base_cov[j * 2 + j].sqrt();
                let size = spread + base.best_model.mean(c)[j].abs() + shifts[j].abs();
                let error = (got.mean(c)[j] - expected.mean(c)[j]).abs() / scales[j];
                prop_assert!(error <= 1e-9 * size, "mean {c},{j}: {error:e} of {size}");
            }
            for i in 0..2 {
                for j in 0..2 {
                    let size = (base_cov[i * 2 + i] * base_cov[j * 2 + j]).sqrt();
                    let error = (got.covariance(c)[i * 2 + j] - expected.covariance(c)[i * 2 + j])
                        .abs()
                        / (scales[i] * scales[j]);
                    prop_assert!(error <= 1e-9 * size, "cov {c},{i}{j}: {error:e} of {size}");
                }
            }
        }
        // The scores differ by the map's log-Jacobian only: the same choice, shifted.
        let shift = 2.0 * 240.0 * scales.iter().map(|s| s.ln()).sum::<f64>();
        for (a, b) in base.scores.iter().zip(&other.scores) {
            // Terms of size |BIC| and |shift| are summed.
            let tol = 1e-9 * (a.bic.abs() + shift.abs());
            prop_assert!((b.bic - (a.bic + shift)).abs() <= tol, "{} vs {}", b.bic, a.bic + shift);
        }
    }
}
