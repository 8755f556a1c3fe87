//! Small dense linear algebra on row-major `m x m` slices (m is 2 or 3 in practice).

/// `c = a * b` for `m x m` matrices.
pub(crate) fn mat_mul(a: &[f64], b: &[f64], m: usize, c: &mut [f64]) {
    for i in 0..m {
        for j in 0..m {
            c[i * m + j] = (0..m).map(|l| a[i * m + l] * b[l * m + j]).sum();
        }
    }
}

/// `c = a * b^T` for `m x m` matrices.
pub(crate) fn mat_mul_transposed(a: &[f64], b: &[f64], m: usize, c: &mut [f64]) {
    for i in 0..m {
        for j in 0..m {
            c[i * m + j] = (0..m).map(|l| a[i * m + l] * b[j * m + l]).sum();
        }
    }
}

/// `y = a x`.
// Inlined into the objectives' per-sample loops, where `m` is often a constant.
#[inline(always)]
pub(crate) fn mat_vec(a: &[f64], x: &[f64], m: usize, y: &mut [f64]) {
    for i in 0..m {
        y[i] = (0..m).map(|j| a[i * m + j] * x[j]).sum();
    }
}

/// Cholesky factor `l` (lower) of a symmetric `a`; `false` unless positive definite.
pub(crate) fn cholesky(a: &[f64], m: usize, l: &mut [f64]) -> bool {
    l.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..m {
        for j in 0..=i {
            let s = a[i * m + j] - (0..j).map(|p| l[i * m + p] * l[j * m + p]).sum::<f64>();
            if i == j {
                if !s.is_finite() || s <= 0.0 {
                    return false;
                }
                l[i * m + i] = s.sqrt();
            } else {
                l[i * m + j] = s / l[j * m + j];
            }
        }
    }
    true
}

/// Solves `l z = d` (forward substitution, `l` lower triangular).
#[inline(always)]
pub(crate) fn solve_lower(l: &[f64], d: &[f64], m: usize, z: &mut [f64]) {
    for i in 0..m {
        let s: f64 = (0..i).map(|j| l[i * m + j] * z[j]).sum();
        z[i] = (d[i] - s) / l[i * m + i];
    }
}

/// Solves `l^T g = z` (back substitution, `l` lower triangular).
#[inline(always)]
pub(crate) fn solve_lower_transposed(l: &[f64], z: &[f64], m: usize, g: &mut [f64]) {
    for i in (0..m).rev() {
        let s: f64 = (i + 1..m).map(|j| l[j * m + i] * g[j]).sum();
        g[i] = (z[i] - s) / l[i * m + i];
    }
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations: eigenvalues in
/// `values`, eigenvectors as the columns of `vectors` (row-major). Exact to rounding for the
/// small matrices used here.
pub(crate) fn symmetric_eigen(a: &[f64], m: usize, values: &mut [f64], vectors: &mut [f64]) {
    let mut s = a.to_vec();
    vectors.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..m {
        vectors[i * m + i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..m)
            .flat_map(|i| (0..m).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| s[i * m + j] * s[i * m + j])
            .sum();
        let scale: f64 = s.iter().map(|v| v * v).sum();
        if off <= 1e-30 * scale || off == 0.0 {
            break;
        }
        for p in 0..m {
            for q in p + 1..m {
                let apq = s[p * m + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (s[q * m + q] - s[p * m + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * c;
                for k in 0..m {
                    let (skp, skq) = (s[k * m + p], s[k * m + q]);
                    s[k * m + p] = c * skp - sn * skq;
                    s[k * m + q] = sn * skp + c * skq;
                }
                for k in 0..m {
                    let (spk, sqk) = (s[p * m + k], s[q * m + k]);
                    s[p * m + k] = c * spk - sn * sqk;
                    s[q * m + k] = sn * spk + c * sqk;
                }
                for k in 0..m {
                    let (vkp, vkq) = (vectors[k * m + p], vectors[k * m + q]);
                    vectors[k * m + p] = c * vkp - sn * vkq;
                    vectors[k * m + q] = sn * vkp + c * vkq;
                }
            }
        }
    }
    for i in 0..m {
        values[i] = s[i * m + i];
    }
}

/// Largest eigenvalue of the symmetric part of `a + a^T`.
pub(crate) fn max_eigenvalue_of_symmetric_sum(a: &[f64], m: usize) -> f64 {
    let mut sum = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            sum[i * m + j] = a[i * m + j] + a[j * m + i];
        }
    }
    let mut values = vec![0.0; m];
    let mut vectors = vec![0.0; m * m];
    symmetric_eigen(&sum, m, &mut values, &mut vectors);
    values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// Determinant of a general `m x m` matrix (Gaussian elimination with partial pivoting).
pub(crate) fn determinant(a: &[f64], m: usize) -> f64 {
    let mut u = a.to_vec();
    let mut det = 1.0;
    for col in 0..m {
        let pivot = (col..m)
            .max_by(|&i, &j| u[i * m + col].abs().total_cmp(&u[j * m + col].abs()))
            .unwrap_or(col);
        if u[pivot * m + col] == 0.0 {
            return 0.0;
        }
        if pivot != col {
            for j in 0..m {
                u.swap(col * m + j, pivot * m + j);
            }
            det = -det;
        }
        let diagonal = u[col * m + col];
        det *= diagonal;
        for i in col + 1..m {
            let factor = u[i * m + col] / diagonal;
            for j in col..m {
                u[i * m + j] -= factor * u[col * m + j];
            }
        }
    }
    det
}

/// Number of entries of an `m x m` lower triangle, diagonal included.
pub(crate) const fn triangle_len(m: usize) -> usize {
    m * (m + 1) / 2
}

/// Unpacks a lower triangle stored row by row (`(0,0), (1,0), (1,1), ...`) into a full
/// row-major matrix, its diagonal as `exp(p) + floor` (positive; `floor >= 0` bounds it
/// away from 0).
pub(crate) fn unpack_log_diagonal(packed: &[f64], m: usize, floor: f64, out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    let mut p = 0;
    for i in 0..m {
        for j in 0..=i {
            out[i * m + j] = if i == j {
                packed[p].exp() + floor
            } else {
                packed[p]
            };
            p += 1;
        }
    }
}

/// The inverse of [`unpack_log_diagonal`] for a lower-triangular `l` with positive diagonal;
/// a diagonal entry at or below `floor` is raised to just above it.
pub(crate) fn pack_log_diagonal(l: &[f64], m: usize, floor: f64, packed: &mut [f64]) {
    let mut p = 0;
    for i in 0..m {
        for j in 0..=i {
            packed[p] = if i == j {
                (l[i * m + i] - floor)
                    .max(1e-3 * floor + f64::MIN_POSITIVE)
                    .ln()
            } else {
                l[i * m + j]
            };
            p += 1;
        }
    }
}

/// Chain rule for [`unpack_log_diagonal`] (same `floor`): from the gradient `full` with
/// respect to the matrix to the gradient with respect to the packed parameters (added into
/// `packed_grad`).
pub(crate) fn pack_gradient_log_diagonal(
    full: &[f64],
    l: &[f64],
    m: usize,
    floor: f64,
    packed_grad: &mut [f64],
) {
    let mut p = 0;
    for i in 0..m {
        for j in 0..=i {
            packed_grad[p] += if i == j {
                full[i * m + i] * (l[i * m + i] - floor)
            } else {
                full[i * m + j]
            };
            p += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_reconstructs_a_symmetric_matrix() {
        let a = [4.0, 1.0, -2.0, 1.0, 2.0, 0.5, -2.0, 0.5, -3.0];
        let mut values = [0.0; 3];
        let mut vectors = [0.0; 9];
        symmetric_eigen(&a, 3, &mut values, &mut vectors);
        for i in 0..3 {
            for j in 0..3 {
                let r: f64 = (0..3)
                    .map(|k| vectors[i * 3 + k] * values[k] * vectors[j * 3 + k])
                    .sum();
                assert!((r - a[i * 3 + j]).abs() < 1e-12, "{r} vs {}", a[i * 3 + j]);
            }
        }
    }

    #[test]
    fn jacobi_handles_diagonal_and_zero_matrices() {
        let mut values = [0.0; 2];
        let mut vectors = [0.0; 4];
        symmetric_eigen(&[0.0; 4], 2, &mut values, &mut vectors);
        assert_eq!(values, [0.0, 0.0]);
        symmetric_eigen(&[3.0, 0.0, 0.0, -1.0], 2, &mut values, &mut vectors);
        assert_eq!(values, [3.0, -1.0]);
        assert_eq!(
            max_eigenvalue_of_symmetric_sum(&[-1.0, 5.0, -5.0, -2.0], 2),
            -2.0
        );
    }

    #[test]
    fn determinant_of_small_matrices() {
        assert_eq!(determinant(&[2.0, 1.0, 1.0, 3.0], 2), 5.0);
        // A pivot swap: the sign flips back.
        assert_eq!(determinant(&[0.0, 1.0, 1.0, 0.0], 2), -1.0);
        assert_eq!(determinant(&[1.0, 2.0, 2.0, 4.0], 2), 0.0);
        let a = [2.0, -1.0, 0.0, 1.0, 3.0, 2.0, 0.0, 1.0, 4.0];
        // 2 (12 - 2) + 1 (4 - 0) = 24; elimination rounds a few ulps of 24.
        assert!((determinant(&a, 3) - 24.0).abs() < 1e-13);
    }

    #[test]
    fn cholesky_rejects_indefinite_and_solves() {
        let mut l = [0.0; 4];
        assert!(!cholesky(&[1.0, 2.0, 2.0, 1.0], 2, &mut l));
        assert!(cholesky(&[4.0, 2.0, 2.0, 5.0], 2, &mut l));
        assert_eq!(l, [2.0, 0.0, 1.0, 2.0]);
        let mut z = [0.0; 2];
        solve_lower(&l, &[2.0, 5.0], 2, &mut z);
        assert_eq!(z, [1.0, 2.0]);
        let mut g = [0.0; 2];
        solve_lower_transposed(&l, &[2.0, 2.0], 2, &mut g);
        assert_eq!(g, [0.5, 1.0]);
        let mut packed = [0.0; 3];
        for floor in [0.0, 0.5] {
            pack_log_diagonal(&l, 2, floor, &mut packed);
            let mut back = [0.0; 4];
            unpack_log_diagonal(&packed, 2, floor, &mut back);
            assert!(back.iter().zip(&l).all(|(a, b)| (a - b).abs() < 1e-15));
        }
        // Below the floor: raised to just above it, never NaN.
        pack_log_diagonal(&[0.1, 0.0, 0.0, 3.0], 2, 0.5, &mut packed);
        let mut back = [0.0; 4];
        unpack_log_diagonal(&packed, 2, 0.5, &mut back);
        assert!(back[0] > 0.5 && back[0] < 0.5 + 1e-3 && (back[3] - 3.0).abs() < 1e-15);
    }
}
