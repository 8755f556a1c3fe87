//! Speed of the BIC sweep that model selection runs on a LASA-sized motion (one thread and
//! two), of one GMR prediction (the velocity field at one point, vectorised and by the
//! scalar reference path) and of a batch prediction (random points, and a plotting grid).
//!
//! Goals and measured figures: docs/performance.md.

use std::hint::black_box;

use cgmr_gmm::{
    Criterion as Score, EmConfig, GaussianMixture, Gmr, SelectionConfig, select_components,
};
use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// 3 noisy demonstrations of 100 samples along a smooth 2-D curve ending at the origin,
/// rows `[x1, x2, v1, v2]` in LASA's units (mm, mm/s): shaped like one motion of the
/// peer comparison (3 demos, every 10th sample).
fn lasa_like_motion() -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let duration = 4.0;
    let mut rows = Vec::with_capacity(300 * 4);
    for _ in 0..3 {
        let (ox, oy) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        for i in 0..100 {
            let s = i as f64 / 99.0;
            // p(s) = (1 - s) * (c(s) + offset): a bent curve converging to the origin.
            let cx = -30.0 + 8.0 * (4.0 * s).sin() + ox;
            let cy = 20.0 + 6.0 * (5.0 * s).cos() + oy;
            let dcx = 32.0 * (4.0 * s).cos();
            let dcy = -30.0 * (5.0 * s).sin();
            let x = (1.0 - s) * cx;
            let y = (1.0 - s) * cy;
            let vx = ((1.0 - s) * dcx - cx) / duration;
            let vy = ((1.0 - s) * dcy - cy) / duration;
            let noise = |rng: &mut ChaCha8Rng| rng.random_range(-0.2..0.2);
            rows.extend_from_slice(&[
                x + noise(&mut rng),
                y + noise(&mut rng),
                vx + noise(&mut rng),
                vy + noise(&mut rng),
            ]);
        }
    }
    rows
}

/// A random, fixed-seed mixture in `d` dimensions with `k` components.
fn random_mixture(k: usize, d: usize) -> GaussianMixture {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut weights: Vec<f64> = (0..k).map(|_| rng.random_range(0.5..1.5)).collect();
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
    let means = (0..k * d).map(|_| rng.random_range(-30.0..30.0)).collect();
    let mut covariances = Vec::with_capacity(k * d * d);
    for _ in 0..k {
        // A A^T + I is symmetric positive definite.
        let a: Vec<f64> = (0..d * d).map(|_| rng.random_range(-3.0..3.0)).collect();
        for i in 0..d {
            for j in 0..d {
                let s: f64 = (0..d).map(|p| a[i * d + p] * a[j * d + p]).sum();
                covariances.push(s + if i == j { 1.0 } else { 0.0 });
            }
        }
    }
    GaussianMixture::new(d, weights, means, covariances).expect("valid random mixture")
}

fn bic_sweep(c: &mut Criterion) {
    let data = lasa_like_motion();
    let template = EmConfig::builder(1)
        .build()
        .expect("default settings are valid");
    c.bench_function("bic_sweep_k1_15_300x4", |b| {
        b.iter(|| {
            select_components(1..=15, &template, 4, black_box(&data), Score::Bic)
                .expect("the synthetic motion fits")
        })
    });
    // The same sweep with the fits spread over rayon's pool (one thread per core).
    let parallel = SelectionConfig::builder()
        .components(1..=15)
        .parallel(true)
        .build()
        .expect("valid selection settings");
    c.bench_function("bic_sweep_k1_15_300x4_parallel", |b| {
        b.iter(|| {
            parallel
                .select(&template, 4, black_box(&data))
                .expect("the synthetic motion fits")
        })
    });
}

/// For a GMR with an `M`-dimensional input and output, fitted to nothing (a random
/// fixed-seed mixture with K = 10): one `Gmr::predict` by the lane path and by the scalar
/// reference path (the ratio of the two is the speed-up, measured in the same run), and a
/// batch of 1e5, all on random points of `[-40, 40]^M` from `seed`. `more` adds benches to
/// the batch group.
fn predictions<const M: usize>(
    c: &mut Criterion,
    seed: u64,
    more: impl FnOnce(&Gmr, &mut BenchmarkGroup<'_, WallTime>),
) {
    let gmr = random_mixture(10, 2 * M)
        .regression(M)
        .expect("input blocks are positive definite");
    let mut scratch = gmr.scratch();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let points: Vec<[f64; M]> = (0..1024)
        .map(|_| std::array::from_fn(|_| rng.random_range(-40.0..40.0)))
        .collect();
    let mut out = [0.0; M];
    let mut i = 0;
    c.bench_function(&format!("gmr_predict_{M}d_k10"), |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            gmr.predict(black_box(&points[i]), &mut out, &mut scratch);
            black_box(out)
        })
    });
    c.bench_function(&format!("gmr_predict_{M}d_k10_scalar_reference"), |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            gmr.predict_reference(black_box(&points[i]), &mut out, &mut scratch);
            black_box(out)
        })
    });
    // Four points at a time across the SIMD lanes.
    let n = 100_000;
    let inputs: Vec<f64> = (0..M * n).map(|_| rng.random_range(-40.0..40.0)).collect();
    let mut outputs = vec![0.0; M * n];
    let mut group = c.benchmark_group(format!("gmr_predict_batch_{M}d_k10"));
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("1e5_points", |b| {
        b.iter(|| {
            gmr.predict_batch(black_box(&inputs), &mut outputs)
                .expect("finite inputs");
            black_box(&outputs);
        })
    });
    more(&gmr, &mut group);
    group.finish();
}

/// Planar motions (LASA's), with a plotting grid besides the random points.
fn gmr_predict(c: &mut Criterion) {
    predictions::<2>(c, 11, |gmr, group| {
        // A 316 x 316 grid over the points' square, row by row, as a plot samples the
        // field: neighbouring points in each group of four.
        let side = 316;
        let step = 80.0 / side as f64;
        let grid: Vec<f64> = (0..side * side)
            .flat_map(|i| [(i % side) as f64, (i / side) as f64].map(|c| -40.0 + step * c))
            .collect();
        let mut outputs = vec![0.0; grid.len()];
        group.throughput(Throughput::Elements((side * side) as u64));
        group.bench_function("grid_316x316", |b| {
            b.iter(|| {
                gmr.predict_batch(black_box(&grid), &mut outputs)
                    .expect("finite inputs");
                black_box(&outputs);
            })
        });
    });
}

/// A 3-D position and velocity (a robot's end effector).
fn gmr_predict_3d(c: &mut Criterion) {
    predictions::<3>(c, 13, |_, _| {});
}

criterion_group!(benches, bic_sweep, gmr_predict, gmr_predict_3d);
criterion_main!(benches);
