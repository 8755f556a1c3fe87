//! The controlled C-GMR system, paper equations (6) and (7) with the target law of errata E3:
//! the model (this file), its target-dependent arrays (`steering`), the validity limits and
//! the Euler step bound (`limits`), the online controller (`controller`), rollouts built on
//! it (`rollout`), the model as a vector field (`field`) and model files (`file`).

mod controller;
mod field;
mod file;
pub mod limits;
mod rollout;
mod steering;

use cgmr_contraction::{GainConfig, GainSet, Measure, compute_gains};
use cgmr_gmm::{Gmr, GmrScratch};
use cgmr_region::{DemonstrationArea, Region, Regions, TargetBall};
use serde::{Deserialize, Serialize};

use cgmr_core::{CoreError, RolloutConfig, check_point, check_positive as positive};

use crate::SimError;
use crate::scales::Scales;
use limits::{MixtureScales, StepBound};
use steering::Steering;

pub use controller::{Controller, Tick};
pub use field::{ControlledField, OmegaMode};
pub use file::MODEL_KIND;
pub use rollout::CgmrRollout;

/// The activation law (7) and its options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Activation {
    /// Rate `gamma` (1/s) of `omegadot = -gamma (omega - c(x))`; `omega` follows `c(x)`
    /// within about `5 / gamma` s. Any finite value > 0 is safe: `omega` is updated
    /// exactly, so it stays in `[0, 1]` for every step.
    pub gamma: f64,
    /// Time (s, from the rollout's start) from which `omega = 1`.
    pub t_max: f64,
    /// Radius of `B_r` as a fraction (in `[0, 1]`) of the start's distance to the target.
    pub ball_fraction: f64,
    /// Stall handling beyond the paper (errata E7): once the commanded speed has reached
    /// this value (the motion has got going), a later speed below it inside `D_r` before
    /// `t_max` switches the controller on for good at once, as if `t_max` had come. `None`
    /// is the paper's rule (wait for `t_max`).
    pub stall_speed: Option<f64>,
}

impl Activation {
    fn validate(&self) -> Result<(), SimError> {
        positive("gamma", self.gamma)?;
        positive("t_max", self.t_max)?;
        if !(0.0..=1.0).contains(&self.ball_fraction) {
            return Err(CoreError::InvalidParameter {
                parameter: "ball_fraction",
                value: self.ball_fraction,
                expected: "a value in [0, 1] (the ball reaches at most the start)",
            }
            .into());
        }
        if let Some(speed) = self.stall_speed {
            positive("stall_speed", speed)?;
        }
        Ok(())
    }
}

/// A learned, stabilised C-GMR model:
/// `xdot = f(x) + omega * sum_k h^k(x) [U^k (x - x*) - (A^k x* + b^k)]`,
/// with `f` the GMR field (1), diagonal gains `U^k` certified by
/// `max_k mu(A^k + U^k) <= -rate`, and `omega` from the activation law (7).
///
/// With `omega = 1` the field is `sum_k h^k(x) (A^k + U^k)(x - x*)`. It is not a contracting
/// field (its Jacobian has the extra terms `sum_k (A^k + U^k)(x - x*) grad h^k(x)^T`), but
/// every trajectory converges to `x*` at the certified rate in the norm of the gains'
/// measure: with the weights frozen along the trajectory the system is linear and
/// contracting (partial contraction, Theorem 1). `omega = 1` from `t_max` on makes every
/// rollout converge (Theorem 2). The control law is errata E3's, which is what makes a
/// target other than the origin work.
///
/// Run it online with a [`Controller`] ([`CgmrModel::controller`]), offline with
/// [`CgmrModel::rollout`] (which drives a controller).
///
/// Serialised through its parameters (mixture, gain settings, thresholds, target,
/// activation); loading recomputes the gains and checks every dimension and every derived
/// quantity against [`limits`], so a model file cannot carry gains that do not stabilise
/// its mixture, nor numbers a rollout cannot use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "file::ModelParameters", into = "file::ModelParameters")]
pub struct CgmrModel {
    gmr: Gmr,
    gains: GainSet,
    area: DemonstrationArea,
    activation: Activation,
    steering: Steering,
    mixture_scales: MixtureScales,
    scales: Scales,
    step: StepBound,
}

/// Working memory of a [`CgmrModel`] evaluation.
#[derive(Clone, Debug)]
pub struct CgmrScratch {
    gmr: GmrScratch,
}

impl CgmrScratch {
    /// The GMR part: input log-densities and responsibilities of the last evaluated point.
    pub fn gmr(&self) -> &GmrScratch {
        &self.gmr
    }
}

impl CgmrModel {
    /// Assembles a model, computes its gains and validates everything derived from them.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] if the GMR is not a field (`input != output`), or the
    /// target or area do not match it; [`SimError::Contraction`] if the gains cannot be
    /// computed; [`CoreError::InvalidParameter`] for a bad activation setting or scale;
    /// [`CoreError::NonFinite`] for a non-finite target or derived offset;
    /// [`SimError::OutOfRange`] for positions, velocities or time scales outside the
    /// documented [`limits`].
    pub fn new(
        gmr: Gmr,
        gain_config: &GainConfig,
        area: DemonstrationArea,
        target: Vec<f64>,
        activation: Activation,
        scales: Scales,
    ) -> Result<Self, SimError> {
        let m = gmr.input_dim();
        if gmr.output_dim() != m {
            return Err(CoreError::DimensionMismatch {
                what: "GMR output (a velocity field needs output = input dimension)",
                expected: m,
                actual: gmr.output_dim(),
            }
            .into());
        }
        if area.log_thresholds().len() != gmr.n_components() {
            return Err(SimError::InconsistentModel {
                what: "the demonstration area has a threshold count other than the mixture's component count",
            });
        }
        check_point("target", &target, m)?;
        activation.validate()?;
        let mixture_scales = MixtureScales::of(&gmr)?;
        limits::check_means(&gmr, &mixture_scales)?;
        limits::check_target(&gmr, &mixture_scales, &target)?;
        scales.validate(m)?;
        let gains = compute_gains(gain_config, gmr.slopes(), m, gmr.n_components())?;
        let step = StepBound::of(&gmr, &gains)?;
        step.check(activation.t_max)?;
        let steering = Steering::new(&gmr, &gains, &target);
        Ok(CgmrModel {
            gmr,
            gains,
            area,
            activation,
            steering,
            mixture_scales,
            scales,
            step,
        })
    }

    /// Checks a target for this model: dimension, finite, within the [`limits`], and
    /// `A^k x* + b^k` finite. Allocation-free.
    fn check_target(&self, target: &[f64]) -> Result<(), SimError> {
        check_point("target", target, self.dim())?;
        limits::check_target(&self.gmr, &self.mixture_scales, target)
    }

    /// The same model steered to another target `x*` (paper section 3.4, Fig. 9b). The
    /// gains do not depend on the target; only `A^k x* + b^k` is recomputed. A running
    /// [`Controller`] moves its own target with [`Controller::set_target`].
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad target,
    /// [`SimError::OutOfRange`] for one outside the [`limits`].
    pub fn with_target(&self, target: Vec<f64>) -> Result<Self, SimError> {
        self.check_target(&target)?;
        let mut model = self.clone();
        model.steering.retarget(&model.gmr, &model.gains, &target);
        Ok(model)
    }

    /// State dimension `m`.
    pub fn dim(&self) -> usize {
        self.gmr.input_dim()
    }

    /// The regression behind the field.
    pub fn gmr(&self) -> &Gmr {
        &self.gmr
    }

    /// The gains `U^k` and their certificate.
    pub fn gains(&self) -> &GainSet {
        &self.gains
    }

    /// The certified convergence rate `-max_k mu(A^k + U^k)` (1/s).
    pub fn certified_rate(&self) -> f64 {
        self.gains.contraction_rate()
    }

    /// The demonstration area.
    pub fn area(&self) -> &DemonstrationArea {
        &self.area
    }

    /// The target `x*`.
    pub fn target(&self) -> &[f64] {
        self.steering.target()
    }

    /// The activation settings.
    pub fn activation(&self) -> &Activation {
        &self.activation
    }

    /// The scales of the demonstrations the model was learned from (the source of its
    /// defaults with units).
    pub fn scales(&self) -> &Scales {
        &self.scales
    }

    /// The default rollout settings for this model: the step from the demonstrations'
    /// sampling ([`Scales::rollout_dt`]), the other settings as [`RolloutConfig::default`].
    pub fn rollout_config(&self) -> RolloutConfig {
        self.scales.rollout_config()
    }

    /// The model's length scale: the largest input standard deviation of any component
    /// (what the position [`limits`] are relative to).
    pub fn length_scale(&self) -> f64 {
        self.mixture_scales.length
    }

    /// The largest explicit-Euler step for which the contracted system (`omega = 1`) keeps
    /// the certificate in discrete time (see `docs/method.md`, "Discrete time"):
    /// `1 / max |diag|` over every `A^k + U^k` and `A^k` for the line measures
    /// (`mu_1`, `mu_inf`, weighted), `rate / max_k |A^k + U^k|_2^2` (and the learned
    /// field's `1 / max |diag A^k|`) for `mu_2`. Rollouts split longer steps into sub-steps.
    pub fn max_stable_dt(&self) -> f64 {
        self.step.max_dt
    }

    /// Distance from `x` to the target in the norm whose induced measure certifies the
    /// gains: `l1` for `mu_1`, `l_inf` for `mu_inf`, Euclidean for `mu_2`, `|W (x - x*)|`
    /// for the weighted measures. With `omega = 1` it decays at least at
    /// [`CgmrModel::certified_rate`].
    ///
    /// # Panics
    /// If `x.len() != dim()`.
    #[track_caller]
    pub fn certified_distance(&self, x: &[f64]) -> f64 {
        certified_norm(self.gains.config().measure(), x, self.target())
    }

    /// Fresh working memory.
    pub fn scratch(&self) -> CgmrScratch {
        CgmrScratch {
            gmr: self.gmr.scratch(),
        }
    }

    /// The target ball of a rollout from `start` (radius `ball_fraction` times the distance
    /// from `start` to the target).
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad start;
    /// [`SimError::Region`] if the radius overflows.
    pub fn ball_for(&self, start: &[f64]) -> Result<TargetBall, SimError> {
        check_point("start", start, self.dim())?;
        Ok(TargetBall::from_start(
            start,
            self.target().to_vec(),
            self.activation.ball_fraction,
        )?)
    }

    /// The region of `x` given the target ball; evaluates the GMR into `scratch`.
    ///
    /// # Panics
    /// If a length does not match.
    #[inline]
    #[track_caller]
    pub fn classify(&self, x: &[f64], ball: &TargetBall, scratch: &mut CgmrScratch) -> Region {
        self.gmr.evaluate(x, &mut scratch.gmr);
        self.area.classify(x, scratch.gmr.log_densities(), ball)
    }

    /// The controlled velocity (6) with the E3 control law at `x` for a given `omega`,
    /// written into `out`; returns the region of `x` (classified from the same density
    /// evaluation). Allocation-free. A [`Controller`] runs the activation law (7) on top.
    ///
    /// # Panics
    /// If a length does not match the model.
    #[inline]
    #[track_caller]
    pub fn controlled_velocity(
        &self,
        x: &[f64],
        omega: f64,
        ball: &TargetBall,
        out: &mut [f64],
        scratch: &mut CgmrScratch,
    ) -> Region {
        assert_eq!(out.len(), self.dim(), "output has the wrong dimension");
        let mut region = Region::Contraction;
        self.field_then_control(&self.steering, x, out, scratch, |log_densities| {
            region = self.area.classify(x, log_densities, ball);
            omega
        });
        region
    }

    /// The one implementation of the command law's order: the learned field `f(x)` into
    /// `out` first (`Gmr::predict`, which leaves the log-densities and responsibilities in
    /// `scratch`), then, unless `omega_of(log-densities)` is exactly 0, the controlled
    /// velocity (6) in its place. So wherever the controller is off, every path (the online
    /// controller, rollouts, batched velocities) gives the learned field bit for bit.
    /// Returns the `omega` used. `steering` holds the target (the model's, or a
    /// controller's own).
    #[inline]
    pub(crate) fn field_then_control(
        &self,
        steering: &Steering,
        x: &[f64],
        out: &mut [f64],
        scratch: &mut CgmrScratch,
        omega_of: impl FnOnce(&[f64]) -> f64,
    ) -> f64 {
        self.gmr.predict(x, out, &mut scratch.gmr);
        let omega = omega_of(scratch.gmr.log_densities());
        if omega != 0.0 {
            let responsibilities = scratch.gmr.responsibilities();
            steering.combine(&self.gmr, &self.gains, x, omega, responsibilities, out);
        }
        omega
    }

    #[inline]
    fn combine(&self, x: &[f64], omega: f64, responsibilities: &[f64], out: &mut [f64]) {
        self.steering
            .combine(&self.gmr, &self.gains, x, omega, responsibilities, out);
    }

    /// Velocity of the fully contracted system (5) (`omega = 1`):
    /// `sum_k h^k(x) (A^k + U^k)(x - x*)`. Allocation-free.
    ///
    /// # Panics
    /// If a length does not match the model.
    #[track_caller]
    pub fn contracted_velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut CgmrScratch) {
        assert_eq!(out.len(), self.dim(), "output has the wrong dimension");
        self.gmr.evaluate(x, &mut scratch.gmr);
        self.combine(x, 1.0, scratch.gmr.responsibilities(), out);
    }

    /// Regions (demonstration area and target ball) for a rollout from `start`.
    ///
    /// # Errors
    /// As [`CgmrModel::ball_for`].
    pub fn regions_for(&self, start: &[f64]) -> Result<Regions, SimError> {
        Ok(Regions::new(self.area.clone(), self.ball_for(start)?)?)
    }
}

/// `|x - target|` in the norm of `measure`.
#[track_caller]
fn certified_norm(measure: &Measure, x: &[f64], target: &[f64]) -> f64 {
    assert_eq!(x.len(), target.len(), "point has the wrong dimension");
    let e = x.iter().zip(target).map(|(a, b)| a - b);
    match measure {
        Measure::L1 => e.map(f64::abs).sum(),
        Measure::LInf => e.fold(0.0, |m, v| m.max(v.abs())),
        Measure::L2 => e.map(|v| v * v).sum::<f64>().sqrt(),
        Measure::WeightedL1(w) => e.zip(w.as_slice()).map(|(v, w)| w * v.abs()).sum(),
        Measure::WeightedLInf(w) => e
            .zip(w.as_slice())
            .fold(0.0, |m, (v, w)| m.max(w * v.abs())),
    }
}
