//! The reproduction metrics: area after DTW, DTW distance (DTWD), swept error area (SEA)
//! and velocity error (V_e). Definitions: `docs/metrics.md` of the repository.

use cgmr::eval::{Path, TimedPath};
use pyo3::prelude::*;

use crate::arrays::{matrix, vector};
use crate::errors::{input_error, raise};

/// Two curves with the same number of columns.
fn curves(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<(usize, Vec<f64>, Vec<f64>)> {
    let (_, ma, a) = matrix(a, "a")?;
    let (_, mb, b) = matrix(b, "b")?;
    if ma != mb {
        return Err(input_error(format!(
            "a has {ma} columns and b has {mb}: the curves must have the same dimension"
        )));
    }
    Ok((ma, a, b))
}

/// The DTW distance (DTWD) between curves ``a`` (``n x m``) and ``b`` (``k x m``): the
/// sum of Euclidean distances along the optimal alignment.
#[pyfunction]
pub fn dtw_distance(py: Python<'_>, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (m, a, b) = curves(a, b)?;
    py.detach(|| -> Result<f64, cgmr::Error> {
        Ok(cgmr::eval::dtw_distance(
            Path::new(m, &a)?,
            Path::new(m, &b)?,
        )?)
    })
    .map_err(raise)
}

/// The area between curves ``a`` and ``b`` after aligning them by DTW (length squared).
#[pyfunction]
pub fn dtw_area(py: Python<'_>, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<f64> {
    let (m, a, b) = curves(a, b)?;
    py.detach(|| -> Result<f64, cgmr::Error> {
        Ok(cgmr::eval::dtw_area(Path::new(m, &a)?, Path::new(m, &b)?)?)
    })
    .map_err(raise)
}

/// The swept error area (SEA) between a demonstration (``demo_times``,
/// ``demo_positions``) and a reproduction (``times``, ``positions``) compared at equal
/// elapsed times (length squared).
#[pyfunction]
pub fn swept_error_area(
    py: Python<'_>,
    demo_times: &Bound<'_, PyAny>,
    demo_positions: &Bound<'_, PyAny>,
    times: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    let demo_times = vector(demo_times, "demo_times")?;
    let times = vector(times, "times")?;
    let (m, demo, repro) = curves(demo_positions, positions)?;
    py.detach(|| -> Result<f64, cgmr::Error> {
        let demo = TimedPath::new(Path::new(m, &demo)?, &demo_times)?;
        let repro = TimedPath::new(Path::new(m, &repro)?, &times)?;
        Ok(cgmr::eval::swept_error_area(demo, repro)?)
    })
    .map_err(raise)
}

/// The velocity error ``V_e = sqrt(mean ||v_demo - v_predicted||^2)`` over the rows of
/// two ``n x m`` arrays.
#[pyfunction]
pub fn velocity_error(
    demo_velocities: &Bound<'_, PyAny>,
    predicted_velocities: &Bound<'_, PyAny>,
) -> PyResult<f64> {
    let (n, m, demo) = matrix(demo_velocities, "demo_velocities")?;
    let (np, mp, predicted) = matrix(predicted_velocities, "predicted_velocities")?;
    if (n, m) != (np, mp) {
        return Err(input_error(format!(
            "demo_velocities has shape ({n}, {m}) but predicted_velocities has ({np}, {mp})"
        )));
    }
    cgmr::eval::velocity_error(m, &demo, &predicted).map_err(raise)
}
