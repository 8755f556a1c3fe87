//! Known-answer tests and properties of the metrics and statistics across modules.

use cgmr_eval::{
    EvalError, Input, Path, Summary, TimedPath, VelocityErrorAccumulator, dtw_area, dtw_distance,
    dtw_path, duration, final_distance, quantile, swept_error_area, velocity_error,
};
use proptest::prelude::*;

fn assert_close(actual: f64, expected: f64, rel: f64) {
    let tolerance = rel * expected.abs().max(actual.abs());
    assert!(
        (actual - expected).abs() <= tolerance,
        "{actual} differs from {expected} by more than {rel} relative"
    );
}

fn traj(data: &[f64], dim: usize) -> Path<'_> {
    Path::new(dim, data).unwrap()
}

/// Sample times `0, T / (n - 1), ..., T` for `n` points (`[0]` for one point).
fn uniform_times(points: usize, duration: f64) -> Vec<f64> {
    (0..points)
        .map(|k| {
            if points == 1 {
                0.0
            } else {
                duration * k as f64 / (points - 1) as f64
            }
        })
        .collect()
}

/// SEA with both curves sampled uniformly over the same duration (1 s).
fn sea_same_duration(a: Path<'_>, b: Path<'_>) -> Result<f64, EvalError> {
    let (ta, tb) = (
        uniform_times(a.num_points(), 1.0),
        uniform_times(b.num_points(), 1.0),
    );
    swept_error_area(
        TimedPath::new(a, &ta).unwrap(),
        TimedPath::new(b, &tb).unwrap(),
    )
}

/// `points` equally spaced points from `start` to `end` (both included).
fn segment(start: &[f64], end: &[f64], points: usize) -> Vec<f64> {
    let mut data = Vec::with_capacity(points * start.len());
    for k in 0..points {
        let t = if points == 1 {
            0.0
        } else {
            k as f64 / (points - 1) as f64
        };
        data.extend(start.iter().zip(end).map(|(s, e)| s + t * (e - s)));
    }
    data
}

/// The textbook full-matrix DTW, as an independent reference.
fn reference_dtw(a: &[f64], b: &[f64], dim: usize) -> f64 {
    let (n, m) = (a.len() / dim, b.len() / dim);
    let cost =
        |i: usize, j: usize| point_distance(&a[i * dim..(i + 1) * dim], &b[j * dim..(j + 1) * dim]);
    let mut d = vec![vec![f64::INFINITY; m]; n];
    for i in 0..n {
        for j in 0..m {
            let best = if i == 0 && j == 0 {
                0.0
            } else {
                let mut best = f64::INFINITY;
                if i > 0 {
                    best = best.min(d[i - 1][j]);
                }
                if j > 0 {
                    best = best.min(d[i][j - 1]);
                }
                if i > 0 && j > 0 {
                    best = best.min(d[i - 1][j - 1]);
                }
                best
            };
            d[i][j] = best + cost(i, j);
        }
    }
    d[n - 1][m - 1]
}

/// Euclidean distance by repeated `hypot` (no overflow or underflow; independent of the crate's).
fn point_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |norm, (x, y)| norm.hypot(x - y))
}

/// Shoelace area of a simple polygon given as (x, y) pairs.
fn shoelace(polygon: &[(f64, f64)]) -> f64 {
    let twice: f64 = (0..polygon.len())
        .map(|k| {
            let (x0, y0) = polygon[k];
            let (x1, y1) = polygon[(k + 1) % polygon.len()];
            x0 * y1 - x1 * y0
        })
        .sum();
    0.5 * twice.abs()
}

#[test]
fn identical_curves_have_zero_metrics() {
    let data = [0.0, 0.0, 1.0, 0.5, 2.0, 3.0, 2.5, 2.5, 4.0, -1.0];
    let a = traj(&data, 2);
    assert_eq!(dtw_distance(a, a).unwrap(), 0.0);
    assert_eq!(dtw_area(a, a).unwrap(), 0.0);
    assert_eq!(sea_same_duration(a, a).unwrap(), 0.0);
    let a3 = traj(&data[..9], 3);
    assert_eq!(dtw_distance(a3, a3).unwrap(), 0.0);
    assert_eq!(dtw_area(a3, a3).unwrap(), 0.0);
}

#[test]
fn retimed_copy_with_repeated_samples_has_zero_dtw_and_area() {
    let data = [0.0, 0.0, 1.0, 0.5, 2.0, 3.0, 2.5, 2.5, 4.0, -1.0];
    // Waits 3 samples at the start, lingers at point 2, waits 2 samples at the end.
    let repeats = [4, 1, 3, 1, 3];
    let retimed: Vec<f64> = data
        .chunks(2)
        .zip(repeats)
        .flat_map(|(p, r)| std::iter::repeat_n(p, r).flatten().copied())
        .collect();
    let (a, b) = (traj(&data, 2), traj(&retimed, 2));
    assert_eq!(b.num_points(), 12);
    assert_eq!(dtw_distance(a, b).unwrap(), 0.0);
    assert_eq!(dtw_distance(b, a).unwrap(), 0.0);
    let alignment = dtw_path(a, b).unwrap();
    assert_eq!(alignment.distance(), 0.0);
    assert_eq!(alignment.path().len(), 12);
    assert_eq!(alignment.area_between(a, b).unwrap(), 0.0);
}

#[test]
fn single_points() {
    let a = traj(&[1.0, 2.0], 2);
    let b = traj(&[4.0, 6.0], 2);
    assert_eq!(dtw_distance(a, b).unwrap(), 5.0);
    let alignment = dtw_path(a, b).unwrap();
    assert_eq!(alignment.path(), &[(0, 0)]);
    assert_eq!(alignment.distance(), 5.0);
    assert_eq!(dtw_area(a, b).unwrap(), 0.0);
    assert_eq!(sea_same_duration(a, b).unwrap(), 0.0);
}

#[test]
fn hand_computed_two_dimensional_alignment() {
    // Costs: [[1, sqrt5], [sqrt2, sqrt2], [sqrt5, 1]]; best path (0,0), (1,0), (2,1).
    let a_data = [0.0, 0.0, 1.0, 0.0, 2.0, 0.0];
    let b_data = [0.0, 1.0, 2.0, 1.0];
    let (a, b) = (traj(&a_data, 2), traj(&b_data, 2));
    assert_close(dtw_distance(a, b).unwrap(), 2.0 + 2f64.sqrt(), 1e-15);
    let alignment = dtw_path(a, b).unwrap();
    assert_eq!(alignment.path(), &[(0, 0), (1, 0), (2, 1)]);
    // Triangles: (a0,a1,b0) = 0.5, (a1,a2,b1) = 0.5, (a1,b1,b0) = 1.
    assert_close(alignment.area_between(a, b).unwrap(), 2.0, 1e-15);
}

#[test]
fn parallel_segments_with_equal_sampling() {
    let (length, gap, points) = (7.5, 0.3, 31);
    let lower = segment(&[0.0, 0.0], &[length, 0.0], points);
    let upper = segment(&[0.0, gap], &[length, gap], points);
    let (a, b) = (traj(&lower, 2), traj(&upper, 2));
    assert_close(dtw_area(a, b).unwrap(), length * gap, 1e-12);
    assert_close(sea_same_duration(a, b).unwrap(), length * gap, 1e-12);
    // The diagonal path: every pair is `gap` apart.
    assert_close(dtw_distance(a, b).unwrap(), points as f64 * gap, 1e-12);
}

#[test]
fn parallel_segments_with_different_sampling() {
    // Points on two parallel lines, in order: every quadrilateral is a trapezoid, so the
    // triangles tile the strip whatever the matching.
    let (length, gap) = (4.0, 0.25);
    let lower = segment(&[0.0, 0.0], &[length, 0.0], 17);
    let upper = segment(&[0.0, gap], &[length, gap], 40);
    let (a, b) = (traj(&lower, 2), traj(&upper, 2));
    assert_close(dtw_area(a, b).unwrap(), length * gap, 1e-12);
    assert_close(dtw_area(b, a).unwrap(), length * gap, 1e-12);
    assert_close(sea_same_duration(a, b).unwrap(), length * gap, 1e-12);
    assert_close(sea_same_duration(b, a).unwrap(), length * gap, 1e-12);
}

#[test]
fn parallel_segments_in_higher_dimensions() {
    // Direction (1, 1, 1) / sqrt3 with length L; offset (1, -1, 0) / sqrt2 * h, orthogonal.
    let (length, gap) = (3.0, 0.2);
    let d = length / 3f64.sqrt();
    let o = gap / 2f64.sqrt();
    let lower = segment(&[1.0, 2.0, 3.0], &[1.0 + d, 2.0 + d, 3.0 + d], 25);
    let upper = segment(
        &[1.0 + o, 2.0 - o, 3.0],
        &[1.0 + d + o, 2.0 + d - o, 3.0 + d],
        25,
    );
    let (a, b) = (traj(&lower, 3), traj(&upper, 3));
    assert_close(dtw_area(a, b).unwrap(), length * gap, 1e-12);
    assert_close(sea_same_duration(a, b).unwrap(), length * gap, 1e-12);
    assert_close(dtw_distance(a, b).unwrap(), 25.0 * gap, 1e-12);

    // Five dimensions: along axis 0, offset along axis 4, different sampling.
    let mut end = [0.0; 5];
    end[0] = length;
    let mut shifted_start = [0.0; 5];
    shifted_start[4] = gap;
    let mut shifted_end = end;
    shifted_end[4] = gap;
    let lower = segment(&[0.0; 5], &end, 12);
    let upper = segment(&shifted_start, &shifted_end, 19);
    let (a, b) = (traj(&lower, 5), traj(&upper, 5));
    assert_close(dtw_area(a, b).unwrap(), length * gap, 1e-12);
    assert_close(sea_same_duration(a, b).unwrap(), length * gap, 1e-12);
}

#[test]
fn area_after_dtw_equals_enclosed_area_of_non_crossing_planar_curves() {
    let (n, m) = (41, 57);
    let line: Vec<f64> = (0..n)
        .flat_map(|k| [10.0 * k as f64 / (n - 1) as f64, 0.0])
        .collect();
    let wave: Vec<f64> = (0..m)
        .flat_map(|k| {
            let x = 10.0 * k as f64 / (m - 1) as f64;
            [x, 2.0 + 0.5 * x.sin()]
        })
        .collect();
    let mut polygon: Vec<(f64, f64)> = line.chunks(2).map(|p| (p[0], p[1])).collect();
    polygon.extend(wave.chunks(2).rev().map(|p| (p[0], p[1])));
    let enclosed = shoelace(&polygon);
    let area = dtw_area(traj(&line, 2), traj(&wave, 2)).unwrap();
    assert_close(area, enclosed, 1e-12);
    // Exact integral of 2 + 0.5 sin x over [0, 10], up to the chords' discretisation.
    assert_close(enclosed, 20.0 + 0.5 * (1.0 - 10f64.cos()), 1e-2);
}

#[test]
fn velocity_error_known_answers() {
    assert_eq!(velocity_error(2, &[3.0, 4.0], &[0.0, 0.0]).unwrap(), 5.0);
    // Squared errors 1 and 1: sqrt(mean) = 1.
    assert_eq!(
        velocity_error(2, &[1.0, 0.0, 0.0, 1.0], &[0.0, 0.0, 0.0, 0.0]).unwrap(),
        1.0
    );
    // Errors 1, 2, 2 in 1-D: sqrt(9 / 3).
    assert_close(
        velocity_error(1, &[1.0, 2.0, 3.0], &[0.0, 0.0, 1.0]).unwrap(),
        3f64.sqrt(),
        1e-15,
    );
    assert_eq!(velocity_error(2, &[1.0, 2.0], &[1.0, 2.0]).unwrap(), 0.0);
}

#[test]
fn velocity_error_over_several_demonstrations_pools_the_samples() {
    // Demo 1: one sample with error 3; demo 2: three samples with error 1.
    let mut pooled = VelocityErrorAccumulator::new(1).unwrap();
    pooled.add(&[3.0], &[0.0]).unwrap();
    pooled.add(&[1.0, 1.0, 1.0], &[0.0, 0.0, 0.0]).unwrap();
    assert_eq!(pooled.count(), 4);
    assert_close(pooled.sum_sq(), 12.0, 1e-15);
    // sqrt(12 / 4), not the mean of the per-demonstration errors (3 + 1) / 2.
    assert_close(pooled.finish().unwrap(), 3f64.sqrt(), 1e-15);
}

#[test]
fn velocity_error_rejects_bad_input() {
    assert_eq!(
        velocity_error(2, &[1.0, 2.0], &[1.0]),
        Err(EvalError::LengthNotMultipleOfDimension {
            what: Input::PredictedVelocities,
            len: 1,
            dim: 2
        })
    );
    assert_eq!(
        velocity_error(0, &[1.0], &[1.0]),
        Err(EvalError::ZeroDimension)
    );
    assert!(matches!(
        velocity_error(1, &[f64::NAN], &[1.0]),
        Err(EvalError::NonFiniteCoordinate {
            what: Input::DemoVelocities,
            ..
        })
    ));
}

#[test]
fn final_distance_and_duration() {
    let data = [10.0, 10.0, 3.0, 4.0];
    let t = traj(&data, 2);
    assert_eq!(final_distance(t, &[0.0, 0.0]).unwrap(), 5.0);
    assert_eq!(final_distance(t, &[3.0, 4.0]).unwrap(), 0.0);
    assert_eq!(
        final_distance(t, &[0.0]),
        Err(EvalError::DimensionMismatch {
            what: Input::Target,
            expected: 2,
            found: 1
        })
    );
    assert!(matches!(
        final_distance(t, &[0.0, f64::NAN]),
        Err(EvalError::NonFiniteCoordinate {
            what: Input::Target,
            coordinate: 1,
            ..
        })
    ));

    let times: Vec<f64> = (0..=500).map(|k| 0.002 * f64::from(k)).collect();
    assert_close(duration(&times).unwrap(), 1.0, 1e-12);
    assert_eq!(duration(&[3.5]).unwrap(), 0.0);
    assert_eq!(duration(&[1.0, 1.0, 2.0]).unwrap(), 1.0);
    assert_eq!(duration(&[]), Err(EvalError::Empty { what: Input::Times }));
    assert_eq!(
        duration(&[0.0, 0.5, 0.4]),
        Err(EvalError::TimesDecreasing {
            index: 2,
            previous: 0.5,
            current: 0.4
        })
    );
    assert!(matches!(
        duration(&[0.0, f64::INFINITY]),
        Err(EvalError::NonFiniteValue {
            what: Input::Times,
            index: 1,
            ..
        })
    ));
}

#[test]
fn mismatched_dimensions_are_errors_everywhere() {
    let a = traj(&[0.0, 0.0, 1.0, 1.0], 2);
    let b = traj(&[0.0, 0.0, 1.0], 3);
    let expected = Err(EvalError::DimensionMismatch {
        what: Input::Path,
        expected: 2,
        found: 3,
    });
    assert_eq!(dtw_distance(a, b), expected);
    assert_eq!(dtw_area(a, b), expected);
    assert_eq!(sea_same_duration(a, b), expected);
}

#[test]
fn huge_areas_overflow_with_an_error() {
    let lower = segment(&[0.0, 0.0], &[1e200, 0.0], 3);
    let upper = segment(&[0.0, 1e200], &[1e200, 1e200], 3);
    let (a, b) = (traj(&lower, 2), traj(&upper, 2));
    assert_close(dtw_distance(a, b).unwrap(), 3e200, 1e-12);
    assert!(matches!(dtw_area(a, b), Err(EvalError::Overflow { .. })));
    assert!(matches!(
        sea_same_duration(a, b),
        Err(EvalError::Overflow { .. })
    ));
}

#[test]
fn quantiles_match_numpy() {
    let one_to_ten: Vec<f64> = (1..=10).map(f64::from).collect();
    // numpy.quantile(range(1, 11), [0.1, 0.5, 0.9]) == [1.9, 5.5, 9.1]
    assert_close(quantile(&one_to_ten, 0.1).unwrap(), 1.9, 1e-12);
    assert_close(quantile(&one_to_ten, 0.5).unwrap(), 5.5, 1e-12);
    assert_close(quantile(&one_to_ten, 0.9).unwrap(), 9.1, 1e-12);
    assert_eq!(quantile(&one_to_ten, 0.0).unwrap(), 1.0);
    assert_eq!(quantile(&one_to_ten, 1.0).unwrap(), 10.0);
    // numpy.quantile([1, 2, 3, 4], 0.25) == 1.75; numpy.quantile([7, 1, 3], 0.9) == 6.2
    assert_close(quantile(&[4.0, 1.0, 3.0, 2.0], 0.25).unwrap(), 1.75, 1e-12);
    assert_close(quantile(&[7.0, 1.0, 3.0], 0.9).unwrap(), 6.2, 1e-12);

    let mut shuffled = one_to_ten.clone();
    shuffled.reverse();
    shuffled.swap(2, 7);
    let s = Summary::from_values(&shuffled).unwrap();
    assert_close(s.q10, 1.9, 1e-12);
    assert_close(s.median, 5.5, 1e-12);
    assert_close(s.q90, 9.1, 1e-12);
    assert_eq!((s.min, s.max, s.n), (1.0, 10.0, 10));
}

// ---------------------------------------------------------------- properties

/// Coordinates with exact zeros, ties (small integers), ordinary values and huge / tiny
/// magnitudes (bounded so that areas, products of two coordinates, stay representable).
fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        (-3i32..=3).prop_map(f64::from),
        -100.0..100.0f64,
        (-1.0..1.0f64).prop_map(|x| x * 1e150),
        (-1.0..1.0f64).prop_map(|x| x * 1e-150),
    ]
}

/// A pair of trajectories of the same dimension (1 to 4) and 1 to 12 points each.
fn trajectory_pair() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
    (1usize..=4, 1usize..=12, 1usize..=12).prop_flat_map(|(dim, n, m)| {
        (
            Just(dim),
            prop::collection::vec(coordinate(), n * dim),
            prop::collection::vec(coordinate(), m * dim),
        )
    })
}

fn finite_values() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(
        prop_oneof![
            Just(0.0),
            (-3i32..=3).prop_map(f64::from),
            -1e6..1e6f64,
            (-1.0..1.0f64).prop_map(|x| x * 1e300),
            (-1.0..1.0f64).prop_map(|x| x * 1e-300),
        ],
        1..40,
    )
}

proptest! {
    #[test]
    fn rolling_row_dtw_matches_the_full_matrix_and_the_path((dim, a_data, b_data) in trajectory_pair()) {
        let (a, b) = (traj(&a_data, dim), traj(&b_data, dim));
        let distance = dtw_distance(a, b).unwrap();
        let alignment = dtw_path(a, b).unwrap();
        prop_assert!(distance.is_finite() && distance >= 0.0);
        assert_close(alignment.distance(), distance, 1e-12);
        assert_close(reference_dtw(&a_data, &b_data, dim), distance, 1e-12);

        // The path is a valid warping path whose cost is the distance.
        let path = alignment.path();
        prop_assert_eq!(path[0], (0, 0));
        prop_assert_eq!(path[path.len() - 1], (a.num_points() - 1, b.num_points() - 1));
        for pair in path.windows(2) {
            let (di, dj) = (pair[1].0 - pair[0].0, pair[1].1 - pair[0].1);
            prop_assert!(matches!((di, dj), (1, 0) | (0, 1) | (1, 1)), "bad step {:?}", pair);
        }
        let path_cost: f64 = path.iter().map(|&(i, j)| point_distance(a.point(i), b.point(j))).sum();
        assert_close(path_cost, distance, 1e-12);
    }

    #[test]
    fn dtw_is_symmetric_and_bounded((dim, a_data, b_data) in trajectory_pair()) {
        let (a, b) = (traj(&a_data, dim), traj(&b_data, dim));
        let distance = dtw_distance(a, b).unwrap();
        assert_close(dtw_distance(b, a).unwrap(), distance, 1e-12);
        // Every path contains the two end pairs ...
        let (n, m) = (a.num_points(), b.num_points());
        let ends = point_distance(a.point(0), b.point(0)).max(point_distance(a.point(n - 1), b.point(m - 1)));
        prop_assert!(distance >= ends * (1.0 - 1e-12));
        // ... and is no worse than walking along `a` first, then along `b`.
        let l_path: f64 = (0..n).map(|i| point_distance(a.point(i), b.point(0))).sum::<f64>()
            + (1..m).map(|j| point_distance(a.point(n - 1), b.point(j))).sum::<f64>();
        prop_assert!(distance <= l_path * (1.0 + 1e-12));
    }

    #[test]
    fn areas_are_finite_non_negative_and_zero_on_identical_curves((dim, a_data, b_data) in trajectory_pair()) {
        let (a, b) = (traj(&a_data, dim), traj(&b_data, dim));
        for area in [dtw_area(a, b).unwrap(), dtw_area(b, a).unwrap(),
                     sea_same_duration(a, b).unwrap(), sea_same_duration(b, a).unwrap()] {
            prop_assert!(area.is_finite() && area >= 0.0, "area {}", area);
        }
        prop_assert_eq!(dtw_area(a, a).unwrap(), 0.0);
        prop_assert_eq!(sea_same_duration(a, a).unwrap(), 0.0);
        prop_assert_eq!(dtw_distance(a, a).unwrap(), 0.0);
        if dim == 1 {
            prop_assert_eq!(dtw_area(a, b).unwrap(), 0.0);
        }
    }

    #[test]
    fn repeating_samples_leaves_dtw_and_area_at_zero(
        (dim, a_data, _) in trajectory_pair(),
        repeats in prop::collection::vec(1usize..4, 12),
    ) {
        let retimed: Vec<f64> = a_data
            .chunks(dim)
            .zip(&repeats)
            .flat_map(|(p, &r)| std::iter::repeat_n(p, r).flatten().copied())
            .collect();
        let (a, b) = (traj(&a_data, dim), traj(&retimed, dim));
        prop_assert_eq!(dtw_distance(a, b).unwrap(), 0.0);
        prop_assert_eq!(dtw_area(a, b).unwrap(), 0.0);
    }

    #[test]
    fn velocity_error_pools_like_one_batch(
        (dim, demo, predicted) in (1usize..=3, 1usize..=20).prop_flat_map(|(dim, n)| (
            Just(dim),
            prop::collection::vec(coordinate(), n * dim),
            prop::collection::vec(coordinate(), n * dim),
        )),
        split in 0usize..=20,
    ) {
        let samples = demo.len() / dim;
        let whole = velocity_error(dim, &demo, &predicted).unwrap();
        prop_assert!(whole.is_finite() && whole >= 0.0);
        // sqrt(sum of squares / NT) with the root of the sum taken by repeated hypot.
        let naive = point_distance(&demo, &predicted) / (samples as f64).sqrt();
        assert_close(whole, naive, 1e-12);

        let cut = (split.min(samples - 1).max(1) * dim).min(demo.len());
        let mut first = VelocityErrorAccumulator::new(dim).unwrap();
        first.add(&demo[..cut], &predicted[..cut]).unwrap();
        if cut < demo.len() {
            let mut second = VelocityErrorAccumulator::new(dim).unwrap();
            second.add(&demo[cut..], &predicted[cut..]).unwrap();
            first.merge(&second).unwrap();
        }
        prop_assert_eq!(first.count(), samples);
        assert_close(first.finish().unwrap(), whole, 1e-12);
    }

    #[test]
    fn quantiles_are_ordered_and_bounded(values in finite_values(), q in 0.0..=1.0f64, r in 0.0..=1.0f64) {
        let s = Summary::from_values(&values).unwrap();
        prop_assert_eq!(s.n, values.len());
        prop_assert!(s.min <= s.q10 && s.q10 <= s.median && s.median <= s.q90 && s.q90 <= s.max);
        let (lo, hi) = if q <= r { (q, r) } else { (r, q) };
        let (x, y) = (quantile(&values, lo).unwrap(), quantile(&values, hi).unwrap());
        prop_assert!(s.min <= x && x <= y && y <= s.max, "{} {} not ordered in [{}, {}]", x, y, s.min, s.max);
        let mut reversed = values.clone();
        reversed.reverse();
        prop_assert_eq!(Summary::from_values(&reversed).unwrap(), s);
    }
}
