//! Converged reproductions of SEDS (both objectives), CLF0 and CLF3 over the 26
//! single-pattern LASA motions, with the benchmark's rollout protocol: first 3 demos, every
//! 10th sample for training, explicit Euler at dt = 2 ms from each demo's start, tolerance
//! 1% of the start's distance to the target, time cap 4x the longest demonstration.
//!
//! `cargo run -p cgmr-baselines --example lasa_convergence [--margin EPS] [--verbose] [MOTION...]`
//! (`--margin` sets SEDS's stability margin, default the crate's; `--clf-data-units` runs
//! CLF-DM with the former energy normalisation, `V ~ |x - x*|^2` in data units). Failures are listed on
//! stderr with the final distance, the tolerance and the speed there.

use cgmr_baselines::{ClfConfig, ClfDmField, DEFAULT_RHO0, Objective, SedsConfig};
use cgmr_data::{Demonstration, lasa};
use cgmr_gmm::{Criterion, EmConfig, select_components};
use cgmr_sim::{RolloutConfig, VectorField, rollout};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = match lasa::find_dir(None) {
        Ok(found) => found.path,
        Err(error) => {
            eprintln!("{error}; skipping lasa_convergence");
            return Ok(());
        }
    };
    let mut margin = None;
    let mut verbose = false;
    let mut clf_data_units = false;
    let mut names = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--margin" => margin = Some(args.next().ok_or("--margin needs a value")?.parse()?),
            "--verbose" => verbose = true,
            "--clf-data-units" => clf_data_units = true,
            _ => names.push(arg),
        }
    }
    let motions: Vec<String> = if names.is_empty() {
        lasa::SINGLE_PATTERN.iter().map(|s| s.to_string()).collect()
    } else {
        names
    };
    let labels = ["SEDS-L", "SEDS-MSE", "CLF0", "CLF3"];
    let mut totals = [0usize; 4];
    let mut runs = 0;
    println!(
        "{:<18} {:>2}  {:>6} {:>8} {:>4} {:>4}",
        "motion", "K", labels[0], labels[1], labels[2], labels[3]
    );
    for name in &motions {
        let motion = lasa::load_motion(&dir, name)?;
        let full: Vec<&Demonstration> = motion.demos.iter().take(3).collect();
        let demos: Vec<Demonstration> = full
            .iter()
            .map(|d| d.subsample(10))
            .collect::<Result<_, _>>()?;
        let cap = 4.0 * full.iter().map(|d| d.duration()).fold(0.0, f64::max);
        let config = RolloutConfig::builder().max_time(cap).build()?;
        let m = demos[0].dim();
        let mut data = Vec::new();
        for d in &demos {
            for i in 0..d.len() {
                data.extend_from_slice(d.position(i));
                data.extend_from_slice(d.velocity(i));
            }
        }
        let selection = select_components(
            1..=15,
            &EmConfig::builder(1).build()?,
            2 * m,
            &data,
            Criterion::Bic,
        )?;
        let mut counts = [0usize; 4];
        for (slot, objective) in [Objective::Likelihood, Objective::Mse]
            .into_iter()
            .enumerate()
        {
            let mut builder = SedsConfig::builder().objective(objective);
            if let Some(eps) = margin {
                builder = builder.stability_margin(eps);
            }
            let (model, report) = builder.build()?.learn(&demos, &selection.best_model)?;
            if verbose {
                eprintln!(
                    "  {name} {}: max eig {:.3e}, {:?}",
                    labels[slot], report.max_eigenvalue, report.stop
                );
            }
            counts[slot] = count(&model, &full, model.target(), &config, name, labels[slot])?;
        }
        let gmr = selection.best_model.regression(m)?;
        for (slot, parts) in [(2, 0), (3, 3)] {
            let mut builder = ClfConfig::builder().asymmetric_parts(parts);
            if clf_data_units {
                // The energy is normalised to |x - x*|^2 / c^2; the former normalisation,
                // |x - x*|^2 in data units, is the same field with rho0 / c^2.
                builder =
                    builder.rho0(DEFAULT_RHO0 / (rms_distance(&demos) * rms_distance(&demos)));
            }
            let clf = builder.build()?;
            let (energy, _) = clf.learn(&demos)?;
            let field = ClfDmField::new(gmr.clone(), energy, clf.correction())?;
            counts[slot] = count(&field, &full, field.target(), &config, name, labels[slot])?;
        }
        for (t, c) in totals.iter_mut().zip(counts) {
            *t += c;
        }
        runs += full.len();
        println!(
            "{name:<18} {:>2}  {:>6} {:>8} {:>4} {:>4}",
            selection.best_n_components, counts[0], counts[1], counts[2], counts[3]
        );
    }
    println!(
        "{:<18} {:>2}  {:>6} {:>8} {:>4} {:>4}   (of {runs})",
        "total", "", totals[0], totals[1], totals[2], totals[3]
    );
    Ok(())
}

/// RMS distance of the samples to the mean of the demonstrations' ends.
fn rms_distance(demos: &[Demonstration]) -> f64 {
    let m = demos[0].dim();
    let mut target = vec![0.0; m];
    for d in demos {
        for (t, e) in target.iter_mut().zip(d.end()) {
            *t += e / demos.len() as f64;
        }
    }
    let (mut sum, mut n) = (0.0, 0usize);
    for d in demos {
        for i in 0..d.len() {
            sum += d
                .position(i)
                .iter()
                .zip(&target)
                .map(|(x, t)| (x - t) * (x - t))
                .sum::<f64>();
            n += 1;
        }
    }
    (sum / n as f64).sqrt()
}

/// Rollouts from the demonstrations' starts that converge; failures reported on stderr.
fn count<F: VectorField>(
    field: &F,
    demos: &[&Demonstration],
    target: &[f64],
    config: &RolloutConfig,
    motion: &str,
    label: &str,
) -> Result<usize, Box<dyn std::error::Error>> {
    let mut converged = 0;
    let mut scratch = field.scratch();
    let mut velocity = vec![0.0; field.dim()];
    for (i, demo) in demos.iter().enumerate() {
        let trajectory = rollout(field, demo.start(), target, config)?;
        if trajectory.converged() {
            converged += 1;
        } else {
            let last = trajectory.last();
            let distance = last
                .iter()
                .zip(target)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            field.velocity(last, &mut velocity, &mut scratch);
            let speed = velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
            eprintln!(
                "  {motion} {label} demo {i}: {:?} after {:.1} s at {distance:.2} (tolerance {:.2}), speed {speed:.3e}",
                trajectory.outcome(),
                trajectory.duration(),
                trajectory.tolerance()
            );
        }
    }
    Ok(converged)
}
