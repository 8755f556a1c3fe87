//! Developer commands for the cgmr workspace.
mod bench_lasa;
mod fetch_lasa;
mod figures;
mod lasa_dir;
mod peer_gmm;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `cargo xtask <command>`: developer and benchmark commands.
#[derive(Debug, Parser)]
#[command(name = "cargo xtask", about)]
struct Cli {
    #[command(subcommand)]
    command: Task,
}

/// One variant per command, one module per command.
#[derive(Debug, Subcommand)]
enum Task {
    /// Our EM + BIC sweep against scikit-learn's on the LASA motions, interleaved motion by
    /// motion (installs scikit-learn into target/peer-venv when needed).
    PeerGmm(peer_gmm::Args),
    /// Every peer in one run and one table: the BIC sweep against scikit-learn and
    /// linfa-clustering, GMR prediction against the `gmr` package and NumPy (installs the
    /// Python peers into target/peer-venv and builds xtask/peers/linfa when needed).
    Peers(peer_gmm::peers::Args),
    /// The LASA benchmark of docs/benchmark.md: table, JSON and figures in --out.
    BenchLasa(bench_lasa::BenchLasaArgs),
    /// Download the LASA dataset into datasets/lasa/ (or import it with --from DIR|ZIP).
    FetchLasa(fetch_lasa::FetchLasaArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Task::PeerGmm(args) => peer_gmm::run(args).map_err(|e| e.to_string()),
        Task::Peers(args) => peer_gmm::peers::run(args).map_err(|e| e.to_string()),
        Task::BenchLasa(args) => bench_lasa::run(args).map_err(|e| e.to_string()),
        Task::FetchLasa(args) => fetch_lasa::run(args).map_err(|e| e.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
