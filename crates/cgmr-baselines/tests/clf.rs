//! SEDS-II / CLF-DM on synthetic data: learned energies are positive away from the target,
//! and corrected rollouts descend them to the target.

mod common;

use std::sync::OnceLock;

use cgmr_baselines::{
    BaselineError, ClfConfig, ClfDmField, Correction, DEFAULT_KAPPA0_RELATIVE,
    DEFAULT_RHO0_RELATIVE, Wsaqf,
};
use cgmr_core::{RolloutConfig, VectorField, rollout};
use common::{curved_demos, em_mixture, random_starts, target_and_scales};
use proptest::prelude::*;

/// CLF0 and CLF3 learned with the defaults, with their data-derived corrections.
fn energies() -> &'static [(Wsaqf, Correction); 2] {
    static ENERGIES: OnceLock<[(Wsaqf, Correction); 2]> = OnceLock::new();
    ENERGIES.get_or_init(|| {
        let demos = curved_demos([3.0, -2.0]);
        [0, 3].map(|parts| {
            let config = ClfConfig::builder()
                .asymmetric_parts(parts)
                .build()
                .unwrap();
            let (energy, report) = config.learn(&demos).unwrap();
            assert_eq!(energy.asymmetric_parts(), parts);
            assert!(report.violation_fraction < 0.5, "{report:?}");
            (energy, report.correction)
        })
    })
}

fn magnitude() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(1.0),
        Just(-1.0),
        -100.0..100.0f64,
        (-1e-6..1e-6f64),
        prop_oneof![Just(1e6), Just(-1e6), Just(3e7)],
    ]
}

proptest! {
    #[test]
    fn learned_energies_are_positive_away_from_the_target(
        dx in magnitude(),
        dy in magnitude(),
        which in 0usize..2,
    ) {
        let energy = &energies()[which].0;
        let t = energy.target();
        let x = [t[0] + dx, t[1] + dy];
        let v = energy.value(&x);
        prop_assert!(v.is_finite());
        if dx == 0.0 && dy == 0.0 {
            prop_assert_eq!(v, 0.0);
        } else {
            prop_assert!(v > 0.0, "V({:?}) = {}", x, v);
            // The gradient never vanishes away from the target: x~^T grad V > 0.
            let mut g = [0.0; 2];
            energy.gradient(&x, &mut g);
            prop_assert!(dx * g[0] + dy * g[1] > 0.0);
        }
    }
}

/// The regression the CLF-DM properties correct.
fn gmr() -> &'static cgmr_gmm::Gmr {
    static GMR: OnceLock<cgmr_gmm::Gmr> = OnceLock::new();
    GMR.get_or_init(|| {
        em_mixture(&curved_demos([3.0, -2.0]), 3)
            .regression(2)
            .unwrap()
    })
}

proptest! {
    /// Wherever it is evaluated, the corrected field descends at least at the rate `rho`,
    /// and with the per-step rescaling an Euler step of `dt` decreases `V` or moves along
    /// its level set (the loop removed the component along the gradient).
    #[test]
    fn the_corrected_field_descends_at_rate_rho(
        dx in magnitude(),
        dy in magnitude(),
        which in 0usize..2,
    ) {
        let (energy, correction) = &energies()[which];
        let field = ClfDmField::new(gmr().clone(), energy.clone(), *correction).unwrap();
        let t = energy.target();
        let x = [t[0] + dx, t[1] + dy];
        let mut scratch = field.scratch();
        let mut v = [0.0f64; 2];
        field.velocity(&x, &mut v, &mut scratch);
        prop_assert!(v.iter().all(|a| a.is_finite()), "{:?}", v);
        let mut g = [0.0; 2];
        energy.gradient(&x, &mut g);
        let g_norm = g[0].hypot(g[1]);
        let rho = correction.rho(dx * dx + dy * dy, g_norm);
        let vdot = g[0] * v[0] + g[1] * v[1];
        // Rounding of the dot products, relative to the magnitudes of their terms.
        let scale = g_norm * v[0].hypot(v[1]) + rho;
        prop_assert!(vdot <= -rho + 1e-12 * scale, "Vdot {} rho {}", vdot, rho);

        let dt = 0.002;
        let stepped = field.clone().with_step_rescaling(dt).unwrap();
        stepped.velocity(&x, &mut v, &mut scratch);
        prop_assert!(v.iter().all(|a| a.is_finite()), "{:?}", v);
        let next = [x[0] + dt * v[0], x[1] + dt * v[1]];
        let along = (g[0] * v[0] + g[1] * v[1]).abs();
        prop_assert!(
            energy.value(&next) < energy.value(&x)
                || along <= 1e-9 * g_norm * v[0].hypot(v[1])
                || g_norm == 0.0,
            "V {} -> {}, along {}",
            energy.value(&x),
            energy.value(&next),
            along
        );
    }
}

#[test]
fn corrected_rollouts_descend_the_energy_to_the_target() {
    let target = [3.0, -2.0];
    let demos = curved_demos(target);
    let gmr = em_mixture(&demos, 3).regression(2).unwrap();
    // The defaults: where the GMR stalls the correction moves the state at about rho0, 4% of
    // the demonstrations' RMS speed.
    for (which, (energy, correction)) in energies().iter().enumerate() {
        let field = ClfDmField::new(gmr.clone(), energy.clone(), *correction).unwrap();
        // A fine step tests the continuous-time descent (explicit Euler adds a second-order
        // rise of V per step).
        let config = RolloutConfig::builder()
            .dt(2e-4)
            .max_time(60.0)
            .build()
            .unwrap();
        for start in random_starts(20, target, 30.0, 9) {
            let trajectory = rollout(&field, &start, field.target(), &config).unwrap();
            // CLF3's quartic terms make V large away from the data: descent is certain but
            // can outlast the time cap where the GMR has a spurious attractor. Convergence
            // is asserted for CLF0, descent for both.
            if which == 0 {
                assert!(
                    trajectory.converged(),
                    "from {start:?}: ended at {:?}",
                    trajectory.last()
                );
            }
            let values: Vec<f64> = (0..trajectory.len())
                .map(|i| energy.value(trajectory.position(i)))
                .collect();
            let scale = values[0];
            assert!(values[values.len() - 1] < scale);
            for pair in values.windows(2) {
                // Vdot <= -rho holds in continuous time; an explicit Euler step of 2 ms adds a
                // second-order error, relatively largest where V is quartic (far away).
                let tolerance = 1e-4 * pair[0] + 1e-9 * scale;
                assert!(
                    pair[1] <= pair[0] + tolerance,
                    "V rose from {} to {}",
                    pair[0],
                    pair[1]
                );
            }
        }
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let config = ClfConfig::builder().asymmetric_parts(3).build().unwrap();
    assert!(matches!(
        config.learn(&[]),
        Err(BaselineError::NoDemonstrations)
    ));
    // Three samples cannot determine 24 parameters (3 for P^0, 6 for each of 3 asymmetric
    // parts, 3 priors).
    let short = cgmr_data::Demonstration::from_positions(
        vec![0.0, 1.0, 2.0, 3.0],
        vec![3.0, 3.0, 2.0, 2.0, 1.0, 1.0, 0.0, 0.0],
        2,
    )
    .unwrap();
    let result = config.learn(&[short]);
    assert!(
        matches!(
            result,
            Err(BaselineError::TooFewSamples {
                usable: 3,
                needed: 24
            })
        ),
        "{result:?}"
    );
    let still = cgmr_data::Demonstration::from_positions(vec![0.0, 1.0], vec![1.0; 4], 2).unwrap();
    assert!(matches!(
        config.learn(&[still]),
        Err(BaselineError::DegenerateData { .. })
    ));
    let gmr = em_mixture(&curved_demos([0.0, 0.0]), 2)
        .regression(2)
        .unwrap();
    let energy_1d = Wsaqf::new(vec![0.0], vec![1.0], &[1.0], vec![]).unwrap();
    assert!(matches!(
        ClfDmField::new(gmr, energy_1d, Correction::original()),
        Err(BaselineError::DimensionMismatch { .. })
    ));
    // In m dimensions the eigenvalue floor of a trace-1 matrix must stay below 1 / m.
    let floor = ClfConfig::builder().eigenvalue_floor(0.5).build().unwrap();
    assert!(matches!(
        floor.learn(&curved_demos([0.0, 0.0])),
        Err(BaselineError::InvalidSetting {
            name: "eigenvalue_floor",
            ..
        })
    ));
}

/// The learned energy is in the original's form: every `P^l` learned with a symmetric part
/// of trace 1 and eigenvalues at least `tol` = 0.1, priors summing to 1, then `P^0` divided
/// by `s = sum_l det P^l` and the others by `sqrt(s)`.
#[test]
fn learned_energies_have_the_originals_normalisation() {
    for (energy, _) in energies() {
        let priors = energy.priors();
        // A sum of L + 1 terms of order 1.
        assert!(
            (priors.iter().sum::<f64>() - 1.0).abs() < 1e-14,
            "{priors:?}"
        );
        let trace_sym = |p: &[f64]| p[0] + p[3];
        let det = |p: &[f64]| p[0] * p[3] - p[1] * p[2];
        // Undo the final normalisation: s = 1 / tr sym(P^0).
        let s = 1.0 / trace_sym(energy.matrix(0));
        let originals: Vec<Vec<f64>> = (0..=energy.asymmetric_parts())
            .map(|l| {
                let factor = if l == 0 { s } else { s.sqrt() };
                energy.matrix(l).iter().map(|v| v * factor).collect()
            })
            .collect();
        for p in &originals {
            // Traces and eigenvalues of 2x2 matrices of order 1: rounding of a few ulps.
            assert!((trace_sym(p) - 1.0).abs() < 1e-12, "{p:?}");
            let (a, b, d) = (p[0], 0.5 * (p[1] + p[2]), p[3]);
            let smallest = 0.5 * (a + d) - (0.25 * (a - d) * (a - d) + b * b).sqrt();
            assert!(
                smallest >= 0.1 - 1e-12,
                "eigenvalue {smallest} below the floor"
            );
        }
        let det_sum: f64 = originals.iter().map(|p| det(p)).sum();
        assert!((det_sum - s).abs() < 1e-12 * s, "{det_sum} vs {s}");
    }
}

/// The original's deterministic start gives every asymmetric part the same parameters
/// (`P^l = I`, `mu^l = 0`, equal priors); the objective is symmetric under swapping parts,
/// so any gradient method keeps them equal: CLF3 learned from it has three identical parts.
#[test]
fn clf3_from_the_originals_start_keeps_identical_parts() {
    let energy = &energies()[1].0;
    for l in 2..=3 {
        assert_eq!(energy.matrix(l), energy.matrix(1));
        assert_eq!(energy.centre(l), energy.centre(1));
        assert_eq!(energy.priors()[l], energy.priors()[1]);
    }
    // Random restarts (the original's random start) break the symmetry.
    let config = ClfConfig::builder()
        .asymmetric_parts(3)
        .restarts(3)
        .seed(4)
        .build()
        .unwrap();
    let (restarted, report) = config.learn(&curved_demos([3.0, -2.0])).unwrap();
    assert!(report.violation_fraction < 0.5, "{report:?}");
    assert!(restarted.value(&[10.0, 10.0]) > 0.0);
}

/// Without `rho0` and `kappa0`, the correction is derived from the data: `rho0` 4% of the
/// RMS speed, `kappa0 = 100 / c^2` (`c` the RMS distance to the target); both scale with
/// the data's units.
#[test]
fn the_default_correction_is_derived_from_the_data() {
    let demos = curved_demos([3.0, -2.0]);
    let config = ClfConfig::builder().build().unwrap();
    let (_, report) = config.learn(&demos).unwrap();
    let (_, c, speed) = target_and_scales(&demos);
    // Means of a few hundred terms of one sign: relative rounding ~1e-14.
    let rho0 = report.correction.rho0();
    let kappa0 = report.correction.kappa0();
    assert!((rho0 - DEFAULT_RHO0_RELATIVE * speed).abs() < 1e-12 * rho0);
    assert!((kappa0 - DEFAULT_KAPPA0_RELATIVE / (c * c)).abs() < 1e-12 * kappa0);
    // The same demonstrations in other units (x 1000): rho0 x 1000, kappa0 / 1e6.
    let scaled: Vec<cgmr_data::Demonstration> = demos
        .iter()
        .map(|d| {
            let positions = d.positions().iter().map(|p| 1000.0 * p).collect();
            cgmr_data::Demonstration::from_positions(d.times().to_vec(), positions, 2).unwrap()
        })
        .collect();
    let (_, milli) = config.learn(&scaled).unwrap();
    assert!((milli.correction.rho0() / rho0 - 1000.0).abs() < 1e-9);
    assert!((milli.correction.kappa0() / kappa0 - 1e-6).abs() < 1e-18);
    let explicit = ClfConfig::builder().rho0(1.0).kappa0(0.1).build().unwrap();
    let (_, report) = explicit.learn(&demos).unwrap();
    assert_eq!(report.correction, Correction::original());
}
