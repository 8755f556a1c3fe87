//! The settings of learning: [`CgmrConfig`] and its builder.

use std::ops::RangeInclusive;

use cgmr_contraction::{GainConfig, GainRule, Measure};
use cgmr_core::{CoreError, check_positive as positive};
use cgmr_gmm::{Criterion, EmConfig};

use crate::SimError;

/// `alpha` of the C-GMR+ demonstration area ([`CgmrConfigBuilder::plus`]): a margin
/// around the paper's `0.1`, so that a reproduction brushing the edge of the demonstrated
/// area keeps following the learned field.
pub const PLUS_ALPHA: f64 = 0.01;

/// The C-GMR+ stall threshold ([`CgmrConfigBuilder::plus`]), a fraction of the median
/// demonstrated speed.
pub const PLUS_STALL_FRACTION: f64 = 0.05;

/// Settings of [`CgmrConfig::learn`](crate::CgmrConfig::learn). Build with
/// [`CgmrConfig::builder`] (validated once by [`CgmrConfigBuilder::build`]), or take
/// [`CgmrConfig::default`].
///
/// Every default with units is derived from the demonstrations (see
/// [`Scales`](crate::Scales)); an explicit setting always wins.
#[derive(Clone, Debug, PartialEq)]
pub struct CgmrConfig {
    pub(super) components: RangeInclusive<usize>,
    pub(super) criterion: Criterion,
    pub(super) early_stop: Option<usize>,
    pub(super) em: Option<EmConfig>,
    pub(super) seed: Option<u64>,
    pub(super) time_based_init: bool,
    pub(super) subsample: usize,
    pub(super) alpha: f64,
    pub(super) ball_fraction: f64,
    pub(super) t_max_factor: f64,
    pub(super) measure: Measure,
    pub(super) rule: GainRule,
    pub(super) rate: Option<f64>,
    pub(super) gamma: Option<f64>,
    pub(super) time_scale: Option<f64>,
    pub(super) rollout_dt: Option<f64>,
    pub(super) stall_fraction: Option<f64>,
    pub(super) target: Option<Vec<f64>>,
}

/// Builder of [`CgmrConfig`]. Defaults (the paper's where it gives them):
/// BIC over `K = 1..=15` without early stopping; EM with scikit-learn's settings (tol
/// `1e-3`, reg_covar `1e-6`, max_iter 100, k-means initialisation, one restart, seed 0) on
/// centred data with one scale for the positions and one for the velocities
/// ([`Scaling::Groups`](cgmr_gmm::Scaling::Groups)), so that `reg_covar` is relative to
/// the data's spread; every sample used; `alpha = 0.1`; `B_r` radius 15% of the start-target
/// distance; `t_max` twice the longest demonstration; `mu_1` minimal gains; the rate
/// [`RATE_PER_TIME_SCALE`](crate::RATE_PER_TIME_SCALE)` / T` and `gamma =`
/// [`GAMMA_PER_TIME_SCALE`](crate::GAMMA_PER_TIME_SCALE)` / T` with `T` the median
/// demonstration duration; the default rollout step
/// [`DT_PER_SAMPLE_INTERVAL`](crate::DT_PER_SAMPLE_INTERVAL) times the median sampling
/// interval; no stall handling (the paper's rule); target the mean of the demonstrations'
/// last points.
#[derive(Clone, Debug)]
pub struct CgmrConfigBuilder {
    config: CgmrConfig,
}

impl Default for CgmrConfig {
    fn default() -> Self {
        CgmrConfig {
            components: 1..=15,
            criterion: Criterion::Bic,
            early_stop: None,
            em: None,
            seed: None,
            time_based_init: false,
            subsample: 1,
            alpha: 0.1,
            ball_fraction: 0.15,
            t_max_factor: 2.0,
            measure: Measure::L1,
            rule: GainRule::Minimal,
            rate: None,
            gamma: None,
            time_scale: None,
            rollout_dt: None,
            stall_fraction: None,
            target: None,
        }
    }
}

impl CgmrConfig {
    /// Starts from the defaults.
    pub fn builder() -> CgmrConfigBuilder {
        CgmrConfig::default().to_builder()
    }

    /// A builder holding these settings, to change some of them.
    pub fn to_builder(&self) -> CgmrConfigBuilder {
        CgmrConfigBuilder {
            config: self.clone(),
        }
    }

    /// The component counts searched.
    pub fn components(&self) -> &RangeInclusive<usize> {
        &self.components
    }

    /// The early-stopping patience of the sweep, if any.
    pub fn early_stop(&self) -> Option<usize> {
        self.early_stop
    }

    /// The measure the gains are certified in.
    pub fn measure(&self) -> &Measure {
        &self.measure
    }

    /// The rule choosing the gains.
    pub fn gain_rule(&self) -> GainRule {
        self.rule
    }

    /// The explicit contraction rate (1/s), if set; otherwise it is derived at learning.
    pub fn rate(&self) -> Option<f64> {
        self.rate
    }

    /// The explicit `gamma` (1/s), if set; otherwise it is derived at learning.
    pub fn gamma(&self) -> Option<f64> {
        self.gamma
    }

    /// The explicit time scale `T` (s), if set; otherwise the median demonstration duration.
    pub fn time_scale(&self) -> Option<f64> {
        self.time_scale
    }

    /// The explicit default rollout step (s), if set.
    pub fn rollout_dt(&self) -> Option<f64> {
        self.rollout_dt
    }

    /// `alpha` of the demonstration area.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The radius of `B_r` as a fraction of the start-target distance.
    pub fn ball_fraction(&self) -> f64 {
        self.ball_fraction
    }

    /// The stall threshold as a fraction of the median demonstrated speed, if stalls are
    /// handled.
    pub fn stall_fraction(&self) -> Option<f64> {
        self.stall_fraction
    }

    /// The gain settings for a contraction rate `rate` (1/s).
    ///
    /// # Errors
    /// [`SimError::Contraction`] for a rate that is not finite and positive.
    pub(super) fn gain_config(&self, rate: f64) -> Result<GainConfig, SimError> {
        Ok(GainConfig::builder(rate)
            .measure(self.measure.clone())
            .rule(self.rule)
            .build()?)
    }
}

impl CgmrConfigBuilder {
    /// Component counts to search (by the criterion).
    pub fn components(mut self, range: RangeInclusive<usize>) -> Self {
        self.config.components = range;
        self
    }

    /// Model-selection criterion (BIC by default).
    pub fn criterion(mut self, criterion: Criterion) -> Self {
        self.config.criterion = criterion;
        self
    }

    /// Stop the sweep over `K` once `patience` consecutive component counts past the best
    /// so far have not improved on it (`None`, the default: try the whole range).
    pub fn early_stop(mut self, patience: Option<usize>) -> Self {
        self.config.early_stop = patience;
        self
    }

    /// EM settings (their component count is ignored; the range decides), used as given,
    /// including their [`Scaling`](cgmr_gmm::Scaling). Without them, EM runs with
    /// scikit-learn's settings on data centred and scaled by one scale for the positions
    /// and one for the velocities.
    pub fn em(mut self, em: EmConfig) -> Self {
        self.config.em = Some(em);
        self
    }

    /// The seed of EM's initialisation, replacing the one of the EM settings (default or
    /// given) and nothing else.
    pub fn seed(mut self, seed: u64) -> Self {
        self.config.seed = Some(seed);
        self
    }

    /// Use the deterministic time-based initialisation (each demonstration cut into `K`
    /// equal segments, as SEDS does) instead of k-means.
    pub fn time_based_init(mut self, on: bool) -> Self {
        self.config.time_based_init = on;
        self
    }

    /// Keep every `step`-th sample of each demonstration for training (>= 1).
    pub fn subsample(mut self, step: usize) -> Self {
        self.config.subsample = step;
        self
    }

    /// `alpha` of the demonstration area, in `(0, 1]`.
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.config.alpha = alpha;
        self
    }

    /// Radius of `B_r` as a fraction of the start-target distance (>= 0).
    pub fn ball_fraction(mut self, fraction: f64) -> Self {
        self.config.ball_fraction = fraction;
        self
    }

    /// `t_max` as a multiple of the longest demonstration's duration (> 0).
    pub fn t_max_factor(mut self, factor: f64) -> Self {
        self.config.t_max_factor = factor;
        self
    }

    /// All gain settings at once: measure, rule and an explicit rate (which then wins over
    /// the derived one).
    pub fn gain(mut self, gain: GainConfig) -> Self {
        self.config.measure = gain.measure().clone();
        self.config.rule = gain.rule();
        self.config.rate = Some(gain.rate());
        self
    }

    /// The measure the gains are certified in (`mu_1` by default).
    pub fn measure(mut self, measure: Measure) -> Self {
        self.config.measure = measure;
        self
    }

    /// The rule choosing the gains (minimal by default).
    pub fn gain_rule(mut self, rule: GainRule) -> Self {
        self.config.rule = rule;
        self
    }

    /// An explicit contraction rate (1/s, > 0) instead of
    /// [`RATE_PER_TIME_SCALE`](crate::RATE_PER_TIME_SCALE)` / T`.
    pub fn rate(mut self, rate: f64) -> Self {
        self.config.rate = Some(rate);
        self
    }

    /// An explicit `gamma` of the activation law (1/s, > 0) instead of
    /// [`GAMMA_PER_TIME_SCALE`](crate::GAMMA_PER_TIME_SCALE)` / T`.
    pub fn gamma(mut self, gamma: f64) -> Self {
        self.config.gamma = Some(gamma);
        self
    }

    /// An explicit time scale `T` (s, > 0) instead of the median demonstration duration;
    /// the rate and `gamma` derive from it unless they are set too.
    pub fn time_scale(mut self, time_scale: f64) -> Self {
        self.config.time_scale = Some(time_scale);
        self
    }

    /// An explicit default rollout step (s, > 0), stored in the model, instead of
    /// [`DT_PER_SAMPLE_INTERVAL`](crate::DT_PER_SAMPLE_INTERVAL) times the median sampling
    /// interval.
    pub fn rollout_dt(mut self, dt: f64) -> Self {
        self.config.rollout_dt = Some(dt);
        self
    }

    /// Stall handling (errata E7): switch the controller on when the speed inside `D_r`
    /// falls below `fraction` times the median demonstrated speed. `None` waits for `t_max`.
    pub fn stall_detection(mut self, fraction: Option<f64>) -> Self {
        self.config.stall_fraction = fraction;
        self
    }

    /// The C-GMR+ activation (docs/method.md, section 4): no target ball
    /// (`ball_fraction(0.0)`), so the learned field drives the whole demonstrated area
    /// including the approach to the target; stall handling at
    /// [`PLUS_STALL_FRACTION`] of the median demonstrated speed, which switches the
    /// controller on for good where the learned motion stops (at the target or at a
    /// spurious attractor); and `alpha =` [`PLUS_ALPHA`], a margin around the demonstrated
    /// area. Theorem 2 holds unchanged: the controller is on for good from `t_switch <=
    /// t_max` on. Later settings override these.
    pub fn plus(self) -> Self {
        self.ball_fraction(0.0)
            .alpha(PLUS_ALPHA)
            .stall_detection(Some(PLUS_STALL_FRACTION))
    }

    /// The target `x*` (default: mean of the demonstrations' last points).
    pub fn target(mut self, target: Option<Vec<f64>>) -> Self {
        self.config.target = target;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first bad setting;
    /// [`SimError::Contraction`] for a bad gain rule or rate.
    pub fn build(self) -> Result<CgmrConfig, SimError> {
        let c = self.config;
        let (lo, hi) = (*c.components.start(), *c.components.end());
        if lo == 0 || lo > hi {
            return Err(CoreError::InvalidParameter {
                parameter: "components",
                value: lo as f64,
                expected: "a non-empty range starting at 1 or more",
            }
            .into());
        }
        if c.early_stop == Some(0) {
            return Err(CoreError::InvalidParameter {
                parameter: "early_stop",
                value: 0.0,
                expected: "a patience of 1 or more",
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
        for (name, value) in [
            ("gamma", c.gamma),
            ("time_scale", c.time_scale),
            ("rollout_dt", c.rollout_dt),
            ("stall_fraction", c.stall_fraction),
        ] {
            if let Some(v) = value {
                positive(name, v)?;
            }
        }
        // The measure and rule are checked together with a valid stand-in rate; the rate
        // itself, when set, is checked as given.
        c.gain_config(c.rate.unwrap_or(1.0))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn parameter(err: SimError) -> &'static str {
        match err {
            SimError::Core(CoreError::InvalidParameter { parameter, .. }) => parameter,
            other => panic!("unexpected error {other}"),
        }
    }

    #[test]
    fn plus_sets_the_c_gmr_plus_activation_and_later_settings_win() {
        let plus = CgmrConfig::builder().plus().build().unwrap();
        assert_eq!(plus.ball_fraction(), 0.0);
        assert_eq!(plus.alpha(), PLUS_ALPHA);
        assert_eq!(plus.stall_fraction(), Some(PLUS_STALL_FRACTION));
        // Everything else is the default.
        let default = CgmrConfig::default();
        assert_eq!(
            plus.to_builder()
                .ball_fraction(default.ball_fraction())
                .alpha(default.alpha())
                .stall_detection(None)
                .build()
                .unwrap(),
            default
        );
        let wider = CgmrConfig::builder()
            .plus()
            .ball_fraction(0.05)
            .build()
            .unwrap();
        assert_eq!(wider.ball_fraction(), 0.05);
    }

    #[test]
    fn default_and_to_builder_round_trip() {
        let default = CgmrConfig::default();
        assert_eq!(CgmrConfig::builder().build().unwrap(), default);
        let custom = CgmrConfig::builder()
            .components(2..=4)
            .rate(3.0)
            .gamma(7.0)
            .rollout_dt(0.1)
            .early_stop(Some(2))
            .build()
            .unwrap();
        assert_eq!(custom.to_builder().build().unwrap(), custom);
        assert_eq!(custom.rate(), Some(3.0));
        assert_eq!(default.rate(), None);
        assert_eq!(default.gamma(), None);
    }

    #[test]
    fn gain_sets_measure_rule_and_rate() {
        let gain = GainConfig::builder(2.5)
            .measure(Measure::LInf)
            .rule(GainRule::PAPER_DEFAULT)
            .build()
            .unwrap();
        let c = CgmrConfig::builder().gain(gain.clone()).build().unwrap();
        assert_eq!(c.gain_config(c.rate().unwrap()).unwrap(), gain);
    }

    #[test]
    fn bad_settings_name_themselves() {
        let b = CgmrConfig::builder;
        assert_eq!(
            parameter(b().components(0..=3).build().unwrap_err()),
            "components"
        );
        assert_eq!(
            parameter(b().early_stop(Some(0)).build().unwrap_err()),
            "early_stop"
        );
        assert_eq!(
            parameter(b().subsample(0).build().unwrap_err()),
            "subsample"
        );
        assert_eq!(parameter(b().alpha(0.0).build().unwrap_err()), "alpha");
        assert_eq!(
            parameter(b().ball_fraction(-1.0).build().unwrap_err()),
            "ball_fraction"
        );
        assert_eq!(
            parameter(b().t_max_factor(0.0).build().unwrap_err()),
            "t_max_factor"
        );
        assert_eq!(parameter(b().gamma(f64::NAN).build().unwrap_err()), "gamma");
        assert_eq!(
            parameter(b().time_scale(0.0).build().unwrap_err()),
            "time_scale"
        );
        assert_eq!(
            parameter(b().rollout_dt(-1.0).build().unwrap_err()),
            "rollout_dt"
        );
        assert_eq!(
            parameter(b().stall_detection(Some(0.0)).build().unwrap_err()),
            "stall_fraction"
        );
        assert!(matches!(
            b().rate(-1.0).build().unwrap_err(),
            SimError::Contraction(_)
        ));
        assert!(matches!(
            b().measure(Measure::L2)
                .gain_rule(GainRule::PAPER_DEFAULT)
                .build()
                .unwrap_err(),
            SimError::Contraction(_)
        ));
        assert!(matches!(
            b().target(Some(vec![0.0, f64::NAN])).build().unwrap_err(),
            SimError::Core(CoreError::NonFinite {
                what: "target",
                index: 1
            })
        ));
    }
}
