//! SEDS-II / CLF-DM part 2: a GMR field made to descend a learned energy at run time, as
//! the original `DS_stabilizer.m` does.

use cgmr_core::VectorField;
use cgmr_gmm::{Gmr, GmrScratch};
use cgmr_sim::GmrField;

use crate::BaselineError;
use crate::clf::Wsaqf;

/// The original's `rho0` (its demonstration script): 1, a speed in the data's units, mm/s
/// on LASA.
pub const ORIGINAL_RHO0: f64 = 1.0;
/// The original's `kappa0`: 0.1, an inverse squared length in the data's units, per mm^2
/// on LASA.
pub const ORIGINAL_KAPPA0: f64 = 0.1;
/// How many times the original's per-step rescaling may shrink the velocity.
const RESCALING_ROUNDS: usize = 10;

/// The run-time correction's minimum rate of descent,
/// `rho(x) = rho0 (1 - exp(-kappa0 |x - x*|^2)) |grad V(x)|`.
///
/// The factor `|grad V|` makes the correction independent of the scale of `V`: where the
/// regression stalls (`grad V^T f = 0`) the corrected field moves down the gradient at
/// [`Correction::stall_speed`] `= rho0 (1 - exp(-kappa0 |x - x*|^2))`, about `rho0` away
/// from the target. So `rho0` is a speed and `kappa0` an inverse squared length, both in
/// the data's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Correction {
    rho0: f64,
    kappa0: f64,
}

impl Correction {
    /// Validates `rho0` and `kappa0`.
    ///
    /// # Errors
    /// [`BaselineError::InvalidSetting`] unless both are finite and non-negative.
    pub fn new(rho0: f64, kappa0: f64) -> Result<Self, BaselineError> {
        for (name, value) in [("rho0", rho0), ("kappa0", kappa0)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(BaselineError::InvalidSetting {
                    name,
                    value,
                    expected: "finite and non-negative",
                });
            }
        }
        Ok(Correction { rho0, kappa0 })
    }

    /// The original's values, [`ORIGINAL_RHO0`] and [`ORIGINAL_KAPPA0`] (for data in mm
    /// and s).
    pub fn original() -> Self {
        Correction {
            rho0: ORIGINAL_RHO0,
            kappa0: ORIGINAL_KAPPA0,
        }
    }

    /// `rho0`.
    pub fn rho0(&self) -> f64 {
        self.rho0
    }

    /// `kappa0`.
    pub fn kappa0(&self) -> f64 {
        self.kappa0
    }

    /// `rho0 (1 - exp(-kappa0 d^2))` for `squared_distance = d^2 = |x - x*|^2`: the speed
    /// of the corrected field where the regression stalls.
    pub fn stall_speed(&self, squared_distance: f64) -> f64 {
        // -expm1(-a) = 1 - exp(-a), without cancellation near the target.
        self.rho0 * -(-self.kappa0 * squared_distance).exp_m1()
    }

    /// `rho = stall_speed(|x - x*|^2) |grad V(x)|`.
    pub fn rho(&self, squared_distance: f64, gradient_norm: f64) -> f64 {
        self.stall_speed(squared_distance) * gradient_norm
    }
}

/// `xdot = f(x) + u(x)`: `f` the GMR field, `u` the smallest input (in norm) that makes
/// `grad V(x)^T xdot <= -rho(x)` ([`Correction`]):
/// `u = -(grad V^T f + rho) grad V / |grad V|^2` where `grad V^T f + rho >= 0`, else 0.
/// At the target itself `grad V = 0` and `u = 0` (the original divides 0 by 0 there).
///
/// With [`ClfDmField::with_step_rescaling`] it also applies the original's per-step
/// rescaling for a known explicit-Euler step `dt` (`DS_stabilizer`'s optional argument),
/// see there.
#[derive(Clone, Debug)]
pub struct ClfDmField {
    field: GmrField,
    clf: Wsaqf,
    correction: Correction,
    step: Option<f64>,
}

/// Working memory of [`ClfDmField`].
#[derive(Clone, Debug)]
pub struct ClfDmScratch {
    gmr: GmrScratch,
    gradient: Vec<f64>,
    next: Vec<f64>,
}

impl ClfDmField {
    /// Combines a regression (positions to velocities) with an energy of the same dimension.
    ///
    /// # Errors
    /// [`BaselineError::DimensionMismatch`] if the GMR's input and output dimensions differ
    /// from each other or from the energy's.
    pub fn new(gmr: Gmr, clf: Wsaqf, correction: Correction) -> Result<Self, BaselineError> {
        for (what, actual) in [
            ("GMR input dimension", gmr.input_dim()),
            ("GMR output dimension", gmr.output_dim()),
        ] {
            if actual != clf.dim() {
                return Err(BaselineError::DimensionMismatch {
                    what,
                    expected: clf.dim(),
                    actual,
                });
            }
        }
        Ok(ClfDmField {
            field: GmrField::new(gmr)?,
            clf,
            correction,
            step: None,
        })
    }

    /// The same field with the original's per-step rescaling for an explicit Euler step
    /// `dt`, for rollouts with exactly that step (`RolloutConfig::dt(dt)` with
    /// `Integrator::Euler`): after the correction, if `V(x + dt xdot) >= V(x)`, the
    /// velocity is replaced by `alpha (xdot - (xdot^T g / |g|^2) g)` (`g = grad V(x)`,
    /// `alpha = V(x) / V(x + dt xdot)`), and again, at most 10 times, while the step would
    /// not decrease `V`. Each call then costs up to 11 more evaluations of `V`.
    ///
    /// # Errors
    /// [`BaselineError::InvalidSetting`] unless `dt` is finite and positive.
    pub fn with_step_rescaling(mut self, dt: f64) -> Result<Self, BaselineError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(BaselineError::InvalidSetting {
                name: "dt",
                value: dt,
                expected: "finite and positive",
            });
        }
        self.step = Some(dt);
        Ok(self)
    }

    /// The step of the per-step rescaling, if it is on.
    pub fn step_rescaling(&self) -> Option<f64> {
        self.step
    }

    /// The regression.
    pub fn gmr(&self) -> &Gmr {
        self.field.gmr()
    }

    /// The energy.
    pub fn clf(&self) -> &Wsaqf {
        &self.clf
    }

    /// The correction's parameters.
    pub fn correction(&self) -> Correction {
        self.correction
    }

    /// The target.
    pub fn target(&self) -> &[f64] {
        self.clf.target()
    }

    /// The original's loop for step `dt`; `out` holds the corrected velocity, the scratch's
    /// gradient `g = grad V(x)` with `|g|^2 = grad_sq > 0`.
    fn rescale(
        &self,
        x: &[f64],
        dt: f64,
        grad_sq: f64,
        out: &mut [f64],
        scratch: &mut ClfDmScratch,
    ) {
        let (grad, next) = (&scratch.gradient, &mut scratch.next);
        let value = self.clf.value(x);
        let advance = |next: &mut [f64], velocity: &[f64]| {
            for ((n, x), v) in next.iter_mut().zip(x).zip(velocity) {
                *n = x + dt * v;
            }
        };
        advance(next, out);
        let mut next_value = self.clf.value(next);
        let mut round = 0;
        // NaN compares false and ends the loop, as in the original.
        while next_value >= value && round < RESCALING_ROUNDS {
            let alpha = value / next_value;
            let along: f64 = out.iter().zip(grad).map(|(o, g)| o * g).sum::<f64>() / grad_sq;
            for (o, g) in out.iter_mut().zip(grad) {
                *o = alpha * (*o - along * g);
            }
            advance(next, out);
            next_value = self.clf.value(next);
            round += 1;
        }
    }
}

impl VectorField for ClfDmField {
    type Scratch = ClfDmScratch;

    fn dim(&self) -> usize {
        self.clf.dim()
    }

    fn scratch(&self) -> ClfDmScratch {
        ClfDmScratch {
            gmr: self.field.scratch(),
            gradient: vec![0.0; self.clf.dim()],
            next: vec![0.0; self.clf.dim()],
        }
    }

    fn velocity(&self, x: &[f64], out: &mut [f64], scratch: &mut ClfDmScratch) {
        self.field.velocity(x, out, &mut scratch.gmr);
        let grad = &mut scratch.gradient;
        self.clf.gradient(x, grad);
        let grad_sq: f64 = grad.iter().map(|g| g * g).sum();
        // Only a finite positive |grad V|^2 defines the correction (it is 0 only at x*).
        if !(grad_sq.is_finite() && grad_sq > 0.0) {
            return;
        }
        let squared_distance: f64 = x
            .iter()
            .zip(self.clf.target())
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        let rho = self.correction.rho(squared_distance, grad_sq.sqrt());
        let vdot: f64 = grad.iter().zip(out.iter()).map(|(g, f)| g * f).sum();
        if vdot + rho >= 0.0 {
            let lambda = (vdot + rho) / grad_sq;
            for (o, g) in out.iter_mut().zip(grad.iter()) {
                *o -= lambda * g;
            }
        }
        if let Some(dt) = self.step {
            self.rescale(x, dt, grad_sq, out, scratch);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_gmm::GaussianMixture;

    /// A GMR whose field is `xdot = slope * x`.
    fn linear(slope: f64) -> Gmr {
        let cov = vec![
            1.0,
            0.0,
            slope,
            0.0, //
            0.0,
            1.0,
            0.0,
            slope, //
            slope,
            0.0,
            slope * slope + 1.0,
            0.0, //
            0.0,
            slope,
            0.0,
            slope * slope + 1.0,
        ];
        GaussianMixture::new(4, vec![1.0], vec![0.0; 4], cov)
            .unwrap()
            .regression(2)
            .unwrap()
    }

    fn quadratic() -> Wsaqf {
        Wsaqf::new(vec![0.0, 0.0], vec![1.0], &[1.0, 0.0, 0.0, 1.0], vec![]).unwrap()
    }

    #[test]
    fn correction_enforces_the_decrease_rate() {
        let clf = quadratic();
        let correction = Correction::new(2.0, 0.5).unwrap();
        let field = ClfDmField::new(linear(1.0), clf.clone(), correction).unwrap();
        let mut scratch = field.scratch();
        let mut out = [0.0; 2];
        let mut grad = [0.0; 2];
        for x in [[3.0, -1.0], [0.01, 0.0], [-1e4, 2e4]] {
            field.velocity(&x, &mut out, &mut scratch);
            clf.gradient(&x, &mut grad);
            let vdot = grad[0] * out[0] + grad[1] * out[1];
            let d2 = x[0] * x[0] + x[1] * x[1];
            let rho = correction.rho(d2, (grad[0] * grad[0] + grad[1] * grad[1]).sqrt());
            // Rounding scales with grad V^T f before the correction, 2 |x|^2 here.
            let tol = 1e-12 * (rho + 2.0 * d2);
            assert!((vdot + rho).abs() <= tol, "{x:?}: {vdot} vs {rho}");
        }
        field.velocity(&[0.0, 0.0], &mut out, &mut scratch);
        assert_eq!(out, [0.0, 0.0]);
    }

    /// The original's `rho` has `|x|^2` in the exponent and the factor `|grad V|`: where
    /// the regression stalls the state moves at `rho0 (1 - exp(-kappa0 |x|^2))`, about
    /// `rho0` = 1 mm/s at 40 mm. The former `rho0 (1 - exp(-kappa0 |x|))` without the
    /// factor moved at `(1 - e^-4) / 80`, 0.012 mm/s, there (`|grad V| = 2 |x|`).
    #[test]
    fn stall_speed_is_the_originals() {
        let field = ClfDmField::new(linear(0.0), quadratic(), Correction::original()).unwrap();
        let mut scratch = field.scratch();
        let mut out = [0.0; 2];
        for (x, d2) in [
            ([40.0, 0.0], 1600.0_f64),
            ([0.0, -2.0], 4.0),
            ([1.0, 1.0], 2.0),
        ] {
            field.velocity(&x, &mut out, &mut scratch);
            let speed = (out[0] * out[0] + out[1] * out[1]).sqrt();
            let expected: f64 = 1.0 - (-0.1 * d2).exp();
            // A few products and one division of O(1) terms.
            assert!(
                (speed - expected).abs() < 1e-14,
                "{x:?}: {speed} vs {expected}"
            );
        }
        field.velocity(&[40.0, 0.0], &mut out, &mut scratch);
        assert!(out[0] < 0.0 && out[1] == 0.0, "down the gradient: {out:?}");
    }

    /// Where the regression already descends fast enough nothing changes (`Vdot + rho < 0`).
    #[test]
    fn no_correction_where_the_field_descends() {
        let field = ClfDmField::new(linear(-1.0), quadratic(), Correction::original()).unwrap();
        let mut scratch = field.scratch();
        let mut out = [0.0; 2];
        field.velocity(&[30.0, -20.0], &mut out, &mut scratch);
        assert_eq!(out, [-30.0, 20.0]);
    }

    /// `DS_stabilizer`'s loop for a given `dt`, written out for one point: the Euler step
    /// would overshoot the target, so the velocity loses its component along `grad V` and is
    /// scaled by `V / V_next` while `V` would not decrease, at most 10 times.
    #[test]
    fn step_rescaling_is_the_originals() {
        let dt = 0.1;
        let gmr = linear(-100.0);
        let field = ClfDmField::new(gmr.clone(), quadratic(), Correction::original())
            .unwrap()
            .with_step_rescaling(dt)
            .unwrap();
        assert_eq!(field.step_rescaling(), Some(dt));
        let mut scratch = field.scratch();
        let x = [1.0, 0.5];
        let mut out = [0.0; 2];
        field.velocity(&x, &mut out, &mut scratch);
        // By hand: f = (-100, -50) descends (no correction); V(x + dt f) = 81 + 20.25 > 1.25.
        let v = |p: [f64; 2]| p[0] * p[0] + p[1] * p[1];
        let g = [2.0 * x[0], 2.0 * x[1]];
        let g_sq = g[0] * g[0] + g[1] * g[1];
        let mut xd = [-100.0 * x[0], -100.0 * x[1]];
        let mut next = v([x[0] + dt * xd[0], x[1] + dt * xd[1]]);
        let mut rounds = 0;
        while next >= v(x) && rounds < 10 {
            let alpha = v(x) / next;
            let along = (xd[0] * g[0] + xd[1] * g[1]) / g_sq;
            xd = [
                alpha * (xd[0] - along * g[0]),
                alpha * (xd[1] - along * g[1]),
            ];
            next = v([x[0] + dt * xd[0], x[1] + dt * xd[1]]);
            rounds += 1;
        }
        // f is radial, so the projection removes all of it: the step stops here.
        assert_eq!(rounds, 10);
        assert_eq!(out, xd);
        assert!(out.iter().all(|o| o.abs() < 1e-12), "{out:?}");
        // Without the rescaling the same point moves at 100 |x|.
        let plain = ClfDmField::new(gmr, quadratic(), Correction::original()).unwrap();
        plain.velocity(&x, &mut out, &mut scratch);
        assert_eq!(out, [-100.0, -50.0]);
        assert!(matches!(
            plain.clone().with_step_rescaling(0.0),
            Err(BaselineError::InvalidSetting { name: "dt", .. })
        ));
    }

    /// A tangential component survives the rescaling, scaled by the successive `alpha`s;
    /// `V` then decreases over the step or the loop has run its 10 rounds.
    #[test]
    fn step_rescaling_keeps_the_tangential_motion() {
        // A rotating field: f = [[-1, -20], [20, -1]] x, slow descent, fast rotation.
        let cov = vec![
            1.0, 0.0, -1.0, 20.0, //
            0.0, 1.0, -20.0, -1.0, //
            -1.0, -20.0, 402.0, 0.0, //
            20.0, -1.0, 0.0, 402.0,
        ];
        let gmr = GaussianMixture::new(4, vec![1.0], vec![0.0; 4], cov)
            .unwrap()
            .regression(2)
            .unwrap();
        let dt = 0.05;
        let field = ClfDmField::new(gmr, quadratic(), Correction::original())
            .unwrap()
            .with_step_rescaling(dt)
            .unwrap();
        let mut scratch = field.scratch();
        let mut out = [0.0; 2];
        let x = [3.0, 0.0];
        field.velocity(&x, &mut out, &mut scratch);
        // The component along grad V = (6, 0) is gone, the rotation remains, shrunk.
        assert!(
            out[0].abs() < 1e-12 && out[1] > 0.0 && out[1] < 60.0,
            "{out:?}"
        );
        let next = [x[0] + dt * out[0], x[1] + dt * out[1]];
        let v = |p: [f64; 2]| p[0] * p[0] + p[1] * p[1];
        assert!(v(next) >= v(x), "tangential Euler steps raise a convex V");
    }

    #[test]
    fn rejects_mismatched_dimensions() {
        let clf = Wsaqf::new(vec![0.0], vec![1.0], &[1.0], vec![]).unwrap();
        assert!(matches!(
            ClfDmField::new(linear(1.0), clf, Correction::original()),
            Err(BaselineError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            Correction::new(f64::NAN, 0.1),
            Err(BaselineError::InvalidSetting { name: "rho0", .. })
        ));
    }
}
