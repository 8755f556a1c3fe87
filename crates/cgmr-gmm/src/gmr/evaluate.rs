//! Evaluating a [`Gmr`]: log-densities, responsibilities and predictions at one point, by
//! the lane kernels for 2-D and 3-D inputs and by the general path for any dimension.

use super::lanes::{self, with_lanes};
use super::{Gmr, GmrScratch};
use crate::linalg;
use crate::mixture::normalise_log_weights;
use crate::simd::{Isa, Portable4};

impl Gmr {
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
}
