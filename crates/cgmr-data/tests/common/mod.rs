//! Test helpers: the pieces of MAT-files
//! (tags, flags, dimensions) for building malformed ones by hand.
#![allow(dead_code, reason = "each test binary uses a different subset")]

use std::io::Write;

pub mod measure;
pub mod mutate;

use cgmr_data::mat5::MatValue;
use flate2::Compression;
use flate2::write::ZlibEncoder;

pub const MI_INT8: u32 = 1;
pub const MI_UINT8: u32 = 2;
pub const MI_INT16: u32 = 3;
pub const MI_INT32: u32 = 5;
pub const MI_UINT32: u32 = 6;
pub const MI_DOUBLE: u32 = 9;
pub const MI_MATRIX: u32 = 14;
pub const MI_COMPRESSED: u32 = 15;

/// A 128-byte little-endian level-5 header.
pub fn header() -> Vec<u8> {
    let mut h = b"MATLAB 5.0 MAT-file, written by the cgmr-data tests".to_vec();
    h.resize(116, b' ');
    h.extend_from_slice(&[0; 8]);
    h.extend_from_slice(&0x0100u16.to_le_bytes());
    h.extend_from_slice(b"IM");
    h
}

/// A data element in the normal form, padded to 8 bytes.
pub fn element(data_type: u32, data: &[u8]) -> Vec<u8> {
    let mut e = Vec::with_capacity(8 + data.len() + 7);
    e.extend_from_slice(&data_type.to_le_bytes());
    e.extend_from_slice(&(data.len() as u32).to_le_bytes());
    e.extend_from_slice(data);
    e.resize(e.len().next_multiple_of(8), 0);
    e
}

/// A data element in the small (packed) form; `data.len() <= 4`.
pub fn small(data_type: u32, data: &[u8]) -> Vec<u8> {
    assert!(data.len() <= 4);
    let mut e = Vec::with_capacity(8);
    e.extend_from_slice(&(data_type | (data.len() as u32) << 16).to_le_bytes());
    e.extend_from_slice(data);
    e.resize(8, 0);
    e
}

/// The array-flags element for `class`.
pub fn flags(class: u8, flag_byte: u8) -> Vec<u8> {
    element(MI_UINT32, &[class, flag_byte, 0, 0, 0, 0, 0, 0])
}

pub fn dims_element(dims: &[i32]) -> Vec<u8> {
    let bytes: Vec<u8> = dims.iter().flat_map(|d| d.to_le_bytes()).collect();
    element(MI_INT32, &bytes)
}

/// A name element, packed when short as MATLAB does.
pub fn name_element(name: &str) -> Vec<u8> {
    if name.len() <= 4 && !name.is_empty() {
        small(MI_INT8, name.as_bytes())
    } else {
        element(MI_INT8, name.as_bytes())
    }
}

/// Wraps sub-elements into an miMATRIX element.
pub fn matrix_of(parts: &[Vec<u8>]) -> Vec<u8> {
    element(MI_MATRIX, &parts.concat())
}

/// Encodes `value` as an miMATRIX element named `name` (the library's writer, without
/// the file header).
pub fn matrix(name: &str, value: &MatValue) -> Vec<u8> {
    cgmr_data::mat5::encode(&[(name, value)], false).unwrap()[128..].to_vec()
}

/// An miCOMPRESSED element holding `inner` (no padding, as MATLAB writes it).
pub fn compressed(inner: &[u8]) -> Vec<u8> {
    let mut encoder = ZlibEncoder::new(Vec::new(), Compression::fast());
    encoder.write_all(inner).unwrap();
    let z = encoder.finish().unwrap();
    let mut e = Vec::with_capacity(8 + z.len());
    e.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
    e.extend_from_slice(&(z.len() as u32).to_le_bytes());
    e.extend_from_slice(&z);
    e
}

/// A whole file of variables, each compressed or not.
pub fn file(variables: &[(&str, MatValue)], compress: bool) -> Vec<u8> {
    let refs: Vec<(&str, &MatValue)> = variables.iter().map(|(n, v)| (*n, v)).collect();
    cgmr_data::mat5::encode(&refs, compress).unwrap()
}

pub fn double(dims: &[usize], data: Vec<f64>) -> MatValue {
    MatValue::Double {
        dims: dims.to_vec(),
        data,
    }
}

/// A LASA-layout struct for one demonstration (`pos` is dim x n, column-major).
pub fn lasa_demo(times: &[f64], positions: &[f64], velocities: &[f64], dim: usize) -> MatValue {
    let n = times.len();
    MatValue::Struct {
        dims: vec![1, 1],
        fields: vec![
            ("pos".into(), vec![double(&[dim, n], positions.to_vec())]),
            ("t".into(), vec![double(&[1, n], times.to_vec())]),
            ("vel".into(), vec![double(&[dim, n], velocities.to_vec())]),
            ("acc".into(), vec![double(&[dim, n], vec![0.0; dim * n])]),
            (
                "dt".into(),
                vec![double(&[1, 1], vec![times[1] - times[0]])],
            ),
        ],
    }
}

/// Re-encodes the variables of a MAT-file uncompressed, so byte corruption reaches the
/// parser instead of being caught by the zlib checksum.
pub fn uncompressed_copy(bytes: &[u8]) -> Vec<u8> {
    let file = cgmr_data::mat5::parse(bytes).unwrap();
    let refs: Vec<(&str, &MatValue)> = file
        .variables()
        .iter()
        .map(|(n, v)| (n.as_str(), v))
        .collect();
    cgmr_data::mat5::encode(&refs, false).unwrap()
}
