//! `platoon`: NGSIM platoons in, car-following models trained, scored with the paper's metrics
//! and served to simulators over gRPC.
//!
//! The binary is thin: it parses flags, sets up logging and progress bars, chooses backends and
//! runtimes, and calls the library crates (`platoon-core`, `platoon-data`, `platoon-model`,
//! `platoon-train`, `platoon-server`).

mod bench;
mod bench_inference;
mod bench_server;
mod calibrate_cmd;
#[cfg(feature = "train")]
mod cross_data;
mod data_cmd;
mod eval;
#[cfg(feature = "train")]
mod experiment;
mod health_cmd;
mod model_cmd;
mod models;
mod plots;
mod progress;
mod safety_cmd;
mod score_cmd;
mod serve_cmd;
#[cfg(feature = "train")]
mod train_cmd;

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
    /// Log format on stderr: `text` for people, `json` (one object per line) for log collectors.
    #[arg(long, global = true, env = "PLATOON_LOG_FORMAT", default_value = "text", value_parser = ["text", "json"])]
    log_format: String,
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
    /// Score trajectories produced elsewhere (SUMO, another simulator) with the paper's metrics.
    ///
    /// Reads a CSV of recorded and generated positions per window, vehicle and sample (the
    /// bridge's trajectories.csv), prints MAE, MMaAE, per-window and per-follower errors as JSON.
    Score(score_cmd::ScoreArgs),
    /// Train an LSTM variant (Algorithms 1 and 2 with scheduled sampling) and save a checkpoint.
    ///
    /// Uses the fit part of the split's training windows; selects the epoch by closed-loop MAE on
    /// the validation part; never looks at the evaluation windows.
    #[cfg(feature = "train")]
    Train(Box<train_cmd::TrainArgs>),
    /// Train an LSTM variant: not in this build (built without the `train` feature, which links
    /// burn); rebuild with `cargo build --release --features train`.
    #[cfg(not(feature = "train"))]
    Train(NotBuilt),
    /// Reproduce the paper's tables: train every row over several seeds, evaluate, write a
    /// markdown table beside the paper's numbers, and the plots.
    #[cfg(feature = "train")]
    #[command(subcommand)]
    Experiment(experiment::ExperimentCommand),
    /// Reproduce the paper's tables: not in this build (built without the `train` feature);
    /// rebuild with `cargo build --release --features train`.
    #[cfg(not(feature = "train"))]
    Experiment(NotBuilt),
    /// Serve a model over gRPC to simulators (SUMO through the bridge, or any gRPC client).
    ///
    /// One session per simulation; once per simulation step the client sends every vehicle it
    /// drives (columnar arrays) and gets one acceleration each; the server keeps each vehicle's
    /// LSTM state. gRPC health and reflection are on; Prometheus metrics on --metrics-listen.
    /// The contract: proto/platoon/v1/car_following.proto. Stops gracefully on SIGINT/SIGTERM.
    Serve(Box<serve_cmd::ServeArgs>),
    /// Ask a server's gRPC health (`grpc.health.v1.Health/Check`): prints SERVING, NOT_SERVING,
    /// SERVICE_UNKNOWN or UNREACHABLE; exit 0 only when SERVING.
    ///
    /// What the server image's HEALTHCHECK and compose's healthcheck run. No token is needed
    /// (health is open on an authenticated server).
    Health(health_cmd::HealthArgs),
    /// Would the drop-in frame have changed what real drivers did? Every follower step of the
    /// recorded platoons, as if the record were the model's command, through the server's full
    /// frame (vType limits, safe speed behind the leader, bumper gap at the end of the step):
    /// the share changed, per source and by the limit that bound.
    SafetyAudit(Box<safety_cmd::SafetyAuditArgs>),
    /// Fit IDM's parameters (a, b, v0, s0, T; δ = 4) to a split's training windows by
    /// minimising the closed-loop platoon-generation MAE (Nelder–Mead, bounds from the
    /// literature, seeded restarts chosen on the validation windows); writes a model folder that
    /// `--model` accepts and `platoon serve` serves.
    Calibrate(Box<calibrate_cmd::CalibrateArgs>),
    /// Checkpoint tools: record a checkpoint's operating domain.
    #[command(subcommand)]
    Model(model_cmd::ModelCommand),
    /// Measure throughput (raw NGSIM parsing, offline generation, inference, the gRPC server)
    /// and print a table.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// The arguments of a command this binary was built without; it answers with how to get it.
#[derive(clap::Args, Debug)]
pub struct NotBuilt {
    /// Whatever was passed; ignored.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    args: Vec<String>,
}

/// The error for a command left out of this build.
pub fn not_built(command: &str) -> anyhow::Result<()> {
    anyhow::bail!(
        "`platoon {command}` needs training support, which this binary was built without (it links \
         burn); rebuild with `cargo build --release --features train` (or `cargo install --path \
         crates/cli --features train`)"
    )
}

/// Where the shared data lives: `$PLATOON_DATA_DIR`, else `../shared/data`.
#[derive(clap::Args, Debug, Clone)]
pub struct DataDir {
    /// Data folder holding `platoons/` (tidy CSV) and `ngsim_raw/`.
    #[arg(long, env = "PLATOON_DATA_DIR", default_value = "../shared/data")]
    pub data_dir: PathBuf,
}

impl DataDir {
    /// Loads split `name` from this folder, the error naming both.
    pub fn load_split(
        &self,
        name: &str,
        opts: &platoon_data::split::SplitOptions,
    ) -> anyhow::Result<platoon_data::split::Split> {
        use anyhow::Context;
        platoon_data::split::load_split(&self.data_dir, name, opts)
            .with_context(|| format!("loading split `{name}` from {}", self.data_dir.display()))
    }
}

/// The split a fitting command reads (`platoon train`, `calibrate`, `experiment`), with the data
/// folder and the preparation.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct TrainingSplit {
    /// The split: its fit windows are fitted on, its validation windows choose (an epoch, a
    /// restart), its evaluation windows are only ever scored (`platoon data summary` lists the
    /// splits).
    #[arg(long, default_value = "i80-lane2")]
    pub(crate) split: String,
    #[command(flatten)]
    pub(crate) data: DataDir,
    #[command(flatten)]
    pub(crate) prep: PrepArgs,
}

/// Which evaluation windows a command reads: a named split's, or a user's own tidy data
/// (`platoon eval`, `platoon data windows`).
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct WindowSource {
    /// The named split whose evaluation windows are used (`platoon data summary` lists every
    /// split with its description and counts).
    #[arg(long, default_value = "i80-lane2", conflicts_with = "data_path")]
    pub(crate) split: String,
    /// Your own data instead of a split: a tidy platoon file (.csv or .csv.gz, the columns of
    /// `platoon data summary`'s format) or a folder of them. Every span becomes 20 s windows
    /// (non-overlapping); any native rate is resampled to --dt (positions at t0 + k·dt,
    /// interpolated linearly where dt is not a whole number of samples).
    #[arg(long = "data", id = "data_path", value_name = "PATH")]
    pub(crate) data_path: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) data: DataDir,
    #[command(flatten)]
    pub(crate) prep: PrepArgs,
}

impl WindowSource {
    /// Loads the split (or the user's data), with a spinner; the error names the source.
    pub(crate) fn load(&self) -> anyhow::Result<platoon_data::split::Split> {
        use anyhow::Context;
        let opts = self.prep.split_options()?;
        let (what, sp) = match &self.data_path {
            Some(path) => {
                let spin = progress::spinner(&format!("loading {}", path.display()));
                let sp = platoon_data::split::load_path(path, &opts)
                    .with_context(|| format!("loading platoons from {}", path.display()));
                (spin, sp)
            }
            None => {
                let spin = progress::spinner(&format!("loading split {}", self.split));
                (spin, self.data.load_split(&self.split, &opts))
            }
        };
        what.finish_and_clear();
        sp
    }
}

/// How recorded spans become windows (shared by every command that reads a split).
#[derive(clap::Args, Debug, Clone)]
pub struct PrepArgs {
    /// Decision interval dt, seconds; 10 Hz data is decimated to it and speeds become backward
    /// differences of positions at dt (the paper: 0.5 s).
    #[arg(long, default_value_t = 0.5)]
    pub dt: f64,
    /// Window length, seconds (the paper: 20 s, i.e. 41 samples at 0.5 s).
    #[arg(long, default_value_t = 20.0)]
    pub window: f64,
    /// Stride between training windows, seconds (evaluation windows never overlap).
    #[arg(long, default_value_t = 2.0)]
    pub train_stride: f64,
    /// Smooth positions with a centred moving average this many seconds wide before resampling
    /// (default: off; backward differences over dt already average dt/0.1 s intervals).
    #[arg(long)]
    pub smooth: Option<f64>,
}

impl PrepArgs {
    /// The split options these flags describe, validated.
    pub fn split_options(&self) -> anyhow::Result<platoon_data::split::SplitOptions> {
        use platoon_core::Seconds;
        anyhow::ensure!(
            self.dt > 0.0 && self.dt.is_finite(),
            "--dt must be a positive number of seconds"
        );
        anyhow::ensure!(self.window >= self.dt, "--window must be at least --dt");
        anyhow::ensure!(self.train_stride > 0.0, "--train-stride must be positive");
        if let Some(s) = self.smooth {
            anyhow::ensure!(
                s > 0.0 && s.is_finite(),
                "--smooth must be a positive number of seconds"
            );
        }
        let samples = (self.window / self.dt).round() as usize + 1;
        Ok(platoon_data::split::SplitOptions {
            prepare: platoon_data::prepare::PrepareOptions {
                dt: Seconds(self.dt),
                window_samples: samples,
                smoothing: self.smooth.map(Seconds),
            },
            eval_stride: Seconds(self.window),
            train_stride: Seconds(self.train_stride),
        })
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let filter = tracing_subscriber::EnvFilter::try_new(&cli.log)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let fmt = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        // Colour codes only for a person at a terminal: in a log file or a collector they are
        // noise (and an escape sequence is no part of a log line).
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()));
    if cli.log_format == "json" {
        fmt.json().init();
    } else {
        fmt.init();
    }
    let result = match cli.command {
        Command::Data(c) => data_cmd::run(c),
        Command::Eval(a) => eval::run(a),
        Command::Score(a) => score_cmd::run(&a),
        Command::Bench(c) => bench::run(c),
        Command::Model(c) => model_cmd::run(c),
        Command::Calibrate(a) => calibrate_cmd::run(&a),
        #[cfg(feature = "train")]
        Command::Train(a) => train_cmd::run(&a),
        #[cfg(feature = "train")]
        Command::Experiment(c) => experiment::run(c),
        #[cfg(not(feature = "train"))]
        Command::Train(_) => not_built("train"),
        #[cfg(not(feature = "train"))]
        Command::Experiment(_) => not_built("experiment"),
        Command::Serve(a) => serve_cmd::run(&a),
        Command::SafetyAudit(a) => safety_cmd::run(&a),
        Command::Health(a) => match health_cmd::run(&a) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
