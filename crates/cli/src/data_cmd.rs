//! `platoon data …`: inspect the data folder, convert raw NGSIM.

use crate::{DataDir, PrepArgs};
use anyhow::{Context, Result};
use platoon_data::split;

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
}

/// Runs a data subcommand.
pub fn run(c: DataCommand) -> Result<()> {
    match c {
        DataCommand::Summary { data, prep } => summary(&data, &prep),
    }
}

fn summary(data: &DataDir, prep: &PrepArgs) -> Result<()> {
    let opts = prep.split_options()?;
    let p = opts.prepare;
    let sources = split::summarize(&data.data_dir, &p).with_context(|| format!("reading {}", data.data_dir.display()))?;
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
    for name in split::SPLITS {
        let sp = split::load_split(&data.data_dir, name, &opts)?;
        println!(
            "\nsplit {name}: evaluation = lane 2 at stride {} s; training = spans sharing no vehicle with it, stride {} s",
            opts.eval_stride.get(),
            opts.train_stride.get()
        );
        println!(
            "{:<26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9} {:>9} {:>9} {:>9}",
            "source", "spans", "eval", "train", "excl.", "short", "eval win", "train win", "eval veh", "train veh"
        );
        for c in &sp.counts {
            println!(
                "{:<26} {:>6} {:>6} {:>6} {:>6} {:>6} {:>9} {:>9} {:>9} {:>9}",
                c.source,
                c.spans,
                c.eval_spans,
                c.train_spans,
                c.excluded_spans,
                c.too_short_spans,
                c.eval_windows,
                c.train_windows,
                c.eval_vehicles,
                c.train_vehicles
            );
        }
        let fl: usize = sp.counts.iter().map(|c| c.eval_flagged).sum();
        let tf: usize = sp.counts.iter().map(|c| c.train_flagged).sum();
        println!(
            "total: {} evaluation windows ({} with artefact flags), {} training windows ({} flagged)",
            sp.eval.len(),
            fl,
            sp.train.len(),
            tf
        );
    }
    Ok(())
}
