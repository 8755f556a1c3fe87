//! EM and model selection on data generated from known mixtures.

mod common;

use cgmr_gmm::{Criterion, EmConfig, GaussianMixture, Init, SelectionConfig, select_components};
use common::{four_in_4d, match_components, three_in_2d};

fn assert_recovers(truth: &common::Truth, n: usize, seed: u64, mean_tol: f64) {
    let data = truth.sample(n, seed);
    let config = EmConfig::builder(truth.weights.len())
        .seed(seed)
        .build()
        .unwrap();
    let (model, report) = config.fit(truth.dim, &data).unwrap();
    assert!(report.converged, "{report:?}");
    let d = truth.dim;
    let perm =
        match_components(model.means(), &truth.means, d).expect("one fitted mean per true one");
    for (fitted, &t) in perm.iter().enumerate() {
        // Component counts are exact in `sample`, so weights match up to the points that
        // overlapping tails exchange.
        let w = model.weights()[fitted];
        assert!(
            (w - truth.weights[t]).abs() < 0.01,
            "weight {w} vs {}",
            truth.weights[t]
        );
        for i in 0..d {
            let m = model.mean(fitted)[i];
            let expected = truth.means[t * d + i];
            // Standard error of a mean of ~n w samples with unit-scale variance is ~0.03.
            assert!((m - expected).abs() < mean_tol, "mean {m} vs {expected}");
        }
        for i in 0..d * d {
            let c = model.covariance(fitted)[i];
            let expected = truth.covariances[t * d * d + i];
            assert!(
                (c - expected).abs() < 0.25 * (1.0 + expected.abs()),
                "cov {c} vs {expected}"
            );
        }
    }
}

#[test]
fn recovers_weights_and_means_in_2d() {
    assert_recovers(&three_in_2d(), 4000, 1, 0.12);
}

#[test]
fn recovers_weights_and_means_in_4d() {
    assert_recovers(&four_in_4d(), 4000, 2, 0.15);
}

#[test]
fn log_likelihood_never_decreases() {
    // With reg_covar = 0 every M-step is an exact maximisation, so EM's lower bound is
    // monotone up to rounding. A tight tol makes the history long.
    for (truth, seed) in [(three_in_2d(), 3), (four_in_4d(), 4)] {
        let data = truth.sample(600, seed);
        for k in 1..=5 {
            let config = EmConfig::builder(k)
                .reg_covar(0.0)
                .tol(1e-10)
                .max_iter(300)
                .seed(seed)
                .build()
                .unwrap();
            let (_, report) = config.fit(truth.dim, &data).unwrap();
            assert!(report.reseeded.is_empty());
            assert!(report.lower_bound_history.len() >= 2);
            for pair in report.lower_bound_history.windows(2) {
                let slack = 1e-12 * pair[0].abs().max(1.0);
                assert!(
                    pair[1] >= pair[0] - slack,
                    "K = {k}: {} after {}",
                    pair[1],
                    pair[0]
                );
            }
            // The closing E-step sees the parameters after one more M-step.
            let last = *report.lower_bound_history.last().unwrap();
            assert!(report.mean_log_likelihood >= last - 1e-12 * last.abs().max(1.0));
        }
    }
}

#[test]
fn report_matches_the_returned_model() {
    let truth = three_in_2d();
    let data = truth.sample(500, 5);
    let (model, report) = EmConfig::builder(3).build().unwrap().fit(2, &data).unwrap();
    let ll = model.mean_log_likelihood(&data).unwrap();
    assert!((ll - report.mean_log_likelihood).abs() <= 1e-10 * ll.abs());
    assert_eq!(report.iterations, report.lower_bound_history.len());
    assert_eq!(
        report.lower_bound,
        *report.lower_bound_history.last().unwrap()
    );
}

#[test]
fn fits_are_deterministic_and_restarts_only_help() {
    let truth = four_in_4d();
    let data = truth.sample(400, 6);
    let one = EmConfig::builder(6).seed(9).build().unwrap();
    let (a, ra) = one.fit(4, &data).unwrap();
    let (b, rb) = one.fit(4, &data).unwrap();
    assert_eq!(a, b);
    assert_eq!(ra, rb);
    let five = one.to_builder().n_init(5).build().unwrap();
    let (_, r5) = five.fit(4, &data).unwrap();
    // Restart 0 of the five is the single run, and the best lower bound wins.
    assert!(r5.lower_bound >= ra.lower_bound);
    assert!(r5.best_init < 5);
}

#[test]
fn bic_picks_the_true_number_of_components() {
    for (truth, seed) in [(three_in_2d(), 7), (four_in_4d(), 8)] {
        let data = truth.sample(600, seed);
        let template = EmConfig::builder(1).seed(seed).n_init(2).build().unwrap();
        let selection =
            select_components(1..=7, &template, truth.dim, &data, Criterion::Bic).unwrap();
        assert_eq!(
            selection.best_n_components,
            truth.weights.len(),
            "{:?}",
            selection.scores
        );
        assert_eq!(selection.scores.len(), 7);
        let ks: Vec<usize> = selection.scores.iter().map(|s| s.n_components).collect();
        assert_eq!(ks, (1..=7).collect::<Vec<_>>());
        // The chosen model is the one scored.
        let ll = selection.best_model.mean_log_likelihood(&data).unwrap();
        assert!((ll - selection.best_score.mean_log_likelihood).abs() <= 1e-10 * ll.abs());
        let best_bic = selection.best_score.bic;
        assert!(selection.scores.iter().all(|s| s.bic >= best_bic));
    }
}

#[test]
fn aic_never_picks_fewer_components_than_bic() {
    // ln n > 2 for n > 7, so BIC penalises each parameter more than AIC.
    let truth = three_in_2d();
    let data = truth.sample(300, 10);
    let template = EmConfig::builder(1).seed(1).build().unwrap();
    let bic = select_components(1..=6, &template, 2, &data, Criterion::Bic).unwrap();
    let aic = select_components(1..=6, &template, 2, &data, Criterion::Aic).unwrap();
    for (b, a) in bic.scores.iter().zip(&aic.scores) {
        assert_eq!(
            b.mean_log_likelihood, a.mean_log_likelihood,
            "same fits, same seed"
        );
    }
    assert!(aic.best_n_components >= bic.best_n_components);
}

#[test]
fn time_segments_follow_demonstrations() {
    // Three demonstrations moving along x from 0 to 30 in different numbers of steps:
    // time segment k of every demonstration covers the same stretch of the path.
    let lengths = vec![60, 75, 90];
    let mut data = Vec::new();
    for (demo, &length) in lengths.iter().enumerate() {
        for t in 0..length {
            let s = t as f64 / (length - 1) as f64;
            data.extend_from_slice(&[30.0 * s, 0.3 * demo as f64 + (9.0 * s).sin()]);
        }
    }
    let config = EmConfig::builder(3)
        .init(Init::TimeSegments {
            lengths: lengths.clone(),
        })
        .build()
        .unwrap();
    let (model, report) = config.fit(2, &data).unwrap();
    assert_eq!(report.best_init, 0);
    let mut xs: Vec<f64> = (0..3).map(|k| model.mean(k)[0]).collect();
    let sorted = {
        let mut s = xs.clone();
        s.sort_by(f64::total_cmp);
        s
    };
    assert_eq!(xs, sorted, "components stay in time order");
    xs.iter_mut().for_each(|x| *x /= 30.0);
    assert!(
        xs[0] < 0.3 && xs[1] > 0.35 && xs[1] < 0.65 && xs[2] > 0.7,
        "{xs:?}"
    );
    // Deterministic: n_init and seed do not matter.
    let again = config
        .to_builder()
        .n_init(4)
        .seed(99)
        .build()
        .unwrap()
        .fit(2, &data)
        .unwrap();
    assert_eq!(again.0, model);
}

#[test]
fn a_fitted_model_round_trips_through_a_file() {
    let truth = three_in_2d();
    let data = truth.sample(300, 11);
    let (model, _) = EmConfig::builder(3).build().unwrap().fit(2, &data).unwrap();
    let dir = std::env::temp_dir().join(format!("cgmr-gmm-em-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.cgmr");
    model.save(&path).unwrap();
    let back = GaussianMixture::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(back, model);
}

#[test]
fn standardised_selection_does_not_depend_on_the_units() {
    // Issue 9: with reg_covar = 1e-6 in data units, data at a scale of 1e-9 look like one
    // blob; standardised, every scale finds the three components.
    let truth = three_in_2d();
    let data = truth.sample(600, 12);
    let scaled = |s: f64| data.iter().map(|v| v * s).collect::<Vec<f64>>();
    let raw = EmConfig::builder(1)
        .scaling(cgmr_gmm::Scaling::None)
        .build()
        .unwrap();
    let tiny = select_components(1..=6, &raw, 2, &scaled(1e-9), Criterion::Bic).unwrap();
    assert_eq!(tiny.best_n_components, 1, "{:?}", tiny.scores);
    let standardised = EmConfig::builder(1).build().unwrap();
    for s in [1e-9, 1.0, 1e6] {
        let selection =
            select_components(1..=6, &standardised, 2, &scaled(s), Criterion::Bic).unwrap();
        assert_eq!(
            selection.best_n_components, 3,
            "scale {s}: {:?}",
            selection.scores
        );
    }
}

#[test]
fn selection_says_when_the_best_k_is_the_largest_tried() {
    let truth = four_in_4d();
    let data = truth.sample(400, 13);
    let em = EmConfig::builder(1).seed(1).build().unwrap();
    let short = select_components(1..=3, &em, 4, &data, Criterion::Bic).unwrap();
    assert_eq!(short.best_n_components, 3);
    assert!(short.best_at_upper_bound());
    assert!(!short.stopped_early);
    let wide = select_components(1..=8, &em, 4, &data, Criterion::Bic).unwrap();
    assert_eq!(wide.best_n_components, 4);
    assert!(!wide.best_at_upper_bound());
}

#[test]
fn early_stopping_stops_once_patience_fits_did_not_improve_on_the_best() {
    let truth = three_in_2d();
    let data = truth.sample(600, 14);
    let em = EmConfig::builder(1).seed(2).build().unwrap();
    let full = select_components(1..=10, &em, 2, &data, Criterion::Bic).unwrap();
    for patience in 1..=3 {
        let config = SelectionConfig::builder()
            .components(1..=10)
            .patience(Some(patience))
            .build()
            .unwrap();
        let early = config.select(&em, 2, &data).unwrap();
        // The fits are the same ones, so the scores are a prefix of the full sweep's.
        assert_eq!(early.scores[..], full.scores[..early.scores.len()]);
        let bic: Vec<f64> = early.scores.iter().map(|s| s.bic).collect();
        if early.stopped_early {
            // It stopped exactly when the last `patience` fits were all worse than (or tied
            // with) the best before them, and not earlier.
            let best_at = bic.len() - patience - 1;
            let best = bic[best_at];
            assert!(bic[best_at + 1..].iter().all(|&b| b >= best), "{bic:?}");
            assert!(bic[..best_at].iter().all(|&b| b > best), "{bic:?}");
            assert!(early.scores.len() < 10);
        } else {
            assert_eq!(early.scores.len(), 10);
        }
        assert_eq!(early.best_n_components, 3);
        // Past the true K = 3 the criterion rises at once: a patience of 1 stops at K = 4.
        if patience == 1 {
            assert!(early.stopped_early && early.scores.len() == 4, "{bic:?}");
        }
    }
    assert!(matches!(
        SelectionConfig::builder().patience(Some(0)).build(),
        Err(cgmr_gmm::GmmError::InvalidConfig {
            parameter: "patience",
            ..
        })
    ));
}

#[test]
fn progress_sees_every_fit_in_order_and_changes_nothing() {
    let data = three_in_2d().sample(300, 5);
    let em = EmConfig::builder(1).seed(1).build().unwrap();
    let config = SelectionConfig::builder()
        .components(1..=6)
        .patience(Some(2))
        .build()
        .unwrap();
    let mut seen = Vec::new();
    let observed = config
        .select_with_progress(&em, 2, &data, &mut |s| seen.push(s.clone()))
        .unwrap();
    assert_eq!(seen, observed.scores);
    let plain = config.select(&em, 2, &data).unwrap();
    assert_eq!(observed.scores, plain.scores);
    assert_eq!(observed.best_model, plain.best_model);
    assert_eq!(observed.stopped_early, plain.stopped_early);
}
