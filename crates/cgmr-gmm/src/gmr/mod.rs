//! Gaussian mixture regression: the conditional of a joint mixture on its first dimensions.
//!
//! This file holds the model and its construction; `evaluate.rs` the evaluation at one
//! point (log-densities, responsibilities, predictions), `batch.rs` the prediction of many
//! points, `lanes.rs` the SIMD kernels both use for 2-D and 3-D inputs.

use faer::Mat;
use faer::linalg::solvers::Solve;
use serde::{Deserialize, Serialize};

use crate::GmmError;
use crate::linalg;
use crate::mixture::{GaussianMixture, MixtureParameters};
use crate::simd::Isa;

mod batch;
mod evaluate;
mod lanes;

/// Gaussian mixture regression from the first `m` dimensions of a joint mixture (input,
/// e.g. position) to the remaining `o = d - m` (output, e.g. velocity).
///
/// With `Sigma^k` split into input and output blocks, each component contributes the
/// affine map `A^k x + b^k`, with `A^k = Sigma_yx^k (Sigma_xx^k)^-1` and
/// `b^k = m_y^k - A^k m_x^k`, weighted by the responsibility
/// `h^k(x) = pi^k N(x | m_x^k, Sigma_xx^k) / sum_i pi^i N(x | m_x^i, Sigma_xx^i)`
/// (the paper's Table 1). All of it is precomputed at construction into flat arrays;
/// [`Gmr::evaluate`] and [`Gmr::predict`] then allocate nothing.
///
/// Responsibilities are computed in log space, so predictions stay finite arbitrarily far
/// from the data (errata E4): there the nearest component in Mahalanobis terms takes over.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(into = "GmrParameters")]
pub struct Gmr {
    mixture: GaussianMixture,
    input_dim: usize,
    output_dim: usize,
    log_weights: Vec<f64>,
    /// `m_x^k`, `K x m`.
    input_means: Vec<f64>,
    /// Inverse Cholesky factor of `Sigma_xx^k`, lower-triangular, `K x m x m`.
    input_precision_cholesky: Vec<f64>,
    /// `-(m ln(2 pi) + ln det Sigma_xx^k) / 2`.
    input_log_normalisers: Vec<f64>,
    /// `A^k`, `K x o x m` row-major.
    slopes: Vec<f64>,
    /// `b^k`, `K x o`.
    offsets: Vec<f64>,
    /// `Sigma_yy^k - A^k Sigma_xy^k`, `K x o x o`.
    conditional_covariances: Vec<f64>,
    /// The hot path's copy for `m = 2` and `m = 3` (`None` otherwise): components in
    /// SIMD-lane blocks, with `A^k`, `b^k` when `o = m` too.
    lanes: Option<lanes::LaneModel>,
    /// Which build of the hot path runs (chosen at construction from the CPU).
    isa: Isa,
}

/// The parameters of a [`Gmr`], unvalidated: its serialised form (the joint mixture and
/// the split; everything else is rebuilt). Validate with [`Gmr::from_parameters`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GmrParameters {
    /// The joint mixture's parameters.
    pub mixture: MixtureParameters,
    /// Input dimension `m`.
    pub input_dim: usize,
}

impl From<Gmr> for GmrParameters {
    fn from(g: Gmr) -> Self {
        GmrParameters {
            mixture: g.mixture.into(),
            input_dim: g.input_dim,
        }
    }
}

/// Per-point working memory of a [`Gmr`]: the input log-densities and the
/// responsibilities of the last evaluated point. Make one with [`Gmr::scratch`] and reuse it.
#[derive(Clone, Debug)]
pub struct GmrScratch {
    /// Number of components `K`; the buffers are padded to whole SIMD blocks.
    len: usize,
    log_densities: Vec<f64>,
    responsibilities: Vec<f64>,
}

impl GmrScratch {
    /// Unweighted `ln N(x | m_x^k, Sigma_xx^k)` of each component at the last evaluated point
    /// (what the demonstration-area test of the paper's section 2.4 compares with
    /// `ln delta^k`).
    pub fn log_densities(&self) -> &[f64] {
        &self.log_densities[..self.len]
    }

    /// Responsibilities `h^k(x)` at the last evaluated point; they sum to 1.
    pub fn responsibilities(&self) -> &[f64] {
        &self.responsibilities[..self.len]
    }
}

impl Gmr {
    /// Conditions `mixture` on its first `input_dim` dimensions.
    ///
    /// Every derived quantity (slopes `A^k`, offsets `b^k`, conditional covariances, input
    /// log-normalisers) is checked to be finite.
    ///
    /// # Errors
    /// [`GmmError::InvalidInputDimension`] unless `0 < input_dim < mixture.dim()`;
    /// [`GmmError::SingularCovariance`] if an input block cannot be factorised;
    /// [`GmmError::NonFiniteDerived`] if a derived quantity overflows.
    pub fn new(mixture: GaussianMixture, input_dim: usize) -> Result<Self, GmmError> {
        let d = mixture.dim();
        if input_dim == 0 || input_dim >= d {
            return Err(GmmError::InvalidInputDimension { input_dim, dim: d });
        }
        let (m, o, k_count) = (input_dim, d - input_dim, mixture.n_components());
        let mut input_means = Vec::with_capacity(k_count * m);
        let mut input_precision_cholesky = vec![0.0; k_count * m * m];
        let mut input_log_normalisers = Vec::with_capacity(k_count);
        let mut slopes = vec![0.0; k_count * o * m];
        let mut offsets = Vec::with_capacity(k_count * o);
        let mut conditional_covariances = vec![0.0; k_count * o * o];
        let mut block = vec![0.0; m * m];
        let mut factor = vec![0.0; m * m];
        let log_two_pi = (2.0 * std::f64::consts::PI).ln();

        for k in 0..k_count {
            let cov = mixture.covariance(k);
            let mean = mixture.mean(k);
            let singular = GmmError::SingularCovariance { component: k };
            for i in 0..m {
                block[i * m..(i + 1) * m].copy_from_slice(&cov[i * d..i * d + m]);
            }
            if !linalg::cholesky(&block, m, &mut factor) {
                return Err(singular);
            }
            let precision = &mut input_precision_cholesky[k * m * m..(k + 1) * m * m];
            linalg::invert_lower(&factor, m, precision);
            let log_normaliser =
                -0.5 * (m as f64 * log_two_pi + linalg::log_det_from_cholesky(&factor, m));
            if precision.iter().any(|v| !v.is_finite()) {
                return Err(singular);
            }
            if !log_normaliser.is_finite() {
                return Err(GmmError::NonFiniteDerived {
                    component: k,
                    quantity: "input log-normaliser",
                });
            }
            input_log_normalisers.push(log_normaliser);
            input_means.extend_from_slice(&mean[..m]);

            // A^T solves Sigma_xx A^T = Sigma_xy (variable size: faer).
            let sigma_xx = Mat::from_fn(m, m, |i, j| cov[i * d + j]);
            let sigma_xy = Mat::from_fn(m, o, |i, j| cov[i * d + m + j]);
            let llt = sigma_xx.llt(faer::Side::Lower).map_err(|_| singular)?;
            let slope_t = llt.solve(&sigma_xy);
            let slope = &mut slopes[k * o * m..(k + 1) * o * m];
            for r in 0..o {
                for c in 0..m {
                    slope[r * m + c] = slope_t[(c, r)];
                }
            }
            let non_finite = |quantity| GmmError::NonFiniteDerived {
                component: k,
                quantity,
            };
            if slope.iter().any(|v| !v.is_finite()) {
                return Err(non_finite("regression slope"));
            }
            for r in 0..o {
                let ax: f64 = (0..m).map(|c| slope[r * m + c] * mean[c]).sum();
                let offset = mean[m + r] - ax;
                if !offset.is_finite() {
                    return Err(non_finite("regression offset"));
                }
                offsets.push(offset);
            }
            let conditional = &mut conditional_covariances[k * o * o..(k + 1) * o * o];
            for r in 0..o {
                for c in 0..o {
                    let correction: f64 =
                        (0..m).map(|p| slope[r * m + p] * cov[p * d + m + c]).sum();
                    conditional[r * o + c] = cov[(m + r) * d + m + c] - correction;
                }
            }
            for r in 0..o {
                for c in 0..r {
                    let mid = 0.5 * (conditional[r * o + c] + conditional[c * o + r]);
                    conditional[r * o + c] = mid;
                    conditional[c * o + r] = mid;
                }
            }
            if conditional.iter().any(|v| !v.is_finite()) {
                return Err(non_finite("conditional covariance"));
            }
        }
        let log_weights: Vec<f64> = mixture.weights().iter().map(|w| w.ln()).collect();
        let affine = (o == m).then_some((slopes.as_slice(), offsets.as_slice()));
        let arrays = (
            &input_means[..],
            &input_precision_cholesky[..],
            &input_log_normalisers[..],
            &log_weights[..],
        );
        let lanes = match m {
            2 => Some(lanes::LaneModel::Two(lanes::pack(arrays, affine))),
            3 => Some(lanes::LaneModel::Three(lanes::pack(arrays, affine))),
            _ => None,
        };
        Ok(Gmr {
            lanes,
            isa: Isa::detect(),
            mixture,
            input_dim: m,
            output_dim: o,
            log_weights,
            input_means,
            input_precision_cholesky,
            input_log_normalisers,
            slopes,
            offsets,
            conditional_covariances,
        })
    }

    /// Validates decoded parameters: the mixture, then the conditioning ([`Gmr::new`]).
    ///
    /// # Errors
    /// As [`GaussianMixture::new`], then as [`Gmr::new`].
    pub fn from_parameters(parameters: GmrParameters) -> Result<Self, GmmError> {
        let mixture = GaussianMixture::from_parameters(parameters.mixture)?;
        Gmr::new(mixture, parameters.input_dim)
    }

    /// A copy of the parameters (what is serialised); `from_parameters` on it gives this
    /// regression back exactly.
    pub fn to_parameters(&self) -> GmrParameters {
        self.clone().into()
    }

    /// The joint mixture this regression conditions.
    pub fn mixture(&self) -> &GaussianMixture {
        &self.mixture
    }

    /// Input dimension `m`.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Output dimension `o = d - m`.
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// Number of components `K`.
    pub fn n_components(&self) -> usize {
        self.log_weights.len()
    }

    /// Priors `pi^k`.
    pub fn weights(&self) -> &[f64] {
        self.mixture.weights()
    }

    /// `A^k` of component `k`, `o x m` row-major.
    ///
    /// # Panics
    /// If `k >= n_components()`.
    #[track_caller]
    pub fn slope(&self, k: usize) -> &[f64] {
        let size = self.output_dim * self.input_dim;
        &self.slopes[k * size..(k + 1) * size]
    }

    /// All slopes `A^k`, `K x o x m` row-major.
    pub fn slopes(&self) -> &[f64] {
        &self.slopes
    }

    /// `b^k` of component `k`.
    ///
    /// # Panics
    /// If `k >= n_components()`.
    #[track_caller]
    pub fn offset(&self, k: usize) -> &[f64] {
        &self.offsets[k * self.output_dim..(k + 1) * self.output_dim]
    }

    /// All offsets `b^k`, `K x o`.
    pub fn offsets(&self) -> &[f64] {
        &self.offsets
    }

    /// Input mean `m_x^k` of component `k`.
    ///
    /// # Panics
    /// If `k >= n_components()`.
    #[track_caller]
    pub fn input_mean(&self, k: usize) -> &[f64] {
        &self.input_means[k * self.input_dim..(k + 1) * self.input_dim]
    }

    /// Conditional covariance `Sigma_yy^k - A^k Sigma_xy^k` of component `k`, `o x o`.
    ///
    /// # Panics
    /// If `k >= n_components()`.
    #[track_caller]
    pub fn conditional_covariance(&self, k: usize) -> &[f64] {
        let size = self.output_dim * self.output_dim;
        &self.conditional_covariances[k * size..(k + 1) * size]
    }

    /// Fresh working memory sized for this model.
    pub fn scratch(&self) -> GmrScratch {
        let k_count = self.n_components();
        GmrScratch {
            len: k_count,
            log_densities: vec![0.0; lanes::padded(k_count)],
            responsibilities: vec![0.0; lanes::padded(k_count)],
        }
    }
}

#[cfg(test)]
mod tests;
