//! # cgmr-gmm
//!
//! Gaussian mixture models with full covariances in any dimension, fitted by EM, selected by
//! BIC/AIC, and turned into Gaussian mixture regression (GMR): the velocity field
//! `f(x) = sum_k h^k(x) (A^k x + b^k)` of the C-GMR paper (its equation (1) and Table 1).
//!
//! Densities and responsibilities are computed in log space (log-sum-exp), so they stay
//! finite and meaningful arbitrarily far from the data. Per-point GMR prediction works on
//! precomputed flat arrays and allocates nothing.
//!
//! Where things are:
//! - [`GaussianMixture`]: parameters, validation (dimension and `K` capped at [`MAX_DIM`]
//!   and [`MAX_COMPONENTS`]), densities, responsibilities, [`GaussianMixture::map_affine`].
//! - [`EmConfig`]: EM (scikit-learn's iteration; on standardised data by default, so fits do
//!   not depend on the data's units), [`FitReport`].
//! - [`select_components`] and [`SelectionConfig`]: BIC/AIC sweeps over `K`, optionally
//!   stopping early; [`ModelSelection::best_at_upper_bound`] flags a range that was too short.
//! - [`Gmr`]: the regression, [`GmrScratch`] its per-point memory.
//! - [`io`]: model files; [`MixtureParameters`] and [`GmrParameters`] are the unvalidated
//!   forms that files hold, validated by `from_parameters` with typed errors.
//!
//! ```
//! use cgmr_gmm::GaussianMixture;
//!
//! // One component in (x, xdot) space with xdot = -2 x exactly on the mean line.
//! let mixture = GaussianMixture::new(
//!     2,
//!     vec![1.0],
//!     vec![1.0, -2.0],
//!     vec![1.0, -2.0, -2.0, 4.5],
//! )?;
//! let gmr = mixture.regression(1)?;
//! let mut scratch = gmr.scratch();
//! let mut velocity = [0.0];
//! gmr.predict(&[3.0], &mut velocity, &mut scratch);
//! assert!((velocity[0] - -6.0).abs() < 1e-12);
//! # Ok::<(), cgmr_gmm::GmmError>(())
//! ```
#![warn(missing_docs)]

mod em;
mod error;
mod gmr;
pub mod io;
mod kmeans;
mod linalg;
mod mixture;
mod select;
mod simd;

pub use em::{
    EmConfig, EmConfigBuilder, FitReport, Init, MAX_EM_ITERATIONS, MAX_RESEEDS_PER_COMPONENT,
    Scaling,
};
pub use error::GmmError;
pub use gmr::{Gmr, GmrParameters, GmrScratch};
pub use io::ModelKind;
pub use mixture::{GaussianMixture, MAX_COMPONENTS, MAX_DIM, MixtureParameters};
pub use select::{
    ComponentScore, Criterion, ModelSelection, SelectionConfig, SelectionConfigBuilder,
    select_components,
};
