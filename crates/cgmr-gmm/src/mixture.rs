//! The Gaussian mixture model itself: parameters, validation, cached factors, densities.

use serde::{Deserialize, Serialize};

use crate::GmmError;
use crate::gmr::Gmr;
use crate::linalg;

/// The largest dimension `d` a mixture may have.
///
/// Validation factorises every `d x d` covariance (`O(K d^3)`), and a model file of the
/// size limit could otherwise make loading take many seconds (`d = 2800` took 12-19 s).
/// 64 leaves room for real robots: joint positions and velocities of a 32-joint humanoid,
/// or a 7-joint arm's (14), or a 6-D pose and its twist (12). At both caps (`d = 64`,
/// `K = 1024`, a 34 MB file, within the 64 MiB file limit) loading and validating took
/// 0.49 s on a heavily loaded 2-core machine, and conditioning it for GMR 0.32 s more.
pub const MAX_DIM: usize = 64;

/// The largest number of components `K` a mixture may have.
///
/// Model selection for motion learning sweeps `K` up to a few dozen (15 for LASA), and every
/// GMR evaluation costs `O(K)`: beyond 1024 components a controller tick could no longer be
/// cheap, while the cap bounds what a model file can make the loader compute and allocate.
pub const MAX_COMPONENTS: usize = 1024;

// Sizes derived from the caps (`K d^2` values) cannot overflow.
const _: () = assert!(MAX_COMPONENTS * MAX_DIM * MAX_DIM < (isize::MAX as usize) / 8);

/// Relative tolerance for the symmetry check of a covariance matrix.
const SYMMETRY_TOLERANCE: f64 = 1e-9;
/// Largest `|sum of weights - 1|` that is renormalised; beyond it the weights are rejected.
const WEIGHT_SUM_TOLERANCE: f64 = 1e-6;

/// Largest `|sum of weights - 1|` of `k` weights that are taken exactly as given.
///
/// Weights normalised in floating point (`w_i = v_i / S`, each rounded) sum to 1 within
/// `k eps / 2`, and the naive sum that checks them adds at most `(k - 1) eps`: `4 k eps` is
/// twice that bound. Keeping such weights bit for bit is what makes save/load, and
/// rebuilding a mixture from its own parameters, exact.
fn exact_weight_sum_tolerance(k: usize) -> f64 {
    4.0 * k as f64 * f64::EPSILON
}

/// A mixture of `K` Gaussians with full covariances in dimension `d`.
///
/// Parameters are stored flat: `means` is `K x d`, `covariances` is `K x d x d`, both
/// row-major. Construction validates them once and caches, per component, the inverse of
/// the covariance's Cholesky factor and the log-normaliser, so every density query is a
/// triangular matrix-vector product and no factorisation.
///
/// Serialised through its parameters only ([`MixtureParameters`]); there is no
/// `Deserialize`: decode the parameters and validate them with
/// [`GaussianMixture::from_parameters`], which keeps the cause of a failure typed (model
/// files do this, see [`crate::io`]). Rebuilding a mixture from its own parameters gives it
/// back bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(into = "MixtureParameters")]
pub struct GaussianMixture {
    dim: usize,
    weights: Vec<f64>,
    means: Vec<f64>,
    covariances: Vec<f64>,
    log_weights: Vec<f64>,
    /// `L^-1` for `Sigma = L L^T`, lower-triangular, `K x d x d`.
    precision_cholesky: Vec<f64>,
    /// `-(d ln(2 pi) + ln det Sigma) / 2`.
    log_normalisers: Vec<f64>,
}

/// The parameters of a [`GaussianMixture`], unvalidated: its serialised form.
///
/// Decode this (from a model file or any serde format), then validate it with
/// [`GaussianMixture::from_parameters`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MixtureParameters {
    /// Dimension `d`.
    pub dim: usize,
    /// Weights, `K`.
    pub weights: Vec<f64>,
    /// Means, `K x d` row-major.
    pub means: Vec<f64>,
    /// Covariances, `K x d x d` row-major.
    pub covariances: Vec<f64>,
}

impl From<GaussianMixture> for MixtureParameters {
    fn from(m: GaussianMixture) -> Self {
        MixtureParameters {
            dim: m.dim,
            weights: m.weights,
            means: m.means,
            covariances: m.covariances,
        }
    }
}

pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), GmmError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(GmmError::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn check_len(what: &'static str, expected: usize, actual: usize) -> Result<(), GmmError> {
    if expected == actual {
        Ok(())
    } else {
        Err(GmmError::LengthMismatch {
            what,
            expected,
            actual,
        })
    }
}

/// Checks a dimension against zero and [`MAX_DIM`].
pub(crate) fn check_dim(dim: usize) -> Result<(), GmmError> {
    if dim == 0 {
        return Err(GmmError::ZeroDimension);
    }
    if dim > MAX_DIM {
        return Err(GmmError::TooManyDimensions { dim, max: MAX_DIM });
    }
    Ok(())
}

/// Checks a number of components against zero and [`MAX_COMPONENTS`].
pub(crate) fn check_components(components: usize) -> Result<(), GmmError> {
    if components == 0 {
        return Err(GmmError::NoComponents);
    }
    if components > MAX_COMPONENTS {
        return Err(GmmError::TooManyComponents {
            components,
            max: MAX_COMPONENTS,
        });
    }
    Ok(())
}

impl GaussianMixture {
    /// Builds a mixture from its weights (`K`), means (`K x d`) and covariances
    /// (`K x d x d`, row-major).
    ///
    /// `d` may be at most [`MAX_DIM`] and `K` at most [`MAX_COMPONENTS`]; both are checked
    /// before anything else. Weights must be finite, non-negative and sum to 1 within
    /// `1e-6`: within `4 K eps` (what normalising in floating point leaves) they are kept
    /// exactly as given, otherwise renormalised. Covariances must be symmetric (relative
    /// tolerance `1e-9`; they are then symmetrised exactly) and positive definite.
    ///
    /// # Errors
    /// [`GmmError::ZeroDimension`], [`GmmError::TooManyDimensions`],
    /// [`GmmError::NoComponents`], [`GmmError::TooManyComponents`],
    /// [`GmmError::LengthMismatch`], [`GmmError::NonFinite`], [`GmmError::InvalidWeight`],
    /// [`GmmError::WeightsNotNormalised`], [`GmmError::AsymmetricCovariance`],
    /// [`GmmError::SingularCovariance`].
    pub fn new(
        dim: usize,
        mut weights: Vec<f64>,
        means: Vec<f64>,
        mut covariances: Vec<f64>,
    ) -> Result<Self, GmmError> {
        check_dim(dim)?;
        let k = weights.len();
        check_components(k)?;
        // Bounded by the caps: no overflow.
        check_len("means", k * dim, means.len())?;
        check_len("covariances", k * dim * dim, covariances.len())?;
        check_finite("weights", &weights)?;
        check_finite("means", &means)?;
        check_finite("covariances", &covariances)?;
        if let Some((component, &value)) = weights.iter().enumerate().find(|(_, w)| **w < 0.0) {
            return Err(GmmError::InvalidWeight { component, value });
        }
        let sum: f64 = weights.iter().sum();
        let deviation = (sum - 1.0).abs();
        if deviation > WEIGHT_SUM_TOLERANCE {
            return Err(GmmError::WeightsNotNormalised { sum });
        }
        if deviation > exact_weight_sum_tolerance(k) {
            weights.iter_mut().for_each(|w| *w /= sum);
        }

        let mut precision_cholesky = vec![0.0; k * dim * dim];
        let mut log_normalisers = vec![0.0; k];
        let mut factor = vec![0.0; dim * dim];
        let log_two_pi = (2.0 * std::f64::consts::PI).ln();
        for component in 0..k {
            let cov = &mut covariances[component * dim * dim..(component + 1) * dim * dim];
            for i in 0..dim {
                for j in 0..i {
                    let (a, b) = (cov[i * dim + j], cov[j * dim + i]);
                    let scale = (cov[i * dim + i].abs() * cov[j * dim + j].abs()).sqrt();
                    if (a - b).abs() > SYMMETRY_TOLERANCE * scale.max(a.abs()).max(b.abs()) {
                        return Err(GmmError::AsymmetricCovariance { component });
                    }
                    let mid = 0.5 * (a + b);
                    cov[i * dim + j] = mid;
                    cov[j * dim + i] = mid;
                }
            }
            if !linalg::cholesky(cov, dim, &mut factor) {
                return Err(GmmError::SingularCovariance { component });
            }
            let log_det = linalg::log_det_from_cholesky(&factor, dim);
            let inverse =
                &mut precision_cholesky[component * dim * dim..(component + 1) * dim * dim];
            linalg::invert_lower(&factor, dim, inverse);
            log_normalisers[component] = -0.5 * (dim as f64 * log_two_pi + log_det);
            if !log_normalisers[component].is_finite() || inverse.iter().any(|v| !v.is_finite()) {
                return Err(GmmError::SingularCovariance { component });
            }
        }
        let log_weights = weights.iter().map(|w| w.ln()).collect();
        Ok(GaussianMixture {
            dim,
            weights,
            means,
            covariances,
            log_weights,
            precision_cholesky,
            log_normalisers,
        })
    }

    /// Validates decoded parameters: [`GaussianMixture::new`] on their fields.
    ///
    /// # Errors
    /// As [`GaussianMixture::new`].
    pub fn from_parameters(parameters: MixtureParameters) -> Result<Self, GmmError> {
        let MixtureParameters {
            dim,
            weights,
            means,
            covariances,
        } = parameters;
        GaussianMixture::new(dim, weights, means, covariances)
    }

    /// A copy of the parameters (what is serialised); `from_parameters` on it gives this
    /// mixture back exactly.
    pub fn to_parameters(&self) -> MixtureParameters {
        self.clone().into()
    }

    /// The mixture of the data mapped by `x -> scale * x + offset` per dimension: means
    /// `scale_j m_j + offset_j`, covariances `scale_i scale_j Sigma_ij`, the same weights.
    ///
    /// # Errors
    /// [`GmmError::LengthMismatch`] unless both slices have `dim()` entries;
    /// [`GmmError::InvalidAffineMap`] for a zero or non-finite scale or a non-finite offset;
    /// [`GmmError::NonFinite`] or [`GmmError::SingularCovariance`] if the mapped parameters
    /// overflow or underflow double precision.
    pub fn map_affine(&self, scale: &[f64], offset: &[f64]) -> Result<Self, GmmError> {
        let d = self.dim;
        check_len("scale", d, scale.len())?;
        check_len("offset", d, offset.len())?;
        let invalid = |what, dimension: usize, value: f64| GmmError::InvalidAffineMap {
            what,
            dimension,
            value,
        };
        if let Some((j, &s)) = scale
            .iter()
            .enumerate()
            .find(|(_, s)| !(s.is_finite() && **s != 0.0))
        {
            return Err(invalid("scale", j, s));
        }
        if let Some((j, &o)) = offset.iter().enumerate().find(|(_, o)| !o.is_finite()) {
            return Err(invalid("offset", j, o));
        }
        let means = self
            .means
            .chunks_exact(d)
            .flat_map(|m| (0..d).map(move |j| scale[j] * m[j] + offset[j]))
            .collect();
        // `(s_i s_j) Sigma_ij` is symmetric bit for bit when Sigma is.
        let covariances = self
            .covariances
            .chunks_exact(d * d)
            .flat_map(|c| (0..d * d).map(move |ij| (scale[ij / d] * scale[ij % d]) * c[ij]))
            .collect();
        GaussianMixture::new(d, self.weights.clone(), means, covariances)
    }

    /// Dimension `d` of the space the mixture lives in.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of components `K`.
    pub fn n_components(&self) -> usize {
        self.weights.len()
    }

    /// Mixture weights (priors) `pi^k`, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// All means, `K x d` row-major.
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// Mean of component `k`.
    ///
    /// # Panics
    /// If `k >= n_components()`.
    #[track_caller]
    pub fn mean(&self, k: usize) -> &[f64] {
        &self.means[k * self.dim..(k + 1) * self.dim]
    }

    /// All covariances, `K x d x d` row-major.
    pub fn covariances(&self) -> &[f64] {
        &self.covariances
    }

    /// Covariance of component `k`, `d x d` row-major.
    ///
    /// # Panics
    /// If `k >= n_components()`.
    #[track_caller]
    pub fn covariance(&self, k: usize) -> &[f64] {
        let dd = self.dim * self.dim;
        &self.covariances[k * dd..(k + 1) * dd]
    }

    /// Number of free parameters, as scikit-learn counts them for BIC/AIC with full
    /// covariances: `K d(d+1)/2 + K d + K - 1`.
    pub fn n_parameters(&self) -> usize {
        let (k, d) = (self.n_components(), self.dim);
        k * d * (d + 1) / 2 + k * d + k - 1
    }

    /// Unweighted `ln N(x | mean_k, cov_k)` of component `k`.
    #[inline]
    pub(crate) fn component_log_density(&self, k: usize, x: &[f64]) -> f64 {
        let (d, dd) = (self.dim, self.dim * self.dim);
        let quad = linalg::whitened_norm_sq(
            &self.precision_cholesky[k * dd..(k + 1) * dd],
            &self.means[k * d..(k + 1) * d],
            x,
            d,
        );
        self.log_normalisers[k] - 0.5 * quad
    }

    /// Writes the unweighted log-density `ln N(x | mean_k, cov_k)` of every component into
    /// `out`. Allocation-free.
    ///
    /// # Panics
    /// If `x.len() != dim()` or `out.len() != n_components()`.
    #[track_caller]
    pub fn log_component_densities(&self, x: &[f64], out: &mut [f64]) {
        self.assert_point(x, out);
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.component_log_density(k, x);
        }
    }

    /// Writes `ln pi_k + ln N(x | mean_k, cov_k)` for every component into `out`.
    /// Allocation-free.
    ///
    /// # Panics
    /// If `x.len() != dim()` or `out.len() != n_components()`.
    #[track_caller]
    pub fn log_weighted_densities(&self, x: &[f64], out: &mut [f64]) {
        self.assert_point(x, out);
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.log_weights[k] + self.component_log_density(k, x);
        }
    }

    /// Log-density of the mixture at `x`, by a streaming log-sum-exp. Allocation-free.
    ///
    /// # Panics
    /// If `x.len() != dim()`.
    #[track_caller]
    pub fn log_density(&self, x: &[f64]) -> f64 {
        assert_eq!(x.len(), self.dim, "point has the wrong dimension");
        let mut max = f64::NEG_INFINITY;
        let mut sum = 0.0;
        for k in 0..self.n_components() {
            let v = self.log_weights[k] + self.component_log_density(k, x);
            if v == f64::NEG_INFINITY {
                // A zero weight (or an overflowing distance) adds nothing; `exp(-inf - -inf)`
                // would be NaN.
                continue;
            }
            if v > max {
                sum = sum * (max - v).exp() + 1.0;
                max = v;
            } else {
                sum += (v - max).exp();
            }
        }
        max + sum.ln()
    }

    /// Posterior probabilities of the components given `x` (the responsibilities), written
    /// into `out`; computed by log-sum-exp, so they are finite and sum to 1 even where every
    /// density underflows (errata E4). Allocation-free.
    ///
    /// # Panics
    /// If `x.len() != dim()` or `out.len() != n_components()`.
    #[track_caller]
    pub fn responsibilities(&self, x: &[f64], out: &mut [f64]) {
        self.log_weighted_densities(x, out);
        normalise_log_weights(out, &self.weights);
    }

    /// Mean log-likelihood per sample of `data` (`n x d` row-major).
    ///
    /// # Errors
    /// [`GmmError::LengthMismatch`] if `data.len()` is not a positive multiple of `d`;
    /// [`GmmError::NonFinite`] for a NaN or infinite sample value.
    pub fn mean_log_likelihood(&self, data: &[f64]) -> Result<f64, GmmError> {
        if data.is_empty() || !data.len().is_multiple_of(self.dim) {
            return Err(GmmError::LengthMismatch {
                what: "data (a positive multiple of the dimension)",
                expected: (data.len() / self.dim).max(1) * self.dim,
                actual: data.len(),
            });
        }
        check_finite("data", data)?;
        let n = data.len() / self.dim;
        let total: f64 = data
            .chunks_exact(self.dim)
            .map(|x| self.log_density(x))
            .sum();
        Ok(total / n as f64)
    }

    /// Gaussian mixture regression: conditions on the first `input_dim` dimensions (e.g. the
    /// position) to predict the remaining ones (e.g. the velocity).
    ///
    /// # Errors
    /// [`GmmError::InvalidInputDimension`] unless `0 < input_dim < dim()`;
    /// [`GmmError::SingularCovariance`] if a marginal covariance cannot be factorised.
    pub fn regression(&self, input_dim: usize) -> Result<Gmr, GmmError> {
        Gmr::new(self.clone(), input_dim)
    }

    #[track_caller]
    fn assert_point(&self, x: &[f64], out: &[f64]) {
        assert_eq!(x.len(), self.dim, "point has the wrong dimension");
        assert_eq!(
            out.len(),
            self.n_components(),
            "output needs one slot per component"
        );
    }
}

/// Log-ratio to the largest term below which a term is taken as exactly 0.
pub(crate) const NEGLIGIBLE_LOG_RATIO: f64 = -40.0;

/// Turns `ln(pi_k N_k)` values into responsibilities in place by log-sum-exp.
///
/// If every value is `-inf` or some is `+inf` or NaN (only possible for non-finite input
/// points or for quadratic forms that overflow at distances beyond ~1e150), falls back to the
/// priors so that the result stays a probability vector.
pub(crate) fn normalise_log_weights(values: &mut [f64], priors: &[f64]) {
    // NaN never compares greater, so a NaN-only input leaves `max` at -inf (priors below).
    let mut max = f64::NEG_INFINITY;
    for &v in values.iter() {
        if v > max {
            max = v;
        }
    }
    if !max.is_finite() {
        values.copy_from_slice(priors);
        return;
    }
    let mut sum = 0.0;
    for v in values.iter_mut() {
        let shifted = *v - max;
        // Below e^-40 ~ 4e-18 relative to the leading term a component cannot change the
        // normalised result beyond rounding; skipping its `exp` is the hot path's big saving.
        *v = if shifted < NEGLIGIBLE_LOG_RATIO {
            0.0
        } else {
            shifted.exp()
        };
        sum += *v;
    }
    if !sum.is_finite() || sum <= 0.0 {
        values.copy_from_slice(priors);
        return;
    }
    let inv = 1.0 / sum;
    values.iter_mut().for_each(|v| *v *= inv);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_component() -> GaussianMixture {
        GaussianMixture::new(
            2,
            vec![0.3, 0.7],
            vec![0.0, 0.0, 5.0, -1.0],
            vec![1.0, 0.2, 0.2, 2.0, 0.5, 0.0, 0.0, 0.5],
        )
        .unwrap()
    }

    #[test]
    fn density_matches_closed_form() {
        let m = two_component();
        let x = [0.7, -0.4];
        // Component 0 by hand: det = 1.96, inverse = [2, -0.2; -0.2, 1] / 1.96.
        let det: f64 = 1.96;
        let quad = (2.0 * 0.49 - 2.0 * 0.2 * 0.7 * -0.4 + 1.0 * 0.16) / det;
        let expected = -0.5 * quad - (2.0 * std::f64::consts::PI).ln() - 0.5 * det.ln();
        let mut out = [0.0; 2];
        m.log_component_densities(&x, &mut out);
        assert!((out[0] - expected).abs() < 1e-12 * expected.abs());
        let mixture = (0.3 * out[0].exp() + 0.7 * out[1].exp()).ln();
        assert!((m.log_density(&x) - mixture).abs() < 1e-12 * mixture.abs());
    }

    #[test]
    fn responsibilities_finite_far_away() {
        let m = two_component();
        let mut h = [0.0; 2];
        for x in [[1e6, 1e6], [-1e6, 3.0], [1e200, 0.0], [f64::NAN, 0.0]] {
            m.responsibilities(&x, &mut h);
            assert!(h.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
            assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert!(m.log_density(&[1e6, 1e6]).is_finite());
    }

    #[test]
    fn rejects_bad_parameters() {
        let ok_cov = vec![1.0, 0.0, 0.0, 1.0];
        assert!(matches!(
            GaussianMixture::new(0, vec![1.0], vec![], vec![]),
            Err(GmmError::ZeroDimension)
        ));
        assert!(matches!(
            GaussianMixture::new(2, vec![], vec![], vec![]),
            Err(GmmError::NoComponents)
        ));
        assert!(matches!(
            GaussianMixture::new(2, vec![1.0], vec![0.0], ok_cov.clone()),
            Err(GmmError::LengthMismatch { what: "means", .. })
        ));
        assert!(matches!(
            GaussianMixture::new(2, vec![1.0], vec![0.0, f64::NAN], ok_cov.clone()),
            Err(GmmError::NonFinite {
                what: "means",
                index: 1
            })
        ));
        assert!(matches!(
            GaussianMixture::new(
                2,
                vec![1.5, -0.5],
                vec![0.0; 4],
                [ok_cov.clone(), ok_cov.clone()].concat()
            ),
            Err(GmmError::InvalidWeight { component: 1, .. })
        ));
        assert!(matches!(
            GaussianMixture::new(2, vec![0.5], vec![0.0; 2], ok_cov.clone()),
            Err(GmmError::WeightsNotNormalised { .. })
        ));
        assert!(matches!(
            GaussianMixture::new(2, vec![1.0], vec![0.0; 2], vec![1.0, 0.5, 0.0, 1.0]),
            Err(GmmError::AsymmetricCovariance { component: 0 })
        ));
        assert!(matches!(
            GaussianMixture::new(
                2,
                vec![0.5, 0.5],
                vec![0.0; 4],
                [ok_cov, vec![1.0, 1.0, 1.0, 1.0]].concat()
            ),
            Err(GmmError::SingularCovariance { component: 1 })
        ));
    }

    #[test]
    fn parameter_count_matches_scikit_learn() {
        // K = 2, d = 2: 2*3 + 2*2 + 1 = 11.
        assert_eq!(two_component().n_parameters(), 11);
    }
}
