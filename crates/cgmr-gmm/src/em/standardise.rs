//! Standardisation of the data (per dimension, or one scale per group of dimensions), and
//! the exact map back of a fitted mixture.

use crate::{GaussianMixture, GmmError};

/// How EM scales the data before it fits (see [`EmConfig`](crate::EmConfig)). Every mode but
/// [`Scaling::None`] centres each dimension; they differ in how they scale.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Scaling {
    /// The data as given: scikit-learn's semantics, `reg_covar` in the data's units squared.
    None,
    /// Each dimension to standard deviation 1 (an error for a constant dimension).
    #[default]
    PerDimension,
    /// Consecutive groups of dimensions, of these sizes (summing to the data's dimension),
    /// each divided by one scale: the root mean square of its dimensions' standard
    /// deviations. A group keeps its geometry (a thin motion is not stretched into a round
    /// one), so dimensions that share units belong together, e.g. `[m, m]` for positions
    /// and velocities. A constant dimension is fine inside a group that varies.
    Groups(Vec<usize>),
}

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
    /// The centring and scaling `scaling` asks for (`None` for [`Scaling::None`]) of the
    /// validated `n x dim` row-major `data` (finite, non-empty, a multiple of `dim`).
    ///
    /// # Errors
    /// [`GmmError::InvalidScaling`] for groups that do not add up to `dim` (or are empty);
    /// [`GmmError::ZeroVariance`] for a constant dimension ([`Scaling::PerDimension`]) or a
    /// constant group; [`GmmError::NumericalOverflow`] if a spread overflows.
    pub(crate) fn for_scaling(
        scaling: &Scaling,
        dim: usize,
        data: &[f64],
    ) -> Result<Option<Self>, GmmError> {
        let groups = match scaling {
            Scaling::None => return Ok(None),
            Scaling::PerDimension => return Self::of(dim, data).map(Some),
            Scaling::Groups(groups) => groups,
        };
        let total = groups
            .iter()
            .try_fold(0usize, |t, &g| if g == 0 { None } else { t.checked_add(g) });
        if total != Some(dim) {
            return Err(GmmError::InvalidScaling {
                groups: groups.clone(),
                dim,
            });
        }
        let mut s = Self::moments(dim, data)?;
        let mut first = 0;
        for &size in groups {
            let group = first..first + size;
            let rms =
                (s.std[group.clone()].iter().map(|v| v * v).sum::<f64>() / size as f64).sqrt();
            if rms.is_nan() || rms <= 0.0 {
                return Err(GmmError::ZeroVariance { dimension: first });
            }
            s.std[group].iter_mut().for_each(|v| *v = rms);
            first += size;
        }
        Ok(Some(s))
    }

    /// Means and (population) standard deviations of the `n x dim` row-major `data`, which
    /// must be validated (finite, non-empty, a multiple of `dim`).
    ///
    /// # Errors
    /// [`GmmError::ZeroVariance`] for a dimension whose values are all equal;
    /// [`GmmError::NumericalOverflow`] if a spread overflows (values near `+-f64::MAX`).
    pub(crate) fn of(dim: usize, data: &[f64]) -> Result<Self, GmmError> {
        let s = Self::moments(dim, data)?;
        match s.std.iter().position(|&sd| sd == 0.0) {
            Some(dimension) => Err(GmmError::ZeroVariance { dimension }),
            None => Ok(s),
        }
    }

    /// Means and standard deviations (0 for a constant dimension).
    fn moments(dim: usize, data: &[f64]) -> Result<Self, GmmError> {
        let n = data.len() / dim;
        let column = |j: usize| data.iter().skip(j).step_by(dim);
        let mut mean = Vec::with_capacity(dim);
        let mut std = Vec::with_capacity(dim);
        for j in 0..dim {
            let (lo, hi) = column(j).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
            if lo == hi {
                mean.push(lo);
                std.push(0.0);
                continue;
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
    fn groups_share_one_scale_and_may_hold_a_constant_dimension() {
        // Column 0: 1, 3, 5, 7 (sd sqrt 5); column 1 constant; column 2: 10x column 0.
        let data = [
            1.0, 2.0, 10.0, 3.0, 2.0, 30.0, 5.0, 2.0, 50.0, 7.0, 2.0, 70.0,
        ];
        let s = Standardisation::for_scaling(&Scaling::Groups(vec![2, 1]), 3, &data)
            .unwrap()
            .unwrap();
        assert_eq!(s.mean, vec![4.0, 2.0, 40.0]);
        // The first group's scale is the RMS of sqrt 5 and 0; a few eps of rounding.
        let first = (5.0f64 / 2.0).sqrt();
        assert!((s.std[0] - first).abs() <= 4.0 * f64::EPSILON * first);
        assert_eq!(s.std[0], s.std[1]);
        assert!((s.std[2] - 10.0 * 5.0f64.sqrt()).abs() <= 1e-13);
        for bad in [vec![2], vec![2, 2], vec![0, 3], vec![]] {
            assert!(matches!(
                Standardisation::for_scaling(&Scaling::Groups(bad), 3, &data),
                Err(GmmError::InvalidScaling { dim: 3, .. })
            ));
        }
        let constant = [1.0, 2.0, 1.0, 2.0];
        assert!(matches!(
            Standardisation::for_scaling(&Scaling::Groups(vec![1, 1]), 2, &constant),
            Err(GmmError::ZeroVariance { dimension: 0 })
        ));
        assert!(
            Standardisation::for_scaling(&Scaling::None, 3, &data)
                .unwrap()
                .is_none()
        );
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
