//! The model a server serves: the car-following model plus what `GetModel` says about it.

use crate::pb;
use platoon_core::{CarFollowingModel, Idm, Metres, Seconds};
use platoon_lstm::LstmModel;
use std::sync::Arc;

/// Length assumed for a leader when a request carries none: 4.7 m, the project's default (the
/// mean length of the EMD-reconstructed I-80 vehicles; see `platoon eval`).
pub const DEFAULT_LEADER_LENGTH: Metres = Metres(4.7);

/// Spacing given to a vehicle that has no leader (`has_leader = false`), with the leader speed
/// set to the vehicle's own speed: a leader far ahead driving at the same speed. 120 m is beyond
/// every spacing of the I-80 training windows, so the model sees "no interaction".
pub const FREE_ROAD_SPACING: Metres = Metres(120.0);

/// A loaded model and its description. Sessions hold an `Arc` of it: a session keeps the model
/// it was opened with for its whole life.
pub struct ServedModel {
    model: Arc<dyn CarFollowingModel>,
    info: pb::ModelInfo,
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
        let model = Idm::paper();
        let p = model.params;
        let info = pb::ModelInfo {
            name: "idm".into(),
            content_hash: "builtin:idm-paper-table-iii".into(),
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
                }
            })
            .to_string(),
            default_leader_length_m: DEFAULT_LEADER_LENGTH.get(),
            free_road_spacing_m: FREE_ROAD_SPACING.get(),
        };
        Self {
            model: Arc::new(model),
            info,
        }
    }

    /// A learned LSTM model (from a checkpoint folder).
    pub fn lstm(model: LstmModel) -> Self {
        let info = pb::ModelInfo {
            name: model.name().to_string(),
            content_hash: model.content_hash().unwrap_or("unhashed").to_string(),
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
        };
        Self {
            model: Arc::new(model),
            info,
        }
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
