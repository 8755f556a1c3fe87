//! The L-BFGS minimiser behind both baselines: argmin's L-BFGS with a More-Thuente line
//! search, wrapped so that
//! - the first step of every run has length at most 1 in parameter space (argmin's first
//!   direction is the negative gradient with a unit step: the objective is divided by the
//!   gradient norm at the run's start when that exceeds 1);
//! - a line-search failure keeps the best point reached, and the run restarts from it with a
//!   fresh memory while that makes progress and the iteration budget lasts.

use std::cell::RefCell;

use argmin::core::{CostFunction, Error, Executor, Gradient, State, TerminationReason};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

use crate::BaselineError;

/// A smooth objective with its analytic (or numerical) gradient.
pub(crate) trait SmoothObjective {
    /// The value at `theta`, with the gradient written into `gradient`.
    fn evaluate(&self, theta: &[f64], gradient: &mut [f64]) -> f64;
}

/// Why the optimiser stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Stop {
    /// The gradient or the change of the objective fell below its tolerance.
    Converged,
    /// The iteration budget ran out.
    MaxIterations,
    /// The line search could not make progress (typical at a kink of the objective); the
    /// best point found is kept.
    LineSearchStalled,
}

pub(crate) struct Minimum {
    pub(crate) parameters: Vec<f64>,
    pub(crate) value: f64,
    pub(crate) iterations: u64,
    pub(crate) evaluations: u64,
    pub(crate) stop: Stop,
}

/// Tolerances and budget of one minimisation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Budget {
    pub(crate) max_iter: u64,
    pub(crate) tol_grad: f64,
    pub(crate) tol_cost: f64,
}

/// At most this many runs (the first and its restarts).
const MAX_RUNS: usize = 10;

struct Problem<'a, O> {
    objective: &'a O,
    /// The objective is divided by this (`>= 1`) for argmin; the cache holds unscaled values.
    scale: f64,
    // argmin asks for the cost and the gradient separately, mostly at the same point: one
    // evaluation serves both. The best point seen survives a solver error.
    cache: &'a RefCell<Cache>,
}

struct Cache {
    theta: Vec<f64>,
    value: f64,
    gradient: Vec<f64>,
    valid: bool,
    best_theta: Vec<f64>,
    best_value: f64,
    evaluations: u64,
}

impl<O: SmoothObjective> Problem<'_, O> {
    fn ensure(&self, theta: &[f64]) -> Result<(), Error> {
        let mut cache = self.cache.borrow_mut();
        if cache.valid && cache.theta == theta {
            return Ok(());
        }
        let cache = &mut *cache;
        cache.gradient.resize(theta.len(), 0.0);
        cache.gradient.iter_mut().for_each(|g| *g = 0.0);
        let value = self.objective.evaluate(theta, &mut cache.gradient);
        cache.evaluations += 1;
        if !value.is_finite() || cache.gradient.iter().any(|g| !g.is_finite()) {
            cache.valid = false;
            return Err(Error::msg("objective or gradient is not finite"));
        }
        cache.theta.clear();
        cache.theta.extend_from_slice(theta);
        cache.value = value;
        cache.valid = true;
        if value < cache.best_value {
            cache.best_value = value;
            cache.best_theta.clear();
            cache.best_theta.extend_from_slice(theta);
        }
        Ok(())
    }
}

impl<O: SmoothObjective> CostFunction for Problem<'_, O> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, theta: &Vec<f64>) -> Result<f64, Error> {
        self.ensure(theta)?;
        Ok(self.cache.borrow().value / self.scale)
    }
}

impl<O: SmoothObjective> Gradient for Problem<'_, O> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, theta: &Vec<f64>) -> Result<Vec<f64>, Error> {
        self.ensure(theta)?;
        let cache = self.cache.borrow();
        Ok(cache.gradient.iter().map(|g| g / self.scale).collect())
    }
}

/// Minimises `objective` from `initial` (which must give a finite value).
pub(crate) fn minimise<O: SmoothObjective>(
    objective: &O,
    initial: Vec<f64>,
    budget: Budget,
    stage: &'static str,
) -> Result<Minimum, BaselineError> {
    let cache = RefCell::new(Cache {
        theta: Vec::new(),
        value: f64::INFINITY,
        gradient: Vec::new(),
        valid: false,
        best_theta: initial.clone(),
        best_value: f64::INFINITY,
        evaluations: 0,
    });
    let solver_error = |e: Error| BaselineError::Solver {
        stage,
        source: e.into(),
    };
    Problem {
        objective,
        scale: 1.0,
        cache: &cache,
    }
    .ensure(&initial)
    .map_err(solver_error)?;
    let (mut iterations, mut stop) = (0, Stop::MaxIterations);
    for _ in 0..MAX_RUNS {
        let remaining = budget.max_iter - iterations;
        if remaining == 0 {
            stop = Stop::MaxIterations;
            break;
        }
        let (start, start_value, gradient_norm) = {
            let c = cache.borrow();
            let g = (c.best_theta == c.theta).then(|| norm(&c.gradient));
            (c.best_theta.clone(), c.best_value, g)
        };
        let gradient_norm = match gradient_norm {
            Some(g) => g,
            None => {
                let problem = Problem {
                    objective,
                    scale: 1.0,
                    cache: &cache,
                };
                problem.ensure(&start).map_err(solver_error)?;
                norm(&cache.borrow().gradient)
            }
        };
        if gradient_norm <= budget.tol_grad {
            stop = Stop::Converged;
            break;
        }
        let problem = Problem {
            objective,
            scale: gradient_norm.max(1.0),
            cache: &cache,
        };
        let solver = LBFGS::new(MoreThuenteLineSearch::new(), 10)
            .with_tolerance_grad(budget.tol_grad / problem.scale)
            .map_err(solver_error)?
            .with_tolerance_cost(budget.tol_cost / problem.scale)
            .map_err(solver_error)?;
        let result = Executor::new(problem, solver)
            .configure(|state| state.param(start).max_iters(remaining))
            .timer(false)
            .run();
        let (run_iterations, run_stop) = match &result {
            Ok(run) => {
                let state = run.state();
                let stop = match state.get_termination_reason() {
                    Some(TerminationReason::MaxItersReached) => Stop::MaxIterations,
                    Some(TerminationReason::SolverExit(_)) => Stop::LineSearchStalled,
                    _ => Stop::Converged,
                };
                (state.get_iter(), stop)
            }
            Err(_) => (0, Stop::LineSearchStalled),
        };
        drop(result);
        // A failed line search still counts the iteration it failed in.
        iterations = (iterations + run_iterations.max(1)).min(budget.max_iter);
        stop = run_stop;
        let improved =
            cache.borrow().best_value < start_value - budget.tol_cost * start_value.abs().max(1.0);
        if stop != Stop::LineSearchStalled || !improved {
            break;
        }
    }
    let cache = cache.into_inner();
    Ok(Minimum {
        parameters: cache.best_theta,
        value: cache.best_value,
        iterations,
        evaluations: cache.evaluations,
        stop,
    })
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Rosenbrock function.
    struct Rosenbrock;

    impl SmoothObjective for Rosenbrock {
        fn evaluate(&self, t: &[f64], g: &mut [f64]) -> f64 {
            let (a, b) = (1.0 - t[0], t[1] - t[0] * t[0]);
            g[0] = -2.0 * a - 400.0 * t[0] * b;
            g[1] = 200.0 * b;
            a * a + 100.0 * b * b
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let budget = Budget {
            max_iter: 500,
            tol_grad: 1e-10,
            tol_cost: 1e-16,
        };
        let min = minimise(&Rosenbrock, vec![-1.2, 1.0], budget, "test").unwrap();
        assert!(
            (min.parameters[0] - 1.0).abs() < 1e-4,
            "{:?}",
            min.parameters
        );
        assert!((min.parameters[1] - 1.0).abs() < 1e-4);
        assert!(min.value < 1e-8);
    }

    /// `1e4 t^2`, undefined (NaN) beyond |t| = 10: an unscaled first step `-g` from t = 1
    /// lands at t = -2e4.
    struct SteepWell;

    impl SmoothObjective for SteepWell {
        fn evaluate(&self, t: &[f64], g: &mut [f64]) -> f64 {
            if t[0].abs() > 10.0 {
                g[0] = f64::NAN;
                return f64::NAN;
            }
            g[0] = 2e4 * t[0];
            1e4 * t[0] * t[0]
        }
    }

    #[test]
    fn a_steep_start_takes_a_bounded_first_step() {
        let budget = Budget {
            max_iter: 50,
            tol_grad: 1e-8,
            tol_cost: 1e-16,
        };
        let min = minimise(&SteepWell, vec![1.0], budget, "test").unwrap();
        assert_eq!(min.stop, Stop::Converged, "{:?}", min.parameters);
        // Converged to the gradient tolerance: |2e4 t| <= 1e-8.
        assert!(min.parameters[0].abs() < 1e-11, "{:?}", min.parameters);
    }

    struct NotFinite;

    impl SmoothObjective for NotFinite {
        fn evaluate(&self, _: &[f64], _: &mut [f64]) -> f64 {
            f64::NAN
        }
    }

    #[test]
    fn a_non_finite_start_is_a_typed_error() {
        let budget = Budget {
            max_iter: 5,
            tol_grad: 1e-8,
            tol_cost: 1e-12,
        };
        assert!(matches!(
            minimise(&NotFinite, vec![0.0], budget, "test"),
            Err(BaselineError::Solver { stage: "test", .. })
        ));
    }
}
