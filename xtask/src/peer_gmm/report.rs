//! The one table of `cargo xtask peers` (Markdown) and its JSON.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::PeerError;
use super::Sweep;
use super::gmr_peer::{AGREEMENT, Agreement};
use super::linfa::{LinfaSweep, LinfaVersions};
use super::machine::Machine;
use super::peers::{GmrComparison, GmrSide, PythonVersions, RunSettings, ScaleProbe};
use super::timing::{Sample, Spread};

/// Both peers' versions, where they run.
#[derive(Debug, Clone, Serialize)]
pub(super) struct PeerVersions {
    pub(super) python: Option<PythonVersions>,
    pub(super) linfa: Option<LinfaVersions>,
}

/// One motion's sweeps, every repeat of every side (a side that was down has none).
#[derive(Debug, Clone, Serialize)]
pub(super) struct SweepMotion {
    pub(super) name: String,
    pub(super) ours: Vec<Sweep>,
    pub(super) sklearn: Vec<Sweep>,
    pub(super) linfa: Vec<LinfaSweep>,
}

impl SweepMotion {
    /// One line for stderr while the run goes on.
    pub(super) fn progress(&self) -> String {
        let cpu = |v: Vec<Sample>| {
            if v.is_empty() {
                "-".to_owned()
            } else {
                let s = Spread::of(v.iter().map(|s| s.cpu_s));
                fmt_time(&s)
            }
        };
        format!(
            "{}: CPU ours {}, scikit-learn {}, linfa {}",
            self.name,
            cpu(samples(&self.ours)),
            cpu(samples(&self.sklearn)),
            cpu(self
                .linfa
                .iter()
                .map(|s| Sample {
                    wall_s: s.wall_s,
                    cpu_s: s.cpu_s
                })
                .collect()),
        )
    }
}

fn samples(sweeps: &[Sweep]) -> Vec<Sample> {
    sweeps
        .iter()
        .map(|s| Sample {
            wall_s: s.wall_s,
            cpu_s: s.cpu_s,
        })
        .collect()
}

/// Everything one run measured.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Report {
    pub(super) machine: Machine,
    pub(super) versions: PeerVersions,
    pub(super) settings: RunSettings,
    pub(super) sweeps: Vec<SweepMotion>,
    /// Why the Python peers stopped or never ran.
    pub(super) sklearn_down: Option<String>,
    /// Why linfa stopped or never ran.
    pub(super) linfa_down: Option<String>,
    pub(super) gmr: Option<GmrComparison>,
    /// linfa on scaled data (empty when linfa is left out).
    pub(super) probes: Vec<ScaleProbe>,
}

/// One row of the table: times in seconds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub(super) struct Row {
    pub(super) what: String,
    pub(super) peer: String,
    /// `None` when the peer has no numbers.
    pub(super) times: Option<RowTimes>,
    pub(super) check: String,
}

/// The timed part of a row.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub(super) struct RowTimes {
    pub(super) ours_cpu: Spread,
    pub(super) peer_cpu: Spread,
    pub(super) cpu_ratio: Spread,
    pub(super) ours_wall: Spread,
    pub(super) peer_wall: Spread,
    pub(super) wall_ratio: Spread,
}

/// The spread of `samples` in CPU and wall time.
fn spreads(samples: &[Sample]) -> (Spread, Spread) {
    (
        Spread::of(samples.iter().map(|s| s.cpu_s)),
        Spread::of(samples.iter().map(|s| s.wall_s)),
    )
}

/// Median over motions of the per-motion median, min and max.
fn median_of(spreads: &[Spread]) -> Spread {
    Spread {
        median: Spread::of(spreads.iter().map(|s| s.median)).median,
        min: Spread::of(spreads.iter().map(|s| s.min)).median,
        max: Spread::of(spreads.iter().map(|s| s.max)).median,
    }
}

/// One motion's CPU and wall spreads, ours then the peer's, and the CPU and wall ratios.
type PerMotion = (Spread, Spread, Spread, Spread, f64, f64);

/// Per failure reason, the (motion, K) that failed.
type FailuresByReason = BTreeMap<String, Vec<(String, usize)>>;

/// A sweep row: per motion the spread over repeats and the ratio of the medians; the row
/// gives the median over motions (of median, min and max) and the ratios' median [min, max]
/// over motions. Motions where the peer has no samples are left out.
fn sweep_times(motions: &[(Vec<Sample>, Vec<Sample>)]) -> Option<RowTimes> {
    let mut per = Vec::new();
    for (ours, peer) in motions {
        if ours.is_empty() || peer.is_empty() {
            continue;
        }
        let ((oc, ow), (pc, pw)) = (spreads(ours), spreads(peer));
        per.push((oc, ow, pc, pw, pc.median / oc.median, pw.median / ow.median));
    }
    if per.is_empty() {
        return None;
    }
    let column = |f: fn(&PerMotion) -> Spread| median_of(&per.iter().map(f).collect::<Vec<_>>());
    Some(RowTimes {
        ours_cpu: column(|p| p.0),
        ours_wall: column(|p| p.1),
        peer_cpu: column(|p| p.2),
        peer_wall: column(|p| p.3),
        cpu_ratio: Spread::of(per.iter().map(|p| p.4)),
        wall_ratio: Spread::of(per.iter().map(|p| p.5)),
    })
}

/// A GMR row: the spread over repeats, and the ratios of the interleaved pairs.
fn paired_times(ours: &[Sample], peer: &[Sample]) -> Option<RowTimes> {
    if ours.is_empty() || peer.is_empty() {
        return None;
    }
    let ((oc, ow), (pc, pw)) = (spreads(ours), spreads(peer));
    let pairs = ours.iter().zip(peer);
    Some(RowTimes {
        ours_cpu: oc,
        ours_wall: ow,
        peer_cpu: pc,
        peer_wall: pw,
        cpu_ratio: Spread::of(pairs.clone().map(|(o, p)| p.cpu_s / o.cpu_s)),
        wall_ratio: Spread::of(pairs.map(|(o, p)| p.wall_s / o.wall_s)),
    })
}

/// `(theirs - ours)` mean log-likelihood over every (motion, K) both have, its mean, its
/// worst value and where.
#[derive(Debug, Clone, PartialEq)]
struct LlGap {
    pairs: usize,
    mean: f64,
    worst: f64,
    worst_at: (String, usize),
    same_k: usize,
    motions: usize,
}

fn ll_gap<'a>(
    per_motion: impl Iterator<Item = (&'a str, &'a Sweep, Vec<Option<f64>>, Option<usize>)>,
) -> Option<LlGap> {
    let (mut pairs, mut sum, mut worst, mut worst_at) =
        (0, 0.0, f64::NEG_INFINITY, (String::new(), 0));
    let (mut same_k, mut motions) = (0, 0);
    for (name, ours, theirs, chosen) in per_motion {
        motions += 1;
        if chosen == Some(ours.chosen_k) {
            same_k += 1;
        }
        for (i, (a, b)) in ours.mean_log_likelihood.iter().zip(theirs).enumerate() {
            let Some(b) = b else { continue };
            let gap = b - a;
            pairs += 1;
            sum += gap;
            if gap > worst {
                worst = gap;
                worst_at = (name.to_owned(), i + 1);
            }
        }
    }
    (pairs > 0).then(|| LlGap {
        pairs,
        mean: sum / pairs as f64,
        worst,
        worst_at,
        same_k,
        motions,
    })
}

fn gap_text(gap: &Option<LlGap>) -> String {
    match gap {
        None => "no comparable fits".to_owned(),
        Some(g) => format!(
            "same K on {}/{} motions; ll(peer) - ll(ours): mean {:+.4}, max {:+.4} ({}, K = {}) over {} fits",
            g.same_k, g.motions, g.mean, g.worst, g.worst_at.0, g.worst_at.1, g.pairs
        ),
    }
}

/// The linfa failures of the first repeat: `(fits, failed, per reason the K that failed)`.
fn linfa_failures(report: &Report) -> (usize, usize, FailuresByReason) {
    let (mut fits, mut failed) = (0, 0);
    let mut reasons = FailuresByReason::new();
    for m in &report.sweeps {
        let Some(first) = m.linfa.first() else {
            continue;
        };
        fits += first.mean_log_likelihood.len();
        failed += first.failures.len();
        for f in &first.failures {
            reasons
                .entry(f.error.clone())
                .or_default()
                .push((m.name.clone(), f.k));
        }
    }
    (fits, failed, reasons)
}

/// The table's rows.
pub(super) fn rows(report: &Report) -> Vec<Row> {
    let mut rows = Vec::new();
    let v = &report.versions;
    let py = v.python.as_ref();
    if !report.sweeps.is_empty() {
        let s = &report.settings;
        let what = format!(
            "BIC sweep K = 1..{}, 300 x 4, {} motion(s)",
            s.k_max,
            report.sweeps.len()
        );
        let ours = |m: &SweepMotion| samples(&m.ours);
        let sk: Vec<_> = report
            .sweeps
            .iter()
            .map(|m| (ours(m), samples(&m.sklearn)))
            .collect();
        let sk_gap = ll_gap(report.sweeps.iter().filter_map(|m| {
            let (o, t) = (m.ours.first()?, m.sklearn.first()?);
            Some((
                m.name.as_str(),
                o,
                t.mean_log_likelihood.iter().map(|&x| Some(x)).collect(),
                Some(t.chosen_k),
            ))
        }));
        let sk_times = sweep_times(&sk);
        rows.push(Row {
            what: what.clone(),
            peer: format!(
                "scikit-learn {} ({} thread(s))",
                py.and_then(|p| p.sklearn.as_deref()).unwrap_or("?"),
                s.peer_threads
            ),
            check: match (&sk_times, &report.sklearn_down) {
                (None, Some(why)) => format!("unavailable: {why}"),
                (_, Some(why)) => format!("{}; stopped: {why}", gap_text(&sk_gap)),
                _ => gap_text(&sk_gap),
            },
            times: sk_times,
        });
        let li: Vec<_> = report
            .sweeps
            .iter()
            .map(|m| {
                let peer = m
                    .linfa
                    .iter()
                    .map(|l| Sample {
                        wall_s: l.wall_s,
                        cpu_s: l.cpu_s,
                    })
                    .collect();
                (ours(m), peer)
            })
            .collect();
        let li_gap = ll_gap(report.sweeps.iter().filter_map(|m| {
            let (o, t) = (m.ours.first()?, m.linfa.first()?);
            Some((
                m.name.as_str(),
                o,
                t.mean_log_likelihood.clone(),
                t.chosen_k,
            ))
        }));
        let (fits, failed, _) = linfa_failures(report);
        let li_times = sweep_times(&li);
        let failures = if failed > 0 {
            format!("{failed} of {fits} fits failed (see below); ")
        } else if fits > 0 {
            format!("all {fits} fits succeeded; ")
        } else {
            String::new()
        };
        rows.push(Row {
            what,
            peer: format!(
                "linfa-clustering {} (release, {} thread(s))",
                v.linfa
                    .as_ref()
                    .map_or("?", |l| l.linfa_clustering.as_str()),
                s.peer_threads
            ),
            check: match (&li_times, &report.linfa_down) {
                (None, Some(why)) => format!("unavailable: {why}"),
                (_, Some(why)) => format!("{failures}{}; stopped: {why}", gap_text(&li_gap)),
                _ => format!("{failures}{}", gap_text(&li_gap)),
            },
            times: li_times,
        });
    }
    if let Some(g) = &report.gmr {
        let gmr_name = format!("gmr {}", py.and_then(|p| p.gmr.as_deref()).unwrap_or("?"));
        let numpy_name = format!(
            "NumPy {} (vectorised, ours in Python)",
            py.map_or("?", |p| p.numpy.as_str())
        );
        let per_point = |v: &[Sample]| {
            v.iter()
                .map(|s| Sample {
                    wall_s: s.wall_s / g.batch_points as f64,
                    cpu_s: s.cpu_s / g.batch_points as f64,
                })
                .collect::<Vec<_>>()
        };
        let batch_what = format!(
            "GMR per point, batch of {} (2-D, K = {}, {})",
            g.batch_points, g.k, g.motion
        );
        let single_what = format!("GMR one point per call (2-D, K = {}, {})", g.k, g.motion);
        for (name, side) in [(&gmr_name, &g.gmr), (&numpy_name, &g.numpy)] {
            let times = paired_times(&per_point(&g.ours.batch), &per_point(&side.batch));
            rows.push(Row {
                what: batch_what.clone(),
                peer: name.clone(),
                check: side_check(side, side.batch_agreement.as_ref(), &times),
                times,
            });
        }
        for (name, side) in [(&gmr_name, &g.gmr), (&numpy_name, &g.numpy)] {
            let times = paired_times(&g.ours.single, &side.single);
            let calls = format!(
                "; {} calls per loop (ours {})",
                side.single_calls, g.ours.single_calls
            );
            rows.push(Row {
                what: single_what.clone(),
                peer: name.clone(),
                check: side_check(side, side.single_agreement.as_ref(), &times) + &calls,
                times,
            });
        }
    }
    rows
}

fn side_check(side: &GmrSide, agreement: Option<&Agreement>, times: &Option<RowTimes>) -> String {
    let agree = agreement.map_or_else(|| "outputs not compared".to_owned(), agreement_text);
    match (&side.down, times) {
        (Some(why), None) => format!("unavailable: {why}"),
        (Some(why), Some(_)) => format!("{agree}; stopped: {why}"),
        (None, _) => agree,
    }
}

/// `max |diff| = .. (relative ..) over N points: agree` or `DISAGREE`.
pub(super) fn agreement_text(a: &Agreement) -> String {
    let verdict = if a.holds() {
        format!("agree (<= {AGREEMENT:.0e})")
    } else {
        format!("DISAGREE (> {AGREEMENT:.0e})")
    };
    let non_finite = if a.non_finite > 0 {
        format!(", {} non-finite outputs", a.non_finite)
    } else {
        String::new()
    };
    format!(
        "max abs diff {:.1e} (relative {:.1e}) over {} points{non_finite}: {verdict}",
        a.max_abs, a.relative, a.points
    )
}

/// `median [min, max] unit`, the unit chosen from the median.
pub(super) fn fmt_time(s: &Spread) -> String {
    let (scale, unit) = match s.median.abs() {
        v if v >= 1.0 => (1.0, "s"),
        v if v >= 1e-3 => (1e3, "ms"),
        v if v >= 1e-6 => (1e6, "µs"),
        _ => (1e9, "ns"),
    };
    let n = |v: f64| {
        let v = v * scale;
        if v.abs() >= 100.0 {
            format!("{v:.0}")
        } else if v.abs() >= 10.0 {
            format!("{v:.1}")
        } else {
            format!("{v:.2}")
        }
    };
    format!("{} [{}, {}] {unit}", n(s.median), n(s.min), n(s.max))
}

/// `median x [min, max]`.
pub(super) fn fmt_ratio(s: &Spread) -> String {
    let n = |v: f64| {
        if v >= 10.0 {
            format!("{v:.0}")
        } else {
            format!("{v:.2}")
        }
    };
    format!("{}x [{}, {}]", n(s.median), n(s.min), n(s.max))
}

/// The Markdown: a caption, the one table, and notes (linfa's failures).
pub(super) fn render(report: &Report) -> String {
    let m = &report.machine;
    let s = &report.settings;
    let load = |l: Option<f64>| l.map_or("?".to_owned(), |l| format!("{l:.2}"));
    let mut versions = Vec::new();
    if let Some(p) = &report.versions.python {
        versions.push(format!("Python {}", p.python));
        versions.push(format!("NumPy {}", p.numpy));
        versions.push(format!(
            "scikit-learn {}",
            p.sklearn.as_deref().unwrap_or("missing")
        ));
        versions.push(format!("gmr {}", p.gmr.as_deref().unwrap_or("missing")));
    }
    if let Some(l) = &report.versions.linfa {
        versions.push(format!(
            "linfa-clustering {} (ndarray {})",
            l.linfa_clustering, l.ndarray
        ));
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Machine: {}, {} cores; load average {} at the start, {} at the end. Ours: {}, {} \
         profile, 1 thread. Peers: {}. Seed {}; {} repeat(s) per motion and per GMR mode, \
         interleaved, the order rotated per repeat (and per motion).\n",
        m.cpu_model,
        m.cores,
        load(m.load_start),
        load(m.load_end),
        m.rustc,
        m.profile,
        if versions.is_empty() {
            "none available".to_owned()
        } else {
            versions.join(", ")
        },
        s.seed,
        s.repeats,
    );
    md.push_str(
        "| comparison | peer | CPU ours | CPU peer | CPU ratio peer/ours | wall ours | wall peer | wall ratio | check |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for row in rows(report) {
        let cells = match &row.times {
            Some(t) => [
                fmt_time(&t.ours_cpu),
                fmt_time(&t.peer_cpu),
                fmt_ratio(&t.cpu_ratio),
                fmt_time(&t.ours_wall),
                fmt_time(&t.peer_wall),
                fmt_ratio(&t.wall_ratio),
            ],
            None => std::array::from_fn(|_| "-".to_owned()),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            row.what,
            row.peer,
            cells.join(" | "),
            row.check.replace('|', "/")
        );
    }
    md.push_str(
        "\nTimes: median [min, max] over the repeats (sweep rows: the median over motions of \
         each motion's median, min and max). Ratios: peer / ours, so above 1 means ours is \
         faster; sweep rows give the median [min, max] over motions of each motion's ratio of \
         medians, GMR rows the median [min, max] of the interleaved pairs. CPU = process CPU \
         time (ours: CLOCK_PROCESS_CPUTIME_ID; Python: time.process_time), the column to read \
         on a loaded machine.\n",
    );
    let (fits, failed, reasons) = linfa_failures(report);
    if fits > 0 {
        let _ = writeln!(
            md,
            "\nlinfa: {failed} of {fits} fits failed (first repeat; each failed K is a row of \
             NaN in the sweep, left out of the comparison)."
        );
        for (reason, at) in &reasons {
            let list: Vec<String> = at.iter().map(|(n, k)| format!("{n} K={k}")).collect();
            let _ = writeln!(md, "- {} x `{}`: {}", at.len(), reason, list.join(", "));
        }
        let underflow: usize = report
            .sweeps
            .iter()
            .filter_map(|m| m.linfa.first())
            .flat_map(|l| l.underflow_samples.iter().flatten())
            .sum();
        let _ = writeln!(
            md,
            "- samples whose density linfa's `ln(sum exp)` sends to -inf under its own \
             successful fits: {underflow}"
        );
    }
    if !report.probes.is_empty() {
        md.push_str(
            "\nlinfa scale probe (the first motion's rows times s, one sweep each side; the \
             log-densities shift by -4 ln s, and linfa computes `ln sum exp` outside log space):\n",
        );
        for p in &report.probes {
            let ours = match &p.ours {
                Ok(s) => format!(
                    "ours {} of {} K fitted",
                    s.mean_log_likelihood
                        .iter()
                        .filter(|v| v.is_finite())
                        .count(),
                    s.mean_log_likelihood.len()
                ),
                Err(e) => format!("ours failed: {e}"),
            };
            let mut reasons: Vec<&str> =
                p.linfa.failures.iter().map(|f| f.error.as_str()).collect();
            reasons.dedup();
            let linfa = if p.linfa.failures.is_empty() {
                format!("linfa all {} K fitted", p.linfa.mean_log_likelihood.len())
            } else {
                format!(
                    "linfa {} of {} K failed (`{}`)",
                    p.linfa.failures.len(),
                    p.linfa.mean_log_likelihood.len(),
                    reasons.join("`, `")
                )
            };
            let _ = writeln!(md, "- {} x {:.0e}: {ours}; {linfa}", p.motion, p.scale);
        }
    }
    md
}

/// Writes `peers.md` and `peers.json` (the report and the rows) into `dir`.
pub(super) fn write(dir: &Path, report: &Report, markdown: &str) -> Result<(), PeerError> {
    let fail = |path: &Path, e: &dyn std::fmt::Display| PeerError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, &e))?;
    #[derive(Serialize)]
    struct Json<'a> {
        rows: Vec<Row>,
        report: &'a Report,
    }
    let json = serde_json::to_string_pretty(&Json {
        rows: rows(report),
        report,
    })
    .map_err(|e| fail(dir, &e))?;
    for (name, text) in [("peers.md", markdown), ("peers.json", json.as_str())] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| fail(&path, &e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::peer_gmm::linfa::LinfaFailure;

    fn sweep(cpu: f64, ll: Vec<f64>, k: usize) -> Sweep {
        Sweep {
            wall_s: 2.0 * cpu,
            cpu_s: cpu,
            mean_log_likelihood: ll,
            iterations: vec![1; 3],
            chosen_k: k,
        }
    }

    fn report() -> Report {
        let linfa = LinfaSweep {
            wall_s: 0.2,
            cpu_s: 0.1,
            mean_log_likelihood: vec![Some(-1.0), None, Some(-0.5)],
            chosen_k: Some(3),
            failures: vec![LinfaFailure {
                k: 2,
                error: "not converged".into(),
            }],
            underflow_samples: vec![Some(0), None, Some(2)],
        };
        let motion = SweepMotion {
            name: "Angle".into(),
            ours: vec![sweep(0.01, vec![-1.0, -0.8, -0.6], 3); 3],
            sklearn: vec![sweep(0.2, vec![-1.0, -0.7, -0.6], 2); 3],
            linfa: vec![linfa; 3],
        };
        let sample = |cpu: f64| Sample {
            wall_s: cpu,
            cpu_s: cpu,
        };
        let agree = Agreement {
            points: 100,
            max_abs: 1e-15,
            relative: 2e-16,
            non_finite: 0,
        };
        Report {
            machine: Machine {
                cpu_model: "Test CPU".into(),
                cores: 2,
                load_start: Some(1.0),
                load_end: None,
                rustc: "rustc 1.95.0".into(),
                profile: "dev",
            },
            versions: PeerVersions {
                python: Some(PythonVersions {
                    python: "3.11".into(),
                    numpy: "2.0".into(),
                    sklearn: Some("1.9".into()),
                    gmr: Some("2.0.3".into()),
                }),
                linfa: None,
            },
            settings: RunSettings {
                motions: vec!["Angle".into()],
                repeats: 3,
                k_max: 3,
                seed: 0,
                peer_threads: 1,
                gmr_motion: "Angle".into(),
                gmr_k: 10,
                batch_points: 100,
                single_points: 10,
            },
            sweeps: vec![motion],
            sklearn_down: None,
            linfa_down: None,
            gmr: Some(GmrComparison {
                motion: "Angle".into(),
                k: 10,
                batch_points: 100,
                ours: GmrSide {
                    batch: vec![sample(1e-5); 3],
                    single: vec![sample(1e-7); 3],
                    single_calls: 100,
                    ..GmrSide::default()
                },
                gmr: GmrSide {
                    batch: vec![sample(3e-4); 3],
                    single: vec![sample(1e-3); 3],
                    single_calls: 10,
                    batch_agreement: Some(agree),
                    single_agreement: Some(agree),
                    down: None,
                },
                numpy: GmrSide {
                    down: Some("peer_server.py stopped answering".into()),
                    ..GmrSide::default()
                },
            }),
            probes: vec![ScaleProbe {
                motion: "Angle".into(),
                scale: 1e80,
                ours: Ok(sweep(0.01, vec![-700.0, -699.0, -698.0], 3)),
                linfa: LinfaSweep {
                    wall_s: 0.1,
                    cpu_s: 0.1,
                    mean_log_likelihood: vec![None; 3],
                    chosen_k: None,
                    failures: (1..=3)
                        .map(|k| LinfaFailure {
                            k,
                            error: "Undefined ordering".into(),
                        })
                        .collect(),
                    underflow_samples: vec![None; 3],
                },
            }],
        }
    }

    #[test]
    fn table_rows_and_ratios() {
        let r = report();
        let rows = rows(&r);
        assert_eq!(rows.len(), 6);
        let sk = rows[0].times.unwrap();
        assert!((sk.cpu_ratio.median - 20.0).abs() < 1e-9, "{sk:?}");
        assert!(
            rows[0].check.starts_with("same K on 0/1 motions"),
            "{}",
            rows[0].check
        );
        assert!(
            rows[0].check.contains("max +0.1000 (Angle, K = 2)"),
            "{}",
            rows[0].check
        );
        assert!(
            rows[1].check.starts_with("1 of 3 fits failed"),
            "{}",
            rows[1].check
        );
        assert!(rows[1].check.contains("same K on 1/1"), "{}", rows[1].check);
        let batch = rows[2].times.unwrap();
        assert!((batch.cpu_ratio.median - 30.0).abs() < 1e-9);
        assert!((batch.ours_cpu.median - 1e-7).abs() < 1e-20, "per point");
        assert!(rows[2].check.contains(": agree"), "{}", rows[2].check);
        assert!(rows[3].times.is_none());
        assert!(rows[3].check.starts_with("unavailable: peer_server.py"));
        assert!(
            rows[4].check.ends_with("10 calls per loop (ours 100)"),
            "{}",
            rows[4].check
        );

        let md = render(&r);
        assert!(md.starts_with(
            "Machine: Test CPU, 2 cores; load average 1.00 at the start, ? at the end."
        ));
        assert!(md.contains("| comparison | peer | CPU ours |"));
        assert!(md.contains("- 1 x `not converged`: Angle K=2"), "{md}");
        assert!(md.contains("under its own successful fits: 2"));
        assert!(
            md.contains(
                "- Angle x 1e80: ours 3 of 3 K fitted; linfa 3 of 3 K failed (`Undefined ordering`)"
            ),
            "{md}"
        );
        let table_lines = md.lines().filter(|l| l.starts_with("| ")).count();
        assert_eq!(table_lines, 1 + 6);
        for line in md
            .lines()
            .filter(|l| l.starts_with("| ") && !l.contains("---"))
        {
            assert_eq!(line.matches(" | ").count(), 8, "{line}");
        }
    }

    #[test]
    fn units_and_ratios() {
        let s = |m, a, b| Spread {
            median: m,
            min: a,
            max: b,
        };
        assert_eq!(fmt_time(&s(0.0123, 0.012, 0.0131)), "12.3 [12.0, 13.1] ms");
        assert_eq!(fmt_time(&s(82e-9, 80e-9, 91.5e-9)), "82.0 [80.0, 91.5] ns");
        assert_eq!(fmt_time(&s(3.15e-6, 3e-6, 4e-6)), "3.15 [3.00, 4.00] µs");
        assert_eq!(fmt_time(&s(1.5, 1.0, 2.0)), "1.50 [1.00, 2.00] s");
        assert_eq!(fmt_ratio(&s(21.3, 17.0, 25.6)), "21x [17, 26]");
        assert_eq!(fmt_ratio(&s(0.5, 0.25, 1.0)), "0.50x [0.25, 1.00]");
    }

    #[test]
    fn json_written() {
        let dir = std::env::temp_dir().join(format!("cgmr-peers-test-{}", std::process::id()));
        let r = report();
        write(&dir, &r, &render(&r)).unwrap();
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("peers.json")).unwrap())
                .unwrap();
        assert_eq!(json["rows"].as_array().unwrap().len(), 6);
        assert_eq!(json["report"]["machine"]["cores"], 2);
        assert!(json["rows"][3]["times"].is_null());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
