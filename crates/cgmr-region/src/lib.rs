//! # cgmr-region
//!
//! The three regions of a Contracting-GMR model (paper section 2.4, Fig. 3): the
//! demonstration area `D_r`, where the learned field is trusted and the controller is off;
//! the ball `B_r` around the target; and the contraction region `C_r`, everything else.
//!
//! `D_r` is built once from the training positions (paper equation (8), errata E6): each
//! point is assigned to the component with the largest *unweighted* input density, and
//! component `k`'s threshold is `delta^k = alpha * min over its points of N(x | m_x^k,
//! Sigma_xx^k)`. A state is in `D_tot` when some component's density reaches its threshold;
//! `D_r = D_tot \ B_r`. Thresholds are held as logarithms, and classification takes the
//! per-component log-densities that the GMR evaluation has already computed, so it costs
//! `K` comparisons and no second density pass.
//!
//! ```
//! use cgmr_gmm::GaussianMixture;
//! use cgmr_region::{DemonstrationArea, Region, Regions, TargetBall};
//!
//! // A one-component model around (1, 0) in (x1, x2, v1, v2) space.
//! let mixture = GaussianMixture::new(
//!     4,
//!     vec![1.0],
//!     vec![1.0, 0.0, -1.0, 0.0],
//!     vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
//! )?;
//! let gmr = mixture.regression(2)?;
//! let training = [1.0, 0.0, 2.0, 0.0, 0.5, 0.0];
//! let area = DemonstrationArea::from_training(&gmr, &training, 0.1)?;
//! let regions = Regions::new(area, TargetBall::new(vec![0.0, 0.0], 0.2)?)?;
//!
//! let mut scratch = gmr.scratch();
//! for (x, expected) in [
//!     ([1.5, 0.0], Region::Demonstration),
//!     ([0.1, 0.0], Region::TargetBall),
//!     ([9.0, 9.0], Region::Contraction),
//! ] {
//!     gmr.evaluate(&x, &mut scratch);
//!     assert_eq!(regions.classify(&x, scratch.log_densities()), expected);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod area;
mod error;

pub use area::{AreaParts, DemonstrationArea, Region, Regions, TargetBall};
pub use error::RegionError;
