//! NumPy in and out: array-likes (any sequence or array NumPy can cast to float64, in any
//! memory layout) to flat row-major vectors, and flat vectors back to arrays. A wrong
//! shape or type is an `InputError` (a `ValueError`), never a bare `TypeError`.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::prelude::*;

use crate::errors::input_error;

type Vector<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;
type Matrix<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;

/// Why `object` is not a `dims`-D array of floats: its dimension, or NumPy's reason.
#[cold]
fn shape_error(object: &Bound<'_, PyAny>, what: &str, dims: usize, error: &PyErr) -> PyErr {
    let py = object.py();
    let shape = if dims == 1 {
        "a 1-D array of numbers"
    } else {
        "a 2-D array of numbers, one row per point"
    };
    let ndim = py
        .import("numpy")
        .and_then(|np| np.call_method1("ndim", (object,)))
        .and_then(|n| n.extract::<usize>());
    match ndim {
        Ok(n) if n != dims => input_error(format!("{what} must be {shape}, got {n} dimensions")),
        _ => input_error(format!("{what} must be {shape} ({})", error.value(py))),
    }
}

/// The values of a 1-D array-like, copied; `what` names it in the error.
pub fn vector(object: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let array: Vector<'_> = object
        .extract()
        .map_err(|e: PyErr| shape_error(object, what, 1, &e))?;
    Ok(match array.as_slice() {
        Ok(slice) => slice.to_vec(),
        Err(_) => array.as_array().iter().copied().collect(),
    })
}

/// A point of `dim` coordinates, copied; `what` names it in the error.
pub fn point(object: &Bound<'_, PyAny>, dim: usize, what: &str) -> PyResult<Vec<f64>> {
    let values = vector(object, what)?;
    if values.len() != dim {
        return Err(input_error(format!(
            "{what} has {} coordinates, expected {dim}",
            values.len()
        )));
    }
    Ok(values)
}

/// A 2-D array-like as `(rows, columns, row-major values)`.
pub fn matrix(object: &Bound<'_, PyAny>, what: &str) -> PyResult<(usize, usize, Vec<f64>)> {
    let array: Matrix<'_> = object
        .extract()
        .map_err(|e: PyErr| shape_error(object, what, 2, &e))?;
    let view = array.as_array();
    let (n, m) = view.dim();
    // `as_slice` accepts Fortran order too; only C order is row-major.
    let data = match view.as_slice() {
        Some(slice) => slice.to_vec(),
        None => view.iter().copied().collect(),
    };
    Ok((n, m, data))
}

/// Points of dimension `dim`: a 2-D array `(n, dim)`, or one point as a 1-D array of
/// `dim` values. Returns `(n, values, was_one_point)`.
pub fn points(
    object: &Bound<'_, PyAny>,
    dim: usize,
    what: &str,
) -> PyResult<(usize, Vec<f64>, bool)> {
    let ndim: usize = object
        .py()
        .import("numpy")?
        .call_method1("ndim", (object,))?
        .extract()?;
    if ndim == 1 {
        return Ok((1, point(object, dim, what)?, true));
    }
    let (n, m, data) = matrix(object, what)?;
    if m != dim {
        return Err(input_error(format!(
            "{what} has {m} columns, expected {dim} (one row per point)"
        )));
    }
    Ok((n, data, false))
}

/// A 1-D float array.
pub fn to_vector(py: Python<'_>, data: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    data.into_pyarray(py)
}

/// An `n x m` float array from `n * m` row-major values.
pub fn to_matrix(
    py: Python<'_>,
    n: usize,
    m: usize,
    data: Vec<f64>,
) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let array = Array2::from_shape_vec((n, m), data)
        .map_err(|e| input_error(format!("internal shape error: {e}")))?;
    Ok(array.into_pyarray(py))
}
