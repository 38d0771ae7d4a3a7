//! `platoon experiment table2|table4`: the paper's experiments, end to end, over several seeds.
//!
//! Each (variant, schedule, seed) is trained by a child `platoon train` process (so runs are
//! independent, reproducible and can go in parallel with `--jobs`), into
//! `OUT/models/<variant>-<schedule>-seed<k>/`. A checkpoint already there with the same
//! configuration is reused, so an interrupted experiment resumes where it stopped. Then every
//! model generates the split's evaluation windows and the table, the per-run JSON and the plots
//! are written.

use crate::eval::{PAPER_TABLE_IV, write_atomically};
use crate::{TrainingSplit, plots};
use anyhow::{Context, Result, bail};
use platoon_core::{CarFollowingModel, Idm, Metrics, PlatoonTrajectory, WindowErrors};
use platoon_data::split;
use platoon_train::{ALL_SCHEDULES, ALL_VARIANTS, Backend, Schedule, Variant};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};

/// The paper's Table II (Int-LSTM, decay schedules): (schedule, MAE, MMaAE).
pub const PAPER_TABLE_II: &[(Schedule, f64, f64)] = &[
    (Schedule::AlwaysActual, 15.7, 53.1),
    (Schedule::Linear, 14.2, 47.0),
    (Schedule::Exponential, 13.7, 46.5),
    (Schedule::InverseSigmoid, 13.5, 46.3),
    (Schedule::AlwaysGenerated, 14.2, 46.0),
];

/// Which table.
#[derive(clap::Subcommand, Debug)]
pub enum ExperimentCommand {
    /// Table IV: IDM and the four LSTM variants (LSTM, + platoon-level training, + scheduled
    /// sampling, Int-LSTM), mean ± sd over seeds.
    Table4(ExperimentArgs),
    /// Table II: Int-LSTM under the five decay schedules, mean ± sd over seeds.
    Table2(ExperimentArgs),
    /// The cross-data table: for every source group at hand (I-80 16:00, its three processings
    /// together; AstaZero human; AstaZero ACC) train on every other group and score on it
    /// (leave one group out), with the Int-LSTM (mean ± sd over seeds), IDM calibrated on the
    /// same training windows, and the paper's IDM side by side; and the paper's i80-lane2 as
    /// its own row. `--split` is ignored (the splits are `holdout-*` and `i80-lane2`).
    CrossData(ExperimentArgs),
}

/// Flags shared by both experiments.
#[derive(clap::Args, Debug, Clone)]
pub struct ExperimentArgs {
    /// Seeds per row (1..=N).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Training epochs per run.
    #[arg(long, default_value_t = 100)]
    pub epochs: usize,
    /// Training processes run at once.
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// burn backend of the training runs.
    #[arg(long, default_value = "flex")]
    pub backend: Backend,
    /// Use only the first N fit windows per run (smoke tests).
    #[arg(long)]
    pub max_windows: Option<usize>,
    #[command(flatten)]
    pub training: TrainingSplit,
    /// Output folder (models/, the table, JSON, plots).
    #[arg(long)]
    pub out: PathBuf,
}

/// One trained run.
#[derive(Clone, Debug)]
pub(crate) struct Run {
    pub(crate) variant: Variant,
    pub(crate) schedule: Schedule,
    pub(crate) seed: u64,
    pub(crate) dir: PathBuf,
}

impl Run {
    pub(crate) fn key(&self) -> String {
        format!("{}-{}-seed{}", self.variant, self.schedule, self.seed)
    }
}

#[derive(Debug, Serialize)]
struct RunResult {
    row: String,
    variant: String,
    schedule: String,
    seed: Option<u64>,
    windows: usize,
    mae_m: f64,
    mmaae_m: f64,
    unflagged_mae_m: f64,
    unflagged_mmaae_m: f64,
    content_hash: Option<String>,
}

/// Runs an experiment.
pub fn run(c: ExperimentCommand) -> Result<()> {
    match c {
        ExperimentCommand::Table4(a) => {
            let rows: Vec<(String, Variant, Schedule)> = ALL_VARIANTS
                .iter()
                .map(|&v| (v.label().to_string(), v, v.default_schedule()))
                .collect();
            experiment(
                &a,
                "table4",
                "Table IV: platoon trajectory generation",
                &rows,
                true,
            )
        }
        ExperimentCommand::CrossData(a) => crate::cross_data::run(&a),
        ExperimentCommand::Table2(a) => {
            let rows: Vec<(String, Variant, Schedule)> = ALL_SCHEDULES
                .iter()
                .map(|&s| (s.label().to_string(), Variant::IntLstm, s))
                .collect();
            experiment(
                &a,
                "table2",
                "Table II: Int-LSTM under the decay schedules",
                &rows,
                false,
            )
        }
    }
}

fn experiment(
    a: &ExperimentArgs,
    name: &str,
    title: &str,
    rows: &[(String, Variant, Schedule)],
    with_idm: bool,
) -> Result<()> {
    anyhow::ensure!(
        a.seeds >= 1 && a.jobs >= 1 && a.epochs >= 1,
        "--seeds, --jobs and --epochs must be at least 1"
    );
    let models_dir = a.out.join("models");
    std::fs::create_dir_all(&models_dir)
        .with_context(|| format!("creating {}", models_dir.display()))?;
    let runs: Vec<Run> = rows
        .iter()
        .flat_map(|(_, v, s)| {
            (1..=a.seeds).map(|seed| {
                let r = Run {
                    variant: *v,
                    schedule: *s,
                    seed,
                    dir: PathBuf::new(),
                };
                Run {
                    dir: models_dir.join(r.key()),
                    ..r
                }
            })
        })
        .collect();
    train_all(a, &runs)?;

    let opts = a.training.prep.split_options()?;
    let sp = split::load_split(&a.training.data.data_dir, &a.training.split, &opts)?;
    let windows = &sp.eval;
    anyhow::ensure!(!windows.is_empty(), "no evaluation windows");
    let score = |model: &dyn CarFollowingModel| -> Result<(Metrics, Metrics, Vec<WindowErrors>, Vec<PlatoonTrajectory>)> {
        let s = crate::eval::score(model, windows)?;
        Ok((s.metrics, s.unflagged, s.errors, s.generated))
    };

    let mut results = Vec::new();
    // Per row: pooled AE / PMaAE over seeds for the CDF plots, and seed 1's trajectories.
    let mut cdf_ae: Vec<(String, Vec<f64>)> = Vec::new();
    let mut cdf_pmaae: Vec<(String, Vec<f64>)> = Vec::new();
    let mut examples: Vec<(String, PlatoonTrajectory, Metrics)> = Vec::new();
    let chosen = crate::eval::oscillation_window(windows);
    if with_idm {
        let (m, u, e, g) = score(&Idm::paper())?;
        cdf_ae.push(("IDM".into(), Metrics::ae_sorted(&e)));
        cdf_pmaae.push((
            "IDM".into(),
            platoon_core::metrics::sorted(m.pmaae_m.clone()),
        ));
        examples.push(("IDM".into(), g[chosen].clone(), m.clone()));
        results.push(RunResult {
            row: "IDM".into(),
            variant: "idm".into(),
            schedule: "-".into(),
            seed: None,
            windows: m.windows,
            mae_m: m.mae_m,
            mmaae_m: m.mmaae_m,
            unflagged_mae_m: u.mae_m,
            unflagged_mmaae_m: u.mmaae_m,
            content_hash: None,
        });
    }
    for (label, v, s) in rows {
        let (mut ae, mut pm) = (Vec::new(), Vec::new());
        for r in runs.iter().filter(|r| r.variant == *v && r.schedule == *s) {
            let model = platoon_model::checkpoint::load_model(&r.dir)
                .with_context(|| format!("loading {}", r.dir.display()))?;
            let (m, u, e, g) = score(&model)?;
            ae.extend(Metrics::ae_sorted(&e));
            pm.extend(m.pmaae_m.iter().copied());
            if r.seed == 1 {
                examples.push((label.clone(), g[chosen].clone(), m.clone()));
            }
            results.push(RunResult {
                row: label.clone(),
                variant: v.name().into(),
                schedule: s.name().into(),
                seed: Some(r.seed),
                windows: m.windows,
                mae_m: m.mae_m,
                mmaae_m: m.mmaae_m,
                unflagged_mae_m: u.mae_m,
                unflagged_mmaae_m: u.mmaae_m,
                content_hash: model.content_hash().map(str::to_string),
            });
        }
        cdf_ae.push((label.clone(), platoon_core::metrics::sorted(ae)));
        cdf_pmaae.push((label.clone(), platoon_core::metrics::sorted(pm)));
    }

    // The table.
    let mut md = String::new();
    md.push_str(&format!("# {title}\n\n"));
    md.push_str(&format!(
        "Split `{}`: {} evaluation windows (5 vehicles, {} s, dt {} s; {} without artefact flags). \
         LSTM rows: mean ± sd over {} seeds, {} epochs each, backend {}; each run keeps the epoch with \
         the lowest closed-loop MAE on the validation part of the training split. Paper: Lin et al., on its own \
         reconstruction of I-80 (73 lane-2 platoons) — compare the ordering, not the values.\n\n",
        a.training.split,
        windows.len(),
        a.training.prep.window,
        a.training.prep.dt,
        windows.iter().filter(|w| w.flags.is_empty()).count(),
        a.seeds,
        a.epochs,
        a.backend.name()
    ));
    md.push_str("| Model | MAE (m) | MMaAE (m) | MAE, unflagged (m) | MMaAE, unflagged (m) | paper MAE | paper MMaAE |\n");
    md.push_str("|---|---|---|---|---|---|---|\n");
    let mut row_labels: Vec<String> = results.iter().map(|r| r.row.clone()).collect();
    row_labels.dedup();
    for label in &row_labels {
        let rs: Vec<&RunResult> = results.iter().filter(|r| &r.row == label).collect();
        let ms =
            |f: &dyn Fn(&RunResult) -> f64| mean_sd(&rs.iter().map(|r| f(r)).collect::<Vec<_>>());
        let paper = paper_numbers(name, rs[0]);
        md.push_str(&format!(
            "| {label} | {} | {} | {} | {} | {} | {} |\n",
            ms(&|r| r.mae_m),
            ms(&|r| r.mmaae_m),
            ms(&|r| r.unflagged_mae_m),
            ms(&|r| r.unflagged_mmaae_m),
            paper.map_or("–".into(), |p| format!("{:.1}", p.0)),
            paper.map_or("–".into(), |p| format!("{:.1}", p.1)),
        ));
    }
    // Pair training and platoon training differ only in what the leader input is when generated
    // states are fed; with ε = 1 nothing generated is fed, so the two compute the same thing.
    let same = |a: &str, b: &str| {
        let ra: Vec<f64> = results
            .iter()
            .filter(|r| r.variant == a)
            .map(|r| r.mae_m)
            .collect();
        let rb: Vec<f64> = results
            .iter()
            .filter(|r| r.variant == b)
            .map(|r| r.mae_m)
            .collect();
        !ra.is_empty() && ra == rb
    };
    if name == "table4" && same("lstm", "lstm-platoon") {
        md.push_str(
            "\nThe LSTM and LSTM + platoon-level training rows are identical, seed by seed (the same weights): \
             with ε = 1 every input is the recorded state, so platoon-level training (Algorithm 2 with b_t = 1) \
             computes exactly what pair training (Algorithm 1) computes on the same platoons. Platoon-level \
             training only differs once generated states are fed, as in Int-LSTM.\n",
        );
    }
    md.push_str(&made_by(name, a));
    md.push_str(&format!(
        "Plots: `{name}_ae_cdf.svg`, `{name}_pmaae_cdf.svg` (error distributions, pooled over seeds), \
         `{name}_trajectories.svg` (window {} for each model, seed 1), `{name}_heat_maps.svg`.\n",
        windows[chosen].id
    ));
    write_atomically(&a.out.join(format!("{name}.md")), |w| {
        Ok(w.write_all(md.as_bytes())?)
    })?;
    write_atomically(&a.out.join(format!("{name}.json")), |w| {
        serde_json::to_writer_pretty(&mut *w, &results)?;
        Ok(())
    })?;
    plots::cdf(
        &a.out.join(format!("{name}_ae_cdf.svg")),
        "Cumulative distribution of AE",
        "absolute position error AE (m)",
        &cdf_ae,
    )?;
    plots::cdf(
        &a.out.join(format!("{name}_pmaae_cdf.svg")),
        "Cumulative distribution of PMaAE",
        "platoon maximum absolute error PMaAE (m)",
        &cdf_pmaae,
    )?;
    let panels: Vec<(String, &PlatoonTrajectory)> =
        examples.iter().map(|(l, g, _)| (l.clone(), g)).collect();
    plots::trajectory_panels(
        &a.out.join(format!("{name}_trajectories.svg")),
        &windows[chosen],
        &panels,
    )?;
    let heats: Vec<(String, &Vec<Vec<f64>>)> = examples
        .iter()
        .map(|(l, _, m)| (l.clone(), &m.heat_map_m))
        .collect();
    plots::heat_maps(
        &a.out.join(format!("{name}_heat_maps.svg")),
        &heats,
        windows[0].dt.get(),
    )?;
    print!("{md}");
    println!(
        "wrote {}/{name}.md, {name}.json and the plots",
        a.out.display()
    );
    Ok(())
}

fn paper_numbers(table: &str, r: &RunResult) -> Option<(f64, f64)> {
    if table == "table2" {
        PAPER_TABLE_II
            .iter()
            .find(|p| p.0.name() == r.schedule)
            .map(|p| (p.1, p.2))
    } else {
        PAPER_TABLE_IV
            .iter()
            .find(|p| p.0 == r.variant)
            .map(|p| (p.1, p.2))
    }
}

pub(crate) fn mean_sd(v: &[f64]) -> String {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return format!("{m:.2}");
    }
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    format!("{m:.2} ± {sd:.2}")
}

/// Whether `dir` holds a checkpoint trained with this run's configuration.
fn reusable(run: &Run, a: &ExperimentArgs) -> bool {
    let Ok(ck) = platoon_model::checkpoint::load(&run.dir) else {
        return false;
    };
    let Some(r) = ck.training_record::<platoon_train::TrainConfig>() else {
        return false;
    };
    r.config.variant == run.variant
        && r.config.schedule == run.schedule
        && r.config.seed == run.seed
        && r.config.epochs == a.epochs
        && r.config.backend == a.backend
        && r.split == a.training.split
        && a.max_windows.is_none_or(|m| r.fit_windows <= m)
}

pub(crate) fn train_all(a: &ExperimentArgs, runs: &[Run]) -> Result<()> {
    let exe = std::env::current_exe().context("locating the platoon binary")?;
    let todo: Vec<&Run> = runs.iter().filter(|r| !reusable(r, a)).collect();
    println!(
        "{} runs, {} already trained, {} to train ({} at a time)",
        runs.len(),
        runs.len() - todo.len(),
        todo.len(),
        a.jobs
    );
    let pb = crate::progress::epochs(todo.len() as u64, "runs");
    let mut pending = todo.into_iter();
    let mut active: Vec<(String, Child, PathBuf)> = Vec::new();
    loop {
        while active.len() < a.jobs {
            let Some(r) = pending.next() else { break };
            let log = a.out.join("models").join(format!("{}.log", r.key()));
            let child = spawn_train(&exe, a, r, &log)?;
            active.push((r.key(), child, log));
        }
        if active.is_empty() {
            break;
        }
        // Wait for whichever finishes first (poll; runs last minutes).
        let mut done = None;
        while done.is_none() {
            for (k, (_, child, _)) in active.iter_mut().enumerate() {
                if let Some(status) = child.try_wait()? {
                    done = Some((k, status));
                    break;
                }
            }
            if done.is_none() {
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
        }
        let (k, status) = done.expect("set above");
        let (key, _, log) = active.swap_remove(k);
        if !status.success() {
            for (_, mut c, _) in active {
                let _ = c.kill();
            }
            bail!(
                "training run {key} failed ({status}); see {}",
                log.display()
            );
        }
        pb.set_message(key);
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(())
}

fn spawn_train(exe: &Path, a: &ExperimentArgs, r: &Run, log: &Path) -> Result<Child> {
    let out = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let mut cmd = Command::new(exe);
    cmd.args([
        "train",
        "--variant",
        r.variant.name(),
        "--schedule",
        r.schedule.name(),
    ])
    .args([
        "--seed",
        &r.seed.to_string(),
        "--epochs",
        &a.epochs.to_string(),
        "--backend",
        a.backend.name(),
    ])
    .args(["--split", &a.training.split])
    .arg("--data-dir")
    .arg(&a.training.data.data_dir)
    .args([
        "--dt",
        &a.training.prep.dt.to_string(),
        "--window",
        &a.training.prep.window.to_string(),
    ])
    .args(["--train-stride", &a.training.prep.train_stride.to_string()])
    .arg("--out")
    .arg(&r.dir)
    .stdout(out.try_clone()?)
    .stderr(out);
    if let Some(s) = a.training.prep.smooth {
        cmd.args(["--smooth", &s.to_string()]);
    }
    if let Some(n) = a.max_windows {
        cmd.args(["--max-windows", &n.to_string()]);
    }
    cmd.spawn()
        .with_context(|| format!("starting {}", exe.display()))
}

/// The closing line of an experiment's table: the command that made it.
pub(crate) fn made_by(name: &str, a: &ExperimentArgs) -> String {
    format!(
        "\nMade by `platoon experiment {name} --seeds {} --epochs {} --jobs {} --backend {} --out {}`{}.\n",
        a.seeds,
        a.epochs,
        a.jobs,
        a.backend.name(),
        a.out.display(),
        a.max_windows
            .map_or(String::new(), |n| format!(" --max-windows {n}"))
    )
}
