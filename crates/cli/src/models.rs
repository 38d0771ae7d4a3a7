//! Choosing a model on the command line: `idm`, a shipped model by name, or a checkpoint folder.

use anyhow::{Context, Result, bail};
use platoon_core::{CarFollowingModel, Idm, Metres};
use std::path::{Path, PathBuf};

/// Length assumed for a vehicle whose source gives none: [`platoon_core::DEFAULT_LEADER_LENGTH`]
/// (4.7 m, the mean length of the 36 vehicles of the EMD-reconstructed I-80 spans,
/// `ngsim_i80_emd_durraniu`, the one I-80 processing that publishes lengths). Only models that
/// use the bumper gap (IDM) depend on it.
pub const DEFAULT_VEHICLE_LENGTH: Metres = platoon_core::DEFAULT_LEADER_LENGTH;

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

/// A model folder or name as loaded, before it becomes a `CarFollowingModel`.
enum Loaded {
    /// The paper's IDM (`idm`).
    PaperIdm,
    /// SUMO's own IDM with each vehicle's vType parameters (`sumo-idm`): the bridge's null model.
    SumoIdm,
    /// An IDM model file (`platoon calibrate`'s output).
    Idm(Box<platoon_model::idm_file::IdmFile>),
    /// An LSTM checkpoint.
    Lstm(Box<platoon_model::LstmModel>),
}

/// The one model registry: `idm` (the paper's Table III), `sumo-idm` (SUMO's own IDM with each
/// vehicle's vType parameters, the bridge's null model; drop-in sessions only), the name of a shipped model
/// (`int-lstm` = `models/int-lstm`, `idm-calibrated`), or the path of a model folder — an LSTM
/// checkpoint or an IDM model file, told apart by `model.json`'s `kind`. Used by eval, serve,
/// bench and the experiments.
fn load_spec(spec: &str) -> Result<Loaded> {
    if spec == "idm" {
        return Ok(Loaded::PaperIdm);
    }
    if spec == "sumo-idm" {
        return Ok(Loaded::SumoIdm);
    }
    let dir = resolve(spec)?;
    let what = || format!("loading model {}", dir.display());
    match platoon_model::idm_file::kind(&dir)
        .with_context(what)?
        .as_str()
    {
        "lstm" => Ok(Loaded::Lstm(Box::new(
            platoon_model::checkpoint::load_model(&dir).with_context(what)?,
        ))),
        platoon_model::idm_file::KIND_IDM => Ok(Loaded::Idm(Box::new(
            platoon_model::idm_file::load(&dir).with_context(what)?,
        ))),
        other => bail!(
            "{}: unknown model kind `{other}` (known: lstm, idm)",
            dir.display()
        ),
    }
}

/// The model named on the command line, for offline generation (see [`load_spec`]).
///
/// `A+B+…` (two or more specs joined by `+`) is the ensemble of those models: the mean of their
/// accelerations, each with its own state ([`platoon_core::Ensemble`]).
pub fn load(spec: &str) -> Result<Box<dyn CarFollowingModel>> {
    if spec.contains('+') {
        let members = spec
            .split('+')
            .map(load)
            .collect::<Result<Vec<_>>>()
            .with_context(|| format!("loading the ensemble {spec}"))?;
        let name = format!("ensemble of {}", members.len());
        return Ok(Box::new(
            platoon_core::Ensemble::new(name, members)
                .with_context(|| format!("ensemble {spec}"))?,
        ));
    }
    Ok(match load_spec(spec)? {
        Loaded::PaperIdm => Box::new(Idm::paper()),
        Loaded::SumoIdm => Box::new(platoon_core::SumoIdm),
        Loaded::Idm(f) => Box::new(f.model()),
        Loaded::Lstm(m) => m,
    })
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
