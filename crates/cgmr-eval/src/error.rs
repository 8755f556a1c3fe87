//! The crate's error type.

use std::fmt;

/// Which argument of a metric or statistic an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Input {
    /// A path of positions (see [`Path::new`](crate::Path::new)).
    Path,
    /// The target point of [`final_distance`](crate::final_distance).
    Target,
    /// Sample times (of [`duration`](crate::duration) or a [`TimedPath`](crate::TimedPath)).
    Times,
    /// The demonstrated velocities of a velocity error.
    DemoVelocities,
    /// The predicted velocities of a velocity error.
    PredictedVelocities,
    /// Another [`VelocityErrorAccumulator`](crate::VelocityErrorAccumulator) being merged.
    Accumulator,
    /// The values summarised by [`quantile`](crate::quantile) or
    /// [`Summary::from_values`](crate::Summary::from_values).
    Values,
}

impl fmt::Display for Input {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Path => "path",
            Self::Target => "target",
            Self::Times => "sample times",
            Self::DemoVelocities => "demonstrated velocities",
            Self::PredictedVelocities => "predicted velocities",
            Self::Accumulator => "merged accumulator",
            Self::Values => "values",
        })
    }
}

/// A metric whose result did not fit in an `f64`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Metric {
    /// [`dtw_distance`](crate::dtw_distance) / [`dtw_path`](crate::dtw_path) (DTWD).
    DtwDistance,
    /// The area after DTW ([`dtw_area`](crate::dtw_area)).
    DtwArea,
    /// The swept error area ([`swept_error_area`](crate::swept_error_area)).
    SweptErrorArea,
    /// The velocity error V_e.
    VelocityError,
    /// [`final_distance`](crate::final_distance).
    FinalDistance,
    /// [`duration`](crate::duration).
    Duration,
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::DtwDistance => "DTW distance",
            Self::DtwArea => "area after DTW",
            Self::SweptErrorArea => "swept error area",
            Self::VelocityError => "velocity error",
            Self::FinalDistance => "final distance",
            Self::Duration => "duration",
        })
    }
}

/// Everything that can go wrong when computing a metric or a statistic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The dimension of the points is zero.
    #[error("the dimension of the points must be at least 1")]
    ZeroDimension,
    /// An input has no points or values at all.
    #[error("no data in the {what}")]
    Empty {
        /// The empty input.
        what: Input,
    },
    /// A flat row-major array whose length is not a multiple of the dimension.
    #[error("{len} numbers in the {what}: not a multiple of the dimension {dim}")]
    LengthNotMultipleOfDimension {
        /// The malformed input.
        what: Input,
        /// The number of `f64` values given.
        len: usize,
        /// The dimension of one point.
        dim: usize,
    },
    /// A coordinate of a point is NaN or infinite.
    #[error("in the {what}, point {point} coordinate {coordinate} is {value}, not a finite number")]
    NonFiniteCoordinate {
        /// The input holding the value.
        what: Input,
        /// Index of the point (row).
        point: usize,
        /// Index of the coordinate inside the point.
        coordinate: usize,
        /// The offending value.
        value: f64,
    },
    /// A scalar value (a time, a value to summarise) is NaN or infinite.
    #[error("in the {what}, value {index} is {value}, not a finite number")]
    NonFiniteValue {
        /// The input holding the value.
        what: Input,
        /// Index of the value.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Two inputs that must have the same dimension do not.
    #[error("dimension {found} in the {what}, expected {expected}")]
    DimensionMismatch {
        /// The input with the unexpected dimension.
        what: Input,
        /// The dimension required by the other input.
        expected: usize,
        /// The dimension found.
        found: usize,
    },
    /// Demonstrated and predicted velocities have different numbers of samples.
    #[error("{demonstrated} demonstrated velocity samples but {predicted} predicted ones")]
    SampleCountMismatch {
        /// Number of demonstrated velocity samples.
        demonstrated: usize,
        /// Number of predicted velocity samples.
        predicted: usize,
    },
    /// Paths passed to [`DtwAlignment::area_between`](crate::DtwAlignment::area_between)
    /// are not the ones the alignment was computed for.
    #[error(
        "the alignment was computed for paths of {expected_points:?} points \
         and dimension {expected_dim}, got {found_points:?} points and dimension {found_dim}"
    )]
    AlignmentMismatch {
        /// Point counts `(first, second)` the alignment was computed for.
        expected_points: (usize, usize),
        /// Dimension the alignment was computed for.
        expected_dim: usize,
        /// Point counts `(first, second)` given.
        found_points: (usize, usize),
        /// Dimension given.
        found_dim: usize,
    },
    /// The back-pointers of a DTW path between these curves exceed
    /// [`MAX_ALIGNMENT_CELLS`](crate::MAX_ALIGNMENT_CELLS) or could not be allocated.
    #[error(
        "a DTW path between {first} and {second} points is too large \
         (at most 2^32 cells; resample the curves or use the distance alone)"
    )]
    AlignmentTooLarge {
        /// Points in the first path.
        first: usize,
        /// Points in the second path.
        second: usize,
    },
    /// A [`TimedPath`](crate::TimedPath) with a number of times other than its points.
    #[error("{times} sample times for a path of {points} points")]
    TimesLengthMismatch {
        /// Points in the path.
        points: usize,
        /// Times given.
        times: usize,
    },
    /// Sample times go backwards.
    #[error("sample time {index} ({current}) is earlier than the previous one ({previous})")]
    TimesDecreasing {
        /// Index of the earlier-than-previous time.
        index: usize,
        /// The time before it.
        previous: f64,
        /// The offending time.
        current: f64,
    },
    /// A quantile level outside `[0, 1]` (or NaN).
    #[error("quantile level {q} is outside [0, 1]")]
    QuantileOutOfRange {
        /// The offending level.
        q: f64,
    },
    /// [`VelocityErrorAccumulator::finish`](crate::VelocityErrorAccumulator::finish) was called
    /// before any sample was added.
    #[error("the velocity error of no samples is undefined: add at least one sample")]
    NoSamples,
    /// A metric's exact value is larger than the largest finite `f64`.
    #[error("the {metric} overflows f64 (inputs of too large magnitude)")]
    Overflow {
        /// The metric that overflowed.
        metric: Metric,
    },
}
