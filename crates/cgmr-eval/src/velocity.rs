//! The velocity error V_e over all velocity samples of a motion's demonstrations.

use crate::error::{EvalError, Input, Metric};
use crate::path::{finite_or_overflow, validate_points};

/// The velocity error `V_e = sqrt( (1 / NT) * sum ||v_demo - v_pred||^2 )` over `NT`
/// velocity samples of dimension `dim`, stored row-major.
///
/// The benchmark's V_e is taken over all demonstrations of a motion together: feed them
/// one by one to a [`VelocityErrorAccumulator`] instead of calling this per demonstration.
/// Units: those of the velocities (mm/s on LASA).
///
/// # Errors
/// Those of [`VelocityErrorAccumulator::new`] and [`VelocityErrorAccumulator::add`], and
/// [`EvalError::Overflow`] if a difference of velocities exceeds `f64::MAX`.
pub fn velocity_error(
    dim: usize,
    demo_velocities: &[f64],
    predicted_velocities: &[f64],
) -> Result<f64, EvalError> {
    let mut accumulator = VelocityErrorAccumulator::new(dim)?;
    accumulator.add(demo_velocities, predicted_velocities)?;
    accumulator.finish()
}

/// Accumulates the squared velocity errors `||v_demo - v_pred||^2` of many demonstrations
/// and finishes with `V_e = sqrt(sum / count)` (see [`velocity_error`]).
///
/// The sum of squares is kept as `scale^2 * scaled_sum` (the scaled update of LAPACK's
/// `nrm2`), so it neither overflows nor underflows whatever the magnitude of the velocities.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityErrorAccumulator {
    dim: usize,
    scale: f64,
    scaled_sum_sq: f64,
    count: usize,
}

impl VelocityErrorAccumulator {
    /// An empty accumulator for velocities of dimension `dim`.
    ///
    /// # Errors
    /// [`EvalError::ZeroDimension`] if `dim == 0`.
    pub fn new(dim: usize) -> Result<Self, EvalError> {
        if dim == 0 {
            return Err(EvalError::ZeroDimension);
        }
        Ok(Self {
            dim,
            scale: 0.0,
            scaled_sum_sq: 0.0,
            count: 0,
        })
    }

    /// The dimension of the velocities.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The number of velocity samples added so far.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The sum of `||v_demo - v_pred||^2` so far (infinite if it exceeds `f64::MAX`, which
    /// does not affect [`finish`](Self::finish)).
    pub fn sum_sq(&self) -> f64 {
        if self.scale == 0.0 {
            0.0
        } else {
            self.scale * self.scale * self.scaled_sum_sq
        }
    }

    /// Adds the samples of one demonstration: row-major velocities, demonstrated and
    /// predicted at the same states, of the accumulator's dimension. On error nothing is added.
    ///
    /// # Errors
    /// [`EvalError::Empty`], [`EvalError::LengthNotMultipleOfDimension`] or
    /// [`EvalError::NonFiniteCoordinate`] (with `what` = [`Input::DemoVelocities`] or
    /// [`Input::PredictedVelocities`]), and [`EvalError::SampleCountMismatch`].
    pub fn add(
        &mut self,
        demo_velocities: &[f64],
        predicted_velocities: &[f64],
    ) -> Result<(), EvalError> {
        let demonstrated = validate_points(self.dim, demo_velocities, Input::DemoVelocities)?;
        let predicted =
            validate_points(self.dim, predicted_velocities, Input::PredictedVelocities)?;
        if demonstrated != predicted {
            return Err(EvalError::SampleCountMismatch {
                demonstrated,
                predicted,
            });
        }
        for (x, y) in demo_velocities.iter().zip(predicted_velocities) {
            self.add_squared(x - y);
        }
        self.count += demonstrated;
        Ok(())
    }

    /// Adds `term^2` to the scaled sum.
    fn add_squared(&mut self, term: f64) {
        let magnitude = term.abs();
        if magnitude == 0.0 {
            return;
        }
        if self.scale < magnitude {
            let ratio = self.scale / magnitude;
            self.scaled_sum_sq = 1.0 + self.scaled_sum_sq * ratio * ratio;
            self.scale = magnitude;
        } else {
            let ratio = magnitude / self.scale;
            self.scaled_sum_sq += ratio * ratio;
        }
    }

    /// Adds everything another accumulator has collected (e.g. from another thread).
    ///
    /// # Errors
    /// [`EvalError::DimensionMismatch`] (with `what` = [`Input::Accumulator`]) if the
    /// dimensions differ.
    pub fn merge(&mut self, other: &Self) -> Result<(), EvalError> {
        if other.dim != self.dim {
            return Err(EvalError::DimensionMismatch {
                what: Input::Accumulator,
                expected: self.dim,
                found: other.dim,
            });
        }
        let scale = self.scale.max(other.scale);
        if scale > 0.0 {
            let mine = self.scale / scale;
            let theirs = other.scale / scale;
            self.scaled_sum_sq =
                self.scaled_sum_sq * mine * mine + other.scaled_sum_sq * theirs * theirs;
            self.scale = scale;
        }
        self.count += other.count;
        Ok(())
    }

    /// `V_e = sqrt(sum_sq / count)`.
    ///
    /// # Errors
    /// [`EvalError::NoSamples`] if nothing was added, [`EvalError::Overflow`] if a velocity
    /// difference exceeded `f64::MAX`.
    pub fn finish(&self) -> Result<f64, EvalError> {
        if self.count == 0 {
            return Err(EvalError::NoSamples);
        }
        let rms = self.scale * (self.scaled_sum_sq / self.count as f64).sqrt();
        finite_or_overflow(rms, Metric::VelocityError)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(actual: f64, expected: f64, rel: f64) -> bool {
        (actual - expected).abs() <= rel * expected.abs().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn accumulator_rejects_bad_input_and_stays_unchanged() {
        let mut acc = VelocityErrorAccumulator::new(2).unwrap();
        assert_eq!(acc.finish(), Err(EvalError::NoSamples));
        assert_eq!(
            acc.add(&[1.0, 2.0], &[1.0, 2.0, 3.0, 4.0]),
            Err(EvalError::SampleCountMismatch {
                demonstrated: 1,
                predicted: 2
            })
        );
        assert!(matches!(
            acc.add(&[1.0, 2.0], &[1.0, f64::NAN]),
            Err(EvalError::NonFiniteCoordinate {
                what: Input::PredictedVelocities,
                point: 0,
                coordinate: 1,
                ..
            })
        ));
        assert_eq!(
            acc.add(&[], &[]),
            Err(EvalError::Empty {
                what: Input::DemoVelocities
            })
        );
        assert_eq!(acc.count(), 0);
        assert_eq!(acc.sum_sq(), 0.0);
        assert_eq!(
            VelocityErrorAccumulator::new(0),
            Err(EvalError::ZeroDimension)
        );
        let other = VelocityErrorAccumulator::new(3).unwrap();
        assert_eq!(
            acc.merge(&other),
            Err(EvalError::DimensionMismatch {
                what: Input::Accumulator,
                expected: 2,
                found: 3
            })
        );
    }

    #[test]
    fn accumulator_handles_huge_velocities() {
        let mut acc = VelocityErrorAccumulator::new(1).unwrap();
        acc.add(&[3e200, 4e200], &[0.0, 0.0]).unwrap();
        // sqrt((9 + 16) / 2) * 1e200, although the sum of squares is not representable.
        assert!(close(acc.finish().unwrap(), 12.5_f64.sqrt() * 1e200, 1e-15));
        assert_eq!(acc.sum_sq(), f64::INFINITY);
        let mut overflow = VelocityErrorAccumulator::new(1).unwrap();
        overflow.add(&[f64::MAX], &[-f64::MAX]).unwrap();
        assert_eq!(
            overflow.finish(),
            Err(EvalError::Overflow {
                metric: Metric::VelocityError
            })
        );
    }
}
