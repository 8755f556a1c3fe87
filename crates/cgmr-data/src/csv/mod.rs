//! The CSV format for users' own demonstrations (described in `datasets/README.md`).
//!
//! ```text
//! # comment lines start with '#'; blank lines are skipped
//! demo,t,x1,x2,v1,v2
//! a,0.0,1.0,2.0,-1.0,-2.0
//! a,0.1,0.9,1.8,-1.0,-2.0
//! ```
//!
//! The header is `demo,t,x1,...,xm` optionally followed by `v1,...,vm`; `m` is inferred
//! from it (at most [`MAX_DIM`]). Rows with the same `demo` id (any text without commas) form one
//! demonstration, in file order; demonstrations keep the order of their first row, and an
//! id may not reappear after another demonstration has started. Without velocity columns
//! the velocities are the forward differences of the positions (last one zero, see
//! [`Demonstration::from_positions`]). Fields are split on commas and trimmed: there is no
//! quoting, so ids cannot contain commas. Numbers are anything Rust's `f64` parser takes;
//! non-finite values are rejected by validation.
//!
//! Input is UTF-8; a leading byte-order mark is skipped, and lines may end in `\n`,
//! `\r\n` or `\r` alone. A file is at most [`MAX_FILE_BYTES`] long and holds at most
//! [`MAX_VALUES`] numbers (time stamps, positions and velocities, computed ones included):
//! beyond either, reading stops with a typed error. Parsing is linear in the input.

mod lines;
mod parse;

use std::io::Write;
use std::path::Path;

use crate::bounded_read::read_bounded;
use crate::demonstration::Demonstration;
use crate::error::DataError;
use crate::joint::common_dim;

/// Largest file [`read_csv`] accepts.
pub const MAX_FILE_BYTES: u64 = 256 << 20;
/// Most numbers one input may hold: time stamps, positions and velocities together
/// (`1 + 2 m` per sample, whether the velocities are read or computed), 128 MiB as `f64`.
pub const MAX_VALUES: u64 = 16 << 20;
/// Largest dimension `m` of the positions.
pub const MAX_DIM: usize = 256;

/// A demonstration read from CSV, with its `demo` id.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedDemonstration {
    /// The `demo` column's value.
    pub id: String,
    /// The samples.
    pub demonstration: Demonstration,
}

/// Reads a CSV file of demonstrations.
///
/// # Errors
/// [`DataError::Io`] if the file cannot be read, [`DataError::FileTooLarge`] beyond
/// [`MAX_FILE_BYTES`], otherwise as [`parse_csv`] with the path filled in (a line that is
/// not UTF-8 is [`crate::CsvProblem::NotUtf8`] on that line).
pub fn read_csv(path: impl AsRef<Path>) -> Result<Vec<NamedDemonstration>, DataError> {
    let path = path.as_ref();
    let bytes = read_bounded(path, MAX_FILE_BYTES)?;
    parse::parse(&bytes, Some(path))
}

/// Parses CSV text of demonstrations.
///
/// # Errors
/// [`DataError::Csv`] naming the line and the [`crate::CsvProblem`]; a demonstration that
/// fails validation gives [`crate::CsvProblem::InvalidDemonstration`] on the line of the
/// offending sample.
pub fn parse_csv(text: &str) -> Result<Vec<NamedDemonstration>, DataError> {
    parse::parse(text.as_bytes(), None)
}

/// Writes demonstrations as CSV with ids `0, 1, ...` and velocity columns, so that
/// [`parse_csv`] returns them exactly (numbers use Rust's shortest round-trip form).
///
/// # Errors
/// [`DataError::NoDemonstrations`] for an empty slice, [`DataError::MixedDimensions`] if
/// the dimensions differ, [`DataError::Io`] if writing fails.
pub fn write_csv(demos: &[Demonstration], mut writer: impl Write) -> Result<(), DataError> {
    let dim = common_dim(demos)?;
    let io = |source| DataError::Io { path: None, source };
    let mut header = String::from("demo,t");
    for prefix in ["x", "v"] {
        for c in 1..=dim {
            header.push_str(&format!(",{prefix}{c}"));
        }
    }
    writeln!(writer, "{header}").map_err(io)?;
    let mut row = String::new();
    for (id, demo) in demos.iter().enumerate() {
        for i in 0..demo.len() {
            row.clear();
            row.push_str(&format!("{id},{}", demo.times()[i]));
            for value in demo.position(i).iter().chain(demo.velocity(i)) {
                row.push_str(&format!(",{value}"));
            }
            writeln!(writer, "{row}").map_err(io)?;
        }
    }
    writer.flush().map_err(io)
}

impl NamedDemonstration {
    /// Splits into `(id, demonstration)`.
    pub fn into_parts(self) -> (String, Demonstration) {
        (self.id, self.demonstration)
    }
}

#[cfg(test)]
mod tests;
