//! The C-GMR model as a [`DynamicalSystem`], the interface every method shares.

use cgmr_core::{
    DynamicalSystem, Reproduction, RolloutConfig, SystemError, check_path, field_velocities_along,
};

use crate::CgmrModel;

impl DynamicalSystem for CgmrModel {
    fn dim(&self) -> usize {
        CgmrModel::dim(self)
    }

    fn target(&self) -> &[f64] {
        CgmrModel::target(self)
    }

    fn reproduce(
        &self,
        start: &[f64],
        config: &RolloutConfig,
    ) -> Result<Reproduction, SystemError> {
        let rollout = self.rollout(start, config)?;
        Ok(Reproduction {
            trajectory: rollout.trajectory,
            stalled: rollout.stalled,
        })
    }

    /// The controlled field with `omega` at its steady state `c(x)`, for the target ball of
    /// a rollout from the path's first point.
    fn velocities_along(&self, path: &[f64], out: &mut [f64]) -> Result<(), SystemError> {
        let m = CgmrModel::dim(self);
        check_path(path, out, m)?;
        let ball = self.ball_for(&path[..m])?;
        Ok(field_velocities_along(
            &self.steady_state_field(ball),
            path,
            out,
        )?)
    }
}
