//! # cgmr-testkit
//!
//! Test support shared by the cgmr crates; a dev-dependency only, never published.
//!
//! Property tests are deterministic in CI: `.ci/run` fixes `PROPTEST_RNG_SEED` and
//! `PROPTEST_CASES`. To search with fresh seeds and more cases, run for example
//! `PROPTEST_CASES=2560 cargo test --release` (no seed variable: proptest draws a new one).
//! Every property must therefore scale with `PROPTEST_CASES`: cheap ones use
//! [`proptest::test_runner::Config::default`], expensive ones [`config`] with a smaller base
//! count, which is scaled by the same factor.
//!
//! ```
//! // With PROPTEST_CASES unset (or at proptest's default of 256) a base of 32 stays 32.
//! let config = cgmr_testkit::config(32);
//! assert!(config.cases >= 1);
//! ```
//!
//! Tests that need the LASA files (never committed: their licence forbids it) call
//! [`lasa_dir`], which finds them where every cgmr tool does and skips the test, loudly,
//! when they are absent, except under CI, where a missing dataset fails the test.
//!
//! [`CountingAllocator`] counts allocations and bytes per thread, for the tests of
//! allocation-free hot paths and memory bounds.
#![warn(missing_docs)]

mod alloc;

pub use alloc::{CountingAllocator, allocated_bytes, allocations, peak_bytes_during};

use std::path::PathBuf;

use proptest::test_runner::Config;

/// The LASA folder ([`cgmr_data::lasa::find_dir`]: `CGMR_LASA_DIR`, then the cache), or
/// `None` after saying on stderr that `test` is skipped.
///
/// # Panics
/// When the folder is missing and the environment variable `CI` is set: CI must not pass
/// by skipping the LASA-backed tests.
pub fn lasa_dir(test: &str) -> Option<PathBuf> {
    match cgmr_data::lasa::find_dir(None) {
        Ok(found) => Some(found.path),
        Err(error) if std::env::var_os("CI").is_some() => {
            panic!("{error}; CI is set, so {test} fails")
        }
        Err(error) => {
            eprintln!("{error}; skipping {test}");
            None
        }
    }
}

/// proptest's default number of cases, the reference `PROPTEST_CASES` is compared with.
pub const DEFAULT_CASES: u32 = 256;

/// `base` scaled by `PROPTEST_CASES / 256` (at least 1): an expensive property runs `base`
/// cases by default and ten times as many when `PROPTEST_CASES=2560`.
pub fn cases(base: u32) -> u32 {
    let env = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .unwrap_or(u64::from(DEFAULT_CASES));
    let scaled = u64::from(base) * env / u64::from(DEFAULT_CASES);
    u32::try_from(scaled.max(1)).unwrap_or(u32::MAX)
}

/// proptest's configuration (seed, persistence, ... from the environment) with
/// [`cases`]`(base)` cases.
pub fn config(base: u32) -> Config {
    Config {
        cases: cases(base),
        ..Config::default()
    }
}
