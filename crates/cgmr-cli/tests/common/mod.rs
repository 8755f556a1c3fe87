//! Running the built `cgmr` binary on files the tests make.

#![allow(dead_code)] // each test file uses part of this

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use cgmr::data::synthetic::SyntheticConfig;
use cgmr::data::write_csv;

/// A fresh directory under the system's temporary one, removed when dropped.
pub struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    pub fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("cgmr-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch { dir }
    }

    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// What a run of the binary gave.
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    fn from(output: Output) -> Run {
        Run {
            code: output
                .status
                .code()
                .expect("the binary was killed by a signal"),
            stdout: String::from_utf8(output.stdout).expect("stdout is UTF-8"),
            stderr: String::from_utf8(output.stderr).expect("stderr is UTF-8"),
        }
    }

    /// Asserts success and returns standard output.
    #[track_caller]
    pub fn ok(self) -> String {
        assert_eq!(
            self.code, 0,
            "stdout:\n{}\nstderr:\n{}",
            self.stdout, self.stderr
        );
        self.stdout
    }

    /// Asserts failure with `code` and a message on standard error containing `needle`.
    #[track_caller]
    pub fn fails(self, code: i32, needle: &str) {
        assert_eq!(
            self.code, code,
            "stdout:\n{}\nstderr:\n{}",
            self.stdout, self.stderr
        );
        assert!(
            self.stderr.contains(needle),
            "expected {needle:?} in stderr:\n{}",
            self.stderr
        );
    }
}

/// Runs `cgmr` with these arguments.
pub fn cgmr<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Run {
    Run::from(
        Command::new(env!("CARGO_BIN_EXE_cgmr"))
            .args(args)
            .output()
            .expect("the binary runs"),
    )
}

/// Writes made-up demonstrations ending at `target` (2-D or 3-D) as CSV to `path`:
/// three curved approaches from about `scale` away, `samples` samples `dt` apart.
pub fn write_demos(path: &Path, target: &[f64], scale: f64, samples: usize, dt: f64) {
    let demos = SyntheticConfig::builder()
        .dim(target.len())
        .target(target.to_vec())
        .scale(scale)
        .samples(samples)
        .dt(dt)
        .build()
        .unwrap()
        .generate()
        .unwrap();
    let mut file = std::fs::File::create(path).unwrap();
    write_csv(&demos, &mut file).unwrap();
}

/// Parses a CSV of numbers with a header into the header and rows of fields.
pub fn read_table(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

/// Runs `cgmr learn demos -o model` with `options` added.
pub fn learn(demos: &Path, model: &Path, options: &[&str]) -> Run {
    let mut args = vec![
        "learn".as_ref(),
        demos.as_os_str(),
        "-o".as_ref(),
        model.as_os_str(),
    ];
    args.extend(options.iter().map(std::ffi::OsStr::new));
    cgmr(&args)
}
