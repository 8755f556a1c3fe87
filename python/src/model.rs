//! `cgmr.Model`: a learned C-GMR model (rollouts, batched velocities, steering, files)
//! and `cgmr.Rollout`.

use std::path::PathBuf;
use std::sync::Arc;

use cgmr::core::{Integrator, Outcome, Tolerance, VectorField};
use cgmr::region::{Region, TargetBall};
use cgmr::sim::{CgmrModel, CgmrRollout, OmegaMode};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};

use crate::arrays::{point, points, to_matrix, to_vector};
use crate::controller::Controller;
use crate::errors::{input_error, raise};
use crate::gmm::Gmr;

/// The code of a region in the arrays this module returns (an index into
/// `cgmr.REGIONS = ("D_r", "B_r", "C_r")`).
pub fn region_code(region: Region) -> u8 {
    match region {
        Region::Demonstration => 0,
        Region::TargetBall => 1,
        _ => 2,
    }
}

/// A learned, stabilised C-GMR model: it reaches its target from anywhere.
///
/// Make one with ``cgmr.learn`` or ``cgmr.load``. Immutable: ``with_target`` returns a
/// new model. Thread-safe, and picklable (through the Rust file format).
#[pyclass(module = "cgmr", frozen)]
pub struct Model {
    pub inner: Arc<CgmrModel>,
}

impl Model {
    pub fn wrap(inner: Arc<CgmrModel>) -> Self {
        Model { inner }
    }
}

fn integrator(name: &str) -> PyResult<Integrator> {
    match name {
        "euler" => Ok(Integrator::Euler),
        "rk4" => Ok(Integrator::Rk4),
        other => Err(input_error(format!(
            "integrator is {other:?}, expected \"euler\" or \"rk4\""
        ))),
    }
}

fn outcome_name(outcome: Outcome) -> &'static str {
    match outcome {
        Outcome::Converged => "converged",
        Outcome::TimeCap => "time_cap",
        Outcome::Diverged => "diverged",
        Outcome::Stuck => "stuck",
        _ => "other",
    }
}

#[pymethods]
impl Model {
    /// The state dimension ``m``.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// The target ``x*``.
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.target().to_vec())
    }

    /// The number of mixture components ``K``.
    #[getter]
    fn n_components(&self) -> usize {
        self.inner.gmr().n_components()
    }

    /// The certified convergence rate (1 / time unit) once the controller is on.
    #[getter]
    fn certified_rate(&self) -> f64 {
        self.inner.certified_rate()
    }

    /// The largest explicit-Euler step that keeps the certificate; rollouts split longer
    /// steps into sub-steps.
    #[getter]
    fn max_stable_dt(&self) -> f64 {
        self.inner.max_stable_dt()
    }

    /// The default rollout step: half the median sampling interval of the demonstrations
    /// the model was learned from.
    #[getter]
    fn rollout_dt(&self) -> f64 {
        self.inner.scales().rollout_dt
    }

    /// The demonstrations' characteristic duration ``T`` (the median duration), from
    /// which the default rate and ``gamma`` were derived.
    #[getter]
    fn time_scale(&self) -> f64 {
        self.inner.scales().time
    }

    /// ``t_max``: from this time on the controller is on for good.
    #[getter]
    fn t_max(&self) -> f64 {
        self.inner.activation().t_max
    }

    /// The plain regression ``xdot = f(x)`` behind the model.
    #[getter]
    fn gmr(&self) -> Gmr {
        Gmr::wrap(Arc::new(self.inner.gmr().clone()))
    }

    /// Rolls the controlled system out from ``start``: a controller ticking at ``dt`` (split
    /// into sub-steps of at most ``max_stable_dt``) drives a velocity-controlled point.
    ///
    /// ``dt`` defaults to the model's step (half the demonstrations' sampling interval,
    /// ``rollout_dt``), the time cap to the one the convergence
    /// certificate gives, ``tolerance`` (arrival distance as a fraction of the start's
    /// distance to the target) to 0.01. ``keep_every`` keeps every n-th sample (and the
    /// last). Raises ``InputError`` for a bad start or setting, or when the rollout would
    /// exceed its work budget.
    #[expect(clippy::too_many_arguments, reason = "one keyword argument per option")]
    #[pyo3(signature = (start, dt = None, *, integrator = "euler", max_time = None, tolerance = None, keep_every = None))]
    fn rollout(
        &self,
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        dt: Option<f64>,
        integrator: &str,
        max_time: Option<f64>,
        tolerance: Option<f64>,
        keep_every: Option<u64>,
    ) -> PyResult<Rollout> {
        let start = point(start, self.inner.dim(), "start")?;
        let mut builder = self
            .inner
            .rollout_config()
            .to_builder()
            .integrator(self::integrator(integrator)?);
        if let Some(dt) = dt {
            builder = builder.dt(dt);
        }
        if let Some(cap) = max_time {
            builder = builder.max_time(cap);
        }
        if let Some(fraction) = tolerance {
            builder = builder.tolerance(Tolerance::RelativeToStart(fraction));
        }
        if let Some(n) = keep_every {
            builder = builder.keep_every(n);
        }
        let config = builder.build().map_err(raise)?;
        let model = Arc::clone(&self.inner);
        let rollout = py
            .detach(|| model.rollout(&start, &config))
            .map_err(raise)?;
        Rollout::new(py, rollout)
    }

    /// Velocities at the rows of ``X`` (``n x m``, or one point as ``m`` values, which
    /// gives ``m`` values back).
    ///
    /// ``omega`` fixes the controller's activation: 1 is the contracted system the
    /// controller runs from ``t_max`` on, 0 the plain GMR. ``omega=None`` (the default) is
    /// its steady state ``c(x)``: 0 inside the demonstration area, 1 elsewhere, with the
    /// target ball of a motion from ``start`` (radius 0 without a start).
    #[pyo3(signature = (X, omega = None, *, start = None))]
    #[allow(non_snake_case)]
    fn velocity<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        omega: Option<f64>,
        start: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.inner.dim();
        let (n, data, one) = points(X, m, "X")?;
        check_finite(&data, "X")?;
        let mode = match omega {
            Some(omega) => OmegaMode::Fixed(omega),
            None => OmegaMode::SteadyState(self.ball(start)?),
        };
        let model = Arc::clone(&self.inner);
        let out = py
            .detach(|| -> Result<Vec<f64>, cgmr::Error> {
                let field = model.controlled_field(mode)?;
                let mut scratch = field.scratch();
                let mut out = vec![0.0; n * m];
                for (x, v) in data.chunks_exact(m).zip(out.chunks_exact_mut(m)) {
                    field.velocity(x, v, &mut scratch);
                }
                Ok(out)
            })
            .map_err(raise)?;
        if one {
            Ok(to_vector(py, out).into_any())
        } else {
            Ok(to_matrix(py, n, m, out)?.into_any())
        }
    }

    /// The region of each row of ``X``: codes into ``cgmr.REGIONS`` (0 the demonstration
    /// area ``D_r``, 1 the target ball ``B_r`` of a motion from ``start``, radius 0
    /// without one, 2 the rest ``C_r``).
    #[pyo3(signature = (X, *, start = None))]
    #[allow(non_snake_case)]
    fn regions<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        start: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let m = self.inner.dim();
        let (_, data, _) = points(X, m, "X")?;
        check_finite(&data, "X")?;
        let ball = self.ball(start)?;
        let model = Arc::clone(&self.inner);
        let codes = py.detach(|| {
            let mut scratch = model.scratch();
            data.chunks_exact(m)
                .map(|x| region_code(model.classify(x, &ball, &mut scratch)))
                .collect::<Vec<u8>>()
        });
        Ok(PyArray1::from_vec(py, codes))
    }

    /// An online controller for a motion from ``start``: call ``step(x, dt)`` once per
    /// control period with the measured state; it returns the commanded velocity.
    fn controller(&self, start: &Bound<'_, PyAny>) -> PyResult<Controller> {
        let start = point(start, self.inner.dim(), "start")?;
        Controller::new(Arc::clone(&self.inner), &start)
    }

    /// The same model steered to another target (the gains do not change).
    fn with_target(&self, target: &Bound<'_, PyAny>) -> PyResult<Model> {
        let target = point(target, self.inner.dim(), "target")?;
        let model = self.inner.with_target(target).map_err(raise)?;
        Ok(Model::wrap(Arc::new(model)))
    }

    /// Saves the model in the Rust model-file format (what ``cgmr learn`` writes).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.save(&path).map_err(raise)
    }

    /// The model-file bytes.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = self.inner.to_bytes().map_err(raise)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// A model from model-file bytes; every field is validated.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Model> {
        let model = CgmrModel::from_bytes(data).map_err(raise)?;
        Ok(Model::wrap(Arc::new(model)))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Model>()
            .is_ok_and(|o| *o.get().inner == *self.inner)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let from_bytes = py.get_type::<Model>().getattr("from_bytes")?;
        let bytes = slf.get().to_bytes(py)?;
        PyTuple::new(py, [from_bytes, PyTuple::new(py, [bytes])?.into_any()])
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(dim={}, n_components={}, target={:?}, certified_rate={})",
            self.inner.dim(),
            self.inner.gmr().n_components(),
            self.inner.target(),
            self.inner.certified_rate()
        )
    }
}

impl Model {
    /// The target ball of a motion from `start`, or of radius 0.
    fn ball(&self, start: Option<&Bound<'_, PyAny>>) -> PyResult<TargetBall> {
        match start {
            Some(start) => {
                let start = point(start, self.inner.dim(), "start")?;
                self.inner.ball_for(&start).map_err(raise)
            }
            None => TargetBall::new(self.inner.target().to_vec(), 0.0).map_err(raise),
        }
    }
}

fn check_finite(data: &[f64], what: &str) -> PyResult<()> {
    match data.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(input_error(format!(
            "{what} has a non-finite value at flat index {index}"
        ))),
        None => Ok(()),
    }
}

/// Loads a model saved by ``Model.save`` or by the Rust crates (``cgmr learn``).
#[pyfunction]
pub fn load(path: PathBuf) -> PyResult<Model> {
    let model = CgmrModel::load(&path).map_err(raise)?;
    Ok(Model::wrap(Arc::new(model)))
}

/// A rollout: ``times`` (``n``), ``positions`` (``n x m``), ``omega`` (``n``) and
/// ``region`` (``n`` codes into ``cgmr.REGIONS``), and how it ended. Unpacks as
/// ``times, positions, omega, region = model.rollout(start)``.
#[pyclass(module = "cgmr", frozen)]
pub struct Rollout {
    /// Sample times, from 0.
    #[pyo3(get)]
    times: Py<PyArray1<f64>>,
    /// Positions, one row per sample.
    #[pyo3(get)]
    positions: Py<PyArray2<f64>>,
    /// The controller's activation ``omega`` at each sample.
    #[pyo3(get)]
    omega: Py<PyArray1<f64>>,
    /// The region of each sample (codes into ``cgmr.REGIONS``).
    #[pyo3(get)]
    region: Py<PyArray1<u8>>,
    /// ``"converged"``, ``"time_cap"``, ``"diverged"`` or ``"stuck"``.
    #[pyo3(get)]
    outcome: &'static str,
    /// The arrival distance used.
    #[pyo3(get)]
    tolerance: f64,
    /// When the controller switched on for good (``t_max``, or earlier on a stall).
    #[pyo3(get)]
    switch_time: f64,
    /// Whether a stall switched it on before ``t_max``.
    #[pyo3(get)]
    stalled: bool,
    /// Controller ticks per recorded step.
    #[pyo3(get)]
    substeps: u64,
    samples: usize,
    duration: f64,
}

impl Rollout {
    fn new(py: Python<'_>, rollout: CgmrRollout) -> PyResult<Self> {
        let t = &rollout.trajectory;
        Ok(Rollout {
            times: to_vector(py, t.times().to_vec()).unbind(),
            positions: to_matrix(py, t.len(), t.dim(), t.positions().to_vec())?.unbind(),
            omega: to_vector(py, rollout.omegas.clone()).unbind(),
            region: PyArray1::from_vec(
                py,
                rollout.regions.iter().map(|r| region_code(*r)).collect(),
            )
            .unbind(),
            outcome: outcome_name(t.outcome()),
            tolerance: t.tolerance(),
            switch_time: rollout.switch_time,
            stalled: rollout.stalled,
            substeps: rollout.substeps,
            samples: t.len(),
            duration: t.duration(),
        })
    }
}

#[pymethods]
impl Rollout {
    /// Whether it ended within the tolerance of the target.
    #[getter]
    fn converged(&self) -> bool {
        self.outcome == "converged"
    }

    fn __len__(&self) -> usize {
        self.samples
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let items = PyTuple::new(
            py,
            [
                self.times.bind(py).as_any(),
                self.positions.bind(py).as_any(),
                self.omega.bind(py).as_any(),
                self.region.bind(py).as_any(),
            ],
        )?;
        Ok(items.try_iter()?.into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "Rollout({} samples, {}, duration {})",
            self.samples, self.outcome, self.duration
        )
    }
}
