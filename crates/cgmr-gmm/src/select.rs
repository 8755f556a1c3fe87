//! Choosing the number of components by BIC or AIC, as scikit-learn scores them.
//!
//! For a model with `p` free parameters (`K d(d+1)/2 + K d + K - 1`, see
//! [`GaussianMixture::n_parameters`]) and mean log-likelihood per sample `l` on `n` samples:
//! `BIC = -2 n l + p ln n` and `AIC = -2 n l + 2 p`; lower is better, and ties go to the
//! smaller `K`.
//!
//! Every `K` of the range must be fittable: a range reaching past the number of samples is
//! rejected before any fit ([`GmmError::TooFewSamples`]) rather than silently shortened, so
//! the scores always cover exactly the range asked for.

use std::ops::RangeInclusive;

use crate::em::{Workspace, validate_data};
use crate::{EmConfig, FitReport, GaussianMixture, GmmError};

/// The score that picks the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Criterion {
    /// Bayesian information criterion, `-2 n l + p ln n`.
    #[default]
    Bic,
    /// Akaike information criterion, `-2 n l + 2 p`.
    Aic,
}

/// The scores of one component count.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct ComponentScore {
    /// Number of components `K`.
    pub n_components: usize,
    /// Number of free parameters `p`.
    pub n_parameters: usize,
    /// Mean log-likelihood per sample of the fitted model.
    pub mean_log_likelihood: f64,
    /// Bayesian information criterion.
    pub bic: f64,
    /// Akaike information criterion.
    pub aic: f64,
    /// EM iterations of the best restart.
    pub iterations: usize,
    /// Whether the best restart converged within `max_iter`.
    pub converged: bool,
}

impl ComponentScore {
    /// The value of `criterion`.
    pub fn score(&self, criterion: Criterion) -> f64 {
        match criterion {
            Criterion::Bic => self.bic,
            Criterion::Aic => self.aic,
        }
    }
}

/// The outcome of a sweep over component counts.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct ModelSelection {
    /// The criterion that chose the model.
    pub criterion: Criterion,
    /// One entry per `K` of the range, in increasing `K`.
    pub scores: Vec<ComponentScore>,
    /// The chosen `K`.
    pub best_n_components: usize,
    /// The scores of the chosen `K` (a copy of its entry in `scores`).
    pub best_score: ComponentScore,
    /// The chosen model.
    pub best_model: GaussianMixture,
    /// The chosen model's fit report.
    pub best_report: FitReport,
}

/// Fits one mixture per `K` in `ks` with the settings of `template` (its own `K` is
/// ignored) on `data` (`n x dim`, row-major) and keeps the one with the lowest `criterion`.
///
/// Data are validated once and the EM buffers are shared by all fits.
///
/// # Errors
/// [`GmmError::EmptyRange`]; [`GmmError::NoComponents`] if the range starts at 0; the data
/// errors of [`EmConfig::fit`]; [`GmmError::TooFewSamples`] if the range's end exceeds the
/// number of samples; [`GmmError::SegmentTooShort`] if a time segmentation is too short for
/// the largest `K`; [`GmmError::SelectionFailed`] wrapping the error of a fit that failed.
pub fn select_components(
    ks: RangeInclusive<usize>,
    template: &EmConfig,
    dim: usize,
    data: &[f64],
    criterion: Criterion,
) -> Result<ModelSelection, GmmError> {
    let (start, end) = (*ks.start(), *ks.end());
    if ks.is_empty() {
        return Err(GmmError::EmptyRange { start, end });
    }
    if start == 0 {
        return Err(GmmError::NoComponents);
    }
    let n = validate_data(dim, data)?;
    if end > n {
        return Err(GmmError::TooFewSamples {
            samples: n,
            components: end,
        });
    }
    let configs = ks
        .map(|k| template.builder_with_components(k).build())
        .collect::<Result<Vec<_>, _>>()?;

    let ln_n = (n as f64).ln();
    let mut workspace = Workspace::new(n, dim, end);
    let mut scores = Vec::with_capacity(configs.len());
    let mut best: Option<(ComponentScore, GaussianMixture, FitReport)> = None;
    for config in &configs {
        let k = config.n_components();
        let (model, report) =
            config
                .fit_validated(dim, data, &mut workspace)
                .map_err(|source| GmmError::SelectionFailed {
                    n_components: k,
                    source: Box::new(source),
                })?;
        let p = model.n_parameters() as f64;
        let fit_term = -2.0 * n as f64 * report.mean_log_likelihood;
        let score = ComponentScore {
            n_components: k,
            n_parameters: model.n_parameters(),
            mean_log_likelihood: report.mean_log_likelihood,
            bic: fit_term + p * ln_n,
            aic: fit_term + 2.0 * p,
            iterations: report.iterations,
            converged: report.converged,
        };
        if best
            .as_ref()
            .is_none_or(|(b, _, _)| score.score(criterion) < b.score(criterion))
        {
            best = Some((score.clone(), model, report));
        }
        scores.push(score);
    }
    let Some((best_score, best_model, best_report)) = best else {
        return Err(GmmError::EmptyRange { start, end });
    };
    Ok(ModelSelection {
        criterion,
        best_n_components: best_model.n_components(),
        best_score,
        scores,
        best_model,
        best_report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn three_clusters() -> Vec<f64> {
        (0..90)
            .flat_map(|i| {
                let centre = [[0.0, 0.0], [30.0, 0.0], [0.0, 30.0]][i % 3];
                let a = ((i * 7919) % 17) as f64 / 17.0 - 0.5;
                let b = ((i * 104_729) % 19) as f64 / 19.0 - 0.5;
                [centre[0] + a, centre[1] + b]
            })
            .collect()
    }

    #[test]
    fn bic_and_aic_follow_their_formulas() {
        let data = three_clusters();
        let template = EmConfig::builder(1).build().unwrap();
        let sel = select_components(1..=4, &template, 2, &data, Criterion::Bic).unwrap();
        assert_eq!(sel.scores.len(), 4);
        for s in &sel.scores {
            let k = s.n_components;
            assert_eq!(s.n_parameters, k * 3 + k * 2 + k - 1);
            let fit = -2.0 * 90.0 * s.mean_log_likelihood;
            let bic = fit + s.n_parameters as f64 * 90f64.ln();
            let aic = fit + 2.0 * s.n_parameters as f64;
            assert!((s.bic - bic).abs() <= 1e-12 * bic.abs());
            assert!((s.aic - aic).abs() <= 1e-12 * aic.abs());
        }
        assert_eq!(sel.best_n_components, 3);
        assert_eq!(sel.best_score.n_components, 3);
        assert_eq!(sel.best_model.n_components(), 3);
    }

    #[test]
    fn bad_ranges_are_rejected() {
        let data = three_clusters();
        let template = EmConfig::builder(1).build().unwrap();
        #[allow(clippy::reversed_empty_ranges)]
        let empty = 3..=2;
        assert!(matches!(
            select_components(empty, &template, 2, &data, Criterion::Bic),
            Err(GmmError::EmptyRange { start: 3, end: 2 })
        ));
        assert!(matches!(
            select_components(0..=2, &template, 2, &data, Criterion::Aic),
            Err(GmmError::NoComponents)
        ));
        assert!(matches!(
            select_components(1..=91, &template, 2, &data, Criterion::Bic),
            Err(GmmError::TooFewSamples {
                samples: 90,
                components: 91
            })
        ));
    }

    #[test]
    fn failed_fit_names_its_component_count() {
        let data = vec![2.0; 20];
        let template = EmConfig::builder(1).reg_covar(0.0).build().unwrap();
        let err = select_components(1..=2, &template, 2, &data, Criterion::Bic).unwrap_err();
        assert!(
            matches!(
                err,
                GmmError::SelectionFailed {
                    n_components: 1,
                    ..
                }
            ),
            "{err:?}"
        );
    }
}
