//! Choosing a model by name on the command line.

use anyhow::{Result, bail};
use platoon_core::{CarFollowingModel, Idm, Metres};

/// Length assumed for a vehicle whose source gives none: 4.7 m, the mean length of the 36
/// vehicles of the EMD-reconstructed I-80 spans (`ngsim_i80_emd_durraniu`), the one I-80
/// processing that publishes lengths. Only models that use the bumper gap (IDM) depend on it.
pub const DEFAULT_VEHICLE_LENGTH: Metres = Metres(4.7);

/// The models `--model` accepts.
pub const MODEL_NAMES: &[&str] = &["idm"];

/// Builds the model named on the command line.
pub fn load(spec: &str) -> Result<Box<dyn CarFollowingModel>> {
    match spec {
        "idm" => Ok(Box::new(Idm::paper())),
        other => bail!(
            "unknown model `{other}` (known: {})",
            MODEL_NAMES.join(", ")
        ),
    }
}
