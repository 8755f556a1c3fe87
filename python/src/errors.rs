//! The exceptions: `cgmr.Error`, and under it `cgmr.InputError` (also a `ValueError`) and
//! `cgmr.FileError` (also an `OSError`). Every Rust error becomes one of them, with the
//! Rust message.

use std::error::Error as StdError;

use cgmr::data::DataError;
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

pyo3::create_exception!(
    cgmr,
    Error,
    PyException,
    "The base of every error cgmr raises."
);

static INPUT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static FILE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Makes `InputError(Error, ValueError)` and `FileError(Error, OSError)` (two bases, which
/// `create_exception!` cannot express) and adds all three to the module.
pub fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    let base = py.get_type::<Error>();
    module.add("Error", &base)?;
    let make = |name: &str, other: Bound<'_, PyType>, doc: &str| -> PyResult<Py<PyType>> {
        let namespace = PyDict::new(py);
        namespace.set_item("__module__", "cgmr")?;
        namespace.set_item("__doc__", doc)?;
        let bases = PyTuple::new(py, [base.clone(), other])?;
        let class = py
            .get_type::<PyType>()
            .call1((name, bases, namespace))?
            .cast_into::<PyType>()?;
        module.add(name, &class)?;
        Ok(class.unbind())
    };
    let input = make(
        "InputError",
        py.get_type::<PyValueError>(),
        "A bad input: wrong shape or dimension, a non-finite value, a setting out of range, \
         malformed file contents, or data a model cannot be learned from.",
    )?;
    let file = make(
        "FileError",
        py.get_type::<PyOSError>(),
        "A file or folder that cannot be read or written (missing, unreadable, too large).",
    )?;
    // A second import of the module in the same interpreter keeps the first classes.
    let _ = INPUT_ERROR.set(py, input);
    let _ = FILE_ERROR.set(py, file);
    Ok(())
}

/// The Python exception for any cgmr error: `FileError` when the file system is the
/// cause, `InputError` otherwise.
pub fn raise(error: impl Into<cgmr::Error>) -> PyErr {
    let error: cgmr::Error = error.into();
    let message = error.to_string();
    let is_file = is_file_error(&error);
    Python::attach(|py| {
        let class = if is_file { &FILE_ERROR } else { &INPUT_ERROR };
        match class.get(py) {
            Some(class) => PyErr::from_type(class.bind(py).clone(), message),
            // Only before the module is initialised, which cannot raise these.
            None => PyValueError::new_err(message),
        }
    })
}

/// An `InputError` for a problem found in the binding itself (shapes, option names).
pub fn input_error(message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match INPUT_ERROR.get(py) {
        Some(class) => PyErr::from_type(class.bind(py).clone(), message),
        None => PyValueError::new_err(message),
    })
}

fn is_file_error(error: &cgmr::Error) -> bool {
    if let cgmr::Error::Data(
        DataError::LasaNotFound { .. }
        | DataError::LasaDirMissing { .. }
        | DataError::LasaFileMissing { .. }
        | DataError::FileTooLarge { .. },
    ) = error
    {
        return true;
    }
    let mut cause: Option<&(dyn StdError + 'static)> = Some(error);
    while let Some(e) = cause {
        if e.downcast_ref::<std::io::Error>().is_some() {
            return true;
        }
        cause = e.source();
    }
    false
}
