//! SEDS's parameters and the mixture they describe.
//!
//! Per component `k`, in coordinates relative to the target and scaled by the data's length
//! and speed scales:
//! - prior `pi^k = sigma(a^k) / sum_j sigma(a^j)` (`sigma` the logistic function), the
//!   original's parametrisation; with one component the prior is 1;
//! - position mean `mu^k` free, velocity mean `A^k mu^k` (so `b^k = -A^k x*`);
//! - `Sigma_xx^k = L L^T`, `L` lower triangular with diagonal `exp(p) + floor`;
//! - `A^k = -(S S^T + eps I) + (W - W^T)`, `S` lower triangular, `W` strictly lower: the
//!   symmetric part is `-(S S^T + eps I) <= -eps I`, and every matrix whose symmetric part
//!   is below `-eps I` has this form (Cholesky of `-sym - eps I`, skew part from `W`), so
//!   the constraint restricts nothing else;
//! - `Sigma_xdot x = A Sigma_xx` and `Sigma_xdot xdot = A Sigma_xx A^T + D D^T` (`D` lower
//!   triangular, diagonal `exp(p) + floor`): the joint is then exactly "`x ~ N(mu,
//!   Sigma_xx)`, `xdot = A x + e`, `e ~ N(0, D D^T)`", which every positive definite joint
//!   covariance with the slope `A` admits. The original parametrises the Cholesky factor of
//!   the whole joint covariance and constrains `A + A^T` as a nonlinear inequality; the two
//!   describe the same set of mixtures (up to the margin `eps`).

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use cgmr_gmm::GaussianMixture;

use super::Initialisation;
use crate::BaselineError;
use crate::linalg::{
    cholesky, mat_mul, mat_mul_transposed, mat_vec, pack_log_diagonal, solve_lower,
    solve_lower_transposed, symmetric_eigen, triangle_len, unpack_log_diagonal,
};
use crate::training::TrainingSet;

/// Lower bound of the diagonals of the Cholesky factors `L` and `D` (scaled units: a
/// fraction of the RMS distance to the target and of the RMS speed). The likelihood is
/// unbounded when a component collapses onto a few samples (`det -> 0`); without the
/// bound L-BFGS followed that on LASA `heee` until the joint covariance was no longer
/// positive definite in floating point.
pub(super) const CHOLESKY_FLOOR: f64 = 1e-3;

/// Prior below which a learned component is dropped from the model.
const PRUNE_WEIGHT: f64 = 1e-9;

/// Offsets of one component's parameters: the prior's logit at 0, then `mu`, `L`, `S`,
/// `W`, `D`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Layout {
    pub(super) mu: usize,
    pub(super) l: usize,
    pub(super) s: usize,
    pub(super) w: usize,
    pub(super) d: usize,
    pub(super) size: usize,
}

impl Layout {
    fn new(m: usize) -> Self {
        let t = triangle_len(m);
        let mu = 1;
        let l = mu + m;
        let s = l + t;
        let w = s + t;
        let d = w + m * (m - 1) / 2;
        Layout {
            mu,
            l,
            s,
            w,
            d,
            size: d + t,
        }
    }
}

/// One component decoded from the parameters (scaled coordinates).
#[derive(Clone, Debug)]
pub(super) struct Component {
    /// `ln pi^k`.
    pub(super) log_prior: f64,
    /// `sigma(a^k)`, for the prior's chain rule.
    pub(super) logistic: f64,
    pub(super) mu: Vec<f64>,
    pub(super) l: Vec<f64>,
    pub(super) l_log_det: f64,
    pub(super) s: Vec<f64>,
    pub(super) a: Vec<f64>,
    pub(super) d: Vec<f64>,
    pub(super) d_log_det: f64,
}

impl Component {
    fn zeros(m: usize) -> Self {
        Component {
            log_prior: 0.0,
            logistic: 0.0,
            mu: vec![0.0; m],
            l: vec![0.0; m * m],
            l_log_det: 0.0,
            s: vec![0.0; m * m],
            a: vec![0.0; m * m],
            d: vec![0.0; m * m],
            d_log_det: 0.0,
        }
    }
}

/// The map from parameters to mixtures.
pub(super) struct Parametrisation {
    pub(super) m: usize,
    pub(super) k: usize,
    pub(super) layout: Layout,
    /// `eps`: every `A^k + A^k^T <= -2 eps I`.
    margin: f64,
}

/// `ln sigma(a) = -ln(1 + e^-a)`, without overflow.
fn log_logistic(a: f64) -> f64 {
    -((-a).max(0.0) + (-a.abs()).exp().ln_1p())
}

impl Parametrisation {
    pub(super) fn new(m: usize, k: usize, margin: f64) -> Self {
        Parametrisation {
            m,
            k,
            layout: Layout::new(m),
            margin,
        }
    }

    #[cfg(test)]
    pub(super) fn n_parameters(&self) -> usize {
        self.k * self.layout.size
    }

    pub(super) fn decode(&self, theta: &[f64]) -> Vec<Component> {
        let mut comps = Vec::new();
        self.decode_into(theta, &mut comps);
        comps
    }

    /// [`Parametrisation::decode`] into `comps`, reusing its buffers (the objective decodes
    /// at every evaluation).
    pub(super) fn decode_into(&self, theta: &[f64], comps: &mut Vec<Component>) {
        let (m, lay) = (self.m, self.layout);
        comps.resize_with(self.k, || Component::zeros(m));
        // `log_prior` holds `ln sigma(a^k)` until the normalisation below.
        for (k, c) in comps.iter_mut().enumerate() {
            c.log_prior = log_logistic(theta[k * lay.size]);
        }
        let max = comps
            .iter()
            .map(|c| c.log_prior)
            .fold(f64::NEG_INFINITY, f64::max);
        let log_total = max
            + comps
                .iter()
                .map(|c| (c.log_prior - max).exp())
                .sum::<f64>()
                .ln();
        for (k, c) in comps.iter_mut().enumerate() {
            let p = &theta[k * lay.size..(k + 1) * lay.size];
            unpack_log_diagonal(&p[lay.l..lay.s], m, CHOLESKY_FLOOR, &mut c.l);
            unpack_log_diagonal(&p[lay.d..lay.size], m, CHOLESKY_FLOOR, &mut c.d);
            let s = &mut c.s;
            s.iter_mut().for_each(|v| *v = 0.0);
            let mut q = 0;
            for i in 0..m {
                for j in 0..=i {
                    s[i * m + j] = p[lay.s + q];
                    q += 1;
                }
            }
            let a = &mut c.a;
            mat_mul_transposed(s, s, m, a);
            a.iter_mut().for_each(|v| *v = -*v);
            for i in 0..m {
                a[i * m + i] -= self.margin;
            }
            let mut q = 0;
            for i in 0..m {
                for j in 0..i {
                    a[i * m + j] += p[lay.w + q];
                    a[j * m + i] -= p[lay.w + q];
                    q += 1;
                }
            }
            let log_diag = |f: &[f64]| (0..m).map(|i| f[i * m + i].ln()).sum::<f64>();
            let log_logistic = c.log_prior;
            // One component: its prior is 1, whatever the parameter says.
            c.log_prior = if self.k == 1 {
                0.0
            } else {
                log_logistic - log_total
            };
            c.logistic = log_logistic.exp();
            c.mu.copy_from_slice(&p[lay.mu..lay.l]);
            c.l_log_det = log_diag(&c.l);
            c.d_log_det = log_diag(&c.d);
        }
    }

    /// Chain rule from `H_k = dJ/d ln pi^k` to the logits, written into each component's
    /// first parameter: `dJ/da^k = (1 - sigma(a^k)) (H_k - pi^k sum_j H_j)`.
    pub(super) fn prior_gradient(&self, comps: &[Component], h: &[f64], grad: &mut [f64]) {
        if self.k == 1 {
            return;
        }
        let total: f64 = h.iter().sum();
        for (k, c) in comps.iter().enumerate() {
            grad[k * self.layout.size] += (1.0 - c.logistic) * (h[k] - c.log_prior.exp() * total);
        }
    }

    /// Chain rule from `dJ/dA` to `S` and `W`, added into the component's gradient.
    pub(super) fn slope_gradient(&self, c: &Component, g_a: &[f64], grad: &mut [f64]) {
        let (m, lay) = (self.m, self.layout);
        let mut q = 0;
        for i in 0..m {
            for j in 0..=i {
                // d/dS of -<G, S S^T> is -(G + G^T) S.
                let v: f64 = (0..m)
                    .map(|p| (g_a[i * m + p] + g_a[p * m + i]) * c.s[p * m + j])
                    .sum();
                grad[lay.s + q] -= v;
                q += 1;
            }
        }
        let mut q = 0;
        for i in 0..m {
            for j in 0..i {
                grad[lay.w + q] += g_a[i * m + j] - g_a[j * m + i];
                q += 1;
            }
        }
    }

    /// The starting parameters from a mixture on `(x, xdot)` (such as EM's).
    pub(super) fn initial_parameters(
        &self,
        initial: &GaussianMixture,
        set: &TrainingSet,
        initialisation: Initialisation,
    ) -> Result<Vec<f64>, BaselineError> {
        let (m, lay) = (self.m, self.layout);
        let (cx, cv) = (set.length_scale, set.speed_scale);
        let dd = 2 * m;
        let mut theta = vec![0.0; self.k * lay.size];
        for k in 0..self.k {
            let p = &mut theta[k * lay.size..(k + 1) * lay.size];
            let mean = initial.mean(k);
            let cov = initial.covariance(k);
            // Scaled blocks: positions over cx, velocities over cv.
            let block = |r0: usize, c0: usize, scale: f64| -> Vec<f64> {
                let mut b = vec![0.0; m * m];
                for i in 0..m {
                    for j in 0..m {
                        b[i * m + j] = cov[(r0 + i) * dd + c0 + j] / scale;
                    }
                }
                b
            };
            let (mut cxx, mut cvx, mut cvv) = (
                block(0, 0, cx * cx),
                block(m, 0, cx * cv),
                block(m, m, cv * cv),
            );
            if initialisation == Initialisation::Original {
                // The original's `initialize_SEDS`: keep the diagonals of the position and
                // velocity blocks, make the cross block -|diag|: each slope is then
                // diagonal and negative, A = -diag(|c_ii| / s_ii).
                for i in 0..m {
                    for j in 0..m {
                        if i == j {
                            cvx[i * m + i] = -cvx[i * m + i].abs();
                        } else {
                            cxx[i * m + j] = 0.0;
                            cvx[i * m + j] = 0.0;
                            cvv[i * m + j] = 0.0;
                        }
                    }
                }
            }
            let prior = initial.weights()[k].clamp(1e-300, 1.0 - 1e-16);
            p[0] = (prior / (1.0 - prior)).ln();
            for i in 0..m {
                p[lay.mu + i] = (mean[i] - set.target[i]) / cx;
            }
            let mut l = vec![0.0; m * m];
            if !cholesky(&cxx, m, &mut l) {
                return Err(BaselineError::SingularInitialCovariance { component: k });
            }
            // A = C_vx C_xx^-1, row by row: C_xx a_i = (C_vx)_i.
            let mut a = vec![0.0; m * m];
            let mut z = vec![0.0; m];
            let mut row = vec![0.0; m];
            for i in 0..m {
                solve_lower(&l, &cvx[i * m..(i + 1) * m], m, &mut z);
                solve_lower_transposed(&l, &z, m, &mut row);
                a[i * m..(i + 1) * m].copy_from_slice(&row);
            }
            // Residual covariance Q = C_vv - A C_xv, kept positive definite.
            let mut q = vec![0.0; m * m];
            mat_mul_transposed(&a, &cvx, m, &mut q);
            for (qi, vv) in q.iter_mut().zip(&cvv) {
                *qi = vv - *qi;
            }
            symmetrise(&mut q, m);
            let trace: f64 = (0..m).map(|i| q[i * m + i]).sum::<f64>().max(0.0);
            for i in 0..m {
                q[i * m + i] += 1e-6 * trace / m as f64 + 1e-9;
            }
            let mut dfac = vec![0.0; m * m];
            if !cholesky(&q, m, &mut dfac) {
                dfac.iter_mut().for_each(|v| *v = 0.0);
                for i in 0..m {
                    dfac[i * m + i] = 1.0;
                }
            }
            pack_log_diagonal(&l, m, CHOLESKY_FLOOR, &mut p[lay.l..lay.s]);
            pack_log_diagonal(&dfac, m, CHOLESKY_FLOOR, &mut p[lay.d..lay.size]);
            self.pack_slope(&a, &mut p[lay.s..lay.d]);
        }
        Ok(theta)
    }

    /// `S` and `W` of the slope nearest to `a` in the parametrisation: its symmetric
    /// part's eigenvalues capped at `-2 eps` (keeping `S` off 0, where the gradient with
    /// respect to `S` vanishes), its skew part kept. `out` holds `S` then `W`.
    fn pack_slope(&self, a: &[f64], out: &mut [f64]) {
        let m = self.m;
        let t = triangle_len(m);
        let mut sym = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                sym[i * m + j] = 0.5 * (a[i * m + j] + a[j * m + i]);
            }
        }
        let mut values = vec![0.0; m];
        let mut vectors = vec![0.0; m * m];
        symmetric_eigen(&sym, m, &mut values, &mut vectors);
        // S S^T = -sym' - eps I with sym' the projection.
        let mut sst = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                sst[i * m + j] = (0..m)
                    .map(|e| {
                        let capped = values[e].min(-2.0 * self.margin);
                        vectors[i * m + e] * (-capped - self.margin) * vectors[j * m + e]
                    })
                    .sum();
            }
        }
        symmetrise(&mut sst, m);
        let mut s = vec![0.0; m * m];
        if !cholesky(&sst, m, &mut s) {
            // Only reachable through rounding in a degenerate case: the identity scale.
            s.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..m {
                s[i * m + i] = self.margin.sqrt();
            }
        }
        let mut q = 0;
        for i in 0..m {
            for j in 0..=i {
                out[q] = s[i * m + j];
                q += 1;
            }
        }
        for i in 0..m {
            for j in 0..i {
                out[q] = 0.5 * (a[i * m + j] - a[j * m + i]);
                q += 1;
            }
        }
        debug_assert_eq!(q, t + m * (m - 1) / 2);
    }

    /// The mixture in the data's coordinates.
    pub(super) fn mixture(
        &self,
        theta: &[f64],
        set: &TrainingSet,
    ) -> Result<GaussianMixture, BaselineError> {
        let m = self.m;
        let (cx, cv) = (set.length_scale, set.speed_scale);
        let comps = self.decode(theta);
        let max = comps
            .iter()
            .map(|c| c.log_prior)
            .fold(f64::NEG_INFINITY, f64::max);
        let raw: Vec<f64> = comps.iter().map(|c| (c.log_prior - max).exp()).collect();
        let total: f64 = raw.iter().sum();
        // Components the optimiser has switched off are dropped: their parameters are
        // unconstrained by the data and drift (a position covariance of 1e23 mm^2 at weight
        // 3e-18 was seen on LASA `heee`, beyond what a joint covariance can factorise).
        // The largest weight is at least 1 / K, so one component always remains.
        let kept: Vec<usize> = (0..comps.len())
            .filter(|&k| raw[k] / total >= PRUNE_WEIGHT)
            .collect();
        let kept_total: f64 = kept.iter().map(|&k| raw[k]).sum();
        let weights: Vec<f64> = kept.iter().map(|&k| raw[k] / kept_total).collect();
        let dd = 2 * m;
        let mut means = Vec::with_capacity(kept.len() * dd);
        let mut covariances = Vec::with_capacity(kept.len() * dd * dd);
        let mut sxx = vec![0.0; m * m];
        let mut svx = vec![0.0; m * m];
        let mut svv = vec![0.0; m * m];
        let mut qq = vec![0.0; m * m];
        let mut amu = vec![0.0; m];
        for c in kept.iter().map(|&k| &comps[k]) {
            mat_mul_transposed(&c.l, &c.l, m, &mut sxx);
            mat_mul(&c.a, &sxx, m, &mut svx);
            mat_mul_transposed(&svx, &c.a, m, &mut svv);
            mat_mul_transposed(&c.d, &c.d, m, &mut qq);
            mat_vec(&c.a, &c.mu, m, &mut amu);
            means.extend(c.mu.iter().zip(&set.target).map(|(mu, t)| mu * cx + t));
            means.extend(amu.iter().map(|v| v * cv));
            let mut cov = vec![0.0; dd * dd];
            for i in 0..m {
                for j in 0..m {
                    cov[i * dd + j] = cx * cx * sxx[i * m + j];
                    cov[(m + i) * dd + j] = cx * cv * svx[i * m + j];
                    cov[i * dd + m + j] = cx * cv * svx[j * m + i];
                    cov[(m + i) * dd + m + j] = cv * cv * (svv[i * m + j] + qq[i * m + j]);
                }
            }
            symmetrise(&mut cov, dd);
            covariances.extend_from_slice(&cov);
        }
        Ok(GaussianMixture::new(dd, weights, means, covariances)?)
    }
}

pub(super) fn symmetrise(a: &mut [f64], m: usize) {
    for i in 0..m {
        for j in 0..i {
            let mid = 0.5 * (a[i * m + j] + a[j * m + i]);
            a[i * m + j] = mid;
            a[j * m + i] = mid;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logistic_priors_are_normalised_and_stable() {
        let param = Parametrisation::new(1, 3, 1e-3);
        let mut theta = vec![0.0; param.n_parameters()];
        for (k, a) in [800.0, -800.0, 0.0].into_iter().enumerate() {
            theta[k * param.layout.size] = a;
        }
        let comps = param.decode(&theta);
        let priors: Vec<f64> = comps.iter().map(|c| c.log_prior.exp()).collect();
        // sigma = (1, ~e^-800, 1/2) normalised: (2/3, ~0, 1/3).
        assert!((priors[0] - 2.0 / 3.0).abs() < 1e-15, "{priors:?}");
        assert!(priors[1] < 1e-300 && comps[1].log_prior.is_finite());
        assert!((priors[2] - 1.0 / 3.0).abs() < 1e-15);
        assert_eq!(log_logistic(0.0), -std::f64::consts::LN_2);
    }
}
