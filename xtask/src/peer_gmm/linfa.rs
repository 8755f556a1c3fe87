//! The Rust peer: linfa-clustering's `GaussianMixtureModel` in the separate cargo project
//! `xtask/peers/linfa/` (not a workspace member), built in release on demand and driven as
//! a line server like the Python one.

use std::path::PathBuf;
use std::process::Command;

use serde::{Deserialize, Serialize};

use super::protocol::LineServer;
use super::{PeerError, Settings, SweepRequest, VersionsRequest};
use crate::lasa_dir::workspace_root;

/// The peer's own target directory, inside the workspace's (ignored by git).
const TARGET_DIR: &str = "target/peer-linfa";

/// `linfa-clustering` and `ndarray` as locked by the peer project.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub(super) struct LinfaVersions {
    pub(super) linfa_clustering: String,
    pub(super) ndarray: String,
}

/// One linfa sweep: per K, `None` where the fit failed.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub(super) struct LinfaSweep {
    pub(super) wall_s: f64,
    pub(super) cpu_s: f64,
    pub(super) mean_log_likelihood: Vec<Option<f64>>,
    pub(super) chosen_k: Option<usize>,
    pub(super) failures: Vec<LinfaFailure>,
    /// Per K: samples whose density linfa's own `ln(sum exp)` sends to `-inf` under the
    /// fitted model (`None` for failed K).
    pub(super) underflow_samples: Vec<Option<usize>>,
}

/// A K whose fit failed, and linfa's one-line reason.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
pub(super) struct LinfaFailure {
    pub(super) k: usize,
    pub(super) error: String,
}

/// The running linfa peer.
pub(super) struct LinfaServer {
    server: LineServer,
}

impl LinfaServer {
    /// Builds the peer (`cargo build --release`, a no-op once built) and starts it, its
    /// rayon pool (linfa's k-means) limited to `threads`.
    ///
    /// # Errors
    /// [`PeerError::Linfa`] if the build fails, [`PeerError::Peer`] if it cannot start.
    pub(super) fn start(threads: usize) -> Result<Self, PeerError> {
        let root = workspace_root();
        let manifest = root.join("xtask/peers/linfa/Cargo.toml");
        let target = root.join(TARGET_DIR);
        eprintln!("building the linfa peer ({})", manifest.display());
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--release", "--quiet", "--manifest-path"])
            .arg(&manifest)
            .arg("--target-dir")
            .arg(&target)
            .status()
            .map_err(|e| PeerError::Linfa {
                what: format!("cannot run cargo: {e}"),
            })?;
        if !status.success() {
            return Err(PeerError::Linfa {
                what: format!("cargo build failed ({status})"),
            });
        }
        let binary: PathBuf = target.join("release").join("cgmr-peer-linfa");
        let server = LineServer::spawn(
            "linfa peer",
            Command::new(binary).env("RAYON_NUM_THREADS", threads.to_string()),
        )?;
        Ok(Self { server })
    }

    pub(super) fn versions(&mut self) -> Result<LinfaVersions, PeerError> {
        Ok(self.server.request(&VersionsRequest { op: "versions" })?)
    }

    pub(super) fn sweep(
        &mut self,
        rows: &[[f64; 4]],
        seed: u64,
        settings: &Settings,
    ) -> Result<LinfaSweep, PeerError> {
        let reply: LinfaSweep = self.server.request(&SweepRequest {
            op: "sweep",
            rows,
            seed,
            settings,
        })?;
        let count = settings.k_max + 1 - settings.k_min;
        if reply.mean_log_likelihood.len() != count || reply.underflow_samples.len() != count {
            return Err(PeerError::Linfa {
                what: format!(
                    "{} returned {} values for {count} K",
                    self.server.peer(),
                    reply.mean_log_likelihood.len()
                ),
            });
        }
        Ok(reply)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::peer_gmm::protocol::ProtocolError;

    /// Talks to the built peer when it is there (`cargo xtask peers` builds it); the test
    /// does not build it itself.
    #[test]
    fn the_built_peer_answers_and_reports_failures() {
        let binary = workspace_root()
            .join(TARGET_DIR)
            .join("release")
            .join("cgmr-peer-linfa");
        if !binary.exists() {
            eprintln!(
                "skipped: the linfa peer is not built ({}); `cargo xtask peers` builds it",
                binary.display()
            );
            return;
        }
        let server = LineServer::spawn("linfa peer", &mut Command::new(&binary)).unwrap();
        let mut linfa = LinfaServer { server };
        assert!(!linfa.versions().unwrap().linfa_clustering.is_empty());
        // Two well-separated blobs: every K of 1..=3 fits.
        let rows: Vec<[f64; 4]> = (0..60)
            .map(|i| {
                let t = i as f64 * 0.1;
                let c = if i % 2 == 0 { 0.0 } else { 10.0 };
                [c + t.sin(), c + t.cos(), (2.0 * t).sin(), (3.0 * t).cos()]
            })
            .collect();
        let settings = Settings::sklearn(3, 1);
        let sweep = linfa.sweep(&rows, 0, &settings).unwrap();
        assert_eq!(sweep.mean_log_likelihood.len(), 3);
        assert!(sweep.failures.is_empty(), "{:?}", sweep.failures);
        // Scaled far out of exp's range, the fits fail per K instead of crashing.
        let huge: Vec<[f64; 4]> = rows.iter().map(|r| r.map(|v| v * 1e100)).collect();
        let sweep = linfa.sweep(&huge, 0, &settings).unwrap();
        assert_eq!(sweep.failures.len(), 3, "{:?}", sweep.mean_log_likelihood);
        assert!(sweep.mean_log_likelihood.iter().all(Option::is_none));
        // A bad request is a one-line error, and the server goes on.
        let bad = linfa
            .server
            .request::<LinfaSweep>(&VersionsRequest { op: "nonsense" });
        assert!(matches!(bad, Err(ProtocolError::Remote { .. })), "{bad:?}");
        assert!(linfa.versions().is_ok());
    }
}
