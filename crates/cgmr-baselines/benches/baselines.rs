//! Learning times of SEDS and CLF, and the CLF-DM field's evaluation, on synthetic data.

use cgmr_baselines::{ClfConfig, ClfDmField, Objective, SedsConfig};
use cgmr_core::VectorField;
use cgmr_data::Demonstration;
use cgmr_data::synthetic::SyntheticConfig;
use cgmr_gmm::EmConfig;
use criterion::{Criterion, criterion_group, criterion_main};

fn demos() -> Vec<Demonstration> {
    SyntheticConfig::builder()
        .samples(100)
        .dt(0.03)
        .scale(10.0)
        .build()
        .unwrap()
        .generate()
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let demos = demos();
    let data = cgmr_data::joint_matrix(&demos).unwrap();
    let (em, _) = EmConfig::builder(5).build().unwrap().fit(4, &data).unwrap();
    let mut group = c.benchmark_group("learn");
    group.sample_size(10);
    for objective in [Objective::Likelihood, Objective::Mse] {
        let config = SedsConfig::builder().objective(objective).build().unwrap();
        group.bench_function(format!("seds_{objective:?}_k5"), |b| {
            b.iter(|| config.learn(&demos, &em).unwrap())
        });
    }
    for parts in [0, 3] {
        let config = ClfConfig::builder()
            .asymmetric_parts(parts)
            .build()
            .unwrap();
        group.bench_function(format!("clf{parts}"), |b| {
            b.iter(|| config.learn(&demos).unwrap())
        });
    }
    group.finish();
    // A fixed budget of L-BFGS iterations at the component count LASA's BIC picks (13-15):
    // the time of the objective and its gradient, whatever the optimiser's stopping point.
    let (em15, _) = EmConfig::builder(15)
        .build()
        .unwrap()
        .fit(4, &data)
        .unwrap();
    let mut group = c.benchmark_group("seds_30_iterations");
    group.sample_size(10);
    for objective in [Objective::Likelihood, Objective::Mse] {
        let config = SedsConfig::builder()
            .objective(objective)
            .max_iter(30)
            .build()
            .unwrap();
        group.bench_function(format!("{objective:?}_k15"), |b| {
            b.iter(|| config.learn(&demos, &em15).unwrap())
        });
    }
    group.finish();
    let config = ClfConfig::builder().asymmetric_parts(3).build().unwrap();
    let (energy, report) = config.learn(&demos).unwrap();
    let field = ClfDmField::new(em.regression(2).unwrap(), energy, report.correction).unwrap();
    let mut scratch = field.scratch();
    let mut out = [0.0; 2];
    c.bench_function("clfdm_velocity_k5", |b| {
        b.iter(|| field.velocity(std::hint::black_box(&[3.0, -4.0]), &mut out, &mut scratch))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
