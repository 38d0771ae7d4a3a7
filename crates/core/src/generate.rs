//! Offline platoon trajectory generation (the paper's "platoon trajectories generation").
//!
//! The leader's trajectory is prescribed from the record; each follower starts from its recorded
//! state at sample 0 and is then driven only by the model, from its own *generated* state and the
//! *generated* state of the vehicle ahead (for follower 1, the recorded leader). Errors therefore
//! propagate along the platoon exactly as they would in a simulator.
//!
//! Generation is step-major and batched: at each step every follower of every window goes to the
//! model in one [`CarFollowingModel::step`] call, the same shape of call the server makes per
//! simulation step.

use crate::kinematics::{VehicleState, euler_step};
use crate::model::{CarFollowingModel, FollowerInput};
use crate::platoon::{PlatoonTrajectory, PlatoonWindow};
use crate::units::{Metres, MetresPerSecondSquared};

/// Options of offline generation.
#[derive(Clone, Copy, Debug)]
pub struct GenerationOptions {
    /// Length used for a leader whose source gives none (it only matters to models that use the gap).
    pub default_length: Metres,
}

/// Errors that make generation impossible.
#[derive(Debug, PartialEq)]
pub enum GenerateError {
    /// The model was fitted at another dt than the windows'.
    DtMismatch {
        /// The model's dt, seconds.
        model: f64,
        /// The windows' dt, seconds.
        data: f64,
    },
    /// Windows of different shapes (vehicles × samples) were passed to one batch.
    ShapeMismatch {
        /// The window that differs.
        window: String,
    },
}

impl std::fmt::Display for GenerateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::DtMismatch { model, data } => write!(
                f,
                "the model was trained at dt = {model} s but the windows are sampled at dt = {data} s"
            ),
            Self::ShapeMismatch { window } => {
                write!(
                    f,
                    "window {window} has a different number of vehicles or samples than the first"
                )
            }
        }
    }
}
impl std::error::Error for GenerateError {}

/// Generates every window's followers with `model`; all windows must share one shape and dt.
///
/// Returns one trajectory per window, in order; vehicle 0 of each equals the record.
pub fn generate(
    model: &dyn CarFollowingModel,
    windows: &[PlatoonWindow],
    opts: GenerationOptions,
) -> Result<Vec<PlatoonTrajectory>, GenerateError> {
    let Some(first) = windows.first() else {
        return Ok(Vec::new());
    };
    let (n_veh, n_samp, dt) = (first.vehicles(), first.samples(), first.dt);
    for w in windows {
        if w.vehicles() != n_veh || w.samples() != n_samp {
            return Err(GenerateError::ShapeMismatch {
                window: w.id.to_string(),
            });
        }
        if let Some(mdt) = model.dt()
            && (mdt.get() - w.dt.get()).abs() > 1e-9
        {
            return Err(GenerateError::DtMismatch {
                model: mdt.get(),
                data: w.dt.get(),
            });
        }
    }

    // Output trajectories, initialised with the record at sample 0 (and the whole leader).
    let mut out: Vec<PlatoonTrajectory> = windows
        .iter()
        .map(|w| PlatoonTrajectory {
            x: (0..n_veh)
                .map(|i| {
                    if i == 0 {
                        w.x[0].clone()
                    } else {
                        vec![w.x[i][0]; n_samp]
                    }
                })
                .collect(),
            v: (0..n_veh)
                .map(|i| {
                    if i == 0 {
                        w.v[0].clone()
                    } else {
                        vec![w.v[i][0]; n_samp]
                    }
                })
                .collect(),
        })
        .collect();
    let followers = n_veh.saturating_sub(1);
    let batch = windows.len() * followers;
    let mut state = vec![0.0f32; batch * model.state_len()];
    let mut inputs = Vec::with_capacity(batch);
    let mut accel = vec![MetresPerSecondSquared::ZERO; batch];
    // Leader lengths per (window, follower), fixed over time.
    let leader_len: Vec<Metres> = windows
        .iter()
        .flat_map(|w| (1..n_veh).map(move |i| w.lengths[i - 1].unwrap_or(opts.default_length)))
        .collect();

    for k in 0..n_samp.saturating_sub(1) {
        inputs.clear();
        for (wi, tr) in out.iter().enumerate() {
            for i in 1..n_veh {
                inputs.push(FollowerInput {
                    speed: tr.v[i][k],
                    leader_speed: tr.v[i - 1][k],
                    spacing: tr.x[i - 1][k] - tr.x[i][k],
                    leader_length: leader_len[wi * followers + i - 1],
                });
            }
        }
        model.step(&inputs, &mut state, &mut accel);
        for (wi, tr) in out.iter_mut().enumerate() {
            for i in 1..n_veh {
                let a = accel[wi * followers + i - 1];
                let s = euler_step(
                    VehicleState {
                        x: tr.x[i][k],
                        v: tr.v[i][k],
                    },
                    a,
                    dt,
                );
                tr.x[i][k + 1] = s.x;
                tr.v[i][k + 1] = s.v;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platoon::WindowId;
    use crate::units::{MetresPerSecond, Seconds};

    /// A model that always returns the same acceleration, to check the bookkeeping by hand.
    struct Constant(f64);
    impl CarFollowingModel for Constant {
        fn name(&self) -> &str {
            "constant"
        }
        fn dt(&self) -> Option<Seconds> {
            Some(Seconds(0.5))
        }
        fn state_len(&self) -> usize {
            1
        }
        fn step(
            &self,
            inputs: &[FollowerInput],
            state: &mut [f32],
            accel: &mut [MetresPerSecondSquared],
        ) {
            assert_eq!(state.len(), inputs.len());
            for (s, a) in state.iter_mut().zip(accel.iter_mut()) {
                *s += 1.0; // counts the steps each vehicle has seen
                *a = MetresPerSecondSquared(self.0);
            }
        }
    }

    fn window(dt: f64) -> PlatoonWindow {
        let x = vec![
            vec![Metres(20.0), Metres(25.0), Metres(30.0)],
            vec![Metres(10.0), Metres(99.0), Metres(99.0)],
        ];
        let v = vec![
            vec![MetresPerSecond(10.0); 3],
            vec![
                MetresPerSecond(4.0),
                MetresPerSecond(99.0),
                MetresPerSecond(99.0),
            ],
        ];
        PlatoonWindow {
            id: WindowId {
                source: "s".into(),
                span: 0,
                start: 0,
            },
            vehicle_ids: vec!["1".into(), "2".into()],
            lengths: vec![None, None],
            lane: None,
            t0: Seconds(0.0),
            dt: Seconds(dt),
            x,
            v,
            flags: vec![],
        }
    }

    /// Follower: x0 = 10, v0 = 4, a = 2, dt = 0.5 → v = 5, 6; x = 12.5, 15.5. The recorded
    /// follower samples after 0 (99) are never read; the leader is copied.
    #[test]
    fn follower_integrates_from_its_own_state() {
        let out = generate(
            &Constant(2.0),
            &[window(0.5)],
            GenerationOptions {
                default_length: Metres(5.0),
            },
        )
        .unwrap();
        assert_eq!(out[0].x[1], vec![Metres(10.0), Metres(12.5), Metres(15.5)]);
        assert_eq!(
            out[0].v[1],
            vec![
                MetresPerSecond(4.0),
                MetresPerSecond(5.0),
                MetresPerSecond(6.0)
            ]
        );
        assert_eq!(out[0].x[0], window(0.5).x[0]);
    }

    #[test]
    fn refuses_other_dt() {
        let err = generate(
            &Constant(0.0),
            &[window(0.1)],
            GenerationOptions {
                default_length: Metres(5.0),
            },
        )
        .unwrap_err();
        assert_eq!(
            err,
            GenerateError::DtMismatch {
                model: 0.5,
                data: 0.1
            }
        );
    }
}
