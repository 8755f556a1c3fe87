//! Choosing the number of components by BIC or AIC, as scikit-learn scores them.
//!
//! For a model with `p` free parameters (`K d(d+1)/2 + K d + K - 1`, see
//! [`GaussianMixture::n_parameters`]) and mean log-likelihood per sample `l` on `n` samples:
//! `BIC = -2 n l + p ln n` and `AIC = -2 n l + 2 p`; lower is better, and ties go to the
//! smaller `K`.
//!
//! Every `K` of the range must be fittable: a range reaching past the number of samples is
//! rejected before any fit ([`GmmError::TooFewSamples`]) rather than silently shortened, so
//! the scores cover exactly the range asked for, unless the sweep was told to stop early
//! ([`SelectionConfigBuilder::patience`]; [`ModelSelection::stopped_early`] says
//! so). [`ModelSelection::best_at_upper_bound`] says when the chosen `K` is the largest of
//! the range, where a wider range might score better still.

use std::ops::RangeInclusive;

use crate::em::{Prepared, Workspace, check_components_for, validate_data};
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
    /// The range of `K` asked for.
    pub range: RangeInclusive<usize>,
    /// One entry per `K` fitted, in increasing `K`: the whole range, or a prefix of it if
    /// the sweep stopped early.
    pub scores: Vec<ComponentScore>,
    /// Whether the sweep stopped before the end of the range because the criterion kept
    /// rising ([`SelectionConfigBuilder::patience`]).
    pub stopped_early: bool,
    /// The chosen `K`.
    pub best_n_components: usize,
    /// The scores of the chosen `K` (a copy of its entry in `scores`).
    pub best_score: ComponentScore,
    /// The chosen model.
    pub best_model: GaussianMixture,
    /// The chosen model's fit report.
    pub best_report: FitReport,
}

impl ModelSelection {
    /// Whether the chosen `K` is the largest of the range: the criterion might still fall
    /// beyond it, so the range is worth widening.
    pub fn best_at_upper_bound(&self) -> bool {
        self.best_n_components == *self.range.end()
    }
}

/// Settings of a sweep over component counts; build one with [`SelectionConfig::builder`].
///
/// Default: `K = 1..=15` (the range of the C-GMR paper's protocol), BIC, every `K` of the
/// range fitted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SelectionConfig {
    components: RangeInclusive<usize>,
    criterion: Criterion,
    patience: Option<usize>,
    parallel: bool,
}

impl Default for SelectionConfig {
    fn default() -> Self {
        SelectionConfig {
            components: 1..=15,
            criterion: Criterion::Bic,
            patience: None,
            parallel: false,
        }
    }
}

/// Builder of a [`SelectionConfig`]; nothing is checked until [`SelectionConfigBuilder::build`].
#[derive(Clone, Debug)]
#[must_use]
pub struct SelectionConfigBuilder {
    config: SelectionConfig,
}

impl SelectionConfigBuilder {
    /// The component counts to try.
    pub fn components(mut self, components: RangeInclusive<usize>) -> Self {
        self.config.components = components;
        self
    }

    /// The criterion that picks the model.
    pub fn criterion(mut self, criterion: Criterion) -> Self {
        self.config.criterion = criterion;
        self
    }

    /// Early stopping: end the sweep once this many consecutive `K` past the best so far
    /// (`>= 1`) have not improved on it; `None` (the default) fits the whole range. A
    /// criterion that has not improved for a few `K` rarely improves again, and the largest
    /// `K` are the slowest fits. (Counting fits since the best, rather than consecutive
    /// rises, also stops a criterion that zigzags above its minimum.)
    pub fn patience(mut self, patience: Option<usize>) -> Self {
        self.config.patience = patience;
        self
    }

    /// Fit the component counts in parallel on rayon's global thread pool (off by default;
    /// needs the `parallel` feature, on by default, and runs serially without it). The
    /// result is the serial sweep's bit for bit whatever the number of threads: each fit
    /// depends only on its `K`, and the scores are taken in increasing `K`. Progress
    /// callbacks then come in increasing `K` too, but in bursts. With
    /// [`patience`](Self::patience), up to one fit per thread beyond the serial sweep's
    /// stopping point is computed and discarded.
    pub fn parallel(mut self, parallel: bool) -> Self {
        self.config.parallel = parallel;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`GmmError::EmptyRange`]; [`GmmError::NoComponents`] if the range starts at 0;
    /// [`GmmError::InvalidConfig`] for `patience(Some(0))`.
    pub fn build(self) -> Result<SelectionConfig, GmmError> {
        let c = self.config;
        let (start, end) = (*c.components.start(), *c.components.end());
        if c.components.is_empty() {
            return Err(GmmError::EmptyRange { start, end });
        }
        if start == 0 {
            return Err(GmmError::NoComponents);
        }
        if c.patience == Some(0) {
            return Err(GmmError::InvalidConfig {
                parameter: "patience",
                value: 0.0,
            });
        }
        Ok(c)
    }
}

impl SelectionConfig {
    /// Starts from the defaults.
    pub fn builder() -> SelectionConfigBuilder {
        SelectionConfigBuilder {
            config: SelectionConfig::default(),
        }
    }

    /// A builder holding these settings, to change some of them.
    pub fn to_builder(&self) -> SelectionConfigBuilder {
        SelectionConfigBuilder {
            config: self.clone(),
        }
    }

    /// The component counts tried.
    pub fn components(&self) -> RangeInclusive<usize> {
        self.components.clone()
    }

    /// The criterion.
    pub fn criterion(&self) -> Criterion {
        self.criterion
    }

    /// The early-stopping rule, if any.
    pub fn patience(&self) -> Option<usize> {
        self.patience
    }

    /// Whether the fits run in parallel.
    pub fn parallel(&self) -> bool {
        self.parallel
    }

    /// Fits one mixture per `K` of the range with the settings of `em` (its own `K` is
    /// ignored) on `data` (`n x dim`, row-major) and keeps the one with the lowest
    /// criterion (the smaller `K` on ties).
    ///
    /// Data are validated (and standardised, if `em` says so) once and the EM buffers are
    /// shared by all fits. Everything that can be checked is checked before the first fit.
    ///
    /// # Errors
    /// The data errors of [`EmConfig::fit`]; [`GmmError::TooFewSamples`] if the range's end
    /// exceeds the number of samples; [`GmmError::TooManyComponents`];
    /// [`GmmError::SegmentTooShort`] if a time segmentation is too short for the largest
    /// `K`; [`GmmError::SelectionFailed`] wrapping the error of a fit that failed.
    pub fn select(
        &self,
        em: &EmConfig,
        dim: usize,
        data: &[f64],
    ) -> Result<ModelSelection, GmmError> {
        self.select_with_progress(em, dim, data, &mut |_| {})
    }

    /// [`SelectionConfig::select`], calling `on_fit` with the scores of each `K` as soon as
    /// its fit is done (for a progress display; the sweep's result does not depend on it).
    ///
    /// # Errors
    /// As [`SelectionConfig::select`].
    pub fn select_with_progress(
        &self,
        em: &EmConfig,
        dim: usize,
        data: &[f64],
        on_fit: &mut dyn FnMut(&ComponentScore),
    ) -> Result<ModelSelection, GmmError> {
        let (start, end) = (*self.components.start(), *self.components.end());
        let n = validate_data(dim, data)?;
        check_components_for(n, end)?;
        // The largest K is the one a time segmentation may be too short for.
        em.builder_with_components(end).build()?;
        let prepared = Prepared::new(em.scaling(), dim, data)?;

        let fit = |k: usize, workspace: &mut Workspace| -> Fitted {
            let config = em.builder_with_components(k).build()?;
            config
                .fit_prepared(&prepared, workspace)
                .map_err(|source| GmmError::SelectionFailed {
                    n_components: k,
                    source: Box::new(source),
                })
        };
        let mut sweep = Sweep {
            criterion: self.criterion,
            patience: self.patience,
            end,
            n,
            scores: Vec::with_capacity(end - start + 1),
            best: None,
            since_best: 0,
            stopped_early: false,
            on_fit,
        };
        if self.parallel && cfg!(feature = "parallel") {
            #[cfg(feature = "parallel")]
            parallel_sweep(
                self.components.clone(),
                self.patience.is_some(),
                &mut sweep,
                &|k, ws| fit(k, ws),
                || Workspace::new(n, dim, end),
            )?;
        } else {
            let mut workspace = Workspace::new(n, dim, end);
            for k in self.components.clone() {
                if !sweep.push(k, fit(k, &mut workspace))? {
                    break;
                }
            }
        }
        let Sweep {
            criterion,
            scores,
            best,
            stopped_early,
            ..
        } = sweep;
        let Some((best_score, best_model, best_report)) = best else {
            return Err(GmmError::EmptyRange { start, end });
        };
        Ok(ModelSelection {
            criterion,
            range: self.components.clone(),
            best_n_components: best_model.n_components(),
            best_score,
            scores,
            stopped_early,
            best_model,
            best_report,
        })
    }
}

/// The outcome of one fit of a sweep.
type Fitted = Result<(GaussianMixture, FitReport), GmmError>;

/// The bookkeeping of a sweep: scores, the best model so far and the early-stopping rule,
/// fed the fits in increasing `K`, however they were computed.
struct Sweep<'f> {
    criterion: Criterion,
    patience: Option<usize>,
    end: usize,
    n: usize,
    scores: Vec<ComponentScore>,
    best: Option<(ComponentScore, GaussianMixture, FitReport)>,
    since_best: usize,
    stopped_early: bool,
    on_fit: &'f mut dyn FnMut(&ComponentScore),
}

impl Sweep<'_> {
    /// Takes the fit of `k` (the next `K` of the range); `Ok(false)` once the sweep stops
    /// early.
    fn push(&mut self, k: usize, fitted: Fitted) -> Result<bool, GmmError> {
        let (model, report) = fitted?;
        let criterion = self.criterion;
        let n = self.n;
        let ln_n = (n as f64).ln();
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
        if self
            .best
            .as_ref()
            .is_none_or(|(b, _, _)| score.score(criterion) < b.score(criterion))
        {
            self.best = Some((score.clone(), model, report));
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
        (self.on_fit)(&score);
        self.scores.push(score);
        if self.patience.is_some_and(|p| self.since_best >= p) && k < self.end {
            self.stopped_early = true;
            return Ok(false);
        }
        Ok(true)
    }
}

/// The fits of `range` on rayon's pool, fed to `sweep` in increasing `K`, so that the
/// result is the serial sweep's. Every fit is a pure function of `K` (a fit resets every
/// buffer of its workspace it reads), so which worker runs it changes nothing.
///
/// Without early stopping, all `K` are fitted at once, the largest (slowest) first, each
/// worker taking the next `K` when it is done: the classic longest-first list schedule,
/// whose finishing times differ by at most one fit of the smallest `K`. With early
/// stopping, which `K` are fitted depends on the scores, so the range is fitted in
/// windows of one `K` per worker, in increasing `K`, stopping after the window where the
/// serial sweep stops: at most one fit per worker beyond what the serial sweep fits.
#[cfg(feature = "parallel")]
fn parallel_sweep(
    range: RangeInclusive<usize>,
    early_stopping: bool,
    sweep: &mut Sweep<'_>,
    fit: &(dyn Fn(usize, &mut Workspace) -> Fitted + Sync),
    workspace: impl Fn() -> Workspace + Sync,
) -> Result<(), GmmError> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    let workers = rayon::current_num_threads().max(1);
    let (start, end) = (*range.start(), *range.end());
    let window = if early_stopping {
        workers
    } else {
        end - start + 1
    };
    let mut low = start;
    while low <= end {
        let high = end.min(low.saturating_add(window - 1));
        let next = AtomicUsize::new(0);
        let count = high - low + 1;
        let mut done: Vec<(usize, Fitted)> = (0..workers.min(count))
            .into_par_iter()
            .flat_map_iter(|_| {
                let mut ws = workspace();
                let mut out = Vec::new();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= count {
                        break;
                    }
                    let k = high - i;
                    out.push((k, fit(k, &mut ws)));
                }
                out
            })
            .collect();
        done.sort_unstable_by_key(|(k, _)| *k);
        for (k, fitted) in done {
            if !sweep.push(k, fitted)? {
                return Ok(());
            }
        }
        low = high + 1;
    }
    Ok(())
}

/// Fits one mixture per `K` in `ks` with the settings of `em` (its own `K` is ignored) on
/// `data` (`n x dim`, row-major) and keeps the one with the lowest `criterion`: the whole
/// range, no early stopping (for that, see [`SelectionConfig`]).
///
/// # Errors
/// Those of [`SelectionConfigBuilder::build`] and [`SelectionConfig::select`].
pub fn select_components(
    ks: RangeInclusive<usize>,
    em: &EmConfig,
    dim: usize,
    data: &[f64],
    criterion: Criterion,
) -> Result<ModelSelection, GmmError> {
    SelectionConfig::builder()
        .components(ks)
        .criterion(criterion)
        .build()?
        .select(em, dim, data)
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
        let template = EmConfig::builder(1)
            .reg_covar(0.0)
            .scaling(crate::Scaling::None)
            .build()
            .unwrap();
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
