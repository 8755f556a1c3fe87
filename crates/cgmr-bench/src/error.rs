//! The error type of the benchmark harness.

use cgmr_baselines::BaselineError;
use cgmr_core::{CoreError, SystemError};
use cgmr_data::DataError;
use cgmr_sim::SimError;

use cgmr_eval::EvalError;

/// Everything that can stop a benchmark run, each naming what is wrong.
///
/// Separate from [`EvalError`] (the metrics' error) because a benchmark failure carries the
/// motion, seed and method it happened in; metric errors are wrapped with that context.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A motion name that the LASA dataset does not have.
    #[error("unknown LASA motion `{name}` (see `cgmr_data::lasa::MOTIONS`)")]
    UnknownMotion {
        /// The name given.
        name: String,
    },
    /// A method name that is not a benchmark row.
    #[error("unknown method `{name}` (available: {available})")]
    UnknownMethod {
        /// The name given.
        name: String,
        /// The accepted names, comma-separated.
        available: String,
    },
    /// The same motion or method was asked for twice.
    #[error("`{name}` is listed twice in the {list}")]
    Duplicate {
        /// The repeated name.
        name: String,
        /// Which list (`motions` or `methods`).
        list: &'static str,
    },
    /// An empty motion or method list.
    #[error("no {list} selected")]
    NothingSelected {
        /// Which list (`motions` or `methods`).
        list: &'static str,
    },
    /// A numeric setting out of range.
    #[error("setting `{setting}` is {value}, expected {expected}")]
    InvalidSetting {
        /// The setting's name.
        setting: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A configured motion was not among the loaded data.
    #[error("motion `{name}` was configured but not loaded")]
    MotionNotLoaded {
        /// The motion's name.
        name: String,
    },
    /// A motion has fewer demonstrations than requested.
    #[error("motion `{motion}` has {available} demonstrations, {requested} requested")]
    TooFewDemonstrations {
        /// The motion.
        motion: String,
        /// Demonstrations in the file.
        available: usize,
        /// Demonstrations asked for.
        requested: usize,
    },
    /// A motion's demonstrations are not all of one dimension.
    #[error("motion `{motion}`: demonstration {demo} has dimension {found}, expected {expected}")]
    MixedDimensions {
        /// The motion.
        motion: String,
        /// Index of the offending demonstration.
        demo: usize,
        /// The first demonstration's dimension.
        expected: usize,
        /// The dimension found.
        found: usize,
    },
    /// Loading a motion failed.
    #[error("loading motion `{motion}`: {source}")]
    Data {
        /// The motion.
        motion: String,
        /// The loader's error (names the file).
        source: Box<DataError>,
    },
    /// Learning, building or simulating a method failed.
    #[error("motion `{motion}`, seed {seed}, method {method}: {source}")]
    Method {
        /// The motion.
        motion: String,
        /// The run's seed.
        seed: u64,
        /// The method row.
        method: &'static str,
        /// The underlying error.
        source: Box<RowError>,
    },
    /// A metric could not be computed.
    #[error("motion `{motion}`, seed {seed}, method {method}: {source}")]
    Metric {
        /// The motion.
        motion: String,
        /// The run's seed.
        seed: u64,
        /// The method row.
        method: &'static str,
        /// The metric's error.
        source: Box<EvalError>,
    },
}

/// What a method row's learning or simulation can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RowError {
    /// From the C-GMR crates (learning, gains, rollouts).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// From a baseline's learning (SEDS, CLF-DM).
    #[error(transparent)]
    Baseline(#[from] BaselineError),
    /// A bad setting or input (rollout settings, a start).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// From a trained system's rollout or velocity evaluation.
    #[error(transparent)]
    System(SystemError),
}
