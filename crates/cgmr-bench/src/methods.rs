//! The benchmark's method rows: one enum of names, one trait for what a trained row can do.
//!
//! Every row starts from one EM fit per (motion, seed) ([`SharedFit`]): GMR, C-GMR and C-GMR+
//! are built from it directly; SEDS refines its mixture under stability constraints; SEDS-II
//! (CLF0 / CLF3) learns a Lyapunov function from the same subsampled demonstrations and
//! corrects the fit's GMR field with it.

use std::ops::RangeInclusive;
use std::time::{Duration, Instant};

use cgmr_baselines::{ClfConfig, ClfDmField, Objective, SedsConfig, SedsModel};
use cgmr_contraction::{GainConfig, GainRule, Measure};
use cgmr_core::{DynamicalSystem, FieldSystem};
use cgmr_data::Demonstration;
use cgmr_sim::{Activation, CgmrConfig, CgmrModel, GmrField, LearnReport, SimError};

pub use crate::ablation::Idea;
use crate::ablation::area_with_alpha;
use crate::{BenchError, RowError};

/// A row of the benchmark tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Method {
    /// The unstabilised GMR field (paper eq. 1), rolled out with a time cap: it may stop at
    /// a spurious attractor, which is what the row shows.
    Gmr,
    /// The paper's C-GMR: Algorithm 1 with `p = 2` on row sums (`mu_inf`, the measure it
    /// really bounds, erratum E1; boundary cases fixed, E2), no stall handling.
    Cgmr,
    /// The project's C-GMR+ (`CgmrConfigBuilder::plus`): minimal `mu_1` gains, no target
    /// ball, stall handling (errata E7) at 5% of the median demonstrated speed, `alpha =
    /// 0.01`.
    CgmrPlus,
    /// A C-GMR+ ablation row ([`Idea`]); not among [`Method::AVAILABLE`], asked for by
    /// name or with [`Method::ABLATION`].
    CgmrPlusAblation(Idea),
    /// SEDS (Khansari-Zadeh & Billard 2011), likelihood objective, from the shared EM fit.
    Seds,
    /// SEDS with its other objective, the mean squared error of the velocity prediction.
    SedsMse,
    /// SEDS-II / CLF-DM with a quadratic energy (no asymmetric part), `rho0 = 1` and
    /// `kappa0 = 0.1` in the data's units (the original's).
    SedsIiClf0,
    /// SEDS-II / CLF-DM with three asymmetric parts.
    SedsIiClf3,
}

impl Method {
    /// Every row implemented, in table order.
    pub const AVAILABLE: [Method; 7] = [
        Method::Gmr,
        Method::Cgmr,
        Method::CgmrPlus,
        Method::Seds,
        Method::SedsMse,
        Method::SedsIiClf0,
        Method::SedsIiClf3,
    ];

    /// The rows of the C-GMR+ ablation, in table order: the paper's row, every idea alone,
    /// and the chosen combination.
    pub const ABLATION: [Method; 7] = [
        Method::Cgmr,
        Method::CgmrPlusAblation(Idea::Base),
        Method::CgmrPlusAblation(Idea::NoBall),
        Method::CgmrPlusAblation(Idea::Margin),
        Method::CgmrPlusAblation(Idea::Mu2),
        Method::CgmrPlusAblation(Idea::SlowRate),
        Method::CgmrPlus,
    ];

    /// The row's name in tables, JSON and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Gmr => "GMR",
            Method::Cgmr => "C-GMR",
            Method::CgmrPlus => "C-GMR+",
            Method::CgmrPlusAblation(idea) => idea.name(),
            Method::Seds => "SEDS",
            Method::SedsMse => "SEDS-MSE",
            Method::SedsIiClf0 => "SEDS-II CLF0",
            Method::SedsIiClf3 => "SEDS-II CLF3",
        }
    }

    /// Whether the row carries a convergence guarantee (every reproduction must converge).
    pub fn guarantees_convergence(self) -> bool {
        matches!(
            self,
            Method::Cgmr | Method::CgmrPlus | Method::CgmrPlusAblation(_)
        )
    }

    /// Parses a row name (case-insensitive; `C-GMR+` also as `cgmr+` or `cgmr-plus`).
    ///
    /// # Errors
    /// [`BenchError::UnknownMethod`] listing the accepted names.
    pub fn from_name(name: &str) -> Result<Self, BenchError> {
        let key = name_key(name);
        match key.as_str() {
            "gmr" => Ok(Method::Gmr),
            "cgmr" => Ok(Method::Cgmr),
            "cgmr+" | "cgmrplus" => Ok(Method::CgmrPlus),
            "seds" | "sedslikelihood" => Ok(Method::Seds),
            "sedsmse" => Ok(Method::SedsMse),
            "sedsiiclf0" | "clf0" => Ok(Method::SedsIiClf0),
            "sedsiiclf3" | "clf3" => Ok(Method::SedsIiClf3),
            _ => {
                let ablation = Idea::ALL
                    .into_iter()
                    .find(|idea| name_key(idea.name()) == key);
                ablation
                    .map(Method::CgmrPlusAblation)
                    .ok_or_else(|| unknown(name))
            }
        }
    }
}

/// A row name without case, spaces, `-` and `_`.
fn name_key(name: &str) -> String {
    name.trim()
        .to_ascii_lowercase()
        .chars()
        .filter(|c| !matches!(c, '-' | '_' | ' '))
        .collect()
}

fn unknown(name: &str) -> BenchError {
    BenchError::UnknownMethod {
        name: name.to_owned(),
        available: Method::AVAILABLE
            .iter()
            .chain(&Method::ABLATION[1..6])
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(", "),
    }
}

impl Method {
    /// Builds the row from the shared fit of its (motion, seed); `seed` drives the restarts
    /// of the CLF learning.
    ///
    /// Training time = the shared fit's stages the row uses (BIC sweep and EM for all;
    /// conditioning for the GMR-based rows; the demonstration area for the C-GMR rows) + the
    /// row's own stage (gains; SEDS's constrained optimisation; the CLF learning), all wall
    /// clock measured on the job's thread.
    ///
    /// # Errors
    /// [`RowError`] if the row's model cannot be learned or built.
    pub fn train(self, fit: &SharedFit, seed: u64) -> Result<TrainedMethod, RowError> {
        let timings = fit.report.timings;
        let gains_free = timings.total.saturating_sub(timings.gains);
        let time_cap = fit.gmr_time_cap;
        let target = fit.model.target().to_vec();
        match self {
            Method::Gmr => Ok(TrainedMethod {
                method: self,
                training_time: gains_free.saturating_sub(timings.area),
                system: Box::new(FieldSystem::new(
                    GmrField::new(fit.model.gmr().clone())?,
                    target,
                    time_cap,
                )?),
                cgmr: None,
            }),
            Method::Cgmr => {
                let start = Instant::now();
                // The rate the shared fit derived from the demonstrations' time scale.
                let gain = GainConfig::builder(fit.model.gains().config().rate())
                    .measure(Measure::LInf)
                    .rule(GainRule::PAPER_DEFAULT)
                    .build()
                    .map_err(SimError::from)?;
                // The paper's activation: its `alpha` and `B_r`, no stall handling.
                let paper = CgmrConfig::default();
                let area = area_with_alpha(fit, paper.alpha())?;
                let activation = Activation {
                    ball_fraction: paper.ball_fraction(),
                    stall_speed: None,
                    ..fit.model.activation().clone()
                };
                let model = CgmrModel::new(
                    fit.model.gmr().clone(),
                    &gain,
                    area,
                    fit.model.target().to_vec(),
                    activation,
                    fit.model.scales().clone(),
                )?;
                Ok(TrainedMethod {
                    method: self,
                    // The shared area is replaced by the one built here.
                    training_time: gains_free.saturating_sub(timings.area) + start.elapsed(),
                    system: Box::new(model.clone()),
                    cgmr: Some(model),
                })
            }
            Method::CgmrPlus => Ok(TrainedMethod {
                method: self,
                training_time: timings.total,
                system: Box::new(fit.model.clone()),
                cgmr: Some(fit.model.clone()),
            }),
            Method::CgmrPlusAblation(idea) => {
                let (model, own) = idea.model(fit)?;
                Ok(TrainedMethod {
                    method: self,
                    // The shared area and gains are replaced by the ones built here.
                    training_time: gains_free.saturating_sub(timings.area) + own,
                    system: Box::new(model.clone()),
                    cgmr: Some(model),
                })
            }
            Method::Seds | Method::SedsMse => {
                let objective = if self == Method::Seds {
                    Objective::Likelihood
                } else {
                    Objective::Mse
                };
                let config = SedsConfig::builder().objective(objective).build()?;
                let (model, report) =
                    config.learn(&fit.training_demos, fit.model.gmr().mixture())?;
                Ok(TrainedMethod {
                    method: self,
                    training_time: timings.selection + report.wall_time,
                    system: Box::new(FieldSystem::<SedsModel>::new(model, target, time_cap)?),
                    cgmr: None,
                })
            }
            Method::SedsIiClf0 | Method::SedsIiClf3 => {
                let parts = if self == Method::SedsIiClf0 { 0 } else { 3 };
                // The original's correction: rho0 = 1 mm/s, kappa0 = 0.1 per mm^2 (its
                // demonstration script), without its optional per-step rescaling (the script
                // does not pass dt).
                let config = ClfConfig::builder()
                    .asymmetric_parts(parts)
                    .rho0(cgmr_baselines::ORIGINAL_RHO0)
                    .kappa0(cgmr_baselines::ORIGINAL_KAPPA0)
                    .seed(seed)
                    .build()?;
                let (energy, report) = config.learn(&fit.training_demos)?;
                let field = ClfDmField::new(fit.model.gmr().clone(), energy, report.correction)?;
                Ok(TrainedMethod {
                    method: self,
                    training_time: timings.selection + timings.regression + report.wall_time,
                    system: Box::new(FieldSystem::new(field, target, time_cap)?),
                    cgmr: None,
                })
            }
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of the shared fit (validated by [`BenchConfig`](crate::BenchConfig)).
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// Component counts searched by BIC.
    pub components: RangeInclusive<usize>,
    /// Training subsampling step.
    pub subsample: usize,
    /// C-GMR+ stall threshold as a fraction of the median demonstrated speed.
    pub stall_fraction: f64,
    /// The GMR row's time cap as a multiple of the longest demonstration's duration.
    pub gmr_time_cap_factor: f64,
}

/// One EM fit per (motion, seed), shared by the GMR, C-GMR and C-GMR+ rows: the C-GMR+
/// model as learned (`CgmrConfigBuilder::plus` with the bench's stall threshold) and its
/// learning report.
#[derive(Debug, Clone)]
pub struct SharedFit {
    /// The learned C-GMR+ model (mixture, area, target, activation).
    pub model: CgmrModel,
    /// Chosen `K` and stage timings.
    pub report: LearnReport,
    /// The GMR row's time cap (s), also the baselines' (they carry no finite-time bound).
    pub gmr_time_cap: f64,
    /// The subsampled demonstrations the fit was trained on (the baselines learn from them).
    pub training_demos: Vec<Demonstration>,
}

impl SharedFit {
    /// Fits the mixture (BIC over the component range, k-means seeded by `seed`) and builds
    /// the C-GMR+ model, timing each stage on the calling thread.
    ///
    /// # Errors
    /// [`SimError`] from configuration or learning.
    pub fn learn(
        demos: &[Demonstration],
        settings: &FitSettings,
        seed: u64,
    ) -> Result<Self, SimError> {
        let config = CgmrConfig::builder()
            .components(settings.components.clone())
            .seed(seed)
            .subsample(settings.subsample)
            .plus()
            .stall_detection(Some(settings.stall_fraction))
            .build()?;
        let (model, report) = config.learn(demos)?;
        let longest = demos
            .iter()
            .map(Demonstration::duration)
            .fold(0.0, f64::max);
        let training_demos = demos
            .iter()
            .map(|d| d.subsample(settings.subsample))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SharedFit {
            model,
            report,
            gmr_time_cap: settings.gmr_time_cap_factor * longest,
            training_demos,
        })
    }
}

/// A trained row, with its training time.
pub struct TrainedMethod {
    /// Which row.
    pub method: Method,
    /// Wall-clock training time (see [`Method::train`]).
    pub training_time: Duration,
    /// The trained system.
    pub system: Box<dyn DynamicalSystem>,
    /// The C-GMR model behind the row, if it is one (for the figures).
    pub cgmr: Option<CgmrModel>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_core::RolloutConfig;
    use cgmr_data::synthetic::SyntheticConfig;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_rows() {
        for method in Method::AVAILABLE.into_iter().chain(Method::ABLATION) {
            assert_eq!(Method::from_name(method.name()).unwrap(), method);
        }
        assert_eq!(
            Method::from_name("base+no b_r").unwrap(),
            Method::CgmrPlusAblation(Idea::NoBall)
        );
        assert_eq!(Method::from_name("cgmr-plus").unwrap(), Method::CgmrPlus);
        assert_eq!(Method::from_name(" c-gmr ").unwrap(), Method::Cgmr);
        assert_eq!(
            Method::from_name("seds-ii clf3").unwrap(),
            Method::SedsIiClf3
        );
        let err = Method::from_name("SEDS-III").unwrap_err().to_string();
        assert!(
            err.contains("`SEDS-III`") && err.contains("C-GMR+") && err.contains("base + mu_2"),
            "{err}"
        );
    }

    fn demos() -> Vec<Demonstration> {
        SyntheticConfig::builder()
            .samples(150)
            .dt(0.02)
            .scale(20.0)
            .build()
            .unwrap()
            .generate()
            .unwrap()
    }

    #[test]
    fn rows_share_the_fit_and_time_their_own_stages() {
        let demos = demos();
        let settings = FitSettings {
            components: 1..=3,
            subsample: 2,
            stall_fraction: 0.05,
            gmr_time_cap_factor: 4.0,
        };
        let fit = SharedFit::learn(&demos, &settings, 7).unwrap();
        let rows: Vec<_> = Method::AVAILABLE
            .iter()
            .map(|m| m.train(&fit, 7).unwrap())
            .collect();
        // GMR skips the area and the gains, C-GMR+ is the whole learning.
        assert!(rows[0].training_time <= rows[2].training_time);
        assert_eq!(rows[2].training_time, fit.report.timings.total);
        let config = RolloutConfig::default();
        for row in &rows {
            assert_eq!(row.system.target(), fit.model.target());
            let mut v = vec![0.0; demos[0].velocities().len()];
            row.system
                .velocities_along(demos[0].positions(), &mut v)
                .unwrap();
            assert!(v.iter().all(|x| x.is_finite()));
            let r = row.system.reproduce(demos[0].start(), &config).unwrap();
            if row.method.guarantees_convergence() {
                assert!(r.trajectory.converged());
                assert!(row.cgmr.as_ref().is_some());
            } else {
                assert!(row.cgmr.as_ref().is_none());
                // The GMR row stops at its own cap at the latest.
                assert!(r.trajectory.duration() <= fit.gmr_time_cap + 0.01);
            }
        }
        // The paper row bounds mu_inf with the paper rule, not the C-GMR+ gains.
        let paper = rows[1].cgmr.as_ref().unwrap();
        assert_eq!(paper.gains().config().measure(), &Measure::LInf);
        assert_eq!(paper.activation().stall_speed, None);
        assert_eq!(paper.activation().ball_fraction, 0.15);
        let plus = rows[2].cgmr.as_ref().unwrap();
        assert_eq!(plus.activation().ball_fraction, 0.0);
        // The ablation rows change one setting each of the former C-GMR+.
        for idea in Idea::ALL {
            let row = Method::CgmrPlusAblation(idea).train(&fit, 7).unwrap();
            let model = row.cgmr.as_ref().unwrap();
            let activation = model.activation();
            assert_eq!(activation.stall_speed, plus.activation().stall_speed);
            assert_eq!(
                activation.ball_fraction,
                if idea == Idea::NoBall { 0.0 } else { 0.15 }
            );
            let measure = model.gains().config().measure();
            assert_eq!(measure == &Measure::L2, idea == Idea::Mu2);
            let rate = model.gains().config().rate();
            let slow = (rate - plus.gains().config().rate() / 5.0).abs() < 1e-12 * rate;
            assert_eq!(slow, idea == Idea::SlowRate);
            let r = row.system.reproduce(demos[0].start(), &config).unwrap();
            assert!(r.trajectory.converged(), "{idea:?}");
        }
        assert!(
            rows[2]
                .cgmr
                .as_ref()
                .unwrap()
                .activation()
                .stall_speed
                .is_some()
        );
    }
}
