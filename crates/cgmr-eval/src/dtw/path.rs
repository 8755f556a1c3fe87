//! The optimal warping path, with 2-bit back-pointers: about `n m / 4` bytes for `n x m`
//! points, one byte per column for each 4 rows (the rows of a stripe of the sweep).

use super::DtwAlignment;
use super::stripe::{self, ADVANCE_FIRST, ADVANCE_SECOND, CELLS_PER_BYTE, Recorder};
use crate::error::{EvalError, Metric};
use crate::path::{Path, finite_or_overflow, require_same_dim};

/// The largest `n x m` that [`dtw_path`] aligns: 2^32 cells, 1 GiB of back-pointers and
/// some seconds of work. Longer curves are [`EvalError::AlignmentTooLarge`]; resample
/// them first, or use [`dtw_distance`](crate::dtw_distance), which needs no matrix.
pub const MAX_ALIGNMENT_CELLS: u64 = 1 << 32;

/// An optimal DTW alignment between `a` and `b`: the distance of
/// [`dtw_distance`](crate::dtw_distance) and a warping path achieving it.
///
/// O(n m) time; memory `ceil((n - 1) / 4) * m` bytes of back-pointers (2 bits per cell) plus
/// O(m) for the row and O(n + m) for the path: 2.5 MB for 10^4 x 10^3 points.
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
    // Row 0 needs no codes; rows 1.. go 4 to a byte, one byte per column.
    let total = (n - 1)
        .div_ceil(CELLS_PER_BYTE)
        .checked_mul(m)
        .ok_or_else(too_large)?;
    let mut pointers: Vec<u8> = Vec::new();
    pointers.try_reserve_exact(total).map_err(|_| too_large())?;
    pointers.resize(total, 0);

    let mut row = vec![0.0; m];
    let mut recorder = Packer {
        pointers: &mut pointers,
        width: m,
    };
    // The same sweep as dtw_distance, so the two distances agree.
    stripe::sweep(a, b, &mut row, &mut recorder);
    let distance = finite_or_overflow(row[m - 1], Metric::DtwDistance)?;

    let mut path = Vec::with_capacity(n + m - 1);
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        path.push((i, j));
        let code = match (i, j) {
            (0, 0) => break,
            (0, _) => ADVANCE_SECOND,
            (_, 0) => ADVANCE_FIRST,
            _ => code_at(&pointers, m, i, j),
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

/// Stores the sweep's codes: cell `(i, j)`, `i >= 1`, at bits `2 ((i-1) % 4)` of byte
/// `((i-1) / 4) * width + j`. A stripe's rows share a byte; the stripes of fewer rows at the
/// end fill its bits after one another (the sweep's stripes of 4, then 2, then 1 rows).
struct Packer<'p> {
    pointers: &'p mut [u8],
    width: usize,
}

impl Recorder for Packer<'_> {
    #[inline(always)]
    fn column<const K: usize>(&mut self, first_row: usize, j: usize, byte: u8) {
        let (group, offset) = cell_group(first_row);
        // The bytes start at 0: or-ing in keeps what an earlier, narrower stripe wrote.
        self.pointers[group * self.width + j] |= byte << (2 * offset);
    }
}

/// The group of 4 rows of row `i >= 1`, and its place in the group.
fn cell_group(i: usize) -> (usize, usize) {
    ((i - 1) / CELLS_PER_BYTE, (i - 1) % CELLS_PER_BYTE)
}

/// The code of cell `(i, j)`, `i >= 1`.
fn code_at(pointers: &[u8], width: usize, i: usize, j: usize) -> u8 {
    let (group, offset) = cell_group(i);
    (pointers[group * width + j] >> (2 * offset)) & 0b11
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_pack_and_unpack() {
        // Rows 1..=7 of 3 columns: a stripe of 4 rows, then one of 2, then one of 1.
        let codes: [[u8; 3]; 7] = [
            [0, 1, 2],
            [3, 3, 0],
            [1, 2, 0],
            [2, 0, 1],
            [1, 1, 3],
            [2, 3, 0],
            [3, 0, 2],
        ];
        let width = 3;
        let mut pointers = [0u8; 2 * 3];
        let mut packer = Packer {
            pointers: &mut pointers,
            width,
        };
        let byte = |rows: &[[u8; 3]], j: usize| {
            rows.iter()
                .enumerate()
                .fold(0, |bits, (k, row)| bits | (row[j] << (2 * k)))
        };
        for j in 0..width {
            packer.column::<4>(1, j, byte(&codes[0..4], j));
            packer.column::<2>(5, j, byte(&codes[4..6], j));
            packer.column::<1>(7, j, byte(&codes[6..7], j));
        }
        for (i, row) in (1..).zip(&codes) {
            for (j, code) in row.iter().enumerate() {
                assert_eq!(code_at(&pointers, width, i, j), *code, "({i}, {j})");
            }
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
