//! The EM driver: restarts, the iteration loop and its stopping rule, on a validated data set.

use std::borrow::Cow;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::config::segment_total;
use super::standardise::{Scaling, Standardisation};
use super::workspace::{Snapshot, Workspace};
use super::{EmConfig, FitReport, Init};
use crate::mixture::{check_components, check_dim};
use crate::{GaussianMixture, GmmError};

/// The data as EM sees it: as given, or standardised (then with the map back).
pub(crate) struct Prepared<'a> {
    dim: usize,
    data: Cow<'a, [f64]>,
    standardisation: Option<Standardisation>,
}

impl<'a> Prepared<'a> {
    /// Prepares data already checked by [`validate_data`].
    ///
    /// # Errors
    /// Those of [`Standardisation::for_scaling`].
    pub(crate) fn new(scaling: &Scaling, dim: usize, data: &'a [f64]) -> Result<Self, GmmError> {
        let Some(standardisation) = Standardisation::for_scaling(scaling, dim, data)? else {
            return Ok(Prepared {
                dim,
                data: Cow::Borrowed(data),
                standardisation: None,
            });
        };
        Ok(Prepared {
            dim,
            data: Cow::Owned(standardisation.apply(data)),
            standardisation: Some(standardisation),
        })
    }

    /// Number of samples.
    pub(crate) fn n(&self) -> usize {
        self.data.len() / self.dim
    }

    /// A mixture fitted on the prepared data, and its report, in the data's own units: the
    /// mixture mapped back, its log-likelihoods shifted by the map's log-Jacobian.
    fn restore(
        &self,
        mixture: GaussianMixture,
        mut report: FitReport,
    ) -> Result<(GaussianMixture, FitReport), GmmError> {
        let Some(standardisation) = &self.standardisation else {
            return Ok((mixture, report));
        };
        let mixture = standardisation.restore(&mixture, report.iterations)?;
        let shift = standardisation.log_jacobian();
        report.mean_log_likelihood -= shift;
        report.lower_bound -= shift;
        report
            .lower_bound_history
            .iter_mut()
            .for_each(|v| *v -= shift);
        Ok((mixture, report))
    }
}

/// `K` against the number of samples, then against zero and [`MAX_COMPONENTS`](crate::MAX_COMPONENTS):
/// before anything sized by `K` exists.
pub(crate) fn check_components_for(samples: usize, components: usize) -> Result<(), GmmError> {
    if samples < components {
        return Err(GmmError::TooFewSamples {
            samples,
            components,
        });
    }
    check_components(components)
}

impl EmConfig {
    /// Fits a mixture to `data` (`n x dim`, row-major).
    ///
    /// `K` is checked against `n` and [`MAX_COMPONENTS`](crate::MAX_COMPONENTS) before
    /// anything sized by `K` is allocated.
    ///
    /// # Errors
    /// [`GmmError::ZeroDimension`], [`GmmError::TooManyDimensions`], [`GmmError::NoSamples`],
    /// [`GmmError::LengthMismatch`] (length not a multiple of `dim`), [`GmmError::NonFinite`]
    /// (NaN or infinite sample), [`GmmError::TooFewSamples`] (`n < K`),
    /// [`GmmError::TooManyComponents`], [`GmmError::SegmentLengthsMismatch`],
    /// [`GmmError::InvalidScaling`], [`GmmError::ZeroVariance`] (standardising a constant
    /// dimension or group),
    /// [`GmmError::CollapsedComponent`], [`GmmError::NumericalOverflow`].
    pub fn fit(&self, dim: usize, data: &[f64]) -> Result<(GaussianMixture, FitReport), GmmError> {
        let n = validate_data(dim, data)?;
        check_components_for(n, self.n_components)?;
        let prepared = Prepared::new(&self.scaling, dim, data)?;
        let mut workspace = Workspace::new(n, dim, self.n_components);
        self.fit_prepared(&prepared, &mut workspace)
    }

    /// Fits on prepared data, reusing `workspace`.
    pub(crate) fn fit_prepared(
        &self,
        prepared: &Prepared<'_>,
        workspace: &mut Workspace,
    ) -> Result<(GaussianMixture, FitReport), GmmError> {
        let (dim, data, n) = (prepared.dim, &prepared.data[..], prepared.n());
        let k = self.n_components;
        check_components_for(n, k)?;
        if let Init::TimeSegments { lengths } = &self.init {
            let total = segment_total(lengths)?;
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
        prepared.restore(mixture, report)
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
                        // In u128: `t * k` may exceed usize for very long demonstrations.
                        ws.labels[start + t] = (t as u128 * k as u128 / length as u128) as usize;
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
        // `max_iter` is the user's: reserve a bounded amount, grow with the iterations run.
        let mut history = Vec::with_capacity(self.max_iter.min(1024));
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
    check_dim(dim)?;
    if data.is_empty() {
        return Err(GmmError::NoSamples);
    }
    if !data.len().is_multiple_of(dim) {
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
        // The report is computed before the map back and the weights' normalisation; their
        // rounding, amplified by covariances of condition ~1, is far below 1e-9 of |ll| + 1.
        assert!((ll - report.mean_log_likelihood).abs() <= 1e-9 * (ll.abs() + 1.0));
    }

    #[test]
    fn empty_component_is_reseeded_not_nan() {
        // Identical samples: k-means leaves components empty; reg_covar keeps them usable.
        let data = vec![1.5; 12];
        let config = EmConfig::builder(3).scaling(Scaling::None).build().unwrap();
        let (model, report) = config.fit(2, &data).unwrap();
        assert!(!report.reseeded.is_empty());
        assert!(report.mean_log_likelihood.is_finite());
        // A weighted mean of six copies of 1.5: the sums' rounding, 6 eps relative each.
        let tol = 16.0 * 6.0 * f64::EPSILON * 1.5;
        assert!(model.means().iter().all(|m| (m - 1.5).abs() <= tol));
    }

    #[test]
    fn constant_dimensions_cannot_be_standardised() {
        let data = [1.0, 1.5, 2.0, 1.5, 3.0, 1.5];
        let err = EmConfig::builder(1).build().unwrap().fit(2, &data);
        assert!(matches!(err, Err(GmmError::ZeroVariance { dimension: 1 })));
    }

    #[test]
    fn identical_samples_without_regularisation_fail_clearly() {
        let data = vec![1.5; 12];
        let err = EmConfig::builder(2)
            .reg_covar(0.0)
            .scaling(Scaling::None)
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
