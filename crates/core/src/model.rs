//! The one car-following interface that IDM, the LSTM, offline generation, the server and the SUMO
//! bridge all share.

use crate::card::{ModelCard, ModelKind};
use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};

/// What a follower sees at one decision step.
///
/// `spacing` is front bumper of the leader minus front bumper of the follower (NGSIM's
/// `Space_Headway`, the tidy format's `x[k-1] - x[k]`); the bumper-to-bumper *gap* is
/// `spacing - leader_length`. Learned models use the spacing; IDM uses the gap, which is why the
/// leader's length travels with the input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerInput {
    /// The follower's own speed v.
    pub speed: MetresPerSecond,
    /// The leader's speed; Δv = `leader_speed - speed`.
    pub leader_speed: MetresPerSecond,
    /// Front-to-front spacing Δx.
    pub spacing: Metres,
    /// The leader's length, to turn spacing into a bumper gap.
    pub leader_length: Metres,
}

impl FollowerInput {
    /// Δv = leader speed − follower speed.
    #[inline]
    pub fn delta_v(&self) -> MetresPerSecond {
        self.leader_speed - self.speed
    }
    /// Bumper-to-bumper gap = spacing − leader length.
    #[inline]
    pub fn gap(&self) -> Metres {
        self.spacing - self.leader_length
    }
}

/// A car-following model, stepped for a batch of vehicles at once.
///
/// State is explicit and owned by the caller: `state` is a flat `[n, state_len()]` array of `f32`,
/// one row per vehicle, all zeros for a vehicle seen for the first time (the paper's h(0) = 0).
/// Keeping it outside the model lets the same weights serve many independent vehicles (offline
/// generation batches every follower of every window; the server keeps a row per session vehicle).
pub trait CarFollowingModel: Send + Sync {
    /// A short name for tables and logs (`idm`, `int-lstm`, …).
    fn name(&self) -> &str;

    /// The decision interval the model was fitted at, or `None` when any dt is fine (IDM).
    fn dt(&self) -> Option<Seconds>;

    /// Number of `f32` of carried state per vehicle (0 for IDM).
    fn state_len(&self) -> usize;
    /// What the model says about itself (kind, hash, dt, inputs, domain, record). Models of
    /// the project override it; the default describes a model that wrote no card
    /// ([`ModelKind::Other`], unhashed).
    fn card(&self) -> ModelCard {
        ModelCard {
            kind: ModelKind::Other,
            name: self.name().to_string(),
            content_hash: "unhashed".into(),
            dt: self.dt(),
            inputs: &[],
            state_floats: self.state_len(),
            domain: None,
            record: serde_json::Value::Null,
            residual: None,
        }
    }

    /// Advances `inputs.len()` vehicles by one step.
    ///
    /// - `inputs`: `[n]`, the situation of each vehicle at step t;
    /// - `state`: `[n * state_len()]`, read and overwritten in place;
    /// - `accel`: `[n]`, written with the acceleration a(t) to apply over the next `dt`.
    ///
    /// # Panics
    /// When the slice lengths disagree; that is a caller bug, not bad data.
    fn step(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    );

    /// [`CarFollowingModel::step`] where each vehicle's own type and road are known (a drop-in
    /// session: `limits[n]`, SUMO's vType and allowed speed). A model that is a residual on
    /// *the vehicle's own IDM* uses them (`platoon_model::LstmModel::with_vehicle_base`); every
    /// other model ignores them, which is this default.
    ///
    /// # Panics
    /// As [`CarFollowingModel::step`], and when `limits` is not `[n]`.
    fn step_vehicles(
        &self,
        inputs: &[FollowerInput],
        limits: &[crate::drive::VehicleLimits],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        assert_eq!(limits.len(), inputs.len(), "one limits per vehicle");
        self.step(inputs, state, accel);
    }
}
