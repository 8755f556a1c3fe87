//! # cgmr-core
//!
//! The vocabulary every cgmr crate shares, with no numerical dependencies:
//!
//! - [`CoreError`]: bad inputs (dimension and length mismatches, non-finite values, invalid
//!   settings), and the checks that produce it ([`check_point`], [`check_positive`], ...).
//!   Every other crate's error wraps it.
//! - [`VectorField`]: an autonomous field `xdot = f(x)` with allocation-free evaluation.
//! - [`Integrator`] and [`Stepper`] (explicit Euler, RK4), [`RolloutConfig`] (step, scheme,
//!   stopping rule, work budget, thinning), [`rollout`] of any field, and the resulting
//!   [`Trajectory`] with its [`Outcome`]; [`Trajectory::resample_at`] for comparisons at
//!   other sample times.
//! - [`DynamicalSystem`]: the object-safe trait a learned motion implements to be rolled
//!   out and compared (the benchmark holds `Box<dyn DynamicalSystem>`); [`FieldSystem`]
//!   makes one of any field.
//!
//! ```
//! use cgmr_core::{DynamicalSystem, FieldSystem, RolloutConfig, Tolerance, VectorField};
//!
//! /// `xdot = -(x - x*)` towards `x* = (1, 2)`.
//! struct Decay;
//! impl VectorField for Decay {
//!     type Scratch = ();
//!     fn dim(&self) -> usize { 2 }
//!     fn scratch(&self) {}
//!     fn velocity(&self, x: &[f64], out: &mut [f64], _: &mut ()) {
//!         out[0] = 1.0 - x[0];
//!         out[1] = 2.0 - x[1];
//!     }
//! }
//!
//! let system = FieldSystem::new(Decay, vec![1.0, 2.0], 30.0)?;
//! let config = RolloutConfig::builder().dt(0.01).tolerance(Tolerance::Absolute(1e-3)).build()?;
//! let reproduction = system.reproduce(&[5.0, -3.0], &config)?;
//! assert!(reproduction.trajectory.converged());
//! # Ok::<(), cgmr_core::SystemError>(())
//! ```
#![warn(missing_docs)]

mod error;
mod field;
mod integrate;
mod rollout;
mod system;
// Small fields for tests, here and in downstream crates' tests; not part of the API.
#[doc(hidden)]
pub mod test_fields;
mod trajectory;

pub use error::{
    CoreError, check_finite, check_len, check_point, check_positive, saturating_count,
};
pub use field::VectorField;
pub use integrate::{Integrator, Stepper};
pub use rollout::{
    DEFAULT_FIELD_TIME_CAP, DEFAULT_SAMPLE_BUDGET, DEFAULT_STEP_BUDGET, RolloutConfig,
    RolloutConfigBuilder, Tolerance, distance, rollout,
};
pub use system::{
    DynamicalSystem, FieldSystem, Reproduction, SystemError, check_path, field_velocities_along,
};
pub use trajectory::{Outcome, Trajectory};
