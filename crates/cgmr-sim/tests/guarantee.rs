//! Theorems 1 and 2 checked on random models: convergence at the certified rate with the
//! controller on, in discrete time within the Euler step bound, rotation-dominated slopes
//! included; convergence of the full system; finiteness far away; and the one-dimensional
//! counterexample showing that the controlled field itself is not contracting.

use cgmr_contraction::{GainConfig, GainRule, Measure};
use cgmr_core::{Integrator, Outcome, RolloutConfig, Tolerance, VectorField, rollout};
use cgmr_gmm::{GaussianMixture, Gmr};
use cgmr_region::DemonstrationArea;
use cgmr_sim::{Activation, CgmrModel, Scales};
use proptest::prelude::*;

/// A random model: `K` components in `(x, xdot)` space of dimension `2m`, covariances
/// `B B^T + 0.05 I` (so `A^k` is arbitrary, often unstable) or, with `spin`, built around a
/// rotation-dominated slope; means at `scale`.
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
    /// Rotation-dominated slopes: `A^k = spin J + noise`, `J` rotating coordinate pairs.
    spin: Option<f64>,
    /// The C-GMR+ activation (no `B_r`, `alpha = 0.01`, stall handling at this fraction of
    /// the data's scale per second) instead of the paper's.
    plus: Option<f64>,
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
                (
                    0.2f64..2.0,
                    prop_oneof![3 => Just(None), 1 => (10.0f64..200.0).prop_map(Some)],
                    prop_oneof![
                        Just(None),
                        Just(Some(1e-3)),
                        Just(Some(0.05)),
                        Just(Some(1.0)),
                        Just(Some(1e3))
                    ],
                ),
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
                (t_max, spin, plus),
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
                    spin,
                    plus,
                }
            },
        )
}

/// `B B^T + 0.05 I` for the `n x n` factor `b`.
fn gram(b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let dot: f64 = (0..n).map(|p| b[i * n + p] * b[j * n + p]).sum();
            c[i * n + j] = dot + if i == j { 0.05 } else { 0.0 };
        }
    }
    c
}

/// A joint covariance `[[S, S A^T], [A S, A S A^T + R]]`, positive definite for positive
/// definite `S` and `R`, whose regression slope is exactly `A`.
fn covariance_with_slope(m: usize, s: &[f64], a: &[f64], r: &[f64]) -> Vec<f64> {
    let d = 2 * m;
    let mul = |x: &[f64], y: &[f64]| -> Vec<f64> {
        (0..m * m)
            .map(|ij| (0..m).map(|p| x[ij / m * m + p] * y[p * m + ij % m]).sum())
            .collect()
    };
    let transpose =
        |x: &[f64]| -> Vec<f64> { (0..m * m).map(|ij| x[ij % m * m + ij / m]).collect() };
    let a_s = mul(a, s);
    let a_s_at = mul(&a_s, &transpose(a));
    let mut c = vec![0.0; d * d];
    for i in 0..m {
        for j in 0..m {
            c[i * d + j] = s[i * m + j];
            c[(m + i) * d + j] = a_s[i * m + j];
            c[j * d + m + i] = a_s[i * m + j];
            c[(m + i) * d + m + j] = a_s_at[i * m + j] + r[i * m + j];
        }
    }
    // Exact symmetry (the products above can differ in the last bit).
    for i in 0..d {
        for j in 0..i {
            let mid = 0.5 * (c[i * d + j] + c[j * d + i]);
            c[i * d + j] = mid;
            c[j * d + i] = mid;
        }
    }
    c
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
        let block = &mut covariances[c * d * d..(c + 1) * d * d];
        match s.spin {
            None => block.copy_from_slice(&gram(b, d)),
            Some(spin) => {
                let m = s.m;
                let mut a: Vec<f64> = b[2 * m * m..3 * m * m].to_vec();
                for p in (0..m - 1).step_by(2) {
                    a[p * m + p + 1] += spin;
                    a[(p + 1) * m + p] -= spin;
                }
                let sxx = gram(&b[..m * m], m);
                let r = gram(&b[m * m..2 * m * m], m);
                block.copy_from_slice(&covariance_with_slope(m, &sxx, &a, &r));
            }
        }
        block.iter_mut().for_each(|v| *v *= s.scale * s.scale);
    }
    let mixture = GaussianMixture::new(d, weights, means, covariances).unwrap();
    let gmr = mixture.regression(s.m).unwrap();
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
    let target: Vec<f64> = s.target.iter().map(|v| v * s.scale).collect();
    let activation = match s.plus {
        None => Paper,
        Some(fraction) => Plus {
            stall_speed: fraction * s.scale,
        },
    };
    assemble(gmr, measure, rule, s.rate, target, s.t_max, activation)
}

/// Which activation a hand-built model gets.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// The paper's: `alpha = 0.1`, `B_r` at 15%, no stall handling.
    Paper,
    /// C-GMR+ (`CgmrConfigBuilder::plus`): `alpha = 0.01`, no `B_r`, stall handling.
    Plus { stall_speed: f64 },
}
use Kind::{Paper, Plus};

/// A model from a regression, with the component position means as training points.
fn assemble(
    gmr: Gmr,
    measure: Measure,
    rule: GainRule,
    rate: f64,
    target: Vec<f64>,
    t_max: f64,
    kind: Kind,
) -> CgmrModel {
    let training: Vec<f64> = (0..gmr.n_components())
        .flat_map(|c| gmr.input_mean(c).to_vec())
        .collect();
    let (alpha, ball_fraction, stall_speed) = match kind {
        Paper => (0.1, 0.15, None),
        Plus { stall_speed } => (cgmr_sim::PLUS_ALPHA, 0.0, Some(stall_speed)),
    };
    let area = DemonstrationArea::from_training(&gmr, &training, alpha).unwrap();
    let gain = GainConfig::builder(rate)
        .measure(measure)
        .rule(rule)
        .build()
        .unwrap();
    let activation = Activation {
        gamma: 10.0,
        t_max,
        ball_fraction,
        stall_speed,
    };
    // A hand-built model has no demonstrations: scales stated here, the box of the
    // component means (the rollouts below pass their step explicitly).
    let m = gmr.input_dim();
    let (mut lower, mut upper) = (vec![f64::INFINITY; m], vec![f64::NEG_INFINITY; m]);
    for p in training.chunks_exact(m) {
        for i in 0..m {
            lower[i] = lower[i].min(p[i]);
            upper[i] = upper[i].max(p[i]);
        }
    }
    let scales = Scales::new(t_max / 2.0, 0.004, 0.002, lower, upper).unwrap();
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

/// The certified per-step factor of the certified distance for an Euler step
/// `dt <= max_stable_dt` with `omega = 1` (docs/method.md, "Discrete time"): `1 - c dt` for
/// the line measures, `sqrt(1 - c dt)` for `mu_2`.
fn euler_factor(measure: u8, rate: f64, dt: f64) -> f64 {
    if measure == 2 {
        (1.0 - rate * dt).sqrt()
    } else {
        1.0 - rate * dt
    }
}

proptest! {
    #![proptest_config(cgmr_testkit::config(128))]

    /// With omega = 1 and an Euler step within the stability bound, the certified distance
    /// to the target shrinks at every step by at least the certified discrete factor, for
    /// every measure, rotation-dominated slopes included.
    #[test]
    fn contracted_field_decays_at_the_certified_rate(s in setup()) {
        let model = build(&s);
        let rate = model.certified_rate();
        prop_assert!(rate >= s.rate * (1.0 - 1e-12));
        let dt = model.max_stable_dt().min(0.01);
        let start = start_of(&s, &model);
        let config = RolloutConfig::builder()
            .dt(dt)
            .integrator(Integrator::Euler)
            .tolerance(Tolerance::RelativeToStart(1e-3))
            .max_time((12.0 / rate).min(3000.0 * dt))
            .build()
            .unwrap();
        let field = model.contracted_field();
        let traj = rollout(&field, &start, model.target(), &config).unwrap();
        prop_assert_ne!(traj.outcome(), Outcome::Diverged);
        let factor = euler_factor(s.measure, rate, dt);
        let mut previous = model.certified_distance(traj.position(0));
        // Rounding in the velocity (sums of terms up to |A x| + |b| + |A x* + b|, a few
        // hundred times the distances involved) stays far below 1e-12 of the start's
        // distance per step.
        let floor = 1e-12 * previous;
        for i in 1..traj.len() {
            let now = model.certified_distance(traj.position(i));
            let bound = previous * factor * (1.0 + 1e-9) + floor;
            prop_assert!(now <= bound, "step {}: {} > {} (prev {})", i, now, bound, previous);
            previous = now;
        }
    }

    /// The full system (6)-(7) reaches the target from anywhere within the certified time
    /// cap, without NaN, with omega in [0, 1].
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

    /// C-GMR+ (docs/method.md, section 4): before the switch a start inside the
    /// demonstrated area is driven by the learned field itself, bit for bit; the switch
    /// comes at `t_max` at the latest (earlier on a stall); from the switch on the
    /// certified distance shrinks by the certified Euler factor at every step; and the
    /// target is reached from near and far starts.
    #[test]
    fn plus_keeps_the_learned_field_and_converges_after_the_switch(
        s in setup().prop_filter("C-GMR+ models", |s| s.plus.is_some()),
    ) {
        let model = build(&s);
        prop_assert_eq!(model.activation().ball_fraction, 0.0);
        // A component mean is a training point, hence inside the area: omega(0) = 0 and the
        // first command is the learned field's.
        let inside = model.gmr().input_mean(0).to_vec();
        let mut controller = model.controller(&inside).unwrap();
        prop_assert_eq!(controller.omega(), 0.0);
        let mut commanded = vec![0.0; s.m];
        controller.tick(&inside, 1e-3, &mut commanded).unwrap();
        let learned = cgmr_sim::GmrField::new(model.gmr().clone()).unwrap();
        let mut expected = vec![0.0; s.m];
        learned.velocity(&inside, &mut expected, &mut learned.scratch());
        prop_assert_eq!(&commanded, &expected);

        let rate = model.certified_rate();
        // The default step; the rollout splits it into sub-steps within the Euler bound.
        let dt = 0.002;
        let config = RolloutConfig::builder()
            .dt(dt)
            .integrator(Integrator::Euler)
            .tolerance(Tolerance::RelativeToStart(1e-3))
            .build()
            .unwrap();
        for start in [inside, start_of(&s, &model)] {
            let rollout = model.rollout(&start, &config).unwrap();
            let traj = &rollout.trajectory;
            let substeps = rollout.substeps as f64;
            let factor = euler_factor(s.measure, rate, dt / substeps).powf(substeps);
            prop_assert_eq!(traj.outcome(), Outcome::Converged,
                "ended at {:?} after {} s", traj.last(), traj.duration());
            prop_assert!(rollout.switch_time <= s.t_max * (1.0 + 1e-9));
            prop_assert!(rollout.stalled || rollout.switch_time >= s.t_max * (1.0 - 1e-9));
            // Steps that start after the switch (half a step of slack for the accumulated
            // times) are steps of the contracted system.
            let times = traj.times();
            for i in 1..traj.len() {
                if times[i - 1] < rollout.switch_time + 0.5 * dt {
                    continue;
                }
                let previous = model.certified_distance(traj.position(i - 1));
                let now = model.certified_distance(traj.position(i));
                // As in `contracted_field_decays_at_the_certified_rate`: rounding stays far
                // below 1e-12 of the distance at the switch per step.
                let bound = previous * factor * (1.0 + 1e-9) + 1e-12 * previous.max(now);
                prop_assert!(now <= bound, "step {}: {} > {}", i, now, bound);
            }
        }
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
    for plus in [None, Some(0.05)] {
        far_start_converges_with(plus);
    }
}

fn far_start_converges_with(plus: Option<f64>) {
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
        spin: None,
        plus,
    };
    let model = build(&s);
    let start = start_of(&s, &model);
    let rollout = model.rollout(&start, &RolloutConfig::default()).unwrap();
    assert!(rollout.trajectory.converged());
    assert!(rollout.trajectory.positions().iter().all(|v| v.is_finite()));
}

/// One component with the slope `a` (`m x m`) at `mean`: `Sigma_xx = I`,
/// `Sigma_yy = A A^T + I`, velocity mean `A mean + offset`.
fn one_component(m: usize, mean: &[f64], a: &[f64], offset: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let identity: Vec<f64> = (0..m * m)
        .map(|ij| if ij / m == ij % m { 1.0 } else { 0.0 })
        .collect();
    let cov = covariance_with_slope(m, &identity, a, &identity);
    let mut joint_mean = mean.to_vec();
    for r in 0..m {
        let ax: f64 = (0..m).map(|c| a[r * m + c] * mean[c]).sum();
        joint_mean.push(ax + offset[r]);
    }
    (joint_mean, cov)
}

/// Issue 10 item 1: a rotation-dominated slope with mu_2 gains. A step bound from the
/// diagonal alone allows dt = 2 ms in one step, and the distance grew 10 -> 832 in 0.5 s;
/// the spectral bound `rate / |A + U|_2^2` sub-steps it and the distance shrinks.
#[test]
fn rotation_dominated_slope_with_mu_2_converges() {
    let (mean, cov) = one_component(2, &[5.0, 0.0], &[0.0, 100.0, -100.0, 0.0], &[1.0, -2.0]);
    let gmr = GaussianMixture::new(4, vec![1.0], mean, cov)
        .unwrap()
        .regression(2)
        .unwrap();
    let model = assemble(
        gmr,
        Measure::L2,
        GainRule::Minimal,
        1.0,
        vec![0.0, 0.0],
        1.0,
        Paper,
    );
    let rate = model.certified_rate();
    assert!(rate >= 1.0 - 1e-12);
    // |A + U|_2^2 = 100^2 + 1 for A + U = [[-1, 100], [-100, -1]].
    assert!(model.max_stable_dt() <= 1.0 / 10_001.0 * (1.0 + 1e-6));
    let start = [10.0, 0.0];
    let r = model.rollout(&start, &RolloutConfig::default()).unwrap();
    assert_eq!(r.trajectory.outcome(), Outcome::Converged);
    assert!(r.substeps >= 20, "{} sub-steps", r.substeps);
    // With omega = 1 the Euclidean distance shrinks by the certified factor at every step.
    let contracted = model.contracted_field();
    let dt = model.max_stable_dt();
    let config = RolloutConfig::builder()
        .dt(dt)
        .max_time(0.5)
        .tolerance(Tolerance::Absolute(1e-9))
        .build()
        .unwrap();
    let traj = rollout(&contracted, &start, model.target(), &config).unwrap();
    let factor = euler_factor(2, rate, dt);
    for i in 1..traj.len() {
        let (before, after) = (
            model.certified_distance(traj.position(i - 1)),
            model.certified_distance(traj.position(i)),
        );
        // Rounding: terms of size 100 * 10 per step, 1e-13 relative at most.
        assert!(
            after <= before * factor * (1.0 + 1e-12),
            "step {i}: {before} -> {after}"
        );
    }
    // Half the certified rate at the bound: sqrt(1 - c h)^n <= e^(-c t / 2).
    assert!(model.certified_distance(traj.last()) <= 10.0 * (-0.25f64).exp());
}

/// Issue 10 item 4: the controlled field is not contracting. In 1-D with slopes -1 (mean
/// 10) and -100 (mean 0), unit variances, equal weights and x* = 0, the certificate is -1
/// (no gain needed), yet f'(5) = -(100 - 99/2) + 5 * 99 * 2.5 = +1187. Trajectories still
/// converge at the certified rate: |x| shrinks by 1 - c dt at every Euler step.
#[test]
fn controlled_field_is_not_contracting_but_converges() {
    let (m1, c1) = one_component(1, &[10.0], &[-1.0], &[0.0]);
    let (m2, c2) = one_component(1, &[0.0], &[-100.0], &[0.0]);
    let mixture =
        GaussianMixture::new(2, vec![0.5, 0.5], [m1, m2].concat(), [c1, c2].concat()).unwrap();
    let gmr = mixture.regression(1).unwrap();
    let model = assemble(
        gmr,
        Measure::L1,
        GainRule::Minimal,
        1.0,
        vec![0.0],
        1.0,
        Paper,
    );
    assert_eq!(model.gains().gains(), &[0.0, 0.0]);
    assert!((model.certified_rate() - 1.0).abs() < 1e-12);
    let field = model.contracted_field();
    let mut scratch = field.scratch();
    let mut f = |x: f64| {
        let mut out = [0.0];
        field.velocity(&[x], &mut out, &mut scratch);
        out[0]
    };
    let h = 1e-5;
    let slope = (f(5.0 + h) - f(5.0 - h)) / (2.0 * h);
    // Central difference: truncation h^2 |f'''| / 6 ~ 1e-10 * 1e5, rounding
    // eps |f| / h ~ 1e-16 * 500 / 1e-5: both far below the 1e-3 allowed.
    assert!((slope - 1187.0).abs() < 1e-3, "f'(5) = {slope}");
    let dt = model.max_stable_dt().min(0.002);
    let config = RolloutConfig::builder()
        .dt(dt)
        .tolerance(Tolerance::Absolute(1e-6))
        .build()
        .unwrap();
    for start in [5.0, 12.0, -40.0, 300.0] {
        let traj = rollout(&field, &[start], &[0.0], &config).unwrap();
        assert!(traj.converged(), "from {start}");
        for i in 1..traj.len() {
            let (a, b) = (traj.position(i - 1)[0].abs(), traj.position(i)[0].abs());
            assert!(
                b <= a * (1.0 - dt) * (1.0 + 1e-12),
                "from {start}, step {i}"
            );
        }
    }
}
