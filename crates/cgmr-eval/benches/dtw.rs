//! DTW of 2-D curves: the distance alone (rolling rows), with the path (2-bit
//! back-pointers) and the area after DTW, at 1000 x 1000 points, at 10^4 x 10^3 (a 2 ms
//! rollout against a demonstration sampled 10 times more slowly) and for a rollout that
//! stalls away from the target (what the suffix bounds prune).

use std::hint::black_box;

use cgmr_eval::{Path, dtw_area, dtw_distance, dtw_path};
use criterion::{Criterion, criterion_group, criterion_main};

/// `n` points of a planar spiral arm, scaled like a LASA motion (mm), with a phase offset
/// so that the two curves differ.
fn curve(n: usize, phase: f64) -> Vec<f64> {
    (0..n)
        .flat_map(|k| {
            let t = k as f64 / (n - 1) as f64;
            let radius = 150.0 * (1.0 - t);
            let angle = 4.0 * t + phase;
            [radius * angle.cos(), radius * angle.sin()]
        })
        .collect()
}

fn bench_dtw(c: &mut Criterion) {
    let (first, second) = (curve(1000, 0.0), curve(1000, 0.3));
    let a = Path::new(2, &first).unwrap();
    let b = Path::new(2, &second).unwrap();
    let mut group = c.benchmark_group("dtw_1000x1000_2d");
    group.bench_function("distance", |bench| {
        bench.iter(|| dtw_distance(black_box(a), black_box(b)))
    });
    group.bench_function("path", |bench| {
        bench.iter(|| dtw_path(black_box(a), black_box(b)))
    });
    group.bench_function("area", |bench| {
        bench.iter(|| dtw_area(black_box(a), black_box(b)))
    });
    group.finish();

    let (rollout, demo) = (curve(10_000, 0.0), curve(1_000, 0.3));
    let a = Path::new(2, &rollout).unwrap();
    let b = Path::new(2, &demo).unwrap();
    let mut group = c.benchmark_group("dtw_10000x1000_2d");
    group.sample_size(20);
    group.bench_function("distance", |bench| {
        bench.iter(|| dtw_distance(black_box(a), black_box(b)))
    });
    group.bench_function("path", |bench| {
        bench.iter(|| dtw_path(black_box(a), black_box(b)))
    });
    group.finish();
}

/// A 6000-point rollout that follows the spiral for 60% of its way, then creeps 1 um per
/// step for 4500 steps (a spurious attractor): the shape of a time-capped GMR reproduction.
fn stalled_rollout() -> Vec<f64> {
    let mut points = Vec::with_capacity(2 * 6000);
    for k in 0..1500 {
        let t = 0.6 * k as f64 / 1499.0;
        let (radius, angle) = (150.0 * (1.0 - t) + 5.0, 4.0 * t + 0.1);
        points.extend_from_slice(&[radius * angle.cos(), radius * angle.sin()]);
    }
    let (x, y) = (points[2 * 1499], points[2 * 1499 + 1]);
    for k in 1..=4500 {
        points.extend_from_slice(&[x + 1e-3 * k as f64, y]);
    }
    points
}

fn bench_stalled(c: &mut Criterion) {
    let (demo, rollout) = (curve(1000, 0.0), stalled_rollout());
    let a = Path::new(2, &demo).unwrap();
    let b = Path::new(2, &rollout).unwrap();
    let mut group = c.benchmark_group("dtw_stalled_1000x6000_2d");
    group.sample_size(20);
    group.bench_function("path", |bench| {
        bench.iter(|| dtw_path(black_box(a), black_box(b)))
    });
    group.bench_function("distance", |bench| {
        bench.iter(|| dtw_distance(black_box(a), black_box(b)))
    });
    group.finish();
}

criterion_group!(benches, bench_dtw, bench_stalled);
criterion_main!(benches);
