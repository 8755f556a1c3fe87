//! `cgmr.learn`: every learning option of `CgmrConfig` the binding exposes, in one place
//! (when the Rust builder gains options, they are added here and in `_cgmr.pyi`).

use std::sync::Arc;

use cgmr::contraction::Measure;
use cgmr::gmm::{ComponentScore, Criterion, EmConfig, Scaling};
use cgmr::sim::{CgmrConfig, LearnReport as RustReport};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::vector;
use crate::data::demonstrations;
use crate::errors::{input_error, raise};
use crate::model::Model;

/// Learns a model; `cgmr.learn` (in `__init__.py`) turns `components` into `lo..=hi`.
///
/// Every option left at `None` keeps the Rust builder's default, so defaults the library
/// derives from the data stay derived (the rate, `gamma`, the rollout step, the time
/// scale). `seed`, `rate` and `measure` change that setting alone. The other EM options
/// (`n_init`, `tol`, `reg_covar`, `max_iter`) replace the EM configuration by the
/// library's default one (scikit-learn's settings on block-scaled data) with the given
/// values changed.
#[pyfunction]
#[pyo3(signature = (
    demos, lo, hi, target = None, *, criterion = None, subsample = None, alpha = None,
    ball_fraction = None, t_max_factor = None, rate = None, measure = None, gamma = None,
    stall = None, seed = None, n_init = None, tol = None, reg_covar = None, max_iter = None,
    time_based_init = None, early_stop = None, time_scale = None, rollout_dt = None,
    plus = false,
))]
#[expect(clippy::too_many_arguments, reason = "one keyword argument per option")]
pub fn learn(
    py: Python<'_>,
    demos: &Bound<'_, PyAny>,
    lo: usize,
    hi: usize,
    target: Option<&Bound<'_, PyAny>>,
    criterion: Option<&str>,
    subsample: Option<usize>,
    alpha: Option<f64>,
    ball_fraction: Option<f64>,
    t_max_factor: Option<f64>,
    rate: Option<f64>,
    measure: Option<&str>,
    gamma: Option<f64>,
    stall: Option<f64>,
    seed: Option<u64>,
    n_init: Option<usize>,
    tol: Option<f64>,
    reg_covar: Option<f64>,
    max_iter: Option<usize>,
    time_based_init: Option<bool>,
    early_stop: Option<usize>,
    time_scale: Option<f64>,
    rollout_dt: Option<f64>,
    plus: bool,
) -> PyResult<(Model, LearnReport)> {
    let demos = demonstrations(demos)?;
    let mut builder = CgmrConfig::builder().components(lo..=hi);
    // C-GMR+ first, so that explicit settings (ball_fraction, alpha, stall) win.
    if plus {
        builder = builder.plus();
    }
    if let Some(target) = target {
        builder = builder.target(Some(vector(target, "target")?));
    }
    if let Some(criterion) = criterion {
        builder = builder.criterion(match criterion {
            "bic" => Criterion::Bic,
            "aic" => Criterion::Aic,
            other => {
                return Err(input_error(format!(
                    "criterion is {other:?}, expected \"bic\" or \"aic\""
                )));
            }
        });
    }
    if let Some(rate) = rate {
        builder = builder.rate(rate);
    }
    if let Some(measure) = measure {
        builder = builder.measure(match measure {
            "l1" => Measure::L1,
            "linf" => Measure::LInf,
            "l2" => Measure::L2,
            other => {
                return Err(input_error(format!(
                    "measure is {other:?}, expected \"l1\", \"linf\" or \"l2\""
                )));
            }
        });
    }
    if let Some(seed) = seed {
        builder = builder.seed(seed);
    }
    if n_init.is_some() || tol.is_some() || reg_covar.is_some() || max_iter.is_some() {
        // The library's default EM scales positions and velocities as two blocks.
        let m = demos.first().map_or(1, |d| d.dim());
        let mut em = EmConfig::builder(1).scaling(Scaling::Groups(vec![m, m]));
        if let Some(n_init) = n_init {
            em = em.n_init(n_init);
        }
        if let Some(tol) = tol {
            em = em.tol(tol);
        }
        if let Some(reg_covar) = reg_covar {
            em = em.reg_covar(reg_covar);
        }
        if let Some(max_iter) = max_iter {
            em = em.max_iter(max_iter);
        }
        builder = builder.em(em.build().map_err(raise)?);
    }
    if early_stop.is_some() {
        builder = builder.early_stop(early_stop);
    }
    if let Some(time_scale) = time_scale {
        builder = builder.time_scale(time_scale);
    }
    if let Some(dt) = rollout_dt {
        builder = builder.rollout_dt(dt);
    }
    if let Some(step) = subsample {
        builder = builder.subsample(step);
    }
    if let Some(alpha) = alpha {
        builder = builder.alpha(alpha);
    }
    if let Some(fraction) = ball_fraction {
        builder = builder.ball_fraction(fraction);
    }
    if let Some(factor) = t_max_factor {
        builder = builder.t_max_factor(factor);
    }
    if let Some(gamma) = gamma {
        builder = builder.gamma(gamma);
    }
    if stall.is_some() {
        builder = builder.stall_detection(stall);
    }
    if let Some(on) = time_based_init {
        builder = builder.time_based_init(on);
    }
    let config = builder.build().map_err(raise)?;
    let (model, report) = py.detach(|| config.learn(&demos)).map_err(raise)?;
    Ok((Model::wrap(Arc::new(model)), LearnReport { inner: report }))
}

/// What learning did: the chosen number of components, the score of every ``K`` tried,
/// the certified contraction rate and the time each stage took.
#[pyclass(module = "cgmr", frozen)]
pub struct LearnReport {
    inner: RustReport,
}

#[pymethods]
impl LearnReport {
    /// The chosen number of components ``K``.
    #[getter]
    fn n_components(&self) -> usize {
        self.inner.n_components
    }

    /// The largest ``K`` fitted (below the range's end if the sweep stopped early).
    #[getter]
    fn largest_tried(&self) -> usize {
        self.inner.largest_tried
    }

    /// Whether the chosen ``K`` is the largest tried: the criterion was still improving,
    /// and a wider range may fit better.
    #[getter]
    fn best_is_largest_tried(&self) -> bool {
        self.inner.best_is_largest_tried
    }

    /// Whether the sweep stopped early (``early_stop``).
    #[getter]
    fn stopped_early(&self) -> bool {
        self.inner.stopped_early
    }

    /// The warning to show when the chosen ``K`` is the largest tried, else ``None``.
    fn selection_warning(&self) -> Option<String> {
        self.inner.selection_warning()
    }

    /// The contraction rate asked for (derived from the data unless set), 1 / time unit.
    #[getter]
    fn rate(&self) -> f64 {
        self.inner.rate
    }

    /// Training samples (after subsampling).
    #[getter]
    fn n_samples(&self) -> usize {
        self.inner.n_samples
    }

    /// The certified contraction rate of the gains (1 / time unit).
    #[getter]
    fn certified_rate(&self) -> f64 {
        self.inner.certified_rate
    }

    /// One dict per ``K`` tried: ``n_components``, ``n_parameters``,
    /// ``mean_log_likelihood``, ``bic``, ``aic``, ``iterations``, ``converged``.
    #[getter]
    fn scores<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .scores
            .iter()
            .map(|s| score_dict(py, s))
            .collect()
    }

    /// Wall-clock seconds of each stage: ``selection`` (EM over ``K``), ``regression``,
    /// ``area``, ``gains`` and ``total``.
    #[getter]
    fn timings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = &self.inner.timings;
        let dict = PyDict::new(py);
        dict.set_item("selection", t.selection.as_secs_f64())?;
        dict.set_item("regression", t.regression.as_secs_f64())?;
        dict.set_item("area", t.area.as_secs_f64())?;
        dict.set_item("gains", t.gains.as_secs_f64())?;
        dict.set_item("total", t.total.as_secs_f64())?;
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "LearnReport(n_components={}, n_samples={}, certified_rate={}, total={:.3} s)",
            self.inner.n_components,
            self.inner.n_samples,
            self.inner.certified_rate,
            self.inner.timings.total.as_secs_f64()
        )
    }
}

fn score_dict<'py>(py: Python<'py>, s: &ComponentScore) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("n_components", s.n_components)?;
    dict.set_item("n_parameters", s.n_parameters)?;
    dict.set_item("mean_log_likelihood", s.mean_log_likelihood)?;
    dict.set_item("bic", s.bic)?;
    dict.set_item("aic", s.aic)?;
    dict.set_item("iterations", s.iterations)?;
    dict.set_item("converged", s.converged)?;
    Ok(dict)
}
