//! `cgmr.Controller`: the online controller, one `step` per control period.

use std::sync::Arc;

use cgmr::sim::{CgmrModel, Controller as RustController, Tick};
use numpy::npyffi::NPY_ARRAY_WRITEABLE;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::arrays::{point, to_vector};
use crate::errors::{input_error, raise};
use crate::model::region_code;

/// The C-GMR controller of one motion, run online: ``v = controller.step(x, dt)`` with the
/// measured state ``x`` and the control period ``dt``, once per period. It keeps the time,
/// the activation ``omega`` and the target ball of the motion.
///
/// ``step(x, dt, v)`` writes into a float64 array ``v`` of ``m`` values instead of
/// allocating one: the fastest way to call it (positionally; a keyword argument costs
/// about 100 ns more to parse).
#[pyclass(module = "cgmr")]
pub struct Controller {
    inner: RustController<Arc<CgmrModel>>,
    state: Vec<f64>,
    velocity: Vec<f64>,
    last: Option<Tick>,
}

impl Controller {
    pub fn new(model: Arc<CgmrModel>, start: &[f64]) -> PyResult<Self> {
        let m = model.dim();
        let inner = RustController::new(model, start).map_err(raise)?;
        Ok(Controller {
            inner,
            state: vec![0.0; m],
            velocity: vec![0.0; m],
            last: None,
        })
    }

    /// Copies `x` into the state buffer: the fast path for a contiguous float64 array,
    /// any array-like otherwise.
    fn load_state(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        if let Ok(array) = x.cast::<PyArray1<f64>>()
            && array.len() == self.state.len()
            && array.is_c_contiguous()
        {
            // SAFETY: a C-contiguous float64 array of `len` values starts at `data()`; the
            // bytes are copied (no alignment needed) while the GIL is held, so no Python
            // code can resize or free the array meanwhile. This skips rust-numpy's borrow
            // tracking, which costs more than the tick itself; no reference to the array's
            // memory outlives the copy.
            unsafe {
                std::ptr::copy_nonoverlapping(
                    array.data().cast::<u8>(),
                    self.state.as_mut_ptr().cast::<u8>(),
                    std::mem::size_of_val(self.state.as_slice()),
                );
            }
            return Ok(());
        }
        self.state = point(x, self.state.len(), "x")?;
        Ok(())
    }
}

/// Checks that `out` is a writeable C-contiguous float64 array of `len` values.
fn check_out(out: &Bound<'_, PyArray1<f64>>, len: usize) -> PyResult<()> {
    if out.len() != len {
        return Err(input_error(format!(
            "out has {} values, expected {len}",
            out.len()
        )));
    }
    // SAFETY: reading the flags of a live array object (the GIL is held).
    let writeable = unsafe { (*out.as_array_ptr()).flags & NPY_ARRAY_WRITEABLE != 0 };
    if !out.is_c_contiguous() || !writeable {
        return Err(input_error(
            "out must be a writeable, contiguous float64 array",
        ));
    }
    Ok(())
}

/// Writes `values` into `out`, checked by [`check_out`] for `values.len()`.
fn store(out: &Bound<'_, PyArray1<f64>>, values: &[f64]) {
    // SAFETY: as in `Controller::load_state`: checked length, layout and writeability, a
    // byte copy under the GIL, no reference kept.
    unsafe {
        std::ptr::copy_nonoverlapping(
            values.as_ptr().cast::<u8>(),
            out.data().cast::<u8>(),
            std::mem::size_of_val(values),
        );
    }
}

#[pymethods]
impl Controller {
    /// One control period: the commanded velocity at state ``x``; then time and ``omega``
    /// advance by ``dt``. Returns a new array, or ``out`` filled in.
    #[pyo3(signature = (x, dt, out = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        dt: f64,
        out: Option<&Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.load_state(x)?;
        if let Some(out) = out {
            // Checked before the tick, so that a bad buffer changes nothing.
            check_out(out, self.velocity.len())?;
        }
        let tick = self
            .inner
            .tick(&self.state, dt, &mut self.velocity)
            .map_err(raise)?;
        self.last = Some(tick);
        match out {
            Some(out) => {
                store(out, &self.velocity);
                Ok(out.clone())
            }
            None => Ok(PyArray1::from_slice(py, &self.velocity)),
        }
    }

    /// Starts a new motion from ``start`` at time 0, keeping the current target.
    fn restart(&mut self, start: &Bound<'_, PyAny>) -> PyResult<()> {
        let start = point(start, self.state.len(), "start")?;
        self.inner.restart(&start).map_err(raise)?;
        self.last = None;
        Ok(())
    }

    /// Moves the target of the running controller (a moving goal).
    fn set_target(&mut self, target: &Bound<'_, PyAny>) -> PyResult<()> {
        let target = point(target, self.state.len(), "target")?;
        self.inner.set_target(&target).map_err(raise)
    }

    /// The current target.
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_vector(py, self.inner.target().to_vec())
    }

    /// The time since the start (the start of the next step).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// ``omega`` for the next step.
    #[getter]
    fn omega(&self) -> f64 {
        self.inner.omega()
    }

    /// Whether the controller is on for good (from ``t_max``, or a stall).
    #[getter]
    fn switched(&self) -> bool {
        self.inner.is_switched()
    }

    /// The region of the last step's state (a code into ``cgmr.REGIONS``), ``None`` before
    /// the first step.
    #[getter]
    fn region(&self) -> Option<u8> {
        self.last.map(|t| region_code(t.region))
    }

    /// The distance from ``x`` to the target in the norm the convergence is certified in.
    fn certified_distance(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let x = point(x, self.state.len(), "x")?;
        Ok(self.inner.certified_distance(&x))
    }
}
