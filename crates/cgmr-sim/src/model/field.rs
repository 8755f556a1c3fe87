//! The controlled system of a model as a [`VectorField`], with `omega` fixed or at its
//! steady state.

use cgmr_core::{CoreError, VectorField};
use cgmr_region::TargetBall;

use super::{CgmrModel, CgmrScratch};
use crate::SimError;

/// How a [`ControlledField`] sets `omega`.
#[derive(Clone, Debug, PartialEq)]
pub enum OmegaMode {
    /// A fixed `omega` in `[0, 1]`: 1 is the contracted system (5), 0 the plain GMR.
    Fixed(f64),
    /// `omega = c(x)`, its steady state: 0 in `D_r`, 1 elsewhere, for this target ball
    /// (what the velocity error `V_e` evaluates for C-GMR, errata E5).
    SteadyState(TargetBall),
}

/// The controlled system (6) of a model with `omega` set by an [`OmegaMode`], as a
/// [`VectorField`]. Make one with [`CgmrModel::contracted_field`],
/// [`CgmrModel::steady_state_field`] or [`CgmrModel::controlled_field`].
#[derive(Clone, Debug)]
pub struct ControlledField<'a> {
    model: &'a CgmrModel,
    mode: OmegaMode,
}

impl ControlledField<'_> {
    /// How `omega` is set.
    pub fn mode(&self) -> &OmegaMode {
        &self.mode
    }
}

impl CgmrModel {
    /// The controlled system with `omega` set by `mode`, as a [`VectorField`].
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for a fixed `omega` outside `[0, 1]`;
    /// [`CoreError::DimensionMismatch`] for a ball of another dimension.
    pub fn controlled_field(&self, mode: OmegaMode) -> Result<ControlledField<'_>, SimError> {
        match &mode {
            OmegaMode::Fixed(omega) if !(0.0..=1.0).contains(omega) => {
                return Err(CoreError::InvalidParameter {
                    parameter: "omega",
                    value: *omega,
                    expected: "a value in [0, 1]",
                }
                .into());
            }
            OmegaMode::SteadyState(ball) if ball.center().len() != self.dim() => {
                return Err(CoreError::DimensionMismatch {
                    what: "target ball",
                    expected: self.dim(),
                    actual: ball.center().len(),
                }
                .into());
            }
            _ => {}
        }
        Ok(ControlledField { model: self, mode })
    }

    /// The contracted system (5) (`omega = 1`) as a [`VectorField`].
    pub fn contracted_field(&self) -> ControlledField<'_> {
        ControlledField {
            model: self,
            mode: OmegaMode::Fixed(1.0),
        }
    }

    /// The controlled system with `omega` at its steady state `c(x)` (0 in `D_r`, 1
    /// elsewhere) for the given target ball, as a [`VectorField`]: what the velocity error
    /// `V_e` evaluates for C-GMR (errata E5).
    ///
    /// # Panics
    /// When evaluated, if the ball's dimension is not the model's (use
    /// [`CgmrModel::controlled_field`] for a checked construction).
    pub fn steady_state_field(&self, ball: TargetBall) -> ControlledField<'_> {
        ControlledField {
            model: self,
            mode: OmegaMode::SteadyState(ball),
        }
    }
}

impl VectorField for ControlledField<'_> {
    type Scratch = CgmrScratch;
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn scratch(&self) -> CgmrScratch {
        self.model.scratch()
    }
    #[inline]
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut CgmrScratch) {
        let model = self.model;
        model.field_then_control(
            &model.steering,
            x,
            out,
            scratch,
            |log_densities| match &self.mode {
                OmegaMode::Fixed(omega) => *omega,
                OmegaMode::SteadyState(ball) => {
                    model.area.classify(x, log_densities, ball).activation()
                }
            },
        );
    }
}
