use super::*;
use crate::simd::Isa;
use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;
use proptest::prelude::*;

/// A random but valid mixture: covariances `scale^2 (B B^T + 0.1 I)`, means `scale * raw`.
/// Zero weights are kept; if every weight is zero the first becomes 1.
fn mixture_from(
    d: usize,
    raw_weights: &[f64],
    raw_means: &[f64],
    raw_factors: &[f64],
    scale: f64,
) -> GaussianMixture {
    let k = raw_weights.len();
    let mut raw_weights = raw_weights.to_vec();
    if raw_weights.iter().all(|w| *w == 0.0) {
        raw_weights[0] = 1.0;
    }
    let sum: f64 = raw_weights.iter().sum();
    let weights = raw_weights.iter().map(|w| w / sum).collect();
    let means = raw_means.iter().map(|m| m * scale).collect();
    let mut covariances = vec![0.0; k * d * d];
    for c in 0..k {
        let b = &raw_factors[c * d * d..(c + 1) * d * d];
        for i in 0..d {
            for j in 0..d {
                let dot: f64 = (0..d).map(|p| b[i * d + p] * b[j * d + p]).sum();
                covariances[c * d * d + i * d + j] =
                    scale * scale * (dot + if i == j { 0.1 } else { 0.0 });
            }
        }
    }
    GaussianMixture::new(d, weights, means, covariances).unwrap()
}

fn frobenius(a: &Mat<f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            s += a[(i, j)] * a[(i, j)];
        }
    }
    s.sqrt()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The regression computed by another route (explicit inverses and determinants with
/// faer, `y^k = m_y + A (x - m_x)`, densities exponentiated relative to the largest),
/// and the rounding error either route may make, per output.
struct Oracle {
    prediction: Vec<f64>,
    tolerance: Vec<f64>,
}

fn oracle(mixture: &GaussianMixture, m: usize, x: &[f64]) -> Oracle {
    let d = mixture.dim();
    let o = d - m;
    let k_count = mixture.n_components();
    let mut log_terms = Vec::new();
    let mut outputs = Vec::new();
    // Per component: condition number bound, and the magnitudes the rounding scales with.
    let mut conditions = Vec::new();
    let mut term_sizes = Vec::new();
    let mut log_term_sizes = Vec::new();
    for k in 0..k_count {
        let cov = mixture.covariance(k);
        let mean = mixture.mean(k);
        let sxx = Mat::from_fn(m, m, |i, j| cov[i * d + j]);
        let inv = sxx.partial_piv_lu().inverse();
        let det = sxx.determinant();
        let diff = Mat::from_fn(m, 1, |i, _| x[i] - mean[i]);
        let quad = (diff.transpose() * &inv * &diff)[(0, 0)];
        let log_normaliser = 0.5 * det.ln() + 0.5 * m as f64 * (2.0 * std::f64::consts::PI).ln();
        log_terms.push(mixture.weights()[k].ln() - 0.5 * quad - log_normaliser);
        let syx = Mat::from_fn(o, m, |i, j| cov[(m + i) * d + j]);
        let a = &syx * &inv;
        let y = Mat::from_fn(o, 1, |i, _| mean[m + i]) + &a * &diff;
        outputs.push((0..o).map(|i| y[(i, 0)]).collect::<Vec<_>>());
        // ||S||_F ||S^-1||_F bounds the 2-norm condition number of S_xx from above.
        conditions.push(frobenius(&sxx) * frobenius(&inv));
        // What `b = m_y - A m_x` and `A x` sum, per output: |m_y| + |A| (|x| + |m_x|).
        let reach = norm(x) + norm(&mean[..m]);
        term_sizes.push(
            (0..o)
                .map(|r| mean[m + r].abs() + frobenius(&a) * reach)
                .collect::<Vec<_>>(),
        );
        // What the log-density sums: the quadratic form, ln det and the constants.
        log_term_sizes.push(1.0 + quad + log_normaliser.abs());
    }
    let max = log_terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let total: f64 = log_terms.iter().map(|l| (l - max).exp()).sum();
    let h: Vec<f64> = log_terms.iter().map(|l| (l - max).exp() / total).collect();
    // Errors from a solve, a factorisation and d-term sums: gamma_d-style bounds
    // c d eps, with c = 32 covering the bounds' constants.
    let unit = 32.0 * d as f64 * f64::EPSILON;
    // A log-density error dl_k moves h_k by h_k (dl_k - sum_j h_j dl_j).
    let log_error: Vec<f64> = (0..k_count)
        .map(|k| unit * conditions[k] * log_term_sizes[k])
        .collect();
    let mean_log_error: f64 = (0..k_count)
        .filter(|&k| h[k] > 0.0)
        .map(|k| h[k] * log_error[k])
        .sum();
    let mut prediction = vec![0.0; o];
    let mut tolerance = vec![0.0; o];
    for k in (0..k_count).filter(|&k| h[k] > 0.0) {
        for r in 0..o {
            prediction[r] += h[k] * outputs[k][r];
            tolerance[r] += h[k] * unit * conditions[k] * term_sizes[k][r]
                + h[k] * outputs[k][r].abs() * (log_error[k] + mean_log_error)
                // The GMR skips terms below e^-40 of the largest (NEGLIGIBLE_LOG_RATIO).
                + 2.0 * (-40f64).exp() * outputs[k][r].abs();
        }
    }
    Oracle {
        prediction,
        tolerance,
    }
}

/// Asserts that the GMR at `x` matches the oracle within the oracle's error bound.
fn check_against_oracle(mixture: &GaussianMixture, m: usize, x: &[f64]) -> Result<(), String> {
    let gmr = mixture.regression(m).map_err(|e| e.to_string())?;
    let mut scratch = gmr.scratch();
    let mut out = vec![0.0; gmr.output_dim()];
    gmr.predict(x, &mut out, &mut scratch);
    let expected = oracle(mixture, m, x);
    let rows = out
        .iter()
        .zip(&expected.prediction)
        .zip(&expected.tolerance);
    for (r, ((a, b), tol)) in rows.enumerate() {
        // Written so that a NaN fails.
        let within = (a - b).abs() <= *tol;
        if !within {
            return Err(format!(
                "output {r}: gmr {a} vs oracle {b}, tolerance {tol:e}"
            ));
        }
    }
    let h_sum: f64 = scratch.responsibilities().iter().sum();
    // K values each rounded once when scaled by 1 / sum, then summed: K eps each way.
    let h_tol = 4.0 * gmr.n_components() as f64 * f64::EPSILON;
    let within = (h_sum - 1.0).abs() <= h_tol;
    if !within {
        return Err(format!("responsibilities sum to {h_sum}"));
    }
    Ok(())
}

#[test]
fn linear_single_component_is_exact() {
    let mixture =
        GaussianMixture::new(2, vec![1.0], vec![1.0, -2.0], vec![1.0, -2.0, -2.0, 4.5]).unwrap();
    let gmr = mixture.regression(1).unwrap();
    assert_eq!(gmr.slope(0), &[-2.0]);
    assert_eq!(gmr.offset(0), &[0.0]);
    // 4.5 - (-2)(-2): two rounded operations on terms of size 4.5.
    assert!((gmr.conditional_covariance(0)[0] - 0.5).abs() <= 4.0 * 4.5 * f64::EPSILON);
}

#[test]
fn non_finite_derived_quantities_are_rejected() {
    // Issue 11 item 4: valid parameters whose offset b = m_y - A m_x overflows.
    let mixture =
        GaussianMixture::new(2, vec![1.0], vec![1e308, 0.0], vec![1.0, 2.0, 2.0, 5.0]).unwrap();
    assert!(matches!(
        mixture.regression(1),
        Err(GmmError::NonFiniteDerived {
            component: 0,
            quantity: "regression offset"
        })
    ));
    // Loading the same parameters gives the same typed error.
    let raw = GmrParameters {
        mixture: mixture.to_parameters(),
        input_dim: 1,
    };
    assert!(matches!(
        Gmr::from_parameters(raw),
        Err(GmmError::NonFiniteDerived { .. })
    ));
    // (A slope that overflows already overflows the mixture's own inverse factor, so the
    // mixture is refused first: see `SingularCovariance`.)
}

#[test]
fn rejects_bad_split() {
    let mixture =
        GaussianMixture::new(2, vec![1.0], vec![0.0; 2], vec![1.0, 0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        mixture.regression(0),
        Err(GmmError::InvalidInputDimension {
            input_dim: 0,
            dim: 2
        })
    ));
    assert!(matches!(
        mixture.regression(2),
        Err(GmmError::InvalidInputDimension {
            input_dim: 2,
            dim: 2
        })
    ));
}

#[test]
fn covariance_matches_total_variance_for_one_component() {
    let mixture = GaussianMixture::new(
        3,
        vec![1.0],
        vec![0.5, 0.0, 1.0],
        vec![2.0, 0.3, 0.4, 0.3, 1.0, 0.1, 0.4, 0.1, 1.5],
    )
    .unwrap();
    let gmr = mixture.regression(2).unwrap();
    let mut scratch = gmr.scratch();
    let (mut mean, mut cov) = ([0.0], [0.0]);
    gmr.predict_with_covariance(&[1.0, 2.0], &mut mean, &mut cov, &mut scratch);
    let conditional = gmr.conditional_covariance(0)[0];
    // `C + y^2 - y^2`: the error scales with the terms summed, C and y^2.
    let tol = 8.0 * f64::EPSILON * (conditional.abs() + mean[0] * mean[0]);
    assert!(
        (cov[0] - conditional).abs() <= tol,
        "{} vs {conditional}",
        cov[0]
    );
}

#[test]
fn batch_checks_lengths_and_values() {
    let mixture =
        GaussianMixture::new(2, vec![1.0], vec![0.0; 2], vec![1.0, 0.5, 0.5, 1.0]).unwrap();
    let gmr = mixture.regression(1).unwrap();
    let mut out = [0.0; 2];
    assert!(gmr.predict_batch(&[1.0, 2.0], &mut out).is_ok());
    // 0.5 / 1 * 2: one rounding on a value of size 1.
    assert!((out[1] - 1.0).abs() <= 2.0 * f64::EPSILON);
    assert!(matches!(
        gmr.predict_batch(&[1.0, 2.0, 3.0], &mut out),
        Err(GmmError::LengthMismatch {
            what: "outputs",
            ..
        })
    ));
    assert!(matches!(
        gmr.predict_batch(&[1.0, f64::NAN], &mut out),
        Err(GmmError::NonFinite { index: 1, .. })
    ));
}

/// Issue 15: an output of about 2.8 that is the difference of terms of about 1e3
/// (`b = m_y - A m_x` against `A x`). A tolerance relative to the output failed here at
/// random; relative to the terms summed it is a property of the computation.
#[test]
fn cancelling_prediction_matches_the_oracle() {
    let mixture = GaussianMixture::new(
        3,
        vec![1.0],
        vec![1818.1, -581.65, -1239.2],
        vec![
            460648.9, -658901.9, -488909.0, //
            -658901.9, 1310776.9, 888060.8, //
            -488909.0, 888060.8, 1014848.9,
        ],
    )
    .unwrap();
    let x = [-1.578 * 1818.1, -0.639 * 1818.1];
    check_against_oracle(&mixture, 2, &x).unwrap();
    // The case does cancel: the output is far smaller than the terms it is made of.
    let gmr = mixture.regression(2).unwrap();
    let mut out = [0.0];
    gmr.predict(&x, &mut out, &mut gmr.scratch());
    let terms = gmr.offset(0)[0].abs() + gmr.slope(0)[0].abs() * x[0].abs();
    assert!(
        out[0].abs() < 1e-2 * terms,
        "{} against terms of {terms}",
        out[0]
    );
}

/// Scales from tiny to huge.
fn scale() -> impl Strategy<Value = f64> {
    prop_oneof![Just(1e-6), Just(1e-3), Just(1.0), Just(1e3), Just(1e6)]
}

fn mixture_strategy() -> impl Strategy<Value = (usize, usize, GaussianMixture)> {
    (1usize..=3, 1usize..=3, 1usize..=6, scale())
        .prop_flat_map(|(m, o, k, scale)| {
            let d = m + o;
            (
                Just((m, d, scale)),
                // Exact zeros and ties among the weights and means.
                prop::collection::vec(prop_oneof![Just(0.0), Just(0.5), 0.05f64..1.0], k),
                prop::collection::vec(prop_oneof![Just(0.0), Just(1.0), -3.0f64..3.0], k * d),
                prop::collection::vec(-1.0f64..1.0, k * d * d),
            )
        })
        .prop_map(|((m, d, scale), w, mu, b)| (m, d, mixture_from(d, &w, &mu, &b, scale)))
}

proptest! {
    // ProptestConfig::default() honours PROPTEST_CASES.
    #![proptest_config(ProptestConfig::default())]

    #[test]
    fn prediction_equals_dense_oracle(
        (m, _d, mixture) in mixture_strategy(),
        raw_x in prop::collection::vec(prop_oneof![Just(0.0), -4.0f64..4.0], 3),
    ) {
        let scale = mixture.means().iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-3);
        let x: Vec<f64> = raw_x[..m].iter().map(|v| v * scale).collect();
        if let Err(message) = check_against_oracle(&mixture, m, &x) {
            return Err(TestCaseError::fail(message));
        }
    }

    #[test]
    fn finite_far_from_the_data(
        (m, _d, mixture) in mixture_strategy(),
        direction in prop::collection::vec(-1.0f64..1.0, 3),
        distance in prop_oneof![Just(1e3), Just(1e6), Just(1e9)],
    ) {
        let gmr = mixture.regression(m).unwrap();
        let x: Vec<f64> = direction[..m].iter().map(|v| v * distance).collect();
        let mut scratch = gmr.scratch();
        let mut out = vec![0.0; gmr.output_dim()];
        let mut cov = vec![0.0; gmr.output_dim() * gmr.output_dim()];
        gmr.predict_with_covariance(&x, &mut out, &mut cov, &mut scratch);
        prop_assert!(out.iter().all(|v| v.is_finite()));
        prop_assert!(cov.iter().all(|v| v.is_finite()));
        prop_assert!(scratch.responsibilities().iter().all(|h| (0.0..=1.0).contains(h)));
        prop_assert!(scratch.log_densities().iter().all(|l| l.is_finite()));
    }
}

#[test]
fn serde_round_trip_rebuilds_the_cache() {
    let mixture = mixture_from(4, &[0.2, 0.8], &[0.1; 8], &[0.3; 32], 1.0);
    let gmr = mixture.regression(2).unwrap();
    let bytes = bincode::serde::encode_to_vec(&gmr, bincode::config::standard()).unwrap();
    let (raw, _): (GmrParameters, usize) =
        bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
    assert_eq!(raw, gmr.to_parameters());
    assert_eq!(Gmr::from_parameters(raw).unwrap(), gmr);
}

/// A mixture whose regression on its first `m` dimensions runs the lane path: `m` 2 or 3,
/// `o` 1 to 3 (the fused prediction when `o = m`), `K` 1..=13 (partial and whole blocks of
/// four), at the given scale. Yields `(m, mixture)`.
fn lane_mixture_strategy() -> impl Strategy<Value = (usize, GaussianMixture)> {
    (2usize..=3, 1usize..=3, 1usize..=13, scale())
        .prop_flat_map(|(m, o, k, scale)| {
            let d = m + o;
            (
                Just((m, d, scale)),
                prop::collection::vec(prop_oneof![Just(0.0), Just(0.5), 0.05f64..1.0], k),
                prop::collection::vec(prop_oneof![Just(0.0), Just(1.0), -3.0f64..3.0], k * d),
                prop::collection::vec(-1.0f64..1.0, k * d * d),
            )
        })
        .prop_map(|((m, d, scale), w, mu, b)| (m, mixture_from(d, &w, &mu, &b, scale)))
}

/// Compares a lane-path result with the scalar reference at `x`. The two make the same
/// log-terms; they differ by the vectorised `exp` (relative error below 1e-15 per term) and
/// the order of the final sums, so each output may differ by a few `K * 1e-15` times the
/// magnitude it is summed from, `S = sum_k h_k |A^k x + b^k|` (the result itself may cancel
/// to far below `S`). 1e-12 of `S` leaves a wide margin and is the accuracy asked of it.
fn check_lane_result(
    gmr: &Gmr,
    x: &[f64],
    got: &[f64],
    got_responsibilities: &[f64],
) -> Result<(), TestCaseError> {
    let mut scratch = gmr.scratch();
    let mut expected = vec![0.0; gmr.output_dim()];
    gmr.predict_reference(x, &mut expected, &mut scratch);
    let mut magnitude = vec![0.0; gmr.output_dim()];
    let mut component = vec![0.0; gmr.output_dim()];
    for (k, &h) in scratch.responsibilities().iter().enumerate() {
        gmr.component_prediction(k, x, &mut component);
        for (s, y) in magnitude.iter_mut().zip(&component) {
            *s += h * y.abs();
        }
    }
    for r in 0..gmr.output_dim() {
        let tolerance = 1e-12 * magnitude[r] + f64::MIN_POSITIVE;
        prop_assert!(
            (got[r] - expected[r]).abs() <= tolerance,
            "output {r} at {x:?}: lanes {} vs scalar {} (tolerance {tolerance:e})",
            got[r],
            expected[r]
        );
    }
    for (a, b) in got_responsibilities.iter().zip(scratch.responsibilities()) {
        // Responsibilities lie in [0, 1]: an absolute bound.
        prop_assert!((a - b).abs() <= 1e-12, "responsibility {a} vs {b} at {x:?}");
    }
    Ok(())
}

/// The CPU's build and, where it differs, the portable one: both run the lane path.
fn lane_builds(gmr: &Gmr) -> Vec<Gmr> {
    let mut builds = vec![gmr.clone()];
    if gmr.isa != Isa::Portable {
        let mut portable = gmr.clone();
        portable.isa = Isa::Portable;
        builds.push(portable);
    }
    builds
}

proptest! {
    #![proptest_config(ProptestConfig::default())]

    /// The vectorised path against the scalar reference, in both builds, at points near
    /// the data, far from it (up to 1e9 of the data's scale, where one component's
    /// Mahalanobis distance decides) and where distances overflow (the priors).
    #[test]
    fn lane_path_equals_scalar_path(
        (m, mixture) in lane_mixture_strategy(),
        raw_x in prop::collection::vec(prop_oneof![Just(0.0), -4.0f64..4.0], 3),
        distance in prop_oneof![Just(1.0), Just(10.0), Just(1e3), Just(1e9), Just(1e200)],
    ) {
        let gmr = mixture.regression(m).unwrap();
        let scale = mixture.means().iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-3);
        let x: Vec<f64> = raw_x[..m].iter().map(|v| v * scale * distance).collect();
        prop_assume!(x.iter().all(|v| v.is_finite()));
        for build in lane_builds(&gmr) {
            let mut scratch = build.scratch();
            let mut out = vec![0.0; build.output_dim()];
            build.predict(&x, &mut out, &mut scratch);
            check_lane_result(&build, &x, &out, scratch.responsibilities())?;
            // `evaluate` then `combine` is the same computation in two steps.
            build.evaluate(&x, &mut scratch);
            build.combine(&x, scratch.responsibilities(), &mut out);
            check_lane_result(&build, &x, &out, scratch.responsibilities())?;
        }
    }

    /// The batch path on neighbouring points (a path, or a row of a grid as a plot samples
    /// the field), where the four points of a group mostly agree on which components lie
    /// below the cut, so that the batch skips them: still the one-point path bit for bit.
    #[test]
    fn batch_of_neighbours_equals_one_point_path(
        (m, mixture) in lane_mixture_strategy(),
        start in prop::collection::vec(-4.0f64..4.0, 3),
        step in prop::collection::vec(prop_oneof![Just(0.0), -0.1f64..0.1], 3),
        n in 4usize..40,
    ) {
        let gmr = mixture.regression(m).unwrap();
        let scale = mixture.means().iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-3);
        let inputs: Vec<f64> = (0..n)
            .flat_map(|i| (0..m).map(|j| (start[j] + i as f64 * step[j]) * scale).collect::<Vec<_>>())
            .collect();
        check_batch(&gmr, &inputs)?;
    }

    /// The batch path (four points across the lanes) against the scalar reference, and
    /// equal to the one-point path bit for bit, for batch lengths that leave a tail, with
    /// far and overflowing points mixed in.
    #[test]
    fn batch_lane_path_equals_scalar_path(
        (m, mixture) in lane_mixture_strategy(),
        raw in prop::collection::vec(
            (prop::collection::vec(prop_oneof![Just(0.0), -4.0f64..4.0], 3),
             prop_oneof![4 => Just(1.0), 1 => Just(1e3), 1 => Just(1e200)]),
            0..23,
        ),
    ) {
        let gmr = mixture.regression(m).unwrap();
        let scale = mixture.means().iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-3);
        let inputs: Vec<f64> = raw
            .iter()
            .flat_map(|(x, far)| x[..m].iter().map(move |v| v * scale * far))
            .collect();
        prop_assume!(inputs.iter().all(|v| v.is_finite()));
        check_batch(&gmr, &inputs)?;
    }
}

/// `predict_batch` on `inputs` in every build: each point against the scalar reference, and
/// equal to `predict` bit for bit (the batch makes each point's sums in the one-point path's
/// order).
fn check_batch(gmr: &Gmr, inputs: &[f64]) -> Result<(), TestCaseError> {
    for build in lane_builds(gmr) {
        let (m, o) = (build.input_dim(), build.output_dim());
        let mut outputs = vec![0.0; inputs.len() / m * o];
        build.predict_batch(inputs, &mut outputs).unwrap();
        let mut scratch = build.scratch();
        let mut single = vec![0.0; o];
        for (x, y) in inputs.chunks_exact(m).zip(outputs.chunks_exact(o)) {
            check_lane_result(&build, x, y, &[])?;
            build.predict(x, &mut single, &mut scratch);
            prop_assert_eq!(y, &single[..], "batch and one-point prediction at {:?}", x);
        }
    }
    Ok(())
}
