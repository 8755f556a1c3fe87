//! The CLF learning problem of the original `learnEnergy.m`, made unconstrained.
//!
//! The original optimises, for every part `k = 0..L`, a full matrix `P^k` under the
//! constraints "eigenvalues of the symmetric part `S^k` at least `tol`" and "`tr S^k = 1`",
//! the centres `mu^l` (`mu^0 = 0`) and, for `L > 0`, priors `p >= 0` normalised to sum 1.
//! Here every point of that feasible set is reached by unconstrained parameters:
//! - `S^k = tol I + (1 - m tol) M^k / tr M^k`, `M^k = L^k L^k^T` (`L^k` lower triangular,
//!   log-diagonal): exactly the symmetric matrices of trace 1 with eigenvalues `>= tol`;
//!   the scale of `L^k` is a gauge, fixed by `w (ln tr M^k)^2`, which is 0 on a slice that
//!   meets every orbit and so changes no optimal value;
//! - `P^l = S^l + W^l` with `W^l` skew (`P^0`'s skew part does not enter `V`);
//! - `pi = softmax(0, a^1..a^L)`.
//!
//! Positions are divided by their RMS distance `c` to the target (an isotropic scaling: the
//! energies in scaled and in data coordinates are the same family, see
//! [`ClfProblem::energy`]). Velocities enter only through their directions.

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::energy::Wsaqf;
use crate::BaselineError;
use crate::linalg::{
    cholesky, determinant, mat_mul, mat_mul_transposed, pack_gradient_log_diagonal,
    pack_log_diagonal, symmetric_eigen, triangle_len, unpack_log_diagonal,
};
use crate::optim::SmoothObjective;
use crate::training::TrainingSet;

/// Weight `w` of the reward for a negative `psi` (the original's `Vxf0.w`).
pub(super) const NEGATIVE_WEIGHT: f64 = 1e-4;
/// Weight of the gauge term `(ln tr M^k)^2`.
const GAUGE_WEIGHT: f64 = 1e-3;

/// One part decoded from the parameters (scaled coordinates).
struct Part {
    /// `L^k` (full matrix, lower triangular).
    factor: Vec<f64>,
    /// `M^k = L^k L^k^T`.
    m_matrix: Vec<f64>,
    /// `tr M^k`.
    trace: f64,
    /// `P^k = S^k + W^k`.
    p: Vec<f64>,
}

pub(super) struct ClfProblem {
    m: usize,
    parts: usize,
    /// `tol`: lower bound of the eigenvalues of every `S^k` (trace 1).
    floor: f64,
    /// Scaled positions relative to the target (`n x m`).
    x: Vec<f64>,
    /// Unit velocities (`n x m`).
    u: Vec<f64>,
    pub(super) n: usize,
    /// Per-axis standard deviation and the symmetric square root of the covariance of the
    /// scaled positions (the original's random start).
    axis_std: Vec<f64>,
    cov_sqrt: Vec<f64>,
}

impl ClfProblem {
    pub(super) fn new(set: &TrainingSet, parts: usize, floor: f64) -> Self {
        let m = set.dim;
        let mut x = Vec::new();
        let mut u = Vec::new();
        for i in 0..set.len() {
            let p = set.position(i);
            let v = set.velocity(i);
            let pn = p.iter().map(|a| a * a).sum::<f64>().sqrt() / set.length_scale;
            let vn = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            // psi is 0 at the target and at rest (the original sets it so): no contribution.
            if pn > 1e-9 && vn > 1e-12 * set.speed_scale {
                x.extend(p.iter().map(|a| a / set.length_scale));
                u.extend(v.iter().map(|a| a / vn));
            }
        }
        let n = x.len() / m;
        let (axis_std, cov_sqrt) = position_spread(&x, m);
        ClfProblem {
            m,
            parts,
            floor,
            x,
            u,
            n,
            axis_std,
            cov_sqrt,
        }
    }

    fn skew_len(&self) -> usize {
        self.m * (self.m - 1) / 2
    }

    /// Offset of part `k`'s parameters: `L^k` (triangle), then for `k >= 1` `W^k`, `mu^k`.
    fn part_offset(&self, k: usize) -> usize {
        let t = triangle_len(self.m);
        if k == 0 {
            0
        } else {
            t + (k - 1) * (t + self.skew_len() + self.m)
        }
    }

    fn priors_offset(&self) -> usize {
        self.part_offset(self.parts + 1)
    }

    pub(super) fn n_parameters(&self) -> usize {
        self.priors_offset() + self.parts
    }

    fn decode(&self, theta: &[f64]) -> (Vec<Part>, Vec<f64>) {
        let (m, t) = (self.m, triangle_len(self.m));
        let scale = 1.0 - m as f64 * self.floor;
        let parts = (0..=self.parts)
            .map(|k| {
                let base = self.part_offset(k);
                let mut factor = vec![0.0; m * m];
                unpack_log_diagonal(&theta[base..base + t], m, 0.0, &mut factor);
                let mut m_matrix = vec![0.0; m * m];
                mat_mul_transposed(&factor, &factor, m, &mut m_matrix);
                let trace: f64 = (0..m).map(|i| m_matrix[i * m + i]).sum();
                let mut p: Vec<f64> = m_matrix.iter().map(|v| scale * v / trace).collect();
                for i in 0..m {
                    p[i * m + i] += self.floor;
                }
                if k > 0 {
                    let mut q = base + t;
                    for i in 0..m {
                        for j in 0..i {
                            p[i * m + j] += theta[q];
                            p[j * m + i] -= theta[q];
                            q += 1;
                        }
                    }
                }
                Part {
                    factor,
                    m_matrix,
                    trace,
                    p,
                }
            })
            .collect();
        let mut priors = vec![0.0; self.parts + 1];
        let logits = &theta[self.priors_offset()..];
        let max = logits.iter().copied().fold(0.0, f64::max);
        priors[0] = (-max).exp();
        for (p, a) in priors[1..].iter_mut().zip(logits) {
            *p = (a - max).exp();
        }
        let total: f64 = priors.iter().sum();
        priors.iter_mut().for_each(|p| *p /= total);
        (parts, priors)
    }

    fn centre<'a>(&self, theta: &'a [f64], l: usize) -> &'a [f64] {
        let base = self.part_offset(l) + triangle_len(self.m) + self.skew_len();
        &theta[base..base + self.m]
    }

    /// The original's deterministic start (`P^k = I`, `mu^l = 0`, uniform priors) for
    /// `restart == 0`, else its random start (`b_initRandom`): uniform priors in (0, 1),
    /// centres `N(0, std)` per axis, `P^k` the inverse of `C^(1/2) R R^T C^(1/2)` (`C` the
    /// positions' covariance, `R` standard normal), parts sorted by the norm of their
    /// centre so that the quadratic part is the nearest to the target.
    pub(super) fn initial_parameters(&self, restart: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let (m, t) = (self.m, triangle_len(self.m));
        let mut theta = vec![0.0; self.n_parameters()];
        let identity: Vec<f64> = (0..m * m)
            .map(|i| if i % (m + 1) == 0 { 1.0 } else { 0.0 })
            .collect();
        let mut draws: Vec<(Vec<f64>, Vec<f64>)> = (0..=self.parts)
            .map(|_| (identity.clone(), vec![0.0; m]))
            .collect();
        let mut priors = vec![1.0; self.parts + 1];
        if restart > 0 {
            for p in priors.iter_mut() {
                *p = rng.random_range(f64::MIN_POSITIVE..1.0);
            }
            for (p, mu) in draws.iter_mut() {
                for (c, s) in mu.iter_mut().zip(&self.axis_std) {
                    *c = standard_normal(rng) * s;
                }
                let r: Vec<f64> = (0..m * m).map(|_| standard_normal(rng)).collect();
                let mut rrt = vec![0.0; m * m];
                mat_mul_transposed(&r, &r, m, &mut rrt);
                let mut left = vec![0.0; m * m];
                mat_mul(&self.cov_sqrt, &rrt, m, &mut left);
                let mut spread = vec![0.0; m * m];
                mat_mul(&left, &self.cov_sqrt, m, &mut spread);
                *p = inverse_symmetric(&spread, m).unwrap_or_else(|| identity.clone());
            }
            draws.sort_by(|a, b| norm(&a.1).total_cmp(&norm(&b.1)));
        }
        for (k, (p, mu)) in draws.iter().enumerate() {
            let base = self.part_offset(k);
            self.pack_symmetric(p, &mut theta[base..base + t]);
            if k > 0 {
                let start = base + t + self.skew_len();
                theta[start..start + m].copy_from_slice(mu);
            }
        }
        for (a, p) in theta[self.priors_offset()..].iter_mut().zip(&priors[1..]) {
            *a = (p / priors[0]).ln();
        }
        theta
    }

    /// The parameters `L` whose `S = tol I + (1 - m tol) M / tr M` is nearest to the
    /// symmetric positive definite `p` scaled to trace 1 (eigenvalues below `tol` raised),
    /// with `tr M = 1`.
    fn pack_symmetric(&self, p: &[f64], out: &mut [f64]) {
        let m = self.m;
        let trace: f64 = (0..m).map(|i| p[i * m + i]).sum();
        let mut values = vec![0.0; m];
        let mut vectors = vec![0.0; m * m];
        symmetric_eigen(p, m, &mut values, &mut vectors);
        let room = 1.0 - m as f64 * self.floor;
        let shifted: Vec<f64> = values
            .iter()
            .map(|v| (v / trace - self.floor).max(1e-3 * room))
            .collect();
        let total: f64 = shifted.iter().sum();
        let mut target = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                target[i * m + j] = (0..m)
                    .map(|e| vectors[i * m + e] * shifted[e] / total * vectors[j * m + e])
                    .sum();
            }
        }
        let mut factor = vec![0.0; m * m];
        if !cholesky(&target, m, &mut factor) {
            factor.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..m {
                factor[i * m + i] = (1.0 / m as f64).sqrt();
            }
        }
        pack_log_diagonal(&factor, m, 0.0, out);
    }

    /// The energy in scaled coordinates (target at the origin).
    fn scaled_energy(&self, theta: &[f64]) -> Wsaqf {
        let (parts, priors) = self.decode(theta);
        Wsaqf::from_parts_unchecked(
            vec![0.0; self.m],
            priors,
            parts.into_iter().flat_map(|p| p.p).collect(),
            (1..=self.parts)
                .flat_map(|l| self.centre(theta, l).to_vec())
                .collect(),
        )
    }

    /// `psi` of every sample, in order.
    fn cosines(&self, theta: &[f64], mut each: impl FnMut(f64)) {
        let energy = self.scaled_energy(theta);
        let m = self.m;
        let mut g = vec![0.0; m];
        for n in 0..self.n {
            let x = &self.x[n * m..(n + 1) * m];
            let u = &self.u[n * m..(n + 1) * m];
            energy.gradient(x, &mut g);
            let gn = g.iter().map(|a| a * a).sum::<f64>().sqrt();
            let psi = if gn > 0.0 {
                g.iter().zip(u).map(|(a, b)| a * b).sum::<f64>() / gn
            } else {
                0.0
            };
            each(psi);
        }
    }

    pub(super) fn violation_fraction(&self, theta: &[f64]) -> f64 {
        let mut count = 0usize;
        self.cosines(theta, |psi| count += usize::from(psi > 0.0));
        count as f64 / self.n as f64
    }

    /// The objective (the original's, as a mean over the samples, plus the gauge term);
    /// with `gradient`, also its analytic gradient (overwritten).
    ///
    /// Per sample, with `g = grad V(x)` and `psi = g^T u / |g|`:
    /// `dpsi/dg = (u - psi g / |g|) / |g|`, so `r = h'(psi) dpsi/dg` carries the sample's
    /// sensitivity to `g`. `g = 2 pi^0 S^0 x + sum_l [s_l > 0] 2 pi^l s_l q_l`, with
    /// `s_l = x^T P^l y_l`, `y_l = x - mu^l`, `q_l = P^l y_l + P^l^T x`, gives
    /// `dJ/dS^0 = 2 pi^0 r x^T`, `dJ/dpi^0 = 2 r^T S^0 x`,
    /// `dJ/dP^l = 2 pi^l ((r^T q_l) x y_l^T + s_l (r y_l^T + x r^T))`,
    /// `dJ/dmu^l = -2 pi^l ((r^T q_l) P^l^T x + s_l P^l^T r)`, `dJ/dpi^l = 2 s_l r^T q_l`;
    /// then the chain rule through `S = tol I + a M / tr M` (`dJ/dM = a / tr M (G - <G, M> /
    /// tr M I)`), `M = L L^T` (`dJ/dL = (G + G^T) L`), the log-diagonal, the skew part
    /// (`dJ/dw_ij = G_ij - G_ji`) and the softmax.
    pub(super) fn objective(&self, theta: &[f64], gradient: Option<&mut [f64]>) -> f64 {
        match self.m {
            2 => self.objective_in::<2>(theta, gradient),
            3 => self.objective_in::<3>(theta, gradient),
            _ => self.objective_in::<0>(theta, gradient),
        }
    }

    /// [`Self::objective`] with the dimension `M` a constant (0: any), so that the
    /// per-sample loops over coordinates unroll; the operations and their order are the
    /// same, and so are the bits.
    fn objective_in<const M: usize>(&self, theta: &[f64], gradient: Option<&mut [f64]>) -> f64 {
        let m = if M == 0 { self.m } else { M };
        let (t, parts) = (triangle_len(m), self.parts);
        let size = m * m;
        let (decoded, priors) = self.decode(theta);
        let mut g_p = vec![0.0; (parts + 1) * size];
        let mut g_mu = vec![0.0; parts * m];
        let mut g_pi = vec![0.0; parts + 1];
        let (mut g, mut r, mut s0x) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let (mut s, mut q, mut y) = (vec![0.0; parts], vec![0.0; parts * m], vec![0.0; parts * m]);
        let mut total = 0.0;
        for n in 0..self.n {
            let x = &self.x[n * m..(n + 1) * m];
            let u = &self.u[n * m..(n + 1) * m];
            // grad V, keeping s_l, q_l and y_l for the chain rule.
            let p0 = &decoded[0].p;
            for i in 0..m {
                s0x[i] = (0..m)
                    .map(|j| 0.5 * (p0[i * m + j] + p0[j * m + i]) * x[j])
                    .sum::<f64>();
                g[i] = 2.0 * priors[0] * s0x[i];
            }
            for l in 0..parts {
                let p = &decoded[l + 1].p;
                let mu = self.centre(theta, l + 1);
                let yl = &mut y[l * m..(l + 1) * m];
                for i in 0..m {
                    yl[i] = x[i] - mu[i];
                }
                s[l] = (0..m)
                    .map(|i| x[i] * (0..m).map(|j| p[i * m + j] * yl[j]).sum::<f64>())
                    .sum();
                for i in 0..m {
                    q[l * m + i] = (0..m)
                        .map(|j| p[i * m + j] * yl[j] + p[j * m + i] * x[j])
                        .sum();
                    if s[l] > 0.0 {
                        g[i] += 2.0 * priors[l + 1] * s[l] * q[l * m + i];
                    }
                }
            }
            let gn = g.iter().map(|a| a * a).sum::<f64>().sqrt();
            if gn.is_nan() || gn == 0.0 {
                // psi = 0 there (the original's convention): no contribution, h'(0) = 0.
                continue;
            }
            let psi = g.iter().zip(u).map(|(a, b)| a * b).sum::<f64>() / gn;
            let (h, dh) = if psi > 0.0 {
                (psi * psi, 2.0 * psi)
            } else {
                (-NEGATIVE_WEIGHT * psi * psi, -2.0 * NEGATIVE_WEIGHT * psi)
            };
            total += h;
            if gradient.is_none() || dh == 0.0 {
                continue;
            }
            for i in 0..m {
                r[i] = dh * (u[i] - psi * g[i] / gn) / gn;
            }
            g_pi[0] += 2.0 * (0..m).map(|i| r[i] * s0x[i]).sum::<f64>();
            for i in 0..m {
                for j in 0..m {
                    g_p[i * m + j] += 2.0 * priors[0] * r[i] * x[j];
                }
            }
            for l in 0..parts {
                if s[l] <= 0.0 {
                    continue;
                }
                let pi = priors[l + 1];
                let p = &decoded[l + 1].p;
                let (ql, yl) = (&q[l * m..(l + 1) * m], &y[l * m..(l + 1) * m]);
                let r_q: f64 = (0..m).map(|i| r[i] * ql[i]).sum();
                g_pi[l + 1] += 2.0 * s[l] * r_q;
                let gl = &mut g_p[(l + 1) * size..(l + 2) * size];
                for i in 0..m {
                    for j in 0..m {
                        gl[i * m + j] +=
                            2.0 * pi * (r_q * x[i] * yl[j] + s[l] * (r[i] * yl[j] + x[i] * r[j]));
                    }
                    let ptx: f64 = (0..m).map(|j| p[j * m + i] * x[j]).sum();
                    let ptr: f64 = (0..m).map(|j| p[j * m + i] * r[j]).sum();
                    g_mu[l * m + i] -= 2.0 * pi * (r_q * ptx + s[l] * ptr);
                }
            }
        }
        let inv_n = 1.0 / self.n as f64;
        let gauge: f64 = decoded.iter().map(|p| p.trace.ln().powi(2)).sum();
        let value = total * inv_n + GAUGE_WEIGHT * gauge;
        if let Some(grad) = gradient {
            grad.iter_mut().for_each(|v| *v = 0.0);
            let scale = 1.0 - m as f64 * self.floor;
            let mut g_m = vec![0.0; size];
            let mut full = vec![0.0; size];
            for (k, part) in decoded.iter().enumerate() {
                let gp = &g_p[k * size..(k + 1) * size];
                let base = self.part_offset(k);
                let inner: f64 = gp.iter().zip(&part.m_matrix).map(|(a, b)| a * b).sum();
                for i in 0..m {
                    for j in 0..m {
                        g_m[i * m + j] = inv_n * scale / part.trace * gp[i * m + j];
                    }
                    g_m[i * m + i] += -inv_n * scale * inner / (part.trace * part.trace)
                        + 2.0 * GAUGE_WEIGHT * part.trace.ln() / part.trace;
                }
                for i in 0..m {
                    for j in 0..m {
                        full[i * m + j] = (0..m)
                            .map(|c| (g_m[i * m + c] + g_m[c * m + i]) * part.factor[c * m + j])
                            .sum::<f64>();
                    }
                }
                pack_gradient_log_diagonal(&full, &part.factor, m, 0.0, &mut grad[base..base + t]);
                if k > 0 {
                    let mut q = base + t;
                    for i in 0..m {
                        for j in 0..i {
                            grad[q] = inv_n * (gp[i * m + j] - gp[j * m + i]);
                            q += 1;
                        }
                    }
                    for i in 0..m {
                        grad[q + i] = inv_n * g_mu[(k - 1) * m + i];
                    }
                }
            }
            let mean: f64 = priors.iter().zip(&g_pi).map(|(p, g)| p * g).sum();
            let offset = self.priors_offset();
            for l in 1..=parts {
                grad[offset + l - 1] = inv_n * priors[l] * (g_pi[l] - mean);
            }
        }
        value
    }

    #[cfg(test)]
    pub(super) fn value(&self, theta: &[f64]) -> f64 {
        self.objective(theta, None)
    }

    /// The energy in the data's coordinates, in the original's form and normalisation.
    ///
    /// With `y = x~ / c`, `V_scaled(y) = pi^0 / c^2 x~^T P^0 x~ + sum_l pi^l / c^4
    /// (x~^T P^l (x~ - c mu^l))^2`: the same `P^l`, centres times `c`, priors proportional to
    /// `(pi^0 / c^2, pi^l / c^4)`, renormalised to sum 1. Then the original's final step:
    /// `P^0 / s`, `P^l / sqrt(s)` with `s = sum_k det P^k`.
    pub(super) fn energy(&self, theta: &[f64], set: &TrainingSet) -> Result<Wsaqf, BaselineError> {
        let m = self.m;
        let c = set.length_scale;
        let (parts, scaled_priors) = self.decode(theta);
        let c2 = c * c;
        let mut priors: Vec<f64> = scaled_priors
            .iter()
            .enumerate()
            .map(|(k, p)| if k == 0 { p / c2 } else { p / (c2 * c2) })
            .collect();
        let total: f64 = priors.iter().sum();
        priors.iter_mut().for_each(|p| *p /= total);
        let det_sum: f64 = parts.iter().map(|p| determinant(&p.p, m)).sum();
        let mut matrices = Vec::with_capacity((self.parts + 1) * m * m);
        for (k, part) in parts.iter().enumerate() {
            let divisor = if k == 0 { det_sum } else { det_sum.sqrt() };
            matrices.extend(part.p.iter().map(|v| v / divisor));
        }
        let centres = (1..=self.parts)
            .flat_map(|l| {
                self.centre(theta, l)
                    .iter()
                    .map(|v| v * c)
                    .collect::<Vec<_>>()
            })
            .collect();
        Wsaqf::new(set.target.clone(), priors, &matrices, centres)
    }
}

impl SmoothObjective for ClfProblem {
    fn evaluate(&self, theta: &[f64], gradient: &mut [f64]) -> f64 {
        self.objective(theta, Some(gradient))
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// A standard normal draw (Box-Muller).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Per-axis standard deviation and the symmetric square root of the covariance of the
/// `n x m` points `x` (zeros for fewer than two points).
fn position_spread(x: &[f64], m: usize) -> (Vec<f64>, Vec<f64>) {
    let n = x.len() / m;
    let mut cov = vec![0.0; m * m];
    if n >= 2 {
        let mut mean = vec![0.0; m];
        for point in x.chunks_exact(m) {
            for (a, p) in mean.iter_mut().zip(point) {
                *a += p / n as f64;
            }
        }
        for point in x.chunks_exact(m) {
            for i in 0..m {
                for j in 0..m {
                    cov[i * m + j] += (point[i] - mean[i]) * (point[j] - mean[j]) / (n - 1) as f64;
                }
            }
        }
    }
    let std = (0..m).map(|i| cov[i * m + i].max(0.0).sqrt()).collect();
    let mut values = vec![0.0; m];
    let mut vectors = vec![0.0; m * m];
    symmetric_eigen(&cov, m, &mut values, &mut vectors);
    let mut root = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            root[i * m + j] = (0..m)
                .map(|e| vectors[i * m + e] * values[e].max(0.0).sqrt() * vectors[j * m + e])
                .sum();
        }
    }
    (std, root)
}

/// Inverse of a symmetric positive definite matrix, `None` if it is not (numerically).
fn inverse_symmetric(a: &[f64], m: usize) -> Option<Vec<f64>> {
    let mut values = vec![0.0; m];
    let mut vectors = vec![0.0; m * m];
    symmetric_eigen(a, m, &mut values, &mut vectors);
    let largest = values.iter().copied().fold(0.0, f64::max);
    // A NaN eigenvalue compares as None: not positive definite either.
    if !values
        .iter()
        .all(|v| v.partial_cmp(&(1e-12 * largest)) == Some(std::cmp::Ordering::Greater))
    {
        return None;
    }
    let mut inverse = vec![0.0; m * m];
    for i in 0..m {
        for j in 0..m {
            inverse[i * m + j] = (0..m)
                .map(|e| vectors[i * m + e] * vectors[j * m + e] / values[e])
                .sum();
        }
    }
    Some(inverse)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_data::Demonstration;
    use rand::SeedableRng;

    fn spiral_set() -> TrainingSet {
        let demos: Vec<Demonstration> = (0..3)
            .map(|i| {
                let times: Vec<f64> = (0..80).map(|j| j as f64 * 0.04).collect();
                let positions = times
                    .iter()
                    .flat_map(|t| {
                        let s = (-1.1 * t).exp();
                        [
                            s * (30.0 + 3.0 * i as f64) * (1.7 * t).cos() + 5.0,
                            s * 20.0 * (1.7 * t).sin() - 2.0,
                        ]
                    })
                    .collect();
                Demonstration::from_positions(times, positions, 2).unwrap()
            })
            .collect();
        TrainingSet::from_demos(&demos).unwrap()
    }

    /// The analytic gradient of the CLF objective against central differences, at seeded
    /// random parameters (every asymmetric part active somewhere, psi of both signs).
    #[test]
    fn objective_gradient_matches_central_differences() {
        let set = spiral_set();
        for parts in [0, 1, 3] {
            let problem = ClfProblem::new(&set, parts, 0.1);
            let mut rng = ChaCha8Rng::seed_from_u64(17 + parts as u64);
            for trial in 0..4 {
                let mut theta = problem.initial_parameters(trial, &mut rng);
                theta
                    .iter_mut()
                    .for_each(|p| *p += rng.random_range(-0.3..0.3));
                let mut analytic = vec![0.0; theta.len()];
                let value = problem.evaluate(&theta, &mut analytic);
                assert_eq!(value, problem.value(&theta));
                let largest = analytic.iter().fold(0.0f64, |a, g| a.max(g.abs()));
                assert!(largest > 1e-7, "degenerate test point: {analytic:?}");
                for p in 0..theta.len() {
                    let h = 1e-5 * theta[p].abs().max(1.0);
                    let (mut plus, mut minus) = (theta.clone(), theta.clone());
                    plus[p] += h;
                    minus[p] -= h;
                    let numeric = (problem.value(&plus) - problem.value(&minus)) / (2.0 * h);
                    let error = (numeric - analytic[p]).abs();
                    // Central differences err by h^2 J''' ~ 1e-10 relative; the kinks of
                    // beta and of h(psi) at 0 are met by few samples. Relative to the
                    // gradient's largest entry, not to an entry that may cancel.
                    assert!(
                        error <= 1e-6 * analytic[p].abs().max(1e-2 * largest),
                        "L = {parts}, trial {trial}, parameter {p}: analytic {} numeric {numeric}",
                        analytic[p]
                    );
                }
            }
        }
    }

    /// Every parameter vector decodes to the original's feasible set: symmetric parts of
    /// trace 1 with eigenvalues at least `tol`, priors on the simplex.
    #[test]
    fn decoded_parts_satisfy_the_original_constraints() {
        let set = spiral_set();
        let problem = ClfProblem::new(&set, 3, 0.1);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20 {
            let theta: Vec<f64> = (0..problem.n_parameters())
                .map(|_| rng.random_range(-3.0..3.0))
                .collect();
            let (parts, priors) = problem.decode(&theta);
            // Sums of a few O(1) terms: rounding of a few ulps.
            assert!((priors.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            assert!(priors.iter().all(|p| *p > 0.0));
            for part in &parts {
                let sym: Vec<f64> = (0..4)
                    .map(|e| 0.5 * (part.p[e] + part.p[(e % 2) * 2 + e / 2]))
                    .collect();
                assert!((sym[0] + sym[3] - 1.0).abs() < 1e-14);
                let mut values = [0.0; 2];
                let mut vectors = [0.0; 4];
                symmetric_eigen(&sym, 2, &mut values, &mut vectors);
                assert!(values.iter().all(|v| *v >= 0.1 - 1e-14), "{values:?}");
            }
        }
    }

    /// The deterministic start is the original's `P^k = I` (trace-normalised), `mu = 0`,
    /// uniform priors, on the gauge slice `tr M = 1`.
    #[test]
    fn deterministic_start_is_the_originals() {
        let set = spiral_set();
        let problem = ClfProblem::new(&set, 3, 0.1);
        let theta = problem.initial_parameters(0, &mut ChaCha8Rng::seed_from_u64(0));
        let (parts, priors) = problem.decode(&theta);
        for part in &parts {
            for (e, v) in part.p.iter().enumerate() {
                let expected = if e % 3 == 0 { 0.5 } else { 0.0 };
                assert!((v - expected).abs() < 1e-12, "{:?}", part.p);
            }
            assert!((part.trace - 1.0).abs() < 1e-12);
        }
        assert!(priors.iter().all(|p| (p - 0.25).abs() < 1e-15));
        for l in 1..=3 {
            assert_eq!(problem.centre(&theta, l), &[0.0, 0.0]);
        }
    }
}
