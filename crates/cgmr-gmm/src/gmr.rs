//! Gaussian mixture regression: the conditional of a joint mixture on its first dimensions.

use faer::Mat;
use faer::linalg::solvers::Solve;
use serde::{Deserialize, Serialize};

use crate::GmmError;
use crate::linalg;
use crate::mixture::{GaussianMixture, MixtureParameters, normalise_log_weights};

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
    /// The hot path's packed copy for `m = 2` (empty otherwise), per component:
    /// mean (2), inverse Cholesky factor `p00, p10, p11`, log-normaliser, log-weight.
    packed_input2: Vec<[f64; 7]>,
    /// The hot path's packed copy for `m = o = 2` (empty otherwise): `A` row-major, `b`.
    packed_affine2: Vec<[f64; 6]>,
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
    log_densities: Vec<f64>,
    responsibilities: Vec<f64>,
}

impl GmrScratch {
    /// Unweighted `ln N(x | m_x^k, Sigma_xx^k)` of each component at the last evaluated point
    /// (what the demonstration-area test of the paper's section 2.4 compares with
    /// `ln delta^k`).
    pub fn log_densities(&self) -> &[f64] {
        &self.log_densities
    }

    /// Responsibilities `h^k(x)` at the last evaluated point; they sum to 1.
    pub fn responsibilities(&self) -> &[f64] {
        &self.responsibilities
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
        let packed_input2 = if m == 2 {
            (0..k_count)
                .map(|k| {
                    let (mu, p) = (
                        &input_means[2 * k..2 * k + 2],
                        &input_precision_cholesky[4 * k..4 * k + 4],
                    );
                    [
                        mu[0],
                        mu[1],
                        p[0],
                        p[2],
                        p[3],
                        input_log_normalisers[k],
                        log_weights[k],
                    ]
                })
                .collect()
        } else {
            Vec::new()
        };
        let packed_affine2 = if m == 2 && o == 2 {
            (0..k_count)
                .map(|k| {
                    let (a, b) = (&slopes[4 * k..4 * k + 4], &offsets[2 * k..2 * k + 2]);
                    [a[0], a[1], a[2], a[3], b[0], b[1]]
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(Gmr {
            packed_input2,
            packed_affine2,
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
        GmrScratch {
            log_densities: vec![0.0; self.n_components()],
            responsibilities: vec![0.0; self.n_components()],
        }
    }

    /// Unweighted `ln N(x | m_x^k, Sigma_xx^k)` of component `k` at input `x`.
    ///
    /// # Panics
    /// If `k >= n_components()` or `x.len() != input_dim()`.
    #[inline]
    #[track_caller]
    pub fn input_log_density(&self, k: usize, x: &[f64]) -> f64 {
        let (m, mm) = (self.input_dim, self.input_dim * self.input_dim);
        assert_eq!(x.len(), m, "input has the wrong dimension");
        let quad = linalg::whitened_norm_sq(
            &self.input_precision_cholesky[k * mm..(k + 1) * mm],
            &self.input_means[k * m..(k + 1) * m],
            x,
            m,
        );
        self.input_log_normalisers[k] - 0.5 * quad
    }

    /// Evaluates the input log-densities and the responsibilities at `x` into `scratch`.
    /// Allocation-free.
    ///
    /// # Panics
    /// If `x.len() != input_dim()` or `scratch` was made for another model size.
    #[track_caller]
    pub fn evaluate(&self, x: &[f64], scratch: &mut GmrScratch) {
        let k_count = self.n_components();
        assert_eq!(x.len(), self.input_dim, "input has the wrong dimension");
        assert!(
            scratch.log_densities.len() == k_count && scratch.responsibilities.len() == k_count,
            "scratch was made for a model with another number of components"
        );
        // Fixed small dimensions get fully unrolled kernels: this is the hot path.
        match self.input_dim {
            1 => self.log_densities_fixed::<1>(x, scratch),
            2 => self.log_densities_2d(x, scratch),
            3 => self.log_densities_fixed::<3>(x, scratch),
            _ => {
                for k in 0..k_count {
                    let log_density = self.input_log_density(k, x);
                    scratch.log_densities[k] = log_density;
                    scratch.responsibilities[k] = self.log_weights[k] + log_density;
                }
            }
        }
        normalise_log_weights(&mut scratch.responsibilities, self.mixture.weights());
    }

    #[inline(always)]
    fn log_densities_2d(&self, x: &[f64], scratch: &mut GmrScratch) {
        let (x0, x1) = (x[0], x[1]);
        let outputs = scratch
            .log_densities
            .iter_mut()
            .zip(scratch.responsibilities.iter_mut());
        for (c, (log_density, weighted)) in self.packed_input2.iter().zip(outputs) {
            let (d0, d1) = (x0 - c[0], x1 - c[1]);
            let (z0, z1) = (c[2] * d0, c[3] * d0 + c[4] * d1);
            let value = c[5] - 0.5 * (z0 * z0 + z1 * z1);
            *log_density = value;
            *weighted = c[6] + value;
        }
    }

    #[inline(always)]
    fn log_densities_fixed<const M: usize>(&self, x: &[f64], scratch: &mut GmrScratch) {
        let x: [f64; M] = std::array::from_fn(|i| x[i]);
        let components = self
            .input_means
            .chunks_exact(M)
            .zip(self.input_precision_cholesky.chunks_exact(M * M))
            .zip(self.input_log_normalisers.iter().zip(&self.log_weights));
        let outputs = scratch
            .log_densities
            .iter_mut()
            .zip(scratch.responsibilities.iter_mut());
        for (((mean, precision), (normaliser, log_weight)), (log_density, weighted)) in
            components.zip(outputs)
        {
            let mut quad = 0.0;
            for i in 0..M {
                let mut z = 0.0;
                for j in 0..=i {
                    z += precision[i * M + j] * (x[j] - mean[j]);
                }
                quad += z * z;
            }
            let value = normaliser - 0.5 * quad;
            *log_density = value;
            *weighted = log_weight + value;
        }
    }

    /// Writes `A^k x + b^k` of component `k` into `out`.
    ///
    /// # Panics
    /// If `k >= n_components()`, `x.len() != input_dim()` or `out.len() != output_dim()`.
    #[inline]
    #[track_caller]
    pub fn component_prediction(&self, k: usize, x: &[f64], out: &mut [f64]) {
        assert_eq!(out.len(), self.output_dim, "output has the wrong dimension");
        let slope = self.slope(k);
        let offset = self.offset(k);
        for (r, o) in out.iter_mut().enumerate() {
            let row = &slope[r * self.input_dim..(r + 1) * self.input_dim];
            *o = offset[r] + row.iter().zip(x).map(|(a, xi)| a * xi).sum::<f64>();
        }
    }

    /// The regression `sum_k h^k(x) (A^k x + b^k)` at `x`, written into `out`; `scratch`
    /// holds the log-densities and responsibilities afterwards. Allocation-free.
    ///
    /// # Panics
    /// If `x.len() != input_dim()`, `out.len() != output_dim()` or `scratch` does not fit.
    #[track_caller]
    pub fn predict(&self, x: &[f64], out: &mut [f64], scratch: &mut GmrScratch) {
        assert_eq!(out.len(), self.output_dim, "output has the wrong dimension");
        self.evaluate(x, scratch);
        self.combine(x, &scratch.responsibilities, out);
    }

    /// `sum_k weights_k (A^k x + b^k)` for given convex weights (e.g. responsibilities from
    /// [`Gmr::evaluate`]), written into `out`. Allocation-free.
    ///
    /// # Panics
    /// If a length does not match the model.
    #[track_caller]
    pub fn combine(&self, x: &[f64], weights: &[f64], out: &mut [f64]) {
        let (m, o) = (self.input_dim, self.output_dim);
        assert_eq!(x.len(), m, "input has the wrong dimension");
        assert_eq!(out.len(), o, "output has the wrong dimension");
        assert_eq!(
            weights.len(),
            self.n_components(),
            "one weight per component"
        );
        if !self.packed_affine2.is_empty() {
            let (x0, x1) = (x[0], x[1]);
            let (mut y0, mut y1) = (0.0, 0.0);
            for (c, &h) in self.packed_affine2.iter().zip(weights) {
                y0 += h * (c[0] * x0 + c[1] * x1 + c[4]);
                y1 += h * (c[2] * x0 + c[3] * x1 + c[5]);
            }
            out[0] = y0;
            out[1] = y1;
            return;
        }
        out.fill(0.0);
        let components = self
            .slopes
            .chunks_exact(o * m)
            .zip(self.offsets.chunks_exact(o))
            .zip(weights);
        for ((slope, offset), &h) in components {
            if h == 0.0 {
                continue;
            }
            for ((o_r, row), b_r) in out.iter_mut().zip(slope.chunks_exact(m)).zip(offset) {
                let ax: f64 = row.iter().zip(x).map(|(a, xi)| a * xi).sum();
                *o_r += h * (ax + b_r);
            }
        }
    }

    /// The conditional mean (as [`Gmr::predict`]) and the conditional covariance of the
    /// mixture, `sum_k h^k (C^k + y^k y^k^T) - y y^T` with `y^k = A^k x + b^k` (law of total
    /// covariance), written into `mean` (`o`) and `covariance` (`o x o`). Allocation-free.
    ///
    /// # Panics
    /// If a length does not match the model.
    #[track_caller]
    pub fn predict_with_covariance(
        &self,
        x: &[f64],
        mean: &mut [f64],
        covariance: &mut [f64],
        scratch: &mut GmrScratch,
    ) {
        let o = self.output_dim;
        assert_eq!(covariance.len(), o * o, "covariance needs o x o entries");
        self.predict(x, mean, scratch);
        covariance.fill(0.0);
        let component_output = |k: usize, r: usize| -> f64 {
            let row = &self.slope(k)[r * self.input_dim..(r + 1) * self.input_dim];
            self.offset(k)[r] + row.iter().zip(x).map(|(a, xi)| a * xi).sum::<f64>()
        };
        for (k, &h) in scratch.responsibilities.iter().enumerate() {
            if h == 0.0 {
                continue;
            }
            let conditional = self.conditional_covariance(k);
            for r in 0..o {
                let yr = component_output(k, r);
                for c in 0..=r {
                    let yc = component_output(k, c);
                    covariance[r * o + c] += h * (conditional[r * o + c] + yr * yc);
                }
            }
        }
        for r in 0..o {
            for c in 0..=r {
                let value = covariance[r * o + c] - mean[r] * mean[c];
                covariance[r * o + c] = value;
                covariance[c * o + r] = value;
            }
        }
    }

    /// Predicts every row of `inputs` (`n x m` row-major) into `outputs` (`n x o`).
    ///
    /// # Errors
    /// [`GmmError::LengthMismatch`] if the lengths do not describe the same `n` points;
    /// [`GmmError::NonFinite`] for a NaN or infinite input.
    pub fn predict_batch(&self, inputs: &[f64], outputs: &mut [f64]) -> Result<(), GmmError> {
        let n = inputs.len() / self.input_dim;
        if inputs.len() != n * self.input_dim {
            return Err(GmmError::LengthMismatch {
                what: "inputs (a multiple of the input dimension)",
                expected: n * self.input_dim,
                actual: inputs.len(),
            });
        }
        if outputs.len() != n * self.output_dim {
            return Err(GmmError::LengthMismatch {
                what: "outputs",
                expected: n * self.output_dim,
                actual: outputs.len(),
            });
        }
        if let Some(index) = inputs.iter().position(|v| !v.is_finite()) {
            return Err(GmmError::NonFinite {
                what: "inputs",
                index,
            });
        }
        let mut scratch = self.scratch();
        for (x, y) in inputs
            .chunks_exact(self.input_dim)
            .zip(outputs.chunks_exact_mut(self.output_dim))
        {
            self.predict(x, y, &mut scratch);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use faer::linalg::solvers::DenseSolveCore;
    use proptest::prelude::*;

    /// A random but valid mixture: covariances `scale^2 (B B^T + 0.1 I)`, means `scale * raw`.
    /// Zero weights are kept; if every weight is zero the first becomes 1.
    fn mixture_from(
        d: usize,
        raw_weights: &[f64],
        raw_means: &[f64],
        raw_factors: &[f64],
        scale: f64,
    ) -> GaussianMixture {
        let k = raw_weights.len();
        let mut raw_weights = raw_weights.to_vec();
        if raw_weights.iter().all(|w| *w == 0.0) {
            raw_weights[0] = 1.0;
        }
        let sum: f64 = raw_weights.iter().sum();
        let weights = raw_weights.iter().map(|w| w / sum).collect();
        let means = raw_means.iter().map(|m| m * scale).collect();
        let mut covariances = vec![0.0; k * d * d];
        for c in 0..k {
            let b = &raw_factors[c * d * d..(c + 1) * d * d];
            for i in 0..d {
                for j in 0..d {
                    let dot: f64 = (0..d).map(|p| b[i * d + p] * b[j * d + p]).sum();
                    covariances[c * d * d + i * d + j] =
                        scale * scale * (dot + if i == j { 0.1 } else { 0.0 });
                }
            }
        }
        GaussianMixture::new(d, weights, means, covariances).unwrap()
    }

    fn frobenius(a: &Mat<f64>) -> f64 {
        let mut s = 0.0;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                s += a[(i, j)] * a[(i, j)];
            }
        }
        s.sqrt()
    }

    fn norm(v: &[f64]) -> f64 {
        v.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// The regression computed by another route (explicit inverses and determinants with
    /// faer, `y^k = m_y + A (x - m_x)`, densities exponentiated relative to the largest),
    /// and the rounding error either route may make, per output.
    struct Oracle {
        prediction: Vec<f64>,
        tolerance: Vec<f64>,
    }

    fn oracle(mixture: &GaussianMixture, m: usize, x: &[f64]) -> Oracle {
        let d = mixture.dim();
        let o = d - m;
        let k_count = mixture.n_components();
        let mut log_terms = Vec::new();
        let mut outputs = Vec::new();
        // Per component: condition number bound, and the magnitudes the rounding scales with.
        let mut conditions = Vec::new();
        let mut term_sizes = Vec::new();
        let mut log_term_sizes = Vec::new();
        for k in 0..k_count {
            let cov = mixture.covariance(k);
            let mean = mixture.mean(k);
            let sxx = Mat::from_fn(m, m, |i, j| cov[i * d + j]);
            let inv = sxx.partial_piv_lu().inverse();
            let det = sxx.determinant();
            let diff = Mat::from_fn(m, 1, |i, _| x[i] - mean[i]);
            let quad = (diff.transpose() * &inv * &diff)[(0, 0)];
            let log_normaliser =
                0.5 * det.ln() + 0.5 * m as f64 * (2.0 * std::f64::consts::PI).ln();
            log_terms.push(mixture.weights()[k].ln() - 0.5 * quad - log_normaliser);
            let syx = Mat::from_fn(o, m, |i, j| cov[(m + i) * d + j]);
            let a = &syx * &inv;
            let y = Mat::from_fn(o, 1, |i, _| mean[m + i]) + &a * &diff;
            outputs.push((0..o).map(|i| y[(i, 0)]).collect::<Vec<_>>());
            // ||S||_F ||S^-1||_F bounds the 2-norm condition number of S_xx from above.
            conditions.push(frobenius(&sxx) * frobenius(&inv));
            // What `b = m_y - A m_x` and `A x` sum, per output: |m_y| + |A| (|x| + |m_x|).
            let reach = norm(x) + norm(&mean[..m]);
            term_sizes.push(
                (0..o)
                    .map(|r| mean[m + r].abs() + frobenius(&a) * reach)
                    .collect::<Vec<_>>(),
            );
            // What the log-density sums: the quadratic form, ln det and the constants.
            log_term_sizes.push(1.0 + quad + log_normaliser.abs());
        }
        let max = log_terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let total: f64 = log_terms.iter().map(|l| (l - max).exp()).sum();
        let h: Vec<f64> = log_terms.iter().map(|l| (l - max).exp() / total).collect();
        // Errors from a solve, a factorisation and d-term sums: gamma_d-style bounds
        // c d eps, with c = 32 covering the bounds' constants.
        let unit = 32.0 * d as f64 * f64::EPSILON;
        // A log-density error dl_k moves h_k by h_k (dl_k - sum_j h_j dl_j).
        let log_error: Vec<f64> = (0..k_count)
            .map(|k| unit * conditions[k] * log_term_sizes[k])
            .collect();
        let mean_log_error: f64 = (0..k_count)
            .filter(|&k| h[k] > 0.0)
            .map(|k| h[k] * log_error[k])
            .sum();
        let mut prediction = vec![0.0; o];
        let mut tolerance = vec![0.0; o];
        for k in (0..k_count).filter(|&k| h[k] > 0.0) {
            for r in 0..o {
                prediction[r] += h[k] * outputs[k][r];
                tolerance[r] += h[k] * unit * conditions[k] * term_sizes[k][r]
                    + h[k] * outputs[k][r].abs() * (log_error[k] + mean_log_error)
                    // The GMR skips terms below e^-40 of the largest (NEGLIGIBLE_LOG_RATIO).
                    + 2.0 * (-40f64).exp() * outputs[k][r].abs();
            }
        }
        Oracle {
            prediction,
            tolerance,
        }
    }

    /// Asserts that the GMR at `x` matches the oracle within the oracle's error bound.
    fn check_against_oracle(mixture: &GaussianMixture, m: usize, x: &[f64]) -> Result<(), String> {
        let gmr = mixture.regression(m).map_err(|e| e.to_string())?;
        let mut scratch = gmr.scratch();
        let mut out = vec![0.0; gmr.output_dim()];
        gmr.predict(x, &mut out, &mut scratch);
        let expected = oracle(mixture, m, x);
        let rows = out
            .iter()
            .zip(&expected.prediction)
            .zip(&expected.tolerance);
        for (r, ((a, b), tol)) in rows.enumerate() {
            // Written so that a NaN fails.
            let within = (a - b).abs() <= *tol;
            if !within {
                return Err(format!(
                    "output {r}: gmr {a} vs oracle {b}, tolerance {tol:e}"
                ));
            }
        }
        let h_sum: f64 = scratch.responsibilities().iter().sum();
        // K values each rounded once when scaled by 1 / sum, then summed: K eps each way.
        let h_tol = 4.0 * gmr.n_components() as f64 * f64::EPSILON;
        let within = (h_sum - 1.0).abs() <= h_tol;
        if !within {
            return Err(format!("responsibilities sum to {h_sum}"));
        }
        Ok(())
    }

    #[test]
    fn linear_single_component_is_exact() {
        let mixture =
            GaussianMixture::new(2, vec![1.0], vec![1.0, -2.0], vec![1.0, -2.0, -2.0, 4.5])
                .unwrap();
        let gmr = mixture.regression(1).unwrap();
        assert_eq!(gmr.slope(0), &[-2.0]);
        assert_eq!(gmr.offset(0), &[0.0]);
        // 4.5 - (-2)(-2): two rounded operations on terms of size 4.5.
        assert!((gmr.conditional_covariance(0)[0] - 0.5).abs() <= 4.0 * 4.5 * f64::EPSILON);
    }

    #[test]
    fn non_finite_derived_quantities_are_rejected() {
        // Issue 11 item 4: valid parameters whose offset b = m_y - A m_x overflows.
        let mixture =
            GaussianMixture::new(2, vec![1.0], vec![1e308, 0.0], vec![1.0, 2.0, 2.0, 5.0]).unwrap();
        assert!(matches!(
            mixture.regression(1),
            Err(GmmError::NonFiniteDerived {
                component: 0,
                quantity: "regression offset"
            })
        ));
        // Loading the same parameters gives the same typed error.
        let raw = GmrParameters {
            mixture: mixture.to_parameters(),
            input_dim: 1,
        };
        assert!(matches!(
            Gmr::from_parameters(raw),
            Err(GmmError::NonFiniteDerived { .. })
        ));
        // (A slope that overflows already overflows the mixture's own inverse factor, so the
        // mixture is refused first: see `SingularCovariance`.)
    }

    #[test]
    fn rejects_bad_split() {
        let mixture =
            GaussianMixture::new(2, vec![1.0], vec![0.0; 2], vec![1.0, 0.0, 0.0, 1.0]).unwrap();
        assert!(matches!(
            mixture.regression(0),
            Err(GmmError::InvalidInputDimension {
                input_dim: 0,
                dim: 2
            })
        ));
        assert!(matches!(
            mixture.regression(2),
            Err(GmmError::InvalidInputDimension {
                input_dim: 2,
                dim: 2
            })
        ));
    }

    #[test]
    fn covariance_matches_total_variance_for_one_component() {
        let mixture = GaussianMixture::new(
            3,
            vec![1.0],
            vec![0.5, 0.0, 1.0],
            vec![2.0, 0.3, 0.4, 0.3, 1.0, 0.1, 0.4, 0.1, 1.5],
        )
        .unwrap();
        let gmr = mixture.regression(2).unwrap();
        let mut scratch = gmr.scratch();
        let (mut mean, mut cov) = ([0.0], [0.0]);
        gmr.predict_with_covariance(&[1.0, 2.0], &mut mean, &mut cov, &mut scratch);
        let conditional = gmr.conditional_covariance(0)[0];
        // `C + y^2 - y^2`: the error scales with the terms summed, C and y^2.
        let tol = 8.0 * f64::EPSILON * (conditional.abs() + mean[0] * mean[0]);
        assert!(
            (cov[0] - conditional).abs() <= tol,
            "{} vs {conditional}",
            cov[0]
        );
    }

    #[test]
    fn batch_checks_lengths_and_values() {
        let mixture =
            GaussianMixture::new(2, vec![1.0], vec![0.0; 2], vec![1.0, 0.5, 0.5, 1.0]).unwrap();
        let gmr = mixture.regression(1).unwrap();
        let mut out = [0.0; 2];
        assert!(gmr.predict_batch(&[1.0, 2.0], &mut out).is_ok());
        // 0.5 / 1 * 2: one rounding on a value of size 1.
        assert!((out[1] - 1.0).abs() <= 2.0 * f64::EPSILON);
        assert!(matches!(
            gmr.predict_batch(&[1.0, 2.0, 3.0], &mut out),
            Err(GmmError::LengthMismatch {
                what: "outputs",
                ..
            })
        ));
        assert!(matches!(
            gmr.predict_batch(&[1.0, f64::NAN], &mut out),
            Err(GmmError::NonFinite { index: 1, .. })
        ));
    }

    /// Issue 15: an output of about 2.8 that is the difference of terms of about 1e3
    /// (`b = m_y - A m_x` against `A x`). A tolerance relative to the output failed here at
    /// random; relative to the terms summed it is a property of the computation.
    #[test]
    fn cancelling_prediction_matches_the_oracle() {
        let mixture = GaussianMixture::new(
            3,
            vec![1.0],
            vec![1818.1, -581.65, -1239.2],
            vec![
                460648.9, -658901.9, -488909.0, //
                -658901.9, 1310776.9, 888060.8, //
                -488909.0, 888060.8, 1014848.9,
            ],
        )
        .unwrap();
        let x = [-1.578 * 1818.1, -0.639 * 1818.1];
        check_against_oracle(&mixture, 2, &x).unwrap();
        // The case does cancel: the output is far smaller than the terms it is made of.
        let gmr = mixture.regression(2).unwrap();
        let mut out = [0.0];
        gmr.predict(&x, &mut out, &mut gmr.scratch());
        let terms = gmr.offset(0)[0].abs() + gmr.slope(0)[0].abs() * x[0].abs();
        assert!(
            out[0].abs() < 1e-2 * terms,
            "{} against terms of {terms}",
            out[0]
        );
    }

    /// Scales from tiny to huge.
    fn scale() -> impl Strategy<Value = f64> {
        prop_oneof![Just(1e-6), Just(1e-3), Just(1.0), Just(1e3), Just(1e6)]
    }

    fn mixture_strategy() -> impl Strategy<Value = (usize, usize, GaussianMixture)> {
        (1usize..=3, 1usize..=3, 1usize..=6, scale())
            .prop_flat_map(|(m, o, k, scale)| {
                let d = m + o;
                (
                    Just((m, d, scale)),
                    // Exact zeros and ties among the weights and means.
                    prop::collection::vec(prop_oneof![Just(0.0), Just(0.5), 0.05f64..1.0], k),
                    prop::collection::vec(prop_oneof![Just(0.0), Just(1.0), -3.0f64..3.0], k * d),
                    prop::collection::vec(-1.0f64..1.0, k * d * d),
                )
            })
            .prop_map(|((m, d, scale), w, mu, b)| (m, d, mixture_from(d, &w, &mu, &b, scale)))
    }

    proptest! {
        // ProptestConfig::default() honours PROPTEST_CASES.
        #![proptest_config(ProptestConfig::default())]

        #[test]
        fn prediction_equals_dense_oracle(
            (m, _d, mixture) in mixture_strategy(),
            raw_x in prop::collection::vec(prop_oneof![Just(0.0), -4.0f64..4.0], 3),
        ) {
            let scale = mixture.means().iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-3);
            let x: Vec<f64> = raw_x[..m].iter().map(|v| v * scale).collect();
            if let Err(message) = check_against_oracle(&mixture, m, &x) {
                return Err(TestCaseError::fail(message));
            }
        }

        #[test]
        fn finite_far_from_the_data(
            (m, _d, mixture) in mixture_strategy(),
            direction in prop::collection::vec(-1.0f64..1.0, 3),
            distance in prop_oneof![Just(1e3), Just(1e6), Just(1e9)],
        ) {
            let gmr = mixture.regression(m).unwrap();
            let x: Vec<f64> = direction[..m].iter().map(|v| v * distance).collect();
            let mut scratch = gmr.scratch();
            let mut out = vec![0.0; gmr.output_dim()];
            let mut cov = vec![0.0; gmr.output_dim() * gmr.output_dim()];
            gmr.predict_with_covariance(&x, &mut out, &mut cov, &mut scratch);
            prop_assert!(out.iter().all(|v| v.is_finite()));
            prop_assert!(cov.iter().all(|v| v.is_finite()));
            prop_assert!(scratch.responsibilities().iter().all(|h| (0.0..=1.0).contains(h)));
            prop_assert!(scratch.log_densities().iter().all(|l| l.is_finite()));
        }
    }

    #[test]
    fn serde_round_trip_rebuilds_the_cache() {
        let mixture = mixture_from(4, &[0.2, 0.8], &[0.1; 8], &[0.3; 32], 1.0);
        let gmr = mixture.regression(2).unwrap();
        let bytes = bincode::serde::encode_to_vec(&gmr, bincode::config::standard()).unwrap();
        let (raw, _): (GmrParameters, usize) =
            bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
        assert_eq!(raw, gmr.to_parameters());
        assert_eq!(Gmr::from_parameters(raw).unwrap(), gmr);
    }
}
