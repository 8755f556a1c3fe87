//! The extension module `cgmr._cgmr` of the Python package `cgmr` (the pure-Python
//! `cgmr/__init__.py` re-exports it and adds `learn`, `lasa` and `GaussianMixture`).
//!
//! | file | what it binds |
//! |---|---|
//! | `errors.rs` | `cgmr.Error`, `InputError` (a `ValueError`), `FileError` (an `OSError`) |
//! | `arrays.rs` | NumPy in and out |
//! | `data.rs` | `Demonstration`, CSV files, the LASA lookup |
//! | `learn.rs` | learning and its report: every learning option in one place |
//! | `model.rs` | `Model` (rollouts, batched velocities, files), `Rollout` |
//! | `controller.rs` | `Controller`, the online loop |
//! | `gmm.rs` | the plain mixture (behind `GaussianMixture`) and `Gmr` |
//! | `metrics.rs` | area after DTW, DTWD, SEA, V_e |
//!
//! Long computations (learning, rollouts, batches, DTW) release the GIL. Every input is
//! validated before it reaches the Rust API, which validates again; errors become Python
//! exceptions carrying the Rust message.

mod arrays;
mod controller;
mod data;
mod errors;
mod gmm;
mod learn;
mod metrics;
mod model;

use pyo3::prelude::*;

#[pymodule]
fn _cgmr(module: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(module)?;
    module.add_class::<data::Demonstration>()?;
    module.add_class::<learn::LearnReport>()?;
    module.add_class::<model::Model>()?;
    module.add_class::<model::Rollout>()?;
    module.add_class::<controller::Controller>()?;
    module.add_class::<gmm::Mixture>()?;
    module.add_class::<gmm::Gmr>()?;
    module.add_function(wrap_pyfunction!(data::read_csv, module)?)?;
    module.add_function(wrap_pyfunction!(data::write_csv, module)?)?;
    module.add_function(wrap_pyfunction!(data::synthetic, module)?)?;
    module.add_function(wrap_pyfunction!(data::lasa_find_dir, module)?)?;
    module.add_function(wrap_pyfunction!(data::lasa_load, module)?)?;
    module.add("LASA_MOTIONS", data::lasa_motions())?;
    module.add_function(wrap_pyfunction!(learn::learn, module)?)?;
    module.add_function(wrap_pyfunction!(model::load, module)?)?;
    module.add_function(wrap_pyfunction!(metrics::dtw_distance, module)?)?;
    module.add_function(wrap_pyfunction!(metrics::dtw_area, module)?)?;
    module.add_function(wrap_pyfunction!(metrics::swept_error_area, module)?)?;
    module.add_function(wrap_pyfunction!(metrics::velocity_error, module)?)?;
    module.add("REGIONS", ("D_r", "B_r", "C_r"))?;
    Ok(())
}
