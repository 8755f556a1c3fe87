//! # cgmr-sim
//!
//! The Contracting-GMR system of the paper, made usable: [`CgmrConfig::learn`] turns
//! demonstrations into a [`CgmrModel`] that reaches its target from anywhere; a
//! [`Controller`] runs it online, one allocation-free [`Controller::tick`] per control
//! period; [`CgmrModel::rollout`] simulates it (a controller driving a velocity-controlled
//! point).
//!
//! The controlled field is the paper's (6) with the target law of errata E3,
//! `xdot = f(x) + omega sum_k h^k(x) [U^k (x - x*) - (A^k x* + b^k)]`, where `f` is the GMR
//! field (1), `U^k` are diagonal gains certified by `max_k mu(A^k + U^k) <= -rate`
//! (`cgmr-contraction`), and `omega` follows the activation law (7): it tracks `c(x)` (0 in
//! the demonstration area `D_r`, 1 elsewhere; `cgmr-region`) until `t_max`, and is 1 from
//! then on. Every trajectory then converges to `x*` at the certified rate. Every default
//! with units (the rate, `gamma`, the rollout step) is derived from the demonstrations' own
//! time scale and sampling ([`Scales`], stored in the model). The model with a
//! fixed or steady-state `omega` is a [`ControlledField`], a `cgmr_core::VectorField` like
//! the plain [`GmrField`]. [`limits`] are the ranges every model is checked against, on
//! construction and when loaded from a file.
//!
//! ```
//! use cgmr_data::synthetic::SyntheticConfig;
//! use cgmr_sim::CgmrConfig;
//!
//! // Three made-up demonstrations of a curved approach to the origin from about (10, 5).
//! let demos = SyntheticConfig::default().generate()?;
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
//!
//! // Online: state in, commanded velocity out, every millisecond.
//! let mut x = [10.0, 5.0];
//! let mut controller = model.controller(&x)?;
//! let mut velocity = [0.0; 2];
//! for _ in 0..1000 {
//!     let tick = controller.tick(&x, 0.001, &mut velocity)?;
//!     assert!((0.0..=1.0).contains(&tick.omega));
//!     x[0] += 0.001 * velocity[0];
//!     x[1] += 0.001 * velocity[1];
//! }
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
pub use learn::{
    CgmrConfig, CgmrConfigBuilder, LearnReport, PLUS_ALPHA, PLUS_STALL_FRACTION, StageTimings,
};
pub use model::limits;
pub use model::{
    Activation, CgmrModel, CgmrRollout, CgmrScratch, ControlledField, Controller, MODEL_KIND,
    OmegaMode, Tick,
};
pub use scales::{DT_PER_SAMPLE_INTERVAL, GAMMA_PER_TIME_SCALE, RATE_PER_TIME_SCALE, Scales};
