//! The model a server serves: the car-following model plus what `GetModel` says about it.

use crate::pb;
use platoon_core::{CarFollowingModel, Idm, OperatingDomain, Seconds};
use platoon_model::LstmModel;
use std::sync::Arc;

pub use platoon_core::{DEFAULT_LEADER_LENGTH, FREE_ROAD_SPACING};

/// A loaded model and its description. Sessions hold an `Arc` of it: a session keeps the model
/// it was opened with for its whole life.
pub struct ServedModel {
    model: Arc<dyn CarFollowingModel>,
    domain: Option<OperatingDomain>,
    info: pb::ModelInfo,
    /// Whether the model is SUMO's own IDM ([`platoon_core::SumoIdm`]), which a drop-in session
    /// computes per vehicle with the vehicle's own parameters.
    sumo_idm: bool,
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
        spacing_by_speed: d
            .spacing_by_speed
            .iter()
            .map(|b| pb::SpacingBand {
                speed: b.speed_mps,
                speed_low: b.speed_low_mps,
                speed_high: b.speed_high_mps,
                spacing: Some(range("spacing", "m", &b.spacing_m)),
                samples: b.samples,
            })
            .collect(),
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

impl ServedModel {
    /// Any model, described by its own card ([`CarFollowingModel::card`]): what `GetModel`
    /// answers is the card, on the wire.
    pub fn new(model: Arc<dyn CarFollowingModel>) -> Self {
        let card = model.card();
        let info = pb::ModelInfo {
            name: card.name,
            content_hash: card.content_hash,
            dt_s: card.dt.map_or(0.0, Seconds::get),
            inputs: card
                .inputs
                .iter()
                .map(|i| pb::InputDefinition {
                    name: i.name.into(),
                    unit: i.unit.into(),
                    definition: i.definition.into(),
                })
                .collect(),
            kind: card.kind.as_str().into(),
            state_floats_per_vehicle: card.state_floats as u32,
            training_json: card.record.to_string(),
            default_leader_length_m: DEFAULT_LEADER_LENGTH.get(),
            free_road_spacing_m: FREE_ROAD_SPACING.get(),
            domain: card.domain.as_ref().map(domain_info),
            residual: card.residual.map(|r| pb::Residual {
                base: if r.on_vehicle_idm {
                    "vehicle"
                } else {
                    "trained"
                }
                .into(),
                bound_mps2: r.bound_mps2.unwrap_or(0.0),
                scaled_below_accel_mps2: r.scaled_below_accel_mps2.unwrap_or(0.0),
            }),
        };
        Self {
            sumo_idm: card.kind == platoon_core::ModelKind::SumoIdm,
            domain: card.domain,
            model,
            info,
        }
    }

    /// The built-in IDM with the paper's Table III parameters (stateless, any dt).
    pub fn idm() -> Self {
        Self::new(Arc::new(Idm::paper()))
    }

    /// A learned LSTM model (from a checkpoint folder).
    pub fn lstm(model: LstmModel) -> Self {
        Self::new(Arc::new(model))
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

    /// Whether the model is SUMO's own IDM (the bridge's null model).
    pub fn is_sumo_idm(&self) -> bool {
        self.sumo_idm
    }

    /// The dt the model requires, if any.
    pub fn dt(&self) -> Option<Seconds> {
        self.model.dt()
    }
}
