//! A learned SEDS model: the GMR field of a stable mixture, with its constraints checked.

use cgmr_core::VectorField;
use cgmr_gmm::{Gmr, GmrScratch};
use cgmr_sim::GmrField;

use crate::BaselineError;
use crate::linalg::{mat_vec, max_eigenvalue_of_symmetric_sum, symmetric_eigen};

/// A learned SEDS model: its GMR is the velocity field.
#[derive(Clone, Debug)]
pub struct SedsModel {
    field: GmrField,
    target: Vec<f64>,
}

impl SedsModel {
    pub(super) fn new(gmr: Gmr, target: Vec<f64>) -> Result<Self, BaselineError> {
        Ok(SedsModel {
            field: GmrField::new(gmr)?,
            target,
        })
    }

    /// The regression (positions to velocities).
    pub fn gmr(&self) -> &Gmr {
        self.field.gmr()
    }

    /// The velocity field (the plain GMR field of the learned mixture).
    pub fn field(&self) -> &GmrField {
        &self.field
    }

    /// The target `x*`.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Checks SEDS's sufficient stability conditions on the regression as it will run (its
    /// slopes and offsets recomputed from the mixture): every `A^k + A^k^T` negative
    /// definite and `b^k = -A^k x*` to rounding. Covariances are positive definite by
    /// construction of the mixture. Returns the largest eigenvalue of `A^k + A^k^T`.
    ///
    /// # Errors
    /// [`BaselineError::UnstableComponent`], [`BaselineError::OffsetConstraint`].
    pub fn verify_constraints(&self) -> Result<f64, BaselineError> {
        let gmr = self.gmr();
        let m = gmr.input_dim();
        let mut worst = f64::NEG_INFINITY;
        let mut ax = vec![0.0; m];
        for k in 0..gmr.n_components() {
            let a = gmr.slope(k);
            let max_eigenvalue = max_eigenvalue_of_symmetric_sum(a, m);
            if max_eigenvalue.is_nan() || max_eigenvalue >= 0.0 {
                return Err(BaselineError::UnstableComponent {
                    component: k,
                    max_eigenvalue,
                });
            }
            worst = worst.max(max_eigenvalue);
            mat_vec(a, &self.target, m, &mut ax);
            let b = gmr.offset(k);
            let residual = norm(&b.iter().zip(&ax).map(|(b, ax)| b + ax).collect::<Vec<_>>());
            let mean = gmr.input_mean(k);
            let a_norm = norm(a);
            let scale = norm(b) + a_norm * (norm(&self.target) + norm(mean)) + f64::MIN_POSITIVE;
            // The GMR recomputes A = Sigma_vx Sigma_xx^-1: its rounding grows with the
            // condition number of Sigma_xx.
            let tolerance = scale * (1e-10f64).max(100.0 * f64::EPSILON * self.condition(k));
            if residual.is_nan() || residual > tolerance {
                return Err(BaselineError::OffsetConstraint {
                    component: k,
                    residual,
                });
            }
        }
        Ok(worst)
    }

    /// Condition number of the position covariance of component `k`.
    fn condition(&self, k: usize) -> f64 {
        let m = self.gmr().input_dim();
        let cov = self.gmr().mixture().covariance(k);
        let mut block = vec![0.0; m * m];
        for i in 0..m {
            block[i * m..(i + 1) * m].copy_from_slice(&cov[i * 2 * m..i * 2 * m + m]);
        }
        let mut values = vec![0.0; m];
        let mut vectors = vec![0.0; m * m];
        symmetric_eigen(&block, m, &mut values, &mut vectors);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        if min > 0.0 { max / min } else { f64::INFINITY }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// The model is its GMR field (delegated, one implementation).
impl VectorField for SedsModel {
    type Scratch = GmrScratch;

    fn dim(&self) -> usize {
        self.field.dim()
    }

    fn scratch(&self) -> GmrScratch {
        self.field.scratch()
    }

    #[inline]
    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut GmrScratch) {
        self.field.velocity(x, out, scratch);
    }
}
