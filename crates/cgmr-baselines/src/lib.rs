//! # cgmr-baselines
//!
//! The Lyapunov-based baselines the C-GMR paper compares with, as their authors' MATLAB
//! code formulates them (rewritten, not translated; `docs/baselines.md` lists what the
//! original does and every remaining difference):
//!
//! - [`SedsConfig`] / [`SedsModel`]: SEDS (Khansari-Zadeh & Billard, IEEE T-RO 2011), a
//!   Gaussian mixture on `(x, xdot)` whose regression is globally asymptotically stable at
//!   the target, learned from a deformed EM solution by L-BFGS on the likelihood or the
//!   velocity MSE with the stability constraints built into the parametrisation, and
//!   verified on the result.
//! - [`ClfConfig`] / [`Wsaqf`] / [`ClfDmField`] / [`Correction`]: SEDS-II / CLF-DM
//!   (Khansari-Zadeh & Billard, RAS 2014), a learned control Lyapunov function (WSAQF,
//!   CLF0 or CLF3) and a GMR field corrected at run time by the smallest input that keeps
//!   `Vdot <= -rho(x)`, optionally with the original's per-step rescaling.
//!
//! Both fields implement [`cgmr_core::VectorField`], like C-GMR.
//!
//! ```
//! use cgmr_baselines::{ClfConfig, ClfDmField, SedsConfig};
//! use cgmr_data::{joint_matrix, synthetic::SyntheticConfig};
//! use cgmr_gmm::EmConfig;
//! use cgmr_core::{RolloutConfig, rollout};
//!
//! // Three made-up demonstrations of a curved approach to the origin, 3 s at 30 ms.
//! let demos = SyntheticConfig::builder().samples(100).dt(0.03).scale(10.0).build()?.generate()?;
//! let data = joint_matrix(&demos)?;
//! let (em, _) = EmConfig::builder(3).build()?.fit(4, &data)?;
//!
//! let (seds, report) = SedsConfig::builder().build()?.learn(&demos, &em)?;
//! assert!(report.max_eigenvalue < 0.0);
//! let config = RolloutConfig::builder().max_time(30.0).build()?;
//! assert!(rollout(&seds, &[-40.0, 25.0], seds.target(), &config)?.converged());
//!
//! let clf_config = ClfConfig::builder().asymmetric_parts(0).build()?;
//! let (energy, report) = clf_config.learn(&demos)?;
//! assert!(energy.value(&[5.0, 5.0]) > 0.0);
//! let field = ClfDmField::new(em.regression(2)?, energy, report.correction)?;
//! assert!(rollout(&field, demos[0].start(), field.target(), &config)?.converged());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod clf;
mod clfdm;
mod error;
mod linalg;
mod optim;
mod seds;
mod training;

pub use clf::{
    ClfConfig, ClfConfigBuilder, ClfReport, DEFAULT_CLF_MAX_ITER, DEFAULT_EIGENVALUE_FLOOR,
    DEFAULT_KAPPA0_RELATIVE, DEFAULT_RHO0_RELATIVE, Wsaqf,
};
pub use clfdm::{ClfDmField, ClfDmScratch, Correction, ORIGINAL_KAPPA0, ORIGINAL_RHO0};
pub use error::BaselineError;
pub use optim::Stop;
pub use seds::{
    DEFAULT_SEDS_MAX_ITER, Initialisation, Objective, SEDS_CONSTRAINT_TOLERANCE, SedsConfig,
    SedsConfigBuilder, SedsModel, SedsReport,
};
