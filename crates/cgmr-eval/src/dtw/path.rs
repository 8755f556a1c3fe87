//! The optimal warping path, with 2-bit back-pointers: `n m / 4` bytes for `n x m` points.

use std::mem;

use super::{DtwAlignment, fill_costs, first_row};
use crate::error::{EvalError, Metric};
use crate::path::{Path, finite_or_overflow, require_same_dim};

/// The largest `n x m` that [`dtw_path`] aligns: 2^32 cells, 1 GiB of back-pointers and
/// some seconds of work. Longer curves are [`EvalError::AlignmentTooLarge`]; resample
/// them first, or use [`dtw_distance`](crate::dtw_distance), which needs no matrix.
pub const MAX_ALIGNMENT_CELLS: u64 = 1 << 32;

/// Back-pointer codes, 2 bits per cell. The first row and column need none: their only
/// predecessor is fixed (the cell to the left, the cell above).
const DIAGONAL: u8 = 0b00;
/// From `(i-1, j)`: `a` advanced, `b` repeated.
const ADVANCE_FIRST: u8 = 0b01;
/// From `(i, j-1)`: `b` advanced, `a` repeated (bit 1 wins over bit 0, see the encoder).
const ADVANCE_SECOND: u8 = 0b10;
const CELLS_PER_BYTE: usize = 4;

/// An optimal DTW alignment between `a` and `b`: the distance of
/// [`dtw_distance`](crate::dtw_distance) and a warping path achieving it.
///
/// O(n m) time; memory `n * ceil(m / 4)` bytes of back-pointers (2 bits per cell) plus
/// O(m) for the rows and O(n + m) for the path: 2.5 MB for 10^4 x 10^3 points.
///
/// Among equally good predecessors the path prefers the diagonal step, then advancing `a`
/// only, then advancing `b` only, so it is deterministic.
///
/// # Errors
/// [`EvalError::DimensionMismatch`] if the dimensions differ,
/// [`EvalError::AlignmentTooLarge`] if `n m` exceeds [`MAX_ALIGNMENT_CELLS`] or the
/// back-pointers cannot be allocated, [`EvalError::Overflow`] if the distance exceeds
/// `f64::MAX`.
pub fn dtw_path(a: Path<'_>, b: Path<'_>) -> Result<DtwAlignment, EvalError> {
    require_same_dim(a, b)?;
    let (n, m) = (a.num_points(), b.num_points());
    let too_large = || EvalError::AlignmentTooLarge {
        first: n,
        second: m,
    };
    if (n as u64).saturating_mul(m as u64) > MAX_ALIGNMENT_CELLS {
        return Err(too_large());
    }
    let row_bytes = m.div_ceil(CELLS_PER_BYTE);
    let total = n.checked_mul(row_bytes).ok_or_else(too_large)?;
    let mut pointers: Vec<u8> = Vec::new();
    pointers.try_reserve_exact(total).map_err(|_| too_large())?;
    pointers.resize(total, 0);

    let mut previous = vec![0.0; m];
    let mut current = vec![0.0; m];
    let mut costs = vec![0.0; m];
    let mut codes = vec![DIAGONAL; m];
    // The same operations as dtw_distance, so the two distances agree.
    for ((i, p), row_pointers) in a
        .points()
        .enumerate()
        .zip(pointers.chunks_exact_mut(row_bytes))
    {
        fill_costs(p, b, &mut costs);
        if i == 0 {
            first_row(&costs, &mut current);
        } else {
            let mut left = previous[0] + costs[0];
            current[0] = left;
            let rest = current[1..]
                .iter_mut()
                .zip(&costs[1..])
                .zip(&mut codes[1..]);
            for (((slot, cost), code), up) in rest.zip(previous.windows(2)) {
                // Branch-free selection: ties prefer the diagonal, then advancing `a`.
                let advance_first = up[1] < up[0];
                let best_above = if advance_first { up[1] } else { up[0] };
                let advance_second = left < best_above;
                left = if advance_second { left } else { best_above } + cost;
                *slot = left;
                *code = u8::from(advance_first) | (u8::from(advance_second) << 1);
            }
            pack(&codes, row_pointers);
        }
        mem::swap(&mut previous, &mut current);
    }
    let distance = finite_or_overflow(previous[m - 1], Metric::DtwDistance)?;

    let mut path = Vec::with_capacity(n + m - 1);
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        path.push((i, j));
        let code = match (i, j) {
            (0, 0) => break,
            (0, _) => ADVANCE_SECOND,
            (_, 0) => ADVANCE_FIRST,
            _ => unpack(&pointers[i * row_bytes..(i + 1) * row_bytes], j),
        };
        if code & ADVANCE_SECOND != 0 {
            j -= 1;
        } else if code & ADVANCE_FIRST != 0 {
            i -= 1;
        } else {
            (i, j) = (i - 1, j - 1);
        }
    }
    path.reverse();
    Ok(DtwAlignment {
        distance,
        path,
        points: (n, m),
        dim: a.dim(),
    })
}

/// Packs one row's 2-bit codes, four to a byte, cell `j` at bits `2 (j % 4)`.
fn pack(codes: &[u8], row: &mut [u8]) {
    for (byte, four) in row.iter_mut().zip(codes.chunks(CELLS_PER_BYTE)) {
        *byte = four
            .iter()
            .enumerate()
            .fold(0, |packed, (k, code)| packed | (code << (2 * k)));
    }
}

/// The code of cell `j` of a packed row.
fn unpack(row: &[u8], j: usize) -> u8 {
    (row[j / CELLS_PER_BYTE] >> (2 * (j % CELLS_PER_BYTE))) & 0b11
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_pack_and_unpack() {
        let codes = [0, 1, 2, 3, 3, 2, 1];
        let mut row = [0u8; 2];
        pack(&codes, &mut row);
        for (j, code) in codes.iter().enumerate() {
            assert_eq!(unpack(&row, j), *code);
        }
    }

    #[test]
    fn alignments_over_the_cell_bound_are_refused() {
        // Never allocated: the bound is checked first (2^17 x 2^16 = 2^33 cells).
        let (long, short) = (vec![0.0; 1 << 17], vec![0.0; 1 << 16]);
        let (a, b) = (Path::new(1, &long).unwrap(), Path::new(1, &short).unwrap());
        assert_eq!(
            dtw_path(a, b),
            Err(EvalError::AlignmentTooLarge {
                first: 1 << 17,
                second: 1 << 16
            })
        );
        // dtw_distance needs no matrix (not run here: 2^33 cells take seconds).
    }
}
