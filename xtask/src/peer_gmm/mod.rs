//! `cargo xtask peer-gmm`: our EM + BIC sweep against scikit-learn's on LASA, in one run,
//! the two sides timed motion by motion.
//!
//! For each single-pattern LASA motion: the first 3 demonstrations, every 10th sample, rows
//! `[x1, x2, v1, v2]` (300 x 4). Both sides sweep `K = 1..=15` with scikit-learn's
//! `GaussianMixture` settings (full covariances, tol 1e-3, reg_covar 1e-6, max_iter 100,
//! k-means initialisation, the same `n_init`); ours runs on one thread, scikit-learn's
//! thread pools are limited to `--sklearn-threads`. scikit-learn runs in
//! `xtask/peer/peer_server.py`, started once as a line server (`python.rs`, `protocol.rs`),
//! from a virtual environment the command makes when needed. Per motion the sides alternate which goes
//! first over the repeats, so a change in the machine's load hits both; each sweep's wall
//! and process CPU time is recorded (`timing.rs`). A Markdown table compares chosen K,
//! mean log-likelihood, and the times with their spread over the repeats.

mod gmr_peer;
mod linfa;
mod machine;
pub mod peers;
mod protocol;
mod python;
mod report;
mod timing;

use std::path::{Path, PathBuf};

use cgmr_gmm::{Criterion, EmConfig, select_components};
use serde::{Deserialize, Serialize};

use crate::lasa_dir::{self, LasaDirError};
use protocol::ProtocolError;
use python::PythonServer;
use timing::{Sample, Spread, timed};

/// Settings of `cargo xtask peer-gmm`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory holding the LASA `.mat` files (default: the CGMR_LASA_DIR environment
    /// variable, then the cache that `cargo xtask fetch-lasa` fills).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Comma-separated motion names (default: the 26 single-pattern motions).
    #[arg(long, value_delimiter = ',')]
    motions: Vec<String>,
    /// EM restarts per K, on both sides.
    #[arg(long, default_value_t = 1)]
    n_init: usize,
    /// Largest K of the sweep (it starts at 1).
    #[arg(long, default_value_t = 15)]
    k_max: usize,
    /// Seed (ours: ChaCha8 seed of the first restart; scikit-learn: `random_state`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also sweep with this many seeds in all (`seed, seed + 1, ...`) and compare the
    /// seed-averaged log-likelihoods per K: one k-means seed is a random draw on both sides.
    #[arg(long, default_value_t = 1)]
    seeds: usize,
    /// Threads scikit-learn may use (OMP/OpenBLAS/MKL); 1 matches our single thread and
    /// avoids oversubscribing a busy machine.
    #[arg(long, default_value_t = 1)]
    sklearn_threads: usize,
    /// Timed sweeps per motion and side, alternating which side goes first.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Python interpreter with scikit-learn (default: a virtual environment in
    /// target/peer-venv, made and filled with scikit-learn when missing).
    #[arg(long)]
    python: Option<String>,
    /// Never make the virtual environment or install into it.
    #[arg(long)]
    no_install: bool,
    /// Also print the mean log-likelihood at every K, both sides.
    #[arg(long)]
    per_k: bool,
}

/// Why the comparison could not run.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// No usable data directory.
    #[error(transparent)]
    DataDir(#[from] LasaDirError),
    /// A bad command-line value.
    #[error("{0}")]
    Usage(String),
    /// A motion could not be loaded.
    #[error("cannot load LASA motion {name}: {source}")]
    Data {
        /// The motion.
        name: String,
        /// Why.
        source: cgmr_data::DataError,
    },
    /// Our sweep failed.
    #[error("our BIC sweep failed on {name}: {source}")]
    Fit {
        /// The motion.
        name: String,
        /// Why.
        source: cgmr_gmm::GmmError,
    },
    /// A Python package is missing.
    #[error("{package} is not importable by {python} ({hint})")]
    NoPython {
        /// The interpreter tried.
        python: String,
        /// The package (its pip name).
        package: &'static str,
        /// What to do.
        hint: &'static str,
    },
    /// A peer server failed or answered badly.
    #[error(transparent)]
    Peer(#[from] ProtocolError),
    /// The linfa peer could not be built.
    #[error("linfa peer: {what}")]
    Linfa {
        /// What happened.
        what: String,
    },
    /// Our GMR failed.
    #[error("our GMR failed: {0}")]
    Gmr(cgmr_gmm::GmmError),
    /// The report could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// The Python side failed otherwise.
    #[error("{what}")]
    Python {
        /// What happened.
        what: String,
    },
}

/// The sweep settings both sides use, sent with every request.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Settings {
    pub(super) k_min: usize,
    pub(super) k_max: usize,
    pub(super) tol: f64,
    pub(super) reg_covar: f64,
    pub(super) max_iter: usize,
    pub(super) n_init: usize,
}

impl Settings {
    /// scikit-learn's `GaussianMixture` defaults, `K = 1..=k_max`.
    pub(super) fn sklearn(k_max: usize, n_init: usize) -> Self {
        Settings {
            k_min: 1,
            k_max,
            tol: 1e-3,
            reg_covar: 1e-6,
            max_iter: 100,
            n_init,
        }
    }
}

#[derive(Serialize)]
pub(super) struct SweepRequest<'a> {
    pub(super) op: &'static str,
    pub(super) rows: &'a [[f64; 4]],
    pub(super) seed: u64,
    pub(super) settings: &'a Settings,
}

#[derive(Serialize)]
pub(super) struct VersionsRequest {
    pub(super) op: &'static str,
}

#[derive(Deserialize)]
struct Versions {
    python: String,
    sklearn: Option<String>,
    numpy: String,
}

/// One sweep's results, ours or scikit-learn's.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub(super) struct Sweep {
    #[serde(default)]
    pub(super) wall_s: f64,
    #[serde(default)]
    pub(super) cpu_s: f64,
    pub(super) mean_log_likelihood: Vec<f64>,
    pub(super) iterations: Vec<usize>,
    pub(super) chosen_k: usize,
}

/// Our sweep on `rows` with scikit-learn's semantics (no standardisation, `reg_covar` in
/// data units), timed, on this thread.
pub(super) fn our_sweep(
    name: &str,
    rows: &[[f64; 4]],
    seed: u64,
    settings: &Settings,
) -> Result<Sweep, PeerError> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let fit_error = |source| PeerError::Fit {
        name: name.to_owned(),
        source,
    };
    let config = EmConfig::builder(1)
        .scaling(cgmr_gmm::Scaling::None)
        .tol(settings.tol)
        .reg_covar(settings.reg_covar)
        .max_iter(settings.max_iter)
        .n_init(settings.n_init)
        .seed(seed)
        .build()
        .map_err(fit_error)?;
    let (selection, sample) = timed(|| {
        select_components(
            settings.k_min..=settings.k_max,
            &config,
            4,
            &flat,
            Criterion::Bic,
        )
    });
    let selection = selection.map_err(fit_error)?;
    Ok(Sweep {
        wall_s: sample.wall_s,
        cpu_s: sample.cpu_s,
        mean_log_likelihood: selection
            .scores
            .iter()
            .map(|s| s.mean_log_likelihood)
            .collect(),
        iterations: selection.scores.iter().map(|s| s.iterations).collect(),
        chosen_k: selection.best_n_components,
    })
}

/// One side of one motion: the timed sweeps at the first seed and one sweep per seed.
struct Side {
    times: Vec<Sample>,
    /// Per seed.
    sweeps: Vec<Sweep>,
}

impl Side {
    fn wall(&self) -> Spread {
        Spread::of(self.times.iter().map(|s| s.wall_s))
    }

    fn cpu(&self) -> Spread {
        Spread::of(self.times.iter().map(|s| s.cpu_s))
    }

    fn per_seed_ll(&self) -> Vec<Vec<f64>> {
        self.sweeps
            .iter()
            .map(|s| s.mean_log_likelihood.clone())
            .collect()
    }
}

struct MotionResult {
    name: String,
    ours: Side,
    sklearn: Side,
}

/// Runs the comparison and prints the table.
///
/// # Errors
/// See [`PeerError`].
pub fn run(args: &Args) -> Result<(), PeerError> {
    if args.n_init == 0 || args.k_max == 0 || args.repeats == 0 {
        return Err(PeerError::Usage(
            "--n-init, --k-max and --repeats must be at least 1".into(),
        ));
    }
    if args.seeds == 0 || args.sklearn_threads == 0 {
        return Err(PeerError::Usage(
            "--seeds and --sklearn-threads must be at least 1".into(),
        ));
    }
    let dir = lasa_dir::resolve(args.data.as_deref())?;
    let names: Vec<String> = if args.motions.is_empty() {
        cgmr_data::lasa::SINGLE_PATTERN
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        args.motions.clone()
    };
    lasa_dir::check_files(&dir, &names)?;
    let seeds: Vec<u64> = (0..args.seeds as u64)
        .map(|i| args.seed.wrapping_add(i))
        .collect();
    let settings = Settings::sklearn(args.k_max, args.n_init);

    let python = python::interpreter(
        args.python.as_deref(),
        !args.no_install,
        &[python::NUMPY, python::SKLEARN],
    )?;
    let mut server = PythonServer::start(&python, args.sklearn_threads)?;
    let versions: Versions = server.request(&VersionsRequest { op: "versions" })?;
    let load_before = load_average();

    let mut results = Vec::with_capacity(names.len());
    for (index, name) in names.iter().enumerate() {
        let rows = load_rows(&dir, name)?;
        let result = compare_motion(name, index, &rows, &seeds, &settings, args, &mut server)?;
        eprintln!(
            "{name}: ours {}, scikit-learn {}",
            result.ours.wall().millis(),
            result.sklearn.wall().millis()
        );
        results.push(result);
    }
    let header = Header {
        versions,
        load: (load_before, load_average()),
        cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
    };
    print_report(args, &header, &results);
    Ok(())
}

/// Times both sides on one motion, alternating which goes first (the first repeat of
/// motion `index` starts with ours when `index` is even), then sweeps every further seed
/// once on each side for the log-likelihood comparison.
fn compare_motion(
    name: &str,
    index: usize,
    rows: &[[f64; 4]],
    seeds: &[u64],
    settings: &Settings,
    args: &Args,
    server: &mut PythonServer,
) -> Result<MotionResult, PeerError> {
    let ours_at = |seed: u64| our_sweep(name, rows, seed, settings);
    let mut theirs_at = |seed: u64| -> Result<Sweep, PeerError> {
        server.request(&SweepRequest {
            op: "sweep",
            rows,
            seed,
            settings,
        })
    };
    let sample = |s: &Sweep| Sample {
        wall_s: s.wall_s,
        cpu_s: s.cpu_s,
    };
    let (mut ours, mut sklearn) = (Vec::new(), Vec::new());
    for repeat in 0..args.repeats {
        if (repeat + index).is_multiple_of(2) {
            ours.push(ours_at(seeds[0])?);
            sklearn.push(theirs_at(seeds[0])?);
        } else {
            sklearn.push(theirs_at(seeds[0])?);
            ours.push(ours_at(seeds[0])?);
        }
    }
    let times_ours = ours.iter().map(sample).collect();
    let times_sklearn = sklearn.iter().map(sample).collect();
    // The first timed sweep stands for the first seed; one more per further seed.
    let (mut sweeps_ours, mut sweeps_sklearn) =
        (vec![ours.swap_remove(0)], vec![sklearn.swap_remove(0)]);
    for &seed in &seeds[1..] {
        sweeps_ours.push(ours_at(seed)?);
        sweeps_sklearn.push(theirs_at(seed)?);
    }
    for s in &sweeps_sklearn {
        if s.mean_log_likelihood.len() != settings.k_max || s.chosen_k == 0 {
            return Err(PeerError::Python {
                what: format!("scikit-learn returned a sweep of the wrong shape for {name}"),
            });
        }
    }
    Ok(MotionResult {
        name: name.to_owned(),
        ours: Side {
            times: times_ours,
            sweeps: sweeps_ours,
        },
        sklearn: Side {
            times: times_sklearn,
            sweeps: sweeps_sklearn,
        },
    })
}

/// The first 3 demonstrations, every 10th sample, as rows `[x1, x2, v1, v2]`.
pub(super) fn load_rows(dir: &Path, name: &str) -> Result<Vec<[f64; 4]>, PeerError> {
    let data_error = |source| PeerError::Data {
        name: name.to_string(),
        source,
    };
    let motion = cgmr_data::lasa::load_motion(dir, name).map_err(data_error)?;
    let mut rows = Vec::new();
    for demo in motion.demos.iter().take(3) {
        if demo.dim() != 2 {
            return Err(PeerError::Usage(format!("{name} is not a 2-D motion")));
        }
        // Exactly every 10th sample (300 points for 3 demonstrations), as the comparison is
        // specified; `Demonstration::subsample` would also keep each demonstration's end.
        for (p, v) in demo
            .positions()
            .chunks_exact(2)
            .zip(demo.velocities().chunks_exact(2))
            .step_by(10)
        {
            rows.push([p[0], p[1], v[0], v[1]]);
        }
    }
    Ok(rows)
}

/// The 1-minute load average (Linux), to say how busy the machine was.
pub(super) fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// `max over K of (theirs - ours)` and the K where it is reached.
fn worst_deficit(ours: &[f64], theirs: &[f64]) -> (f64, usize) {
    ours.iter()
        .zip(theirs)
        .enumerate()
        .map(|(i, (a, b))| (b - a, i + 1))
        .fold(
            (f64::NEG_INFINITY, 0),
            |best, x| if x.0 > best.0 { x } else { best },
        )
}

/// Per-K mean over seeds.
fn seed_mean(per_seed: &[Vec<f64>]) -> Vec<f64> {
    let k = per_seed.first().map_or(0, Vec::len);
    (0..k)
        .map(|i| per_seed.iter().map(|v| v[i]).sum::<f64>() / per_seed.len() as f64)
        .collect()
}

/// What the report's first line says about the run.
struct Header {
    versions: Versions,
    load: (Option<f64>, Option<f64>),
    cores: usize,
}

fn print_report(args: &Args, header: &Header, results: &[MotionResult]) {
    let v = &header.versions;
    let load = |l: Option<f64>| l.map_or("?".to_owned(), |l| format!("{l:.1}"));
    println!(
        "Peer comparison: BIC sweep K = 1..{}, {} restart(s), seed {}, {} seed(s); per motion {} \
         timed sweep(s) a side, alternating which side goes first; ours on 1 thread, scikit-learn \
         on {} thread(s); Python {}, scikit-learn {}, NumPy {}; {} cores, load average {} at the \
         start and {} at the end. Times: median [min, max] over the repeats; CPU = process CPU \
         time.\n",
        args.k_max,
        args.n_init,
        args.seed,
        args.seeds,
        args.repeats,
        args.sklearn_threads,
        v.python,
        v.sklearn.as_deref().unwrap_or("?"),
        v.numpy,
        header.cores,
        load(header.load.0),
        load(header.load.1),
    );
    let averaged = args.seeds > 1;
    println!(
        "| motion | K ours | K sklearn | ll@K ours | ll@K sklearn | worst deficit (K) |{} iters ours / sklearn | wall ours | wall sklearn | CPU ours | CPU sklearn | ratio wall | ratio CPU |",
        if averaged {
            " worst deficit, seed means (K) |"
        } else {
            ""
        }
    );
    println!(
        "|---|---:|---:|---:|---:|---:|{}---:|---:|---:|---:|---:|---:|---:|",
        if averaged { "---:|" } else { "" }
    );
    let mut worst_single = (f64::NEG_INFINITY, String::new(), 0);
    let mut worst_mean = (f64::NEG_INFINITY, String::new(), 0);
    let (mut wall_ratios, mut cpu_ratios) = (Vec::new(), Vec::new());
    let (mut wall_ours, mut wall_sklearn) = (Vec::new(), Vec::new());
    for r in results {
        let (o, s) = (&r.ours.sweeps[0], &r.sklearn.sweeps[0]);
        let (deficit, at_k) = worst_deficit(&o.mean_log_likelihood, &s.mean_log_likelihood);
        if deficit > worst_single.0 {
            worst_single = (deficit, r.name.clone(), at_k);
        }
        let mean_column = if averaged {
            let (d, k) = worst_deficit(
                &seed_mean(&r.ours.per_seed_ll()),
                &seed_mean(&r.sklearn.per_seed_ll()),
            );
            if d > worst_mean.0 {
                worst_mean = (d, r.name.clone(), k);
            }
            format!(" {d:+.4} ({k}) |")
        } else {
            String::new()
        };
        let (wo, ws, co, cs) = (
            r.ours.wall(),
            r.sklearn.wall(),
            r.ours.cpu(),
            r.sklearn.cpu(),
        );
        let (wall_ratio, cpu_ratio) = (ws.median / wo.median, cs.median / co.median);
        wall_ratios.push(wall_ratio);
        cpu_ratios.push(cpu_ratio);
        wall_ours.push(wo.median);
        wall_sklearn.push(ws.median);
        let (ko, ks) = (o.chosen_k, s.chosen_k);
        println!(
            "| {} | {} | {} | {:.4} | {:.4} | {:+.4} ({}) |{} {} / {} | {} | {} | {} | {} | {:.0}x | {:.0}x |",
            r.name,
            ko,
            ks,
            o.mean_log_likelihood[ko - 1],
            s.mean_log_likelihood[ks - 1],
            deficit,
            at_k,
            mean_column,
            o.iterations.iter().sum::<usize>(),
            s.iterations.iter().sum::<usize>(),
            wo.millis(),
            ws.millis(),
            co.millis(),
            cs.millis(),
            wall_ratio,
            cpu_ratio,
        );
    }
    println!(
        "\nWorst deficit at seed {} (scikit-learn's mean log-likelihood minus ours, max over motions \
         and K): {:+.4} nats/sample ({}, K = {}).",
        args.seed, worst_single.0, worst_single.1, worst_single.2
    );
    if averaged {
        println!(
            "Worst deficit of the means over {} seeds: {:+.4} nats/sample ({}, K = {}).",
            args.seeds, worst_mean.0, worst_mean.1, worst_mean.2
        );
    }
    let (wr, cr) = (Spread::of(wall_ratios), Spread::of(cpu_ratios));
    println!(
        "Sweep time, median over motions of the per-motion medians: ours {:.1} ms, scikit-learn \
         {:.0} ms. Ratio scikit-learn / ours, median over motions: {:.0}x in wall time, {:.0}x in \
         CPU time.",
        Spread::of(wall_ours).median * 1e3,
        Spread::of(wall_sklearn).median * 1e3,
        wr.median,
        cr.median,
    );
    if args.per_k {
        for r in results {
            let (mo, ms) = (
                seed_mean(&r.ours.per_seed_ll()),
                seed_mean(&r.sklearn.per_seed_ll()),
            );
            println!(
                "\n{}: mean log-likelihood per K, averaged over {} seed(s)",
                r.name, args.seeds
            );
            println!("| K | ours | sklearn | sklearn - ours |");
            println!("|---:|---:|---:|---:|");
            for (i, (a, b)) in mo.iter().zip(&ms).enumerate() {
                println!("| {} | {:.4} | {:.4} | {:+.4} |", i + 1, a, b, b - a);
            }
        }
    }
}
