//! The crate's error type and the structured descriptions it carries.

use std::fmt;
use std::path::{Path, PathBuf};

/// Which quantity of a demonstration a value or length belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Field {
    /// A time stamp.
    Time,
    /// A coordinate of a position.
    Position {
        /// Index of the coordinate, `0..dim`.
        coordinate: usize,
    },
    /// A coordinate of a velocity.
    Velocity {
        /// Index of the coordinate, `0..dim`.
        coordinate: usize,
    },
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Time => write!(f, "time"),
            Field::Position { coordinate } => write!(f, "position coordinate {coordinate}"),
            Field::Velocity { coordinate } => write!(f, "velocity coordinate {coordinate}"),
        }
    }
}

/// Which flat array of a demonstration has the wrong length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Array {
    /// The `n * dim` positions.
    Positions,
    /// The `n * dim` velocities.
    Velocities,
}

impl fmt::Display for Array {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Array::Positions => write!(f, "positions"),
            Array::Velocities => write!(f, "velocities"),
        }
    }
}

/// What is wrong with a CSV input (see [`DataError::Csv`]).
#[derive(Debug)]
#[non_exhaustive]
pub enum CsvProblem {
    /// The input has no header line (it is empty or holds only comments).
    MissingHeader,
    /// A header column is not the one the format requires at that place.
    BadHeaderColumn {
        /// Zero-based column index.
        column: usize,
        /// What the format expects there, e.g. `x1` or `v2`.
        expected: String,
        /// What the header holds.
        found: String,
    },
    /// The header has no position columns (`demo,t` alone).
    NoPositionColumns,
    /// A data row has a different number of fields than the header.
    WrongFieldCount {
        /// Fields in the header.
        expected: usize,
        /// Fields in this row.
        found: usize,
    },
    /// A field is not a number.
    BadNumber {
        /// Zero-based column index.
        column: usize,
        /// The offending text.
        text: String,
    },
    /// The `demo` field is empty.
    EmptyDemoId,
    /// A demonstration id appears again after another demonstration started.
    DemoReappears {
        /// The id.
        demo: String,
        /// Line on which its earlier block started.
        first_line: usize,
    },
    /// The header is followed by no data rows.
    NoData,
    /// The line is not valid UTF-8.
    NotUtf8 {
        /// One-based byte of the line where the invalid sequence starts.
        byte: usize,
    },
    /// The header has more position columns than [`crate::csv::MAX_DIM`].
    TooManyDimensions {
        /// The limit.
        limit: usize,
    },
    /// The input holds more numbers than [`crate::csv::MAX_VALUES`] (time stamps,
    /// positions and velocities together); the line is the first one beyond.
    TooManyValues {
        /// The limit.
        limit: u64,
    },
    /// A demonstration's samples are invalid; the line is that of the offending sample
    /// (or of the demonstration's first row when the problem is not tied to one sample).
    InvalidDemonstration {
        /// The demonstration id.
        demo: String,
        /// The validation error.
        source: Box<DataError>,
    },
}

impl fmt::Display for CsvProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CsvProblem::MissingHeader => {
                write!(
                    f,
                    "no header line (expected `demo,t,x1,...,xm[,v1,...,vm]`)"
                )
            }
            CsvProblem::BadHeaderColumn {
                column,
                expected,
                found,
            } => write!(
                f,
                "header column {} is `{}`, expected `{}`",
                column + 1,
                Escaped(found),
                Escaped(expected)
            ),
            CsvProblem::NoPositionColumns => write!(f, "header has no position columns x1..xm"),
            CsvProblem::WrongFieldCount { expected, found } => {
                write!(f, "row has {found} fields, the header has {expected}")
            }
            CsvProblem::BadNumber { column, text } => {
                write!(
                    f,
                    "field {} `{}` is not a number",
                    column + 1,
                    Escaped(text)
                )
            }
            CsvProblem::EmptyDemoId => write!(f, "empty demo id"),
            CsvProblem::DemoReappears { demo, first_line } => write!(
                f,
                "demo `{}` (started on line {first_line}) reappears after another demo",
                Escaped(demo)
            ),
            CsvProblem::NoData => write!(f, "no data rows after the header"),
            CsvProblem::NotUtf8 { byte } => {
                write!(f, "not valid UTF-8 (from byte {byte} of the line)")
            }
            CsvProblem::TooManyDimensions { limit } => {
                write!(f, "header has more than {limit} position columns")
            }
            CsvProblem::TooManyValues { limit } => write!(
                f,
                "more than {limit} numbers (time stamps, positions and velocities) in the input"
            ),
            CsvProblem::InvalidDemonstration { demo, source } => {
                write!(f, "demo `{}`: {source}", Escaped(demo))
            }
        }
    }
}

/// What is wrong with a MAT-file (see [`DataError::Mat`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum MatProblem {
    /// The input ends before a structure that must be there is complete.
    Truncated {
        /// Bytes the structure needs.
        needed: u64,
        /// Bytes left in the input (or in the enclosing element).
        available: u64,
    },
    /// The 128-byte header does not start with `MATLAB`.
    NotMatFile,
    /// The file is big-endian (`MI`); only little-endian files (`IM`) are read.
    BigEndian,
    /// The endianness indicator is neither `IM` nor `MI`.
    BadEndianIndicator {
        /// The two indicator bytes.
        bytes: [u8; 2],
    },
    /// The header version is not 0x0100 (0x0200 marks a v7.3 HDF5 file).
    UnsupportedVersion {
        /// The version field.
        version: u16,
    },
    /// A data element of a type this reader does not handle at this place.
    UnexpectedDataType {
        /// What the format requires here.
        expected: &'static str,
        /// The element's type number.
        found: u32,
    },
    /// A small data element claims more than 4 bytes.
    BadSmallElement {
        /// The claimed byte count.
        bytes: u32,
    },
    /// Decoding the input needs more memory than its budget
    /// ([`crate::mat5::memory_budget`]): inflated data and decoded values together.
    OverBudget {
        /// The budget of this input, in bytes.
        limit: u64,
    },
    /// A compressed element is not a valid zlib stream.
    BadCompression,
    /// A compressed element holds bytes after the end of its zlib stream.
    TrailingCompressedBytes {
        /// The number of unused bytes.
        bytes: u64,
    },
    /// A compressed element inside a compressed element.
    NestedCompression,
    /// Arrays nest deeper than the reader's limit.
    TooDeep {
        /// The depth limit.
        limit: usize,
    },
    /// An array class this reader does not handle (only double, cell and struct).
    UnsupportedClass {
        /// The class number from the array flags.
        class: u8,
    },
    /// A complex array (not needed for LASA, not supported).
    ComplexUnsupported,
    /// The dimensions element is malformed (fewer than 2, negative, or overflowing).
    BadDimensions,
    /// The number of stored values differs from the product of the dimensions.
    ValueCountMismatch {
        /// The product of the dimensions.
        expected: u64,
        /// The values stored.
        found: u64,
    },
    /// A byte count is not a multiple of the element size of its type.
    RaggedData {
        /// The byte count.
        bytes: u32,
        /// The size of one element of the type.
        element_size: u32,
    },
    /// A name is not valid UTF-8.
    BadName,
    /// The struct field-name block is malformed.
    BadFieldNames,
    /// An array element holds bytes after its last sub-element.
    TrailingBytes {
        /// The number of unused bytes.
        bytes: u64,
    },
}

impl fmt::Display for MatProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MatProblem::Truncated { needed, available } => {
                write!(f, "truncated: needs {needed} bytes, {available} available")
            }
            MatProblem::NotMatFile => write!(f, "not a MATLAB level-5 MAT-file"),
            MatProblem::BigEndian => write!(f, "big-endian MAT-files are not supported"),
            MatProblem::BadEndianIndicator { bytes } => {
                write!(f, "bad endianness indicator {bytes:02x?}")
            }
            MatProblem::UnsupportedVersion { version } => write!(
                f,
                "unsupported MAT-file version {version:#06x} (v7.3/HDF5 files are not read)"
            ),
            MatProblem::UnexpectedDataType { expected, found } => {
                write!(f, "expected {expected}, found data type {found}")
            }
            MatProblem::BadSmallElement { bytes } => {
                write!(f, "small data element claims {bytes} bytes (at most 4)")
            }
            MatProblem::OverBudget { limit } => write!(
                f,
                "decoding needs more than the {limit} bytes of memory allowed for this input"
            ),
            MatProblem::BadCompression => write!(f, "corrupt zlib stream"),
            MatProblem::TrailingCompressedBytes { bytes } => {
                write!(f, "{bytes} bytes after the end of the zlib stream")
            }
            MatProblem::NestedCompression => write!(f, "compressed element inside compressed data"),
            MatProblem::TooDeep { limit } => write!(f, "arrays nested deeper than {limit}"),
            MatProblem::UnsupportedClass { class } => write!(
                f,
                "unsupported array class {class} (only double, cell and struct are read)"
            ),
            MatProblem::ComplexUnsupported => write!(f, "complex arrays are not supported"),
            MatProblem::BadDimensions => write!(f, "malformed dimensions"),
            MatProblem::ValueCountMismatch { expected, found } => write!(
                f,
                "array holds {found} values, its dimensions need {expected}"
            ),
            MatProblem::RaggedData {
                bytes,
                element_size,
            } => write!(
                f,
                "{bytes} bytes is not a whole number of {element_size}-byte values"
            ),
            MatProblem::BadName => write!(f, "name is not valid UTF-8"),
            MatProblem::BadFieldNames => write!(f, "malformed struct field names"),
            MatProblem::TrailingBytes { bytes } => {
                write!(f, "{bytes} unused bytes at the end of an array")
            }
        }
    }
}

/// An item of a LASA file the loader looks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LasaItem {
    /// A top-level variable (`dt` or `demos`).
    Variable(&'static str),
    /// Element `index` (zero-based) of the `demos` cell array.
    Demo {
        /// Zero-based index into `demos`.
        index: usize,
    },
    /// A field of one demonstration's struct.
    DemoField {
        /// Zero-based index into `demos`.
        index: usize,
        /// The field name (`pos`, `t` or `vel`).
        field: &'static str,
    },
}

impl fmt::Display for LasaItem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LasaItem::Variable(name) => write!(f, "variable `{name}`"),
            LasaItem::Demo { index } => write!(f, "demos{{{}}}", index + 1),
            LasaItem::DemoField { index, field } => write!(f, "demos{{{}}}.{field}", index + 1),
        }
    }
}

/// What is wrong with the layout of a LASA file (see [`DataError::LasaLayout`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LasaProblem {
    /// The item is absent.
    Missing,
    /// The item has another kind than expected.
    WrongKind {
        /// The expected kind (`double`, `cell`, `1x1 struct`).
        expected: &'static str,
    },
    /// The item has unexpected dimensions.
    WrongShape {
        /// Its dimensions.
        dims: Vec<usize>,
    },
}

impl fmt::Display for LasaProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LasaProblem::Missing => write!(f, "missing"),
            LasaProblem::WrongKind { expected } => write!(f, "is not a {expected}"),
            LasaProblem::WrongShape { dims } => write!(f, "has unexpected dimensions {dims:?}"),
        }
    }
}

/// Every error of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// The dimension `m` is zero.
    #[error("dimension must be at least 1")]
    ZeroDimension,
    /// Fewer than 2 samples.
    #[error("a demonstration needs at least 2 samples, got {len}")]
    TooFewSamples {
        /// The number of samples given.
        len: usize,
    },
    /// A flat array's length is not `samples * dim`.
    #[error("{array} has {actual} values, expected {expected} (samples x dim)")]
    DimensionMismatch {
        /// The array.
        array: Array,
        /// `samples * dim` (saturating).
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// Demonstrations of different dimensions where one dimension is required.
    #[error("demonstration {index} has dimension {found}, expected {expected}")]
    MixedDimensions {
        /// Index of the offending demonstration.
        index: usize,
        /// Dimension of the first demonstration.
        expected: usize,
        /// Its dimension.
        found: usize,
    },
    /// A NaN or infinite value.
    #[error("non-finite {field} at sample {sample}")]
    NonFiniteValue {
        /// Zero-based sample index.
        sample: usize,
        /// Which value.
        field: Field,
    },
    /// `times[sample] <= times[sample - 1]`.
    #[error("time stamps not strictly increasing at sample {sample}")]
    TimeNotIncreasing {
        /// Zero-based index of the first sample not later than its predecessor.
        sample: usize,
    },
    /// A subsampling step of zero.
    #[error("subsampling step must be at least 1")]
    ZeroStep,
    /// A setting (of [`crate::synthetic::SyntheticConfig`]) outside its valid range.
    #[error("invalid setting `{setting}`: {reason}")]
    InvalidSetting {
        /// The setting's name.
        setting: &'static str,
        /// What it must be.
        reason: &'static str,
    },
    /// An empty list of demonstrations where at least one is needed.
    #[error("no demonstrations")]
    NoDemonstrations,
    /// Reading or writing a file failed.
    #[error("{}: {source}", show_path(path.as_deref()))]
    Io {
        /// The file, if the data came from one.
        path: Option<PathBuf>,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file is larger than the reader accepts.
    #[error("{}: file larger than {limit} bytes", show_path(Some(path)))]
    FileTooLarge {
        /// The file.
        path: PathBuf,
        /// The size limit.
        limit: u64,
    },
    /// Malformed CSV input.
    #[error("{}: line {line}: {problem}", show_path(path.as_deref()))]
    Csv {
        /// The file, if the input came from one.
        path: Option<PathBuf>,
        /// One-based line number.
        line: usize,
        /// What is wrong.
        problem: CsvProblem,
    },
    /// Malformed or unsupported MAT-file.
    #[error("{}: byte {offset}{}: {problem}", show_path(path.as_deref()), show_inflated(*inflated_offset))]
    Mat {
        /// The file, if the input came from one.
        path: Option<PathBuf>,
        /// Byte offset in the file; for data inside a compressed element, the offset of
        /// that element.
        offset: u64,
        /// For data inside a compressed element, the offset within its inflated bytes.
        inflated_offset: Option<u64>,
        /// What is wrong.
        problem: MatProblem,
    },
    /// Values that [`crate::mat5::encode`] cannot write.
    #[error("cannot encode as a MAT-file: {reason}")]
    CannotEncode {
        /// What is inconsistent or too large.
        reason: &'static str,
    },
    /// A name that is not one of [`crate::lasa::MOTIONS`].
    #[error("unknown LASA motion `{}`", Escaped(name))]
    UnknownMotion {
        /// The name given.
        name: String,
    },
    /// No LASA folder was named and the cache holds no motion file.
    #[error("LASA dataset not found: name a folder, set {}, or put the .mat files in {}", crate::lasa::DIR_ENV_VAR, show_cache(cache.as_deref()))]
    LasaNotFound {
        /// The cache searched ([`crate::lasa::cache_dir`]), if there is one.
        cache: Option<PathBuf>,
    },
    /// A named LASA folder does not exist.
    #[error("LASA folder {} (from {origin}) does not exist", dir.display())]
    LasaDirMissing {
        /// The folder.
        dir: PathBuf,
        /// Who named it.
        origin: crate::lasa::LasaDirSource,
    },
    /// A motion's file is not in the LASA folder.
    #[error("LASA file {}.mat not found in {}", Escaped(motion), dir.display())]
    LasaFileMissing {
        /// The motion.
        motion: String,
        /// The folder searched.
        dir: PathBuf,
    },
    /// A valid MAT-file that does not have the LASA layout.
    #[error("{}: {item} {problem}", show_path(path.as_deref()))]
    LasaLayout {
        /// The file, if the input came from one.
        path: Option<PathBuf>,
        /// The item concerned.
        item: LasaItem,
        /// What is wrong with it.
        problem: LasaProblem,
    },
    /// A LASA demonstration that fails validation.
    #[error("{}: demos{{{}}}: {source}", show_path(path.as_deref()), index + 1)]
    LasaDemonstration {
        /// The file, if the input came from one.
        path: Option<PathBuf>,
        /// Zero-based index into `demos`.
        index: usize,
        /// The validation error.
        #[source]
        source: Box<DataError>,
    },
}

/// Text from the input shown in a message: control characters (a stray `\r`, a NUL,
/// an escape sequence) are written escaped, so a message is always one clean line.
struct Escaped<'a>(&'a str);

impl fmt::Display for Escaped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in self.0.chars() {
            if c.is_control() {
                write!(f, "{}", c.escape_default())?;
            } else {
                write!(f, "{c}")?;
            }
        }
        Ok(())
    }
}

fn show_path(path: Option<&Path>) -> String {
    match path {
        Some(path) => path.display().to_string(),
        None => "<input>".to_owned(),
    }
}

fn show_cache(cache: Option<&Path>) -> String {
    match cache {
        Some(cache) => cache.display().to_string(),
        None => "a cache folder (set CGMR_LASA_CACHE)".to_owned(),
    }
}

fn show_inflated(offset: Option<u64>) -> String {
    match offset {
        Some(offset) => format!(" (inflated byte {offset})"),
        None => String::new(),
    }
}
