//! `platoon`: NGSIM platoons in, car-following models scored with the paper's metrics out.
//!
//! The binary is thin: it parses flags, sets up logging and progress bars, and calls the library
//! crates (`platoon-core`, `platoon-data`).

mod bench;
mod data_cmd;
mod eval;
mod models;
mod plots;
mod progress;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Platoon trajectory generation: learned and classical car-following models on recorded NGSIM
/// platoons, scored with the metrics of Lin et al. (MAE, MMaAE, AE and PMaAE of position).
#[derive(Parser, Debug)]
#[command(name = "platoon", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// Log filter (tracing's `RUST_LOG` syntax), e.g. `debug` or `platoon_data=trace`.
    #[arg(long, global = true, env = "PLATOON_LOG", default_value = "info")]
    log: String,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Inspect the data folder and convert raw NGSIM into tidy platoon files.
    #[command(subcommand)]
    Data(data_cmd::DataCommand),
    /// Generate the followers of every evaluation window with a model and score them.
    ///
    /// The leader of each 20 s window is prescribed from the record; followers 2..5 start from
    /// their recorded state and are then driven by the model alone, each from the generated state
    /// of the vehicle ahead. Writes DIR/metrics.json, DIR/trajectories.csv and SVG plots.
    Eval(eval::EvalArgs),
    /// Measure throughput (raw NGSIM parsing, offline generation) and print a table.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Where the shared data lives: `$PLATOON_DATA_DIR`, else `../shared/data`.
#[derive(clap::Args, Debug, Clone)]
pub struct DataDir {
    /// Data folder holding `platoons/` (tidy CSV) and `ngsim_raw/`.
    #[arg(long, env = "PLATOON_DATA_DIR", default_value = "../shared/data")]
    pub data_dir: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let filter = tracing_subscriber::EnvFilter::try_new(&cli.log)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_target(false).init();
    let result = match cli.command {
        Command::Data(c) => data_cmd::run(c),
        Command::Eval(a) => eval::run(a),
        Command::Bench(c) => bench::run(c),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
