//! Learns a C-GMR model from demonstrations made up here, rolls it out from three starts
//! and prints where they end.
//!
//! `cargo run -p cgmr-sim --example quickstart`

use cgmr_core::RolloutConfig;
use cgmr_data::Demonstration;
use cgmr_sim::CgmrConfig;

/// A "C"-shaped approach to the origin: a half circle of radius 40 followed by a straight
/// final approach, three demonstrations with small offsets, 100 Hz for 3 s.
fn demonstrations() -> Result<Vec<Demonstration>, cgmr_data::DataError> {
    (0..3)
        .map(|i| {
            let offset = (i as f64 - 1.0) * 2.0;
            let times: Vec<f64> = (0..300).map(|j| j as f64 * 0.01).collect();
            let positions = times
                .iter()
                .flat_map(|&t| {
                    // Progress s from 0 to 1 with a smooth stop at the end.
                    let s = 1.0 - (1.0 - t / 3.0).powi(3);
                    let angle = std::f64::consts::PI * s;
                    let radius = (40.0 + offset) * (1.0 - s);
                    [-radius * angle.sin(), radius * angle.cos()]
                })
                .collect();
            Demonstration::from_positions(times, positions, 2)
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let demos = demonstrations()?;
    let config = CgmrConfig::builder().subsample(3).build()?;
    let (model, report) = config.learn(&demos)?;
    println!(
        "learned K = {} components from {} samples in {:.1} ms; certified contraction rate {:.2} 1/s",
        report.n_components,
        report.n_samples,
        report.timings.total.as_secs_f64() * 1e3,
        report.certified_rate
    );

    let rollout_config = RolloutConfig::default();
    for start in [[0.0, 40.0], [60.0, -20.0], [-500.0, 800.0]] {
        let rollout = model.rollout(&start, &rollout_config)?;
        let end = rollout.trajectory.last();
        let in_area = rollout
            .regions
            .iter()
            .filter(|r| **r == cgmr_region::Region::Demonstration)
            .count();
        println!(
            "from ({:7.1}, {:7.1}): {:?} after {:5.2} s at ({:6.3}, {:6.3}), {:.0}% of the time in D_r",
            start[0],
            start[1],
            rollout.trajectory.outcome(),
            rollout.trajectory.duration(),
            end[0],
            end[1],
            100.0 * in_area as f64 / rollout.regions.len() as f64,
        );
    }
    Ok(())
}
