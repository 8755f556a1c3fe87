//! One module per subcommand: read the inputs, call the library through
//! [`crate::engine`], format the output.

pub mod eval;
pub mod inspect;
pub mod learn;
pub mod rollout;

use cgmr::prelude::CgmrModel;

use crate::error::CliError;

/// Checks that a point given as `option` has the model's dimension.
pub fn check_dim(option: &str, point: &[f64], model: &CgmrModel) -> Result<(), CliError> {
    if point.len() == model.dim() {
        Ok(())
    } else {
        Err(CliError::usage(format!(
            "{option} has {} coordinates, but the model is {}-dimensional",
            point.len(),
            model.dim()
        )))
    }
}
