//! The hot path for 2-D and 3-D inputs: components `LANES` at a time in
//! structure-of-arrays blocks, so that every step (the quadratic forms, the running maximum,
//! the `exp` of the log-sum-exp and the weighted sum of the affine maps) is an elementwise
//! map over the lanes of [`F64x4`] (AVX2 registers, or plain arrays). One kernel, generic
//! over the input dimension `M`.
//!
//! It computes what the scalar path computes, in the same order per component; only the
//! `exp` (the vectorised one of [`crate::simd`], relative error below `1e-15`) and the
//! order of the final sums differ, so the two agree to rounding (`tests.rs` checks it on
//! random mixtures, near and far from the data).

// Index loops over the lanes and coordinates, not `array::from_fn` or `map`: their closures
// may stay out-of-line calls compiled for the baseline target, outside the AVX2 functions
// (which made the 3-D kernel slower than the scalar path).
#![allow(clippy::needless_range_loop)]

use crate::mixture::NEGLIGIBLE_LOG_RATIO;
#[cfg(target_arch = "x86_64")]
use crate::simd::Avx2x4;
use crate::simd::{F64x4, exp_within_cut};

/// Components per block; 4 lanes fill one AVX2 register (two SSE2 ones).
pub(super) const LANES: usize = 4;

/// `LANES` components of a GMR with an `M`-dimensional input, lane `l` holding component
/// `LANES b + l`. Lanes past the last component have log-weight `-inf` and zero elsewhere:
/// they get responsibility 0 and contribute nothing.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Block<const M: usize> {
    /// `m_x`, per coordinate.
    mean: [[f64; LANES]; M],
    /// Inverse Cholesky factor of `Sigma_xx`, row by row (the lower triangle is used).
    precision: [[[f64; LANES]; M]; M],
    /// `-(M ln(2 pi) + ln det Sigma_xx) / 2`.
    log_normaliser: [f64; LANES],
    /// `ln pi`.
    log_weight: [f64; LANES],
    /// `A` row by row when the output has the input's dimension, else zero (unused).
    slope: [[[f64; LANES]; M]; M],
    /// `b` when the output has the input's dimension, else zero (unused).
    offset: [[f64; LANES]; M],
}

/// The blocks of a GMR with an `M`-dimensional input.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Lanes<const M: usize> {
    blocks: Vec<Block<M>>,
}

/// The lane kernels' copy of a GMR, for the input dimensions they are built for.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum LaneModel {
    /// `m = 2`.
    Two(Lanes<2>),
    /// `m = 3`.
    Three(Lanes<3>),
}

/// `$body` with `$lanes` bound to the [`Lanes`] of a [`LaneModel`], whatever its dimension:
/// one expression for every variant, each compiled for its own `M`.
macro_rules! with_lanes {
    ($model:expr, $lanes:ident => $body:expr) => {
        match $model {
            lanes::LaneModel::Two($lanes) => $body,
            lanes::LaneModel::Three($lanes) => $body,
        }
    };
}
pub(super) use with_lanes;

impl<const M: usize> Block<M> {
    /// `ln N(x | m_x, Sigma_xx)`: the scalar path's operations, in its order, none fused.
    /// `get` reads a parameter into lanes: `V::load` for the block's four components (one
    /// point), a splat of one lane for one component (four points in the lanes). One formula
    /// for both is what makes a batch equal the one-point path bit for bit.
    #[inline(always)]
    fn log_density<V: F64x4>(&self, x: [V; M], get: impl Fn(&[f64; LANES]) -> V) -> V {
        let mut d = [V::splat(0.0); M];
        for j in 0..M {
            d[j] = x[j].sub(get(&self.mean[j]));
        }
        // Each sum starts from its first term, as the scalar path's `0.0 +` it does but for
        // the sign of a zero, which the squares remove.
        let mut quad = V::splat(0.0);
        for i in 0..M {
            let row = &self.precision[i];
            let mut z = get(&row[0]).mul(d[0]);
            for j in 1..=i {
                z = z.add(get(&row[j]).mul(d[j]));
            }
            quad = if i == 0 { z.mul(z) } else { quad.add(z.mul(z)) };
        }
        get(&self.log_normaliser).sub(V::splat(0.5).mul(quad))
    }

    /// `A x + b` (`o = M`), parameters read by `get` as in [`Block::log_density`].
    #[inline(always)]
    fn affine<V: F64x4>(&self, x: [V; M], get: impl Fn(&[f64; LANES]) -> V) -> [V; M] {
        let mut y = [V::splat(0.0); M];
        for r in 0..M {
            let row = &self.slope[r];
            let mut ax = get(&row[0]).mul(x[0]);
            for j in 1..M {
                ax = ax.add(get(&row[j]).mul(x[j]));
            }
            y[r] = ax.add(get(&self.offset[r]));
        }
        y
    }

    const EMPTY: Block<M> = Block {
        mean: [[0.0; LANES]; M],
        precision: [[[0.0; LANES]; M]; M],
        log_normaliser: [0.0; LANES],
        log_weight: [f64::NEG_INFINITY; LANES],
        slope: [[[0.0; LANES]; M]; M],
        offset: [[0.0; LANES]; M],
    };
}

/// Number of lanes the per-point buffers need for `k_count` components (a whole number of
/// blocks).
pub(super) fn padded(k_count: usize) -> usize {
    k_count.div_ceil(LANES) * LANES
}

/// The blocks of a GMR with an `M`-dimensional input from its flat arrays (input means,
/// inverse Cholesky factors, log-normalisers, log-weights); `affine` is `(slopes, offsets)`
/// when `o = M`.
pub(super) fn pack<const M: usize>(
    (input_means, input_precision_cholesky, input_log_normalisers, log_weights): (
        &[f64],
        &[f64],
        &[f64],
        &[f64],
    ),
    affine: Option<(&[f64], &[f64])>,
) -> Lanes<M> {
    let k_count = log_weights.len();
    let mut blocks = vec![Block::<M>::EMPTY; padded(k_count) / LANES];
    for k in 0..k_count {
        let (block, l) = (&mut blocks[k / LANES], k % LANES);
        let p = &input_precision_cholesky[M * M * k..M * M * (k + 1)];
        for i in 0..M {
            block.mean[i][l] = input_means[M * k + i];
            for j in 0..=i {
                block.precision[i][j][l] = p[M * i + j];
            }
        }
        block.log_normaliser[l] = input_log_normalisers[k];
        block.log_weight[l] = log_weights[k];
        if let Some((slopes, offsets)) = affine {
            for r in 0..M {
                for j in 0..M {
                    block.slope[r][j][l] = slopes[M * M * k + M * r + j];
                }
                block.offset[r][l] = offsets[M * k + r];
            }
        }
    }
    Lanes { blocks }
}

/// The responsibilities at `x` into `responsibilities` and the unweighted log-densities
/// into `log_densities` (both `padded(K)` long), and with `PREDICT` the regression
/// `sum_k h^k (A^k x + b^k)` (`o = M`), summed lane by lane. `None` when the log-sum-exp is
/// degenerate (no finite log-term, or a non-finite sum: only for points whose distances
/// overflow), where the caller falls back to the priors as the scalar path does.
#[inline(always)]
pub(super) fn evaluate<V: F64x4, const M: usize, const PREDICT: bool>(
    lanes: &Lanes<M>,
    x: [f64; M],
    log_densities: &mut [f64],
    responsibilities: &mut [f64],
) -> Option<[f64; M]> {
    let blocks = &lanes.blocks[..];
    let width = blocks.len() * LANES;
    let (log_densities, _) = log_densities[..width].as_chunks_mut::<LANES>();
    let (weighted, _) = responsibilities[..width].as_chunks_mut::<LANES>();
    let mut lanes_x = [V::splat(0.0); M];
    for j in 0..M {
        lanes_x[j] = V::splat(x[j]);
    }
    let x = lanes_x;
    let mut max = V::splat(f64::NEG_INFINITY);
    for ((c, log_density), weighted) in blocks.iter().zip(log_densities).zip(weighted.iter_mut()) {
        let value = c.log_density(x, V::load);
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
    let mut y = [V::splat(0.0); M];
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
            let f = c.affine(x, V::load);
            for (y, f) in y.iter_mut().zip(f) {
                *y = e.mul_add(f, *y);
            }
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
    let mut prediction = [0.0; M];
    for r in 0..M {
        prediction[r] = lane_sum(y[r].to_array()) * inv;
    }
    Some(prediction)
}

/// [`evaluate`] compiled with AVX2 and FMA (chosen at run time, see [`crate::simd::Isa`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn evaluate_avx2<const M: usize, const PREDICT: bool>(
    lanes: &Lanes<M>,
    x: [f64; M],
    log_densities: &mut [f64],
    responsibilities: &mut [f64],
) -> Option<[f64; M]> {
    evaluate::<Avx2x4, M, PREDICT>(lanes, x, log_densities, responsibilities)
}

/// The regression at four points at once, lane `p` holding point `p` (`o = M`): the
/// operations of [`evaluate`] with the components in turn and the points across the lanes.
/// A component below the cut at all four points is skipped (its `exp` would be exactly 0 in
/// every lane); one that matters at any of them is computed in all four lanes, adding an
/// exact 0 where the one-point path skips its block. `terms` holds one row of log-terms per
/// component (`K` rows). `None` if the log-sum-exp of any of the four points is degenerate
/// (the caller then predicts them one by one).
#[inline(always)]
fn predict4<V: F64x4, const M: usize>(
    lanes: &Lanes<M>,
    x: [V; M],
    terms: &mut [[f64; LANES]],
) -> Option<[[f64; LANES]; M]> {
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
    let mut y = [[V::splat(0.0); LANES]; M];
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
            let f = c.affine(x, splat(l));
            for (y, f) in y.iter_mut().zip(f) {
                y[l] = e.mul_add(f, y[l]);
            }
        }
    }
    let across = |v: [V; LANES]| -> [f64; LANES] {
        let v = [
            v[0].to_array(),
            v[1].to_array(),
            v[2].to_array(),
            v[3].to_array(),
        ];
        let mut out = [0.0; LANES];
        for p in 0..LANES {
            out[p] = (v[0][p] + v[1][p]) + (v[2][p] + v[3][p]);
        }
        out
    };
    let total = across(sum);
    if total.iter().any(|s| !s.is_finite() || *s <= 0.0) {
        return None;
    }
    let mut prediction = [[0.0; LANES]; M];
    for r in 0..M {
        let y = across(y[r]);
        for p in 0..LANES {
            prediction[r][p] = y[p] * (1.0 / total[p]);
        }
    }
    Some(prediction)
}

/// A batch prediction's arguments: `inputs` (`n x M`) into `outputs` (`n x M`), with
/// `terms` one row of log-terms per component (`K` rows).
pub(super) struct Batch<'a, const M: usize> {
    pub(super) lanes: &'a Lanes<M>,
    pub(super) inputs: &'a [f64],
    pub(super) outputs: &'a mut [f64],
    pub(super) terms: Vec<[f64; LANES]>,
}

/// Predicts a [`Batch`] four points at a time by [`predict4`]; returns how many leading
/// points it did (a multiple of four), and leaves the tail to the caller; a four-point group
/// `predict4` declines goes to `fallback(points, outputs)`.
#[inline(always)]
pub(super) fn predict_many<V: F64x4, const M: usize>(
    batch: &mut Batch<'_, M>,
    mut fallback: impl FnMut(&[f64], &mut [f64]),
) -> usize {
    let groups = batch.inputs.len() / (M * LANES);
    for g in 0..groups {
        let points = &batch.inputs[g * M * LANES..(g + 1) * M * LANES];
        let out = &mut batch.outputs[g * M * LANES..(g + 1) * M * LANES];
        let mut x = [V::splat(0.0); M];
        for j in 0..M {
            let mut coordinate = [0.0; LANES];
            for l in 0..LANES {
                coordinate[l] = points[M * l + j];
            }
            x[j] = V::load(&coordinate);
        }
        match predict4(batch.lanes, x, &mut batch.terms) {
            Some(y) => {
                for (j, y) in y.iter().enumerate() {
                    for (l, v) in y.iter().enumerate() {
                        out[M * l + j] = *v;
                    }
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
pub(super) fn predict_many_avx2<const M: usize>(
    batch: &mut Batch<'_, M>,
    fallback: impl FnMut(&[f64], &mut [f64]),
) -> usize {
    predict_many::<Avx2x4, M>(batch, fallback)
}

/// `sum_k weights_k (A^k x + b^k)` for given weights, one per component (`o = M`), into
/// `out` (`x` and `out` of length `M`).
#[inline]
pub(super) fn combine<const M: usize>(
    lanes: &Lanes<M>,
    x: &[f64],
    weights: &[f64],
    out: &mut [f64],
) {
    let mut y = [0.0; M];
    for (k, &h) in weights.iter().enumerate() {
        let (c, l) = (&lanes.blocks[k / LANES], k % LANES);
        for (r, y) in y.iter_mut().enumerate() {
            let row = &c.slope[r];
            let mut ax = row[0][l] * x[0];
            for j in 1..M {
                ax += row[j][l] * x[j];
            }
            *y += h * (ax + c.offset[r][l]);
        }
    }
    out.copy_from_slice(&y);
}

#[inline(always)]
fn lane_sum(v: [f64; LANES]) -> f64 {
    (v[0] + v[1]) + (v[2] + v[3])
}
