//! # cgmr-sim
//!
//! The Contracting-GMR system of the paper, made usable: [`CgmrConfig::learn`] turns
//! demonstrations into a [`CgmrModel`] that reaches its target from anywhere, and
//! [`CgmrModel::rollout`] simulates it.
//!
//! The controlled field is the paper's (6) with the target law of errata E3,
//! `xdot = f(x) + omega sum_k h^k(x) [U^k (x - x*) - (A^k x* + b^k)]`, where `f` is the GMR
//! field (1), `U^k` are diagonal gains certified by `max_k mu(A^k + U^k) <= -rate`
//! (`cgmr-contraction`), and `omega` follows the activation law (7): it tracks `c(x)` (0 in
//! the demonstration area `D_r`, 1 elsewhere; `cgmr-region`) until `t_max`, and is 1 from
//! then on. Every default with units (the rate, `gamma`, the rollout step) is derived
//! from the demonstrations' own time scale and sampling ([`Scales`], stored in the model).
//! [`VectorField`] is the interface shared with the plain GMR and the baselines;
//! [`rollout`] and [`Stepper`] integrate any of them (explicit Euler or RK4), allocation-free
//! per step.
//!
//! ```
//! use cgmr_data::Demonstration;
//! use cgmr_sim::CgmrConfig;
//!
//! // Three demonstrations of a curved approach to the origin, made up here.
//! let demos: Vec<Demonstration> = (0..3)
//!     .map(|i| {
//!         let times: Vec<f64> = (0..200).map(|j| j as f64 * 0.01).collect();
//!         let positions = times
//!             .iter()
//!             .flat_map(|t| {
//!                 let s = (-1.5 * t).exp();
//!                 [10.0 * s + i as f64 * 0.5, 5.0 * s * (2.0 * t).cos()]
//!             })
//!             .collect();
//!         Demonstration::from_positions(times, positions, 2)
//!     })
//!     .collect::<Result<_, _>>()?;
//!
//! let config = CgmrConfig::builder().components(1..=4).build()?;
//! let (model, report) = config.learn(&demos)?;
//! // The rate is derived from the demonstrations' duration (1.99 s): 5 / 1.99 s.
//! assert!(report.certified_rate >= 2.5);
//!
//! // The default step comes from the demonstrations' sampling: half of 10 ms.
//! let settings = model.rollout_config();
//! assert!((settings.dt() - 0.005).abs() < 1e-12);
//! let rollout = model.rollout(&[10.0, 5.0], &settings)?;
//! assert!(rollout.trajectory.converged());
//! // From far away too: the controller is on outside the demonstration area.
//! assert!(model.rollout(&[-300.0, 800.0], &settings)?.trajectory.converged());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod error;
mod field;
mod learn;
mod model;
mod scales;
mod system;

pub use error::SimError;
pub use field::GmrField;
// Transitional re-exports: these moved to `cgmr-core`; import them from there.
#[doc(no_inline)]
pub use cgmr_core::{
    DEFAULT_FIELD_TIME_CAP, Integrator, Outcome, RolloutConfig, RolloutConfigBuilder, Stepper,
    Tolerance, Trajectory, VectorField, rollout,
};
pub use learn::{CgmrConfig, CgmrConfigBuilder, LearnReport, StageTimings};
pub use model::{
    Activation, CgmrModel, CgmrRollout, CgmrScratch, ContractedField, MODEL_KIND, SteadyStateField,
};
pub use scales::{DT_PER_SAMPLE_INTERVAL, GAMMA_PER_TIME_SCALE, RATE_PER_TIME_SCALE, Scales};
