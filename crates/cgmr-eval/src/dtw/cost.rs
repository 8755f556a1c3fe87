//! The point costs of a stripe of `K` rows, one column at a time: `||row_k - q||` for the
//! stripe's points against one point `q` of the inner curve, computed inside the
//! recurrence's loop so that the square roots (the costliest part) overlap with it.

use crate::geometry::{
    SMALLEST_ACCURATE_SUM_OF_SQUARES, euclidean_distance, plain_sum_is_accurate,
};

/// The `K` points of a stripe, ready to be measured against inner points.
///
/// `DIM` is the dimension, or 0 for any dimension (the scalar formula). Every cost equals
/// `euclidean_distance(row_k, q)` bit for bit: the fixed-dimension kernel repeats its
/// operations in its order, only for `K` points at once.
pub(super) struct StripeCosts<'r, const K: usize, const DIM: usize> {
    rows: &'r [f64],
    /// The coordinates transposed (coordinate-major), so that the `K` lanes of a column are
    /// independent and contiguous: packed subtractions, products and square roots.
    lanes: [[f64; K]; DIM],
}

impl<'r, const K: usize, const DIM: usize> StripeCosts<'r, K, DIM> {
    /// `rows`: the stripe's `K` points, row-major (`K * dim` values).
    #[inline(always)]
    pub(super) fn new(rows: &'r [f64]) -> Self {
        let mut lanes = [[0.0; K]; DIM];
        if DIM > 0 {
            for (k, p) in rows.chunks_exact(DIM).enumerate() {
                for (lane, x) in lanes.iter_mut().zip(p) {
                    lane[k] = *x;
                }
            }
        }
        Self { rows, lanes }
    }

    /// The `K` costs against the inner point `q`.
    #[inline(always)]
    pub(super) fn column(&self, q: &[f64]) -> [f64; K] {
        let mut costs = [0.0; K];
        if DIM == 0 {
            self.scalar(q, &mut costs);
            return costs;
        }
        #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
        let accurate = self.packed_lanes(q, &mut costs);
        #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
        let accurate = self.portable_lanes(q, &mut costs);
        if !accurate {
            // Rare (a zero, tiny or huge distance in the column): lane by lane.
            self.scalar(q, &mut costs);
        }
        costs
    }

    /// `sqrt(sum_of_squares(row_k, q))` in `costs[k]`, with the operations of
    /// `sum_of_squares` (0, then + d_0^2, + d_1^2, ...) lane by lane; false if some sum is
    /// outside the range where that is the accurate distance (then `costs` is garbage).
    #[cfg_attr(all(target_arch = "x86_64", target_feature = "sse2"), allow(dead_code))]
    #[inline(always)]
    fn portable_lanes(&self, q: &[f64], costs: &mut [f64; K]) -> bool {
        for (k, cost) in costs.iter_mut().enumerate() {
            *cost = self.sum_of_squares(q, k);
        }
        // `&` rather than `&&`: one branch per column, not per lane.
        let accurate = costs
            .iter()
            .fold(true, |all, &sum| all & plain_sum_is_accurate(sum));
        for cost in costs.iter_mut() {
            *cost = cost.sqrt();
        }
        accurate
    }

    /// Lane `k`'s sum of squares against `q`.
    #[inline(always)]
    fn sum_of_squares(&self, q: &[f64], k: usize) -> f64 {
        let mut sum = 0.0;
        for (lane, y) in self.lanes.iter().zip(q) {
            let d = lane[k] - y;
            sum += d * d;
        }
        sum
    }

    /// [`Self::portable_lanes`] two lanes at a time with SSE2 (part of x86_64 itself, so no
    /// run-time detection): the same IEEE operations in the same order, packed, so the same
    /// bits; the packed square root has about twice the scalar one's throughput.
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    #[inline(always)]
    fn packed_lanes(&self, q: &[f64], costs: &mut [f64; K]) -> bool {
        use std::arch::x86_64::{
            _mm_add_pd, _mm_and_pd, _mm_cmpge_pd, _mm_cmple_pd, _mm_cvtsd_f64, _mm_movemask_pd,
            _mm_mul_pd, _mm_set_pd, _mm_set1_pd, _mm_setzero_pd, _mm_sqrt_pd, _mm_sub_pd,
            _mm_unpackhi_pd,
        };
        let mut accurate = true;
        let mut pairs = costs.chunks_exact_mut(2);
        for (p, pair) in (&mut pairs).enumerate() {
            // SAFETY: the cfg makes SSE2 part of the compiled target; no pointers involved.
            let (low, high, in_range) = unsafe {
                let mut sum = _mm_setzero_pd();
                for (lane, y) in self.lanes.iter().zip(q) {
                    let x = _mm_set_pd(lane[2 * p + 1], lane[2 * p]);
                    let d = _mm_sub_pd(x, _mm_set1_pd(*y));
                    sum = _mm_add_pd(sum, _mm_mul_pd(d, d));
                }
                // plain_sum_is_accurate: finite and at least the smallest accurate sum.
                let in_range = _mm_and_pd(
                    _mm_cmpge_pd(sum, _mm_set1_pd(SMALLEST_ACCURATE_SUM_OF_SQUARES)),
                    _mm_cmple_pd(sum, _mm_set1_pd(f64::MAX)),
                );
                let root = _mm_sqrt_pd(sum);
                (
                    _mm_cvtsd_f64(root),
                    _mm_cvtsd_f64(_mm_unpackhi_pd(root, root)),
                    _mm_movemask_pd(in_range) == 0b11,
                )
            };
            pair[0] = low;
            pair[1] = high;
            accurate &= in_range;
        }
        // An odd last lane (stripes of 1 row): scalar.
        if let [last] = pairs.into_remainder() {
            let sum = self.sum_of_squares(q, K - 1);
            *last = sum.sqrt();
            accurate &= plain_sum_is_accurate(sum);
        }
        accurate
    }

    #[cold]
    fn scalar(&self, q: &[f64], costs: &mut [f64; K]) {
        for (cost, p) in costs.iter_mut().zip(self.rows.chunks_exact(q.len())) {
            *cost = euclidean_distance(p, q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stripe_costs_equal_the_scalar_distance() {
        // Ordinary, zero, tiny and huge differences in one stripe, in dimensions 1 to 4.
        let values = [0.0, 1.5, -2.25, 1e-170, -3e-160, 7e160, -1e300, 42.0];
        for dim in 1..=4 {
            let rows: Vec<f64> = (0..4 * dim).map(|k| values[k % 8]).collect();
            let inner: Vec<f64> = (0..5 * dim).map(|k| values[(3 * k + 1) % 8]).collect();
            for q in inner.chunks_exact(dim) {
                let costs = match dim {
                    2 => StripeCosts::<4, 2>::new(&rows).column(q),
                    3 => StripeCosts::<4, 3>::new(&rows).column(q),
                    _ => StripeCosts::<4, 0>::new(&rows).column(q),
                };
                for (cost, p) in costs.iter().zip(rows.chunks_exact(dim)) {
                    let expected = euclidean_distance(p, q);
                    assert_eq!(cost.to_bits(), expected.to_bits(), "{dim} {p:?} {q:?}");
                }
            }
        }
    }

    /// Any finite coordinate, from its bits (NaN and infinities excluded).
    fn coordinates(count: usize, mut state: u64) -> Vec<f64> {
        let mut values = Vec::with_capacity(count);
        while values.len() < count {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            // Half from all exponents, half of ordinary magnitude (so most sums are in range).
            let x = if state.is_multiple_of(2) {
                f64::from_bits(state)
            } else {
                (state >> 11) as f64 / (1u64 << 53) as f64 * 200.0 - 100.0
            };
            if x.is_finite() {
                values.push(x);
            }
        }
        values
    }

    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    #[test]
    fn packed_lanes_equal_the_portable_ones() {
        fn check<const K: usize, const DIM: usize>(seed: u64) {
            let rows = coordinates(K * DIM, seed);
            let inner = coordinates(200 * DIM, seed ^ 0x5555);
            let stripe = StripeCosts::<K, DIM>::new(&rows);
            for q in inner.chunks_exact(DIM) {
                let (mut packed, mut portable) = ([0.0; K], [0.0; K]);
                let packed_ok = stripe.packed_lanes(q, &mut packed);
                let portable_ok = stripe.portable_lanes(q, &mut portable);
                assert_eq!(packed_ok, portable_ok, "{rows:?} {q:?}");
                assert_eq!(packed.map(f64::to_bits), portable.map(f64::to_bits));
            }
        }
        for seed in 1..50 {
            check::<4, 1>(seed);
            check::<4, 2>(seed);
            check::<4, 3>(seed);
            check::<2, 2>(seed);
            check::<1, 2>(seed);
        }
    }
}
