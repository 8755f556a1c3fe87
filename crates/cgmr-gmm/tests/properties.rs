//! Property tests: responsibilities of random mixtures anywhere in space, and EM on random
//! small data sets (never a panic, never a NaN).

use cgmr_gmm::{EmConfig, GaussianMixture};
use proptest::prelude::*;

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
    // ProptestConfig::default() honours PROPTEST_CASES.
    #![proptest_config(ProptestConfig::default())]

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
    #![proptest_config(ProptestConfig::default())]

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
