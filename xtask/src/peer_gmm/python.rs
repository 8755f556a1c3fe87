//! The Python peers: a virtual environment made on demand, and the line server
//! `xtask/peer/peer_server.py` driven one request at a time.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::PeerError;
use super::protocol::{LineServer, ProtocolError};
use crate::lasa_dir::workspace_root;

/// The virtual environment the commands make when no `--python` is given (ignored by git).
const VENV: &str = "target/peer-venv";

/// A Python package a peer needs: its import name and its name for pip.
#[derive(Debug, Clone, Copy)]
pub(super) struct Package {
    pub(super) import: &'static str,
    pub(super) pip: &'static str,
}

pub(super) const NUMPY: Package = Package {
    import: "numpy",
    pip: "numpy",
};
pub(super) const SKLEARN: Package = Package {
    import: "sklearn",
    pip: "scikit-learn",
};
pub(super) const GMR: Package = Package {
    import: "gmr",
    pip: "gmr",
};

/// An interpreter that imports every one of `packages`: `explicit` as given, else the
/// workspace's virtual environment, made with `python3 -m venv` and filled with
/// `pip install` of the missing packages (unless `install` is false).
///
/// # Errors
/// [`PeerError::NoPython`] naming the first package that is still missing, when installing
/// is not allowed or failed; [`PeerError::Python`] when an install step cannot run.
pub(super) fn interpreter(
    explicit: Option<&str>,
    install: bool,
    packages: &[Package],
) -> Result<PathBuf, PeerError> {
    let missing = |python: &Path| -> Vec<Package> {
        packages
            .iter()
            .copied()
            .filter(|p| !imports(python, p.import))
            .collect()
    };
    if let Some(python) = explicit {
        return match missing(Path::new(python)).first() {
            None => Ok(PathBuf::from(python)),
            Some(p) => Err(PeerError::NoPython {
                python: python.to_owned(),
                package: p.pip,
                hint: "install it there, or leave out --python to use a virtual environment",
            }),
        };
    }
    let venv = workspace_root().join(VENV);
    let python = venv.join("bin").join("python3");
    let absent = if python.exists() {
        missing(&python)
    } else {
        packages.to_vec()
    };
    let Some(first) = absent.first() else {
        return Ok(python);
    };
    if !install {
        return Err(PeerError::NoPython {
            python: python.display().to_string(),
            package: first.pip,
            hint: "run without --no-install to install it into the virtual environment",
        });
    }
    if !python.exists() {
        eprintln!("making a virtual environment in {}", venv.display());
        run_step(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
    }
    let names: Vec<&str> = absent.iter().map(|p| p.pip).collect();
    eprintln!("installing {} into {}", names.join(", "), venv.display());
    run_step(
        Command::new(&python)
            .args(["-m", "pip", "install", "--quiet"])
            .args(&names),
    )?;
    match missing(&python).first() {
        None => Ok(python),
        Some(p) => Err(PeerError::NoPython {
            python: python.display().to_string(),
            package: p.pip,
            hint: "pip reported success but the import fails",
        }),
    }
}

fn imports(python: &Path, module: &str) -> bool {
    Command::new(python)
        .args(["-c", &format!("import {module}")])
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

/// The running `peer_server.py`.
pub(super) struct PythonServer {
    server: LineServer,
    python: PathBuf,
}

impl PythonServer {
    /// Starts the script under `python`, its BLAS and OpenMP pools limited to `threads`.
    ///
    /// # Errors
    /// [`PeerError::Peer`] if it cannot be started.
    pub(super) fn start(python: &Path, threads: usize) -> Result<Self, PeerError> {
        let script = workspace_root()
            .join("xtask")
            .join("peer")
            .join("peer_server.py");
        let threads = threads.to_string();
        let server = LineServer::spawn(
            "peer_server.py",
            Command::new(python)
                .arg(&script)
                .env("OMP_NUM_THREADS", &threads)
                .env("OPENBLAS_NUM_THREADS", &threads)
                .env("MKL_NUM_THREADS", &threads),
        )?;
        Ok(Self {
            server,
            python: python.to_path_buf(),
        })
    }

    /// Sends one request and reads its reply.
    ///
    /// # Errors
    /// [`PeerError::NoPython`] if the script exited with status 3 (no NumPy),
    /// [`PeerError::Peer`] if it died, failed the request or answered something unreadable.
    pub(super) fn request<R: DeserializeOwned>(
        &mut self,
        request: &impl Serialize,
    ) -> Result<R, PeerError> {
        match self.server.request(request) {
            Ok(reply) => Ok(reply),
            Err(ProtocolError::Closed { .. }) if self.server.exit_code() == Some(3) => {
                Err(PeerError::NoPython {
                    python: self.python.display().to_string(),
                    package: NUMPY.pip,
                    hint: "the import failed in the server",
                })
            }
            Err(e) => Err(e.into()),
        }
    }
}
