//! `platoon eval`: offline platoon generation on a split's evaluation windows, scored with the
//! paper's metrics.

use crate::models::{self, DEFAULT_VEHICLE_LENGTH};
use crate::{WindowSource, plots};
use anyhow::{Context, Result, bail};
use platoon_core::{Metrics, PlatoonTrajectory, PlatoonWindow, WindowErrors};
use platoon_data::split::SourceCounts;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The paper's Table IV (20 s, dt 0.5 s, reconstructed NGSIM I-80 lane 2): (model, MAE, MMaAE).
pub const PAPER_TABLE_IV: &[(&str, f64, f64)] = &[
    ("idm", 17.2, 58.5),
    ("lstm", 25.1, 76.5),
    ("lstm-platoon", 17.1, 56.9),
    ("lstm-ss", 15.4, 51.9),
    ("int-lstm", 13.5, 46.3),
];

/// Flags of `platoon eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// The model: `idm` (the paper's Table III parameters), a shipped model (`int-lstm`) or a
    /// checkpoint folder written by `platoon train`.
    #[arg(long, default_value = models::SHIPPED_MODEL)]
    pub model: String,
    #[command(flatten)]
    pub source: WindowSource,
    /// Output folder for metrics.json, trajectories.csv and the plots (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// The window drawn in trajectories.svg, as `source/span@start` (see trajectories.csv);
    /// default: the window whose leader's speed varies most (a traffic oscillation, as the paper's Fig. 9).
    #[arg(long)]
    pub plot_window: Option<String>,
}

/// The headline numbers of one subset of windows.
#[derive(Debug, Serialize)]
struct Headline {
    windows: usize,
    mae_m: f64,
    mmaae_m: f64,
}

/// `metrics.json`.
#[derive(Debug, Serialize)]
struct MetricsFile<'a> {
    model: &'a str,
    split: &'a str,
    windows: usize,
    mae_m: f64,
    mmaae_m: f64,
    dt_s: f64,
    window_s: f64,
    smoothing_s: Option<f64>,
    vehicles_per_window: usize,
    /// The same metrics on the windows without artefact flags.
    unflagged: Headline,
    /// Leader lengths the data did not give and the length used instead.
    default_length_m: f64,
    leader_lengths_defaulted: usize,
    leader_lengths_total: usize,
    per_source: Vec<SourceMetrics>,
    counts: &'a [SourceCounts],
    paper_table_iv: Option<PaperRow>,
    window_ids: Vec<String>,
    window_flags: Vec<Vec<String>>,
    detail: &'a Metrics,
}

#[derive(Debug, Serialize)]
struct SourceMetrics {
    source: String,
    windows: usize,
    mae_m: f64,
    mmaae_m: f64,
}

#[derive(Debug, Serialize)]
struct PaperRow {
    mae_m: f64,
    mmaae_m: f64,
    note: &'static str,
}

/// Runs `platoon eval`.
pub fn run(a: EvalArgs) -> Result<()> {
    let model = models::load(&a.model)?;
    let split = a.source.load()?;
    let windows = &split.eval;
    if windows.is_empty() {
        bail!(
            "`{}` has no evaluation windows (every span is shorter than the {} s window plus dt)",
            split.name,
            a.source.prep.window
        );
    }
    print_counts(&split.counts);

    let total_leaders: usize = windows.iter().map(|w| w.vehicles() - 1).sum();
    let defaulted: usize = windows
        .iter()
        .map(|w| {
            w.lengths[..w.vehicles() - 1]
                .iter()
                .filter(|l| l.is_none())
                .count()
        })
        .sum();
    if defaulted > 0 {
        println!(
            "note: {defaulted} of {total_leaders} leader lengths are unknown in the data; {} uses {} for them \
             (mean length of the EMD-reconstructed I-80 vehicles){}",
            model.name(),
            DEFAULT_VEHICLE_LENGTH,
            if model.dt().is_none() {
                ""
            } else {
                " — this model does not use lengths"
            }
        );
    }

    let Scored {
        generated,
        errors,
        metrics,
        unflagged: um,
    } = score(model.as_ref(), windows)?;

    let mut sources: Vec<&str> = windows.iter().map(|w| w.id.source.as_str()).collect();
    sources.dedup();
    let per_source = sources
        .iter()
        .map(|s| {
            let e: Vec<WindowErrors> = windows
                .iter()
                .zip(&errors)
                .filter(|(w, _)| w.id.source == *s)
                .map(|(_, e)| e.clone())
                .collect();
            let m = Metrics::from_errors(&e);
            SourceMetrics {
                source: s.to_string(),
                windows: m.windows,
                mae_m: m.mae_m,
                mmaae_m: m.mmaae_m,
            }
        })
        .collect();

    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let paper_split = split.name == "i80-lane2";
    let paper = PAPER_TABLE_IV.iter().filter(|_| paper_split).find(|r| r.0 == model.name()).map(|r| PaperRow {
        mae_m: r.1,
        mmaae_m: r.2,
        note: "Lin et al., Table IV: reconstructed NGSIM I-80 lane 2 (73 platoons), not the same data",
    });
    let file = MetricsFile {
        model: model.name(),
        split: &split.name,
        windows: metrics.windows,
        mae_m: metrics.mae_m,
        mmaae_m: metrics.mmaae_m,
        dt_s: windows[0].dt.get(),
        window_s: windows[0].duration().get(),
        smoothing_s: a.source.prep.smooth,
        vehicles_per_window: windows[0].vehicles(),
        unflagged: Headline {
            windows: um.windows,
            mae_m: um.mae_m,
            mmaae_m: um.mmaae_m,
        },
        default_length_m: DEFAULT_VEHICLE_LENGTH.get(),
        leader_lengths_defaulted: defaulted,
        leader_lengths_total: total_leaders,
        per_source,
        counts: &split.counts,
        paper_table_iv: paper,
        window_ids: windows.iter().map(|w| w.id.to_string()).collect(),
        window_flags: windows.iter().map(|w| w.flags.clone()).collect(),
        detail: &metrics,
    };
    write_atomically(&a.out.join("metrics.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &file)?;
        writeln!(w)?;
        Ok(())
    })?;
    write_atomically(&a.out.join("trajectories.csv"), |w| {
        write_trajectories(w, windows, &generated)
    })?;

    let label = model.name().to_string();
    plots::cdf(
        &a.out.join("ae_cdf.svg"),
        "Cumulative distribution of AE (eq. 5)",
        "absolute position error AE (m)",
        &[(label.clone(), Metrics::ae_sorted(&errors))],
    )?;
    plots::cdf(
        &a.out.join("pmaae_cdf.svg"),
        "Cumulative distribution of PMaAE (eq. 6)",
        "platoon maximum absolute error PMaAE (m)",
        &[(
            label.clone(),
            platoon_core::metrics::sorted(metrics.pmaae_m.clone()),
        )],
    )?;
    plots::heat_map(
        &a.out.join("heat_map.svg"),
        &format!(
            "{label}: mean absolute position error over {} windows",
            metrics.windows
        ),
        &metrics.heat_map_m,
        windows[0].dt.get(),
    )?;
    let chosen = match &a.plot_window {
        Some(id) => windows
            .iter()
            .position(|w| w.id.to_string() == *id)
            .with_context(|| {
                format!("--plot-window {id}: no such evaluation window (see trajectories.csv)")
            })?,
        None => oscillation_window(windows),
    };
    plots::trajectories(
        &a.out.join("trajectories.svg"),
        &label,
        &windows[chosen],
        &generated[chosen],
    )?;

    println!();
    println!(
        "{:<14} {:>8} {:>9} {:>10}   subset",
        "model", "windows", "MAE (m)", "MMaAE (m)"
    );
    println!(
        "{:<14} {:>8} {:>9.2} {:>10.2}   all {} windows",
        label, metrics.windows, metrics.mae_m, metrics.mmaae_m, split.name
    );
    println!(
        "{:<14} {:>8} {:>9.2} {:>10.2}   without artefact flags",
        label, um.windows, um.mae_m, um.mmaae_m
    );
    if let Some(r) = PAPER_TABLE_IV
        .iter()
        .filter(|_| paper_split)
        .find(|r| r.0 == label)
    {
        println!(
            "{:<14} {:>8} {:>9.1} {:>10.1}   the paper's Table IV (its data)",
            format!("{label} (paper)"),
            73,
            r.1,
            r.2
        );
    }
    println!();
    println!(
        "wrote {}/{{metrics.json, trajectories.csv, ae_cdf.svg, pmaae_cdf.svg, heat_map.svg, trajectories.svg}}",
        a.out.display()
    );
    println!("trajectories.svg shows window {}", windows[chosen].id);
    Ok(())
}

fn print_counts(counts: &[SourceCounts]) {
    println!(
        "{:<26} {:>6} {:>6} {:>6} {:>6} {:>8} {:>8} {:>8}",
        "source", "spans", "eval", "train", "excl.", "eval win", "train win", "flagged"
    );
    for c in counts {
        println!(
            "{:<26} {:>6} {:>6} {:>6} {:>6} {:>8} {:>8} {:>8}",
            c.source,
            c.spans,
            c.eval_spans,
            c.train_spans,
            c.excluded_spans,
            c.eval_windows,
            c.train_windows,
            format!("{}/{}", c.eval_flagged, c.train_flagged)
        );
    }
}

pub use platoon_core::score::{Scored, oscillation_window, score};

fn write_trajectories(
    w: &mut dyn Write,
    windows: &[PlatoonWindow],
    generated: &[PlatoonTrajectory],
) -> Result<()> {
    writeln!(
        w,
        "window,position_in_platoon,vehicle_id,t_s,x_recorded_m,x_generated_m,v_recorded_mps,v_generated_mps,flags"
    )?;
    for (win, g) in windows.iter().zip(generated) {
        // The artefact flags, so that `platoon score` can score the file as eval did.
        let flags = win.flags.join(";");
        for i in 0..win.vehicles() {
            for k in 0..win.samples() {
                writeln!(
                    w,
                    "{},{},{},{:.1},{:.4},{:.4},{:.4},{:.4},{}",
                    win.id,
                    i + 1,
                    win.vehicle_ids[i],
                    (win.t0 + win.dt * k as f64).get(),
                    win.x[i][k].get(),
                    g.x[i][k].get(),
                    win.v[i][k].get(),
                    g.v[i][k].get(),
                    flags
                )?;
            }
        }
    }
    Ok(())
}

/// Writes `path` through a temporary file in the same folder and renames it into place, so that a
/// failed run never leaves a half-written output behind.
pub fn write_atomically(path: &Path, f: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let mut w = std::io::BufWriter::new(file);
    f(&mut w).with_context(|| format!("writing {}", tmp.display()))?;
    w.into_inner()
        .map_err(|e| e.into_error())
        .and_then(|f| f.sync_all())
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}
