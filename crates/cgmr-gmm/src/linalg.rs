//! Small dense kernels on row-major flat arrays, for the d x d matrices of one component.
//!
//! faer's per-call overhead dominates at d = 2..4, and these run once per component per EM
//! iteration or once per model, so plain loops are both faster and simpler here.

/// The `n x d` row-major `data` as its `d` columns of `n` samples (`d x n` row-major) into
/// `columns`: the layout the EM and k-means kernels vectorise across samples.
pub(crate) fn transpose_into(data: &[f64], d: usize, columns: &mut [f64]) {
    let n = data.len() / d;
    debug_assert!(columns.len() >= n * d);
    for (i, x) in data.chunks_exact(d).enumerate() {
        for (j, v) in x.iter().enumerate() {
            columns[j * n + i] = *v;
        }
    }
}

/// Lower Cholesky factor `l` of the symmetric matrix `a` (both `d x d`, row-major).
///
/// Returns `false` when `a` is not numerically positive definite (a pivot that is not
/// strictly positive and finite); `l` is then unspecified.
// Inlined so that a caller with a constant `d` (see [`cholesky_and_inverse_fixed`]) gets
// the loops unrolled.
#[inline(always)]
pub(crate) fn cholesky(a: &[f64], d: usize, l: &mut [f64]) -> bool {
    debug_assert!(a.len() >= d * d && l.len() >= d * d);
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j];
            for p in 0..j {
                s -= l[i * d + p] * l[j * d + p];
            }
            if i == j {
                // `!(s > 0.0)` also rejects NaN.
                if !(s > 0.0 && s.is_finite()) {
                    return false;
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
        for j in i + 1..d {
            l[i * d + j] = 0.0;
        }
    }
    true
}

/// Inverse of a lower-triangular matrix with a positive diagonal (`d x d`, row-major).
#[inline(always)]
pub(crate) fn invert_lower(l: &[f64], d: usize, out: &mut [f64]) {
    debug_assert!(l.len() >= d * d && out.len() >= d * d);
    for j in 0..d {
        for i in 0..j {
            out[i * d + j] = 0.0;
        }
        out[j * d + j] = 1.0 / l[j * d + j];
        for i in j + 1..d {
            let mut s = 0.0;
            for p in j..i {
                s += l[i * d + p] * out[p * d + j];
            }
            out[i * d + j] = -s / l[i * d + i];
        }
    }
}

/// [`cholesky`] of `a` into `l`, then [`invert_lower`] of `l` into `inverse` (skipped when
/// the factorisation fails); `false` when it fails.
#[inline(always)]
pub(crate) fn cholesky_and_inverse(
    a: &[f64],
    d: usize,
    l: &mut [f64],
    inverse: &mut [f64],
) -> bool {
    if !cholesky(a, d, l) {
        return false;
    }
    invert_lower(l, d, inverse);
    true
}

/// [`cholesky_and_inverse`] for a dimension known at compile time: the same operations in
/// the same order, with the loops unrolled.
pub(crate) fn cholesky_and_inverse_fixed<const D: usize>(
    a: &[f64],
    l: &mut [f64],
    inverse: &mut [f64],
) -> bool {
    cholesky_and_inverse(a, D, l, inverse)
}

/// `ln det(a)` from the lower Cholesky factor `l` of `a`.
pub(crate) fn log_det_from_cholesky(l: &[f64], d: usize) -> f64 {
    (0..d).map(|i| l[i * d + i].ln()).sum::<f64>() * 2.0
}

/// `|P (x - mu)|^2` for a lower-triangular `P` (`d x d`): the squared Mahalanobis distance
/// when `P` is the inverse Cholesky factor of the covariance. Allocation-free: each entry of
/// `P (x - mu)` is used as soon as it is formed.
#[inline]
pub(crate) fn whitened_norm_sq(precision_chol: &[f64], mean: &[f64], x: &[f64], d: usize) -> f64 {
    let mut quad = 0.0;
    for i in 0..d {
        let row = &precision_chol[i * d..i * d + i + 1];
        let mut z = 0.0;
        for (j, p) in row.iter().enumerate() {
            z += p * (x[j] - mean[j]);
        }
        quad += z * z;
    }
    quad
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_inverse_reconstruct() {
        let a = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let mut l = [0.0; 9];
        assert!(cholesky(&a, 3, &mut l));
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|p| l[i * 3 + p] * l[j * 3 + p]).sum();
                assert!((s - a[i * 3 + j]).abs() < 1e-12 * a[i * 3 + j].abs().max(1.0));
            }
        }
        let mut inv = [0.0; 9];
        invert_lower(&l, 3, &mut inv);
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|p| inv[i * 3 + p] * l[p * 3 + j]).sum();
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((s - expected).abs() < 1e-12);
            }
        }
        let det: f64 = 4.0 * (5.0 * 3.0 - 1.0) - 2.0 * (2.0 * 3.0 - 0.4) + 0.4 * (2.0 - 5.0 * 0.4);
        assert!((log_det_from_cholesky(&l, 3) - det.ln()).abs() < 1e-12);
    }

    #[test]
    fn cholesky_rejects_indefinite_and_nan() {
        let mut l = [0.0; 4];
        assert!(!cholesky(&[1.0, 2.0, 2.0, 1.0], 2, &mut l));
        assert!(!cholesky(&[0.0, 0.0, 0.0, 1.0], 2, &mut l));
        assert!(!cholesky(&[f64::NAN, 0.0, 0.0, 1.0], 2, &mut l));
    }
}
