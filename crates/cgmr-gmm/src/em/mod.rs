//! Expectation-maximisation for full-covariance Gaussian mixtures.
//!
//! By default the fit runs on the data standardised per dimension and maps the mixture back
//! (see [`EmConfig`]), so that it does not depend on the data's units. On the data it runs
//! on, the iteration is scikit-learn's `GaussianMixture(covariance_type="full")`, step for
//! step, so that fits can be compared like for like (with standardisation off, exactly):
//!
//! * initial responsibilities are one-hot labels (from k-means, or from time segments),
//!   turned into parameters by one M-step;
//! * each iteration runs an E-step on the current parameters, whose mean log-likelihood per
//!   sample is the *lower bound* of that iteration, then an M-step;
//! * the loop stops when the lower bound changed by less than `tol` in absolute value (the
//!   first iteration compares with `-inf`, so it never stops there), or after `max_iter`
//!   iterations;
//! * among `n_init` restarts, the one with the largest final lower bound wins (the first one
//!   on ties);
//! * the M-step adds `10 * f64::EPSILON` to every component's responsibility mass and
//!   `reg_covar` to every covariance diagonal.
//!
//! The model returned holds the parameters after the last M-step; its mean log-likelihood,
//! from one closing E-step, is [`FitReport::mean_log_likelihood`] (what scikit-learn's
//! `score` returns and its BIC uses), while [`FitReport::lower_bound`] is scikit-learn's
//! `lower_bound_`, one M-step behind.
//!
//! A component whose responsibility mass falls below `10 * f64::EPSILON * n` or whose
//! regularised covariance is not positive definite is *re-seeded* (scikit-learn would carry
//! it on with a near-zero weight): its mean moves to the sample the mixture explains worst,
//! its covariance becomes the pooled covariance of the data, its weight `1 / n`. Re-seeds are
//! listed in [`FitReport::reseeded`]; a component that needs more than
//! [`MAX_RESEEDS_PER_COMPONENT`] of them in one restart, or any collapse when even the pooled
//! covariance is singular (identical samples with `reg_covar = 0`), is reported as
//! [`GmmError::CollapsedComponent`]. No NaN can leave a fit.
//!
//! The E- and M-steps are plain loops on flat arrays: at `d = 4` a triangular solve is ten
//! multiply-adds, far below the per-call overhead of a general matrix library, so faer is
//! not used here. All buffers live in a workspace allocated once per fit (once per sweep in
//! model selection).

mod config;
mod driver;
mod kernels;
mod standardise;
mod workspace;

pub use config::{EmConfig, EmConfigBuilder, FitReport, Init, MAX_EM_ITERATIONS};
pub(crate) use driver::{Prepared, check_components_for, validate_data};

pub use standardise::Scaling;
pub use workspace::MAX_RESEEDS_PER_COMPONENT;
pub(crate) use workspace::Workspace;
