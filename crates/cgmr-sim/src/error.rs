//! The error type of the crate.

use cgmr_contraction::ContractionError;
use cgmr_core::CoreError;
use cgmr_data::DataError;
use cgmr_gmm::GmmError;
use cgmr_region::RegionError;

/// What can go wrong when learning, configuring, simulating or loading a C-GMR model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Learning needs at least one demonstration.
    #[error("no demonstrations were given")]
    NoDemonstrations,
    /// Demonstrations of different dimensions were mixed.
    #[error("demonstration {index} has dimension {actual}, expected {expected}")]
    DemonstrationDimension {
        /// Index of the offending demonstration.
        index: usize,
        /// Its dimension.
        actual: usize,
        /// The first demonstration's dimension.
        expected: usize,
    },
    /// A saved model is internally inconsistent.
    #[error("inconsistent model: {what}")]
    InconsistentModel {
        /// What does not fit.
        what: &'static str,
    },
    /// A model quantity lies outside the documented range that keeps its rollouts
    /// meaningful in floating point (`docs/limits.md`, [`crate::limits`]).
    #[error(
        "{what} is {value:e}, outside the supported range (limit {limit:e}; see docs/limits.md)"
    )]
    OutOfRange {
        /// The quantity, as a ratio to the scale it is measured against.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The limit it exceeds (an upper bound, or a lower bound where `what` says so).
        limit: f64,
    },
    /// A bad input: a dimension mismatch, a non-finite value, a setting out of range.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// From the demonstrations.
    #[error(transparent)]
    Data(#[from] DataError),
    /// From fitting or decoding the mixture.
    #[error(transparent)]
    Gmm(#[from] GmmError),
    /// From the gain computation.
    #[error(transparent)]
    Contraction(#[from] ContractionError),
    /// From the region construction.
    #[error(transparent)]
    Region(#[from] RegionError),
}
