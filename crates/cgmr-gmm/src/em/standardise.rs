//! Per-dimension standardisation of the data, and the exact map back of a fitted mixture.

use crate::{GaussianMixture, GmmError};

/// The per-dimension shift and scale that take the data to mean 0 and standard deviation 1.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Standardisation {
    mean: Vec<f64>,
    std: Vec<f64>,
}

/// The power of two at or above `x > 0` (`1` for `x = 0`): dividing by it is exact, so the
/// sums below cannot overflow whatever the data's scale, and round as the plain ones would.
fn power_of_two_above(x: f64) -> f64 {
    if x == 0.0 {
        return 1.0;
    }
    let e = x.log2().ceil().clamp(-1022.0, 1023.0);
    2f64.powi(e as i32)
}

impl Standardisation {
    /// Means and (population) standard deviations of the `n x dim` row-major `data`, which
    /// must be validated (finite, non-empty, a multiple of `dim`).
    ///
    /// # Errors
    /// [`GmmError::ZeroVariance`] for a dimension whose values are all equal;
    /// [`GmmError::NumericalOverflow`] if a spread overflows (values near `+-f64::MAX`).
    pub(crate) fn of(dim: usize, data: &[f64]) -> Result<Self, GmmError> {
        let n = data.len() / dim;
        let column = |j: usize| data.iter().skip(j).step_by(dim);
        let mut mean = Vec::with_capacity(dim);
        let mut std = Vec::with_capacity(dim);
        for j in 0..dim {
            let (lo, hi) = column(j).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
            if lo == hi {
                return Err(GmmError::ZeroVariance { dimension: j });
            }
            let a = power_of_two_above(lo.abs().max(hi.abs()));
            let m = a * (column(j).map(|v| v / a).sum::<f64>() / n as f64);
            let b = power_of_two_above((hi - m).abs().max((lo - m).abs()));
            let variance = column(j).map(|v| ((v - m) / b).powi(2)).sum::<f64>() / n as f64;
            let sd = b * variance.sqrt();
            if !(m.is_finite() && sd.is_finite()) {
                return Err(GmmError::NumericalOverflow { iteration: 0 });
            }
            mean.push(m);
            std.push(sd);
        }
        Ok(Standardisation { mean, std })
    }

    /// The data standardised: `(x_j - mean_j) / std_j`.
    pub(crate) fn apply(&self, data: &[f64]) -> Vec<f64> {
        let dim = self.mean.len();
        data.chunks_exact(dim)
            .flat_map(|x| (0..dim).map(move |j| (x[j] - self.mean[j]) / self.std[j]))
            .collect()
    }

    /// `sum_j ln std_j`: a density on the standardised data, minus this, is the density of
    /// the mapped-back mixture on the original data.
    pub(crate) fn log_jacobian(&self) -> f64 {
        self.std.iter().map(|s| s.ln()).sum()
    }

    /// The mixture fitted on standardised data, mapped back to the data's units.
    ///
    /// # Errors
    /// [`GmmError::NumericalOverflow`] (reported at `iteration`) if the mapped parameters
    /// leave double precision.
    pub(crate) fn restore(
        &self,
        mixture: &GaussianMixture,
        iteration: usize,
    ) -> Result<GaussianMixture, GmmError> {
        mixture
            .map_affine(&self.std, &self.mean)
            .map_err(|_| GmmError::NumericalOverflow { iteration })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standardised_columns_have_mean_zero_and_unit_variance() {
        let data = [1.0, 100.0, 3.0, 300.0, 5.0, 200.0, 7.0, 400.0];
        let s = Standardisation::of(2, &data).unwrap();
        // Mean of 1, 3, 5, 7 and of 100..400: sums of four exact values.
        assert_eq!(s.mean, vec![4.0, 250.0]);
        let z = s.apply(&data);
        for j in 0..2 {
            let col: Vec<f64> = z.iter().skip(j).step_by(2).copied().collect();
            let mean: f64 = col.iter().sum::<f64>() / 4.0;
            let var: f64 = col.iter().map(|v| v * v).sum::<f64>() / 4.0;
            // Values of size ~1.3 summed four times: a few eps.
            assert!(mean.abs() <= 8.0 * f64::EPSILON, "{mean}");
            assert!((var - 1.0).abs() <= 8.0 * f64::EPSILON, "{var}");
        }
    }

    #[test]
    fn huge_and_tiny_scales_do_not_overflow() {
        for scale in [1e-300, 1e300] {
            let data: Vec<f64> = (0..10).map(|i| scale * i as f64).collect();
            let s = Standardisation::of(1, &data).unwrap();
            assert!(s.std[0].is_finite() && s.std[0] > 0.0);
            // std of 0..9 is sqrt(8.25); scaling by a power of two above is exact, the rest
            // is a sum of ten terms of size ~1.
            let expected = scale * 8.25f64.sqrt();
            assert!((s.std[0] - expected).abs() <= 32.0 * f64::EPSILON * expected);
        }
    }

    #[test]
    fn a_constant_dimension_is_an_error() {
        let data = [1.0, 0.1, 2.0, 0.1, 3.0, 0.1];
        assert!(matches!(
            Standardisation::of(2, &data),
            Err(GmmError::ZeroVariance { dimension: 1 })
        ));
    }
}
