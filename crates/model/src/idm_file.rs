//! IDM parameters as a model file, so that a calibrated IDM is a model like any other: a folder
//! with one `model.json`, a content hash, and the record of how it was fitted.
//!
//! ```json
//! {
//!   "format": 1,
//!   "kind": "idm",
//!   "name": "idm-calibrated",
//!   "params": {"accel": 1.1, "decel": 2.3, "desired_speed": 18.0, "min_gap": 2.1,
//!              "time_headway": 1.2, "delta": 4.0},
//!   "training": { "what `platoon calibrate` records": "…" },
//!   "content_hash": "<64 hex digits>"
//! }
//! ```
//!
//! Units: m/s², m/s², m/s, m, s (the fields of `platoon_core::IdmParams`). `content_hash` is the
//! hex SHA-256 of the canonical JSON of every other field (see [`crate::checkpoint::canonical_json`]).
//! An LSTM checkpoint's `model.json` has no `kind` field; [`kind`] tells the two apart.

use crate::checkpoint::{CheckpointError, META_FILE, canonical_json};
use platoon_core::{Idm, IdmParams};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use std::path::Path;

/// The `kind` of an IDM model file.
pub const KIND_IDM: &str = "idm";

/// An IDM model file's content.
#[derive(Clone, Debug, PartialEq)]
pub struct IdmFile {
    /// The model's name.
    pub name: String,
    /// The parameters.
    pub params: IdmParams,
    /// How they were obtained (`null` when unknown).
    pub training: Value,
    /// The verified content hash (set by [`load`]).
    pub content_hash: Option<String>,
}

impl IdmFile {
    /// The model, carrying the file's content hash and training record into its card.
    pub fn model(&self) -> Idm {
        Idm {
            content_hash: self.content_hash.clone(),
            training: self.training.clone(),
            ..Idm::with_params(self.name.clone(), self.params)
        }
    }
}

fn hash(meta: &Value) -> String {
    let mut h = Sha256::new();
    h.update(canonical_json(meta).as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn json_err(dir: &Path, message: impl Into<String>) -> CheckpointError {
    CheckpointError::Json {
        path: dir.join(META_FILE),
        message: message.into(),
    }
}

/// The `kind` recorded in `DIR/model.json`: `idm`, or `lstm` when there is no `kind` field (an
/// LSTM checkpoint).
pub fn kind(dir: &Path) -> Result<String, CheckpointError> {
    let path = dir.join(META_FILE);
    let text = std::fs::read(&path).map_err(|source| CheckpointError::Io {
        path: path.clone(),
        source,
    })?;
    let v: Value =
        serde_json::from_slice(&text).map_err(|e| json_err(dir, format!("not valid JSON: {e}")))?;
    Ok(match v.get("kind") {
        None => "lstm".to_string(),
        Some(Value::String(k)) => k.clone(),
        Some(other) => return Err(json_err(dir, format!("kind must be a string, got {other}"))),
    })
}

/// Writes `file` to `dir/model.json` (the folder is created) and returns the content hash.
pub fn save(dir: &Path, file: &IdmFile) -> Result<String, CheckpointError> {
    let p = &file.params;
    let vals = [
        p.accel.get(),
        p.decel.get(),
        p.desired_speed.get(),
        p.min_gap.get(),
        p.time_headway.get(),
        p.delta,
    ];
    if vals.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(json_err(
            dir,
            format!("IDM parameters must be finite and > 0: {p:?}"),
        ));
    }
    let mut meta = json!({
        "format": 1,
        "kind": KIND_IDM,
        "name": file.name,
        "params": p,
        "training": file.training,
    });
    // Through text, so that the hash is of exactly what a reader parses back.
    meta = serde_json::from_str(&meta.to_string()).map_err(|e| json_err(dir, e.to_string()))?;
    let h = hash(&meta);
    meta["content_hash"] = Value::String(h.clone());
    std::fs::create_dir_all(dir).map_err(|source| CheckpointError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut text = serde_json::to_string_pretty(&meta).map_err(|e| json_err(dir, e.to_string()))?;
    text.push('\n');
    let path = dir.join(META_FILE);
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|source| CheckpointError::Io {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, &path).map_err(|source| CheckpointError::Io { path, source })?;
    Ok(h)
}

/// Reads and verifies `dir/model.json` as an IDM model file.
pub fn load(dir: &Path) -> Result<IdmFile, CheckpointError> {
    let path = dir.join(META_FILE);
    let text = std::fs::read(&path).map_err(|source| CheckpointError::Io {
        path: path.clone(),
        source,
    })?;
    let mut v: Value =
        serde_json::from_slice(&text).map_err(|e| json_err(dir, format!("not valid JSON: {e}")))?;
    let recorded = match v.as_object_mut().and_then(|o| o.remove("content_hash")) {
        Some(Value::String(s)) => s,
        Some(other) => {
            return Err(json_err(
                dir,
                format!("content_hash must be a string, got {other}"),
            ));
        }
        None => {
            return Err(CheckpointError::MissingField {
                path,
                field: "content_hash",
            });
        }
    };
    if v.get("format").and_then(Value::as_u64) != Some(1) {
        return Err(json_err(dir, "format must be 1"));
    }
    if v.get("kind").and_then(Value::as_str) != Some(KIND_IDM) {
        return Err(json_err(dir, "kind must be \"idm\""));
    }
    let name = v
        .get("name")
        .and_then(Value::as_str)
        .ok_or_else(|| json_err(dir, "name must be a string"))?
        .to_string();
    let params: IdmParams = serde_json::from_value(v.get("params").cloned().unwrap_or(Value::Null))
        .map_err(|e| json_err(dir, format!("params: {e}")))?;
    let computed = hash(&v);
    if computed != recorded {
        return Err(CheckpointError::HashMismatch {
            dir: dir.to_path_buf(),
            recorded,
            computed,
        });
    }
    Ok(IdmFile {
        name,
        params,
        training: v.get("training").cloned().unwrap_or(Value::Null),
        content_hash: Some(recorded),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_tamper() {
        let dir = tempfile::tempdir().unwrap();
        let f = IdmFile {
            name: "idm-test".into(),
            params: IdmParams::PAPER,
            training: json!({"seed": 1}),
            content_hash: None,
        };
        let h = save(dir.path(), &f).unwrap();
        assert_eq!(kind(dir.path()).unwrap(), "idm");
        let back = load(dir.path()).unwrap();
        assert_eq!(back.content_hash.as_deref(), Some(h.as_str()));
        assert_eq!(back.params, IdmParams::PAPER);
        assert_eq!(back.model().name, "idm-test");
        let p = dir.path().join(META_FILE);
        let t = std::fs::read_to_string(&p)
            .unwrap()
            .replace("\"delta\": 4.0", "\"delta\": 3.0");
        std::fs::write(&p, t).unwrap();
        assert!(matches!(
            load(dir.path()),
            Err(CheckpointError::HashMismatch { .. })
        ));
    }
}
