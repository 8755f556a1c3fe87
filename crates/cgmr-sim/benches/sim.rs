//! One controller tick and one Euler step of the controlled C-GMR system (2-D, K = 10), one
//! tick in 3-D, and one full reproduction.
//!
//! `cargo bench -p cgmr-sim --bench sim`. The reproduction uses LASA's Angle motion when the
//! data are found (`cgmr_data::lasa::find_dir`: CGMR_LASA_DIR, then the cache), else a synthetic motion; the
//! benchmark id says which.

use std::hint::black_box;

use cgmr_core::{Integrator, RolloutConfig, Stepper};
use cgmr_data::Demonstration;
use cgmr_data::synthetic::{Shape, SyntheticConfig};
use cgmr_sim::{CgmrConfig, CgmrModel};
use criterion::{Criterion, criterion_group, criterion_main};

/// Made-up S-curve demonstrations in `dim` dimensions, shaped like a LASA motion.
fn synthetic(dim: usize) -> Vec<Demonstration> {
    SyntheticConfig::builder()
        .shape(Shape::SCurve)
        .dim(dim)
        .samples(1000)
        .dt(0.004)
        .scale(120.0)
        .build()
        .unwrap()
        .generate()
        .unwrap()
}

fn demos() -> (&'static str, Vec<Demonstration>) {
    let dir = cgmr_data::lasa::find_dir(None).map(|found| found.path);
    match dir.and_then(|dir| cgmr_data::lasa::load_motion(&dir, "Angle")) {
        Ok(motion) => ("lasa_angle", motion.demos[..3].to_vec()),
        Err(_) => ("synthetic", synthetic(2)),
    }
}

fn model_with(demos: &[Demonstration], components: std::ops::RangeInclusive<usize>) -> CgmrModel {
    CgmrConfig::builder()
        .components(components)
        .subsample(10)
        .build()
        .unwrap()
        .learn(demos)
        .unwrap()
        .0
}

fn bench(c: &mut Criterion) {
    let (source, demos) = demos();
    let model = model_with(&demos, 10..=10);
    let start = demos[0].start().to_vec();
    let ball = model.ball_for(&start).unwrap();
    let mut scratch = model.scratch();
    let mut state = start.clone();
    let mut velocity = [0.0; 2];
    let mut stepper = Stepper::new(Integrator::Euler, 2);
    c.bench_function(&format!("cgmr_euler_step_2d_k10_{source}"), |b| {
        b.iter(|| {
            model.controlled_velocity(black_box(&state), 0.5, &ball, &mut velocity, &mut scratch);
            stepper.step(0.0, 0.002, &mut state, &velocity, |_, _, _| {});
            // Stay near the data: restart when close to the target.
            if state[0].abs() + state[1].abs() < 1.0 {
                state.copy_from_slice(&start);
            }
        })
    });

    tick_bench(
        c,
        &format!("cgmr_controller_tick_2d_k10_{source}"),
        &model,
        &start,
    );
    // The same in 3-D (a robot's end effector), on made-up demonstrations.
    let demos_3d = synthetic(3);
    let model_3d = model_with(&demos_3d, 10..=10);
    let start_3d = demos_3d[0].start().to_vec();
    tick_bench(
        c,
        "cgmr_controller_tick_3d_k10_synthetic",
        &model_3d,
        &start_3d,
    );

    let bic_model = model_with(&demos, 1..=15);
    let config = RolloutConfig::default();
    c.bench_function(&format!("cgmr_full_reproduction_{source}"), |b| {
        b.iter(|| black_box(bic_model.rollout(black_box(&start), &config).unwrap()))
    });
}

/// One tick of the online controller (activation law, region, command) plus the robot's
/// Euler update, what a control loop pays per period, along the trajectory from `start`
/// (restarted near the target).
fn tick_bench(c: &mut Criterion, name: &str, model: &CgmrModel, start: &[f64]) {
    let mut controller = model.controller(start).unwrap();
    let mut state = start.to_vec();
    let mut velocity = vec![0.0; start.len()];
    c.bench_function(name, |b| {
        b.iter(|| {
            controller
                .tick(black_box(&state), 0.002, &mut velocity)
                .unwrap();
            for (x, v) in state.iter_mut().zip(&velocity) {
                *x += 0.002 * v;
            }
            if state.iter().map(|x| x.abs()).sum::<f64>() < 1.0 {
                state.copy_from_slice(start);
                controller.restart(start).unwrap();
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
