//! # cgmr-data
//!
//! Demonstrations for learning stable motions, and the ways to get them:
//!
//! - [`Demonstration`]: time stamps, positions and velocities in any dimension, validated
//!   once on construction (finite, at least 2 samples, consistent lengths, strictly
//!   increasing time).
//! - [`csv`]: the CSV format for users' own demonstrations (`demo,t,x1..xm[,v1..vm]`).
//! - [`lasa`]: the LASA Handwriting Dataset, read at run time from its original `.mat`
//!   files through [`mat5`], a strict reader (and writer) for the MAT-file subset LASA
//!   uses; [`lasa::find_dir`] is the one place that knows where the files are.
//! - [`synthetic`]: made-up demonstrations (2-D or 3-D, any size and scale) for examples,
//!   tests and benchmarks.
//! - [`joint_matrix`]: demonstrations as the `(x, xdot)` rows mixture models are fitted to.
//!
//! Every failure is a [`DataError`] saying what is wrong (and, for files, where). Every
//! reader caps what an input may cost (`docs/limits.md` lists the caps).
//!
//! ```
//! use cgmr_data::Demonstration;
//!
//! // Two-dimensional samples at t = 0, 0.5, 1 (positions are sample-major).
//! let demo = Demonstration::from_positions(
//!     vec![0.0, 0.5, 1.0],
//!     vec![2.0, 1.0, 1.0, 0.5, 0.0, 0.0],
//!     2,
//! )?;
//! // Forward differences, last velocity zero (the LASA convention).
//! assert_eq!(demo.velocity(0), &[-2.0, -1.0]);
//! assert_eq!(demo.velocity(2), &[0.0, 0.0]);
//! assert_eq!(demo.end(), &[0.0, 0.0]);
//! # Ok::<(), cgmr_data::DataError>(())
//! ```
#![warn(missing_docs)]

mod bounded_read;
pub mod csv;
mod demonstration;
mod error;
mod joint;
pub mod lasa;
pub mod mat5;
pub mod synthetic;

pub use csv::{NamedDemonstration, parse_csv, read_csv, write_csv};
pub use demonstration::Demonstration;
pub use error::{Array, CsvProblem, DataError, Field, LasaItem, LasaProblem, MatProblem};
pub use joint::{bounding_box, common_dim, joint_matrix};
pub use lasa::{LasaMotion, load_file, load_motion};
