//! An upper bound on the DTW distance, which lets the sweep skip the cells that cannot
//! matter, with the result unchanged bit for bit.
//!
//! Why the result is unchanged: let `E` be the values of the full sweep and `B >= E(n-1,
//! m-1)`. The sweep skips a stripe's column when every predecessor it would read is above
//! `B`, and stores there that smallest predecessor (still above `B`). By induction every
//! stored value equals `E` where `E <= B`, and is above `B` where `E > B`: a comparison
//! between a value at most `B` and one above it has the same outcome either way, and a
//! cell whose `E` is at most `B` takes its minimum from a predecessor at most `B` (costs are
//! non-negative and rounding is monotone). The distance `E(n-1, m-1) <= B` is therefore
//! exact, and so are the codes the path reads: every cell on it is at most the distance.
//! (The one code bit that can differ, "advance the first curve" next to a winning "advance
//! the second", is never read: the second wins.)

use crate::geometry::euclidean_distance;
use crate::path::Path;

/// The cost of one warping path, summed in path order from `(0, 0)` as the sweep sums: a
/// bound on the sweep's distance, since along any path the sweep's `D` is at most the
/// running sum (`fl(min + c) <= fl(s + c)` for `min <= s`). The path is greedy: the cheapest
/// of the three next cells (ties: the diagonal, then advancing `outer`), 3 (n + m) costs.
pub(super) fn greedy_path_cost(outer: Path<'_>, inner: Path<'_>) -> f64 {
    let (last_i, last_j) = (outer.num_points() - 1, inner.num_points() - 1);
    let cost = |i: usize, j: usize| euclidean_distance(outer.point(i), inner.point(j));
    let (mut i, mut j) = (0, 0);
    let mut total = 0.0 + cost(0, 0);
    while (i, j) != (last_i, last_j) {
        let next = if i == last_i {
            (i, j + 1)
        } else if j == last_j {
            (i + 1, j)
        } else {
            let diagonal = cost(i + 1, j + 1);
            let down = cost(i + 1, j);
            let right = cost(i, j + 1);
            if diagonal <= down && diagonal <= right {
                (i + 1, j + 1)
            } else if down <= right {
                (i + 1, j)
            } else {
                (i, j + 1)
            }
        };
        (i, j) = next;
        total += cost(i, j);
    }
    total
}
