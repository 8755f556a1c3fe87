//! The previous `dtw_path` (one byte per cell), kept as the oracle the packed one must
//! match exactly: the same distance bit for bit and the same path.

use std::mem;

use proptest::prelude::*;

use super::{DtwAlignment, dtw_path, fill_costs};
use crate::path::Path;

/// Where the best path into a cell came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    Start,
    Diagonal,
    AdvanceFirst,
    AdvanceSecond,
}

/// The one-byte-per-cell implementation, as it was (without its error handling).
fn byte_matrix_dtw_path(a: Path<'_>, b: Path<'_>) -> DtwAlignment {
    let (n, m) = (a.num_points(), b.num_points());
    let mut steps = vec![Step::Start; n * m];
    let mut previous = vec![0.0; m];
    let mut current = vec![0.0; m];
    let mut costs = vec![0.0; m];
    for ((i, p), row_steps) in a.points().enumerate().zip(steps.chunks_exact_mut(m)) {
        fill_costs(p, b, &mut costs);
        if i == 0 {
            let mut running = 0.0;
            for ((slot, cost), step) in current.iter_mut().zip(&costs).zip(row_steps.iter_mut()) {
                running += cost;
                *slot = running;
                *step = Step::AdvanceSecond;
            }
            row_steps[0] = Step::Start;
        } else {
            let mut left = previous[0] + costs[0];
            current[0] = left;
            row_steps[0] = Step::AdvanceFirst;
            let rest = current[1..]
                .iter_mut()
                .zip(&costs[1..])
                .zip(&mut row_steps[1..]);
            for (((slot, cost), step), up) in rest.zip(previous.windows(2)) {
                let advance_first = up[1] < up[0];
                let best_above = if advance_first { up[1] } else { up[0] };
                let advance_second = left < best_above;
                left = if advance_second { left } else { best_above } + cost;
                *slot = left;
                *step = match (advance_second, advance_first) {
                    (true, _) => Step::AdvanceSecond,
                    (false, true) => Step::AdvanceFirst,
                    (false, false) => Step::Diagonal,
                };
            }
        }
        mem::swap(&mut previous, &mut current);
    }
    let mut path = Vec::with_capacity(n + m - 1);
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        path.push((i, j));
        match steps[i * m + j] {
            Step::Start => break,
            Step::Diagonal => (i, j) = (i - 1, j - 1),
            Step::AdvanceFirst => i -= 1,
            Step::AdvanceSecond => j -= 1,
        }
    }
    path.reverse();
    DtwAlignment {
        distance: previous[m - 1],
        path,
        points: (n, m),
        dim: a.dim(),
    }
}

/// Coordinates with many ties (small integers, zeros), ordinary values and huge / tiny
/// magnitudes, so that equal costs and equal partial sums, where the tie rules decide, are
/// common.
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (-2i32..=2).prop_map(f64::from),
        1 => -100.0..100.0f64,
        1 => (-1.0..1.0f64).prop_map(|x| x * 1e150),
        1 => (-1.0..1.0f64).prop_map(|x| x * 1e-150),
    ]
}

fn pair() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
    (1usize..=4, 1usize..=40, 1usize..=40).prop_flat_map(|(dim, n, m)| {
        (
            Just(dim),
            prop::collection::vec(coordinate(), n * dim),
            prop::collection::vec(coordinate(), m * dim),
        )
    })
}

proptest! {
    #![proptest_config(cgmr_testkit::config(256))]

    #[test]
    fn the_packed_path_equals_the_byte_matrix_oracle((dim, a_data, b_data) in pair()) {
        let a = Path::new(dim, &a_data).unwrap();
        let b = Path::new(dim, &b_data).unwrap();
        let packed = dtw_path(a, b).unwrap();
        let oracle = byte_matrix_dtw_path(a, b);
        prop_assert_eq!(packed.distance().to_bits(), oracle.distance.to_bits());
        prop_assert_eq!(packed, oracle);
    }
}

#[test]
fn the_packed_path_equals_the_oracle_on_a_long_retimed_curve() {
    // 997 x 1003 points of one spiral with different samplings: many near-ties.
    let spiral = |n: usize| -> Vec<f64> {
        (0..n)
            .flat_map(|k| {
                let t = k as f64 / (n - 1) as f64;
                let (s, c) = (6.0 * t).sin_cos();
                [100.0 * (1.0 - t) * c, 100.0 * (1.0 - t) * s]
            })
            .collect()
    };
    let (first, second) = (spiral(997), spiral(1003));
    let a = Path::new(2, &first).unwrap();
    let b = Path::new(2, &second).unwrap();
    assert_eq!(dtw_path(a, b).unwrap(), byte_matrix_dtw_path(a, b));
}
