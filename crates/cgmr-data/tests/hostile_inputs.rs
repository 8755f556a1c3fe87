//! The reproducers of the hostile-input report (issue 11), one test each: quadratic
//! checks, memory amplification in the MAT reader, unbounded reads, and unclear CSV
//! errors. Small inputs are committed under `tests/corpus/`; large ones are built here.
//! Peak memory is measured with a counting allocator, so these tests run one at a time.

mod common;

use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use cgmr_data::mat5::{self, MAX_FILE_BYTES, MatValue, memory_budget};
use cgmr_data::{CsvProblem, DataError, MatProblem, csv, parse_csv, read_csv};
use common::measure::{CountingAllocator, peak_bytes, serial, within};
use common::*;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// What a parse may allocate beyond its budget: the list of variables growing by
/// doubling, and the error value.
const BUDGET_SLACK: usize = 64 << 10;

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus")
        .join(name)
}

fn mat_problem(result: Result<mat5::MatFile, DataError>) -> MatProblem {
    match result {
        Err(DataError::Mat { problem, .. }) => problem,
        other => panic!("expected a MAT error, got {other:?}"),
    }
}

fn csv_problem(
    result: Result<Vec<cgmr_data::NamedDemonstration>, DataError>,
) -> (usize, CsvProblem) {
    match result {
        Err(DataError::Csv { line, problem, .. }) => (line, problem),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

/// A struct (0x0, so no values) with `count` distinct 7-character field names.
fn struct_with_field_names(count: usize) -> Vec<u8> {
    let mut names = Vec::with_capacity(count * 8);
    for k in 0..count {
        names.extend_from_slice(format!("f{k:06}\0").as_bytes());
    }
    let mut bytes = header();
    bytes.extend_from_slice(&matrix_of(&[
        flags(2, 0),
        dims_element(&[0, 0]),
        name_element("s"),
        small(MI_INT32, &8i32.to_le_bytes()),
        element(MI_INT8, &names),
    ]));
    bytes
}

#[test]
fn half_a_million_field_names_are_checked_in_linear_time() {
    let _serial = serial();
    // Before the fix the duplicate check compared every pair: 120,000 names took 22 s
    // (release), so 500,000 would take about 6 minutes. Linear, they take about 0.2 s in
    // the dev profile; the hang detector's limit is 1000 times that.
    let count = 500_000;
    let bytes = struct_with_field_names(count);
    let file = within(Duration::from_secs(200), move || mat5::parse(&bytes));
    match file.unwrap().get("s") {
        Some(MatValue::Struct { fields, .. }) => assert_eq!(fields.len(), count),
        other => panic!("{other:?}"),
    }
    // The report's 60,000 names in a compressed file of about 100 KB: their names and
    // slots alone need more than that file's budget, so it stops there, at once.
    let names = struct_with_field_names(60_000);
    let mut small_file = header();
    small_file.extend_from_slice(&compressed(&names[128..]));
    refused_within_budget(&small_file);
    // A repeat of the first name at the very end is found, and its offset named.
    let mut bytes = struct_with_field_names(count);
    let last = bytes.len() - 8;
    bytes[last..].copy_from_slice(b"f000000\0");
    match within(Duration::from_secs(200), move || mat5::parse(&bytes)) {
        Err(DataError::Mat {
            offset,
            problem: MatProblem::BadFieldNames,
            ..
        }) => assert_eq!(offset, last as u64),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_million_demonstration_ids_are_checked_in_linear_time() {
    let _serial = serial();
    // Before the fix every new id was compared with every earlier one: 100,000 two-row
    // demonstrations took 34 s (release). Linear, a million take about 2 s in the dev
    // profile; the hang detector's limit is 1000 times that.
    let count = 1_000_000;
    let mut text = String::from("demo,t,x1\n");
    for k in 0..count {
        writeln!(text, "{k},0,1\n{k},1,0").unwrap();
    }
    // The first id again at the very end: every id is looked up among all before it.
    text.push_str("0,2,0\n");
    let input = text.len();
    let (result, peak) = within(Duration::from_secs(2000), move || {
        peak_bytes(|| parse_csv(&text))
    });
    let (line, problem) = csv_problem(result);
    assert_eq!(line, 2 + 2 * count);
    assert!(matches!(
        problem,
        CsvProblem::DemoReappears { first_line: 2, .. }
    ));
    // Many two-sample demonstrations of short rows are the CSV reader's most expensive
    // input per byte (about 14 bytes per byte); the documented bound is 32.
    assert!(peak <= 32 * input + (64 << 10), "{peak} bytes for {input}");
}

/// Parses `bytes`, expecting the memory budget to stop it within the budget.
fn refused_within_budget(bytes: &[u8]) {
    let budget = memory_budget(bytes.len());
    let (result, peak) = peak_bytes(|| mat5::parse(bytes));
    assert_eq!(
        mat_problem(result),
        MatProblem::OverBudget { limit: budget }
    );
    assert!(
        peak as u64 <= budget + BUDGET_SLACK as u64,
        "peak {peak} bytes for a budget of {budget}"
    );
}

#[test]
fn empty_cells_are_charged_to_the_budget() {
    let _serial = serial();
    // 8 million empty cells (8 bytes each inflated) in a 100 KB file allocated 671 MB.
    let cells = (64 << 20) / 8 - 16;
    let mut body = [
        flags(1, 0),
        dims_element(&[1, cells as i32]),
        name_element("c"),
    ]
    .concat();
    body.extend(std::iter::repeat_n([14u8, 0, 0, 0, 0, 0, 0, 0], cells).flatten());
    let mut bytes = header();
    bytes.extend_from_slice(&compressed(&element(MI_MATRIX, &body)));
    assert!(bytes.len() < 1 << 20, "{}", bytes.len());
    refused_within_budget(&bytes);
}

#[test]
fn struct_values_are_charged_to_the_budget() {
    let _serial = serial();
    // A 1 x 4M struct with two fields: 8M empty field values.
    let elements = 4 << 20;
    let mut body = [
        flags(2, 0),
        dims_element(&[1, elements as i32]),
        name_element("s"),
        small(MI_INT32, &2i32.to_le_bytes()),
        element(MI_INT8, b"a\0b\0"),
    ]
    .concat();
    body.extend(std::iter::repeat_n([14u8, 0, 0, 0, 0, 0, 0, 0], 2 * elements).flatten());
    let mut bytes = header();
    bytes.extend_from_slice(&compressed(&element(MI_MATRIX, &body)));
    refused_within_budget(&bytes);
}

#[test]
fn a_dimensions_element_is_charged_to_the_budget() {
    let _serial = serial();
    // 16 million dimensions of 1 (product 1) in a 65 KB file allocated 201 MB.
    let rank = (64 << 20) / 4 - 64;
    let body = matrix_of(&[
        flags(6, 0),
        dims_element(&vec![1; rank]),
        name_element("d"),
        element(MI_DOUBLE, &1.0f64.to_le_bytes()),
    ]);
    let mut bytes = header();
    bytes.extend_from_slice(&compressed(&body));
    refused_within_budget(&bytes);
}

#[test]
fn one_byte_integers_are_charged_as_doubles() {
    let _serial = serial();
    // 16 million int8 values in a 16 KB file became 128 MB of doubles (168 MB peak).
    let count = 16 << 20;
    let body = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, count as i32]),
        name_element("i"),
        element(MI_INT8, &vec![7; count]),
    ]);
    let mut bytes = header();
    bytes.extend_from_slice(&compressed(&body));
    refused_within_budget(&bytes);
}

/// A sparse file of `len` bytes starting with `start` (no disk space used).
fn sparse_file(name: &str, start: &[u8], len: u64) -> PathBuf {
    let path = std::env::temp_dir().join(format!("cgmr-data-{name}-{}", std::process::id()));
    std::fs::write(&path, start).unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .unwrap()
        .set_len(len)
        .unwrap();
    path
}

#[test]
fn files_over_the_cap_are_refused_before_reading() {
    let _serial = serial();
    // Rejecting a file one MiB over the 256 MiB cap grew a 512 MiB buffer.
    let mat = sparse_file("big.mat", &header(), MAX_FILE_BYTES + 1);
    let (result, peak) = peak_bytes(|| mat5::read(&mat));
    std::fs::remove_file(&mat).unwrap();
    assert!(matches!(
        result,
        Err(DataError::FileTooLarge {
            limit: MAX_FILE_BYTES,
            ..
        })
    ));
    assert!(peak < 4096, "{peak}");
    // read_csv had no cap at all: 190 MB took 2 s and 374 MB.
    let text = sparse_file("big.csv", b"demo,t,x1\n", csv::MAX_FILE_BYTES + 1);
    let (result, peak) = peak_bytes(|| read_csv(&text));
    std::fs::remove_file(&text).unwrap();
    assert!(matches!(
        result,
        Err(DataError::FileTooLarge { limit, .. }) if limit == csv::MAX_FILE_BYTES
    ));
    assert!(peak < 4096, "{peak}");
}

#[cfg(unix)]
#[test]
fn a_fifo_is_read_without_a_large_buffer() {
    let _serial = serial();
    let path = std::env::temp_dir().join(format!("cgmr-data-fifo-{}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let made = std::process::Command::new("mkfifo").arg(&path).status();
    if !made.is_ok_and(|status| status.success()) {
        eprintln!("mkfifo is not available; skipping a_fifo_is_read_without_a_large_buffer");
        return;
    }
    let bytes = file(&[("x", double(&[1, 3], vec![1.0, 2.0, 3.0]))], true);
    let writer_path = path.clone();
    let expected = bytes.clone();
    let writer = std::thread::spawn(move || std::fs::write(writer_path, expected).unwrap());
    let (result, peak) = peak_bytes(|| mat5::read(&path));
    writer.join().unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(
        result.unwrap().get("x").unwrap().as_double(),
        Some(&[1.0, 2.0, 3.0][..])
    );
    // A FIFO has no size: the buffer starts at 64 KiB and grows only as data arrive.
    assert!(peak < 256 << 10, "{peak}");
}

/// A MAT-file made here (no LASA data): the 116-byte text header, then an empty subsystem
/// offset, version 0x0100, `IM`, and `body_hex`.
fn made_up_mat(body_hex: &str) -> Vec<u8> {
    let mut bytes = format!(
        "{:<116}",
        "MATLAB 5.0 MAT-file, cgmr-data regression corpus"
    )
    .into_bytes();
    bytes.extend_from_slice(&[0; 8]);
    bytes.extend_from_slice(&[0x00, 0x01, b'I', b'M']);
    bytes.extend(
        (0..body_hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&body_hex[i..i + 2], 16).unwrap()),
    );
    bytes
}

/// One compressed element (`miCOMPRESSED`, 36 bytes of zlib) holding `x = 1.5`.
const COMPRESSED_X: &str =
    "0f00000024000000789ce36360607000623620e680d220c00ae533a2e10aa83c27541e027ed803002b1f0234";
/// The same element declared 5 bytes longer, the 5 bytes after the zlib stream.
const COMPRESSED_X_TRAILING: &str = "0f00000029000000789ce36360607000623620e680d220c00ae533a2e10aa83c27541e027ed803002b1f02340102030405";

#[test]
fn bytes_after_the_zlib_stream_are_an_error() {
    let _serial = serial();
    assert_eq!(
        mat5::parse(&made_up_mat(COMPRESSED_X)).unwrap().get("x"),
        Some(&double(&[1, 1], vec![1.5]))
    );
    match mat5::parse(&made_up_mat(COMPRESSED_X_TRAILING)) {
        Err(DataError::Mat {
            offset: 128,
            inflated_offset: None,
            problem: MatProblem::TrailingCompressedBytes { bytes: 5 },
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_byte_order_mark_and_every_line_ending_read_the_same() {
    let _serial = serial();
    let expected = parse_csv("demo,t,x1,x2\na,0,1,2\na,1,0,0\n").unwrap();
    for name in ["bom.csv", "crlf.csv", "cr_only.csv"] {
        assert_eq!(read_csv(corpus(name)).unwrap(), expected, "{name}");
    }
    // Before: "header column 1 is `demo`, expected `demo`" (the mark was part of `demo`).
    let text = std::fs::read_to_string(corpus("bom.csv")).unwrap();
    assert_eq!(parse_csv(&text).unwrap(), expected);
}

#[test]
fn errors_name_the_line_and_hold_no_raw_control_characters() {
    let _serial = serial();
    let clean = |error: &DataError| {
        let message = error.to_string();
        assert!(!message.chars().any(char::is_control), "{message:?}");
        message
    };
    // CR-only endings: the error is on line 3, and its message has no `\r`.
    let error = read_csv(corpus("cr_only_bad_number.csv")).unwrap_err();
    let message = clean(&error);
    assert!(
        message.contains("line 3") && message.contains("`zero`"),
        "{message}"
    );
    // Before: an I/O error without a line number.
    let error = read_csv(corpus("latin1.csv")).unwrap_err();
    assert!(
        matches!(
            &error,
            DataError::Csv {
                line: 3,
                problem: CsvProblem::NotUtf8 { byte: 2 },
                ..
            }
        ),
        "{error:?}"
    );
    clean(&error);
    let error = read_csv(corpus("control_char.csv")).unwrap_err();
    let message = clean(&error);
    assert!(message.contains(r"`\u{1b}[31mred`"), "{message}");
}
