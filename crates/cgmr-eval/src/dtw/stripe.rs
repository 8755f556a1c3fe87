//! The DTW recurrence over a stripe of `K` rows at once, column by column.
//!
//! Row by row, each cell waits for its left neighbour (a min and an add: the latency of
//! the whole row). Within a stripe, cell `(k, j)` needs only `(k-1, j)` and `(k, j-1)`, so
//! the `K` rows form `K` dependency chains that the processor overlaps, one column apart.
//! Each cell still gets `min(D(i-1, j-1), D(i-1, j), D(i, j-1)) + cost` with the same
//! comparisons in the same order, so the values and tie-breaks are those of a row-by-row
//! evaluation.

use super::bound::upper_bound;
use super::cost::StripeCosts;
use super::suffix::Suffixes;
use crate::path::Path;

/// Rows per stripe: enough independent chains to hide the min + add latency.
pub(super) const STRIPE: usize = 4;

/// Where a cell's best predecessor is, 2 bits: bit 0 set if `D(i-1, j) < D(i-1, j-1)`
/// (advance the first curve), bit 1 if `D(i, j-1)` is smaller still (advance the second).
/// Neither bit: the diagonal. Ties therefore prefer the diagonal, then advancing the first
/// curve.
pub(super) const ADVANCE_FIRST: u8 = 0b01;
pub(super) const ADVANCE_SECOND: u8 = 0b10;
/// Codes per byte of back-pointers (and the most rows in a stripe).
pub(super) const CELLS_PER_BYTE: usize = 4;

/// What a sweep does with the back-pointer codes.
pub(super) trait Recorder {
    /// The codes of column `j >= 1` of the `K <= 4` rows from `first_row` on: row
    /// `first_row + k` at bits `2k` of `byte`.
    fn column<const K: usize>(&mut self, first_row: usize, j: usize, byte: u8);
}

/// The distance alone: no codes kept (the compiler removes their computation).
pub(super) struct NoCodes;

impl Recorder for NoCodes {
    #[inline(always)]
    fn column<const K: usize>(&mut self, _: usize, _: usize, _: u8) {}
}

/// Runs the recurrence over every point of `outer` (rows) against `inner` (columns),
/// leaving `D(n-1, m-1)` in `row[m - 1]` (`row` has `m = inner.num_points()` values; the
/// others are those of the last row where they could matter, and above the bound or
/// infinite elsewhere).
pub(super) fn sweep(
    outer: Path<'_>,
    inner: Path<'_>,
    row: &mut [f64],
    recorder: &mut impl Recorder,
) {
    match inner.dim() {
        1 => sweep_fixed::<1>(outer, inner, row, recorder),
        2 => sweep_fixed::<2>(outer, inner, row, recorder),
        3 => sweep_fixed::<3>(outer, inner, row, recorder),
        _ => sweep_fixed::<0>(outer, inner, row, recorder),
    }
}

/// [`sweep`] for points of dimension `DIM` (0: any).
fn sweep_fixed<const DIM: usize>(
    outer: Path<'_>,
    inner: Path<'_>,
    row: &mut [f64],
    recorder: &mut impl Recorder,
) {
    let (first, rest) = outer.as_slice().split_at(outer.dim());
    // D(0, j): the running sum of the first row's costs.
    let first = StripeCosts::<1, DIM>::new(first);
    let mut running = 0.0;
    for (slot, q) in row.iter_mut().zip(inner.points()) {
        running += first.column(q)[0];
        *slot = running;
    }
    let bound = upper_bound(outer, inner);
    // Row 0's sums grow along it: its cells at most the bound are a prefix (never empty).
    let last = row.iter().rposition(|&v| v <= bound).unwrap_or(0);
    let mut sweep = Stripes {
        inner,
        bound,
        suffixes: Suffixes::new(outer, inner, bound),
        span: (0, last),
        next_row: 1,
    };
    // Full stripes, then the at most STRIPE - 1 remaining rows in halving ones.
    let rest = sweep.advance::<STRIPE, DIM>(rest, row, recorder);
    let rest = sweep.advance::<2, DIM>(rest, row, recorder);
    sweep.advance::<1, DIM>(rest, row, recorder);
}

/// The state of a sweep between its stripes.
struct Stripes<'p> {
    inner: Path<'p>,
    /// At least the distance: columns whose every predecessor is above it are skipped
    /// (`bound.rs` shows why the result is unchanged).
    bound: f64,
    /// What a path still pays after each row and column (`suffix.rs`).
    suffixes: Suffixes,
    /// The first and last columns of the row whose values are at most the bound (outside
    /// them every value is above it).
    span: (usize, usize),
    next_row: usize,
}

impl Stripes<'_> {
    /// Advances through as many stripes of `K` rows of `rows` as fit; returns the rest.
    fn advance<'r, const K: usize, const DIM: usize>(
        &mut self,
        rows: &'r [f64],
        row: &mut [f64],
        recorder: &mut impl Recorder,
    ) -> &'r [f64] {
        let mut stripes = rows.chunks_exact(K * self.inner.dim());
        for stripe in &mut stripes {
            let first_row = self.next_row;
            // The stripe's last row has the smallest row bound of its rows.
            let row_suffix = self.suffixes.rows[first_row + K - 1];
            advance(
                &StripeCosts::<K, DIM>::new(stripe),
                self.inner,
                Limits {
                    bound: self.bound,
                    ceiling: self.suffixes.ceiling,
                    row_suffix,
                    column_suffixes: &self.suffixes.columns,
                },
                &mut self.span,
                row,
                |j, byte| recorder.column::<K>(first_row, j, byte),
            );
            self.next_row += K;
        }
        stripes.remainder()
    }
}

/// What decides which cells of a stripe are skipped: the bound, and the suffix bounds of
/// `suffix.rs` (with the ceiling they are compared against).
struct Limits<'s> {
    bound: f64,
    ceiling: f64,
    row_suffix: f64,
    column_suffixes: &'s [f64],
}

/// Advances `row` from `D(i-1, .)` to `D(i+K-1, .)`: the `K` rows of `costs` below it,
/// exact where they can matter (see `bound.rs` and `suffix.rs`), and above the bound or
/// infinite elsewhere. Only the columns from the first one
/// whose predecessors can be at most `bound` to the last one are visited (`span`: the
/// previous row's first and last columns at most `bound`, updated to this stripe's).
///
/// `record(j, byte)` receives the codes of column `j >= 1`, row `k` of the stripe at bits
/// `2k` (see [`Recorder::column`]); column 0 needs none (its only predecessor is above). A
/// no-op `record` lets the compiler drop the codes entirely.
#[inline(always)]
fn advance<const K: usize, const DIM: usize>(
    costs: &StripeCosts<'_, K, DIM>,
    inner: Path<'_>,
    limits: Limits<'_>,
    span: &mut (usize, usize),
    row: &mut [f64],
    mut record: impl FnMut(usize, u8),
) {
    const { assert!(K <= CELLS_PER_BYTE, "a column's codes fill one byte") };
    let Limits {
        bound,
        ceiling,
        row_suffix,
        column_suffixes,
    } = limits;
    // A constant step for fixed dimensions, so that the compiler drops the chunking.
    let step = if DIM == 0 { inner.dim() } else { DIM };
    let inner = inner.as_slice();
    let width = row.len();
    let mut points = inner.chunks_exact(step);
    let (first_slot, rest_slots) = row.split_at_mut(1);
    // Column 0: D(i, 0) = D(i-1, 0) + cost.
    let mut left = [0.0; K];
    let mut above = first_slot[0];
    if let Some(q) = points.next() {
        for (value, cost) in left.iter_mut().zip(costs.column(q)) {
            above += cost;
            *value = above;
        }
    }
    // D(i-1, j-1) for the stripe's top row: the row's previous value, before it is replaced.
    let mut diagonal_above = first_slot[0];
    first_slot[0] = above;
    // Columns before the previous row's first value at most the bound have every
    // predecessor above it (unless column 0 is not): they keep their values (above it).
    let (previous_first, previous_last) = *span;
    let start = if left.iter().any(|&v| v <= bound) {
        1
    } else {
        previous_first.max(1)
    };
    let (mut first, mut last) = if above <= bound {
        (0, 0)
    } else {
        (usize::MAX, 0)
    };
    if start > 1 && start < width {
        left = [f64::INFINITY; K];
        diagonal_above = rest_slots[start - 2];
    }
    for j in start..width {
        let slot = &mut rest_slots[j - 1];
        let q = &inner[j * step..(j + 1) * step];
        let mut above = *slot;
        let mut diagonal = diagonal_above;
        diagonal_above = above;
        // Every cell of the column is at least its smallest predecessor: when that is above
        // the bound, none of them is on an optimal path or decides one, and the costs (the
        // square roots) are skipped. Its codes stay 0 (never read).
        let floor = left
            .iter()
            .fold(smaller(above, diagonal), |m, &v| smaller(m, v));
        if floor > bound {
            if j > previous_last {
                // The previous row is above the bound from here on, and so is this column:
                // so is the rest of the stripe, and the row keeps its values there.
                break;
            }
            left = [floor; K];
            *slot = floor;
            continue;
        }
        // Every path through the column still pays at least the larger suffix bound after
        // reaching it: when even the cheapest arrival cannot finish below the bound, none is
        // on an optimal path, and `+inf` keeps them from deciding one.
        if floor > ceiling - row_suffix.max(column_suffixes[j]) {
            left = [f64::INFINITY; K];
            *slot = f64::INFINITY;
            continue;
        }
        let column = costs.column(q);
        let mut byte = 0;
        for (k, (value, cost)) in left.iter_mut().zip(column).enumerate() {
            // The plain comparisons (one `minsd` each): costs are never NaN, and `f64::min`'s
            // NaN handling would lengthen the chains.
            let advance_first = above < diagonal;
            let best_above = if advance_first { above } else { diagonal };
            let advance_second = *value < best_above;
            let best = if advance_second { *value } else { best_above } + cost;
            byte |= (u8::from(advance_first) | (u8::from(advance_second) << 1)) << (2 * k);
            diagonal = *value;
            *value = best;
            above = best;
        }
        *slot = above;
        record(j, byte);
        if above <= bound {
            first = first.min(j);
            last = j;
        }
    }
    *span = (first, last);
}

/// The smaller of two partial sums (never NaN, so the plain comparison).
#[inline(always)]
fn smaller(x: f64, y: f64) -> f64 {
    if y < x { y } else { x }
}
