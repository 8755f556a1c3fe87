//! `cgmr learn demos.csv -o model.cgmr`: learn, save, and print the learn report.

use std::time::Duration;

use cgmr::prelude::*;
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::LearnArgs;
use crate::engine::{self, LearnSettings};
use crate::error::CliError;
use crate::output::{Table, millis, number, point, print};

/// Runs `cgmr learn`.
pub fn run(args: &LearnArgs) -> Result<(), CliError> {
    let named = engine::read_demos(&args.demos)?;
    let demos = engine::unnamed(&named);
    let dim = demos.first().map_or(0, Demonstration::dim);
    if let Some(target) = &args.target
        && target.0.len() != dim
    {
        return Err(CliError::usage(format!(
            "--target has {} coordinates, but the demonstrations are {dim}-dimensional",
            target.0.len()
        )));
    }
    let settings = LearnSettings {
        components: args.components.as_ref().map(|c| c.0.clone()),
        criterion: Some(args.criterion),
        target: args.target.as_ref().map(|t| t.0.clone()),
        measure: args.measure,
        rate: args.rate,
        gamma: args.gamma,
        seed: args.seed,
        subsample: args.subsample,
        stall: args.stall,
        plus: args.plus,
    };
    let config = engine::learn_config(&settings).map_err(|e| CliError::usage(e.to_string()))?;
    let samples: usize = demos.iter().map(Demonstration::len).sum();
    print(&format!(
        "read {} demonstrations ({dim}-D, {samples} samples) from {}\n",
        demos.len(),
        args.demos.display()
    ))?;

    // A progress bar over the K sweep (drawn only when standard error is a terminal),
    // advanced by learning after each K.
    let (lo, hi) = (*config.components().start(), *config.components().end());
    let bar = ProgressBar::new((hi + 1 - lo) as u64)
        .with_style(
            ProgressStyle::with_template("{bar:30} K {pos}/{len} {msg} [{elapsed}]")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        )
        .with_message(format!("fitting mixtures for K = {lo}..{hi}"));
    bar.enable_steady_tick(Duration::from_millis(100));
    let learned = engine::learn(&config, &demos, &mut |score| {
        bar.set_position((score.n_components + 1 - lo) as u64);
    });
    bar.finish_and_clear();
    let (model, report) = learned.map_err(CliError::library("learning"))?;

    model.save(&args.output).map_err(|e| CliError::WriteModel {
        path: args.output.clone(),
        source: Box::new(e.into()),
    })?;
    let criterion = engine::criterion(Some(args.criterion));
    print(&report_text(&model, &report, criterion))?;
    if let Some(warning) = largest_k_warning(&report) {
        crate::output::note(&format!("warning: {warning}"));
    }
    print(&format!("wrote {}\n", args.output.display()))
}

/// The learn report: the sweep's scores, the choice, the gains, the timings.
fn report_text(model: &CgmrModel, report: &LearnReport, criterion: Criterion) -> String {
    let name = match criterion {
        Criterion::Aic => "AIC",
        _ => "BIC",
    };
    let mut table = Table::new(&["", "K", "BIC", "AIC", "log-lik/sample", "EM iterations"]);
    for s in &report.scores {
        table.row(vec![
            if s.n_components == report.n_components {
                "*".into()
            } else {
                String::new()
            },
            s.n_components.to_string(),
            number(s.bic),
            number(s.aic),
            number(s.mean_log_likelihood),
            format!(
                "{}{}",
                s.iterations,
                if s.converged { "" } else { " (not converged)" }
            ),
        ]);
    }
    let gains = model.gains().config();
    let t = &report.timings;
    format!(
        "model selection by {name} on {} training samples:\n{}\
         chosen K = {}\n\
         gains: {}, certified contraction rate {} 1/s (prescribed {})\n\
         target: {}\n\
         timings: selection {}, regression {}, area {}, gains {}, total {}\n",
        report.n_samples,
        table.render(2),
        report.n_components,
        gains.measure(),
        number(report.certified_rate),
        number(gains.rate()),
        point(model.target()),
        millis(t.selection),
        millis(t.regression),
        millis(t.area),
        millis(t.gains),
        millis(t.total),
    )
}

/// A warning when the chosen K is the largest tried: the criterion may still fall beyond.
fn largest_k_warning(report: &LearnReport) -> Option<String> {
    let largest = report.largest_tried;
    let smallest = report.scores.iter().map(|s| s.n_components).min()?;
    report.best_is_largest_tried.then(|| {
        format!(
            "the chosen K = {largest} is the largest tried; the criterion may improve beyond \
             it: widen the range, e.g. --components {smallest}..{}",
            2 * largest
        )
    })
}
