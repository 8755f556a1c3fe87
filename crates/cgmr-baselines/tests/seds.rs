//! SEDS on synthetic data: the constraints hold on the result, rollouts converge.

mod common;

use cgmr_baselines::{BaselineError, Initialisation, Objective, SedsConfig};
use cgmr_core::{RolloutConfig, VectorField, rollout};
use cgmr_gmm::{GaussianMixture, Gmr};
use common::{
    curved_demos, em_mixture, joint_data, max_eigenvalue_2x2_sum, random_starts, target_and_scales,
};

fn assert_constraints(gmr: &Gmr, target: &[f64]) {
    for k in 0..gmr.n_components() {
        let a = gmr.slope(k);
        let eig = max_eigenvalue_2x2_sum(a);
        assert!(
            eig < 0.0,
            "component {k}: max eigenvalue of A + A^T = {eig}"
        );
        let b = gmr.offset(k);
        for i in 0..2 {
            let ax = a[i * 2] * target[0] + a[i * 2 + 1] * target[1];
            let scale = 1.0 + b[i].abs() + ax.abs();
            assert!(
                (b[i] + ax).abs() <= 1e-9 * scale,
                "component {k}: b != -A x*"
            );
        }
        // The joint covariance is positive definite: all leading minors via Cholesky.
        let c = gmr.mixture().covariance(k);
        let mut l = [0.0; 16];
        for i in 0..4 {
            for j in 0..=i {
                let s = c[i * 4 + j] - (0..j).map(|p| l[i * 4 + p] * l[j * 4 + p]).sum::<f64>();
                if i == j {
                    assert!(s > 0.0, "component {k}: covariance not positive definite");
                    l[i * 4 + i] = s.sqrt();
                } else {
                    l[i * 4 + j] = s / l[j * 4 + j];
                }
            }
        }
    }
}

fn learn_and_check(objective: Objective, target: [f64; 2]) {
    let demos = curved_demos(target);
    let initial = em_mixture(&demos, 4);
    let config = SedsConfig::builder().objective(objective).build().unwrap();
    let (model, report) = config.learn(&demos, &initial).unwrap();
    assert_constraints(model.gmr(), model.target());
    assert!(report.max_eigenvalue < 0.0);
    assert!(report.final_value <= report.initial_value, "{report:?}");
    assert!(report.final_value.is_finite());
    assert_eq!(model.verify_constraints().unwrap(), report.max_eigenvalue);
    for (i, t) in model.target().iter().enumerate() {
        assert!((t - target[i]).abs() < 0.3, "target {:?}", model.target());
    }
    let config = RolloutConfig::builder().max_time(60.0).build().unwrap();
    for start in random_starts(20, target, 30.0, 5) {
        let trajectory = rollout(&model, &start, model.target(), &config).unwrap();
        assert!(
            trajectory.converged(),
            "{objective:?} from {start:?}: ended at {:?}",
            trajectory.last()
        );
    }
    // Finite far away, where every density underflows.
    let mut out = [0.0; 2];
    let mut scratch = model.scratch();
    model.velocity(&[1e6, -1e6], &mut out, &mut scratch);
    assert!(out.iter().all(|v| v.is_finite()));
}

#[test]
fn likelihood_objective_meets_the_constraints_and_converges() {
    learn_and_check(Objective::Likelihood, [0.0, 0.0]);
}

#[test]
fn mse_objective_meets_the_constraints_and_converges() {
    learn_and_check(Objective::Mse, [0.0, 0.0]);
}

#[test]
fn a_target_away_from_the_origin_is_the_equilibrium() {
    learn_and_check(Objective::Likelihood, [-25.0, 25.0]);
}

#[test]
fn zero_iterations_keep_the_feasible_em_mixture() {
    let demos = curved_demos([0.0, 0.0]);
    let initial = em_mixture(&demos, 3);
    for initialisation in [Initialisation::Original, Initialisation::Projected] {
        let config = SedsConfig::builder()
            .max_iter(0)
            .initialisation(initialisation)
            .build()
            .unwrap();
        let (model, report) = config.learn(&demos, &initial).unwrap();
        assert_eq!(report.iterations, 0);
        assert_eq!(report.final_value, report.initial_value);
        assert_constraints(model.gmr(), model.target());
    }
}

/// The original's `initialize_SEDS`: EM's covariances reduced to their diagonals, the cross
/// block to `-|diag|`, so each slope is `-diag(|Sigma_vx ii| / Sigma_xx ii)`; priors and
/// position means are EM's.
#[test]
fn the_original_initialisation_deforms_the_em_covariances() {
    let target = [2.0, -1.0];
    let demos = curved_demos(target);
    let initial = em_mixture(&demos, 3);
    let config = SedsConfig::builder().max_iter(0).build().unwrap();
    let (model, _) = config.learn(&demos, &initial).unwrap();
    let gmr = model.gmr();
    assert_eq!(gmr.n_components(), 3);
    for k in 0..3 {
        let (em, seds) = (initial.covariance(k), gmr.mixture().covariance(k));
        let a = gmr.slope(k);
        for i in 0..2 {
            let expected = -em[(2 + i) * 4 + i].abs() / em[i * 4 + i];
            // The slope is recomputed from the mixture (a Cholesky solve of a diagonal
            // block): a few ulps relative to its size.
            assert!(
                (a[i * 2 + i] - expected).abs() <= 1e-9 * expected.abs().max(1e-12),
                "component {k}: A_{i}{i} = {} vs {expected}",
                a[i * 2 + i]
            );
            // The target's distance scale relative to the floor of the scaled factors.
            assert!((seds[i * 4 + i] - em[i * 4 + i]).abs() <= 1e-9 * em[i * 4 + i]);
        }
        assert!(
            a[1].abs() < 1e-12 && a[2].abs() < 1e-12,
            "off-diagonal slope {a:?}"
        );
        assert!(
            seds[1].abs() < 1e-9 * seds[0],
            "Sigma_xx is diagonal: {seds:?}"
        );
        for i in 0..2 {
            let em_mean = initial.mean(k)[i];
            assert!((gmr.input_mean(k)[i] - em_mean).abs() < 1e-9 * (1.0 + em_mean.abs()));
        }
        assert!((gmr.mixture().weights()[k] - initial.weights()[k]).abs() < 1e-12);
    }
}

/// A slow inward spiral: the data's own slope has the symmetric part `-0.3 I` 1/s, about
/// `-0.4 I / T` (T the time scale, RMS distance over RMS speed). The original formulation
/// reaches it (`A + A^T < 0` only); the former default margin `eps = 0.3` forced
/// `A + A^T <= -0.6 / T`, which the data do not support.
#[test]
fn the_default_imposes_no_margin() {
    let demos: Vec<cgmr_data::Demonstration> = (0..3)
        .map(|i| {
            let times: Vec<f64> = (0..250).map(|j| j as f64 * 0.06).collect();
            let positions = times
                .iter()
                .flat_map(|t| {
                    let r = (10.0 + i as f64) * (-0.3 * t).exp();
                    let phase = 1.5 * t + 0.3 * i as f64;
                    [r * phase.cos(), r * phase.sin()]
                })
                .collect();
            cgmr_data::Demonstration::from_positions(times, positions, 2).unwrap()
        })
        .collect();
    let initial = em_mixture(&demos, 2);
    let (_, cx, cv) = target_and_scales(&demos);
    let time_scale = cx / cv;
    for objective in [Objective::Likelihood, Objective::Mse] {
        let faithful = SedsConfig::builder().objective(objective).build().unwrap();
        let (_, report) = faithful.learn(&demos, &initial).unwrap();
        assert!(
            report.max_eigenvalue * time_scale > -0.55,
            "{objective:?}: max eigenvalue of A + A^T {} / s, T = {time_scale} s",
            report.max_eigenvalue
        );
        let margin = faithful.to_builder().stability_margin(0.3).build().unwrap();
        let (_, report) = margin.learn(&demos, &initial).unwrap();
        // The margin holds exactly in these scales, up to the rounding of the recomputed
        // slopes (relative 1e-9 at most, see `verify_constraints`).
        assert!(
            report.max_eigenvalue * time_scale <= -0.6 * (1.0 - 1e-9),
            "{report:?}"
        );
    }
}

/// The objectives are the original's: the mean negative log-likelihood of `(x, xdot)` and
/// half the mean squared velocity error, nothing added (both in scaled units).
#[test]
fn objectives_are_the_originals() {
    let demos = curved_demos([1.0, 3.0]);
    let initial = em_mixture(&demos, 3);
    let data = joint_data(&demos);
    let n = data.len() / 4;
    let (_, cx, cv) = target_and_scales(&demos);
    for objective in [Objective::Likelihood, Objective::Mse] {
        let config = SedsConfig::builder()
            .objective(objective)
            .max_iter(0)
            .build()
            .unwrap();
        let (model, report) = config.learn(&demos, &initial).unwrap();
        let expected = match objective {
            // Scaled densities: p_scaled = p_data cx^m cv^m.
            Objective::Likelihood => {
                -model.gmr().mixture().mean_log_likelihood(&data).unwrap() - 2.0 * (cx * cv).ln()
            }
            _ => {
                let mut scratch = model.scratch();
                let mut f = [0.0; 2];
                let total: f64 = data
                    .chunks_exact(4)
                    .map(|r| {
                        model.velocity(&r[..2], &mut f, &mut scratch);
                        (f[0] - r[2]).powi(2) + (f[1] - r[3]).powi(2)
                    })
                    .sum();
                0.5 * total / (n as f64 * cv * cv)
            }
        };
        // Means of ~300 terms of order 1-10, evaluated by two different routes.
        assert!(
            (report.initial_value - expected).abs() < 1e-9 * expected.abs().max(1.0),
            "{objective:?}: {} vs {expected}",
            report.initial_value
        );
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let demos = curved_demos([0.0, 0.0]);
    let initial = em_mixture(&demos, 2);
    let config = SedsConfig::builder().build().unwrap();
    assert!(matches!(
        config.learn(&[], &initial),
        Err(BaselineError::NoDemonstrations)
    ));
    let wrong =
        GaussianMixture::new(2, vec![1.0], vec![0.0, 0.0], vec![1.0, 0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        config.learn(&demos, &wrong),
        Err(BaselineError::DimensionMismatch {
            expected: 4,
            actual: 2,
            ..
        })
    ));
    let one_d =
        cgmr_data::Demonstration::from_positions(vec![0.0, 1.0], vec![1.0, 0.0], 1).unwrap();
    let mut mixed = demos.clone();
    mixed.push(one_d);
    assert!(matches!(
        config.learn(&mixed, &initial),
        Err(BaselineError::DemonstrationDimension { index: 3, .. })
    ));
    let still = cgmr_data::Demonstration::from_positions(vec![0.0, 1.0], vec![0.0; 4], 2).unwrap();
    assert!(matches!(
        config.learn(&[still], &initial),
        Err(BaselineError::DegenerateData { .. })
    ));
}
