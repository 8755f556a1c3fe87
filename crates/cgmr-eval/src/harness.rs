//! The LASA benchmark harness: configuration, the parallel (motion x seed) jobs and the
//! collection of their results.

use std::ops::RangeInclusive;
use std::path::Path;
use std::time::{Duration, Instant};

use cgmr_core::{RolloutConfig, SystemError, Tolerance};
use cgmr_data::Demonstration;
use cgmr_data::lasa::{self, LasaMotion};
use cgmr_sim::{CgmrModel, SimError};
use rayon::prelude::*;

use crate::convergence::{check_convergence, data_diagonal, grid_starts};
use crate::methods::{FitSettings, Method, SharedFit, TrainedMethod};
use crate::report::{
    BenchReport, ConvergenceRecord, FailureRecord, Records, ReproductionRecord, RunRecord,
    SettingsRecord, TimingRecord,
};
use crate::{
    BenchError, RowError, Trajectory, VelocityErrorAccumulator, dtw_path, final_distance,
    swept_error_area,
};

/// Settings of a benchmark run. Build with [`BenchConfig::builder`]; validated once by
/// [`BenchConfigBuilder::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    motions: Vec<String>,
    methods: Vec<Method>,
    runs: usize,
    first_seed: u64,
    demos: usize,
    fit: FitSettings,
    dt: f64,
    tolerance_fraction: f64,
    grid: usize,
    keep_figures: bool,
}

/// Builder of [`BenchConfig`]. Defaults are the protocol's: the 26 single-pattern motions,
/// every available method, 10 runs (seeds 0..10), the first 3 demonstrations, training
/// subsample 10, BIC over K = 1..=15, explicit Euler with dt = 2 ms, arrival within 1% of
/// the start's distance to the target, a 10x10 convergence grid for the first seed, C-GMR+
/// stall threshold 5% of the median demonstrated speed, GMR time cap 4x the longest
/// demonstration (twice C-GMR's `t_max`), no figure data kept.
#[derive(Debug, Clone)]
pub struct BenchConfigBuilder {
    motions: Vec<String>,
    methods: Vec<Method>,
    runs: usize,
    first_seed: u64,
    demos: usize,
    subsample: usize,
    components: RangeInclusive<usize>,
    stall_fraction: f64,
    gmr_time_cap_factor: f64,
    dt: f64,
    tolerance_fraction: f64,
    grid: usize,
    keep_figures: bool,
}

impl BenchConfig {
    /// Starts from the protocol's defaults.
    pub fn builder() -> BenchConfigBuilder {
        BenchConfigBuilder {
            motions: lasa::SINGLE_PATTERN
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            methods: Method::AVAILABLE.to_vec(),
            runs: 10,
            first_seed: 0,
            demos: 3,
            subsample: 10,
            components: 1..=15,
            stall_fraction: 0.05,
            gmr_time_cap_factor: 4.0,
            dt: 0.002,
            tolerance_fraction: 0.01,
            grid: 10,
            keep_figures: false,
        }
    }

    /// The motions, in run order.
    pub fn motions(&self) -> &[String] {
        &self.motions
    }

    /// The method rows, in table order.
    pub fn methods(&self) -> &[Method] {
        &self.methods
    }

    /// The seeds of the runs.
    pub fn seeds(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.runs as u64).map(|i| self.first_seed + i)
    }

    /// Number of (motion, seed) jobs.
    pub fn job_count(&self) -> usize {
        self.motions.len() * self.runs
    }

    /// Loads every configured motion from `dir`, checking each has enough demonstrations.
    ///
    /// # Errors
    /// [`BenchError::Data`] naming the motion and file, [`BenchError::TooFewDemonstrations`].
    pub fn load_motions(&self, dir: &Path) -> Result<Vec<LasaMotion>, BenchError> {
        self.motions
            .iter()
            .map(|name| {
                let motion = lasa::load_motion(dir, name).map_err(|source| BenchError::Data {
                    motion: name.clone(),
                    source: Box::new(source),
                })?;
                self.check_motion(&motion)?;
                Ok(motion)
            })
            .collect()
    }

    fn check_motion(&self, motion: &LasaMotion) -> Result<(), BenchError> {
        if motion.demos.len() < self.demos {
            return Err(BenchError::TooFewDemonstrations {
                motion: motion.name.clone(),
                available: motion.demos.len(),
                requested: self.demos,
            });
        }
        let expected = motion.demos[0].dim();
        if let Some((demo, d)) = motion
            .demos
            .iter()
            .enumerate()
            .find(|(_, d)| d.dim() != expected)
        {
            return Err(BenchError::MixedDimensions {
                motion: motion.name.clone(),
                demo,
                expected,
                found: d.dim(),
            });
        }
        Ok(())
    }

    /// Runs every (motion, seed) job in parallel on the current rayon pool and aggregates.
    ///
    /// `data` must hold every configured motion (any order; extra ones are ignored).
    /// `on_job_done` is called once per finished job, from the worker threads. Each job is
    /// seeded and independent and results are ordered by (motion, seed) before
    /// aggregation, so the report is the same whatever the thread count, timings aside.
    ///
    /// # Errors
    /// [`BenchError::MotionNotLoaded`] / [`BenchError::TooFewDemonstrations`] before any
    /// work; [`BenchError::Method`] / [`BenchError::Metric`] naming the motion, seed and
    /// row that failed.
    pub fn run(
        &self,
        data: &[LasaMotion],
        on_job_done: &(dyn Fn() + Sync),
    ) -> Result<BenchOutput, BenchError> {
        let started = Instant::now();
        let motions: Vec<(&str, &[Demonstration])> = self
            .motions
            .iter()
            .map(|name| {
                let motion = data
                    .iter()
                    .find(|m| &m.name == name)
                    .ok_or_else(|| BenchError::MotionNotLoaded { name: name.clone() })?;
                self.check_motion(motion)?;
                Ok((name.as_str(), &motion.demos[..self.demos]))
            })
            .collect::<Result<_, BenchError>>()?;
        let rollout = RolloutConfig::builder()
            .dt(self.dt)
            .tolerance(Tolerance::RelativeToStart(self.tolerance_fraction))
            .build()
            .map_err(|source| BenchError::Method {
                motion: String::new(),
                seed: self.first_seed,
                method: "rollout settings",
                source: Box::new(RowError::Core(source)),
            })?;
        let jobs: Vec<(usize, u64)> = (0..motions.len())
            .flat_map(|mi| self.seeds().map(move |seed| (mi, seed)))
            .collect();
        let mut outputs = jobs
            .par_iter()
            .map(|&(mi, seed)| {
                let (name, demos) = motions[mi];
                let out = self.run_job(name, demos, seed, &rollout);
                on_job_done();
                out.map(|o| (mi, seed, o))
            })
            .collect::<Result<Vec<_>, BenchError>>()?;
        outputs.sort_by_key(|(mi, seed, _)| (*mi, *seed));

        let mut records = Records::default();
        let mut figures = Vec::new();
        let mut timing = TimingRecord::default();
        for (_, _, job) in outputs {
            records.runs.extend(job.runs);
            records.reproductions.extend(job.reproductions);
            records.convergence.extend(job.convergence);
            records.failures.extend(job.failures);
            figures.extend(job.figure);
            timing.learning_s += job.learning.as_secs_f64();
            timing.convergence_s += job.convergence_time.as_secs_f64();
        }
        timing.wall_s = started.elapsed().as_secs_f64();
        timing.threads = rayon::current_num_threads();
        let report = BenchReport::aggregate(
            self.settings_record(),
            &self.methods,
            &self.motions,
            records,
            timing,
        )?;
        Ok(BenchOutput { report, figures })
    }

    fn settings_record(&self) -> SettingsRecord {
        SettingsRecord {
            motions: self.motions.clone(),
            methods: self.methods.iter().map(|m| m.name().to_owned()).collect(),
            runs: self.runs,
            seeds: self.seeds().collect(),
            demos: self.demos,
            subsample: self.fit.subsample,
            components: [*self.fit.components.start(), *self.fit.components.end()],
            dt: self.dt,
            integrator: "explicit Euler".to_owned(),
            tolerance_fraction: self.tolerance_fraction,
            grid_tolerance: "tolerance_fraction x the diagonal of the data's bounding box (absolute)"
                .to_owned(),
            cgmr_time_cap: "t_max + 2 ln(max(e, d0 / tol)) / rate + 5 / gamma, t_max = 2 x longest demonstration"
                .to_owned(),
            gmr_time_cap_factor: self.fit.gmr_time_cap_factor,
            stall_fraction: self.fit.stall_fraction,
            grid_per_side: self.grid,
            grid_box_scale: crate::convergence::GRID_BOX_SCALE,
            velocity_error_field:
                "C-GMR rows: controlled field with omega = c(x) (steady state), B_r from each demonstration's first point; GMR: the GMR field"
                    .to_owned(),
        }
    }

    fn run_job(
        &self,
        motion: &str,
        demos: &[Demonstration],
        seed: u64,
        rollout: &RolloutConfig,
    ) -> Result<JobOutput, BenchError> {
        let method_error = |method: Method| {
            let motion = motion.to_owned();
            move |source: SimError| BenchError::Method {
                motion,
                seed,
                method: method.name(),
                source: Box::new(RowError::Sim(source)),
            }
        };
        let system_error = |method: Method| {
            let motion = motion.to_owned();
            move |source: SystemError| BenchError::Method {
                motion,
                seed,
                method: method.name(),
                source: Box::new(RowError::System(source)),
            }
        };
        let row_error = |method: Method| {
            let motion = motion.to_owned();
            move |source: RowError| BenchError::Method {
                motion,
                seed,
                method: method.name(),
                source: Box::new(source),
            }
        };
        let metric_error = |method: Method| {
            let motion = motion.to_owned();
            move |source: crate::EvalError| BenchError::Metric {
                motion,
                seed,
                method: method.name(),
                source: Box::new(source),
            }
        };
        let learning_start = Instant::now();
        let first = self.methods.first().copied().unwrap_or(Method::CgmrPlus);
        let fit = SharedFit::learn(demos, &self.fit, seed).map_err(method_error(first))?;
        // A row that fails to train (a baseline's optimiser, say) is recorded and skipped;
        // the C-GMR rows cannot fail here once the shared fit exists.
        let mut trained: Vec<TrainedMethod> = Vec::with_capacity(self.methods.len());
        let mut failures = Vec::new();
        for &method in &self.methods {
            match method.train(&fit, seed) {
                Ok(row) => trained.push(row),
                Err(error) if !method.guarantees_convergence() => failures.push(FailureRecord {
                    motion: motion.to_owned(),
                    seed,
                    method: method.name().to_owned(),
                    error: error.to_string(),
                }),
                Err(error) => return Err(row_error(method)(error)),
            }
        }
        let learning = learning_start.elapsed();

        let is_first_seed = seed == self.first_seed;
        let figure_method = [Method::Cgmr, Method::CgmrPlus]
            .into_iter()
            .find(|m| self.methods.contains(m));
        let starts = if is_first_seed {
            grid_starts(demos, self.grid)
        } else {
            Vec::new()
        };
        let grid_rollout = if starts.is_empty() {
            rollout.clone()
        } else {
            RolloutConfig::builder()
                .dt(self.dt)
                .tolerance(Tolerance::Absolute(
                    self.tolerance_fraction * data_diagonal(demos).max(f64::MIN_POSITIVE),
                ))
                .build()
                .map_err(|e| row_error(first)(e.into()))?
        };
        let m = demos[0].dim();
        let mut out = JobOutput {
            learning,
            failures,
            ..JobOutput::default()
        };
        for row in &trained {
            let method = row.method;
            let system = row.system.as_ref();
            let mut velocity_error =
                VelocityErrorAccumulator::new(m).map_err(metric_error(method))?;
            let mut figure_reproductions = Vec::new();
            for (index, demo) in demos.iter().enumerate() {
                let mut predicted = vec![0.0; demo.velocities().len()];
                system
                    .velocities_along(demo.positions(), &mut predicted)
                    .map_err(system_error(method))?;
                velocity_error
                    .add(demo.velocities(), &predicted)
                    .map_err(metric_error(method))?;
                let reproduction = system
                    .reproduce(demo.start(), rollout)
                    .map_err(system_error(method))?;
                let record = reproduction_metrics(
                    motion,
                    seed,
                    method,
                    index,
                    demo,
                    &reproduction,
                    system.target(),
                )
                .map_err(metric_error(method))?;
                out.reproductions.push(record);
                if self.keep_figures && is_first_seed && Some(method) == figure_method {
                    figure_reproductions.push(reproduction.trajectory);
                }
            }
            out.runs.push(RunRecord {
                motion: motion.to_owned(),
                seed,
                method: method.name().to_owned(),
                n_components: fit.report.n_components,
                velocity_error: velocity_error.finish().map_err(metric_error(method))?,
                training_time_s: row.training_time.as_secs_f64(),
            });
            if !starts.is_empty() {
                let grid_start = Instant::now();
                let check = check_convergence(system, &starts, &grid_rollout)
                    .map_err(system_error(method))?;
                let cost = grid_start.elapsed();
                out.convergence_time += cost;
                out.convergence.push(ConvergenceRecord {
                    motion: motion.to_owned(),
                    seed,
                    method: method.name().to_owned(),
                    grid_per_side: self.grid,
                    check,
                    cost_s: cost.as_secs_f64(),
                });
            }
            if let Some(model) = row
                .cgmr
                .as_ref()
                .filter(|_| !figure_reproductions.is_empty())
            {
                out.figure = Some(MotionFigure {
                    name: motion.to_owned(),
                    method,
                    demos: demos.to_vec(),
                    model: model.clone(),
                    reproductions: figure_reproductions,
                });
            }
        }
        Ok(out)
    }
}

/// The metrics of one reproduction against its full-resolution demonstration.
fn reproduction_metrics(
    motion: &str,
    seed: u64,
    method: Method,
    demo_index: usize,
    demo: &Demonstration,
    reproduction: &cgmr_core::Reproduction,
    target: &[f64],
) -> Result<ReproductionRecord, crate::EvalError> {
    let m = demo.dim();
    let trajectory = &reproduction.trajectory;
    // A diverged rollout ends on a non-finite sample: measure its finite part.
    let finite = trajectory
        .positions()
        .chunks_exact(m)
        .take_while(|p| p.iter().all(|v| v.is_finite()))
        .count()
        .max(1);
    let demo_view = Trajectory::new(demo.positions(), m)?;
    let repro_view = Trajectory::new(&trajectory.positions()[..finite * m], m)?;
    let alignment = dtw_path(demo_view, repro_view)?;
    Ok(ReproductionRecord {
        motion: motion.to_owned(),
        seed,
        method: method.name().to_owned(),
        demo: demo_index,
        area: alignment.area_between(demo_view, repro_view)?,
        sea: swept_error_area(demo_view, repro_view)?,
        dtwd: alignment.distance(),
        final_distance: final_distance(repro_view, target)?,
        duration: trajectory.times()[finite - 1],
        converged: trajectory.converged(),
        outcome: format!("{:?}", trajectory.outcome()),
        stalled: reproduction.stalled,
    })
}

#[derive(Default)]
struct JobOutput {
    failures: Vec<FailureRecord>,
    runs: Vec<RunRecord>,
    reproductions: Vec<ReproductionRecord>,
    convergence: Vec<ConvergenceRecord>,
    figure: Option<MotionFigure>,
    learning: Duration,
    convergence_time: Duration,
}

/// What a run returns: the serialisable report and, when asked for, what the figures need.
#[derive(Debug, Clone)]
pub struct BenchOutput {
    /// Every figure of the run, aggregated.
    pub report: BenchReport,
    /// Per motion, the first seed's C-GMR model and reproductions (empty unless
    /// [`BenchConfigBuilder::keep_figures`] was set).
    pub figures: Vec<MotionFigure>,
}

/// The data of one motion's panel in the figures (first seed).
#[derive(Debug, Clone)]
pub struct MotionFigure {
    /// The motion.
    pub name: String,
    /// The row drawn: C-GMR if it ran, else C-GMR+.
    pub method: Method,
    /// The demonstrations used.
    pub demos: Vec<Demonstration>,
    /// The row's model.
    pub model: CgmrModel,
    /// Its reproductions, one per demonstration.
    pub reproductions: Vec<cgmr_sim::Trajectory>,
}

impl BenchConfigBuilder {
    /// Motions by name (each one of `cgmr_data::lasa::MOTIONS`).
    pub fn motions<S: AsRef<str>>(mut self, names: &[S]) -> Self {
        self.motions = names.iter().map(|s| s.as_ref().to_owned()).collect();
        self
    }

    /// The method rows.
    pub fn methods(mut self, methods: &[Method]) -> Self {
        self.methods = methods.to_vec();
        self
    }

    /// Runs (seeds) per motion (>= 1).
    pub fn runs(mut self, runs: usize) -> Self {
        self.runs = runs;
        self
    }

    /// The first run's seed; run `i` uses `first_seed + i`.
    pub fn first_seed(mut self, seed: u64) -> Self {
        self.first_seed = seed;
        self
    }

    /// Demonstrations used per motion, the first ones of the file (>= 1).
    pub fn demos(mut self, demos: usize) -> Self {
        self.demos = demos;
        self
    }

    /// Training subsampling step (>= 1).
    pub fn subsample(mut self, step: usize) -> Self {
        self.subsample = step;
        self
    }

    /// Component counts searched by BIC.
    pub fn components(mut self, range: RangeInclusive<usize>) -> Self {
        self.components = range;
        self
    }

    /// C-GMR+ stall threshold, a fraction of the median demonstrated speed (> 0).
    pub fn stall_fraction(mut self, fraction: f64) -> Self {
        self.stall_fraction = fraction;
        self
    }

    /// The GMR row's time cap as a multiple of the longest demonstration (> 0).
    pub fn gmr_time_cap_factor(mut self, factor: f64) -> Self {
        self.gmr_time_cap_factor = factor;
        self
    }

    /// Rollout time step in seconds (> 0).
    pub fn dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    /// Arrival tolerance as a fraction of the start's distance to the target (> 0).
    pub fn tolerance_fraction(mut self, fraction: f64) -> Self {
        self.tolerance_fraction = fraction;
        self
    }

    /// Convergence grid points per side for the first seed (0 skips the check).
    pub fn grid(mut self, per_side: usize) -> Self {
        self.grid = per_side;
        self
    }

    /// Keep the first seed's models and reproductions for the figures.
    pub fn keep_figures(mut self, keep: bool) -> Self {
        self.keep_figures = keep;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`BenchError::NothingSelected`], [`BenchError::UnknownMotion`],
    /// [`BenchError::Duplicate`], [`BenchError::InvalidSetting`] for the first bad one.
    pub fn build(self) -> Result<BenchConfig, BenchError> {
        if self.motions.is_empty() {
            return Err(BenchError::NothingSelected { list: "motions" });
        }
        if self.methods.is_empty() {
            return Err(BenchError::NothingSelected { list: "methods" });
        }
        for (i, name) in self.motions.iter().enumerate() {
            if !lasa::MOTIONS.contains(&name.as_str()) {
                return Err(BenchError::UnknownMotion { name: name.clone() });
            }
            if self.motions[..i].contains(name) {
                return Err(BenchError::Duplicate {
                    name: name.clone(),
                    list: "motions",
                });
            }
        }
        for (i, method) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(method) {
                return Err(BenchError::Duplicate {
                    name: method.name().to_owned(),
                    list: "methods",
                });
            }
        }
        let at_least_one = |setting, value: usize| {
            if value == 0 {
                Err(BenchError::InvalidSetting {
                    setting,
                    value: 0.0,
                    expected: "1 or more",
                })
            } else {
                Ok(())
            }
        };
        at_least_one("runs", self.runs)?;
        at_least_one("demos", self.demos)?;
        at_least_one("subsample", self.subsample)?;
        at_least_one("components (lower end)", *self.components.start())?;
        if self.components.start() > self.components.end() {
            return Err(BenchError::InvalidSetting {
                setting: "components (upper end)",
                value: *self.components.end() as f64,
                expected: "at least the lower end",
            });
        }
        if self.first_seed.checked_add(self.runs as u64).is_none() {
            return Err(BenchError::InvalidSetting {
                setting: "first_seed",
                value: self.first_seed as f64,
                expected: "first_seed + runs to fit in u64",
            });
        }
        let positive = |setting, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(BenchError::InvalidSetting {
                    setting,
                    value,
                    expected: "a finite value > 0",
                })
            }
        };
        positive("stall_fraction", self.stall_fraction)?;
        positive("gmr_time_cap_factor", self.gmr_time_cap_factor)?;
        positive("dt", self.dt)?;
        positive("tolerance_fraction", self.tolerance_fraction)?;
        if self.grid > 1000 {
            return Err(BenchError::InvalidSetting {
                setting: "grid",
                value: self.grid as f64,
                expected: "at most 1000 points per side",
            });
        }
        Ok(BenchConfig {
            motions: self.motions,
            methods: self.methods,
            runs: self.runs,
            first_seed: self.first_seed,
            demos: self.demos,
            fit: FitSettings {
                components: self.components,
                subsample: self.subsample,
                stall_fraction: self.stall_fraction,
                gmr_time_cap_factor: self.gmr_time_cap_factor,
            },
            dt: self.dt,
            tolerance_fraction: self.tolerance_fraction,
            grid: self.grid,
            keep_figures: self.keep_figures,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_name_what_is_wrong() {
        let err = |b: BenchConfigBuilder| b.build().unwrap_err().to_string();
        assert!(err(BenchConfig::builder().motions(&["Angle", "Nope"])).contains("`Nope`"));
        assert!(err(BenchConfig::builder().motions(&["Angle", "Angle"])).contains("twice"));
        assert!(err(BenchConfig::builder().motions::<&str>(&[])).contains("no motions"));
        assert!(err(BenchConfig::builder().methods(&[])).contains("no methods"));
        assert!(err(BenchConfig::builder().methods(&[Method::Gmr, Method::Gmr])).contains("`GMR`"));
        assert!(err(BenchConfig::builder().runs(0)).contains("`runs`"));
        assert!(err(BenchConfig::builder().demos(0)).contains("`demos`"));
        assert!(err(BenchConfig::builder().dt(f64::NAN)).contains("`dt`"));
        assert!(err(BenchConfig::builder().dt(0.0)).contains("`dt`"));
        assert!(err(BenchConfig::builder().tolerance_fraction(-1.0)).contains("tolerance"));
        assert!(
            err(BenchConfig::builder().components(RangeInclusive::new(3, 2)))
                .contains("components")
        );
        assert!(err(BenchConfig::builder().first_seed(u64::MAX)).contains("first_seed"));
    }

    #[test]
    fn defaults_are_the_protocols() {
        let config = BenchConfig::builder().build().unwrap();
        assert_eq!(config.motions().len(), 26);
        assert_eq!(config.methods(), &Method::AVAILABLE);
        assert_eq!(config.job_count(), 260);
        assert_eq!(
            config.seeds().collect::<Vec<_>>(),
            (0..10).collect::<Vec<_>>()
        );
        let s = config.settings_record();
        assert_eq!(
            (s.demos, s.subsample, s.components, s.dt),
            (3, 10, [1, 15], 0.002)
        );
    }

    fn synthetic_motion(name: &str, demos: usize) -> LasaMotion {
        let demos = (0..demos)
            .map(|i| {
                let times: Vec<f64> = (0..120).map(|j| j as f64 * 0.025).collect();
                let positions = times
                    .iter()
                    .flat_map(|t| {
                        let s = (-1.3 * t).exp();
                        [-30.0 * s + i as f64, 15.0 * s * (1.1 * t).sin() + 8.0 * s]
                    })
                    .collect();
                Demonstration::from_positions(times, positions, 2)
            })
            .collect::<Result<_, _>>()
            .unwrap();
        LasaMotion {
            name: name.to_owned(),
            dt: 0.025,
            demos,
        }
    }

    #[test]
    fn missing_or_short_motions_fail_before_any_work() {
        let config = BenchConfig::builder()
            .motions(&["Angle", "Sshape"])
            .build()
            .unwrap();
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let tick = || {
            calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let err = config
            .run(&[synthetic_motion("Angle", 3)], &tick)
            .unwrap_err();
        assert!(err.to_string().contains("`Sshape`"), "{err}");
        let err = config
            .run(
                &[synthetic_motion("Angle", 3), synthetic_motion("Sshape", 2)],
                &tick,
            )
            .unwrap_err();
        assert!(matches!(
            err,
            BenchError::TooFewDemonstrations {
                available: 2,
                requested: 3,
                ..
            }
        ));
        assert_eq!(calls.load(std::sync::atomic::Ordering::Relaxed), 0);
    }

    #[test]
    fn a_synthetic_run_is_complete_and_deterministic_across_thread_counts() {
        let config = BenchConfig::builder()
            .motions(&["Angle"])
            .runs(2)
            .components(1..=3)
            .subsample(3)
            .grid(3)
            .keep_figures(true)
            .build()
            .unwrap();
        let data = [synthetic_motion("Angle", 3)];
        let run_on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| config.run(&data, &|| {}).unwrap())
        };
        let one = run_on(1);
        let two = run_on(2);
        assert_eq!(one.report.without_timings(), two.report.without_timings());
        let report = &one.report;
        let methods = Method::AVAILABLE.len();
        assert_eq!(report.runs.len(), 2 * methods);
        assert_eq!(report.reproductions.len(), 2 * methods * 3);
        assert_eq!(report.convergence.len(), methods);
        assert!(
            report
                .convergence
                .iter()
                .all(|c| c.check.starts == 9 && c.seed == 0)
        );
        for r in report
            .reproductions
            .iter()
            .filter(|r| r.method.starts_with("C-GMR"))
        {
            assert!(r.converged, "{r:?}");
        }
        assert_eq!(one.figures.len(), 1);
        assert_eq!(one.figures[0].method, Method::Cgmr);
        assert_eq!(one.figures[0].reproductions.len(), 3);
        assert_eq!(report.methods.len(), methods);
    }
}
