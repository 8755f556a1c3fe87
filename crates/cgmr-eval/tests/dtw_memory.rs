//! Peak heap use of `dtw_path` on 10^4 x 10^3 points, measured with a counting allocator.
//!
//! The only test in this binary, so no other test allocates while it measures.

use cgmr_eval::{Path, dtw_distance, dtw_path};

#[global_allocator]
static GLOBAL: cgmr_testkit::CountingAllocator = cgmr_testkit::CountingAllocator;

/// `n` points of a planar spiral arm of LASA's scale (mm).
fn spiral(n: usize, phase: f64) -> Vec<f64> {
    (0..n)
        .flat_map(|k| {
            let t = k as f64 / (n - 1) as f64;
            let (s, c) = (4.0 * t + phase).sin_cos();
            [150.0 * (1.0 - t) * c, 150.0 * (1.0 - t) * s]
        })
        .collect()
}

#[test]
fn a_path_between_ten_thousand_and_a_thousand_points_stays_small() {
    let (n, m) = (10_000, 1_000);
    let (rollout, demo) = (spiral(n, 0.0), spiral(m, 0.3));
    let (a, b) = (
        Path::new(2, &rollout).unwrap(),
        Path::new(2, &demo).unwrap(),
    );

    let (alignment, peak) = cgmr_testkit::peak_bytes_during(|| dtw_path(a, b).unwrap());

    // 2 bits per cell (2.5 MB) + one row of m f64 + the path (n + m pairs) + the suffix
    // bounds (n + m f64), and while those are computed, a tree of boxes over one curve
    // (about 2 n / 8 nodes of 3 words and 4 coordinates).
    let expected = (n - 1).div_ceil(4) * m + m * 8 + (n + m) * 16 + (n + m) * 8 + n / 4 * 56;
    assert!(
        peak <= expected + expected / 10,
        "peak {peak} bytes, expected about {expected}"
    );
    eprintln!("peak heap use of dtw_path on {n} x {m} points: {peak} bytes");
    // The bound: below 50 MB (an n x m matrix of f64 would be 80 MB).
    assert!(peak < 50_000_000, "peak {peak} bytes");
    assert_eq!(alignment.distance(), dtw_distance(a, b).unwrap());
    assert!(alignment.path().len() >= n);
}
