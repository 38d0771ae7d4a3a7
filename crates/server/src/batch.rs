//! One simulation step as the session sees it, free of protobuf: [`StepBatch`] is a
//! `StepRequest` whose shapes and values are checked and whose columns are converted to the
//! model's inputs; [`StepOutcome`] is the answer, converted to a `StepResponse` at the boundary.
//!
//! What the batch checks needs nothing but the request: every array parallel to `vehicle_ids`
//! (or empty where optional), every value in range, the drop-in columns
//! ([`DropInColumns::validate`]). What depends on the session (step order, the vehicle limit,
//! repeated or ended ids against the rows it holds) is [`crate::session::Session::step`]'s.

use crate::dropin::{DropInColumns, Rule};
use crate::error::SessionError;
use crate::pb;
use platoon_core::{
    DEFAULT_LEADER_LENGTH, FREE_ROAD_SPACING, FollowerInput, Metres, MetresPerSecond,
};

/// A checked step request. Shapes: `vehicle_ids`, `inputs` and `has_leader` are `[n]`, in the
/// request's order; `ended_ids` any length.
#[derive(Clone, Debug, PartialEq)]
pub struct StepBatch {
    /// The client's step counter.
    pub step_index: u64,
    /// The vehicles stepped, each at most once (checked by the session).
    pub vehicle_ids: Vec<u64>,
    /// Vehicles to free before the step.
    pub ended_ids: Vec<u64>,
    /// `[n]` each vehicle's model input. Without a leader: a free road (leader at the
    /// follower's speed, [`FREE_ROAD_SPACING`] ahead); a leader length not sent:
    /// [`DEFAULT_LEADER_LENGTH`].
    pub inputs: Vec<FollowerInput>,
    /// `[n]` whether the vehicle has a leader (all true when the request sent none).
    pub has_leader: Vec<bool>,
    /// The drop-in columns (vehicle limits, stop and pass points), checked.
    pub drop_in: DropInColumns,
}

impl StepBatch {
    /// Vehicles in the step.
    pub fn len(&self) -> usize {
        self.vehicle_ids.len()
    }

    /// Whether the step has no vehicle.
    pub fn is_empty(&self) -> bool {
        self.vehicle_ids.is_empty()
    }
}

impl TryFrom<pb::StepRequest> for StepBatch {
    type Error = SessionError;

    /// Checks the whole request, then converts it; the arrays are moved, not copied.
    fn try_from(mut req: pb::StepRequest) -> Result<Self, SessionError> {
        let n = req.vehicle_ids.len();
        // Shapes first: everything else indexes by them.
        for (field, len) in [
            ("speed_mps", req.speed_mps.len()),
            ("leader_speed_mps", req.leader_speed_mps.len()),
            ("spacing_m", req.spacing_m.len()),
        ] {
            if len != n {
                return Err(SessionError::NotParallel { field, len, n });
            }
        }
        for (field, len) in [
            ("leader_length_m", req.leader_length_m.len()),
            ("has_leader", req.has_leader.len()),
        ] {
            if len != 0 && len != n {
                return Err(SessionError::NotOnePerVehicle { field, len, n });
            }
        }
        let has_leader = if req.has_leader.is_empty() {
            vec![true; n]
        } else {
            std::mem::take(&mut req.has_leader)
        };
        for (i, &leader) in has_leader.iter().enumerate() {
            Rule::NonNegative.check("speed_mps", i, req.speed_mps[i])?;
            if leader {
                Rule::NonNegative.check("leader_speed_mps", i, req.leader_speed_mps[i])?;
                Rule::NonNegative.check("spacing_m", i, req.spacing_m[i])?;
            }
            if let Some(&l) = req.leader_length_m.get(i) {
                Rule::Positive.check("leader_length_m", i, l)?;
            }
        }
        let drop_in = DropInColumns::take(&mut req);
        drop_in.validate(n)?;
        let inputs = (0..n)
            .map(|i| {
                let speed = MetresPerSecond(req.speed_mps[i]);
                let (leader_speed, spacing) = if has_leader[i] {
                    (
                        MetresPerSecond(req.leader_speed_mps[i]),
                        Metres(req.spacing_m[i]),
                    )
                } else {
                    (speed, FREE_ROAD_SPACING)
                };
                FollowerInput {
                    speed,
                    leader_speed,
                    spacing,
                    leader_length: req
                        .leader_length_m
                        .get(i)
                        .map_or(DEFAULT_LEADER_LENGTH, |&l| Metres(l)),
                }
            })
            .collect();
        Ok(StepBatch {
            step_index: req.step_index,
            vehicle_ids: req.vehicle_ids,
            ended_ids: req.ended_ids,
            inputs,
            has_leader,
            drop_in,
        })
    }
}

/// The answer to one step. Shapes: `acceleration`, `limited` are `[n]` in the batch's order,
/// `model_weight` `[n]` in drop-in sessions and empty otherwise.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutcome {
    /// The step index answered.
    pub step_index: u64,
    /// a(t) per vehicle (m/s²), to apply over the next dt.
    pub acceleration: Vec<f64>,
    /// Where the safety layer (drop-in: the limits or the safe speed) changed the answer.
    pub limited: Vec<bool>,
    /// Vehicles seen for the first time.
    pub new_vehicles: u32,
    /// Ended ids that were known and freed.
    pub ended_freed: u32,
    /// Drop-in: the model's share of each answer before the limits.
    pub model_weight: Vec<f64>,
    /// Drop-in: vehicles outside the model's domain this step.
    pub out_of_domain: u32,
    /// Drop-in: vehicles braking beyond their decel.
    pub emergency_braking: u32,
}

impl From<StepOutcome> for pb::StepResponse {
    fn from(o: StepOutcome) -> Self {
        pb::StepResponse {
            step_index: o.step_index,
            acceleration_mps2: o.acceleration,
            limited: o.limited,
            new_vehicles: o.new_vehicles,
            ended_freed: o.ended_freed,
            model_weight: o.model_weight,
            out_of_domain: o.out_of_domain,
            emergency_braking: o.emergency_braking,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(n: usize) -> pb::StepRequest {
        pb::StepRequest {
            vehicle_ids: (0..n as u64).collect(),
            speed_mps: vec![10.0; n],
            leader_speed_mps: vec![11.0; n],
            spacing_m: vec![20.0; n],
            ..Default::default()
        }
    }

    #[test]
    fn free_road_and_default_length_are_filled_in() {
        let mut r = request(2);
        r.has_leader = vec![true, false];
        r.leader_speed_mps[1] = f64::NAN; // ignored without a leader
        let b = StepBatch::try_from(r).unwrap();
        assert_eq!(b.inputs[0].leader_length, DEFAULT_LEADER_LENGTH);
        assert_eq!(b.inputs[1].spacing, FREE_ROAD_SPACING);
        assert_eq!(b.inputs[1].leader_speed, b.inputs[1].speed);
        assert_eq!(b.has_leader, vec![true, false]);
    }

    #[test]
    fn every_refusal_names_its_field() {
        let mut r = request(2);
        r.spacing_m.pop();
        assert_eq!(
            StepBatch::try_from(r).unwrap_err(),
            SessionError::NotParallel {
                field: "spacing_m",
                len: 1,
                n: 2
            }
        );
        let mut r = request(2);
        r.speed_mps[1] = -1.0;
        let e = StepBatch::try_from(r).unwrap_err().to_string();
        assert!(e.starts_with("speed_mps[1] = -1: "), "{e}");
        let mut r = request(2);
        r.leader_length_m = vec![4.0, 0.0];
        let e = StepBatch::try_from(r).unwrap_err().to_string();
        assert!(e.starts_with("leader_length_m[1] = 0: "), "{e}");
        let mut r = request(1);
        r.decel_mps2 = vec![2.0, 2.0];
        let e = StepBatch::try_from(r).unwrap_err();
        assert!(matches!(
            e,
            SessionError::NotOnePerVehicle {
                field: "decel_mps2",
                ..
            }
        ));
    }

    /// A retry is recognised by comparing batches: the same message gives an equal batch.
    #[test]
    fn equal_requests_give_equal_batches() {
        let a = StepBatch::try_from(request(3)).unwrap();
        let b = StepBatch::try_from(request(3)).unwrap();
        assert_eq!(a, b);
        let mut r = request(3);
        r.spacing_m[2] = 20.5;
        assert_ne!(a, StepBatch::try_from(r).unwrap());
    }
}
