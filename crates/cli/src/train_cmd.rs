//! `platoon train`: fit an LSTM variant on a split's training windows and save a checkpoint.

use crate::{TrainingSplit, plots, progress};
use anyhow::{Context, Result, ensure};
use platoon_core::OperatingDomain;
use platoon_data::split;
use platoon_model::checkpoint::{
    self, BestValidation, Checkpoint, DataFileRecord, PrepareRecord, TrainingRecord,
};
use platoon_train::{Backend, EpochLog, Schedule, TrainConfig, Variant};
use std::path::PathBuf;

/// Flags of `platoon train`.
#[derive(clap::Args, Debug, Clone)]
pub struct TrainArgs {
    /// lstm | lstm-ss | lstm-platoon | int-lstm (the paper's Table IV rows).
    #[arg(long, default_value = "int-lstm")]
    pub variant: Variant,
    /// Decay schedule of ε (always-actual | linear | exponential | inverse-sigmoid |
    /// always-generated); default: the variant's (always-actual for lstm and lstm-platoon,
    /// inverse-sigmoid for lstm-ss and int-lstm).
    #[arg(long)]
    pub schedule: Option<Schedule>,
    #[command(flatten)]
    pub training: TrainingSplit,
    /// Training epochs (also the schedules' `epoch` parameter).
    #[arg(long, default_value_t = 100)]
    pub epochs: usize,
    /// Seed of initialisation, shuffling and the scheduled-sampling draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Windows per minibatch.
    #[arg(long, default_value_t = 32)]
    pub batch_size: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Gradient-norm clipping threshold.
    #[arg(long, default_value_t = 1.0)]
    pub clip: f32,
    /// Hidden sizes of the stacked LSTM layers.
    #[arg(long, value_delimiter = ',', default_value = "10,10,5")]
    pub hidden: Vec<usize>,
    /// burn backend: flex (default, faster here) or ndarray.
    #[arg(long, default_value = "flex")]
    pub backend: Backend,
    /// Use only the first N fit windows and N/4 validation windows (smoke tests).
    #[arg(long)]
    pub max_windows: Option<usize>,
    /// The model's name in its card (`model.json`, what servers and tables call it); default:
    /// the variant's name (with `-residual` after it for `--residual-on`).
    #[arg(long)]
    pub name: Option<String>,
    /// Train the network as a residual on this IDM model folder (as `platoon calibrate` writes
    /// it; calibrate it on the same split): the model's acceleration is then IDM's plus the
    /// network's, the network starts at zero, and the checkpoint records the IDM as its `base`.
    /// `idm`: the paper's Table III IDM.
    #[arg(long, value_name = "IDM_DIR")]
    pub residual_on: Option<PathBuf>,
    /// Bound the residual (with --residual-on) to ±B m/s²: the network's answer r enters as
    /// B·tanh(r/B), so that the model stays within B of its IDM however far outside its data it
    /// is asked, and cannot cancel IDM's pull towards its gap. Unbounded when not given.
    #[arg(long, value_name = "B", requires = "residual_on")]
    pub residual_bound: Option<f64>,
    /// What a drop-in session (`platoon serve`, SUMO) adds the residual to (with
    /// --residual-on): `trained`, the IDM it was trained on; `vehicle`, each vehicle's own IDM
    /// (its vType's accel, decel, minGap and tau; the trained IDM's desired speed, the allowed
    /// speed a limit), so that a vType's headway keeps its meaning. Offline scoring always uses
    /// the trained IDM.
    #[arg(long, value_enum, default_value = "trained", requires = "residual_on")]
    pub drop_in_base: DropInBaseArg,
    /// Checkpoint folder to write (weights.safetensors, model.json, training_log.csv,
    /// training_curve.svg).
    #[arg(long)]
    pub out: PathBuf,
}

/// `--drop-in-base`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum DropInBaseArg {
    /// The IDM the network was trained on.
    Trained,
    /// Each vehicle's own IDM.
    Vehicle,
}

/// Runs `platoon train`.
pub fn run(a: &TrainArgs) -> Result<()> {
    if let Some(name) = &a.name {
        ensure!(
            !name.trim().is_empty() && !name.contains('+'),
            "--name {name:?}: must be a non-empty name without `+` (which joins ensembles)"
        );
    }
    let opts = a.training.prep.split_options()?;
    let sp = a.training.data.load_split(&a.training.split, &opts)?;
    let (mut fit, mut val) = (sp.fit.clone(), sp.validation.clone());
    if let Some(n) = a.max_windows {
        ensure!(n > 0, "--max-windows must be positive");
        fit.truncate(n);
        val.truncate((n / 4).max(1));
    }
    ensure!(
        !fit.is_empty(),
        "split `{}` has no training windows",
        a.training.split
    );
    let base = match &a.residual_on {
        Some(dir) if dir.as_os_str() == "idm" => Some(platoon_core::IdmParams::PAPER),
        Some(dir) => Some(
            platoon_model::idm_file::load(dir)
                .with_context(|| format!("--residual-on {}", dir.display()))?
                .params,
        ),
        None => None,
    };
    let cfg = TrainConfig {
        variant: a.variant,
        schedule: a.schedule.unwrap_or(a.variant.default_schedule()),
        hidden: a.hidden.clone(),
        epochs: a.epochs,
        batch_size: a.batch_size,
        learning_rate: a.lr,
        clip_norm: a.clip,
        seed: a.seed,
        backend: a.backend,
        dt_s: a.training.prep.dt,
        base,
        residual_bound: a.residual_bound,
    };
    tracing::info!(
        variant = %cfg.variant, schedule = %cfg.schedule, fit = fit.len(), validation = val.len(),
        epochs = cfg.epochs, seed = cfg.seed, backend = cfg.backend.name(), "training"
    );
    let pb = progress::epochs(cfg.epochs as u64, cfg.variant.name());
    let trained = platoon_train::train(&cfg, &fit, &val, &mut |e: &EpochLog| {
        pb.set_message(format!(
            "ε {:.2} loss {:.3} m² val MAE {:.2} m",
            e.epsilon, e.train_loss, e.val_mae_m
        ));
        pb.inc(1);
        tracing::debug!(
            epoch = e.epoch,
            epsilon = e.epsilon,
            loss = e.train_loss,
            val_mae = e.val_mae_m,
            "epoch"
        );
    })?;
    pb.finish_and_clear();

    let best = &trained.log[trained.best_epoch - 1];
    // The files the split read (every source for a split that names none), for the card.
    let data_files: Vec<DataFileRecord> =
        split::split_files(&a.training.data.data_dir, &a.training.split)?
            .iter()
            .map(|p| DataFileRecord {
                file: p.file_name().and_then(|n| n.to_str()).map(str::to_string),
                bytes: std::fs::metadata(p).map(|m| m.len()).ok(),
            })
            .collect();
    let record = TrainingRecord {
        config: cfg.clone(),
        split: a.training.split.clone(),
        prepare: PrepareRecord {
            dt_s: a.training.prep.dt,
            window_s: a.training.prep.window,
            train_stride_s: a.training.prep.train_stride,
            smooth_s: a.training.prep.smooth,
        },
        fit_windows: fit.len(),
        validation_windows: val.len(),
        data_files,
        best_epoch: trained.best_epoch,
        best_validation: BestValidation {
            mae_m: best.val_mae_m,
            mmaae_m: best.val_mmaae_m,
            train_loss: best.train_loss,
        },
        seconds_per_epoch: trained.log.iter().map(|e| e.seconds).sum::<f64>()
            / trained.log.len() as f64,
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let training = serde_json::to_value(&record).context("recording the training run")?;
    let name = match (&a.name, base) {
        (Some(n), _) => n.clone(),
        (None, Some(_)) => format!("{}-residual", cfg.variant.name()),
        (None, None) => cfg.variant.name().to_string(),
    };
    let mut ck = Checkpoint::new(
        name,
        platoon_core::Seconds(a.training.prep.dt),
        trained.norm,
        trained.weights.clone(),
        training,
    );
    // The region of inputs the model was trained on: the drop-in layer trusts it there.
    let inputs = fit
        .iter()
        .chain(&val)
        .flat_map(platoon_core::drive::window_inputs);
    if let Some(d) = OperatingDomain::measure(inputs, platoon_core::drive::DOMAIN_QUANTILE) {
        ck = ck.with_domain(d);
    }
    if let Some(b) = base {
        ck = ck.with_base(b);
        ck.residual_bound = a.residual_bound;
        ck.drop_in_base = match a.drop_in_base {
            DropInBaseArg::Trained => checkpoint::DropInBase::Trained,
            DropInBaseArg::Vehicle => checkpoint::DropInBase::Vehicle,
        };
    }
    let hash = checkpoint::save(&a.out, &ck)
        .with_context(|| format!("saving checkpoint to {}", a.out.display()))?;
    crate::eval::write_atomically(&a.out.join("training_log.csv"), |w| {
        writeln!(
            w,
            "epoch,epsilon,train_loss_m2,val_mae_m,val_mmaae_m,seconds"
        )?;
        for e in &trained.log {
            writeln!(
                w,
                "{},{:.6},{:.6},{:.4},{:.4},{:.3}",
                e.epoch, e.epsilon, e.train_loss, e.val_mae_m, e.val_mmaae_m, e.seconds
            )?;
        }
        Ok(())
    })?;
    plots::training_curve(
        &a.out.join("training_curve.svg"),
        &format!("{} ({})", cfg.variant, cfg.schedule),
        &trained.log,
        trained.best_epoch,
    )?;
    println!(
        "{} trained {} epochs ({:.2} s/epoch on {}); kept epoch {} (validation MAE {:.2} m, MMaAE {:.2} m)",
        cfg.variant,
        cfg.epochs,
        trained.log.iter().map(|e| e.seconds).sum::<f64>() / trained.log.len() as f64,
        cfg.backend.name(),
        trained.best_epoch,
        best.val_mae_m,
        best.val_mmaae_m
    );
    println!(
        "checkpoint {} (content hash {})",
        a.out.display(),
        &hash[..16.min(hash.len())]
    );
    Ok(())
}
