//! `cgmr inspect model.cgmr [--json]`: what a model file holds.

use cgmr::prelude::*;
use serde::Serialize;

use crate::args::InspectArgs;
use crate::engine;
use crate::error::CliError;
use crate::output::{Table, number, point, print, print_json};

/// What `inspect` shows (and `--json` prints).
#[derive(Debug, Serialize)]
struct ModelSummary {
    dim: usize,
    n_components: usize,
    measure: String,
    gain_rule: String,
    prescribed_rate: f64,
    certified_rate: f64,
    target: Vec<f64>,
    gamma: f64,
    t_max: f64,
    ball_fraction: f64,
    stall_speed: Option<f64>,
    alpha: f64,
    max_stable_dt: Option<f64>,
    components: Vec<ComponentSummary>,
}

#[derive(Debug, Serialize)]
struct ComponentSummary {
    weight: f64,
    mean: Vec<f64>,
    /// `ln delta^k`; `None` when the component won no training point.
    log_threshold: Option<f64>,
}

fn summary(model: &CgmrModel) -> ModelSummary {
    let gmr = model.gmr();
    let gains = model.gains().config();
    let activation = model.activation();
    let dt = model.max_stable_dt();
    ModelSummary {
        dim: model.dim(),
        n_components: gmr.n_components(),
        measure: gains.measure().to_string(),
        gain_rule: match gains.rule() {
            GainRule::Minimal => "minimal".to_owned(),
            GainRule::Paper { p } => format!("paper (p = {p})"),
        },
        prescribed_rate: gains.rate(),
        certified_rate: model.certified_rate(),
        target: model.target().to_vec(),
        gamma: activation.gamma,
        t_max: activation.t_max,
        ball_fraction: activation.ball_fraction,
        stall_speed: activation.stall_speed,
        alpha: model.area().alpha(),
        max_stable_dt: dt.is_finite().then_some(dt),
        components: (0..gmr.n_components())
            .map(|k| ComponentSummary {
                weight: gmr.weights()[k],
                mean: gmr.input_mean(k).to_vec(),
                log_threshold: model.area().log_thresholds()[k],
            })
            .collect(),
    }
}

/// Runs `cgmr inspect`.
pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    let model = engine::load_model(&args.model)?;
    let s = summary(&model);
    if args.json {
        return print_json(&s);
    }
    let mut table = Table::new(&["k", "weight", "mean position", "ln delta"]);
    for (k, c) in s.components.iter().enumerate() {
        table.row(vec![
            (k + 1).to_string(),
            number(c.weight),
            point(&c.mean),
            c.log_threshold.map_or_else(|| "none".to_owned(), number),
        ]);
    }
    let stall = s.stall_speed.map_or_else(
        || "off (the paper's rule)".to_owned(),
        |v| format!("below speed {}", number(v)),
    );
    print(&format!(
        "{}: C-GMR model, {}-D, K = {} components\n\
         gains: {}, {} rule, prescribed rate {} 1/s, certified rate {} 1/s\n\
         target: {}\n\
         activation: gamma {} 1/s, t_max {} s, B_r radius {}% of the start's distance to the target, stall handling {}\n\
         explicit Euler keeps the contraction for dt <= {} s\n\
         demonstration area (alpha = {}), per component:\n{}",
        args.model.display(),
        s.dim,
        s.n_components,
        s.measure,
        s.gain_rule,
        number(s.prescribed_rate),
        number(s.certified_rate),
        point(&s.target),
        number(s.gamma),
        number(s.t_max),
        number(100.0 * s.ball_fraction),
        stall,
        s.max_stable_dt.map_or_else(|| "any".to_owned(), number),
        number(s.alpha),
        table.render(2),
    ))
}
