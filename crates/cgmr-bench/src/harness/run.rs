//! A benchmark run: the parallel (motion x seed) jobs, each training every row from one
//! shared fit, reproducing every demonstration, measuring and checking convergence.

use std::time::{Duration, Instant};

use cgmr_core::{RolloutConfig, SystemError, Tolerance, Trajectory};
use cgmr_data::Demonstration;
use cgmr_data::lasa::LasaMotion;
use cgmr_eval::{
    EvalError, ReproductionMetrics, VelocityErrorAccumulator, check_convergence, data_diagonal,
    grid_size, grid_starts,
};
use cgmr_sim::SimError;
use rayon::prelude::*;

use super::{BenchConfig, BenchOutput, MotionFigure};
use crate::methods::{Method, SharedFit, TrainedMethod};
use crate::report::{
    BenchReport, ConvergenceRecord, FailureRecord, Records, ReproductionRecord, RunRecord,
    TimingRecord,
};
use crate::{BenchError, RowError};

impl BenchConfig {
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
        for (_, demos) in &motions {
            let dim = demos.first().map_or(0, Demonstration::dim);
            if self.grid > 0 && grid_size(self.grid, dim).is_none() {
                return Err(BenchError::InvalidSetting {
                    setting: "grid",
                    value: self.grid as f64,
                    expected: "at most 10^6 starts (grid points per side ^ dimension)",
                });
            }
        }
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
            figures.extend(job.figures);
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
            move |source: EvalError| BenchError::Metric {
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
        // The figures draw the paper's row and the project's, beside each other.
        let figure_methods = [Method::Cgmr, Method::CgmrPlus];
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
        let mut measured = MeasuredReproductions::default();
        let mut out = JobOutput {
            learning,
            failures,
            ..JobOutput::default()
        };
        for row in &trained {
            let method = row.method;
            // Everything one row measures, kept only if all of it succeeds: a baseline whose
            // reproduction defeats a metric (a DTW area that overflows on a diverged
            // rollout, say) is recorded as a failure like one that fails to train, and the
            // run goes on; a C-GMR row that fails aborts it.
            let mut row_out = JobOutput::default();
            let mut measure = |row_out: &mut JobOutput| -> Result<(), BenchError> {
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
                    let metrics = measured
                        .measure(index, demo, &reproduction.trajectory, system.target())
                        .map_err(metric_error(method))?;
                    let record =
                        reproduction_record(motion, seed, method, index, &reproduction, metrics);
                    row_out.reproductions.push(record);
                    if self.keep_figures && is_first_seed && figure_methods.contains(&method) {
                        figure_reproductions.push(reproduction.trajectory);
                    }
                }
                row_out.runs.push(RunRecord {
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
                    row_out.convergence_time += cost;
                    row_out.convergence.push(ConvergenceRecord {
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
                    row_out.figures.push(MotionFigure {
                        name: motion.to_owned(),
                        method,
                        demos: demos.to_vec(),
                        model: model.clone(),
                        reproductions: figure_reproductions,
                    });
                }
                Ok(())
            };
            match measure(&mut row_out) {
                Ok(()) => out.absorb(row_out),
                Err(error) if !method.guarantees_convergence() => {
                    out.failures.push(FailureRecord {
                        motion: motion.to_owned(),
                        seed,
                        method: method.name().to_owned(),
                        error: error.to_string(),
                    })
                }
                Err(error) => return Err(error),
            }
        }
        Ok(out)
    }
}

/// The metrics of the reproductions of one job, kept to be reused: where SEDS-II's
/// correction never acts, its rows reproduce the GMR's trajectory bit for bit (about 460 of
/// the 5460 reproductions of the default run), and the DTW behind the metrics is the costliest
/// part of measuring one.
#[derive(Default)]
struct MeasuredReproductions {
    done: Vec<Measured>,
}

/// One measured reproduction: what decides its metrics, and them.
struct Measured {
    demo: usize,
    target: Vec<f64>,
    trajectory: Trajectory,
    metrics: ReproductionMetrics,
}

impl MeasuredReproductions {
    /// [`ReproductionMetrics::measure`] of `trajectory` against demonstration `index`, or
    /// the metrics of an earlier, bit-identical one against the same demonstration and
    /// target.
    fn measure(
        &mut self,
        index: usize,
        demo: &Demonstration,
        trajectory: &Trajectory,
        target: &[f64],
    ) -> Result<ReproductionMetrics, EvalError> {
        let earlier = self.done.iter().find(|m| {
            m.demo == index
                && same_bits(&m.target, target)
                && same_trajectory(&m.trajectory, trajectory)
        });
        if let Some(earlier) = earlier {
            return Ok(earlier.metrics);
        }
        let metrics = ReproductionMetrics::measure(demo, trajectory, target)?;
        self.done.push(Measured {
            demo: index,
            target: target.to_vec(),
            trajectory: trajectory.clone(),
            metrics,
        });
        Ok(metrics)
    }
}

/// Whether two trajectories hold the same samples, bit for bit, and end the same way.
fn same_trajectory(a: &Trajectory, b: &Trajectory) -> bool {
    a.dim() == b.dim()
        && a.outcome() == b.outcome()
        && same_bits(a.positions(), b.positions())
        && same_bits(a.times(), b.times())
}

/// Compared from the end: rollouts from the same start share their first samples for
/// longer than their last ones.
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .rev()
            .zip(b.iter().rev())
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The record of one reproduction and its metrics against its full-resolution
/// demonstration.
fn reproduction_record(
    motion: &str,
    seed: u64,
    method: Method,
    demo_index: usize,
    reproduction: &cgmr_core::Reproduction,
    metrics: ReproductionMetrics,
) -> ReproductionRecord {
    let trajectory = &reproduction.trajectory;
    ReproductionRecord {
        motion: motion.to_owned(),
        seed,
        method: method.name().to_owned(),
        demo: demo_index,
        area: metrics.area,
        sea: metrics.sea,
        dtwd: metrics.dtwd,
        dtwd_per_pair: metrics.dtwd_per_pair,
        final_distance: metrics.final_distance,
        duration: metrics.duration,
        converged: trajectory.converged(),
        outcome: format!("{:?}", trajectory.outcome()),
        stalled: reproduction.stalled,
    }
}

impl JobOutput {
    /// Appends what one row measured.
    fn absorb(&mut self, row: JobOutput) {
        self.failures.extend(row.failures);
        self.runs.extend(row.runs);
        self.reproductions.extend(row.reproductions);
        self.convergence.extend(row.convergence);
        self.convergence_time += row.convergence_time;
        self.figures.extend(row.figures);
    }
}

#[derive(Default)]
struct JobOutput {
    failures: Vec<FailureRecord>,
    runs: Vec<RunRecord>,
    reproductions: Vec<ReproductionRecord>,
    convergence: Vec<ConvergenceRecord>,
    figures: Vec<MotionFigure>,
    learning: Duration,
    convergence_time: Duration,
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_data::synthetic::{Shape, SyntheticConfig};

    fn synthetic_motion(name: &str, demos: usize) -> LasaMotion {
        let demos = SyntheticConfig::builder()
            .shape(Shape::SCurve)
            .demos(demos)
            .samples(120)
            .dt(0.025)
            .scale(30.0)
            .build()
            .unwrap()
            .generate()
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
    fn reused_metrics_are_those_of_a_bit_identical_trajectory() {
        let demo = &synthetic_motion("Angle", 1).demos[0];
        let rollout = |last: f64| {
            let mut t = Trajectory::new(2, 0.1);
            for (k, p) in demo.positions().chunks_exact(2).enumerate() {
                t.push(k as f64 * 0.025, p);
            }
            t.push(10.0, &[last, 0.0]);
            t.finish(cgmr_core::Outcome::TimeCap);
            t
        };
        let target = [0.0, 0.0];
        let mut measured = MeasuredReproductions::default();
        let first = measured.measure(0, demo, &rollout(1.0), &target).unwrap();
        assert_eq!(
            measured.measure(0, demo, &rollout(1.0), &target).unwrap(),
            first
        );
        assert_eq!(measured.done.len(), 1);
        // A zero of the other sign, another demonstration or target: measured anew.
        let (zero, negative_zero) = (rollout(0.0), rollout(-0.0));
        assert!(!same_trajectory(&zero, &negative_zero));
        measured.measure(0, demo, &zero, &target).unwrap();
        measured.measure(0, demo, &negative_zero, &target).unwrap();
        measured.measure(1, demo, &zero, &target).unwrap();
        measured.measure(1, demo, &zero, &[1.0, 0.0]).unwrap();
        assert_eq!(measured.done.len(), 5);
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
        // C-GMR and C-GMR+ are drawn, in row order.
        assert_eq!(one.figures.len(), 2);
        assert_eq!(one.figures[0].method, Method::Cgmr);
        assert_eq!(one.figures[1].method, Method::CgmrPlus);
        assert!(one.figures.iter().all(|f| f.reproductions.len() == 3));
        assert_eq!(report.methods.len(), methods);
    }
}
