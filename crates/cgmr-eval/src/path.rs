//! The validated, borrowed views the metrics read: [`Path`] (positions) and [`TimedPath`]
//! (positions with their sample times).

use std::slice::ChunksExact;

use crate::error::{EvalError, Input, Metric};

/// A validated, borrowed curve: `num_points` points of dimension `dim`, stored row-major
/// (`data[i * dim + k]` is coordinate `k` of point `i`).
///
/// This is a view for the metrics, not a trajectory type of its own: a rollout is a
/// [`cgmr_core::Trajectory`], whose positions [`Path::of_trajectory`] borrows.
/// Construction checks once that `dim >= 1`, that there is at least one point, that the
/// length is a multiple of `dim` and that every coordinate is finite; the metrics then read
/// it without further checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Path<'a> {
    dim: usize,
    data: &'a [f64],
}

impl<'a> Path<'a> {
    /// Validates `data` as row-major points of dimension `dim`.
    ///
    /// # Errors
    /// [`EvalError::ZeroDimension`], [`EvalError::Empty`],
    /// [`EvalError::LengthNotMultipleOfDimension`] or [`EvalError::NonFiniteCoordinate`]
    /// (all with `what` = [`Input::Path`]).
    pub fn new(dim: usize, data: &'a [f64]) -> Result<Self, EvalError> {
        validate_points(dim, data, Input::Path)?;
        Ok(Self { dim, data })
    }

    /// The positions of a rollout, up to its last finite sample (a diverged rollout ends on
    /// a non-finite one).
    ///
    /// # Errors
    /// As [`Path::new`]; [`EvalError::Empty`] when no sample is finite.
    pub fn of_trajectory(trajectory: &'a cgmr_core::Trajectory) -> Result<Self, EvalError> {
        let dim = trajectory.dim();
        let finite = finite_prefix(dim, trajectory.positions());
        Self::new(dim, &trajectory.positions()[..finite * dim])
    }

    /// The dimension of each point.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The number of points (always at least 1).
    pub fn num_points(&self) -> usize {
        self.data.len() / self.dim
    }

    /// The underlying row-major data.
    pub fn as_slice(&self) -> &'a [f64] {
        self.data
    }

    /// Point `index` as a slice of length [`dim`](Self::dim).
    ///
    /// # Panics
    /// If `index >= self.num_points()`.
    #[track_caller]
    pub fn point(&self, index: usize) -> &'a [f64] {
        assert!(
            index < self.num_points(),
            "point index {index} out of range for a path of {} points",
            self.num_points()
        );
        &self.data[index * self.dim..(index + 1) * self.dim]
    }

    /// The last point (the end of the motion).
    pub fn last_point(&self) -> &'a [f64] {
        &self.data[self.data.len() - self.dim..]
    }

    /// Iterates over the points in order.
    pub fn points(&self) -> ChunksExact<'a, f64> {
        self.data.chunks_exact(self.dim)
    }
}

/// A [`Path`] with the time of each point: what a metric that pairs samples by time (the
/// swept error area) reads.
///
/// Times must be finite and non-decreasing (equal consecutive times are accepted), one per
/// point, and span a finite duration. Only elapsed times matter: both curves of a metric
/// are compared from their own first sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPath<'a> {
    path: Path<'a>,
    times: &'a [f64],
}

impl<'a> TimedPath<'a> {
    /// Pairs `path` with its sample times.
    ///
    /// # Errors
    /// [`EvalError::TimesLengthMismatch`]; [`EvalError::NonFiniteValue`],
    /// [`EvalError::TimesDecreasing`], or [`EvalError::Overflow`] of the duration for bad
    /// times.
    pub fn new(path: Path<'a>, times: &'a [f64]) -> Result<Self, EvalError> {
        if times.len() != path.num_points() {
            return Err(EvalError::TimesLengthMismatch {
                points: path.num_points(),
                times: times.len(),
            });
        }
        check_times(times)?;
        Ok(Self { path, times })
    }

    /// A rollout's times and positions, up to its last finite sample.
    ///
    /// # Errors
    /// As [`Path::of_trajectory`] and [`TimedPath::new`].
    pub fn of_trajectory(trajectory: &'a cgmr_core::Trajectory) -> Result<Self, EvalError> {
        let path = Path::of_trajectory(trajectory)?;
        Self::new(path, &trajectory.times()[..path.num_points()])
    }

    /// The positions.
    pub fn path(&self) -> Path<'a> {
        self.path
    }

    /// The sample times, one per point.
    pub fn times(&self) -> &'a [f64] {
        self.times
    }

    /// Time of point `index` since the first point.
    ///
    /// # Panics
    /// If `index` is out of range.
    #[track_caller]
    pub fn elapsed(&self, index: usize) -> f64 {
        self.times[index] - self.times[0]
    }
}

/// Checks sample times: non-empty, finite, non-decreasing, with a finite span.
///
/// # Errors
/// [`EvalError::Empty`] or [`EvalError::NonFiniteValue`] (with `what` = [`Input::Times`]),
/// [`EvalError::TimesDecreasing`], [`EvalError::Overflow`] (of [`Metric::Duration`]) if the
/// last time minus the first exceeds `f64::MAX`.
pub(crate) fn check_times(times: &[f64]) -> Result<f64, EvalError> {
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return Err(EvalError::Empty { what: Input::Times });
    };
    if let Some(index) = times.iter().position(|t| !t.is_finite()) {
        return Err(EvalError::NonFiniteValue {
            what: Input::Times,
            index,
            value: times[index],
        });
    }
    if let Some(step) = times.windows(2).position(|w| w[1] < w[0]) {
        return Err(EvalError::TimesDecreasing {
            index: step + 1,
            previous: times[step],
            current: times[step + 1],
        });
    }
    finite_or_overflow(last - first, Metric::Duration)
}

/// The number of leading rows of `dim` values that are all finite.
fn finite_prefix(dim: usize, data: &[f64]) -> usize {
    if dim == 0 {
        return 0;
    }
    data.chunks_exact(dim)
        .take_while(|p| p.iter().all(|v| v.is_finite()))
        .count()
}

/// Checks a row-major point array and returns its number of points.
pub(crate) fn validate_points(dim: usize, data: &[f64], what: Input) -> Result<usize, EvalError> {
    if dim == 0 {
        return Err(EvalError::ZeroDimension);
    }
    if data.is_empty() {
        return Err(EvalError::Empty { what });
    }
    if !data.len().is_multiple_of(dim) {
        return Err(EvalError::LengthNotMultipleOfDimension {
            what,
            len: data.len(),
            dim,
        });
    }
    if let Some(flat) = data.iter().position(|x| !x.is_finite()) {
        return Err(EvalError::NonFiniteCoordinate {
            what,
            point: flat / dim,
            coordinate: flat % dim,
            value: data[flat],
        });
    }
    Ok(data.len() / dim)
}

/// Errors unless both paths have the same dimension.
pub(crate) fn require_same_dim(a: Path<'_>, b: Path<'_>) -> Result<(), EvalError> {
    if a.dim != b.dim {
        return Err(EvalError::DimensionMismatch {
            what: Input::Path,
            expected: a.dim,
            found: b.dim,
        });
    }
    Ok(())
}

/// Maps a non-finite result (overflow of a sum of finite terms) to [`EvalError::Overflow`].
pub(crate) fn finite_or_overflow(value: f64, metric: Metric) -> Result<f64, EvalError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(EvalError::Overflow { metric })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_core::{Outcome, Trajectory};

    #[test]
    fn path_rejects_bad_input() {
        assert_eq!(Path::new(0, &[1.0]), Err(EvalError::ZeroDimension));
        assert_eq!(
            Path::new(2, &[]),
            Err(EvalError::Empty { what: Input::Path })
        );
        assert_eq!(
            Path::new(2, &[1.0, 2.0, 3.0]),
            Err(EvalError::LengthNotMultipleOfDimension {
                what: Input::Path,
                len: 3,
                dim: 2
            })
        );
        assert_eq!(
            Path::new(2, &[1.0, 2.0, 3.0, f64::INFINITY]),
            Err(EvalError::NonFiniteCoordinate {
                what: Input::Path,
                point: 1,
                coordinate: 1,
                value: f64::INFINITY
            })
        );
        assert!(matches!(
            Path::new(1, &[f64::NAN]),
            Err(EvalError::NonFiniteCoordinate {
                point: 0,
                coordinate: 0,
                ..
            })
        ));
    }

    #[test]
    fn path_accessors() {
        let data = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let t = Path::new(3, &data).unwrap();
        assert_eq!(t.num_points(), 2);
        assert_eq!(t.dim(), 3);
        assert_eq!(t.point(1), &[3.0, 4.0, 5.0]);
        assert_eq!(t.last_point(), &[3.0, 4.0, 5.0]);
        assert_eq!(t.points().count(), 2);
        assert_eq!(t.as_slice(), &data);
    }

    #[test]
    #[should_panic(expected = "out of range")]
    fn point_out_of_range_panics() {
        let data = [0.0, 1.0];
        Path::new(2, &data).unwrap().point(1);
    }

    #[test]
    fn timed_paths_check_their_times() {
        let data = [0.0, 1.0, 2.0];
        let path = Path::new(1, &data).unwrap();
        let timed = TimedPath::new(path, &[5.0, 5.5, 5.5]).unwrap();
        assert_eq!((timed.elapsed(0), timed.elapsed(2)), (0.0, 0.5));
        assert_eq!(timed.path(), path);
        assert_eq!(
            TimedPath::new(path, &[0.0, 1.0]),
            Err(EvalError::TimesLengthMismatch {
                points: 3,
                times: 2
            })
        );
        assert!(matches!(
            TimedPath::new(path, &[0.0, 2.0, 1.0]),
            Err(EvalError::TimesDecreasing { index: 2, .. })
        ));
        assert!(matches!(
            TimedPath::new(path, &[0.0, f64::NAN, 1.0]),
            Err(EvalError::NonFiniteValue { index: 1, .. })
        ));
        assert_eq!(
            TimedPath::new(path, &[-f64::MAX, 0.0, f64::MAX]),
            Err(EvalError::Overflow {
                metric: Metric::Duration
            })
        );
    }

    #[test]
    fn views_of_a_rollout_stop_at_its_last_finite_sample() {
        let mut rollout = Trajectory::new(2, 0.1);
        rollout.push(0.0, &[1.0, 2.0]);
        rollout.push(0.5, &[3.0, 4.0]);
        rollout.push(1.0, &[f64::INFINITY, 0.0]);
        rollout.finish(Outcome::Diverged);
        let timed = TimedPath::of_trajectory(&rollout).unwrap();
        assert_eq!(timed.path().as_slice(), &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(timed.times(), &[0.0, 0.5]);
        let mut nothing = Trajectory::new(1, 0.1);
        nothing.push(0.0, &[f64::NAN]);
        assert_eq!(
            Path::of_trajectory(&nothing),
            Err(EvalError::Empty { what: Input::Path })
        );
    }
}
