//! Per-component kernels of the E- and M-steps: const-generic ones for small dimensions,
//! general ones for any dimension, and the vectorisable reductions they use.

use crate::simd::{EXP_FLUSH_BELOW, F64x4, exp_non_positive, exp_non_positive_lanes};

/// Samples processed together by the fixed-dimension kernels: lane arrays of this width
/// are what the compiler turns into SIMD registers.
const LANES: usize = 4;

/// `offset - |P (x_i - mean)|^2 / 2` for every sample `i` into `out`, for a dimension known
/// at compile time: one pass over the samples, `LANES` at a time, with the matrix in
/// registers.
// Index loops over the lanes and the triangle keep the arithmetic in the straight-line form
// the vectoriser recognises.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn log_probs_fixed<const D: usize>(
    columns: &[f64],
    precision: &[f64],
    mean: &[f64],
    offset: f64,
    out: &mut [f64],
) {
    let n = out.len();
    let p: [[f64; D]; D] = std::array::from_fn(|r| std::array::from_fn(|j| precision[r * D + j]));
    let m: [f64; D] = std::array::from_fn(|j| mean[j]);
    let whole = n - n % LANES;
    let mut x = [[0.0; LANES]; D];
    for base in (0..whole).step_by(LANES) {
        for (j, lanes) in x.iter_mut().enumerate() {
            let col = &columns[j * n + base..j * n + base + LANES];
            for (v, c) in lanes.iter_mut().zip(col) {
                *v = c - m[j];
            }
        }
        // Each sum starts from its first term rather than from `0.0 +` it: the same value
        // but for the sign of a zero, which squaring removes (`w`), or none at all (`quad`,
        // a sum of squares, `>= +0`).
        let mut quad = [0.0; LANES];
        for r in 0..D {
            let mut w = [0.0; LANES];
            for l in 0..LANES {
                w[l] = p[r][0] * x[0][l];
            }
            for j in 1..=r {
                for l in 0..LANES {
                    w[l] += p[r][j] * x[j][l];
                }
            }
            for l in 0..LANES {
                quad[l] = if r == 0 {
                    w[l] * w[l]
                } else {
                    quad[l] + w[l] * w[l]
                };
            }
        }
        for (o, q) in out[base..base + LANES].iter_mut().zip(quad) {
            *o = offset - 0.5 * q;
        }
    }
    for (i, o) in out.iter_mut().enumerate().skip(whole) {
        let xi: [f64; D] = std::array::from_fn(|j| columns[j * n + i] - m[j]);
        let mut quad = 0.0;
        for r in 0..D {
            let w: f64 = (0..=r).map(|j| p[r][j] * xi[j]).sum();
            quad += w * w;
        }
        *o = offset - 0.5 * quad;
    }
}

/// Weighted mean and covariance (lower triangle mirrored, before regularisation) of the
/// samples with weights `resp`, for a dimension known at compile time: two passes, `LANES`
/// samples at a time. The first pass also sums the weights, bit for bit as [`sum`] does
/// (the same partial sums; the blocks it skips add `+0`); `inverse_mass` maps that total to
/// `1 / mass`, or to `None` to stop there (a collapsed component: nothing is written).
/// Returns the total, or `None` when stopped.
///
/// Every sum has `LANES` interleaved partial sums (sample `i` goes to partial sum `i % LANES`),
/// combined as `(s0 + s1) + (s2 + s3)`, then the leftover samples' sum: a fixed order,
/// whatever SIMD width the lanes are mapped to. The covariance's partial sums are kept for
/// the lower triangle only, packed. The lanes are explicit [`F64x4`] registers (`V`:
/// AVX2, or plain arrays), not lane arrays left to the vectoriser, which laid the first
/// pass's sums out across coordinates in 128-bit halves and shuffled every block into
/// that layout. Products and sums are separate roundings in both builds (no `mul_add`), so
/// they agree bit for bit.
// Index loops over the coordinates and the triangle.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn moments_fixed<V: F64x4, const D: usize>(
    columns: &[f64],
    resp: &[f64],
    inverse_mass: impl FnOnce(f64) -> Option<f64>,
    mean_out: &mut [f64],
    cov_out: &mut [f64],
) -> Option<f64> {
    let n = resp.len();
    let whole = n - n % LANES;
    let mut sums = [V::splat(0.0); D];
    let mut mass = V::splat(0.0);
    for base in (0..whole).step_by(LANES) {
        if all_zero(&resp[base..base + LANES]) {
            continue;
        }
        let r = block::<V>(resp, base);
        mass = mass.add(r);
        for j in 0..D {
            sums[j] = sums[j].add(r.mul(block::<V>(&columns[j * n..], base)));
        }
    }
    let mass_tail: f64 = resp[whole..].iter().sum();
    let partial = mass.to_array();
    let total = (partial[0] + partial[1]) + (partial[2] + partial[3]) + mass_tail;
    let inv_mass = inverse_mass(total)?;
    let mut m = [0.0; D];
    for j in 0..D {
        let tail: f64 = (whole..n).map(|i| resp[i] * columns[j * n + i]).sum();
        let s = sums[j].to_array();
        m[j] = ((s[0] + s[1]) + (s[2] + s[3]) + tail) * inv_mass;
    }
    // Packed lower triangle, row by row: entry (a, b), b <= a, at a (a + 1) / 2 + b.
    let mut cross = [V::splat(0.0); MAX_TRIANGLE];
    for base in (0..whole).step_by(LANES) {
        if all_zero(&resp[base..base + LANES]) {
            continue;
        }
        let r = block::<V>(resp, base);
        let mut x = [V::splat(0.0); D];
        for j in 0..D {
            x[j] = block::<V>(&columns[j * n..], base).sub(V::splat(m[j]));
        }
        for a in 0..D {
            let weighted = r.mul(x[a]);
            for b in 0..=a {
                let t = a * (a + 1) / 2 + b;
                cross[t] = cross[t].add(weighted.mul(x[b]));
            }
        }
    }
    for a in 0..D {
        for b in 0..=a {
            let tail: f64 = (whole..n)
                .map(|i| resp[i] * (columns[a * n + i] - m[a]) * (columns[b * n + i] - m[b]))
                .sum();
            let s = cross[a * (a + 1) / 2 + b].to_array();
            let v = ((s[0] + s[1]) + (s[2] + s[3]) + tail) * inv_mass;
            cov_out[a * D + b] = v;
            cov_out[b * D + a] = v;
        }
    }
    mean_out.copy_from_slice(&m);
    Some(total)
}

/// Whether every weight of a block is exactly 0, so that the block adds nothing to the
/// weighted sums: each of its terms is a product with a zero weight, `+0` or `-0` (the
/// data are finite), and adding either leaves a sum that started at `+0` bit for bit as it
/// was (such a sum is never `-0`). Far from a component, whole blocks of samples have
/// weight 0 exactly (the E-step's `exp` flushes below `e^-708`): about 30% of the blocks
/// of the BIC sweep's M-steps on the benchmark's synthetic motion.
#[inline(always)]
fn all_zero(weights: &[f64]) -> bool {
    weights.iter().fold(true, |all, w| all & (*w == 0.0))
}

/// Entries of the packed lower triangle of the largest fixed-dimension kernel (`d = 6`).
const MAX_TRIANGLE: usize = 21;

/// Samples `base..base + LANES` of `values` in lanes.
#[inline(always)]
fn block<V: F64x4>(values: &[f64], base: usize) -> V {
    let lanes: &[f64; LANES] = values[base..base + LANES]
        .try_into()
        .expect("a block of LANES values");
    V::load(lanes)
}

/// [`log_probs_fixed`] for any dimension, from centred columns: one elementwise pass per
/// entry of the triangular factor.
#[inline(always)]
pub(super) fn log_probs_any(
    centred: &[f64],
    precision: &[f64],
    d: usize,
    offset: f64,
    quad: &mut [f64],
    whitened: &mut [f64],
    out: &mut [f64],
) {
    let n = out.len();
    let quad = &mut quad[..n];
    let whitened = &mut whitened[..n];
    quad.fill(0.0);
    for row in 0..d {
        whitened.fill(0.0);
        for (j, &p) in precision[row * d..row * d + row + 1].iter().enumerate() {
            for (w, x) in whitened.iter_mut().zip(&centred[j * n..(j + 1) * n]) {
                *w += p * x;
            }
        }
        for (q, w) in quad.iter_mut().zip(whitened.iter()) {
            *q += w * w;
        }
    }
    for (o, q) in out.iter_mut().zip(quad.iter()) {
        *o = offset - 0.5 * q;
    }
}

/// [`moments_fixed`] for any dimension: one vectorised dot product per entry.
#[inline(always)]
pub(super) fn moments_any(
    columns: &[f64],
    resp: &[f64],
    inv_mass: f64,
    mean: &mut [f64],
    cov: &mut [f64],
    centred: &mut [f64],
    weighted: &mut [f64],
) {
    let n = resp.len();
    let d = mean.len();
    for (j, m) in mean.iter_mut().enumerate() {
        *m = dot(resp, &columns[j * n..(j + 1) * n]) * inv_mass;
    }
    center_columns(columns, mean, n, centred);
    let weighted = &mut weighted[..n];
    for i in 0..d {
        for ((w, r), x) in weighted
            .iter_mut()
            .zip(resp)
            .zip(&centred[i * n..(i + 1) * n])
        {
            *w = r * x;
        }
        for j in 0..=i {
            let v = dot(weighted, &centred[j * n..(j + 1) * n]) * inv_mass;
            cov[i * d + j] = v;
            cov[j * d + i] = v;
        }
    }
}

/// `columns - mean` per coordinate (`d x n`) into `out`.
#[inline(always)]
pub(super) fn center_columns(columns: &[f64], mean: &[f64], n: usize, out: &mut [f64]) {
    for (j, &m) in mean.iter().enumerate() {
        for (o, x) in out[j * n..(j + 1) * n]
            .iter_mut()
            .zip(&columns[j * n..(j + 1) * n])
        {
            *o = x - m;
        }
    }
}

/// Sum with four interleaved accumulators: a fixed order the compiler can vectorise.
#[inline(always)]
pub(super) fn sum(a: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let chunks = a.chunks_exact(4);
    let tail: f64 = chunks.remainder().iter().sum();
    for chunk in chunks {
        for (s, v) in acc.iter_mut().zip(chunk) {
            *s += v;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Dot product with four interleaved accumulators (see [`sum`]).
#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for ((s, p), q) in acc.iter_mut().zip(x).zip(y) {
            *s += p * q;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Samples per step of [`exp_shift_accumulate`]: four 4-wide registers with AVX2, whose
/// four independent polynomial chains the CPU interleaves (one chain alone is bound by the
/// latency of its 22 dependent operations).
const EXP_BLOCK: usize = 16;

/// `values[i] = exp(values[i] - shift[i])` and `sums[i] += values[i]`, for arguments `<= 0`
/// (see [`exp_non_positive`]), `EXP_BLOCK` samples at a time.
#[inline(always)]
pub(super) fn exp_shift_accumulate(values: &mut [f64], shift: &[f64], sums: &mut [f64]) {
    let n = values.len();
    let (shift, sums) = (&shift[..n], &mut sums[..n]);
    let whole = n - n % EXP_BLOCK;
    for base in (0..whole).step_by(EXP_BLOCK) {
        let v = &mut values[base..base + EXP_BLOCK];
        let m = &shift[base..base + EXP_BLOCK];
        // A plain loop, not `array::from_fn`: that may stay an out-of-line call, compiled
        // for the baseline target only.
        let mut x = [0.0; EXP_BLOCK];
        for ((x, v), m) in x.iter_mut().zip(v.iter()).zip(m) {
            *x = v - m;
        }
        // Far from a component, whole blocks flush to 0 (and add 0 to the sums): exactly
        // what the `exp` would give, without it.
        if x.iter().fold(true, |all, x| all & (*x < EXP_FLUSH_BELOW)) {
            v.fill(0.0);
            continue;
        }
        let e = exp_non_positive_lanes::<EXP_BLOCK>(x);
        v.copy_from_slice(&e);
        for (s, e) in sums[base..base + EXP_BLOCK].iter_mut().zip(e) {
            *s += e;
        }
    }
    for ((v, m), s) in values[whole..]
        .iter_mut()
        .zip(&shift[whole..])
        .zip(&mut sums[whole..])
    {
        let e = exp_non_positive(*v - m);
        *v = e;
        *s += e;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reductions_match_naive_sums() {
        for len in [0, 1, 3, 4, 5, 8, 13] {
            let a: Vec<f64> = (0..len).map(|i| 0.5 + i as f64).collect();
            let b: Vec<f64> = (0..len).map(|i| 2.0 - i as f64 * 0.25).collect();
            let naive_sum: f64 = a.iter().sum();
            let naive_dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((sum(&a) - naive_sum).abs() <= 1e-12 * naive_sum.abs().max(1.0));
            assert!((dot(&a, &b) - naive_dot).abs() <= 1e-12 * naive_dot.abs().max(1.0));
        }
    }

    /// Dispatches `moments_fixed` over the dimensions it is built for.
    fn moments_fixed_any_d<V: F64x4>(
        columns: &[f64],
        resp: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Option<f64> {
        let half = |_| Some(0.5);
        match mean.len() {
            1 => moments_fixed::<V, 1>(columns, resp, half, mean, cov),
            2 => moments_fixed::<V, 2>(columns, resp, half, mean, cov),
            3 => moments_fixed::<V, 3>(columns, resp, half, mean, cov),
            4 => moments_fixed::<V, 4>(columns, resp, half, mean, cov),
            5 => moments_fixed::<V, 5>(columns, resp, half, mean, cov),
            _ => moments_fixed::<V, 6>(columns, resp, half, mean, cov),
        }
    }

    /// The fixed-dimension M-step kernel, which skips blocks of zero weights, against the
    /// general one, which skips nothing, with the same sums in the same order: equal bit
    /// for bit, with whole blocks, single samples and the tail at weight 0, and samples of
    /// both signs (so that the skipped products would have been `+0` and `-0`).
    #[test]
    fn skipping_zero_weight_blocks_changes_no_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for trial in 0..400 {
            let d = 1 + trial % 6;
            let n = rng.random_range(1..40);
            let columns: Vec<f64> = (0..d * n).map(|_| rng.random_range(-1e3..1e3)).collect();
            let mut resp: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..1.0)).collect();
            for block in resp.chunks_mut(LANES) {
                match rng.random_range(0..3) {
                    0 => block.fill(0.0),
                    1 => block[0] = 0.0,
                    _ => {}
                }
            }
            let (mut mean, mut cov) = (vec![0.0; d], vec![0.0; d * d]);
            let total =
                moments_fixed_any_d::<crate::simd::Portable4>(&columns, &resp, &mut mean, &mut cov);
            assert_eq!(
                total.map(f64::to_bits),
                Some(sum(&resp).to_bits()),
                "total weight"
            );
            let (mut mean_any, mut cov_any) = (vec![0.0; d], vec![0.0; d * d]);
            let (mut centred, mut weighted) = (vec![0.0; d * n], vec![0.0; n]);
            moments_any(
                &columns,
                &resp,
                0.5,
                &mut mean_any,
                &mut cov_any,
                &mut centred,
                &mut weighted,
            );
            let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&mean), bits(&mean_any), "mean, d = {d}, n = {n}");
            assert_eq!(bits(&cov), bits(&cov_any), "covariance, d = {d}, n = {n}");
        }
    }

    /// A block of the softmax whose arguments all lie below the flush point is written as
    /// zeros without its `exp`: what the `exp` gives there, bit for bit.
    #[test]
    fn skipping_flushed_exp_blocks_changes_no_bit() {
        let n = 2 * EXP_BLOCK + 3;
        let shift: Vec<f64> = (0..n).map(|i| i as f64 * 0.5).collect();
        for far in [-1e300, -800.0, -708.5, -707.0, -30.0] {
            let values: Vec<f64> = (0..n).map(|i| far - (i % 5) as f64).collect();
            let (mut skipped, mut sums) = (values.clone(), vec![0.25; n]);
            exp_shift_accumulate(&mut skipped, &shift, &mut sums);
            for i in 0..n {
                let e = exp_non_positive(values[i] - shift[i]);
                assert_eq!(skipped[i].to_bits(), e.to_bits(), "value {i} at {far}");
                assert_eq!(sums[i].to_bits(), (0.25 + e).to_bits(), "sum {i} at {far}");
            }
        }
    }
}
