//! The energy of SEDS-II / CLF-DM: a weighted sum of asymmetric quadratic functions (WSAQF),
//! in the form of the original `computeEnergy.m`.

use crate::BaselineError;
use crate::linalg::cholesky;

/// A weighted sum of asymmetric quadratic functions, in the data's coordinates:
///
/// `V(x) = pi^0 x~^T P^0 x~ + sum_l pi^l beta^l(x) (x~^T P^l (x~ - mu^l))^2`, `x~ = x - x*`,
///
/// `beta^l = 1` where `x~^T P^l (x~ - mu^l) > 0`, else 0. The priors `pi^l` are
/// non-negative with `pi^0 > 0`; the matrices `P^l` need not be symmetric, only their
/// symmetric parts positive definite. Then `x~^T grad V(x) > 0` for `x != x*`: `x*` is the
/// unique minimum (`V = 0`) and the only point where the gradient vanishes.
///
/// A learned energy is in the original's normalisation: each `P^l` is learned with a
/// symmetric part of trace 1 and the priors sum to 1; then `P^0` is divided by
/// `s = sum_l det P^l` and the other `P^l` by `sqrt(s)`, so `V` is the learned one over `s`
/// (the CLF-DM correction does not depend on the scale of `V`).
#[derive(Clone, Debug, PartialEq)]
pub struct Wsaqf {
    dim: usize,
    target: Vec<f64>,
    /// `pi^0..pi^L`.
    priors: Vec<f64>,
    /// `P^0` then `P^1..P^L`, each `m x m` row-major.
    matrices: Vec<f64>,
    /// `mu^1..mu^L`, each of length `m` (`mu^0 = 0`).
    centres: Vec<f64>,
}

impl Wsaqf {
    /// Builds an energy around `target` from the priors `pi^0..pi^L`, the matrices
    /// `P^0..P^L` (`(L + 1) x m x m`, row-major) and the centres `mu^1..mu^L` (`L x m`).
    ///
    /// # Errors
    /// [`BaselineError::DimensionMismatch`] for inconsistent lengths,
    /// [`BaselineError::NonFinite`], [`BaselineError::InvalidSetting`] for a negative prior
    /// or `pi^0 = 0`, [`BaselineError::IndefiniteEnergy`] if the symmetric part of a `P^l` is
    /// not positive definite.
    pub fn new(
        target: Vec<f64>,
        priors: Vec<f64>,
        matrices: &[f64],
        centres: Vec<f64>,
    ) -> Result<Self, BaselineError> {
        let m = target.len();
        if m == 0 {
            return Err(BaselineError::DimensionMismatch {
                what: "target dimension",
                expected: 1,
                actual: 0,
            });
        }
        if priors.is_empty() {
            return Err(BaselineError::DimensionMismatch {
                what: "priors (one per part, pi^0 included)",
                expected: 1,
                actual: 0,
            });
        }
        let parts = priors.len() - 1;
        let size = m * m;
        check_len(
            "P matrices (one m x m matrix per prior)",
            priors.len() * size,
            matrices.len(),
        )?;
        check_len(
            "mu^l (one centre per asymmetric part)",
            parts * m,
            centres.len(),
        )?;
        let all_finite = |v: &[f64]| v.iter().all(|a| a.is_finite());
        if !all_finite(&target) {
            return Err(BaselineError::NonFinite { what: "target" });
        }
        if !all_finite(&priors) {
            return Err(BaselineError::NonFinite { what: "priors" });
        }
        if !all_finite(matrices) {
            return Err(BaselineError::NonFinite { what: "P matrices" });
        }
        if !all_finite(&centres) {
            return Err(BaselineError::NonFinite { what: "mu^l" });
        }
        if let Some(&value) = priors.iter().find(|p| **p < 0.0) {
            return Err(BaselineError::InvalidSetting {
                name: "prior",
                value,
                expected: "non-negative",
            });
        }
        if priors[0] <= 0.0 {
            return Err(BaselineError::InvalidSetting {
                name: "pi^0",
                value: priors[0],
                expected: "positive (the quadratic part makes V positive definite)",
            });
        }
        let mut symmetric = vec![0.0; size];
        let mut factor = vec![0.0; size];
        for (part, p) in matrices.chunks_exact(size).enumerate() {
            for i in 0..m {
                for j in 0..m {
                    symmetric[i * m + j] = 0.5 * (p[i * m + j] + p[j * m + i]);
                }
            }
            if !cholesky(&symmetric, m, &mut factor) {
                return Err(BaselineError::IndefiniteEnergy { part });
            }
        }
        Ok(Wsaqf {
            dim: m,
            target,
            priors,
            matrices: matrices.to_vec(),
            centres,
        })
    }

    /// An energy from parts known to be valid (the learning problem's own decoding).
    pub(super) fn from_parts_unchecked(
        target: Vec<f64>,
        priors: Vec<f64>,
        matrices: Vec<f64>,
        centres: Vec<f64>,
    ) -> Self {
        Wsaqf {
            dim: target.len(),
            target,
            priors,
            matrices,
            centres,
        }
    }

    /// The dimension `m`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The target `x*` (the energy's unique minimum, where it is 0).
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Number of asymmetric parts `L`.
    pub fn asymmetric_parts(&self) -> usize {
        self.priors.len() - 1
    }

    /// The priors `pi^0..pi^L`.
    pub fn priors(&self) -> &[f64] {
        &self.priors
    }

    /// `P^l` (`l = 0` is the quadratic part), `m x m` row-major.
    ///
    /// # Panics
    /// If `l > asymmetric_parts()`.
    #[track_caller]
    pub fn matrix(&self, l: usize) -> &[f64] {
        let size = self.dim * self.dim;
        &self.matrices[l * size..(l + 1) * size]
    }

    /// `mu^l` for `l` in `1..=asymmetric_parts()`.
    ///
    /// # Panics
    /// If `l` is 0 or above `asymmetric_parts()`.
    #[track_caller]
    pub fn centre(&self, l: usize) -> &[f64] {
        assert!(l >= 1, "asymmetric parts are numbered from 1");
        &self.centres[(l - 1) * self.dim..l * self.dim]
    }

    /// `s^l(x) = x~^T P^l (x~ - mu^l)`.
    #[inline]
    fn inner(&self, l: usize, x: &[f64]) -> f64 {
        let m = self.dim;
        let p = self.matrix(l);
        let mu = self.centre(l);
        let mut s = 0.0;
        for i in 0..m {
            let xi = x[i] - self.target[i];
            for j in 0..m {
                s += xi * p[i * m + j] * (x[j] - self.target[j] - mu[j]);
            }
        }
        s
    }

    /// `V(x)`; allocation-free.
    ///
    /// # Panics
    /// If `x.len() != dim()`.
    #[track_caller]
    pub fn value(&self, x: &[f64]) -> f64 {
        assert_eq!(x.len(), self.dim, "point has the wrong dimension");
        let m = self.dim;
        let p0 = self.matrix(0);
        let mut quadratic = 0.0;
        for i in 0..m {
            for j in 0..m {
                quadratic += (x[i] - self.target[i]) * p0[i * m + j] * (x[j] - self.target[j]);
            }
        }
        let mut v = self.priors[0] * quadratic;
        for l in 1..=self.asymmetric_parts() {
            let s = self.inner(l, x);
            if s > 0.0 {
                v += self.priors[l] * s * s;
            }
        }
        v
    }

    /// Writes `grad V(x)` into `out`; allocation-free.
    ///
    /// # Panics
    /// If `x.len()` or `out.len()` differs from `dim()`.
    #[track_caller]
    pub fn gradient(&self, x: &[f64], out: &mut [f64]) {
        assert_eq!(x.len(), self.dim, "point has the wrong dimension");
        assert_eq!(out.len(), self.dim, "gradient has the wrong dimension");
        let m = self.dim;
        let t = &self.target;
        let p0 = self.matrix(0);
        for (i, o) in out.iter_mut().enumerate() {
            // (P + P^T) x~.
            *o = self.priors[0]
                * (0..m)
                    .map(|j| (p0[i * m + j] + p0[j * m + i]) * (x[j] - t[j]))
                    .sum::<f64>();
        }
        for l in 1..=self.asymmetric_parts() {
            let s = self.inner(l, x);
            if s > 0.0 {
                // d/dx (x^T P (x - mu)) = P (x - mu) + P^T x.
                let p = self.matrix(l);
                let mu = self.centre(l);
                let weight = 2.0 * self.priors[l] * s;
                for (i, o) in out.iter_mut().enumerate() {
                    let row: f64 = (0..m)
                        .map(|j| {
                            p[i * m + j] * (x[j] - t[j] - mu[j]) + p[j * m + i] * (x[j] - t[j])
                        })
                        .sum();
                    *o += weight * row;
                }
            }
        }
    }
}

fn check_len(what: &'static str, expected: usize, actual: usize) -> Result<(), BaselineError> {
    if expected == actual {
        Ok(())
    } else {
        Err(BaselineError::DimensionMismatch {
            what,
            expected,
            actual,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energy() -> Wsaqf {
        Wsaqf::new(
            vec![1.0, -2.0],
            vec![0.6, 0.4],
            &[2.0, 0.5, 0.5, 1.0, 1.0, 0.6, -0.2, 0.5],
            vec![0.5, 1.0],
        )
        .unwrap()
    }

    #[test]
    fn gradient_matches_central_differences() {
        let v = energy();
        let mut g = [0.0; 2];
        for x in [[3.0, 1.0], [-2.0, 0.5], [1.2, -1.5], [0.0, -4.0]] {
            v.gradient(&x, &mut g);
            for i in 0..2 {
                let h = 1e-6;
                let (mut a, mut b) = (x, x);
                a[i] += h;
                b[i] -= h;
                let numeric = (v.value(&a) - v.value(&b)) / (2.0 * h);
                // Central differences: error ~ h^2 V''' + rounding 1e-16 V / h, V ~ 10-100.
                assert!(
                    (numeric - g[i]).abs() < 1e-6 * (1.0 + numeric.abs()),
                    "{x:?} {i}"
                );
            }
        }
        assert_eq!(v.value(&[1.0, -2.0]), 0.0);
        v.gradient(&[1.0, -2.0], &mut g);
        assert_eq!(g, [0.0, 0.0]);
    }

    /// The original's `computeEnergy.m` on a hand-computed point: `pi^0 x^T P^0 x +
    /// pi^1 max(0, x^T P^1 (x - mu^1))^2` with a non-symmetric `P^1`.
    #[test]
    fn value_is_the_original_form() {
        let v = energy();
        // x~ = (1, 1): x~^T P0 x~ = 2 + 0.5 + 0.5 + 1 = 4; x~ - mu = (0.5, 0):
        // x~^T P1 (0.5, 0) = (1 * 1 + 1 * -0.2) * 0.5 = 0.4.
        let expected = 0.6 * 4.0 + 0.4 * 0.4 * 0.4;
        // Sums of a few O(1) products: rounding of a few ulps.
        assert!((v.value(&[2.0, -1.0]) - expected).abs() < 1e-14);
        // x~ = (-1, 0): s = -1 * (1 * -1.5 + 0.6 * -1) = 2.1 > 0; x~ = (0.1, 0): s < 0.
        let s: f64 = 2.1;
        assert!((v.value(&[0.0, -2.0]) - (0.6 * 2.0 + 0.4 * s * s)).abs() < 1e-13);
        assert!((v.value(&[1.1, -2.0]) - 0.6 * 2.0 * 0.01).abs() < 1e-15);
    }

    #[test]
    fn construction_rejects_bad_input() {
        let t = vec![0.0, 0.0];
        let id = [1.0, 0.0, 0.0, 1.0];
        assert!(matches!(
            Wsaqf::new(t.clone(), vec![1.0], &[1.0, 2.0, 2.0, 1.0], vec![]),
            Err(BaselineError::IndefiniteEnergy { part: 0 })
        ));
        // A large skew part is fine: only the symmetric part must be positive definite.
        assert!(Wsaqf::new(t.clone(), vec![1.0], &[1.0, 5.0, -5.0, 1.0], vec![]).is_ok());
        assert!(matches!(
            Wsaqf::new(
                t.clone(),
                vec![0.5, 0.5],
                &[1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, -1.0],
                vec![0.0, 0.0]
            ),
            Err(BaselineError::IndefiniteEnergy { part: 1 })
        ));
        assert!(matches!(
            Wsaqf::new(t.clone(), vec![1.0], &[1.0, 0.0, 0.0], vec![]),
            Err(BaselineError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            Wsaqf::new(t.clone(), vec![1.0], &[1.0, 0.0, 0.0, f64::NAN], vec![]),
            Err(BaselineError::NonFinite { .. })
        ));
        assert!(matches!(
            Wsaqf::new(t.clone(), vec![0.0], &id, vec![]),
            Err(BaselineError::InvalidSetting { name: "pi^0", .. })
        ));
        assert!(matches!(
            Wsaqf::new(
                t.clone(),
                vec![1.0, -0.1],
                &[id, id].concat(),
                vec![0.0, 0.0]
            ),
            Err(BaselineError::InvalidSetting { name: "prior", .. })
        ));
        assert!(matches!(
            Wsaqf::new(t, vec![], &[], vec![]),
            Err(BaselineError::DimensionMismatch { .. })
        ));
    }
}
