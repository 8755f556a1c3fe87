//! Every per-reproduction metric of one rollout against its demonstration, in one call.

use cgmr_core::Trajectory;
use cgmr_data::Demonstration;
use serde::{Deserialize, Serialize};

use crate::{EvalError, Path, TimedPath, dtw_path, final_distance, swept_error_area};

/// How well one rollout reproduces the demonstration it started from (units: the data's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ReproductionMetrics {
    /// Area between the curves after DTW (length x length).
    pub area: f64,
    /// Swept error area, samples paired by time (length x length).
    pub sea: f64,
    /// DTW distance, the sum over matched pairs (length).
    pub dtwd: f64,
    /// DTW distance divided by the number of matched pairs (length).
    pub dtwd_per_pair: f64,
    /// Distance from the rollout's last finite sample to `target` (length).
    pub final_distance: f64,
    /// Time of the rollout's last finite sample (s).
    pub duration: f64,
}

impl ReproductionMetrics {
    /// Measures `trajectory` (a rollout from `demo`'s first point) against `demo`. A
    /// diverged rollout ends on a non-finite sample: it is measured on its finite part.
    ///
    /// # Errors
    /// [`EvalError`] for mismatched dimensions or a rollout without a finite sample.
    pub fn measure(
        demo: &Demonstration,
        trajectory: &Trajectory,
        target: &[f64],
    ) -> Result<Self, EvalError> {
        let repro = TimedPath::of_trajectory(trajectory)?;
        let demo_path = Path::new(demo.dim(), demo.positions())?;
        let demo_timed = TimedPath::new(demo_path, demo.times())?;
        let alignment = dtw_path(demo_path, repro.path())?;
        Ok(ReproductionMetrics {
            area: alignment.area_between(demo_path, repro.path())?,
            sea: swept_error_area(demo_timed, repro)?,
            dtwd: alignment.distance(),
            dtwd_per_pair: alignment.distance_per_pair(),
            final_distance: final_distance(repro.path(), target)?,
            duration: repro.elapsed(repro.path().num_points() - 1),
        })
    }
}
