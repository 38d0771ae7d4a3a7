//! What a model says about itself: [`ModelCard`], returned by every [`CarFollowingModel`]
//! ([`CarFollowingModel::card`]). The server's `GetModel`, `platoon eval`'s tables and the
//! bridge read it instead of restating what each model kind is.
//!
//! [`CarFollowingModel`]: crate::CarFollowingModel
//! [`CarFollowingModel::card`]: crate::CarFollowingModel::card

use crate::drive::OperatingDomain;
use crate::units::Seconds;

/// The kinds of model the project knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// The Intelligent Driver Model (the paper's or a calibrated one); stateless, any dt.
    Idm,
    /// A learned LSTM car-following model (a checkpoint).
    Lstm,
    /// The mean of several models' accelerations.
    Ensemble,
    /// SUMO's own IDM with each vehicle's vType parameters ([`crate::drive::sumo_idm_speed`]):
    /// the bridge's null model, so that a co-simulation can be compared with SUMO alone.
    SumoIdm,
    /// A model outside the project (tests, experiments) that wrote no card of its own.
    Other,
}

impl ModelKind {
    /// The name used on the wire (`ModelInfo.kind`) and in files: `idm`, `lstm`, `ensemble`,
    /// `sumo-idm`, `other`.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::Idm => "idm",
            ModelKind::Lstm => "lstm",
            ModelKind::Ensemble => "ensemble",
            ModelKind::SumoIdm => "sumo-idm",
            ModelKind::Other => "other",
        }
    }
}

/// One input a model reads, as `GetModel` documents it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputDefinition {
    /// `speed`, `delta_v`, `spacing`, `gap`.
    pub name: &'static str,
    /// `m/s`, `m`.
    pub unit: &'static str,
    /// How it is computed from a step request's columns.
    pub definition: &'static str,
}

const SPEED: InputDefinition = InputDefinition {
    name: "speed",
    unit: "m/s",
    definition: "speed_mps",
};

const DELTA_V: InputDefinition = InputDefinition {
    name: "delta_v",
    unit: "m/s",
    definition: "leader_speed_mps - speed_mps",
};

/// What a learned model reads (front-to-front spacing).
pub const LSTM_INPUTS: &[InputDefinition] = &[
    SPEED,
    DELTA_V,
    InputDefinition {
        name: "spacing",
        unit: "m",
        definition: "spacing_m (front to front)",
    },
];

/// What IDM reads (the bumper gap).
pub const IDM_INPUTS: &[InputDefinition] = &[
    SPEED,
    DELTA_V,
    InputDefinition {
        name: "gap",
        unit: "m",
        definition: "spacing_m - leader_length_m (bumper to bumper), floored at 0.1 m",
    },
];

/// The content hash of the built-in [`crate::SumoIdm`].
pub const SUMO_IDM_HASH: &str = "builtin:sumo-idm-1.15";

/// The content hash of the built-in IDM with the paper's Table III parameters.
pub const PAPER_IDM_HASH: &str = "builtin:idm-paper-table-iii";

/// How a model that predicts a residual on IDM is served in a drop-in session.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualCard {
    /// Whether the residual is added to each vehicle's own IDM (its vType's accel, decel,
    /// minGap and tau from the request) instead of the IDM it was trained on.
    pub on_vehicle_idm: bool,
    /// The bound of the residual, m/s² (it enters as B·tanh(r/B)); `None` when unbounded.
    pub bound_mps2: Option<f64>,
    /// On the vehicle's own IDM: the trained base's accel, m/s². A vehicle with a lower max
    /// acceleration gets the residual scaled by the ratio of the two
    /// (`platoon_model::residual_scale`); `None` when never scaled (the trained base).
    pub scaled_below_accel_mps2: Option<f64>,
}

/// A model's description.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelCard {
    /// Its kind.
    pub kind: ModelKind,
    /// Its name in tables and logs.
    pub name: String,
    /// `sha256:` + 64 hex digits of its file's content, [`PAPER_IDM_HASH`], or `unhashed`.
    pub content_hash: String,
    /// The decision interval it was fitted at; `None` when any dt is fine.
    pub dt: Option<Seconds>,
    /// What it reads, in order.
    pub inputs: &'static [InputDefinition],
    /// `f32` of carried state per vehicle.
    pub state_floats: usize,
    /// The region of inputs its training data covers, where recorded.
    pub domain: Option<OperatingDomain>,
    /// Its record: an LSTM checkpoint's training record; for IDM `{"parameters": …,
    /// "training": how they were fitted or null}`; for an ensemble its members' cards.
    pub record: serde_json::Value,
    /// `Some` for a model that predicts a residual on IDM: how a drop-in session serves it.
    pub residual: Option<ResidualCard>,
}
