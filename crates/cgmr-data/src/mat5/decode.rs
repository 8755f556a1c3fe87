//! Decoding arrays (`miMATRIX` elements) and inflating compressed elements, every
//! allocation charged to the parse's [`Budget`] first.

use std::collections::HashSet;
use std::mem::size_of;

use flate2::bufread::ZlibDecoder;

use super::budget::Budget;
use super::element::{Element, Fail, MI_INT8, MI_INT32, MI_MATRIX, MI_UINT32, Reader};
use super::{MAX_DEPTH, MatValue};
use crate::bounded_read::{CappedReadError, read_capped};
use crate::error::MatProblem;

const MX_CELL: u8 = 1;
const MX_STRUCT: u8 = 2;
const MX_DOUBLE: u8 = 6;
const FLAG_COMPLEX: u8 = 0x08;

/// Inflates one compressed element whose data start at byte `at`, charging the inflated
/// bytes. The zlib stream must use the element's bytes exactly.
pub(super) fn inflate(compressed: &[u8], at: usize, budget: &mut Budget) -> Result<Vec<u8>, Fail> {
    let fail = |problem| Fail { at, problem };
    let mut decoder = ZlibDecoder::new(compressed);
    // Start at a few times the compressed size (LASA's numbers barely compress), never
    // beyond what the budget could pay for.
    let initial = compressed
        .len()
        .saturating_mul(4)
        .min(usize::try_from(budget.remaining()).unwrap_or(usize::MAX));
    let inflated = read_capped(&mut decoder, budget.remaining(), initial).map_err(|error| {
        fail(match error {
            CappedReadError::TooLarge => budget.exceeded(),
            CappedReadError::Io(_) => MatProblem::BadCompression,
        })
    })?;
    let used = decoder.total_in();
    if used < compressed.len() as u64 {
        return Err(fail(MatProblem::TrailingCompressedBytes {
            bytes: compressed.len() as u64 - used,
        }));
    }
    budget.charge(inflated.len() as u64, 1, at)?;
    Ok(inflated)
}

/// A top-level element that must be an array; returns the variable's name and value.
pub(super) fn top_level_matrix(
    element: &Element<'_>,
    element_at: usize,
    budget: &mut Budget,
) -> Result<(String, MatValue), Fail> {
    if element.data_type != MI_MATRIX {
        return Err(Fail {
            at: element_at,
            problem: MatProblem::UnexpectedDataType {
                expected: "miMATRIX or miCOMPRESSED",
                found: element.data_type,
            },
        });
    }
    // Two slots: the list of variables grows by doubling.
    budget.charge(2, size_of::<(String, MatValue)>(), element_at)?;
    matrix(element, 0, budget)
}

/// Decodes the contents of an miMATRIX element into its name and value. The caller has
/// paid for the slot the value goes into; this pays for what the value owns.
fn matrix(
    element: &Element<'_>,
    depth: usize,
    budget: &mut Budget,
) -> Result<(String, MatValue), Fail> {
    let mut r = Reader::new(element.data, 0, element.data_at);
    if depth > MAX_DEPTH {
        return Err(r.fail(MatProblem::TooDeep { limit: MAX_DEPTH }));
    }
    if element.data.is_empty() {
        // MATLAB writes an empty cell or field value as an miMATRIX of 0 bytes.
        budget.charge(2, size_of::<usize>(), element.data_at)?;
        return Ok((
            String::new(),
            MatValue::Double {
                dims: vec![0, 0],
                data: Vec::new(),
            },
        ));
    }
    let flags = r.expect(MI_UINT32, "array flags (miUINT32)")?;
    if flags.data.len() != 8 {
        return Err(flags.fail(MatProblem::UnexpectedDataType {
            expected: "8 bytes of array flags",
            found: MI_UINT32,
        }));
    }
    let class = flags.data[0];
    let complex = flags.data[1] & FLAG_COMPLEX != 0;

    let dims_element = r.expect(MI_INT32, "dimensions (miINT32)")?;
    let (dims, count) = dimensions(&dims_element, budget)?;

    let name_element = r.expect(MI_INT8, "array name (miINT8)")?;
    let name = std::str::from_utf8(name_element.data)
        .map_err(|_| name_element.fail(MatProblem::BadName))?;
    budget.charge(name.len() as u64, 1, name_element.data_at)?;
    let name = name.to_owned();

    let value = match class {
        MX_DOUBLE => {
            if complex {
                return Err(flags.fail(MatProblem::ComplexUnsupported));
            }
            let at = r.pos;
            let real = r.element(true)?;
            let data = numbers(&real, r.base + at, count, budget)?;
            MatValue::Double { dims, data }
        }
        MX_CELL => {
            r.require_elements(count)?;
            budget.charge(count, size_of::<MatValue>(), r.base + r.pos)?;
            // `require_elements` bounded `count` by the input length, so it fits a usize.
            let mut items = Vec::with_capacity(count as usize);
            for _ in 0..count {
                let item = r.expect(MI_MATRIX, "a cell (miMATRIX)")?;
                items.push(matrix(&item, depth + 1, budget)?.1);
            }
            MatValue::Cell { dims, items }
        }
        MX_STRUCT => {
            let names = field_names(&mut r, budget)?;
            let mut fields: Vec<(String, Vec<MatValue>)> = Vec::with_capacity(names.len());
            // A struct without fields holds nothing, however many elements it has.
            if !names.is_empty() {
                let values = count.saturating_mul(names.len() as u64);
                r.require_elements(values)?;
                budget.charge(values, size_of::<MatValue>(), r.base + r.pos)?;
                fields.extend(
                    names
                        .into_iter()
                        .map(|n| (n, Vec::with_capacity(count as usize))),
                );
                for _ in 0..count {
                    for (_, values) in fields.iter_mut() {
                        let item = r.expect(MI_MATRIX, "a struct field (miMATRIX)")?;
                        values.push(matrix(&item, depth + 1, budget)?.1);
                    }
                }
            }
            MatValue::Struct { dims, fields }
        }
        class => return Err(flags.fail(MatProblem::UnsupportedClass { class })),
    };
    r.expect_end()?;
    Ok((name, value))
}

/// The dimensions and their product.
fn dimensions(element: &Element<'_>, budget: &mut Budget) -> Result<(Vec<usize>, u64), Fail> {
    let bad = || element.fail(MatProblem::BadDimensions);
    if !element.data.len().is_multiple_of(4) || element.data.len() < 8 {
        return Err(bad());
    }
    let rank = element.data.len() / 4;
    budget.charge(rank as u64, size_of::<usize>(), element.data_at)?;
    let mut dims = Vec::with_capacity(rank);
    let mut count: u64 = 1;
    for chunk in element.data.chunks_exact(4) {
        let dim = i32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        let dim = usize::try_from(dim).map_err(|_| bad())?;
        count = count.checked_mul(dim as u64).ok_or_else(bad)?;
        dims.push(dim);
    }
    Ok((dims, count))
}

/// Reads the field-name length and the field names of a struct (distinct, non-empty).
fn field_names(r: &mut Reader<'_>, budget: &mut Budget) -> Result<Vec<String>, Fail> {
    let length_element = r.expect(MI_INT32, "field name length (miINT32)")?;
    let bad = |at| Fail {
        at,
        problem: MatProblem::BadFieldNames,
    };
    let [a, b, c, d] = length_element.data else {
        return Err(bad(length_element.data_at));
    };
    let length = match usize::try_from(i32::from_le_bytes([*a, *b, *c, *d])) {
        Ok(length) if length > 0 => length,
        _ => return Err(bad(length_element.data_at)),
    };
    let names_element = r.expect(MI_INT8, "field names (miINT8)")?;
    if names_element.data.len() % length != 0 {
        return Err(bad(names_element.data_at));
    }
    let count = names_element.data.len() / length;
    // Each name: its slot in the list of names and then in the fields, at most `length`
    // bytes of text, and its entry in the set of names seen (which borrows the input; 3
    // slices cover the set's spare buckets).
    let per_name =
        size_of::<String>() + size_of::<(String, Vec<MatValue>)>() + size_of::<&str>() * 3 + length;
    budget.charge(count as u64, per_name, names_element.data_at)?;
    let mut names = Vec::with_capacity(count);
    let mut seen: HashSet<&str> = HashSet::with_capacity(count);
    for (k, chunk) in names_element.data.chunks_exact(length).enumerate() {
        let at = names_element.data_at + k * length;
        let end = chunk.iter().position(|&b| b == 0).unwrap_or(chunk.len());
        let name = std::str::from_utf8(&chunk[..end]).map_err(|_| bad(at))?;
        if name.is_empty() || !seen.insert(name) {
            return Err(bad(at));
        }
        names.push(name.to_owned());
    }
    Ok(names)
}

/// Decodes numeric data of any real MAT type to `f64`, requiring `count` values.
fn numbers(
    element: &Element<'_>,
    element_at: usize,
    count: u64,
    budget: &mut Budget,
) -> Result<Vec<f64>, Fail> {
    let size: usize = match element.data_type {
        1 | 2 => 1,       // miINT8, miUINT8
        3 | 4 => 2,       // miINT16, miUINT16
        5..=7 => 4,       // miINT32, miUINT32, miSINGLE
        9 | 12 | 13 => 8, // miDOUBLE, miINT64, miUINT64
        found => {
            return Err(Fail {
                at: element_at,
                problem: MatProblem::UnexpectedDataType {
                    expected: "numeric data",
                    found,
                },
            });
        }
    };
    let bytes = element.data;
    if !bytes.len().is_multiple_of(size) {
        return Err(element.fail(MatProblem::RaggedData {
            bytes: bytes.len() as u32,
            element_size: size as u32,
        }));
    }
    let found = (bytes.len() / size) as u64;
    if found != count {
        return Err(element.fail(MatProblem::ValueCountMismatch {
            expected: count,
            found,
        }));
    }
    // One-byte integers become 8-byte doubles: the budget sees the decoded size.
    budget.charge(found, size_of::<f64>(), element.data_at)?;
    let chunks = bytes.chunks_exact(size);
    let data = match element.data_type {
        1 => chunks
            .map(|c| f64::from(i8::from_le_bytes([c[0]])))
            .collect(),
        2 => chunks.map(|c| f64::from(c[0])).collect(),
        3 => chunks
            .map(|c| f64::from(i16::from_le_bytes([c[0], c[1]])))
            .collect(),
        4 => chunks
            .map(|c| f64::from(u16::from_le_bytes([c[0], c[1]])))
            .collect(),
        5 => chunks
            .map(|c| f64::from(i32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect(),
        6 => chunks
            .map(|c| f64::from(u32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect(),
        7 => chunks
            .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect(),
        // Integers beyond 2^53 round, as MATLAB itself would when converting to double.
        12 => chunks
            .map(|c| i64::from_le_bytes(eight(c)) as f64)
            .collect(),
        13 => chunks
            .map(|c| u64::from_le_bytes(eight(c)) as f64)
            .collect(),
        _ => chunks.map(|c| f64::from_le_bytes(eight(c))).collect(),
    };
    Ok(data)
}

fn eight(c: &[u8]) -> [u8; 8] {
    [c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]
}
