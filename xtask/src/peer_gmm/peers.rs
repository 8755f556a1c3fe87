//! `cargo xtask peers`: every peer side by side in one run, one table.
//!
//! 1. The BIC sweep `K = 1..=k_max` on each LASA motion's 300 x 4 rows (as `peer-gmm`):
//!    ours, scikit-learn's `GaussianMixture` and linfa-clustering's `GaussianMixtureModel`,
//!    interleaved per repeat, the order rotated per repeat and per motion.
//! 2. GMR prediction from one mixture (ours, fitted on one motion with `--gmr-k`
//!    components; its parameters are sent to Python so every side predicts from identical
//!    parameters at identical points): ours against the `gmr` package and plain NumPy,
//!    a batch of `--batch-points` points in one call, and a loop of one-point calls.
//!
//! A peer that cannot be installed, built or started, or that fails mid-run, gets a row
//! saying so; the others go on. The table is printed and written, with a JSON of every
//! sample, to `--out`.

use std::path::PathBuf;

use serde::Serialize;

use super::gmr_peer::{
    self, Ack, Agreement, ModelRequest, PointsRequest, PredictReply, PredictRequest,
};
use super::linfa::{LinfaServer, LinfaSweep};
use super::machine::Machine;
use super::python::{self, PythonServer};
use super::report::{self, PeerVersions, Report, SweepMotion};
use super::timing::Sample;
use super::{PeerError, Settings, Sweep, SweepRequest, VersionsRequest, load_rows, our_sweep};
use crate::lasa_dir;

/// The motions of `--quick`.
const QUICK_MOTIONS: [&str; 3] = ["Angle", "CShape", "Sshape"];

/// Settings of `cargo xtask peers`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory holding the LASA `.mat` files (default: the CGMR_LASA_DIR environment
    /// variable, then the cache that `cargo xtask fetch-lasa` fills).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Comma-separated motion names for the sweep (default: the 26 single-pattern motions;
    /// with --quick: Angle, CShape, Sshape).
    #[arg(long, value_delimiter = ',')]
    motions: Vec<String>,
    /// A short run: 3 motions, 3 repeats, 20 000 batch points, 200 single calls per peer.
    #[arg(long)]
    quick: bool,
    /// Timed measurements per motion (sweep) and per mode (GMR), each side (default 5,
    /// --quick 3).
    #[arg(long)]
    repeats: Option<usize>,
    /// Largest K of the sweep (it starts at 1).
    #[arg(long, default_value_t = 15)]
    k_max: usize,
    /// Seed of the sweeps (ours: ChaCha8; scikit-learn: `random_state`; linfa: Xoshiro256+)
    /// and of the GMR fit and points.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads each peer may use (BLAS/OpenMP for Python, rayon for linfa); ours runs on 1.
    #[arg(long, default_value_t = 1)]
    peer_threads: usize,
    /// Motion the GMR mixture is fitted on.
    #[arg(long, default_value = "Angle")]
    gmr_motion: String,
    /// Components of the GMR mixture.
    #[arg(long, default_value_t = 10)]
    gmr_k: usize,
    /// Points of the batch prediction (default 100 000, --quick 20 000); our one-point loop
    /// runs over all of them.
    #[arg(long)]
    batch_points: Option<usize>,
    /// One-point calls timed per Python peer (default 1000, --quick 200).
    #[arg(long)]
    single_points: Option<usize>,
    /// Leave out the sweep.
    #[arg(long)]
    no_sweep: bool,
    /// Leave out GMR prediction.
    #[arg(long)]
    no_gmr: bool,
    /// Leave out the linfa peer (no cargo build).
    #[arg(long)]
    no_linfa: bool,
    /// Python interpreter with the peers (default: a virtual environment in
    /// target/peer-venv, made and filled with scikit-learn, gmr and NumPy when missing).
    #[arg(long)]
    python: Option<String>,
    /// Never make the virtual environment or install into it.
    #[arg(long)]
    no_install: bool,
    /// Where peers.md and peers.json go (default: target/peers).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The settings of one run, after `--quick` and the defaults.
#[derive(Debug, Clone, Serialize)]
pub(super) struct RunSettings {
    pub(super) motions: Vec<String>,
    pub(super) repeats: usize,
    pub(super) k_max: usize,
    pub(super) seed: u64,
    pub(super) peer_threads: usize,
    pub(super) gmr_motion: String,
    pub(super) gmr_k: usize,
    pub(super) batch_points: usize,
    pub(super) single_points: usize,
}

impl RunSettings {
    fn of(args: &Args) -> Result<Self, PeerError> {
        let pick = |v: Option<usize>, normal: usize, quick: usize| {
            v.unwrap_or(if args.quick { quick } else { normal })
        };
        let motions = if !args.motions.is_empty() {
            args.motions.clone()
        } else if args.quick {
            QUICK_MOTIONS.iter().map(|s| s.to_string()).collect()
        } else {
            cgmr_data::lasa::SINGLE_PATTERN
                .iter()
                .map(|s| s.to_string())
                .collect()
        };
        let s = RunSettings {
            motions,
            repeats: pick(args.repeats, 5, 3),
            k_max: args.k_max,
            seed: args.seed,
            peer_threads: args.peer_threads,
            gmr_motion: args.gmr_motion.clone(),
            gmr_k: args.gmr_k,
            batch_points: pick(args.batch_points, 100_000, 20_000),
            single_points: pick(args.single_points, 1000, 200),
        };
        if s.repeats == 0 || s.k_max == 0 || s.peer_threads == 0 || s.gmr_k == 0 {
            return Err(PeerError::Usage(
                "--repeats, --k-max, --peer-threads and --gmr-k must be at least 1".into(),
            ));
        }
        if s.batch_points == 0 || s.single_points == 0 {
            return Err(PeerError::Usage(
                "--batch-points and --single-points must be at least 1".into(),
            ));
        }
        Ok(s)
    }
}

/// A peer that is running, or why it is not.
enum Peer<T> {
    Up(T),
    Down(String),
}

impl<T> Peer<T> {
    fn start(result: Result<T, PeerError>, name: &str) -> Self {
        match result {
            Ok(t) => Peer::Up(t),
            Err(e) => {
                eprintln!("{name} unavailable: {e}");
                Peer::Down(e.to_string())
            }
        }
    }

    /// Runs `f` on a running peer; an error takes the peer down for the rest of the run.
    fn call<R>(&mut self, name: &str, f: impl FnOnce(&mut T) -> Result<R, PeerError>) -> Option<R> {
        let Peer::Up(t) = self else { return None };
        match f(t) {
            Ok(r) => Some(r),
            Err(e) => {
                eprintln!("{name} failed, left out from here on: {e}");
                *self = Peer::Down(e.to_string());
                None
            }
        }
    }

    fn down_reason(&self) -> Option<&str> {
        match self {
            Peer::Up(_) => None,
            Peer::Down(why) => Some(why),
        }
    }
}

/// Runs everything and prints and writes the table.
///
/// # Errors
/// See [`PeerError`]; a missing or failing peer is not an error (its row says so).
pub fn run(args: &Args) -> Result<(), PeerError> {
    let settings = RunSettings::of(args)?;
    let dir = lasa_dir::resolve(args.data.as_deref())?;
    let mut wanted = if args.no_sweep {
        Vec::new()
    } else {
        settings.motions.clone()
    };
    if !args.no_gmr && !wanted.contains(&settings.gmr_motion) {
        wanted.push(settings.gmr_motion.clone());
    }
    lasa_dir::check_files(&dir, &wanted)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| lasa_dir::workspace_root().join("target").join("peers"));

    let packages = [python::NUMPY, python::SKLEARN, python::GMR];
    let mut py = Peer::start(
        python::interpreter(args.python.as_deref(), !args.no_install, &packages)
            .and_then(|p| PythonServer::start(&p, settings.peer_threads)),
        "Python peers",
    );
    let mut linfa = if args.no_linfa || args.no_sweep {
        Peer::Down("left out (--no-linfa)".to_owned())
    } else {
        Peer::start(LinfaServer::start(settings.peer_threads), "linfa peer")
    };
    let versions = PeerVersions {
        python: py.call("Python peers", |s| {
            s.request::<PythonVersions>(&VersionsRequest { op: "versions" })
        }),
        linfa: linfa.call("linfa peer", LinfaServer::versions),
    };
    let mut machine = Machine::now();

    let mut sweeps = Vec::new();
    if !args.no_sweep {
        let sweep_settings = Settings::sklearn(settings.k_max, 1);
        for (index, name) in settings.motions.iter().enumerate() {
            let rows = load_rows(&dir, name)?;
            let motion = sweep_motion(
                name,
                index,
                &rows,
                &settings,
                &sweep_settings,
                &mut py,
                &mut linfa,
            )?;
            eprintln!("{}", motion.progress());
            sweeps.push(motion);
        }
    }
    let mut probes = Vec::new();
    if let (Some(first), Peer::Up(_)) = (settings.motions.first(), &linfa) {
        let rows = load_rows(&dir, first)?;
        for scale in PROBE_SCALES {
            let scaled: Vec<[f64; 4]> = rows.iter().map(|r| r.map(|v| v * scale)).collect();
            let sweep_settings = Settings::sklearn(settings.k_max, 1);
            let ours = our_sweep(first, &scaled, settings.seed, &sweep_settings)
                .map_err(|e| e.to_string());
            let Some(theirs) = linfa.call("linfa", |l| {
                l.sweep(&scaled, settings.seed, &sweep_settings)
            }) else {
                break;
            };
            probes.push(ScaleProbe {
                motion: first.clone(),
                scale,
                ours,
                linfa: theirs,
            });
        }
    }
    let gmr = if args.no_gmr {
        None
    } else {
        Some(gmr_comparison(&dir, &settings, &mut py)?)
    };
    machine.finish();
    let report = Report {
        machine,
        versions,
        settings,
        sweeps,
        sklearn_down: py.down_reason().map(str::to_owned),
        linfa_down: linfa.down_reason().map(str::to_owned),
        gmr,
        probes,
    };
    let markdown = report::render(&report);
    println!("{markdown}");
    report::write(&out_dir, &report, &markdown)?;
    eprintln!(
        "wrote {} and {}",
        out_dir.join("peers.md").display(),
        out_dir.join("peers.json").display()
    );
    Ok(())
}

/// The three sweeps on one motion, `repeats` times, the order rotated by `index + repeat`.
fn sweep_motion(
    name: &str,
    index: usize,
    rows: &[[f64; 4]],
    settings: &RunSettings,
    sweep_settings: &Settings,
    py: &mut Peer<PythonServer>,
    linfa: &mut Peer<LinfaServer>,
) -> Result<SweepMotion, PeerError> {
    let seed = settings.seed;
    let (mut ours, mut sklearn, mut linfa_runs): (Vec<Sweep>, Vec<Sweep>, Vec<LinfaSweep>) =
        (Vec::new(), Vec::new(), Vec::new());
    for repeat in 0..settings.repeats {
        for slot in 0..3 {
            match (slot + index + repeat) % 3 {
                0 => ours.push(our_sweep(name, rows, seed, sweep_settings)?),
                1 => {
                    let reply = py.call("scikit-learn", |s| {
                        let sweep: Sweep = s.request(&SweepRequest {
                            op: "sweep",
                            rows,
                            seed,
                            settings: sweep_settings,
                        })?;
                        check_sweep_shape(&sweep, sweep_settings)?;
                        Ok(sweep)
                    });
                    sklearn.extend(reply);
                }
                _ => {
                    let reply = linfa.call("linfa", |l| l.sweep(rows, seed, sweep_settings));
                    linfa_runs.extend(reply);
                }
            }
        }
    }
    Ok(SweepMotion {
        name: name.to_owned(),
        ours,
        sklearn,
        linfa: linfa_runs,
    })
}

fn check_sweep_shape(sweep: &Sweep, settings: &Settings) -> Result<(), PeerError> {
    let count = settings.k_max + 1 - settings.k_min;
    if sweep.mean_log_likelihood.len() != count || sweep.chosen_k == 0 {
        return Err(PeerError::Python {
            what: format!(
                "scikit-learn returned {} values for {count} K",
                sweep.mean_log_likelihood.len()
            ),
        });
    }
    Ok(())
}

/// The data scales of the linfa probe: the log-densities shift by `-d ln s`, so past about
/// `s = 1e80` (d = 4) every density underflows outside log space.
const PROBE_SCALES: [f64; 3] = [1e70, 1e75, 1e80];

/// One sweep of ours and linfa's on the first motion's rows times `scale`: where linfa's
/// densities, computed outside log space, underflow while ours (in log space) do not.
#[derive(Debug, Clone, Serialize)]
pub(super) struct ScaleProbe {
    pub(super) motion: String,
    pub(super) scale: f64,
    pub(super) ours: Result<Sweep, String>,
    pub(super) linfa: LinfaSweep,
}

/// Timings of one GMR side: per repeat, one batch and one loop of single calls.
#[derive(Debug, Clone, Default, Serialize)]
pub(super) struct GmrSide {
    pub(super) batch: Vec<Sample>,
    /// Per call (the loop's time divided by its calls).
    pub(super) single: Vec<Sample>,
    pub(super) single_calls: usize,
    pub(super) batch_agreement: Option<Agreement>,
    pub(super) single_agreement: Option<Agreement>,
    /// Why this side has no (or no further) numbers.
    pub(super) down: Option<String>,
}

/// The GMR comparison's results.
#[derive(Debug, Clone, Serialize)]
pub(super) struct GmrComparison {
    pub(super) motion: String,
    pub(super) k: usize,
    pub(super) batch_points: usize,
    pub(super) ours: GmrSide,
    pub(super) gmr: GmrSide,
    pub(super) numpy: GmrSide,
}

fn gmr_comparison(
    dir: &std::path::Path,
    settings: &RunSettings,
    py: &mut Peer<PythonServer>,
) -> Result<GmrComparison, PeerError> {
    let rows = load_rows(dir, &settings.gmr_motion)?;
    let setup = gmr_peer::setup(
        &settings.gmr_motion,
        &rows,
        settings.gmr_k,
        settings.seed,
        settings.batch_points,
    )?;
    let (gmr, x) = (&setup.gmr, &setup.points);
    let (m, o) = (gmr.input_dim(), gmr.output_dim());
    let n = x.len() / m;
    let single_n = settings.single_points.min(n);
    let mut reference = vec![0.0; n * o];
    gmr_peer::our_batch(gmr, x, &mut reference)?;
    let mut single_reference = vec![0.0; n * o];
    gmr_peer::our_single(gmr, x, &mut single_reference);

    let loaded = py.call("Python GMR peers", |s| {
        s.request::<Ack>(&ModelRequest::of(gmr))?;
        s.request::<Ack>(&PointsRequest {
            op: "gmr_points",
            x: x.chunks_exact(m).collect(),
        })?;
        Ok(())
    });
    let mut ours = GmrSide {
        single_calls: n,
        ..GmrSide::default()
    };
    ours.single_agreement = gmr_peer::agreement(
        &single_reference,
        &reference
            .chunks_exact(o)
            .map(<[f64]>::to_vec)
            .collect::<Vec<_>>(),
        o,
    )
    .ok();
    let mut peers = [("gmr", GmrSide::default()), ("numpy", GmrSide::default())];
    if loaded.is_none() {
        for (_, side) in &mut peers {
            side.down = Some(py.down_reason().unwrap_or("unavailable").to_owned());
        }
    }
    let mut out = vec![0.0; n * o];
    for repeat in 0..settings.repeats {
        for (mode, count) in [("batch", n), ("single", single_n)] {
            for slot in 0..3 {
                let side = (slot + repeat) % 3;
                if side == 0 {
                    if mode == "batch" {
                        ours.batch.push(gmr_peer::our_batch(gmr, x, &mut out)?);
                    } else {
                        let s = gmr_peer::our_single(gmr, x, &mut out);
                        ours.single.push(per_call(s, n));
                    }
                    continue;
                }
                let (implementation, peer) = &mut peers[side - 1];
                if peer.down.is_some() {
                    continue;
                }
                let first = repeat == 0;
                let reply = py.call(implementation, |s| {
                    s.request::<PredictReply>(&PredictRequest {
                        op: "predict",
                        implementation,
                        mode,
                        count,
                        return_outputs: first,
                    })
                });
                let Some(reply) = reply else {
                    peer.down = Some(py.down_reason().unwrap_or("failed").to_owned());
                    continue;
                };
                let sample = Sample {
                    wall_s: reply.wall_s,
                    cpu_s: reply.cpu_s,
                };
                if mode == "batch" {
                    peer.batch.push(sample);
                } else {
                    peer.single_calls = reply.calls;
                    peer.single.push(per_call(sample, reply.calls.max(1)));
                }
                if let Some(y) = reply.y {
                    let ours_part = &reference[..count * o];
                    let checked = gmr_peer::agreement(ours_part, &y, o);
                    match (checked, mode) {
                        (Ok(a), "batch") => peer.batch_agreement = Some(a),
                        (Ok(a), _) => peer.single_agreement = Some(a),
                        (Err(e), _) => {
                            peer.down = Some(format!("{implementation}: bad output shape: {e}"));
                        }
                    }
                }
            }
        }
    }
    let [(_, gmr_side), (_, numpy_side)] = peers;
    Ok(GmrComparison {
        motion: settings.gmr_motion.clone(),
        k: settings.gmr_k,
        batch_points: n,
        ours,
        gmr: gmr_side,
        numpy: numpy_side,
    })
}

fn per_call(s: Sample, calls: usize) -> Sample {
    Sample {
        wall_s: s.wall_s / calls as f64,
        cpu_s: s.cpu_s / calls as f64,
    }
}

/// Versions the Python server reports.
#[derive(Debug, Clone, serde::Deserialize, Serialize)]
pub(super) struct PythonVersions {
    pub(super) python: String,
    pub(super) numpy: String,
    pub(super) sklearn: Option<String>,
    pub(super) gmr: Option<String>,
}
