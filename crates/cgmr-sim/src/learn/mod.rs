//! Learning a C-GMR model from demonstrations in one call.
//!
//! `config.rs` holds the settings, `report.rs` what learning reports; the defaults with
//! units come from [`Scales`](crate::Scales).

mod config;
mod report;

use std::time::Instant;

use cgmr_data::{Demonstration, joint_matrix};
use cgmr_gmm::{ComponentScore, EmConfig, Init, Scaling, SelectionConfig};
use cgmr_region::DemonstrationArea;

pub use config::{CgmrConfig, CgmrConfigBuilder, PLUS_ALPHA, PLUS_STALL_FRACTION};
pub use report::{LearnReport, StageTimings};

use crate::SimError;
use crate::model::{Activation, CgmrModel};
use crate::scales::{Scales, median};

impl CgmrConfig {
    /// Learns a model from demonstrations: measure their scales, subsample, fit mixtures
    /// over the component range on standardised data and keep the best by the criterion,
    /// condition on position, build the demonstration area, compute the gains.
    ///
    /// # Errors
    /// [`SimError::NoDemonstrations`], [`SimError::DemonstrationDimension`],
    /// [`SimError::Data`] (subsampling), [`SimError::Gmm`] (too few samples for the largest
    /// `K`, a fit that fails), [`SimError::Region`], [`SimError::Contraction`],
    /// [`CoreError::DimensionMismatch`](cgmr_core::CoreError::DimensionMismatch) for a
    /// target of the wrong dimension, [`CoreError::InvalidParameter`](cgmr_core::CoreError)
    /// for a derived scale or rate that is not finite (time stamps near the limits of
    /// `f64`).
    pub fn learn(&self, demos: &[Demonstration]) -> Result<(CgmrModel, LearnReport), SimError> {
        self.learn_with_progress(demos, &mut |_| {})
    }

    /// [`CgmrConfig::learn`], calling `on_component` with the scores of each `K` of the
    /// sweep as soon as its fit is done (the command line draws its progress bar with it).
    ///
    /// # Errors
    /// As [`CgmrConfig::learn`].
    pub fn learn_with_progress(
        &self,
        demos: &[Demonstration],
        on_component: &mut dyn FnMut(&ComponentScore),
    ) -> Result<(CgmrModel, LearnReport), SimError> {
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
        let scales = Scales::from_demonstrations(demos, self.time_scale, self.rollout_dt)?;
        let rate = self.rate.unwrap_or_else(|| scales.default_rate());
        let gain = self.gain_config(rate)?;
        let training = demos
            .iter()
            .map(|d| d.subsample(self.subsample))
            .collect::<Result<Vec<_>, _>>()?;
        let n: usize = training.iter().map(Demonstration::len).sum();
        let data = joint_matrix(&training)?;
        let positions: Vec<f64> = training
            .iter()
            .flat_map(|d| d.positions().iter().copied())
            .collect();
        let mut speeds: Vec<f64> = training
            .iter()
            .flat_map(|d| d.velocities().chunks_exact(m))
            .map(|v| v.iter().map(|c| c * c).sum::<f64>().sqrt())
            .collect();
        // Scale-free EM: positions and velocities each centred and divided by one scale
        // (their RMS spread), so `reg_covar` and the k-means start are relative to the
        // data and a thin motion is not stretched round (per-dimension scaling would).
        let em = match &self.em {
            Some(em) => em.clone(),
            None => EmConfig::builder(1)
                .scaling(Scaling::Groups(vec![m, m]))
                .build()?,
        };
        let em = match self.seed {
            Some(seed) => em.to_builder().seed(seed).build()?,
            None => em,
        };
        let em = if self.time_based_init {
            let lengths = training.iter().map(Demonstration::len).collect();
            em.to_builder()
                .init(Init::TimeSegments { lengths })
                .build()?
        } else {
            em
        };

        let selection_start = Instant::now();
        let sweep = SelectionConfig::builder()
            .components(self.components.clone())
            .criterion(self.criterion)
            .patience(self.early_stop)
            .build()?
            .select_with_progress(&em, 2 * m, &data, on_component)?;
        let selection_time = selection_start.elapsed();
        let n_components = sweep.best_model.n_components();
        let largest_tried = sweep.scores.last().map_or(n_components, |s| s.n_components);

        let regression_start = Instant::now();
        let gmr = sweep.best_model.regression(m)?;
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
            gamma: self.gamma.unwrap_or_else(|| scales.default_gamma()),
            t_max: self.t_max_factor * longest,
            ball_fraction: self.ball_fraction,
            stall_speed: stall_speed.filter(|s| *s > 0.0),
        };

        let gains_start = Instant::now();
        let model = CgmrModel::new(gmr, &gain, area, target, activation, scales)?;
        let gains_time = gains_start.elapsed();

        let report = LearnReport {
            n_components,
            scores: sweep.scores,
            largest_tried,
            // A range of one K is the user's choice, not a selection.
            best_is_largest_tried: n_components == largest_tried
                && largest_tried > *self.components.start(),
            stopped_early: sweep.stopped_early,
            n_samples: n,
            rate,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Three curved approaches to the origin, 100 samples over 2 s, with a measurement
    /// noise of about 0.05 (so that BIC stops improving at some `K`).
    fn demos() -> Vec<Demonstration> {
        (0..3)
            .map(|i| {
                let times: Vec<f64> = (0..100).map(|j| j as f64 * 0.02).collect();
                let positions = times
                    .iter()
                    .enumerate()
                    .flat_map(|(j, t)| {
                        let s = (-2.0 * t).exp();
                        let noise = 0.1 * ((j as f64 * 0.618_034 + i as f64 * 0.3).fract() - 0.5);
                        [
                            10.0 * s + i as f64 + noise,
                            5.0 * s * (2.0 * t).cos() - noise,
                        ]
                    })
                    .collect();
                Demonstration::from_positions(times, positions, 2).unwrap()
            })
            .collect()
    }

    #[test]
    fn the_report_says_when_the_best_k_is_the_largest_tried() {
        let demos = demos();
        let learn = |config: CgmrConfig| config.learn(&demos).unwrap().1;
        // These curves need more than two components: the top of 1..=2 wins.
        let narrow = learn(CgmrConfig::builder().components(1..=2).build().unwrap());
        assert_eq!((narrow.n_components, narrow.largest_tried), (2, 2));
        assert!(narrow.best_is_largest_tried && !narrow.stopped_early);
        let warning = narrow.selection_warning().unwrap();
        assert!(warning.contains("(2) is the largest tried") && warning.contains("1..=4"));
        // A single K is the user's choice, not a selection.
        let fixed = learn(CgmrConfig::builder().components(2..=2).build().unwrap());
        assert!(!fixed.best_is_largest_tried && fixed.selection_warning().is_none());
        // Early stopping: the sweep ends one K past the best.
        let wide = learn(CgmrConfig::builder().components(1..=12).build().unwrap());
        let stopped = learn(
            CgmrConfig::builder()
                .components(1..=12)
                .early_stop(Some(1))
                .build()
                .unwrap(),
        );
        assert!(stopped.n_components < 12 && stopped.stopped_early);
        assert_eq!(stopped.largest_tried, stopped.scores.len());
        assert!(stopped.scores.len() <= wide.scores.len());
        assert!(!stopped.best_is_largest_tried);
    }

    #[test]
    fn derived_and_explicit_scales() {
        let demos = demos();
        let (model, report) = CgmrConfig::default().learn(&demos).unwrap();
        let s = model.scales();
        // Durations 1.98 s; intervals 0.02 s up to rounding of j * 0.02.
        assert!((s.time - 1.98).abs() < 1e-12);
        assert!((s.rollout_dt - 0.01).abs() < 1e-12);
        assert!((report.rate - 5.0 / 1.98).abs() < 1e-12);
        assert!((model.activation().gamma - 50.0 / 1.98).abs() < 1e-12);
        assert!(report.certified_rate >= report.rate);
        let explicit = CgmrConfig::builder()
            .rate(0.3)
            .gamma(7.0)
            .rollout_dt(0.001)
            .build()
            .unwrap();
        let (model, report) = explicit.learn(&demos).unwrap();
        assert_eq!((report.rate, model.activation().gamma), (0.3, 7.0));
        assert_eq!(model.rollout_config().dt(), 0.001);
        // A time scale of its own: the rates follow it.
        let (model, report) = CgmrConfig::builder()
            .time_scale(10.0)
            .build()
            .unwrap()
            .learn(&demos)
            .unwrap();
        assert_eq!((report.rate, model.activation().gamma), (0.5, 5.0));
    }
}
