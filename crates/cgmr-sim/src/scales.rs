//! The demonstrations' own scales, from which every default with units is derived.
//!
//! A model learned from demonstrations in millimetres over seconds and one learned from the
//! same motion in kilometres over hours must behave the same up to that change of units.
//! So no default carries units of its own: rates and steps are dimensionless constants
//! times the demonstrations' time scale or sampling interval (see `docs/method.md`,
//! "Scale-free defaults").

use cgmr_core::{CoreError, RolloutConfig, check_positive};
use cgmr_data::Demonstration;
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Default contraction rate times the time scale: `rate = 5 / T`.
///
/// Past the switch to the controller the certified distance to the target shrinks at
/// least by `e^-5 < 1%` (the default arrival tolerance) over one demonstration's duration.
/// On LASA (`T` = 2.0 to 8.1 s, median 4.6 s) this gives 0.6 to 2.4 /s, about the
/// former fixed 1 /s.
pub const RATE_PER_TIME_SCALE: f64 = 5.0;

/// Default `gamma` of the activation law (7) times the time scale: `gamma = 50 / T`, so
/// `omega` follows `c(x)` within `5 / gamma = T / 10`, a tenth of a demonstration. On LASA
/// 6 to 24 /s (10.8 /s at the median), about the former fixed 10 /s.
pub const GAMMA_PER_TIME_SCALE: f64 = 50.0;

/// Default rollout step as a fraction of the demonstrations' median sampling interval:
/// `dt = h / 2`. Forward-difference demonstrations are themselves explicit Euler paths at
/// step `h`, so half of it resolves everything the data can show. On LASA (`h` = 2.0 to
/// 8.2 ms, median 4.6 ms) 1 to 4 ms, about the former fixed 2 ms.
pub const DT_PER_SAMPLE_INTERVAL: f64 = 0.5;

/// The scales of the demonstrations a model was learned from, stored with the model.
///
/// All of them are derived by [`Scales::from_demonstrations`] unless the user set them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Scales {
    /// The characteristic duration `T` (s): the median of the demonstrations' durations.
    pub time: f64,
    /// The median interval between consecutive samples (s), over all demonstrations.
    pub sample_interval: f64,
    /// The rollout step used when none is given (s):
    /// [`DT_PER_SAMPLE_INTERVAL`] `* sample_interval` by default.
    pub rollout_dt: f64,
    /// Lower corner of the demonstrated positions' bounding box.
    pub lower: Vec<f64>,
    /// Upper corner of the demonstrated positions' bounding box.
    pub upper: Vec<f64>,
}

impl Scales {
    /// Scales given directly (for a model not learned from demonstrations), validated for
    /// dimension `lower.len()`.
    ///
    /// # Errors
    /// As [`Scales::validate`].
    pub fn new(
        time: f64,
        sample_interval: f64,
        rollout_dt: f64,
        lower: Vec<f64>,
        upper: Vec<f64>,
    ) -> Result<Self, SimError> {
        let dim = lower.len();
        let scales = Scales {
            time,
            sample_interval,
            rollout_dt,
            lower,
            upper,
        };
        scales.validate(dim)?;
        Ok(scales)
    }

    /// Measures the scales of `demos` (all of dimension `dim`; the caller checks that),
    /// with the characteristic duration and the rollout step replaced by the given values
    /// when set.
    ///
    /// # Errors
    /// [`SimError::NoDemonstrations`] for an empty slice; [`CoreError::InvalidParameter`]
    /// when a scale is not finite and positive (times so large that their differences
    /// overflow, or an override that is not positive).
    pub fn from_demonstrations(
        demos: &[Demonstration],
        time_override: Option<f64>,
        rollout_dt_override: Option<f64>,
    ) -> Result<Self, SimError> {
        let first = demos.first().ok_or(SimError::NoDemonstrations)?;
        let dim = first.dim();
        let mut durations: Vec<f64> = demos.iter().map(Demonstration::duration).collect();
        let mut intervals: Vec<f64> = demos
            .iter()
            .flat_map(|d| d.times().windows(2).map(|w| w[1] - w[0]))
            .collect();
        let sample_interval = median(&mut intervals);
        // `demos` is not empty (checked above), so there is a box.
        let (lower, upper) = cgmr_data::bounding_box(demos).unwrap_or_default();
        let scales = Scales {
            time: time_override.unwrap_or_else(|| median(&mut durations)),
            sample_interval,
            rollout_dt: rollout_dt_override.unwrap_or(DT_PER_SAMPLE_INTERVAL * sample_interval),
            lower,
            upper,
        };
        scales.validate(dim)?;
        Ok(scales)
    }

    /// Checks every scale: positive and finite times, a finite box of dimension `dim`.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first bad scale;
    /// [`CoreError::DimensionMismatch`] for a box of the wrong dimension.
    pub fn validate(&self, dim: usize) -> Result<(), SimError> {
        check_positive("time_scale", self.time)?;
        check_positive("sample_interval", self.sample_interval)?;
        check_positive("rollout_dt", self.rollout_dt)?;
        for (what, corner) in [
            ("box lower corner", &self.lower),
            ("box upper corner", &self.upper),
        ] {
            if corner.len() != dim {
                return Err(CoreError::DimensionMismatch {
                    what,
                    expected: dim,
                    actual: corner.len(),
                }
                .into());
            }
        }
        for (i, (lo, hi)) in self.lower.iter().zip(&self.upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(CoreError::InvalidParameter {
                    parameter: "bounding box",
                    value: i as f64,
                    expected: "finite corners with lower <= upper in every coordinate",
                }
                .into());
            }
        }
        Ok(())
    }

    /// The contraction rate derived from the time scale, `RATE_PER_TIME_SCALE / T` (1/s).
    pub fn default_rate(&self) -> f64 {
        RATE_PER_TIME_SCALE / self.time
    }

    /// The activation rate derived from the time scale, `GAMMA_PER_TIME_SCALE / T` (1/s).
    pub fn default_gamma(&self) -> f64 {
        GAMMA_PER_TIME_SCALE / self.time
    }

    /// The length of the bounding box's diagonal: the demonstrations' extent, the unit of
    /// distances (tolerances, grid boxes) that are relative to the data.
    pub fn extent(&self) -> f64 {
        self.lower
            .iter()
            .zip(&self.upper)
            .map(|(lo, hi)| (hi - lo) * (hi - lo))
            .sum::<f64>()
            .sqrt()
    }

    /// The default rollout settings with the step [`Scales::rollout_dt`].
    pub fn rollout_config(&self) -> RolloutConfig {
        // `rollout_dt` is validated positive and finite, which is all the step needs.
        RolloutConfig::builder()
            .dt(self.rollout_dt)
            .build()
            .unwrap_or_default()
    }
}

/// The median of `values` (sorted in place), 0 for an empty slice.
pub(crate) fn median(values: &mut [f64]) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn demo(times: Vec<f64>, positions: Vec<f64>) -> Demonstration {
        Demonstration::from_positions(times, positions, 2).unwrap()
    }

    #[test]
    fn scales_are_medians_and_the_box() {
        let demos = [
            demo(vec![0.0, 1.0, 2.0], vec![0.0, 0.0, 1.0, 2.0, 3.0, -1.0]),
            demo(
                vec![0.0, 0.5, 1.5, 4.0],
                vec![5.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            ),
        ];
        let s = Scales::from_demonstrations(&demos, None, None).unwrap();
        // Durations 2 and 4; intervals 1, 1, 0.5, 1, 2.5.
        assert_eq!(s.time, 3.0);
        assert_eq!(s.sample_interval, 1.0);
        assert_eq!(s.rollout_dt, 0.5);
        assert_eq!(s.lower, [0.0, -1.0]);
        assert_eq!(s.upper, [5.0, 2.0]);
        assert_eq!(s.extent(), (25.0f64 + 9.0).sqrt());
        assert_eq!(s.default_rate(), 5.0 / 3.0);
        assert_eq!(s.default_gamma(), 50.0 / 3.0);
        assert_eq!(s.rollout_config().dt(), 0.5);

        let set = Scales::from_demonstrations(&demos, Some(10.0), Some(0.01)).unwrap();
        assert_eq!((set.time, set.rollout_dt), (10.0, 0.01));
    }

    #[test]
    fn bad_scales_are_errors() {
        let demos = [demo(vec![0.0, 1.0], vec![0.0, 0.0, 1.0, 1.0])];
        assert!(matches!(
            Scales::from_demonstrations(&[], None, None),
            Err(SimError::NoDemonstrations)
        ));
        for (time, dt, name) in [
            (Some(0.0), None, "time_scale"),
            (Some(f64::INFINITY), None, "time_scale"),
            (None, Some(-1.0), "rollout_dt"),
            (None, Some(f64::NAN), "rollout_dt"),
        ] {
            let err = Scales::from_demonstrations(&demos, time, dt).unwrap_err();
            assert!(
                matches!(err, SimError::Core(CoreError::InvalidParameter { parameter, .. }) if parameter == name),
                "{err}"
            );
        }
        // Time stamps whose differences overflow.
        let huge = demo(vec![-f64::MAX, f64::MAX], vec![0.0, 0.0, 1.0, 1.0]);
        assert!(Scales::from_demonstrations(&[huge], None, None).is_err());

        let mut s = Scales::from_demonstrations(&demos, None, None).unwrap();
        assert!(s.validate(3).is_err());
        s.lower[0] = 2.0;
        assert!(s.validate(2).is_err());
    }
}
