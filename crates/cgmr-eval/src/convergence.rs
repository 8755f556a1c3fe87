//! The global-convergence check: rollouts from a grid of starts over a box around the data.

use cgmr_core::{DynamicalSystem, Outcome, RolloutConfig, SystemError};
use cgmr_data::Demonstration;
use serde::{Deserialize, Serialize};

/// How much larger than the data's bounding box the grid's box is, per side (protocol: 3x).
pub const GRID_BOX_SCALE: f64 = 3.0;

/// The most starts [`grid_starts`] makes (`per_side^dim`); the benchmark refuses larger
/// grids before any work.
pub const MAX_GRID_STARTS: usize = 1_000_000;

/// `per_side^dim` start points on a regular grid (corners included) over the box of
/// [`GRID_BOX_SCALE`] times the bounding box of every demonstrated position, centred on it.
/// A degenerate side (all data at one coordinate) is widened to the box's largest side.
/// Points are row-major, the last coordinate varying fastest. Empty for `per_side == 0`, no
/// demonstrations, or more than [`MAX_GRID_STARTS`] points.
pub fn grid_starts(demos: &[Demonstration], per_side: usize) -> Vec<Vec<f64>> {
    if per_side == 0 {
        return Vec::new();
    }
    let Some((lower, upper)) = cgmr_data::bounding_box(demos) else {
        return Vec::new();
    };
    let m = lower.len();
    let widest = lower
        .iter()
        .zip(&upper)
        .map(|(l, u)| u - l)
        .fold(0.0, f64::max)
        .max(1.0);
    let axes: Vec<Vec<f64>> = lower
        .iter()
        .zip(&upper)
        .map(|(l, u)| {
            let centre = 0.5 * (l + u);
            let side = if u > l { u - l } else { widest };
            let half = 0.5 * GRID_BOX_SCALE * side;
            (0..per_side)
                .map(|i| {
                    if per_side == 1 {
                        centre
                    } else {
                        centre - half + 2.0 * half * i as f64 / (per_side - 1) as f64
                    }
                })
                .collect()
        })
        .collect();
    let Some(total) = grid_size(per_side, m) else {
        return Vec::new();
    };
    (0..total)
        .map(|mut index| {
            let mut point = vec![0.0; m];
            for d in (0..m).rev() {
                point[d] = axes[d][index % per_side];
                index /= per_side;
            }
            point
        })
        .collect()
}

/// `per_side^dim`, if it is at most [`MAX_GRID_STARTS`] (`None` otherwise: refuse such a
/// grid before any work).
pub fn grid_size(per_side: usize, dim: usize) -> Option<usize> {
    u32::try_from(dim)
        .ok()
        .and_then(|d| per_side.checked_pow(d))
        .filter(|&n| n <= MAX_GRID_STARTS)
}

/// The benchmark protocol's arrival tolerance as a fraction: of the start's distance to the
/// target for a reproduction, of [`data_diagonal`] for a grid start.
pub const DEFAULT_TOLERANCE_FRACTION: f64 = 0.01;

/// The diagonal of the bounding box of every demonstrated position (0 for no data). The
/// grid's arrival tolerance is a fraction of it: a fraction of each start's own distance
/// would ask a start on the target itself to get within a fraction of zero.
pub fn data_diagonal(demos: &[Demonstration]) -> f64 {
    let Some((lower, upper)) = cgmr_data::bounding_box(demos) else {
        return 0.0;
    };
    lower
        .iter()
        .zip(&upper)
        .map(|(l, u)| (u - l) * (u - l))
        .sum::<f64>()
        .sqrt()
}

/// Where a rollout from the grid that did not converge stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StopPoint {
    /// The start.
    pub start: Vec<f64>,
    /// The last position.
    pub end: Vec<f64>,
    /// Distance from the end to the target.
    pub distance_to_target: f64,
    /// `"time cap"` or `"diverged"`.
    pub outcome: String,
    /// Time of the last sample (s).
    pub time: f64,
}

/// The result of the convergence check of one system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceCheck {
    /// Number of starts.
    pub starts: usize,
    /// How many reached the target within the tolerance.
    pub converged: usize,
    /// Where the others stopped.
    pub stops: Vec<StopPoint>,
}

impl ConvergenceCheck {
    /// `converged / starts` (1 for no starts).
    pub fn fraction(&self) -> f64 {
        if self.starts == 0 {
            1.0
        } else {
            self.converged as f64 / self.starts as f64
        }
    }
}

/// Rolls `system` out from every start and records which converge and where the others
/// stop.
///
/// # Errors
/// The system's error for a start of the wrong dimension or a non-finite one.
pub fn check_convergence(
    system: &dyn DynamicalSystem,
    starts: &[Vec<f64>],
    config: &RolloutConfig,
) -> Result<ConvergenceCheck, SystemError> {
    let mut check = ConvergenceCheck {
        starts: starts.len(),
        converged: 0,
        stops: Vec::new(),
    };
    for start in starts {
        let trajectory = system.reproduce(start, config)?.trajectory;
        if trajectory.converged() {
            check.converged += 1;
            continue;
        }
        // A diverged rollout's last sample is not finite: report the last finite one.
        let finite_len = (0..trajectory.len())
            .take_while(|&i| trajectory.position(i).iter().all(|v| v.is_finite()))
            .count();
        let last = finite_len.saturating_sub(1);
        let end = trajectory.position(last).to_vec();
        let distance_to_target = end
            .iter()
            .zip(system.target())
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        check.stops.push(StopPoint {
            start: start.clone(),
            end,
            distance_to_target,
            outcome: match trajectory.outcome() {
                Outcome::Diverged => "diverged",
                _ => "time cap",
            }
            .to_owned(),
            time: trajectory.times()[last],
        });
    }
    Ok(check)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_demo() -> Demonstration {
        // x from 10 to 0, y from 4 to 0: bounding box [0, 10] x [0, 4].
        let times: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        let positions = (0..11)
            .flat_map(|i| [10.0 - i as f64, 4.0 - 0.4 * i as f64])
            .collect();
        Demonstration::from_positions(times, positions, 2).unwrap()
    }

    #[test]
    fn grid_covers_three_times_the_box_centred_on_it() {
        let starts = grid_starts(&[line_demo()], 3);
        assert_eq!(starts.len(), 9);
        // Box [0,10] x [0,4] scaled 3x about (5, 2): [-10, 20] x [-4, 8].
        assert_eq!(starts[0], vec![-10.0, -4.0]);
        assert_eq!(starts[1], vec![-10.0, 2.0]);
        assert_eq!(starts[4], vec![5.0, 2.0]);
        assert_eq!(starts[8], vec![20.0, 8.0]);
    }

    fn coordinate() -> impl proptest::strategy::Strategy<Value = f64> {
        use proptest::prelude::*;
        prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(1.0),
            -1e3..1e3_f64,
            -1e100..1e100_f64,
            -1e-300..1e-300_f64,
        ]
    }

    proptest::proptest! {
        #![proptest_config(cgmr_testkit::config(256))]

        /// Any data (zeros, ties, huge and tiny magnitudes): `n^2` finite starts whose
        /// first and last points are the scaled box's corners, centred on the data's box.
        #[test]
        fn grid_is_finite_and_centred(
            points in proptest::collection::vec((coordinate(), coordinate()), 2..20),
            per_side in 2usize..6,
        ) {
            let times: Vec<f64> = (0..points.len()).map(|i| i as f64).collect();
            let flat: Vec<f64> = points.iter().flat_map(|(x, y)| [*x, *y]).collect();
            let demo = Demonstration::from_positions(times, flat, 2).unwrap();
            let starts = grid_starts(std::slice::from_ref(&demo), per_side);
            proptest::prop_assert_eq!(starts.len(), per_side * per_side);
            proptest::prop_assert!(starts.iter().flatten().all(|v| v.is_finite()));
            let (first, last) = (&starts[0], &starts[starts.len() - 1]);
            for d in 0..2 {
                let lo = points.iter().map(|p| if d == 0 { p.0 } else { p.1 }).fold(f64::INFINITY, f64::min);
                let hi = points.iter().map(|p| if d == 0 { p.0 } else { p.1 }).fold(f64::NEG_INFINITY, f64::max);
                proptest::prop_assert!(first[d] <= lo && last[d] >= hi);
                let centre = 0.5 * (first[d] + last[d]);
                // A degenerate axis borrows the widest side, so the grid's own extent sets
                // the rounding scale.
                let scale = first[d].abs().max(last[d].abs()).max(1.0);
                proptest::prop_assert!((centre - 0.5 * (lo + hi)).abs() <= 1e-9 * scale);
            }
            proptest::prop_assert!(data_diagonal(&[demo]).is_finite());
        }
    }

    #[test]
    fn grids_are_bounded() {
        assert_eq!(grid_size(1000, 2), Some(1_000_000));
        assert_eq!(grid_size(101, 3), None);
        assert_eq!(grid_size(usize::MAX, 2), None);
        assert_eq!(grid_size(3, 0), Some(1));
    }

    #[test]
    fn diagonal_of_the_data_box() {
        // Box [0, 10] x [0, 4].
        assert!((data_diagonal(&[line_demo()]) - 116.0_f64.sqrt()).abs() < 1e-12);
        assert_eq!(data_diagonal(&[]), 0.0);
    }

    #[test]
    fn degenerate_boxes_and_empty_inputs() {
        assert!(grid_starts(&[], 4).is_empty());
        assert!(grid_starts(&[line_demo()], 0).is_empty());
        assert_eq!(grid_starts(&[line_demo()], 1), vec![vec![5.0, 2.0]]);
        // All data on y = 0: the y side is widened to the x side.
        let times: Vec<f64> = (0..3).map(|i| i as f64).collect();
        let flat =
            Demonstration::from_positions(times, vec![2.0, 0.0, 1.0, 0.0, 0.0, 0.0], 2).unwrap();
        let starts = grid_starts(&[flat], 2);
        assert_eq!(starts[0], vec![-2.0, -3.0]);
        assert_eq!(starts[3], vec![4.0, 3.0]);
    }
}
