//! The optimal warping path, with 2-bit back-pointers: `n m / 4` bytes for `n x m` points.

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
/// O(n m) time; memory `n * ceil(m / 4)` bytes of back-pointers (2 bits per cell) plus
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
    let row_bytes = m.div_ceil(CELLS_PER_BYTE);
    let total = n.checked_mul(row_bytes).ok_or_else(too_large)?;
    let mut pointers: Vec<u8> = Vec::new();
    pointers.try_reserve_exact(total).map_err(|_| too_large())?;
    pointers.resize(total, 0);

    let mut row = vec![0.0; m];
    let mut recorder = Packer {
        pointers: &mut pointers,
        row_bytes,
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

/// Stores the sweep's packed codes in the back-pointer rows.
struct Packer<'p> {
    pointers: &'p mut [u8],
    row_bytes: usize,
}

impl Recorder for Packer<'_> {
    #[inline(always)]
    fn bytes<const K: usize>(&mut self, first_row: usize, byte: usize, packed: [u8; K]) {
        let rows = self.pointers[first_row * self.row_bytes..].chunks_exact_mut(self.row_bytes);
        for (row, bits) in rows.zip(packed) {
            row[byte] = bits;
        }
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
        // Rows 1 and 2 of 3 rows of 7 cells, as a stripe of 2 rows.
        let codes = [[0, 1, 2, 3, 3, 2, 1], [3, 3, 0, 1, 2, 0, 2]];
        let row_bytes = 2;
        let mut pointers = [0u8; 3 * 2];
        let mut packer = Packer {
            pointers: &mut pointers,
            row_bytes,
        };
        for byte in 0..row_bytes {
            let pack = |row: &[u8; 7]| {
                let four = row.iter().skip(4 * byte).take(CELLS_PER_BYTE);
                four.enumerate()
                    .fold(0, |bits, (t, code)| bits | (code << (2 * t)))
            };
            packer.bytes::<2>(1, byte, [pack(&codes[0]), pack(&codes[1])]);
        }
        assert_eq!(pointers[..row_bytes], [0, 0]);
        for (k, row) in codes.iter().enumerate() {
            let packed = &pointers[(k + 1) * row_bytes..(k + 2) * row_bytes];
            for (j, code) in row.iter().enumerate() {
                assert_eq!(unpack(packed, j), *code);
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
