//! An upper bound on the DTW distance, which lets the sweep skip the cells that cannot
//! matter, with the result unchanged bit for bit.
//!
//! Why the result is unchanged: let `E` be the values of the full sweep and `B >= E(n-1,
//! m-1)`. The sweep skips a stripe's column when every predecessor it would read is above
//! `B`, and stores there that smallest predecessor (still above `B`); outside the span of
//! columns where the row above has values at most `B` it does not visit the columns at all,
//! and they keep the earlier rows' values (above `B`). A skipped cell is then above `B`
//! whatever its `E`: costs are non-negative and rounding is monotone, so a cell computed
//! from predecessors above `B` would be above it too. Such a value never wins a comparison
//! against a cell of the optimal path, which is at most the distance. With the suffix
//! bounds of `suffix.rs`, which skip more cells, the argument is made there for both kinds
//! of skip at once: the distance is exact, and so are the codes the path reads. (The one
//! code bit that can differ, "advance the first curve" next to a winning "advance the
//! second", is never read: the second wins.)
//!
//! The tighter `B`, the narrower the band of cells at most `B` around the optimal path, and
//! the fewer cells the sweep visits. `B` is the smaller of two path costs: a greedy path's
//! ([`greedy_path_cost`], often 5-30% above the distance on LASA curves, sometimes several
//! times) and the cheapest path in a corridor around a path found at coarser resolutions
//! ([`corridor_path_cost`], FastDTW-like, equal to the distance on 101 of 104 pairs of LASA
//! demonstrations at 1000 x 1000 and 4000 x 1000 points), which costs about a fifth of the
//! banded sweep.

use super::stripe::{ADVANCE_FIRST, ADVANCE_SECOND};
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

/// Rows and columns below which [`corridor_path_cost`] aligns a level in full rather than
/// from a coarser one.
const COARSEST: usize = 32;

/// How many cells the corridor reaches beyond the projected coarse path, on each side.
const RADIUS: usize = 1;

/// The smaller of the two bounds: the greedy path's cost and the corridor path's.
pub(super) fn upper_bound(outer: Path<'_>, inner: Path<'_>) -> f64 {
    let greedy = greedy_path_cost(outer, inner);
    let corridor = corridor_path_cost(outer, inner);
    if corridor < greedy { corridor } else { greedy }
}

/// The cost of the cheapest warping path inside a corridor around a near-optimal path
/// found at coarser resolutions (FastDTW-like): a bound on the sweep's distance, as the cost
/// of a warping path summed in path order from `(0, 0)`.
///
/// The curves are halved (each pair of consecutive points averaged) until one has at most
/// [`COARSEST`] points; that level is aligned in full, and each finer level inside the
/// cells covered by the coarser path's projection, widened by [`RADIUS`]. Every level's
/// corridor holds `O((n + m) RADIUS)` cells of that level, so the whole costs a small
/// multiple of `(n + m) RADIUS` point costs and that many bytes and partial sums.
///
/// The finest level's value is the corridor's recurrence `W(i, j) = fl(c + min)` over the
/// predecessors inside the corridor: by induction `D(i, j) <= W(i, j)` for the sweep's `D`
/// (its minimum is over more predecessors, rounding is monotone), and `W(n-1, m-1)` is the
/// cost of the corridor's best path summed in path order.
pub(super) fn corridor_path_cost(outer: Path<'_>, inner: Path<'_>) -> f64 {
    let dim = outer.dim();
    let (a, b) = (outer.as_slice(), inner.as_slice());
    let corridor = if outer.num_points() <= COARSEST || inner.num_points() <= COARSEST {
        Corridor::full(outer.num_points(), inner.num_points())
    } else {
        let path = coarse_path(&halve(a, dim), &halve(b, dim), dim);
        Corridor::around(&path, outer.num_points(), inner.num_points())
    };
    corridor.align(a, b, dim, false).0
}

/// An optimal path inside a corridor derived from coarser levels (in full at the coarsest).
fn coarse_path(a: &[f64], b: &[f64], dim: usize) -> Vec<(usize, usize)> {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let corridor = if n <= COARSEST || m <= COARSEST {
        Corridor::full(n, m)
    } else {
        let path = coarse_path(&halve(a, dim), &halve(b, dim), dim);
        Corridor::around(&path, n, m)
    };
    corridor.align(a, b, dim, true).1
}

/// The curve at half resolution: the mean of points `2k` and `2k + 1` (the last one alone
/// if the count is odd), as `x / 2 + y / 2` so that finite coordinates stay finite.
fn halve(points: &[f64], dim: usize) -> Vec<f64> {
    let mut half = Vec::with_capacity(points.len().div_ceil(2 * dim) * dim);
    for pair in points.chunks(2 * dim) {
        let (first, second) = pair.split_at(dim);
        if second.is_empty() {
            half.extend_from_slice(first);
        } else {
            half.extend(first.iter().zip(second).map(|(x, y)| 0.5 * x + 0.5 * y));
        }
    }
    half
}

/// The cells of each row `i` that a windowed DTW considers: columns `lo[i]..=hi[i]`, with
/// `lo[0] = 0`, `hi[n-1] = m-1`, both non-decreasing and `lo[i] <= hi[i-1] + 1`, so that
/// every cell has a predecessor inside (and a path back to `(0, 0)`).
struct Corridor {
    lo: Vec<usize>,
    hi: Vec<usize>,
    width: usize,
}

impl Corridor {
    fn full(n: usize, m: usize) -> Self {
        Corridor {
            lo: vec![0; n],
            hi: vec![m - 1; n],
            width: m,
        }
    }

    /// The cells of an `n x m` level covered by a path of the level of half its resolution
    /// (cell `(i, j)` covers `2i..=2i+1 x 2j..=2j+1`), widened by [`RADIUS`] cells.
    fn around(path: &[(usize, usize)], n: usize, m: usize) -> Self {
        let (mut lo, mut hi) = (vec![usize::MAX; n], vec![0; n]);
        for &(i, j) in path {
            for row in (2 * i..=2 * i + 1).filter(|&row| row < n) {
                lo[row] = lo[row].min(2 * j);
                hi[row] = hi[row].max((2 * j + 1).min(m - 1));
            }
        }
        // Widen: row i reaches the columns of rows i - RADIUS..=i + RADIUS, RADIUS further.
        let widen = |values: &[usize], pick: fn(usize, usize) -> usize| -> Vec<usize> {
            (0..n)
                .map(|i| {
                    let rows = i.saturating_sub(RADIUS)..=(i + RADIUS).min(n - 1);
                    rows.map(|k| values[k]).reduce(pick).unwrap_or(values[i])
                })
                .collect()
        };
        let mut lo: Vec<usize> = widen(&lo, usize::min)
            .into_iter()
            .map(|j| j.saturating_sub(RADIUS))
            .collect();
        let mut hi: Vec<usize> = widen(&hi, usize::max)
            .into_iter()
            .map(|j| (j + RADIUS).min(m - 1))
            .collect();
        // The invariants, whatever the path (they hold already for a warping path).
        lo[0] = 0;
        hi[n - 1] = m - 1;
        for i in (0..n - 1).rev() {
            lo[i] = lo[i].min(lo[i + 1]);
        }
        for i in 1..n {
            hi[i] = hi[i].max(hi[i - 1]);
            lo[i] = lo[i].min(hi[i - 1] + 1);
        }
        Corridor { lo, hi, width: m }
    }

    /// The windowed recurrence over the corridor: `W(n-1, m-1)`, and the path achieving it
    /// if `with_path` (ties as the sweep: the diagonal, then advancing `a`).
    fn align(
        &self,
        a: &[f64],
        b: &[f64],
        dim: usize,
        with_path: bool,
    ) -> (f64, Vec<(usize, usize)>) {
        let n = self.lo.len();
        let cost = |i: usize, j: usize| {
            euclidean_distance(&a[i * dim..(i + 1) * dim], &b[j * dim..(j + 1) * dim])
        };
        // Row i's cells start at starts[i] in `values` and `codes`.
        let mut starts = Vec::with_capacity(n + 1);
        let mut total = 0;
        for (lo, hi) in self.lo.iter().zip(&self.hi) {
            starts.push(total);
            total += hi - lo + 1;
        }
        starts.push(total);
        let mut codes = if with_path {
            vec![0u8; total]
        } else {
            Vec::new()
        };
        // Two rows of partial sums: the previous row's and the current one's.
        let mut previous: Vec<f64> = Vec::new();
        let mut current: Vec<f64> = Vec::with_capacity(self.width);
        for i in 0..n {
            let (lo, hi) = (self.lo[i], self.hi[i]);
            current.clear();
            // The previous row's columns (none for row 0).
            let (above_lo, above_hi) = if i > 0 {
                (self.lo[i - 1], self.hi[i - 1])
            } else {
                (1, 0)
            };
            let mut left = f64::INFINITY;
            for j in lo..=hi {
                // The predecessors inside the corridor (`+inf` for those outside): diagonal,
                // above, left, the first of the smallest winning.
                let has_diagonal = j > above_lo && j - 1 <= above_hi;
                let has_above = j >= above_lo && j <= above_hi;
                let diagonal = if has_diagonal {
                    previous[j - 1 - above_lo]
                } else {
                    f64::INFINITY
                };
                let above = if has_above {
                    previous[j - above_lo]
                } else {
                    f64::INFINITY
                };
                let (mut start, mut code) = (diagonal, 0);
                if above < start {
                    (start, code) = (above, ADVANCE_FIRST);
                }
                if left < start {
                    (start, code) = (left, ADVANCE_SECOND);
                }
                if start == f64::INFINITY {
                    // Every predecessor inside is infinite too (sums that overflowed), or
                    // there is none: the first one inside, so that the path stays inside.
                    // (0, 0) has none and starts the sums; (never) another cell without one
                    // keeps `+inf`.
                    code = if has_diagonal {
                        0
                    } else if has_above {
                        ADVANCE_FIRST
                    } else if j > lo {
                        ADVANCE_SECOND
                    } else {
                        0
                    };
                    if i == 0 && j == 0 {
                        start = 0.0;
                    }
                }
                left = start + cost(i, j);
                current.push(left);
                if with_path {
                    codes[starts[i] + j - lo] = code;
                }
            }
            std::mem::swap(&mut previous, &mut current);
        }
        let distance = previous[previous.len() - 1];
        if !with_path {
            return (distance, Vec::new());
        }
        let mut path = Vec::with_capacity(n + self.width);
        let (mut i, mut j) = (n - 1, self.width - 1);
        loop {
            path.push((i, j));
            if (i, j) == (0, 0) {
                break;
            }
            // Every cell but (0, 0) has its predecessor inside (see the invariants).
            (i, j) = match codes[starts[i] + j - self.lo[i]] {
                ADVANCE_SECOND => (i, j - 1),
                ADVANCE_FIRST => (i - 1, j),
                _ => (i - 1, j - 1),
            };
        }
        path.reverse();
        (distance, path)
    }
}
