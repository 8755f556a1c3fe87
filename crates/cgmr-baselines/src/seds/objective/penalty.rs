//! The conditioning safeguard of the objectives (see the parent module).

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use crate::linalg::{mat_mul_transposed, solve_lower, symmetric_eigen};

/// Condition number of a covariance above which the safeguard acts.
const CONDITION_LIMIT: f64 = 1e6;
/// Weight of the safeguard, per squared natural log of the excess.
const CONDITION_WEIGHT: f64 = 1.0;

/// The safeguard for one covariance `C = F F^T` (`F` lower triangular): its value, and its
/// gradient with respect to `F` in `gradient` (written only where the value is positive).
///
/// `ln cond C = ln lambda_max - ln lambda_min`, `d lambda_i = v_i^T dC v_i`, so with
/// `e = ln cond - ln limit > 0` the gradient is `G = 2 w e (v_max v_max^T / lambda_max -
/// v_min v_min^T / lambda_min)` with respect to `C`, `2 G F` with respect to `F`. The
/// smallest eigenvalue is taken as the inverse of the largest of `C^-1 = F^-T F^-1`: from
/// `C` itself it would carry an absolute rounding of `eps lambda_max`, all of it when `C` is
/// as thin as the matrices this acts on.
pub(super) fn condition_penalty(factor: &[f64], m: usize, gradient: &mut [f64]) -> f64 {
    if surely_round(factor, m) {
        return 0.0;
    }
    let mut c = vec![0.0; m * m];
    mat_mul_transposed(factor, factor, m, &mut c);
    let (largest, v_max) = top_eigenpair(&c, m);
    // F^-1 column by column, then C^-1 = F^-T F^-1.
    let mut inverse = vec![0.0; m * m];
    let (mut unit, mut column) = (vec![0.0; m], vec![0.0; m]);
    for j in 0..m {
        unit.iter_mut()
            .enumerate()
            .for_each(|(i, u)| *u = f64::from(u8::from(i == j)));
        solve_lower(factor, &unit, m, &mut column);
        for i in 0..m {
            inverse[i * m + j] = column[i];
        }
    }
    let mut c_inverse = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            c_inverse[i * m + j] = (0..m)
                .map(|p| inverse[p * m + i] * inverse[p * m + j])
                .sum();
        }
    }
    let (inverse_largest, v_min) = top_eigenpair(&c_inverse, m);
    let smallest = 1.0 / inverse_largest;
    let excess = (largest / smallest).ln() - CONDITION_LIMIT.ln();
    // A NaN excess (a degenerate factor) is no penalty: the objective itself is then NaN.
    if excess.is_nan() || excess <= 0.0 {
        return 0.0;
    }
    let scale = 2.0 * CONDITION_WEIGHT * excess;
    let mut g = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            g[i * m + j] = scale * (v_max[i] * v_max[j] / largest - v_min[i] * v_min[j] / smallest);
        }
    }
    for i in 0..m {
        for j in 0..m {
            gradient[i * m + j] = 2.0
                * (0..m)
                    .map(|p| g[i * m + p] * factor[p * m + j])
                    .sum::<f64>();
        }
    }
    CONDITION_WEIGHT * excess * excess
}

/// Whether `cond(F F^T)` is certainly below a tenth of the limit, by a bound that costs far
/// less than the eigenvalues: `cond = s_1^2 / s_m^2 <= s_1^2m / det(F)^2 <= |F|_F^2m /
/// det(F)^2` (`s_i` the singular values of `F`, whose squares multiply to `det(F)^2`). The
/// computed excess of such a factor is then negative whatever its rounding, so skipping it
/// changes no value; almost every factor is this round.
fn surely_round(factor: &[f64], m: usize) -> bool {
    let frobenius: f64 = factor.iter().map(|f| f * f).sum();
    let det: f64 = (0..m).map(|i| factor[i * m + i]).product();
    // An overflow or a zero determinant fails the test (inf or NaN): the full computation.
    frobenius.powi(m as i32) / (det * det) < 0.1 * CONDITION_LIMIT
}

/// The largest eigenvalue of a symmetric matrix and its unit eigenvector.
fn top_eigenpair(a: &[f64], m: usize) -> (f64, Vec<f64>) {
    let mut values = vec![0.0; m];
    let mut vectors = vec![0.0; m * m];
    symmetric_eigen(a, m, &mut values, &mut vectors);
    let top = (0..m)
        .max_by(|&i, &j| values[i].total_cmp(&values[j]))
        .unwrap_or(0);
    (values[top], (0..m).map(|i| vectors[i * m + top]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound's early exit gives the full computation's value: 0 below the limit, and
    /// factors near and past the limit are computed in full.
    #[test]
    fn the_round_test_agrees_with_the_full_computation() {
        let mut gradient = [0.0; 4];
        for (thin, expect_round) in [(1.0, true), (0.05, true), (3e-3, false), (1e-4, false)] {
            let factor = [1.0, 0.0, 0.3, thin];
            assert_eq!(surely_round(&factor, 2), expect_round, "{thin}");
            let penalty = condition_penalty(&factor, 2, &mut gradient);
            // cond ~ 1 / thin^2: the penalty acts past 1e6.
            assert_eq!(penalty > 0.0, thin < 1e-3, "{thin}: {penalty}");
        }
        assert!(!surely_round(&[0.0, 0.0, 1.0, 1.0], 2));
        assert!(!surely_round(&[1e200, 0.0, 1e200, 1e200], 2));
    }
}
