//! Simulated trajectories and how they ended.

use serde::{Deserialize, Serialize};

/// How a rollout ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// Within the tolerance of the target.
    Converged,
    /// The time cap was reached first.
    TimeCap,
    /// The state stopped being finite (a field without guarantees can blow up).
    Diverged,
}

/// A simulated trajectory: samples at `times`, positions `n x m` row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    dim: usize,
    times: Vec<f64>,
    positions: Vec<f64>,
    outcome: Outcome,
    tolerance: f64,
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
