//! The per-sample sums of both objectives for planar motions (`m = 2`, as LASA), with the
//! components in groups of [`LANES`] side by side (one array per matrix entry), so that
//! the arithmetic of a group vectorises. The same operations in the same order as the
//! general path (`likelihood.rs`, `mse.rs`): a test checks that the two agree to the bit.
//!
//! The general path's sums start from the empty sum, `-0.0`: `-0.0 + t` is `t`, so
//! `s = t0 + t1` here, but a solve's first row is `(d - (-0.0)) / l`, kept as written
//! (it turns a `-0.0` into `0.0`).
//!
//! On x86-64 CPUs with AVX2 and FMA the sums are compiled a second time with both enabled
//! (a group's four lanes in one register), chosen at run time. Rust never fuses a product
//! and a sum into an FMA on its own, so both builds compute the same bits; the one FMA the
//! wide build writes is in its `exp` ([`exp_lanes_avx2`], four lanes at a time, libm's `exp`
//! bit for bit on glibc). The bit-for-bit test runs the build the CPU picks against the
//! general path, which is never widened.

// Lane loops are the vectorised form; iterator chains would hide it.
#![allow(clippy::needless_range_loop)]

#[cfg(target_arch = "x86_64")]
use super::exponential::{exp_lanes_avx2, has_avx2_fma};
use super::{Accumulators, SedsProblem, Workspace, exp};
use crate::seds::params::Component;

/// Components per group.
const LANES: usize = 4;
type Lanes = [f64; LANES];

/// The empty sum of the general path's triangular solves.
const NO_TERMS: f64 = -0.0;

/// The parameters of a group: `mu`, `L`, `A`, `D` entry by entry, then the per-component
/// constants. Lanes past the last component hold unit factors and a log-prior of `-inf`:
/// their weights are 0, and their other results are never read.
#[derive(Clone, Copy, Default)]
struct Group {
    mu0: Lanes,
    mu1: Lanes,
    l00: Lanes,
    l10: Lanes,
    l11: Lanes,
    a00: Lanes,
    a01: Lanes,
    a10: Lanes,
    a11: Lanes,
    d00: Lanes,
    d10: Lanes,
    d11: Lanes,
    log_prior: Lanes,
    l_log_det: Lanes,
    d_log_det: Lanes,
}

/// One sample's quantities for a group: `z = L^-1 (x - mu)`, `w = D^-1 e` (likelihood)
/// or `A x` (MSE), and the log-weight.
#[derive(Clone, Copy, Default)]
struct Terms {
    z0: Lanes,
    z1: Lanes,
    w0: Lanes,
    w1: Lanes,
    log_weight: Lanes,
}

/// The sums of [`Accumulators`] for a group, entry by entry.
#[derive(Clone, Copy, Default)]
struct Sums {
    weight: Lanes,
    mean0: Lanes,
    mean1: Lanes,
    factor: [Lanes; 4],
    slope: [Lanes; 4],
    noise: [Lanes; 4],
}

/// `exp` of a group's four lanes: [`exp_lanes_avx2`] in the wide build, [`exp`] lane by
/// lane in the other.
#[inline(always)]
fn exp_group<const WIDE: bool>(t: Lanes) -> Lanes {
    #[cfg(target_arch = "x86_64")]
    if WIDE {
        // SAFETY: `WIDE` is only set by the builds compiled with AVX2 and FMA, which run
        // after both were detected.
        return unsafe { exp_lanes_avx2(t) };
    }
    t.map(exp)
}

/// `sum + term` where `on`, else `sum` untouched (the general path skips weights of 0).
#[inline(always)]
fn add(on: bool, sum: &mut f64, term: f64) {
    *sum = if on { *sum + term } else { *sum };
}

#[derive(Default)]
pub(super) struct Planar {
    groups: Vec<Group>,
    terms: Vec<Terms>,
    sums: Vec<Sums>,
    /// Per group: the components' weights (0 past the last component).
    weights: Vec<Lanes>,
}

impl Planar {
    pub(super) fn new(k: usize) -> Self {
        let n = k.div_ceil(LANES);
        Planar {
            groups: vec![Group::default(); n],
            terms: vec![Terms::default(); n],
            sums: vec![Sums::default(); n],
            weights: vec![[0.0; LANES]; n],
        }
    }

    /// Loads the components (`m = 2`) and clears the sums.
    fn load(&mut self, comps: &[Component]) {
        for (j, g) in self.groups.iter_mut().enumerate() {
            for l in 0..LANES {
                let Some(c) = comps.get(j * LANES + l) else {
                    (g.l00[l], g.l11[l], g.d00[l], g.d11[l]) = (1.0, 1.0, 1.0, 1.0);
                    // Weight 0: the lane's `exp` is 0 and the sums skip it.
                    g.log_prior[l] = f64::NEG_INFINITY;
                    continue;
                };
                (g.mu0[l], g.mu1[l]) = (c.mu[0], c.mu[1]);
                (g.l00[l], g.l10[l], g.l11[l]) = (c.l[0], c.l[2], c.l[3]);
                (g.a00[l], g.a01[l], g.a10[l], g.a11[l]) = (c.a[0], c.a[1], c.a[2], c.a[3]);
                (g.d00[l], g.d10[l], g.d11[l]) = (c.d[0], c.d[2], c.d[3]);
                g.log_prior[l] = c.log_prior;
                g.l_log_det[l] = c.l_log_det;
                g.d_log_det[l] = c.d_log_det;
            }
        }
        self.sums.iter_mut().for_each(|s| *s = Sums::default());
        self.weights.iter_mut().for_each(|w| *w = [0.0; LANES]);
    }

    /// Hands the sums of the `k` components to the general path's gradient assembly.
    fn store(&self, k: usize, acc: &mut Accumulators) {
        for j in 0..k {
            let (s, l) = (&self.sums[j / LANES], j % LANES);
            acc.weight[j] = s.weight[l];
            acc.mean[2 * j] = s.mean0[l];
            acc.mean[2 * j + 1] = s.mean1[l];
            for e in 0..4 {
                acc.factor[4 * j + e] = s.factor[e][l];
                acc.slope[4 * j + e] = s.slope[e][l];
                acc.noise[4 * j + e] = s.noise[e][l];
            }
        }
    }

    /// The log-weights of the `k` components, in order.
    fn log_weights(&self, k: usize) -> impl Iterator<Item = f64> + Clone + '_ {
        self.terms.iter().flat_map(|t| t.log_weight).take(k)
    }
}

/// `z = L^-1 (x - mu)` for a group, and `|z|^2`.
#[inline(always)]
fn whiten(g: &Group, x: [f64; 2], t: &mut Terms) -> Lanes {
    let (mut d0, mut d1) = ([0.0; LANES], [0.0; LANES]);
    for l in 0..LANES {
        d0[l] = x[0] - g.mu0[l];
        d1[l] = x[1] - g.mu1[l];
    }
    let (z0, z1) = solve_lower(&g.l00, &g.l10, &g.l11, d0, d1);
    let mut zz = [0.0; LANES];
    for l in 0..LANES {
        zz[l] = z0[l] * z0[l] + z1[l] * z1[l];
    }
    (t.z0, t.z1) = (z0, z1);
    zz
}

/// `L^-1 d` for a group, the general path's forward substitution. One quantity at a time
/// over the lanes, so that each is one instruction in the wide build (a loop over the lanes
/// doing both rows gave scalar divisions).
#[inline(always)]
fn solve_lower(l00: &Lanes, l10: &Lanes, l11: &Lanes, d0: Lanes, d1: Lanes) -> (Lanes, Lanes) {
    let (mut z0, mut z1) = ([0.0; LANES], [0.0; LANES]);
    for l in 0..LANES {
        z0[l] = (d0[l] - NO_TERMS) / l00[l];
    }
    for l in 0..LANES {
        z1[l] = (d1[l] - l10[l] * z0[l]) / l11[l];
    }
    (z0, z1)
}

/// `L^-T z` for a group. The wide build divides the four lanes at once, whatever the caller
/// does with them: written as a loop over the lanes, each lane's two divisions were moved
/// into the caller's branch for that lane (`add`), as scalar divisions.
#[inline(always)]
fn unwhiten<const WIDE: bool>(
    l00: &Lanes,
    l10: &Lanes,
    l11: &Lanes,
    z0: &Lanes,
    z1: &Lanes,
) -> (Lanes, Lanes) {
    #[cfg(target_arch = "x86_64")]
    if WIDE {
        // SAFETY: `WIDE` is only set by the builds compiled with AVX2 and FMA, which run
        // after both were detected.
        return unsafe { unwhiten_avx2(l00, l10, l11, z0, z1) };
    }
    let (mut g0, mut g1) = ([0.0; LANES], [0.0; LANES]);
    for l in 0..LANES {
        g1[l] = (z1[l] - NO_TERMS) / l11[l];
        g0[l] = (z0[l] - l10[l] * g1[l]) / l00[l];
    }
    (g0, g1)
}

/// [`unwhiten`] in AVX2 registers: the same operations in the same order, none fused.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn unwhiten_avx2(l00: &Lanes, l10: &Lanes, l11: &Lanes, z0: &Lanes, z1: &Lanes) -> (Lanes, Lanes) {
    use std::arch::x86_64::{_mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd};
    use std::arch::x86_64::{_mm256_storeu_pd, _mm256_sub_pd};
    let (mut g0, mut g1) = ([0.0; LANES], [0.0; LANES]);
    // SAFETY: every pointer is that of a whole `[f64; 4]`.
    unsafe {
        let load = |a: &Lanes| _mm256_loadu_pd(a.as_ptr());
        let g1v = _mm256_div_pd(_mm256_sub_pd(load(z1), _mm256_set1_pd(NO_TERMS)), load(l11));
        let g0v = _mm256_div_pd(
            _mm256_sub_pd(load(z0), _mm256_mul_pd(load(l10), g1v)),
            load(l00),
        );
        _mm256_storeu_pd(g0.as_mut_ptr(), g0v);
        _mm256_storeu_pd(g1.as_mut_ptr(), g1v);
    }
    (g0, g1)
}

/// The position sums of a group with weights `r`: `r L^-T z` and `r L^-T z z^T`, for the
/// lanes whose component's weight is not 0 (`on`).
#[inline(always)]
fn add_position<const WIDE: bool>(
    g: &Group,
    t: &Terms,
    r: &Lanes,
    on: &[bool; LANES],
    s: &mut Sums,
) {
    let (g0, g1) = unwhiten::<WIDE>(&g.l00, &g.l10, &g.l11, &t.z0, &t.z1);
    for l in 0..LANES {
        let on = on[l];
        let (z0, z1) = (t.z0[l], t.z1[l]);
        add(on, &mut s.mean0[l], r[l] * g0[l]);
        add(on, &mut s.mean1[l], r[l] * g1[l]);
        add(on, &mut s.factor[0][l], r[l] * g0[l] * z0);
        add(on, &mut s.factor[1][l], r[l] * g0[l] * z1);
        add(on, &mut s.factor[2][l], r[l] * g1[l] * z0);
        add(on, &mut s.factor[3][l], r[l] * g1[l] * z1);
    }
}

impl SedsProblem {
    /// The likelihood's sums over the samples into `ws.acc`; returns the total
    /// log-likelihood.
    pub(super) fn likelihood_sums_planar(&self, ws: &mut Workspace) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            // SAFETY: checked just above.
            return unsafe { self.likelihood_sums_planar_avx2(ws) };
        }
        self.likelihood_sums_planar_body::<false>(ws)
    }

    /// [`Self::likelihood_sums_planar`] compiled with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn likelihood_sums_planar_avx2(&self, ws: &mut Workspace) -> f64 {
        self.likelihood_sums_planar_body::<true>(ws)
    }

    #[inline(always)]
    fn likelihood_sums_planar_body<const WIDE: bool>(&self, ws: &mut Workspace) -> f64 {
        let k = ws.comps.len();
        let p = &mut ws.planar;
        p.load(&ws.comps);
        let log_normaliser = 2.0 * (2.0 * std::f64::consts::PI).ln();
        let mut total = 0.0;
        for (x, v) in self.x.chunks_exact(2).zip(self.v.chunks_exact(2)) {
            let (x, v) = ([x[0], x[1]], [v[0], v[1]]);
            for (g, t) in p.groups.iter().zip(p.terms.iter_mut()) {
                let zz = whiten(g, x, t);
                let (mut e0, mut e1) = ([0.0; LANES], [0.0; LANES]);
                for l in 0..LANES {
                    e0[l] = v[0] - (g.a00[l] * x[0] + g.a01[l] * x[1]);
                    e1[l] = v[1] - (g.a10[l] * x[0] + g.a11[l] * x[1]);
                }
                let (w0, w1) = solve_lower(&g.d00, &g.d10, &g.d11, e0, e1);
                for l in 0..LANES {
                    let ww = w0[l] * w0[l] + w1[l] * w1[l];
                    t.log_weight[l] = g.log_prior[l]
                        - 0.5 * (zz[l] + ww)
                        - g.l_log_det[l]
                        - g.d_log_det[l]
                        - log_normaliser;
                }
                (t.w0, t.w1) = (w0, w1);
            }
            let max = p.log_weights(k).fold(f64::NEG_INFINITY, f64::max);
            for (t, e) in p.terms.iter().zip(&mut p.weights) {
                *e = exp_group::<WIDE>(t.log_weight.map(|l| l - max));
            }
            let lse = max + p.weights.iter().flatten().take(k).sum::<f64>().ln();
            total += lse;
            for (t, r) in p.terms.iter().zip(&mut p.weights) {
                *r = exp_group::<WIDE>(t.log_weight.map(|ell| ell - lse));
            }
            let groups = p.groups.iter().zip(&p.terms).zip(&p.weights);
            for (((g, t), r), s) in groups.zip(&mut p.sums) {
                let on = r.map(|r| r != 0.0);
                if on == [false; LANES] {
                    // Every sum of the group would stay as it is.
                    continue;
                }
                add_position::<WIDE>(g, t, r, &on, s);
                let (h0, h1) = unwhiten::<WIDE>(&g.d00, &g.d10, &g.d11, &t.w0, &t.w1);
                for l in 0..LANES {
                    let (on, r) = (on[l], r[l]);
                    let (w0, w1) = (t.w0[l], t.w1[l]);
                    add(on, &mut s.weight[l], r);
                    add(on, &mut s.slope[0][l], r * h0[l] * x[0]);
                    add(on, &mut s.slope[1][l], r * h0[l] * x[1]);
                    add(on, &mut s.slope[2][l], r * h1[l] * x[0]);
                    add(on, &mut s.slope[3][l], r * h1[l] * x[1]);
                    add(on, &mut s.noise[0][l], r * h0[l] * w0);
                    add(on, &mut s.noise[1][l], r * h0[l] * w1);
                    add(on, &mut s.noise[2][l], r * h1[l] * w0);
                    add(on, &mut s.noise[3][l], r * h1[l] * w1);
                }
            }
        }
        p.store(k, &mut ws.acc);
        total
    }

    /// The MSE's sums over the samples into `ws.acc`; returns the sum of the squared
    /// errors.
    pub(super) fn mse_sums_planar(&self, ws: &mut Workspace) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            // SAFETY: checked just above.
            return unsafe { self.mse_sums_planar_avx2(ws) };
        }
        self.mse_sums_planar_body::<false>(ws)
    }

    /// [`Self::mse_sums_planar`] compiled with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn mse_sums_planar_avx2(&self, ws: &mut Workspace) -> f64 {
        self.mse_sums_planar_body::<true>(ws)
    }

    #[inline(always)]
    fn mse_sums_planar_body<const WIDE: bool>(&self, ws: &mut Workspace) -> f64 {
        let k = ws.comps.len();
        let p = &mut ws.planar;
        p.load(&ws.comps);
        let mut loss = 0.0;
        let inv_n = 1.0 / self.n as f64;
        for (x, v) in self.x.chunks_exact(2).zip(self.v.chunks_exact(2)) {
            let x = [x[0], x[1]];
            for (g, t) in p.groups.iter().zip(p.terms.iter_mut()) {
                let zz = whiten(g, x, t);
                for l in 0..LANES {
                    t.log_weight[l] = g.log_prior[l] - 0.5 * zz[l] - g.l_log_det[l];
                    t.w0[l] = g.a00[l] * x[0] + g.a01[l] * x[1];
                    t.w1[l] = g.a10[l] * x[0] + g.a11[l] * x[1];
                }
            }
            let max = p.log_weights(k).fold(f64::NEG_INFINITY, f64::max);
            for (t, h) in p.terms.iter().zip(&mut p.weights) {
                *h = exp_group::<WIDE>(t.log_weight.map(|logw| logw - max));
            }
            let sum: f64 = p.weights.iter().flatten().take(k).sum();
            // A group's four divisions in one instruction, apart from the sums in order. The
            // lanes past the last component stay 0: `sum` is at least its largest term,
            // `exp(0) = 1` (or NaN, and then so is every result).
            for h in &mut p.weights {
                for l in 0..LANES {
                    h[l] /= sum;
                }
            }
            let (mut f0, mut f1) = (0.0, 0.0);
            for j in 0..k {
                let (t, h) = (&p.terms[j / LANES], p.weights[j / LANES][j % LANES]);
                f0 += h * t.w0[j % LANES];
                f1 += h * t.w1[j % LANES];
            }
            let (res0, res1) = (f0 - v[0], f1 - v[1]);
            loss += res0 * res0;
            loss += res1 * res1;
            let (r0, r1) = (res0 * inv_n, res1 * inv_n);
            let groups = p.groups.iter().zip(&p.terms).zip(&p.weights);
            for (((g, t), h), s) in groups.zip(&mut p.sums) {
                let on = h.map(|h| h != 0.0);
                if on == [false; LANES] {
                    continue;
                }
                let mut cw = [0.0; LANES];
                for l in 0..LANES {
                    let (on, h) = (on[l], h[l]);
                    add(on, &mut s.slope[0][l], h * r0 * x[0]);
                    add(on, &mut s.slope[1][l], h * r0 * x[1]);
                    add(on, &mut s.slope[2][l], h * r1 * x[0]);
                    add(on, &mut s.slope[3][l], h * r1 * x[1]);
                    cw[l] = h * (r0 * (t.w0[l] - f0) + r1 * (t.w1[l] - f1));
                }
                add_position::<WIDE>(g, t, &cw, &on, s);
                for l in 0..LANES {
                    add(on[l], &mut s.weight[l], cw[l]);
                }
            }
        }
        p.store(k, &mut ws.acc);
        loss
    }
}
