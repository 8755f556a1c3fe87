//! scikit-learn's side: a virtual environment made on demand, and the line server
//! `xtask/peer/sklearn_bic.py` driven one request at a time.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::PeerError;
use crate::lasa_dir::workspace_root;

/// The virtual environment the command makes when no `--python` is given (ignored by git).
const VENV: &str = "target/peer-venv";

/// An interpreter that imports scikit-learn and NumPy: `explicit` as given, else the
/// workspace's virtual environment, made with `python3 -m venv` and filled with
/// `pip install scikit-learn` when missing (unless `install` is false).
///
/// # Errors
/// [`PeerError::NoSklearn`] when the interpreter lacks scikit-learn and installing is not
/// allowed or failed; [`PeerError::Python`] when an install step cannot run.
pub(super) fn interpreter(explicit: Option<&str>, install: bool) -> Result<PathBuf, PeerError> {
    if let Some(python) = explicit {
        return if imports_sklearn(Path::new(python)) {
            Ok(PathBuf::from(python))
        } else {
            Err(PeerError::NoSklearn {
                python: python.to_owned(),
                hint: "install it there, or leave out --python to use a virtual environment",
            })
        };
    }
    let venv = workspace_root().join(VENV);
    let python = venv.join("bin").join("python3");
    if python.exists() && imports_sklearn(&python) {
        return Ok(python);
    }
    if !install {
        return Err(PeerError::NoSklearn {
            python: python.display().to_string(),
            hint: "run without --no-install to make the virtual environment",
        });
    }
    if !python.exists() {
        eprintln!("making a virtual environment in {}", venv.display());
        run_step(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
    }
    eprintln!("installing scikit-learn into {}", venv.display());
    run_step(Command::new(&python).args(["-m", "pip", "install", "--quiet", "scikit-learn"]))?;
    if imports_sklearn(&python) {
        Ok(python)
    } else {
        Err(PeerError::NoSklearn {
            python: python.display().to_string(),
            hint: "pip reported success but the import fails",
        })
    }
}

fn imports_sklearn(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", "import sklearn, numpy"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn run_step(command: &mut Command) -> Result<(), PeerError> {
    let what = format!("{command:?}");
    let status = command.status().map_err(|e| PeerError::Python {
        what: format!("cannot run {what}: {e}"),
    })?;
    if status.success() {
        Ok(())
    } else {
        Err(PeerError::Python {
            what: format!("{what} failed ({status})"),
        })
    }
}

/// The running `sklearn_bic.py`, answering one JSON line per request line.
pub(super) struct SklearnServer {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    python: PathBuf,
}

impl SklearnServer {
    /// Starts the script under `python`, its BLAS and OpenMP pools limited to `threads`.
    ///
    /// # Errors
    /// [`PeerError::Python`] if it cannot be started.
    pub(super) fn start(python: &Path, threads: usize) -> Result<Self, PeerError> {
        let script = workspace_root()
            .join("xtask")
            .join("peer")
            .join("sklearn_bic.py");
        let threads = threads.to_string();
        let mut child = Command::new(python)
            .arg(&script)
            .env("OMP_NUM_THREADS", &threads)
            .env("OPENBLAS_NUM_THREADS", &threads)
            .env("MKL_NUM_THREADS", &threads)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| PeerError::Python {
                what: format!("cannot run {}: {e}", python.display()),
            })?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(PeerError::Python {
                what: "no pipes to the Python side".to_owned(),
            });
        };
        Ok(Self {
            child,
            stdin,
            stdout: BufReader::new(stdout),
            python: python.to_path_buf(),
        })
    }

    /// Sends one request and reads its reply.
    ///
    /// # Errors
    /// [`PeerError::NoSklearn`] if the script exited with status 3, [`PeerError::Python`]
    /// if it died or answered something unreadable.
    pub(super) fn request<R: DeserializeOwned>(
        &mut self,
        request: &impl Serialize,
    ) -> Result<R, PeerError> {
        let mut line = serde_json::to_string(request).map_err(|e| PeerError::Python {
            what: e.to_string(),
        })?;
        line.push('\n');
        let sent = self
            .stdin
            .write_all(line.as_bytes())
            .and_then(|()| self.stdin.flush());
        let mut reply = String::new();
        let read = sent.and_then(|()| self.stdout.read_line(&mut reply));
        if !matches!(read, Ok(n) if n > 0) {
            return Err(self.died());
        }
        serde_json::from_str(&reply).map_err(|e| PeerError::Python {
            what: format!("unreadable reply from sklearn_bic.py: {e}"),
        })
    }

    /// The error for a script that stopped answering, from its exit status.
    fn died(&mut self) -> PeerError {
        match self.child.wait().map(|s| s.code()) {
            Ok(Some(3)) => PeerError::NoSklearn {
                python: self.python.display().to_string(),
                hint: "the import failed in the server",
            },
            status => PeerError::Python {
                what: format!("sklearn_bic.py stopped answering (exit {status:?})"),
            },
        }
    }
}

impl Drop for SklearnServer {
    fn drop(&mut self) {
        let _ = self.stdin.write_all(b"{\"op\": \"quit\"}\n");
        let _ = self.stdin.flush();
        let _ = self.child.wait();
    }
}
