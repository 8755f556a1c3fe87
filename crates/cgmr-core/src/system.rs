//! The one interface a learned motion implements to be simulated, compared and benchmarked.

use crate::error::{check_len, check_point};
use crate::{CoreError, RolloutConfig, Trajectory, VectorField, rollout};

/// The error of a [`DynamicalSystem`] call: each method's own typed error, boxed (downcast
/// it to the crate's error type, e.g. `cgmr_core::CoreError` or `cgmr_sim::SimError`, to
/// match on it).
pub type SystemError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A rollout as a benchmark or a user records it.
#[derive(Debug, Clone, PartialEq)]
pub struct Reproduction {
    /// Times, positions and outcome.
    pub trajectory: Trajectory,
    /// Whether the system's own stall handling intervened before its normal schedule (only
    /// C-GMR with stall detection does this; `false` for every other system).
    pub stalled: bool,
}

/// A learned point-to-point motion: a target, the velocities it commands, and rollouts.
///
/// This is the trait a new method implements to be compared with the others (the benchmark
/// harness holds `Box<dyn DynamicalSystem>`). It is object-safe; per-call working memory is
/// made inside each call, so the batch methods suit evaluation, not a control loop (for
/// that use the method's own allocation-free API, e.g. a [`VectorField`]).
pub trait DynamicalSystem: Send + Sync {
    /// The state dimension `m`.
    fn dim(&self) -> usize;

    /// The target `x*` every rollout should reach.
    fn target(&self) -> &[f64];

    /// Rolls out from `start` with the step, scheme and tolerance of `config`. A system
    /// without a finite-time certificate applies its own time cap when `config` sets none.
    ///
    /// # Errors
    /// The method's error for a bad start (dimension, non-finite, too far for the method)
    /// or a rollout whose work would exceed the configured budget.
    fn reproduce(&self, start: &[f64], config: &RolloutConfig)
    -> Result<Reproduction, SystemError>;

    /// The velocities the system commands along `path` (`n x dim()` row-major positions of
    /// a motion that starts at the path's first point), written to `out` (same layout): what
    /// the velocity error `V_e` compares with the demonstrated velocities. A system whose
    /// field depends on the start (C-GMR's target ball) takes it from `path`'s first point.
    ///
    /// # Errors
    /// The method's error for buffers whose lengths do not fit `dim()`, non-finite
    /// positions, or a start the method cannot use.
    fn velocities_along(&self, path: &[f64], out: &mut [f64]) -> Result<(), SystemError>;
}

/// Checks a `(path, out)` pair for [`DynamicalSystem::velocities_along`]: whole rows of
/// `dim` finite values, at least one, and `out` the same length.
///
/// # Errors
/// [`CoreError::LengthMismatch`] or [`CoreError::NonFinite`].
pub fn check_path(path: &[f64], out: &[f64], dim: usize) -> Result<(), CoreError> {
    if dim == 0 || path.is_empty() || !path.len().is_multiple_of(dim) {
        return Err(CoreError::LengthMismatch {
            what: "path (whole rows of the state dimension, at least one)",
            expected: dim.max(1) * (path.len() / dim.max(1)).max(1),
            actual: path.len(),
        });
    }
    check_len("velocity buffer", out, path.len())?;
    check_point("path", path, path.len())
}

/// Evaluates `field` at every row of `path` into `out`, after [`check_path`].
///
/// # Errors
/// As [`check_path`].
pub fn field_velocities_along<F: VectorField>(
    field: &F,
    path: &[f64],
    out: &mut [f64],
) -> Result<(), CoreError> {
    let m = field.dim();
    check_path(path, out, m)?;
    let mut scratch = field.scratch();
    for (x, v) in path.chunks_exact(m).zip(out.chunks_exact_mut(m)) {
        field.velocity(x, v, &mut scratch);
    }
    Ok(())
}

/// A plain vector field with a target and a time cap: a [`DynamicalSystem`] for any field
/// without a finite-time certificate (the unstabilised GMR, SEDS, ...). Rollouts use the
/// config's time cap when it sets one, otherwise `time_cap`.
#[derive(Debug, Clone)]
pub struct FieldSystem<F> {
    field: F,
    target: Vec<f64>,
    time_cap: f64,
}

impl<F: VectorField> FieldSystem<F> {
    /// Wraps `field`, to be rolled out towards `target` for at most `time_cap` seconds.
    ///
    /// # Errors
    /// [`CoreError`] for a target of the wrong dimension or non-finite, or a time cap that
    /// is not finite and positive.
    pub fn new(field: F, target: Vec<f64>, time_cap: f64) -> Result<Self, CoreError> {
        check_point("target", &target, field.dim())?;
        crate::error::check_positive("time_cap", time_cap)?;
        Ok(FieldSystem {
            field,
            target,
            time_cap,
        })
    }

    /// The field.
    pub fn field(&self) -> &F {
        &self.field
    }

    /// The time cap used when a rollout's config sets none (s).
    pub fn time_cap(&self) -> f64 {
        self.time_cap
    }
}

impl<F> DynamicalSystem for FieldSystem<F>
where
    F: VectorField + Send + Sync,
{
    fn dim(&self) -> usize {
        self.field.dim()
    }

    fn target(&self) -> &[f64] {
        &self.target
    }

    fn reproduce(
        &self,
        start: &[f64],
        config: &RolloutConfig,
    ) -> Result<Reproduction, SystemError> {
        let capped;
        let config = match config.max_time() {
            Some(_) => config,
            None => {
                capped = config.to_builder().max_time(self.time_cap).build()?;
                &capped
            }
        };
        Ok(Reproduction {
            trajectory: rollout(&self.field, start, &self.target, config)?,
            stalled: false,
        })
    }

    fn velocities_along(&self, path: &[f64], out: &mut [f64]) -> Result<(), SystemError> {
        Ok(field_velocities_along(&self.field, path, out)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Outcome;

    use crate::test_fields::Decay;

    #[test]
    fn a_field_system_applies_its_cap_and_checks_paths() {
        let system = FieldSystem::new(Decay, vec![5.0, 0.0], 0.1).unwrap();
        let r = system
            .reproduce(&[1.0, 0.0], &RolloutConfig::default())
            .unwrap();
        assert_eq!(r.trajectory.outcome(), Outcome::TimeCap);
        assert!(r.trajectory.duration() <= 0.1 + 1e-12);
        let mut out = [0.0; 4];
        system
            .velocities_along(&[1.0, 2.0, 3.0, 4.0], &mut out)
            .unwrap();
        assert_eq!(out, [-1.0, -2.0, -3.0, -4.0]);
        assert!(
            system
                .velocities_along(&[1.0, 2.0, 3.0], &mut [0.0; 3])
                .is_err()
        );
        assert!(system.velocities_along(&[1.0, 2.0], &mut [0.0; 4]).is_err());
        assert!(
            system
                .velocities_along(&[1.0, f64::NAN], &mut [0.0; 2])
                .is_err()
        );
        assert!(FieldSystem::new(Decay, vec![0.0], 1.0).is_err());
        assert!(FieldSystem::new(Decay, vec![0.0, 0.0], 0.0).is_err());
    }
}
