//! # cgmr-eval
//!
//! Metrics and statistics for comparing reproductions of a learned dynamical system with
//! the demonstrations, and the LASA benchmark harness built on them.
//!
//! - Dynamic time warping in any dimension: [`dtw_distance`] (DTWD) and [`dtw_path`]
//!   (the alignment, [`DtwAlignment`]).
//! - Per-reproduction metrics on a [`Trajectory`] view: the area after DTW ([`dtw_area`]),
//!   the swept error area ([`swept_error_area`]), the velocity error V_e
//!   ([`velocity_error`], [`VelocityErrorAccumulator`]), [`final_distance`], [`duration`].
//! - Statistics: [`quantile`] (type 7) and [`Summary`] (median, 10% / 90% quantiles).
//! - The LASA benchmark harness: [`BenchConfig`] runs the [`Method`] rows over
//!   (motion x seed) jobs in parallel into a [`BenchReport`] (protocol: `docs/benchmark.md`),
//!   with the global-convergence check [`check_convergence`] over [`grid_starts`].
//!
//! Trajectories are row-major `&[f64]` of `n * dim` values, validated once by
//! [`Trajectory::new`]. Every bad input gives an [`EvalError`]. Exact definitions and
//! units: `docs/metrics.md`.
//!
//! ```
//! use cgmr_eval::{Summary, Trajectory, dtw_area, dtw_distance};
//!
//! // Two horizontal segments of length 2, one unit apart; the second is sampled slower.
//! let lower = Trajectory::new(&[0.0, 0.0, 1.0, 0.0, 2.0, 0.0], 2)?;
//! let upper = Trajectory::new(&[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0], 2)?;
//! assert_eq!(dtw_distance(lower, upper)?, 4.0); // four matched pairs, each 1 apart
//! assert!((dtw_area(lower, upper)? - 2.0).abs() < 1e-12); // length x gap
//!
//! let summary = Summary::from_values(&[3.0, 1.0, 2.0])?;
//! assert_eq!(summary.median, 2.0);
//! # Ok::<(), cgmr_eval::EvalError>(())
//! ```
#![warn(missing_docs)]

mod bench_error;
mod convergence;
mod dtw;
mod error;
mod harness;
mod methods;
mod metrics;
mod report;
mod stats;

pub use bench_error::{BenchError, RowError};
pub use convergence::{
    ConvergenceCheck, GRID_BOX_SCALE, StopPoint, check_convergence, data_diagonal, grid_starts,
};
pub use harness::{BenchConfig, BenchConfigBuilder, BenchOutput, MotionFigure};
pub use methods::{FitSettings, Method, SharedFit, TrainedMethod};
pub use report::{
    BenchReport, ConvergenceRecord, FailureRecord, Records, ReproductionRecord, RowSummary,
    RunRecord, SettingsRecord, TimingRecord,
};

pub use dtw::{DtwAlignment, dtw_distance, dtw_path};
pub use error::{EvalError, Input, Metric};
pub use metrics::{
    Trajectory, VelocityErrorAccumulator, dtw_area, duration, final_distance, swept_error_area,
    velocity_error,
};
pub use stats::{Summary, quantile};
