//! SEDS's two objectives (the original's), with analytic gradients.
//!
//! - Likelihood: the mean negative log-likelihood of the joint `(x, xdot)` samples.
//! - MSE: half the mean squared error of the GMR velocity prediction at the training
//!   positions, `0.5 / n sum |f(x) - xdot|^2`. It does not involve the noise covariance
//!   `D D^T`, whose gradient is 0 (so it stays at its initial value, as the original, which
//!   does not parametrise `Sigma_xdot xdot` for this objective).
//!
//! Both in the scaled coordinates of [`Parametrisation`], plus a safeguard that is 0 for
//! every reasonably conditioned model: `w sum_k (max(0, ln cond C - ln 1e6))^2` over the
//! position covariances `C = L L^T` and noise covariances `C = D D^T`. The objectives leave
//! directions of these matrices that the data do not determine free; on LASA the MSE drove
//! `Sigma_xx` to condition numbers of 1e13 (the regression's recomputed slope
//! `Sigma_xdot x Sigma_xx^-1` then loses the strict constraint to rounding) and the
//! likelihood left switched-off components with noise variances of 1e30 (the joint
//! covariance no longer factorises).

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use super::Objective;
use super::params::{CHOLESKY_FLOOR, Component, Layout, Parametrisation};
use crate::linalg::{
    mat_mul_transposed, mat_vec, pack_gradient_log_diagonal, solve_lower, solve_lower_transposed,
    symmetric_eigen,
};
use crate::optim::SmoothObjective;
use crate::training::TrainingSet;

/// Condition number of a covariance above which the safeguard acts.
const CONDITION_LIMIT: f64 = 1e6;
/// Weight of the safeguard, per squared natural log of the excess.
const CONDITION_WEIGHT: f64 = 1.0;

pub(super) struct SedsProblem {
    pub(super) param: Parametrisation,
    objective: Objective,
    /// Scaled positions relative to the target, `n x m`.
    x: Vec<f64>,
    /// Scaled velocities, `n x m`.
    v: Vec<f64>,
    n: usize,
}

/// `z = L^-1 (x - mu)` for a component's position block (`diff` is scratch); returns
/// `|z|^2`, the squared Mahalanobis distance.
fn whiten_position(c: &Component, x: &[f64], diff: &mut [f64], z: &mut [f64]) -> f64 {
    for ((d, x), mu) in diff.iter_mut().zip(x).zip(&c.mu) {
        *d = x - mu;
    }
    solve_lower(&c.l, diff, diff.len(), z);
    z.iter().map(|a| a * a).sum()
}

impl SedsProblem {
    pub(super) fn new(set: &TrainingSet, param: Parametrisation, objective: Objective) -> Self {
        SedsProblem {
            param,
            objective,
            x: set.positions.iter().map(|p| p / set.length_scale).collect(),
            v: set.velocities.iter().map(|v| v / set.speed_scale).collect(),
            n: set.len(),
        }
    }

    fn likelihood(&self, comps: &[Component], grad: &mut [f64]) -> f64 {
        let (m, k, lay) = (self.param.m, self.param.k, self.param.layout);
        let log_two_pi = (2.0 * std::f64::consts::PI).ln();
        let mut acc = Accumulators::new(k, m);
        let mut ell = vec![0.0; k];
        let mut z = vec![0.0; k * m];
        let mut w = vec![0.0; k * m];
        let (mut diff, mut e, mut ax) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let (mut g_mu, mut g_e) = (vec![0.0; m], vec![0.0; m]);
        let mut total = 0.0;
        for n in 0..self.n {
            let x = &self.x[n * m..(n + 1) * m];
            let v = &self.v[n * m..(n + 1) * m];
            for (j, c) in comps.iter().enumerate() {
                let zz = whiten_position(c, x, &mut diff, &mut z[j * m..(j + 1) * m]);
                mat_vec(&c.a, x, m, &mut ax);
                for i in 0..m {
                    e[i] = v[i] - ax[i];
                }
                solve_lower(&c.d, &e, m, &mut w[j * m..(j + 1) * m]);
                let ww: f64 = w[j * m..(j + 1) * m].iter().map(|a| a * a).sum();
                ell[j] = c.log_prior
                    - 0.5 * (zz + ww)
                    - c.l_log_det
                    - c.d_log_det
                    - m as f64 * log_two_pi;
            }
            let max = ell.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lse = max + ell.iter().map(|l| (l - max).exp()).sum::<f64>().ln();
            total += lse;
            for (j, c) in comps.iter().enumerate() {
                let r = (ell[j] - lse).exp();
                if r == 0.0 {
                    continue;
                }
                let zj = &z[j * m..(j + 1) * m];
                let wj = &w[j * m..(j + 1) * m];
                solve_lower_transposed(&c.l, zj, m, &mut g_mu);
                solve_lower_transposed(&c.d, wj, m, &mut g_e);
                acc.add_position(j, r, &g_mu, zj);
                acc.weight[j] += r;
                for i in 0..m {
                    for q in 0..m {
                        acc.slope[j * m * m + i * m + q] += r * g_e[i] * x[q];
                        acc.noise[j * m * m + i * m + q] += r * g_e[i] * wj[q];
                    }
                }
            }
        }
        // Gradient of the total log-likelihood, then of the mean negative one.
        let scale = -1.0 / self.n as f64;
        let mut g_a = vec![0.0; m * m];
        let mut g_full = vec![0.0; m * m];
        let h: Vec<f64> = acc.weight.iter().map(|w| scale * w).collect();
        self.param.prior_gradient(comps, &h, grad);
        for (j, c) in comps.iter().enumerate() {
            let gj = &mut grad[j * lay.size..(j + 1) * lay.size];
            acc.position_gradient(j, c, scale, lay, gj);
            g_a.copy_from_slice(&acc.slope[j * m * m..(j + 1) * m * m]);
            g_a.iter_mut().for_each(|g| *g *= scale);
            self.param.slope_gradient(c, &g_a, gj);
            for i in 0..m {
                for q in 0..m {
                    g_full[i * m + q] = scale * acc.noise[j * m * m + i * m + q];
                }
                g_full[i * m + i] -= scale * acc.weight[j] / c.d[i * m + i];
            }
            pack_gradient_log_diagonal(&g_full, &c.d, m, CHOLESKY_FLOOR, &mut gj[lay.d..lay.size]);
        }
        -total / self.n as f64
    }

    fn mse(&self, comps: &[Component], grad: &mut [f64]) -> f64 {
        let (m, k, lay) = (self.param.m, self.param.k, self.param.layout);
        let mut acc = Accumulators::new(k, m);
        let mut logw = vec![0.0; k];
        let mut z = vec![0.0; k * m];
        let mut pred = vec![0.0; k * m];
        let (mut diff, mut f, mut r, mut g_mu) =
            (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let mut loss = 0.0;
        let inv_n = 1.0 / self.n as f64;
        for n in 0..self.n {
            let x = &self.x[n * m..(n + 1) * m];
            let v = &self.v[n * m..(n + 1) * m];
            for (j, c) in comps.iter().enumerate() {
                let zz = whiten_position(c, x, &mut diff, &mut z[j * m..(j + 1) * m]);
                logw[j] = c.log_prior - 0.5 * zz - c.l_log_det;
                mat_vec(&c.a, x, m, &mut pred[j * m..(j + 1) * m]);
            }
            let max = logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let sum: f64 = logw.iter().map(|l| (l - max).exp()).sum();
            f.iter_mut().for_each(|a| *a = 0.0);
            for j in 0..k {
                logw[j] = (logw[j] - max).exp() / sum;
                for i in 0..m {
                    f[i] += logw[j] * pred[j * m + i];
                }
            }
            for i in 0..m {
                let res = f[i] - v[i];
                loss += res * res;
                r[i] = res * inv_n;
            }
            for (j, c) in comps.iter().enumerate() {
                let h = logw[j];
                if h == 0.0 {
                    continue;
                }
                for i in 0..m {
                    for q in 0..m {
                        acc.slope[j * m * m + i * m + q] += h * r[i] * x[q];
                    }
                }
                let cw: f64 = h * (0..m).map(|i| r[i] * (pred[j * m + i] - f[i])).sum::<f64>();
                let zj = &z[j * m..(j + 1) * m];
                solve_lower_transposed(&c.l, zj, m, &mut g_mu);
                acc.add_position(j, cw, &g_mu, zj);
                acc.weight[j] += cw;
            }
        }
        self.param.prior_gradient(comps, &acc.weight, grad);
        for (j, c) in comps.iter().enumerate() {
            let gj = &mut grad[j * lay.size..(j + 1) * lay.size];
            acc.position_gradient(j, c, 1.0, lay, gj);
            self.param
                .slope_gradient(c, &acc.slope[j * m * m..(j + 1) * m * m], gj);
        }
        0.5 * loss * inv_n
    }
}

impl SmoothObjective for SedsProblem {
    fn evaluate(&self, theta: &[f64], gradient: &mut [f64]) -> f64 {
        gradient.iter_mut().for_each(|g| *g = 0.0);
        let comps = self.param.decode(theta);
        let value = match self.objective {
            Objective::Likelihood => self.likelihood(&comps, gradient),
            Objective::Mse => self.mse(&comps, gradient),
        };
        let (m, lay) = (self.param.m, self.param.layout);
        let mut penalty = 0.0;
        let mut full = vec![0.0; m * m];
        for (j, c) in comps.iter().enumerate() {
            let gj = &mut gradient[j * lay.size..(j + 1) * lay.size];
            for (factor, range) in [(&c.l, lay.l..lay.s), (&c.d, lay.d..lay.size)] {
                let excess = condition_penalty(factor, m, &mut full);
                if excess > 0.0 {
                    penalty += excess;
                    pack_gradient_log_diagonal(&full, factor, m, CHOLESKY_FLOOR, &mut gj[range]);
                }
            }
        }
        value + penalty
    }
}

/// The safeguard for one covariance `C = F F^T` (`F` lower triangular): its value, and its
/// gradient with respect to `F` in `gradient` (written only where the value is positive).
///
/// `ln cond C = ln lambda_max - ln lambda_min`, `d lambda_i = v_i^T dC v_i`, so with
/// `e = ln cond - ln limit > 0` the gradient is `G = 2 w e (v_max v_max^T / lambda_max -
/// v_min v_min^T / lambda_min)` with respect to `C`, `2 G F` with respect to `F`. The
/// smallest eigenvalue is taken as the inverse of the largest of `C^-1 = F^-T F^-1`: from
/// `C` itself it would carry an absolute rounding of `eps lambda_max`, all of it when `C` is
/// as thin as the matrices this acts on.
fn condition_penalty(factor: &[f64], m: usize, gradient: &mut [f64]) -> f64 {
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

/// Per-component sums over the samples for the gradient.
struct Accumulators {
    m: usize,
    /// Sum of the weights (responsibilities or MSE sensitivities).
    weight: Vec<f64>,
    /// Sum of `w Sigma^-1 (x - mu)`.
    mean: Vec<f64>,
    /// Sum of `w Sigma^-1 (x - mu) z^T` with `z = L^-1 (x - mu)`.
    factor: Vec<f64>,
    /// Sum of the gradient with respect to `A`.
    slope: Vec<f64>,
    /// Sum of `w Q^-1 e (D^-1 e)^T`.
    noise: Vec<f64>,
}

impl Accumulators {
    fn new(k: usize, m: usize) -> Self {
        Accumulators {
            m,
            weight: vec![0.0; k],
            mean: vec![0.0; k * m],
            factor: vec![0.0; k * m * m],
            slope: vec![0.0; k * m * m],
            noise: vec![0.0; k * m * m],
        }
    }

    fn add_position(&mut self, j: usize, w: f64, g_mu: &[f64], z: &[f64]) {
        let m = self.m;
        for i in 0..m {
            self.mean[j * m + i] += w * g_mu[i];
            for q in 0..m {
                self.factor[j * m * m + i * m + q] += w * g_mu[i] * z[q];
            }
        }
    }

    /// `d/dmu` and `d/dL` of `sum w log N(x | mu, L L^T)` (times `scale`), added to `gj`.
    fn position_gradient(&self, j: usize, c: &Component, scale: f64, lay: Layout, gj: &mut [f64]) {
        let m = self.m;
        for i in 0..m {
            gj[lay.mu + i] += scale * self.mean[j * m + i];
        }
        let mut g_full = vec![0.0; m * m];
        for i in 0..m {
            for q in 0..m {
                g_full[i * m + q] = scale * self.factor[j * m * m + i * m + q];
            }
            g_full[i * m + i] -= scale * self.weight[j] / c.l[i * m + i];
        }
        pack_gradient_log_diagonal(&g_full, &c.l, m, CHOLESKY_FLOOR, &mut gj[lay.l..lay.s]);
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::spiral_demos;
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_problem(objective: Objective, k: usize) -> (SedsProblem, Vec<f64>) {
        let set = TrainingSet::from_demos(&spiral_demos()).unwrap();
        let problem = SedsProblem::new(&set, Parametrisation::new(2, k, 1e-3), objective);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let theta = (0..problem.param.n_parameters())
            .map(|_| rng.random_range(-0.8..0.8))
            .collect();
        (problem, theta)
    }

    fn check_gradient(objective: Objective, k: usize) {
        let (problem, theta) = random_problem(objective, k);
        let mut grad = vec![0.0; theta.len()];
        problem.evaluate(&theta, &mut grad);
        let mut scratch = vec![0.0; theta.len()];
        for p in 0..theta.len() {
            let h = 1e-6;
            let mut plus = theta.clone();
            plus[p] += h;
            let mut minus = theta.clone();
            minus[p] -= h;
            let numeric = (problem.evaluate(&plus, &mut scratch)
                - problem.evaluate(&minus, &mut scratch))
                / (2.0 * h);
            // Central differences: h^2 J''' ~ 1e-12 plus rounding 1e-16 |J| / h ~ 1e-10,
            // for an objective of order 1-10 in scaled units.
            let tol = 1e-5 * (1.0 + numeric.abs());
            assert!(
                (numeric - grad[p]).abs() < tol,
                "{objective:?} K = {k} parameter {p}: analytic {} numeric {numeric}",
                grad[p]
            );
        }
    }

    #[test]
    fn likelihood_gradient_matches_central_differences() {
        check_gradient(Objective::Likelihood, 3);
        check_gradient(Objective::Likelihood, 1);
    }

    #[test]
    fn mse_gradient_matches_central_differences() {
        check_gradient(Objective::Mse, 3);
        check_gradient(Objective::Mse, 1);
    }

    /// The conditioning safeguard: 0 for a round covariance, its gradient against central
    /// differences where it acts (a thin position covariance, condition number ~1e9).
    #[test]
    fn condition_safeguard_acts_only_on_thin_covariances() {
        let (problem, mut theta) = random_problem(Objective::Mse, 1);
        let lay = problem.param.layout;
        let mut grad = vec![0.0; theta.len()];
        // L = [[e^0.1 + floor, 0], [0.2, e^-0.1 + floor]]: condition number ~2.
        let mut full = vec![0.0; 4];
        let round = [1.1, 0.0, 0.2, 0.9];
        assert_eq!(condition_penalty(&round, 2, &mut full), 0.0);
        // A thin one: L = [[0.05, 0], [5, 0.05]], condition number of L L^T ~1e8.
        theta[lay.l] = 0.049f64.ln();
        theta[lay.l + 1] = 5.0;
        theta[lay.l + 2] = 0.049f64.ln();
        let value = problem.evaluate(&theta, &mut grad);
        let comps = problem.param.decode(&theta);
        let penalty = condition_penalty(&comps[0].l, 2, &mut full);
        assert!(penalty > 10.0 && value > penalty, "{penalty} {value}");
        let mut scratch = vec![0.0; theta.len()];
        for p in lay.l..lay.s {
            // The smallest eigenvalue (2.5e-7 of entries ~25) carries a relative rounding
            // of ~1e-8: a step of 1e-4 keeps its noise in the difference near 1e-4.
            let h = 1e-4;
            let (mut plus, mut minus) = (theta.clone(), theta.clone());
            plus[p] += h;
            minus[p] -= h;
            let numeric = (problem.evaluate(&plus, &mut scratch)
                - problem.evaluate(&minus, &mut scratch))
                / (2.0 * h);
            // Truncation (h^2 times the third derivative) ~1e-7 relative, noise ~1e-4.
            assert!(
                (numeric - grad[p]).abs() < 1e-3 * (1.0 + numeric.abs()),
                "parameter {p}: analytic {} numeric {numeric}",
                grad[p]
            );
        }
    }
}
