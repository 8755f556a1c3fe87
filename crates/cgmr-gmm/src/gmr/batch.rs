//! Predicting many points at once.

use super::Gmr;
use super::lanes::{self, with_lanes};
use crate::GmmError;
use crate::simd::{Isa, Portable4};

impl Gmr {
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
