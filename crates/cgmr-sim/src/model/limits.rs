//! What makes a model usable in floating point, checked once on construction and load:
//! the ranges of its positions, velocities and time scales, and the explicit-Euler step
//! bound that carries the contraction certificate over to discrete time. Every limit is
//! listed in `docs/limits.md` with its reason.

use cgmr_contraction::{GainSet, Measure, SquareMatrix, mu_2};
use cgmr_core::CoreError;
use cgmr_gmm::Gmr;

use crate::SimError;

/// Positions (the target and every component's input mean) must lie within this many
/// length scales of the origin: beyond it, one unit in the last place of a coordinate is
/// more than `2e-7` length scales, and the steps of a converging rollout fall below it.
pub const MAX_POSITION_RATIO: f64 = 1e9;

/// The target and every component's input mean must lie within this many length scales of
/// each other: a component further away was never part of the same motion.
pub const MAX_SPAN_RATIO: f64 = 1e6;

/// Every component's velocity mean must lie within this many velocity scales of zero.
pub const MAX_VELOCITY_RATIO: f64 = 1e9;

/// At most this many certified-stable Euler steps before the switch time `t_max`: stiffer
/// models (a huge gain rate, a nearly singular input covariance) would make every rollout
/// take more than this many sub-steps.
pub const MAX_STEPS_TO_SWITCH: f64 = 1e6;

/// At most this many certified-stable Euler steps per e-fold of the certified contraction
/// (`1 / (rate * max_stable_dt)`): beyond it, reaching the target after the switch takes
/// more sub-steps than any rollout budget allows.
pub const MAX_STEPS_PER_E_FOLD: f64 = 1e6;

/// The contraction must make at least this many e-folds within `t_max` (`rate * t_max`):
/// a rate far below the motion's own time scale would make the approach after the switch
/// last more than a thousand times the motion.
pub const MIN_E_FOLDS_TO_SWITCH: f64 = 1e-3;

/// The contraction may make at most this many e-folds within `t_max` (`rate * t_max`): an
/// activation that waits a thousand e-folding times of the certified convergence before
/// switching on makes rollouts long for nothing (LASA: about 10; a flipped exponent in
/// `t_max`: far more).
pub const MAX_E_FOLDS_TO_SWITCH: f64 = 1e3;

/// Relative margin on the spectral norm computed by the eigen-solver, well above its
/// relative error of a few `m * EPSILON`.
const SPECTRAL_MARGIN: f64 = 1e-9;

/// The model's scales: the largest input and output standard deviation of any component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MixtureScales {
    /// Length scale `S`: `max_k max_i sqrt(Sigma_xx^k_ii)`.
    pub length: f64,
    /// Velocity scale `V`: `max_k max_i sqrt(Sigma_yy^k_ii)`.
    pub velocity: f64,
}

impl MixtureScales {
    pub(crate) fn of(gmr: &Gmr) -> Result<Self, SimError> {
        let mixture = gmr.mixture();
        let (m, d) = (gmr.input_dim(), mixture.dim());
        let (mut length, mut velocity): (f64, f64) = (0.0, 0.0);
        for k in 0..gmr.n_components() {
            let cov = mixture.covariance(k);
            for i in 0..d {
                let sd = cov[i * d + i].sqrt();
                if i < m {
                    length = length.max(sd);
                } else {
                    velocity = velocity.max(sd);
                }
            }
        }
        // Positive-definite covariances have positive diagonals; overflow to inf is the
        // only way to get here.
        for (what, value) in [("length scale", length), ("velocity scale", velocity)] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(SimError::OutOfRange {
                    what,
                    value,
                    limit: f64::MAX,
                });
            }
        }
        Ok(MixtureScales { length, velocity })
    }
}

/// Checks `|value| <= limit`, or names `what`.
pub(crate) fn within(what: &'static str, value: f64, limit: f64) -> Result<(), SimError> {
    if value.abs() <= limit {
        Ok(())
    } else {
        Err(SimError::OutOfRange { what, value, limit })
    }
}

fn max_abs(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Checks the means of the mixture against the scales.
pub(crate) fn check_means(gmr: &Gmr, scales: &MixtureScales) -> Result<(), SimError> {
    let (m, d) = (gmr.input_dim(), gmr.mixture().dim());
    for k in 0..gmr.n_components() {
        let mean = gmr.mixture().mean(k);
        within(
            "component position mean / length scale",
            max_abs(mean[..m].iter().copied()) / scales.length,
            MAX_POSITION_RATIO,
        )?;
        within(
            "component velocity mean / velocity scale",
            max_abs(mean[m..d].iter().copied()) / scales.velocity,
            MAX_VELOCITY_RATIO,
        )?;
    }
    if let Some(index) = gmr.offsets().iter().position(|v| !v.is_finite()) {
        return Err(CoreError::NonFinite {
            what: "GMR offsets b^k",
            index,
        }
        .into());
    }
    Ok(())
}

/// Checks a target (already of the right dimension and finite) against the scales and the
/// means, and that every `A^k x* + b^k` is finite. Allocation-free.
pub(crate) fn check_target(
    gmr: &Gmr,
    scales: &MixtureScales,
    target: &[f64],
) -> Result<(), SimError> {
    let m = gmr.input_dim();
    within(
        "target / length scale",
        max_abs(target.iter().copied()) / scales.length,
        MAX_POSITION_RATIO,
    )?;
    for k in 0..gmr.n_components() {
        let mean = gmr.input_mean(k);
        let span = max_abs(mean.iter().zip(target).map(|(a, b)| a - b));
        within(
            "distance from the target to a component mean / length scale",
            span / scales.length,
            MAX_SPAN_RATIO,
        )?;
        let (a, b) = (gmr.slope(k), gmr.offset(k));
        for r in 0..m {
            let row = &a[r * m..(r + 1) * m];
            let value = b[r] + row.iter().zip(target).map(|(a, x)| a * x).sum::<f64>();
            if !value.is_finite() {
                return Err(CoreError::NonFinite {
                    what: "A^k x* + b^k",
                    index: k * m + r,
                }
                .into());
            }
        }
    }
    Ok(())
}

/// The explicit-Euler step bound of a model (see `docs/method.md`, "Discrete time").
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StepBound {
    /// The largest certified-stable step (s), finite and positive.
    pub max_dt: f64,
    /// The certified rate `c`.
    rate: f64,
    /// For `mu_2`: `max_k |A^k + U^k|_2^2` (with a margin); 0 for the line measures.
    spectral_sq: f64,
    /// The norm-equivalence constant: `|e|_2 <= kappa |e|` in the certified norm.
    pub kappa: f64,
}

impl StepBound {
    /// The bound for a model's slopes and gains:
    /// - line measures (`mu_1`, `mu_inf`, weighted): `1 / max |diag|` over every `A^k + U^k`
    ///   and `A^k`; then `|I + h M|  = 1 + h mu(M) <= 1 - h c` for every convex combination
    ///   `M` of the `A^k + U^k`;
    /// - `mu_2`: `c / max_k |A^k + U^k|_2^2`, and the learned field's `1 / max |diag A^k|`;
    ///   then `|I + h M|_2^2 <= 1 - 2 h c + h^2 |M|_2^2 <= 1 - h c`.
    pub(crate) fn of(gmr: &Gmr, gains: &GainSet) -> Result<Self, SimError> {
        let (m, k_count) = (gmr.input_dim(), gmr.n_components());
        let rate = gains.contraction_rate();
        let measure = gains.config().measure();
        let line = !matches!(measure, Measure::L2);
        let mut stiffness: f64 = 0.0;
        let mut spectral_sq: f64 = 0.0;
        let mut controlled = vec![0.0; m * m];
        let mut gram = vec![0.0; m * m];
        for k in 0..k_count {
            let (a, u) = (gmr.slope(k), gains.gains_of(k));
            controlled.copy_from_slice(a);
            for j in 0..m {
                controlled[j * m + j] += u[j];
                stiffness = stiffness.max(a[j * m + j].abs());
                if line {
                    stiffness = stiffness.max(controlled[j * m + j].abs());
                }
            }
            if !line {
                // |M|_2^2 = lambda_max(M^T M) = mu_2(M^T M) for the symmetric M^T M.
                for i in 0..m {
                    for j in 0..m {
                        gram[i * m + j] = (0..m)
                            .map(|p| controlled[p * m + i] * controlled[p * m + j])
                            .sum();
                    }
                }
                let square = SquareMatrix::new(m, &gram)?;
                spectral_sq = spectral_sq.max(mu_2(square)? * (1.0 + SPECTRAL_MARGIN));
            }
        }
        let mut max_dt = if stiffness > 0.0 {
            1.0 / stiffness
        } else {
            f64::INFINITY
        };
        if !line && spectral_sq > 0.0 {
            max_dt = max_dt.min(rate / spectral_sq);
        }
        if max_dt.is_nan() || max_dt <= 0.0 || !stiffness.is_finite() || !spectral_sq.is_finite() {
            return Err(SimError::OutOfRange {
                what: "stiffness (largest diagonal or spectral norm of A^k + U^k)",
                value: stiffness.max(spectral_sq),
                limit: f64::MAX,
            });
        }
        let kappa = norm_equivalence(measure, m);
        Ok(StepBound {
            max_dt,
            rate,
            spectral_sq,
            kappa,
        })
    }

    /// Checks the bound against the switch time (see [`MAX_STEPS_TO_SWITCH`],
    /// [`MAX_STEPS_PER_E_FOLD`], [`MAX_E_FOLDS_TO_SWITCH`], [`MIN_E_FOLDS_TO_SWITCH`]).
    pub(crate) fn check(&self, t_max: f64) -> Result<(), SimError> {
        if self.max_dt.is_finite() {
            within(
                "t_max / max_stable_dt",
                t_max / self.max_dt,
                MAX_STEPS_TO_SWITCH,
            )?;
            within(
                "1 / (certified rate * max_stable_dt)",
                1.0 / (self.rate * self.max_dt),
                MAX_STEPS_PER_E_FOLD,
            )?;
        }
        let e_folds = self.rate * t_max;
        within("certified rate * t_max", e_folds, MAX_E_FOLDS_TO_SWITCH)?;
        if e_folds < MIN_E_FOLDS_TO_SWITCH {
            return Err(SimError::OutOfRange {
                what: "certified rate * t_max (at least)",
                value: e_folds,
                limit: MIN_E_FOLDS_TO_SWITCH,
            });
        }
        Ok(())
    }

    /// The certified per-step factor of the certified distance for an explicit-Euler step
    /// `h <= max_dt` with `omega = 1`: `1 - c h` for the line measures,
    /// `sqrt(1 - 2 c h + h^2 max_k |A^k + U^k|_2^2)` for `mu_2`; returned as its logarithm.
    pub(crate) fn log_step_factor(&self, h: f64) -> f64 {
        if self.spectral_sq > 0.0 {
            0.5 * (h * (h * self.spectral_sq - 2.0 * self.rate)).ln_1p()
        } else {
            (-self.rate * h).ln_1p()
        }
    }

    /// How many Euler steps of `h` bring a certified distance `distance` to a Euclidean
    /// distance of at most `tolerance` (a real number; 0 if it already is).
    pub(crate) fn steps_to(&self, distance: f64, tolerance: f64, h: f64) -> f64 {
        let ratio = self.kappa * distance / tolerance;
        if ratio <= 1.0 {
            return 0.0;
        }
        let log_factor = self.log_step_factor(h);
        if log_factor < 0.0 {
            (ratio.ln() / -log_factor).ceil()
        } else {
            f64::INFINITY
        }
    }
}

/// `kappa` with `|e|_2 <= kappa |e|` for the norm of `measure` in dimension `m`.
fn norm_equivalence(measure: &Measure, m: usize) -> f64 {
    let min_weight = |w: &[f64]| w.iter().copied().fold(f64::INFINITY, f64::min);
    let root_m = (m as f64).sqrt();
    match measure {
        Measure::L1 | Measure::L2 => 1.0,
        Measure::LInf => root_m,
        Measure::WeightedL1(w) => 1.0 / min_weight(w.as_slice()),
        Measure::WeightedLInf(w) => root_m / min_weight(w.as_slice()),
    }
}
