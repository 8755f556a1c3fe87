//! `cgmr rollout model.cgmr --start x,y -o traj.csv`: one rollout as CSV.

use std::io::Write;

use crate::args::RolloutArgs;
use crate::commands::check_dim;
use crate::engine::{self, RolloutRecord};
use crate::error::CliError;
use crate::output::{self, number, point};

/// Runs `cgmr rollout`.
pub fn run(args: &RolloutArgs) -> Result<(), CliError> {
    let mut model = engine::load_model(&args.model)?;
    check_dim("--start", &args.start.0, &model)?;
    if let Some(target) = &args.target {
        check_dim("--target", &target.0, &model)?;
        model = model
            .with_target(target.0.clone())
            .map_err(|e| CliError::library("steering to --target")(e.into()))?;
    }
    let config = engine::rollout_config(&args.rollout, &model)
        .map_err(|e| CliError::usage(e.to_string()))?;
    let record = engine::rollout(&model, &args.start.0, &config)
        .map_err(CliError::library("the rollout"))?;
    let mut out = output::create(&args.output)?;
    write_csv(&record, &mut out)
        .and_then(|()| out.flush())
        .map_err(CliError::write(&args.output))?;
    let t = &record.trajectory;
    crate::output::note(&format!(
        "{:?} after {} s ({} samples) at {}, target {}",
        t.outcome(),
        number(t.duration()),
        t.len(),
        point(t.last()),
        point(model.target()),
    ));
    Ok(())
}

/// `t,x1..xm,omega,region`, one row per sample, numbers in their shortest exact form.
fn write_csv(record: &RolloutRecord, out: &mut dyn Write) -> std::io::Result<()> {
    let t = &record.trajectory;
    let mut header = String::from("t");
    for c in 1..=t.dim() {
        header.push_str(&format!(",x{c}"));
    }
    writeln!(out, "{header},omega,region")?;
    let mut row = String::new();
    for i in 0..t.len() {
        row.clear();
        row.push_str(&t.times()[i].to_string());
        for x in t.position(i) {
            row.push(',');
            row.push_str(&x.to_string());
        }
        row.push_str(&format!(
            ",{},{}",
            record.omegas[i],
            engine::region_name(record.regions[i])
        ));
        writeln!(out, "{row}")?;
    }
    Ok(())
}
