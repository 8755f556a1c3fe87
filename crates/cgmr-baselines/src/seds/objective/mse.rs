//! The MSE objective: half the mean squared error of the GMR velocity prediction at the
//! training positions, with the gradient with respect to the parameters.

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

use super::{SedsProblem, Workspace, exp, whiten_position};
use crate::linalg::{mat_vec, solve_lower_transposed};

impl SedsProblem {
    /// The objective, its gradient added into `grad`; `ws.comps` holds the decoded
    /// parameters.
    pub(super) fn mse(&self, ws: &mut Workspace, grad: &mut [f64]) -> f64 {
        let m = self.param.m;
        let loss = if m == 2 {
            self.mse_sums_planar(ws)
        } else {
            self.mse_sums(m, ws)
        };
        let lay = self.param.layout;
        let Workspace {
            comps, acc, full, ..
        } = ws;
        self.param.prior_gradient(comps, &acc.weight, grad);
        for (j, c) in comps.iter().enumerate() {
            let gj = &mut grad[j * lay.size..(j + 1) * lay.size];
            acc.position_gradient(j, c, 1.0, lay, full, gj);
            self.param
                .slope_gradient(c, &acc.slope[j * m * m..(j + 1) * m * m], gj);
        }
        0.5 * loss * (1.0 / self.n as f64)
    }

    /// The sums over the samples into `ws.acc`; returns the sum of the squared errors.
    pub(super) fn mse_sums(&self, m: usize, ws: &mut Workspace) -> f64 {
        let Workspace {
            comps,
            acc,
            log_weight: logw,
            per_component: shifted,
            z,
            w: pred,
            diff,
            e: f,
            g_mu,
            g_e: r,
            ..
        } = ws;
        acc.reset();
        let mut loss = 0.0;
        let inv_n = 1.0 / self.n as f64;
        for (x, v) in self.x.chunks_exact(m).zip(self.v.chunks_exact(m)) {
            let per_component = comps
                .iter()
                .zip(logw.iter_mut())
                .zip(z.chunks_exact_mut(m).zip(pred.chunks_exact_mut(m)));
            for ((c, logw), (z, pred)) in per_component {
                let zz = whiten_position(m, c, x, diff, z);
                *logw = c.log_prior - 0.5 * zz - c.l_log_det;
                mat_vec(&c.a, x, m, pred);
            }
            let max = logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            // Each exponential once, for the sum and for the weight.
            for (s, &l) in shifted.iter_mut().zip(logw.iter()) {
                *s = exp(l - max);
            }
            let sum: f64 = shifted.iter().sum();
            f.iter_mut().for_each(|a| *a = 0.0);
            for (j, (logw, &s)) in logw.iter_mut().zip(shifted.iter()).enumerate() {
                *logw = s / sum;
                for i in 0..m {
                    f[i] += *logw * pred[j * m + i];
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
                let slope = &mut acc.slope[j * m * m..(j + 1) * m * m];
                for i in 0..m {
                    for q in 0..m {
                        slope[i * m + q] += h * r[i] * x[q];
                    }
                }
                let predj = &pred[j * m..(j + 1) * m];
                let cw: f64 = h * (0..m).map(|i| r[i] * (predj[i] - f[i])).sum::<f64>();
                let zj = &z[j * m..(j + 1) * m];
                solve_lower_transposed(&c.l, zj, m, g_mu);
                acc.add_position(m, j, cw, g_mu, zj);
                acc.weight[j] += cw;
            }
        }
        loss
    }
}
