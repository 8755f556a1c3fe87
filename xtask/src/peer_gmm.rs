//! `cargo xtask peer-gmm`: our EM + BIC sweep against scikit-learn's on LASA, in one run.
//!
//! For each single-pattern LASA motion: the first 3 demonstrations, every 10th sample, rows
//! `[x1, x2, v1, v2]` (300 x 4). Both sides sweep `K = 1..=15` with scikit-learn's
//! `GaussianMixture` settings (full covariances, tol 1e-3, reg_covar 1e-6, max_iter 100,
//! k-means initialisation, the same `n_init`); ours runs on one thread. The data go to
//! `target/peer-gmm/data.json`, `xtask/peer/sklearn_bic.py` runs scikit-learn's sweep on it,
//! and a Markdown table compares chosen K, mean log-likelihood and wall time.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use cgmr_gmm::{Criterion, EmConfig, select_components};
use serde::{Deserialize, Serialize};

use crate::lasa_dir::{self, LasaDirError, workspace_root};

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
    /// Sweeps timed per motion and side; the median is reported.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Python interpreter with scikit-learn.
    #[arg(long, default_value = "python3")]
    python: String,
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
    /// scikit-learn is missing.
    #[error("scikit-learn is not installed for {python}: pip install scikit-learn")]
    NoSklearn {
        /// The interpreter tried.
        python: String,
    },
    /// The Python side failed otherwise.
    #[error("{what}")]
    Python {
        /// What happened.
        what: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}", path = path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

#[derive(Serialize)]
struct Request<'a> {
    settings: Settings,
    motions: Vec<MotionData<'a>>,
}

#[derive(Serialize)]
struct Settings {
    k_min: usize,
    k_max: usize,
    tol: f64,
    reg_covar: f64,
    max_iter: usize,
    n_init: usize,
    seeds: Vec<u64>,
    repeats: usize,
}

#[derive(Serialize)]
struct MotionData<'a> {
    name: &'a str,
    rows: Vec<[f64; 4]>,
}

#[derive(Deserialize)]
struct Response {
    python: String,
    sklearn: String,
    numpy: String,
    motions: Vec<SklearnMotion>,
}

#[derive(Deserialize)]
struct SklearnMotion {
    name: String,
    /// Per seed, per K.
    mean_log_likelihood: Vec<Vec<f64>>,
    iterations: Vec<Vec<usize>>,
    chosen_k: Vec<usize>,
    seconds: f64,
}

/// Our side of one motion, in the same shape.
struct OursMotion {
    name: String,
    rows: Vec<[f64; 4]>,
    mean_log_likelihood: Vec<Vec<f64>>,
    iterations: Vec<Vec<usize>>,
    chosen_k: Vec<usize>,
    seconds: f64,
}

fn median(mut values: Vec<Duration>) -> Duration {
    values.sort();
    values.get(values.len() / 2).copied().unwrap_or_default()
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
    if args.seeds == 0 || args.sklearn_threads == 0 {
        return Err(PeerError::Usage(
            "--seeds and --sklearn-threads must be at least 1".into(),
        ));
    }
    let seeds: Vec<u64> = (0..args.seeds as u64)
        .map(|i| args.seed.wrapping_add(i))
        .collect();
    let template = |seed: u64| {
        // scikit-learn's exact semantics: no standardisation, reg_covar in data units.
        EmConfig::builder(1)
            .standardise(false)
            .tol(1e-3)
            .reg_covar(1e-6)
            .max_iter(100)
            .n_init(args.n_init)
            .seed(seed)
            .build()
    };

    let mut ours = Vec::with_capacity(names.len());
    for name in &names {
        let rows = load_rows(&dir, name)?;
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let fit_error = |source| PeerError::Fit {
            name: name.clone(),
            source,
        };
        let first = template(seeds[0]).map_err(fit_error)?;
        let mut times = Vec::with_capacity(args.repeats);
        for _ in 0..args.repeats {
            let start = Instant::now();
            let result = select_components(1..=args.k_max, &first, 4, &flat, Criterion::Bic);
            times.push(start.elapsed());
            result.map_err(fit_error)?;
        }
        let mut motion = OursMotion {
            name: name.clone(),
            rows,
            mean_log_likelihood: Vec::new(),
            iterations: Vec::new(),
            chosen_k: Vec::new(),
            seconds: median(times).as_secs_f64(),
        };
        for &seed in &seeds {
            let config = template(seed).map_err(fit_error)?;
            let selection = select_components(1..=args.k_max, &config, 4, &flat, Criterion::Bic)
                .map_err(fit_error)?;
            let scores = &selection.scores;
            motion
                .mean_log_likelihood
                .push(scores.iter().map(|s| s.mean_log_likelihood).collect());
            motion
                .iterations
                .push(scores.iter().map(|s| s.iterations).collect());
            motion.chosen_k.push(selection.best_n_components);
        }
        ours.push(motion);
        eprintln!("ours: {name} done");
    }

    let request = Request {
        settings: Settings {
            k_min: 1,
            k_max: args.k_max,
            tol: 1e-3,
            reg_covar: 1e-6,
            max_iter: 100,
            n_init: args.n_init,
            seeds,
            repeats: args.repeats,
        },
        motions: ours
            .iter()
            .map(|m| MotionData {
                name: &m.name,
                rows: m.rows.clone(),
            })
            .collect(),
    };
    let out_dir = workspace_root().join("target").join("peer-gmm");
    std::fs::create_dir_all(&out_dir).map_err(|source| PeerError::Io {
        path: out_dir.clone(),
        source,
    })?;
    let json_path = out_dir.join("data.json");
    let json = serde_json::to_vec(&request).map_err(|e| PeerError::Python {
        what: e.to_string(),
    })?;
    std::fs::write(&json_path, json).map_err(|source| PeerError::Io {
        path: json_path.clone(),
        source,
    })?;

    let sklearn = run_sklearn(&args.python, args.sklearn_threads, &json_path)?;
    if sklearn.motions.len() != ours.len() {
        return Err(PeerError::Python {
            what: format!(
                "scikit-learn returned {} motions, expected {}",
                sklearn.motions.len(),
                ours.len()
            ),
        });
    }
    print_report(args, &ours, &sklearn);
    Ok(())
}

/// The first 3 demonstrations, every 10th sample, as rows `[x1, x2, v1, v2]`.
fn load_rows(dir: &Path, name: &str) -> Result<Vec<[f64; 4]>, PeerError> {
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

fn run_sklearn(python: &str, threads: usize, json_path: &Path) -> Result<Response, PeerError> {
    let script = workspace_root()
        .join("xtask")
        .join("peer")
        .join("sklearn_bic.py");
    let output = Command::new(python)
        .arg(&script)
        .arg(json_path)
        .env("OMP_NUM_THREADS", threads.to_string())
        .env("OPENBLAS_NUM_THREADS", threads.to_string())
        .env("MKL_NUM_THREADS", threads.to_string())
        .output()
        .map_err(|e| PeerError::Python {
            what: format!("cannot run {python}: {e}"),
        })?;
    match output.status.code() {
        Some(0) => {}
        Some(3) => {
            return Err(PeerError::NoSklearn {
                python: python.to_string(),
            });
        }
        _ => {
            return Err(PeerError::Python {
                what: format!(
                    "{} failed ({}): {}",
                    script.display(),
                    output.status,
                    String::from_utf8_lossy(&output.stderr)
                ),
            });
        }
    }
    serde_json::from_slice(&output.stdout).map_err(|e| PeerError::Python {
        what: format!("unreadable output of {}: {e}", script.display()),
    })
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

fn print_report(args: &Args, ours: &[OursMotion], sk: &Response) {
    println!(
        "Peer comparison: BIC sweep K = 1..{}, {} restart(s), seed {}, {} seed(s), times = median \
         of {} sweep(s), ours on 1 thread, scikit-learn on {} thread(s); Python {}, scikit-learn \
         {}, NumPy {}.\n",
        args.k_max,
        args.n_init,
        args.seed,
        args.seeds,
        args.repeats,
        args.sklearn_threads,
        sk.python,
        sk.sklearn,
        sk.numpy
    );
    let averaged = args.seeds > 1;
    println!(
        "| motion | K ours | K sklearn | ll@K ours | ll@K sklearn | worst deficit (K) |{} iters ours / sklearn | time ours | time sklearn | speedup |",
        if averaged {
            " worst deficit, seed means (K) |"
        } else {
            ""
        }
    );
    println!(
        "|---|---:|---:|---:|---:|---:|{}---:|---:|---:|---:|",
        if averaged { "---:|" } else { "" }
    );
    let mut worst_single = (f64::NEG_INFINITY, String::new(), 0);
    let mut worst_mean = (f64::NEG_INFINITY, String::new(), 0);
    let (mut total_ours, mut total_sk) = (0.0, 0.0);
    let mut speedups = Vec::new();
    for (o, s) in ours.iter().zip(&sk.motions) {
        let (deficit, at_k) = worst_deficit(&o.mean_log_likelihood[0], &s.mean_log_likelihood[0]);
        if deficit > worst_single.0 {
            worst_single = (deficit, o.name.clone(), at_k);
        }
        let mean_column = if averaged {
            let (d, k) = worst_deficit(
                &seed_mean(&o.mean_log_likelihood),
                &seed_mean(&s.mean_log_likelihood),
            );
            if d > worst_mean.0 {
                worst_mean = (d, o.name.clone(), k);
            }
            format!(" {d:+.4} ({k}) |")
        } else {
            String::new()
        };
        let speedup = s.seconds / o.seconds;
        speedups.push(speedup);
        total_ours += o.seconds;
        total_sk += s.seconds;
        let (ko, ks) = (o.chosen_k[0], s.chosen_k[0]);
        println!(
            "| {} | {} | {} | {:.4} | {:.4} | {:+.4} ({}) |{} {} / {} | {:.1} ms | {:.0} ms | {:.0}x |",
            o.name,
            ko,
            ks,
            o.mean_log_likelihood[0][ko - 1],
            s.mean_log_likelihood[0][ks - 1],
            deficit,
            at_k,
            mean_column,
            o.iterations[0].iter().sum::<usize>(),
            s.iterations[0].iter().sum::<usize>(),
            o.seconds * 1e3,
            s.seconds * 1e3,
            speedup
        );
        if s.name != o.name {
            println!(
                "(warning: scikit-learn row is {}, expected {})",
                s.name, o.name
            );
        }
    }
    speedups.sort_by(f64::total_cmp);
    let n = ours.len() as f64;
    println!(
        "\nWorst deficit at seed {} (scikit-learn's mean log-likelihood minus ours, max over motions \
         and K): {:+.4} nats/sample ({}, K = {}); goal <= 0.02.",
        args.seed, worst_single.0, worst_single.1, worst_single.2
    );
    if averaged {
        println!(
            "Worst deficit of the means over {} seeds: {:+.4} nats/sample ({}, K = {}).",
            args.seeds, worst_mean.0, worst_mean.1, worst_mean.2
        );
    }
    println!(
        "Mean sweep time: ours {:.1} ms, scikit-learn {:.0} ms; speedup min {:.0}x, median {:.0}x; goal >= 20x.",
        total_ours / n * 1e3,
        total_sk / n * 1e3,
        speedups.first().copied().unwrap_or(f64::NAN),
        speedups
            .get(speedups.len() / 2)
            .copied()
            .unwrap_or(f64::NAN)
    );
    if args.per_k {
        for (o, s) in ours.iter().zip(&sk.motions) {
            let (mo, ms) = (
                seed_mean(&o.mean_log_likelihood),
                seed_mean(&s.mean_log_likelihood),
            );
            println!(
                "\n{}: mean log-likelihood per K, averaged over {} seed(s)",
                o.name, args.seeds
            );
            println!("| K | ours | sklearn | sklearn - ours |");
            println!("|---:|---:|---:|---:|");
            for (i, (a, b)) in mo.iter().zip(&ms).enumerate() {
                println!("| {} | {:.4} | {:.4} | {:+.4} |", i + 1, a, b, b - a);
            }
        }
    }
}
