//! `cgmr eval model.cgmr demos.csv [--json]`: reproduction metrics and grid convergence.

use crate::args::EvalArgs;
use crate::engine::{self, Evaluation, MAX_GRID_STARTS};
use crate::error::CliError;
use crate::output::{Table, number, point, print, print_json};

/// Runs `cgmr eval`.
pub fn run(args: &EvalArgs) -> Result<(), CliError> {
    let model = engine::load_model(&args.model)?;
    let demos = engine::read_demos(&args.demos)?;
    if let Some(d) = demos.iter().find(|d| d.demonstration.dim() != model.dim()) {
        return Err(CliError::usage(format!(
            "demonstration `{}` is {}-dimensional, but the model is {}-dimensional",
            d.id,
            d.demonstration.dim(),
            model.dim()
        )));
    }
    let per_side = args
        .grid
        .unwrap_or_else(|| engine::default_grid(model.dim()));
    if engine::starts(per_side, model.dim()).is_none_or(|s| s > MAX_GRID_STARTS) {
        return Err(CliError::usage(format!(
            "--grid {per_side} gives more than {MAX_GRID_STARTS} starts in {} dimensions",
            model.dim()
        )));
    }
    let config = engine::rollout_config(&args.rollout, &model)
        .map_err(|e| CliError::usage(e.to_string()))?;
    let evaluation = engine::evaluate(&model, &demos, &config, per_side)
        .map_err(CliError::library("the evaluation"))?;
    if args.json {
        print_json(&evaluation)
    } else {
        print(&text(&evaluation))
    }
}

fn text(e: &Evaluation) -> String {
    let mut table = Table::new(&[
        "demo",
        "area",
        "DTWD",
        "SEA",
        "V_e",
        "converged",
        "duration",
    ]);
    for d in &e.demos {
        table.row(vec![
            d.demo.clone(),
            number(d.area),
            number(d.dtwd),
            number(d.sea),
            number(d.velocity_error),
            if d.converged { "yes" } else { "no" }.to_owned(),
            number(d.duration),
        ]);
    }
    let mut out = format!(
        "reproductions from the demonstrations' starts:\n{}V_e over all demonstrations: {}\n",
        table.render(2),
        number(e.velocity_error)
    );
    match &e.grid {
        None => out.push_str("grid: not run (--grid 0)\n"),
        Some(g) => {
            out.push_str(&format!(
                "grid: {}/{} starts converged ({} per side over 3x the data's bounding box, tolerance {})\n",
                g.converged,
                g.starts,
                g.per_side,
                number(g.tolerance)
            ));
            for (start, end) in g.failures.iter().take(10) {
                out.push_str(&format!(
                    "  from {} stopped at {}\n",
                    point(start),
                    point(end)
                ));
            }
        }
    }
    out
}
