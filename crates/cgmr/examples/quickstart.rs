//! Learns a C-GMR model from demonstrations made up here, saves and reloads it, rolls it
//! out from three starts and prints where they end.
//!
//! `cargo run -p cgmr --example quickstart`

use cgmr::data::synthetic::SyntheticConfig;
use cgmr::prelude::*;

fn main() -> Result<(), cgmr::Error> {
    // Three curved approaches to (20, 10), 2 s at 100 Hz. Your own would come from
    // `read_csv("demos.csv")?` (see the README).
    let demos = SyntheticConfig::builder()
        .scale(40.0)
        .target(vec![20.0, 10.0])
        .build()?
        .generate()?;

    let (model, report) = CgmrConfig::builder().build()?.learn(&demos)?;
    println!(
        "learned K = {} components (BIC over K = 1..15) from {} samples in {:.1} ms; \
         certified contraction rate {:.2} 1/s",
        report.n_components,
        report.n_samples,
        report.timings.total.as_secs_f64() * 1e3,
        report.certified_rate
    );

    // Model files are checked on loading and round-trip bit for bit.
    let path = std::env::temp_dir().join(format!("cgmr-quickstart-{}.cgmr", std::process::id()));
    model.save(&path)?;
    let model = CgmrModel::load(&path)?;
    std::fs::remove_file(&path)?;

    let config = RolloutConfig::default();
    for start in [demos[0].start(), &[60.0, -20.0], &[-500.0, 800.0]] {
        let rollout = model.rollout(start, &config)?;
        let end = rollout.trajectory.last();
        let in_area = rollout
            .regions
            .iter()
            .filter(|r| **r == Region::Demonstration)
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
