//! The command line's errors and their exit codes.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// The command line is wrong in a way only the data reveal (a start of the wrong
    /// dimension, a grid too large for the dimension).
    #[error("{message}")]
    Usage {
        /// What is wrong and what would be right.
        message: String,
    },
    /// A file could not be read as what it should be.
    #[error("cannot read {what}{}: {source}", path.as_ref().map_or_else(String::new, |p| format!(" {}", p.display())))]
    Read {
        /// `"demonstrations"`, `"model"`.
        what: &'static str,
        /// The file, when the source's message does not name it already.
        path: Option<PathBuf>,
        /// Why.
        source: Box<cgmr::Error>,
    },
    /// An output could not be written.
    #[error("cannot write {}: {source}", show(path))]
    Write {
        /// The file (`-` for standard output).
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A model could not be written.
    #[error("cannot write model {}: {source}", path.display())]
    WriteModel {
        /// The file.
        path: PathBuf,
        /// Why.
        source: Box<cgmr::Error>,
    },
    /// The library refused or failed (learning, a rollout, a metric).
    #[error("{what} failed: {source}")]
    Library {
        /// The step that failed.
        what: &'static str,
        /// Why.
        source: Box<cgmr::Error>,
    },
    /// A figure could not be drawn.
    #[error("cannot draw {}: {message}", path.display())]
    Draw {
        /// The figure's file.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
}

fn show(path: &Path) -> String {
    if path == Path::new("-") {
        "standard output".to_owned()
    } else {
        path.display().to_string()
    }
}

impl CliError {
    /// A usage error.
    pub fn usage(message: impl Into<String>) -> Self {
        CliError::Usage {
            message: message.into(),
        }
    }

    /// A failed step of the library.
    pub fn library(what: &'static str) -> impl FnOnce(cgmr::Error) -> Self {
        move |source| CliError::Library {
            what,
            source: Box::new(source),
        }
    }

    /// A failed write to `path`.
    pub fn write(path: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| CliError::Write {
            path: path.to_path_buf(),
            source,
        }
    }

    /// 2 for usage errors (as clap's own), 1 for everything else.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Usage { .. } => ExitCode::from(2),
            _ => ExitCode::FAILURE,
        }
    }
}
