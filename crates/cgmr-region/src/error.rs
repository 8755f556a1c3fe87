//! The error type of the crate.

/// What can be wrong when building regions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RegionError {
    /// `alpha` must be in `(0, 1]` (paper equation (8)).
    #[error("alpha is {alpha}, expected a value in (0, 1]")]
    InvalidAlpha {
        /// The value given.
        alpha: f64,
    },
    /// The ball radius must be finite and non-negative.
    #[error("target-ball radius is {radius}, expected a finite value >= 0")]
    InvalidRadius {
        /// The value given.
        radius: f64,
    },
    /// A stored threshold `ln delta^k` is NaN or infinite.
    #[error("threshold of component {component} is {value}, expected a finite log-density")]
    InvalidThreshold {
        /// The component.
        component: usize,
        /// The value found.
        value: f64,
    },
    /// No training point was given.
    #[error("the demonstration area needs at least one training point")]
    NoTrainingPoints,
    /// A slice has the wrong length.
    #[error("{what} has length {actual}, expected {expected}")]
    LengthMismatch {
        /// What the slice holds.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// A NaN or infinite value.
    #[error("{what} holds a non-finite value at index {index}")]
    NonFinite {
        /// What the value belongs to.
        what: &'static str,
        /// Flat index of the first non-finite value.
        index: usize,
    },
}
