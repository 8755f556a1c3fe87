//! Matrix measures (logarithmic norms) induced by the l1, l-infinity and l2 norms, and
//! their diagonally weighted versions.

use std::fmt;

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::{Mat, Par};
use serde::{Deserialize, Serialize};

use crate::{ContractionError, SquareMatrix};

/// A validated vector of positive, finite weights `w`, the diagonal of `W` in the weighted
/// measures `mu(W A W^-1)`.
///
/// Deserialisation runs the same validation as [`Weights::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<f64>", into = "Vec<f64>")]
pub struct Weights(Vec<f64>);

impl Weights {
    /// Validates the weights.
    ///
    /// # Errors
    /// [`ContractionError::EmptyWeights`] for an empty vector,
    /// [`ContractionError::InvalidWeight`] for the first weight that is not positive and finite.
    pub fn new(weights: Vec<f64>) -> Result<Self, ContractionError> {
        if weights.is_empty() {
            return Err(ContractionError::EmptyWeights);
        }
        if let Some(index) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(ContractionError::InvalidWeight {
                index,
                value: weights[index],
            });
        }
        Ok(Self(weights))
    }

    /// The weights.
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.0
    }

    /// Number of weights (the dimension they fit).
    #[must_use]
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Always `false`: validation rejects empty weight vectors.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl TryFrom<Vec<f64>> for Weights {
    type Error = ContractionError;

    fn try_from(weights: Vec<f64>) -> Result<Self, Self::Error> {
        Self::new(weights)
    }
}

impl From<Weights> for Vec<f64> {
    fn from(weights: Weights) -> Self {
        weights.0
    }
}

/// Which matrix measure to use. Every one of them satisfies Theorem 1's requirements
/// (sub-additivity, positive homogeneity, `Re(lambda) <= mu(A)`).
///
/// With `c_ij` the entries of the matrix:
/// - `L1`: `mu_1(C) = max_j (c_jj + sum_{i != j} |c_ij|)`, column sums;
/// - `LInf`: `mu_inf(C) = max_i (c_ii + sum_{j != i} |c_ij|)`, row sums;
/// - `L2`: `mu_2(C) = lambda_max((C + C^T) / 2)`;
/// - `WeightedL1(w)`: `mu_1(W C W^-1)` with `W = diag(w)`, i.e. column `j` sums
///   `(w_i / w_j) |c_ij|`;
/// - `WeightedLInf(w)`: `mu_inf(W C W^-1)`, i.e. row `i` sums `(w_i / w_j) |c_ij|`.
///
/// The weighted measures are those induced by the norms `|W x|_1` and `|W x|_inf`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Measure {
    /// Measure induced by the l1 norm (column sums).
    L1,
    /// Measure induced by the l-infinity norm (row sums).
    LInf,
    /// Measure induced by the Euclidean norm (largest eigenvalue of the symmetric part).
    L2,
    /// `mu_1(W A W^-1)` for the positive diagonal `W = diag(w)`.
    WeightedL1(Weights),
    /// `mu_inf(W A W^-1)` for the positive diagonal `W = diag(w)`.
    WeightedLInf(Weights),
}

impl fmt::Display for Measure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::L1 => "mu_1",
            Self::LInf => "mu_inf",
            Self::L2 => "mu_2",
            Self::WeightedL1(_) => "mu_1,W",
            Self::WeightedLInf(_) => "mu_inf,W",
        })
    }
}

/// Whether a line measure sums a column or a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LineKind {
    Column,
    Row,
}

/// The row/column structure of a line measure (everything but `mu_2`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LineMeasure<'w> {
    pub(crate) kind: LineKind,
    pub(crate) weights: Option<&'w [f64]>,
}

impl LineMeasure<'_> {
    /// Off-diagonal sum of line `line`. The measure and the gains both call this one
    /// function, so a gain certified here is certified bit for bit by the measure.
    #[inline]
    pub(crate) fn off_diagonal_sum(&self, data: &[f64], dim: usize, line: usize) -> f64 {
        let mut sum = 0.0;
        for other in 0..dim {
            if other == line {
                continue;
            }
            let (row, col) = match self.kind {
                LineKind::Column => (other, line),
                LineKind::Row => (line, other),
            };
            let magnitude = data[row * dim + col].abs();
            sum += match self.weights {
                None => magnitude,
                // (W A W^-1)_{row, col} = (w_row / w_col) a_{row, col}
                Some(w) => magnitude * (w[row] / w[col]),
            };
        }
        sum
    }

    /// `max_d (c_dd + s_d)`.
    pub(crate) fn evaluate(&self, data: &[f64], dim: usize) -> Result<f64, ContractionError> {
        let mut max = f64::NEG_INFINITY;
        for line in 0..dim {
            let value = data[line * dim + line] + self.off_diagonal_sum(data, dim, line);
            if !value.is_finite() {
                return Err(ContractionError::Overflow { line });
            }
            max = max.max(value);
        }
        Ok(max)
    }
}

impl Measure {
    /// The line structure, or `None` for `mu_2`. Checks the weight count against `dim`.
    pub(crate) fn line_measure(
        &self,
        dim: usize,
    ) -> Result<Option<LineMeasure<'_>>, ContractionError> {
        let (kind, weights) = match self {
            Self::L2 => return Ok(None),
            Self::L1 => (LineKind::Column, None),
            Self::LInf => (LineKind::Row, None),
            Self::WeightedL1(w) => (LineKind::Column, Some(w)),
            Self::WeightedLInf(w) => (LineKind::Row, Some(w)),
        };
        if let Some(w) = weights
            && w.len() != dim
        {
            return Err(ContractionError::WeightCountMismatch {
                weights: w.len(),
                dim,
            });
        }
        Ok(Some(LineMeasure {
            kind,
            weights: weights.map(Weights::as_slice),
        }))
    }

    /// The measure of `a`. For `L2` with `dim > 2` this allocates an eigenvalue
    /// workspace; use [`evaluate_with`](Self::evaluate_with) to reuse one.
    ///
    /// # Errors
    /// [`ContractionError::WeightCountMismatch`] if the weights do not fit `a`;
    /// [`ContractionError::Overflow`] / [`ContractionError::SpectralOverflow`] if the
    /// result exceeds `f64`; [`ContractionError::EigenvalueNoConvergence`] if the
    /// eigenvalue solver fails.
    pub fn evaluate(&self, a: SquareMatrix<'_>) -> Result<f64, ContractionError> {
        self.evaluate_inner(a, &mut MeasureWorkspace::new(0))
    }

    /// The measure of `a`, using `workspace` for `mu_2`: no heap allocation when the
    /// workspace was built for `a`'s dimension (otherwise it is rebuilt, which allocates).
    ///
    /// # Errors
    /// As [`evaluate`](Self::evaluate).
    pub fn evaluate_with(
        &self,
        a: SquareMatrix<'_>,
        workspace: &mut MeasureWorkspace,
    ) -> Result<f64, ContractionError> {
        self.evaluate_inner(a, workspace)
    }

    fn evaluate_inner(
        &self,
        a: SquareMatrix<'_>,
        workspace: &mut MeasureWorkspace,
    ) -> Result<f64, ContractionError> {
        match self.line_measure(a.dim())? {
            Some(line) => line.evaluate(a.as_slice(), a.dim()),
            None => workspace.shifted_symmetric_lambda_max(a.as_slice(), a.dim(), 0.0),
        }
    }
}

/// `mu_1(A)`, the column-sum measure.
///
/// # Errors
/// [`ContractionError::Overflow`] if a column sum exceeds `f64`.
pub fn mu_1(a: SquareMatrix<'_>) -> Result<f64, ContractionError> {
    Measure::L1.evaluate(a)
}

/// `mu_inf(A)`, the row-sum measure.
///
/// # Errors
/// [`ContractionError::Overflow`] if a row sum exceeds `f64`.
pub fn mu_inf(a: SquareMatrix<'_>) -> Result<f64, ContractionError> {
    Measure::LInf.evaluate(a)
}

/// `mu_2(A) = lambda_max((A + A^T) / 2)`: closed form for `m <= 2`, faer's self-adjoint
/// eigenvalues otherwise (allocating a workspace; see [`MeasureWorkspace`] to reuse one).
///
/// # Errors
/// [`ContractionError::SpectralOverflow`] or [`ContractionError::EigenvalueNoConvergence`].
pub fn mu_2(a: SquareMatrix<'_>) -> Result<f64, ContractionError> {
    Measure::L2.evaluate(a)
}

/// `mu_1(W A W^-1)` with `W = diag(weights)`.
///
/// # Errors
/// [`ContractionError::WeightCountMismatch`] or [`ContractionError::Overflow`].
pub fn mu_1_weighted(a: SquareMatrix<'_>, weights: &Weights) -> Result<f64, ContractionError> {
    line_weighted(a, LineKind::Column, weights)
}

/// `mu_inf(W A W^-1)` with `W = diag(weights)`.
///
/// # Errors
/// [`ContractionError::WeightCountMismatch`] or [`ContractionError::Overflow`].
pub fn mu_inf_weighted(a: SquareMatrix<'_>, weights: &Weights) -> Result<f64, ContractionError> {
    line_weighted(a, LineKind::Row, weights)
}

fn line_weighted(
    a: SquareMatrix<'_>,
    kind: LineKind,
    weights: &Weights,
) -> Result<f64, ContractionError> {
    if weights.len() != a.dim() {
        return Err(ContractionError::WeightCountMismatch {
            weights: weights.len(),
            dim: a.dim(),
        });
    }
    LineMeasure {
        kind,
        weights: Some(weights.as_slice()),
    }
    .evaluate(a.as_slice(), a.dim())
}

/// Preallocated buffers for `mu_2` of matrices larger than 2 x 2 (faer's self-adjoint
/// eigenvalue solver), so that measuring and computing gains does not allocate.
///
/// For dimensions 1 and 2 the closed form is used and the workspace holds nothing. A
/// workspace used with another dimension rebuilds itself (allocating once).
pub struct MeasureWorkspace {
    dim: usize,
    spectral: Option<SpectralBuffers>,
}

struct SpectralBuffers {
    symmetric: Mat<f64>,
    eigenvalues: Diag<f64>,
    stack: MemBuffer,
}

impl SpectralBuffers {
    fn new(dim: usize) -> Self {
        Self {
            symmetric: Mat::zeros(dim, dim),
            eigenvalues: Diag::zeros(dim),
            stack: MemBuffer::new(self_adjoint_evd_scratch::<f64>(
                dim,
                ComputeEigenvectors::No,
                Par::Seq,
                Default::default(),
            )),
        }
    }
}

impl fmt::Debug for MeasureWorkspace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MeasureWorkspace")
            .field("dim", &self.dim)
            .field("uses_eigensolver", &self.spectral.is_some())
            .finish()
    }
}

impl MeasureWorkspace {
    /// A workspace for `dim x dim` matrices (allocates only when `dim > 2`).
    #[must_use]
    pub fn new(dim: usize) -> Self {
        let spectral = (dim > 2).then(|| SpectralBuffers::new(dim));
        Self { dim, spectral }
    }

    /// The dimension this workspace is currently sized for.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// `lambda_max(sym(A + shift I))`. The diagonal is formed as `a_ii + shift` and the
    /// off-diagonal as `a_ij / 2 + a_ji / 2` (no overflow), so `mu_2` of a materialised
    /// `A + shift I` sees exactly the same symmetric matrix.
    pub(crate) fn shifted_symmetric_lambda_max(
        &mut self,
        data: &[f64],
        dim: usize,
        shift: f64,
    ) -> Result<f64, ContractionError> {
        let lambda = match dim {
            1 => data[0] + shift,
            2 => {
                let p = data[0] + shift;
                let r = data[3] + shift;
                let q = 0.5 * data[1] + 0.5 * data[2];
                let half_p = 0.5 * p;
                let half_r = 0.5 * r;
                (half_p + half_r) + (half_p - half_r).hypot(q)
            }
            _ => {
                if self.dim != dim {
                    // A workspace built for another size: resize it (allocates once).
                    self.dim = dim;
                    self.spectral = None;
                }
                let buffers = self
                    .spectral
                    .get_or_insert_with(|| SpectralBuffers::new(dim));
                for i in 0..dim {
                    for j in 0..=i {
                        buffers.symmetric[(i, j)] = if i == j {
                            data[i * dim + i] + shift
                        } else {
                            0.5 * data[i * dim + j] + 0.5 * data[j * dim + i]
                        };
                    }
                }
                self_adjoint_evd(
                    buffers.symmetric.as_ref(),
                    buffers.eigenvalues.as_mut(),
                    None,
                    Par::Seq,
                    MemStack::new(&mut buffers.stack),
                    Default::default(),
                )
                .map_err(|_| ContractionError::EigenvalueNoConvergence)?;
                buffers
                    .eigenvalues
                    .column_vector()
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max)
            }
        };
        if lambda.is_finite() {
            Ok(lambda)
        } else {
            Err(ContractionError::SpectralOverflow)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(dim: usize, data: &[f64]) -> SquareMatrix<'_> {
        SquareMatrix::new(dim, data).unwrap()
    }

    #[test]
    fn line_measures_sum_columns_and_rows() {
        // Columns: 1 + |-4| = 5 and -2 + 3 = 1; rows: 1 + 3 = 4 and -2 + 4 = 2.
        let a = [1.0, 3.0, -4.0, -2.0];
        assert_eq!(mu_1(view(2, &a)).unwrap(), 5.0);
        assert_eq!(mu_inf(view(2, &a)).unwrap(), 4.0);
        assert_eq!(mu_1(view(1, &[-3.0])).unwrap(), -3.0);
    }

    #[test]
    fn weighted_measures_scale_off_diagonals_by_weight_ratios() {
        // W A W^-1 = [[1, 3 * 1/2], [-4 * 2, -2]] = [[1, 1.5], [-8, -2]].
        let a = [1.0, 3.0, -4.0, -2.0];
        let w = Weights::new(vec![1.0, 2.0]).unwrap();
        assert_eq!(mu_1_weighted(view(2, &a), &w).unwrap(), 9.0);
        assert_eq!(mu_inf_weighted(view(2, &a), &w).unwrap(), 6.0);
        assert_eq!(
            Measure::WeightedL1(w.clone())
                .evaluate(view(2, &a))
                .unwrap(),
            9.0
        );
        assert_eq!(
            mu_1_weighted(view(1, &[1.0]), &w),
            Err(ContractionError::WeightCountMismatch { weights: 2, dim: 1 })
        );
        assert_eq!(
            Measure::WeightedLInf(w).evaluate(view(1, &[1.0])),
            Err(ContractionError::WeightCountMismatch { weights: 2, dim: 1 })
        );
    }

    #[test]
    fn mu_2_closed_form_matches_the_eigensolver() {
        // sym([[1, 3], [-1, 2]]) = [[1, 1], [1, 2]]: lambda_max = (3 + sqrt 5) / 2.
        let a = [1.0, 3.0, -1.0, 2.0];
        let expected = (3.0 + 5.0_f64.sqrt()) / 2.0;
        assert!((mu_2(view(2, &a)).unwrap() - expected).abs() <= 1e-15 * expected);
        // The same block inside a 3 x 3 matrix with a very negative third state.
        let b = [1.0, 3.0, 0.0, -1.0, 2.0, 0.0, 0.0, 0.0, -10.0];
        assert!((mu_2(view(3, &b)).unwrap() - expected).abs() <= 1e-14 * expected);
        assert_eq!(mu_2(view(1, &[-0.25])).unwrap(), -0.25);
    }

    #[test]
    fn workspace_of_another_size_is_resized() {
        let mut workspace = MeasureWorkspace::new(2);
        let b = [4.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0];
        let value = Measure::L2
            .evaluate_with(view(3, &b), &mut workspace)
            .unwrap();
        assert!((value - 4.0).abs() <= 1e-14);
        assert_eq!(workspace.dim(), 3);
        assert!(format!("{workspace:?}").contains("dim: 3"));
    }

    #[test]
    fn overflowing_sums_are_errors_not_infinities() {
        let a = [0.0, f64::MAX, f64::MAX, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(
            mu_inf(view(3, &a)),
            Err(ContractionError::Overflow { line: 0 })
        );
        let b = [f64::MAX, 0.0, f64::MAX, f64::MAX];
        assert_eq!(
            mu_1(view(2, &b)),
            Err(ContractionError::Overflow { line: 0 })
        );
        let c = [f64::MAX, f64::MAX, f64::MAX, f64::MAX];
        assert_eq!(mu_2(view(2, &c)), Err(ContractionError::SpectralOverflow));
    }

    #[test]
    fn weights_are_validated() {
        assert_eq!(Weights::new(vec![]), Err(ContractionError::EmptyWeights));
        assert_eq!(
            Weights::new(vec![1.0, 0.0]),
            Err(ContractionError::InvalidWeight {
                index: 1,
                value: 0.0
            })
        );
        assert_eq!(
            Weights::new(vec![-2.0]),
            Err(ContractionError::InvalidWeight {
                index: 0,
                value: -2.0
            })
        );
        assert!(Weights::new(vec![f64::INFINITY]).is_err());
        assert!(Weights::new(vec![f64::NAN]).is_err());
        let w = Weights::new(vec![1.0, 3.0]).unwrap();
        assert_eq!(
            (w.len(), w.is_empty(), w.as_slice()),
            (2, false, &[1.0, 3.0][..])
        );
    }

    #[test]
    fn measures_round_trip_through_serde_and_reject_bad_weights() {
        let w = Weights::new(vec![1.0, 0.5]).unwrap();
        for measure in [
            Measure::L1,
            Measure::LInf,
            Measure::L2,
            Measure::WeightedL1(w.clone()),
            Measure::WeightedLInf(w),
        ] {
            let json = serde_json::to_string(&measure).unwrap();
            assert_eq!(serde_json::from_str::<Measure>(&json).unwrap(), measure);
        }
        let bad = r#"{"WeightedL1":[1.0,-1.0]}"#;
        let error = serde_json::from_str::<Measure>(bad).unwrap_err();
        assert!(error.to_string().contains("weight 1 is -1"), "{error}");
    }

    #[test]
    fn measures_have_names() {
        let w = Weights::new(vec![1.0]).unwrap();
        let names: Vec<String> = [
            Measure::L1,
            Measure::LInf,
            Measure::L2,
            Measure::WeightedL1(w.clone()),
            Measure::WeightedLInf(w),
        ]
        .iter()
        .map(ToString::to_string)
        .collect();
        assert_eq!(names, ["mu_1", "mu_inf", "mu_2", "mu_1,W", "mu_inf,W"]);
    }
}
