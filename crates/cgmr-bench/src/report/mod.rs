//! The benchmark's results: per-reproduction and per-run records (`records.rs`), their
//! summaries per method and per (motion, method), and the Markdown table (`markdown.rs`).

mod markdown;
mod records;

use cgmr_eval::{EvalError, Summary};
use serde::{Deserialize, Serialize};

use crate::BenchError;
use crate::methods::Method;

pub use records::{
    ConvergenceRecord, FailureRecord, Records, ReproductionRecord, RowSummary, RunRecord,
    SettingsRecord, TimingRecord,
};

/// Everything a benchmark run measured, ready for JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// The settings.
    pub settings: SettingsRecord,
    /// One summary per row over every motion, in table order.
    pub methods: Vec<RowSummary>,
    /// One summary per (motion, row).
    pub per_motion: Vec<RowSummary>,
    /// Every run, ordered by (motion, seed, row).
    pub runs: Vec<RunRecord>,
    /// Every reproduction, ordered by (motion, seed, row, demonstration).
    pub reproductions: Vec<ReproductionRecord>,
    /// Every convergence check, ordered by (motion, row).
    pub convergence: Vec<ConvergenceRecord>,
    /// Rows that failed to train, ordered by (motion, seed, row).
    pub failures: Vec<FailureRecord>,
    /// Wall-clock totals.
    pub timing: TimingRecord,
}

impl BenchReport {
    /// Builds the summaries from the records (already in (motion, seed) order).
    ///
    /// # Errors
    /// [`BenchError::Metric`] if a summary gets no values or a non-finite one.
    pub fn aggregate(
        settings: SettingsRecord,
        methods: &[Method],
        motions: &[String],
        records: Records,
        timing: TimingRecord,
    ) -> Result<Self, BenchError> {
        let Records {
            runs,
            reproductions,
            convergence,
            failures,
        } = records;
        let mut report = BenchReport {
            settings,
            methods: Vec::new(),
            per_motion: Vec::new(),
            runs,
            reproductions,
            convergence,
            failures,
            timing,
        };
        // A (row, motion) whose every training failed has nothing to summarise: it is left
        // out of the summaries and listed with the failures.
        let has_runs = |report: &BenchReport, method: Method, motion: Option<&String>| {
            report
                .runs
                .iter()
                .any(|r| r.method == method.name() && motion.is_none_or(|m| *m == r.motion))
        };
        for &method in methods {
            if !has_runs(&report, method, None) {
                continue;
            }
            let row = report
                .summarise(method.name(), None)
                .map_err(|source| summary_error(method, None, source))?;
            report.methods.push(row);
        }
        for motion in motions {
            for &method in methods {
                if !has_runs(&report, method, Some(motion)) {
                    continue;
                }
                let row = report
                    .summarise(method.name(), Some(motion))
                    .map_err(|source| summary_error(method, Some(motion), source))?;
                report.per_motion.push(row);
            }
        }
        Ok(report)
    }

    fn summarise(&self, method: &str, motion: Option<&str>) -> Result<RowSummary, EvalError> {
        let keep = |m: &str, name: &str| m == method && motion.is_none_or(|x| x == name);
        let reps: Vec<&ReproductionRecord> = self
            .reproductions
            .iter()
            .filter(|r| keep(&r.method, &r.motion))
            .collect();
        let runs: Vec<&RunRecord> = self
            .runs
            .iter()
            .filter(|r| keep(&r.method, &r.motion))
            .collect();
        let checks = self
            .convergence
            .iter()
            .filter(|c| keep(&c.method, &c.motion));
        let (grid_starts, grid_converged) = checks.fold((0, 0), |(s, c), r| {
            (s + r.check.starts, c + r.check.converged)
        });
        let of_reps = |f: fn(&ReproductionRecord) -> f64| {
            Summary::from_values(&reps.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        let of_runs = |f: fn(&RunRecord) -> f64| {
            Summary::from_values(&runs.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        Ok(RowSummary {
            motion: motion.map(str::to_owned),
            method: method.to_owned(),
            reproductions: reps.len(),
            converged: reps.iter().filter(|r| r.converged).count(),
            stalled: reps.iter().filter(|r| r.stalled).count(),
            area: of_reps(|r| r.area)?,
            sea: of_reps(|r| r.sea)?,
            dtwd: of_reps(|r| r.dtwd)?,
            dtwd_per_pair: of_reps(|r| r.dtwd_per_pair)?,
            final_distance: of_reps(|r| r.final_distance)?,
            duration: of_reps(|r| r.duration)?,
            velocity_error: of_runs(|r| r.velocity_error)?,
            training_time_s: of_runs(|r| r.training_time_s)?,
            n_components: of_runs(|r| r.n_components as f64)?,
            grid_starts,
            grid_converged,
        })
    }

    /// A copy with every wall-clock figure set to 0: what must be identical across thread
    /// counts and reruns.
    pub fn without_timings(&self) -> BenchReport {
        let zero = Summary {
            median: 0.0,
            q10: 0.0,
            q90: 0.0,
            min: 0.0,
            max: 0.0,
            n: 0,
        };
        let mut copy = self.clone();
        copy.timing = TimingRecord::default();
        for run in &mut copy.runs {
            run.training_time_s = 0.0;
        }
        for check in &mut copy.convergence {
            check.cost_s = 0.0;
        }
        for row in copy.methods.iter_mut().chain(copy.per_motion.iter_mut()) {
            row.training_time_s = zero;
        }
        copy
    }
}

fn summary_error(method: Method, motion: Option<&String>, source: EvalError) -> BenchError {
    BenchError::Metric {
        motion: motion.cloned().unwrap_or_else(|| "all".to_owned()),
        seed: 0,
        method: method.name(),
        source: Box::new(source),
    }
}
