//! `cgmr`: the command line of Contracting GMR.
//!
//! `cgmr learn demos.csv -o model.cgmr`, then `inspect`, `rollout`, `plot` and `eval` on
//! the model; `cgmr --help` for the options. Modules: [`args`] (the grammar), [`engine`]
//! (every library call), [`commands`] (one per subcommand), [`output`] (tables, numbers,
//! JSON, output files), [`plot`] (the figure), [`error`] (messages and exit codes).
#![warn(missing_docs)]

mod args;
mod commands;
mod engine;
mod error;
mod output;
mod plot;

use std::process::ExitCode;

use clap::Parser;

use crate::args::{Cli, Command};
use crate::error::CliError;

fn run(cli: &Cli) -> Result<(), CliError> {
    match &cli.command {
        Command::Learn(args) => commands::learn::run(args),
        Command::Inspect(args) => commands::inspect::run(args),
        Command::Rollout(args) => commands::rollout::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Eval(args) => commands::eval::run(args),
    }
}

fn main() -> ExitCode {
    // clap prints its own usage errors and exits with 2 (0 for --help and --version).
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            crate::output::note(&format!("error: {error}"));
            error.exit_code()
        }
    }
}
