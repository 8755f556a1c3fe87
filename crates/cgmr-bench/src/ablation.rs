//! The C-GMR+ ablation rows: each idea alone on top of the former C-GMR+ ("base": minimal
//! `mu_1` gains, stall handling, the paper's `B_r` and `alpha`), measured in the same run
//! as the chosen combination (the [`Method::CgmrPlus`](crate::Method::CgmrPlus) row).
//!
//! Every variant reuses the shared fit's mixture and regression: only the demonstration
//! area, the activation or the gains change, and the variant times what it rebuilds.

use std::time::{Duration, Instant};

use cgmr_contraction::{GainConfig, Measure};
use cgmr_region::DemonstrationArea;
use cgmr_sim::{Activation, CgmrConfig, CgmrModel, PLUS_ALPHA, SimError};

use crate::SharedFit;

/// One ablation row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Idea {
    /// The former C-GMR+: minimal `mu_1` gains at the rate `5 / T`, stall handling, the
    /// paper's `B_r` (15% of the start-target distance) and `alpha = 0.1`.
    Base,
    /// No target ball: the learned field drives the approach to the target until the stall
    /// (or `t_max`) switches the controller on for good.
    NoBall,
    /// A margin around the demonstrated area (`alpha = 0.01`).
    Margin,
    /// Gains certified in `mu_2` (a scalar shift per component) instead of `mu_1`.
    Mu2,
    /// A milder rate, `1 / T` instead of `5 / T`.
    SlowRate,
}

impl Idea {
    /// Every ablation row, in table order.
    pub const ALL: [Idea; 5] = [
        Idea::Base,
        Idea::NoBall,
        Idea::Margin,
        Idea::Mu2,
        Idea::SlowRate,
    ];

    /// The row's name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Idea::Base => "C-GMR+ base",
            Idea::NoBall => "base + no B_r",
            Idea::Margin => "base + margin",
            Idea::Mu2 => "base + mu_2",
            Idea::SlowRate => "base + rate 1/T",
        }
    }

    /// The variant's model from the shared fit (which holds the chosen C-GMR+), with the
    /// time its own stages took.
    ///
    /// # Errors
    /// [`SimError`] if the area, the gains or the model cannot be built.
    pub fn model(self, fit: &SharedFit) -> Result<(CgmrModel, Duration), SimError> {
        let start = Instant::now();
        let paper = CgmrConfig::default();
        let learned = &fit.model;
        let alpha = match self {
            Idea::Margin => PLUS_ALPHA,
            _ => paper.alpha(),
        };
        let ball_fraction = match self {
            Idea::NoBall => 0.0,
            _ => paper.ball_fraction(),
        };
        let mut rate = learned.gains().config().rate();
        let mut measure = Measure::L1;
        match self {
            Idea::Mu2 => measure = Measure::L2,
            Idea::SlowRate => rate /= cgmr_sim::RATE_PER_TIME_SCALE,
            _ => {}
        }
        let area = area_with_alpha(fit, alpha)?;
        let gain = GainConfig::builder(rate)
            .measure(measure)
            .build()
            .map_err(SimError::from)?;
        let activation = Activation {
            ball_fraction,
            ..learned.activation().clone()
        };
        let model = CgmrModel::new(
            learned.gmr().clone(),
            &gain,
            area,
            learned.target().to_vec(),
            activation,
            learned.scales().clone(),
        )?;
        Ok((model, start.elapsed()))
    }
}

/// The demonstration area of the shared fit's regression with threshold factor `alpha`,
/// from the fit's training positions.
///
/// # Errors
/// [`SimError::Region`] from the area.
pub(crate) fn area_with_alpha(fit: &SharedFit, alpha: f64) -> Result<DemonstrationArea, SimError> {
    let positions: Vec<f64> = fit
        .training_demos
        .iter()
        .flat_map(|d| d.positions().iter().copied())
        .collect();
    Ok(DemonstrationArea::from_training(
        fit.model.gmr(),
        &positions,
        alpha,
    )?)
}
