//! The online controller: omega stays in [0, 1] for any step, rollouts are a controller
//! loop bit for bit, a moving goal is reached, ticks allocate nothing, bad sensor values are
//! typed errors, and the stall rule waits for the motion to get going.

use std::sync::Arc;

use cgmr_core::{CoreError, Integrator, Outcome, RolloutConfig, distance};
use cgmr_data::Demonstration;
use cgmr_region::Region;
use cgmr_sim::{CgmrConfig, CgmrModel, Controller, SimError};

#[global_allocator]
static GLOBAL: cgmr_testkit::CountingAllocator = cgmr_testkit::CountingAllocator;

/// Three demonstrations of a curved approach to the origin that wait at their start for
/// 0.4 s, then move with smoothstep progress for 2 s, at 100 Hz.
fn demos() -> Vec<Demonstration> {
    (0..3)
        .map(|i| {
            let times: Vec<f64> = (0..=240).map(|j| j as f64 * 0.01).collect();
            let positions = times
                .iter()
                .flat_map(|t| {
                    let u = ((t - 0.4) / 2.0).clamp(0.0, 1.0);
                    let s = u * u * (3.0 - 2.0 * u);
                    let r = 1.0 - s;
                    [
                        r * (30.0 + 2.0 * i as f64),
                        20.0 * r * (std::f64::consts::PI * s).sin(),
                    ]
                })
                .collect();
            Demonstration::from_positions(times, positions, 2).unwrap()
        })
        .collect()
}

fn model(stall: Option<f64>) -> CgmrModel {
    CgmrConfig::builder()
        .components(1..=6)
        .stall_detection(stall)
        .build()
        .unwrap()
        .learn(&demos())
        .unwrap()
        .0
}

#[test]
fn omega_stays_in_the_unit_interval_for_any_step() {
    let model = model(None);
    let start = [30.0, 0.0];
    for dt in [1e-3, 0.1, 0.2, 0.25, 1.0, 3.0, 10.0] {
        let config = RolloutConfig::builder().dt(dt).build().unwrap();
        let r = model.rollout(&start, &config).unwrap();
        assert_eq!(r.trajectory.outcome(), Outcome::Converged, "dt = {dt}");
        assert!(
            r.omegas.iter().all(|w| (0.0..=1.0).contains(w)),
            "dt = {dt}"
        );
        // The controller alone, with states jumping between D_r and far away.
        let mut controller = model.controller(&start).unwrap();
        let mut v = [0.0; 2];
        for i in 0..50 {
            let x = if i % 3 == 0 { [1e4, -1e4] } else { [15.0, 8.0] };
            let tick = controller.tick(&x, dt, &mut v).unwrap();
            assert!((0.0..=1.0).contains(&tick.omega), "dt = {dt}, tick {i}");
            assert!((0.0..=1.0).contains(&controller.omega()));
        }
    }
}

/// Drives `controller` like a velocity-controlled point under explicit Euler until it is
/// within `tolerance` of the target: what `CgmrModel::rollout` does.
fn hand_loop(
    mut controller: Controller<&CgmrModel>,
    start: &[f64],
    dt: f64,
    tolerance: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<Region>, f64, bool) {
    let (mut times, mut positions, mut omegas, mut regions) = (vec![], vec![], vec![], vec![]);
    let mut x = start.to_vec();
    let mut v = vec![0.0; x.len()];
    loop {
        let tick = controller.tick(&x, dt, &mut v).unwrap();
        times.push(tick.time);
        positions.extend_from_slice(&x);
        omegas.push(tick.omega);
        regions.push(tick.region);
        if distance(&x, controller.target()) <= tolerance {
            break;
        }
        for (x, v) in x.iter_mut().zip(&v) {
            *x += dt * v;
        }
    }
    (
        times,
        positions,
        omegas,
        regions,
        controller.switch_time(),
        controller.stalled(),
    )
}

#[test]
fn a_rollout_is_a_controller_loop_bit_for_bit() {
    for stall in [None, Some(0.05)] {
        let model = model(stall);
        let config = RolloutConfig::default();
        for start in [[30.0, 0.0], [34.0, 1.0], [-60.0, 90.0]] {
            let r = model.rollout(&start, &config).unwrap();
            assert_eq!(r.substeps, 1, "the comparison needs one tick per step");
            assert!(r.trajectory.converged());
            let tolerance = r.trajectory.tolerance();
            let controller = model.controller(&start).unwrap();
            let (times, positions, omegas, regions, switch_time, stalled) =
                hand_loop(controller, &start, config.dt(), tolerance);
            assert_eq!(r.trajectory.times(), &times[..]);
            assert_eq!(r.trajectory.positions(), &positions[..]);
            assert_eq!(r.omegas, omegas);
            assert_eq!(r.regions, regions);
            assert_eq!(r.switch_time, switch_time);
            assert_eq!(r.stalled, stalled);
        }
    }
}

#[test]
fn rk4_and_thinned_rollouts_converge() {
    let model = model(Some(0.05));
    let start = [30.0, 0.0];
    let euler = model.rollout(&start, &RolloutConfig::default()).unwrap();
    let config = RolloutConfig::builder()
        .integrator(Integrator::Rk4)
        .build()
        .unwrap();
    let rk4 = model.rollout(&start, &config).unwrap();
    assert!(rk4.trajectory.converged());
    // Both integrate the same sampled-data controller with dt = 2 ms over a motion of
    // about 30 mm/s: their paths agree to well within a millimetre.
    let n = euler.trajectory.len().min(rk4.trajectory.len()) / 2;
    let gap = distance(euler.trajectory.position(n), rk4.trajectory.position(n));
    assert!(gap < 0.5, "Euler and RK4 differ by {gap} at sample {n}");
    let thinned = model
        .rollout(
            &start,
            &RolloutConfig::builder().keep_every(10).build().unwrap(),
        )
        .unwrap();
    assert_eq!(thinned.trajectory.last(), euler.trajectory.last());
    assert_eq!(thinned.trajectory.len(), thinned.omegas.len());
    assert_eq!(thinned.trajectory.len(), thinned.regions.len());
    assert_eq!(
        thinned.trajectory.position(3),
        euler.trajectory.position(30)
    );
}

#[test]
fn a_moving_goal_is_reached() {
    let model = model(None);
    let dt = 1e-3;
    let mut x = vec![30.0, 0.0];
    let mut controller = model.controller(&x).unwrap();
    let mut v = [0.0; 2];
    let goals = [[-10.0, 12.0], [5.0, -20.0]];
    let mut reached = [false; 2];
    for (g, goal) in goals.iter().enumerate() {
        controller.set_target(goal).unwrap();
        assert_eq!(controller.target(), goal);
        assert_eq!(controller.ball().center(), goal);
        for _ in 0..60_000 {
            controller.tick(&x, dt, &mut v).unwrap();
            x.iter_mut().zip(&v).for_each(|(x, v)| *x += dt * v);
            if distance(&x, goal) < 0.1 {
                reached[g] = true;
                break;
            }
        }
    }
    assert_eq!(reached, [true, true], "ended at {x:?}");
    // A target outside the model's range is refused and changes nothing.
    let far = [1e30, 0.0];
    assert!(matches!(
        controller.set_target(&far),
        Err(SimError::OutOfRange { .. })
    ));
    assert_eq!(controller.target(), &goals[1]);
}

#[test]
fn ticks_allocate_nothing() {
    for stall in [None, Some(0.05)] {
        let model = model(stall);
        let mut x = vec![30.0, 0.0];
        let mut controller = model.controller(&x).unwrap();
        let mut v = [0.0; 2];
        let before = cgmr_testkit::allocations();
        for i in 0..3000 {
            let dt = if i % 2 == 0 { 1e-3 } else { 2e-3 };
            controller.tick(&x, dt, &mut v).unwrap();
            x.iter_mut().zip(&v).for_each(|(x, v)| *x += dt * v);
            if i == 1000 {
                controller.set_target(&[-5.0, 5.0]).unwrap();
            }
            if i == 2000 {
                controller.restart(&[10.0, 10.0]).unwrap();
            }
        }
        assert!(controller.tick(&[f64::NAN, 0.0], 1e-3, &mut v).is_err());
        assert_eq!(cgmr_testkit::allocations(), before, "stall = {stall:?}");
    }
}

#[test]
fn bad_sensor_values_are_typed_errors() {
    let model = model(None);
    let mut controller = model.controller(&[30.0, 0.0]).unwrap();
    let mut v = [0.0; 2];
    controller.tick(&[30.0, 0.0], 1e-3, &mut v).unwrap();
    let (time, omega) = (controller.time(), controller.omega());
    assert!(matches!(
        controller.tick(&[f64::NAN, 0.0], 1e-3, &mut v),
        Err(SimError::Core(CoreError::NonFinite {
            what: "state",
            index: 0
        }))
    ));
    assert!(matches!(
        controller.tick(&[0.0, f64::INFINITY], 1e-3, &mut v),
        Err(SimError::Core(CoreError::NonFinite {
            what: "state",
            index: 1
        }))
    ));
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            controller.tick(&[30.0, 0.0], dt, &mut v),
            Err(SimError::Core(CoreError::InvalidParameter {
                parameter: "dt",
                ..
            }))
        ));
    }
    assert!(matches!(
        controller.tick(&[30.0], 1e-3, &mut v),
        Err(SimError::Core(CoreError::DimensionMismatch {
            what: "state",
            ..
        }))
    ));
    assert!(matches!(
        controller.tick(&[30.0, 0.0], 1e-3, &mut [0.0; 3]),
        Err(SimError::Core(CoreError::DimensionMismatch {
            what: "velocity buffer",
            ..
        }))
    ));
    assert_eq!((controller.time(), controller.omega()), (time, omega));
    assert!(model.controller(&[f64::NAN, 0.0]).is_err());
    assert!(controller.set_target(&[0.0, f64::NAN]).is_err());
    assert!(controller.restart(&[1.0]).is_err());
}

#[test]
fn a_controller_can_own_a_share_of_its_model() {
    fn send_and_sync<T: Send + Sync>(_: &T) {}
    let model = Arc::new(model(None));
    let mut controller = Controller::new(Arc::clone(&model), &[30.0, 0.0]).unwrap();
    send_and_sync(&controller);
    let mut v = [0.0; 2];
    let tick = controller.tick(&[30.0, 0.0], 1e-3, &mut v).unwrap();
    let mut borrowed = model.controller(&[30.0, 0.0]).unwrap();
    let mut w = [0.0; 2];
    assert_eq!(borrowed.tick(&[30.0, 0.0], 1e-3, &mut w).unwrap(), tick);
    assert_eq!(v, w);
    let handle = std::thread::spawn(move || controller.tick(&[29.0, 0.5], 1e-3, &mut v).is_ok());
    assert!(handle.join().unwrap());
}

/// Issue 10 item 3: the demonstrations start at rest, so a rollout from their start begins
/// below the stall speed inside D_r. The old rule switched the controller on at t = 0 and
/// ran the whole reproduction on the contracted field; now a stall counts only after the
/// motion has got going.
#[test]
fn the_stall_rule_waits_for_the_motion_to_get_going() {
    let model = model(Some(0.05));
    let stall_speed = model.activation().stall_speed.unwrap();
    let start = demos()[1].start().to_vec();
    // The precondition the old rule fired on.
    let ball = model.ball_for(&start).unwrap();
    let mut scratch = model.scratch();
    let mut v = [0.0; 2];
    let region = model.controlled_velocity(&start, 0.0, &ball, &mut v, &mut scratch);
    assert_eq!(region, Region::Demonstration);
    assert!(v.iter().map(|v| v * v).sum::<f64>().sqrt() < stall_speed);
    let r = model.rollout(&start, &RolloutConfig::default()).unwrap();
    assert!(r.trajectory.converged());
    assert!(r.switch_time > 0.0, "switched at t = {}", r.switch_time);
    let first = r
        .omegas
        .iter()
        .position(|&w| w == 1.0)
        .unwrap_or(r.omegas.len());
    assert!(first > 10, "omega = 1 from sample {first}");
}
