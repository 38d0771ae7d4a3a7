//! The drop-in columns of a `StepRequest` (vehicle limits and stop points): validation and the
//! per-vehicle [`Situation`] that `platoon_core::drive` decides on.

use crate::error::SessionError;
use crate::pb::StepRequest;
use platoon_core::{
    FollowerInput, Metres, MetresPerSecond, MetresPerSecondSquared, PassPoint, Seconds, Situation,
    VehicleLimits,
};

/// The drop-in columns of one step, moved out of the request: each empty (every vehicle takes
/// [`VehicleLimits::PAPER_CAR`]'s value, or none for the stop and pass points) or one value per
/// vehicle, in request order. Checked by [`DropInColumns::validate`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DropInColumns {
    allowed_speed_mps: Vec<f64>,
    max_accel_mps2: Vec<f64>,
    decel_mps2: Vec<f64>,
    emergency_decel_mps2: Vec<f64>,
    min_gap_m: Vec<f64>,
    time_headway_s: Vec<f64>,
    leader_decel_mps2: Vec<f64>,
    stop_distance_m: Vec<f64>,
    pass_distance_m: Vec<f64>,
    pass_time_s: Vec<f64>,
    idm_stepping_s: Vec<f64>,
    leader_accel_mps2: Vec<f64>,
}

impl DropInColumns {
    /// Moves the drop-in columns out of `req` (no copy).
    pub(crate) fn take(req: &mut StepRequest) -> Self {
        use std::mem::take;
        Self {
            allowed_speed_mps: take(&mut req.allowed_speed_mps),
            max_accel_mps2: take(&mut req.max_accel_mps2),
            decel_mps2: take(&mut req.decel_mps2),
            emergency_decel_mps2: take(&mut req.emergency_decel_mps2),
            min_gap_m: take(&mut req.min_gap_m),
            time_headway_s: take(&mut req.time_headway_s),
            leader_decel_mps2: take(&mut req.leader_decel_mps2),
            stop_distance_m: take(&mut req.stop_distance_m),
            pass_distance_m: take(&mut req.pass_distance_m),
            pass_time_s: take(&mut req.pass_time_s),
            idm_stepping_s: take(&mut req.idm_stepping_s),
            leader_accel_mps2: take(&mut req.leader_accel_mps2),
        }
    }

    /// The arrays, by their proto names, with the rule each value must meet.
    fn columns(&self) -> [(&'static str, &[f64], Rule); 12] {
        [
            ("allowed_speed_mps", &self.allowed_speed_mps, Rule::Positive),
            ("max_accel_mps2", &self.max_accel_mps2, Rule::Positive),
            ("decel_mps2", &self.decel_mps2, Rule::Positive),
            (
                "emergency_decel_mps2",
                &self.emergency_decel_mps2,
                Rule::Positive,
            ),
            ("min_gap_m", &self.min_gap_m, Rule::NonNegative),
            ("time_headway_s", &self.time_headway_s, Rule::Positive),
            ("leader_decel_mps2", &self.leader_decel_mps2, Rule::Positive),
            (
                "stop_distance_m",
                &self.stop_distance_m,
                Rule::NonNegativeOrInf,
            ),
            (
                "pass_distance_m",
                &self.pass_distance_m,
                Rule::NonNegativeOrInf,
            ),
            ("pass_time_s", &self.pass_time_s, Rule::PositiveOrInf),
            ("idm_stepping_s", &self.idm_stepping_s, Rule::Positive),
            ("leader_accel_mps2", &self.leader_accel_mps2, Rule::Finite),
        ]
    }
}

/// What a value of a request must be (the one set of value rules of a step request).
#[derive(Clone, Copy)]
pub(crate) enum Rule {
    Finite,
    Positive,
    PositiveOrInf,
    NonNegative,
    NonNegativeOrInf,
}

impl Rule {
    /// `field[index] = value` meets the rule, or the refusal naming it.
    pub(crate) fn check(
        self,
        field: &'static str,
        index: usize,
        value: f64,
    ) -> Result<(), SessionError> {
        if self.ok(value) {
            return Ok(());
        }
        Err(SessionError::BadValue {
            field,
            index,
            value,
            need: self.need(),
        })
    }

    fn ok(self, x: f64) -> bool {
        match self {
            Rule::Finite => x.is_finite(),
            Rule::Positive => x.is_finite() && x > 0.0,
            Rule::PositiveOrInf => x == f64::INFINITY || (x.is_finite() && x > 0.0),
            Rule::NonNegative => x.is_finite() && x >= 0.0,
            Rule::NonNegativeOrInf => x == f64::INFINITY || (x.is_finite() && x >= 0.0),
        }
    }
    fn need(self) -> &'static str {
        match self {
            Rule::Finite => "finite",
            Rule::Positive => "finite and > 0",
            Rule::PositiveOrInf => "> 0, or +inf for none",
            Rule::NonNegative => "finite and ≥ 0",
            Rule::NonNegativeOrInf => "≥ 0, or +inf for none",
        }
    }
}

impl DropInColumns {
    /// Checks every array: empty or one value per vehicle, each value valid, and emergency
    /// decel ≥ decel where both are given.
    pub(crate) fn validate(&self, n: usize) -> Result<(), SessionError> {
        for (field, values, rule) in self.columns() {
            if !values.is_empty() && values.len() != n {
                return Err(SessionError::NotOnePerVehicle {
                    field,
                    len: values.len(),
                    n,
                });
            }
            for (index, &x) in values.iter().enumerate() {
                rule.check(field, index, x)?;
            }
        }
        for index in 0..n {
            let limits = self.limits(index);
            if limits.emergency_decel.get() < limits.decel.get() {
                return Err(SessionError::EmergencyBelowDecel {
                    index,
                    emergency: limits.emergency_decel.get(),
                    decel: limits.decel.get(),
                });
            }
        }
        Ok(())
    }

    /// Vehicle `i`'s limits; fields not sent take [`VehicleLimits::PAPER_CAR`]'s values.
    pub(crate) fn limits(&self, i: usize) -> VehicleLimits {
        let d = VehicleLimits::PAPER_CAR;
        VehicleLimits {
            allowed_speed: at(&self.allowed_speed_mps, i).map_or(d.allowed_speed, MetresPerSecond),
            accel: at(&self.max_accel_mps2, i).map_or(d.accel, MetresPerSecondSquared),
            decel: at(&self.decel_mps2, i).map_or(d.decel, MetresPerSecondSquared),
            emergency_decel: at(&self.emergency_decel_mps2, i)
                .map_or(d.emergency_decel, MetresPerSecondSquared),
            min_gap: at(&self.min_gap_m, i).map_or(d.min_gap, Metres),
            time_headway: at(&self.time_headway_s, i).map_or(d.time_headway, Seconds),
        }
    }

    /// Vehicle `i`'s situation, from its (validated) inputs.
    pub(crate) fn situation(&self, i: usize, input: FollowerInput, has_leader: bool) -> Situation {
        let limits = self.limits(i);
        Situation {
            input,
            has_leader,
            leader_decel: at(&self.leader_decel_mps2, i)
                .map_or(limits.decel, MetresPerSecondSquared),
            stop_distance: at(&self.stop_distance_m, i)
                .filter(|d| d.is_finite())
                .map(Metres),
            pass_by: match (at(&self.pass_distance_m, i), at(&self.pass_time_s, i)) {
                (Some(d), Some(t)) if d.is_finite() && t.is_finite() => Some(PassPoint {
                    distance: Metres(d),
                    time: Seconds(t),
                }),
                _ => None,
            },
            limits,
        }
    }
}

impl DropInColumns {
    /// Vehicle `i`'s SUMO IDM sub-step length (the sumo-idm model's), default 0.25 s.
    pub(crate) fn idm_stepping(&self, i: usize) -> Seconds {
        at(&self.idm_stepping_s, i).map_or(platoon_core::drive::SUMO_IDM_STEPPING, Seconds)
    }

    /// Vehicle `i`'s leader's acceleration over the last simulation step (m/s²), default 0.
    pub(crate) fn leader_accel(&self, i: usize) -> f64 {
        at(&self.leader_accel_mps2, i).unwrap_or(0.0)
    }
}

fn at(values: &[f64], i: usize) -> Option<f64> {
    values.get(i).copied()
}

/// How many model steps of `model_dt` fall into simulation step `n` (from t = n·dt to
/// (n+1)·dt): the model-dt boundaries k·model_dt, k ≥ 0, in [n·dt, (n+1)·dt). 1 every step when
/// the two are equal; for shorter simulation steps 1 at the step where a model interval starts
/// and 0 in between (the decision is held: SUMO's action steps); for longer ones 1 or more.
pub(crate) fn model_steps(n: u64, dt: Seconds, model_dt: Seconds) -> u32 {
    if platoon_core::same_dt(dt, model_dt) {
        return 1;
    }
    let ratio = dt.get() / model_dt.get();
    let boundaries_before = |k: u64| (k as f64 * ratio - 1e-9).ceil().max(0.0) as u64;
    (boundaries_before(n + 1) - boundaries_before(n)) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols(mut req: StepRequest) -> DropInColumns {
        DropInColumns::take(&mut req)
    }

    fn steps(dt: f64, count: u64) -> Vec<u32> {
        (0..count)
            .map(|n| model_steps(n, Seconds(dt), Seconds(0.5)))
            .collect()
    }

    #[test]
    fn action_steps_follow_model_dt_boundaries() {
        assert_eq!(steps(0.5, 4), vec![1, 1, 1, 1]);
        assert_eq!(steps(0.1, 11), vec![1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
        assert_eq!(steps(0.25, 5), vec![1, 0, 1, 0, 1]);
        assert_eq!(steps(1.0, 3), vec![2, 2, 2]);
        // 0.2 s: decisions at 0, 0.4, 1.0, 1.4, 2.0 s… — on average one per 0.5 s.
        let s = steps(0.2, 50);
        assert_eq!(s.iter().sum::<u32>(), 20);
        assert_eq!(&s[..6], &[1, 0, 1, 0, 0, 1]);
    }

    #[test]
    fn validation_names_the_field_and_index() {
        let req = StepRequest {
            vehicle_ids: vec![1, 2],
            speed_mps: vec![0.0; 2],
            leader_speed_mps: vec![0.0; 2],
            spacing_m: vec![10.0; 2],
            decel_mps2: vec![2.0, -1.0],
            ..Default::default()
        };
        let e = cols(req).validate(2).unwrap_err().to_string();
        assert!(e.contains("decel_mps2[1] = -1"), "{e}");
        let req = StepRequest {
            stop_distance_m: vec![f64::INFINITY],
            ..Default::default()
        };
        assert!(cols(req).validate(1).is_ok());
        let req = StepRequest {
            emergency_decel_mps2: vec![1.0],
            ..Default::default()
        };
        let e = cols(req).validate(1).unwrap_err().to_string();
        assert!(e.contains("below decel"), "{e}");
        let req = StepRequest {
            pass_distance_m: vec![12.0, f64::INFINITY],
            pass_time_s: vec![0.0, f64::INFINITY],
            ..Default::default()
        };
        let e = cols(req).validate(2).unwrap_err().to_string();
        assert!(e.contains("pass_time_s[0] = 0"), "{e}");
    }

    /// The pass point reaches the situation only where both values are finite.
    #[test]
    fn idm_stepping_is_positive_and_defaults_to_sumos() {
        let bad = StepRequest {
            idm_stepping_s: vec![0.5, 0.0],
            ..Default::default()
        };
        let e = cols(bad).validate(2).unwrap_err().to_string();
        assert!(e.contains("idm_stepping_s[1] = 0"), "{e}");
        let c = cols(StepRequest {
            idm_stepping_s: vec![0.5],
            ..Default::default()
        });
        assert_eq!(c.idm_stepping(0), Seconds(0.5));
        assert_eq!(
            cols(StepRequest::default()).idm_stepping(0),
            platoon_core::drive::SUMO_IDM_STEPPING
        );
    }

    /// A leader's acceleration may be any finite number (braking is negative), default 0.
    #[test]
    fn leader_accel_is_finite_and_defaults_to_zero() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let req = StepRequest {
                leader_accel_mps2: vec![-3.0, bad],
                ..Default::default()
            };
            let e = cols(req).validate(2).unwrap_err().to_string();
            assert!(
                e.contains("leader_accel_mps2[1]") && e.contains("finite"),
                "{e}"
            );
        }
        let c = cols(StepRequest {
            leader_accel_mps2: vec![-3.0],
            ..Default::default()
        });
        assert!(c.validate(1).is_ok());
        assert_eq!(c.leader_accel(0), -3.0);
        assert_eq!(cols(StepRequest::default()).leader_accel(0), 0.0);
    }

    #[test]
    fn pass_point_needs_distance_and_time() {
        let req = StepRequest {
            pass_distance_m: vec![12.0, f64::INFINITY, 5.0],
            pass_time_s: vec![2.5, 3.0, f64::INFINITY],
            ..Default::default()
        };
        let c = cols(req);
        assert!(c.validate(3).is_ok());
        let input = FollowerInput {
            speed: MetresPerSecond(10.0),
            leader_speed: MetresPerSecond(10.0),
            spacing: Metres(30.0),
            leader_length: Metres(4.7),
        };
        let p: Vec<_> = (0..3)
            .map(|i| c.situation(i, input, true).pass_by)
            .collect();
        assert_eq!(
            p[0],
            Some(PassPoint {
                distance: Metres(12.0),
                time: Seconds(2.5)
            })
        );
        assert_eq!((p[1], p[2]), (None, None));
    }
}
