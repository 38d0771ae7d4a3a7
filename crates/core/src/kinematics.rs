//! Euler kinematics shared by every part of the project.
//!
//! The paper's equations (1-b) and (1-c) and SUMO's default update are the same scheme:
//!
//! ```text
//! v(t+1) = max(0, v(t) + a(t)·dt)
//! x(t+1) = x(t) + v(t+1)·dt
//! ```
//!
//! The position integrates the *new* speed. That is why the data pipeline derives speeds as
//! backward differences of positions, `v(t+1) = (x(t+1) − x(t)) / dt`: with those speeds this
//! update reproduces the recorded positions exactly.

use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};

/// One vehicle's longitudinal state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleState {
    /// Front-bumper position along the direction of travel.
    pub x: Metres,
    /// Speed.
    pub v: MetresPerSecond,
}

/// Advances a state by one Euler step with acceleration `a` (speed floored at zero, as SUMO does).
#[inline]
pub fn euler_step(s: VehicleState, a: MetresPerSecondSquared, dt: Seconds) -> VehicleState {
    let v = (s.v + a * dt).max(MetresPerSecond::ZERO);
    VehicleState { x: s.x + v * dt, v }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x = 10, v = 2, a = 1, dt = 0.5 → v' = 2.5, x' = 10 + 1.25 = 11.25.
    #[test]
    fn euler_integrates_new_speed() {
        let s = euler_step(
            VehicleState {
                x: Metres(10.0),
                v: MetresPerSecond(2.0),
            },
            MetresPerSecondSquared(1.0),
            Seconds(0.5),
        );
        assert_eq!(
            s,
            VehicleState {
                x: Metres(11.25),
                v: MetresPerSecond(2.5)
            }
        );
    }

    /// v = 1, a = −4, dt = 0.5 → v' = max(0, −1) = 0 and the vehicle stays put.
    #[test]
    fn speed_never_negative() {
        let s = euler_step(
            VehicleState {
                x: Metres(3.0),
                v: MetresPerSecond(1.0),
            },
            MetresPerSecondSquared(-4.0),
            Seconds(0.5),
        );
        assert_eq!(
            s,
            VehicleState {
                x: Metres(3.0),
                v: MetresPerSecond(0.0)
            }
        );
    }
}
