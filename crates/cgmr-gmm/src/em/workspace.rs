//! The buffers of a fit and the E- and M-steps that work on them.

use super::kernels::{
    center_columns, exp_shift_accumulate, log_probs_any, log_probs_fixed, moments_any,
    moments_fixed, sum,
};
use crate::kmeans::KMeans;
#[cfg(target_arch = "x86_64")]
use crate::simd::Avx2x4;
use crate::simd::{F64x4, Isa, Portable4};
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
    /// The build of the E- and M-steps that runs (identical results whichever it is).
    pub(super) isa: Isa,
}

impl Workspace {
    pub(crate) fn new(n: usize, d: usize, k: usize) -> Self {
        let isa = Isa::detect();
        let mut ws = Workspace {
            isa,
            ..Workspace::default()
        };
        ws.kmeans.isa = isa;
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
        linalg::transpose_into(data, self.d, &mut self.columns);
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
        match self.isa {
            Isa::Portable => self.e_step_body(),
            // SAFETY: `Isa::Avx2` is only chosen when the CPU has AVX2 and FMA.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.e_step_avx2() },
        }
    }

    /// [`Workspace::e_step`] compiled with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn e_step_avx2(&mut self) -> f64 {
        self.e_step_body()
    }

    #[inline(always)]
    fn e_step_body(&mut self) -> f64 {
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
            exp_shift_accumulate(&mut self.resp[c * n..(c + 1) * n], row_max, row_sum);
        }
        let mut total = 0.0;
        for ((ll, s), m) in self
            .sample_ll
            .iter_mut()
            .zip(row_sum.iter())
            .zip(row_max.iter())
        {
            *ll = m + s.ln();
            total += *ll;
        }
        // Apart from the loop that calls libm's `ln`, so that the divisions vectorise. The
        // maximum term is exp(0) = 1, so each sum is >= 1: no division by zero.
        for s in row_sum.iter_mut() {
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
        match self.isa {
            Isa::Portable => self.m_step_body::<Portable4>(data, reg_covar, reseeded),
            // SAFETY: `Isa::Avx2` is only chosen when the CPU has AVX2 and FMA.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.m_step_avx2(data, reg_covar, reseeded) },
        }
    }

    /// [`Workspace::m_step`] compiled with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn m_step_avx2(
        &mut self,
        data: &[f64],
        reg_covar: f64,
        reseeded: &mut Vec<usize>,
    ) -> Result<(), GmmError> {
        self.m_step_body::<Avx2x4>(data, reg_covar, reseeded)
    }

    #[inline(always)]
    fn m_step_body<V: F64x4>(
        &mut self,
        data: &[f64],
        reg_covar: f64,
        reseeded: &mut Vec<usize>,
    ) -> Result<(), GmmError> {
        let (n, d, k) = (self.n, self.d, self.k);
        let dd = d * d;
        self.collapsed.clear();
        let floor = MASS_FLOOR * n as f64;
        // `1 / mass`, or `None` for a component too light to re-estimate (collapsed).
        let inverse_mass = |raw_mass: f64| {
            if raw_mass < floor {
                None
            } else {
                Some(1.0 / (raw_mass + MASS_FLOOR))
            }
        };
        for c in 0..k {
            let resp = &self.resp[c * n..(c + 1) * n];
            let mean = &mut self.means[c * d..(c + 1) * d];
            let cov = &mut self.covariances[c * dd..(c + 1) * dd];
            let cols = &self.columns;
            // The fixed-dimension kernels sum the weights in their first pass.
            let raw_mass = match d {
                1 => moments_fixed::<V, 1>(cols, resp, inverse_mass, mean, cov),
                2 => moments_fixed::<V, 2>(cols, resp, inverse_mass, mean, cov),
                3 => moments_fixed::<V, 3>(cols, resp, inverse_mass, mean, cov),
                4 => moments_fixed::<V, 4>(cols, resp, inverse_mass, mean, cov),
                5 => moments_fixed::<V, 5>(cols, resp, inverse_mass, mean, cov),
                6 => moments_fixed::<V, 6>(cols, resp, inverse_mass, mean, cov),
                _ => {
                    let raw_mass = sum(resp);
                    inverse_mass(raw_mass).map(|inv_mass| {
                        moments_any(
                            cols,
                            resp,
                            inv_mass,
                            mean,
                            cov,
                            &mut self.centred,
                            &mut self.whitened,
                        );
                        raw_mass
                    })
                }
            };
            let Some(raw_mass) = raw_mass else {
                self.collapsed.push(c);
                continue;
            };
            let mass = raw_mass + MASS_FLOOR;
            for i in 0..d {
                cov[i * d + i] += reg_covar;
            }
            self.weights[c] = mass / n as f64;
            let (factor, precision) = (
                &mut self.factor,
                &mut self.precision_cholesky[c * dd..(c + 1) * dd],
            );
            let factored = match d {
                1 => linalg::cholesky_and_inverse_fixed::<1>(cov, factor, precision),
                2 => linalg::cholesky_and_inverse_fixed::<2>(cov, factor, precision),
                3 => linalg::cholesky_and_inverse_fixed::<3>(cov, factor, precision),
                4 => linalg::cholesky_and_inverse_fixed::<4>(cov, factor, precision),
                5 => linalg::cholesky_and_inverse_fixed::<5>(cov, factor, precision),
                6 => linalg::cholesky_and_inverse_fixed::<6>(cov, factor, precision),
                _ => linalg::cholesky_and_inverse(cov, d, factor, precision),
            };
            if !factored {
                self.collapsed.push(c);
                continue;
            }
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

#[cfg(test)]
mod tests {
    //! The AVX2 build of the E- and M-steps and of k-means against the portable one: equal
    //! bit for bit (they perform the same operations in the same order), on random data with
    //! zeros, ties, far-away samples and magnitudes from `1e-150` to `1e150`.

    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::EmConfig;
    use crate::em::Scaling;
    use crate::em::driver::Prepared;

    /// Both builds when this CPU has AVX2 (otherwise the portable one twice: the test then
    /// only checks determinism).
    fn isas() -> [Isa; 2] {
        [Isa::Portable, Isa::detect()]
    }

    fn workspace(isa: Isa, n: usize, d: usize, k: usize) -> Workspace {
        let mut ws = Workspace::new(n, d, k);
        ws.isa = isa;
        ws.kmeans.isa = isa;
        ws
    }

    /// Bits of every value; all NaNs alike (none is expected, but a NaN's payload is not a
    /// result).
    fn bits(values: &[f64]) -> Vec<u64> {
        values
            .iter()
            .map(|v| if v.is_nan() { u64::MAX } else { v.to_bits() })
            .collect()
    }

    /// A sample value: exact zeros, a few repeated values (ties), or a random one; times a
    /// scale from tiny to huge.
    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            1 => Just(0.0),
            1 => Just(-0.0),
            2 => prop::sample::select(vec![1.0, -1.0, 0.5, 3.0]),
            6 => -10.0..10.0f64,
        ]
    }

    fn scale() -> impl Strategy<Value = f64> {
        prop_oneof![Just(1.0), (-150i32..=150).prop_map(|e| 10f64.powi(e))]
    }

    /// `(d, k, data)`: d in 1..=8 (the fixed kernels and the general one), n in k..=70 (whole
    /// SIMD blocks and leftovers), data scaled, some samples pushed far away.
    fn case() -> impl Strategy<Value = (usize, usize, Vec<f64>)> {
        (1usize..=8, 1usize..=6, 0usize..=64, scale(), scale()).prop_flat_map(
            |(d, k, extra, s, far)| {
                let n = k + extra;
                (
                    Just(d),
                    Just(k),
                    prop::collection::vec(value(), n * d),
                    prop::collection::vec(prop::bool::weighted(0.1), n),
                )
                    .prop_map(move |(d, k, mut data, outliers)| {
                        for (row, &out) in data.chunks_exact_mut(d).zip(&outliers) {
                            for v in row.iter_mut() {
                                *v *= if out { s * far } else { s };
                            }
                        }
                        (d, k, data)
                    })
            },
        )
    }

    /// Loads `data` and parameters drawn from `seed` (some weights zero, covariances from
    /// near-singular to wide) into a workspace.
    fn with_parameters(isa: Isa, d: usize, k: usize, data: &[f64], seed: u64) -> Workspace {
        use rand::Rng;
        let n = data.len() / d;
        let mut ws = workspace(isa, n, d, k);
        ws.load_columns(data);
        let _ = ws.compute_pooled(data, 1e-6);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for c in 0..k {
            ws.weights[c] = if rng.random_bool(0.2) {
                0.0
            } else {
                rng.random_range(0.01..1.0)
            };
            let centre = rng.random_range(0..n);
            for j in 0..d {
                ws.means[c * d + j] = data[centre * d + j] + rng.random_range(-1.0..1.0);
            }
            let spread = 10f64.powi(rng.random_range(-4..=4));
            for i in 0..d {
                for j in 0..d {
                    ws.precision_cholesky[c * d * d + i * d + j] = match i.cmp(&j) {
                        std::cmp::Ordering::Less => 0.0,
                        std::cmp::Ordering::Equal => spread * rng.random_range(0.5..2.0),
                        std::cmp::Ordering::Greater => spread * rng.random_range(-1.0..1.0),
                    };
                }
            }
            ws.log_normalisers[c] = rng.random_range(-50.0..50.0);
        }
        ws
    }

    proptest! {
        #![proptest_config(cgmr_testkit::config(64))]

        #[test]
        fn e_and_m_steps_agree_bit_for_bit((d, k, data) in case(), seed in any::<u64>()) {
            let [a, b] = isas().map(|isa| with_parameters(isa, d, k, &data, seed));
            let (mut a, mut b) = (a, b);
            let (la, lb) = (a.e_step(), b.e_step());
            prop_assert_eq!(bits(&[la]), bits(&[lb]));
            prop_assert_eq!(bits(&a.resp), bits(&b.resp));
            prop_assert_eq!(bits(&a.sample_ll), bits(&b.sample_ll));
            if !la.is_finite() {
                return Ok(());
            }
            let (mut ra, mut rb) = (Vec::new(), Vec::new());
            let (ma, mb) = (a.m_step(&data, 1e-6, &mut ra), b.m_step(&data, 1e-6, &mut rb));
            prop_assert_eq!(format!("{ma:?}"), format!("{mb:?}"));
            prop_assert_eq!(ra, rb);
            for (x, y) in [
                (&a.weights, &b.weights),
                (&a.means, &b.means),
                (&a.covariances, &b.covariances),
                (&a.precision_cholesky, &b.precision_cholesky),
                (&a.log_normalisers, &b.log_normalisers),
            ] {
                prop_assert_eq!(bits(x), bits(y));
            }
        }

        #[test]
        fn kmeans_agrees_bit_for_bit((d, k, data) in case(), seed in any::<u64>()) {
            let n = data.len() / d;
            let labels = isas().map(|isa| {
                let mut ws = workspace(isa, n, d, k);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                ws.kmeans.cluster(&data, d, k, &mut rng, &mut ws.labels);
                ws.labels
            });
            prop_assert_eq!(&labels[0], &labels[1]);
        }

        #[test]
        fn fits_agree_bit_for_bit((d, k, data) in case(), seed in 0u64..4, standardise: bool) {
            let config = EmConfig::builder(k)
                .seed(seed)
                .scaling(if standardise { Scaling::PerDimension } else { Scaling::None })
                .build()
                .unwrap();
            let fits = isas().map(|isa| {
                let prepared = Prepared::new(config.scaling(), d, &data)?;
                let n = data.len() / d;
                config.fit_prepared(&prepared, &mut workspace(isa, n, d, k))
            });
            // `{:?}` prints every f64 exactly (shortest round trip, sign of zero included).
            prop_assert_eq!(format!("{:?}", fits[0]), format!("{:?}", fits[1]));
        }
    }
}
