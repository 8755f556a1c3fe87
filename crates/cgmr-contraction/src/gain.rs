//! Stabilising diagonal gains: `U` diagonal with `mu(A + U) <= -rate`.

use serde::{Deserialize, Serialize};

use crate::measure::{LineKind, LineMeasure};
use crate::{ContractionError, Measure, MeasureWorkspace, SquareMatrix};

/// Safety margin, in units of `f64::EPSILON` times the magnitudes involved, subtracted
/// from the exact-arithmetic gain so that the bound also holds after rounding. The
/// rounding error of `(a_dd + u_dd) + s_d` is below `3 * EPSILON` times those magnitudes
/// (three roundings, each at most half an ulp of a value bounded by them), so 8 leaves room.
const MARGIN_EPSILONS: f64 = 8.0;
/// How often the margin is enlarged (x4) before giving up certification.
const CERTIFY_ATTEMPTS: usize = 8;

/// How the diagonal gain is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum GainRule {
    /// The smallest gain that works: for line measures
    /// `u_dd = min(0, -rate - (a_dd + s_d))` with `s_d` the off-diagonal sum along the
    /// measure's line (column for `mu_1`, row for `mu_inf`, weighted for the weighted ones).
    ///
    /// No non-positive diagonal gain of smaller magnitude in any entry meets the bound:
    /// `U` is diagonal, so `A + U` has the off-diagonal entries of `A` and line `d` of the
    /// measure equals `a_dd + u_dd + s_d`; `mu(A + U) <= -rate` holds iff every line does,
    /// i.e. iff `u_dd <= -rate - a_dd - s_d` for every `d`. The minimal gain takes each
    /// `u_dd` at that bound (or 0 when the line already meets it).
    ///
    /// For `mu_2` the gain is the smallest scalar shift `u I` with
    /// `u = min(0, -rate - lambda_max(sym(A)))`, minimal among scalar shifts (not among all
    /// diagonals).
    ///
    /// In floating point the gain is lowered by a relative safety margin of about
    /// `8 * EPSILON * (|a_dd| + s_d + rate)` (for `mu_2`, `8 m EPSILON` times the symmetric
    /// part's scale), then checked with the very computation the measure uses; the margin
    /// is enlarged only if that check fails.
    Minimal,
    /// The paper's Algorithm 1 ("paper rule"), line by line with its parameter `p > 1`,
    /// with erratum E2 fixed: a line keeps the literal branch's gain when that gain
    /// already gives `c_dd + s_d <= -rate`, and otherwise (the boundary cases `a_dd = 0`,
    /// `a_dd = +-s_d`, and lines the literal branches leave above `-rate`) falls back to
    /// the [`Minimal`](Self::Minimal) gain. With [`Measure::LInf`] it is the paper's
    /// algorithm (row sums) and bounds `mu_inf`, the measure it really bounds (erratum
    /// E1); with [`Measure::L1`] it runs on column sums and bounds `mu_1`. Not defined for
    /// `mu_2`.
    Paper {
        /// The paper's `p > 1` of branch i), `u_dd = -s - p a_dd`.
        p: f64,
    },
}

impl GainRule {
    /// The paper rule with `p = 2`. The paper does not state its `p`; 2 is the value of
    /// erratum E1's counterexample and the project's default for the benchmark's C-GMR row.
    pub const PAPER_DEFAULT: Self = Self::Paper { p: 2.0 };
}

/// Validated configuration of a gain computation: measure, rule and rate.
///
/// Build it with [`GainConfig::builder`]; deserialisation runs the same validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GainConfigBuilder", into = "GainConfigBuilder")]
pub struct GainConfig {
    measure: Measure,
    rule: GainRule,
    rate: f64,
}

/// Builder for [`GainConfig`]; defaults: measure [`Measure::L1`], rule [`GainRule::Minimal`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainConfigBuilder {
    /// Measure the gains are certified in.
    pub measure: Measure,
    /// Rule choosing the gains.
    pub rule: GainRule,
    /// Prescribed contraction rate: the gains guarantee `mu(A + U) <= -rate`.
    pub rate: f64,
}

impl GainConfig {
    /// Starts a configuration guaranteeing `mu(A + U) <= -rate`.
    #[must_use]
    pub fn builder(rate: f64) -> GainConfigBuilder {
        GainConfigBuilder {
            measure: Measure::L1,
            rule: GainRule::Minimal,
            rate,
        }
    }

    /// The measure the gains are certified in.
    #[must_use]
    pub fn measure(&self) -> &Measure {
        &self.measure
    }

    /// The rule choosing the gains.
    #[must_use]
    pub fn rule(&self) -> GainRule {
        self.rule
    }

    /// The guaranteed contraction rate.
    #[must_use]
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

impl GainConfigBuilder {
    /// Sets the measure.
    #[must_use]
    pub fn measure(mut self, measure: Measure) -> Self {
        self.measure = measure;
        self
    }

    /// Sets the rule.
    #[must_use]
    pub fn rule(mut self, rule: GainRule) -> Self {
        self.rule = rule;
        self
    }

    /// Validates the configuration.
    ///
    /// # Errors
    /// [`ContractionError::NonPositiveRate`] unless `rate` is positive and finite;
    /// [`ContractionError::InvalidPaperParameter`] unless the paper rule's `p` is finite
    /// and `> 1`; [`ContractionError::PaperRuleNeedsLineMeasure`] for the paper rule with
    /// [`Measure::L2`].
    pub fn build(self) -> Result<GainConfig, ContractionError> {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(ContractionError::NonPositiveRate { rate: self.rate });
        }
        if let GainRule::Paper { p } = self.rule {
            validate_paper_parameter(p)?;
            if self.measure == Measure::L2 {
                return Err(ContractionError::PaperRuleNeedsLineMeasure);
            }
        }
        Ok(GainConfig {
            measure: self.measure,
            rule: self.rule,
            rate: self.rate,
        })
    }
}

impl TryFrom<GainConfigBuilder> for GainConfig {
    type Error = ContractionError;

    fn try_from(builder: GainConfigBuilder) -> Result<Self, Self::Error> {
        builder.build()
    }
}

impl From<GainConfig> for GainConfigBuilder {
    fn from(config: GainConfig) -> Self {
        Self {
            measure: config.measure,
            rule: config.rule,
            rate: config.rate,
        }
    }
}

fn validate_paper_parameter(p: f64) -> Result<(), ContractionError> {
    if p.is_finite() && p > 1.0 {
        Ok(())
    } else {
        Err(ContractionError::InvalidPaperParameter { p })
    }
}

/// Computes the diagonal gain of one matrix into `gains_out` (`u_dd` at index `d`) and
/// returns `mu(A + U)`, which is `<= -config.rate()`. No heap allocation (for `mu_2` with
/// `m > 2`, provided `workspace` was built for `a.dim()`).
///
/// # Errors
/// [`ContractionError::WeightCountMismatch`] if weighted-measure weights do not fit `a`;
/// [`ContractionError::Overflow`] / [`ContractionError::SpectralOverflow`] if the entries
/// are too large for the sums or the gain to be finite;
/// [`ContractionError::EigenvalueNoConvergence`] if the eigenvalue solver fails;
/// [`ContractionError::NotCertified`] if rounding defeats the enlarged safety margin.
/// On error `gains_out` holds unspecified values.
///
/// # Panics
/// If `gains_out.len() != a.dim()` (a caller contract).
#[track_caller]
pub fn gain_into(
    config: &GainConfig,
    a: SquareMatrix<'_>,
    gains_out: &mut [f64],
    workspace: &mut MeasureWorkspace,
) -> Result<f64, ContractionError> {
    let dim = a.dim();
    assert_eq!(
        gains_out.len(),
        dim,
        "gains_out must hold one gain per row of the matrix"
    );
    let data = a.as_slice();
    let rate = config.rate;
    match config.measure.line_measure(dim)? {
        Some(line_measure) => {
            let mut measure = f64::NEG_INFINITY;
            for (line, gain) in gains_out.iter_mut().enumerate() {
                let diagonal = data[line * dim + line];
                let off_diagonal = line_measure.off_diagonal_sum(data, dim, line);
                *gain = match config.rule {
                    GainRule::Minimal => minimal_line_gain(diagonal, off_diagonal, rate, line)?,
                    GainRule::Paper { p } => {
                        let literal = literal_line_gain(diagonal, off_diagonal, p);
                        if literal.is_finite()
                            && line_value(diagonal, literal, off_diagonal) <= -rate
                        {
                            literal
                        } else {
                            minimal_line_gain(diagonal, off_diagonal, rate, line)?
                        }
                    }
                };
                measure = measure.max(line_value(diagonal, *gain, off_diagonal));
            }
            Ok(measure)
        }
        None => {
            let (shift, measure) = minimal_scalar_shift(data, dim, rate, workspace)?;
            gains_out.fill(shift);
            Ok(measure)
        }
    }
}

/// `c_dd + s_d` computed exactly as the measure computes it on the materialised `A + U`.
#[inline]
fn line_value(diagonal: f64, gain: f64, off_diagonal: f64) -> f64 {
    (diagonal + gain) + off_diagonal
}

/// `min(0, -rate - (a_dd + s_d))`, lowered by the safety margin and certified in floating point.
fn minimal_line_gain(
    diagonal: f64,
    off_diagonal: f64,
    rate: f64,
    line: usize,
) -> Result<f64, ContractionError> {
    let uncontrolled = diagonal + off_diagonal;
    if !uncontrolled.is_finite() {
        return Err(ContractionError::Overflow { line });
    }
    if uncontrolled <= -rate {
        return Ok(0.0);
    }
    let scale = diagonal.abs() + off_diagonal + rate;
    let mut margin = (MARGIN_EPSILONS * f64::EPSILON * scale).max(f64::MIN_POSITIVE);
    for _ in 0..CERTIFY_ATTEMPTS {
        let gain = -rate - uncontrolled - margin;
        if !gain.is_finite() {
            return Err(ContractionError::Overflow { line });
        }
        if line_value(diagonal, gain, off_diagonal) <= -rate {
            return Ok(gain);
        }
        margin *= 4.0;
    }
    Err(ContractionError::NotCertified { line })
}

/// The scalar shift `u = min(0, -rate - lambda_max(sym(A)))`, lowered by the safety margin
/// and certified by recomputing `lambda_max(sym(A + u I))`; returns `(u, mu_2(A + u I))`.
fn minimal_scalar_shift(
    data: &[f64],
    dim: usize,
    rate: f64,
    workspace: &mut MeasureWorkspace,
) -> Result<(f64, f64), ContractionError> {
    let lambda = workspace.shifted_symmetric_lambda_max(data, dim, 0.0)?;
    if lambda <= -rate {
        return Ok((0.0, lambda));
    }
    // The eigenvalue solver is backward stable: its error is a modest multiple of
    // m * EPSILON * ||sym(A)||_2, and ||sym(A)||_2 <= m * max |sym(A)_ij|.
    let mut largest_entry = 0.0_f64;
    for i in 0..dim {
        for j in 0..dim {
            largest_entry =
                largest_entry.max((0.5 * data[i * dim + j] + 0.5 * data[j * dim + i]).abs());
        }
    }
    let size = dim as f64;
    let scale = size * largest_entry + lambda.abs() + rate;
    let mut margin = (MARGIN_EPSILONS * size * f64::EPSILON * scale).max(f64::MIN_POSITIVE);
    for _ in 0..CERTIFY_ATTEMPTS {
        let shift = -rate - lambda - margin;
        if !shift.is_finite() {
            return Err(ContractionError::SpectralOverflow);
        }
        let shifted = workspace.shifted_symmetric_lambda_max(data, dim, shift)?;
        if shifted <= -rate {
            return Ok((shift, shifted));
        }
        margin *= 4.0;
    }
    Err(ContractionError::NotCertified { line: 0 })
}

/// One line of the literal Algorithm 1 (strict inequalities as printed).
#[inline]
fn literal_line_gain(diagonal: f64, off_diagonal: f64, p: f64) -> f64 {
    if diagonal > 0.0 && diagonal < off_diagonal {
        -off_diagonal - p * diagonal
    } else if diagonal > 0.0 && diagonal > off_diagonal {
        -2.0 * diagonal
    } else if diagonal < 0.0 && diagonal.abs() < off_diagonal {
        -off_diagonal
    } else {
        0.0
    }
}

/// **Wrong as printed; kept for the errata tests and the benchmark's "paper" row.** The
/// paper's Algorithm 1 exactly as published: row sums `s = sum_{i != d} |a_di|`, its four
/// strict-inequality branches, no rate.
///
/// It does **not** guarantee `mu_1(A + U) < 0` (erratum E1: row sums bound `mu_inf`; on
/// `[[1, 0], [5, 1]]` with `p = 2` it leaves `mu_1 = 4`), and it leaves the boundary
/// cases `a_dd = 0`, `a_dd = +-s` and the zero matrix with measure `>= 0` (erratum E2).
/// Use [`GainRule::Paper`] for the fixed version or [`GainRule::Minimal`].
///
/// # Errors
/// [`ContractionError::InvalidPaperParameter`] unless `p` is finite and `> 1`;
/// [`ContractionError::Overflow`] if a row sum or `p * a_dd` exceeds `f64`.
///
/// # Panics
/// If `gains_out.len() != a.dim()` (a caller contract).
#[track_caller]
pub fn literal_algorithm_1(
    a: SquareMatrix<'_>,
    p: f64,
    gains_out: &mut [f64],
) -> Result<(), ContractionError> {
    let dim = a.dim();
    assert_eq!(
        gains_out.len(),
        dim,
        "gains_out must hold one gain per row of the matrix"
    );
    validate_paper_parameter(p)?;
    let rows = LineMeasure {
        kind: LineKind::Row,
        weights: None,
    };
    let data = a.as_slice();
    for (line, gain) in gains_out.iter_mut().enumerate() {
        let off_diagonal = rows.off_diagonal_sum(data, dim, line);
        *gain = literal_line_gain(data[line * dim + line], off_diagonal, p);
        if !(off_diagonal.is_finite() && gain.is_finite()) {
            return Err(ContractionError::Overflow { line });
        }
    }
    Ok(())
}

/// Diagonal gains for `K` matrices at once (the GMR's `A^k`), with the certificate
/// `max_k mu(A^k + U^k) <= -rate`.
///
/// Because `mu(sum_k h_k M_k) <= sum_k h_k mu(M_k)` for convex weights `h_k`, every convex
/// combination `sum_k h_k (A^k + U^k)` has measure at most the certificate. That matrix is
/// the Jacobian of the auxiliary system `ydot = sum_k h_k(x(t)) (A^k + U^k)(y - x*)` with
/// the weights frozen along a trajectory `x(t)`, not of the controlled field itself (whose
/// Jacobian has the extra terms `sum_k (A^k + U^k)(x - x*) grad h_k(x)^T`): so
/// `-certificate()` is the guaranteed rate at which every trajectory converges to `x*`
/// (partial contraction), in the norm of the measure.
///
/// Deserialisation checks the shape, that gains are finite and `<= 0`, and that the
/// certificate is the maximum of the stored measures and `<= -rate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GainSetFields", into = "GainSetFields")]
pub struct GainSet {
    config: GainConfig,
    dim: usize,
    gains: Vec<f64>,
    measures: Vec<f64>,
    certificate: f64,
}

#[derive(Serialize, Deserialize)]
struct GainSetFields {
    config: GainConfig,
    dim: usize,
    gains: Vec<f64>,
    measures: Vec<f64>,
    certificate: f64,
}

impl TryFrom<GainSetFields> for GainSet {
    type Error = ContractionError;

    fn try_from(fields: GainSetFields) -> Result<Self, Self::Error> {
        let GainSetFields {
            config,
            dim,
            gains,
            measures,
            certificate,
        } = fields;
        let count = measures.len();
        if dim == 0 || count == 0 || dim.checked_mul(count) != Some(gains.len()) {
            return Err(ContractionError::GainSetShape {
                dim,
                count,
                gains: gains.len(),
                measures: measures.len(),
            });
        }
        if let Some(index) = gains.iter().position(|g| !(g.is_finite() && *g <= 0.0)) {
            return Err(ContractionError::GainSetInvalidGain {
                index,
                value: gains[index],
            });
        }
        let max = measures.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let finite = measures.iter().all(|measure| measure.is_finite());
        if !(finite && max == certificate && certificate <= -config.rate) {
            return Err(ContractionError::GainSetCertificate {
                certificate,
                rate: config.rate,
            });
        }
        Ok(Self {
            config,
            dim,
            gains,
            measures,
            certificate,
        })
    }
}

impl From<GainSet> for GainSetFields {
    fn from(set: GainSet) -> Self {
        Self {
            config: set.config,
            dim: set.dim,
            gains: set.gains,
            measures: set.measures,
            certificate: set.certificate,
        }
    }
}

impl GainSet {
    /// The configuration the gains were computed with.
    #[must_use]
    pub fn config(&self) -> &GainConfig {
        &self.config
    }

    /// The dimension `m` of each matrix.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The number `K` of matrices.
    #[must_use]
    pub fn count(&self) -> usize {
        self.measures.len()
    }

    /// All diagonal gains, `K x m` row-major: `gains()[k * m + d]` is `u^k_dd`.
    #[must_use]
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// The diagonal of `U^k`.
    ///
    /// # Panics
    /// If `k >= count()`.
    #[must_use]
    #[track_caller]
    pub fn gains_of(&self, k: usize) -> &[f64] {
        assert!(
            k < self.count(),
            "matrix {k} out of range for {} matrices",
            self.count()
        );
        &self.gains[k * self.dim..(k + 1) * self.dim]
    }

    /// `mu(A^k + U^k)` for every `k`.
    #[must_use]
    pub fn measures(&self) -> &[f64] {
        &self.measures
    }

    /// `max_k mu(A^k + U^k)`, at most `-rate`.
    #[must_use]
    pub fn certificate(&self) -> f64 {
        self.certificate
    }

    /// The guaranteed contraction rate of the controlled system, `-certificate()`.
    #[must_use]
    pub fn contraction_rate(&self) -> f64 {
        -self.certificate
    }
}

/// Computes the gains of `count` matrices of dimension `dim`, stored one after another,
/// each row-major, in `matrices` (`count * dim * dim` entries).
///
/// # Errors
/// [`ContractionError::NoMatrices`] if `count == 0`; [`ContractionError::EmptyMatrix`] if
/// `dim == 0`; [`ContractionError::MatrixSetLength`] if the length does not match;
/// [`ContractionError::InMatrix`] wrapping any error of [`SquareMatrix::new`] or
/// [`gain_into`] for one matrix.
pub fn compute_gains(
    config: &GainConfig,
    matrices: &[f64],
    dim: usize,
    count: usize,
) -> Result<GainSet, ContractionError> {
    if count == 0 {
        return Err(ContractionError::NoMatrices);
    }
    if dim == 0 {
        return Err(ContractionError::EmptyMatrix);
    }
    let entries = dim
        .checked_mul(dim)
        .and_then(|square| square.checked_mul(count));
    if entries != Some(matrices.len()) {
        return Err(ContractionError::MatrixSetLength {
            len: matrices.len(),
            count,
            dim,
        });
    }
    let mut gains = vec![0.0; count * dim];
    let mut measures = Vec::with_capacity(count);
    let mut workspace = MeasureWorkspace::new(dim);
    for (matrix, (data, gains_out)) in matrices
        .chunks_exact(dim * dim)
        .zip(gains.chunks_exact_mut(dim))
        .enumerate()
    {
        let in_matrix = |source| ContractionError::InMatrix {
            matrix,
            source: Box::new(source),
        };
        let a = SquareMatrix::new(dim, data).map_err(in_matrix)?;
        measures.push(gain_into(config, a, gains_out, &mut workspace).map_err(in_matrix)?);
    }
    let certificate = measures.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Ok(GainSet {
        config: config.clone(),
        dim,
        gains,
        measures,
        certificate,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Weights;

    fn config(measure: Measure, rule: GainRule, rate: f64) -> GainConfig {
        GainConfig::builder(rate)
            .measure(measure)
            .rule(rule)
            .build()
            .unwrap()
    }

    #[test]
    fn builder_defaults_and_validation() {
        let default = GainConfig::builder(2.0).build().unwrap();
        assert_eq!(
            (default.measure(), default.rule(), default.rate()),
            (&Measure::L1, GainRule::Minimal, 2.0)
        );
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                GainConfig::builder(rate).build(),
                Err(ContractionError::NonPositiveRate { .. })
            ));
        }
        for p in [1.0, 0.5, -3.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                GainConfig::builder(1.0).rule(GainRule::Paper { p }).build(),
                Err(ContractionError::InvalidPaperParameter { .. })
            ));
        }
        assert_eq!(
            GainConfig::builder(1.0)
                .measure(Measure::L2)
                .rule(GainRule::Paper { p: 2.0 })
                .build(),
            Err(ContractionError::PaperRuleNeedsLineMeasure)
        );
    }

    #[test]
    fn minimal_gain_is_exact_on_small_integers() {
        // Columns of [[1, 2], [3, -10]]: 1 + 3 = 4 needs u = -1 - 4 (minus the margin);
        // -10 + 2 = -8 <= -1 needs nothing.
        let a = [1.0, 2.0, 3.0, -10.0];
        let mut u = [f64::NAN; 2];
        let mut workspace = MeasureWorkspace::new(2);
        let measure = gain_into(
            &config(Measure::L1, GainRule::Minimal, 1.0),
            SquareMatrix::new(2, &a).unwrap(),
            &mut u,
            &mut workspace,
        )
        .unwrap();
        assert!(u[0] < -5.0 && u[0] > -5.0 - 1e-12, "u = {u:?}");
        assert_eq!(u[1], 0.0);
        assert!(measure <= -1.0 && measure > -1.0 - 1e-12);
    }

    #[test]
    fn mu_2_gain_is_a_scalar_shift() {
        // sym = diag(1, 3): lambda_max = 3, shift = -1 - 3 (minus the margin).
        let a = [1.0, 2.0, -2.0, 3.0];
        let mut u = [f64::NAN; 2];
        let measure = gain_into(
            &config(Measure::L2, GainRule::Minimal, 1.0),
            SquareMatrix::new(2, &a).unwrap(),
            &mut u,
            &mut MeasureWorkspace::new(2),
        )
        .unwrap();
        assert_eq!(u[0], u[1]);
        assert!(u[0] < -4.0 && u[0] > -4.0 - 1e-12, "u = {u:?}");
        assert!(measure <= -1.0);
    }

    #[test]
    fn compute_gains_validates_the_set() {
        let l1 = config(Measure::L1, GainRule::Minimal, 1.0);
        assert_eq!(
            compute_gains(&l1, &[], 2, 0),
            Err(ContractionError::NoMatrices)
        );
        assert_eq!(
            compute_gains(&l1, &[], 0, 1),
            Err(ContractionError::EmptyMatrix)
        );
        assert_eq!(
            compute_gains(&l1, &[1.0; 7], 2, 2),
            Err(ContractionError::MatrixSetLength {
                len: 7,
                count: 2,
                dim: 2
            })
        );
        let mut set = [0.0; 8];
        set[6] = f64::NAN;
        let error = compute_gains(&l1, &set, 2, 2).unwrap_err();
        assert!(matches!(
            &error,
            ContractionError::InMatrix { matrix: 1, source }
                if matches!(**source, ContractionError::NonFiniteEntry { row: 1, col: 0, .. })
        ));
        assert!(
            error
                .to_string()
                .starts_with("matrix 1: matrix entry (1, 0) is NaN")
        );
        let weighted = config(
            Measure::WeightedL1(Weights::new(vec![1.0; 3]).unwrap()),
            GainRule::Minimal,
            1.0,
        );
        assert!(matches!(
            compute_gains(&weighted, &[0.0; 4], 2, 1),
            Err(ContractionError::InMatrix { matrix: 0, .. })
        ));
    }

    #[test]
    fn overflowing_gains_are_errors() {
        let a = [f64::MAX, f64::MAX, 0.0, 0.0];
        let mut u = [0.0; 2];
        let mut workspace = MeasureWorkspace::new(2);
        let result = gain_into(
            &config(Measure::LInf, GainRule::Minimal, 1.0),
            SquareMatrix::new(2, &a).unwrap(),
            &mut u,
            &mut workspace,
        );
        assert_eq!(result, Err(ContractionError::Overflow { line: 0 }));
        // The sum fits but the gain -rate - (a + s) does not.
        let b = [f64::MAX, 0.0, 0.0, 0.0];
        let huge_rate = config(Measure::LInf, GainRule::Minimal, f64::MAX);
        let result = gain_into(
            &huge_rate,
            SquareMatrix::new(2, &b).unwrap(),
            &mut u,
            &mut workspace,
        );
        assert_eq!(result, Err(ContractionError::Overflow { line: 0 }));
        let mut literal = [0.0; 2];
        assert_eq!(
            literal_algorithm_1(
                SquareMatrix::new(2, &[f64::MAX, 1.0, 0.0, 0.0]).unwrap(),
                2.0,
                &mut literal
            ),
            Err(ContractionError::Overflow { line: 0 })
        );
    }

    #[test]
    fn literal_algorithm_rejects_bad_p() {
        let mut u = [0.0];
        assert_eq!(
            literal_algorithm_1(SquareMatrix::new(1, &[1.0]).unwrap(), 1.0, &mut u),
            Err(ContractionError::InvalidPaperParameter { p: 1.0 })
        );
    }

    #[test]
    #[should_panic(expected = "one gain per row")]
    fn gain_into_checks_the_output_length() {
        let mut u = [0.0; 3];
        let _ = gain_into(
            &config(Measure::L1, GainRule::Minimal, 1.0),
            SquareMatrix::new(2, &[0.0; 4]).unwrap(),
            &mut u,
            &mut MeasureWorkspace::new(2),
        );
    }

    #[test]
    fn gain_sets_round_trip_and_corrupt_ones_are_rejected() {
        let a = [1.0, 2.0, 3.0, -10.0, 0.0, 1.0, 1.0, 0.0];
        let set = compute_gains(&config(Measure::L1, GainRule::Minimal, 1.0), &a, 2, 2).unwrap();
        assert_eq!((set.dim(), set.count()), (2, 2));
        assert_eq!(set.contraction_rate(), -set.certificate());
        assert_eq!(set.config().rate(), 1.0);
        let json = serde_json::to_string(&set).unwrap();
        assert_eq!(serde_json::from_str::<GainSet>(&json).unwrap(), set);

        let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
        value["gains"][1] = serde_json::json!(0.5);
        let error = serde_json::from_value::<GainSet>(value).unwrap_err();
        assert!(
            error.to_string().contains("gain 1 of the gain set is 0.5"),
            "{error}"
        );

        let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
        value["gains"].as_array_mut().unwrap().pop();
        let error = serde_json::from_value::<GainSet>(value).unwrap_err();
        assert!(error.to_string().contains("holds 3 gains"), "{error}");

        let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
        value["certificate"] = serde_json::json!(-0.5);
        assert!(serde_json::from_value::<GainSet>(value).is_err());

        let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
        value["config"]["rate"] = serde_json::json!(-1.0);
        let error = serde_json::from_value::<GainSet>(value).unwrap_err();
        assert!(error.to_string().contains("rate -1"), "{error}");
    }
}
