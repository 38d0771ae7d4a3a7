//! `platoon data …`: inspect the data folder, convert raw NGSIM.

use crate::{DataDir, PrepArgs, WindowSource, progress};
use anyhow::{Context, Result, ensure};
use platoon_core::Seconds;
use platoon_data::extract::{ExtractOptions, extract_spans};
use platoon_data::ngsim::{NgsimOptions, read_ngsim};
use platoon_data::split;
use std::path::PathBuf;

/// Data subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum DataCommand {
    /// Spans, windows and vehicles per source, and per split (train / evaluation).
    Summary {
        #[command(flatten)]
        data: DataDir,
        #[command(flatten)]
        prep: PrepArgs,
    },
    /// Find platoons in raw NGSIM and write them in the tidy platoon format.
    ///
    /// A platoon is a chain of N vehicles in one lane in which, at every 10 Hz frame, each
    /// follower's `Preceding` is the vehicle ahead, every member is observed and nobody changes
    /// lane, lasting at least T seconds (first to last sample). Reads the per-period 18-column
    /// files and the data portal's combined export of all sites (choose one with --location).
    ExtractNgsim(ExtractArgs),
    /// The evaluation windows of a split (or of your own data), as `platoon eval` scores them:
    /// one CSV row per window, vehicle and sample.
    ///
    /// Columns: `window` (source/span@start), `source`, `span`, `start`, `t0_s`, `dt_s`,
    /// `flags` (artefact flags joined by `;`, empty when clean), `position_in_platoon` (1 = the
    /// leader), `vehicle_id`, `length_m` (the data's, else the 4.7 m default),
    /// `length_known` (1 when the data gives it), `k` (sample), `x_m`, `v_mps`. Numbers are
    /// written exactly (shortest round-trip form). Tools that replay the windows (the SUMO
    /// bridge) read them from here, so the split rules exist once.
    Windows(WindowsArgs),
}

/// Flags of `platoon data windows`.
#[derive(clap::Args, Debug)]
pub struct WindowsArgs {
    #[command(flatten)]
    pub source: WindowSource,
    /// CSV file to write (whole or not at all); default: standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Flags of `platoon data extract-ngsim`.
#[derive(clap::Args, Debug)]
pub struct ExtractArgs {
    /// Raw NGSIM CSV, plain or gzip-compressed.
    #[arg(long)]
    pub input: PathBuf,
    /// Tidy CSV to write (plain CSV; written whole or not at all).
    #[arg(long)]
    pub out: PathBuf,
    /// Vehicles per platoon, leader included.
    #[arg(long, default_value_t = 5)]
    pub vehicles: usize,
    /// Minimum duration, seconds.
    #[arg(long, default_value_t = 20.0)]
    pub min_duration: f64,
    /// Keep only rows whose `Location` is this (combined export), e.g. `i-80`.
    #[arg(long)]
    pub location: Option<String>,
    /// Value of the tidy `source` column; default: `ngsim_` + the input's file stem.
    #[arg(long)]
    pub source: Option<String>,
}

/// Runs a data subcommand.
pub fn run(c: DataCommand) -> Result<()> {
    match c {
        DataCommand::Summary { data, prep } => summary(&data, &prep),
        DataCommand::ExtractNgsim(a) => extract(&a),
        DataCommand::Windows(a) => windows(&a),
    }
}

fn windows(a: &WindowsArgs) -> Result<()> {
    let split = a.source.load()?;
    let write = |w: &mut dyn std::io::Write| write_windows(w, &split.eval);
    match &a.out {
        Some(path) => crate::eval::write_atomically(path, write),
        None => {
            let stdout = std::io::stdout();
            let mut lock = std::io::BufWriter::new(stdout.lock());
            write(&mut lock)?;
            std::io::Write::flush(&mut lock).context("writing to standard output")
        }
    }
}

/// The windows as CSV (columns in [`DataCommand::Windows`]; fields quoted where needed).
fn write_windows(
    w: &mut dyn std::io::Write,
    windows: &[platoon_core::PlatoonWindow],
) -> Result<()> {
    let mut out = csv::Writer::from_writer(w);
    out.write_record([
        "window",
        "source",
        "span",
        "start",
        "t0_s",
        "dt_s",
        "flags",
        "position_in_platoon",
        "vehicle_id",
        "length_m",
        "length_known",
        "k",
        "x_m",
        "v_mps",
    ])?;
    for win in windows {
        let head = [
            win.id.to_string(),
            win.id.source.clone(),
            win.id.span.to_string(),
            win.id.start.to_string(),
            win.t0.get().to_string(),
            win.dt.get().to_string(),
            win.flags.join(";"),
        ];
        for i in 0..win.vehicles() {
            let (length, known) = match win.lengths[i] {
                Some(l) => (l, "1"),
                None => (crate::models::DEFAULT_VEHICLE_LENGTH, "0"),
            };
            for k in 0..win.samples() {
                out.write_record(head.iter().map(String::as_str).chain([
                    (i + 1).to_string().as_str(),
                    win.vehicle_ids[i].as_str(),
                    length.get().to_string().as_str(),
                    known,
                    k.to_string().as_str(),
                    win.x[i][k].get().to_string().as_str(),
                    win.v[i][k].get().to_string().as_str(),
                ]))?;
            }
        }
    }
    out.flush()?;
    Ok(())
}

fn summary(data: &DataDir, prep: &PrepArgs) -> Result<()> {
    let opts = prep.split_options()?;
    let p = opts.prepare;
    let sources = split::summarize(&data.data_dir, &p)
        .with_context(|| format!("reading {}", data.data_dir.display()))?;
    println!("data folder: {}", data.data_dir.display());
    println!(
        "windows: {} s ({} samples at dt = {} s), speeds = backward differences of positions\n",
        p.window_duration().get(),
        p.window_samples,
        p.dt.get()
    );
    println!(
        "{:<26} {:>6} {:>9} {:>9} {:>10} {:>11}  lanes (spans)",
        "source", "spans", "vehicles", "hours", "win/disj.", "win/2s"
    );
    for s in &sources {
        let lanes: Vec<String> = s.lanes.iter().map(|(l, n)| format!("{l}:{n}")).collect();
        println!(
            "{:<26} {:>6} {:>9} {:>9.2} {:>10} {:>11}  {}",
            s.source,
            s.spans,
            s.vehicles,
            s.seconds / 3600.0,
            s.windows_disjoint,
            s.windows_stride_2s,
            lanes.join(" ")
        );
    }
    for spec in split::SPLITS {
        let name = spec.name;
        let sp = split::load_split(&data.data_dir, name, &opts)?;
        println!(
            "\nsplit {name}: {}; evaluation stride {} s; training = spans sharing no vehicle with it, stride {} s",
            spec.description,
            opts.eval_stride.get(),
            opts.train_stride.get()
        );
        println!(
            "{:<26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9} {:>9} {:>9} {:>9}",
            "source",
            "spans",
            "eval",
            "train",
            "excl.",
            "short",
            "eval win",
            "train win",
            "eval veh",
            "train veh"
        );
        for c in &sp.counts {
            println!(
                "{:<26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
                c.source,
                c.spans,
                c.eval_spans,
                c.train_spans,
                c.excluded_spans,
                c.too_short_spans,
                c.eval_windows,
                c.train_windows,
                c.fit_windows,
                c.validation_windows,
                c.eval_vehicles,
                c.train_vehicles
            );
        }
        let fl: usize = sp.counts.iter().map(|c| c.eval_flagged).sum();
        let tf: usize = sp.counts.iter().map(|c| c.train_flagged).sum();
        println!(
            "total: {} evaluation windows ({} with artefact flags), {} training windows ({} flagged; {} fit, {} validation)",
            sp.eval.len(),
            fl,
            sp.train.len(),
            tf,
            sp.fit.len(),
            sp.validation.len()
        );
        println!(
            "validation = every {}th group of training spans linked by shared vehicles (model selection only)",
            split::VALIDATION_EVERY
        );
    }
    Ok(())
}

fn extract(a: &ExtractArgs) -> Result<()> {
    ensure!(
        a.vehicles >= 2,
        "--vehicles must be at least 2 (a leader and a follower)"
    );
    ensure!(
        a.min_duration >= 0.0 && a.min_duration.is_finite(),
        "--min-duration must be a non-negative number of seconds"
    );
    let size = std::fs::metadata(&a.input)
        .with_context(|| format!("reading {}", a.input.display()))?
        .len();
    let source = a.source.clone().unwrap_or_else(|| {
        let name = a
            .input
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("raw");
        let stem = name.trim_end_matches(".gz").trim_end_matches(".csv");
        format!("ngsim_{stem}")
    });
    // The bar counts decompressed bytes; for a .gz file its length is unknown, so show bytes only.
    let pb = if a.input.extension().is_some_and(|e| e == "gz") {
        progress::bytes_unknown("reading")
    } else {
        progress::bytes(size, "reading")
    };
    let mut tick = |b: u64| pb.set_position(b);
    let data = read_ngsim(
        &a.input,
        &NgsimOptions {
            location: a.location.clone(),
        },
        Some(&mut tick),
    )?;
    pb.finish_and_clear();
    let st = &data.stats;
    println!(
        "{}: {} rows, {} kept ({} other location, {} duplicates), {} vehicles",
        a.input.display(),
        st.rows_read,
        st.rows_kept,
        st.rows_other_location,
        st.duplicates,
        data.vehicles.len()
    );
    if !st.locations.is_empty() {
        println!("locations in file: {}", st.locations.join(", "));
    }
    let opts = ExtractOptions {
        vehicles: a.vehicles,
        min_duration: Seconds(a.min_duration),
    };
    let spans = extract_spans(&data, &source, &opts);
    crate::eval::write_atomically(&a.out, |w| Ok(platoon_data::tidy::write_spans(w, &spans)?))?;
    println!(
        "{} platoons of {} vehicles lasting ≥ {} s (source `{source}`) written to {}",
        spans.len(),
        a.vehicles,
        a.min_duration,
        a.out.display()
    );
    for s in spans.iter().take(20) {
        println!(
            "  {:>4}  lane {:<2} {:>8.1}–{:<8.1} s  vehicles {}",
            s.platoon_id,
            s.lane.map_or("?".into(), |l| l.to_string()),
            s.t.first().map_or(0.0, |t| t.get()),
            s.t.last().map_or(0.0, |t| t.get()),
            s.vehicle_ids().join(" ")
        );
    }
    if spans.len() > 20 {
        println!("  … {} more", spans.len() - 20);
    }
    Ok(())
}
