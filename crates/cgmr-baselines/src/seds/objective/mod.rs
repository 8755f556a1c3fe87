//! SEDS's two objectives (the original's), with analytic gradients.
//!
//! - Likelihood: the mean negative log-likelihood of the joint `(x, xdot)` samples.
//! - MSE: half the mean squared error of the GMR velocity prediction at the training
//!   positions, `0.5 / n sum |f(x) - xdot|^2`. It does not involve the noise covariance
//!   `D D^T`, whose gradient is 0 (so it stays at its initial value, as the original, which
//!   does not parametrise `Sigma_xdot xdot` for this objective).
//!
//! Both in the scaled coordinates of [`Parametrisation`], plus a safeguard that is 0 for
//! every reasonably conditioned model: `w sum_k (max(0, ln cond C - ln 1e6))^2` over the
//! position covariances `C = L L^T` and noise covariances `C = D D^T`. The objectives leave
//! directions of these matrices that the data do not determine free; on LASA the MSE drove
//! `Sigma_xx` to condition numbers of 1e13 (the regression's recomputed slope
//! `Sigma_xdot x Sigma_xx^-1` then loses the strict constraint to rounding) and the
//! likelihood left switched-off components with noise variances of 1e30 (the joint
//! covariance no longer factorises).
//!
//! - `likelihood.rs`, `mse.rs`: the objectives, with their sums over the samples for any
//!   `m`;
//! - `planar.rs`: the same sums for `m = 2`, vectorised over the components;
//! - `exponential.rs`: their `exp`, libm's and the same four lanes at a time;
//! - `penalty.rs`: the safeguard.

// Index loops mirror the matrix formulas of the gradients; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

mod exponential;
mod likelihood;
mod mse;
mod penalty;
mod planar;

use std::cell::RefCell;

use super::Objective;
use super::params::{CHOLESKY_FLOOR, Component, Layout, Parametrisation};
use crate::linalg::{pack_gradient_log_diagonal, solve_lower};
use crate::optim::SmoothObjective;
use crate::training::TrainingSet;
use exponential::exp;
use penalty::condition_penalty;
use planar::Planar;

pub(super) struct SedsProblem {
    pub(super) param: Parametrisation,
    objective: Objective,
    /// Scaled positions relative to the target, `n x m`.
    x: Vec<f64>,
    /// Scaled velocities, `n x m`.
    v: Vec<f64>,
    n: usize,
    /// The buffers of an evaluation, kept for the next: the optimiser evaluates hundreds of
    /// times, and nothing in an evaluation allocates.
    workspace: RefCell<Workspace>,
}

/// Scratch of one evaluation (sizes from `k` and `m`).
struct Workspace {
    comps: Vec<Component>,
    acc: Accumulators,
    /// Per component: log-weights (then weights, for the MSE).
    log_weight: Vec<f64>,
    /// Per component: `exp` of the shifted log-weights (MSE), or the gradient with respect
    /// to the log-priors (likelihood).
    per_component: Vec<f64>,
    /// Per component, `m` each: whitened positions `L^-1 (x - mu)`.
    z: Vec<f64>,
    /// Per component, `m` each: whitened residuals `D^-1 e` (likelihood) or the
    /// components' predictions `A x` (MSE).
    w: Vec<f64>,
    /// `m` each.
    diff: Vec<f64>,
    e: Vec<f64>,
    g_mu: Vec<f64>,
    g_e: Vec<f64>,
    /// `m x m` each.
    matrix: Vec<f64>,
    full: Vec<f64>,
    /// The sums' workspace for `m = 2` (empty otherwise).
    planar: Planar,
}

impl Workspace {
    fn new(k: usize, m: usize) -> Self {
        Workspace {
            comps: Vec::with_capacity(k),
            acc: Accumulators::new(k, m),
            log_weight: vec![0.0; k],
            per_component: vec![0.0; k],
            z: vec![0.0; k * m],
            w: vec![0.0; k * m],
            diff: vec![0.0; m],
            e: vec![0.0; m],
            g_mu: vec![0.0; m],
            g_e: vec![0.0; m],
            matrix: vec![0.0; m * m],
            full: vec![0.0; m * m],
            planar: if m == 2 {
                Planar::new(k)
            } else {
                Planar::default()
            },
        }
    }
}

/// `z = L^-1 (x - mu)` for a component's position block (`diff` is scratch); returns
/// `|z|^2`, the squared Mahalanobis distance.
#[inline(always)]
fn whiten_position(m: usize, c: &Component, x: &[f64], diff: &mut [f64], z: &mut [f64]) -> f64 {
    for i in 0..m {
        diff[i] = x[i] - c.mu[i];
    }
    solve_lower(&c.l, diff, m, z);
    z.iter().map(|a| a * a).sum()
}

impl SedsProblem {
    pub(super) fn new(set: &TrainingSet, param: Parametrisation, objective: Objective) -> Self {
        let workspace = RefCell::new(Workspace::new(param.k, param.m));
        SedsProblem {
            param,
            objective,
            x: set.positions.iter().map(|p| p / set.length_scale).collect(),
            v: set.velocities.iter().map(|v| v / set.speed_scale).collect(),
            n: set.len(),
            workspace,
        }
    }
}

impl SmoothObjective for SedsProblem {
    fn evaluate(&self, theta: &[f64], gradient: &mut [f64]) -> f64 {
        gradient.iter_mut().for_each(|g| *g = 0.0);
        // Not re-entered: the borrow always succeeds.
        let ws = &mut *self.workspace.borrow_mut();
        self.param.decode_into(theta, &mut ws.comps);
        let m = self.param.m;
        let value = match self.objective {
            Objective::Likelihood => self.likelihood(ws, gradient),
            Objective::Mse => self.mse(ws, gradient),
        };
        let lay = self.param.layout;
        let mut penalty = 0.0;
        for (j, c) in ws.comps.iter().enumerate() {
            let gj = &mut gradient[j * lay.size..(j + 1) * lay.size];
            for (factor, range) in [(&c.l, lay.l..lay.s), (&c.d, lay.d..lay.size)] {
                let excess = condition_penalty(factor, m, &mut ws.full);
                if excess > 0.0 {
                    penalty += excess;
                    pack_gradient_log_diagonal(&ws.full, factor, m, CHOLESKY_FLOOR, &mut gj[range]);
                }
            }
        }
        value + penalty
    }
}

/// Per-component sums over the samples for the gradient.
#[derive(Clone)]
struct Accumulators {
    m: usize,
    /// Sum of the weights (responsibilities or MSE sensitivities).
    weight: Vec<f64>,
    /// Sum of `w Sigma^-1 (x - mu)`.
    mean: Vec<f64>,
    /// Sum of `w Sigma^-1 (x - mu) z^T` with `z = L^-1 (x - mu)`.
    factor: Vec<f64>,
    /// Sum of the gradient with respect to `A`.
    slope: Vec<f64>,
    /// Sum of `w Q^-1 e (D^-1 e)^T`.
    noise: Vec<f64>,
}

impl Accumulators {
    fn new(k: usize, m: usize) -> Self {
        Accumulators {
            m,
            weight: vec![0.0; k],
            mean: vec![0.0; k * m],
            factor: vec![0.0; k * m * m],
            slope: vec![0.0; k * m * m],
            noise: vec![0.0; k * m * m],
        }
    }

    fn reset(&mut self) {
        for sums in [
            &mut self.weight,
            &mut self.mean,
            &mut self.factor,
            &mut self.slope,
            &mut self.noise,
        ] {
            sums.iter_mut().for_each(|s| *s = 0.0);
        }
    }

    #[inline(always)]
    fn add_position(&mut self, m: usize, j: usize, w: f64, g_mu: &[f64], z: &[f64]) {
        let mean = &mut self.mean[j * m..(j + 1) * m];
        let factor = &mut self.factor[j * m * m..(j + 1) * m * m];
        for i in 0..m {
            mean[i] += w * g_mu[i];
            for q in 0..m {
                factor[i * m + q] += w * g_mu[i] * z[q];
            }
        }
    }

    /// `d/dmu` and `d/dL` of `sum w log N(x | mu, L L^T)` (times `scale`), added to `gj`
    /// (`g_full` is `m x m` scratch).
    fn position_gradient(
        &self,
        j: usize,
        c: &Component,
        scale: f64,
        lay: Layout,
        g_full: &mut [f64],
        gj: &mut [f64],
    ) {
        let m = self.m;
        for i in 0..m {
            gj[lay.mu + i] += scale * self.mean[j * m + i];
        }
        for i in 0..m {
            for q in 0..m {
                g_full[i * m + q] = scale * self.factor[j * m * m + i * m + q];
            }
            g_full[i * m + i] -= scale * self.weight[j] / c.l[i * m + i];
        }
        pack_gradient_log_diagonal(g_full, &c.l, m, CHOLESKY_FLOOR, &mut gj[lay.l..lay.s]);
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::spiral_demos;
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_problem(objective: Objective, k: usize) -> (SedsProblem, Vec<f64>) {
        random_problem_from(objective, k, 7)
    }

    fn random_problem_from(objective: Objective, k: usize, seed: u64) -> (SedsProblem, Vec<f64>) {
        let set = TrainingSet::from_demos(&spiral_demos()).unwrap();
        let problem = SedsProblem::new(&set, Parametrisation::new(2, k, 1e-3), objective);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let theta = (0..problem.param.n_parameters())
            .map(|_| rng.random_range(-0.8..0.8))
            .collect();
        (problem, theta)
    }

    fn check_gradient(objective: Objective, k: usize) {
        let (problem, theta) = random_problem(objective, k);
        let mut grad = vec![0.0; theta.len()];
        problem.evaluate(&theta, &mut grad);
        let mut scratch = vec![0.0; theta.len()];
        for p in 0..theta.len() {
            let h = 1e-6;
            let mut plus = theta.clone();
            plus[p] += h;
            let mut minus = theta.clone();
            minus[p] -= h;
            let numeric = (problem.evaluate(&plus, &mut scratch)
                - problem.evaluate(&minus, &mut scratch))
                / (2.0 * h);
            // Central differences: h^2 J''' ~ 1e-12 plus rounding 1e-16 |J| / h ~ 1e-10,
            // for an objective of order 1-10 in scaled units.
            let tol = 1e-5 * (1.0 + numeric.abs());
            assert!(
                (numeric - grad[p]).abs() < tol,
                "{objective:?} K = {k} parameter {p}: analytic {} numeric {numeric}",
                grad[p]
            );
        }
    }

    /// The planar sums are the general ones to the bit, with components near and far
    /// (weights 0 included).
    #[test]
    fn planar_sums_are_the_general_sums() {
        for objective in [Objective::Likelihood, Objective::Mse] {
            // One group of lanes filled, then two with padding.
            for (k, spread) in [(4, 0.8), (4, 30.0), (7, 0.8), (7, 30.0)] {
                check_planar_sums(objective, k, 7, spread);
            }
        }
    }

    proptest::proptest! {
        /// The same on random parameters: any `K` up to four groups (full and partial),
        /// spreads from components that all overlap to ones where most weights are 0 at
        /// most samples (the per-lane branches), and groups where every lane is on.
        #[test]
        fn planar_sums_are_the_general_sums_on_random_parameters(
            seed in proptest::prelude::any::<u64>(),
            k in 1usize..=16,
            log_spread in -2.0f64..1.7,
            mse in proptest::prelude::any::<bool>(),
        ) {
            let objective = if mse { Objective::Mse } else { Objective::Likelihood };
            check_planar_sums(objective, k, seed, 10f64.powf(log_spread));
        }
    }

    /// The planar sums against the general ones, bit for bit, at `theta * spread` for a
    /// random `theta` from `seed`.
    fn check_planar_sums(objective: Objective, k: usize, seed: u64, spread: f64) {
        let (problem, theta) = random_problem_from(objective, k, seed);
        let theta: Vec<f64> = theta.iter().map(|t| t * spread).collect();
        let ws = &mut *problem.workspace.borrow_mut();
        problem.param.decode_into(&theta, &mut ws.comps);
        let (planar, general) = match objective {
            Objective::Likelihood => (
                problem.likelihood_sums_planar(ws),
                (ws.acc.clone(), problem.likelihood_sums(2, ws)),
            ),
            Objective::Mse => (
                problem.mse_sums_planar(ws),
                (ws.acc.clone(), problem.mse_sums(2, ws)),
            ),
        };
        let (planar_acc, general_total) = general;
        assert_eq!(planar.to_bits(), general_total.to_bits(), "{objective:?}");
        let bits = |a: &Accumulators| {
            [&a.weight, &a.mean, &a.factor, &a.slope, &a.noise]
                .into_iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(
            bits(&planar_acc),
            bits(&ws.acc),
            "{objective:?} {k} {spread}"
        );
    }

    /// The shortcuts of [`exp`] change no value: libm's `exp` is 0 below the cut too, and
    /// exactly 1 at both zeros.
    #[test]
    fn likelihood_gradient_matches_central_differences() {
        check_gradient(Objective::Likelihood, 3);
        check_gradient(Objective::Likelihood, 1);
    }

    #[test]
    fn mse_gradient_matches_central_differences() {
        check_gradient(Objective::Mse, 3);
        check_gradient(Objective::Mse, 1);
    }

    /// The conditioning safeguard: 0 for a round covariance, its gradient against central
    /// differences where it acts (a thin position covariance, condition number ~1e9).
    #[test]
    fn condition_safeguard_acts_only_on_thin_covariances() {
        let (problem, mut theta) = random_problem(Objective::Mse, 1);
        let lay = problem.param.layout;
        let mut grad = vec![0.0; theta.len()];
        // L = [[e^0.1 + floor, 0], [0.2, e^-0.1 + floor]]: condition number ~2.
        let mut full = vec![0.0; 4];
        let round = [1.1, 0.0, 0.2, 0.9];
        assert_eq!(condition_penalty(&round, 2, &mut full), 0.0);
        // A thin one: L = [[0.05, 0], [5, 0.05]], condition number of L L^T ~1e8.
        theta[lay.l] = 0.049f64.ln();
        theta[lay.l + 1] = 5.0;
        theta[lay.l + 2] = 0.049f64.ln();
        let value = problem.evaluate(&theta, &mut grad);
        let comps = problem.param.decode(&theta);
        let penalty = condition_penalty(&comps[0].l, 2, &mut full);
        assert!(penalty > 10.0 && value > penalty, "{penalty} {value}");
        let mut scratch = vec![0.0; theta.len()];
        for p in lay.l..lay.s {
            // The smallest eigenvalue (2.5e-7 of entries ~25) carries a relative rounding
            // of ~1e-8: a step of 1e-4 keeps its noise in the difference near 1e-4.
            let h = 1e-4;
            let (mut plus, mut minus) = (theta.clone(), theta.clone());
            plus[p] += h;
            minus[p] -= h;
            let numeric = (problem.evaluate(&plus, &mut scratch)
                - problem.evaluate(&minus, &mut scratch))
                / (2.0 * h);
            // Truncation (h^2 times the third derivative) ~1e-7 relative, noise ~1e-4.
            assert!(
                (numeric - grad[p]).abs() < 1e-3 * (1.0 + numeric.abs()),
                "parameter {p}: analytic {} numeric {numeric}",
                grad[p]
            );
        }
    }
}
