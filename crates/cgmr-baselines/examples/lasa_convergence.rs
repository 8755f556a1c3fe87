//! The baselines on the 26 single-pattern LASA motions with the benchmark's protocol, seed 0:
//! reproductions converged, grid convergence, V_e and training time of SEDS (likelihood and
//! MSE), SEDS-II CLF0 and CLF3.
//!
//! Protocol (as `cargo xtask bench-lasa`, one seed): first 3 demonstrations, every 10th
//! sample for training, K by BIC over 1..15 (EM seeded); explicit Euler at dt = 2 ms; a
//! reproduction starts at each demonstration's first point and arrives within 1% of its
//! start distance; the grid is 10 x 10 starts over 3x the demonstrations' bounding box,
//! arriving within 1% of the box's diagonal; time cap 4x the longest demonstration; V_e over
//! every full-resolution sample of the 3 demonstrations; training time = BIC sweep + the
//! method's own optimisation (single thread).
//!
//! `cargo run -p cgmr-baselines --example lasa_convergence [OPTIONS] [MOTION...]`, options:
//! `--margin EPS` (SEDS's stability margin; default the original formulation's tolerance),
//! `--projected` (SEDS from our projected EM mixture instead of the original's deformed
//! one), `--clf-original` (CLF-DM with the original's `rho0 = 1` mm/s and `kappa0 = 0.1` per
//! mm^2 instead of the values derived from the data), `--rescale` (the original's per-step
//! rescaling for the 2 ms step), `--restarts N` (CLF starts), `--floor TOL` (CLF eigenvalue
//! floor), `--cap F` (time cap F times the longest demonstration instead of 4), `--seed S`
//! (EM and CLF seed, default 0), `--verbose`. Failures are listed on stderr with the final distance, the
//! tolerance and the speed there.

use std::time::{Duration, Instant};

use cgmr_baselines::{
    ClfConfig, ClfDmField, Initialisation, ORIGINAL_KAPPA0, ORIGINAL_RHO0, Objective, SedsConfig,
};
use cgmr_core::{RolloutConfig, Tolerance, VectorField, distance, rollout};
use cgmr_data::{Demonstration, lasa};
use cgmr_eval::{data_diagonal, grid_starts};
use cgmr_gmm::{Criterion, EmConfig, select_components};

const LABELS: [&str; 4] = ["SEDS-L", "SEDS-MSE", "CLF0", "CLF3"];

/// One method on one motion.
#[derive(Clone, Copy, Default)]
struct Cell {
    reproductions: usize,
    grid: usize,
    velocity_error: f64,
    time: Duration,
}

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
    let mut projected = false;
    let mut clf_original = false;
    let mut rescale = false;
    let mut restarts = None;
    let mut floor = None;
    let mut cap_factor = 4.0;
    let mut seed = 0;
    let mut names = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = |name: &str| args.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--margin" => margin = Some(value("--margin")?.parse()?),
            "--restarts" => restarts = Some(value("--restarts")?.parse()?),
            "--floor" => floor = Some(value("--floor")?.parse()?),
            "--cap" => cap_factor = value("--cap")?.parse()?,
            "--seed" => seed = value("--seed")?.parse()?,
            "--verbose" => verbose = true,
            "--projected" => projected = true,
            "--clf-original" => clf_original = true,
            "--rescale" => rescale = true,
            _ => names.push(arg),
        }
    }
    let motions: Vec<String> = if names.is_empty() {
        lasa::SINGLE_PATTERN.iter().map(|s| s.to_string()).collect()
    } else {
        names
    };
    println!(
        "{:<17} {:>2} | {}   (each: reproductions/3 grid/100 V_e[mm/s] time[s])",
        "motion",
        "K",
        LABELS.map(|l| format!("{l:^25}")).join("|")
    );
    let mut rows: Vec<[Cell; 4]> = Vec::new();
    for name in &motions {
        let motion = lasa::load_motion(&dir, name)?;
        let full: Vec<Demonstration> = motion.demos.iter().take(3).cloned().collect();
        let demos: Vec<Demonstration> = full
            .iter()
            .map(|d| d.subsample(10))
            .collect::<Result<_, _>>()?;
        let cap = cap_factor * full.iter().map(|d| d.duration()).fold(0.0, f64::max);
        let reproduce = RolloutConfig::builder()
            .max_time(cap)
            .tolerance(Tolerance::RelativeToStart(0.01))
            .build()?;
        let grid = RolloutConfig::builder()
            .max_time(cap)
            .tolerance(Tolerance::Absolute(0.01 * data_diagonal(&full)))
            .build()?;
        let starts = grid_starts(&full, 10);
        let m = demos[0].dim();
        let t = Instant::now();
        let data = cgmr_data::joint_matrix(&demos)?;
        let selection = select_components(
            1..=15,
            &EmConfig::builder(1).seed(seed).build()?,
            2 * m,
            &data,
            Criterion::Bic,
        )?;
        let bic_time = t.elapsed();
        let context = Context {
            full: &full,
            starts: &starts,
            reproduce: &reproduce,
            grid: &grid,
            motion: name,
        };
        let mut cells = [Cell::default(); 4];
        for (slot, objective) in [Objective::Likelihood, Objective::Mse]
            .into_iter()
            .enumerate()
        {
            let mut builder = SedsConfig::builder().objective(objective);
            if projected {
                builder = builder.initialisation(Initialisation::Projected);
            }
            if let Some(eps) = margin {
                builder = builder.stability_margin(eps);
            }
            let (model, report) = builder.build()?.learn(&demos, &selection.best_model)?;
            if verbose {
                eprintln!(
                    "  {name} {}: max eig {:.3e}, {:?}, {} it",
                    LABELS[slot], report.max_eigenvalue, report.stop, report.iterations
                );
            }
            cells[slot] = context.measure(&model, model.target(), LABELS[slot])?;
            cells[slot].time = bic_time + report.wall_time;
        }
        let gmr = selection.best_model.regression(m)?;
        for (slot, parts) in [(2, 0), (3, 3)] {
            let mut builder = ClfConfig::builder().asymmetric_parts(parts).seed(seed);
            if clf_original {
                builder = builder.rho0(ORIGINAL_RHO0).kappa0(ORIGINAL_KAPPA0);
            }
            if let Some(n) = restarts {
                builder = builder.restarts(n);
            }
            if let Some(tol) = floor {
                builder = builder.eigenvalue_floor(tol);
            }
            let (energy, report) = builder.build()?.learn(&demos)?;
            if verbose {
                eprintln!(
                    "  {name} {}: {:?}, {} it, violations {:.1}%, rho0 {:.3}, kappa0 {:.4}",
                    LABELS[slot],
                    report.stop,
                    report.iterations,
                    100.0 * report.violation_fraction,
                    report.correction.rho0(),
                    report.correction.kappa0()
                );
            }
            let mut field = ClfDmField::new(gmr.clone(), energy, report.correction)?;
            if rescale {
                field = field.with_step_rescaling(reproduce.dt())?;
            }
            cells[slot] = context.measure(&field, field.target(), LABELS[slot])?;
            cells[slot].time = bic_time + report.wall_time;
        }
        println!(
            "{name:<17} {:>2} | {}",
            selection.best_n_components,
            cells
                .iter()
                .map(|c| format!(
                    "{} {:>3} {:>6.2} {:>6.3}",
                    c.reproductions,
                    c.grid,
                    c.velocity_error,
                    c.time.as_secs_f64()
                ))
                .map(|s| format!("{s:^25}"))
                .collect::<Vec<_>>()
                .join("|")
        );
        rows.push(cells);
    }
    println!("\ntotals over {} motions:", rows.len());
    for (slot, label) in LABELS.iter().enumerate() {
        let column: Vec<Cell> = rows.iter().map(|r| r[slot]).collect();
        let reproductions: usize = column.iter().map(|c| c.reproductions).sum();
        let grid: usize = column.iter().map(|c| c.grid).sum();
        let ve = median(column.iter().map(|c| c.velocity_error).collect());
        let time = median(column.iter().map(|c| c.time.as_secs_f64()).collect());
        println!(
            "{label:<9} reproductions {reproductions:>3}/{:<3} grid {grid:>4}/{:<4} ({:>5.1}%)  median V_e {ve:>6.2} mm/s  median training time {time:.3} s",
            3 * rows.len(),
            100 * rows.len(),
            100.0 * grid as f64 / (100 * rows.len()) as f64,
        );
    }
    Ok(())
}

struct Context<'a> {
    full: &'a [Demonstration],
    starts: &'a [Vec<f64>],
    reproduce: &'a RolloutConfig,
    grid: &'a RolloutConfig,
    motion: &'a str,
}

impl Context<'_> {
    fn measure<F: VectorField>(
        &self,
        field: &F,
        target: &[f64],
        label: &str,
    ) -> Result<Cell, Box<dyn std::error::Error>> {
        let mut cell = Cell::default();
        let mut scratch = field.scratch();
        let mut velocity = vec![0.0; field.dim()];
        let (mut sum, mut count) = (0.0, 0usize);
        for demo in self.full {
            for i in 0..demo.len() {
                field.velocity(demo.position(i), &mut velocity, &mut scratch);
                sum += velocity
                    .iter()
                    .zip(demo.velocity(i))
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>();
                count += 1;
            }
        }
        cell.velocity_error = (sum / count as f64).sqrt();
        for (i, demo) in self.full.iter().enumerate() {
            let trajectory = rollout(field, demo.start(), target, self.reproduce)?;
            if trajectory.converged() {
                cell.reproductions += 1;
            } else {
                let last = trajectory.last();
                field.velocity(last, &mut velocity, &mut scratch);
                eprintln!(
                    "  {} {label} demo {i}: {:?} after {:.1} s at {:.2} (tolerance {:.2}), speed {:.3e}",
                    self.motion,
                    trajectory.outcome(),
                    trajectory.duration(),
                    distance(last, target),
                    trajectory.tolerance(),
                    norm(&velocity)
                );
            }
        }
        for start in self.starts {
            if rollout(field, start, target, self.grid)?.converged() {
                cell.grid += 1;
            }
        }
        Ok(cell)
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}
