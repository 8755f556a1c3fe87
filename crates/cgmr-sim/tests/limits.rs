//! Issue 11's reproducers for models and rollouts (items 2, 3, 4, 10, 11): settings that
//! used to hang, allocate without bound, give NaN or stall silently are now typed errors
//! or documented outcomes, each within a bounded amount of work.
//!
//! Where the scale-free defaults of learning may turn a rejection into a working model,
//! the test accepts either, but never a hang, a panic or an unbounded allocation.

use cgmr_contraction::GainConfig;
use cgmr_core::{CoreError, Outcome, RolloutConfig, Tolerance};
use cgmr_data::Demonstration;
use cgmr_data::synthetic::SyntheticConfig;
use cgmr_gmm::GaussianMixture;
use cgmr_region::DemonstrationArea;
use cgmr_sim::{Activation, CgmrConfig, CgmrModel, Scales, SimError};

/// Demonstrations of a curved approach to `offset` (about 30 units long, 3 s at 50 Hz),
/// positions scaled by `scale` and times by `time_scale`.
fn demos(scale: f64, time_scale: f64, offset: [f64; 2]) -> Vec<Demonstration> {
    SyntheticConfig::builder()
        .samples(150)
        .dt(0.02 * time_scale)
        .scale(30.0 * scale)
        .target(offset.to_vec())
        .build()
        .unwrap()
        .generate()
        .unwrap()
}

fn learn(demos: &[Demonstration], gain: Option<GainConfig>) -> Result<CgmrModel, SimError> {
    let mut builder = CgmrConfig::builder().components(1..=3);
    if let Some(gain) = gain {
        builder = builder.gain(gain);
    }
    Ok(builder.build()?.learn(demos)?.0)
}

fn reference() -> CgmrModel {
    learn(&demos(1.0, 1.0, [0.0, 0.0]), None).unwrap()
}

/// A one- or two-component model with the given joint means and covariances (2-D).
fn raw_model(
    weights: Vec<f64>,
    means: Vec<f64>,
    covariances: Vec<f64>,
    target: Vec<f64>,
    activation: Activation,
) -> Result<CgmrModel, SimError> {
    let mixture = GaussianMixture::new(4, weights, means, covariances)?;
    let gmr = mixture.regression(2)?;
    let training: Vec<f64> = (0..gmr.n_components())
        .flat_map(|k| gmr.input_mean(k).to_vec())
        .collect();
    let area = DemonstrationArea::from_training(&gmr, &training, 0.1)?;
    let gain = GainConfig::builder(1.0).build()?;
    // No demonstrations: the scales are stated (a 6 s motion sampled at 20 ms in a unit box).
    let scales = Scales::new(6.0, 0.02, 0.01, vec![-1.0; 2], vec![1.0; 2])?;
    CgmrModel::new(gmr, &gain, area, target, activation, scales)
}

fn activation() -> Activation {
    Activation {
        gamma: 10.0,
        t_max: 6.0,
        ball_fraction: 0.15,
        stall_speed: None,
    }
}

fn diagonal(values: [f64; 4]) -> Vec<f64> {
    let mut c = vec![0.0; 16];
    for (i, v) in values.iter().enumerate() {
        c[i * 5] = *v;
    }
    c
}

/// `model` with other activation settings.
fn with_activation(model: &CgmrModel, activation: Activation) -> Result<CgmrModel, SimError> {
    CgmrModel::new(
        model.gmr().clone(),
        model.gains().config(),
        model.area().clone(),
        model.target().to_vec(),
        activation,
        model.scales().clone(),
    )
}

fn is_out_of_range(result: &Result<CgmrModel, SimError>) -> bool {
    matches!(result, Err(SimError::OutOfRange { .. }))
}

/// Item 2: a gain rate of 1e9 used to run a rollout for over 30 s (unbounded sub-steps).
#[test]
fn a_huge_gain_rate_is_refused() {
    let gain = GainConfig::builder(1e9).build().unwrap();
    let result = learn(&demos(1.0, 1.0, [0.0, 0.0]), Some(gain));
    assert!(is_out_of_range(&result), "{result:?}");
    let gain = GainConfig::builder(1e300).build().unwrap();
    let result = learn(&demos(1.0, 1.0, [0.0, 0.0]), Some(gain));
    assert!(result.is_err());
}

/// Item 2: `Sigma_xx = 1e-200` with `Sigma_xy = -1` gave `usize::MAX` sub-steps.
#[test]
fn a_nearly_singular_input_covariance_is_refused() {
    let mut singular = diagonal([1e-200, 1.0, 3e200, 1.0]);
    singular[2] = -1.0;
    singular[8] = -1.0;
    // Alone: its length scale is 1e-100 and the means are astronomically far.
    let alone = raw_model(
        vec![1.0],
        vec![1.0, 0.0, 0.0, 0.0],
        singular.clone(),
        vec![0.0, 0.0],
        activation(),
    );
    assert!(is_out_of_range(&alone), "{alone:?}");
    // Beside a normal component: its slope -1e200 makes the model too stiff.
    let pair = raw_model(
        vec![0.5, 0.5],
        vec![1.0, 0.0, 0.0, 0.0, 5.0, 0.0, -1.0, 0.0],
        [singular, diagonal([1.0, 1.0, 1.0, 1.0])].concat(),
        vec![0.0, 0.0],
        activation(),
    );
    assert!(is_out_of_range(&pair), "{pair:?}");
}

/// Item 2: demonstration times scaled by 1e-12 hung.
#[test]
fn demonstrations_a_trillion_times_faster_are_bounded() {
    let result = learn(&demos(1.0, 1e-12, [0.0, 0.0]), None);
    match result {
        Err(e) => assert!(matches!(e, SimError::OutOfRange { .. }), "{e}"),
        Ok(model) => match model.rollout(&[30.0, 0.0], &RolloutConfig::default()) {
            Ok(r) => assert!(r.trajectory.converged()),
            Err(e) => assert!(
                matches!(e, SimError::Core(CoreError::WorkBudget { .. })),
                "{e}"
            ),
        },
    }
}

/// Item 3: rollouts with `dt = 1e-300`, with demonstration times scaled by 1e6, or with
/// `max_time(1e300)` and `Tolerance::Absolute(1e-300)` tried to allocate 2 GiB.
#[test]
fn rollouts_have_a_work_budget() {
    let model = reference();
    let tiny_dt = RolloutConfig::builder().dt(1e-300).build().unwrap();
    assert!(matches!(
        model.rollout(&[30.0, 0.0], &tiny_dt),
        Err(SimError::Core(CoreError::WorkBudget { .. }))
    ));
    let endless = RolloutConfig::builder()
        .max_time(1e300)
        .tolerance(Tolerance::Absolute(1e-300))
        .build()
        .unwrap();
    assert!(matches!(
        model.rollout(&[30.0, 0.0], &endless),
        Err(SimError::Core(CoreError::WorkBudget { .. }))
    ));
    // A tolerance below the floating-point floor with the certified cap: bounded, and the
    // rollout says how it ended.
    let below_floor = RolloutConfig::builder()
        .tolerance(Tolerance::Absolute(1e-300))
        .build()
        .unwrap();
    let r = model.rollout(&[30.0, 0.0], &below_floor).unwrap();
    assert!(matches!(
        r.trajectory.outcome(),
        Outcome::Stuck | Outcome::TimeCap
    ));
    let slow = learn(&demos(1.0, 1e6, [0.0, 0.0]), None);
    match slow {
        Err(e) => assert!(matches!(e, SimError::OutOfRange { .. }), "{e}"),
        Ok(model) => match model.rollout(&[30.0, 0.0], &RolloutConfig::default()) {
            Ok(r) => assert!(r.trajectory.converged()),
            Err(e) => assert!(
                matches!(e, SimError::Core(CoreError::WorkBudget { .. })),
                "{e}"
            ),
        },
    }
}

/// Item 4: a mean of 1e308 with a valid covariance gave `b = -inf` and NaN rollouts; a
/// target of 1e308 loaded, then every rollout failed.
#[test]
fn huge_means_and_targets_are_refused() {
    let mut covariance = diagonal([1.0, 1.0, 1.0, 1.0]);
    covariance[2] = 0.5;
    covariance[8] = 0.5;
    let huge_mean = raw_model(
        vec![1.0],
        vec![1e308, 0.0, 0.0, 0.0],
        covariance.clone(),
        vec![0.0, 0.0],
        activation(),
    );
    assert!(is_out_of_range(&huge_mean), "{huge_mean:?}");
    let huge_velocity = raw_model(
        vec![1.0],
        vec![1.0, 0.0, 1e300, 0.0],
        covariance.clone(),
        vec![0.0, 0.0],
        activation(),
    );
    assert!(is_out_of_range(&huge_velocity), "{huge_velocity:?}");
    let huge_target = raw_model(
        vec![1.0],
        vec![1.0, 0.0, 0.0, 0.0],
        covariance,
        vec![1e308, 0.0],
        activation(),
    );
    assert!(is_out_of_range(&huge_target), "{huge_target:?}");
    let model = reference();
    assert!(matches!(
        model.with_target(vec![1e308, 0.0]),
        Err(SimError::OutOfRange { .. })
    ));
}

/// Item 4: gamma of 1e6 or 1e300 made rollouts diverge (omega integrated by Euler); omega is
/// now updated exactly, so any gamma works.
#[test]
fn any_gamma_converges() {
    let model = reference();
    for gamma in [1e-300, 1e-3, 1e6, 1e300] {
        let activation = Activation {
            gamma,
            ..model.activation().clone()
        };
        let changed = with_activation(&model, activation).unwrap();
        for start in [[30.0, 0.0], [-300.0, 500.0]] {
            let r = changed.rollout(&start, &RolloutConfig::default()).unwrap();
            assert!(r.trajectory.converged(), "gamma {gamma} from {start:?}");
            assert!(r.omegas.iter().all(|w| (0.0..=1.0).contains(w)));
        }
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let activation = Activation {
            gamma: bad,
            ..model.activation().clone()
        };
        assert!(with_activation(&model, activation).is_err());
    }
}

/// Item 11: targets or offsets near 1e15 stalled about 26 units short, silently, because
/// Euler steps below half an ulp vanish. Such positions are now outside the documented
/// range; within it, a tolerance below the floating-point resolution ends `Stuck`.
#[test]
fn positions_beyond_floating_point_resolution_are_detected() {
    let offset = learn(&demos(1.0, 1.0, [1e15, -1e15]), None);
    assert!(is_out_of_range(&offset), "{offset:?}");
    let model = reference();
    assert!(matches!(
        model.with_target(vec![1e15, 0.0]),
        Err(SimError::OutOfRange { .. })
    ));
    // 1e8 is within the range (about 2e7 length scales), but there one ulp is 1.5e-8 and
    // the last Euler steps of 2 ms shrink the distance by 0.2%: they vanish near 4e-6.
    let shifted = learn(&demos(1.0, 1.0, [1e8, 1e8]), None).unwrap();
    let start = [1e8 + 30.0, 1e8];
    let fine = RolloutConfig::builder()
        .tolerance(Tolerance::Absolute(1e-7))
        .build()
        .unwrap();
    let r = shifted.rollout(&start, &fine).unwrap();
    assert_eq!(
        r.trajectory.outcome(),
        Outcome::Stuck,
        "{:?}",
        r.trajectory.last()
    );
    let normal = shifted.rollout(&start, &RolloutConfig::default()).unwrap();
    assert!(normal.trajectory.converged());
}

/// Item 10: deserialising a rollout config validates it (also through a model-agnostic
/// format such as JSON, checked in cgmr-core); a ball fraction or alpha out of range in a
/// model is refused.
#[test]
fn activation_settings_are_checked() {
    let model = reference();
    for fraction in [-0.1, 1.5, f64::NAN] {
        let activation = Activation {
            ball_fraction: fraction,
            ..model.activation().clone()
        };
        assert!(matches!(
            with_activation(&model, activation),
            Err(SimError::Core(CoreError::InvalidParameter {
                parameter: "ball_fraction",
                ..
            }))
        ));
    }
}
