//! Deterministic mutation test of the CSV reader: a few thousand mutants of CSV files
//! this test writes itself (synthetic demonstrations), each answered without a panic by
//! a typed error naming a line or by valid demonstrations, within an allocation bound and
//! without hanging.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::Duration;

use cgmr_data::synthetic::{Shape, SyntheticConfig};
use cgmr_data::{DataError, NamedDemonstration, parse_csv, read_csv, write_csv};
use common::measure::{CountingAllocator, each_within, peak_bytes};
use common::mutate::{Rng, assert_valid, mutate_bytes};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

const MUTANTS: usize = 4000;
const SEED: u64 = 0xC5_2024;

/// The documented bound: a parse allocates at most this many bytes per input byte (the
/// worst case is many two-sample demonstrations of one short row each, about 14 bytes per
/// byte, doubled for vectors that grow by doubling) ...
const BYTES_PER_INPUT_BYTE: usize = 32;
/// ... plus this much for any input (the first allocations of every list).
const BASE_BYTES: usize = 64 << 10;

fn base_texts() -> Vec<Vec<u8>> {
    let mut texts = Vec::new();
    for (shape, dim, demos) in [(Shape::CurvedApproach, 2, 3), (Shape::Spiral, 3, 2)] {
        let demos = SyntheticConfig::builder()
            .shape(shape)
            .dim(dim)
            .demos(demos)
            .samples(12)
            .noise(0.05)
            .build()
            .unwrap()
            .generate()
            .unwrap();
        let mut text = Vec::new();
        write_csv(&demos, &mut text).unwrap();
        texts.push(text);
    }
    // Positions only, with comments, blank lines and CRLF endings.
    texts.push(
        b"# recorded by hand\r\ndemo,t,x1\r\n\r\nleft,0,3\r\nleft,0.5,1\r\n# next\r\nleft,1,0\r\nright,0,-3\r\nright,1,0\r\n"
            .to_vec(),
    );
    texts
}

/// Tokens that mean something to the format.
const TOKENS: [&[u8]; 16] = [
    b",",
    b"\n",
    b"\r",
    b"\r\n",
    b"#",
    b"\xEF\xBB\xBF",
    b"NaN",
    b"inf",
    b"-0",
    b"1e309",
    b"1e-320",
    b" ",
    b"\0",
    b"\xFF",
    b"demo",
    b"\xC3",
];

/// One mutation that knows about lines and fields, or a byte-level one.
fn mutate(rng: &mut Rng, text: &mut Vec<u8>) {
    let lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
    let line = rng.below(lines.len());
    let mut edited = lines.clone();
    match rng.below(6) {
        0 => {
            let at = rng.below(text.len() + 1);
            let token = rng.pick(&TOKENS);
            text.splice(at..at, token.iter().copied());
            return;
        }
        1 => edited.insert(rng.below(lines.len() + 1), lines[line].clone()),
        2 => {
            edited.remove(line);
        }
        3 => edited.swap(line, rng.below(lines.len())),
        4 => {
            // Replace one field of a line with a token or a copy of another field.
            let mut fields: Vec<Vec<u8>> = lines[line]
                .split(|&b| b == b',')
                .map(<[u8]>::to_vec)
                .collect();
            let field = rng.below(fields.len());
            fields[field] = rng.pick(&TOKENS).to_vec();
            edited[line] = fields.join(&b","[..]);
        }
        _ => {
            mutate_bytes(rng, text, 0);
            return;
        }
    }
    *text = edited.join(&b"\n"[..]);
}

/// Invariants of a successful read.
fn check_demos(demos: &[NamedDemonstration]) {
    assert!(!demos.is_empty());
    let dim = demos[0].demonstration.dim();
    let mut ids = std::collections::HashSet::new();
    for named in demos {
        assert!(!named.id.is_empty() && named.id.trim() == named.id && !named.id.contains(','));
        assert!(ids.insert(named.id.as_str()), "id {} twice", named.id);
        let demo = &named.demonstration;
        assert_valid(demo, dim);
    }
    // What was read writes back and reads again exactly.
    let plain: Vec<_> = demos.iter().map(|d| d.demonstration.clone()).collect();
    let mut again = Vec::new();
    write_csv(&plain, &mut again).unwrap();
    let back = parse_csv(std::str::from_utf8(&again).unwrap()).unwrap();
    assert!(back.iter().zip(&plain).all(|(b, p)| b.demonstration == *p));
}

fn check_error(error: &DataError, input: &[u8]) {
    let DataError::Csv { line, .. } = error else {
        panic!("not a CSV error: {error:?}");
    };
    // Lines end at \n, \r\n or \r; an error is on one of them (or on line 1 when empty).
    let lines = 1 + input.iter().filter(|&&b| b == b'\n' || b == b'\r').count();
    assert!((1..=lines).contains(line), "line {line} of {lines}");
    let message = error.to_string();
    assert!(!message.chars().any(char::is_control), "{message:?}");
}

#[test]
fn mutated_csv_files_give_typed_errors_or_valid_demonstrations_within_bounds() {
    let bases = base_texts();
    for base in &bases {
        check_demos(&parse_csv(std::str::from_utf8(base).unwrap()).unwrap());
    }
    let file =
        std::env::temp_dir().join(format!("cgmr-data-csv-mutant-{}.csv", std::process::id()));
    let outcomes = Arc::new([
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    ]);
    let tally = Arc::clone(&outcomes);
    let path = file.clone();
    // Normal time per mutant: well under a millisecond; 5 s is a hang.
    each_within(Duration::from_secs(5), MUTANTS, move |case| {
        let mut rng = Rng::new(SEED ^ case as u64);
        let mut text = rng.pick(&bases).clone();
        for _ in 0..1 + rng.below(3) {
            mutate(&mut rng, &mut text);
        }
        let bound = BYTES_PER_INPUT_BYTE * text.len() + BASE_BYTES;
        let (result, peak) = match std::str::from_utf8(&text) {
            Ok(utf8) => peak_bytes(|| parse_csv(utf8)),
            // Not UTF-8: only the file reader sees these bytes.
            Err(_) => {
                tally[2].fetch_add(1, Relaxed);
                std::fs::write(&path, &text).unwrap();
                peak_bytes(|| read_csv(&path))
            }
        };
        assert!(
            peak <= bound,
            "case {case}: peak {peak} bytes for {} input bytes",
            text.len()
        );
        match result {
            Ok(demos) => {
                tally[0].fetch_add(1, Relaxed);
                check_demos(&demos);
            }
            Err(error) => {
                tally[1].fetch_add(1, Relaxed);
                check_error(&error, &text);
            }
        }
    });
    let _ = std::fs::remove_file(&file);
    let [ok, failed, not_utf8] = [0, 1, 2].map(|k| outcomes[k].load(Relaxed));
    eprintln!("{MUTANTS} mutants: {ok} read, {failed} errors ({not_utf8} not UTF-8)");
    // Both outcomes must be common, or the mutants do not probe the reader.
    assert!(
        ok >= MUTANTS / 20 && failed >= MUTANTS / 20,
        "{ok} {failed}"
    );
    assert!(not_utf8 >= MUTANTS / 100, "{not_utf8}");
}
