//! Training: the paper's Algorithms 1 and 2 with scheduled sampling.
//!
//! | variant        | leader input           | default schedule    | paper            |
//! |----------------|------------------------|---------------------|------------------|
//! | `lstm`         | recorded (pairs)       | always actual       | LSTM (Alg. 1)    |
//! | `lstm-ss`      | recorded (pairs)       | inverse sigmoid     | LSTM + SS        |
//! | `lstm-platoon` | fed state of the one ahead | always actual   | LSTM + platoon   |
//! | `int-lstm`     | fed state of the one ahead | inverse sigmoid | Int-LSTM (Alg. 2)|
//!
//! Every variant sees the same training windows (5-vehicle platoons, 4 followers each); the loss
//! is always the position MSE over followers and steps. Note that with ε = 1 every fed state is
//! the recorded one, so `lstm-platoon` then computes exactly what `lstm` computes: platoon-level
//! training only differs from pair training once generated states are fed (ε < 1). The table rows
//! are kept, as in the paper, and measured.
//!
//! Each epoch: shuffle (seeded), minibatches, one Adam step per batch with gradient-norm clipping,
//! then a closed-loop validation (ε = 0, platoon generation exactly as at inference) on held-out
//! windows. The weights of the epoch with the lowest validation MAE are returned.

use crate::net::LstmNet;
use crate::rollout::{RolloutBatch, bernoulli_mask, position_mse, rollout};
use crate::schedule::Schedule;
use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Device;
use platoon_core::rng::SplitMix64;
use platoon_core::{Metrics, PlatoonWindow, Seconds};
use platoon_model::{LstmModel, LstmWeights, Normalizer};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The four model variants of the paper's Table IV.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Vehicle pairs, actual inputs (Algorithm 1).
    Lstm,
    /// Vehicle pairs with scheduled sampling.
    LstmSs,
    /// Platoon-level training and loss, actual inputs.
    LstmPlatoon,
    /// Platoon-level training with scheduled sampling (Algorithm 2).
    IntLstm,
}

/// All variants, in Table IV order.
pub const ALL_VARIANTS: [Variant; 4] = [
    Variant::Lstm,
    Variant::LstmPlatoon,
    Variant::LstmSs,
    Variant::IntLstm,
];

impl Variant {
    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lstm => "lstm",
            Self::LstmSs => "lstm-ss",
            Self::LstmPlatoon => "lstm-platoon",
            Self::IntLstm => "int-lstm",
        }
    }
    /// The paper's row label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Lstm => "LSTM",
            Self::LstmSs => "LSTM + scheduled sampling",
            Self::LstmPlatoon => "LSTM + platoon-level training",
            Self::IntLstm => "Int-LSTM",
        }
    }
    /// Whether the leader of follower i is the fed state of vehicle i−1 (platoon-level) rather
    /// than the record (pairs).
    pub fn platoon(self) -> bool {
        matches!(self, Self::LstmPlatoon | Self::IntLstm)
    }
    /// The schedule the paper pairs with it.
    pub fn default_schedule(self) -> Schedule {
        match self {
            Self::Lstm | Self::LstmPlatoon => Schedule::AlwaysActual,
            Self::LstmSs | Self::IntLstm => Schedule::InverseSigmoid,
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ALL_VARIANTS
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown variant `{s}` (known: {})",
                    ALL_VARIANTS.map(Variant::name).join(", ")
                )
            })
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The CPU backends burn offers, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// burn's pure-Rust CPU backend (the faster one here, see the benchmarks).
    Flex,
    /// The ndarray backend (deprecated by burn in 0.22).
    Ndarray,
}

impl Backend {
    /// Both backends.
    pub const ALL: [Backend; 2] = [Backend::Flex, Backend::Ndarray];
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Flex => "flex",
            Self::Ndarray => "ndarray",
        }
    }
    /// A plain (inference) device.
    pub fn device(self) -> Device {
        match self {
            Self::Flex => Device::flex(),
            // The design card names ndarray; burn 0.22 deprecates it in favour of flex.
            #[allow(deprecated)]
            Self::Ndarray => Device::ndarray(),
        }
    }
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("unknown backend `{s}` (known: flex, ndarray)"))
    }
}

/// Everything that determines a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The variant.
    pub variant: Variant,
    /// The decay schedule of ε.
    pub schedule: Schedule,
    /// Hidden sizes of the stacked LSTM layers (paper: 10, 10, 5).
    pub hidden: Vec<usize>,
    /// Epochs (paper: 100; also the schedules' `epoch` parameter).
    pub epochs: usize,
    /// Windows per minibatch.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Gradient-norm clipping threshold.
    pub clip_norm: f32,
    /// Seed of initialisation, shuffling and the sampling draws.
    pub seed: u64,
    /// burn backend.
    pub backend: Backend,
    /// Decision interval, seconds.
    pub dt_s: f64,
    /// The IDM the network is trained as a residual on (`None`, absent from older records: the
    /// network alone). The network's head starts at zero, so that training starts from this
    /// IDM exactly and the network learns what IDM leaves unexplained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<platoon_core::IdmParams>,
    /// The bound of a residual network, m/s² (`None`, absent from older records: unbounded): the
    /// network's answer `r` enters as `bound · tanh(r / bound)`, so that the model is never more
    /// than `bound` away from its base IDM ([`platoon_model::LstmModel::with_residual_bound`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_bound: Option<f64>,
}

impl TrainConfig {
    /// The defaults for a variant: its paper schedule, 100 epochs, batches of 32, lr 1e-3, clip 1.
    pub fn new(variant: Variant) -> Self {
        Self {
            variant,
            schedule: variant.default_schedule(),
            hidden: vec![10, 10, 5],
            epochs: 100,
            batch_size: 32,
            learning_rate: 1e-3,
            clip_norm: 1.0,
            seed: 1,
            backend: Backend::Flex,
            dt_s: 0.5,
            base: None,
            residual_bound: None,
        }
    }
}

/// One epoch of the training log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// Epoch number, 1-based.
    pub epoch: usize,
    /// ε used in this epoch.
    pub epsilon: f64,
    /// Mean training loss (position MSE, m²) over the epoch's batches.
    pub train_loss: f64,
    /// Closed-loop validation MAE, metres.
    pub val_mae_m: f64,
    /// Closed-loop validation MMaAE, metres.
    pub val_mmaae_m: f64,
    /// Wall time of the epoch's training (validation excluded), seconds.
    pub seconds: f64,
}

/// What training produced.
#[derive(Clone, Debug)]
pub struct Trained {
    /// The selected weights (best validation MAE).
    pub weights: LstmWeights,
    /// The normalisation statistics (from the training windows).
    pub norm: Normalizer,
    /// Per-epoch log.
    pub log: Vec<EpochLog>,
    /// The epoch whose weights were kept (1-based).
    pub best_epoch: usize,
}

/// Why training cannot run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// No training windows.
    #[error("no training windows")]
    NoData,
    /// Windows of several shapes or another dt than configured.
    #[error(
        "training windows must all have {vehicles} vehicles, {samples} samples and dt = {dt} s; window {window} differs"
    )]
    Shape {
        /// Expected vehicles.
        vehicles: usize,
        /// Expected samples.
        samples: usize,
        /// Expected dt.
        dt: f64,
        /// The offending window.
        window: String,
    },
    /// A bad configuration value.
    #[error("invalid training configuration: {0}")]
    Config(String),
}

/// Input and acceleration statistics of the training windows, over every follower and step.
///
/// Inputs (v, Δv, Δx) at steps 0..T−1; accelerations implied by the speeds,
/// `(v(t+1) − v(t)) / dt`. Standard deviations are floored at 1e-3 so a constant input cannot
/// divide by zero.
pub fn normalizer(windows: &[PlatoonWindow]) -> Normalizer {
    let mut s = [[0.0f64; 2]; 4];
    let mut n = 0usize;
    for w in windows {
        let dt = w.dt.get();
        for i in 1..w.vehicles() {
            for k in 0..w.samples() - 1 {
                let v = w.v[i][k].get();
                let vals = [
                    v,
                    w.v[i - 1][k].get() - v,
                    (w.x[i - 1][k] - w.x[i][k]).get(),
                    (w.v[i][k + 1].get() - v) / dt,
                ];
                for (acc, x) in s.iter_mut().zip(vals) {
                    acc[0] += x;
                    acc[1] += x * x;
                }
                n += 1;
            }
        }
    }
    let n = n.max(1) as f64;
    let ms = |a: [f64; 2]| {
        let m = a[0] / n;
        (
            m as f32,
            ((a[1] / n - m * m).max(0.0).sqrt().max(1e-3)) as f32,
        )
    };
    let (m0, s0) = ms(s[0]);
    let (m1, s1) = ms(s[1]);
    let (m2, s2) = ms(s[2]);
    let (ma, sa) = ms(s[3]);
    Normalizer {
        mean: [m0, m1, m2],
        std: [s0, s1, s2],
        accel_mean: ma,
        accel_std: sa,
    }
}

/// Closed-loop (ε = 0) platoon generation of `windows` with exported weights, scored.
///
/// `None` when the weights are not a valid model (e.g. NaN after a diverged step).
pub fn closed_loop_metrics(
    weights: &LstmWeights,
    norm: &Normalizer,
    dt: Seconds,
    base: Option<platoon_core::IdmParams>,
    residual_bound: Option<f64>,
    windows: &[PlatoonWindow],
) -> Option<Metrics> {
    let model = LstmModel::new("validation", dt, *norm, weights.clone())
        .ok()?
        .with_base(base)
        .with_residual_bound(residual_bound);
    platoon_core::score::score(&model, windows)
        .ok()
        .map(|s| s.metrics)
}

/// Trains a model. `on_epoch` is called after every epoch (progress bars, logs).
pub fn train(
    cfg: &TrainConfig,
    train_windows: &[PlatoonWindow],
    val_windows: &[PlatoonWindow],
    on_epoch: &mut dyn FnMut(&EpochLog),
) -> Result<Trained, TrainError> {
    let first = train_windows.first().ok_or(TrainError::NoData)?;
    let (vehicles, samples) = (first.vehicles(), first.samples());
    for w in train_windows.iter().chain(val_windows) {
        if w.vehicles() != vehicles
            || w.samples() != samples
            || (w.dt.get() - cfg.dt_s).abs() > 1e-9
        {
            return Err(TrainError::Shape {
                vehicles,
                samples,
                dt: cfg.dt_s,
                window: w.id.to_string(),
            });
        }
    }
    if vehicles < 2 || samples < 2 {
        return Err(TrainError::Config(
            "windows need a leader, a follower and two samples".into(),
        ));
    }
    if cfg.hidden.is_empty() || cfg.hidden.contains(&0) {
        return Err(TrainError::Config(format!(
            "hidden sizes must be non-empty and positive, got {:?}",
            cfg.hidden
        )));
    }
    match (cfg.residual_bound, cfg.base) {
        (Some(b), _) if !(b.is_finite() && b > 0.0) => {
            return Err(TrainError::Config(format!(
                "the residual bound must be a positive number of m/s², got {b}"
            )));
        }
        (Some(_), None) => {
            return Err(TrainError::Config(
                "a residual bound needs a base IDM to be a residual on".into(),
            ));
        }
        _ => {}
    }
    if cfg.epochs == 0
        || cfg.batch_size == 0
        || cfg.learning_rate.is_nan()
        || cfg.learning_rate <= 0.0
    {
        return Err(TrainError::Config(
            "epochs, batch size and learning rate must be positive".into(),
        ));
    }

    let device = cfg.backend.device().autodiff();
    device.seed(cfg.seed);
    let mut rng = SplitMix64::new(cfg.seed ^ 0x5EED_CAFE_F00D_D00D);
    let norm = normalizer(train_windows);
    let mut net = LstmNet::new(&cfg.hidden, &device);
    if cfg.base.is_some() {
        net = net.with_zero_head();
    }
    let mut optim = AdamConfig::new()
        .with_grad_clipping(Some(GradientClippingConfig::Norm(cfg.clip_norm)))
        .init();
    let dt = Seconds(cfg.dt_s);
    let mut order: Vec<usize> = (0..train_windows.len()).collect();
    let mut log = Vec::with_capacity(cfg.epochs);
    let (mut best, mut best_epoch, mut best_mae) = (net.valid().to_weights(), 0, f64::INFINITY);

    for epoch in 0..cfg.epochs {
        let eps = cfg.schedule.epsilon(epoch, cfg.epochs);
        let started = Instant::now();
        rng.shuffle(&mut order);
        let (mut loss_sum, mut batches) = (0.0, 0usize);
        for chunk in order.chunks(cfg.batch_size) {
            let ws: Vec<&PlatoonWindow> = chunk.iter().map(|&k| &train_windows[k]).collect();
            let batch = RolloutBatch::new(&ws, &device);
            let mask = bernoulli_mask(
                [ws.len(), vehicles - 1, samples - 1],
                eps,
                &mut rng,
                &device,
            );
            let x_gen = rollout(
                &net,
                &batch,
                mask,
                cfg.variant.platoon(),
                &norm,
                dt.get() as f32,
                cfg.base.as_ref(),
                cfg.residual_bound.map(|b| b as f32),
            );
            let loss = position_mse(x_gen, &batch);
            loss_sum += f64::from(loss.clone().into_scalar::<f32>());
            batches += 1;
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(cfg.learning_rate, net, grads);
        }
        let seconds = started.elapsed().as_secs_f64();
        let weights = net.valid().to_weights();
        let (val_mae_m, val_mmaae_m) = if val_windows.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            closed_loop_metrics(
                &weights,
                &norm,
                dt,
                cfg.base,
                cfg.residual_bound,
                val_windows,
            )
            .map_or((f64::NAN, f64::NAN), |m| (m.mae_m, m.mmaae_m))
        };
        // Select by validation MAE (by training loss when there is no validation set). A NaN
        // MAE (a diverged rollout) never wins.
        let score = if val_windows.is_empty() {
            loss_sum / batches as f64
        } else {
            val_mae_m
        };
        if score < best_mae {
            (best, best_epoch, best_mae) = (weights, epoch + 1, score);
        }
        let entry = EpochLog {
            epoch: epoch + 1,
            epsilon: eps,
            train_loss: loss_sum / batches as f64,
            val_mae_m,
            val_mmaae_m,
            seconds,
        };
        on_epoch(&entry);
        log.push(entry);
    }
    if best_epoch == 0 {
        best = net.valid().to_weights();
        best_epoch = cfg.epochs;
    }
    Ok(Trained {
        weights: best,
        norm,
        log,
        best_epoch,
    })
}
