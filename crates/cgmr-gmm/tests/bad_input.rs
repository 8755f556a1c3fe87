//! Every bad input to a fit or a selection comes back as its own typed error.

use cgmr_gmm::{Criterion, EmConfig, GmmError, Init, select_components};

fn fit(k: usize, data: &[f64], dim: usize) -> Result<cgmr_gmm::GaussianMixture, GmmError> {
    EmConfig::builder(k).build()?.fit(dim, data).map(|(m, _)| m)
}

fn good_data() -> Vec<f64> {
    (0..40)
        .map(|i| (i as f64 * 0.7).sin() * 5.0 + i as f64 * 0.1)
        .collect()
}

#[test]
fn non_finite_samples_name_their_index() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut data = good_data();
        data[13] = bad;
        assert!(matches!(
            fit(2, &data, 2),
            Err(GmmError::NonFinite {
                what: "data",
                index: 13
            })
        ));
        let template = EmConfig::builder(1).build().unwrap();
        assert!(matches!(
            select_components(1..=3, &template, 2, &data, Criterion::Bic),
            Err(GmmError::NonFinite { index: 13, .. })
        ));
    }
}

#[test]
fn zero_samples_and_zero_dimension() {
    assert!(matches!(fit(1, &[], 2), Err(GmmError::NoSamples)));
    assert!(matches!(
        fit(1, &good_data(), 0),
        Err(GmmError::ZeroDimension)
    ));
}

#[test]
fn fewer_samples_than_components() {
    let data = good_data(); // 20 samples in 2-D
    assert!(matches!(
        fit(21, &data, 2),
        Err(GmmError::TooFewSamples {
            samples: 20,
            components: 21
        })
    ));
    assert!(fit(20, &data, 2).is_ok(), "K = n is allowed");
}

#[test]
fn zero_components() {
    assert!(matches!(
        EmConfig::builder(0).build(),
        Err(GmmError::NoComponents)
    ));
}

#[test]
fn data_length_not_a_multiple_of_the_dimension() {
    let data = good_data();
    assert!(matches!(
        fit(2, &data[..39], 2),
        Err(GmmError::LengthMismatch {
            expected: 38,
            actual: 39,
            ..
        })
    ));
    assert!(matches!(
        fit(2, &data[..40], 3),
        Err(GmmError::LengthMismatch { actual: 40, .. })
    ));
}

#[test]
fn identical_samples_fit_thanks_to_reg_covar() {
    let data: Vec<f64> = std::iter::repeat_n([3.0, -1.0, 0.0], 50)
        .flatten()
        .collect();
    // Standardised, a constant dimension is an error (and every one is constant here).
    assert!(matches!(
        EmConfig::builder(1).build().unwrap().fit(3, &data),
        Err(GmmError::ZeroVariance { dimension: 0 })
    ));
    for k in 1..=4 {
        let config = EmConfig::builder(k)
            .reg_covar(1e-6)
            .scaling(cgmr_gmm::Scaling::None)
            .build()
            .unwrap();
        let (model, report) = config.fit(3, &data).unwrap();
        assert!(report.mean_log_likelihood.is_finite());
        assert!(model.means().iter().all(|m| m.is_finite()));
        // Every covariance is reg_covar * I.
        for c in 0..k {
            let cov = model.covariance(c);
            for i in 0..3 {
                for j in 0..3 {
                    let expected = if i == j { 1e-6 } else { 0.0 };
                    // Deviations from the weighted mean are rounding, O(eps |x|) ~ 1e-15:
                    // their squares are below 1e-28; adding 1e-6 rounds by eps * 1e-6.
                    let tol = 1e-28 + 2.0 * f64::EPSILON * 1e-6;
                    assert!((cov[i * 3 + j] - expected).abs() <= tol, "{cov:?}");
                }
            }
        }
        assert_eq!(report.reseeded.is_empty(), k == 1);
    }
}

#[test]
fn identical_samples_without_reg_covar_fail_clearly() {
    let data: Vec<f64> = std::iter::repeat_n([3.0, -1.0], 30).flatten().collect();
    let config = EmConfig::builder(2)
        .reg_covar(0.0)
        .scaling(cgmr_gmm::Scaling::None)
        .build()
        .unwrap();
    let err = config.fit(2, &data).unwrap_err();
    assert!(
        matches!(err, GmmError::CollapsedComponent { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("reg_covar"));
}

#[test]
fn samples_on_a_line_without_reg_covar_fail_clearly() {
    // Rank-deficient data: every covariance is singular in 2-D.
    let data: Vec<f64> = (0..30).flat_map(|i| [i as f64, 2.0 * i as f64]).collect();
    let config = EmConfig::builder(1).reg_covar(0.0).build().unwrap();
    assert!(matches!(
        config.fit(2, &data),
        Err(GmmError::CollapsedComponent { component: 0 })
    ));
    // ... and fit with the default regularisation.
    assert!(fit(1, &data, 2).is_ok());
}

#[test]
fn time_segments_that_do_not_match_the_data() {
    let data = good_data();
    let config = EmConfig::builder(2)
        .init(Init::TimeSegments {
            lengths: vec![10, 9],
        })
        .build()
        .unwrap();
    assert!(matches!(
        config.fit(2, &data),
        Err(GmmError::SegmentLengthsMismatch {
            total: 19,
            samples: 20
        })
    ));
    let template = EmConfig::builder(1)
        .init(Init::TimeSegments {
            lengths: vec![10, 10],
        })
        .build()
        .unwrap();
    assert!(matches!(
        select_components(1..=11, &template, 2, &data, Criterion::Bic),
        Err(GmmError::SegmentTooShort { components: 11, .. })
    ));
}

#[test]
fn errors_say_what_is_wrong() {
    let msg = GmmError::TooFewSamples {
        samples: 3,
        components: 5,
    }
    .to_string();
    assert!(msg.contains('3') && msg.contains('5'));
    let msg = GmmError::InvalidConfig {
        parameter: "tol",
        value: -1.0,
    }
    .to_string();
    assert!(msg.contains("tol") && msg.contains("-1"));
}
