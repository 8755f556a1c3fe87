//! The plain GMR field as a [`VectorField`].

use cgmr_gmm::{Gmr, GmrScratch};

use cgmr_core::{CoreError, VectorField};

use crate::SimError;

/// The plain GMR field, the paper's equation (1): no stabilisation, so it may have spurious
/// attractors.
#[derive(Clone, Debug)]
pub struct GmrField {
    gmr: Gmr,
}

impl GmrField {
    /// Wraps a GMR whose input and output dimensions agree (position to velocity).
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] if they differ.
    pub fn new(gmr: Gmr) -> Result<Self, SimError> {
        if gmr.input_dim() != gmr.output_dim() {
            return Err(CoreError::DimensionMismatch {
                what: "GMR output (a velocity field needs output = input dimension)",
                expected: gmr.input_dim(),
                actual: gmr.output_dim(),
            }
            .into());
        }
        Ok(GmrField { gmr })
    }

    /// The regression.
    pub fn gmr(&self) -> &Gmr {
        &self.gmr
    }
}

impl VectorField for GmrField {
    type Scratch = GmrScratch;

    fn dim(&self) -> usize {
        self.gmr.input_dim()
    }

    fn scratch(&self) -> GmrScratch {
        self.gmr.scratch()
    }

    #[inline]
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut GmrScratch) {
        self.gmr.predict(x, out, scratch);
    }
}
