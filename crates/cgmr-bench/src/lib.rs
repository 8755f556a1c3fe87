//! # cgmr-bench
//!
//! The LASA benchmark harness (protocol and results: `docs/benchmark.md`): every method row
//! learned from one shared fit per (motion, seed), each demonstration reproduced and
//! measured with the `cgmr-eval` metrics, and global convergence checked from a grid.
//!
//! - [`BenchConfig`] (built by [`BenchConfigBuilder`]) holds the settings; `run` executes
//!   the (motion x seed) jobs in parallel into a [`BenchOutput`]: the serialisable
//!   [`BenchReport`] (records, per-row summaries, [`BenchReport::to_markdown`]) and the
//!   data the figures need ([`MotionFigure`]).
//! - [`Method`] names the rows; [`Method::train`] turns a [`SharedFit`] into a
//!   [`TrainedMethod`], whose system is a `Box<dyn cgmr_core::DynamicalSystem>`: the one
//!   trait a new method implements to join the benchmark.
//! - The global-convergence check is `cgmr_eval::check_convergence` over
//!   `cgmr_eval::grid_starts`.
//!
//! ```
//! use cgmr_bench::{BenchConfig, Method};
//!
//! let config = BenchConfig::builder()
//!     .motions(&["Angle", "Sshape"])
//!     .methods(&[Method::Gmr, Method::Cgmr])
//!     .runs(2)
//!     .build()?;
//! assert_eq!(config.job_count(), 4);
//! // `config.run(&config.load_motions(lasa_dir)?, &|| {})?` runs it.
//! # Ok::<(), cgmr_bench::BenchError>(())
//! ```
#![warn(missing_docs)]

mod ablation;
mod error;
mod harness;
mod methods;
mod report;

pub use error::{BenchError, RowError};
pub use harness::{BenchConfig, BenchConfigBuilder, BenchOutput, MotionFigure};
pub use methods::{FitSettings, Idea, Method, SharedFit, TrainedMethod};
pub use report::{
    BenchReport, ConvergenceRecord, FailureRecord, Records, ReproductionRecord, RowSummary,
    RunRecord, SettingsRecord, TimingRecord,
};
