//! `platoon score`: the paper's metrics on trajectories produced elsewhere (SUMO through the
//! bridge, another simulator), so that the metrics are defined once (`platoon_core::metrics`).

use anyhow::{Context, Result, bail};
use platoon_core::score::{speed_range, widest_oscillation};
use platoon_core::{Metrics, WindowErrors};
use serde::Serialize;
use std::collections::HashMap;
use std::path::PathBuf;

/// Flags of `platoon score`.
#[derive(clap::Args, Debug)]
pub struct ScoreArgs {
    /// CSV with one row per window, vehicle and sample, in sample order: columns `window`,
    /// `position_in_platoon` (1 = the leader), the recorded and the generated positions (m), and
    /// optionally `flags` (a window whose flags are not empty is left out of `unflagged`) and
    /// `v_recorded_mps` (then the JSON names the window to plot, `oscillation_window`). The
    /// bridge's replay writes such a file (`trajectories.csv`), as does `platoon eval`.
    #[arg(long)]
    pub trajectories: PathBuf,
    /// Column of the recorded positions.
    #[arg(long, default_value = "x_recorded_m")]
    pub recorded: String,
    /// Column of generated positions to score (repeat for several).
    #[arg(long, required = true)]
    pub generated: Vec<String>,
}

#[derive(Serialize)]
struct Subset {
    windows: usize,
    mae_m: f64,
    mmaae_m: f64,
}

#[derive(Serialize)]
struct Scored {
    #[serde(flatten)]
    all: Metrics,
    unflagged: Subset,
}

#[derive(Serialize)]
struct Output<'a> {
    /// Window ids in file order.
    windows: &'a [String],
    /// The index of the window to plot (the leader's widest speed range, unflagged windows
    /// first: `platoon_core::score::oscillation_window`); `null` without a `v_recorded_mps`
    /// column.
    oscillation_window: Option<usize>,
    /// Per generated column.
    scores: HashMap<&'a str, Scored>,
}

/// One window's columns: `[vehicle][sample]`.
struct Window {
    recorded: Vec<Vec<f64>>,
    /// The leader's recorded speeds (when the file has `v_recorded_mps`).
    leader_speed: Vec<f64>,
    generated: Vec<Vec<Vec<f64>>>,
    flagged: bool,
}

/// Runs `platoon score`: prints the metrics as JSON on standard output.
pub fn run(a: &ScoreArgs) -> Result<()> {
    let path = &a.trajectories;
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("opening {}", path.display()))?;
    let h = r
        .headers()
        .with_context(|| format!("{}: reading the header", path.display()))?
        .clone();
    let col = |name: &str| -> Result<usize> {
        h.iter()
            .position(|c| c == name)
            .with_context(|| format!("{}: no column `{name}`", path.display()))
    };
    let (cw, cp, cr) = (
        col("window")?,
        col("position_in_platoon")?,
        col(&a.recorded)?,
    );
    let cg: Vec<usize> = a.generated.iter().map(|g| col(g)).collect::<Result<_>>()?;
    let cf = h.iter().position(|c| c == "flags");
    let cv = h.iter().position(|c| c == "v_recorded_mps");
    let mut ids: Vec<String> = Vec::new();
    let mut windows: Vec<Window> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for (n, rec) in r.records().enumerate() {
        let line = n + 2;
        let rec = rec.with_context(|| format!("{}: line {line}", path.display()))?;
        let num = |c: usize, name: &str| -> Result<f64> {
            let s = &rec[c];
            let x: f64 = s.parse().map_err(|_| {
                anyhow::anyhow!(
                    "{}: line {line}, {name} = {s:?}: not a number",
                    path.display()
                )
            })?;
            if !x.is_finite() {
                bail!("{}: line {line}, {name} = {s}: not finite", path.display());
            }
            Ok(x)
        };
        let id = &rec[cw];
        let w = match index.get(id) {
            Some(&w) => w,
            None => {
                index.insert(id.to_string(), windows.len());
                ids.push(id.to_string());
                windows.push(Window {
                    recorded: Vec::new(),
                    leader_speed: Vec::new(),
                    generated: vec![Vec::new(); cg.len()],
                    flagged: cf.is_some_and(|c| !rec[c].is_empty()),
                });
                windows.len() - 1
            }
        };
        let win = &mut windows[w];
        let pos: usize = rec[cp].parse().ok().filter(|&p| p >= 1).with_context(|| {
            format!(
                "{}: line {line}, position_in_platoon = {:?}: not a position ≥ 1",
                path.display(),
                &rec[cp]
            )
        })?;
        if pos == win.recorded.len() + 1 {
            win.recorded.push(Vec::new());
            for g in &mut win.generated {
                g.push(Vec::new());
            }
        } else if pos != win.recorded.len() {
            bail!(
                "{}: line {line}: window {id}, vehicle {pos} after vehicle {}: rows must come \
                 vehicle by vehicle, leader first",
                path.display(),
                win.recorded.len()
            );
        }
        win.recorded[pos - 1].push(num(cr, &a.recorded)?);
        if let (Some(c), 1) = (cv, pos) {
            win.leader_speed.push(num(c, "v_recorded_mps")?);
        }
        for (j, &c) in cg.iter().enumerate() {
            win.generated[j][pos - 1].push(num(c, &a.generated[j])?);
        }
    }
    if windows.is_empty() {
        bail!("{}: no rows", path.display());
    }
    let mut scores = HashMap::new();
    for (j, name) in a.generated.iter().enumerate() {
        let errors: Vec<WindowErrors> = windows
            .iter()
            .zip(&ids)
            .map(|(w, id)| {
                WindowErrors::from_positions(&w.recorded, &w.generated[j]).with_context(|| {
                    format!(
                        "{}: window {id}: vehicles with different sample counts (or a generated column of another shape)",
                        path.display()
                    )
                })
            })
            .collect::<Result<_>>()?;
        let clean: Vec<WindowErrors> = errors
            .iter()
            .zip(&windows)
            .filter(|(_, w)| !w.flagged)
            .map(|(e, _)| e.clone())
            .collect();
        let c = Metrics::from_errors(&clean);
        scores.insert(
            name.as_str(),
            Scored {
                all: Metrics::from_errors(&errors),
                unflagged: Subset {
                    windows: c.windows,
                    mae_m: c.mae_m,
                    mmaae_m: c.mmaae_m,
                },
            },
        );
    }
    let ranges: Vec<(f64, bool)> = windows
        .iter()
        .map(|w| (speed_range(w.leader_speed.iter().copied()), w.flagged))
        .collect();
    let out = Output {
        windows: &ids,
        oscillation_window: cv.map(|_| widest_oscillation(&ranges)),
        scores,
    };
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}
