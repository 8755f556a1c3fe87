//! Multi-dimensional dynamic time warping with Euclidean point cost: the distance alone in
//! one rolling row ([`dtw_distance`]) and with an optimal path ([`dtw_path`], 2 bits per
//! cell). Both sweep the cost matrix in stripes of rows (`stripe.rs`), whose costs come from
//! dimension-specialised kernels (`cost.rs`), and skip the cells that one path's cost shows
//! cannot matter (`bound.rs`), and those from which any path to the end costs too much
//! (`suffix.rs`); the results are those of the textbook recurrence bit for bit.

mod bound;
mod cost;
mod path;
mod stripe;
mod suffix;

#[cfg(test)]
mod oracle;

use crate::error::{EvalError, Metric};
use crate::geometry::quadrilateral_area;
use crate::path::{Path, finite_or_overflow, require_same_dim};

pub use path::{MAX_ALIGNMENT_CELLS, dtw_path};

/// The DTW distance (DTWD) between two paths of the same dimension.
///
/// For `a` (n points) and `b` (m points) it is the minimum, over warping paths, of the sum
/// of the Euclidean costs `||a_i - b_j||` over the path's pairs. A warping path runs from
/// `(0, 0)` to `(n-1, m-1)` in steps of `(1, 0)`, `(0, 1)` or `(1, 1)`. With `D(i, j)` the
/// cost of the best path ending at `(i, j)`,
/// `D(i, j) = ||a_i - b_j|| + min(D(i-1, j-1), D(i-1, j), D(i, j-1))` (missing neighbours
/// left out), and DTWD = `D(n-1, m-1)`: the plain sum, as in the LASA benchmark literature,
/// not divided by the path length ([`DtwAlignment::distance_per_pair`] is that mean).
///
/// O(n m) time and O(n + m) memory (a rolling row over the shorter path, and per point a
/// lower bound on what is left to pay after it).
/// Units: length (mm on LASA). Symmetric in its arguments; 0 for a curve and any re-timing
/// of it that repeats samples.
///
/// ```
/// use cgmr_eval::{Path, dtw_distance};
/// let a = Path::new(2, &[0.0, 0.0, 1.0, 0.0])?;
/// let b = Path::new(2, &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0])?;
/// assert_eq!(dtw_distance(a, b)?, 0.0);
/// # Ok::<(), cgmr_eval::EvalError>(())
/// ```
///
/// # Errors
/// [`EvalError::DimensionMismatch`] if the dimensions differ, [`EvalError::Overflow`] if
/// the distance exceeds `f64::MAX`.
pub fn dtw_distance(a: Path<'_>, b: Path<'_>) -> Result<f64, EvalError> {
    require_same_dim(a, b)?;
    // Costs are symmetric, so the shorter curve can index the rolling row.
    let (outer, inner) = if a.num_points() >= b.num_points() {
        (a, b)
    } else {
        (b, a)
    };
    let width = inner.num_points();
    let mut row = vec![0.0; width];
    stripe::sweep(outer, inner, &mut row, &mut stripe::NoCodes);
    finite_or_overflow(row[width - 1], Metric::DtwDistance)
}

/// An optimal DTW alignment: its distance (DTWD) and warping path, returned by [`dtw_path`].
#[derive(Debug, Clone, PartialEq)]
pub struct DtwAlignment {
    distance: f64,
    path: Vec<(usize, usize)>,
    points: (usize, usize),
    dim: usize,
}

impl DtwAlignment {
    /// The DTW distance: the sum of `||a_i - b_j||` over the path. Equal to
    /// [`dtw_distance`] of the same paths.
    pub fn distance(&self) -> f64 {
        self.distance
    }

    /// The DTW distance divided by the number of matched pairs (the path's length): the
    /// mean distance between matched points, in length units. Unlike the plain sum it does
    /// not grow with the sampling density of the curves (a rollout at 2 ms against a
    /// demonstration at 7 ms has about 3.5 times more pairs than at equal rates).
    pub fn distance_per_pair(&self) -> f64 {
        // The path has at least one pair, and a mean of finite values is finite.
        self.distance / self.path.len() as f64
    }

    /// The warping path: index pairs `(i, j)` from `(0, 0)` to `(n-1, m-1)`, each step
    /// `(1, 0)`, `(0, 1)` or `(1, 1)`.
    pub fn path(&self) -> &[(usize, usize)] {
        &self.path
    }

    /// Takes the path out of the alignment.
    pub fn into_path(self) -> Vec<(usize, usize)> {
        self.path
    }

    /// The area after DTW between the paths this alignment was computed for, defined in
    /// [`dtw_area`](crate::dtw_area): the sum over consecutive matches `(i, j) -> (i', j')`
    /// of the triangle areas of `(a_i, a_i', b_j')` and `(a_i, b_j', b_j)`. Units: length
    /// squared (mm^2 on LASA).
    ///
    /// # Errors
    /// [`EvalError::AlignmentMismatch`] if `a` and `b` do not have the point counts and
    /// dimension of the aligned paths, [`EvalError::Overflow`] if the area exceeds
    /// `f64::MAX`.
    pub fn area_between(&self, a: Path<'_>, b: Path<'_>) -> Result<f64, EvalError> {
        let found_points = (a.num_points(), b.num_points());
        if found_points != self.points || a.dim() != self.dim || b.dim() != self.dim {
            return Err(EvalError::AlignmentMismatch {
                expected_points: self.points,
                expected_dim: self.dim,
                found_points,
                found_dim: if a.dim() == self.dim {
                    b.dim()
                } else {
                    a.dim()
                },
            });
        }
        let area = self
            .path
            .windows(2)
            .map(|pair| {
                let ((i, j), (next_i, next_j)) = (pair[0], pair[1]);
                quadrilateral_area(a.point(i), a.point(next_i), b.point(next_j), b.point(j))
            })
            .sum();
        finite_or_overflow(area, Metric::DtwArea)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Input;

    #[test]
    fn hand_computed_one_dimensional_case() {
        // Costs |a_i - b_j|: [[0, 2], [1, 1], [2, 0]]; D = [[0, 2], [1, 1], [3, 1]].
        let a = Path::new(1, &[0.0, 1.0, 2.0]).unwrap();
        let b = Path::new(1, &[0.0, 2.0]).unwrap();
        assert_eq!(dtw_distance(a, b).unwrap(), 1.0);
        let alignment = dtw_path(a, b).unwrap();
        assert_eq!(alignment.distance(), 1.0);
        // Tie at (2, 1) between (1, 0) (diagonal) and (1, 1): the diagonal wins.
        assert_eq!(alignment.path(), &[(0, 0), (1, 0), (2, 1)]);
        assert_eq!(alignment.distance_per_pair(), 1.0 / 3.0);
        assert_eq!(alignment.clone().into_path().len(), 3);
    }

    #[test]
    fn dimension_mismatch_is_an_error() {
        let a = Path::new(2, &[0.0, 1.0]).unwrap();
        let b = Path::new(3, &[0.0, 1.0, 2.0]).unwrap();
        let expected = EvalError::DimensionMismatch {
            what: Input::Path,
            expected: 2,
            found: 3,
        };
        assert_eq!(dtw_distance(a, b), Err(expected.clone()));
        assert_eq!(dtw_path(a, b), Err(expected));
    }

    #[test]
    fn area_between_checks_the_paths() {
        let a = Path::new(2, &[0.0, 0.0, 1.0, 0.0]).unwrap();
        let b = Path::new(2, &[0.0, 1.0, 1.0, 1.0]).unwrap();
        let c = Path::new(2, &[0.0, 1.0, 1.0, 1.0, 2.0, 1.0]).unwrap();
        let alignment = dtw_path(a, b).unwrap();
        assert_eq!(alignment.area_between(a, b).unwrap(), 1.0);
        assert_eq!(
            alignment.area_between(a, c),
            Err(EvalError::AlignmentMismatch {
                expected_points: (2, 2),
                expected_dim: 2,
                found_points: (2, 3),
                found_dim: 2,
            })
        );
        let flat = Path::new(1, &[0.0, 0.0, 1.0, 0.0]).unwrap();
        assert!(matches!(
            alignment.area_between(flat, b),
            Err(EvalError::AlignmentMismatch { found_dim: 1, .. })
        ));
    }

    #[test]
    fn overflow_is_reported() {
        let a = Path::new(1, &[f64::MAX, f64::MAX]).unwrap();
        let b = Path::new(1, &[-f64::MAX, -f64::MAX]).unwrap();
        let expected = EvalError::Overflow {
            metric: Metric::DtwDistance,
        };
        assert_eq!(dtw_distance(a, b), Err(expected.clone()));
        assert_eq!(dtw_path(a, b), Err(expected));
    }
}
