//! Writing the subset of MAT-files this reader reads: what [`super::parse`] returns,
//! [`encode`] writes back, so files in LASA's layout can be made from any demonstrations.

use std::io::Write;

use flate2::Compression;
use flate2::write::ZlibEncoder;

use super::MatValue;
use super::element::{HEADER_BYTES, MI_COMPRESSED, MI_INT8, MI_INT32, MI_MATRIX, MI_UINT32};
use crate::error::DataError;

const MI_DOUBLE: u32 = 9;
const MX_CELL: u8 = 1;
const MX_STRUCT: u8 = 2;
const MX_DOUBLE: u8 = 6;

/// Encodes variables as a little-endian level-5 MAT-file: doubles as `miDOUBLE`, cells,
/// structs; each variable in its own zlib-compressed element when `compress` (as MATLAB
/// writes them), else as a plain `miMATRIX`.
///
/// ```
/// use cgmr_data::mat5::{self, MatValue};
///
/// let x = MatValue::Double { dims: vec![1, 2], data: vec![1.5, -2.0] };
/// let bytes = mat5::encode(&[("x", &x)], true)?;
/// assert_eq!(mat5::parse(&bytes)?.get("x"), Some(&x));
/// # Ok::<(), cgmr_data::DataError>(())
/// ```
///
/// # Errors
/// [`DataError::CannotEncode`] if a value is inconsistent (data or element counts that
/// differ from the product of the dimensions, fewer than 2 dimensions, a struct whose
/// fields have different numbers of values or empty or repeated names) or too large for
/// the format (a dimension beyond `i32::MAX`, an element beyond 4 GiB).
pub fn encode(variables: &[(&str, &MatValue)], compress: bool) -> Result<Vec<u8>, DataError> {
    let mut bytes = header();
    for (name, value) in variables {
        let matrix = matrix(name, value, 0)?;
        if compress {
            let mut encoder = ZlibEncoder::new(Vec::new(), Compression::default());
            // Writing to a Vec cannot fail.
            let zlib = encoder
                .write_all(&matrix)
                .and_then(|()| encoder.finish())
                .map_err(|_| cannot("zlib compression failed"))?;
            bytes.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
            bytes.extend_from_slice(&length(zlib.len())?.to_le_bytes());
            bytes.extend_from_slice(&zlib);
        } else {
            bytes.extend_from_slice(&matrix);
        }
    }
    Ok(bytes)
}

fn cannot(reason: &'static str) -> DataError {
    DataError::CannotEncode { reason }
}

fn length(bytes: usize) -> Result<u32, DataError> {
    u32::try_from(bytes).map_err(|_| cannot("an element is larger than 4 GiB"))
}

fn header() -> Vec<u8> {
    let mut header = b"MATLAB 5.0 MAT-file, written by cgmr-data".to_vec();
    header.resize(116, b' ');
    header.extend_from_slice(&[0; 8]); // no subsystem data
    header.extend_from_slice(&0x0100u16.to_le_bytes());
    header.extend_from_slice(b"IM");
    debug_assert_eq!(header.len(), HEADER_BYTES);
    header
}

/// A data element padded to 8 bytes.
fn element(out: &mut Vec<u8>, data_type: u32, data: &[u8]) -> Result<(), DataError> {
    out.extend_from_slice(&data_type.to_le_bytes());
    out.extend_from_slice(&length(data.len())?.to_le_bytes());
    out.extend_from_slice(data);
    out.resize(out.len().next_multiple_of(8), 0);
    Ok(())
}

fn matrix(name: &str, value: &MatValue, depth: usize) -> Result<Vec<u8>, DataError> {
    if depth > super::MAX_DEPTH {
        return Err(cannot("arrays nest deeper than the reader's limit"));
    }
    let dims = value.dims();
    if dims.len() < 2 {
        return Err(cannot("an array needs at least 2 dimensions"));
    }
    let count = dims
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or_else(|| cannot("the product of the dimensions overflows"))?;
    let class = match value {
        MatValue::Double { .. } => MX_DOUBLE,
        MatValue::Cell { .. } => MX_CELL,
        MatValue::Struct { .. } => MX_STRUCT,
    };
    let mut body = Vec::new();
    element(&mut body, MI_UINT32, &[class, 0, 0, 0, 0, 0, 0, 0])?;
    let mut dim_bytes = Vec::with_capacity(4 * dims.len());
    for &d in dims {
        let d = i32::try_from(d).map_err(|_| cannot("a dimension exceeds i32::MAX"))?;
        dim_bytes.extend_from_slice(&d.to_le_bytes());
    }
    element(&mut body, MI_INT32, &dim_bytes)?;
    element(&mut body, MI_INT8, name.as_bytes())?;
    match value {
        MatValue::Double { data, .. } => {
            if data.len() != count {
                return Err(cannot("a double array's data differ from its dimensions"));
            }
            let data: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
            element(&mut body, MI_DOUBLE, &data)?;
        }
        MatValue::Cell { items, .. } => {
            if items.len() != count {
                return Err(cannot("a cell array's items differ from its dimensions"));
            }
            for item in items {
                body.extend_from_slice(&matrix("", item, depth + 1)?);
            }
        }
        MatValue::Struct { fields, .. } => {
            let mut seen = std::collections::HashSet::new();
            if fields
                .iter()
                .any(|(n, _)| n.is_empty() || n.contains('\0') || !seen.insert(n.as_str()))
            {
                return Err(cannot(
                    "struct field names must be distinct, non-empty, NUL-free",
                ));
            }
            if fields.iter().any(|(_, values)| values.len() != count) {
                return Err(cannot("a struct field's values differ from its dimensions"));
            }
            let width = fields.iter().map(|(n, _)| n.len() + 1).max().unwrap_or(1);
            let width = i32::try_from(width).map_err(|_| cannot("a field name is too long"))?;
            element(&mut body, MI_INT32, &width.to_le_bytes())?;
            let mut names = Vec::with_capacity(fields.len() * width as usize);
            for (n, _) in fields {
                names.extend_from_slice(n.as_bytes());
                names.resize(names.len().next_multiple_of(width as usize), 0);
            }
            element(&mut body, MI_INT8, &names)?;
            for k in 0..count {
                for (_, values) in fields {
                    body.extend_from_slice(&matrix("", &values[k], depth + 1)?);
                }
            }
        }
    }
    let mut out = Vec::with_capacity(body.len() + 8);
    element(&mut out, MI_MATRIX, &body)?;
    Ok(out)
}
