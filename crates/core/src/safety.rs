//! Simple limits on a model's answer (the server's raw-session safety layer): bounds on the
//! acceleration, no negative speed, and a cap that keeps the next bumper gap. Drop-in driving
//! (SUMO's safe speed, vehicle limits, the domain blend) is [`crate::drive`].

use crate::model::FollowerInput;

/// The optional safety layer of a raw (not drop-in) session, all off by default: the
/// `SafetyLimits` of the proto, applied after the model. Offline generation can use it too.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Safety {
    /// a ≤ this (m/s²).
    pub max_accel: Option<f64>,
    /// a ≥ −this (m/s²).
    pub max_decel: Option<f64>,
    /// a ≥ −v/dt.
    pub no_negative_speed: bool,
    /// Keep the next bumper gap ≥ this (m), assuming the leader keeps its speed.
    pub collision_min_gap: Option<f64>,
}

impl Safety {
    /// Whether any limit is set.
    pub fn any(&self) -> bool {
        self.max_accel.is_some()
            || self.max_decel.is_some()
            || self.no_negative_speed
            || self.collision_min_gap.is_some()
    }

    /// Applies the limits to one acceleration. Order: the collision cap first (it may ask for
    /// any deceleration), then the bounds (what the vehicle can do), then the no-negative-speed
    /// floor (braking below zero speed is never useful). Returns the acceleration and whether it
    /// changed.
    pub fn apply(&self, a: f64, inp: &FollowerInput, has_leader: bool, dt: f64) -> (f64, bool) {
        let mut out = a;
        let v = inp.speed.get();
        if let (Some(min_gap), true) = (self.collision_min_gap, has_leader) {
            // gap' = gap + v_l·dt − (v + a·dt)·dt ≥ min_gap
            let cap =
                (inp.gap().get() - min_gap + inp.leader_speed.get() * dt) / (dt * dt) - v / dt;
            out = out.min(cap);
        }
        if let Some(m) = self.max_accel {
            out = out.min(m);
        }
        if let Some(m) = self.max_decel {
            out = out.max(-m);
        }
        if self.no_negative_speed {
            out = out.max(-v / dt);
        }
        (out, out != a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Metres, MetresPerSecond};

    #[test]
    fn safety_layer_orders_its_limits() {
        let inp = FollowerInput {
            speed: MetresPerSecond(10.0),
            leader_speed: MetresPerSecond(0.0),
            spacing: Metres(9.0),
            leader_length: Metres(4.0),
        };
        // gap 5, v_l 0, dt 0.5, min gap 0.5: cap = (5 − 0.5)/0.25 − 20 = −2.
        let s = Safety {
            collision_min_gap: Some(0.5),
            ..Safety::default()
        };
        assert_eq!(s.apply(1.0, &inp, true, 0.5), (-2.0, true));
        assert_eq!(s.apply(-3.0, &inp, true, 0.5), (-3.0, false));
        assert_eq!(s.apply(1.0, &inp, false, 0.5), (1.0, false));
        let s = Safety {
            max_decel: Some(1.5),
            no_negative_speed: true,
            ..s
        };
        assert_eq!(s.apply(1.0, &inp, true, 0.5), (-1.5, true));
    }
}
