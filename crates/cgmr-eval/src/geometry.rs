//! Distances and areas between points in any dimension, accurate for any finite coordinates.

/// Below this, the squares of tiny differences may be subnormal and lose more than an ulp of
/// their sum, so [`euclidean_distance`] switches to the scaled formula.
pub(crate) const SMALLEST_ACCURATE_SUM_OF_SQUARES: f64 = f64::MIN_POSITIVE / f64::EPSILON;

/// Euclidean distance between two points of the same dimension, accurate for any finite
/// coordinates: the plain sum of squares when it neither overflows nor underflows, a
/// max-scaled sum otherwise. Infinite only if the exact distance exceeds `f64::MAX`.
#[inline]
pub(crate) fn euclidean_distance(p: &[f64], q: &[f64]) -> f64 {
    let sum_sq = sum_of_squares(p, q);
    if plain_sum_is_accurate(sum_sq) {
        sum_sq.sqrt()
    } else {
        scaled_distance(p, q)
    }
}

/// `sum_k (p_k - q_k)^2`, summed from 0 in coordinate order. The DTW cost kernels repeat
/// these operations lane by lane, so their distances equal [`euclidean_distance`] bit for bit.
#[inline(always)]
pub(crate) fn sum_of_squares(p: &[f64], q: &[f64]) -> f64 {
    let mut sum_sq = 0.0;
    for (x, y) in p.iter().zip(q) {
        let d = x - y;
        sum_sq += d * d;
    }
    sum_sq
}

/// Whether `sqrt(sum_sq)` is the accurate distance, or [`euclidean_distance`] must rescale.
#[inline(always)]
pub(crate) fn plain_sum_is_accurate(sum_sq: f64) -> bool {
    sum_sq.is_finite() && sum_sq >= SMALLEST_ACCURATE_SUM_OF_SQUARES
}

#[cold]
fn scaled_distance(p: &[f64], q: &[f64]) -> f64 {
    let scale = p
        .iter()
        .zip(q)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    let sum_sq: f64 = p
        .iter()
        .zip(q)
        .map(|(x, y)| {
            let d = (x - y) / scale;
            d * d
        })
        .sum();
    scale * sum_sq.sqrt()
}

/// Area of the triangle `(p0, p1, p2)` in any dimension.
///
/// With `u = p1 - p0` and `v = p2 - p0` the area is
/// `0.5 * sqrt(|u|^2 |v|^2 - (u.v)^2)` (the square root of the Gram determinant). It is
/// evaluated through Lagrange's identity `|u|^2 |v|^2 - (u.v)^2 = sum_{k<l} (u_k v_l - u_l v_k)^2`,
/// a sum of squares that is never negative and does not cancel catastrophically for thin
/// triangles, with `u` and `v` scaled by their largest coordinate so that neither huge nor
/// tiny coordinates overflow or underflow. In one dimension every triangle has area 0.
pub(crate) fn triangle_area(p0: &[f64], p1: &[f64], p2: &[f64]) -> f64 {
    let (mut scale_u, mut scale_v) = (0.0_f64, 0.0_f64);
    for ((o, x), y) in p0.iter().zip(p1).zip(p2) {
        scale_u = scale_u.max((x - o).abs());
        scale_v = scale_v.max((y - o).abs());
    }
    if scale_u == 0.0 || scale_v == 0.0 {
        return 0.0;
    }
    let u = |k: usize| (p1[k] - p0[k]) / scale_u;
    let v = |k: usize| (p2[k] - p0[k]) / scale_v;
    let mut sum_sq_minors = 0.0;
    for k in 0..p0.len() {
        let (uk, vk) = (u(k), v(k));
        for l in k + 1..p0.len() {
            let minor = uk * v(l) - u(l) * vk;
            sum_sq_minors += minor * minor;
        }
    }
    0.5 * sum_sq_minors.sqrt() * scale_u * scale_v
}

/// Area of the quadrilateral `a0 -> a1 -> b1 -> b0` as the two triangles `(a0, a1, b1)` and
/// `(a0, b1, b0)` (split along the diagonal `a0 - b1`). Degenerate quadrilaterals (`a0 == a1`
/// or `b0 == b1`, as in a DTW step that advances only one curve) reduce to one triangle.
pub(crate) fn quadrilateral_area(a0: &[f64], a1: &[f64], b1: &[f64], b0: &[f64]) -> f64 {
    triangle_area(a0, a1, b1) + triangle_area(a0, b1, b0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(actual: f64, expected: f64, rel: f64) -> bool {
        (actual - expected).abs() <= rel * expected.abs().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn distance_is_accurate_for_huge_and_tiny_coordinates() {
        assert_eq!(euclidean_distance(&[0.0, 0.0], &[3.0, 4.0]), 5.0);
        assert!(close(
            euclidean_distance(&[0.0, 0.0], &[3e300, 4e300]),
            5e300,
            1e-15
        ));
        assert!(close(
            euclidean_distance(&[0.0, 0.0], &[3e-300, 4e-300]),
            5e-300,
            1e-15
        ));
        assert_eq!(euclidean_distance(&[1.5, -2.0], &[1.5, -2.0]), 0.0);
        assert_eq!(euclidean_distance(&[f64::MAX], &[-f64::MAX]), f64::INFINITY);
    }

    #[test]
    fn triangle_area_known_values() {
        // Right triangle with legs 3 and 4.
        assert_eq!(triangle_area(&[0.0, 0.0], &[3.0, 0.0], &[0.0, 4.0]), 6.0);
        // The same triangle embedded in 3-D, in a tilted plane: legs (1,1,0)*3/sqrt2 etc.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let area = triangle_area(
            &[1.0, 1.0, 1.0],
            &[1.0 + 3.0 * s, 1.0 + 3.0 * s, 1.0],
            &[1.0, 1.0, 5.0],
        );
        assert!(close(area, 6.0, 1e-14));
        // Huge and tiny scales.
        assert!(close(
            triangle_area(&[0.0, 0.0], &[3e200, 0.0], &[0.0, 4e100]),
            6e300,
            1e-15
        ));
        assert!(close(
            triangle_area(&[0.0, 0.0], &[3e-200, 0.0], &[0.0, 4e-100]),
            6e-300,
            1e-15
        ));
        // Degenerate: collinear, repeated point, 1-D.
        assert_eq!(triangle_area(&[0.0, 0.0], &[1.0, 1.0], &[2.0, 2.0]), 0.0);
        assert_eq!(triangle_area(&[1.0, 2.0], &[1.0, 2.0], &[5.0, 7.0]), 0.0);
        assert_eq!(triangle_area(&[0.0], &[1.0], &[3.0]), 0.0);
    }

    #[test]
    fn thin_triangle_does_not_cancel() {
        // Height 1e-9 over a base of 1: the Gram form loses all digits here, Lagrange does not.
        let area = triangle_area(&[0.0, 0.0], &[1.0, 0.0], &[0.5, 1e-9]);
        assert!(close(area, 0.5e-9, 1e-14));
    }

    #[test]
    fn quadrilateral_of_a_unit_square() {
        let q = quadrilateral_area(&[0.0, 0.0], &[1.0, 0.0], &[1.0, 1.0], &[0.0, 1.0]);
        assert_eq!(q, 1.0);
    }
}
