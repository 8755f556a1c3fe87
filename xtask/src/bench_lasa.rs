//! `cargo xtask bench-lasa`: the LASA benchmark of the protocol (docs/benchmark.md).

use std::fs;
use std::path::{Path, PathBuf};

use cgmr_bench::{BenchConfig, BenchError, BenchOutput, BenchReport, Method};
use cgmr_data::lasa::{MULTI_PATTERN, SINGLE_PATTERN};
use cgmr_eval::Summary;
use indicatif::{ProgressBar, ProgressStyle};

use crate::fetch_lasa::{self, ARCHIVE_URL, FetchError, Source};
use crate::figures::{self, Fig4Panel, QuantileRow};
use crate::lasa_dir::{self, LasaDirError};

/// The motions of `--quick`: simple, looped, and multi-turn shapes, Sshape for Fig. 9.
pub const QUICK_MOTIONS: [&str; 6] = ["Angle", "CShape", "GShape", "NShape", "Sshape", "Worm"];

/// The new goal of Fig. 9b (paper section 3.4).
pub const FIG9_TARGET: [f64; 2] = [-25.0, 25.0];

/// The files a run writes into `--out`.
pub const OUTPUTS: [&str; 9] = [
    "table.md",
    "results.json",
    "fig4.svg",
    "fig4_plus.svg",
    "fig5_area.svg",
    "fig5_ve.svg",
    "fig8_time.svg",
    "fig9a.svg",
    "fig9b.svg",
];

/// Options of `cargo xtask bench-lasa` (defaults: the protocol's).
#[derive(Debug, clap::Args)]
pub struct BenchLasaArgs {
    /// Folder of the LASA `.mat` files (else `CGMR_LASA_DIR`, else `datasets/lasa/`,
    /// which is downloaded into when nothing is found).
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Never download: fail when no LASA folder is found.
    #[arg(long)]
    pub no_fetch: bool,
    /// Archive to download when no LASA folder is found.
    #[arg(long, default_value = ARCHIVE_URL, hide = true)]
    pub fetch_url: String,
    /// Comma-separated motions (default: the 26 single-pattern ones).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub motions: Vec<String>,
    /// Runs (seeds) per motion [default: 10; 2 with --quick].
    #[arg(long)]
    pub runs: Option<usize>,
    /// Demonstrations per motion, the first ones of each file (7 = all).
    #[arg(long, default_value_t = 3)]
    pub demos: usize,
    /// Add the 4 multi-pattern motions (`Multi_Models_*`).
    #[arg(long)]
    pub all: bool,
    /// Comma-separated method rows (default: every available one).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "NAMES",
        conflicts_with = "ablation"
    )]
    pub methods: Vec<String>,
    /// The C-GMR+ ablation instead of the comparison: GMR, C-GMR, the former C-GMR+, each
    /// idea alone and the chosen combination.
    #[arg(long)]
    pub ablation: bool,
    /// A run of about a minute: 6 motions, 2 runs, a 5x5 grid (explicit options win).
    #[arg(long)]
    pub quick: bool,
    /// Convergence grid points per side, first seed only (0 = skip) [default: 10; 5 with
    /// --quick].
    #[arg(long)]
    pub grid: Option<usize>,
    /// Seed of the first run; run i uses seed + i.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder [default: target/bench-lasa/ in the workspace].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Skip the SVG figures.
    #[arg(long)]
    pub no_figures: bool,
}

/// What stops a benchmark run; each message is one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchLasaError {
    /// A bad option, or a failure inside the harness.
    #[error(transparent)]
    Bench(#[from] BenchError),
    /// No usable data folder or a missing motion file.
    #[error(transparent)]
    Data(#[from] LasaDirError),
    /// No data folder, and downloading one failed.
    #[error("LASA dataset not found, and downloading it failed: {0}")]
    Fetch(#[from] FetchError),
    /// Writing an output failed.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done.
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Encoding the JSON failed.
    #[error("encoding results.json: {0}")]
    Json(#[from] serde_json::Error),
    /// Drawing a figure failed.
    #[error("drawing {file}: {message}")]
    Figure {
        /// The figure's file.
        file: &'static str,
        /// The figure module's error.
        message: String,
    },
}

/// Builds the harness configuration from the options.
///
/// # Errors
/// [`BenchError`] for an unknown motion or method or a bad number.
pub fn config_from(args: &BenchLasaArgs) -> Result<BenchConfig, BenchError> {
    let mut motions: Vec<String> = if !args.motions.is_empty() {
        args.motions.iter().map(|m| m.trim().to_owned()).collect()
    } else if args.quick {
        QUICK_MOTIONS.iter().map(|m| (*m).to_owned()).collect()
    } else {
        SINGLE_PATTERN.iter().map(|m| (*m).to_owned()).collect()
    };
    if args.all {
        for m in MULTI_PATTERN {
            if !motions.iter().any(|x| x == m) {
                motions.push(m.to_owned());
            }
        }
    }
    let methods = if args.ablation {
        std::iter::once(Method::Gmr)
            .chain(Method::ABLATION)
            .collect()
    } else if args.methods.is_empty() {
        Method::AVAILABLE.to_vec()
    } else {
        args.methods
            .iter()
            .map(|m| Method::from_name(m))
            .collect::<Result<_, _>>()?
    };
    BenchConfig::builder()
        .motions(&motions)
        .methods(&methods)
        .runs(args.runs.unwrap_or(if args.quick { 2 } else { 10 }))
        .demos(args.demos)
        .grid(args.grid.unwrap_or(if args.quick { 5 } else { 10 }))
        .first_seed(args.seed)
        .keep_figures(!args.no_figures)
        .build()
}

/// Runs the benchmark: checks the data first, runs with a progress bar, prints the table
/// and writes every output through a staging folder (renamed into place only when all are
/// complete).
///
/// # Errors
/// [`BenchLasaError`], one line.
pub fn run(args: &BenchLasaArgs) -> Result<(), BenchLasaError> {
    let config = config_from(args)?;
    let dir = dataset_dir(args, lasa_dir::env_dir().as_deref(), &lasa_dir::cache_dir())?;
    lasa_dir::check_files(&dir, config.motions())?;
    let data = config.load_motions(&dir)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| lasa_dir::workspace_root().join("target/bench-lasa"));

    let bar = ProgressBar::new(config.job_count() as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} (motion x seed) jobs, eta {eta}",
    ) {
        bar.set_style(style);
    }
    let output = config.run(&data, &|| bar.inc(1))?;
    bar.finish_and_clear();

    let table = output.report.to_markdown();
    println!("{table}");
    write_outputs(&output, &table, &out, !args.no_figures)?;
    println!("wrote {}", out.display());
    Ok(())
}

/// The LASA folder: found by the lookup (`--data`, then `env_dir`, the value of
/// `CGMR_LASA_DIR`, then `cache`), or, when nothing is found and `--no-fetch` is not given,
/// downloaded into `cache` (all 30 motions, each checked by the strict reader and against
/// the release's checksums).
///
/// # Errors
/// [`BenchLasaError::Data`] when nothing is found and fetching is off (or a named folder
/// does not exist), [`BenchLasaError::Fetch`] when the download fails.
pub fn dataset_dir(
    args: &BenchLasaArgs,
    env_dir: Option<&Path>,
    cache: &Path,
) -> Result<PathBuf, BenchLasaError> {
    match lasa_dir::find_in(args.data.as_deref(), env_dir, cache) {
        Ok(found) => Ok(found.path),
        Err(LasaDirError(cgmr_data::DataError::LasaNotFound { .. })) if !args.no_fetch => {
            eprintln!(
                "LASA dataset not found (not in --data, CGMR_LASA_DIR or {}): downloading it there",
                cache.display()
            );
            let fetched = fetch_lasa::fetch(Source::Url(&args.fetch_url), cache, true)?;
            fetched.report();
            Ok(fetched.dest)
        }
        Err(error) => Err(error.into()),
    }
}

fn io<'p>(
    action: &'static str,
    path: &'p Path,
) -> impl FnOnce(std::io::Error) -> BenchLasaError + 'p {
    move |source| BenchLasaError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

fn write_outputs(
    output: &BenchOutput,
    table: &str,
    out: &Path,
    with_figures: bool,
) -> Result<(), BenchLasaError> {
    fs::create_dir_all(out).map_err(io("creating", out))?;
    let staging = out.join(format!(".partial-{}", std::process::id()));
    fs::create_dir_all(&staging).map_err(io("creating", &staging))?;
    let result = stage_outputs(output, table, &staging, with_figures).and_then(|written| {
        // Outputs of an earlier run that this one does not produce would look current.
        for name in OUTPUTS.iter().filter(|n| !written.contains(n)) {
            let stale = out.join(name);
            if stale.exists() {
                fs::remove_file(&stale).map_err(io("removing stale", &stale))?;
            }
        }
        for name in &written {
            let (from, to) = (staging.join(name), out.join(name));
            fs::rename(&from, &to).map_err(io("moving into place", &to))?;
        }
        Ok(())
    });
    let _ = fs::remove_dir_all(&staging);
    result
}

/// Writes every output into `dir`; returns the names written.
fn stage_outputs(
    output: &BenchOutput,
    table: &str,
    dir: &Path,
    with_figures: bool,
) -> Result<Vec<&'static str>, BenchLasaError> {
    let mut written = Vec::new();
    let path = dir.join("table.md");
    fs::write(&path, table).map_err(io("writing", &path))?;
    written.push("table.md");
    let path = dir.join("results.json");
    let json = serde_json::to_string_pretty(&output.report)?;
    fs::write(&path, json).map_err(io("writing", &path))?;
    written.push("results.json");
    if !with_figures {
        return Ok(written);
    }
    let figure = |file: &'static str| {
        move |e: figures::FigureError| BenchLasaError::Figure {
            file,
            message: e.to_string().replace('\n', " "),
        }
    };
    // Fig. 4 for the paper's row and, beside it, for C-GMR+.
    for (method, file) in [
        (Method::Cgmr, "fig4.svg"),
        (Method::CgmrPlus, "fig4_plus.svg"),
    ] {
        let panels: Vec<Fig4Panel<'_>> = output
            .figures
            .iter()
            .filter(|f| f.method == method)
            .map(|f| Fig4Panel {
                name: &f.name,
                demos: &f.demos,
                model: &f.model,
                reproductions: &f.reproductions,
            })
            .collect();
        if !panels.is_empty() {
            figures::fig4(&dir.join(file), method.name(), &panels).map_err(figure(file))?;
            written.push(file);
        }
    }
    let report = &output.report;
    let bars: [BarFigure; 3] = [
        ("fig5_area.svg", "Area after DTW", "area (mm^2)", |r| r.area),
        ("fig5_ve.svg", "Velocity error", "V_e (mm/s)", |r| {
            r.velocity_error
        }),
        ("fig8_time.svg", "Training time", "time (s)", |r| {
            r.training_time_s
        }),
    ];
    for (file, title, y_label, pick) in bars {
        let rows = quantile_rows(report, pick);
        figures::quantile_bars(&dir.join(file), title, y_label, &rows, true)
            .map_err(figure(file))?;
        written.push(file);
    }
    // Fig. 9 shows the paper's row when it ran.
    let sshape = output
        .figures
        .iter()
        .filter(|f| f.name == "Sshape")
        .min_by_key(|f| f.method != Method::Cgmr);
    if let Some(sshape) = sshape {
        figures::fig9(
            &dir.join("fig9a.svg"),
            &dir.join("fig9b.svg"),
            &sshape.demos,
            &sshape.model,
            FIG9_TARGET,
        )
        .map_err(figure("fig9a.svg / fig9b.svg"))?;
        written.push("fig9a.svg");
        written.push("fig9b.svg");
    }
    Ok(written)
}

/// A quantile-bar figure: file, title, y label and the summary it draws.
type BarFigure = (
    &'static str,
    &'static str,
    &'static str,
    fn(&cgmr_bench::RowSummary) -> Summary,
);

fn quantile_rows(
    report: &BenchReport,
    pick: fn(&cgmr_bench::RowSummary) -> Summary,
) -> Vec<QuantileRow> {
    report
        .methods
        .iter()
        .map(|row| QuantileRow {
            method: row.method.clone(),
            summary: pick(row),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: BenchLasaArgs,
    }

    fn parse(line: &[&str]) -> BenchLasaArgs {
        Cli::try_parse_from(std::iter::once("bench-lasa").chain(line.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn defaults_quick_and_explicit_options() {
        let config = config_from(&parse(&[])).unwrap();
        assert_eq!(config.motions().len(), 26);
        assert_eq!(config.job_count(), 260);
        let quick = config_from(&parse(&["--quick"])).unwrap();
        assert_eq!(quick.motions(), QUICK_MOTIONS);
        assert_eq!(quick.job_count(), 12);
        let custom = config_from(&parse(&[
            "--quick",
            "--motions",
            "Angle,Worm",
            "--runs",
            "3",
            "--all",
            "--methods",
            "c-gmr,GMR",
        ]))
        .unwrap();
        assert_eq!(custom.motions().len(), 6);
        assert_eq!(custom.job_count(), 18);
        let ablation = config_from(&parse(&["--ablation"])).unwrap();
        assert_eq!(ablation.methods()[0], Method::Gmr);
        assert_eq!(&ablation.methods()[1..], Method::ABLATION);
        assert!(Cli::try_parse_from(["bench-lasa", "--ablation", "--methods", "GMR"]).is_err());
        assert_eq!(custom.methods(), [Method::Cgmr, Method::Gmr]);
    }

    #[test]
    fn unknown_names_are_one_line_errors() {
        let err = config_from(&parse(&["--motions", "Angle,Circle"]))
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "unknown LASA motion `Circle` (see `cgmr_data::lasa::MOTIONS`)"
        );
        let err = config_from(&parse(&["--methods", "SEDS-III"]))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(
                "unknown method `SEDS-III` (available: GMR, C-GMR, C-GMR+, SEDS, SEDS-MSE, SEDS-II CLF0, SEDS-II CLF3, C-GMR+ base, base + no B_r, base + margin, base + mu_2, base + rate 1/T)"
            ),
            "{err}"
        );
        let err = config_from(&parse(&["--runs", "0"]))
            .unwrap_err()
            .to_string();
        assert!(err.contains("`runs`"), "{err}");
    }

    #[test]
    fn without_data_it_downloads_into_the_cache_unless_told_not_to() {
        use crate::fetch_lasa::testing::{release_like, scratch_dir, serve_once, upstream_zip};
        let root = scratch_dir("bench-auto");
        let cache = root.join("datasets/lasa");
        // --no-fetch: the clear message, nothing created.
        let err = dataset_dir(&parse(&["--no-fetch"]), None, &cache)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("LASA dataset not found (not in --data, CGMR_LASA_DIR or the cache ")
                && err.contains("run `cargo xtask fetch-lasa`"),
            "{err}"
        );
        assert!(!cache.exists());
        // Offline: the download fails with its one-line message, nothing installed.
        let offline = parse(&["--fetch-url", "http://127.0.0.1:9/master.zip"]);
        let err = dataset_dir(&offline, None, &cache).unwrap_err().to_string();
        assert!(
            err.starts_with("LASA dataset not found, and downloading it failed: downloading http://127.0.0.1:9/master.zip failed: ")
                && err.contains("--from FILE.zip")
                && !err.contains('\n'),
            "{err}"
        );
        assert!(!cache.join("Angle.mat").exists());
        // An archive lacking motions is refused whole.
        let url = serve_once(upstream_zip(&[("Angle", release_like(0))]));
        let err = dataset_dir(&parse(&["--fetch-url", &url]), None, &cache)
            .unwrap_err()
            .to_string();
        assert!(err.contains("lacks 29 of the 30 LASA motions"), "{err}");
        assert!(!cache.join("Angle.mat").exists());
        // A complete archive (made-up files in the published layout) is installed, then found.
        let files: Vec<(&str, Vec<u8>)> = cgmr_data::lasa::MOTIONS
            .iter()
            .enumerate()
            .map(|(k, m)| (*m, release_like(k as u64)))
            .collect();
        let url = serve_once(upstream_zip(&files));
        let dir = dataset_dir(&parse(&["--fetch-url", &url]), None, &cache).unwrap();
        assert_eq!(dir, cache);
        assert_eq!(fs::read(cache.join("Zshape.mat")).unwrap(), files[29].1);
        // The next run finds the cache and does not download (nothing serves the URL).
        let again = parse(&["--fetch-url", "http://127.0.0.1:9/master.zip"]);
        assert_eq!(dataset_dir(&again, None, &cache).unwrap(), cache);
        // A named folder wins, and one that does not exist is an error, never a download.
        let missing = root.join("nope");
        let err = dataset_dir(&offline, Some(&missing), &cache)
            .unwrap_err()
            .to_string();
        assert!(err.contains("(from CGMR_LASA_DIR) does not exist"), "{err}");
        fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn a_missing_data_folder_is_reported_before_any_work() {
        let missing = std::env::temp_dir().join(format!("cgmr-no-lasa-{}", std::process::id()));
        let out = missing.join("out");
        let args = parse(&[
            "--data",
            missing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = run(&args).unwrap_err().to_string();
        assert!(err.contains("(from --data) does not exist"), "{err}");
        assert!(!out.exists());
        // A folder without the files names the first missing one.
        std::fs::create_dir_all(&missing).unwrap();
        let err = run(&args).unwrap_err().to_string();
        assert!(
            err.starts_with("LASA file Angle.mat not found in "),
            "{err}"
        );
        assert!(!out.exists());
        // A corrupt file is named, on one line.
        std::fs::write(missing.join("Angle.mat"), b"MATLAB 5.0 MAT-file, truncated").unwrap();
        let mut corrupt = args;
        corrupt.motions = vec!["Angle".to_owned()];
        let err = run(&corrupt).unwrap_err().to_string();
        assert!(
            err.starts_with("loading motion `Angle`: ") && err.contains("Angle.mat"),
            "{err}"
        );
        assert!(!err.contains('\n') && !out.exists(), "{err}");
        std::fs::remove_dir_all(&missing).unwrap();
    }
}
