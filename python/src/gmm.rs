//! The plain mixture and regression: `_Mixture` (fitted by EM; the scikit-learn-shaped
//! `cgmr.GaussianMixture` in `mixture.py` wraps it) and `cgmr.Gmr`.

use std::sync::Arc;

use cgmr::gmm::{EmConfig, FitReport, GaussianMixture, Gmr as RustGmr, Scaling};
use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{matrix, points, to_matrix, to_vector, vector};
use crate::errors::{input_error, raise};

/// A fitted Gaussian mixture with full covariances (the numerics behind
/// ``cgmr.GaussianMixture``).
#[pyclass(module = "cgmr._cgmr", frozen, name = "_Mixture")]
pub struct Mixture {
    inner: Arc<GaussianMixture>,
}

/// The rows of `X` with `dim` columns.
fn samples(x: &Bound<'_, PyAny>, dim: usize) -> PyResult<(usize, Vec<f64>)> {
    let (n, m, data) = matrix(x, "X")?;
    if m != dim {
        return Err(input_error(format!(
            "X has {m} features, but the mixture was fitted with {dim}"
        )));
    }
    if n == 0 {
        return Err(input_error("X has no samples"));
    }
    if let Some(index) = data.iter().position(|v| !v.is_finite()) {
        return Err(input_error(format!(
            "X has a non-finite value at sample {}, feature {}",
            index / dim,
            index % dim
        )));
    }
    Ok((n, data))
}

#[pymethods]
impl Mixture {
    /// Fits by EM: ``(mixture, report)`` with ``report`` a dict (``converged``,
    /// ``n_iter``, ``lower_bound``, ``mean_log_likelihood``). ``standardize`` fits on
    /// per-feature standardised data (``reg_covar`` then relative to each variance);
    /// off, the fit is scikit-learn's (``reg_covar`` in the data's units).
    #[staticmethod]
    #[pyo3(signature = (X, n_components, *, tol, reg_covar, max_iter, n_init, seed, standardize))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn fit<'py>(
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
        n_components: usize,
        tol: f64,
        reg_covar: f64,
        max_iter: usize,
        n_init: usize,
        seed: u64,
        standardize: bool,
    ) -> PyResult<(Mixture, Bound<'py, PyDict>)> {
        let (_, dim, data) = matrix(X, "X")?;
        let config = EmConfig::builder(n_components)
            .tol(tol)
            .reg_covar(reg_covar)
            .max_iter(max_iter)
            .n_init(n_init)
            .seed(seed)
            .scaling(if standardize {
                Scaling::PerDimension
            } else {
                Scaling::None
            })
            .build()
            .map_err(raise)?;
        let (mixture, report) = py.detach(|| config.fit(dim, &data)).map_err(raise)?;
        Ok((
            Mixture {
                inner: Arc::new(mixture),
            },
            report_dict(py, &report)?,
        ))
    }

    /// A mixture from its parameters: weights ``(K,)``, means ``(K, d)``, covariances
    /// ``(K, d, d)``; validated (weights sum to 1, covariances symmetric positive definite).
    #[new]
    fn new(
        weights: &Bound<'_, PyAny>,
        means: &Bound<'_, PyAny>,
        covariances: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let weights = vector(weights, "weights")?;
        let (k, dim, means) = matrix(means, "means")?;
        let covariances: Vec<f64> = {
            let flat = covariances
                .py()
                .import("numpy")?
                .call_method1("ravel", (covariances,))?;
            vector(&flat, "covariances")?
        };
        if k != weights.len() {
            return Err(input_error(format!(
                "means has {k} rows but there are {} weights",
                weights.len()
            )));
        }
        let mixture = GaussianMixture::new(dim, weights, means, covariances).map_err(raise)?;
        Ok(Mixture {
            inner: Arc::new(mixture),
        })
    }

    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    #[getter]
    fn n_components(&self) -> usize {
        self.inner.n_components()
    }

    #[getter]
    fn n_parameters(&self) -> usize {
        self.inner.n_parameters()
    }

    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.weights().to_vec())
    }

    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_matrix(
            py,
            self.inner.n_components(),
            self.inner.dim(),
            self.inner.means().to_vec(),
        )
    }

    #[getter]
    fn covariances<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (k, d) = (self.inner.n_components(), self.inner.dim());
        let array =
            numpy::ndarray::Array3::from_shape_vec((k, d, d), self.inner.covariances().to_vec())
                .map_err(|e| input_error(format!("internal shape error: {e}")))?;
        Ok(numpy::IntoPyArray::into_pyarray(array, py))
    }

    /// Log-density of the mixture at each row of ``X``.
    #[allow(non_snake_case)]
    fn score_samples<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dim = self.inner.dim();
        let (_, data) = samples(X, dim)?;
        let mixture = Arc::clone(&self.inner);
        let out = py.detach(|| {
            data.chunks_exact(dim)
                .map(|x| mixture.log_density(x))
                .collect::<Vec<f64>>()
        });
        Ok(to_vector(py, out))
    }

    /// Responsibilities (posterior probabilities of the components) of each row of ``X``.
    #[allow(non_snake_case)]
    fn predict_proba<'py>(
        &self,
        py: Python<'py>,
        X: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let dim = self.inner.dim();
        let k = self.inner.n_components();
        let (n, data) = samples(X, dim)?;
        let mixture = Arc::clone(&self.inner);
        let out = py.detach(|| {
            let mut out = vec![0.0; n * k];
            for (x, r) in data.chunks_exact(dim).zip(out.chunks_exact_mut(k)) {
                mixture.responsibilities(x, r);
            }
            out
        });
        to_matrix(py, n, k, out)
    }

    /// The regression conditioned on the first ``n_inputs`` features.
    fn regression(&self, n_inputs: usize) -> PyResult<Gmr> {
        let gmr = self.inner.regression(n_inputs).map_err(raise)?;
        Ok(Gmr::wrap(Arc::new(gmr)))
    }
}

fn report_dict<'py>(py: Python<'py>, report: &FitReport) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("converged", report.converged)?;
    dict.set_item("n_iter", report.iterations)?;
    dict.set_item("lower_bound", report.lower_bound)?;
    dict.set_item("mean_log_likelihood", report.mean_log_likelihood)?;
    Ok(dict)
}

/// Gaussian mixture regression: the conditional mean of the outputs (the last features
/// of the mixture) given the inputs (the first ``n_inputs``), in closed form.
#[pyclass(module = "cgmr", frozen)]
pub struct Gmr {
    inner: Arc<RustGmr>,
}

impl Gmr {
    pub fn wrap(inner: Arc<RustGmr>) -> Self {
        Gmr { inner }
    }
}

#[pymethods]
impl Gmr {
    /// Number of input features.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.inner.input_dim()
    }

    /// Number of output features.
    #[getter]
    fn n_outputs(&self) -> usize {
        self.inner.output_dim()
    }

    /// Number of components.
    #[getter]
    fn n_components(&self) -> usize {
        self.inner.n_components()
    }

    /// The conditional mean at each row of ``X`` (``n x n_inputs``; one point as a 1-D
    /// array gives a 1-D array).
    #[allow(non_snake_case)]
    fn predict<'py>(&self, py: Python<'py>, X: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (n, data, one) = points(X, self.inner.input_dim(), "X")?;
        let out_dim = self.inner.output_dim();
        let gmr = Arc::clone(&self.inner);
        let out = py
            .detach(|| {
                let mut out = vec![0.0; n * out_dim];
                gmr.predict_batch(&data, &mut out).map(|()| out)
            })
            .map_err(raise)?;
        if one {
            Ok(to_vector(py, out).into_any())
        } else {
            Ok(to_matrix(py, n, out_dim, out)?.into_any())
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Gmr(n_inputs={}, n_outputs={}, n_components={})",
            self.inner.input_dim(),
            self.inner.output_dim(),
            self.inner.n_components()
        )
    }
}
