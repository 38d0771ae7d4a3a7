//! `platoon bench …`: throughput tables, compared as ratios within one run.
//!
//! Absolute numbers vary ±30–50 % between runs on a shared machine; the ratios in one table
//! (parser vs the bare cost of reading or inflating the same bytes, batched vs per-window
//! generation) are what to compare.

use crate::models::{self, DEFAULT_VEHICLE_LENGTH};
use crate::{DataDir, PrepArgs, TrainingSplit};
use anyhow::{Context, Result, ensure};
use platoon_core::{GenerationOptions, generate};
use platoon_data::ngsim::{NgsimOptions, read_ngsim};
use platoon_data::split;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Benchmarks.
#[derive(clap::Subcommand, Debug)]
pub enum BenchCommand {
    /// The gRPC server under load from its own Rust client: S sessions × N vehicles, unary
    /// calls or one stream per session; p50/p99 round-trip latency per step and vehicle-steps/s.
    Server(Box<crate::bench_server::BenchServerArgs>),
    /// Raw-NGSIM parse throughput (MB/s of CSV text and rows/s), gzip and plain, beside the
    /// floor of merely inflating or reading the same bytes.
    Ngsim {
        /// Raw NGSIM file; default: DATA_DIR/ngsim_raw/i80_camera6_coifman_li_2017.csv.gz.
        #[arg(long)]
        input: Option<PathBuf>,
        #[command(flatten)]
        data: DataDir,
        /// Runs per row; the best is reported.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
    /// Offline generation throughput (vehicle-steps/s) on a split's training windows.
    Generate {
        /// The model.
        #[arg(long, default_value = "idm")]
        model: String,
        #[command(flatten)]
        training: TrainingSplit,
        /// Runs per row; the best is reported.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
    },
    /// Seconds per training epoch on the split's fit windows, for each burn backend.
    #[cfg(feature = "train")]
    Train {
        /// The variant trained.
        #[arg(long, default_value = "int-lstm")]
        variant: platoon_train::Variant,
        /// Epochs timed per backend (the first includes warm-up; the table reports the mean of the rest
        /// when there are several).
        #[arg(long, default_value_t = 3)]
        epochs: usize,
        #[command(flatten)]
        training: TrainingSplit,
    },
    /// Seconds per training epoch: not in this build (built without the `train` feature).
    #[cfg(not(feature = "train"))]
    Train(crate::NotBuilt),
    /// The batched LSTM inference step (µs per call for N vehicles), single-threaded, beside the
    /// measured arithmetic peak of this machine.
    Inference(crate::bench_inference::InferenceArgs),
}

/// Runs a benchmark.
pub fn run(c: BenchCommand) -> Result<()> {
    match c {
        BenchCommand::Server(a) => crate::bench_server::run(&a),
        BenchCommand::Ngsim {
            input,
            data,
            repeat,
        } => ngsim(input, &data, repeat.max(1)),
        BenchCommand::Generate {
            model,
            training: TrainingSplit { split, data, prep },
            repeat,
        } => gen_bench(&model, &split, &data, &prep, repeat.max(1)),
        #[cfg(not(feature = "train"))]
        BenchCommand::Train(_) => crate::not_built("bench train"),
        #[cfg(feature = "train")]
        BenchCommand::Train {
            variant,
            epochs,
            training: TrainingSplit { split, data, prep },
        } => train_bench(variant, epochs.max(1), &split, &data, &prep),
        BenchCommand::Inference(a) => crate::bench_inference::run(&a),
    }
}

fn best<T>(repeat: usize, mut f: impl FnMut() -> Result<T>) -> Result<(Duration, T)> {
    let mut out = None;
    let mut best = Duration::MAX;
    for _ in 0..repeat {
        let t = Instant::now();
        let v = f()?;
        best = best.min(t.elapsed());
        out = Some(v);
    }
    Ok((best, out.expect("repeat ≥ 1")))
}

fn drain(mut r: impl Read) -> std::io::Result<u64> {
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        match r.read(&mut buf)? {
            0 => return Ok(n),
            k => n += k as u64,
        }
    }
}

fn ngsim(input: Option<PathBuf>, data: &DataDir, repeat: usize) -> Result<()> {
    let input = input.unwrap_or_else(|| {
        data.data_dir
            .join("ngsim_raw/i80_camera6_coifman_li_2017.csv.gz")
    });
    let gz = std::fs::read(&input).with_context(|| format!("reading {}", input.display()))?;
    let compressed = gz.len() as u64;
    let is_gz = gz.starts_with(&[0x1f, 0x8b]);
    // A plain copy in the system temp folder, to time parsing without inflate.
    let tmp = tempfile_path(&input);
    let plain_len = if is_gz {
        let mut f =
            std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        std::io::copy(&mut flate2::read::MultiGzDecoder::new(&gz[..]), &mut f)?
    } else {
        std::fs::copy(&input, &tmp)?
    };
    let result = (|| -> Result<()> {
        let rows = read_ngsim(&tmp, &NgsimOptions::default(), None)?
            .stats
            .rows_read;
        println!(
            "input: {} ({:.1} MB on disk, {:.1} MB of CSV, {} rows); best of {repeat}\n",
            input.display(),
            compressed as f64 / 1e6,
            plain_len as f64 / 1e6,
            rows
        );
        println!(
            "{:<34} {:>9} {:>10} {:>12} {:>9}",
            "operation", "seconds", "CSV MB/s", "rows/s", "vs floor"
        );
        let row = |name: &str, d: Duration, floor: Option<Duration>| {
            let s = d.as_secs_f64();
            println!(
                "{:<34} {:>9.3} {:>10.1} {:>12.0} {:>9}",
                name,
                s,
                plain_len as f64 / 1e6 / s,
                rows as f64 / s,
                floor.map_or("floor".to_string(), |f| format!(
                    "{:.2}×",
                    s / f.as_secs_f64()
                ))
            );
        };
        let (read_floor, _) = best(repeat, || Ok(drain(std::fs::File::open(&tmp)?)?))?;
        row("read plain CSV bytes, page cache", read_floor, None);
        let (parse_plain, _) = best(repeat, || {
            Ok(read_ngsim(&tmp, &NgsimOptions::default(), None)?)
        })?;
        row("read_ngsim, plain CSV", parse_plain, Some(read_floor));
        if is_gz {
            let (inflate, _) = best(repeat, || {
                Ok(drain(flate2::read::MultiGzDecoder::new(
                    std::fs::File::open(&input)?,
                ))?)
            })?;
            row("inflate gzip only", inflate, None);
            let (parse_gz, _) = best(repeat, || {
                Ok(read_ngsim(&input, &NgsimOptions::default(), None)?)
            })?;
            row("read_ngsim, gzip", parse_gz, Some(inflate));
        }
        Ok(())
    })();
    let _ = std::fs::remove_file(&tmp);
    result
}

fn tempfile_path(input: &Path) -> PathBuf {
    let stem = input
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("ngsim")
        .trim_end_matches(".gz");
    std::env::temp_dir().join(format!("platoon-bench-{}-{stem}", std::process::id()))
}

fn gen_bench(
    model: &str,
    split_name: &str,
    data: &DataDir,
    prep: &PrepArgs,
    repeat: usize,
) -> Result<()> {
    let model = models::load(model)?;
    let sp = split::load_split(&data.data_dir, split_name, &prep.split_options()?)?;
    let windows = &sp.train;
    ensure!(
        !windows.is_empty(),
        "split {split_name} has no training windows"
    );
    let opts = GenerationOptions {
        default_length: DEFAULT_VEHICLE_LENGTH,
    };
    let vsteps = windows
        .iter()
        .map(|w| (w.vehicles() - 1) * (w.samples() - 1))
        .sum::<usize>() as f64;
    println!(
        "model {}: {} training windows of split {split_name}, {} vehicle-steps per pass; best of {repeat}\n",
        model.name(),
        windows.len(),
        vsteps
    );
    println!(
        "{:<40} {:>10} {:>16} {:>8}",
        "mode", "seconds", "vehicle-steps/s", "ratio"
    );
    let (batched, _) = best(repeat, || Ok(generate(model.as_ref(), windows, opts)?))?;
    let (single, _) = best(repeat, || {
        for w in windows {
            generate(model.as_ref(), std::slice::from_ref(w), opts)?;
        }
        Ok(())
    })?;
    for (name, d) in [
        ("batched: all windows in one call per step", batched),
        ("per window: one call per window and step", single),
    ] {
        println!(
            "{:<40} {:>10.4} {:>16.0} {:>7.2}×",
            name,
            d.as_secs_f64(),
            vsteps / d.as_secs_f64(),
            d.as_secs_f64() / batched.as_secs_f64()
        );
    }
    Ok(())
}

#[cfg(feature = "train")]
fn train_bench(
    variant: platoon_train::Variant,
    epochs: usize,
    split_name: &str,
    data: &DataDir,
    prep: &PrepArgs,
) -> Result<()> {
    use platoon_train::{Backend, TrainConfig};
    let sp = split::load_split(&data.data_dir, split_name, &prep.split_options()?)?;
    ensure!(
        !sp.fit.is_empty(),
        "split {split_name} has no training windows"
    );
    println!(
        "{variant}: {} fit windows × {} followers × {} steps per epoch (unrolled BPTT), {epochs} epochs per backend\n",
        sp.fit.len(),
        sp.fit[0].vehicles() - 1,
        sp.fit[0].samples() - 1
    );
    println!(
        "{:<10} {:>14} {:>16} {:>8}",
        "backend", "first epoch s", "later epochs s", "ratio"
    );
    let mut rows = Vec::new();
    for backend in Backend::ALL {
        let cfg = TrainConfig {
            epochs,
            backend,
            ..TrainConfig::new(variant)
        };
        let trained = platoon_train::train(&cfg, &sp.fit, &[], &mut |_| {})?;
        let first = trained.log[0].seconds;
        let rest: Vec<f64> = trained.log[1..].iter().map(|e| e.seconds).collect();
        let later = if rest.is_empty() {
            first
        } else {
            rest.iter().sum::<f64>() / rest.len() as f64
        };
        rows.push((backend, first, later));
    }
    let base = rows[0].2;
    for (b, first, later) in rows {
        println!(
            "{:<10} {:>14.2} {:>16.2} {:>7.2}×",
            b.name(),
            first,
            later,
            later / base
        );
    }
    Ok(())
}
