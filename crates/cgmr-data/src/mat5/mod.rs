//! A small, strict reader for the subset of MATLAB level-5 MAT-files that LASA uses.
//!
//! Supported: little-endian files (`IM`), version 0x0100, top-level `miCOMPRESSED`
//! (zlib) and `miMATRIX` elements, small (packed) data elements, and the array classes
//! double (data stored as any real numeric type is converted to `f64`), cell and struct.
//! Everything else (big-endian files, v7.3/HDF5 files, char, sparse, integer-class,
//! complex or object arrays) is rejected with a [`MatProblem`] saying so.
//!
//! Every length read from the file is checked against the bytes actually present before
//! it is used, so a truncated or hostile file gives an error, never a panic. Memory is
//! bounded by one budget per parse, [`memory_budget`]: every allocation (inflated data,
//! array slots of cells and structs, dimensions, names, decoded numbers) is charged to it
//! before it is made, and it is proportional to the input (at most
//! [`BUDGET_PER_INPUT_BYTE`] times its size plus [`BUDGET_BASE_BYTES`], never more than
//! [`MAX_DECODED_BYTES`]). Files are capped at [`MAX_FILE_BYTES`], nesting at
//! [`MAX_DEPTH`]. Every check is linear in the input. `docs/limits.md` explains each value.

mod budget;
mod decode;
mod element;
mod encode;

use std::path::{Path, PathBuf};

pub use budget::memory_budget;
pub use encode::encode;

use crate::bounded_read::read_bounded;
use crate::error::{DataError, MatProblem};
use budget::Budget;
use decode::{inflate, top_level_matrix};
use element::{Fail, HEADER_BYTES, MI_COMPRESSED, Reader, check_header};

/// Largest file [`read`] accepts: 180 times the largest LASA file (about 365 KB).
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Most memory one parse may use, whatever the input's size.
pub const MAX_DECODED_BYTES: u64 = 256 << 20;
/// Bytes of memory a parse may use per byte of input (see [`memory_budget`]). A LASA
/// file decodes to about 2.3 times its size.
pub const BUDGET_PER_INPUT_BYTE: u64 = 32;
/// Bytes of memory any parse may use besides the per-byte allowance, so that small files
/// with a few compressible arrays still decode.
pub const BUDGET_BASE_BYTES: u64 = 1 << 20;
/// Deepest nesting of arrays (a top-level variable is depth 0).
pub const MAX_DEPTH: usize = 16;

/// A decoded array. Data and elements are in MATLAB's column-major order.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum MatValue {
    /// A real double array (also MATLAB's empty placeholder `[]`, as dims `[0, 0]`).
    Double {
        /// Dimensions (at least 2).
        dims: Vec<usize>,
        /// `dims.iter().product()` values, column-major.
        data: Vec<f64>,
    },
    /// A cell array.
    Cell {
        /// Dimensions (at least 2).
        dims: Vec<usize>,
        /// One value per cell, column-major.
        items: Vec<MatValue>,
    },
    /// A struct array.
    Struct {
        /// Dimensions (at least 2).
        dims: Vec<usize>,
        /// Each field's name and its value in every element (column-major).
        fields: Vec<(String, Vec<MatValue>)>,
    },
}

impl MatValue {
    /// The array's dimensions.
    pub fn dims(&self) -> &[usize] {
        match self {
            MatValue::Double { dims, .. }
            | MatValue::Cell { dims, .. }
            | MatValue::Struct { dims, .. } => dims,
        }
    }

    /// The data of a double array, `None` for other kinds.
    pub fn as_double(&self) -> Option<&[f64]> {
        match self {
            MatValue::Double { data, .. } => Some(data),
            _ => None,
        }
    }

    /// The items of a cell array, `None` for other kinds.
    pub fn as_cell(&self) -> Option<&[MatValue]> {
        match self {
            MatValue::Cell { items, .. } => Some(items),
            _ => None,
        }
    }

    /// Field `name` of element `element` of a struct array; `None` if this is not a
    /// struct, has no such field or no such element.
    pub fn field(&self, name: &str, element: usize) -> Option<&MatValue> {
        match self {
            MatValue::Struct { fields, .. } => fields
                .iter()
                .find(|(field, _)| field == name)
                .and_then(|(_, values)| values.get(element)),
            _ => None,
        }
    }
}

/// The variables of a MAT-file, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct MatFile {
    variables: Vec<(String, MatValue)>,
}

impl MatFile {
    /// The first variable called `name`.
    pub fn get(&self, name: &str) -> Option<&MatValue> {
        self.variables
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, value)| value)
    }

    /// All variables as `(name, value)`, in file order.
    pub fn variables(&self) -> &[(String, MatValue)] {
        &self.variables
    }

    /// Takes the variables out.
    pub fn into_variables(self) -> Vec<(String, MatValue)> {
        self.variables
    }
}

/// Reads and parses a MAT-file.
///
/// # Errors
/// [`DataError::Io`] if the file cannot be read, [`DataError::FileTooLarge`] beyond
/// [`MAX_FILE_BYTES`], otherwise as [`parse`] with the path filled in.
pub fn read(path: impl AsRef<Path>) -> Result<MatFile, DataError> {
    let path = path.as_ref();
    let bytes = read_bounded(path, MAX_FILE_BYTES)?;
    parse_bytes(&bytes, Some(path))
}

/// Parses the bytes of a MAT-file.
///
/// # Errors
/// [`DataError::Mat`] with the byte offset and the [`MatProblem`].
pub fn parse(bytes: &[u8]) -> Result<MatFile, DataError> {
    parse_bytes(bytes, None)
}

pub(crate) fn parse_bytes(bytes: &[u8], path: Option<&Path>) -> Result<MatFile, DataError> {
    let path: Option<PathBuf> = path.map(Path::to_path_buf);
    let in_file = |fail: Fail| DataError::Mat {
        path: path.clone(),
        offset: fail.at as u64,
        inflated_offset: None,
        problem: fail.problem,
    };
    check_header(bytes).map_err(in_file)?;
    let mut budget = Budget::for_input(bytes.len());
    let mut variables = Vec::new();
    let mut reader = Reader::new(bytes, HEADER_BYTES, 0);
    while reader.pos < bytes.len() {
        let element_at = reader.pos;
        let element = reader.element(false).map_err(in_file)?;
        match element.data_type {
            MI_COMPRESSED => {
                let in_inflated = |fail: Fail| DataError::Mat {
                    path: path.clone(),
                    offset: element_at as u64,
                    inflated_offset: Some(fail.at as u64),
                    problem: fail.problem,
                };
                let inflated = inflate(element.data, element_at, &mut budget).map_err(in_file)?;
                let mut inner = Reader::new(&inflated, 0, 0);
                while inner.pos < inflated.len() {
                    let inner_at = inner.pos;
                    let matrix = inner.element(true).map_err(in_inflated)?;
                    if matrix.data_type == MI_COMPRESSED {
                        return Err(in_inflated(Fail {
                            at: inner_at,
                            problem: MatProblem::NestedCompression,
                        }));
                    }
                    variables.push(
                        top_level_matrix(&matrix, inner_at, &mut budget).map_err(in_inflated)?,
                    );
                }
            }
            _ => variables
                .push(top_level_matrix(&element, element_at, &mut budget).map_err(in_file)?),
        }
    }
    Ok(MatFile { variables })
}
