//! SEDS-II / CLF-DM (Khansari-Zadeh & Billard, RAS 2014), part 1: the control Lyapunov
//! function, a weighted sum of asymmetric quadratic functions ([`Wsaqf`]), learned from the
//! demonstrations as the original `learnEnergy.m` does.
//!
//! The objective is the original's: over the samples, `psi^2` where `psi > 0` and
//! `-w psi^2` where `psi < 0` (`w = 1e-4`), `psi = grad V(x)^T xdot / (|grad V| |xdot|)` the
//! cosine between the energy's gradient and the demonstrated velocity; its constraints
//! (symmetric parts of trace 1 with eigenvalues at least `tol`, non-negative priors) are
//! built into the parametrisation (`problem.rs`).

mod energy;
mod problem;

use std::time::{Duration, Instant};

use cgmr_data::Demonstration;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use energy::Wsaqf;

use crate::BaselineError;
use crate::clfdm::Correction;
use crate::optim::{Budget, Stop, minimise};
use crate::training::TrainingSet;
use problem::ClfProblem;

/// Default `rho0` of the run-time correction as a fraction of the demonstrations' RMS
/// speed (`rho0` is a speed, see [`Correction`]). `0.04` gives the original's `rho0 = 1`
/// mm/s on the median LASA motion (RMS speed 23.5 mm/s).
pub const DEFAULT_RHO0_RELATIVE: f64 = 0.04;
/// Default `kappa0` of the run-time correction times the squared RMS distance of the
/// demonstrations to the target (`kappa0` is an inverse squared length): `1 / (0.1 c)^2`.
/// It gives `kappa0 = 0.11` per mm^2 on the median LASA motion (RMS distance 29.6 mm),
/// the original's `0.1`.
pub const DEFAULT_KAPPA0_RELATIVE: f64 = 100.0;
/// Default lower bound of the eigenvalues of every `P^l`'s symmetric part, whose trace is
/// 1 (the original's `tol_mat_bias`, as its demonstration scripts set it; its code's
/// fallback is `1e-15`). In `m` dimensions it must be below `1 / m`.
pub const DEFAULT_EIGENVALUE_FLOOR: f64 = 0.1;
/// Default iteration budget (the original's demonstration scripts use 500).
pub const DEFAULT_CLF_MAX_ITER: u64 = 500;

/// Settings of CLF learning and of the run-time correction. Build with
/// [`ClfConfig::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClfConfig {
    asymmetric_parts: usize,
    rho0: Option<f64>,
    kappa0: Option<f64>,
    eigenvalue_floor: f64,
    max_iter: u64,
    restarts: usize,
    seed: u64,
}

/// Builder of [`ClfConfig`]. Defaults: no asymmetric part (CLF0); `rho0` and `kappa0`
/// derived from the data ([`DEFAULT_RHO0_RELATIVE`], [`DEFAULT_KAPPA0_RELATIVE`]);
/// eigenvalue floor [`DEFAULT_EIGENVALUE_FLOOR`]; [`DEFAULT_CLF_MAX_ITER`] iterations; one
/// start, the original's deterministic one; seed 0.
#[derive(Clone, Debug)]
pub struct ClfConfigBuilder {
    config: ClfConfig,
}

impl ClfConfig {
    /// Starts from the defaults.
    pub fn builder() -> ClfConfigBuilder {
        ClfConfigBuilder {
            config: ClfConfig {
                asymmetric_parts: 0,
                rho0: None,
                kappa0: None,
                eigenvalue_floor: DEFAULT_EIGENVALUE_FLOOR,
                max_iter: DEFAULT_CLF_MAX_ITER,
                restarts: 1,
                seed: 0,
            },
        }
    }

    /// Back to a builder with these settings.
    pub fn to_builder(&self) -> ClfConfigBuilder {
        ClfConfigBuilder {
            config: self.clone(),
        }
    }

    /// Number of asymmetric parts `L`.
    pub fn asymmetric_parts(&self) -> usize {
        self.asymmetric_parts
    }

    /// Learns a WSAQF from demonstrations (as given: subsample them first if wanted); the
    /// target is the mean of their last points. Samples at the target or at rest carry no
    /// direction and contribute nothing. The report carries the run-time correction in the
    /// data's units ([`ClfReport::correction`]).
    ///
    /// # Errors
    /// [`BaselineError::NoDemonstrations`], [`BaselineError::DemonstrationDimension`],
    /// [`BaselineError::DegenerateData`], [`BaselineError::TooFewSamples`] (fewer usable
    /// samples than parameters), [`BaselineError::InvalidSetting`] if the eigenvalue floor
    /// times the dimension is not below 1 or a derived `rho0` / `kappa0` is not finite,
    /// [`BaselineError::Solver`], [`BaselineError::IndefiniteEnergy`] if the result fails
    /// its own check.
    pub fn learn(&self, demos: &[Demonstration]) -> Result<(Wsaqf, ClfReport), BaselineError> {
        let start = Instant::now();
        let set = TrainingSet::from_demos(demos)?;
        if set.dim as f64 * self.eigenvalue_floor >= 1.0 {
            return Err(BaselineError::InvalidSetting {
                name: "eigenvalue_floor",
                value: self.eigenvalue_floor,
                expected: "below 1 / dimension (the symmetric parts have trace 1)",
            });
        }
        let correction = Correction::new(
            self.rho0.unwrap_or(DEFAULT_RHO0_RELATIVE * set.speed_scale),
            self.kappa0
                .unwrap_or(DEFAULT_KAPPA0_RELATIVE / (set.length_scale * set.length_scale)),
        )?;
        let problem = ClfProblem::new(&set, self.asymmetric_parts, self.eigenvalue_floor);
        let needed = problem.n_parameters().max(1);
        if problem.n < needed {
            return Err(BaselineError::TooFewSamples {
                usable: problem.n,
                needed,
            });
        }
        let budget = Budget {
            max_iter: self.max_iter,
            tol_grad: 1e-7,
            tol_cost: 1e-12,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut best: Option<crate::optim::Minimum> = None;
        let (mut iterations, mut evaluations) = (0, 0);
        for restart in 0..self.restarts {
            let theta0 = problem.initial_parameters(restart, &mut rng);
            let minimum = minimise(&problem, theta0, budget, "CLF")?;
            iterations += minimum.iterations;
            evaluations += minimum.evaluations;
            if best.as_ref().is_none_or(|b| minimum.value < b.value) {
                best = Some(minimum);
            }
        }
        let best = best.ok_or(BaselineError::InvalidSetting {
            name: "restarts",
            value: 0.0,
            expected: "at least 1",
        })?;
        let violations = problem.violation_fraction(&best.parameters);
        let energy = problem.energy(&best.parameters, &set)?;
        let report = ClfReport {
            asymmetric_parts: self.asymmetric_parts,
            restarts: self.restarts,
            n_samples: problem.n,
            objective: best.value,
            violation_fraction: violations,
            iterations,
            evaluations,
            stop: best.stop,
            correction,
            wall_time: start.elapsed(),
        };
        Ok((energy, report))
    }
}

impl ClfConfigBuilder {
    /// Number of asymmetric parts `L` (0 for CLF0, 3 for CLF3).
    pub fn asymmetric_parts(mut self, parts: usize) -> Self {
        self.config.asymmetric_parts = parts;
        self
    }

    /// `rho0` of the run-time correction, a speed in the data's units (length per second):
    /// where the regression stalls, the corrected field moves at about `rho0`. The original
    /// uses 1 ([`ORIGINAL_RHO0`](crate::ORIGINAL_RHO0), mm/s on LASA). Default: derived
    /// from the data, [`DEFAULT_RHO0_RELATIVE`] times the RMS speed.
    pub fn rho0(mut self, rho0: f64) -> Self {
        self.config.rho0 = Some(rho0);
        self
    }

    /// `kappa0` of the run-time correction, an inverse squared length in the data's units.
    /// The original uses 0.1 ([`ORIGINAL_KAPPA0`](crate::ORIGINAL_KAPPA0), per mm^2 on
    /// LASA). Default: derived from the data, [`DEFAULT_KAPPA0_RELATIVE`] over the squared
    /// RMS distance to the target.
    pub fn kappa0(mut self, kappa0: f64) -> Self {
        self.config.kappa0 = Some(kappa0);
        self
    }

    /// Lower bound `tol` of the eigenvalues of the symmetric part of every `P^l` (trace 1):
    /// the original's `tol_mat_bias`. Must be positive and, at learning time, below
    /// `1 / dimension`.
    pub fn eigenvalue_floor(mut self, floor: f64) -> Self {
        self.config.eigenvalue_floor = floor;
        self
    }

    /// L-BFGS iteration budget per start.
    pub fn max_iter(mut self, max_iter: u64) -> Self {
        self.config.max_iter = max_iter;
        self
    }

    /// Number of starts: the first is the original's deterministic one (`P^l = I`,
    /// `mu^l = 0`, uniform priors), the others the original's random one, seeded. The best
    /// objective wins.
    pub fn restarts(mut self, restarts: usize) -> Self {
        self.config.restarts = restarts;
        self
    }

    /// Seed of the random restarts.
    pub fn seed(mut self, seed: u64) -> Self {
        self.config.seed = seed;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`BaselineError::InvalidSetting`] for `rho0` or `kappa0` not finite and
    /// non-negative, an eigenvalue floor not finite and positive, or zero restarts.
    pub fn build(self) -> Result<ClfConfig, BaselineError> {
        let c = &self.config;
        Correction::new(c.rho0.unwrap_or(0.0), c.kappa0.unwrap_or(0.0))?;
        if !(c.eigenvalue_floor.is_finite() && c.eigenvalue_floor > 0.0) {
            return Err(BaselineError::InvalidSetting {
                name: "eigenvalue_floor",
                value: c.eigenvalue_floor,
                expected: "finite and positive",
            });
        }
        if c.restarts == 0 {
            return Err(BaselineError::InvalidSetting {
                name: "restarts",
                value: 0.0,
                expected: "at least 1",
            });
        }
        Ok(self.config)
    }
}

/// What a CLF optimisation did.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct ClfReport {
    /// Number of asymmetric parts.
    pub asymmetric_parts: usize,
    /// Number of starts.
    pub restarts: usize,
    /// Samples used (neither at the target nor at rest).
    pub n_samples: usize,
    /// Best objective value (mean over the samples, plus the gauge term).
    pub objective: f64,
    /// Fraction of the samples whose velocity increases the learned energy (`psi > 0`).
    pub violation_fraction: f64,
    /// L-BFGS iterations over all starts.
    pub iterations: u64,
    /// Objective-and-gradient evaluations over all starts (the gradient is analytic).
    pub evaluations: u64,
    /// Why the best start's optimiser stopped.
    pub stop: Stop,
    /// The run-time correction, in the data's units: the configured `rho0` and `kappa0`,
    /// or the ones derived from these demonstrations.
    pub correction: Correction,
    /// Wall-clock time of [`ClfConfig::learn`].
    pub wall_time: Duration,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_validates() {
        let config = ClfConfig::builder().build().unwrap();
        assert_eq!(config.restarts, 1);
        assert_eq!(config.to_builder().build().unwrap(), config);
        assert!(matches!(
            ClfConfig::builder().rho0(-1.0).build(),
            Err(BaselineError::InvalidSetting { name: "rho0", .. })
        ));
        assert!(matches!(
            ClfConfig::builder().kappa0(f64::INFINITY).build(),
            Err(BaselineError::InvalidSetting { name: "kappa0", .. })
        ));
        assert!(matches!(
            ClfConfig::builder().restarts(0).build(),
            Err(BaselineError::InvalidSetting {
                name: "restarts",
                ..
            })
        ));
        assert!(matches!(
            ClfConfig::builder().eigenvalue_floor(0.0).build(),
            Err(BaselineError::InvalidSetting {
                name: "eigenvalue_floor",
                ..
            })
        ));
    }
}
