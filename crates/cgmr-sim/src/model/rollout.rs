//! Offline rollouts: a [`Controller`] driving a simulated velocity-controlled point.

use std::ops::Deref;

use cgmr_core::{Outcome, RolloutConfig, Stepper, Trajectory, distance, saturating_count};
use cgmr_region::{Region, TargetBall};
use serde::{Deserialize, Serialize};

use super::{CgmrModel, Controller, Tick};
use crate::SimError;

/// A C-GMR rollout: the trajectory, and per kept sample `omega` and the region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CgmrRollout {
    /// Times and positions.
    pub trajectory: Trajectory,
    /// `omega` at every kept sample.
    pub omegas: Vec<f64>,
    /// Region at every kept sample.
    pub regions: Vec<Region>,
    /// The target ball used (radius from the start).
    pub ball: TargetBall,
    /// When the controller was switched on for good: `t_max`, or earlier on a stall.
    pub switch_time: f64,
    /// Whether a stall triggered the switch before `t_max`.
    pub stalled: bool,
    /// Controller ticks (integration sub-steps) per recorded step: more than 1 when `dt`
    /// exceeds [`CgmrModel::max_stable_dt`].
    pub substeps: u64,
}

impl CgmrModel {
    /// Rolls the controlled system (6)-(7) out from `start`: a [`Controller`] ticking at
    /// the sub-step `h` drives a velocity-controlled point, integrated by the config's
    /// scheme. With explicit Euler this is exactly the loop
    /// `v = controller.tick(x, h); x += h v`.
    ///
    /// - Each recorded step of `dt` is split into equal sub-steps `h <= max_stable_dt()`
    ///   (one controller tick each). RK4 integrates the point's motion over a tick with
    ///   the tick's command law held (the same `omega`; a controller's command is
    ///   piecewise constant in `omega`), its stages seeing the field at their own positions.
    /// - It ends [`Outcome::Converged`] within the tolerance of the target,
    ///   [`Outcome::Stuck`] when after the switch a whole recorded step leaves the state
    ///   unchanged in floating point (positions too far from the origin for the step;
    ///   see `docs/limits.md`), [`Outcome::Diverged`] if the state stops being finite (the
    ///   trajectory then ends at its last finite sample), [`Outcome::TimeCap`] at the cap.
    /// - Without an explicit `max_time`, the cap is set when the controller switches on for
    ///   good (at `t_max`, or a stall): with `d_s` the certified distance then and `q` the
    ///   certified Euler factor per sub-step, `kappa q^N d_s <= tol` after `N` sub-steps
    ///   (`kappa` the constant with `|e|_2 <= kappa |e|` in the certified norm), and the
    ///   cap is one recorded step after that. For Euler this is certified; for RK4 it is the
    ///   same number, used as a heuristic.
    ///
    /// # Errors
    /// [`cgmr_core::CoreError::DimensionMismatch`] / [`cgmr_core::CoreError::NonFinite`]
    /// for a bad start; [`cgmr_core::CoreError::WorkBudget`] when the steps (sub-steps
    /// included) or the kept samples would exceed the config's budgets: checked before
    /// any work for the part up to the switch (or the explicit cap), and at the switch
    /// for the rest.
    pub fn rollout(&self, start: &[f64], config: &RolloutConfig) -> Result<CgmrRollout, SimError> {
        let controller = self.controller(start)?;
        drive(controller, start, config)
    }
}

/// Rolls out with `controller`, from `start` (its start).
fn drive<M: Deref<Target = CgmrModel>>(
    mut controller: Controller<M>,
    start: &[f64],
    config: &RolloutConfig,
) -> Result<CgmrRollout, SimError> {
    let model = controller.model();
    let m = model.dim();
    let step = model.step;
    let t_max = model.activation.t_max;
    let target = controller.target().to_vec();
    let tolerance = config.tolerance().resolve(distance(start, &target));
    let dt = config.dt();
    let substeps = config.check_steps((dt / step.max_dt).ceil().max(1.0))?;
    let h = dt / substeps as f64;
    let sub = substeps as f64;

    // Recorded steps to the cap: the explicit one, or (decided at the switch) the certified
    // one. Before the switch at most ceil(t_max / dt) + 1 steps are needed.
    let mut last_step = config.max_time().map(|cap| saturating_count(cap / dt));
    let planned = last_step.map_or((t_max / dt).ceil() + 1.0, |n| n as f64);
    config.check_steps(planned * sub)?;
    config.check_samples(saturating_count(planned))?;

    let mut stepper = Stepper::new(config.integrator(), m);
    let mut x = start.to_vec();
    let mut previous = x.clone();
    let mut velocity = vec![0.0; m];
    let mut rollout = CgmrRollout {
        trajectory: Trajectory::new(m, tolerance),
        omegas: Vec::new(),
        regions: Vec::new(),
        ball: controller.ball().clone(),
        switch_time: t_max,
        stalled: false,
        substeps,
    };
    let record = |rollout: &mut CgmrRollout, time: f64, x: &[f64], omega: f64, region| {
        rollout.trajectory.push(time, x);
        rollout.omegas.push(omega);
        rollout.regions.push(region);
    };

    // One controller tick at sub-step `s` of recorded step `n`; sets the cap when the
    // controller switches on for good (if the config sets none).
    let tick = |controller: &mut Controller<M>,
                x: &[f64],
                velocity: &mut [f64],
                last_step: &mut Option<u64>,
                n: u64,
                s: u64|
     -> Result<Tick, SimError> {
        let switched_before = controller.is_switched();
        let tick = controller.tick_unchecked(x, h, velocity);
        if tick.switched && !switched_before && last_step.is_none() {
            *last_step = Some(cap_after_switch(
                controller, x, tolerance, n, s, substeps, config,
            )?);
        }
        Ok(tick)
    };

    let mut n: u64 = 0;
    // Whether the controller was on for good during the whole previous recorded step.
    let mut previous_step_switched = false;
    let outcome = 'run: loop {
        let switched_before = controller.is_switched();
        let sample = tick(&mut controller, &x, &mut velocity, &mut last_step, n, 0)?;
        let done = if distance(&x, &target) <= tolerance {
            Some(Outcome::Converged)
        } else if previous_step_switched && x == previous {
            // With omega = 1 a recorded step depends on the state alone: a fixed point of
            // it is final.
            Some(Outcome::Stuck)
        } else if last_step == Some(n) {
            Some(Outcome::TimeCap)
        } else {
            None
        };
        let kept = done.is_some() || config.keeps(n);
        if kept {
            record(&mut rollout, sample.time, &x, sample.omega, sample.region);
        }
        if let Some(outcome) = done {
            break 'run outcome;
        }
        // The state before the step: for the stuck test (after the switch) and to end a
        // diverging rollout on its last finite sample (when this one is not kept).
        if switched_before || !kept {
            previous.copy_from_slice(&x);
        }
        previous_step_switched = switched_before;
        for s in 0..substeps {
            if s > 0 {
                tick(&mut controller, &x, &mut velocity, &mut last_step, n, s)?;
            }
            // The held command law does not depend on time.
            stepper.step(0.0, h, &mut x, &velocity, |_, y, out| {
                controller.held_velocity(y, out);
            });
            if !x.iter().all(|v| v.is_finite()) {
                if !kept {
                    record(
                        &mut rollout,
                        sample.time,
                        &previous,
                        sample.omega,
                        sample.region,
                    );
                }
                break 'run Outcome::Diverged;
            }
        }
        n += 1;
    };
    rollout.trajectory.finish(outcome);
    rollout.switch_time = controller.switch_time();
    rollout.stalled = controller.stalled();
    Ok(rollout)
}

/// The last recorded step of a rollout whose controller has just switched on for good at
/// state `x`, sub-step `s` of recorded step `n`: one recorded step after the certified
/// number of sub-steps to the tolerance. Checks the budgets for the whole rollout.
fn cap_after_switch<M: Deref<Target = CgmrModel>>(
    controller: &Controller<M>,
    x: &[f64],
    tolerance: f64,
    n: u64,
    s: u64,
    substeps: u64,
    config: &RolloutConfig,
) -> Result<u64, SimError> {
    let model = controller.model();
    let h = config.dt() / substeps as f64;
    let remaining = model
        .step
        .steps_to(controller.certified_distance(x), tolerance, h);
    let sub = substeps as f64;
    let switch_substep = n as f64 * sub + s as f64;
    let last = ((switch_substep + remaining) / sub).ceil() + 1.0;
    config.check_steps(last * sub)?;
    let last = saturating_count(last);
    config.check_samples(last)?;
    Ok(last)
}
