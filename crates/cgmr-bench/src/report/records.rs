//! The records of a run, before aggregation: per reproduction, per run, per convergence
//! check, per failed training; the settings and timings.

use serde::{Deserialize, Serialize};

use cgmr_eval::ConvergenceCheck;
use cgmr_eval::Summary;

/// The settings a report was produced with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettingsRecord {
    /// Motions, in run order.
    pub motions: Vec<String>,
    /// Method rows, in table order.
    pub methods: Vec<String>,
    /// Runs per motion.
    pub runs: usize,
    /// The seeds of the runs (EM k-means initialisation).
    pub seeds: Vec<u64>,
    /// Demonstrations per motion (the first ones).
    pub demos: usize,
    /// Training subsampling step.
    pub subsample: usize,
    /// BIC range of K.
    pub components: [usize; 2],
    /// Rollout step (s).
    pub dt: f64,
    /// The integration scheme.
    pub integrator: String,
    /// Arrival tolerance, fraction of the start's distance to the target.
    pub tolerance_fraction: f64,
    /// The convergence grid's arrival rule.
    pub grid_tolerance: String,
    /// The C-GMR rows' time cap rule.
    pub cgmr_time_cap: String,
    /// The GMR row's time cap, a multiple of the longest demonstration.
    pub gmr_time_cap_factor: f64,
    /// C-GMR+ stall threshold, fraction of the median demonstrated speed.
    pub stall_fraction: f64,
    /// Convergence grid points per side (first seed only; 0 = no check).
    pub grid_per_side: usize,
    /// The grid's box, a multiple of the data's bounding box.
    pub grid_box_scale: f64,
    /// Which field V_e evaluates.
    pub velocity_error_field: String,
}

/// The metrics of one reproduction (one demonstration's first point, one row, one seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReproductionRecord {
    /// The motion.
    pub motion: String,
    /// The run's seed.
    pub seed: u64,
    /// The row.
    pub method: String,
    /// Index of the demonstration.
    pub demo: usize,
    /// Area after DTW (mm^2).
    pub area: f64,
    /// Swept error area, samples paired by time (mm^2).
    pub sea: f64,
    /// DTW distance, the sum over matched pairs (mm).
    pub dtwd: f64,
    /// DTW distance divided by the number of matched pairs (mm).
    pub dtwd_per_pair: f64,
    /// Distance from the last sample to the target (mm).
    pub final_distance: f64,
    /// Duration of the rollout (s).
    pub duration: f64,
    /// Whether it reached the target within the tolerance.
    pub converged: bool,
    /// `Converged`, `TimeCap` or `Diverged`.
    pub outcome: String,
    /// Whether C-GMR+ stall handling switched the controller on early.
    pub stalled: bool,
}

/// The per-run figures of one row: V_e over all the run's demonstrations, training time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The motion.
    pub motion: String,
    /// The run's seed.
    pub seed: u64,
    /// The row.
    pub method: String,
    /// K chosen by BIC (shared by the rows of one fit).
    pub n_components: usize,
    /// V_e (mm/s).
    pub velocity_error: f64,
    /// Wall-clock training time (s).
    pub training_time_s: f64,
}

/// Every record of a run, in (motion, seed, row) order, before aggregation.
#[derive(Debug, Clone, Default)]
pub struct Records {
    /// Per-run figures.
    pub runs: Vec<RunRecord>,
    /// Per-reproduction figures.
    pub reproductions: Vec<ReproductionRecord>,
    /// Convergence checks.
    pub convergence: Vec<ConvergenceRecord>,
    /// Rows that failed to train.
    pub failures: Vec<FailureRecord>,
}

/// A row that could not be trained for one (motion, seed): the run goes on without it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureRecord {
    /// The motion.
    pub motion: String,
    /// The run's seed.
    pub seed: u64,
    /// The row.
    pub method: String,
    /// What went wrong.
    pub error: String,
}

/// The convergence check of one row on one motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceRecord {
    /// The motion.
    pub motion: String,
    /// The seed of the model checked.
    pub seed: u64,
    /// The row.
    pub method: String,
    /// Grid points per side.
    pub grid_per_side: usize,
    /// The result.
    pub check: ConvergenceCheck,
    /// Wall-clock cost of the check (s).
    pub cost_s: f64,
}

/// Wall-clock totals of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingRecord {
    /// The whole run (s).
    pub wall_s: f64,
    /// Learning, summed over jobs (s).
    pub learning_s: f64,
    /// Convergence checks, summed over jobs (s).
    pub convergence_s: f64,
    /// Worker threads.
    pub threads: usize,
}

/// The summaries of one row, over all motions or over one motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowSummary {
    /// The motion, or `None` for the row over every motion.
    pub motion: Option<String>,
    /// The row.
    pub method: String,
    /// Number of reproductions.
    pub reproductions: usize,
    /// How many converged.
    pub converged: usize,
    /// How many were cut short by stall handling.
    pub stalled: usize,
    /// Area after DTW (mm^2), over reproductions.
    pub area: Summary,
    /// SEA (mm^2), over reproductions.
    pub sea: Summary,
    /// DTWD, the sum (mm), over reproductions.
    pub dtwd: Summary,
    /// DTWD per matched pair (mm), over reproductions.
    pub dtwd_per_pair: Summary,
    /// Final distance (mm), over reproductions.
    pub final_distance: Summary,
    /// Duration (s), over reproductions.
    pub duration: Summary,
    /// V_e (mm/s), over runs.
    pub velocity_error: Summary,
    /// Training time (s), over runs.
    pub training_time_s: Summary,
    /// Chosen K, over runs.
    pub n_components: Summary,
    /// Grid starts checked.
    pub grid_starts: usize,
    /// Grid starts that converged.
    pub grid_converged: usize,
}
