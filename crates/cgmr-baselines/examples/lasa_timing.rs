//! Training times of SEDS (both objectives), SEDS-II CLF0 / CLF3 and C-GMR on a few LASA
//! motions, side by side on this machine, plus a reproduction check of each baseline.
//!
//! `cargo run -p cgmr-baselines --example lasa_timing [MOTION...]`; the data directory is
//! found by `cgmr_data::lasa::find_dir` (`CGMR_LASA_DIR`, then the cache).
//!
//! Every row's time covers the whole pipeline from demonstrations to a ready model: the BIC
//! sweep (K = 1..15, EM) that all rows share, then SEDS or CLF optimisation for the
//! baselines, and the region and gains for C-GMR.

use std::time::{Duration, Instant};

use cgmr_baselines::{ClfConfig, ClfDmField, Objective, SedsConfig};
use cgmr_core::{RolloutConfig, VectorField, rollout};
use cgmr_data::{Demonstration, lasa};
use cgmr_gmm::{Criterion, EmConfig, select_components};
use cgmr_sim::CgmrConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = match lasa::find_dir(None) {
        Ok(found) => found.path,
        Err(error) => {
            eprintln!("{error}; skipping lasa_timing");
            return Ok(());
        }
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let motions: Vec<&str> = if args.is_empty() {
        vec!["Angle", "CShape", "GShape", "Sshape", "Worm"]
    } else {
        args.iter().map(String::as_str).collect()
    };
    println!(
        "{:<10} {:>2} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} | converged (SEDS-L, SEDS-M, CLF0, CLF3)",
        "motion", "K", "BIC [s]", "C-GMR", "SEDS-L", "SEDS-MSE", "CLF0", "CLF3"
    );
    let mut totals = [Duration::ZERO; 5];
    for name in motions {
        let motion = lasa::load_motion(&dir, name)?;
        let demos: Vec<Demonstration> = motion
            .demos
            .iter()
            .take(3)
            .map(|d| d.subsample(10))
            .collect::<Result<_, _>>()?;

        let t = Instant::now();
        let (_cgmr, _) = CgmrConfig::builder().build()?.learn(&demos)?;
        let cgmr_time = t.elapsed();

        let t = Instant::now();
        let m = demos[0].dim();
        let data = cgmr_data::joint_matrix(&demos)?;
        let selection = select_components(
            1..=15,
            &EmConfig::builder(1).build()?,
            2 * m,
            &data,
            Criterion::Bic,
        )?;
        let bic_time = t.elapsed();

        let mut seds_times = [Duration::ZERO; 2];
        let mut converged = Vec::new();
        for (slot, objective) in [Objective::Likelihood, Objective::Mse]
            .into_iter()
            .enumerate()
        {
            let config = SedsConfig::builder().objective(objective).build()?;
            let (model, report) = config.learn(&demos, &selection.best_model)?;
            seds_times[slot] = report.wall_time;
            converged.push(count_converged(&model, &demos, model.target())?);
            eprintln!(
                "  {name} SEDS {objective:?}: {} it, {} evals, {:?}, J {:.4} -> {:.4}, max eig {:.3e}",
                report.iterations,
                report.evaluations,
                report.stop,
                report.initial_value,
                report.final_value,
                report.max_eigenvalue
            );
        }
        let gmr = selection.best_model.regression(m)?;
        let mut clf_times = [Duration::ZERO; 2];
        for (slot, parts) in [0, 3].into_iter().enumerate() {
            let config = ClfConfig::builder().asymmetric_parts(parts).build()?;
            let (energy, report) = config.learn(&demos)?;
            clf_times[slot] = report.wall_time;
            let field = ClfDmField::new(gmr.clone(), energy, report.correction)?;
            converged.push(count_converged(&field, &demos, field.target())?);
            eprintln!(
                "  {name} CLF{parts}: {} it, {} evals, {:?}, J {:.4}, violations {:.1}%",
                report.iterations,
                report.evaluations,
                report.stop,
                report.objective,
                100.0 * report.violation_fraction
            );
        }
        let rows = [
            cgmr_time,
            bic_time + seds_times[0],
            bic_time + seds_times[1],
            bic_time + clf_times[0],
            bic_time + clf_times[1],
        ];
        for (total, row) in totals.iter_mut().zip(rows) {
            *total += row;
        }
        println!(
            "{name:<10} {:>2} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3} | {converged:?} of {}",
            selection.best_n_components,
            bic_time.as_secs_f64(),
            rows[0].as_secs_f64(),
            rows[1].as_secs_f64(),
            rows[2].as_secs_f64(),
            rows[3].as_secs_f64(),
            rows[4].as_secs_f64(),
            demos.len()
        );
    }
    let base = totals[0].as_secs_f64();
    println!(
        "ratios to C-GMR (total time): SEDS-L {:.2}, SEDS-MSE {:.2}, CLF0 {:.2}, CLF3 {:.2}  (paper: SEDS {:.1}, CLF0 {:.2}, CLF3 {:.1})",
        totals[1].as_secs_f64() / base,
        totals[2].as_secs_f64() / base,
        totals[3].as_secs_f64() / base,
        totals[4].as_secs_f64() / base,
        6.5 / 0.58,
        0.76 / 0.58,
        2.7 / 0.58
    );
    Ok(())
}

/// Rollouts from each demonstration's start that end within 1% of the start distance.
fn count_converged<F: VectorField>(
    field: &F,
    demos: &[Demonstration],
    target: &[f64],
) -> Result<usize, Box<dyn std::error::Error>> {
    let config = RolloutConfig::builder().max_time(20.0).build()?;
    let mut count = 0;
    for demo in demos {
        if rollout(field, demo.start(), target, &config)?.converged() {
            count += 1;
        }
    }
    Ok(count)
}
