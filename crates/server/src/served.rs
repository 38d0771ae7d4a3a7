//! The model a server serves: the car-following model plus what `GetModel` says about it.

use crate::pb;
use platoon_core::{CarFollowingModel, Idm, OperatingDomain, Seconds};
use platoon_lstm::LstmModel;
use std::sync::Arc;

pub use platoon_core::{DEFAULT_LEADER_LENGTH, FREE_ROAD_SPACING};

/// A loaded model and its description. Sessions hold an `Arc` of it: a session keeps the model
/// it was opened with for its whole life.
pub struct ServedModel {
    model: Arc<dyn CarFollowingModel>,
    domain: Option<OperatingDomain>,
    info: pb::ModelInfo,
}

fn domain_info(d: &OperatingDomain) -> pb::OperatingDomain {
    let range = |name: &str, unit: &str, r: &platoon_core::drive::InputRange| pb::InputRange {
        name: name.into(),
        unit: unit.into(),
        low: r.low,
        high: r.high,
        margin: r.margin,
    };
    pb::OperatingDomain {
        quantile: d.quantile,
        inputs: vec![
            range("speed", "m/s", &d.speed_mps),
            range("delta_v", "m/s", &d.delta_v_mps),
            range("spacing", "m", &d.spacing_m),
        ],
        samples: d.samples,
    }
}

impl std::fmt::Debug for ServedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServedModel")
            .field("name", &self.info.name)
            .field("content_hash", &self.info.content_hash)
            .finish()
    }
}

fn input(name: &str, unit: &str, definition: &str) -> pb::InputDefinition {
    pb::InputDefinition {
        name: name.into(),
        unit: unit.into(),
        definition: definition.into(),
    }
}

impl ServedModel {
    /// The built-in IDM with the paper's Table III parameters (stateless, any dt).
    pub fn idm() -> Self {
        Self::idm_with(Idm::paper(), "builtin:idm-paper-table-iii".into(), None)
    }

    /// An IDM with its own parameters (a calibrated IDM's model file): its content hash and
    /// the record of how it was fitted.
    pub fn idm_with(model: Idm, content_hash: String, training: Option<serde_json::Value>) -> Self {
        let p = model.params;
        let info = pb::ModelInfo {
            name: model.name.clone(),
            content_hash,
            dt_s: 0.0,
            inputs: vec![
                input("speed", "m/s", "speed_mps"),
                input("delta_v", "m/s", "leader_speed_mps - speed_mps"),
                input(
                    "gap",
                    "m",
                    "spacing_m - leader_length_m (bumper to bumper), floored at 0.1 m",
                ),
            ],
            kind: "idm".into(),
            state_floats_per_vehicle: 0,
            training_json: serde_json::json!({
                "parameters": {
                    "a_mps2": p.accel.get(), "b_mps2": p.decel.get(),
                    "v0_mps": p.desired_speed.get(), "s0_m": p.min_gap.get(),
                    "T_s": p.time_headway.get(), "delta": p.delta,
                },
                "training": training,
            })
            .to_string(),
            default_leader_length_m: DEFAULT_LEADER_LENGTH.get(),
            free_road_spacing_m: FREE_ROAD_SPACING.get(),
            domain: None,
        };
        Self {
            model: Arc::new(model),
            domain: None,
            info,
        }
    }

    /// A learned LSTM model (from a checkpoint folder).
    pub fn lstm(model: LstmModel) -> Self {
        let info = pb::ModelInfo {
            name: model.name().to_string(),
            content_hash: model
                .content_hash()
                .map_or_else(|| "unhashed".to_string(), |h| format!("sha256:{h}")),
            dt_s: model.trained_dt().get(),
            inputs: vec![
                input("speed", "m/s", "speed_mps"),
                input("delta_v", "m/s", "leader_speed_mps - speed_mps"),
                input("spacing", "m", "spacing_m (front to front)"),
            ],
            kind: "lstm".into(),
            state_floats_per_vehicle: model.state_len() as u32,
            training_json: model.training().to_string(),
            default_leader_length_m: DEFAULT_LEADER_LENGTH.get(),
            free_road_spacing_m: FREE_ROAD_SPACING.get(),
            domain: model.domain().map(domain_info),
        };
        Self {
            domain: model.domain().cloned(),
            model: Arc::new(model),
            info,
        }
    }

    /// The region of inputs the model's training data covers, if recorded.
    pub fn domain(&self) -> Option<&OperatingDomain> {
        self.domain.as_ref()
    }

    /// The car-following model.
    pub fn model(&self) -> &dyn CarFollowingModel {
        &*self.model
    }

    /// What `GetModel` answers.
    pub fn info(&self) -> &pb::ModelInfo {
        &self.info
    }

    /// The dt the model requires, if any.
    pub fn dt(&self) -> Option<Seconds> {
        self.model.dt()
    }
}
