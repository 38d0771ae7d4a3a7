//! `platoon experiment cross-data`: does the learned model hold beyond the traffic it was fitted
//! to? Leave one source group out — train on every other group, score on it — with the Int-LSTM,
//! IDM calibrated on the same training windows, and the paper's IDM side by side.
//!
//! Per split (`holdout-i80`, `holdout-astazero-human`, `holdout-astazero-acc`, and the paper's
//! `i80-lane2`), into `OUT/<split>/`:
//! - `models/int-lstm-<schedule>-seed<k>/`: Int-LSTM trained by child `platoon train` processes
//!   on the split's fit windows (validation windows select the epoch), resumable like the other
//!   experiments;
//! - `idm-calibrated/`: `platoon calibrate`'s model on the same fit windows (validation windows
//!   choose the restart);
//! - the evaluation windows are scored by every model; `OUT/cross_data.md` and `.json` hold the
//!   table.

use crate::eval::write_atomically;
use crate::experiment::{ExperimentArgs, Run, mean_sd, train_all};
use crate::models::DEFAULT_VEHICLE_LENGTH;
use anyhow::{Context, Result, ensure};
use platoon_core::calibrate::{CalibrationConfig, calibrate};
use platoon_core::{CarFollowingModel, Idm};
use platoon_data::split;
use platoon_model::idm_file::{self, IdmFile};
use platoon_train::Variant;
use serde::Serialize;

/// The splits of the table, in order: the three leave-one-group-out splits, then the paper's.
pub const CROSS_SPLITS: &[&str] = &[
    "holdout-i80",
    "holdout-astazero-human",
    "holdout-astazero-acc",
    "i80-lane2",
];

#[derive(Debug, Serialize)]
struct Row {
    split: String,
    description: String,
    eval_windows: usize,
    fit_windows: usize,
    learned_mae_m: Vec<f64>,
    learned_mmaae_m: Vec<f64>,
    calibrated_idm_mae_m: f64,
    calibrated_idm_mmaae_m: f64,
    calibrated_idm: platoon_core::IdmParams,
    paper_idm_mae_m: f64,
    paper_idm_mmaae_m: f64,
}

/// Runs the experiment.
pub fn run(a: &ExperimentArgs) -> Result<()> {
    ensure!(
        a.seeds >= 1 && a.jobs >= 1 && a.epochs >= 1,
        "--seeds, --jobs and --epochs must be at least 1"
    );
    let opts = a.training.prep.split_options()?;
    let mut rows = Vec::new();
    for &name in CROSS_SPLITS {
        let spec = split::spec(name)?;
        let out = a.out.join(name);
        let sa = ExperimentArgs {
            training: crate::TrainingSplit {
                split: name.to_string(),
                ..a.training.clone()
            },
            out: out.clone(),
            ..a.clone()
        };
        let models_dir = out.join("models");
        std::fs::create_dir_all(&models_dir)
            .with_context(|| format!("creating {}", models_dir.display()))?;
        let v = Variant::IntLstm;
        let runs: Vec<Run> = (1..=a.seeds)
            .map(|seed| {
                let r = Run {
                    variant: v,
                    schedule: v.default_schedule(),
                    seed,
                    dir: Default::default(),
                };
                Run {
                    dir: models_dir.join(r.key()),
                    ..r
                }
            })
            .collect();
        println!("== {name}: {}", spec.description);
        train_all(&sa, &runs)?;

        let sp = split::load_split(&a.training.data.data_dir, name, &opts)?;
        ensure!(
            !sp.eval.is_empty(),
            "split {name} has no evaluation windows"
        );
        let idm_dir = out.join("idm-calibrated");
        let cal = match idm_file::load(&idm_dir) {
            Ok(f) if f.training["split"] == name => f,
            _ => {
                println!("   calibrating IDM on {} fit windows …", sp.fit.len());
                let c = calibrate(
                    &sp.fit,
                    &sp.validation,
                    &CalibrationConfig::default(),
                    DEFAULT_VEHICLE_LENGTH,
                    &mut |_, _| {},
                );
                let f = IdmFile {
                    name: "idm-calibrated".into(),
                    params: c.params,
                    training: serde_json::json!({
                        "split": name, "fit_windows": sp.fit.len(),
                        "validation_windows": sp.validation.len(),
                        "config": CalibrationConfig::default(), "chosen_restart": c.chosen,
                        "restarts": c.restarts,
                    }),
                    content_hash: None,
                };
                idm_file::save(&idm_dir, &f)?;
                f
            }
        };
        let score = |m: &dyn CarFollowingModel| -> Result<(f64, f64)> {
            let s = crate::eval::score(m, &sp.eval)?;
            Ok((s.metrics.mae_m, s.metrics.mmaae_m))
        };
        let (mut lm, mut lx) = (Vec::new(), Vec::new());
        for r in &runs {
            let model = platoon_model::checkpoint::load_model(&r.dir)
                .with_context(|| format!("loading {}", r.dir.display()))?;
            let (m, x) = score(&model)?;
            lm.push(m);
            lx.push(x);
        }
        let (cm, cx) = score(&cal.model())?;
        let (pm, px) = score(&Idm::paper())?;
        println!(
            "   Int-LSTM {} / {}, calibrated IDM {cm:.2} / {cx:.2}, paper IDM {pm:.2} / {px:.2} (MAE / MMaAE, m)",
            mean_sd(&lm),
            mean_sd(&lx)
        );
        rows.push(Row {
            split: name.into(),
            description: spec.description.into(),
            eval_windows: sp.eval.len(),
            fit_windows: sp.fit.len(),
            learned_mae_m: lm,
            learned_mmaae_m: lx,
            calibrated_idm_mae_m: cm,
            calibrated_idm_mmaae_m: cx,
            calibrated_idm: cal.params,
            paper_idm_mae_m: pm,
            paper_idm_mmaae_m: px,
        });
    }

    let mut md = String::from("# Cross-data: leave one source group out\n\n");
    md.push_str(&format!(
        "Each row trains on every other group's spans (those sharing no vehicle with the evaluated \
         ones; fit windows at a 2 s stride, validation windows for model selection) and scores the \
         held-out group's {} s windows at dt {} s, leader prescribed. Int-LSTM: mean ± sd over {} \
         seeds, {} epochs, backend {}. Calibrated IDM: `platoon calibrate` on the same fit windows. \
         Paper IDM: Table III's parameters. The last row is the paper's protocol (i80-lane2).\n\n",
        a.training.prep.window,
        a.training.prep.dt,
        a.seeds,
        a.epochs,
        a.backend.name()
    ));
    md.push_str("| evaluated on (split) | windows | Int-LSTM MAE | Int-LSTM MMaAE | calibrated IDM MAE | calibrated IDM MMaAE | paper IDM MAE | paper IDM MMaAE | calibrated IDM (a, b, v0, s0, T) |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for r in &rows {
        let p = &r.calibrated_idm;
        md.push_str(&format!(
            "| `{}` | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2}, {:.2}, {:.1}, {:.2}, {:.2} |\n",
            r.split,
            r.eval_windows,
            mean_sd(&r.learned_mae_m),
            mean_sd(&r.learned_mmaae_m),
            r.calibrated_idm_mae_m,
            r.calibrated_idm_mmaae_m,
            r.paper_idm_mae_m,
            r.paper_idm_mmaae_m,
            p.accel.get(),
            p.decel.get(),
            p.desired_speed.get(),
            p.min_gap.get(),
            p.time_headway.get()
        ));
    }
    md.push_str(&crate::experiment::made_by("cross-data", a));
    std::fs::create_dir_all(&a.out)?;
    write_atomically(&a.out.join("cross_data.md"), |w| {
        Ok(w.write_all(md.as_bytes())?)
    })?;
    write_atomically(&a.out.join("cross_data.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &rows)?;
        Ok(())
    })?;
    print!("{md}");
    Ok(())
}
