//! The buffers of a fit and the E- and M-steps that work on them.

use super::kernels::{
    center_columns, exp_non_positive, log_probs_any, log_probs_fixed, moments_any, moments_fixed,
    sum,
};
use crate::kmeans::KMeans;
use crate::{GmmError, linalg};

/// How many times one component may be re-seeded within one restart before the fit gives up.
pub const MAX_RESEEDS_PER_COMPONENT: usize = 8;

/// Responsibility mass added to every component in the M-step, as scikit-learn does, so that
/// an empty component never divides by zero.
const MASS_FLOOR: f64 = 10.0 * f64::EPSILON;

/// Parameters of one restart, kept while later restarts run.
pub(super) struct Snapshot {
    pub(super) weights: Vec<f64>,
    pub(super) means: Vec<f64>,
    pub(super) covariances: Vec<f64>,
    pub(super) precision_cholesky: Vec<f64>,
    pub(super) log_normalisers: Vec<f64>,
}

/// All buffers of a fit, sized for `n` samples, dimension `d` and `k` components. Reusable
/// for fits with other `k` (model selection) without reallocating once grown.
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    pub(super) n: usize,
    pub(super) d: usize,
    pub(super) k: usize,
    pub(super) weights: Vec<f64>,
    pub(super) means: Vec<f64>,
    pub(super) covariances: Vec<f64>,
    /// `L^-1` for `Sigma = L L^T`, lower-triangular, `k x d x d`.
    pub(super) precision_cholesky: Vec<f64>,
    /// `-(d ln 2pi + ln det Sigma) / 2`.
    pub(super) log_normalisers: Vec<f64>,
    /// Component-major `k x n`: log-probabilities during the E-step, then responsibilities.
    pub(super) resp: Vec<f64>,
    /// The data transposed, `d x n`: one contiguous column per coordinate.
    pub(super) columns: Vec<f64>,
    /// Columns minus the current component's mean, `d x n`.
    pub(super) centred: Vec<f64>,
    /// Per-sample scratch rows (`n` each).
    pub(super) quad: Vec<f64>,
    pub(super) whitened: Vec<f64>,
    pub(super) row_max: Vec<f64>,
    pub(super) row_sum: Vec<f64>,
    /// `ln p(x_i)` from the last E-step.
    pub(super) sample_ll: Vec<f64>,
    pub(super) labels: Vec<usize>,
    pub(super) kmeans: KMeans,
    pub(super) factor: Vec<f64>,
    pub(super) collapsed: Vec<usize>,
    pub(super) reseed_used: Vec<usize>,
    pub(super) reseed_counts: Vec<usize>,
    /// Covariance of all the data plus `reg_covar`, its `L^-1` and log-normaliser; `None` if
    /// not positive definite.
    pub(super) pooled: Option<(Vec<f64>, Vec<f64>, f64)>,
    pub(super) pooled_sample_ll: Vec<f64>,
}

impl Workspace {
    pub(crate) fn new(n: usize, d: usize, k: usize) -> Self {
        let mut ws = Workspace::default();
        ws.reset(n, d, k);
        ws
    }

    pub(super) fn reset(&mut self, n: usize, d: usize, k: usize) {
        self.n = n;
        self.d = d;
        self.k = k;
        self.weights.resize(k, 0.0);
        self.means.resize(k * d, 0.0);
        self.covariances.resize(k * d * d, 0.0);
        self.precision_cholesky.resize(k * d * d, 0.0);
        self.log_normalisers.resize(k, 0.0);
        self.resp.resize(k * n, 0.0);
        self.sample_ll.resize(n, 0.0);
        self.labels.resize(n, 0);
        self.factor.resize(d * d, 0.0);
        self.reseed_counts.resize(k, 0);
        self.columns.resize(d * n, 0.0);
        self.centred.resize(d * n, 0.0);
        for v in [
            &mut self.quad,
            &mut self.whitened,
            &mut self.row_max,
            &mut self.row_sum,
        ] {
            v.resize(n, 0.0);
        }
    }

    /// Copies the row-major `data` into `columns`.
    pub(super) fn load_columns(&mut self, data: &[f64]) {
        let (n, d) = (self.n, self.d);
        for (i, x) in data.chunks_exact(d).enumerate() {
            for (j, v) in x.iter().enumerate() {
                self.columns[j * n + i] = *v;
            }
        }
    }

    pub(super) fn compute_pooled(&mut self, data: &[f64], reg_covar: f64) -> Result<(), GmmError> {
        let (n, d) = (self.n, self.d);
        let mut mean = vec![0.0; d];
        for x in data.chunks_exact(d) {
            mean.iter_mut().zip(x).for_each(|(m, v)| *m += v);
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut cov = vec![0.0; d * d];
        for x in data.chunks_exact(d) {
            for i in 0..d {
                let di = x[i] - mean[i];
                for j in 0..=i {
                    cov[i * d + j] += di * (x[j] - mean[j]);
                }
            }
        }
        for i in 0..d {
            for j in 0..=i {
                let v = cov[i * d + j] / n as f64 + if i == j { reg_covar } else { 0.0 };
                cov[i * d + j] = v;
                cov[j * d + i] = v;
            }
        }
        if cov.iter().any(|v| !v.is_finite()) {
            return Err(GmmError::NumericalOverflow { iteration: 0 });
        }
        self.pooled_sample_ll.resize(n, 0.0);
        self.pooled = if linalg::cholesky(&cov, d, &mut self.factor) {
            let mut inverse = vec![0.0; d * d];
            linalg::invert_lower(&self.factor, d, &mut inverse);
            let log_norm = log_normaliser(&self.factor, d);
            for (ll, x) in self.pooled_sample_ll.iter_mut().zip(data.chunks_exact(d)) {
                *ll = log_norm - 0.5 * linalg::whitened_norm_sq(&inverse, &mean, x, d);
            }
            Some((cov, inverse, log_norm))
        } else {
            self.pooled_sample_ll.iter_mut().for_each(|v| *v = 0.0);
            None
        };
        Ok(())
    }

    /// E-step: responsibilities into `resp`, `ln p(x_i)` into `sample_ll`; returns the mean
    /// log-likelihood per sample (non-finite only if the data's scale overflows).
    ///
    /// Works on the column copy of the data, one component at a time, so that every inner
    /// loop is an elementwise map over the samples that the compiler vectorises; the
    /// cross-component log-sum-exp is vectorised the same way.
    pub(super) fn e_step(&mut self) -> f64 {
        let (n, d, k) = (self.n, self.d, self.k);
        let dd = d * d;
        for c in 0..k {
            let offset = self.weights[c].ln() + self.log_normalisers[c];
            let precision = &self.precision_cholesky[c * dd..(c + 1) * dd];
            let mean = &self.means[c * d..(c + 1) * d];
            let out = &mut self.resp[c * n..(c + 1) * n];
            match d {
                1 => log_probs_fixed::<1>(&self.columns, precision, mean, offset, out),
                2 => log_probs_fixed::<2>(&self.columns, precision, mean, offset, out),
                3 => log_probs_fixed::<3>(&self.columns, precision, mean, offset, out),
                4 => log_probs_fixed::<4>(&self.columns, precision, mean, offset, out),
                5 => log_probs_fixed::<5>(&self.columns, precision, mean, offset, out),
                6 => log_probs_fixed::<6>(&self.columns, precision, mean, offset, out),
                _ => {
                    center_columns(&self.columns, mean, n, &mut self.centred);
                    log_probs_any(
                        &self.centred,
                        precision,
                        d,
                        offset,
                        &mut self.quad,
                        &mut self.whitened,
                        out,
                    );
                }
            }
        }

        let row_max = &mut self.row_max[..n];
        row_max.copy_from_slice(&self.resp[..n]);
        for c in 1..k {
            for (m, &v) in row_max.iter_mut().zip(&self.resp[c * n..(c + 1) * n]) {
                if v > *m {
                    *m = v;
                }
            }
        }
        if row_max.iter().any(|m| !m.is_finite()) {
            // Every component's quadratic form overflowed for some sample.
            return f64::NEG_INFINITY;
        }
        let row_sum = &mut self.row_sum[..n];
        row_sum.fill(0.0);
        for c in 0..k {
            let values = &mut self.resp[c * n..(c + 1) * n];
            for ((v, s), m) in values
                .iter_mut()
                .zip(row_sum.iter_mut())
                .zip(row_max.iter())
            {
                let e = exp_non_positive(*v - m);
                *v = e;
                *s += e;
            }
        }
        let mut total = 0.0;
        for ((ll, s), m) in self
            .sample_ll
            .iter_mut()
            .zip(row_sum.iter_mut())
            .zip(row_max.iter())
        {
            // The maximum term is exp(0) = 1, so the sum is >= 1: no division by zero.
            *ll = m + s.ln();
            total += *ll;
            *s = 1.0 / *s;
        }
        for c in 0..k {
            for (v, inv) in self.resp[c * n..(c + 1) * n].iter_mut().zip(row_sum.iter()) {
                *v *= inv;
            }
        }
        total / n as f64
    }

    /// M-step from the responsibilities in `resp`; collapsed components are re-seeded.
    pub(super) fn m_step(
        &mut self,
        data: &[f64],
        reg_covar: f64,
        reseeded: &mut Vec<usize>,
    ) -> Result<(), GmmError> {
        let (n, d, k) = (self.n, self.d, self.k);
        let dd = d * d;
        self.collapsed.clear();
        for c in 0..k {
            let resp = &self.resp[c * n..(c + 1) * n];
            let raw_mass = sum(resp);
            if raw_mass < MASS_FLOOR * n as f64 {
                self.collapsed.push(c);
                continue;
            }
            let mass = raw_mass + MASS_FLOOR;
            let inv_mass = 1.0 / mass;
            let mean = &mut self.means[c * d..(c + 1) * d];
            let cov = &mut self.covariances[c * dd..(c + 1) * dd];
            let cols = &self.columns;
            match d {
                1 => moments_fixed::<1>(cols, resp, inv_mass, mean, cov),
                2 => moments_fixed::<2>(cols, resp, inv_mass, mean, cov),
                3 => moments_fixed::<3>(cols, resp, inv_mass, mean, cov),
                4 => moments_fixed::<4>(cols, resp, inv_mass, mean, cov),
                5 => moments_fixed::<5>(cols, resp, inv_mass, mean, cov),
                6 => moments_fixed::<6>(cols, resp, inv_mass, mean, cov),
                _ => moments_any(
                    cols,
                    resp,
                    inv_mass,
                    mean,
                    cov,
                    &mut self.centred,
                    &mut self.whitened,
                ),
            }
            for i in 0..d {
                cov[i * d + i] += reg_covar;
            }
            self.weights[c] = mass / n as f64;
            if !linalg::cholesky(cov, d, &mut self.factor) {
                self.collapsed.push(c);
                continue;
            }
            linalg::invert_lower(
                &self.factor,
                d,
                &mut self.precision_cholesky[c * dd..(c + 1) * dd],
            );
            self.log_normalisers[c] = log_normaliser(&self.factor, d);
        }
        if self.collapsed.is_empty() {
            return Ok(());
        }
        self.reseed_used.clear();
        for idx in 0..self.collapsed.len() {
            let c = self.collapsed[idx];
            self.reseed_counts[c] += 1;
            let Some((pooled_cov, pooled_inverse, pooled_log_norm)) = &self.pooled else {
                return Err(GmmError::CollapsedComponent { component: c });
            };
            if self.reseed_counts[c] > MAX_RESEEDS_PER_COMPONENT {
                return Err(GmmError::CollapsedComponent { component: c });
            }
            let mut worst: Option<(usize, f64)> = None;
            for (i, &ll) in self.sample_ll.iter().enumerate() {
                if worst.is_none_or(|(_, w)| ll < w) && !self.reseed_used.contains(&i) {
                    worst = Some((i, ll));
                }
            }
            // More collapsed components than samples is impossible (`k <= n`).
            let Some((i, _)) = worst else {
                return Err(GmmError::CollapsedComponent { component: c });
            };
            self.reseed_used.push(i);
            self.means[c * d..(c + 1) * d].copy_from_slice(&data[i * d..(i + 1) * d]);
            self.covariances[c * dd..(c + 1) * dd].copy_from_slice(pooled_cov);
            self.precision_cholesky[c * dd..(c + 1) * dd].copy_from_slice(pooled_inverse);
            self.log_normalisers[c] = *pooled_log_norm;
            self.weights[c] = 1.0 / n as f64;
            reseeded.push(c);
        }
        let sum: f64 = self.weights.iter().sum();
        self.weights.iter_mut().for_each(|w| *w /= sum);
        Ok(())
    }

    pub(super) fn snapshot(&self) -> Snapshot {
        Snapshot {
            weights: self.weights.clone(),
            means: self.means.clone(),
            covariances: self.covariances.clone(),
            precision_cholesky: self.precision_cholesky.clone(),
            log_normalisers: self.log_normalisers.clone(),
        }
    }

    pub(super) fn restore(&mut self, s: &Snapshot) {
        self.weights.copy_from_slice(&s.weights);
        self.means.copy_from_slice(&s.means);
        self.covariances.copy_from_slice(&s.covariances);
        self.precision_cholesky
            .copy_from_slice(&s.precision_cholesky);
        self.log_normalisers.copy_from_slice(&s.log_normalisers);
    }
}

/// `-(d ln 2pi + ln det Sigma) / 2` from the Cholesky factor of `Sigma`.
fn log_normaliser(factor: &[f64], d: usize) -> f64 {
    let log_two_pi = (2.0 * std::f64::consts::PI).ln();
    -0.5 * (d as f64 * log_two_pi + linalg::log_det_from_cholesky(factor, d))
}
