//! What most programs need, in one import: `use cgmr::prelude::*;`.
//!
//! Demonstrations and their CSV files, the learning settings and report, the model and its
//! rollouts, the rollout settings, regions, gain and measure settings, metrics, and the
//! errors (the facade's [`Error`] first).

// Demonstrations and files.
pub use cgmr_data::{Demonstration, NamedDemonstration, parse_csv, read_csv, write_csv};

// Learning.
pub use cgmr_gmm::{ComponentScore, Criterion, EmConfig, Scaling};
pub use cgmr_sim::{CgmrConfig, CgmrConfigBuilder, LearnReport, Scales, StageTimings};

// The model and running it.
pub use cgmr_core::{
    DynamicalSystem, Integrator, Outcome, RolloutConfig, RolloutConfigBuilder, Tolerance,
    Trajectory, VectorField,
};
pub use cgmr_sim::{Activation, CgmrModel, CgmrRollout, Controller, Tick};

// Regions.
pub use cgmr_region::{DemonstrationArea, Region, Regions, TargetBall};

// Gains and matrix measures.
pub use cgmr_contraction::{GainConfig, GainConfigBuilder, GainRule, Measure, Weights};

// Metrics. The trajectory view they read is `cgmr::eval::Trajectory` (named apart from
// the rollout `Trajectory` above).
pub use cgmr_eval::{
    Summary, VelocityErrorAccumulator, dtw_area, dtw_distance, swept_error_area, velocity_error,
};

// Errors.
pub use crate::Error;
pub use cgmr_contraction::ContractionError;
pub use cgmr_core::CoreError;
pub use cgmr_data::DataError;
pub use cgmr_eval::EvalError;
pub use cgmr_gmm::GmmError;
pub use cgmr_region::RegionError;
pub use cgmr_sim::SimError;
