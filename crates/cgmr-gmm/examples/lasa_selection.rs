//! How honest is BIC model selection on LASA, and what does early stopping buy?
//!
//! For the 26 single-pattern LASA motions (first 3 demonstrations, every 10th sample, joint
//! `(x, xdot)` rows), sweeps `K = 1..=15` with seeds 0..=9, with and without
//! standardisation, and reports how often the best `K` is the largest tried (15), how often
//! stopping once BIC has risen `n = 2` or `3` times in a row changes the chosen `K`, and
//! the time the sweeps take (wall time: on a loaded machine, compare the columns, not the
//! absolute numbers).
//!
//! Run with
//! `CGMR_LASA_DIR=path/to/lasa cargo run --release -p cgmr-gmm --example lasa_selection`.

use std::time::{Duration, Instant};

use cgmr_data::lasa;
use cgmr_gmm::{EmConfig, ModelSelection, SelectionConfig};

/// `[x1, x2, v1, v2]` rows of the first three demonstrations, every 10th sample.
fn joint_rows(dir: &str, name: &str) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    let motion = lasa::load_motion(dir, name)?;
    let training = motion.demos[..3]
        .iter()
        .map(|d| d.subsample(10))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(cgmr_data::joint_matrix(&training)?)
}

/// Tallies of one mode over every motion and seed.
#[derive(Default)]
struct Tally {
    sweeps: usize,
    at_upper_bound: usize,
    motions_at_upper_bound: usize,
    changed: [usize; 2],
    /// Worst `BIC(early choice) - BIC(full choice)`, per sample.
    worst_gap: [f64; 2],
    fits: [usize; 3],
    time: [Duration; 3],
}

fn timed(
    config: &SelectionConfig,
    em: &EmConfig,
    rows: &[f64],
) -> Result<(ModelSelection, Duration), cgmr_gmm::GmmError> {
    let start = Instant::now();
    let selection = config.select(em, 4, rows)?;
    Ok((selection, start.elapsed()))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::var(lasa::DIR_ENV_VAR)
        .map_err(|_| format!("set {} to the LASA folder", lasa::DIR_ENV_VAR))?;
    let full = SelectionConfig::builder().components(1..=15).build()?;
    let early: Vec<SelectionConfig> = [2, 3]
        .iter()
        .map(|&n| full.to_builder().patience(Some(n)).build())
        .collect::<Result<_, _>>()?;
    let mut tallies = [Tally::default(), Tally::default()];
    for name in lasa::SINGLE_PATTERN {
        let rows = joint_rows(&dir, name)?;
        let mut line = format!("{name:>13}");
        for (mode, tally) in tallies.iter_mut().enumerate() {
            let standardise = mode == 0;
            let mut motion_at_bound = false;
            let mut chosen = Vec::new();
            for seed in 0..10 {
                let em = EmConfig::builder(1)
                    .seed(seed)
                    .scaling(if standardise {
                        cgmr_gmm::Scaling::PerDimension
                    } else {
                        cgmr_gmm::Scaling::None
                    })
                    .build()?;
                let (all, t_all) = timed(&full, &em, &rows)?;
                tally.sweeps += 1;
                tally.fits[0] += all.scores.len();
                tally.time[0] += t_all;
                if all.best_at_upper_bound() {
                    tally.at_upper_bound += 1;
                    motion_at_bound = true;
                }
                for (i, config) in early.iter().enumerate() {
                    let (stopped, t) = timed(config, &em, &rows)?;
                    tally.fits[i + 1] += stopped.scores.len();
                    tally.time[i + 1] += t;
                    if stopped.best_n_components != all.best_n_components {
                        tally.changed[i] += 1;
                        let gap = (stopped.best_score.bic - all.best_score.bic) / 300.0;
                        tally.worst_gap[i] = tally.worst_gap[i].max(gap);
                    }
                }
                chosen.push(all.best_n_components);
            }
            tally.motions_at_upper_bound += usize::from(motion_at_bound);
            line += &format!(
                "  {}: K {chosen:?}",
                if standardise { "std" } else { "raw" }
            );
        }
        println!("{line}");
    }
    println!();
    for (mode, t) in tallies.iter().enumerate() {
        let label = if mode == 0 {
            "standardised (default)"
        } else {
            "raw (scikit-learn's semantics)"
        };
        println!("{label}: {} sweeps of K = 1..=15", t.sweeps);
        println!(
            "  best K = 15 in {} sweeps ({:.0}%), on {} of 26 motions for at least one seed",
            t.at_upper_bound,
            100.0 * t.at_upper_bound as f64 / t.sweeps as f64,
            t.motions_at_upper_bound
        );
        for (i, n) in [2, 3].iter().enumerate() {
            println!(
                "  patience {n}: chosen K changed in {} sweeps ({:.1}%; BIC worse by at most \
                 {:.2} per sample), {} of {} fits ({:.0}%), time {:.2} s of {:.2} s ({:.0}% saved)",
                t.changed[i],
                100.0 * t.changed[i] as f64 / t.sweeps as f64,
                t.worst_gap[i],
                t.fits[i + 1],
                t.fits[0],
                100.0 * t.fits[i + 1] as f64 / t.fits[0] as f64,
                t.time[i + 1].as_secs_f64(),
                t.time[0].as_secs_f64(),
                100.0 * (1.0 - t.time[i + 1].as_secs_f64() / t.time[0].as_secs_f64()),
            );
        }
    }
    Ok(())
}
