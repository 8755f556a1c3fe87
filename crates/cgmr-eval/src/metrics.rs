//! The per-reproduction metrics: area after DTW, swept error area (SEA), final distance to
//! the target and duration. DTW itself (DTWD) lives in `dtw/`, V_e in `velocity.rs`. Exact
//! definitions: `docs/metrics.md`.

use crate::dtw::dtw_path;
use crate::error::{EvalError, Input, Metric};
use crate::geometry::{euclidean_distance, quadrilateral_area};
use crate::path::{
    Path, TimedPath, check_times, finite_or_overflow, require_same_dim, validate_points,
};
use crate::stats::lerp;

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
/// [`EvalError::AlignmentTooLarge`] if the step matrix is over its bound or cannot be
/// allocated, [`EvalError::Overflow`] if the distance or area exceeds `f64::MAX`.
pub fn dtw_area(a: Path<'_>, b: Path<'_>) -> Result<f64, EvalError> {
    dtw_path(a, b)?.area_between(a, b)
}

/// The swept error area (SEA) of Khansari-Zadeh & Billard (2014, eq. 14): the area swept
/// between a demonstration and a reproduction compared sample by sample *in time*.
///
/// With `d_k` the demonstration's point at elapsed time `tau_k = t_k - t_0`
/// (`k = 0, ..., N-1`) and `r(tau)` the reproduction's position `tau` after its own start,
/// SEA is the sum over `k = 0, ..., N-2` of the areas of the quadrilaterals
/// `d_k, d_{k+1}, r(tau_{k+1}), r(tau_k)`, each taken as the two triangles
/// `(d_k, d_{k+1}, r(tau_{k+1}))` and `(d_k, r(tau_{k+1}), r(tau_k))` (areas as in
/// [`dtw_area`], in any dimension).
///
/// - When the reproduction is sampled at the demonstration's times (as the original
///   evaluation integrates it, with the demonstration's time step from its first point),
///   `r(tau_k)` is its sample `k` and this is eq. 14 exactly. Otherwise `r` interpolates
///   linearly between the reproduction's samples (at equal times the later sample counts).
/// - After the reproduction's last sample (it stopped at the target, or its rollout was
///   cut), `r` stays at its last point.
/// - The demonstration's duration sets the comparison: whatever the reproduction does after
///   it is not counted.
///
/// So a reproduction that follows the right path at the wrong speed scores the area between
/// where it is and where the demonstration is at the same times; the area after DTW is the
/// measure that ignores timing. A one-point demonstration gives 0. Not symmetric. Units:
/// length squared (mm^2 on LASA).
///
/// ```
/// use cgmr_eval::{Path, TimedPath, swept_error_area};
/// // The demonstration moves 2 mm along x in 2 s; the reproduction is 1 mm above it, on time.
/// let demo = TimedPath::new(Path::new(2, &[0.0, 0.0, 1.0, 0.0, 2.0, 0.0])?, &[0.0, 1.0, 2.0])?;
/// let repro = TimedPath::new(Path::new(2, &[0.0, 1.0, 2.0, 1.0])?, &[0.0, 2.0])?;
/// assert!((swept_error_area(demo, repro)? - 2.0).abs() < 1e-12);
/// # Ok::<(), cgmr_eval::EvalError>(())
/// ```
///
/// # Errors
/// [`EvalError::DimensionMismatch`] if the dimensions differ, [`EvalError::Overflow`] if
/// the area exceeds `f64::MAX`.
pub fn swept_error_area(
    demonstration: TimedPath<'_>,
    reproduction: TimedPath<'_>,
) -> Result<f64, EvalError> {
    let demo = demonstration.path();
    require_same_dim(demo, reproduction.path())?;
    let dim = demo.dim();
    // Two reproduction points at a time: one small allocation per call.
    let mut buffer = vec![0.0; 2 * dim];
    let (mut previous, mut current) = buffer.split_at_mut(dim);
    let mut cursor = TimeCursor::default();
    cursor.position_at(reproduction, 0.0, previous);
    let mut total = 0.0;
    for k in 1..demo.num_points() {
        cursor.position_at(reproduction, demonstration.elapsed(k), current);
        total += quadrilateral_area(demo.point(k - 1), demo.point(k), current, previous);
        std::mem::swap(&mut previous, &mut current);
    }
    finite_or_overflow(total, Metric::SweptErrorArea)
}

/// Walks a [`TimedPath`] forwards in time: the index of the last sample at or before the
/// time asked for last (times are asked for in non-decreasing order).
#[derive(Debug, Default)]
struct TimeCursor {
    sample: usize,
}

impl TimeCursor {
    /// Writes the position of `curve` at `elapsed` (linear between samples, the last point
    /// after the end) into `out`.
    fn position_at(&mut self, curve: TimedPath<'_>, elapsed: f64, out: &mut [f64]) {
        let path = curve.path();
        let last = path.num_points() - 1;
        while self.sample < last && curve.elapsed(self.sample + 1) <= elapsed {
            self.sample += 1;
        }
        let lower = path.point(self.sample);
        if self.sample == last {
            out.copy_from_slice(lower);
            return;
        }
        // elapsed(sample) <= elapsed < elapsed(sample + 1): a positive step, fraction in [0, 1).
        let start = curve.elapsed(self.sample);
        let fraction = (elapsed - start) / (curve.elapsed(self.sample + 1) - start);
        if fraction == 0.0 {
            out.copy_from_slice(lower);
            return;
        }
        let upper = path.point(self.sample + 1);
        for ((o, x), y) in out.iter_mut().zip(lower).zip(upper) {
            *o = lerp(*x, *y, fraction);
        }
    }
}

/// Euclidean distance from the last point of `path` to `target`. Units: length (mm on
/// LASA).
///
/// # Errors
/// [`EvalError::DimensionMismatch`] (with `what` = [`Input::Target`]) if `target` does not
/// have the path's dimension, [`EvalError::NonFiniteCoordinate`] if it is not finite,
/// [`EvalError::Overflow`] if the distance exceeds `f64::MAX`.
pub fn final_distance(path: Path<'_>, target: &[f64]) -> Result<f64, EvalError> {
    if target.len() != path.dim() {
        return Err(EvalError::DimensionMismatch {
            what: Input::Target,
            expected: path.dim(),
            found: target.len(),
        });
    }
    validate_points(path.dim(), target, Input::Target)?;
    finite_or_overflow(
        euclidean_distance(path.last_point(), target),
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
    check_times(times)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timed<'a>(dim: usize, data: &'a [f64], times: &'a [f64]) -> TimedPath<'a> {
        TimedPath::new(Path::new(dim, data).unwrap(), times).unwrap()
    }

    #[test]
    fn the_cursor_interpolates_holds_and_skips_repeated_times() {
        let data = [0.0, 10.0, 20.0, 30.0];
        let curve = timed(1, &data, &[1.0, 2.0, 2.0, 4.0]);
        let mut cursor = TimeCursor::default();
        let mut out = [0.0];
        let mut at = |t: f64| {
            cursor.position_at(curve, t, &mut out);
            out[0]
        };
        assert_eq!(at(0.0), 0.0);
        assert_eq!(at(0.5), 5.0);
        // At the repeated time the later sample counts.
        assert_eq!(at(1.0), 20.0);
        assert_eq!(at(2.0), 25.0);
        assert_eq!(at(3.0), 30.0);
        assert_eq!(at(100.0), 30.0);
    }

    #[test]
    fn a_slower_reproduction_of_the_same_path_is_not_free() {
        // A quarter circle in 1 s, and the same samples twice as slowly.
        let arc: Vec<f64> = (0..=10)
            .flat_map(|k| {
                let angle = std::f64::consts::FRAC_PI_2 * f64::from(k) / 10.0;
                [angle.cos(), angle.sin()]
            })
            .collect();
        let fast: Vec<f64> = (0..=10).map(|k| 0.1 * f64::from(k)).collect();
        let slow: Vec<f64> = fast.iter().map(|t| 2.0 * t).collect();
        let demo = timed(2, &arc, &fast);
        assert_eq!(swept_error_area(demo, demo).unwrap(), 0.0);
        assert!(swept_error_area(demo, timed(2, &arc, &slow)).unwrap() > 0.01);
    }

    #[test]
    fn hand_computed_lag_between_parallel_lines() {
        // Demo: (0,0) -> (2,0) in 2 s. Reproduction: (0,1) -> (2,1), on time or in 4 s.
        let demo_data = [0.0, 0.0, 1.0, 0.0, 2.0, 0.0];
        let demo = timed(2, &demo_data, &[0.0, 1.0, 2.0]);
        let above = [0.0, 1.0, 2.0, 1.0];
        let on_time = swept_error_area(demo, timed(2, &above, &[0.0, 2.0])).unwrap();
        // Every coordinate and area here is a short binary fraction: exact up to rounding
        // of one ulp.
        assert!((on_time - 2.0).abs() < 1e-15, "{on_time}");
        // Late, it is at x = 0.5 and 1 at t = 1 and 2: two trapezoids of sides 1 and 0.5.
        let late = swept_error_area(demo, timed(2, &above, &[0.0, 4.0])).unwrap();
        assert!((late - 1.5).abs() < 1e-15, "{late}");
        // A reproduction that ended early waits at its last point: (0,1) -> (1,1) in 1 s.
        let short = [0.0, 1.0, 1.0, 1.0];
        let early = swept_error_area(demo, timed(2, &short, &[0.0, 1.0])).unwrap();
        // Square [0,1]^2 (area 1), then the triangle (1,0), (2,0), (1,1) (area 0.5).
        assert!((early - 1.5).abs() < 1e-15, "{early}");
    }
}
