//! The error type of the crate.

/// Everything that can go wrong when building, fitting, querying or decoding a mixture.
///
/// Variants carry the index or size that is at fault, so a caller can report it precisely.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GmmError {
    /// A dimension of zero was given.
    #[error("the dimension must be at least 1")]
    ZeroDimension,
    /// A mixture needs at least one component.
    #[error("the number of components must be at least 1")]
    NoComponents,
    /// The dimension exceeds [`crate::MAX_DIM`].
    #[error("dimension {dim} exceeds the supported maximum of {max}")]
    TooManyDimensions {
        /// The dimension given.
        dim: usize,
        /// The cap, [`crate::MAX_DIM`].
        max: usize,
    },
    /// The number of components exceeds [`crate::MAX_COMPONENTS`].
    #[error("{components} components exceed the supported maximum of {max}")]
    TooManyComponents {
        /// The number of components given.
        components: usize,
        /// The cap, [`crate::MAX_COMPONENTS`].
        max: usize,
    },
    /// A slice or vector has the wrong length.
    #[error("{what} has length {actual}, expected {expected}")]
    LengthMismatch {
        /// What the slice holds.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// A NaN or infinite value.
    #[error("{what} holds a non-finite value at index {index}")]
    NonFinite {
        /// What the value belongs to.
        what: &'static str,
        /// Flat index of the first non-finite value.
        index: usize,
    },
    /// A mixture weight is negative or not finite.
    #[error("weight of component {component} is {value}, expected a finite value >= 0")]
    InvalidWeight {
        /// The component.
        component: usize,
        /// Its weight.
        value: f64,
    },
    /// The weights do not sum to one (within 1e-6).
    #[error("the weights sum to {sum}, expected 1")]
    WeightsNotNormalised {
        /// Their sum.
        sum: f64,
    },
    /// A covariance matrix is not symmetric (relative tolerance 1e-9).
    #[error("covariance of component {component} is not symmetric")]
    AsymmetricCovariance {
        /// The component.
        component: usize,
    },
    /// A quantity derived from valid parameters (a regression slope or offset, a conditional
    /// covariance, a log-normaliser) is not finite: the parameters' scale overflows double
    /// precision.
    #[error("the {quantity} of component {component} is not finite; rescale the data")]
    NonFiniteDerived {
        /// The component.
        component: usize,
        /// Which quantity, e.g. `"regression offset"`.
        quantity: &'static str,
    },
    /// A covariance matrix is not positive definite: its Cholesky factorisation failed.
    #[error("covariance of component {component} is not positive definite")]
    SingularCovariance {
        /// The component.
        component: usize,
    },
    /// Conditioning needs `0 < input_dim < dim`.
    #[error("cannot condition a {dim}-dimensional mixture on its first {input_dim} dimensions")]
    InvalidInputDimension {
        /// The number of input dimensions asked for.
        input_dim: usize,
        /// The dimension of the mixture.
        dim: usize,
    },
    /// A fit was asked for on a data set with no samples.
    #[error("the data set has no samples")]
    NoSamples,
    /// Fewer samples than components.
    #[error("{samples} samples cannot support {components} components")]
    TooFewSamples {
        /// Number of samples given.
        samples: usize,
        /// Number of components asked for.
        components: usize,
    },
    /// Standardisation needs every dimension of the data to vary.
    #[error(
        "dimension {dimension} of the data is constant, so it cannot be standardised; drop it or fit without standardisation"
    )]
    ZeroVariance {
        /// The constant dimension.
        dimension: usize,
    },
    /// The groups of a [`Scaling::Groups`](crate::Scaling::Groups) are empty, hold an empty
    /// group, or do not add up to the data's dimension.
    #[error("scaling groups {groups:?} do not split the data's {dim} dimensions")]
    InvalidScaling {
        /// The group sizes given.
        groups: Vec<usize>,
        /// The data's dimension.
        dim: usize,
    },
    /// A per-dimension affine map has a scale that is zero or not finite, or an offset that
    /// is not finite.
    #[error("the affine map's {what} of dimension {dimension} is {value}")]
    InvalidAffineMap {
        /// `"scale"` or `"offset"`.
        what: &'static str,
        /// The dimension.
        dimension: usize,
        /// The value given.
        value: f64,
    },
    /// A configuration value is out of its range (see the builder's documentation).
    #[error("invalid configuration: {parameter} = {value}")]
    InvalidConfig {
        /// The parameter's name, as in the builder.
        parameter: &'static str,
        /// The value given.
        value: f64,
    },
    /// The demonstration lengths of a time-segment initialisation do not add up to the data.
    #[error("the demonstration lengths add up to {total} samples, but the data has {samples}")]
    SegmentLengthsMismatch {
        /// Sum of the lengths given.
        total: usize,
        /// Number of samples in the data.
        samples: usize,
    },
    /// The demonstration lengths of a time-segment initialisation add up to more than
    /// `usize::MAX`.
    #[error("the demonstration lengths add up to more than {max} samples", max = usize::MAX)]
    SegmentLengthsOverflow,
    /// A demonstration is too short to be cut into one segment per component.
    #[error(
        "demonstration {demonstration} has {length} samples, fewer than the {components} components"
    )]
    SegmentTooShort {
        /// Index of the demonstration.
        demonstration: usize,
        /// Its length in samples.
        length: usize,
        /// Number of components (segments) asked for.
        components: usize,
    },
    /// An empty range of component counts was given to model selection.
    #[error("the component range {start}..={end} is empty")]
    EmptyRange {
        /// First value of the range.
        start: usize,
        /// Last value of the range.
        end: usize,
    },
    /// A component kept collapsing (no responsibility or a singular covariance) even after
    /// being re-seeded; typically degenerate data with `reg_covar = 0`.
    #[error(
        "component {component} collapsed and could not be re-seeded; the data may be degenerate (identical samples or a lower-dimensional subspace): use reg_covar > 0"
    )]
    CollapsedComponent {
        /// The component.
        component: usize,
    },
    /// The data's scale overflows double precision (squared deviations or the
    /// log-likelihood became infinite); rescale the data.
    #[error(
        "the data's scale overflows double precision at EM iteration {iteration}; rescale the data"
    )]
    NumericalOverflow {
        /// The EM iteration (0 = the initialisation).
        iteration: usize,
    },
    /// Fitting one of the component counts of a model selection failed.
    #[error("fitting {n_components} components failed: {source}")]
    SelectionFailed {
        /// The component count whose fit failed.
        n_components: usize,
        /// Why.
        source: Box<GmmError>,
    },
    /// A model file or buffer is larger than the decoder accepts.
    #[error("model data of {size} bytes exceeds the limit of {limit} bytes")]
    TooLarge {
        /// Its size in bytes.
        size: u64,
        /// The limit in bytes.
        limit: u64,
    },
    /// Model data shorter than its fixed header.
    #[error("model data of {length} bytes is shorter than the {header}-byte header")]
    Truncated {
        /// Its length in bytes.
        length: usize,
        /// The header length.
        header: usize,
    },
    /// The data does not start with the model magic number: not a cgmr model.
    #[error("not a cgmr model: the magic number is missing")]
    BadMagic,
    /// The model was written in a format version this build cannot read.
    #[error("model format version {found} is not supported (this build reads version {supported})")]
    UnsupportedVersion {
        /// Version in the data.
        found: u16,
        /// Version this build reads and writes.
        supported: u16,
    },
    /// The model data holds a different kind of model than the one asked for.
    #[error("the model data holds a {found} model, expected {expected}")]
    WrongKind {
        /// Kind tag in the data.
        found: crate::io::ModelKind,
        /// Kind tag asked for.
        expected: crate::io::ModelKind,
    },
    /// Bytes left over after the model payload.
    #[error("{count} unexpected bytes after the model payload")]
    TrailingBytes {
        /// Number of bytes left over.
        count: usize,
    },
    /// The model could not be encoded.
    #[error("cannot encode the model: {message}")]
    Encode {
        /// The encoder's message.
        message: String,
    },
    /// The model payload is corrupt: the decoder could not read it. (Parameters that decode
    /// but fail validation keep their own variant.)
    #[error("cannot decode the model: {message}")]
    Decode {
        /// The decoder's message.
        message: String,
    },
    /// Reading or writing a model file failed.
    #[error("cannot access model file {}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}
