//! The component sweep, made scale-free: the joint `(x, xdot)` data are centred and
//! scaled before EM, positions by their RMS spread and velocities by theirs (so `reg_covar`
//! and the k-means initialisation are relative to the data's spread), and the sweep may
//! stop once the criterion has stopped improving.
//!
//! One scale per block rather than per dimension keeps the geometry of the positions (a
//! thin motion is not stretched into a round one before k-means); on LASA it keeps the
//! benchmark within 1-2% of the unscaled fit, where per-dimension scaling moved the median
//! area by 5-7% (`docs/benchmark.md`).
//!
//! TODO(gmm merge): `cgmr-gmm` is adding both as options of `EmConfig` and
//! `select_components`; this module then reduces to a call.

use std::ops::RangeInclusive;

use cgmr_core::CoreError;
use cgmr_gmm::{ComponentScore, Criterion, EmConfig, GaussianMixture, GmmError, select_components};

use crate::SimError;

/// What the sweep found, in the data's units.
pub(crate) struct Sweep {
    /// One entry per `K` tried, in increasing `K`; scores in the data's units.
    pub scores: Vec<ComponentScore>,
    /// The best mixture, in the data's units.
    pub best_model: GaussianMixture,
    /// Whether the sweep stopped before the end of the range.
    pub stopped_early: bool,
}

/// Centring and scaling of `n x dim` row-major data.
struct Standardisation {
    mean: Vec<f64>,
    scale: Vec<f64>,
}

impl Standardisation {
    /// The mean of each column, and for the positions (columns `0..block`) and the
    /// velocities (`block..`) each the RMS of their columns' standard deviations (1 for a
    /// block without any spread, so it never divides by zero).
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] if a spread overflows (values near the limits of `f64`).
    fn of(data: &[f64], dim: usize, block: usize) -> Result<Self, SimError> {
        let n = (data.len() / dim).max(1) as f64;
        let mut mean = vec![0.0; dim];
        let mut magnitude = vec![0.0f64; dim];
        for row in data.chunks_exact(dim) {
            for ((m, a), v) in mean.iter_mut().zip(&mut magnitude).zip(row) {
                *m += v / n;
                *a = a.max(v.abs());
            }
        }
        // One correction pass: the rounding of the first mean would otherwise show up as a
        // spread of a constant column.
        let mut correction = vec![0.0; dim];
        for row in data.chunks_exact(dim) {
            for ((c, v), m) in correction.iter_mut().zip(row).zip(&mean) {
                *c += (v - m) / n;
            }
        }
        mean.iter_mut().zip(&correction).for_each(|(m, c)| *m += c);
        let mut scale = vec![0.0; dim];
        for row in data.chunks_exact(dim) {
            for ((s, v), m) in scale.iter_mut().zip(row).zip(&mean) {
                *s += (v - m) * (v - m) / n;
            }
        }
        scale.iter_mut().for_each(|s| *s = s.sqrt());
        // A spread at the rounding level of the column's values is no spread: such a column
        // is constant up to the precision it was stored with.
        for (s, a) in scale.iter_mut().zip(&magnitude) {
            if *s <= 16.0 * f64::EPSILON * a {
                *s = 0.0;
            }
        }
        if let Some(index) = scale.iter().position(|s| !s.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "spread of the training data (values too large to standardise)",
                index,
            }
            .into());
        }
        let b = block.min(dim);
        let rms = |range: std::ops::Range<usize>| {
            let len = range.len().max(1) as f64;
            let r = scale[range].iter().map(|s| s * s / len).sum::<f64>().sqrt();
            if r > 0.0 { r } else { 1.0 }
        };
        let (positions, velocities) = (rms(0..b), rms(b..dim));
        for (d, s) in scale.iter_mut().enumerate() {
            *s = if d < b { positions } else { velocities };
        }
        Ok(Standardisation { mean, scale })
    }

    fn apply(&self, data: &[f64]) -> Vec<f64> {
        let dim = self.mean.len();
        // Finite data with finite, positive spreads give finite values.
        data.chunks_exact(dim)
            .flat_map(|row| {
                row.iter()
                    .zip(&self.mean)
                    .zip(&self.scale)
                    .map(|((v, m), s)| (v - m) / s)
            })
            .collect()
    }

    /// `ln` of the Jacobian of the map from data to standardised units: the per-sample
    /// log-likelihood in data units is the standardised one minus this.
    fn log_jacobian(&self) -> f64 {
        self.scale.iter().map(|s| s.ln()).sum()
    }

    /// The mixture fitted in standardised units, mapped back to the data's.
    fn restore(&self, z: &GaussianMixture) -> Result<GaussianMixture, GmmError> {
        let dim = self.mean.len();
        let means = z
            .means()
            .chunks_exact(dim)
            .flat_map(|mu| {
                mu.iter()
                    .zip(&self.mean)
                    .zip(&self.scale)
                    .map(|((v, m), s)| v * s + m)
            })
            .collect();
        let covariances = z
            .covariances()
            .chunks_exact(dim * dim)
            .flat_map(|c| {
                // `s_i * s_j` is commutative bit for bit, so the result stays exactly symmetric.
                c.iter()
                    .enumerate()
                    .map(|(ij, v)| v * (self.scale[ij / dim] * self.scale[ij % dim]))
            })
            .collect();
        GaussianMixture::new(dim, z.weights().to_vec(), means, covariances)
    }
}

/// Fits one mixture per `K` of `ks` on the standardised `data` (`n x dim`, positions in
/// the first `block` columns) and keeps the best by `criterion` (ties to the smaller `K`).
/// With `patience = Some(p)` the sweep stops once `p` consecutive `K` past the best did not
/// improve on it.
pub(crate) fn sweep(
    ks: RangeInclusive<usize>,
    em: &EmConfig,
    data: &[f64],
    dim: usize,
    block: usize,
    criterion: Criterion,
    patience: Option<usize>,
) -> Result<Sweep, SimError> {
    let (start, end) = (*ks.start(), *ks.end());
    if ks.is_empty() {
        return Err(GmmError::EmptyRange { start, end }.into());
    }
    let n = data.len() / dim.max(1);
    if end > n {
        return Err(GmmError::TooFewSamples {
            samples: n,
            components: end,
        }
        .into());
    }
    let standardisation = Standardisation::of(data, dim, block)?;
    let z = standardisation.apply(data);
    let shift = standardisation.log_jacobian();

    let mut scores: Vec<ComponentScore> = Vec::with_capacity(end - start + 1);
    let mut best: Option<(f64, GaussianMixture)> = None;
    let mut since_best = 0;
    let mut stopped_early = false;
    for k in ks {
        let selection = select_components(k..=k, em, &z, dim, criterion)?;
        let mut score = selection.best_score;
        let value = score.score(criterion);
        score.mean_log_likelihood -= shift;
        score.bic += 2.0 * n as f64 * shift;
        score.aic += 2.0 * n as f64 * shift;
        scores.push(score);
        if best.as_ref().is_none_or(|(b, _)| value < *b) {
            best = Some((value, selection.best_model));
            since_best = 0;
        } else {
            since_best += 1;
        }
        if let Some(p) = patience
            && since_best >= p
            && k < end
        {
            stopped_early = true;
            break;
        }
    }
    let Some((_, best_z)) = best else {
        return Err(GmmError::EmptyRange { start, end }.into());
    };
    Ok(Sweep {
        scores,
        best_model: standardisation.restore(&best_z)?,
        stopped_early,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standardisation_round_trips_and_handles_constant_columns() {
        // Positions: spread sd and a constant column; the velocity block is constant.
        let data = [1.0, 5.0, 0.7, 3.0, 5.0, 0.7, 5.0, 5.0, 0.7];
        let s = Standardisation::of(&data, 3, 2).unwrap();
        // The correction pass makes the mean of a constant column exact.
        assert_eq!(s.mean, [3.0, 5.0, 0.7]);
        let sd = (8.0f64 / 3.0).sqrt();
        let rms = (sd * sd / 2.0).sqrt();
        assert_eq!(s.scale, [rms, rms, 1.0]);
        let z = s.apply(&data);
        assert_eq!(z[1], 0.0);
        let fitted = GaussianMixture::new(
            3,
            vec![1.0],
            vec![0.5, 0.0, 0.0],
            vec![1.0, 0.2, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0, 1.0],
        )
        .unwrap();
        let back = s.restore(&fitted).unwrap();
        // One rounding per operation on terms of size 4.
        assert!((back.means()[0] - (3.0 + 0.5 * rms)).abs() < 4.0 * 4.0 * f64::EPSILON);
        assert!((back.covariances()[1] - 0.2 * rms * rms).abs() < 4.0 * f64::EPSILON);
        assert_eq!(back.covariances()[1], back.covariances()[3]);
    }

    /// Two well separated clusters in 2-D (one position, one velocity column), scaled
    /// far from unit size.
    fn two_clusters() -> Vec<f64> {
        (0..60)
            .flat_map(|i| {
                let c = if i % 2 == 0 { 0.0 } else { 10.0 };
                let jitter = ((i * 7919) % 13) as f64 / 13.0 - 0.5;
                [1e6 * (c + jitter), 1e-3 * (c - 2.0 * jitter)]
            })
            .collect()
    }

    #[test]
    fn scores_are_in_the_data_units() {
        let data = two_clusters();
        let em = EmConfig::builder(1).build().unwrap();
        let sweep = sweep(1..=3, &em, &data, 2, 1, Criterion::Bic, None).unwrap();
        assert_eq!(sweep.scores.len(), 3);
        assert!(!sweep.stopped_early);
        assert_eq!(sweep.best_model.n_components(), 2);
        // The reported mean log-likelihood is the mapped-back model's on the raw data; the
        // terms summed are of size ~10 (ln of densities of width 1e6 and 1e-3), so 1e-12.
        let direct = sweep.best_model.mean_log_likelihood(&data).unwrap();
        let reported = sweep.scores[1].mean_log_likelihood;
        assert!(
            (direct - reported).abs() < 1e-12 * direct.abs().max(1.0),
            "{direct} vs {reported}"
        );
    }

    #[test]
    fn early_stop_ends_the_sweep_after_the_patience() {
        let data = two_clusters();
        let em = EmConfig::builder(1).build().unwrap();
        let full = sweep(1..=6, &em, &data, 2, 1, Criterion::Bic, None).unwrap();
        let best = full.best_model.n_components();
        let stopped = sweep(1..=6, &em, &data, 2, 1, Criterion::Bic, Some(1)).unwrap();
        assert!(stopped.stopped_early);
        assert_eq!(stopped.scores.len(), best + 1);
        assert_eq!(stopped.best_model.n_components(), best);
        assert_eq!(stopped.scores[..], full.scores[..best + 1]);
        // A patience reaching past the range is no early stop.
        let wide = sweep(1..=6, &em, &data, 2, 1, Criterion::Bic, Some(10)).unwrap();
        assert!(!wide.stopped_early);
        assert_eq!(wide.scores.len(), 6);
    }

    #[test]
    fn too_short_data_and_empty_ranges_are_errors() {
        let data = two_clusters();
        let em = EmConfig::builder(1).build().unwrap();
        assert!(matches!(
            sweep(1..=61, &em, &data, 2, 1, Criterion::Bic, None),
            Err(SimError::Gmm(GmmError::TooFewSamples {
                samples: 60,
                components: 61
            }))
        ));
        #[expect(clippy::reversed_empty_ranges, reason = "the empty range is the test")]
        let empty = 3..=2;
        assert!(matches!(
            sweep(empty, &em, &data, 2, 1, Criterion::Bic, None),
            Err(SimError::Gmm(GmmError::EmptyRange { .. }))
        ));
    }

    #[test]
    fn overflowing_spread_is_an_error() {
        let data = [f64::MAX, 0.0, -f64::MAX, 0.0];
        assert!(Standardisation::of(&data, 2, 1).is_err());
    }
}
