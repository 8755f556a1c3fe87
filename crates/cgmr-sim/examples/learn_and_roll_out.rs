//! Learns a C-GMR model from demonstrations made up here, rolls it out from three starts
//! and prints where they end.
//!
//! `cargo run -p cgmr-sim --example learn_and_roll_out`

use cgmr_core::RolloutConfig;
use cgmr_data::synthetic::{Shape, SyntheticConfig};
use cgmr_sim::CgmrConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Made up here: three spiralling approaches to the origin from about (40, 0), 3 s at 100 Hz.
    let demos = SyntheticConfig::builder()
        .shape(Shape::Spiral)
        .samples(300)
        .dt(0.01)
        .scale(40.0)
        .build()?
        .generate()?;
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
