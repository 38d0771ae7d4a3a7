//! Checkpoints on disk: a directory with `weights.safetensors` and `model.json`.
//!
//! The checkpoint files are the one source of truth for a trained model: the trainer converts
//! its module into [`LstmWeights`] and calls [`save`]; the CLI, offline generation and the server
//! call [`load`] (or [`load_model`] / [`load_for_dt`]).
//!
//! ## `weights.safetensors`
//!
//! Little-endian `F32` tensors, row-major, for layer `l` (0-based) of hidden size H and input
//! size D (3 for layer 0, the previous layer's H after), and the last layer's size `H_L`:
//!
//! | tensor | shape | meaning |
//! |---|---|---|
//! | `layers.{l}.w_x` | `[4H, D]` | input weights, gate rows i, f, g, o |
//! | `layers.{l}.w_h` | `[4H, H]` | recurrent weights, same row order |
//! | `layers.{l}.b`   | `[4H]`    | bias (the sum of both biases of a two-bias framework) |
//! | `head.w`         | `[H_L]`   | head weights |
//! | `head.b`         | `[1]`     | head bias |
//!
//! No other tensor may be present, and no `__metadata__` is written.
//!
//! ## `model.json`
//!
//! ```json
//! {
//!   "format": 1,
//!   "name": "int-lstm",
//!   "dt_s": 0.5,
//!   "inputs": ["v_mps", "delta_v_mps", "spacing_m"],
//!   "output": "accel_mps2",
//!   "hidden": [10, 10, 5],
//!   "normalizer": {"mean": [..3], "std": [..3], "accel_mean": 0.0, "accel_std": 1.0},
//!   "training": { "whatever the trainer records": "…" },
//!   "domain": { "quantile": 0.01, "speed_mps": {"low": …, "high": …, "margin": …}, … },
//!   "content_hash": "<64 hex digits>"
//! }
//! ```
//!
//! `domain` (optional; see `platoon_core::drive::OperatingDomain`) is the region of inputs the
//! training data covers, measured by `platoon model domain` or at the end of `platoon train`; a
//! checkpoint without it is trusted everywhere by the drop-in layer. A checkpoint without it
//! hashes as before.
//!
//! `base` (optional; `platoon_core::IdmParams`, the fields of an IDM model file's `params`)
//! makes the network a residual on that IDM: the model's acceleration is
//! `IDM_base(v, Δv, gap) + network(v, Δv, Δx)` (`platoon train --residual-on`). A build that
//! does not know the field refuses the file (unknown fields are refused), rather than serving
//! the residual alone as if it were the model.
//!
//! `residual_bound` (optional, m/s², > 0; only with `base`) bounds the residual: the network's
//! answer `r` enters as `bound · tanh(r / bound)` (`platoon train --residual-bound`).
//! `drop_in_base` (optional, only with `base`): `"trained"` (the default) or `"vehicle"`, which
//! makes a drop-in session add the residual to each vehicle's own IDM (its vType's accel, decel,
//! minGap and tau; `base`'s desired speed and δ) instead of `base`
//! ([`LstmModel::with_vehicle_base`]; `platoon train --drop-in-base`).
//!
//! `content_hash` is the lowercase hex SHA-256 of the bytes of `weights.safetensors` followed by
//! the *canonical JSON* of every other field of `model.json`: the object with its keys sorted
//! (by their UTF-8 bytes, at every depth), no whitespace, strings and numbers as `serde_json`
//! writes them. Reformatting `model.json` or reordering its keys therefore keeps the hash; any
//! change of a value or of a weight breaks it.
//!
//! [`save`] writes each file to a temporary file in the checkpoint directory and renames it into
//! place, so a reader never sees a half-written file; a crash between the two renames leaves a
//! pair whose hash does not match, which [`load`] rejects.

use crate::model::{LstmModel, ModelError};
use crate::weights::{INPUTS, LayerWeights, LstmWeights, Normalizer, WeightsError};
use platoon_core::{OperatingDomain, Seconds};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The `format` version this build writes and reads.
pub const FORMAT_VERSION: u64 = 1;
/// File name of the weights in a checkpoint directory.
pub const WEIGHTS_FILE: &str = "weights.safetensors";
/// File name of the description in a checkpoint directory.
pub const META_FILE: &str = "model.json";
/// The model inputs, in order, as recorded in `model.json`.
pub const INPUT_NAMES: [&str; INPUTS] = ["v_mps", "delta_v_mps", "spacing_m"];
/// The model output as recorded in `model.json`.
pub const OUTPUT_NAME: &str = "accel_mps2";

/// A trained model with its description: what [`save`] writes and [`load`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Short name for tables, logs and the server (`int-lstm`, …).
    pub name: String,
    /// The decision interval the model was trained at.
    pub dt: Seconds,
    /// Input and output normalisation.
    pub normalizer: Normalizer,
    /// The weights.
    pub weights: LstmWeights,
    /// The trainer's record (variant, schedule, epochs, seed, backend, split, data files,
    /// command line, losses, …); opaque to this crate, `null` when there is none.
    pub training: Value,
    /// The region of inputs the training data covers, when measured.
    pub domain: Option<OperatingDomain>,
    /// The IDM the network is a residual on (`None`: the network alone; see
    /// [`LstmModel::with_base`]).
    pub base: Option<platoon_core::IdmParams>,
    /// The bound of the residual, m/s² (`None`: unbounded; see
    /// [`LstmModel::with_residual_bound`]).
    pub residual_bound: Option<f64>,
    /// What a drop-in session adds the residual to ([`LstmModel::with_vehicle_base`]).
    pub drop_in_base: DropInBase,
    /// The verified content hash, set by [`load`]; ignored by [`save`], which computes and
    /// returns it.
    pub content_hash: Option<String>,
}

/// What a drop-in session adds a residual network's answer to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DropInBase {
    /// The IDM the network was trained on (`base`), as offline.
    #[default]
    Trained,
    /// Each vehicle's own IDM: its vType's accel, decel, minGap and tau (the trained base's
    /// desired speed and δ).
    Vehicle,
}

impl DropInBase {
    fn is_trained(&self) -> bool {
        *self == DropInBase::Trained
    }
}

impl<'de> Deserialize<'de> for DropInBase {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match String::deserialize(d)?.as_str() {
            "trained" => Ok(DropInBase::Trained),
            "vehicle" => Ok(DropInBase::Vehicle),
            other => Err(serde::de::Error::custom(format!(
                "drop_in_base is {other:?}; it must be \"trained\" or \"vehicle\""
            ))),
        }
    }
}

/// What `platoon train` records in a checkpoint (`model.json`'s `training`): typed, so that
/// the experiments resume by comparing fields, not strings. `C` is the trainer's configuration
/// (`platoon_train::TrainConfig`; this crate does not depend on the trainer, so it is generic).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainingRecord<C> {
    /// Everything that determined the run (variant, schedule, epochs, seed, backend, …).
    pub config: C,
    /// The split whose training windows were used.
    pub split: String,
    /// How spans became windows.
    pub prepare: PrepareRecord,
    /// Windows the parameters were fitted on.
    pub fit_windows: usize,
    /// Windows the epoch was chosen on.
    pub validation_windows: usize,
    /// The data files read, with their sizes.
    pub data_files: Vec<DataFileRecord>,
    /// The chosen epoch (1-based).
    pub best_epoch: usize,
    /// Its validation metrics.
    pub best_validation: BestValidation,
    /// Mean wall time of an epoch.
    pub seconds_per_epoch: f64,
    /// The command line that trained it.
    pub command: String,
}

/// The window preparation of a training run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PrepareRecord {
    /// Decision interval, s.
    pub dt_s: f64,
    /// Window length, s.
    pub window_s: f64,
    /// Stride between training windows, s.
    pub train_stride_s: f64,
    /// Moving-average width, s, if positions were smoothed.
    pub smooth_s: Option<f64>,
}

/// One data file a run read.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DataFileRecord {
    /// Its file name.
    pub file: Option<String>,
    /// Its size in bytes.
    pub bytes: Option<u64>,
}

/// The validation metrics of the chosen epoch.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BestValidation {
    /// Closed-loop MAE on the validation windows, m.
    pub mae_m: f64,
    /// Closed-loop MMaAE on the validation windows, m.
    pub mmaae_m: f64,
    /// The training loss of that epoch.
    pub train_loss: f64,
}

impl Checkpoint {
    /// The training record as `platoon train` writes it, with the trainer's configuration
    /// type `C`; `None` when the checkpoint has none or another shape (an older trainer).
    pub fn training_record<C: serde::de::DeserializeOwned>(&self) -> Option<TrainingRecord<C>> {
        serde_json::from_value(self.training.clone()).ok()
    }

    /// A checkpoint to be saved (no content hash yet).
    pub fn new(
        name: impl Into<String>,
        dt: Seconds,
        normalizer: Normalizer,
        weights: LstmWeights,
        training: Value,
    ) -> Self {
        Self {
            name: name.into(),
            dt,
            normalizer,
            weights,
            training,
            domain: None,
            base: None,
            residual_bound: None,
            drop_in_base: DropInBase::Trained,
            content_hash: None,
        }
    }

    /// The same checkpoint with its operating domain recorded.
    pub fn with_domain(mut self, domain: OperatingDomain) -> Self {
        self.domain = Some(domain);
        self
    }

    /// The same checkpoint as a residual on IDM with `base`.
    pub fn with_base(mut self, base: platoon_core::IdmParams) -> Self {
        self.base = Some(base);
        self
    }

    /// The model for inference, carrying the content hash and the training record.
    pub fn into_model(self) -> Result<LstmModel, ModelError> {
        Ok(
            LstmModel::new(self.name, self.dt, self.normalizer, self.weights)?
                .with_provenance(self.content_hash, self.training)
                .with_domain(self.domain)
                .with_base(self.base)
                .with_residual_bound(self.residual_bound)
                .with_vehicle_base(self.drop_in_base == DropInBase::Vehicle),
        )
    }
}

impl LstmModel {
    /// [`Checkpoint::into_model`].
    pub fn from_checkpoint(checkpoint: Checkpoint) -> Result<Self, ModelError> {
        checkpoint.into_model()
    }
}

/// Everything that can go wrong saving or loading a checkpoint; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading, writing or renaming a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The directory does not exist or is not a directory.
    #[error("checkpoint directory {} does not exist or is not a directory", dir.display())]
    NoDirectory {
        /// The directory.
        dir: PathBuf,
    },
    /// One of the two files is missing.
    #[error("checkpoint {} has no {file}", dir.display())]
    MissingFile {
        /// The directory.
        dir: PathBuf,
        /// The missing file's name.
        file: &'static str,
    },
    /// `model.json` is not JSON, or a field has the wrong type.
    #[error("{}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// `model.json` has a format version this build does not know.
    #[error(
        "{}: format {found} is not a checkpoint format this build reads (it reads format {FORMAT_VERSION})",
        path.display()
    )]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The `format` value found, as JSON.
        found: String,
    },
    /// A required field of `model.json` is absent.
    #[error("{}: missing field `{field}`", path.display())]
    MissingField {
        /// The file.
        path: PathBuf,
        /// The field.
        field: &'static str,
    },
    /// A field of `model.json` has a value this model cannot have.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// `weights.safetensors` cannot be parsed.
    #[error("{}: not a valid safetensors file: {message}", path.display())]
    Safetensors {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// The tensors disagree with `model.json` (shape, dtype, a missing or an extra tensor).
    #[error("checkpoint {}: {message}", dir.display())]
    Tensors {
        /// The directory.
        dir: PathBuf,
        /// What differs, naming both files.
        message: String,
    },
    /// The weights are unusable (non-finite values, bad normaliser or dt).
    #[error("checkpoint {}: {source}", dir.display())]
    Model {
        /// The directory.
        dir: PathBuf,
        /// The cause.
        source: ModelError,
    },
    /// The files were changed after saving.
    #[error(
        "checkpoint {}: content hash mismatch: the weights or model.json were changed after saving \
         (model.json records {recorded}, the files hash to {computed})",
        dir.display()
    )]
    HashMismatch {
        /// The directory.
        dir: PathBuf,
        /// The hash in `model.json`.
        recorded: String,
        /// The hash of the files as found.
        computed: String,
    },
}

/// `model.json` without its hash.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    format: u64,
    name: String,
    dt_s: f64,
    inputs: Vec<String>,
    output: String,
    hidden: Vec<usize>,
    normalizer: Normalizer,
    training: Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    domain: Option<OperatingDomain>,
    /// The IDM the network is a residual on; absent for a network alone (so that a build that
    /// does not know residuals refuses the file instead of serving the residual as the model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base: Option<platoon_core::IdmParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    residual_bound: Option<f64>,
    #[serde(default, skip_serializing_if = "DropInBase::is_trained")]
    drop_in_base: DropInBase,
}

const META_FIELDS: [&str; 8] = [
    "format",
    "name",
    "dt_s",
    "inputs",
    "output",
    "hidden",
    "normalizer",
    "training",
];

/// Saves `checkpoint` into `dir` (created if needed), replacing any checkpoint there, and
/// returns the content hash written.
pub fn save(dir: impl AsRef<Path>, checkpoint: &Checkpoint) -> Result<String, CheckpointError> {
    let dir = dir.as_ref();
    let model_err = |source| CheckpointError::Model {
        dir: dir.to_path_buf(),
        source,
    };
    if !(checkpoint.dt.get().is_finite() && checkpoint.dt.get() > 0.0) {
        return Err(model_err(ModelError::BadDt(checkpoint.dt.get())));
    }
    checkpoint
        .weights
        .validate()
        .map_err(|e| model_err(e.into()))?;
    checkpoint
        .normalizer
        .validate()
        .map_err(|e| model_err(e.into()))?;

    let weights_bytes =
        serialize_weights(&checkpoint.weights).map_err(|message| CheckpointError::Safetensors {
            path: dir.join(WEIGHTS_FILE),
            message,
        })?;
    let meta = Meta {
        format: FORMAT_VERSION,
        name: checkpoint.name.clone(),
        dt_s: checkpoint.dt.get(),
        inputs: INPUT_NAMES.iter().map(|s| s.to_string()).collect(),
        output: OUTPUT_NAME.into(),
        hidden: checkpoint.weights.hidden(),
        normalizer: checkpoint.normalizer,
        training: checkpoint.training.clone(),
        domain: checkpoint.domain.clone(),
        base: checkpoint.base,
        residual_bound: checkpoint.residual_bound,
        drop_in_base: checkpoint.drop_in_base,
    };
    let json_err = |e: serde_json::Error| CheckpointError::Json {
        path: dir.join(META_FILE),
        message: e.to_string(),
    };
    // Through text, so that the hashed value is exactly what a reader will parse back (an `f32`
    // written as `0.1` reads back as the `f64` 0.1, not as 0.10000000149011612).
    let mut meta_value: Value =
        serde_json::from_str(&serde_json::to_string(&meta).map_err(json_err)?).map_err(json_err)?;
    let hash = content_hash(&weights_bytes, &meta_value);
    if let Value::Object(m) = &mut meta_value {
        m.insert("content_hash".into(), Value::String(hash.clone()));
    }
    let mut meta_text = serde_json::to_string_pretty(&meta_value).map_err(json_err)?;
    meta_text.push('\n');

    std::fs::create_dir_all(dir).map_err(|source| CheckpointError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let weights_tmp = write_temp(dir, WEIGHTS_FILE, &weights_bytes)?;
    let meta_tmp = write_temp(dir, META_FILE, meta_text.as_bytes())?;
    for (tmp, name) in [(weights_tmp, WEIGHTS_FILE), (meta_tmp, META_FILE)] {
        let path = dir.join(name);
        tmp.persist(&path).map_err(|e| CheckpointError::Io {
            path,
            source: e.error,
        })?;
    }
    // Make the renames durable; not every platform can open a directory, so best effort.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(hash)
}

fn write_temp(
    dir: &Path,
    name: &str,
    bytes: &[u8],
) -> Result<tempfile::NamedTempFile, CheckpointError> {
    let io = |source| CheckpointError::Io {
        path: dir.join(name),
        source,
    };
    // Temporary files are created owner-only; a checkpoint is meant to be read by others (a
    // server running as another user, a container), so it gets the usual rw-r--r--.
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    Ok(tmp)
}

/// Loads and verifies the checkpoint in `dir` (see the module doc for what is checked).
pub fn load(dir: impl AsRef<Path>) -> Result<Checkpoint, CheckpointError> {
    let dir = dir.as_ref();
    if !dir.is_dir() {
        return Err(CheckpointError::NoDirectory {
            dir: dir.to_path_buf(),
        });
    }
    let meta_path = dir.join(META_FILE);
    let weights_path = dir.join(WEIGHTS_FILE);
    let meta_text = read(dir, META_FILE)?;
    let weights_bytes = read(dir, WEIGHTS_FILE)?;

    // model.json
    let json_err = |message: String| CheckpointError::Json {
        path: meta_path.clone(),
        message,
    };
    let mut value: Value =
        serde_json::from_slice(&meta_text).map_err(|e| json_err(format!("not valid JSON: {e}")))?;
    let Value::Object(obj) = &mut value else {
        return Err(json_err("the top level is not a JSON object".into()));
    };
    match obj.get("format") {
        None => {
            return Err(CheckpointError::MissingField {
                path: meta_path,
                field: "format",
            });
        }
        Some(f) if f.as_u64() == Some(FORMAT_VERSION) => {}
        Some(f) => {
            return Err(CheckpointError::UnknownFormat {
                path: meta_path,
                found: f.to_string(),
            });
        }
    }
    let recorded = match obj.remove("content_hash") {
        None => {
            return Err(CheckpointError::MissingField {
                path: meta_path,
                field: "content_hash",
            });
        }
        Some(Value::String(s)) => s,
        Some(other) => {
            return Err(json_err(format!(
                "content_hash must be a string, got {other}"
            )));
        }
    };
    for field in META_FIELDS {
        if !obj.contains_key(field) {
            return Err(CheckpointError::MissingField {
                path: meta_path,
                field,
            });
        }
    }
    let meta: Meta = serde_json::from_value(value.clone()).map_err(|e| json_err(e.to_string()))?;
    let invalid = |message: String| CheckpointError::Invalid {
        path: meta_path.clone(),
        message,
    };
    if meta.inputs != INPUT_NAMES {
        return Err(invalid(format!(
            "inputs are {:?} but this model reads {:?}",
            meta.inputs, INPUT_NAMES
        )));
    }
    if meta.output != OUTPUT_NAME {
        return Err(invalid(format!(
            "output is {:?} but this model produces {OUTPUT_NAME:?}",
            meta.output
        )));
    }
    if meta.hidden.is_empty() || meta.hidden.contains(&0) {
        return Err(invalid(format!(
            "hidden is {:?}; it needs at least one layer, each of size ≥ 1",
            meta.hidden
        )));
    }
    if !(meta.dt_s.is_finite() && meta.dt_s > 0.0) {
        return Err(invalid(format!(
            "dt_s is {}; it must be a positive number of seconds",
            meta.dt_s
        )));
    }
    if let Some(b) = &meta.base {
        let positive = [
            ("accel", b.accel.get()),
            ("decel", b.decel.get()),
            ("desired_speed", b.desired_speed.get()),
            ("delta", b.delta),
        ];
        let non_negative = [
            ("min_gap", b.min_gap.get()),
            ("time_headway", b.time_headway.get()),
        ];
        for (field, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(invalid(format!(
                    "base.{field} is {x}; it must be a positive number"
                )));
            }
        }
        for (field, x) in non_negative {
            if !(x.is_finite() && x >= 0.0) {
                return Err(invalid(format!(
                    "base.{field} is {x}; it must be a number ≥ 0"
                )));
            }
        }
    }

    if let Some(b) = meta.residual_bound
        && !(b.is_finite() && b > 0.0)
    {
        return Err(invalid(format!(
            "residual_bound is {b}; it must be a positive number of m/s²"
        )));
    }
    if meta.base.is_none() {
        if meta.residual_bound.is_some() {
            return Err(invalid(
                "residual_bound without base: only a residual on IDM has a bound".into(),
            ));
        }
        if !meta.drop_in_base.is_trained() {
            return Err(invalid(
                "drop_in_base without base: only a residual on IDM has a base to replace".into(),
            ));
        }
    }

    // weights.safetensors
    let tensors =
        SafeTensors::deserialize(&weights_bytes).map_err(|e| CheckpointError::Safetensors {
            path: weights_path.clone(),
            message: e.to_string(),
        })?;
    let weights =
        read_weights(&tensors, &meta.hidden).map_err(|message| CheckpointError::Tensors {
            dir: dir.to_path_buf(),
            message,
        })?;
    let model_err = |e: WeightsError| CheckpointError::Model {
        dir: dir.to_path_buf(),
        source: e.into(),
    };
    weights.validate().map_err(model_err)?;
    meta.normalizer.validate().map_err(model_err)?;

    let computed = content_hash(&weights_bytes, &value);
    if computed != recorded {
        return Err(CheckpointError::HashMismatch {
            dir: dir.to_path_buf(),
            recorded,
            computed,
        });
    }
    Ok(Checkpoint {
        name: meta.name,
        dt: Seconds(meta.dt_s),
        normalizer: meta.normalizer,
        weights,
        training: meta.training,
        domain: meta.domain,
        base: meta.base,
        residual_bound: meta.residual_bound,
        drop_in_base: meta.drop_in_base,
        content_hash: Some(recorded),
    })
}

/// [`load`], then [`Checkpoint::into_model`].
pub fn load_model(dir: impl AsRef<Path>) -> Result<LstmModel, CheckpointError> {
    let dir = dir.as_ref();
    load(dir)?
        .into_model()
        .map_err(|source| CheckpointError::Model {
            dir: dir.to_path_buf(),
            source,
        })
}

/// [`load_model`], refusing a model trained at another `dt` than the caller's.
pub fn load_for_dt(dir: impl AsRef<Path>, dt: Seconds) -> Result<LstmModel, CheckpointError> {
    let dir = dir.as_ref();
    let model = load_model(dir)?;
    model
        .check_dt(dt)
        .map_err(|source| CheckpointError::Model {
            dir: dir.to_path_buf(),
            source,
        })?;
    Ok(model)
}

fn read(dir: &Path, file: &'static str) -> Result<Vec<u8>, CheckpointError> {
    let path = dir.join(file);
    std::fs::read(&path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            CheckpointError::MissingFile {
                dir: dir.to_path_buf(),
                file,
            }
        } else {
            CheckpointError::Io { path, source }
        }
    })
}

/// The names and shapes of every tensor, in file order-independent form.
fn expected_tensors(hidden: &[usize]) -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    let mut d = INPUTS;
    for (l, &h) in hidden.iter().enumerate() {
        out.push((format!("layers.{l}.w_x"), vec![4 * h, d]));
        out.push((format!("layers.{l}.w_h"), vec![4 * h, h]));
        out.push((format!("layers.{l}.b"), vec![4 * h]));
        d = h;
    }
    out.push(("head.w".into(), vec![d]));
    out.push(("head.b".into(), vec![1]));
    out
}

fn serialize_weights(w: &LstmWeights) -> Result<Vec<u8>, String> {
    let bytes = |v: &[f32]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
    let mut data: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (l, layer) in w.layers.iter().enumerate() {
        let h4 = 4 * layer.hidden;
        data.push((
            format!("layers.{l}.w_x"),
            vec![h4, layer.input],
            bytes(&layer.w_x),
        ));
        data.push((
            format!("layers.{l}.w_h"),
            vec![h4, layer.hidden],
            bytes(&layer.w_h),
        ));
        data.push((format!("layers.{l}.b"), vec![h4], bytes(&layer.b)));
    }
    data.push(("head.w".into(), vec![w.head_w.len()], bytes(&w.head_w)));
    data.push(("head.b".into(), vec![1], bytes(&[w.head_b])));
    let views = data
        .iter()
        .map(|(name, shape, b)| {
            TensorView::new(Dtype::F32, shape.clone(), b)
                .map(|v| (name.as_str(), v))
                .map_err(|e| format!("{name}: {e}"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    safetensors::serialize(views, None).map_err(|e| e.to_string())
}

fn read_weights(t: &SafeTensors<'_>, hidden: &[usize]) -> Result<LstmWeights, String> {
    let expected = expected_tensors(hidden);
    let mut extra: Vec<&str> = t
        .names()
        .into_iter()
        .filter(|n| !expected.iter().any(|(e, _)| e == n))
        .collect();
    extra.sort_unstable();
    if let Some(first) = extra.first() {
        return Err(format!(
            "{WEIGHTS_FILE} has tensor {first} (shape {:?}), which a model with hidden {hidden:?} \
             (as {META_FILE} says) does not have",
            t.tensor(first)
                .map(|v| v.shape().to_vec())
                .unwrap_or_default()
        ));
    }
    let get = |name: &str, shape: &[usize]| -> Result<Vec<f32>, String> {
        let v = t.tensor(name).map_err(|_| {
            format!(
                "{META_FILE} says hidden {hidden:?} but {WEIGHTS_FILE} has no tensor {name} \
                 (expected shape {shape:?})"
            )
        })?;
        if v.dtype() != Dtype::F32 {
            return Err(format!(
                "{WEIGHTS_FILE}: tensor {name} is {:?}; the checkpoint format stores F32",
                v.dtype()
            ));
        }
        if v.shape() != shape {
            return Err(format!(
                "{META_FILE} says hidden {hidden:?} but {WEIGHTS_FILE} has {name} of shape {:?} \
                 (expected {shape:?})",
                v.shape()
            ));
        }
        Ok(v.data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    };
    let mut layers = Vec::with_capacity(hidden.len());
    let mut d = INPUTS;
    for (l, &h) in hidden.iter().enumerate() {
        layers.push(LayerWeights {
            input: d,
            hidden: h,
            w_x: get(&format!("layers.{l}.w_x"), &[4 * h, d])?,
            w_h: get(&format!("layers.{l}.w_h"), &[4 * h, h])?,
            b: get(&format!("layers.{l}.b"), &[4 * h])?,
        });
        d = h;
    }
    let head_w = get("head.w", &[d])?;
    let head_b = get("head.b", &[1])?[0];
    Ok(LstmWeights {
        layers,
        head_w,
        head_b,
    })
}

/// The content hash of a checkpoint: hex SHA-256 over the weights file's bytes followed by the
/// canonical JSON of `meta` (every `model.json` field except `content_hash`).
pub fn content_hash(weights_file: &[u8], meta: &Value) -> String {
    let mut h = Sha256::new();
    h.update(weights_file);
    h.update(canonical_json(meta).as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The canonical JSON of a value: object keys sorted by their UTF-8 bytes at every depth, no
/// whitespace, strings and numbers as `serde_json` writes them. A `content_hash` key at the top
/// level is left out.
pub fn canonical_json(v: &Value) -> String {
    fn write(v: &Value, top: bool, out: &mut String) {
        match v {
            Value::Object(m) => {
                let mut keys: Vec<&String> = m
                    .keys()
                    .filter(|k| !(top && k.as_str() == "content_hash"))
                    .collect();
                keys.sort_unstable();
                out.push('{');
                for (i, k) in keys.into_iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&Value::String(k.clone()).to_string());
                    out.push(':');
                    write(&m[k], false, out);
                }
                out.push('}');
            }
            Value::Array(a) => {
                out.push('[');
                for (i, x) in a.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    write(x, false, out);
                }
                out.push(']');
            }
            scalar => out.push_str(&scalar.to_string()),
        }
    }
    let mut out = String::new();
    write(v, true, &mut out);
    out
}
