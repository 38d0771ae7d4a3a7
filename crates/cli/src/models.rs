//! Choosing a model on the command line: `idm`, a shipped model by name, or a checkpoint folder.

use anyhow::{Context, Result, bail};
use platoon_core::{CarFollowingModel, Idm, Metres};
use std::path::{Path, PathBuf};

/// Length assumed for a vehicle whose source gives none: 4.7 m, the mean length of the 36
/// vehicles of the EMD-reconstructed I-80 spans (`ngsim_i80_emd_durraniu`), the one I-80
/// processing that publishes lengths. Only models that use the bumper gap (IDM) depend on it.
pub const DEFAULT_VEHICLE_LENGTH: Metres = Metres(4.7);

/// The model shipped with the project (the default of `serve` and the bridge).
pub const SHIPPED_MODEL: &str = "int-lstm";

/// Where shipped models live: `$PLATOON_MODELS_DIR`, else `models/` of the source tree this
/// binary was built from.
pub fn models_dir() -> PathBuf {
    std::env::var_os("PLATOON_MODELS_DIR").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models")),
        PathBuf::from,
    )
}

/// Builds the model named on the command line: `idm`; the name of a shipped model
/// (`int-lstm` = `models/int-lstm`); or the path of a checkpoint folder.
pub fn load(spec: &str) -> Result<Box<dyn CarFollowingModel>> {
    if spec == "idm" {
        return Ok(Box::new(Idm::paper()));
    }
    let dir = resolve(spec)?;
    let model = platoon_lstm::checkpoint::load_model(&dir)
        .with_context(|| format!("loading model {}", dir.display()))?;
    Ok(Box::new(model))
}

/// The checkpoint folder a model spec names.
pub fn resolve(spec: &str) -> Result<PathBuf> {
    let as_path = Path::new(spec);
    if as_path.is_dir() {
        return Ok(as_path.to_path_buf());
    }
    let shipped = models_dir().join(spec);
    if !spec.contains('/') && shipped.is_dir() {
        return Ok(shipped);
    }
    bail!(
        "unknown model `{spec}`: not `idm`, not a shipped model in {}, and not a checkpoint folder",
        models_dir().display()
    )
}
