//! linfa-clustering's `GaussianMixtureModel` as the Rust peer of `cargo xtask peers`.
//!
//! A line server with the protocol of `xtask/peer/sklearn_bic.py`: one JSON request per
//! line on stdin, one JSON reply per line on stdout.
//!
//! - `{"op": "versions"}` -> `{"linfa_clustering": "0.8.1"}`
//! - `{"op": "sweep", "rows": [[..], ..], "seed": S, "settings": {k_min, k_max, tol,
//!   reg_covar, max_iter, n_init}}` -> `{"wall_s", "cpu_s", "mean_log_likelihood": [per K],
//!   "bic": [per K], "iterations": [per K], "converged": [per K], "chosen_k",
//!   "failures": [{"k", "error"}], "underflow_samples": [per K]}`
//! - `{"op": "quit"}`
//!
//! Every K is fitted with `GaussianMixtureModel::params_with_rng(k, Xoshiro256Plus(seed))`,
//! full covariances, k-means initialisation, the given tolerance, `reg_covar`, iteration
//! cap and `n_runs`. linfa computes `ln sum_k exp(ln pi_k + ln N_k)` outside log space, so a
//! sample far from every component gives `ln 0 = -inf` and NaN responsibilities: such a fit
//! ends in an error (not converged, or a failed Cholesky factorisation) or in NaN
//! parameters. Every K is reported, failed or not: a failed K has `null` log-likelihood and
//! BIC and one entry in `failures` (the error's first line, or the panic's message). The
//! log-likelihood of a successful fit is recomputed here in log space from the fitted
//! parameters (so it is comparable with scikit-learn's `score`); `underflow_samples` counts
//! the samples whose density linfa's own formula sends to `ln 0` under that fitted model.
//! linfa does not expose the number of EM iterations: `iterations` is `null`.
//! `wall_s` and `cpu_s` cover the whole sweep (fits and scoring).

use std::io::{BufRead, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use linfa::DatasetBase;
use linfa::traits::Fit;
use linfa_clustering::{GaussianMixtureModel, GmmCovarType, GmmError, GmmInitMethod};
use ndarray::Array2;
use rand_xoshiro::Xoshiro256Plus;
use rand_xoshiro::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

#[derive(Deserialize)]
struct Settings {
    k_min: usize,
    k_max: usize,
    tol: f64,
    reg_covar: f64,
    max_iter: u64,
    n_init: u64,
}

#[derive(Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
enum Request {
    Versions,
    Sweep {
        rows: Vec<Vec<f64>>,
        seed: u64,
        settings: Settings,
    },
    Quit,
}

#[derive(Serialize)]
struct Failure {
    k: usize,
    error: String,
}

#[derive(Serialize, Default)]
struct SweepReply {
    wall_s: f64,
    cpu_s: f64,
    mean_log_likelihood: Vec<Option<f64>>,
    bic: Vec<Option<f64>>,
    iterations: Vec<Option<usize>>,
    converged: Vec<bool>,
    chosen_k: Option<usize>,
    failures: Vec<Failure>,
    underflow_samples: Vec<Option<usize>>,
}

fn main() {
    // A panic inside linfa is caught and reported per K; keep it off stderr.
    std::panic::set_hook(Box::new(|_| {}));
    let stdin = std::io::stdin();
    let mut stdout = std::io::stdout().lock();
    for line in stdin.lock().lines() {
        let Ok(line) = line else { break };
        let reply = match serde_json::from_str::<Request>(&line) {
            Ok(Request::Quit) => break,
            Ok(Request::Versions) => serde_json::json!({
                "linfa_clustering": lock_version("linfa-clustering"),
                "ndarray": lock_version("ndarray"),
            }),
            Ok(Request::Sweep {
                rows,
                seed,
                settings,
            }) => match sweep(&rows, seed, &settings) {
                Ok(reply) => serde_json::to_value(reply).unwrap_or_default(),
                Err(error) => serde_json::json!({ "error": error }),
            },
            Err(e) => serde_json::json!({ "error": format!("bad request: {e}") }),
        };
        if writeln!(stdout, "{reply}")
            .and_then(|()| stdout.flush())
            .is_err()
        {
            break;
        }
    }
}

/// The version of `package` in this project's lock file (compiled in).
fn lock_version(package: &str) -> String {
    let lock = include_str!("../Cargo.lock");
    let needle = format!("name = \"{package}\"\nversion = \"");
    lock.find(&needle)
        .and_then(|at| {
            let rest = &lock[at + needle.len()..];
            rest.find('"').map(|end| rest[..end].to_owned())
        })
        .unwrap_or_else(|| "?".to_owned())
}

fn sweep(rows: &[Vec<f64>], seed: u64, settings: &Settings) -> Result<SweepReply, String> {
    let d = rows.first().map_or(0, Vec::len);
    if d == 0 || rows.iter().any(|r| r.len() != d) {
        return Err("rows must be non-empty and of equal length".to_owned());
    }
    if settings.k_min == 0 || settings.k_min > settings.k_max {
        return Err("need 1 <= k_min <= k_max".to_owned());
    }
    let n = rows.len();
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let data = Array2::from_shape_vec((n, d), flat).map_err(|e| e.to_string())?;
    let dataset = DatasetBase::from(data.clone());
    let mut reply = SweepReply::default();
    let (cpu0, wall0) = (process_cpu_seconds(), Instant::now());
    let mut best: Option<(f64, usize)> = None;
    for k in settings.k_min..=settings.k_max {
        let fitted = catch_unwind(AssertUnwindSafe(|| {
            GaussianMixtureModel::params_with_rng(k, Xoshiro256Plus::seed_from_u64(seed))
                .covariance_type(GmmCovarType::Full)
                .init_method(GmmInitMethod::KMeans)
                .tolerance(settings.tol)
                .reg_covariance(settings.reg_covar)
                .max_n_iterations(settings.max_iter)
                .n_runs(settings.n_init)
                .fit(&dataset)
        }));
        let outcome = match fitted {
            Ok(Ok(model)) => score(&model, &data),
            Ok(Err(e)) => Err(describe(&e)),
            Err(payload) => Err(format!("panic: {}", panic_message(payload.as_ref()))),
        };
        reply.iterations.push(None);
        match outcome {
            Ok((ll, underflow)) => {
                let p = (k - 1) + k * d + k * d * (d + 1) / 2;
                let bic = -2.0 * n as f64 * ll + p as f64 * (n as f64).ln();
                if best.is_none_or(|(b, _)| bic < b) {
                    best = Some((bic, k));
                }
                reply.mean_log_likelihood.push(Some(ll));
                reply.bic.push(Some(bic));
                reply.converged.push(true);
                reply.underflow_samples.push(Some(underflow));
            }
            Err(error) => {
                reply.mean_log_likelihood.push(None);
                reply.bic.push(None);
                reply.converged.push(false);
                reply.underflow_samples.push(None);
                reply.failures.push(Failure { k, error });
            }
        }
    }
    reply.wall_s = wall0.elapsed().as_secs_f64();
    reply.cpu_s = process_cpu_seconds() - cpu0;
    reply.chosen_k = best.map(|(_, k)| k);
    Ok(reply)
}

/// Mean log-likelihood of `data` under the fitted model, in log space, and the number of
/// samples whose density linfa's `ln(sum exp(..))` evaluates to a non-finite value.
fn score(model: &GaussianMixtureModel<f64>, data: &Array2<f64>) -> Result<(f64, usize), String> {
    let (weights, means, covariances) = (model.weights(), model.means(), model.covariances());
    let (k_count, d) = means.dim();
    let finite = |v: f64| v.is_finite();
    if !weights.iter().copied().all(finite)
        || !means.iter().copied().all(finite)
        || !covariances.iter().copied().all(finite)
    {
        return Err("fit returned NaN or infinite parameters".to_owned());
    }
    // Per component: lower Cholesky factor (row-major d x d) and ln w - (d ln 2 pi + ln det) / 2.
    let mut factors = Vec::with_capacity(k_count);
    for k in 0..k_count {
        let mut l = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..=i {
                let mut s = covariances[[k, i, j]];
                for p in 0..j {
                    s -= l[i * d + p] * l[j * d + p];
                }
                if i == j {
                    if s <= 0.0 || !s.is_finite() {
                        return Err(format!("component {k}: covariance not positive definite"));
                    }
                    l[i * d + i] = s.sqrt();
                } else {
                    l[i * d + j] = s / l[j * d + j];
                }
            }
        }
        let log_det: f64 = (0..d).map(|i| 2.0 * l[i * d + i].ln()).sum();
        let constant =
            weights[k].ln() - 0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + log_det);
        factors.push((l, constant));
    }
    let (mut total, mut underflow) = (0.0, 0);
    let (mut z, mut terms) = (vec![0.0; d], vec![0.0; k_count]);
    for x in data.rows() {
        for (k, (l, constant)) in factors.iter().enumerate() {
            let mut quad = 0.0;
            for i in 0..d {
                let mut s = x[i] - means[[k, i]];
                for p in 0..i {
                    s -= l[i * d + p] * z[p];
                }
                z[i] = s / l[i * d + i];
                quad += z[i] * z[i];
            }
            terms[k] = constant - 0.5 * quad;
        }
        let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let log_sum = top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln();
        total += log_sum;
        // linfa's formula, outside log space.
        if !terms.iter().map(|t| t.exp()).sum::<f64>().ln().is_finite() {
            underflow += 1;
        }
    }
    let ll = total / data.nrows() as f64;
    if ll.is_finite() {
        Ok((ll, underflow))
    } else {
        Err("non-finite log-likelihood of the fitted model".to_owned())
    }
}

/// A short, one-line description of a linfa error.
fn describe(e: &GmmError) -> String {
    match e {
        GmmError::NotConverged(_) => "not converged (no iteration met the tolerance)".to_owned(),
        GmmError::LinalgError(inner) => first_line(&format!("linear algebra: {inner}")),
        other => first_line(&other.to_string()),
    }
}

fn first_line(s: &str) -> String {
    let line = s.lines().next().unwrap_or("").trim();
    line.chars().take(200).collect()
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown payload".to_owned());
    first_line(&text)
}

/// CPU time of this process so far, all threads (`CLOCK_PROCESS_CPUTIME_ID`).
fn process_cpu_seconds() -> f64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec and the clock id a constant of the OS.
    let status = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut now) };
    if status == 0 {
        now.tv_sec as f64 + now.tv_nsec as f64 * 1e-9
    } else {
        f64::NAN
    }
}
