//! Demonstrations, the CSV format and the LASA files.

use std::path::PathBuf;

use cgmr::data::{Demonstration as RustDemonstration, lasa};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::arrays::{matrix, to_matrix, to_vector, vector};
use crate::errors::{input_error, raise};

/// One demonstrated trajectory: time stamps ``t`` (``n``), positions ``x`` (``n x m``)
/// and velocities ``v`` (``n x m``).
///
/// Without ``v`` the velocities are the forward differences of the positions with the last
/// one zero (the convention of the LASA dataset). Validated once: at least two samples,
/// finite values, strictly increasing times, matching shapes.
#[pyclass(module = "cgmr", frozen)]
#[derive(Clone)]
pub struct Demonstration {
    pub inner: RustDemonstration,
    id: Option<String>,
}

impl Demonstration {
    pub fn wrap(inner: RustDemonstration, id: Option<String>) -> Self {
        Demonstration { inner, id }
    }
}

#[pymethods]
impl Demonstration {
    #[new]
    #[pyo3(signature = (t, x, v = None, id = None))]
    fn new(
        t: &Bound<'_, PyAny>,
        x: &Bound<'_, PyAny>,
        v: Option<&Bound<'_, PyAny>>,
        id: Option<String>,
    ) -> PyResult<Self> {
        let times = vector(t, "t")?;
        let (n, m, positions) = matrix(x, "x")?;
        if n != times.len() {
            return Err(input_error(format!(
                "x has {n} rows but t has {} time stamps",
                times.len()
            )));
        }
        let inner = match v {
            None => RustDemonstration::from_positions(times, positions, m),
            Some(v) => {
                let (nv, mv, velocities) = matrix(v, "v")?;
                if (nv, mv) != (n, m) {
                    return Err(input_error(format!(
                        "v has shape ({nv}, {mv}), expected x's shape ({n}, {m})"
                    )));
                }
                RustDemonstration::new(times, positions, velocities, m)
            }
        }
        .map_err(raise)?;
        Ok(Demonstration { inner, id })
    }

    /// Time stamps (``n``), in the demonstration's time unit.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.times().to_vec())
    }

    /// Positions (``n x m``).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(
            py,
            self.inner.len(),
            self.inner.dim(),
            self.inner.positions().to_vec(),
        )
    }

    /// Velocities (``n x m``).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(
            py,
            self.inner.len(),
            self.inner.dim(),
            self.inner.velocities().to_vec(),
        )
    }

    /// The ``demo`` id it had in a CSV file, if it came from one.
    #[getter]
    fn id(&self) -> Option<String> {
        self.id.clone()
    }

    /// The dimension ``m``.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// Time from the first sample to the last.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// The first position.
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.start().to_vec())
    }

    /// The last position.
    #[getter]
    fn end<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.end().to_vec())
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Demonstration>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let id = self
            .id
            .as_ref()
            .map(|id| format!(", id={id:?}"))
            .unwrap_or_default();
        format!(
            "Demonstration({} samples, dim {}, duration {}{id})",
            self.inner.len(),
            self.inner.dim(),
            self.inner.duration()
        )
    }
}

/// Extracts demonstrations from any iterable of `Demonstration`.
pub fn demonstrations(demos: &Bound<'_, PyAny>) -> PyResult<Vec<RustDemonstration>> {
    let mut out = Vec::new();
    for (index, item) in demos
        .try_iter()
        .map_err(|_| input_error("demos must be an iterable of cgmr.Demonstration"))?
        .enumerate()
    {
        let item = item?;
        let demo = item.cast::<Demonstration>().map_err(|_| {
            input_error(format!(
                "demos[{index}] is a {}, expected a cgmr.Demonstration",
                item.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_else(|_| "?".into())
            ))
        })?;
        out.push(demo.get().inner.clone());
    }
    Ok(out)
}

/// Reads demonstrations from a CSV file with the header ``demo,t,x1..xm[,v1..vm]``.
#[pyfunction]
pub fn read_csv(path: PathBuf) -> PyResult<Vec<Demonstration>> {
    let named = cgmr::data::read_csv(&path).map_err(raise)?;
    Ok(named
        .into_iter()
        .map(|named| {
            let (id, demo) = named.into_parts();
            Demonstration::wrap(demo, Some(id))
        })
        .collect())
}

/// Writes demonstrations as CSV (ids ``0, 1, ...``, velocity columns included), which
/// ``read_csv`` reads back exactly.
#[pyfunction]
pub fn write_csv(demos: &Bound<'_, PyAny>, path: PathBuf) -> PyResult<()> {
    let demos = demonstrations(demos)?;
    let mut text = Vec::new();
    cgmr::data::write_csv(&demos, &mut text).map_err(raise)?;
    std::fs::write(&path, text).map_err(|source| {
        raise(cgmr::data::DataError::Io {
            path: Some(path.clone()),
            source,
        })
    })
}

/// The LASA folder: ``dir`` if given, else ``$CGMR_LASA_DIR``, else the cache (the lookup
/// of the Rust crates and the command line).
#[pyfunction]
#[pyo3(signature = (dir = None))]
pub fn lasa_find_dir(dir: Option<PathBuf>) -> PyResult<PathBuf> {
    Ok(lasa::find_dir(dir.as_deref()).map_err(raise)?.path)
}

/// Loads a LASA motion: ``(name, dt, demonstrations)``.
#[pyfunction]
#[pyo3(signature = (name, dir = None))]
pub fn lasa_load(
    py: Python<'_>,
    name: &str,
    dir: Option<PathBuf>,
) -> PyResult<(String, f64, Vec<Demonstration>)> {
    let motion = py
        .detach(|| {
            let found = lasa::find_dir(dir.as_deref())?;
            lasa::load_motion(&found.path, name)
        })
        .map_err(raise)?;
    let demos = motion
        .demos
        .into_iter()
        .map(|d| Demonstration::wrap(d, None))
        .collect();
    Ok((motion.name, motion.dt, demos))
}

/// The names of the 30 LASA motions, in the dataset's order.
pub fn lasa_motions() -> Vec<&'static str> {
    lasa::MOTIONS.to_vec()
}

/// Made-up demonstrations (deterministic): ``demos`` approaches of ``samples`` samples
/// each, ``dt`` apart, along ``shape`` (``"curved_approach"``, ``"s_curve"`` or
/// ``"spiral"``) from about ``scale`` away to ``target`` (default the origin), in 2-D or
/// 3-D. ``spread`` (how much they differ), ``decay`` (how fast they slow down), ``noise``
/// and ``seed`` keep the library's defaults when ``None``.
#[pyfunction]
#[pyo3(signature = (
    shape = "curved_approach", *, dim = 2, demos = 3, samples = 200, dt = 0.01, scale = 10.0,
    target = None, spread = None, decay = None, noise = None, seed = None,
))]
#[expect(clippy::too_many_arguments, reason = "one keyword argument per option")]
pub fn synthetic(
    shape: &str,
    dim: usize,
    demos: usize,
    samples: usize,
    dt: f64,
    scale: f64,
    target: Option<&Bound<'_, PyAny>>,
    spread: Option<f64>,
    decay: Option<f64>,
    noise: Option<f64>,
    seed: Option<u64>,
) -> PyResult<Vec<Demonstration>> {
    use cgmr::data::synthetic::{Shape, SyntheticConfig};
    let shape = match shape {
        "curved_approach" => Shape::CurvedApproach,
        "s_curve" => Shape::SCurve,
        "spiral" => Shape::Spiral,
        other => {
            return Err(input_error(format!(
                "shape is {other:?}, expected \"curved_approach\", \"s_curve\" or \"spiral\""
            )));
        }
    };
    let mut builder = SyntheticConfig::builder()
        .shape(shape)
        .dim(dim)
        .demos(demos)
        .samples(samples)
        .dt(dt)
        .scale(scale);
    if let Some(target) = target {
        builder = builder.target(vector(target, "target")?);
    }
    if let Some(spread) = spread {
        builder = builder.spread(spread);
    }
    if let Some(decay) = decay {
        builder = builder.decay(decay);
    }
    if let Some(noise) = noise {
        builder = builder.noise(noise);
    }
    if let Some(seed) = seed {
        builder = builder.seed(seed);
    }
    let made = builder.build().and_then(|c| c.generate()).map_err(raise)?;
    Ok(made
        .into_iter()
        .map(|d| Demonstration::wrap(d, None))
        .collect())
}
