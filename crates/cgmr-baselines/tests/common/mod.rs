//! Shared synthetic data for the integration tests.
#![allow(dead_code)]

use cgmr_data::Demonstration;
use cgmr_data::synthetic::SyntheticConfig;
use cgmr_gmm::{EmConfig, GaussianMixture};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Three noisy demonstrations of a curved 2-D approach to `target` (3 s at 30 ms).
pub fn curved_demos(target: [f64; 2]) -> Vec<Demonstration> {
    SyntheticConfig::builder()
        .samples(100)
        .dt(0.03)
        .scale(10.0)
        .target(target.to_vec())
        .noise(0.01)
        .seed(11)
        .build()
        .unwrap()
        .generate()
        .unwrap()
}

/// Rows `[x, xdot]` of the demonstrations.
pub fn joint_data(demos: &[Demonstration]) -> Vec<f64> {
    cgmr_data::joint_matrix(demos).unwrap()
}

/// The baselines' target (mean of the demonstrations' last points) and scales: RMS
/// distance to it and RMS speed over every sample.
pub fn target_and_scales(demos: &[Demonstration]) -> (Vec<f64>, f64, f64) {
    let m = demos[0].dim();
    let target: Vec<f64> = (0..m)
        .map(|i| demos.iter().map(|d| d.end()[i]).sum::<f64>() / demos.len() as f64)
        .collect();
    let (mut distance_sq, mut speed_sq, mut n) = (0.0, 0.0, 0.0);
    for d in demos {
        for i in 0..d.len() {
            let (x, v) = (d.position(i), d.velocity(i));
            distance_sq += x
                .iter()
                .zip(&target)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>();
            speed_sq += v.iter().map(|a| a * a).sum::<f64>();
            n += 1.0;
        }
    }
    (target, (distance_sq / n).sqrt(), (speed_sq / n).sqrt())
}

/// An EM mixture with `k` components on the joint data.
pub fn em_mixture(demos: &[Demonstration], k: usize) -> GaussianMixture {
    let data = joint_data(demos);
    EmConfig::builder(k)
        .seed(3)
        .build()
        .unwrap()
        .fit(4, &data)
        .unwrap()
        .0
}

/// `count` seeded random points in the box `centre +- half_width`.
pub fn random_starts(count: usize, centre: [f64; 2], half_width: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            [
                centre[0] + rng.random_range(-half_width..half_width),
                centre[1] + rng.random_range(-half_width..half_width),
            ]
        })
        .collect()
}

/// Largest eigenvalue of the symmetric 2x2 matrix `a + a^T` (closed form, independent of
/// the crate's own routine).
pub fn max_eigenvalue_2x2_sum(a: &[f64]) -> f64 {
    let (p, q, r) = (2.0 * a[0], a[1] + a[2], 2.0 * a[3]);
    0.5 * (p + r) + (0.25 * (p - r) * (p - r) + q * q).sqrt()
}
