//! Learning a C-GMR model from demonstrations in one call.

use std::ops::RangeInclusive;
use std::time::{Duration, Instant};

use cgmr_contraction::GainConfig;
use cgmr_data::Demonstration;
use cgmr_gmm::{ComponentScore, Criterion, EmConfig, Init, select_components};
use cgmr_region::DemonstrationArea;

use crate::SimError;
use crate::model::{Activation, CgmrModel};
use cgmr_core::{CoreError, check_positive as positive};

/// Default contraction rate (1/s) the gains guarantee: `mu(A^k + U^k) <= -1`.
///
/// Minimal gains leave every line of `A^k` that already contracts at this rate untouched, so
/// the rate only matters where the GMR does not contract by itself: there, and inside `B_r`,
/// distances to the target shrink at least by `e^-1` per second. LASA motions last 2-5 s
/// with `A^k` eigenvalues of a few 1/s near the target, so 1/s keeps the controller's
/// correction mild while converging well within `t_max`.
pub const DEFAULT_RATE: f64 = 1.0;

/// Default `gamma` (1/s) of the activation law (7): `omega` follows `c(x)` within
/// `5 / gamma = 0.5` s, a tenth of a typical LASA demonstration.
pub const DEFAULT_GAMMA: f64 = 10.0;

/// Settings of [`CgmrConfig::learn`]. Build with [`CgmrConfig::builder`]; validated once
/// by [`CgmrConfigBuilder::build`].
#[derive(Clone, Debug, PartialEq)]
pub struct CgmrConfig {
    components: RangeInclusive<usize>,
    criterion: Criterion,
    em: EmConfig,
    time_based_init: bool,
    subsample: usize,
    alpha: f64,
    ball_fraction: f64,
    t_max_factor: f64,
    gain: GainConfig,
    gamma: f64,
    stall_fraction: Option<f64>,
    target: Option<Vec<f64>>,
}

/// Builder of [`CgmrConfig`]. Defaults (the paper's where it gives them):
/// BIC over `K = 1..=15`; EM with scikit-learn's settings (tol `1e-3`, reg_covar `1e-6`,
/// max_iter 100, k-means initialisation, one restart, seed 0); every sample used;
/// `alpha = 0.1`; `B_r` radius 15% of the start-target distance; `t_max` twice the longest
/// demonstration; `mu_1` minimal gains with rate [`DEFAULT_RATE`]; `gamma =`
/// [`DEFAULT_GAMMA`]; no stall handling (the paper's rule); target the mean of the
/// demonstrations' last points.
#[derive(Clone, Debug)]
pub struct CgmrConfigBuilder {
    components: RangeInclusive<usize>,
    criterion: Criterion,
    em: Option<EmConfig>,
    time_based_init: bool,
    subsample: usize,
    alpha: f64,
    ball_fraction: f64,
    t_max_factor: f64,
    gain: Option<GainConfig>,
    gamma: f64,
    stall_fraction: Option<f64>,
    target: Option<Vec<f64>>,
}

impl CgmrConfig {
    /// Starts from the defaults.
    pub fn builder() -> CgmrConfigBuilder {
        CgmrConfigBuilder {
            components: 1..=15,
            criterion: Criterion::Bic,
            em: None,
            time_based_init: false,
            subsample: 1,
            alpha: 0.1,
            ball_fraction: 0.15,
            t_max_factor: 2.0,
            gain: None,
            gamma: DEFAULT_GAMMA,
            stall_fraction: None,
            target: None,
        }
    }

    /// The component counts searched.
    pub fn components(&self) -> &RangeInclusive<usize> {
        &self.components
    }

    /// The gain settings.
    pub fn gain(&self) -> &GainConfig {
        &self.gain
    }

    /// Learns a model from demonstrations: subsample, fit mixtures over the component range
    /// and keep the best by the criterion, condition on position, build the demonstration
    /// area, compute the gains.
    ///
    /// # Errors
    /// [`SimError::NoDemonstrations`], [`SimError::DemonstrationDimension`],
    /// [`SimError::Data`] (subsampling), [`SimError::Gmm`] (too few samples for the largest
    /// `K`, a fit that fails), [`SimError::Region`], [`SimError::Contraction`],
    /// [`CoreError::DimensionMismatch`] for a target of the wrong dimension.
    pub fn learn(&self, demos: &[Demonstration]) -> Result<(CgmrModel, LearnReport), SimError> {
        let start = Instant::now();
        let first = demos.first().ok_or(SimError::NoDemonstrations)?;
        let m = first.dim();
        if let Some((index, d)) = demos.iter().enumerate().find(|(_, d)| d.dim() != m) {
            return Err(SimError::DemonstrationDimension {
                index,
                actual: d.dim(),
                expected: m,
            });
        }
        let training = demos
            .iter()
            .map(|d| d.subsample(self.subsample))
            .collect::<Result<Vec<_>, _>>()?;
        let n: usize = training.iter().map(Demonstration::len).sum();
        let mut data = Vec::with_capacity(n * 2 * m);
        let mut positions = Vec::with_capacity(n * m);
        let mut speeds = Vec::with_capacity(n);
        for demo in &training {
            for i in 0..demo.len() {
                data.extend_from_slice(demo.position(i));
                data.extend_from_slice(demo.velocity(i));
                positions.extend_from_slice(demo.position(i));
                speeds.push(demo.velocity(i).iter().map(|v| v * v).sum::<f64>().sqrt());
            }
        }
        let em = if self.time_based_init {
            let lengths = training.iter().map(Demonstration::len).collect();
            self.em
                .to_builder()
                .init(Init::TimeSegments { lengths })
                .build()?
        } else {
            self.em.clone()
        };

        let selection_start = Instant::now();
        let selection =
            select_components(self.components.clone(), &em, 2 * m, &data, self.criterion)?;
        let selection_time = selection_start.elapsed();

        let regression_start = Instant::now();
        let gmr = selection.best_model.regression(m)?;
        let regression_time = regression_start.elapsed();

        let area_start = Instant::now();
        let area = DemonstrationArea::from_training(&gmr, &positions, self.alpha)?;
        let area_time = area_start.elapsed();

        let target = match &self.target {
            Some(t) => t.clone(),
            None => {
                let mut t = vec![0.0; m];
                for demo in demos {
                    for (ti, e) in t.iter_mut().zip(demo.end()) {
                        *ti += e / demos.len() as f64;
                    }
                }
                t
            }
        };
        let longest = demos
            .iter()
            .map(Demonstration::duration)
            .fold(0.0, f64::max);
        let stall_speed = self.stall_fraction.map(|f| f * median(&mut speeds));
        let activation = Activation {
            gamma: self.gamma,
            t_max: self.t_max_factor * longest,
            ball_fraction: self.ball_fraction,
            stall_speed: stall_speed.filter(|s| *s > 0.0),
        };

        let gains_start = Instant::now();
        let model = CgmrModel::new(gmr, &self.gain, area, target, activation)?;
        let gains_time = gains_start.elapsed();

        let report = LearnReport {
            n_components: selection.best_n_components,
            scores: selection.scores,
            n_samples: n,
            certified_rate: model.certified_rate(),
            timings: StageTimings {
                selection: selection_time,
                regression: regression_time,
                area: area_time,
                gains: gains_time,
                total: start.elapsed(),
            },
        };
        Ok((model, report))
    }
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let mid = values.len() / 2;
    if values.len() % 2 == 1 {
        values[mid]
    } else {
        0.5 * (values[mid - 1] + values[mid])
    }
}

impl CgmrConfigBuilder {
    /// Component counts to search (by the criterion).
    pub fn components(mut self, range: RangeInclusive<usize>) -> Self {
        self.components = range;
        self
    }

    /// Model-selection criterion (BIC by default).
    pub fn criterion(mut self, criterion: Criterion) -> Self {
        self.criterion = criterion;
        self
    }

    /// EM settings (their component count is ignored; the range decides).
    pub fn em(mut self, em: EmConfig) -> Self {
        self.em = Some(em);
        self
    }

    /// Use the deterministic time-based initialisation (each demonstration cut into `K`
    /// equal segments, as SEDS does) instead of k-means.
    pub fn time_based_init(mut self, on: bool) -> Self {
        self.time_based_init = on;
        self
    }

    /// Keep every `step`-th sample of each demonstration for training (>= 1).
    pub fn subsample(mut self, step: usize) -> Self {
        self.subsample = step;
        self
    }

    /// `alpha` of the demonstration area, in `(0, 1]`.
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }

    /// Radius of `B_r` as a fraction of the start-target distance (>= 0).
    pub fn ball_fraction(mut self, fraction: f64) -> Self {
        self.ball_fraction = fraction;
        self
    }

    /// `t_max` as a multiple of the longest demonstration's duration (> 0).
    pub fn t_max_factor(mut self, factor: f64) -> Self {
        self.t_max_factor = factor;
        self
    }

    /// Gain settings (measure, rule, rate).
    pub fn gain(mut self, gain: GainConfig) -> Self {
        self.gain = Some(gain);
        self
    }

    /// `gamma` of the activation law (> 0).
    pub fn gamma(mut self, gamma: f64) -> Self {
        self.gamma = gamma;
        self
    }

    /// Stall handling (errata E7): switch the controller on when the speed inside `D_r`
    /// falls below `fraction` times the median demonstrated speed. `None` waits for `t_max`.
    pub fn stall_detection(mut self, fraction: Option<f64>) -> Self {
        self.stall_fraction = fraction;
        self
    }

    /// The target `x*` (default: mean of the demonstrations' last points).
    pub fn target(mut self, target: Option<Vec<f64>>) -> Self {
        self.target = target;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first bad setting; [`SimError::Gmm`] for an
    /// empty component range; [`SimError::Contraction`] for a bad default gain.
    pub fn build(self) -> Result<CgmrConfig, SimError> {
        let gain = match self.gain {
            Some(gain) => gain,
            None => GainConfig::builder(DEFAULT_RATE).build()?,
        };
        let em = match self.em {
            Some(em) => em,
            None => EmConfig::builder(1).build()?,
        };
        let c = CgmrConfig {
            components: self.components,
            criterion: self.criterion,
            em,
            time_based_init: self.time_based_init,
            subsample: self.subsample,
            alpha: self.alpha,
            ball_fraction: self.ball_fraction,
            t_max_factor: self.t_max_factor,
            gain,
            gamma: self.gamma,
            stall_fraction: self.stall_fraction,
            target: self.target,
        };
        let (lo, hi) = (*c.components.start(), *c.components.end());
        if lo == 0 || lo > hi {
            return Err(CoreError::InvalidParameter {
                parameter: "components",
                value: lo as f64,
                expected: "a non-empty range starting at 1 or more",
            }
            .into());
        }
        if c.subsample == 0 {
            return Err(CoreError::InvalidParameter {
                parameter: "subsample",
                value: 0.0,
                expected: "a step of 1 or more",
            }
            .into());
        }
        if !(c.alpha > 0.0 && c.alpha <= 1.0) {
            return Err(CoreError::InvalidParameter {
                parameter: "alpha",
                value: c.alpha,
                expected: "a value in (0, 1]",
            }
            .into());
        }
        if !(c.ball_fraction >= 0.0 && c.ball_fraction.is_finite()) {
            return Err(CoreError::InvalidParameter {
                parameter: "ball_fraction",
                value: c.ball_fraction,
                expected: "a finite value >= 0",
            }
            .into());
        }
        positive("t_max_factor", c.t_max_factor)?;
        positive("gamma", c.gamma)?;
        if let Some(f) = c.stall_fraction {
            positive("stall_fraction", f)?;
        }
        if let Some(t) = &c.target
            && let Some(index) = t.iter().position(|v| !v.is_finite())
        {
            return Err(CoreError::NonFinite {
                what: "target",
                index,
            }
            .into());
        }
        Ok(c)
    }
}

/// What learning did and how long each stage took.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct LearnReport {
    /// The chosen number of components.
    pub n_components: usize,
    /// Scores of every `K` tried.
    pub scores: Vec<ComponentScore>,
    /// Training samples after subsampling.
    pub n_samples: usize,
    /// The certified contraction rate of the gains (1/s).
    pub certified_rate: f64,
    /// Wall-clock time of each stage.
    pub timings: StageTimings,
}

/// Wall-clock times of the learning stages.
#[derive(Clone, Copy, Debug, Default)]
#[non_exhaustive]
pub struct StageTimings {
    /// The EM fits over the component range.
    pub selection: Duration,
    /// Conditioning the chosen mixture.
    pub regression: Duration,
    /// Building the demonstration area.
    pub area: Duration,
    /// Computing the gains.
    pub gains: Duration,
    /// Everything, from demonstrations to a ready model.
    pub total: Duration,
}
