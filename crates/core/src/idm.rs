//! The Intelligent Driver Model (Treiber, Hennecke & Helbing 2000) with the paper's Table III
//! parameters.
//!
//! ```text
//! a_IDM = a · [1 − (v/v0)^δ − (s*/s)²]
//! s*    = s0 + max(0, v·T + v·(v − v_leader) / (2·√(a·b)))
//! ```
//!
//! `s` is the bumper-to-bumper gap (spacing − leader length). SUMO's IDM writes the same desired
//! gap with `minGap` for s0 and `tau` for T.

use crate::card::{self, ModelCard, ModelKind};
use crate::model::{CarFollowingModel, FollowerInput};
use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
use serde::{Deserialize, Serialize};

/// The gap is floored here before it enters `(s*/s)²`.
///
/// Recorded data has overlapping vehicles (NGSIM spacing under a car length: see the data README's
/// known anomalies) and a generated follower may close in on its leader. A zero or negative gap
/// would make the term infinite or flip its sign; at 0.1 m the model already brakes as hard as the
/// speed floor of the kinematics allows, so the floor changes no trajectory that is physical.
pub const MIN_GAP: Metres = Metres(0.1);

/// IDM parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdmParams {
    /// Maximum acceleration a, m/s².
    pub accel: MetresPerSecondSquared,
    /// Comfortable deceleration b, m/s² (positive).
    pub decel: MetresPerSecondSquared,
    /// Desired speed v0.
    pub desired_speed: MetresPerSecond,
    /// Jam distance s0 (bumper gap at standstill).
    pub min_gap: Metres,
    /// Safe time headway T.
    pub time_headway: Seconds,
    /// Acceleration exponent δ.
    pub delta: f64,
}

impl IdmParams {
    /// The paper's Table III: a 1.4 m/s², b 2.0 m/s², v0 30 m/s, s0 2 m, T 1.5 s, δ 4.
    pub const PAPER: IdmParams = IdmParams {
        accel: MetresPerSecondSquared(1.4),
        decel: MetresPerSecondSquared(2.0),
        desired_speed: MetresPerSecond(30.0),
        min_gap: Metres(2.0),
        time_headway: Seconds(1.5),
        delta: 4.0,
    };
}

impl Default for IdmParams {
    fn default() -> Self {
        Self::PAPER
    }
}

/// IDM as a stateless [`CarFollowingModel`].
#[derive(Clone, Debug)]
pub struct Idm {
    /// The parameters in use.
    pub params: IdmParams,
    /// The name in tables and logs (`idm` for the paper's parameters).
    pub name: String,
    /// The hex SHA-256 of the model file it came from (`None`: not from a file).
    pub content_hash: Option<String>,
    /// How the parameters were fitted (`null` when unknown or the paper's).
    pub training: serde_json::Value,
}

impl Default for Idm {
    fn default() -> Self {
        Self::paper()
    }
}

impl Idm {
    /// IDM with the paper's parameters.
    pub fn paper() -> Self {
        Self::with_params("idm", IdmParams::PAPER)
    }

    /// IDM with `params`, named `name` (a calibrated IDM: `idm-calibrated`).
    pub fn with_params(name: impl Into<String>, params: IdmParams) -> Self {
        Self {
            params,
            name: name.into(),
            content_hash: None,
            training: serde_json::Value::Null,
        }
    }

    /// The IDM acceleration for one follower ([`IdmParams::acceleration`]).
    pub fn acceleration(&self, input: &FollowerInput) -> MetresPerSecondSquared {
        self.params.acceleration(input)
    }
}

impl IdmParams {
    /// The IDM acceleration for one follower with these parameters (the module's equations;
    /// the gap floored at [`MIN_GAP`]).
    pub fn acceleration(&self, input: &FollowerInput) -> MetresPerSecondSquared {
        let p = self;
        let v = input.speed.get();
        let approach = v - input.leader_speed.get();
        let s_star = p.min_gap.get()
            + (v * p.time_headway.get()
                + v * approach / (2.0 * (p.accel.get() * p.decel.get()).sqrt()))
            .max(0.0);
        let s = input.gap().max(MIN_GAP).get();
        let free = (v / p.desired_speed.get()).powf(p.delta);
        MetresPerSecondSquared(p.accel.get() * (1.0 - free - (s_star / s).powi(2)))
    }
}

impl CarFollowingModel for Idm {
    fn name(&self) -> &str {
        &self.name
    }
    fn card(&self) -> ModelCard {
        let p = &self.params;
        let content_hash = match &self.content_hash {
            Some(h) => format!("sha256:{h}"),
            None if *p == IdmParams::PAPER => card::PAPER_IDM_HASH.into(),
            None => "unhashed".into(),
        };
        ModelCard {
            kind: ModelKind::Idm,
            name: self.name.clone(),
            content_hash,
            dt: None,
            inputs: card::IDM_INPUTS,
            state_floats: 0,
            domain: None,
            record: serde_json::json!({
                "parameters": {
                    "a_mps2": p.accel.get(), "b_mps2": p.decel.get(),
                    "v0_mps": p.desired_speed.get(), "s0_m": p.min_gap.get(),
                    "T_s": p.time_headway.get(), "delta": p.delta,
                },
                "training": self.training,
            }),
            residual: None,
        }
    }
    fn dt(&self) -> Option<Seconds> {
        None
    }
    fn state_len(&self) -> usize {
        0
    }
    fn step(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        assert_eq!(inputs.len(), accel.len(), "inputs and accel lengths differ");
        assert!(state.is_empty(), "IDM carries no state");
        for (a, input) in accel.iter_mut().zip(inputs) {
            *a = self.acceleration(input);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The card tells the paper's IDM (built in) from one read from a model file (its hash and
    /// record) and carries the parameters.
    #[test]
    fn card_says_where_the_parameters_come_from() {
        let paper = Idm::paper().card();
        assert_eq!(
            (paper.kind, paper.dt, paper.state_floats),
            (ModelKind::Idm, None, 0)
        );
        assert_eq!(paper.content_hash, card::PAPER_IDM_HASH);
        assert_eq!(paper.inputs[2].name, "gap");
        assert_eq!(
            paper.record["parameters"]["a_mps2"],
            IdmParams::PAPER.accel.get()
        );
        assert!(paper.record["training"].is_null());
        let mut file = Idm::with_params("idm-calibrated", IdmParams::PAPER);
        file.params.min_gap = Metres(2.5);
        assert_eq!(file.card().content_hash, "unhashed");
        file.content_hash = Some("ab".repeat(32));
        file.training = serde_json::json!({"fit": "x"});
        let c = file.card();
        assert_eq!(c.content_hash, format!("sha256:{}", "ab".repeat(32)));
        assert_eq!(c.record["parameters"]["s0_m"], 2.5);
        assert_eq!(c.record["training"]["fit"], "x");
    }

    /// Hand-computed: v = 10, v_leader = 8, spacing 25 m, leader length 5 m → gap s = 20 m.
    /// √(a·b) = √2.8 = 1.673320; s* = 2 + 10·1.5 + 10·2/(2·1.673320) = 2 + 15 + 5.976143 = 22.976143.
    /// (v/v0)^4 = (1/3)^4 = 0.012346; (s*/s)² = 1.148807² = 1.319758.
    /// a = 1.4·(1 − 0.012346 − 1.319758) = 1.4·(−0.332104) = −0.464945 m/s².
    #[test]
    fn hand_computed_step() {
        let a = Idm::paper().acceleration(&FollowerInput {
            speed: MetresPerSecond(10.0),
            leader_speed: MetresPerSecond(8.0),
            spacing: Metres(25.0),
            leader_length: Metres(5.0),
        });
        assert!((a.get() - (-0.464945)).abs() < 1e-5, "got {a}");
    }

    /// Free road (infinite spacing) at rest accelerates at a.
    #[test]
    fn free_road_from_rest() {
        let a = Idm::paper().acceleration(&FollowerInput {
            speed: MetresPerSecond(0.0),
            leader_speed: MetresPerSecond(0.0),
            spacing: Metres(f64::INFINITY),
            leader_length: Metres(5.0),
        });
        assert_eq!(a, MetresPerSecondSquared(1.4));
    }

    /// An overlapping leader (negative gap) gives a finite, strong deceleration.
    #[test]
    fn overlap_is_finite_braking() {
        let a = Idm::paper().acceleration(&FollowerInput {
            speed: MetresPerSecond(5.0),
            leader_speed: MetresPerSecond(5.0),
            spacing: Metres(3.0),
            leader_length: Metres(5.0),
        });
        assert!(a.is_finite() && a.get() < -100.0, "got {a}");
    }
}
