//! The per-sample sums of both objectives for planar motions (`m = 2`, as LASA), with the
//! components side by side (one array per matrix entry) so that the loops over them
//! vectorise. The same operations in the same order as the general path
//! (`likelihood.rs`, `mse.rs`): a test checks that the two agree to the bit.
//!
//! The general path's sums start from the empty sum, `-0.0`: `-0.0 + t` is `t`, so
//! `s = t0 + t1` here, but a solve's first row is `(d - (-0.0)) / l`, kept as written
//! (it turns a `-0.0` into `0.0`).

use super::{Accumulators, SedsProblem, Workspace, exp};
use crate::seds::params::Component;

/// The empty sum of the general path's triangular solves.
const NO_TERMS: f64 = -0.0;

/// One array of length `k` per quantity.
#[derive(Default)]
pub(super) struct Planar {
    // Parameters: `mu`, `L`, `A`, `D` entry by entry, then the per-component constants.
    mu0: Vec<f64>,
    mu1: Vec<f64>,
    l00: Vec<f64>,
    l10: Vec<f64>,
    l11: Vec<f64>,
    a00: Vec<f64>,
    a01: Vec<f64>,
    a10: Vec<f64>,
    a11: Vec<f64>,
    d00: Vec<f64>,
    d10: Vec<f64>,
    d11: Vec<f64>,
    log_prior: Vec<f64>,
    l_log_det: Vec<f64>,
    d_log_det: Vec<f64>,
    // Per sample: `z = L^-1 (x - mu)`, `w = D^-1 e` (likelihood) or `A x` (MSE), the
    // log-weight and the weight.
    z0: Vec<f64>,
    z1: Vec<f64>,
    w0: Vec<f64>,
    w1: Vec<f64>,
    log_weight: Vec<f64>,
    weight: Vec<f64>,
    // The sums of [`Accumulators`], entry by entry.
    s_weight: Vec<f64>,
    mean0: Vec<f64>,
    mean1: Vec<f64>,
    factor: [Vec<f64>; 4],
    slope: [Vec<f64>; 4],
    noise: [Vec<f64>; 4],
}

impl Planar {
    pub(super) fn new(k: usize) -> Self {
        let mut p = Planar::default();
        for v in p.vectors() {
            v.resize(k, 0.0);
        }
        p
    }

    fn vectors(&mut self) -> impl Iterator<Item = &mut Vec<f64>> {
        [
            &mut self.mu0,
            &mut self.mu1,
            &mut self.l00,
            &mut self.l10,
            &mut self.l11,
            &mut self.a00,
            &mut self.a01,
            &mut self.a10,
            &mut self.a11,
            &mut self.d00,
            &mut self.d10,
            &mut self.d11,
            &mut self.log_prior,
            &mut self.l_log_det,
            &mut self.d_log_det,
            &mut self.z0,
            &mut self.z1,
            &mut self.w0,
            &mut self.w1,
            &mut self.log_weight,
            &mut self.weight,
            &mut self.s_weight,
            &mut self.mean0,
            &mut self.mean1,
        ]
        .into_iter()
        .chain(&mut self.factor)
        .chain(&mut self.slope)
        .chain(&mut self.noise)
    }

    /// Loads the components (`m = 2`) and clears the sums.
    fn load(&mut self, comps: &[Component]) {
        for (j, c) in comps.iter().enumerate() {
            self.mu0[j] = c.mu[0];
            self.mu1[j] = c.mu[1];
            self.l00[j] = c.l[0];
            self.l10[j] = c.l[2];
            self.l11[j] = c.l[3];
            self.a00[j] = c.a[0];
            self.a01[j] = c.a[1];
            self.a10[j] = c.a[2];
            self.a11[j] = c.a[3];
            self.d00[j] = c.d[0];
            self.d10[j] = c.d[2];
            self.d11[j] = c.d[3];
            self.log_prior[j] = c.log_prior;
            self.l_log_det[j] = c.l_log_det;
            self.d_log_det[j] = c.d_log_det;
        }
        for sums in [&mut self.s_weight, &mut self.mean0, &mut self.mean1]
            .into_iter()
            .chain(&mut self.factor)
            .chain(&mut self.slope)
            .chain(&mut self.noise)
        {
            sums.iter_mut().for_each(|s| *s = 0.0);
        }
    }

    /// Hands the sums to the general path's gradient assembly.
    fn store(&self, acc: &mut Accumulators) {
        for j in 0..self.s_weight.len() {
            acc.weight[j] = self.s_weight[j];
            acc.mean[2 * j] = self.mean0[j];
            acc.mean[2 * j + 1] = self.mean1[j];
            for e in 0..4 {
                acc.factor[4 * j + e] = self.factor[e][j];
                acc.slope[4 * j + e] = self.slope[e][j];
                acc.noise[4 * j + e] = self.noise[e][j];
            }
        }
    }
}

impl SedsProblem {
    /// The likelihood's sums over the samples into `ws.acc`; returns the total
    /// log-likelihood.
    pub(super) fn likelihood_sums_planar(&self, ws: &mut Workspace) -> f64 {
        let p = &mut ws.planar;
        p.load(&ws.comps);
        let k = ws.comps.len();
        let log_normaliser = 2.0 * (2.0 * std::f64::consts::PI).ln();
        let mut total = 0.0;
        for (x, v) in self.x.chunks_exact(2).zip(self.v.chunks_exact(2)) {
            let (x0, x1, v0, v1) = (x[0], x[1], v[0], v[1]);
            for j in 0..k {
                let z0 = (x0 - p.mu0[j] - NO_TERMS) / p.l00[j];
                let z1 = (x1 - p.mu1[j] - p.l10[j] * z0) / p.l11[j];
                let zz = z0 * z0 + z1 * z1;
                let e0 = v0 - (p.a00[j] * x0 + p.a01[j] * x1);
                let e1 = v1 - (p.a10[j] * x0 + p.a11[j] * x1);
                let w0 = (e0 - NO_TERMS) / p.d00[j];
                let w1 = (e1 - p.d10[j] * w0) / p.d11[j];
                let ww = w0 * w0 + w1 * w1;
                p.log_weight[j] = p.log_prior[j]
                    - 0.5 * (zz + ww)
                    - p.l_log_det[j]
                    - p.d_log_det[j]
                    - log_normaliser;
                (p.z0[j], p.z1[j], p.w0[j], p.w1[j]) = (z0, z1, w0, w1);
            }
            let ell = &p.log_weight[..k];
            let max = ell.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lse = max + ell.iter().map(|&l| exp(l - max)).sum::<f64>().ln();
            total += lse;
            for j in 0..k {
                p.weight[j] = exp(ell[j] - lse);
            }
            for j in 0..k {
                let r = p.weight[j];
                // The general path skips r = 0: keep every sum as it is there.
                let on = r != 0.0;
                let (z0, z1, w0, w1) = (p.z0[j], p.z1[j], p.w0[j], p.w1[j]);
                let g1 = (z1 - NO_TERMS) / p.l11[j];
                let g0 = (z0 - p.l10[j] * g1) / p.l00[j];
                let h1 = (w1 - NO_TERMS) / p.d11[j];
                let h0 = (w0 - p.d10[j] * h1) / p.d00[j];
                let add = |sum: &mut f64, term: f64| {
                    if on {
                        *sum += term;
                    }
                };
                add(&mut p.mean0[j], r * g0);
                add(&mut p.mean1[j], r * g1);
                add(&mut p.factor[0][j], r * g0 * z0);
                add(&mut p.factor[1][j], r * g0 * z1);
                add(&mut p.factor[2][j], r * g1 * z0);
                add(&mut p.factor[3][j], r * g1 * z1);
                add(&mut p.s_weight[j], r);
                add(&mut p.slope[0][j], r * h0 * x0);
                add(&mut p.slope[1][j], r * h0 * x1);
                add(&mut p.slope[2][j], r * h1 * x0);
                add(&mut p.slope[3][j], r * h1 * x1);
                add(&mut p.noise[0][j], r * h0 * w0);
                add(&mut p.noise[1][j], r * h0 * w1);
                add(&mut p.noise[2][j], r * h1 * w0);
                add(&mut p.noise[3][j], r * h1 * w1);
            }
        }
        p.store(&mut ws.acc);
        total
    }

    /// The MSE's sums over the samples into `ws.acc`; returns the sum of the squared
    /// errors.
    pub(super) fn mse_sums_planar(&self, ws: &mut Workspace) -> f64 {
        let p = &mut ws.planar;
        p.load(&ws.comps);
        let k = ws.comps.len();
        let mut loss = 0.0;
        let inv_n = 1.0 / self.n as f64;
        for (x, v) in self.x.chunks_exact(2).zip(self.v.chunks_exact(2)) {
            let (x0, x1) = (x[0], x[1]);
            for j in 0..k {
                let z0 = (x0 - p.mu0[j] - NO_TERMS) / p.l00[j];
                let z1 = (x1 - p.mu1[j] - p.l10[j] * z0) / p.l11[j];
                let zz = z0 * z0 + z1 * z1;
                p.log_weight[j] = p.log_prior[j] - 0.5 * zz - p.l_log_det[j];
                p.w0[j] = p.a00[j] * x0 + p.a01[j] * x1;
                p.w1[j] = p.a10[j] * x0 + p.a11[j] * x1;
                (p.z0[j], p.z1[j]) = (z0, z1);
            }
            let logw = &p.log_weight[..k];
            let max = logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for j in 0..k {
                p.weight[j] = exp(logw[j] - max);
            }
            let sum: f64 = p.weight[..k].iter().sum();
            let (mut f0, mut f1) = (0.0, 0.0);
            for j in 0..k {
                let h = p.weight[j] / sum;
                p.weight[j] = h;
                f0 += h * p.w0[j];
                f1 += h * p.w1[j];
            }
            let (res0, res1) = (f0 - v[0], f1 - v[1]);
            loss += res0 * res0;
            loss += res1 * res1;
            let (r0, r1) = (res0 * inv_n, res1 * inv_n);
            for j in 0..k {
                let h = p.weight[j];
                // The general path skips h = 0: keep every sum as it is there.
                let on = h != 0.0;
                let add = |sum: &mut f64, term: f64| {
                    if on {
                        *sum += term;
                    }
                };
                add(&mut p.slope[0][j], h * r0 * x0);
                add(&mut p.slope[1][j], h * r0 * x1);
                add(&mut p.slope[2][j], h * r1 * x0);
                add(&mut p.slope[3][j], h * r1 * x1);
                let cw = h * (r0 * (p.w0[j] - f0) + r1 * (p.w1[j] - f1));
                let (z0, z1) = (p.z0[j], p.z1[j]);
                let g1 = (z1 - NO_TERMS) / p.l11[j];
                let g0 = (z0 - p.l10[j] * g1) / p.l00[j];
                add(&mut p.mean0[j], cw * g0);
                add(&mut p.mean1[j], cw * g1);
                add(&mut p.factor[0][j], cw * g0 * z0);
                add(&mut p.factor[1][j], cw * g0 * z1);
                add(&mut p.factor[2][j], cw * g1 * z0);
                add(&mut p.factor[3][j], cw * g1 * z1);
                add(&mut p.s_weight[j], cw);
            }
        }
        p.store(&mut ws.acc);
        loss
    }
}
