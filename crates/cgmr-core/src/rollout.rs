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

/// Settings of a rollout: step, scheme, stopping rule. Build with [`RolloutConfig::builder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutConfig {
    dt: f64,
    integrator: Integrator,
    tolerance: Tolerance,
    max_time: Option<f64>,
}

/// Builder of [`RolloutConfig`]. Defaults: `dt = 0.002` s and explicit Euler (the paper's),
/// tolerance 1% of the start's distance to the target, and the time cap chosen by the
/// system (for C-GMR, from its convergence certificate; for other fields
/// [`DEFAULT_FIELD_TIME_CAP`]).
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

    /// Time step in seconds.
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

    /// Validates the settings.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for a step, tolerance or cap that is not finite and
    /// positive.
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
/// time cap ([`DEFAULT_FIELD_TIME_CAP`] unless the config sets one) is reached.
///
/// # Errors
/// [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad start or target.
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
    let steps = (cap / config.dt).ceil() as usize;
    let mut scratch = field.scratch();
    let mut stepper = Stepper::new(config.integrator, m);
    let mut x = start.to_vec();
    let mut k1 = vec![0.0; m];
    let mut trajectory = Trajectory::new(m, tolerance);
    for n in 0..=steps {
        let t = n as f64 * config.dt;
        trajectory.push(t, &x);
        if !x.iter().all(|v| v.is_finite()) {
            trajectory.finish(Outcome::Diverged);
            return Ok(trajectory);
        }
        if distance(&x, target) <= tolerance {
            trajectory.finish(Outcome::Converged);
            return Ok(trajectory);
        }
        if n == steps {
            break;
        }
        field.velocity(&x, &mut k1, &mut scratch);
        stepper.step(t, config.dt, &mut x, &k1, |_, y, out| {
            field.velocity(y, out, &mut scratch)
        });
    }
    trajectory.finish(Outcome::TimeCap);
    Ok(trajectory)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `xdot = -x` in 2-D.
    struct Decay;
    impl VectorField for Decay {
        type Scratch = ();
        fn dim(&self) -> usize {
            2
        }
        fn scratch(&self) {}
        fn velocity(&self, x: &[f64], out: &mut [f64], _: &mut ()) {
            out[0] = -x[0];
            out[1] = -x[1];
        }
    }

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
}
