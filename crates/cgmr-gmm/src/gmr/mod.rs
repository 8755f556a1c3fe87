//! Gaussian mixture regression: the conditional of a joint mixture on its first dimensions.

use faer::Mat;
use faer::linalg::solvers::Solve;
use serde::{Deserialize, Serialize};

use crate::GmmError;
use crate::linalg;
use crate::mixture::{GaussianMixture, MixtureParameters, normalise_log_weights};
use crate::simd::{Isa, Portable4};

mod lanes;

use lanes::with_lanes;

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
        self.check_scratch(x, scratch);
        if let Some(model) = &self.lanes {
            let degenerate =
                with_lanes!(model, l => self.evaluate_lanes::<_, false>(l, x, scratch).is_none());
            if degenerate {
                self.fall_back_to_priors(scratch);
            }
            return;
        }
        let k_count = self.n_components();
        // Fixed small dimensions get fully unrolled kernels.
        match self.input_dim {
            1 => self.log_densities_fixed::<1>(x, scratch),
            3 => self.log_densities_fixed::<3>(x, scratch),
            _ => self.log_terms_any(x, scratch),
        }
        normalise_log_weights(
            &mut scratch.responsibilities[..k_count],
            self.mixture.weights(),
        );
    }

    /// Log-densities and weighted log-terms one component at a time, for any dimension.
    fn log_terms_any(&self, x: &[f64], scratch: &mut GmrScratch) {
        for k in 0..self.n_components() {
            let log_density = self.input_log_density(k, x);
            scratch.log_densities[k] = log_density;
            scratch.responsibilities[k] = self.log_weights[k] + log_density;
        }
    }

    #[inline]
    #[track_caller]
    fn check_scratch(&self, x: &[f64], scratch: &GmrScratch) {
        assert_eq!(x.len(), self.input_dim, "input has the wrong dimension");
        assert!(
            scratch.len == self.n_components(),
            "scratch was made for a model with another number of components"
        );
    }

    /// The lane kernel in the build the CPU runs, with `PREDICT` the regression too (`o = M`);
    /// `None` for a degenerate log-sum-exp.
    #[inline(always)]
    fn evaluate_lanes<const M: usize, const PREDICT: bool>(
        &self,
        lanes: &lanes::Lanes<M>,
        x: &[f64],
        scratch: &mut GmrScratch,
    ) -> Option<[f64; M]> {
        let mut point = [0.0; M];
        point.copy_from_slice(x);
        let (log_densities, responsibilities) =
            (&mut scratch.log_densities, &mut scratch.responsibilities);
        match self.isa {
            Isa::Portable => lanes::evaluate::<Portable4, M, PREDICT>(
                lanes,
                point,
                log_densities,
                responsibilities,
            ),
            // SAFETY: `Isa::Avx2` is only chosen when the CPU has AVX2 and FMA.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe {
                lanes::evaluate_avx2::<M, PREDICT>(lanes, point, log_densities, responsibilities)
            },
        }
    }

    /// [`Gmr::predict`] by the lane kernel (`o = M`), fused with the evaluation: the affine
    /// maps are summed in the lanes as the terms are made (so this may differ from `combine`
    /// in the last bits).
    #[inline(always)]
    fn predict_lanes<const M: usize>(
        &self,
        lanes: &lanes::Lanes<M>,
        x: &[f64],
        out: &mut [f64],
        scratch: &mut GmrScratch,
    ) {
        match self.evaluate_lanes::<M, true>(lanes, x, scratch) {
            Some(prediction) => out.copy_from_slice(&prediction),
            None => {
                self.fall_back_to_priors(scratch);
                lanes::combine(lanes, x, self.mixture.weights(), out);
            }
        }
    }

    /// What a degenerate log-sum-exp gives (no finite log-term: the point's distances
    /// overflow): the priors, as `normalise_log_weights` does.
    #[cold]
    fn fall_back_to_priors(&self, scratch: &mut GmrScratch) {
        scratch.responsibilities[..self.n_components()].copy_from_slice(self.mixture.weights());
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
        if let (true, Some(model)) = (self.output_dim == self.input_dim, &self.lanes) {
            self.check_scratch(x, scratch);
            with_lanes!(model, l => self.predict_lanes(l, x, out, scratch));
            return;
        }
        self.evaluate(x, scratch);
        self.combine(x, scratch.responsibilities(), out);
    }

    /// [`Gmr::predict`] by the general path for any dimension, one component at a time with
    /// the scalar `exp`: the reference the vectorised 2-D and 3-D path is tested and benchmarked
    /// against. Allocation-free.
    ///
    /// # Panics
    /// As [`Gmr::predict`].
    #[doc(hidden)]
    #[track_caller]
    pub fn predict_reference(&self, x: &[f64], out: &mut [f64], scratch: &mut GmrScratch) {
        assert_eq!(out.len(), self.output_dim, "output has the wrong dimension");
        self.check_scratch(x, scratch);
        let k_count = self.n_components();
        self.log_terms_any(x, scratch);
        normalise_log_weights(
            &mut scratch.responsibilities[..k_count],
            self.mixture.weights(),
        );
        self.combine_any(x, &scratch.responsibilities[..k_count], out);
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
        if let (true, Some(model)) = (o == m, &self.lanes) {
            with_lanes!(model, l => lanes::combine(l, x, weights, out));
            return;
        }
        self.combine_any(x, weights, out);
    }

    /// [`Gmr::combine`] for any dimensions, one component at a time.
    fn combine_any(&self, x: &[f64], weights: &[f64], out: &mut [f64]) {
        let (m, o) = (self.input_dim, self.output_dim);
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
        for (k, &h) in scratch.responsibilities().iter().enumerate() {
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
        let mut one_by_one = |inputs: &[f64], outputs: &mut [f64]| {
            for (x, y) in inputs
                .chunks_exact(self.input_dim)
                .zip(outputs.chunks_exact_mut(self.output_dim))
            {
                self.predict(x, y, &mut scratch);
            }
        };
        let done = match (self.output_dim == self.input_dim, &self.lanes) {
            (true, Some(model)) => {
                with_lanes!(model, l => self.predict_many(l, inputs, outputs, &mut one_by_one))
            }
            _ => 0,
        };
        one_by_one(
            &inputs[done * self.input_dim..],
            &mut outputs[done * self.output_dim..],
        );
        Ok(())
    }

    /// The leading multiple of four points of a batch by the lane kernel (`o = M`), four
    /// points across the lanes; returns how many it did. A group it declines (a degenerate
    /// log-sum-exp) goes to `fallback`.
    fn predict_many<const M: usize>(
        &self,
        lanes: &lanes::Lanes<M>,
        inputs: &[f64],
        outputs: &mut [f64],
        fallback: &mut impl FnMut(&[f64], &mut [f64]),
    ) -> usize {
        // One row of log-terms per component: a bounded allocation, K rows.
        let mut batch = lanes::Batch {
            lanes,
            inputs,
            outputs,
            terms: vec![[0.0; lanes::LANES]; self.n_components()],
        };
        match self.isa {
            Isa::Portable => lanes::predict_many::<Portable4, M>(&mut batch, fallback),
            // SAFETY: `Isa::Avx2` is only chosen when the CPU has AVX2 and FMA.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { lanes::predict_many_avx2(&mut batch, fallback) },
        }
    }
}

#[cfg(test)]
mod tests;
