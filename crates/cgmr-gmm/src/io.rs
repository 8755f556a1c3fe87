//! Model files: a fixed header, then the model's serde form encoded by bincode 2.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic `b"CGMRMODL"` |
//! | 8..10 | format version ([`FORMAT_VERSION`]) |
//! | 10..14 | model kind tag ([`ModelKind`]), e.g. `b"GMM_"` |
//! | 14.. | bincode 2 payload, standard configuration (variable-length integers) |
//!
//! Decoding never trusts the data: sizes above [`SIZE_LIMIT`] are refused before reading,
//! the header is checked field by field, bincode runs with the same byte limit (so a forged
//! length prefix cannot make it allocate more), and bytes left after the payload are an
//! error.
//!
//! Validation is a separate, explicit step with its own typed errors: the payload is a
//! plain parameter struct (e.g. [`MixtureParameters`]), decoded
//! as is, then checked by the model's own constructor. A type stored in model files
//! implements [`ModelFile`] (its kind tag, its parameter struct, its error type and the two
//! conversions) and gets [`encode_model`], [`decode_model`], [`save_model`] and
//! [`load_model`]; a NaN or an indefinite covariance written into a file then comes back as
//! the same error the constructor gives, not as a decoder message. Other crates store their
//! own models the same way with their own kind tag and error type (which must be able to
//! hold a [`GmmError`] for the container's failures), e.g. `ModelKind(*b"CGMR")`.
//! [`to_bytes`], [`from_bytes`], [`save`] and [`load`] are the container alone, for any
//! serde type.
//!
//! ```
//! use cgmr_gmm::GaussianMixture;
//! use cgmr_gmm::io;
//!
//! let model = GaussianMixture::new(1, vec![1.0], vec![0.5], vec![2.0])?;
//! let bytes = io::encode_model(&model)?;
//! let back: GaussianMixture = io::decode_model(&bytes)?;
//! assert_eq!(back, model);
//! # Ok::<(), cgmr_gmm::GmmError>(())
//! ```

use std::fmt;
use std::io::Read;
use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::{GaussianMixture, GmmError, MixtureParameters};

/// The first eight bytes of every model file.
pub const MAGIC: [u8; 8] = *b"CGMRMODL";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u16 = 1;
/// The largest model file or buffer accepted, in bytes (64 MiB).
pub const SIZE_LIMIT: usize = 64 * 1024 * 1024;
/// Length of the fixed header: magic, version, kind.
pub const HEADER_LEN: usize = 14;

/// A four-byte tag naming what a model file holds, checked when it is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ModelKind(pub [u8; 4]);

impl ModelKind {
    /// A [`GaussianMixture`].
    pub const MIXTURE: ModelKind = ModelKind(*b"GMM_");
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.iter().all(|b| b.is_ascii_graphic()) {
            // All bytes are ASCII, so this is valid UTF-8.
            let text: String = self.0.iter().map(|&b| char::from(b)).collect();
            write!(f, "\"{text}\"")
        } else {
            write!(f, "0x")?;
            self.0.iter().try_for_each(|b| write!(f, "{b:02x}"))
        }
    }
}

fn bincode_config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<SIZE_LIMIT>()
}

/// Encodes `value` as a model of the given `kind`: header then payload.
///
/// # Errors
/// [`GmmError::Encode`] if serde fails; [`GmmError::TooLarge`] if the result would exceed
/// [`SIZE_LIMIT`] (it could not be read back).
pub fn to_bytes<T: Serialize>(value: &T, kind: ModelKind) -> Result<Vec<u8>, GmmError> {
    let payload =
        bincode::serde::encode_to_vec(value, bincode_config()).map_err(|e| GmmError::Encode {
            message: e.to_string(),
        })?;
    let size = HEADER_LEN + payload.len();
    if size > SIZE_LIMIT {
        return Err(GmmError::TooLarge {
            size: size as u64,
            limit: SIZE_LIMIT as u64,
        });
    }
    let mut bytes = Vec::with_capacity(size);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&kind.0);
    bytes.extend_from_slice(&payload);
    Ok(bytes)
}

/// Decodes a value of the given `kind` written by [`to_bytes`], as is: for a model, decode
/// its parameter struct and validate it (or use [`decode_model`]).
///
/// # Errors
/// [`GmmError::TooLarge`], [`GmmError::BadMagic`], [`GmmError::Truncated`] (shorter than the
/// header), [`GmmError::UnsupportedVersion`], [`GmmError::WrongKind`], [`GmmError::Decode`]
/// (corrupt payload), [`GmmError::TrailingBytes`].
pub fn from_bytes<T: DeserializeOwned>(bytes: &[u8], kind: ModelKind) -> Result<T, GmmError> {
    if bytes.len() > SIZE_LIMIT {
        return Err(GmmError::TooLarge {
            size: bytes.len() as u64,
            limit: SIZE_LIMIT as u64,
        });
    }
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(GmmError::BadMagic);
    }
    let Some(header) = bytes.first_chunk::<HEADER_LEN>() else {
        return Err(GmmError::Truncated {
            length: bytes.len(),
            header: HEADER_LEN,
        });
    };
    let version = u16::from_le_bytes([header[8], header[9]]);
    if version != FORMAT_VERSION {
        return Err(GmmError::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let found = ModelKind([header[10], header[11], header[12], header[13]]);
    if found != kind {
        return Err(GmmError::WrongKind {
            found,
            expected: kind,
        });
    }
    let payload = &bytes[HEADER_LEN..];
    let (value, used) = bincode::serde::decode_from_slice::<T, _>(payload, bincode_config())
        .map_err(|e| GmmError::Decode {
            message: e.to_string(),
        })?;
    if used < payload.len() {
        return Err(GmmError::TrailingBytes {
            count: payload.len() - used,
        });
    }
    Ok(value)
}

/// Writes `value` as a model of the given `kind` to the file at `path`.
///
/// # Errors
/// Those of [`to_bytes`]; [`GmmError::Io`] if the file cannot be written.
pub fn save<T: Serialize>(
    path: impl AsRef<Path>,
    value: &T,
    kind: ModelKind,
) -> Result<(), GmmError> {
    let path = path.as_ref();
    let bytes = to_bytes(value, kind)?;
    std::fs::write(path, bytes).map_err(|source| GmmError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a value of the given `kind` from the file at `path`, as is (see [`from_bytes`]).
///
/// # Errors
/// Those of [`read_file`] and [`from_bytes`].
pub fn load<T: DeserializeOwned>(path: impl AsRef<Path>, kind: ModelKind) -> Result<T, GmmError> {
    from_bytes(&read_file(path)?, kind)
}

/// The bytes of the file at `path`, if it holds at most [`SIZE_LIMIT`] bytes; never reads
/// or allocates more than `SIZE_LIMIT + 1` bytes, also for a pipe or a file that grows
/// while it is read.
///
/// # Errors
/// [`GmmError::Io`] if the file cannot be read; [`GmmError::TooLarge`].
pub fn read_file(path: impl AsRef<Path>) -> Result<Vec<u8>, GmmError> {
    let path = path.as_ref();
    let io_error = |source| GmmError::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = |size: u64| GmmError::TooLarge {
        size,
        limit: SIZE_LIMIT as u64,
    };
    let file = std::fs::File::open(path).map_err(io_error)?;
    let size = file.metadata().map_err(io_error)?.len();
    if size > SIZE_LIMIT as u64 {
        return Err(too_large(size));
    }
    // One byte past the limit at most tells a file that grew from one at the limit.
    let cap = SIZE_LIMIT + 1;
    let mut reader = file.take(cap as u64);
    // A pipe reports size 0: start small and grow by doubling, never past `cap`.
    let mut bytes: Vec<u8> = Vec::new();
    bytes.reserve_exact((size as usize).clamp(4096, cap));
    loop {
        if bytes.len() == bytes.capacity() {
            let grown = (2 * bytes.capacity()).min(cap);
            if grown == bytes.len() {
                break;
            }
            bytes.reserve_exact(grown - bytes.len());
        }
        let start = bytes.len();
        let end = bytes.capacity();
        bytes.resize(end, 0);
        match reader.read(&mut bytes[start..end]) {
            Ok(0) => {
                bytes.truncate(start);
                break;
            }
            Ok(read) => bytes.truncate(start + read),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => bytes.truncate(start),
            Err(e) => return Err(io_error(e)),
        }
    }
    if bytes.len() > SIZE_LIMIT {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// A model stored in model files: a kind tag, a plain parameter struct that is what the file
/// holds, and an explicit validation with the model's own error type.
pub trait ModelFile: Sized {
    /// The kind tag written into the header and checked when reading.
    const KIND: ModelKind;
    /// The serialised form: plain parameters, decoded without validation.
    type Parameters: Serialize + DeserializeOwned;
    /// What validation fails with; it also carries the container's [`GmmError`]s.
    type Error: From<GmmError>;
    /// The parameters to store.
    fn to_parameters(&self) -> Self::Parameters;
    /// Validates decoded parameters.
    ///
    /// # Errors
    /// Whatever the model's validation finds.
    fn from_parameters(parameters: Self::Parameters) -> Result<Self, Self::Error>;
}

/// Encodes `model` (its parameters, under its kind tag).
///
/// # Errors
/// As [`to_bytes`].
pub fn encode_model<M: ModelFile>(model: &M) -> Result<Vec<u8>, GmmError> {
    to_bytes(&model.to_parameters(), M::KIND)
}

/// Decodes a model's parameters, then validates them.
///
/// # Errors
/// The container's errors (as [`from_bytes`]), converted into `M::Error`, then those of
/// [`ModelFile::from_parameters`].
pub fn decode_model<M: ModelFile>(bytes: &[u8]) -> Result<M, M::Error> {
    M::from_parameters(from_bytes(bytes, M::KIND)?)
}

/// Writes `model` to a model file.
///
/// # Errors
/// As [`save`].
pub fn save_model<M: ModelFile>(path: impl AsRef<Path>, model: &M) -> Result<(), GmmError> {
    save(path, &model.to_parameters(), M::KIND)
}

/// Reads a model file, then validates its parameters.
///
/// # Errors
/// As [`read_file`] and [`decode_model`].
pub fn load_model<M: ModelFile>(path: impl AsRef<Path>) -> Result<M, M::Error> {
    decode_model(&read_file(path)?)
}

impl ModelFile for GaussianMixture {
    const KIND: ModelKind = ModelKind::MIXTURE;
    type Parameters = MixtureParameters;
    type Error = GmmError;
    fn to_parameters(&self) -> MixtureParameters {
        GaussianMixture::to_parameters(self)
    }
    fn from_parameters(parameters: MixtureParameters) -> Result<Self, GmmError> {
        GaussianMixture::from_parameters(parameters)
    }
}

impl GaussianMixture {
    /// This mixture as a model file's bytes ([`ModelKind::MIXTURE`]).
    ///
    /// # Errors
    /// See [`encode_model`].
    pub fn to_bytes(&self) -> Result<Vec<u8>, GmmError> {
        encode_model(self)
    }

    /// A mixture from a model file's bytes, revalidated.
    ///
    /// # Errors
    /// See [`decode_model`]: the container's errors, or the validation error of
    /// [`GaussianMixture::new`] itself.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, GmmError> {
        decode_model(bytes)
    }

    /// Writes this mixture to a model file.
    ///
    /// # Errors
    /// See [`save_model`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), GmmError> {
        save_model(path, self)
    }

    /// Reads a mixture from a model file.
    ///
    /// # Errors
    /// See [`load_model`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, GmmError> {
        load_model(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_displays_readably() {
        assert_eq!(ModelKind::MIXTURE.to_string(), "\"GMM_\"");
        assert_eq!(ModelKind([0, 1, 0xab, b'A']).to_string(), "0x0001ab41");
    }

    #[test]
    fn header_is_laid_out_as_documented() {
        let bytes = to_bytes(&7u32, ModelKind(*b"TEST")).unwrap();
        assert_eq!(&bytes[..8], b"CGMRMODL");
        assert_eq!(&bytes[8..10], &[1, 0]);
        assert_eq!(&bytes[10..14], b"TEST");
        assert_eq!(&bytes[14..], &[7]);
        assert_eq!(from_bytes::<u32>(&bytes, ModelKind(*b"TEST")).unwrap(), 7);
    }
}
