//! The 2-D hot path: components `LANES` at a time in structure-of-arrays blocks, so that
//! every step (the quadratic forms, the running maximum, the `exp` of the log-sum-exp and
//! the weighted sum of the affine maps) is an elementwise map over the lanes of
//! [`F64x4`] (AVX2 registers, or plain arrays).
//!
//! It computes what the scalar path computes, in the same order per component; only the
//! `exp` (the vectorised one of [`crate::simd`], relative error below `1e-15`) and the
//! order of the final sums differ, so the two agree to rounding (`tests.rs` checks it on
//! random mixtures, near and far from the data).

use crate::mixture::NEGLIGIBLE_LOG_RATIO;
#[cfg(target_arch = "x86_64")]
use crate::simd::Avx2x4;
use crate::simd::{F64x4, exp_within_cut};

/// Components per block; 4 lanes fill one AVX2 register (two SSE2 ones).
pub(super) const LANES: usize = 4;

/// `LANES` components of a GMR with a 2-D input, lane `l` holding component `LANES b + l`.
/// Lanes past the last component have log-weight `-inf` and zero elsewhere: they get
/// responsibility 0 and contribute nothing.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Block2 {
    /// `m_x`, per coordinate.
    mean: [[f64; LANES]; 2],
    /// Inverse Cholesky factor of `Sigma_xx`: `p00, p10, p11`.
    precision: [[f64; LANES]; 3],
    /// `-(2 ln(2 pi) + ln det Sigma_xx) / 2`.
    log_normaliser: [f64; LANES],
    /// `ln pi`.
    log_weight: [f64; LANES],
    /// `A` row-major when the output is 2-D too, else zero (unused).
    slope: [[f64; LANES]; 4],
    /// `b` when the output is 2-D, else zero (unused).
    offset: [[f64; LANES]; 2],
}

/// The blocks of a GMR with `m = 2`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Lanes2 {
    blocks: Vec<Block2>,
}

impl Block2 {
    /// `ln N(x | m_x, Sigma_xx)`: the scalar path's operations, in its order, none fused.
    /// `get` reads a parameter into lanes: `V::load` for the block's four components (one
    /// point), a splat of one lane for one component (four points in the lanes). One formula
    /// for both is what makes a batch equal the one-point path bit for bit.
    #[inline(always)]
    fn log_density<V: F64x4>(&self, [x0, x1]: [V; 2], get: impl Fn(&[f64; LANES]) -> V) -> V {
        let d0 = x0.sub(get(&self.mean[0]));
        let d1 = x1.sub(get(&self.mean[1]));
        let z0 = get(&self.precision[0]).mul(d0);
        let z1 = get(&self.precision[1])
            .mul(d0)
            .add(get(&self.precision[2]).mul(d1));
        let quad = z0.mul(z0).add(z1.mul(z1));
        get(&self.log_normaliser).sub(V::splat(0.5).mul(quad))
    }

    /// `A x + b` (`o = 2`), parameters read by `get` as in [`Block2::log_density`].
    #[inline(always)]
    fn affine<V: F64x4>(&self, [x0, x1]: [V; 2], get: impl Fn(&[f64; LANES]) -> V) -> [V; 2] {
        let row = |r: usize| {
            get(&self.slope[2 * r])
                .mul(x0)
                .add(get(&self.slope[2 * r + 1]).mul(x1))
                .add(get(&self.offset[r]))
        };
        [row(0), row(1)]
    }

    const EMPTY: Block2 = Block2 {
        mean: [[0.0; LANES]; 2],
        precision: [[0.0; LANES]; 3],
        log_normaliser: [0.0; LANES],
        log_weight: [f64::NEG_INFINITY; LANES],
        slope: [[0.0; LANES]; 4],
        offset: [[0.0; LANES]; 2],
    };
}

/// Number of lanes the per-point buffers need for `k_count` components (a whole number of
/// blocks).
pub(super) fn padded(k_count: usize) -> usize {
    k_count.div_ceil(LANES) * LANES
}

/// The blocks of a GMR with `m = 2` from its flat arrays; `affine` is `(slopes, offsets)`
/// when `o = 2`.
pub(super) fn pack(
    input_means: &[f64],
    input_precision_cholesky: &[f64],
    input_log_normalisers: &[f64],
    log_weights: &[f64],
    affine: Option<(&[f64], &[f64])>,
) -> Lanes2 {
    let k_count = log_weights.len();
    let mut blocks = vec![Block2::EMPTY; padded(k_count) / LANES];
    for k in 0..k_count {
        let (block, l) = (&mut blocks[k / LANES], k % LANES);
        block.mean[0][l] = input_means[2 * k];
        block.mean[1][l] = input_means[2 * k + 1];
        let p = &input_precision_cholesky[4 * k..4 * k + 4];
        block.precision[0][l] = p[0];
        block.precision[1][l] = p[2];
        block.precision[2][l] = p[3];
        block.log_normaliser[l] = input_log_normalisers[k];
        block.log_weight[l] = log_weights[k];
        if let Some((slopes, offsets)) = affine {
            for (r, row) in block.slope.iter_mut().enumerate() {
                row[l] = slopes[4 * k + r];
            }
            block.offset[0][l] = offsets[2 * k];
            block.offset[1][l] = offsets[2 * k + 1];
        }
    }
    Lanes2 { blocks }
}

/// The responsibilities at `x` into `responsibilities` and the unweighted log-densities
/// into `log_densities` (both `padded(K)` long), and with `PREDICT` the regression
/// `sum_k h^k (A^k x + b^k)` (`o = 2`), summed lane by lane. `None` when the log-sum-exp is degenerate (no finite
/// log-term, or a non-finite sum: only for points whose distances overflow), where the
/// caller falls back to the priors as the scalar path does.
#[inline(always)]
pub(super) fn evaluate<V: F64x4, const PREDICT: bool>(
    lanes: &Lanes2,
    x: [f64; 2],
    log_densities: &mut [f64],
    responsibilities: &mut [f64],
) -> Option<[f64; 2]> {
    let blocks = &lanes.blocks[..];
    let width = blocks.len() * LANES;
    let (log_densities, _) = log_densities[..width].as_chunks_mut::<LANES>();
    let (weighted, _) = responsibilities[..width].as_chunks_mut::<LANES>();
    let (x0, x1) = (V::splat(x[0]), V::splat(x[1]));
    let mut max = V::splat(f64::NEG_INFINITY);
    for ((c, log_density), weighted) in blocks.iter().zip(log_densities).zip(weighted.iter_mut()) {
        let value = c.log_density([x0, x1], V::load);
        value.store(log_density);
        let w = V::load(&c.log_weight).add(value);
        w.store(weighted);
        max = w.max_of(max);
    }
    let max = max
        .to_array()
        .into_iter()
        .fold(f64::NEG_INFINITY, |a, b| if b > a { b } else { a });
    if !max.is_finite() {
        return None;
    }
    let shift = V::splat(max);
    let mut sum = V::splat(0.0);
    let (mut y0, mut y1) = (V::splat(0.0), V::splat(0.0));
    for (c, weighted) in blocks.iter().zip(weighted.iter_mut()) {
        let shifted = V::load(weighted).sub(shift);
        // Along a motion, most blocks lie wholly below the cut, and the same ones from one
        // point to the next (the branch predicts well): skip their `exp` and affine maps.
        if shifted.all_below(NEGLIGIBLE_LOG_RATIO) {
            V::splat(0.0).store(weighted);
            continue;
        }
        let e = exp_within_cut(shifted, NEGLIGIBLE_LOG_RATIO);
        e.store(weighted);
        sum = sum.add(e);
        if PREDICT {
            let [f0, f1] = c.affine([x0, x1], V::load);
            y0 = e.mul_add(f0, y0);
            y1 = e.mul_add(f1, y1);
        }
    }
    let total = lane_sum(sum.to_array());
    if !total.is_finite() || total <= 0.0 {
        return None;
    }
    let inv = 1.0 / total;
    for weighted in weighted.iter_mut() {
        V::load(weighted).mul(V::splat(inv)).store(weighted);
    }
    Some([lane_sum(y0.to_array()) * inv, lane_sum(y1.to_array()) * inv])
}

/// [`evaluate`] compiled with AVX2 and FMA (chosen at run time, see [`crate::simd::Isa`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn evaluate_avx2<const PREDICT: bool>(
    lanes: &Lanes2,
    x: [f64; 2],
    log_densities: &mut [f64],
    responsibilities: &mut [f64],
) -> Option<[f64; 2]> {
    evaluate::<Avx2x4, PREDICT>(lanes, x, log_densities, responsibilities)
}

/// The regression at four points at once, lane `p` holding point `p` (`o = 2`): the
/// operations of [`evaluate`] with the components in turn and the points across the lanes.
/// A component below the cut at all four points is skipped (its `exp` would be exactly 0 in
/// every lane); one that matters at any of them is computed in all four lanes, adding an
/// exact 0 where the one-point path skips its block. `terms`
/// holds one row of log-terms per component (`K` rows). `None` if the log-sum-exp of any of
/// the four points is degenerate (the caller then predicts them one by one).
#[inline(always)]
fn predict4<V: F64x4>(
    lanes: &Lanes2,
    x: [V; 2],
    terms: &mut [[f64; LANES]],
) -> Option<[[f64; LANES]; 2]> {
    let component = |k: usize| (&lanes.blocks[k / LANES], k % LANES);
    let splat = |l: usize| move |a: &[f64; LANES]| V::splat(a[l]);
    let mut max = V::splat(f64::NEG_INFINITY);
    for (k, term) in terms.iter_mut().enumerate() {
        let (c, l) = component(k);
        let w = splat(l)(&c.log_weight).add(c.log_density(x, splat(l)));
        w.store(term);
        max = w.max_of(max);
    }
    if max.to_array().iter().any(|m| !m.is_finite()) {
        return None;
    }
    // One accumulator per position of a component in its block (`k mod LANES`), combined
    // as the one-point path combines its lanes: the same sums in the same order, so a
    // batch predicts each point bit for bit as `Gmr::predict` does. The blocks in turn and
    // the four positions unrolled keep the accumulators in registers.
    let mut sum = [V::splat(0.0); LANES];
    let mut y = [[V::splat(0.0); LANES]; 2];
    for (c, terms) in lanes.blocks.iter().zip(terms.chunks(LANES)) {
        for (l, term) in terms.iter().enumerate() {
            let shifted = V::load(term).sub(max);
            // How often this holds depends on how far apart the four points are: for
            // neighbours on a grid or a path, for most components.
            if shifted.all_below(NEGLIGIBLE_LOG_RATIO) {
                continue;
            }
            let e = exp_within_cut(shifted, NEGLIGIBLE_LOG_RATIO);
            sum[l] = sum[l].add(e);
            let [f0, f1] = c.affine(x, splat(l));
            y[0][l] = e.mul_add(f0, y[0][l]);
            y[1][l] = e.mul_add(f1, y[1][l]);
        }
    }
    let across = |v: [V; LANES]| -> [f64; LANES] {
        let v = v.map(V::to_array);
        std::array::from_fn(|p| (v[0][p] + v[1][p]) + (v[2][p] + v[3][p]))
    };
    let (total, y0, y1) = (across(sum), across(y[0]), across(y[1]));
    if total.iter().any(|s| !s.is_finite() || *s <= 0.0) {
        return None;
    }
    Some([
        std::array::from_fn(|p| y0[p] * (1.0 / total[p])),
        std::array::from_fn(|p| y1[p] * (1.0 / total[p])),
    ])
}

/// A batch prediction's arguments: `inputs` (`n x 2`) into `outputs` (`n x 2`), with
/// `terms` one row of log-terms per component (`K` rows).
pub(super) struct Batch<'a> {
    pub(super) lanes: &'a Lanes2,
    pub(super) inputs: &'a [f64],
    pub(super) outputs: &'a mut [f64],
    pub(super) terms: Vec<[f64; LANES]>,
}

/// Predicts a [`Batch`] four points at a time by [`predict4`]; returns how many leading
/// points it did (a multiple of four), and leaves the tail to the caller; a four-point group
/// `predict4` declines goes to `fallback(points, outputs)`.
#[inline(always)]
pub(super) fn predict_many<V: F64x4>(
    batch: &mut Batch<'_>,
    mut fallback: impl FnMut(&[f64], &mut [f64]),
) -> usize {
    let groups = batch.inputs.len() / (2 * LANES);
    for g in 0..groups {
        let points = &batch.inputs[g * 2 * LANES..(g + 1) * 2 * LANES];
        let out = &mut batch.outputs[g * 2 * LANES..(g + 1) * 2 * LANES];
        let coordinate = |j: usize| V::load(&std::array::from_fn(|l| points[2 * l + j]));
        let x = [coordinate(0), coordinate(1)];
        match predict4(batch.lanes, x, &mut batch.terms) {
            Some(y) => {
                for l in 0..LANES {
                    out[2 * l] = y[0][l];
                    out[2 * l + 1] = y[1][l];
                }
            }
            None => fallback(points, out),
        }
    }
    groups * LANES
}

/// [`predict_many`] compiled with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn predict_many_avx2(
    batch: &mut Batch<'_>,
    fallback: impl FnMut(&[f64], &mut [f64]),
) -> usize {
    predict_many::<Avx2x4>(batch, fallback)
}

/// `sum_k weights_k (A^k x + b^k)` for given weights, one per component (`o = 2`).
#[inline]
pub(super) fn combine(lanes: &Lanes2, x: [f64; 2], weights: &[f64]) -> [f64; 2] {
    let (mut y0, mut y1) = (0.0, 0.0);
    for (k, &h) in weights.iter().enumerate() {
        let (c, l) = (&lanes.blocks[k / LANES], k % LANES);
        y0 += h * (c.slope[0][l] * x[0] + c.slope[1][l] * x[1] + c.offset[0][l]);
        y1 += h * (c.slope[2][l] * x[0] + c.slope[3][l] * x[1] + c.offset[1][l]);
    }
    [y0, y1]
}

#[inline(always)]
fn lane_sum(v: [f64; LANES]) -> f64 {
    (v[0] + v[1]) + (v[2] + v[3])
}
