//! From demonstrations to a running control loop: CSV -> learn -> save -> load -> a 1 kHz
//! loop of a simulated velocity-controlled robot with a speed limit, with the goal moved
//! half-way. Prints what happened and the time per controller tick.
//!
//! `cargo run --release -p cgmr-sim --example control_loop`

use std::error::Error;
use std::time::{Duration, Instant};

use cgmr_data::synthetic::{Shape, SyntheticConfig};
use cgmr_data::{Demonstration, read_csv, write_csv};
use cgmr_sim::{CgmrConfig, CgmrModel};

fn main() -> Result<(), Box<dyn Error>> {
    let dir = std::env::temp_dir().join(format!("cgmr-control-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (csv, model_file) = (dir.join("demos.csv"), dir.join("model.cgmr"));

    // 1. The demonstrations as a user would have them: a CSV file.
    // Made up here: three S-shaped approaches to (0, 0) from about (40, 0) mm, 2 s at 100 Hz.
    let made_up = SyntheticConfig::builder()
        .shape(Shape::SCurve)
        .samples(200)
        .dt(0.01)
        .scale(40.0)
        .build()?
        .generate()?;
    write_csv(&made_up, std::fs::File::create(&csv)?)?;
    let demos: Vec<Demonstration> = read_csv(&csv)?
        .into_iter()
        .map(|named| named.demonstration)
        .collect();

    // 2. Learn, save, and load as the robot's process would.
    let (model, report) = CgmrConfig::builder()
        .components(1..=8)
        .stall_detection(Some(0.05))
        .build()?
        .learn(&demos)?;
    model.save(&model_file)?;
    let model = CgmrModel::load(&model_file)?;
    std::fs::remove_dir_all(&dir)?;
    println!(
        "learned K = {} from {} samples; certified rate {:.2} 1/s; t_max {:.1} s",
        report.n_components,
        report.n_samples,
        model.certified_rate(),
        model.activation().t_max
    );

    // 3. The loop: 1 kHz, the robot follows the command up to its speed limit.
    let dt = 1e-3;
    let speed_limit = 40.0; // mm/s, below the demonstrations' peak speed of about 60
    let mut x = vec![42.0, 5.0];
    let mut controller = model.controller(&x)?;
    let mut command = [0.0; 2];
    let (mut ticks, mut total, mut worst) = (0u32, Duration::ZERO, Duration::ZERO);
    let mut moved = false;
    let goal_tolerance = 0.5;
    loop {
        let clock = Instant::now();
        let tick = controller.tick(&x, dt, &mut command)?;
        let elapsed = clock.elapsed();
        ticks += 1;
        total += elapsed;
        worst = worst.max(elapsed);

        let speed = command.iter().map(|v| v * v).sum::<f64>().sqrt();
        let scale = if speed > speed_limit {
            speed_limit / speed
        } else {
            1.0
        };
        x.iter_mut()
            .zip(&command)
            .for_each(|(x, v)| *x += dt * scale * v);

        let to_goal = cgmr_core::distance(&x, controller.target());
        if ticks % 500 == 0 {
            println!(
                "t = {:5.2} s  x = ({:7.2}, {:7.2})  |v| = {:5.1} mm/s  omega = {:.2}  {:?}",
                tick.time,
                x[0],
                x[1],
                speed * scale,
                tick.omega,
                tick.region
            );
        }
        if to_goal < goal_tolerance {
            if moved {
                println!("reached the moved goal at t = {:.2} s", controller.time());
                break;
            }
            println!(
                "reached the goal at t = {:.2} s; moving it to (-15, 15)",
                controller.time()
            );
            controller.set_target(&[-15.0, 15.0])?;
            moved = true;
        }
        if controller.time() > 60.0 {
            println!("stopped after 60 s at ({:.2}, {:.2})", x[0], x[1]);
            break;
        }
    }
    println!(
        "{ticks} ticks: {:.0} ns per tick on average, {:.1} us at worst (a debug build is slower; use --release)",
        total.as_nanos() as f64 / f64::from(ticks),
        worst.as_secs_f64() * 1e6
    );
    Ok(())
}
