//! Simulated trajectories and how they ended.

use serde::{Deserialize, Serialize};

use crate::CoreError;
use crate::error::check_finite;

/// How a rollout ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Outcome {
    /// Within the tolerance of the target.
    Converged,
    /// The time cap was reached first.
    TimeCap,
    /// The state stopped being finite (a field without guarantees can blow up).
    Diverged,
    /// The state stopped changing in floating point while still outside the tolerance, with
    /// nothing left that could change it (for C-GMR: after the switch, every step shorter
    /// than half a unit in the last place of the position). Positions far from the origin
    /// relative to the motion's scale cause it; see `docs/limits.md`.
    Stuck,
}

/// A simulated trajectory: samples at non-decreasing `times`, positions `n x m` row-major,
/// how it ended and the arrival tolerance it used. The one trajectory type of the project:
/// rollouts of every method return it. Deserialising checks the shape and the times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TrajectoryFields", into = "TrajectoryFields")]
pub struct Trajectory {
    dim: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    outcome: Outcome,
    tolerance: f64,
}

/// The serialised form of a [`Trajectory`], checked when read.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct TrajectoryFields {
    dim: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    outcome: Outcome,
    tolerance: f64,
}

impl TryFrom<TrajectoryFields> for Trajectory {
    type Error = CoreError;
    fn try_from(f: TrajectoryFields) -> Result<Self, CoreError> {
        if f.dim == 0 {
            return Err(CoreError::InvalidParameter {
                parameter: "dim",
                value: 0.0,
                expected: "a dimension of 1 or more",
            });
        }
        let expected = f
            .times
            .len()
            .checked_mul(f.dim)
            .ok_or(CoreError::LengthMismatch {
                what: "trajectory positions",
                expected: usize::MAX,
                actual: f.positions.len(),
            })?;
        crate::check_len("trajectory positions", &f.positions, expected)?;
        check_finite("trajectory times", &f.times)?;
        check_increasing("trajectory times", &f.times)?;
        if f.tolerance.is_nan() || f.tolerance < 0.0 {
            return Err(CoreError::InvalidParameter {
                parameter: "tolerance",
                value: f.tolerance,
                expected: "a value >= 0",
            });
        }
        Ok(Trajectory {
            dim: f.dim,
            times: f.times,
            positions: f.positions,
            outcome: f.outcome,
            tolerance: f.tolerance,
        })
    }
}

impl From<Trajectory> for TrajectoryFields {
    fn from(t: Trajectory) -> Self {
        TrajectoryFields {
            dim: t.dim,
            times: t.times,
            positions: t.positions,
            outcome: t.outcome,
            tolerance: t.tolerance,
        }
    }
}

fn check_increasing(what: &'static str, times: &[f64]) -> Result<(), CoreError> {
    match times.windows(2).position(|w| w[1] < w[0]) {
        Some(i) => Err(CoreError::NotIncreasing { what, index: i + 1 }),
        None => Ok(()),
    }
}

impl Trajectory {
    /// An empty trajectory in `dim` dimensions that will count as arrived within
    /// `tolerance` of its target; it ends [`Outcome::TimeCap`] unless [`Trajectory::finish`]
    /// says otherwise.
    pub fn new(dim: usize, tolerance: f64) -> Self {
        Trajectory {
            dim,
            times: Vec::new(),
            positions: Vec::new(),
            outcome: Outcome::TimeCap,
            tolerance,
        }
    }

    /// Appends a sample.
    ///
    /// # Panics
    /// If `x.len() != dim()`.
    #[track_caller]
    pub fn push(&mut self, t: f64, x: &[f64]) {
        assert_eq!(x.len(), self.dim, "sample has the wrong dimension");
        self.times.push(t);
        self.positions.extend_from_slice(x);
    }

    /// Records how the trajectory ended.
    pub fn finish(&mut self, outcome: Outcome) {
        self.outcome = outcome;
    }

    /// State dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there are no samples (never the case for a finished rollout).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Sample times, from 0.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Positions, `len() x dim()` row-major.
    pub fn positions(&self) -> &[f64] {
        &self.positions
    }

    /// Position of sample `i`.
    ///
    /// # Panics
    /// If `i >= len()`.
    #[track_caller]
    pub fn position(&self, i: usize) -> &[f64] {
        &self.positions[i * self.dim..(i + 1) * self.dim]
    }

    /// The last position.
    ///
    /// # Panics
    /// If the trajectory is empty.
    #[track_caller]
    pub fn last(&self) -> &[f64] {
        self.position(self.len() - 1)
    }

    /// How it ended.
    pub fn outcome(&self) -> Outcome {
        self.outcome
    }

    /// Whether it reached the target within the tolerance.
    pub fn converged(&self) -> bool {
        self.outcome == Outcome::Converged
    }

    /// The absolute arrival tolerance it used.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Duration of the rollout (time of the last sample).
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

impl Trajectory {
    /// The trajectory at the given `times` by linear interpolation between its samples, for
    /// comparing it sample by sample with a motion recorded at other times (e.g. a slowly
    /// sampled demonstration, without a dense DTW matrix).
    ///
    /// The result has the given `times`; positions at times outside this trajectory's span
    /// are its first or last position (the motion holds still before it starts and after
    /// it ends). Outcome and tolerance are copied. At a time equal to a sample's, the
    /// position is that sample's exactly.
    ///
    /// # Errors
    /// [`CoreError::Empty`] if this trajectory or `times` is empty;
    /// [`CoreError::NonFinite`] / [`CoreError::NotIncreasing`] for `times` that are not
    /// finite and non-decreasing.
    pub fn resample_at(&self, times: &[f64]) -> Result<Trajectory, CoreError> {
        if self.is_empty() {
            return Err(CoreError::Empty { what: "trajectory" });
        }
        if times.is_empty() {
            return Err(CoreError::Empty {
                what: "resampling times",
            });
        }
        check_finite("resampling times", times)?;
        check_increasing("resampling times", times)?;
        let m = self.dim;
        let last = self.len() - 1;
        let mut out = Trajectory::new(m, self.tolerance);
        out.times.reserve_exact(times.len());
        out.positions.reserve_exact(times.len() * m);
        for &t in times {
            // The first sample later than t; the segment [i, i + 1] holds t.
            let after = self.times.partition_point(|&s| s <= t);
            out.times.push(t);
            if after == 0 {
                out.positions.extend_from_slice(self.position(0));
            } else if after > last {
                out.positions.extend_from_slice(self.position(last));
            } else {
                let i = after - 1;
                let (t0, t1) = (self.times[i], self.times[after]);
                // t0 <= t < t1, so the weight is in [0, 1) and t1 - t0 > 0.
                let w = (t - t0) / (t1 - t0);
                let (a, b) = (self.position(i), self.position(after));
                out.positions
                    .extend(a.iter().zip(b).map(|(a, b)| a + w * (b - a)));
            }
        }
        out.outcome = self.outcome;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line() -> Trajectory {
        // x = (t, -2 t) at t = 0, 1, 3.
        let mut t = Trajectory::new(2, 0.5);
        for s in [0.0, 1.0, 3.0] {
            t.push(s, &[s, -2.0 * s]);
        }
        t.finish(Outcome::Converged);
        t
    }

    #[test]
    fn resampling_interpolates_and_clamps() {
        let r = line()
            .resample_at(&[-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 10.0])
            .unwrap();
        assert_eq!(r.times(), &[-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 10.0]);
        // The segments are linear in t, so interpolation is exact up to one rounding of
        // values of order 1.
        let expected = [0.0, 0.0, 0.5, 1.0, 2.0, 3.0, 3.0];
        for (i, e) in expected.iter().enumerate() {
            let p = r.position(i);
            assert!(
                (p[0] - e).abs() <= 1e-15 && (p[1] + 2.0 * e).abs() <= 1e-15,
                "{i}: {p:?}"
            );
        }
        // Sample times give the samples exactly.
        assert_eq!(r.position(3), &[1.0, -2.0]);
        assert_eq!(r.outcome(), Outcome::Converged);
        assert_eq!(r.tolerance(), 0.5);
    }

    #[test]
    fn resampling_handles_repeated_times() {
        let mut t = Trajectory::new(1, 0.0);
        for (s, x) in [(0.0, 0.0), (1.0, 1.0), (1.0, 5.0), (2.0, 6.0)] {
            t.push(s, &[x]);
        }
        let r = t.resample_at(&[1.0, 1.5]).unwrap();
        // At a repeated time the later sample holds; after it, its segment.
        assert_eq!(r.positions(), &[5.0, 5.5]);
    }

    #[test]
    fn resampling_rejects_bad_times() {
        let t = line();
        assert_eq!(
            t.resample_at(&[]),
            Err(CoreError::Empty {
                what: "resampling times"
            })
        );
        assert_eq!(
            t.resample_at(&[0.0, f64::NAN]),
            Err(CoreError::NonFinite {
                what: "resampling times",
                index: 1
            })
        );
        assert_eq!(
            t.resample_at(&[0.0, 2.0, 1.0]),
            Err(CoreError::NotIncreasing {
                what: "resampling times",
                index: 2
            })
        );
        assert_eq!(
            Trajectory::new(2, 0.1).resample_at(&[0.0]),
            Err(CoreError::Empty { what: "trajectory" })
        );
    }

    #[test]
    fn deserialising_checks_the_shape() {
        let good = serde_json::to_string(&line()).unwrap();
        assert_eq!(serde_json::from_str::<Trajectory>(&good).unwrap(), line());
        for bad in [
            r#"{"dim":2,"times":[0.0,1.0],"positions":[0.0,1.0,2.0],"outcome":"Converged","tolerance":0.1}"#,
            r#"{"dim":0,"times":[],"positions":[],"outcome":"Converged","tolerance":0.1}"#,
            r#"{"dim":1,"times":[1.0,0.0],"positions":[0.0,1.0],"outcome":"Converged","tolerance":0.1}"#,
            r#"{"dim":1,"times":[0.0],"positions":[0.0],"outcome":"Converged","tolerance":-1.0}"#,
        ] {
            assert!(serde_json::from_str::<Trajectory>(bad).is_err(), "{bad}");
        }
    }
}
