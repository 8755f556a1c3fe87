//! # cgmr-eval
//!
//! Metrics and statistics for comparing reproductions of a learned dynamical system with
//! its demonstrations. Light: std, serde, `cgmr-core` and `cgmr-data`; the LASA benchmark
//! that uses them is the `cgmr-bench` crate.
//!
//! - The views the metrics read: [`Path`] (row-major points, validated once by
//!   [`Path::new`]) and [`TimedPath`] (a path with its sample times). Both borrow; a rollout
//!   is a [`cgmr_core::Trajectory`] ([`Path::of_trajectory`], [`TimedPath::of_trajectory`]).
//! - Dynamic time warping in any dimension: [`dtw_distance`] (DTWD, one rolling row) and
//!   [`dtw_path`] (the alignment, [`DtwAlignment`], 2 bits per cell).
//! - Per-reproduction metrics: the area after DTW ([`dtw_area`]), the swept error area of
//!   Khansari-Zadeh & Billard ([`swept_error_area`], samples paired by time),
//!   [`final_distance`], [`duration`], all at once in [`ReproductionMetrics`]; per motion the velocity error V_e
//!   ([`velocity_error`], [`VelocityErrorAccumulator`]).
//! - Global convergence: [`check_convergence`] of any `DynamicalSystem` from the
//!   [`grid_starts`] over [`GRID_BOX_SCALE`] times the demonstrations' bounding box.
//! - Statistics: [`quantile`] (type 7) and [`Summary`] (median, 10% / 90% quantiles).
//!
//! Every bad input gives an [`EvalError`]. Exact definitions and units: `docs/metrics.md`.
//!
//! ```
//! use cgmr_eval::{Path, Summary, dtw_area, dtw_distance, dtw_path};
//!
//! // Two horizontal segments of length 2, one unit apart; the second is sampled slower.
//! let lower = Path::new(2, &[0.0, 0.0, 1.0, 0.0, 2.0, 0.0])?;
//! let upper = Path::new(2, &[0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0])?;
//! assert_eq!(dtw_distance(lower, upper)?, 4.0); // four matched pairs, each 1 apart
//! assert_eq!(dtw_path(lower, upper)?.distance_per_pair(), 1.0);
//! assert!((dtw_area(lower, upper)? - 2.0).abs() < 1e-12); // length x gap
//!
//! let summary = Summary::from_values(&[3.0, 1.0, 2.0])?;
//! assert_eq!(summary.median, 2.0);
//! # Ok::<(), cgmr_eval::EvalError>(())
//! ```
#![warn(missing_docs)]

mod convergence;
mod dtw;
mod error;
mod geometry;
mod metrics;
mod path;
mod reproduction;
mod stats;
mod velocity;

pub use convergence::{
    ConvergenceCheck, DEFAULT_TOLERANCE_FRACTION, GRID_BOX_SCALE, MAX_GRID_STARTS, StopPoint,
    check_convergence, data_diagonal, grid_size, grid_starts,
};
pub use dtw::{DtwAlignment, MAX_ALIGNMENT_CELLS, dtw_distance, dtw_path};
pub use error::{EvalError, Input, Metric};
pub use metrics::{dtw_area, duration, final_distance, swept_error_area};
pub use path::{Path, TimedPath};
pub use reproduction::ReproductionMetrics;
pub use stats::{Summary, quantile};
pub use velocity::{VelocityErrorAccumulator, velocity_error};
