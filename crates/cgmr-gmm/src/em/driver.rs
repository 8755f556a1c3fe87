//! The EM driver: restarts, the iteration loop and its stopping rule, on a validated data set.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::workspace::{Snapshot, Workspace};
use super::{EmConfig, FitReport, Init};
use crate::{GaussianMixture, GmmError};

impl EmConfig {
    /// Fits a mixture to `data` (`n x dim`, row-major).
    ///
    /// # Errors
    /// [`GmmError::ZeroDimension`], [`GmmError::NoSamples`], [`GmmError::LengthMismatch`]
    /// (length not a multiple of `dim`), [`GmmError::NonFinite`] (NaN or infinite sample),
    /// [`GmmError::TooFewSamples`] (`n < K`), [`GmmError::SegmentLengthsMismatch`],
    /// [`GmmError::CollapsedComponent`], [`GmmError::NumericalOverflow`].
    pub fn fit(&self, dim: usize, data: &[f64]) -> Result<(GaussianMixture, FitReport), GmmError> {
        let n = validate_data(dim, data)?;
        let mut workspace = Workspace::new(n, dim, self.n_components);
        self.fit_validated(dim, data, &mut workspace)
    }

    /// Fits on data already checked by [`validate_data`], reusing `workspace`.
    pub(crate) fn fit_validated(
        &self,
        dim: usize,
        data: &[f64],
        workspace: &mut Workspace,
    ) -> Result<(GaussianMixture, FitReport), GmmError> {
        let n = data.len() / dim;
        let k = self.n_components;
        if n < k {
            return Err(GmmError::TooFewSamples {
                samples: n,
                components: k,
            });
        }
        if let Init::TimeSegments { lengths } = &self.init {
            let total: usize = lengths.iter().sum();
            if total != n {
                return Err(GmmError::SegmentLengthsMismatch { total, samples: n });
            }
        }
        let ws = workspace;
        ws.reset(n, dim, k);
        ws.load_columns(data);
        ws.compute_pooled(data, self.reg_covar)?;

        let restarts = match self.init {
            Init::KMeans => self.n_init,
            Init::TimeSegments { .. } => 1,
        };
        let mut best: Option<(Snapshot, FitReport)> = None;
        for restart in 0..restarts {
            let report = self.run_restart(data, ws, restart)?;
            let better = best
                .as_ref()
                .is_none_or(|(_, b)| report.lower_bound > b.lower_bound);
            if better {
                best = Some((ws.snapshot(), report));
            }
        }
        let Some((snapshot, mut report)) = best else {
            // `restarts >= 1` by validation.
            return Err(GmmError::InvalidConfig {
                parameter: "n_init",
                value: 0.0,
            });
        };
        ws.restore(&snapshot);
        let mean_log_likelihood = ws.e_step();
        if !mean_log_likelihood.is_finite() {
            return Err(GmmError::NumericalOverflow {
                iteration: report.iterations,
            });
        }
        report.mean_log_likelihood = mean_log_likelihood;
        let mixture = GaussianMixture::new(
            dim,
            ws.weights.clone(),
            ws.means.clone(),
            ws.covariances.clone(),
        )?;
        Ok((mixture, report))
    }

    fn run_restart(
        &self,
        data: &[f64],
        ws: &mut Workspace,
        restart: usize,
    ) -> Result<FitReport, GmmError> {
        let n = ws.n;
        let k = ws.k;
        match &self.init {
            Init::KMeans => {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed.wrapping_add(restart as u64));
                ws.kmeans.cluster(data, ws.d, k, &mut rng, &mut ws.labels);
            }
            Init::TimeSegments { lengths } => {
                let mut start = 0;
                for &length in lengths {
                    for t in 0..length {
                        ws.labels[start + t] = t * k / length;
                    }
                    start += length;
                }
            }
        }
        ws.resp.iter_mut().for_each(|r| *r = 0.0);
        for (i, &label) in ws.labels.iter().enumerate() {
            ws.resp[label * n + i] = 1.0;
        }
        // No E-step has run yet: "worst explained" means worst under the pooled Gaussian.
        ws.sample_ll.copy_from_slice(&ws.pooled_sample_ll);
        ws.reseed_counts.iter_mut().for_each(|c| *c = 0);
        let mut reseeded = Vec::new();
        ws.m_step(data, self.reg_covar, &mut reseeded)?;

        let mut lower_bound = f64::NEG_INFINITY;
        let mut history = Vec::with_capacity(self.max_iter);
        let mut converged = false;
        let mut iterations = 0;
        for iteration in 1..=self.max_iter {
            let previous = lower_bound;
            lower_bound = ws.e_step();
            if !lower_bound.is_finite() {
                return Err(GmmError::NumericalOverflow { iteration });
            }
            ws.m_step(data, self.reg_covar, &mut reseeded)?;
            history.push(lower_bound);
            iterations = iteration;
            if (lower_bound - previous).abs() < self.tol {
                converged = true;
                break;
            }
        }
        Ok(FitReport {
            iterations,
            converged,
            mean_log_likelihood: lower_bound,
            lower_bound,
            lower_bound_history: history,
            best_init: restart,
            reseeded,
        })
    }
}

/// Checks `data` (`n x dim` row-major) once and returns `n`.
pub(crate) fn validate_data(dim: usize, data: &[f64]) -> Result<usize, GmmError> {
    if dim == 0 {
        return Err(GmmError::ZeroDimension);
    }
    if data.is_empty() {
        return Err(GmmError::NoSamples);
    }
    if data.len() % dim != 0 {
        return Err(GmmError::LengthMismatch {
            what: "data (a multiple of the dimension)",
            expected: (data.len() / dim).max(1) * dim,
            actual: data.len(),
        });
    }
    if let Some(index) = data.iter().position(|v| !v.is_finite()) {
        return Err(GmmError::NonFinite {
            what: "data",
            index,
        });
    }
    Ok(data.len() / dim)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two well separated 1-D clusters, deterministic.
    fn two_clusters() -> Vec<f64> {
        (0..40)
            .map(|i| {
                let jitter = ((i * 7919) % 13) as f64 / 13.0 - 0.5;
                if i % 2 == 0 { jitter } else { 20.0 + jitter }
            })
            .collect()
    }

    #[test]
    fn time_segments_split_each_demonstration() {
        let data = two_clusters();
        let config = EmConfig::builder(2)
            .init(Init::TimeSegments {
                lengths: vec![20, 20],
            })
            .build()
            .unwrap();
        let mut ws = Workspace::new(40, 1, 2);
        ws.compute_pooled(&data, 1e-6).unwrap();
        config.run_restart(&data, &mut ws, 0).unwrap();
        assert_eq!(&ws.labels[..20], &[[0; 10], [1; 10]].concat()[..]);
        assert_eq!(&ws.labels[20..], &[[0; 10], [1; 10]].concat()[..]);
        let bad = config.fit(1, &data[..38]);
        assert!(matches!(
            bad,
            Err(GmmError::SegmentLengthsMismatch {
                total: 40,
                samples: 38
            })
        ));
    }

    #[test]
    fn fit_finds_both_clusters() {
        let data = two_clusters();
        let (model, report) = EmConfig::builder(2).build().unwrap().fit(1, &data).unwrap();
        let mut means = model.means().to_vec();
        means.sort_by(f64::total_cmp);
        assert!(
            means[0].abs() < 0.2 && (means[1] - 20.0).abs() < 0.2,
            "{means:?}"
        );
        assert!(report.converged);
        assert!(report.reseeded.is_empty());
        let ll = model.mean_log_likelihood(&data).unwrap();
        assert!((ll - report.mean_log_likelihood).abs() <= 1e-9 * ll.abs());
    }

    #[test]
    fn empty_component_is_reseeded_not_nan() {
        // Identical samples: k-means leaves components empty; reg_covar keeps them usable.
        let data = vec![1.5; 12];
        let (model, report) = EmConfig::builder(3).build().unwrap().fit(2, &data).unwrap();
        assert!(!report.reseeded.is_empty());
        assert!(report.mean_log_likelihood.is_finite());
        assert!(model.means().iter().all(|m| (m - 1.5).abs() < 1e-12));
    }

    #[test]
    fn identical_samples_without_regularisation_fail_clearly() {
        let data = vec![1.5; 12];
        let err = EmConfig::builder(2)
            .reg_covar(0.0)
            .build()
            .unwrap()
            .fit(2, &data)
            .unwrap_err();
        assert!(
            matches!(err, GmmError::CollapsedComponent { .. }),
            "{err:?}"
        );
    }

    #[test]
    fn overflowing_scale_is_reported() {
        let data = [1e300, -1e300, 1e300, -1e300];
        let err = EmConfig::builder(1)
            .build()
            .unwrap()
            .fit(1, &data)
            .unwrap_err();
        assert!(matches!(err, GmmError::NumericalOverflow { .. }), "{err:?}");
    }
}
