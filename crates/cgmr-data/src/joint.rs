//! The joint `(x, xdot)` training matrix that mixture models of motion are fitted to.

use crate::demonstration::Demonstration;
use crate::error::DataError;

/// Every sample of every demonstration as one row `[x_1..x_m, xdot_1..xdot_m]`, rows in
/// order (demonstration by demonstration), flattened row-major: `2 m` values per row.
///
/// ```
/// use cgmr_data::{Demonstration, joint_matrix};
///
/// let demo = Demonstration::new(vec![0.0, 1.0], vec![1.0, 2.0, 3.0, 4.0], vec![5.0, 6.0, 7.0, 8.0], 2)?;
/// assert_eq!(joint_matrix(&[demo])?, [1.0, 2.0, 5.0, 6.0, 3.0, 4.0, 7.0, 8.0]);
/// # Ok::<(), cgmr_data::DataError>(())
/// ```
///
/// # Errors
/// [`DataError::NoDemonstrations`] for an empty slice, [`DataError::MixedDimensions`] if
/// the dimensions differ.
pub fn joint_matrix(demos: &[Demonstration]) -> Result<Vec<f64>, DataError> {
    let dim = common_dim(demos)?;
    let samples: usize = demos.iter().map(Demonstration::len).sum();
    let mut rows = Vec::with_capacity(samples * 2 * dim);
    for demo in demos {
        for (position, velocity) in demo
            .positions()
            .chunks_exact(dim)
            .zip(demo.velocities().chunks_exact(dim))
        {
            rows.extend_from_slice(position);
            rows.extend_from_slice(velocity);
        }
    }
    Ok(rows)
}

/// The dimension all `demos` share.
///
/// # Errors
/// [`DataError::NoDemonstrations`] for an empty slice, [`DataError::MixedDimensions`] for
/// the first demonstration whose dimension differs from the first one's.
pub fn common_dim(demos: &[Demonstration]) -> Result<usize, DataError> {
    let dim = demos.first().ok_or(DataError::NoDemonstrations)?.dim();
    match demos.iter().enumerate().find(|(_, d)| d.dim() != dim) {
        Some((index, demo)) => Err(DataError::MixedDimensions {
            index,
            expected: dim,
            found: demo.dim(),
        }),
        None => Ok(dim),
    }
}

/// The per-coordinate minimum and maximum of every position of the demonstrations with the
/// first one's dimension (others are skipped); `None` without demonstrations.
pub fn bounding_box(demos: &[Demonstration]) -> Option<(Vec<f64>, Vec<f64>)> {
    let m = demos.first()?.dim();
    let mut lower = vec![f64::INFINITY; m];
    let mut upper = vec![f64::NEG_INFINITY; m];
    for demo in demos.iter().filter(|d| d.dim() == m) {
        for p in demo.positions().chunks_exact(m) {
            for ((lo, hi), x) in lower.iter_mut().zip(upper.iter_mut()).zip(p) {
                *lo = lo.min(*x);
                *hi = hi.max(*x);
            }
        }
    }
    Some((lower, upper))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_spans_every_position() {
        let a =
            Demonstration::from_positions(vec![0.0, 1.0], vec![0.0, 2.0, -1.0, 5.0], 2).unwrap();
        let b = Demonstration::from_positions(vec![0.0, 1.0], vec![3.0, 0.0, 1.0, 1.0], 2).unwrap();
        assert_eq!(
            bounding_box(&[a, b]),
            Some((vec![-1.0, 0.0], vec![3.0, 5.0]))
        );
        assert_eq!(bounding_box(&[]), None);
    }

    #[test]
    fn rows_follow_demonstrations_and_mixed_dimensions_are_named() {
        let a = Demonstration::from_positions(vec![0.0, 1.0], vec![0.0, 2.0], 1).unwrap();
        let b = Demonstration::from_positions(vec![0.0, 2.0, 3.0], vec![4.0, 0.0, 1.0], 1).unwrap();
        assert_eq!(
            joint_matrix(&[a.clone(), b]).unwrap(),
            [0.0, 2.0, 2.0, 0.0, 4.0, -2.0, 0.0, 1.0, 1.0, 0.0]
        );
        let planar = Demonstration::from_positions(vec![0.0, 1.0], vec![0.0; 4], 2).unwrap();
        assert!(matches!(
            joint_matrix(&[a, planar]),
            Err(DataError::MixedDimensions {
                index: 1,
                expected: 1,
                found: 2
            })
        ));
        assert!(matches!(
            joint_matrix(&[]),
            Err(DataError::NoDemonstrations)
        ));
    }
}
