//! `platoon calibrate`: IDM's parameters fitted to a split's training windows (the calibrated
//! baseline of the car-following literature), written as a model folder like any other.

use crate::TrainingSplit;
use crate::models::DEFAULT_VEHICLE_LENGTH;
use anyhow::{Context, Result, ensure};
use indicatif::{ProgressBar, ProgressStyle};
use platoon_core::calibrate::{CalibrationConfig, IdmBounds, calibrate};
use platoon_model::idm_file::{self, IdmFile};
use serde_json::json;
use std::path::PathBuf;

/// Flags of `platoon calibrate`.
#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub training: TrainingSplit,
    /// Nelder–Mead restarts (the first starts at the paper's parameters, the others at seeded
    /// random points of the bounds).
    #[arg(long, default_value_t = 4)]
    pub restarts: usize,
    /// Iterations per restart.
    #[arg(long, default_value_t = 150)]
    pub iterations: usize,
    /// Seed of the restarts' starting points.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The model's name in tables and on the server.
    #[arg(long, default_value = "idm-calibrated")]
    pub name: String,
    /// Model folder to write (model.json).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `platoon calibrate`.
pub fn run(a: &CalibrateArgs) -> Result<()> {
    ensure!(a.restarts >= 1, "--restarts must be at least 1");
    let opts = a.training.prep.split_options()?;
    let sp = a.training.data.load_split(&a.training.split, &opts)?;
    ensure!(
        !sp.fit.is_empty(),
        "split `{}` has no fit windows",
        a.training.split
    );
    let cfg = CalibrationConfig {
        bounds: IdmBounds::LITERATURE,
        restarts: a.restarts,
        iterations: a.iterations,
        seed: a.seed,
    };
    println!(
        "calibrating IDM on {} fit windows of {} (validation: {}), {} restarts × ≤ {} Nelder–Mead iterations",
        sp.fit.len(),
        a.training.split,
        sp.validation.len(),
        cfg.restarts,
        cfg.iterations
    );
    let pb = ProgressBar::new(cfg.restarts as u64);
    pb.set_style(
        ProgressStyle::with_template("   restarts {pos}/{len} [{bar:25}] {msg} {elapsed}")
            .expect("static template")
            .progress_chars("=> "),
    );
    let t0 = std::time::Instant::now();
    let cal = calibrate(
        &sp.fit,
        &sp.validation,
        &cfg,
        DEFAULT_VEHICLE_LENGTH,
        &mut |i, r| {
            pb.inc(1);
            pb.set_message(format!(
                "#{i}: fit MAE {:.2} m, validation MAE {:.2} m",
                r.fit_mae_m, r.validation_mae_m
            ));
            tracing::debug!(
                restart = i,
                fit = r.fit_mae_m,
                validation = r.validation_mae_m,
                "restart"
            );
        },
    );
    pb.finish_and_clear();
    println!(
        "{:<8} {:>7} {:>7} {:>7} {:>6} {:>6} {:>10} {:>10} {:>6}",
        "restart", "a", "b", "v0", "s0", "T", "fit MAE", "val MAE", "evals"
    );
    for (i, r) in cal.restarts.iter().enumerate() {
        let p = &r.params;
        println!(
            "{:<8} {:>7.3} {:>7.3} {:>7.2} {:>6.2} {:>6.2} {:>10.3} {:>10.3} {:>6}{}",
            i,
            p.accel.get(),
            p.decel.get(),
            p.desired_speed.get(),
            p.min_gap.get(),
            p.time_headway.get(),
            r.fit_mae_m,
            r.validation_mae_m,
            r.evaluations,
            if i == cal.chosen {
                "  ← chosen (validation)"
            } else {
                ""
            }
        );
    }
    let training = json!({
        "method": "Nelder–Mead on the closed-loop position MAE of the fit windows, bounded, seeded restarts; the restart with the lowest validation MAE is kept (platoon_core::calibrate)",
        "split": a.training.split,
        "prepare": {"dt_s": a.training.prep.dt, "window_s": a.training.prep.window, "train_stride_s": a.training.prep.train_stride, "smooth_s": a.training.prep.smooth},
        "fit_windows": sp.fit.len(),
        "validation_windows": sp.validation.len(),
        "config": cfg,
        "chosen_restart": cal.chosen,
        "restarts": cal.restarts,
        "seconds": t0.elapsed().as_secs_f64(),
        "command": std::env::args().collect::<Vec<_>>().join(" "),
    });
    let file = IdmFile {
        name: a.name.clone(),
        params: cal.params,
        training,
        content_hash: None,
    };
    let hash =
        idm_file::save(&a.out, &file).with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "wrote {} (content hash {}); score it with `platoon eval --model {}`",
        a.out.join("model.json").display(),
        &hash[..16],
        a.out.display()
    );
    Ok(())
}
