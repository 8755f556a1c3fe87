//! Lower bounds on what a warping path still has to pay after a cell, which let the sweep
//! skip the cells that are cheap to reach but far from the end: a rollout that stalls away
//! from the demonstration, say, whose every later point costs at least its distance to the
//! nearest demonstrated point.
//!
//! A path from cell `(i, j)` to `(n-1, m-1)` visits every column after `j`, and in column
//! `j'` it pays at least `c_j' = min_i ||a_i - b_j'||`; so it pays at least
//! `C(j) = sum_{j' > j} c_j'`, and likewise `R(i)` over the rows after `i` (only the longer
//! curve's are computed, the other's taken as 0). With `h = max(R(i), C(j))`, a cell whose smallest predecessor `f` has `f + h > B` (`B` the
//! upper bound of `bound.rs`) is on no optimal path. The sweep stores `+inf` there.
//!
//! Why the result is unchanged: let `E` be the full sweep's values and `pi` the path its
//! back-pointers trace. Every stored value `s` is `>= E` or `> B`. That holds for a
//! computed cell if it holds for its predecessors, since costs are non-negative and
//! rounding is monotone; it holds for skipped cells and for the stale cells that
//! `bound.rs` leaves unvisited, whose values are `> B`. Along `pi` every cell is computed and
//! exact, by induction:
//! - it is not skipped. Its `f <= E`, and `E + h <= B` up to rounding. `E(n-1, m-1)` is `E`
//!   plus the later costs along `pi`, rounded at each step, and those costs are at least
//!   `h`;
//! - its minimum is the full sweep's. Its predecessor on `pi` is exact. Any other has
//!   `s >= E`, so it loses or ties as in the full sweep, or `s > B >= E(n-1, m-1)`, so it
//!   loses.
//!
//! The codes the path reads are therefore the full sweep's, and so is the distance.
//!
//! The test leaves room for rounding: `f > B (1 + eps) - h (1 - eps)`, with `eps` far above the
//! `(n + m) u` that the sums along a path and the sums of `c` can lose. `c_j` is computed
//! from the plain sums of squares, as the cost kernels compute them: the smallest such sum
//! gives exactly the smallest cost. Where that sum is outside the range in which the plain
//! formula is the distance, `c_j = 0` is used instead, which is always a lower bound.
//!
//! Finding `c_j` is a nearest-point query against the other curve, answered by a tree of
//! bounding boxes over runs of consecutive points (a curve's neighbours are close), started
//! from the previous query's answer: typically about `log(n)` boxes and a few leaves, some
//! 160 ns on LASA curves. At worst (the centre of a circular curve, equally far from all of
//! it) a query scans every point, a row of squared distances without square roots: still
//! less than the sweep's row.

use crate::geometry::{plain_sum_is_accurate, sum_of_squares};
use crate::path::Path;

/// Points per leaf of the tree.
const LEAF: usize = 8;

/// The suffix bounds of a sweep of `outer` (rows) against `inner` (columns).
pub(super) struct Suffixes {
    /// `R(i) (1 - eps)` per row.
    pub(super) rows: Vec<f64>,
    /// `C(j) (1 - eps)` per column.
    pub(super) columns: Vec<f64>,
    /// `B (1 + eps)`; `+inf` when that overflows, which turns the test off.
    pub(super) ceiling: f64,
}

impl Suffixes {
    pub(super) fn new(outer: Path<'_>, inner: Path<'_>, bound: f64) -> Self {
        let (n, m) = (outer.num_points(), inner.num_points());
        // Far above the (n + m) u = (n + m) EPSILON / 2 that the rounded sums can lose.
        let eps = 8.0 * (n as f64 + m as f64 + 8.0) * f64::EPSILON;
        let ceiling = bound * (1.0 + eps);
        if !ceiling.is_finite() || eps >= 0.5 {
            return Suffixes {
                rows: vec![0.0; n],
                columns: vec![0.0; m],
                ceiling: f64::INFINITY,
            };
        }
        // Only the longer curve's bounds (both curves' when equally long): a stall or a slow
        // stretch, what the bounds prune, is what makes a curve longer, and the shorter
        // curve's bounds cost as many queries against a deeper tree for little. On the LASA
        // benchmark the rows' bounds of `dtw_path(demo, rollout)` added 6% to what the
        // columns' prune, and cost more than that saved.
        let bounds = |queries: Path<'_>, points: Path<'_>| {
            if queries.num_points() >= points.num_points() {
                suffix_sums(queries, points, 1.0 - eps)
            } else {
                vec![0.0; queries.num_points()]
            }
        };
        Suffixes {
            rows: bounds(outer, inner),
            columns: bounds(inner, outer),
            ceiling,
        }
    }
}

/// Per point `k` of `queries`: `shrink * sum_{k' > k} c_k'`, with `c_k'` a lower bound on
/// the distance from query point `k'` to the nearest point of `points`.
fn suffix_sums(queries: Path<'_>, points: Path<'_>, shrink: f64) -> Vec<f64> {
    let tree = Tree::new(points);
    let mut stack = Vec::with_capacity(2 * tree.depth + 2);
    let mut hint = 0;
    // First each point's own bound, then in place the shrunk sums of the later ones.
    let nearest = match points.dim() {
        1 => Tree::nearest::<1>,
        2 => Tree::nearest::<2>,
        3 => Tree::nearest::<3>,
        _ => Tree::nearest::<0>,
    };
    let mut sums: Vec<f64> = queries
        .points()
        .map(|q| {
            let (sum_sq, index) = nearest(&tree, q, hint, &mut stack);
            hint = index;
            if plain_sum_is_accurate(sum_sq) {
                sum_sq.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let mut after = 0.0;
    for sum in sums.iter_mut().rev() {
        let own = *sum;
        *sum = after * shrink;
        after += own;
    }
    sums
}

/// A node of the tree: the points `start..end` and their bounding box; an inner node's
/// children split the range in halves.
struct Node {
    start: usize,
    end: usize,
    /// Indices of the two children, or `None` for a leaf.
    children: Option<(usize, usize)>,
}

/// Bounding boxes over runs of consecutive points of a curve, halved down to [`LEAF`]
/// points.
struct Tree<'p> {
    points: Path<'p>,
    nodes: Vec<Node>,
    /// Per node, `dim` lower corners then `dim` upper corners.
    boxes: Vec<f64>,
    depth: usize,
}

impl<'p> Tree<'p> {
    fn new(points: Path<'p>) -> Self {
        let n = points.num_points();
        let capacity = 2 * n.div_ceil(LEAF);
        let mut tree = Tree {
            points,
            nodes: Vec::with_capacity(capacity),
            boxes: Vec::with_capacity(capacity * 2 * points.dim()),
            depth: 0,
        };
        tree.build(0, n, 1);
        tree
    }

    /// Adds the node of `start..end` and its subtree; returns its index.
    fn build(&mut self, start: usize, end: usize, depth: usize) -> usize {
        self.depth = self.depth.max(depth);
        let dim = self.points.dim();
        let index = self.nodes.len();
        self.nodes.push(Node {
            start,
            end,
            children: None,
        });
        // Node `k`'s box is at `2 dim k` (boxes are pushed with their nodes): a leaf's from
        // its points, an inner node's from its children's boxes.
        let first = self.boxes.len();
        self.boxes.resize(first + 2 * dim, 0.0);
        if end - start > LEAF {
            let middle = start + (end - start) / 2;
            let left = self.build(start, middle, depth + 1);
            let right = self.build(middle, end, depth + 1);
            self.nodes[index].children = Some((left, right));
            for d in 0..2 * dim {
                let (l, r) = (
                    self.boxes[2 * dim * left + d],
                    self.boxes[2 * dim * right + d],
                );
                self.boxes[first + d] = if d < dim { l.min(r) } else { l.max(r) };
            }
        } else {
            let (lower, upper) = self.boxes[first..].split_at_mut(dim);
            lower.copy_from_slice(self.points.point(start));
            upper.copy_from_slice(self.points.point(start));
            for p in start + 1..end {
                for ((lo, hi), &x) in lower
                    .iter_mut()
                    .zip(upper.iter_mut())
                    .zip(self.points.point(p))
                {
                    *lo = lo.min(x);
                    *hi = hi.max(x);
                }
            }
        }
        index
    }

    /// The plain sum of squares from `q` to the box of `node`: at most that of any of its
    /// points (each gap `lo - q` or `q - hi` is at most the point's difference, rounding
    /// being monotone).
    #[inline(always)]
    fn box_sum_of_squares<const DIM: usize>(&self, node: usize, q: &[f64]) -> f64 {
        let dim = if DIM == 0 { self.points.dim() } else { DIM };
        let corners = &self.boxes[2 * dim * node..2 * dim * (node + 1)];
        let (lower, upper) = corners.split_at(dim);
        let mut sum_sq = 0.0;
        for ((lo, hi), x) in lower.iter().zip(upper).zip(q) {
            let gap = if x < lo {
                lo - x
            } else if x > hi {
                x - hi
            } else {
                0.0
            };
            sum_sq += gap * gap;
        }
        sum_sq
    }

    /// The smallest plain sum of squares from `q` to a point, and that point's index,
    /// starting from point `hint`. `stack` is scratch. `DIM` is the dimension, or 0 for
    /// any (a constant lets the compiler unroll the coordinates).
    fn nearest<const DIM: usize>(
        &self,
        q: &[f64],
        hint: usize,
        stack: &mut Vec<(usize, f64)>,
    ) -> (f64, usize) {
        let dim = if DIM == 0 { self.points.dim() } else { DIM };
        let (points, q) = (self.points.as_slice(), &q[..dim]);
        let point = |p: usize| &points[p * dim..(p + 1) * dim];
        let mut best = (sum_of_squares(point(hint), q), hint);
        stack.clear();
        stack.push((0, self.box_sum_of_squares::<DIM>(0, q)));
        while let Some((node, floor)) = stack.pop() {
            // Nothing in the box can be smaller than the best so far.
            if floor >= best.0 {
                continue;
            }
            let Node {
                start,
                end,
                children,
            } = self.nodes[node];
            match children {
                None => {
                    for p in start..end {
                        let sum_sq = sum_of_squares(point(p), q);
                        if sum_sq < best.0 {
                            best = (sum_sq, p);
                        }
                    }
                }
                Some((left, right)) => {
                    let (l, r) = (
                        self.box_sum_of_squares::<DIM>(left, q),
                        self.box_sum_of_squares::<DIM>(right, q),
                    );
                    // The nearer child last, so that it is searched first.
                    let (near, far) = if l <= r {
                        ((left, l), (right, r))
                    } else {
                        ((right, r), (left, l))
                    };
                    for (child, floor) in [far, near] {
                        if floor < best.0 {
                            stack.push((child, floor));
                        }
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::euclidean_distance;
    use proptest::prelude::*;

    /// Ordinary, tied and huge / tiny coordinates (the last two outside the plain formula's
    /// range, where the bound falls back to 0).
    fn coordinate() -> impl Strategy<Value = f64> {
        prop_oneof![
            3 => (-3i32..=3).prop_map(f64::from),
            2 => -100.0..100.0f64,
            1 => (-1.0..1.0f64).prop_map(|x| x * 1e160),
            1 => (-1.0..1.0f64).prop_map(|x| x * 1e-160),
        ]
    }

    fn curves() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
        (1usize..=3, 1usize..=60, 1usize..=60).prop_flat_map(|(dim, n, m)| {
            (
                Just(dim),
                prop::collection::vec(coordinate(), n * dim),
                prop::collection::vec(coordinate(), m * dim),
            )
        })
    }

    proptest! {
        #![proptest_config(cgmr_testkit::config(512))]

        /// The tree finds the exact smallest plain sum, and each bound is at most every
        /// cost of its column (the property the sweep relies on).
        #[test]
        fn nearest_is_exact_and_bounds_are_below_every_cost((dim, a, b) in curves(), hint in any::<prop::sample::Index>()) {
            let (queries, points) = (Path::new(dim, &a).unwrap(), Path::new(dim, &b).unwrap());
            let tree = Tree::new(points);
            let mut stack = Vec::new();
            let hint = hint.index(points.num_points());
            for q in queries.points() {
                let brute = points
                    .points()
                    .map(|p| sum_of_squares(p, q))
                    .fold(f64::INFINITY, f64::min);
                let (found, index) = match dim {
                    2 => tree.nearest::<2>(q, hint, &mut stack),
                    _ => tree.nearest::<0>(q, hint, &mut stack),
                };
                prop_assert_eq!(found.to_bits(), brute.to_bits());
                prop_assert_eq!(sum_of_squares(points.point(index), q).to_bits(), found.to_bits());
            }
            let sums = suffix_sums(queries, points, 1.0);
            let lowest: Vec<f64> = queries
                .points()
                .map(|q| points.points().map(|p| euclidean_distance(p, q)).fold(f64::INFINITY, f64::min))
                .collect();
            for k in 0..sums.len() {
                // The bound of each later point is at most its smallest cost; the sums of
                // bounds and of costs, a few hundred terms each, differ by far less than
                // the relative 1e-12 allowed here for their rounding.
                let costs: f64 = lowest[k + 1..].iter().sum();
                prop_assert!(sums[k] <= costs * (1.0 + 1e-12), "{} > {}", sums[k], costs);
            }
        }
    }

    #[test]
    fn a_stalled_curve_far_from_the_other_has_large_bounds() {
        // The second curve waits 50 samples at distance 10 from the first's end.
        let a: Vec<f64> = (0..20).flat_map(|k| [f64::from(k), 0.0]).collect();
        let b: Vec<f64> = (0..50).flat_map(|_| [19.0, 10.0]).collect();
        let sums = suffix_sums(Path::new(2, &b).unwrap(), Path::new(2, &a).unwrap(), 1.0);
        assert_eq!(sums[0], 49.0 * 10.0);
        assert_eq!(sums[49], 0.0);
    }
}
