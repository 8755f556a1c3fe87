//! The command line's grammar (clap derive) and the parsers of its values.

use std::ops::RangeInclusive;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Learn stable point-to-point motions from demonstrations with Contracting GMR.
///
/// Exit codes: 0 success, 1 the command failed (a file that cannot be read, is not what it
/// should be, or cannot be written; learning that fails), 2 the command line is wrong.
#[derive(Debug, Parser)]
#[command(
    name = "cgmr",
    version,
    about = "Learn stable point-to-point motions from demonstrations with Contracting GMR"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Learn a model from demonstrations in a CSV file (`demo,t,x1..xm[,v1..vm]`)
    Learn(LearnArgs),
    /// Show what a model file holds
    Inspect(InspectArgs),
    /// Roll a model out from a start and write the trajectory as CSV
    Rollout(RolloutArgs),
    /// Draw the controlled field, its regions, demonstrations and rollouts as SVG
    Plot(PlotArgs),
    /// Compare a model's reproductions with demonstrations and check convergence from a grid
    Eval(EvalArgs),
}

/// `cgmr learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// The demonstrations (CSV).
    pub demos: PathBuf,
    /// Where to write the model.
    #[arg(short, long, value_name = "MODEL")]
    pub output: PathBuf,
    /// Component counts to try, `LO..HI` (inclusive) or one count [default: 1..15].
    #[arg(long, value_name = "LO..HI", value_parser = parse_components)]
    pub components: Option<ComponentRange>,
    /// Model-selection criterion.
    #[arg(long, value_enum, default_value_t = CriterionArg::Bic)]
    pub criterion: CriterionArg,
    /// The target, comma-separated [default: the mean of the demonstrations' last points].
    #[arg(long, value_name = "X,Y,..", value_parser = parse_point, allow_hyphen_values = true)]
    pub target: Option<Point>,
    /// Matrix measure the gains are certified in.
    #[arg(long, value_enum)]
    pub measure: Option<MeasureArg>,
    /// Contraction rate the gains guarantee, in 1/(time unit of the CSV) [default: the
    /// library's].
    #[arg(long, value_name = "RATE", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// `gamma` of the activation law, in 1/(time unit) [default: the library's].
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Seed of the EM initialisation [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Train on every N-th sample of each demonstration [default: 1].
    #[arg(long, value_name = "N")]
    pub subsample: Option<usize>,
    /// Switch the controller on when the speed inside D_r falls below this fraction of the
    /// median demonstrated speed (stall handling; off by default, as in the paper).
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
    pub stall: Option<f64>,
    /// C-GMR+: no target ball, a margin around the demonstrated area (alpha 0.01) and
    /// stall handling at 5% of the median speed (`--stall` sets another threshold): the
    /// learned motion is kept to the target, with the same guarantee.
    #[arg(long)]
    pub plus: bool,
}

/// `cgmr inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The model file.
    pub model: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Rollout settings shared by `rollout`, `plot` and `eval`.
#[derive(Debug, Args, Clone)]
pub struct RolloutOptions {
    /// Time step, in the time unit of the demonstrations [default: the library's].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Integration scheme.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Euler)]
    pub integrator: IntegratorArg,
    /// Stop after this long [default: from the model's convergence certificate].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub max_time: Option<f64>,
}

/// `cgmr rollout`.
#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// The model file.
    pub model: PathBuf,
    /// Where to start, comma-separated.
    #[arg(long, value_name = "X,Y,..", value_parser = parse_point, allow_hyphen_values = true)]
    pub start: Point,
    /// Steer to this target instead of the model's.
    #[arg(long, value_name = "X,Y,..", value_parser = parse_point, allow_hyphen_values = true)]
    pub target: Option<Point>,
    /// Rollout settings.
    #[command(flatten)]
    pub rollout: RolloutOptions,
    /// Where to write `t,x1..xm,omega,region` per sample (`-` for standard output).
    #[arg(short, long, value_name = "CSV", default_value = "-")]
    pub output: PathBuf,
}

/// `cgmr plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The model file.
    pub model: PathBuf,
    /// Demonstrations to draw, with rollouts from their starts (CSV).
    #[arg(long, value_name = "CSV")]
    pub demos: PathBuf,
    /// Where to write the SVG.
    #[arg(short, long, value_name = "SVG")]
    pub output: PathBuf,
    /// Rollout settings.
    #[command(flatten)]
    pub rollout: RolloutOptions,
}

/// `cgmr eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The model file.
    pub model: PathBuf,
    /// The demonstrations to compare with (CSV).
    pub demos: PathBuf,
    /// Grid starts per side over 3x the data's bounding box (0: no grid) [default: 10 in
    /// 2-D, 5 in 3-D: the most, up to 10, with at most 128 starts].
    #[arg(long, value_name = "N")]
    pub grid: Option<usize>,
    /// Rollout settings.
    #[command(flatten)]
    pub rollout: RolloutOptions,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// A point given on the command line: finite coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Point(pub Vec<f64>);

/// An inclusive range of component counts, `1 <= lo <= hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentRange(pub RangeInclusive<usize>);

/// `--criterion`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CriterionArg {
    /// Bayesian information criterion.
    Bic,
    /// Akaike information criterion.
    Aic,
}

/// `--measure`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MeasureArg {
    /// mu_1 (column sums; certified in the l1 norm).
    L1,
    /// mu_inf (row sums; the l-infinity norm).
    Linf,
    /// mu_2 (symmetric part; the Euclidean norm).
    L2,
}

/// `--integrator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Explicit Euler.
    Euler,
    /// Classical Runge-Kutta of order 4.
    Rk4,
}

/// Parses `x,y,...`: at least one finite number.
pub fn parse_point(text: &str) -> Result<Point, String> {
    let values = text
        .split(',')
        .map(|field| {
            let field = field.trim();
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(format!("`{field}` is not a finite number")),
                Err(_) => Err(format!("`{field}` is not a number")),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Point(values))
}

/// Parses `LO..HI`, `LO..=HI` or `K`, with `1 <= LO <= HI`.
pub fn parse_components(text: &str) -> Result<ComponentRange, String> {
    let count = |s: &str| {
        s.trim()
            .parse::<usize>()
            .map_err(|_| format!("`{}` is not a component count", s.trim()))
    };
    let (lo, hi) = match text.split_once("..") {
        Some((lo, hi)) => (count(lo)?, count(hi.strip_prefix('=').unwrap_or(hi))?),
        None => {
            let k = count(text)?;
            (k, k)
        }
    };
    if lo == 0 || lo > hi {
        return Err(format!(
            "`{text}` is not a range of component counts (LO..HI with 1 <= LO <= HI)"
        ));
    }
    Ok(ComponentRange(lo..=hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_finite_number_lists() {
        assert_eq!(
            parse_point("1,-2.5, 3e2"),
            Ok(Point(vec![1.0, -2.5, 300.0]))
        );
        assert!(parse_point("1,,2").is_err());
        assert!(parse_point("1,a").unwrap_err().contains("`a`"));
        assert!(parse_point("nan").unwrap_err().contains("finite"));
        assert!(parse_point("inf,1").is_err());
        assert!(parse_point("").is_err());
    }

    #[test]
    fn component_ranges() {
        assert_eq!(parse_components("1..15"), Ok(ComponentRange(1..=15)));
        assert_eq!(parse_components("2..=4"), Ok(ComponentRange(2..=4)));
        assert_eq!(parse_components("7"), Ok(ComponentRange(7..=7)));
        for bad in ["0..3", "5..2", "a..3", "1..", "..3", "-1..2", ""] {
            assert!(parse_components(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_grammar_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
