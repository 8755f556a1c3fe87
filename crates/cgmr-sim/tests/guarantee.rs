//! Theorems 1 and 2 checked on random models: contraction at the certified rate with the
//! controller on, convergence of the full system, finiteness far away.

use cgmr_contraction::{GainConfig, GainRule, Measure};
use cgmr_gmm::GaussianMixture;
use cgmr_region::DemonstrationArea;
use cgmr_sim::{
    Activation, CgmrModel, Integrator, Outcome, RolloutConfig, Scales, Tolerance, VectorField,
    rollout,
};
use proptest::prelude::*;

/// A random model: `K` components in `(x, xdot)` space of dimension `2m`, covariances
/// `B B^T + 0.05 I` (so `A^k` is arbitrary, often unstable), means at `scale`.
#[derive(Debug, Clone)]
struct Setup {
    m: usize,
    weights: Vec<f64>,
    means: Vec<f64>,
    factors: Vec<f64>,
    scale: f64,
    target: Vec<f64>,
    start_direction: Vec<f64>,
    start_distance: f64,
    rate: f64,
    measure: u8,
    paper_rule: bool,
    t_max: f64,
}

fn setup() -> impl Strategy<Value = Setup> {
    (2usize..=4, 1usize..=8)
        .prop_flat_map(|(m, k)| {
            let d = 2 * m;
            (
                Just(m),
                prop::collection::vec(0.05f64..1.0, k),
                prop::collection::vec(-1.0f64..1.0, k * d),
                prop::collection::vec(-1.0f64..1.0, k * d * d),
                prop_oneof![Just(1.0), Just(10.0), Just(100.0)],
                prop::collection::vec(-1.0f64..1.0, m),
                prop::collection::vec(-1.0f64..1.0, m),
                prop_oneof![Just(0.5), Just(10.0), Just(1e3)],
                prop_oneof![Just(0.5), Just(1.0), Just(3.0)],
                0u8..3,
                any::<bool>(),
                0.2f64..2.0,
            )
        })
        .prop_map(
            |(
                m,
                weights,
                means,
                factors,
                scale,
                target,
                start_direction,
                start_distance,
                rate,
                measure,
                paper_rule,
                t_max,
            )| {
                Setup {
                    m,
                    weights,
                    means,
                    factors,
                    scale,
                    target,
                    start_direction,
                    start_distance,
                    rate,
                    measure,
                    paper_rule,
                    t_max,
                }
            },
        )
}

fn build(s: &Setup) -> CgmrModel {
    let d = 2 * s.m;
    let k = s.weights.len();
    let total: f64 = s.weights.iter().sum();
    let weights = s.weights.iter().map(|w| w / total).collect();
    let means: Vec<f64> = s.means.iter().map(|v| v * s.scale).collect();
    let mut covariances = vec![0.0; k * d * d];
    for c in 0..k {
        let b = &s.factors[c * d * d..(c + 1) * d * d];
        for i in 0..d {
            for j in 0..d {
                let dot: f64 = (0..d).map(|p| b[i * d + p] * b[j * d + p]).sum();
                covariances[c * d * d + i * d + j] =
                    s.scale * s.scale * (dot + if i == j { 0.05 } else { 0.0 });
            }
        }
    }
    let mixture = GaussianMixture::new(d, weights, means, covariances).unwrap();
    let gmr = mixture.regression(s.m).unwrap();
    // The component position means serve as training points.
    let training: Vec<f64> = (0..k).flat_map(|c| gmr.input_mean(c).to_vec()).collect();
    let area = DemonstrationArea::from_training(&gmr, &training, 0.1).unwrap();
    let measure = match s.measure {
        0 => Measure::L1,
        1 => Measure::LInf,
        _ => Measure::L2,
    };
    let rule = if s.paper_rule && measure != Measure::L2 {
        GainRule::Paper { p: 2.0 }
    } else {
        GainRule::Minimal
    };
    let gain = GainConfig::builder(s.rate)
        .measure(measure)
        .rule(rule)
        .build()
        .unwrap();
    let target: Vec<f64> = s.target.iter().map(|v| v * s.scale).collect();
    let activation = Activation {
        gamma: 10.0,
        t_max: s.t_max,
        ball_fraction: 0.15,
        stall_speed: None,
    };
    // A hand-built model has no demonstrations: scales stated here (the rollouts below
    // pass their step explicitly).
    let scales = Scales::new(
        s.t_max / 2.0,
        0.004,
        0.002,
        vec![-s.scale; s.m],
        vec![s.scale; s.m],
    )
    .unwrap();
    CgmrModel::new(gmr, &gain, area, target, activation, scales).unwrap()
}

fn start_of(s: &Setup, model: &CgmrModel) -> Vec<f64> {
    let norm = s
        .start_direction
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt()
        .max(1e-3);
    model
        .target()
        .iter()
        .zip(&s.start_direction)
        .map(|(t, v)| t + v / norm * s.start_distance * s.scale)
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// With omega = 1 the certified distance to the target shrinks at every Euler step by at
    /// least the factor `1 - dt rate` (exact for mu_1 / mu_inf when `dt` is within the
    /// stability bound; mu_2 gets an O(dt^2) allowance).
    #[test]
    fn contracted_field_decays_at_the_certified_rate(s in setup()) {
        let model = build(&s);
        let rate = model.certified_rate();
        prop_assert!(rate >= s.rate * (1.0 - 1e-12));
        let dt = (0.5 * model.max_stable_dt()).min(0.01);
        let start = start_of(&s, &model);
        let config = RolloutConfig::builder()
            .dt(dt)
            .integrator(Integrator::Euler)
            .tolerance(Tolerance::RelativeToStart(1e-3))
            .max_time(12.0 / rate)
            .build()
            .unwrap();
        let field = model.contracted_field();
        let traj = rollout(&field, &start, model.target(), &config).unwrap();
        prop_assert_eq!(traj.outcome(), Outcome::Converged);
        let allowance = if s.measure == 2 { dt * dt * model.max_stable_dt().recip().powi(2) } else { 0.0 };
        let mut previous = model.certified_distance(traj.position(0));
        let floor = 1e-12 * previous;
        for i in 1..traj.len() {
            let now = model.certified_distance(traj.position(i));
            let bound = previous * (1.0 - dt * rate + allowance) * (1.0 + 1e-9) + floor;
            prop_assert!(now <= bound, "step {}: {} > {} (prev {})", i, now, bound, previous);
            previous = now;
        }
    }

    /// The full system (6)-(7) reaches the target from anywhere, without NaN.
    #[test]
    fn full_system_converges(s in setup()) {
        let model = build(&s);
        let start = start_of(&s, &model);
        let rollout = model.rollout(&start, &RolloutConfig::default()).unwrap();
        prop_assert_eq!(rollout.trajectory.outcome(), Outcome::Converged,
            "ended at {:?} after {} s", rollout.trajectory.last(), rollout.trajectory.duration());
        prop_assert!(rollout.trajectory.positions().iter().all(|v| v.is_finite()));
        prop_assert!(rollout.omegas.iter().all(|w| (0.0..=1.0).contains(w)));
    }

    /// Far away (1e6 times the data's scale) every field is finite.
    #[test]
    fn finite_far_away(s in setup(), far in prop_oneof![Just(1e6), Just(1e9)]) {
        let model = build(&s);
        let x: Vec<f64> = s.start_direction.iter().map(|v| v * far * s.scale).collect();
        let mut out = vec![0.0; s.m];
        let mut scratch = model.scratch();
        let ball = model.ball_for(&x).unwrap();
        for omega in [0.0, 0.5, 1.0] {
            model.controlled_velocity(&x, omega, &ball, &mut out, &mut scratch);
            prop_assert!(out.iter().all(|v| v.is_finite()));
        }
        let field = model.steady_state_field(ball);
        let mut fs = field.scratch();
        field.velocity(&x, &mut out, &mut fs);
        prop_assert!(out.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn far_start_converges_without_nan() {
    let s = Setup {
        m: 2,
        weights: vec![0.5, 0.5],
        means: vec![0.1, 0.2, -0.3, 0.4, -0.5, 0.1, 0.9, -0.2],
        factors: (0..32)
            .map(|i| ((i * 7) % 11) as f64 / 11.0 - 0.5)
            .collect(),
        scale: 10.0,
        target: vec![0.0, 0.0],
        start_direction: vec![0.6, -0.8],
        start_distance: 1e6,
        rate: 1.0,
        measure: 0,
        paper_rule: false,
        t_max: 1.0,
    };
    let model = build(&s);
    let start = start_of(&s, &model);
    let rollout = model.rollout(&start, &RolloutConfig::default()).unwrap();
    assert!(rollout.trajectory.converged());
    assert!(rollout.trajectory.positions().iter().all(|v| v.is_finite()));
}
