//! The textbook DTW, written plainly (the full `n x m` matrix, one cell at a time, row by
//! row), as the oracle the striped sweeps must match exactly: the same distance bit for bit
//! and the same path.

use proptest::prelude::*;

use super::bound::{corridor_path_cost, greedy_path_cost, upper_bound};
use super::{DtwAlignment, dtw_distance, dtw_path};
use crate::geometry::euclidean_distance;
use crate::path::Path;

/// `D(i, j) = ||a_i - b_j|| + min(D(i-1, j-1), D(i-1, j), D(i, j-1))`, then the path back
/// from `(n-1, m-1)`, preferring the diagonal, then advancing `a`, then advancing `b`.
fn full_matrix_dtw(a: Path<'_>, b: Path<'_>) -> DtwAlignment {
    let (n, m) = (a.num_points(), b.num_points());
    let mut d = vec![vec![0.0; m]; n];
    for i in 0..n {
        for j in 0..m {
            let cost = euclidean_distance(a.point(i), b.point(j));
            d[i][j] = match (i, j) {
                (0, 0) => cost,
                (0, _) => d[0][j - 1] + cost,
                (_, 0) => d[i - 1][0] + cost,
                _ => {
                    let (diagonal, above, left) = (d[i - 1][j - 1], d[i - 1][j], d[i][j - 1]);
                    let best_above = if above < diagonal { above } else { diagonal };
                    (if left < best_above { left } else { best_above }) + cost
                }
            };
        }
    }
    let mut path = vec![(n - 1, m - 1)];
    let (mut i, mut j) = (n - 1, m - 1);
    while (i, j) != (0, 0) {
        (i, j) = if i == 0 {
            (0, j - 1)
        } else if j == 0 {
            (i - 1, 0)
        } else {
            let (diagonal, above, left) = (d[i - 1][j - 1], d[i - 1][j], d[i][j - 1]);
            let advance_first = above < diagonal;
            let best_above = if advance_first { above } else { diagonal };
            if left < best_above {
                (i, j - 1)
            } else if advance_first {
                (i - 1, j)
            } else {
                (i - 1, j - 1)
            }
        };
        path.push((i, j));
    }
    path.reverse();
    DtwAlignment {
        distance: d[n - 1][m - 1],
        path,
        points: (n, m),
        dim: a.dim(),
    }
}

/// Coordinates with many ties (small integers, zeros), ordinary values and huge / tiny
/// magnitudes, so that equal costs and equal partial sums, where the tie rules decide, are
/// common, and so are the costs that the scaled formula computes.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (-2i32..=2).prop_map(f64::from),
        1 => -100.0..100.0f64,
        1 => (-1.0..1.0f64).prop_map(|x| x * 1e150),
        1 => (-1.0..1.0f64).prop_map(|x| x * 1e-150),
        1 => (-1.0..1.0f64).prop_map(|x| x * 1e-170),
    ]
}

/// Up to 40 points a side: several full stripes, and every narrower remainder.
fn pair() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
    (1usize..=4, 1usize..=40, 1usize..=40).prop_flat_map(|(dim, n, m)| {
        (
            Just(dim),
            prop::collection::vec(coordinate(), n * dim),
            prop::collection::vec(coordinate(), m * dim),
        )
    })
}

/// A curve and a retimed, slightly perturbed copy of it (each point repeated 1 to 3 times,
/// some coordinates moved by a small integer): the optimal path then stays near the
/// diagonal, the bound is tight and most cells are skipped, with many exact ties.
fn near_copies() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
    (1usize..=3, 1usize..=30).prop_flat_map(|(dim, n)| {
        let points = prop::collection::vec(coordinate(), n * dim);
        let retiming = prop::collection::vec((1usize..=3, -1i32..=1, 0usize..dim), n);
        (Just(dim), points, retiming).prop_map(|(dim, a, retiming)| {
            let mut b = Vec::new();
            for (p, (repeats, shift, axis)) in a.chunks_exact(dim).zip(retiming) {
                for _ in 0..repeats {
                    b.extend_from_slice(p);
                }
                let last = b.len() - dim + axis;
                b[last] += f64::from(shift);
            }
            (dim, a, b)
        })
    })
}

proptest! {
    #![proptest_config(cgmr_testkit::config(512))]

    #[test]
    fn the_sweeps_equal_the_full_matrix_on_near_copies((dim, a_data, b_data) in near_copies()) {
        let a = Path::new(dim, &a_data).unwrap();
        let b = Path::new(dim, &b_data).unwrap();
        let oracle = full_matrix_dtw(a, b);
        prop_assert_eq!(dtw_path(a, b).unwrap(), oracle.clone());
        prop_assert_eq!(dtw_path(b, a).unwrap(), full_matrix_dtw(b, a));
        prop_assert_eq!(dtw_distance(a, b).unwrap().to_bits(), oracle.distance.to_bits());
    }

    #[test]
    fn the_bounds_are_at_least_the_distance((dim, a_data, b_data) in prop_oneof![pair(), near_copies()]) {
        let a = Path::new(dim, &a_data).unwrap();
        let b = Path::new(dim, &b_data).unwrap();
        for (outer, inner) in [(a, b), (b, a)] {
            let oracle = full_matrix_dtw(outer, inner);
            let (corridor, greedy) = (corridor_path_cost(outer, inner), greedy_path_cost(outer, inner));
            prop_assert!(corridor >= oracle.distance, "{} < {}", corridor, oracle.distance);
            prop_assert!(greedy >= oracle.distance);
            let bound = upper_bound(outer, inner);
            prop_assert_eq!(bound.to_bits(), corridor.min(greedy).to_bits());
            // A tight bound: every cell above the distance can be skipped, the results stay.
            if bound == oracle.distance {
                prop_assert_eq!(dtw_path(outer, inner).unwrap(), oracle.clone());
                prop_assert_eq!(dtw_distance(outer, inner).unwrap().to_bits(), oracle.distance.to_bits());
            }
        }
    }

    #[test]
    fn the_sweeps_equal_the_full_matrix((dim, a_data, b_data) in pair()) {
        let a = Path::new(dim, &a_data).unwrap();
        let b = Path::new(dim, &b_data).unwrap();
        let oracle = full_matrix_dtw(a, b);
        let alignment = dtw_path(a, b).unwrap();
        prop_assert_eq!(alignment.distance().to_bits(), oracle.distance.to_bits());
        prop_assert_eq!(&alignment, &oracle);
        // Both orders: dtw_distance sweeps along the longer curve whichever comes first.
        prop_assert_eq!(dtw_distance(a, b).unwrap().to_bits(), oracle.distance.to_bits());
        prop_assert_eq!(dtw_distance(b, a).unwrap().to_bits(), oracle.distance.to_bits());
    }
}

/// `n` points of one spiral arm (mm): curves sampled differently give many near-ties.
fn spiral(n: usize) -> Vec<f64> {
    (0..n)
        .flat_map(|k| {
            let t = k as f64 / (n - 1) as f64;
            let (s, c) = (6.0 * t).sin_cos();
            [100.0 * (1.0 - t) * c, 100.0 * (1.0 - t) * s]
        })
        .collect()
}

#[test]
fn the_sweeps_equal_the_full_matrix_on_long_retimed_curves() {
    // 997 x 1003 points (997 - 1 rows: 124 stripes of 8 and a remainder of 4).
    let (first, second) = (spiral(997), spiral(1003));
    let a = Path::new(2, &first).unwrap();
    let b = Path::new(2, &second).unwrap();
    let oracle = full_matrix_dtw(a, b);
    // The corridor finds the optimal path's cost here (the bound is tight).
    assert_eq!(corridor_path_cost(a, b), oracle.distance);
    assert_eq!(dtw_path(a, b).unwrap(), oracle);
    assert_eq!(dtw_path(b, a).unwrap(), full_matrix_dtw(b, a));
    assert_eq!(
        dtw_distance(a, b).unwrap().to_bits(),
        oracle.distance.to_bits()
    );
}

#[test]
fn identical_curves_tie_everywhere() {
    // Every cost on the diagonal is 0 and the curve repeats points: ties at every cell.
    let data: Vec<f64> = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0, 0.0, 0.0]
        .iter()
        .flat_map(|&x| [x, -x])
        .collect();
    let a = Path::new(2, &data).unwrap();
    let alignment = dtw_path(a, a).unwrap();
    assert_eq!(alignment, full_matrix_dtw(a, a));
    assert_eq!(alignment.distance(), 0.0);
}
