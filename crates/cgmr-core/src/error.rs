//! The error type shared by every crate for bad inputs, and the checks that produce it.

/// A bad input to a cgmr function: the shapes, values and settings every crate validates
/// the same way. Each crate's own error wraps it (`#[from]`), so a caller matching on, say,
/// a dimension mismatch writes the same pattern whichever crate reported it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// A point, target, start or matrix has the wrong dimension.
    #[error("{what} has dimension {actual}, expected {expected}")]
    DimensionMismatch {
        /// What was given.
        what: &'static str,
        /// The dimension required.
        expected: usize,
        /// The dimension given.
        actual: usize,
    },
    /// A buffer or array has the wrong number of values.
    #[error("{what} has {actual} values, expected {expected}")]
    LengthMismatch {
        /// What was given.
        what: &'static str,
        /// The number of values required.
        expected: usize,
        /// The number given.
        actual: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what} holds a non-finite value at index {index}")]
    NonFinite {
        /// What was given.
        what: &'static str,
        /// Index of the first non-finite value.
        index: usize,
    },
    /// A setting is out of its range.
    #[error("parameter `{parameter}` is {value}, expected {expected}")]
    InvalidParameter {
        /// The setting's name.
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A computation would exceed its configured work or memory budget (see
    /// [`crate::RolloutConfig`]); nothing was (or no more was) computed.
    #[error("{what} would need {required}, more than the budget of {budget}")]
    WorkBudget {
        /// What is counted: integration steps, samples kept, ...
        what: &'static str,
        /// How many would be needed (saturated at `u64::MAX`).
        required: u64,
        /// The budget.
        budget: u64,
    },
    /// An input that must hold at least one value holds none.
    #[error("{what} is empty")]
    Empty {
        /// What was given.
        what: &'static str,
    },
    /// Values that must be non-decreasing are not.
    #[error("{what} decreases at index {index}")]
    NotIncreasing {
        /// What was given.
        what: &'static str,
        /// Index of the first value smaller than its predecessor.
        index: usize,
    },
}

/// `value` as a count for [`CoreError::WorkBudget`]: rounded up, saturated at `u64::MAX`
/// (also for NaN and infinities, which only arise from overflowing products of sizes).
pub fn saturating_count(value: f64) -> u64 {
    if value.is_nan() || value >= u64::MAX as f64 {
        u64::MAX
    } else if value <= 0.0 {
        0
    } else {
        value.ceil() as u64
    }
}

/// Checks that `x` has `dim` values, all finite.
///
/// # Errors
/// [`CoreError::DimensionMismatch`] or [`CoreError::NonFinite`], naming `what`.
pub fn check_point(what: &'static str, x: &[f64], dim: usize) -> Result<(), CoreError> {
    if x.len() != dim {
        return Err(CoreError::DimensionMismatch {
            what,
            expected: dim,
            actual: x.len(),
        });
    }
    check_finite(what, x)
}

/// Checks that every value is finite.
///
/// # Errors
/// [`CoreError::NonFinite`] with the index of the first NaN or infinity.
pub fn check_finite(what: &'static str, values: &[f64]) -> Result<(), CoreError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(CoreError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Checks that `values` has exactly `expected` entries.
///
/// # Errors
/// [`CoreError::LengthMismatch`], naming `what`.
pub fn check_len(what: &'static str, values: &[f64], expected: usize) -> Result<(), CoreError> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(CoreError::LengthMismatch {
            what,
            expected,
            actual: values.len(),
        })
    }
}

/// Checks that a setting is finite and strictly positive.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming the setting.
pub fn check_positive(parameter: &'static str, value: f64) -> Result<(), CoreError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            parameter,
            value,
            expected: "a finite value > 0",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_first_problem() {
        assert_eq!(check_point("start", &[1.0, 2.0], 2), Ok(()));
        assert_eq!(
            check_point("start", &[1.0], 2),
            Err(CoreError::DimensionMismatch {
                what: "start",
                expected: 2,
                actual: 1
            })
        );
        assert_eq!(
            check_point("start", &[1.0, f64::NAN, f64::INFINITY], 3),
            Err(CoreError::NonFinite {
                what: "start",
                index: 1
            })
        );
        assert!(check_len("buffer", &[0.0; 3], 4).is_err());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(check_positive("dt", bad).is_err(), "{bad}");
        }
        let message = check_positive("dt", -1.0).unwrap_err().to_string();
        assert_eq!(message, "parameter `dt` is -1, expected a finite value > 0");
    }
}
