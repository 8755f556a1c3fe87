//! Rollout settings and the rollout of any vector field.

use serde::{Deserialize, Serialize};

use crate::error::{check_point, check_positive};
use crate::{CoreError, Integrator, Outcome, Stepper, Trajectory, VectorField};

/// When a rollout counts as arrived.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Tolerance {
    /// Euclidean distance to the target below this value.
    Absolute(f64),
    /// Below this fraction of the start's distance to the target.
    RelativeToStart(f64),
}

impl Tolerance {
    /// The absolute tolerance for a rollout starting `start_distance` from the target.
    pub fn resolve(self, start_distance: f64) -> f64 {
        match self {
            Tolerance::Absolute(t) => t,
            Tolerance::RelativeToStart(f) => f * start_distance,
        }
    }
}

/// Default time cap of a rollout of a field without a convergence certificate, in seconds.
pub const DEFAULT_FIELD_TIME_CAP: f64 = 60.0;

/// Default [`RolloutConfig::step_budget`]: at most ten million integration steps (sub-steps
/// included) per rollout, about 1-2 s of computing for a 2-D model with 10 components.
pub const DEFAULT_STEP_BUDGET: u64 = 10_000_000;

/// Default [`RolloutConfig::sample_budget`]: at most a million samples kept per rollout
/// (40 MB for a 3-D C-GMR rollout with its `omega` and regions).
pub const DEFAULT_SAMPLE_BUDGET: u64 = 1_000_000;

/// Settings of a rollout: step, scheme, stopping rule, work budget and thinning. Build with
/// [`RolloutConfig::builder`]; deserialising validates the same way.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RolloutSettings", into = "RolloutSettings")]
pub struct RolloutConfig {
    dt: f64,
    integrator: Integrator,
    tolerance: Tolerance,
    max_time: Option<f64>,
    step_budget: u64,
    sample_budget: u64,
    keep_every: u64,
}

/// The serialised form, validated by [`RolloutConfigBuilder::build`] when read.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct RolloutSettings {
    dt: f64,
    integrator: Integrator,
    tolerance: Tolerance,
    max_time: Option<f64>,
    #[serde(default = "default_step_budget")]
    step_budget: u64,
    #[serde(default = "default_sample_budget")]
    sample_budget: u64,
    #[serde(default = "default_keep_every")]
    keep_every: u64,
}

fn default_step_budget() -> u64 {
    DEFAULT_STEP_BUDGET
}
fn default_sample_budget() -> u64 {
    DEFAULT_SAMPLE_BUDGET
}
fn default_keep_every() -> u64 {
    1
}

impl TryFrom<RolloutSettings> for RolloutConfig {
    type Error = CoreError;
    fn try_from(s: RolloutSettings) -> Result<Self, CoreError> {
        RolloutConfigBuilder {
            config: RolloutConfig {
                dt: s.dt,
                integrator: s.integrator,
                tolerance: s.tolerance,
                max_time: s.max_time,
                step_budget: s.step_budget,
                sample_budget: s.sample_budget,
                keep_every: s.keep_every,
            },
        }
        .build()
    }
}

impl From<RolloutConfig> for RolloutSettings {
    fn from(c: RolloutConfig) -> Self {
        RolloutSettings {
            dt: c.dt,
            integrator: c.integrator,
            tolerance: c.tolerance,
            max_time: c.max_time,
            step_budget: c.step_budget,
            sample_budget: c.sample_budget,
            keep_every: c.keep_every,
        }
    }
}

/// Builder of [`RolloutConfig`]. Defaults: `dt = 0.002` s and explicit Euler (the paper's),
/// tolerance 1% of the start's distance to the target, the time cap chosen by the system
/// (for C-GMR, from its convergence certificate; for other fields
/// [`DEFAULT_FIELD_TIME_CAP`]), budgets [`DEFAULT_STEP_BUDGET`] and
/// [`DEFAULT_SAMPLE_BUDGET`], every sample kept.
#[derive(Clone, Debug)]
pub struct RolloutConfigBuilder {
    config: RolloutConfig,
}

impl Default for RolloutConfig {
    fn default() -> Self {
        RolloutConfig {
            dt: 0.002,
            integrator: Integrator::Euler,
            tolerance: Tolerance::RelativeToStart(0.01),
            max_time: None,
            step_budget: DEFAULT_STEP_BUDGET,
            sample_budget: DEFAULT_SAMPLE_BUDGET,
            keep_every: 1,
        }
    }
}

impl RolloutConfig {
    /// Starts from the defaults.
    pub fn builder() -> RolloutConfigBuilder {
        RolloutConfig::default().to_builder()
    }

    /// A builder holding these settings, to change some of them.
    pub fn to_builder(&self) -> RolloutConfigBuilder {
        RolloutConfigBuilder {
            config: self.clone(),
        }
    }

    /// Time step in seconds: the spacing of the recorded samples.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Integration scheme.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Arrival rule.
    pub fn tolerance(&self) -> Tolerance {
        self.tolerance
    }

    /// Explicit time cap, if any.
    pub fn max_time(&self) -> Option<f64> {
        self.max_time
    }

    /// The most integration steps (sub-steps included) one rollout may take.
    pub fn step_budget(&self) -> u64 {
        self.step_budget
    }

    /// The most samples one rollout may keep.
    pub fn sample_budget(&self) -> u64 {
        self.sample_budget
    }

    /// Every how many steps a sample is kept (the last sample is always kept).
    pub fn keep_every(&self) -> u64 {
        self.keep_every
    }

    /// Whether the sample after `step` recorded steps is kept (every
    /// [`RolloutConfig::keep_every`]-th; a rollout keeps its last sample as well).
    #[inline]
    pub fn keeps(&self, step: u64) -> bool {
        // Skip the division in the common case.
        self.keep_every == 1 || step.is_multiple_of(self.keep_every)
    }

    /// Checks that `steps` integration steps (sub-steps included; a real number, so that
    /// products of huge counts cannot wrap) fit [`RolloutConfig::step_budget`], and returns
    /// them as a count.
    ///
    /// # Errors
    /// [`CoreError::WorkBudget`] naming the steps.
    pub fn check_steps(&self, steps: f64) -> Result<u64, CoreError> {
        let required = crate::error::saturating_count(steps);
        if required > self.step_budget {
            return Err(CoreError::WorkBudget {
                what: "integration steps (sub-steps included)",
                required,
                budget: self.step_budget,
            });
        }
        Ok(required)
    }

    /// Checks that a rollout of `steps` recorded steps (`steps + 1` samples before
    /// thinning) keeps at most [`RolloutConfig::sample_budget`] samples.
    ///
    /// # Errors
    /// [`CoreError::WorkBudget`] naming the samples.
    pub fn check_samples(&self, steps: u64) -> Result<(), CoreError> {
        // Every keep_every-th sample, the first one, and the last one.
        let required = (steps / self.keep_every)
            .saturating_add(2)
            .min(steps.saturating_add(1));
        if required > self.sample_budget {
            return Err(CoreError::WorkBudget {
                what: "samples kept (raise keep_every)",
                required,
                budget: self.sample_budget,
            });
        }
        Ok(())
    }
}

impl RolloutConfigBuilder {
    /// Time step in seconds (> 0).
    pub fn dt(mut self, dt: f64) -> Self {
        self.config.dt = dt;
        self
    }

    /// Integration scheme.
    pub fn integrator(mut self, integrator: Integrator) -> Self {
        self.config.integrator = integrator;
        self
    }

    /// Arrival rule (its value > 0).
    pub fn tolerance(mut self, tolerance: Tolerance) -> Self {
        self.config.tolerance = tolerance;
        self
    }

    /// Time cap in seconds (> 0).
    pub fn max_time(mut self, max_time: f64) -> Self {
        self.config.max_time = Some(max_time);
        self
    }

    /// The most integration steps, sub-steps included, one rollout may take (>= 1).
    pub fn step_budget(mut self, steps: u64) -> Self {
        self.config.step_budget = steps;
        self
    }

    /// The most samples one rollout may keep (>= 2: the start and the end).
    pub fn sample_budget(mut self, samples: u64) -> Self {
        self.config.sample_budget = samples;
        self
    }

    /// Keep every `n`-th sample (>= 1) and the last one.
    pub fn keep_every(mut self, n: u64) -> Self {
        self.config.keep_every = n;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for a step, tolerance or cap that is not finite and
    /// positive, a step budget of 0, a sample budget below 2 or `keep_every` of 0.
    pub fn build(self) -> Result<RolloutConfig, CoreError> {
        let c = self.config;
        check_positive("dt", c.dt)?;
        match c.tolerance {
            Tolerance::Absolute(t) => check_positive("tolerance", t)?,
            Tolerance::RelativeToStart(f) => check_positive("tolerance", f)?,
        }
        if let Some(cap) = c.max_time {
            check_positive("max_time", cap)?;
        }
        let count = |parameter, value: u64, min: u64, expected| {
            if value >= min {
                Ok(())
            } else {
                Err(CoreError::InvalidParameter {
                    parameter,
                    value: value as f64,
                    expected,
                })
            }
        };
        count(
            "step_budget",
            c.step_budget,
            1,
            "a budget of 1 step or more",
        )?;
        count(
            "sample_budget",
            c.sample_budget,
            2,
            "a budget of 2 samples or more",
        )?;
        count("keep_every", c.keep_every, 1, "1 or more")?;
        Ok(c)
    }
}

/// Euclidean distance between two points of the same dimension.
#[inline]
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Rolls out any field from `start` until it is within the tolerance of `target` or the
/// time cap ([`DEFAULT_FIELD_TIME_CAP`] unless the config sets one) is reached, keeping
/// every [`RolloutConfig::keep_every`]-th sample and the last.
///
/// # Errors
/// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad start or target;
/// [`CoreError::WorkBudget`] (before any work) when the steps or the samples kept up to
/// the time cap would exceed the config's budgets.
pub fn rollout<F: VectorField>(
    field: &F,
    start: &[f64],
    target: &[f64],
    config: &RolloutConfig,
) -> Result<Trajectory, CoreError> {
    let m = field.dim();
    check_point("start", start, m)?;
    check_point("target", target, m)?;
    let tolerance = config.tolerance.resolve(distance(start, target));
    let cap = config.max_time.unwrap_or(DEFAULT_FIELD_TIME_CAP);
    let steps = config.check_steps((cap / config.dt).ceil())?;
    config.check_samples(steps)?;
    let mut scratch = field.scratch();
    let mut stepper = Stepper::new(config.integrator, m);
    let mut x = start.to_vec();
    let mut k1 = vec![0.0; m];
    let mut trajectory = Trajectory::new(m, tolerance);
    let mut n = 0;
    loop {
        let t = n as f64 * config.dt;
        let done = if !x.iter().all(|v| v.is_finite()) {
            Some(Outcome::Diverged)
        } else if distance(&x, target) <= tolerance {
            Some(Outcome::Converged)
        } else if n == steps {
            Some(Outcome::TimeCap)
        } else {
            None
        };
        if done.is_some() || config.keeps(n) {
            trajectory.push(t, &x);
        }
        if let Some(outcome) = done {
            trajectory.finish(outcome);
            return Ok(trajectory);
        }
        field.velocity(&x, &mut k1, &mut scratch);
        stepper.step(t, config.dt, &mut x, &k1, |_, y, out| {
            field.velocity(y, out, &mut scratch)
        });
        n += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_fields::Decay;

    #[test]
    fn euler_and_rk4_track_the_exponential() {
        for (integrator, tol) in [(Integrator::Euler, 1e-3), (Integrator::Rk4, 1e-10)] {
            let config = RolloutConfig::builder()
                .dt(0.01)
                .integrator(integrator)
                .tolerance(Tolerance::Absolute(1e-3))
                .build()
                .unwrap();
            let traj = rollout(&Decay, &[1.0, -2.0], &[0.0, 0.0], &config).unwrap();
            assert!(traj.converged());
            let i = 100; // t = 1
            let exact = (-1.0f64).exp();
            assert!(
                (traj.position(i)[0] - exact).abs() < tol * 2.0,
                "{integrator:?}"
            );
            assert!(distance(traj.last(), &[0.0, 0.0]) <= 1e-3);
        }
    }

    #[test]
    fn time_cap_and_bad_inputs() {
        let config = RolloutConfig::builder().max_time(0.1).build().unwrap();
        let traj = rollout(&Decay, &[1.0, 0.0], &[5.0, 0.0], &config).unwrap();
        assert_eq!(traj.outcome(), Outcome::TimeCap);
        assert!((traj.duration() - 0.1).abs() < 1e-9);
        assert!(matches!(
            rollout(&Decay, &[1.0], &[0.0, 0.0], &config),
            Err(CoreError::DimensionMismatch { what: "start", .. })
        ));
        assert!(matches!(
            rollout(&Decay, &[1.0, f64::NAN], &[0.0, 0.0], &config),
            Err(CoreError::NonFinite {
                what: "start",
                index: 1
            })
        ));
        assert!(RolloutConfig::builder().dt(0.0).build().is_err());
        assert!(
            RolloutConfig::builder()
                .tolerance(Tolerance::Absolute(f64::NAN))
                .build()
                .is_err()
        );
    }

    #[test]
    fn budgets_are_checked_before_any_work() {
        let config = RolloutConfig::builder()
            .dt(1e-300)
            .max_time(1.0)
            .build()
            .unwrap();
        assert!(matches!(
            rollout(&Decay, &[1.0, 0.0], &[0.0, 0.0], &config),
            Err(CoreError::WorkBudget {
                required: u64::MAX,
                budget: DEFAULT_STEP_BUDGET,
                ..
            })
        ));
        // A zero field with a huge cap and a tiny tolerance: refused, not 2 GiB of samples.
        let config = RolloutConfig::builder()
            .max_time(1e300)
            .tolerance(Tolerance::Absolute(1e-300))
            .build()
            .unwrap();
        assert!(matches!(
            rollout(&Decay, &[1.0, 0.0], &[5.0, 0.0], &config),
            Err(CoreError::WorkBudget { .. })
        ));
        // Within the step budget but over the sample budget, unless thinned.
        let config = RolloutConfig::builder()
            .dt(1e-3)
            .max_time(10.0)
            .sample_budget(1000)
            .tolerance(Tolerance::Absolute(1e-12))
            .build()
            .unwrap();
        assert!(matches!(
            rollout(&Decay, &[1.0, 0.0], &[5.0, 0.0], &config),
            Err(CoreError::WorkBudget {
                what: "samples kept (raise keep_every)",
                ..
            })
        ));
        let thinned = config.to_builder().keep_every(100).build().unwrap();
        let traj = rollout(&Decay, &[1.0, 0.0], &[5.0, 0.0], &thinned).unwrap();
        assert_eq!(traj.len(), 101);
    }

    #[test]
    fn thinning_keeps_every_nth_sample_and_the_last() {
        let full = RolloutConfig::builder()
            .dt(0.01)
            .tolerance(Tolerance::Absolute(1e-3))
            .build()
            .unwrap();
        let every = full.to_builder().keep_every(7).build().unwrap();
        let a = rollout(&Decay, &[1.0, -2.0], &[0.0, 0.0], &full).unwrap();
        let b = rollout(&Decay, &[1.0, -2.0], &[0.0, 0.0], &every).unwrap();
        assert_eq!(a.outcome(), b.outcome());
        assert_eq!(a.last(), b.last());
        assert_eq!(a.duration(), b.duration());
        let n = a.len() - 1;
        assert_eq!(b.len(), n / 7 + 1 + usize::from(!n.is_multiple_of(7)));
        for (j, i) in (0..a.len()).step_by(7).enumerate() {
            assert_eq!(b.position(j), a.position(i));
            assert_eq!(b.times()[j], a.times()[i]);
        }
    }

    #[test]
    fn deserialising_validates() {
        let good = serde_json::to_string(&RolloutConfig::default()).unwrap();
        assert_eq!(
            serde_json::from_str::<RolloutConfig>(&good).unwrap(),
            RolloutConfig::default()
        );
        // The budgets may be left out (older files); the defaults apply.
        let old =
            r#"{"dt":0.01,"integrator":"Euler","tolerance":{"Absolute":0.1},"max_time":null}"#;
        let c = serde_json::from_str::<RolloutConfig>(old).unwrap();
        assert_eq!(c.step_budget(), DEFAULT_STEP_BUDGET);
        assert_eq!(c.keep_every(), 1);
        for bad in [
            r#"{"dt":0.0,"integrator":"Euler","tolerance":{"Absolute":0.1},"max_time":null}"#,
            r#"{"dt":-0.1,"integrator":"Euler","tolerance":{"Absolute":0.1},"max_time":null}"#,
            r#"{"dt":0.1,"integrator":"Euler","tolerance":{"Absolute":0.1},"max_time":-1.0}"#,
            r#"{"dt":0.1,"integrator":"Euler","tolerance":{"RelativeToStart":0.0},"max_time":null}"#,
            r#"{"dt":0.1,"integrator":"Euler","tolerance":{"Absolute":0.1},"max_time":null,"keep_every":0}"#,
            r#"{"dt":0.1,"integrator":"Euler","tolerance":{"Absolute":0.1},"max_time":null,"step_budget":0}"#,
        ] {
            assert!(serde_json::from_str::<RolloutConfig>(bad).is_err(), "{bad}");
        }
    }
}
