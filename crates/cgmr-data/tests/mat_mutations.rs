//! Deterministic mutation test of the MAT reader and the LASA loader: a few thousand
//! mutants of LASA-shaped files that this test writes itself (synthetic motions, never
//! the LASA files), each answered without a panic by a typed error or a valid result,
//! within the memory budget and without hanging.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::Duration;

use cgmr_data::DataError;
use cgmr_data::lasa::{self, LasaMotion};
use cgmr_data::mat5::{self, MatValue, memory_budget};
use cgmr_data::synthetic::{Shape, SyntheticConfig};
use common::measure::{CountingAllocator, each_within, peak_bytes};
use common::mutate::{Rng, assert_valid, mutate_bytes};
use common::*;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

const MUTANTS: usize = 4000;
const SEED: u64 = 0x11_2024;

/// What a parse may allocate beyond `memory_budget(input)`: the list of variables
/// growing by doubling, and an error value.
const PARSE_SLACK: u64 = 64 << 10;

fn motion(shape: Shape, dim: usize, demos: usize, samples: usize) -> LasaMotion {
    let demos = SyntheticConfig::builder()
        .shape(shape)
        .dim(dim)
        .demos(demos)
        .samples(samples)
        .dt(0.01)
        .scale(50.0)
        .noise(0.02)
        .build()
        .unwrap()
        .generate()
        .unwrap();
    LasaMotion {
        name: "m".into(),
        dt: 0.01,
        demos,
    }
}

/// LASA-shaped files, plain and compressed, plus one built by hand with packed (small)
/// elements, which the library's writer does not produce.
fn base_files() -> Vec<Vec<u8>> {
    let mut files = Vec::new();
    for (motion, compress) in [
        (motion(Shape::CurvedApproach, 2, 7, 30), false),
        (motion(Shape::SCurve, 3, 3, 20), false),
        (motion(Shape::Spiral, 2, 7, 30), true),
    ] {
        files.push(lasa::encode_motion(&motion, compress).unwrap());
    }
    let packed = matrix_of(&[
        flags(6, 0),
        dims_element(&[1, 1]),
        name_element("dt"),
        small(MI_UINT8, &[1]),
    ]);
    let mut hand_made = header();
    hand_made.extend_from_slice(&packed);
    hand_made.extend_from_slice(&matrix(
        "demos",
        &MatValue::Cell {
            dims: vec![1, 1],
            items: vec![lasa_demo(
                &[0.0, 1.0, 2.0],
                &[3.0, 1.0, 2.0, 1.0, 0.0, 0.0],
                &[-1.0, 0.0, -2.0, -1.0, 0.0, 0.0],
                2,
            )],
        },
    ));
    files.push(hand_made);
    files
}

fn encode(file: &mat5::MatFile) -> Vec<u8> {
    let refs: Vec<(&str, &MatValue)> = file
        .variables()
        .iter()
        .map(|(n, v)| (n.as_str(), v))
        .collect();
    mat5::encode(&refs, false).unwrap()
}

fn check_motion(motion: &LasaMotion) {
    assert!(!motion.demos.is_empty());
    assert!(motion.dt.is_finite() && motion.dt > 0.0);
    let dim = motion.demos[0].dim();
    for demo in &motion.demos {
        assert_valid(demo, dim);
    }
}

fn check_error(error: &DataError) {
    assert!(
        matches!(
            error,
            DataError::Mat { .. }
                | DataError::LasaLayout { .. }
                | DataError::LasaDemonstration { .. }
        ),
        "{error:?}"
    );
    let message = error.to_string();
    assert!(
        !message.is_empty() && !message.chars().any(char::is_control),
        "{message:?}"
    );
}

#[test]
fn mutated_mat_files_give_typed_errors_or_valid_values_within_the_budget() {
    let bases = base_files();
    for base in &bases {
        check_motion(&lasa::parse_motion("base", base).unwrap());
    }
    let outcomes = Arc::new(Outcomes::default());
    let tally = Arc::clone(&outcomes);
    // Normal time per mutant: well under a millisecond; 5 s is a hang.
    each_within(Duration::from_secs(5), MUTANTS, move |case| {
        let mut rng = Rng::new(SEED ^ case as u64);
        let mut bytes = rng.pick(&bases).clone();
        // Mostly past the header, where the structure is; sometimes the header too.
        let protect = if rng.below(10) == 0 { 0 } else { 128 };
        for _ in 0..1 + rng.below(3) {
            mutate_bytes(&mut rng, &mut bytes, protect);
        }
        let budget = memory_budget(bytes.len());
        let (parsed, peak) = peak_bytes(|| mat5::parse(&bytes));
        tally.peak.fetch_max(peak, Relaxed);
        assert!(
            peak as u64 <= budget + PARSE_SLACK,
            "case {case}: parse peaked at {peak} bytes for {} input bytes (budget {budget})",
            bytes.len()
        );
        match parsed {
            // What the reader returns, the writer writes back and the reader reads again,
            // bit for bit (compared as bytes: a mutant may hold NaN).
            Ok(file) => {
                tally.parsed.fetch_add(1, Relaxed);
                let written = encode(&file);
                let again = mat5::parse(&written).unwrap();
                assert!(
                    encode(&again) == written,
                    "case {case}: re-encoding differs"
                );
            }
            Err(error) => check_error(&error),
        }
        // The loader copies the decoded numbers into demonstrations: at most twice.
        let (loaded, peak) = peak_bytes(|| lasa::parse_motion("m", &bytes));
        assert!(
            peak as u64 <= 2 * budget + PARSE_SLACK,
            "case {case}: loading peaked at {peak} bytes for {} input bytes",
            bytes.len()
        );
        match loaded {
            Ok(motion) => {
                tally.loaded.fetch_add(1, Relaxed);
                check_motion(&motion);
            }
            Err(error) => check_error(&error),
        }
    });
    let (parsed, loaded) = (outcomes.parsed.load(Relaxed), outcomes.loaded.load(Relaxed));
    eprintln!(
        "{MUTANTS} mutants: {parsed} parse, {loaded} load as motions; largest parse peak {} bytes",
        outcomes.peak.load(Relaxed)
    );
    // Both outcomes must be common, or the mutants do not probe the reader.
    assert!(
        (MUTANTS / 20..=MUTANTS - MUTANTS / 20).contains(&parsed),
        "{parsed}"
    );
    assert!(loaded >= MUTANTS / 50, "{loaded}");
}

#[derive(Default)]
struct Outcomes {
    parsed: AtomicUsize,
    loaded: AtomicUsize,
    peak: AtomicUsize,
}
