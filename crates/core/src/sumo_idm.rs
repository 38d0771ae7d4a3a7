//! [`SumoIdm`]: SUMO's own IDM, served as a model — the null model of the SUMO bridge.
//!
//! Served through the bridge to vehicles whose vType is `carFollowModel="IDM"`, it must give the
//! traffic SUMO alone gives: any difference is the bridge's, not a model's. In a drop-in session
//! the server computes it per vehicle with that vehicle's own vType parameters, allowed speed
//! and step ([`crate::drive::sumo_idm_speed`], SUMO's sub-steps included), at full weight
//! always: it has no operating domain and no fallback. Outside a drop-in session (no vehicle
//! parameters) [`CarFollowingModel::step`] answers the plain IDM acceleration with SUMO's
//! default passenger car (accel 2.6 m/s², decel 4.5 m/s², minGap 2.5 m, tau 1 s) on a
//! 13.89 m/s road.

use crate::card::{self, ModelCard, ModelKind};
use crate::drive::VehicleLimits;
use crate::model::{CarFollowingModel, FollowerInput};
use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};

/// SUMO's default passenger car (vType `DEFAULT_VEHTYPE` with `carFollowModel="IDM"`) on a
/// 50 km/h road.
pub const SUMO_DEFAULT_CAR: VehicleLimits = VehicleLimits {
    allowed_speed: MetresPerSecond(13.89),
    accel: MetresPerSecondSquared(2.6),
    decel: MetresPerSecondSquared(4.5),
    emergency_decel: MetresPerSecondSquared(9.0),
    min_gap: Metres(2.5),
    time_headway: Seconds(1.0),
};

/// SUMO's IDM as a model (see the module documentation).
#[derive(Clone, Copy, Debug, Default)]
pub struct SumoIdm;

impl CarFollowingModel for SumoIdm {
    fn name(&self) -> &str {
        "sumo-idm"
    }
    fn dt(&self) -> Option<Seconds> {
        None
    }
    fn state_len(&self) -> usize {
        0
    }
    fn card(&self) -> ModelCard {
        ModelCard {
            kind: ModelKind::SumoIdm,
            name: self.name().into(),
            content_hash: card::SUMO_IDM_HASH.into(),
            dt: None,
            inputs: card::IDM_INPUTS,
            state_floats: 0,
            domain: None,
            record: serde_json::json!({
                "parameters": "each vehicle's own vType (accel, decel, emergencyDecel, minGap, \
                               tau) and allowed speed; delta 4; SUMO's stepping 0.25 s",
                "training": null,
            }),
            residual: None,
        }
    }
    fn step(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        assert_eq!(inputs.len(), accel.len(), "inputs and accel lengths differ");
        assert!(state.is_empty(), "SUMO's IDM carries no state");
        for (a, input) in accel.iter_mut().zip(inputs) {
            *a = MetresPerSecondSquared(crate::drive::fallback_accel(
                input,
                true,
                &SUMO_DEFAULT_CAR,
            ));
        }
    }
}
