//! The target-dependent part of the control law and the one implementation of the
//! controlled velocity (6) with the E3 law.

use cgmr_contraction::GainSet;
use cgmr_gmm::Gmr;

/// Everything of the control law that depends on the target `x*`: `x*` itself,
/// `A^k x* + b^k` per component, and the packed per-component arrays of the 2-D hot path.
/// A model holds one; each [`crate::Controller`] holds its own copy, so that moving a
/// running controller's target touches nothing shared and allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Steering {
    target: Vec<f64>,
    /// `A^k x* + b^k`, `K x m`.
    offsets: Vec<f64>,
    /// Hot-path copy for `m = 2` (empty otherwise), per component:
    /// `A` row-major (4), `b` (2), `diag U` (2), `A x* + b` (2).
    packed2: Vec<[f64; 10]>,
}

impl Steering {
    /// The arrays for `target` (of the GMR's input dimension, checked by the caller).
    pub(crate) fn new(gmr: &Gmr, gains: &GainSet, target: &[f64]) -> Self {
        let (m, k_count) = (gmr.input_dim(), gmr.n_components());
        let mut steering = Steering {
            target: target.to_vec(),
            offsets: vec![0.0; k_count * m],
            packed2: if m == 2 {
                vec![[0.0; 10]; k_count]
            } else {
                Vec::new()
            },
        };
        steering.retarget(gmr, gains, target);
        steering
    }

    /// Recomputes the arrays for a new target in place (no allocation).
    ///
    /// # Panics
    /// If `target` does not have the model's dimension.
    #[track_caller]
    pub(crate) fn retarget(&mut self, gmr: &Gmr, gains: &GainSet, target: &[f64]) {
        let m = gmr.input_dim();
        self.target.copy_from_slice(target);
        for k in 0..gmr.n_components() {
            gmr.component_prediction(k, target, &mut self.offsets[k * m..(k + 1) * m]);
        }
        for (k, packed) in self.packed2.iter_mut().enumerate() {
            let (a, b, u) = (gmr.slope(k), gmr.offset(k), gains.gains_of(k));
            let c = &self.offsets[2 * k..2 * k + 2];
            *packed = [a[0], a[1], a[2], a[3], b[0], b[1], u[0], u[1], c[0], c[1]];
        }
    }

    /// The target `x*`.
    pub(crate) fn target(&self) -> &[f64] {
        &self.target
    }

    /// The controlled velocity for given responsibilities `h` (from evaluating the GMR at
    /// `x`) and activation `omega`:
    /// `sum_k h_k [A^k x + b^k + omega (U^k (x - x*) - (A^k x* + b^k))]`, into `out`.
    #[inline]
    pub(crate) fn combine(
        &self,
        gmr: &Gmr,
        gains: &GainSet,
        x: &[f64],
        omega: f64,
        responsibilities: &[f64],
        out: &mut [f64],
    ) {
        if !self.packed2.is_empty() {
            let (x0, x1) = (x[0], x[1]);
            let (e0, e1) = (x0 - self.target[0], x1 - self.target[1]);
            let (mut y0, mut y1) = (0.0, 0.0);
            for (c, &h) in self.packed2.iter().zip(responsibilities) {
                // Components beyond the GMR's cut have exactly 0 and, along a motion, the
                // same ones from tick to tick: a well-predicted skip.
                if h == 0.0 {
                    continue;
                }
                y0 += h * (c[0] * x0 + c[1] * x1 + c[4] + omega * (c[6] * e0 - c[8]));
                y1 += h * (c[2] * x0 + c[3] * x1 + c[5] + omega * (c[7] * e1 - c[9]));
            }
            out[0] = y0;
            out[1] = y1;
            return;
        }
        let m = gmr.input_dim();
        out.fill(0.0);
        for (k, &h) in responsibilities.iter().enumerate() {
            if h == 0.0 {
                continue;
            }
            let a = gmr.slope(k);
            let b = gmr.offset(k);
            let u = gains.gains_of(k);
            let offset = &self.offsets[k * m..(k + 1) * m];
            for r in 0..m {
                let row = &a[r * m..(r + 1) * m];
                let ax: f64 = row.iter().zip(x).map(|(a, xi)| a * xi).sum();
                let control = u[r] * (x[r] - self.target[r]) - offset[r];
                out[r] += h * (ax + b[r] + omega * control);
            }
        }
    }
}
