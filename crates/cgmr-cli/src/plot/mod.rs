//! `cgmr plot model.cgmr --demos demos.csv -o field.svg`: the controlled field, `D_r` and
//! `B_r`, the demonstrations and rollouts from their starts; in 3-D and above the three
//! planes of the first three coordinates side by side.

mod draw;
mod geometry;

use crate::args::PlotArgs;
use crate::engine;
use crate::error::CliError;

/// Runs `cgmr plot`.
pub fn run(args: &PlotArgs) -> Result<(), CliError> {
    let model = engine::load_model(&args.model)?;
    let named = engine::read_demos(&args.demos)?;
    let demos = engine::unnamed(&named);
    if let Some(d) = named.iter().find(|d| d.demonstration.dim() != model.dim()) {
        return Err(CliError::usage(format!(
            "demonstration `{}` is {}-dimensional, but the model is {}-dimensional",
            d.id,
            d.demonstration.dim(),
            model.dim()
        )));
    }
    let planes = geometry::planes(model.dim());
    if planes.is_empty() {
        return Err(CliError::usage(
            "plot draws planes: the model needs at least 2 dimensions",
        ));
    }
    let config = engine::rollout_config(&args.rollout, &model)
        .map_err(|e| CliError::usage(e.to_string()))?;
    let rollouts = demos
        .iter()
        .map(|d| engine::rollout(&model, d.start(), &config).map(|r| r.trajectory))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::library("a rollout"))?;
    // The regions depend on the start (B_r's radius): take the first demonstration's.
    let ball_start = demos.first().map_or(model.target(), |d| d.start());
    let panels = planes
        .into_iter()
        .map(|axes| geometry::panel(&model, ball_start, &demos, &rollouts, axes))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::library("the plot"))?;
    let title = format!(
        "{}: C-GMR, {}-D, K = {}, with {}",
        args.model.display(),
        model.dim(),
        model.gmr().n_components(),
        args.demos.display()
    );
    let svg = draw::svg(&panels, &title).map_err(|message| CliError::Draw {
        path: args.output.clone(),
        message,
    })?;
    std::fs::write(&args.output, svg).map_err(CliError::write(&args.output))?;
    crate::output::note(&format!("wrote {}", args.output.display()));
    Ok(())
}
