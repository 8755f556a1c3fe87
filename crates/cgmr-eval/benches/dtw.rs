//! DTW of two 1000-point 2-D curves: the distance alone (rolling rows) and with the path.

use std::hint::black_box;

use cgmr_eval::{Path, dtw_area, dtw_distance, dtw_path};
use criterion::{Criterion, criterion_group, criterion_main};

/// A 1000-point planar spiral arm, scaled like a LASA motion (mm), with a phase offset so
/// that the two curves differ.
fn curve(phase: f64) -> Vec<f64> {
    (0..1000)
        .flat_map(|k| {
            let t = k as f64 / 999.0;
            let radius = 150.0 * (1.0 - t);
            let angle = 4.0 * t + phase;
            [radius * angle.cos(), radius * angle.sin()]
        })
        .collect()
}

fn bench_dtw(c: &mut Criterion) {
    let (first, second) = (curve(0.0), curve(0.3));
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
}

criterion_group!(benches, bench_dtw);
criterion_main!(benches);
