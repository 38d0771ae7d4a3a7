//! An ensemble of car-following models: the mean of their accelerations.
//!
//! Each member keeps its own carried state and sees the same inputs (the trajectory the
//! ensemble generates), so an ensemble of LSTM seeds is the averaged controller, not an average
//! of separately generated trajectories. Per vehicle the ensemble's state row is the members'
//! rows one after another: `[s_1 | s_2 | … | s_M]`, `state_len = Σ s_m`.

use crate::card::{ModelCard, ModelKind};
use crate::model::{CarFollowingModel, FollowerInput};
use crate::units::{MetresPerSecondSquared, Seconds};

/// Why an ensemble cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum EnsembleError {
    /// No member.
    Empty,
    /// Members fitted at different decision intervals: (name, dt s, name, dt s).
    Dt(String, f64, String, f64),
}

impl std::fmt::Display for EnsembleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Empty => write!(f, "an ensemble needs at least one model"),
            Self::Dt(a, da, b, db) => write!(
                f,
                "the members decide at different dts: {a} fitted at {da} s, {b} at {db} s"
            ),
        }
    }
}

impl std::error::Error for EnsembleError {}

/// The mean acceleration of its members (see the module documentation).
pub struct Ensemble {
    name: String,
    members: Vec<Box<dyn CarFollowingModel>>,
}

impl Ensemble {
    /// An ensemble named `name` of `members`, which must share one dt (or have none).
    pub fn new(
        name: impl Into<String>,
        members: Vec<Box<dyn CarFollowingModel>>,
    ) -> Result<Self, EnsembleError> {
        let first = members.first().ok_or(EnsembleError::Empty)?;
        for m in &members[1..] {
            match (first.dt(), m.dt()) {
                (Some(a), Some(b)) if !crate::drive::same_dt(a, b) => {
                    return Err(EnsembleError::Dt(
                        first.name().into(),
                        a.get(),
                        m.name().into(),
                        b.get(),
                    ));
                }
                _ => {}
            }
        }
        Ok(Self {
            name: name.into(),
            members,
        })
    }
}

impl CarFollowingModel for Ensemble {
    fn name(&self) -> &str {
        &self.name
    }

    /// Inputs: the first member's; the record lists every member's kind, name and hash; the
    /// content hash is `ensemble:` + the members' hashes joined by `+` (it changes when any does);
    /// the domain is where every member that records one was trained (their intersection; a
    /// member without one, IDM, holds anywhere), so drop-in driving blends towards the fallback
    /// outside it as it would for each member.
    fn card(&self) -> ModelCard {
        let cards: Vec<ModelCard> = self.members.iter().map(|m| m.card()).collect();
        ModelCard {
            kind: ModelKind::Ensemble,
            name: self.name.clone(),
            content_hash: format!(
                "ensemble:{}",
                cards
                    .iter()
                    .map(|c| c.content_hash.as_str())
                    .collect::<Vec<_>>()
                    .join("+")
            ),
            dt: self.dt(),
            inputs: cards.first().map_or(&[], |c| c.inputs),
            state_floats: self.state_len(),
            domain: cards
                .iter()
                .filter_map(|c| c.domain.clone())
                .reduce(|a, b| a.intersection(&b)),
            record: serde_json::json!({
                "members": cards
                    .iter()
                    .map(|c| serde_json::json!({
                        "kind": c.kind.as_str(), "name": c.name, "content_hash": c.content_hash,
                    }))
                    .collect::<Vec<_>>(),
            }),
            // Served as a residual only where every member is one, served alike.
            residual: cards
                .first()
                .and_then(|c| c.residual)
                .filter(|r| cards.iter().all(|c| c.residual == Some(*r))),
        }
    }

    fn dt(&self) -> Option<Seconds> {
        self.members.iter().find_map(|m| m.dt())
    }

    fn state_len(&self) -> usize {
        self.members.iter().map(|m| m.state_len()).sum()
    }

    fn step(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        self.step_members(inputs, state, accel, |m, s, a| m.step(inputs, s, a));
    }

    fn step_vehicles(
        &self,
        inputs: &[FollowerInput],
        limits: &[crate::drive::VehicleLimits],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        assert_eq!(limits.len(), inputs.len(), "one limits per vehicle");
        self.step_members(inputs, state, accel, |m, s, a| {
            m.step_vehicles(inputs, limits, s, a)
        });
    }
}

impl Ensemble {
    /// Steps every member with `step` on its part of each vehicle's state, and averages.
    fn step_members(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
        step: impl Fn(&dyn CarFollowingModel, &mut [f32], &mut [MetresPerSecondSquared]),
    ) {
        let n = inputs.len();
        let total = self.state_len();
        assert_eq!(state.len(), n * total, "state length");
        assert_eq!(accel.len(), n, "accel length");
        let mut sum = vec![0.0f64; n];
        let mut scratch = Vec::new();
        let mut out = vec![MetresPerSecondSquared::ZERO; n];
        let mut offset = 0;
        for m in &self.members {
            let s = m.state_len();
            // The member's rows, gathered from each vehicle's row into one [n · s] block.
            scratch.clear();
            for row in state.chunks_exact(total.max(1)).take(n) {
                scratch.extend_from_slice(&row[offset..offset + s]);
            }
            step(&**m, &mut scratch, &mut out);
            for (row, new) in state
                .chunks_exact_mut(total.max(1))
                .zip(scratch.chunks_exact(s.max(1)))
            {
                if s > 0 {
                    row[offset..offset + s].copy_from_slice(new);
                }
            }
            for (acc, a) in sum.iter_mut().zip(&out) {
                *acc += a.get();
            }
            offset += s;
        }
        let k = self.members.len() as f64;
        for (a, s) in accel.iter_mut().zip(sum) {
            *a = MetresPerSecondSquared(s / k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Idm, Metres, MetresPerSecond};

    /// A toy model with one state value per vehicle: it counts its steps and answers
    /// `gain × count`, so that lost or mixed-up state rows show in the answer.
    struct Counter(f64);
    impl CarFollowingModel for Counter {
        fn name(&self) -> &str {
            "counter"
        }
        fn dt(&self) -> Option<Seconds> {
            Some(Seconds(0.5))
        }
        fn state_len(&self) -> usize {
            1
        }
        fn step(&self, i: &[FollowerInput], s: &mut [f32], a: &mut [MetresPerSecondSquared]) {
            for k in 0..i.len() {
                s[k] += 1.0;
                a[k] = MetresPerSecondSquared(self.0 * f64::from(s[k]));
            }
        }
    }

    fn input(v: f64) -> FollowerInput {
        FollowerInput {
            speed: MetresPerSecond(v),
            leader_speed: MetresPerSecond(v),
            spacing: Metres(20.0),
            leader_length: Metres(4.7),
        }
    }

    #[test]
    fn mean_of_members_with_their_own_state() {
        let e = Ensemble::new(
            "e",
            vec![
                Box::new(Counter(1.0)),
                Box::new(Idm::paper()),
                Box::new(Counter(3.0)),
            ],
        )
        .unwrap();
        assert_eq!(e.state_len(), 2);
        assert_eq!(e.dt(), Some(Seconds(0.5)));
        let inputs = [input(5.0), input(9.0)];
        let idm = Idm::paper();
        let mut idm_a = [MetresPerSecondSquared::ZERO; 2];
        idm.step(&inputs, &mut [], &mut idm_a);
        let mut state = vec![0.0f32; 4];
        state[2] = 10.0; // vehicle 1 has counted 10 steps in member 0
        let mut a = [MetresPerSecondSquared::ZERO; 2];
        e.step(&inputs, &mut state, &mut a);
        assert_eq!(state, vec![1.0, 1.0, 11.0, 1.0]);
        let want0 = (1.0 + idm_a[0].get() + 3.0) / 3.0;
        let want1 = (11.0 + idm_a[1].get() + 3.0) / 3.0;
        assert!((a[0].get() - want0).abs() < 1e-12, "{a:?}");
        assert!((a[1].get() - want1).abs() < 1e-12, "{a:?}");
    }

    /// The card names every member; its hash changes when a member's does.
    #[test]
    fn card_lists_the_members() {
        let e = Ensemble::new("e", vec![Box::new(Counter(1.0)), Box::new(Idm::paper())]).unwrap();
        let c = e.card();
        assert_eq!(c.kind, ModelKind::Ensemble);
        assert_eq!(c.state_floats, 1);
        assert_eq!(
            c.content_hash,
            "ensemble:unhashed+builtin:idm-paper-table-iii"
        );
        assert_eq!(c.record["members"][1]["kind"], "idm");
        let mut calibrated = Idm::paper();
        calibrated.params.accel = crate::MetresPerSecondSquared(1.0);
        let e2 = Ensemble::new("e", vec![Box::new(Counter(1.0)), Box::new(calibrated)]).unwrap();
        assert_ne!(e2.card().content_hash, c.content_hash);
    }

    /// A stateless member that records an operating domain.
    struct Trained(crate::OperatingDomain);
    impl CarFollowingModel for Trained {
        fn name(&self) -> &str {
            "trained"
        }
        fn dt(&self) -> Option<Seconds> {
            Some(Seconds(0.5))
        }
        fn state_len(&self) -> usize {
            0
        }
        fn card(&self) -> ModelCard {
            ModelCard {
                domain: Some(self.0.clone()),
                ..Idm::paper().card()
            }
        }
        fn step(&self, _: &[FollowerInput], _: &mut [f32], a: &mut [MetresPerSecondSquared]) {
            a.fill(MetresPerSecondSquared::ZERO);
        }
    }

    /// An ensemble is trusted only where every member with a domain was trained; IDM (no
    /// domain) does not narrow it.
    #[test]
    fn card_domain_is_where_every_member_was_trained() {
        use crate::drive::InputRange;
        let range = |low, high| InputRange {
            low,
            high,
            margin: 1.0,
        };
        let domain = |v: (f64, f64), s: (f64, f64)| crate::OperatingDomain {
            quantile: 0.01,
            speed_mps: range(v.0, v.1),
            delta_v_mps: range(-3.0, 3.0),
            spacing_m: range(s.0, s.1),
            samples: 100,
            spacing_by_speed: Vec::new(),
        };
        let e = Ensemble::new(
            "e",
            vec![
                Box::new(Trained(domain((0.0, 20.0), (5.0, 60.0)))),
                Box::new(Idm::paper()),
                Box::new(Trained(domain((2.0, 25.0), (4.0, 50.0)))),
            ],
        )
        .unwrap();
        let d = e.card().domain.expect("members with domains give one");
        assert_eq!((d.speed_mps.low, d.speed_mps.high), (2.0, 20.0));
        assert_eq!((d.spacing_m.low, d.spacing_m.high), (5.0, 50.0));
        let only_idm = Ensemble::new("i", vec![Box::new(Idm::paper()), Box::new(Idm::paper())]);
        assert!(only_idm.unwrap().card().domain.is_none());
    }

    #[test]
    fn refuses_no_member_and_mixed_dts() {
        assert_eq!(Ensemble::new("e", vec![]).err(), Some(EnsembleError::Empty));
        struct Other;
        impl CarFollowingModel for Other {
            fn name(&self) -> &str {
                "other"
            }
            fn dt(&self) -> Option<Seconds> {
                Some(Seconds(0.1))
            }
            fn state_len(&self) -> usize {
                0
            }
            fn step(&self, _: &[FollowerInput], _: &mut [f32], _: &mut [MetresPerSecondSquared]) {}
        }
        let e = Ensemble::new("e", vec![Box::new(Counter(1.0)), Box::new(Other)]);
        assert!(matches!(e, Err(EnsembleError::Dt(..))), "{:?}", e.err());
    }
}
