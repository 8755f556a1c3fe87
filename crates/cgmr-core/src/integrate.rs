//! One-step integrators with their stage buffers allocated once.

use serde::{Deserialize, Serialize};

/// The time-stepping scheme.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Integrator {
    /// Explicit Euler, as in the paper (dt = 2 ms).
    #[default]
    Euler,
    /// Classical fourth-order Runge-Kutta.
    Rk4,
}

/// One-step integrator over a state of fixed length, with its stage buffers allocated once:
/// [`Stepper::step`] allocates nothing.
#[derive(Clone, Debug)]
pub struct Stepper {
    integrator: Integrator,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    stage: Vec<f64>,
}

impl Stepper {
    /// A stepper for states of length `len`.
    pub fn new(integrator: Integrator, len: usize) -> Self {
        let buffer = |n: usize| vec![0.0; n];
        let stages = if integrator == Integrator::Rk4 {
            len
        } else {
            0
        };
        Stepper {
            integrator,
            k2: buffer(stages),
            k3: buffer(stages),
            k4: buffer(stages),
            stage: buffer(stages),
        }
    }

    /// Advances `state` from `t` to `t + dt`. `k1` is the derivative at `(t, state)`, which
    /// the caller has already computed (to record or classify the current sample), so an
    /// Euler step costs no further evaluation; `derivative(t, state, out)` gives the others.
    ///
    /// # Panics
    /// If `state` or `k1` do not have the stepper's length (for RK4).
    #[track_caller]
    pub fn step<F>(&mut self, t: f64, dt: f64, state: &mut [f64], k1: &[f64], mut derivative: F)
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        assert_eq!(state.len(), k1.len(), "state and derivative lengths differ");
        match self.integrator {
            Integrator::Euler => {
                for (s, k) in state.iter_mut().zip(k1) {
                    *s += dt * k;
                }
            }
            Integrator::Rk4 => {
                assert_eq!(
                    state.len(),
                    self.stage.len(),
                    "stepper made for another length"
                );
                let half = 0.5 * dt;
                for ((y, s), k) in self.stage.iter_mut().zip(state.iter()).zip(k1) {
                    *y = s + half * k;
                }
                derivative(t + half, &self.stage, &mut self.k2);
                for ((y, s), k) in self.stage.iter_mut().zip(state.iter()).zip(&self.k2) {
                    *y = s + half * k;
                }
                derivative(t + half, &self.stage, &mut self.k3);
                for ((y, s), k) in self.stage.iter_mut().zip(state.iter()).zip(&self.k3) {
                    *y = s + dt * k;
                }
                derivative(t + dt, &self.stage, &mut self.k4);
                for (i, s) in state.iter_mut().enumerate() {
                    *s += dt / 6.0 * (k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
                }
            }
        }
    }
}
