//! The online controller: the activation law (7) run tick by tick.

use std::ops::Deref;

use cgmr_core::{CoreError, check_point, distance};
use cgmr_region::{Region, TargetBall};

use super::steering::Steering;
use super::{CgmrModel, CgmrScratch};
use crate::SimError;

/// A tick whose time is within this fraction of `t_switch` below it counts as at it. The
/// controller's time is a sum of ticks, so it carries a relative rounding error of about
/// `n * EPSILON` after `n` ticks (below 1e-9 for up to a million ticks): when `t_max` is
/// an exact multiple of the step, as with uniformly sampled demonstrations and the
/// default step, rounding alone would otherwise decide between two ticks, and the same
/// motion in other units could switch one tick later. Switching earlier never weakens
/// Theorem 2 (`omega = 1` from the switch on).
pub(crate) const SWITCH_TIME_SLACK: f64 = 1e-9;

/// What one [`Controller::tick`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tick {
    /// The region of the state: `D_r`, `B_r` or `C_r`.
    pub region: Region,
    /// The `omega` of the command (held over the tick).
    pub omega: f64,
    /// The controller's time at the start of the tick (s, from the start).
    pub time: f64,
    /// Whether the controller is on for good (`omega = 1` from `t_switch` on).
    pub switched: bool,
}

/// The C-GMR controller of one motion, run online: one [`Controller::tick`] per control
/// period, state in, commanded velocity out. It owns everything the activation law (7)
/// needs: the time, `omega`, the target ball `B_r`, the switch time `t_switch` and the stall
/// state, and its own copy of everything that depends on the target, so
/// [`Controller::set_target`] can move the goal of a running controller. Ticks allocate
/// nothing.
///
/// A tick at time `t` with state `x` and period `dt` commands
/// `xdot = f(x) + omega u(x)` (6) with the E3 law, `omega` the controller's current value
/// (1 from `t_switch` on), then advances `omega` over the tick exactly,
/// `omega <- c + (omega - c) e^(-gamma dt)` with `c = c(x)` held over the tick, so
/// `omega` stays in `[0, 1]` for any `dt > 0`. `t_switch` is `t_max`, or earlier when stall
/// handling fires.
///
/// Generic over how the model is held: `Controller<&CgmrModel>` from
/// [`CgmrModel::controller`], or e.g. `Controller<Arc<CgmrModel>>` from
/// [`Controller::new`] for a controller that owns a share of its model.
///
/// ```
/// # use cgmr_sim::CgmrConfig;
/// # let demos = cgmr_data::synthetic::SyntheticConfig::default().generate()?;
/// # let (model, _) = CgmrConfig::builder().components(1..=3).build()?.learn(&demos)?;
/// let dt = 0.001;
/// let mut x = vec![10.0, 5.0];
/// let mut controller = model.controller(&x)?;
/// let mut velocity = [0.0; 2];
/// for _ in 0..5000 {
///     let tick = controller.tick(&x, dt, &mut velocity)?;
///     assert!((0.0..=1.0).contains(&tick.omega));
///     // The robot: a velocity-controlled point.
///     x.iter_mut().zip(&velocity).for_each(|(x, v)| *x += dt * v);
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Controller<M: Deref<Target = CgmrModel>> {
    model: M,
    steering: Steering,
    ball: TargetBall,
    scratch: CgmrScratch,
    time: f64,
    omega: f64,
    /// The `omega` of the last command, for the stages of a multi-stage integrator.
    held_omega: f64,
    switch_time: f64,
    switched: bool,
    stalled: bool,
    /// Whether the commanded speed has reached the stall speed once (the motion got going).
    stall_armed: bool,
    /// `(dt, e^(-gamma dt))` of the last tick: a loop at a fixed rate computes it once.
    decay: (f64, f64),
}

impl CgmrModel {
    /// A controller for a motion from `start`, borrowing this model.
    ///
    /// # Errors
    /// As [`Controller::new`].
    pub fn controller(&self, start: &[f64]) -> Result<Controller<&CgmrModel>, SimError> {
        Controller::new(self, start)
    }
}

impl<M: Deref<Target = CgmrModel>> Controller<M> {
    /// A controller for a motion from `start` at time 0: the ball `B_r` gets the radius
    /// `ball_fraction` times the start's distance to the target, `omega(0) = c(start)`.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad start;
    /// [`SimError::Region`] if the ball's radius overflows.
    pub fn new(model: M, start: &[f64]) -> Result<Self, SimError> {
        let ball = model.ball_for(start)?;
        let mut controller = Controller {
            steering: model.steering.clone(),
            scratch: model.scratch(),
            ball,
            time: 0.0,
            omega: 0.0,
            held_omega: 0.0,
            switch_time: 0.0,
            switched: false,
            stalled: false,
            stall_armed: false,
            decay: (0.0, 1.0),
            model,
        };
        controller.begin(start);
        Ok(controller)
    }

    /// Starts a new motion from `start` at time 0, keeping the current target (the ball's
    /// radius is taken from the new start). Allocation-free.
    ///
    /// # Errors
    /// As [`Controller::new`]; the controller is unchanged.
    pub fn restart(&mut self, start: &[f64]) -> Result<(), SimError> {
        check_point("start", start, self.model.dim())?;
        let radius = self.model.activation.ball_fraction * distance(start, self.steering.target());
        self.ball.set_radius(radius)?;
        self.begin(start);
        Ok(())
    }

    fn begin(&mut self, start: &[f64]) {
        let model = &*self.model;
        let region = model.classify(start, &self.ball, &mut self.scratch);
        self.time = 0.0;
        self.omega = region.activation();
        self.held_omega = self.omega;
        self.switch_time = model.activation.t_max;
        self.switched = false;
        self.stalled = false;
        self.stall_armed = false;
    }

    /// Moves the target of the running controller (a moving goal). Time, `omega`,
    /// `t_switch` and the ball's radius are kept; the ball moves with the target.
    /// Allocation-free.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`], or
    /// [`SimError::OutOfRange`] for a target outside the model's limits; the controller is
    /// unchanged.
    pub fn set_target(&mut self, target: &[f64]) -> Result<(), SimError> {
        let model = &*self.model;
        model.check_target(target)?;
        self.ball.move_to(target)?;
        self.steering.retarget(&model.gmr, &model.gains, target);
        Ok(())
    }

    /// One control period: the commanded velocity at state `x` into `velocity`, then
    /// `omega` and the time advance by `dt`. Allocation-free.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] for a state or velocity buffer of the wrong length,
    /// [`CoreError::NonFinite`] for a non-finite state, [`CoreError::InvalidParameter`] for a
    /// `dt` that is not finite and positive; the controller is unchanged.
    #[inline]
    pub fn tick(&mut self, x: &[f64], dt: f64, velocity: &mut [f64]) -> Result<Tick, SimError> {
        let m = self.model.dim();
        // One cheap pass on the happy path; the error is worked out off it.
        let valid = velocity.len() == m
            && x.len() == m
            && x.iter().all(|v| v.is_finite())
            && dt > 0.0
            && dt.is_finite();
        if !valid {
            return Err(tick_error(m, x, dt, velocity));
        }
        Ok(self.tick_unchecked(x, dt, velocity))
    }

    /// [`Controller::tick`] for inputs the caller has checked.
    #[inline]
    pub(crate) fn tick_unchecked(&mut self, x: &[f64], dt: f64, velocity: &mut [f64]) -> Tick {
        let model = &*self.model;
        let t = self.time;
        if !self.switched && t >= self.switch_time * (1.0 - SWITCH_TIME_SLACK) {
            self.switched = true;
        }
        let (ball, current) = (&self.ball, if self.switched { 1.0 } else { self.omega });
        let mut region = Region::Contraction;
        let mut omega =
            model.field_then_control(&self.steering, x, velocity, &mut self.scratch, |ld| {
                region = model.area.classify(x, ld, ball);
                current
            });
        if !self.switched
            && let Some(stall_speed) = model.activation.stall_speed
        {
            let speed_sq: f64 = velocity.iter().map(|v| v * v).sum();
            if speed_sq >= stall_speed * stall_speed {
                self.stall_armed = true;
            } else if self.stall_armed && region == Region::Demonstration {
                // Errata E7: a stall inside D_r switches the controller on for good now.
                self.switch_time = t;
                self.switched = true;
                self.stalled = true;
                omega = 1.0;
                let responsibilities = self.scratch.gmr.responsibilities();
                self.steering.combine(
                    &model.gmr,
                    &model.gains,
                    x,
                    omega,
                    responsibilities,
                    velocity,
                );
            }
        }
        self.held_omega = omega;
        if self.switched {
            self.omega = 1.0;
        } else {
            let c = region.activation();
            if self.decay.0 != dt {
                self.decay = (dt, decay_factor(model.activation.gamma, dt));
            }
            self.omega = c + (self.omega - c) * self.decay.1;
        }
        self.time = t + dt;
        Tick {
            region,
            omega,
            time: t,
            switched: self.switched,
        }
    }

    /// The velocity the last tick's command law gives at another state `x` (same `omega`,
    /// same time): what the later stages of a multi-stage integrator (RK4) see over the
    /// tick. Does not advance anything.
    #[inline]
    pub(crate) fn held_velocity(&mut self, x: &[f64], velocity: &mut [f64]) {
        let (model, omega) = (&*self.model, self.held_omega);
        model.field_then_control(&self.steering, x, velocity, &mut self.scratch, |_| omega);
    }

    /// The model.
    pub fn model(&self) -> &CgmrModel {
        &self.model
    }

    /// The current target `x*`.
    pub fn target(&self) -> &[f64] {
        self.steering.target()
    }

    /// The target ball `B_r`.
    pub fn ball(&self) -> &TargetBall {
        &self.ball
    }

    /// The time (s) since the start: the start of the next tick.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// `omega` for the next tick.
    pub fn omega(&self) -> f64 {
        if self.switched { 1.0 } else { self.omega }
    }

    /// `t_switch`: `t_max`, or the time of a stall once one has switched the controller on.
    pub fn switch_time(&self) -> f64 {
        self.switch_time
    }

    /// Whether the controller is on for good (a tick at or after `t_switch` has run).
    pub fn is_switched(&self) -> bool {
        self.switched
    }

    /// Whether a stall switched the controller on before `t_max`.
    pub fn stalled(&self) -> bool {
        self.stalled
    }

    /// The distance from `x` to the current target in the certified norm (see
    /// [`CgmrModel::certified_distance`]).
    ///
    /// # Panics
    /// If `x.len()` is not the model's dimension.
    #[track_caller]
    pub fn certified_distance(&self, x: &[f64]) -> f64 {
        super::certified_norm(self.model.gains.config().measure(), x, self.target())
    }
}

/// `e^(-gamma dt)`, out of line: computed once per distinct `dt`, and kept out of the
/// tick so that the compiler does not evaluate it on every tick.
#[cold]
#[inline(never)]
fn decay_factor(gamma: f64, dt: f64) -> f64 {
    (-gamma * dt).exp()
}

/// The error of a tick whose inputs failed the quick check.
#[cold]
#[inline(never)]
fn tick_error(m: usize, x: &[f64], dt: f64, velocity: &[f64]) -> SimError {
    if velocity.len() != m {
        return CoreError::DimensionMismatch {
            what: "velocity buffer",
            expected: m,
            actual: velocity.len(),
        }
        .into();
    }
    if let Err(e) = check_point("state", x, m) {
        return e.into();
    }
    CoreError::InvalidParameter {
        parameter: "dt",
        value: dt,
        expected: "a finite value > 0",
    }
    .into()
}
