//! The per-reproduction metrics: area after DTW, swept error area (SEA), velocity error V_e,
//! final distance to the target and duration, plus the validated [`Trajectory`] view they
//! all read. DTW itself (DTWD) lives in `dtw.rs`. Exact definitions: `docs/metrics.md`.

use std::slice::ChunksExact;

use crate::dtw::dtw_path;
use crate::error::{EvalError, Input, Metric};
use crate::stats::lerp;

/// A validated, borrowed trajectory: `num_points` points of dimension `dim`, stored row-major
/// (`data[i * dim + k]` is coordinate `k` of point `i`).
///
/// Construction checks once that `dim >= 1`, that there is at least one point, that the
/// length is a multiple of `dim` and that every coordinate is finite; the metrics then read
/// it without further checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory<'a> {
    data: &'a [f64],
    dim: usize,
}

impl<'a> Trajectory<'a> {
    /// Validates `data` as row-major points of dimension `dim`.
    ///
    /// # Errors
    /// [`EvalError::ZeroDimension`], [`EvalError::Empty`],
    /// [`EvalError::LengthNotMultipleOfDimension`] or [`EvalError::NonFiniteCoordinate`]
    /// (all with `what` = [`Input::Trajectory`]).
    pub fn new(data: &'a [f64], dim: usize) -> Result<Self, EvalError> {
        validate_points(data, dim, Input::Trajectory)?;
        Ok(Self { data, dim })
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
            "point index {index} out of range for a trajectory of {} points",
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

/// Checks a row-major point array and returns its number of points.
pub(crate) fn validate_points(data: &[f64], dim: usize, what: Input) -> Result<usize, EvalError> {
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

/// Errors unless both trajectories have the same dimension.
pub(crate) fn require_same_dim(a: Trajectory<'_>, b: Trajectory<'_>) -> Result<(), EvalError> {
    if a.dim != b.dim {
        return Err(EvalError::DimensionMismatch {
            what: Input::Trajectory,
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

/// Below this, the squares of tiny differences may be subnormal and lose more than an ulp of
/// their sum, so [`euclidean_distance`] switches to the scaled formula.
const SMALLEST_ACCURATE_SUM_OF_SQUARES: f64 = f64::MIN_POSITIVE / f64::EPSILON;

/// Euclidean distance between two points of the same dimension, accurate for any finite
/// coordinates: the plain sum of squares when it neither overflows nor underflows, a
/// max-scaled sum otherwise. Infinite only if the exact distance exceeds `f64::MAX`.
#[inline]
pub(crate) fn euclidean_distance(p: &[f64], q: &[f64]) -> f64 {
    let mut sum_sq = 0.0;
    for (x, y) in p.iter().zip(q) {
        let d = x - y;
        sum_sq += d * d;
    }
    if sum_sq.is_finite() && sum_sq >= SMALLEST_ACCURATE_SUM_OF_SQUARES {
        sum_sq.sqrt()
    } else {
        scaled_distance(p, q)
    }
}

#[cold]
fn scaled_distance(p: &[f64], q: &[f64]) -> f64 {
    let scale = p
        .iter()
        .zip(q)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    let sum_sq: f64 = p
        .iter()
        .zip(q)
        .map(|(x, y)| {
            let d = (x - y) / scale;
            d * d
        })
        .sum();
    scale * sum_sq.sqrt()
}

/// Area of the triangle `(p0, p1, p2)` in any dimension.
///
/// With `u = p1 - p0` and `v = p2 - p0` the area is
/// `0.5 * sqrt(|u|^2 |v|^2 - (u.v)^2)` (the square root of the Gram determinant). It is
/// evaluated through Lagrange's identity `|u|^2 |v|^2 - (u.v)^2 = sum_{k<l} (u_k v_l - u_l v_k)^2`,
/// a sum of squares that is never negative and does not cancel catastrophically for thin
/// triangles, with `u` and `v` scaled by their largest coordinate so that neither huge nor
/// tiny coordinates overflow or underflow. In one dimension every triangle has area 0.
pub(crate) fn triangle_area(p0: &[f64], p1: &[f64], p2: &[f64]) -> f64 {
    let (mut scale_u, mut scale_v) = (0.0_f64, 0.0_f64);
    for ((o, x), y) in p0.iter().zip(p1).zip(p2) {
        scale_u = scale_u.max((x - o).abs());
        scale_v = scale_v.max((y - o).abs());
    }
    if scale_u == 0.0 || scale_v == 0.0 {
        return 0.0;
    }
    let u = |k: usize| (p1[k] - p0[k]) / scale_u;
    let v = |k: usize| (p2[k] - p0[k]) / scale_v;
    let mut sum_sq_minors = 0.0;
    for k in 0..p0.len() {
        let (uk, vk) = (u(k), v(k));
        for l in k + 1..p0.len() {
            let minor = uk * v(l) - u(l) * vk;
            sum_sq_minors += minor * minor;
        }
    }
    0.5 * sum_sq_minors.sqrt() * scale_u * scale_v
}

/// Area of the quadrilateral `a0 -> a1 -> b1 -> b0` as the two triangles `(a0, a1, b1)` and
/// `(a0, b1, b0)` (split along the diagonal `a0 - b1`). Degenerate quadrilaterals (`a0 == a1`
/// or `b0 == b1`, as in a DTW step that advances only one curve) reduce to one triangle.
pub(crate) fn quadrilateral_area(a0: &[f64], a1: &[f64], b1: &[f64], b0: &[f64]) -> f64 {
    triangle_area(a0, a1, b1) + triangle_area(a0, b1, b0)
}

/// The paper's "area between the trajectories after DTW", defined exactly.
///
/// Let `(i_0, j_0) = (0, 0), ..., (i_L, j_L) = (n-1, m-1)` be the optimal DTW path of
/// [`dtw_path`] between `a` (n points) and `b` (m points). For each pair of consecutive
/// matches `(i, j) -> (i', j')` take the quadrilateral `a_i, a_i', b_j', b_j`, split it along
/// the diagonal `a_i - b_j'` into the triangles `(a_i, a_i', b_j')` and `(a_i, b_j', b_j)`,
/// and add the two triangle areas. A triangle's area in any dimension is
/// `0.5 * sqrt(|u|^2 |v|^2 - (u.v)^2)` with `u`, `v` two of its edge vectors (the Gram
/// determinant); in one dimension it is always 0.
///
/// For 2-D curves that do not cross, whose matched pairs' connecting segments do not cross
/// each other and whose quadrilaterals contain their diagonal `a_i - b_j'` (e.g. convex
/// ones), the triangles tile the polygon `a_0 ... a_{n-1}, b_{m-1} ... b_0` and the sum equals
/// the area enclosed between the curves. Identical curves give 0. Swapping the arguments
/// splits each quadrilateral along its other diagonal (and ties in the DTW may then pick
/// another optimal path), so the result is symmetric only when the quadrilaterals are convex
/// and the path unique. Units: length squared (mm^2 on LASA).
///
/// To get the DTW distance too without aligning twice, call [`dtw_path`] and
/// [`DtwAlignment::area_between`](crate::DtwAlignment::area_between).
///
/// # Errors
/// [`EvalError::DimensionMismatch`] if the dimensions differ,
/// [`EvalError::AlignmentTooLarge`] if the `n x m` step matrix cannot be allocated,
/// [`EvalError::Overflow`] if the distance or area exceeds `f64::MAX`.
pub fn dtw_area(a: Trajectory<'_>, b: Trajectory<'_>) -> Result<f64, EvalError> {
    dtw_path(a, b)?.area_between(a, b)
}

/// Swept error area (SEA) between a demonstration and a reproduction.
///
/// Both curves are resampled to `N` = the demonstration's number of points, uniformly in
/// the index parameter: point `k` (`k = 0, ..., N-1`) of a curve with `n` points is the linear
/// interpolation at fractional index `k (n - 1) / (N - 1)`. For the demonstration this is the
/// identity; for a curve sampled at a constant time step (LASA demonstrations, Euler
/// rollouts) it is uniform in time. With `a_t` and `b_t` the resampled demonstration and
/// reproduction, SEA is the sum over `t = 0, ..., N-2` of the areas of the quadrilaterals
/// `a_t, a_{t+1}, b_{t+1}, b_t`, each taken as the two triangles `(a_t, a_{t+1}, b_{t+1})` and
/// `(a_t, b_{t+1}, b_t)` (areas as in [`dtw_area`]). A one-point demonstration gives 0;
/// a one-point reproduction is resampled to a constant curve.
///
/// Not symmetric: the first argument sets `N`. Units: length squared (mm^2 on LASA).
///
/// # Errors
/// [`EvalError::DimensionMismatch`] if the dimensions differ, [`EvalError::Overflow`] if
/// the area exceeds `f64::MAX`.
pub fn swept_error_area(
    demonstration: Trajectory<'_>,
    reproduction: Trajectory<'_>,
) -> Result<f64, EvalError> {
    require_same_dim(demonstration, reproduction)?;
    let samples = demonstration.num_points();
    if samples == 1 {
        return Ok(0.0);
    }
    let dim = demonstration.dim();
    // Two resampled reproduction points at a time: one allocation per call.
    let mut resampled = vec![0.0; 2 * dim];
    let (mut previous, mut current) = resampled.split_at_mut(dim);
    resample_point(reproduction, 0, samples, previous);
    let mut total = 0.0;
    for t in 1..samples {
        resample_point(reproduction, t, samples, current);
        total += quadrilateral_area(
            demonstration.point(t - 1),
            demonstration.point(t),
            current,
            previous,
        );
        std::mem::swap(&mut previous, &mut current);
    }
    finite_or_overflow(total, Metric::SweptErrorArea)
}

/// Writes point `k` of `curve` resampled to `samples >= 2` points (linear interpolation at
/// fractional index `k (n - 1) / (samples - 1)`, computed in integers so that resampling to
/// the curve's own length is exact).
fn resample_point(curve: Trajectory<'_>, k: usize, samples: usize, out: &mut [f64]) {
    let numerator = k as u128 * (curve.num_points() - 1) as u128;
    let denominator = (samples - 1) as u128;
    // The quotient is at most num_points - 1, so it fits in usize.
    let index = (numerator / denominator) as usize;
    let remainder = numerator % denominator;
    let lower = curve.point(index);
    if remainder == 0 {
        out.copy_from_slice(lower);
    } else {
        let fraction = remainder as f64 / denominator as f64;
        let upper = curve.point(index + 1);
        for ((o, x), y) in out.iter_mut().zip(lower).zip(upper) {
            *o = lerp(*x, *y, fraction);
        }
    }
}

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
    demo_velocities: &[f64],
    predicted_velocities: &[f64],
    dim: usize,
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
        let demonstrated = validate_points(demo_velocities, self.dim, Input::DemoVelocities)?;
        let predicted =
            validate_points(predicted_velocities, self.dim, Input::PredictedVelocities)?;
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

/// Euclidean distance from the last point of `trajectory` to `target`. Units: length (mm on
/// LASA).
///
/// # Errors
/// [`EvalError::DimensionMismatch`] (with `what` = [`Input::Target`]) if `target` does not
/// have the trajectory's dimension, [`EvalError::NonFiniteCoordinate`] if it is not finite,
/// [`EvalError::Overflow`] if the distance exceeds `f64::MAX`.
pub fn final_distance(trajectory: Trajectory<'_>, target: &[f64]) -> Result<f64, EvalError> {
    if target.len() != trajectory.dim() {
        return Err(EvalError::DimensionMismatch {
            what: Input::Target,
            expected: trajectory.dim(),
            found: target.len(),
        });
    }
    validate_points(target, trajectory.dim(), Input::Target)?;
    finite_or_overflow(
        euclidean_distance(trajectory.last_point(), target),
        Metric::FinalDistance,
    )
}

/// Duration of a motion: last sample time minus first (0 for a single sample). Units: those
/// of `times` (s on LASA).
///
/// # Errors
/// [`EvalError::Empty`], [`EvalError::NonFiniteValue`] (with `what` = [`Input::Times`]),
/// [`EvalError::TimesDecreasing`] if a time is earlier than its predecessor (equal times are
/// accepted), [`EvalError::Overflow`] if the difference exceeds `f64::MAX`.
pub fn duration(times: &[f64]) -> Result<f64, EvalError> {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn close(actual: f64, expected: f64, rel: f64) -> bool {
        (actual - expected).abs() <= rel * expected.abs().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn trajectory_rejects_bad_input() {
        assert_eq!(Trajectory::new(&[1.0], 0), Err(EvalError::ZeroDimension));
        assert_eq!(
            Trajectory::new(&[], 2),
            Err(EvalError::Empty {
                what: Input::Trajectory
            })
        );
        assert_eq!(
            Trajectory::new(&[1.0, 2.0, 3.0], 2),
            Err(EvalError::LengthNotMultipleOfDimension {
                what: Input::Trajectory,
                len: 3,
                dim: 2
            })
        );
        assert_eq!(
            Trajectory::new(&[1.0, 2.0, 3.0, f64::INFINITY], 2),
            Err(EvalError::NonFiniteCoordinate {
                what: Input::Trajectory,
                point: 1,
                coordinate: 1,
                value: f64::INFINITY
            })
        );
        assert!(matches!(
            Trajectory::new(&[f64::NAN], 1),
            Err(EvalError::NonFiniteCoordinate {
                point: 0,
                coordinate: 0,
                ..
            })
        ));
    }

    #[test]
    fn trajectory_accessors() {
        let data = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let t = Trajectory::new(&data, 3).unwrap();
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
        Trajectory::new(&data, 2).unwrap().point(1);
    }

    #[test]
    fn distance_is_accurate_for_huge_and_tiny_coordinates() {
        assert_eq!(euclidean_distance(&[0.0, 0.0], &[3.0, 4.0]), 5.0);
        assert!(close(
            euclidean_distance(&[0.0, 0.0], &[3e300, 4e300]),
            5e300,
            1e-15
        ));
        assert!(close(
            euclidean_distance(&[0.0, 0.0], &[3e-300, 4e-300]),
            5e-300,
            1e-15
        ));
        assert_eq!(euclidean_distance(&[1.5, -2.0], &[1.5, -2.0]), 0.0);
        assert_eq!(euclidean_distance(&[f64::MAX], &[-f64::MAX]), f64::INFINITY);
    }

    #[test]
    fn triangle_area_known_values() {
        // Right triangle with legs 3 and 4.
        assert_eq!(triangle_area(&[0.0, 0.0], &[3.0, 0.0], &[0.0, 4.0]), 6.0);
        // The same triangle embedded in 3-D, in a tilted plane: legs (1,1,0)*3/sqrt2 etc.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let area = triangle_area(
            &[1.0, 1.0, 1.0],
            &[1.0 + 3.0 * s, 1.0 + 3.0 * s, 1.0],
            &[1.0, 1.0, 5.0],
        );
        assert!(close(area, 6.0, 1e-14));
        // Huge and tiny scales.
        assert!(close(
            triangle_area(&[0.0, 0.0], &[3e200, 0.0], &[0.0, 4e100]),
            6e300,
            1e-15
        ));
        assert!(close(
            triangle_area(&[0.0, 0.0], &[3e-200, 0.0], &[0.0, 4e-100]),
            6e-300,
            1e-15
        ));
        // Degenerate: collinear, repeated point, 1-D.
        assert_eq!(triangle_area(&[0.0, 0.0], &[1.0, 1.0], &[2.0, 2.0]), 0.0);
        assert_eq!(triangle_area(&[1.0, 2.0], &[1.0, 2.0], &[5.0, 7.0]), 0.0);
        assert_eq!(triangle_area(&[0.0], &[1.0], &[3.0]), 0.0);
    }

    #[test]
    fn thin_triangle_does_not_cancel() {
        // Height 1e-9 over a base of 1: the Gram form loses all digits here, Lagrange does not.
        let area = triangle_area(&[0.0, 0.0], &[1.0, 0.0], &[0.5, 1e-9]);
        assert!(close(area, 0.5e-9, 1e-14));
    }

    #[test]
    fn quadrilateral_of_a_unit_square() {
        let q = quadrilateral_area(&[0.0, 0.0], &[1.0, 0.0], &[1.0, 1.0], &[0.0, 1.0]);
        assert_eq!(q, 1.0);
    }

    #[test]
    fn resampling_to_own_length_is_exact() {
        let data = [0.1, 0.7, 1.3, 2.9, 3.3];
        let curve = Trajectory::new(&data, 1).unwrap();
        let mut out = [0.0];
        for k in 0..data.len() {
            resample_point(curve, k, data.len(), &mut out);
            assert_eq!(out[0], data[k]);
        }
        // 3 points to 5: midpoints are interpolated.
        let data = [0.0, 2.0, 10.0];
        let curve = Trajectory::new(&data, 1).unwrap();
        let got: Vec<f64> = (0..5)
            .map(|k| {
                resample_point(curve, k, 5, &mut out);
                out[0]
            })
            .collect();
        assert_eq!(got, vec![0.0, 1.0, 2.0, 6.0, 10.0]);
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
