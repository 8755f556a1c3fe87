//! What early stopping of the sweep over `K` does to training time and accuracy on LASA.
//!
//! For each of the 26 single-pattern motions (first 3 demonstrations, subsample 10) and
//! seeds 0..3, learns C-GMR with the default settings and the sweep over `K = 1..=15`
//! either complete or stopped once `p` consecutive `K` did not improve BIC, then measures
//! the sweep's time, the chosen `K`, `V_e` (over the 3 demonstrations, the steady-state
//! controlled field) and the area after DTW of each reproduction.
//!
//! `CGMR_LASA_DIR=... cargo run -p cgmr-sim --example early_stopping` (timings are wall
//! clock on whatever else the machine runs).

use std::time::Duration;

use cgmr_core::DynamicalSystem;
use cgmr_data::lasa::{SINGLE_PATTERN, load_motion};
use cgmr_eval::{Path, VelocityErrorAccumulator, dtw_area, quantile};
use cgmr_sim::CgmrConfig;

const SEEDS: u64 = 3;
const PATIENCES: [Option<usize>; 4] = [None, Some(1), Some(2), Some(3)];

#[derive(Default)]
struct Tally {
    selection: Vec<f64>,
    ks: Vec<f64>,
    velocity_errors: Vec<f64>,
    areas: Vec<f64>,
    at_range_end: usize,
    same_k: usize,
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let dir = std::env::var(cgmr_data::lasa::DIR_ENV_VAR)
        .map_err(|_| "set CGMR_LASA_DIR to the folder of the LASA .mat files")?;
    let mut tallies: Vec<Tally> = PATIENCES.iter().map(|_| Tally::default()).collect();
    for name in SINGLE_PATTERN {
        let motion = load_motion(&dir, name)?;
        let demos = &motion.demos[..3];
        for seed in 0..SEEDS {
            let mut full_k = 0;
            for (patience, tally) in PATIENCES.iter().zip(&mut tallies) {
                let config = CgmrConfig::builder()
                    .subsample(10)
                    .seed(seed)
                    .early_stop(*patience)
                    .build()?;
                let (model, report) = config.learn(demos)?;
                if patience.is_none() {
                    full_k = report.n_components;
                }
                tally.same_k += usize::from(report.n_components == full_k);
                tally.at_range_end += usize::from(report.best_is_largest_tried);
                tally.selection.push(seconds(report.timings.selection));
                tally.ks.push(report.n_components as f64);
                let mut ve = VelocityErrorAccumulator::new(model.dim())?;
                let settings = model.rollout_config();
                for demo in demos {
                    let mut predicted = vec![0.0; demo.velocities().len()];
                    model.velocities_along(demo.positions(), &mut predicted)?;
                    ve.add(demo.velocities(), &predicted)?;
                    let rollout = model.rollout(demo.start(), &settings)?;
                    tally.areas.push(dtw_area(
                        Path::new(model.dim(), rollout.trajectory.positions())?,
                        Path::new(model.dim(), demo.positions())?,
                    )?);
                }
                tally.velocity_errors.push(ve.finish()?);
            }
        }
        eprint!(".");
    }
    eprintln!();
    let runs = SINGLE_PATTERN.len() * SEEDS as usize;
    println!(
        "| sweep | sweep time (s), median [10%, 90%] | total sweep time (s) | K, median | same K as the full sweep | best K = largest tried | V_e (mm/s) | area (mm^2) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (patience, t) in PATIENCES.iter().zip(&tallies) {
        let label = patience.map_or("full 1..=15".to_string(), |p| format!("patience {p}"));
        println!(
            "| {label} | {} | {:.2} | {} | {}/{runs} | {}/{runs} | {} | {} |",
            cell(&t.selection)?,
            t.selection.iter().sum::<f64>(),
            quantile(&t.ks, 0.5)?,
            t.same_k,
            t.at_range_end,
            cell(&t.velocity_errors)?,
            cell(&t.areas)?,
        );
    }
    Ok(())
}

fn seconds(d: Duration) -> f64 {
    d.as_secs_f64()
}

fn cell(values: &[f64]) -> Result<String, cgmr_eval::EvalError> {
    Ok(format!(
        "{:.3} [{:.3}, {:.3}]",
        quantile(values, 0.5)?,
        quantile(values, 0.1)?,
        quantile(values, 0.9)?
    ))
}
