//! SEDS (Khansari-Zadeh & Billard, IEEE T-RO 2011): a Gaussian mixture on `(x, xdot)` whose
//! regression is globally asymptotically stable at the target by construction, learned as
//! the original `SEDS_Solver.m` does: from an EM mixture deformed to satisfy the
//! constraints, by minimising the likelihood or the velocity MSE subject to
//! `A^k + A^k^T < 0` and `b^k = -A^k x*`.
//!
//! - `params.rs`: the parametrisation (constraints built in) and the mixture it describes;
//! - `objective.rs`: the two objectives with their analytic gradients;
//! - `model.rs`: the learned model and the check of its constraints.

mod model;
mod objective;
mod params;

use std::time::{Duration, Instant};

use cgmr_data::Demonstration;
use cgmr_gmm::GaussianMixture;

pub use model::SedsModel;

use crate::BaselineError;
use crate::optim::{Budget, SmoothObjective, Stop, minimise};
use crate::training::TrainingSet;
use objective::SedsProblem;
use params::Parametrisation;

/// What SEDS optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Objective {
    /// Mean negative log-likelihood of the joint `(x, xdot)` samples.
    Likelihood,
    /// Half the mean squared error of the GMR velocity prediction at the training positions.
    Mse,
}

/// Where SEDS starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Initialisation {
    /// The original's `initialize_SEDS`: the EM mixture with every covariance reduced to
    /// its diagonal and the cross block `Sigma_xdot x` to `-|diag|`, so every slope is
    /// diagonal and negative (`A^k = -diag(|Sigma_xdot x ii| / Sigma_xx ii)`).
    Original,
    /// Ours: the EM mixture with the symmetric part of each slope projected onto the
    /// stable set (its eigenvalues capped at `-2 eps`), skew parts and covariances kept.
    Projected,
}

/// Default L-BFGS iteration budget of [`SedsConfig`] (the original's demonstration scripts
/// use 500).
pub const DEFAULT_SEDS_MAX_ITER: u64 = 500;

/// Default `eps` of [`SedsConfigBuilder::stability_margin`]: a numerical tolerance for the
/// strict constraint `A^k + A^k^T < 0`, not a margin. In scaled units (see there) it
/// forces `A^k + A^k^T <= -2e-6 v_rms / d_rms I`; the original accepts eigenvalues up to
/// its solver's constraint tolerance, `1e-12` in the data's units. This one is large
/// enough that the regression's recomputed slopes keep a negative eigenvalue after rounding
/// (checked by [`SedsModel::verify_constraints`]).
pub const SEDS_CONSTRAINT_TOLERANCE: f64 = 1e-6;

/// Settings of SEDS learning. Build with [`SedsConfig::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct SedsConfig {
    objective: Objective,
    initialisation: Initialisation,
    max_iter: u64,
    tolerance: f64,
    margin: f64,
}

/// Builder of [`SedsConfig`]. Defaults: [`Objective::Likelihood`] (the original's code
/// defaults to the MSE; name the objective when it matters),
/// [`Initialisation::Original`], [`DEFAULT_SEDS_MAX_ITER`] iterations, gradient tolerance
/// `1e-6`, stability margin [`SEDS_CONSTRAINT_TOLERANCE`] (the original formulation).
#[derive(Clone, Debug)]
pub struct SedsConfigBuilder {
    config: SedsConfig,
}

impl SedsConfig {
    /// Starts from the defaults.
    pub fn builder() -> SedsConfigBuilder {
        SedsConfigBuilder {
            config: SedsConfig {
                objective: Objective::Likelihood,
                initialisation: Initialisation::Original,
                max_iter: DEFAULT_SEDS_MAX_ITER,
                tolerance: 1e-6,
                margin: SEDS_CONSTRAINT_TOLERANCE,
            },
        }
    }

    /// Back to a builder with these settings.
    pub fn to_builder(&self) -> SedsConfigBuilder {
        SedsConfigBuilder {
            config: self.clone(),
        }
    }

    /// The objective.
    pub fn objective(&self) -> Objective {
        self.objective
    }

    /// The stability margin `eps` (scaled units).
    pub fn stability_margin(&self) -> f64 {
        self.margin
    }

    /// Learns a SEDS model from demonstrations (rows `[x, xdot]`, as given: subsample them
    /// first if wanted), starting from `initial`, a mixture on `(x, xdot)` such as the EM/BIC
    /// solution, made feasible as [`Initialisation`] says. The target is the mean of the
    /// demonstrations' last points. The result is verified with
    /// [`SedsModel::verify_constraints`] before it is returned.
    ///
    /// # Errors
    /// [`BaselineError::NoDemonstrations`], [`BaselineError::DemonstrationDimension`],
    /// [`BaselineError::DegenerateData`], [`BaselineError::DimensionMismatch`] if
    /// `initial` is not on `2 m` dimensions, [`BaselineError::SingularInitialCovariance`],
    /// [`BaselineError::Solver`] if the objective is not finite at the start,
    /// [`BaselineError::Gmm`] if the learned mixture cannot be built, and the constraint
    /// errors of [`SedsModel::verify_constraints`].
    pub fn learn(
        &self,
        demos: &[Demonstration],
        initial: &GaussianMixture,
    ) -> Result<(SedsModel, SedsReport), BaselineError> {
        let start = Instant::now();
        let set = TrainingSet::from_demos(demos)?;
        let m = set.dim;
        if initial.dim() != 2 * m {
            return Err(BaselineError::DimensionMismatch {
                what: "initial mixture dimension (positions and velocities)",
                expected: 2 * m,
                actual: initial.dim(),
            });
        }
        let param = Parametrisation::new(m, initial.n_components(), self.margin);
        let theta0 = param.initial_parameters(initial, &set, self.initialisation)?;
        let problem = SedsProblem::new(&set, param, self.objective);
        let mut scratch = vec![0.0; theta0.len()];
        let initial_value = problem.evaluate(&theta0, &mut scratch);
        let budget = Budget {
            max_iter: self.max_iter,
            tol_grad: self.tolerance,
            tol_cost: 1e-12,
        };
        let minimum = minimise(&problem, theta0, budget, "SEDS")?;
        let mixture = problem.param.mixture(&minimum.parameters, &set)?;
        let model = SedsModel::new(mixture.regression(m)?, set.target.clone())?;
        let max_eigenvalue = model.verify_constraints()?;
        let report = SedsReport {
            objective: self.objective,
            n_components: model.gmr().n_components(),
            n_samples: set.len(),
            initial_value,
            final_value: minimum.value,
            iterations: minimum.iterations,
            evaluations: minimum.evaluations,
            stop: minimum.stop,
            max_eigenvalue,
            wall_time: start.elapsed(),
        };
        Ok((model, report))
    }
}

impl SedsConfigBuilder {
    /// The objective to minimise.
    pub fn objective(mut self, objective: Objective) -> Self {
        self.config.objective = objective;
        self
    }

    /// Where the optimisation starts.
    pub fn initialisation(mut self, initialisation: Initialisation) -> Self {
        self.config.initialisation = initialisation;
        self
    }

    /// L-BFGS iteration budget (0 keeps the feasible initial mixture).
    pub fn max_iter(mut self, max_iter: u64) -> Self {
        self.config.max_iter = max_iter;
        self
    }

    /// Gradient-norm tolerance at which L-BFGS stops.
    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.config.tolerance = tolerance;
        self
    }

    /// `eps` in `A^k + A^k^T <= -2 eps I`, in scaled units (positions divided by their RMS
    /// distance `d_rms` to the target, velocities by their RMS speed `v_rms`): then
    /// `|x - x*|` shrinks at least like `exp(-eps t / T)`, `T = d_rms / v_rms` the
    /// demonstrations' time scale. The default, [`SEDS_CONSTRAINT_TOLERANCE`], is the
    /// original formulation; a margin such as `0.3` (this crate's former default) is not
    /// SEDS but trades accuracy for a guaranteed rate of convergence.
    pub fn stability_margin(mut self, margin: f64) -> Self {
        self.config.margin = margin;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`BaselineError::InvalidSetting`] for a tolerance or margin that is not finite and
    /// positive.
    pub fn build(self) -> Result<SedsConfig, BaselineError> {
        let c = &self.config;
        if !(c.tolerance.is_finite() && c.tolerance > 0.0) {
            return Err(BaselineError::InvalidSetting {
                name: "tolerance",
                value: c.tolerance,
                expected: "finite and positive",
            });
        }
        if !(c.margin.is_finite() && c.margin > 0.0) {
            return Err(BaselineError::InvalidSetting {
                name: "stability_margin",
                value: c.margin,
                expected: "finite and positive",
            });
        }
        Ok(self.config)
    }
}

/// What a SEDS optimisation did.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct SedsReport {
    /// The objective optimised.
    pub objective: Objective,
    /// Number of components of the learned model: the initial mixture's, less any whose
    /// prior the optimiser drove below `1e-9` (dropped, as they no longer act).
    pub n_components: usize,
    /// Number of training samples.
    pub n_samples: usize,
    /// Objective at the feasible initial mixture (scaled units).
    pub initial_value: f64,
    /// Objective at the result (scaled units).
    pub final_value: f64,
    /// L-BFGS iterations (0 if the line search stalled, see `stop`).
    pub iterations: u64,
    /// Objective-and-gradient evaluations.
    pub evaluations: u64,
    /// Why the optimiser stopped.
    pub stop: Stop,
    /// Largest eigenvalue of `A^k + A^k^T` over the components, verified on the result.
    pub max_eigenvalue: f64,
    /// Wall-clock time of [`SedsConfig::learn`] (excluding the initial mixture's EM).
    pub wall_time: Duration,
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_data::Demonstration;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Three demonstrations of an inward spiral (shared by the SEDS unit tests).
    pub(super) fn spiral_demos() -> Vec<Demonstration> {
        (0..3)
            .map(|i| {
                let times: Vec<f64> = (0..60).map(|j| j as f64 * 0.05).collect();
                let positions = times
                    .iter()
                    .flat_map(|t| {
                        let s = (-1.2 * t).exp();
                        [
                            s * (8.0 + i as f64) * (1.5 * t).cos(),
                            s * 6.0 * (1.5 * t).sin(),
                        ]
                    })
                    .collect();
                Demonstration::from_positions(times, positions, 2).unwrap()
            })
            .collect()
    }

    #[test]
    fn every_parameter_vector_gives_a_stable_mixture() {
        let set = TrainingSet::from_demos(&spiral_demos()).unwrap();
        let param = Parametrisation::new(2, 3, 1e-3);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let theta: Vec<f64> = (0..param.n_parameters())
            .map(|_| rng.random_range(-0.8..0.8))
            .collect();
        let mixture = param.mixture(&theta, &set).unwrap();
        let model = SedsModel::new(mixture.regression(2).unwrap(), set.target.clone()).unwrap();
        let worst = model.verify_constraints().unwrap();
        // The margin in data units is 2 eps v_rms / d_rms; rounding of the recomputed slope
        // is far below the 0.1% allowed.
        assert!(worst <= -2e-3 * set.speed_scale / set.length_scale * 0.999);
    }

    #[test]
    fn builder_rejects_bad_settings() {
        assert!(matches!(
            SedsConfig::builder().tolerance(0.0).build(),
            Err(BaselineError::InvalidSetting {
                name: "tolerance",
                ..
            })
        ));
        assert!(matches!(
            SedsConfig::builder().stability_margin(f64::NAN).build(),
            Err(BaselineError::InvalidSetting {
                name: "stability_margin",
                ..
            })
        ));
        let config = SedsConfig::builder()
            .objective(Objective::Mse)
            .build()
            .unwrap();
        assert_eq!(config.objective(), Objective::Mse);
        assert_eq!(config.stability_margin(), SEDS_CONSTRAINT_TOLERANCE);
        assert_eq!(config.to_builder().build().unwrap(), config);
    }
}
