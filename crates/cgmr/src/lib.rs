//! # cgmr
//!
//! Contracting GMR (C-GMR): learn a robot's point-to-point motion from a few
//! demonstrations as a Gaussian mixture regression, stabilised by a controller from
//! contraction theory so that it reaches its target from anywhere.
//!
//! This crate is the front door: one dependency, one import (`use cgmr::prelude::*`), one
//! error type ([`Error`], which every crate's error converts into). The crates behind it
//! stay usable alone; here they are modules:
//!
//! | module | crate | what it holds |
//! |---|---|---|
//! | [`core`] | `cgmr-core` | shared vocabulary: input errors, vector fields, integrators, rollouts, the `DynamicalSystem` trait |
//! | [`data`] | `cgmr-data` | demonstrations, the CSV format, the LASA reader |
//! | [`gmm`] | `cgmr-gmm` | Gaussian mixtures, EM, BIC/AIC, GMR, model files |
//! | [`contraction`] | `cgmr-contraction` | matrix measures, stabilising gains |
//! | [`region`] | `cgmr-region` | the demonstration area `D_r`, the target ball `B_r` |
//! | [`sim`] | `cgmr-sim` | the C-GMR model: learning, rollouts, save/load |
//! | [`eval`] | `cgmr-eval` | metrics: DTW, area, SEA, V_e, statistics |
//! | `baselines` | `cgmr-baselines` | SEDS and SEDS-II (feature `baselines`) |
//!
//! The method is described in `docs/method.md` of the repository; the `cgmr` command line
//! (crate `cgmr-cli`) does the same without code.
//!
//! ```
//! use cgmr::data::synthetic::SyntheticConfig;
//! use cgmr::prelude::*;
//!
//! // Three demonstrations of a curved approach to (5, -2), made up here; yours would come
//! // from `read_csv`.
//! let demos = SyntheticConfig::builder()
//!     .target(vec![5.0, -2.0])
//!     .build()?
//!     .generate()?;
//!
//! let (model, report) = CgmrConfig::builder().components(1..=5).build()?.learn(&demos)?;
//! assert!(report.certified_rate > 0.0);
//!
//! // From a demonstration's start, and from far away: both reach the target.
//! for start in [demos[0].start(), &[-300.0, 800.0][..]] {
//!     let rollout = model.rollout(start, &RolloutConfig::default())?;
//!     assert!(rollout.trajectory.converged());
//! }
//!
//! // One error type for every crate: a start of the wrong dimension is a `CoreError`.
//! let error = Error::from(model.rollout(&[1.0, 2.0, 3.0], &RolloutConfig::default()).unwrap_err());
//! assert!(matches!(error, Error::Core(CoreError::DimensionMismatch { .. })));
//! # Ok::<(), cgmr::Error>(())
//! ```
#![warn(missing_docs)]

pub mod data;
mod error;
pub mod prelude;

pub use error::Error;

pub use cgmr_contraction as contraction;
pub use cgmr_core as core;
pub use cgmr_eval as eval;
pub use cgmr_gmm as gmm;
pub use cgmr_region as region;
pub use cgmr_sim as sim;

#[cfg(feature = "baselines")]
pub use cgmr_baselines as baselines;

/// The README's Rust examples, compiled (and run) as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
