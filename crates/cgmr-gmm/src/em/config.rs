//! EM settings: the validated configuration, its builder, and the report of a fit.

use super::standardise::Scaling;
use crate::GmmError;

/// How the initial responsibilities are chosen.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Init {
    /// k-means++ seeding then Lloyd iterations; hard labels (scikit-learn's default). Each
    /// restart `r` draws from `ChaCha8Rng::seed_from_u64(seed + r)`.
    #[default]
    KMeans,
    /// Deterministic, as SEDS initialises: the rows are consecutive demonstrations in time
    /// order with these lengths, and component `k` starts from the `k`-th of `K` equal time
    /// segments of every demonstration. Every length must be at least `K`, and they must add
    /// up to the number of samples. Restarts would be identical, so only one is run.
    TimeSegments {
        /// Number of samples of each demonstration, in the order of the rows.
        lengths: Vec<usize>,
    },
}

/// The most EM iterations one fit may run, over all restarts (`max_iter x n_init`): a
/// million is ten thousand times scikit-learn's default (100 iterations, one start), and
/// keeps a fit's work bounded by the data's size whatever the settings say.
pub const MAX_EM_ITERATIONS: usize = 1_000_000;

/// Validated EM settings; build one with [`EmConfig::builder`].
///
/// Defaults: `tol = 1e-3`, `reg_covar = 1e-6`, `max_iter = 100`, `n_init = 1`, k-means
/// initialisation (scikit-learn's values), seed 0, and [`Scaling::PerDimension`].
///
/// **Standardisation** (on by default, see [`Scaling`]) fits on the data with every
/// dimension shifted to mean 0 and scaled to standard deviation 1 (or, with
/// [`Scaling::Groups`], one scale per group of dimensions), then maps the mixture back exactly
/// ([`GaussianMixture::map_affine`](crate::GaussianMixture::map_affine)). `reg_covar` then
/// means a fraction of each dimension's variance and k-means weighs every dimension alike,
/// so the fit does not depend on the data's units: data mapped by `x -> s x + o` (per
/// dimension, any `s > 0`; per group for groups) gives the same mixture mapped the same way,
/// up to rounding.
/// That is why it is the default: a fixed `reg_covar` in data units swamps data at a scale
/// of `1e-9` and is lost in data at `1e6`. With [`Scaling::None`] the fit is scikit-learn's
/// `GaussianMixture(covariance_type="full")` step for step (`reg_covar` in data units), as
/// a like-for-like comparison with it needs. The reported log-likelihoods are always those
/// of the returned mixture on the data as given.
#[derive(Clone, Debug, PartialEq)]
pub struct EmConfig {
    pub(super) n_components: usize,
    pub(super) tol: f64,
    pub(super) reg_covar: f64,
    pub(super) max_iter: usize,
    pub(super) n_init: usize,
    pub(super) seed: u64,
    pub(super) init: Init,
    pub(super) scaling: Scaling,
}

/// Builder of an [`EmConfig`]; nothing is checked until [`EmConfigBuilder::build`].
#[derive(Clone, Debug)]
#[must_use]
pub struct EmConfigBuilder {
    config: EmConfig,
}

impl EmConfigBuilder {
    /// Stop when the mean log-likelihood per sample changes by less than this (> 0).
    pub fn tol(mut self, tol: f64) -> Self {
        self.config.tol = tol;
        self
    }

    /// Added to every covariance diagonal (>= 0); keeps covariances positive definite. With
    /// standardisation (the default) it is relative to each dimension's variance, otherwise
    /// in the data's units squared.
    pub fn reg_covar(mut self, reg_covar: f64) -> Self {
        self.config.reg_covar = reg_covar;
        self
    }

    /// Maximum number of EM iterations per restart (>= 1).
    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.config.max_iter = max_iter;
        self
    }

    /// Number of restarts (>= 1); the best lower bound wins.
    pub fn n_init(mut self, n_init: usize) -> Self {
        self.config.n_init = n_init;
        self
    }

    /// Seed of the first restart's random generator.
    pub fn seed(mut self, seed: u64) -> Self {
        self.config.seed = seed;
        self
    }

    /// The initialisation.
    pub fn init(mut self, init: Init) -> Self {
        self.config.init = init;
        self
    }

    /// How the data are scaled before fitting (see [`EmConfig`]): per dimension by default,
    /// [`Scaling::None`] for scikit-learn's exact semantics.
    pub fn scaling(mut self, scaling: Scaling) -> Self {
        self.config.scaling = scaling;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`GmmError::NoComponents`] for `K = 0`; [`GmmError::InvalidConfig`] for a `tol` that
    /// is not finite and positive, a `reg_covar` that is not finite and non-negative, or a
    /// zero `max_iter` or `n_init`, or more than [`MAX_EM_ITERATIONS`] iterations in all
    /// (`max_iter x n_init`); [`GmmError::SegmentTooShort`] for a time segmentation with
    /// a demonstration shorter than `K` (or none at all, reported as demonstration 0 of
    /// length 0); [`GmmError::SegmentLengthsOverflow`] if its lengths add up to more than
    /// `usize::MAX`.
    ///
    /// `K` is checked against the data (and [`MAX_COMPONENTS`](crate::MAX_COMPONENTS)) when
    /// fitting, before anything sized by `K` is allocated.
    pub fn build(self) -> Result<EmConfig, GmmError> {
        let c = self.config;
        if c.n_components == 0 {
            return Err(GmmError::NoComponents);
        }
        if !(c.tol.is_finite() && c.tol > 0.0) {
            return Err(GmmError::InvalidConfig {
                parameter: "tol",
                value: c.tol,
            });
        }
        if !(c.reg_covar.is_finite() && c.reg_covar >= 0.0) {
            return Err(GmmError::InvalidConfig {
                parameter: "reg_covar",
                value: c.reg_covar,
            });
        }
        if c.max_iter == 0 {
            return Err(GmmError::InvalidConfig {
                parameter: "max_iter",
                value: 0.0,
            });
        }
        if c.n_init == 0 {
            return Err(GmmError::InvalidConfig {
                parameter: "n_init",
                value: 0.0,
            });
        }
        if c.max_iter.saturating_mul(c.n_init) > MAX_EM_ITERATIONS {
            return Err(GmmError::InvalidConfig {
                parameter: "max_iter x n_init",
                value: c.max_iter as f64 * c.n_init as f64,
            });
        }
        if let Init::TimeSegments { lengths } = &c.init {
            if lengths.is_empty() {
                return Err(GmmError::SegmentTooShort {
                    demonstration: 0,
                    length: 0,
                    components: c.n_components,
                });
            }
            if let Some((demonstration, &length)) = lengths
                .iter()
                .enumerate()
                .find(|(_, l)| **l < c.n_components)
            {
                return Err(GmmError::SegmentTooShort {
                    demonstration,
                    length,
                    components: c.n_components,
                });
            }
            segment_total(lengths)?;
        }
        Ok(c)
    }
}

/// What happened during a fit.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct FitReport {
    /// EM iterations of the winning restart.
    pub iterations: usize,
    /// Whether the winning restart met `tol` before `max_iter`.
    pub converged: bool,
    /// Mean log-likelihood per sample of the returned model.
    pub mean_log_likelihood: f64,
    /// The winning restart's last lower bound (scikit-learn's `lower_bound_`): the mean
    /// log-likelihood before the last M-step.
    pub lower_bound: f64,
    /// The winning restart's lower bound at every iteration. It never decreases for
    /// `reg_covar = 0` (the M-step is then exact) except where a component was re-seeded.
    pub lower_bound_history: Vec<f64>,
    /// Index of the winning restart.
    pub best_init: usize,
    /// Components re-seeded during the winning restart, one entry per re-seed.
    pub reseeded: Vec<usize>,
}

impl EmConfig {
    /// Starts a configuration for `n_components` components with the defaults above.
    pub fn builder(n_components: usize) -> EmConfigBuilder {
        EmConfigBuilder {
            config: EmConfig {
                n_components,
                tol: 1e-3,
                reg_covar: 1e-6,
                max_iter: 100,
                n_init: 1,
                seed: 0,
                init: Init::KMeans,
                scaling: Scaling::PerDimension,
            },
        }
    }

    /// A builder holding these settings, to change some of them.
    pub fn to_builder(&self) -> EmConfigBuilder {
        EmConfigBuilder {
            config: self.clone(),
        }
    }

    /// A builder holding these settings with another `K` (for model selection).
    pub(crate) fn builder_with_components(&self, n_components: usize) -> EmConfigBuilder {
        let mut config = self.clone();
        config.n_components = n_components;
        EmConfigBuilder { config }
    }

    /// Number of components `K`.
    pub fn n_components(&self) -> usize {
        self.n_components
    }

    /// Convergence tolerance on the mean log-likelihood per sample.
    pub fn tol(&self) -> f64 {
        self.tol
    }

    /// Covariance regularisation.
    pub fn reg_covar(&self) -> f64 {
        self.reg_covar
    }

    /// Maximum number of iterations per restart.
    pub fn max_iter(&self) -> usize {
        self.max_iter
    }

    /// Number of restarts.
    pub fn n_init(&self) -> usize {
        self.n_init
    }

    /// Seed of the first restart.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The initialisation.
    pub fn init(&self) -> &Init {
        &self.init
    }

    /// How the data are scaled before fitting.
    pub fn scaling(&self) -> &Scaling {
        &self.scaling
    }
}

/// The sum of time-segment lengths, checked.
pub(super) fn segment_total(lengths: &[usize]) -> Result<usize, GmmError> {
    lengths
        .iter()
        .try_fold(0usize, |total, &l| total.checked_add(l))
        .ok_or(GmmError::SegmentLengthsOverflow)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_rejects_bad_settings() {
        assert!(matches!(
            EmConfig::builder(0).build(),
            Err(GmmError::NoComponents)
        ));
        for (builder, name) in [
            (EmConfig::builder(2).tol(0.0), "tol"),
            (EmConfig::builder(2).tol(f64::NAN), "tol"),
            (EmConfig::builder(2).reg_covar(-1e-9), "reg_covar"),
            (EmConfig::builder(2).reg_covar(f64::INFINITY), "reg_covar"),
            (EmConfig::builder(2).max_iter(0), "max_iter"),
            (EmConfig::builder(2).n_init(0), "n_init"),
            // Work without bound: a fit may not run more than a million iterations in all.
            (
                EmConfig::builder(2).max_iter(usize::MAX),
                "max_iter x n_init",
            ),
            (
                EmConfig::builder(2).max_iter(1001).n_init(1000),
                "max_iter x n_init",
            ),
        ] {
            match builder.build() {
                Err(GmmError::InvalidConfig { parameter, .. }) => assert_eq!(parameter, name),
                other => panic!("{name}: {other:?}"),
            }
        }
        let short = EmConfig::builder(3)
            .init(Init::TimeSegments {
                lengths: vec![5, 2],
            })
            .build();
        assert!(matches!(
            short,
            Err(GmmError::SegmentTooShort {
                demonstration: 1,
                length: 2,
                components: 3
            })
        ));
        // Issue 11 item 6: lengths whose sum wraps.
        let wrapping = EmConfig::builder(2)
            .init(Init::TimeSegments {
                lengths: vec![usize::MAX, 451],
            })
            .build();
        assert!(
            matches!(wrapping, Err(GmmError::SegmentLengthsOverflow)),
            "{wrapping:?}"
        );
    }
}
