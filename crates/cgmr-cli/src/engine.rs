//! The command line's only contact with the library: thin adapters from command-line
//! settings to library calls, so that an API change touches this file alone.

use std::path::Path;

use cgmr::eval::{ReproductionMetrics, data_diagonal, grid_starts};
use cgmr::prelude::*;
use serde::Serialize;

use crate::args::{CriterionArg, IntegratorArg, MeasureArg, RolloutOptions};
use crate::error::CliError;

/// Reads demonstrations from a CSV file.
pub fn read_demos(path: &Path) -> Result<Vec<NamedDemonstration>, CliError> {
    read_csv(path).map_err(|e| CliError::Read {
        what: "demonstrations",
        // Every error of `read_csv` names the file.
        path: None,
        source: Box::new(e.into()),
    })
}

/// The demonstrations without their ids.
pub fn unnamed(demos: &[NamedDemonstration]) -> Vec<Demonstration> {
    demos.iter().map(|d| d.demonstration.clone()).collect()
}

/// Loads a model file.
pub fn load_model(path: &Path) -> Result<CgmrModel, CliError> {
    CgmrModel::load(path).map_err(|e| {
        let source = cgmr::Error::from(e);
        // An I/O error names the file; a decoding error does not.
        let names_file = matches!(source, cgmr::Error::Gmm(cgmr::gmm::GmmError::Io { .. }));
        CliError::Read {
            what: "model",
            path: (!names_file).then(|| path.to_path_buf()),
            source: Box::new(source),
        }
    })
}

/// The learning settings the command line offers; `None` keeps the library's default.
#[derive(Debug, Clone, Default)]
pub struct LearnSettings {
    /// Component counts to try.
    pub components: Option<std::ops::RangeInclusive<usize>>,
    /// Model-selection criterion.
    pub criterion: Option<CriterionArg>,
    /// The target.
    pub target: Option<Vec<f64>>,
    /// The gains' measure.
    pub measure: Option<MeasureArg>,
    /// The gains' rate.
    pub rate: Option<f64>,
    /// `gamma`.
    pub gamma: Option<f64>,
    /// EM seed.
    pub seed: Option<u64>,
    /// Subsampling step.
    pub subsample: Option<usize>,
    /// Stall fraction.
    pub stall: Option<f64>,
    /// The C-GMR+ activation (`CgmrConfigBuilder::plus`).
    pub plus: bool,
}

/// The library's learning configuration for `settings`.
pub fn learn_config(settings: &LearnSettings) -> Result<CgmrConfig, cgmr::Error> {
    let mut builder = CgmrConfig::builder();
    if settings.plus {
        builder = builder.plus();
    }
    if let Some(range) = &settings.components {
        builder = builder.components(range.clone());
    }
    builder = builder.criterion(criterion(settings.criterion));
    if let Some(target) = &settings.target {
        builder = builder.target(Some(target.clone()));
    }
    // Without `--rate` the rate is derived from the demonstrations' time scale.
    if let Some(rate) = settings.rate {
        builder = builder.rate(rate);
    }
    if let Some(measure) = settings.measure {
        builder = builder.measure(match measure {
            MeasureArg::L1 => Measure::L1,
            MeasureArg::Linf => Measure::LInf,
            MeasureArg::L2 => Measure::L2,
        });
    }
    if let Some(gamma) = settings.gamma {
        builder = builder.gamma(gamma);
    }
    if let Some(seed) = settings.seed {
        builder = builder.seed(seed);
    }
    if let Some(step) = settings.subsample {
        builder = builder.subsample(step);
    }
    // C-GMR+ keeps its own threshold unless `--stall` gives one.
    if settings.stall.is_some() || !settings.plus {
        builder = builder.stall_detection(settings.stall);
    }
    Ok(builder.build()?)
}

/// The criterion (BIC unless asked otherwise).
pub fn criterion(arg: Option<CriterionArg>) -> Criterion {
    match arg {
        Some(CriterionArg::Aic) => Criterion::Aic,
        Some(CriterionArg::Bic) | None => Criterion::Bic,
    }
}

/// Learns a model, calling `on_component` after each `K` of the sweep.
pub fn learn(
    config: &CgmrConfig,
    demos: &[Demonstration],
    on_component: &mut dyn FnMut(&ComponentScore),
) -> Result<(CgmrModel, LearnReport), cgmr::Error> {
    Ok(config.learn_with_progress(demos, on_component)?)
}

/// The library's rollout configuration for the command line's options: the model's own
/// defaults (the step from its demonstrations' sampling) where an option is not given.
pub fn rollout_config(
    options: &RolloutOptions,
    model: &CgmrModel,
) -> Result<RolloutConfig, cgmr::Error> {
    let mut builder = model
        .rollout_config()
        .to_builder()
        .integrator(match options.integrator {
            IntegratorArg::Euler => Integrator::Euler,
            IntegratorArg::Rk4 => Integrator::Rk4,
        });
    if let Some(dt) = options.dt {
        builder = builder.dt(dt);
    }
    if let Some(cap) = options.max_time {
        builder = builder.max_time(cap);
    }
    Ok(builder.build()?)
}

/// A rollout as the command line reports it.
#[derive(Debug, Clone)]
pub struct RolloutRecord {
    /// Times, positions and outcome.
    pub trajectory: Trajectory,
    /// `omega` per sample.
    pub omegas: Vec<f64>,
    /// Region per sample.
    pub regions: Vec<Region>,
}

/// Rolls `model` out from `start`.
pub fn rollout(
    model: &CgmrModel,
    start: &[f64],
    config: &RolloutConfig,
) -> Result<RolloutRecord, cgmr::Error> {
    // `CgmrModel::rollout` drives a `Controller`, which records `omega` and the region of
    // every sample.
    let rollout = model.rollout(start, config)?;
    Ok(RolloutRecord {
        trajectory: rollout.trajectory,
        omegas: rollout.omegas,
        regions: rollout.regions,
    })
}

/// The short name of a region, as the CSV and the reports write it.
pub fn region_name(region: Region) -> &'static str {
    match region {
        Region::Demonstration => "D_r",
        Region::TargetBall => "B_r",
        Region::Contraction => "C_r",
    }
}

/// The metrics of one demonstration's reproduction.
#[derive(Debug, Clone, Serialize)]
pub struct DemoMetrics {
    /// The demonstration's id.
    pub demo: String,
    /// Area between demonstration and reproduction after DTW.
    pub area: f64,
    /// DTW distance.
    pub dtwd: f64,
    /// Swept error area.
    pub sea: f64,
    /// Velocity error along the demonstration.
    pub velocity_error: f64,
    /// Whether the reproduction reached the target.
    pub converged: bool,
    /// How long the reproduction ran.
    pub duration: f64,
}

/// The result of `cgmr eval`.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// Per demonstration.
    pub demos: Vec<DemoMetrics>,
    /// V_e over all demonstrations together.
    pub velocity_error: f64,
    /// The grid check, if one was run.
    pub grid: Option<GridCheck>,
}

/// Convergence from a grid of starts.
#[derive(Debug, Clone, Serialize)]
pub struct GridCheck {
    /// Starts per side.
    pub per_side: usize,
    /// Number of starts.
    pub starts: usize,
    /// How many reached the target.
    pub converged: usize,
    /// The arrival tolerance (absolute).
    pub tolerance: f64,
    /// Where the others stopped: `(start, end)`.
    pub failures: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Fraction of the data's bounding-box diagonal within which a grid rollout has arrived
/// (the benchmark protocol's).
const GRID_TOLERANCE_FRACTION: f64 = cgmr::eval::DEFAULT_TOLERANCE_FRACTION;

/// Evaluates `model` against `demos`: one reproduction from each start, and `per_side^m`
/// grid starts over 3x the data's box (none for 0).
///
pub fn evaluate(
    model: &CgmrModel,
    demos: &[NamedDemonstration],
    config: &RolloutConfig,
    per_side: usize,
) -> Result<Evaluation, cgmr::Error> {
    let m = model.dim();
    let mut all = VelocityErrorAccumulator::new(m)?;
    let mut rows = Vec::with_capacity(demos.len());
    for named in demos {
        let demo = &named.demonstration;
        let mut predicted = vec![0.0; demo.velocities().len()];
        model.velocities_along(demo.positions(), &mut predicted)?;
        all.add(demo.velocities(), &predicted)?;
        let trajectory = model.reproduce(demo.start(), config)?.trajectory;
        let metrics = ReproductionMetrics::measure(demo, &trajectory, model.target())?;
        rows.push(DemoMetrics {
            demo: named.id.clone(),
            area: metrics.area,
            dtwd: metrics.dtwd,
            sea: metrics.sea,
            velocity_error: velocity_error(m, demo.velocities(), &predicted)?,
            converged: trajectory.converged(),
            duration: metrics.duration,
        });
    }
    let grid = if per_side == 0 {
        None
    } else {
        let plain = unnamed(demos);
        let starts = grid_starts(&plain, per_side);
        let tolerance = GRID_TOLERANCE_FRACTION * data_diagonal(&plain).max(f64::MIN_POSITIVE);
        let grid_config = config
            .to_builder()
            .tolerance(Tolerance::Absolute(tolerance))
            .build()?;
        let check = cgmr::eval::check_convergence(model, &starts, &grid_config)?;
        Some(GridCheck {
            per_side,
            starts: check.starts,
            converged: check.converged,
            tolerance,
            failures: check.stops.into_iter().map(|s| (s.start, s.end)).collect(),
        })
    };
    Ok(Evaluation {
        demos: rows,
        velocity_error: all.finish()?,
        grid,
    })
}

/// The largest number of grid starts `eval` runs.
pub const MAX_GRID_STARTS: usize = 100_000;

/// The default grid: the most starts per side, up to 10, with at most 128 starts in all
/// (10 in 2-D, 5 in 3-D, 2 up to 7-D); 0 (no grid) when even 2 per side would exceed it.
pub fn default_grid(dim: usize) -> usize {
    (2..=10usize)
        .rev()
        .find(|n| starts(*n, dim).is_some_and(|s| s <= 128))
        .unwrap_or(0)
}

/// `per_side^dim`, if it fits.
pub fn starts(per_side: usize, dim: usize) -> Option<usize> {
    u32::try_from(dim)
        .ok()
        .and_then(|d| per_side.checked_pow(d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_grids() {
        assert_eq!(default_grid(1), 10);
        assert_eq!(default_grid(2), 10);
        assert_eq!(default_grid(3), 5);
        assert_eq!(default_grid(4), 3);
        assert_eq!(default_grid(7), 2);
        assert_eq!(default_grid(8), 0);
        assert_eq!(starts(10, 100), None);
    }

    #[test]
    fn plus_sets_the_c_gmr_plus_activation_and_stall_overrides_its_threshold() {
        let plus = LearnSettings {
            plus: true,
            ..LearnSettings::default()
        };
        let config = learn_config(&plus).unwrap();
        assert_eq!(config.ball_fraction(), 0.0);
        assert_eq!(config.alpha(), cgmr::sim::PLUS_ALPHA);
        assert_eq!(
            config.stall_fraction(),
            Some(cgmr::sim::PLUS_STALL_FRACTION)
        );
        let custom = learn_config(&LearnSettings {
            stall: Some(0.2),
            ..plus
        })
        .unwrap();
        assert_eq!(custom.stall_fraction(), Some(0.2));
        let paper = learn_config(&LearnSettings::default()).unwrap();
        assert_eq!(paper.ball_fraction(), 0.15);
        assert_eq!(paper.stall_fraction(), None);
    }
}
