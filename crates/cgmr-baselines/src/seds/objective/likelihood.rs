//! The likelihood objective: mean negative log-likelihood of the joint samples, with the
//! gradient with respect to the parameters.

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use super::{SedsProblem, Workspace, exp, whiten_position};
use crate::linalg::{mat_vec, pack_gradient_log_diagonal, solve_lower, solve_lower_transposed};
use crate::seds::params::CHOLESKY_FLOOR;

impl SedsProblem {
    /// The objective, its gradient added into `grad`; `ws.comps` holds the decoded
    /// parameters.
    pub(super) fn likelihood(&self, ws: &mut Workspace, grad: &mut [f64]) -> f64 {
        let m = self.param.m;
        let total = if m == 2 {
            self.likelihood_sums_planar(ws)
        } else {
            self.likelihood_sums(m, ws)
        };
        let lay = self.param.layout;
        let Workspace {
            comps,
            acc,
            per_component: h,
            matrix: g_a,
            full: g_full,
            ..
        } = ws;
        // Gradient of the total log-likelihood, then of the mean negative one.
        let scale = -1.0 / self.n as f64;
        for (h, w) in h.iter_mut().zip(&acc.weight) {
            *h = scale * w;
        }
        self.param.prior_gradient(comps, h, grad);
        for (j, c) in comps.iter().enumerate() {
            let gj = &mut grad[j * lay.size..(j + 1) * lay.size];
            acc.position_gradient(j, c, scale, lay, g_full, gj);
            g_a.copy_from_slice(&acc.slope[j * m * m..(j + 1) * m * m]);
            g_a.iter_mut().for_each(|g| *g *= scale);
            self.param.slope_gradient(c, g_a, gj);
            for i in 0..m {
                for q in 0..m {
                    g_full[i * m + q] = scale * acc.noise[j * m * m + i * m + q];
                }
                g_full[i * m + i] -= scale * acc.weight[j] / c.d[i * m + i];
            }
            pack_gradient_log_diagonal(g_full, &c.d, m, CHOLESKY_FLOOR, &mut gj[lay.d..lay.size]);
        }
        -total / self.n as f64
    }

    /// The sums over the samples into `ws.acc`; returns the total log-likelihood.
    pub(super) fn likelihood_sums(&self, m: usize, ws: &mut Workspace) -> f64 {
        let Workspace {
            comps,
            acc,
            log_weight: ell,
            z,
            w,
            diff,
            e,
            g_mu,
            g_e,
            ..
        } = ws;
        acc.reset();
        let log_normaliser = m as f64 * (2.0 * std::f64::consts::PI).ln();
        let mut total = 0.0;
        for (x, v) in self.x.chunks_exact(m).zip(self.v.chunks_exact(m)) {
            let per_component = comps
                .iter()
                .zip(ell.iter_mut())
                .zip(z.chunks_exact_mut(m).zip(w.chunks_exact_mut(m)));
            for ((c, ell), (z, w)) in per_component {
                let zz = whiten_position(m, c, x, diff, z);
                // e = v - A x, with `g_e` holding `A x`.
                mat_vec(&c.a, x, m, g_e);
                for i in 0..m {
                    e[i] = v[i] - g_e[i];
                }
                solve_lower(&c.d, e, m, w);
                let ww: f64 = w.iter().map(|a| a * a).sum();
                *ell = c.log_prior - 0.5 * (zz + ww) - c.l_log_det - c.d_log_det - log_normaliser;
            }
            let max = ell.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lse = max + ell.iter().map(|&l| exp(l - max)).sum::<f64>().ln();
            total += lse;
            for (j, c) in comps.iter().enumerate() {
                let r = exp(ell[j] - lse);
                if r == 0.0 {
                    continue;
                }
                let zj = &z[j * m..(j + 1) * m];
                let wj = &w[j * m..(j + 1) * m];
                solve_lower_transposed(&c.l, zj, m, g_mu);
                solve_lower_transposed(&c.d, wj, m, g_e);
                acc.add_position(m, j, r, g_mu, zj);
                acc.weight[j] += r;
                let slope = &mut acc.slope[j * m * m..(j + 1) * m * m];
                let noise = &mut acc.noise[j * m * m..(j + 1) * m * m];
                for i in 0..m {
                    for q in 0..m {
                        slope[i * m + q] += r * g_e[i] * x[q];
                        noise[i * m + q] += r * g_e[i] * wj[q];
                    }
                }
            }
        }
        total
    }
}
