//! The controlled C-GMR system, paper equations (6) and (7) with the target law of errata E3.

use cgmr_contraction::{GainConfig, GainSet, Measure, compute_gains};
use cgmr_gmm::io::{self, ModelKind};
use cgmr_gmm::{Gmr, GmrScratch};
use cgmr_region::{DemonstrationArea, Region, Regions, TargetBall};
use serde::{Deserialize, Serialize};

use cgmr_core::{
    CoreError, Outcome, RolloutConfig, Stepper, Trajectory, VectorField, check_point,
    check_positive as positive, distance,
};

use crate::SimError;
use crate::scales::Scales;

/// The kind tag of C-GMR model files (see [`cgmr_gmm::io`]).
pub const MODEL_KIND: ModelKind = ModelKind(*b"CGMR");

/// The activation law (7) and its options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Activation {
    /// Rate `gamma` (1/s) of `omegadot = -gamma (omega - c(x))`; `omega` follows `c(x)`
    /// within about `5 / gamma` s.
    pub gamma: f64,
    /// Time (s, from the rollout's start) from which `omega = 1`.
    pub t_max: f64,
    /// Radius of `B_r` as a fraction of the start's distance to the target.
    pub ball_fraction: f64,
    /// Stall handling beyond the paper (errata E7): when the speed falls below this value
    /// inside `D_r` before `t_max`, the controller is switched on for good at once, as if
    /// `t_max` had come. `None` is the paper's rule (wait for `t_max`).
    pub stall_speed: Option<f64>,
}

impl Activation {
    fn validate(&self) -> Result<(), SimError> {
        positive("gamma", self.gamma)?;
        positive("t_max", self.t_max)?;
        if !(self.ball_fraction >= 0.0 && self.ball_fraction.is_finite()) {
            return Err(CoreError::InvalidParameter {
                parameter: "ball_fraction",
                value: self.ball_fraction,
                expected: "a finite value >= 0",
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
/// With `omega = 1` the field is `sum_k h^k(x) (A^k + U^k)(x - x*)`, which contracts in the
/// norm of the gains' measure at the certified rate (Theorem 1); `omega = 1` from `t_max` on
/// makes every rollout converge (Theorem 2). The control law is errata E3's, which is what
/// makes a target other than the origin work.
///
/// Serialised through its parameters (mixture, gain settings, thresholds, target,
/// activation); loading recomputes the gains and checks every dimension, so a model file
/// cannot carry gains that do not stabilise its mixture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ModelParameters", into = "ModelParameters")]
pub struct CgmrModel {
    gmr: Gmr,
    gains: GainSet,
    area: DemonstrationArea,
    target: Vec<f64>,
    activation: Activation,
    scales: Scales,
    /// `A^k x* + b^k`, `K x m`.
    target_offsets: Vec<f64>,
    /// Largest `|diagonal|` of any `A^k` or `A^k + U^k`: explicit Euler contracts for steps
    /// up to its inverse.
    stiffness: f64,
    /// Hot-path copy for `m = 2` (empty otherwise), per component:
    /// `A` row-major (4), `b` (2), `diag U` (2), `A x* + b` (2).
    packed2: Vec<[f64; 10]>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct ModelParameters {
    gmr: Gmr,
    gain_config: GainConfig,
    area: DemonstrationArea,
    target: Vec<f64>,
    activation: Activation,
    scales: Scales,
}

impl TryFrom<ModelParameters> for CgmrModel {
    type Error = SimError;
    fn try_from(p: ModelParameters) -> Result<Self, SimError> {
        CgmrModel::new(
            p.gmr,
            &p.gain_config,
            p.area,
            p.target,
            p.activation,
            p.scales,
        )
    }
}

impl From<CgmrModel> for ModelParameters {
    fn from(m: CgmrModel) -> Self {
        ModelParameters {
            gain_config: m.gains.config().clone(),
            gmr: m.gmr,
            area: m.area,
            target: m.target,
            activation: m.activation,
            scales: m.scales,
        }
    }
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

/// A C-GMR rollout: the trajectory, and per sample `omega` and the region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CgmrRollout {
    /// Times and positions.
    pub trajectory: Trajectory,
    /// `omega` at every sample.
    pub omegas: Vec<f64>,
    /// Region at every sample.
    pub regions: Vec<Region>,
    /// The target ball used (radius from the start).
    pub ball: TargetBall,
    /// When the controller was switched on for good: `t_max`, or earlier on a stall.
    pub switch_time: f64,
    /// Whether a stall triggered the switch before `t_max`.
    pub stalled: bool,
    /// Euler/RK4 sub-steps per recorded step (more than 1 when `dt` exceeds the stability
    /// bound of the contracted system).
    pub substeps: usize,
}

impl CgmrModel {
    /// Assembles a model and computes its gains.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] if the GMR is not a field (`input != output`), or the
    /// target or area do not match it; [`SimError::Contraction`] if the gains cannot be
    /// computed; [`CoreError::InvalidParameter`] for a bad activation setting or scale;
    /// [`CoreError::NonFinite`] for a non-finite target.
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
        scales.validate(m)?;
        let k_count = gmr.n_components();
        let gains = compute_gains(gain_config, gmr.slopes(), m, k_count)?;
        let mut stiffness: f64 = 0.0;
        for k in 0..k_count {
            let (a, u) = (gmr.slope(k), gains.gains_of(k));
            for j in 0..m {
                stiffness = stiffness
                    .max(a[j * m + j].abs())
                    .max((a[j * m + j] + u[j]).abs());
            }
        }
        let mut model = CgmrModel {
            gmr,
            gains,
            area,
            target: Vec::new(),
            activation,
            scales,
            target_offsets: vec![0.0; k_count * m],
            stiffness,
            packed2: Vec::new(),
        };
        model.set_target(target);
        Ok(model)
    }

    fn set_target(&mut self, target: Vec<f64>) {
        let m = self.dim();
        for k in 0..self.gmr.n_components() {
            let out = &mut self.target_offsets[k * m..(k + 1) * m];
            self.gmr.component_prediction(k, &target, out);
        }
        self.target = target;
        if m == 2 {
            self.packed2 = (0..self.gmr.n_components())
                .map(|k| {
                    let (a, b, u) = (
                        self.gmr.slope(k),
                        self.gmr.offset(k),
                        self.gains.gains_of(k),
                    );
                    let c = &self.target_offsets[2 * k..2 * k + 2];
                    [a[0], a[1], a[2], a[3], b[0], b[1], u[0], u[1], c[0], c[1]]
                })
                .collect();
        }
    }

    /// The same model steered to another target `x*` (paper section 3.4, Fig. 9b). The
    /// gains do not depend on the target; only `A^k x* + b^k` is recomputed.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad target.
    pub fn with_target(&self, target: Vec<f64>) -> Result<Self, SimError> {
        check_point("target", &target, self.dim())?;
        let mut model = self.clone();
        model.set_target(target);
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

    /// The certified contraction rate `-max_k mu(A^k + U^k)` (1/s).
    pub fn certified_rate(&self) -> f64 {
        self.gains.contraction_rate()
    }

    /// The demonstration area.
    pub fn area(&self) -> &DemonstrationArea {
        &self.area
    }

    /// The target `x*`.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// The activation settings.
    pub fn activation(&self) -> &Activation {
        &self.activation
    }

    /// The scales of the demonstrations the model was learned from.
    pub fn scales(&self) -> &Scales {
        &self.scales
    }

    /// The default rollout settings for this model: the step from the demonstrations'
    /// sampling ([`Scales::rollout_dt`]), the other settings as [`RolloutConfig::default`].
    pub fn rollout_config(&self) -> RolloutConfig {
        self.scales.rollout_config()
    }

    /// The largest step for which explicit Euler on the contracted field (`omega = 1`)
    /// keeps the certified norm's contraction (`1 / max |diag(A^k + U^k)|`, and of `A^k`).
    pub fn max_stable_dt(&self) -> f64 {
        if self.stiffness > 0.0 {
            1.0 / self.stiffness
        } else {
            f64::INFINITY
        }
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
        assert_eq!(x.len(), self.dim(), "point has the wrong dimension");
        let e = x.iter().zip(&self.target).map(|(a, b)| a - b);
        match self.gains.config().measure() {
            Measure::L1 => e.map(f64::abs).sum(),
            Measure::LInf => e.fold(0.0, |m, v| m.max(v.abs())),
            Measure::L2 => e.map(|v| v * v).sum::<f64>().sqrt(),
            Measure::WeightedL1(w) => e.zip(w.as_slice()).map(|(v, w)| w * v.abs()).sum(),
            Measure::WeightedLInf(w) => e
                .zip(w.as_slice())
                .fold(0.0, |m, (v, w)| m.max(w * v.abs())),
        }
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
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad start.
    pub fn ball_for(&self, start: &[f64]) -> Result<TargetBall, SimError> {
        check_point("start", start, self.dim())?;
        Ok(TargetBall::from_start(
            start,
            self.target.clone(),
            self.activation.ball_fraction,
        )?)
    }

    /// The region of `x` given the target ball; evaluates the GMR into `scratch`.
    ///
    /// # Panics
    /// If a length does not match.
    #[track_caller]
    pub fn classify(&self, x: &[f64], ball: &TargetBall, scratch: &mut CgmrScratch) -> Region {
        self.gmr.evaluate(x, &mut scratch.gmr);
        self.region_of_evaluated(x, ball, &scratch.gmr)
    }

    #[inline]
    fn region_of_evaluated(&self, x: &[f64], ball: &TargetBall, scratch: &GmrScratch) -> Region {
        self.area.classify(x, scratch.log_densities(), ball)
    }

    /// The controlled velocity (6) with the E3 control law at `x` for a given `omega`,
    /// written into `out`; returns the region of `x` (classified from the same density
    /// evaluation). Allocation-free.
    ///
    /// # Panics
    /// If a length does not match the model.
    #[track_caller]
    pub fn controlled_velocity(
        &self,
        x: &[f64],
        omega: f64,
        ball: &TargetBall,
        out: &mut [f64],
        scratch: &mut CgmrScratch,
    ) -> Region {
        let m = self.dim();
        assert_eq!(out.len(), m, "output has the wrong dimension");
        self.gmr.evaluate(x, &mut scratch.gmr);
        let region = self.region_of_evaluated(x, ball, &scratch.gmr);
        self.combine(x, omega, scratch.gmr.responsibilities(), out);
        region
    }

    /// `sum_k h_k [A^k x + b^k + omega (U^k (x - x*) - (A^k x* + b^k))]`.
    #[inline]
    fn combine(&self, x: &[f64], omega: f64, responsibilities: &[f64], out: &mut [f64]) {
        let m = self.dim();
        if m == 2 {
            let (x0, x1) = (x[0], x[1]);
            let (e0, e1) = (x0 - self.target[0], x1 - self.target[1]);
            let (mut y0, mut y1) = (0.0, 0.0);
            for (c, &h) in self.packed2.iter().zip(responsibilities) {
                y0 += h * (c[0] * x0 + c[1] * x1 + c[4] + omega * (c[6] * e0 - c[8]));
                y1 += h * (c[2] * x0 + c[3] * x1 + c[5] + omega * (c[7] * e1 - c[9]));
            }
            out[0] = y0;
            out[1] = y1;
            return;
        }
        out.fill(0.0);
        for (k, &h) in responsibilities.iter().enumerate() {
            if h == 0.0 {
                continue;
            }
            let a = self.gmr.slope(k);
            let b = self.gmr.offset(k);
            let u = self.gains.gains_of(k);
            let offset = &self.target_offsets[k * m..(k + 1) * m];
            for r in 0..m {
                let row = &a[r * m..(r + 1) * m];
                let ax: f64 = row.iter().zip(x).map(|(a, xi)| a * xi).sum();
                let control = u[r] * (x[r] - self.target[r]) - offset[r];
                out[r] += h * (ax + b[r] + omega * control);
            }
        }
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

    /// The contracted system (`omega = 1`) as a [`VectorField`].
    pub fn contracted_field(&self) -> ContractedField<'_> {
        ContractedField { model: self }
    }

    /// The controlled system with `omega` at its steady state `c(x)` (0 in `D_r`, 1
    /// elsewhere) for the given target ball, as a [`VectorField`]: what the velocity error
    /// `V_e` evaluates for C-GMR (errata E5).
    pub fn steady_state_field(&self, ball: TargetBall) -> SteadyStateField<'_> {
        SteadyStateField { model: self, ball }
    }

    /// Rolls the controlled system (6)-(7) out from `start`.
    ///
    /// `omega(0) = c(start)`; before the switch time `omegadot = -gamma (omega - c(x))`,
    /// from it on `omega = 1`. The switch time is `t_max`, or (with stall handling) the
    /// first time the speed falls below `stall_speed` inside `D_r`. Each recorded step of
    /// `dt` is split into equal sub-steps when `dt` exceeds [`CgmrModel::max_stable_dt`].
    /// Without an explicit cap, the time cap is
    /// `t_max + 2 ln(max(e, d_0 / tol)) / rate + 5 / gamma` with `d_0` the start's certified
    /// distance: past the switch the certified distance shrinks by `e^-rate` per second.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad start.
    pub fn rollout(&self, start: &[f64], config: &RolloutConfig) -> Result<CgmrRollout, SimError> {
        let m = self.dim();
        let ball = self.ball_for(start)?;
        let start_distance = distance(start, &self.target);
        let tolerance = config.tolerance().resolve(start_distance);
        let rate = self.certified_rate();
        let gamma = self.activation.gamma;
        let cap = config.max_time().unwrap_or_else(|| {
            let ratio = (self.certified_distance(start) / tolerance).max(std::f64::consts::E);
            self.activation.t_max + 2.0 * ratio.ln() / rate + 5.0 / gamma
        });
        let dt = config.dt();
        let substeps = ((dt / self.max_stable_dt()).ceil() as usize).max(1);
        let sub_dt = dt / substeps as f64;
        let steps = (cap / dt).ceil() as usize;

        let mut scratch = self.scratch();
        let mut stepper = Stepper::new(config.integrator(), m + 1);
        let mut state = Vec::with_capacity(m + 1);
        state.extend_from_slice(start);
        state.push(self.classify(start, &ball, &mut scratch).activation());
        let mut k1 = vec![0.0; m + 1];
        let mut switch_time = self.activation.t_max;
        let mut stalled = false;
        let mut rollout = CgmrRollout {
            trajectory: Trajectory::new(m, tolerance),
            omegas: Vec::new(),
            regions: Vec::new(),
            ball,
            switch_time,
            stalled,
            substeps,
        };

        // d/dt [x, omega] at time t; returns the region of x.
        let derivative = |t: f64,
                          switch_time: f64,
                          y: &[f64],
                          out: &mut [f64],
                          scratch: &mut CgmrScratch,
                          ball: &TargetBall|
         -> Region {
            let (x, omega) = (&y[..m], y[m]);
            let omega = if t >= switch_time { 1.0 } else { omega };
            let region = self.controlled_velocity(x, omega, ball, &mut out[..m], scratch);
            out[m] = if t >= switch_time {
                0.0
            } else {
                -gamma * (omega - region.activation())
            };
            region
        };

        for n in 0..=steps {
            let t = n as f64 * dt;
            if t >= switch_time {
                state[m] = 1.0;
            }
            let mut region =
                derivative(t, switch_time, &state, &mut k1, &mut scratch, &rollout.ball);
            if let Some(stall_speed) = self.activation.stall_speed {
                let speed = k1[..m].iter().map(|v| v * v).sum::<f64>().sqrt();
                if t < switch_time && region == Region::Demonstration && speed < stall_speed {
                    switch_time = t;
                    stalled = true;
                    state[m] = 1.0;
                    region =
                        derivative(t, switch_time, &state, &mut k1, &mut scratch, &rollout.ball);
                }
            }
            rollout.trajectory.push(t, &state[..m]);
            rollout.omegas.push(state[m]);
            rollout.regions.push(region);
            if !state.iter().all(|v| v.is_finite()) {
                rollout.trajectory.finish(Outcome::Diverged);
                break;
            }
            if distance(&state[..m], &self.target) <= tolerance {
                rollout.trajectory.finish(Outcome::Converged);
                break;
            }
            if n == steps {
                rollout.trajectory.finish(Outcome::TimeCap);
                break;
            }
            for s in 0..substeps {
                let ts = t + s as f64 * sub_dt;
                if s > 0 {
                    derivative(
                        ts,
                        switch_time,
                        &state,
                        &mut k1,
                        &mut scratch,
                        &rollout.ball,
                    );
                }
                stepper.step(ts, sub_dt, &mut state, &k1, |tt, y, out| {
                    derivative(tt, switch_time, y, out, &mut scratch, &rollout.ball);
                });
            }
        }
        rollout.switch_time = switch_time;
        rollout.stalled = stalled;
        Ok(rollout)
    }

    /// Regions (demonstration area and target ball) for a rollout from `start`.
    ///
    /// # Errors
    /// As [`CgmrModel::ball_for`].
    pub fn regions_for(&self, start: &[f64]) -> Result<Regions, SimError> {
        Ok(Regions::new(self.area.clone(), self.ball_for(start)?)?)
    }

    /// Encodes the model in the project's model-file format (see [`cgmr_gmm::io`]).
    ///
    /// # Errors
    /// [`SimError::Gmm`] if encoding fails or exceeds the size limit.
    pub fn to_bytes(&self) -> Result<Vec<u8>, SimError> {
        Ok(io::to_bytes(self, MODEL_KIND)?)
    }

    /// Decodes and revalidates a model; a corrupt or hostile file gives an error.
    ///
    /// # Errors
    /// [`SimError::Gmm`] for a bad header, size, payload or trailing bytes (an inconsistent
    /// payload is reported through the decoder as well).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, SimError> {
        Ok(io::from_bytes(bytes, MODEL_KIND)?)
    }

    /// Saves the model to a file.
    ///
    /// # Errors
    /// As [`CgmrModel::to_bytes`], and I/O errors.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<(), SimError> {
        Ok(io::save(path, self, MODEL_KIND)?)
    }

    /// Loads a model from a file.
    ///
    /// # Errors
    /// As [`CgmrModel::from_bytes`], and I/O errors.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self, SimError> {
        Ok(io::load(path, MODEL_KIND)?)
    }
}

/// The contracted system (5) of a model as a field (`omega = 1`).
#[derive(Clone, Copy, Debug)]
pub struct ContractedField<'a> {
    model: &'a CgmrModel,
}

impl VectorField for ContractedField<'_> {
    type Scratch = CgmrScratch;
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn scratch(&self) -> CgmrScratch {
        self.model.scratch()
    }
    #[inline]
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut CgmrScratch) {
        self.model.contracted_velocity(x, out, scratch);
    }
}

/// The controlled system with `omega = c(x)` as a field (see
/// [`CgmrModel::steady_state_field`]).
#[derive(Clone, Debug)]
pub struct SteadyStateField<'a> {
    model: &'a CgmrModel,
    ball: TargetBall,
}

impl VectorField for SteadyStateField<'_> {
    type Scratch = CgmrScratch;
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn scratch(&self) -> CgmrScratch {
        self.model.scratch()
    }
    #[inline]
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut CgmrScratch) {
        let m = self.model;
        m.gmr.evaluate(x, &mut scratch.gmr);
        let omega = m
            .region_of_evaluated(x, &self.ball, &scratch.gmr)
            .activation();
        m.combine(x, omega, scratch.gmr.responsibilities(), out);
    }
}
