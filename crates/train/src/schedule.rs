//! Scheduled-sampling decay schedules (the paper's Table I, eq. 2 and §IV-B).
//!
//! ε_k is the probability, at training epoch k, that a follower's *actual* (recorded) state is fed
//! to the model at a step rather than its generated one:
//!
//! ```text
//! ε_k = med(0, decay(k), 1)   for k ∈ [0, epochs],   0 afterwards        (2)
//! linear           decay(k) = w·k + c,                 w = −2/epochs, c = 1
//! exponential      decay(k) = w^k + c,                 w = 0.9,       c = 0
//! inverse sigmoid  decay(k) = 1 − 1/(1 + e^(−w(k−c))), w = 1/4,       c = epochs/4
//! ```
//!
//! plus the two constant extremes: always actual (ε = 1, teacher forcing) and always generated
//! (ε = 0, free-running generation). Inference always uses ε = 0.

use serde::{Deserialize, Serialize};

/// A decay schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Schedule {
    /// ε = 1: always the actual state (teacher forcing, Algorithm 1).
    AlwaysActual,
    /// Linear decay, reaching 0 at half of the epochs.
    Linear,
    /// Exponential decay 0.9^k.
    Exponential,
    /// Inverse sigmoid decay, 0.5 at a quarter of the epochs.
    InverseSigmoid,
    /// ε = 0: always the generated state.
    AlwaysGenerated,
}

/// All schedules, in the paper's Table II order.
pub const ALL_SCHEDULES: [Schedule; 5] = [
    Schedule::AlwaysActual,
    Schedule::Linear,
    Schedule::Exponential,
    Schedule::InverseSigmoid,
    Schedule::AlwaysGenerated,
];

impl Schedule {
    /// The kebab-case name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::AlwaysActual => "always-actual",
            Self::Linear => "linear",
            Self::Exponential => "exponential",
            Self::InverseSigmoid => "inverse-sigmoid",
            Self::AlwaysGenerated => "always-generated",
        }
    }

    /// The paper's label (Table II).
    pub fn label(self) -> &'static str {
        match self {
            Self::AlwaysActual => "Always actual state",
            Self::Linear => "Linear decay",
            Self::Exponential => "Exponential decay",
            Self::InverseSigmoid => "Inverse sigmoid decay",
            Self::AlwaysGenerated => "Always generated state",
        }
    }

    /// ε at epoch `k` (0-based) of a run of `epochs` epochs.
    pub fn epsilon(self, k: usize, epochs: usize) -> f64 {
        let (k_f, e) = (k as f64, epochs.max(1) as f64);
        let decay = match self {
            Self::AlwaysActual => return 1.0,
            Self::AlwaysGenerated => return 0.0,
            Self::Linear => -2.0 / e * k_f + 1.0,
            Self::Exponential => 0.9f64.powf(k_f),
            Self::InverseSigmoid => 1.0 - 1.0 / (1.0 + (-(1.0 / 4.0) * (k_f - e / 4.0)).exp()),
        };
        if k > epochs {
            0.0
        } else {
            decay.clamp(0.0, 1.0)
        }
    }
}

impl std::str::FromStr for Schedule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ALL_SCHEDULES
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown schedule `{s}` (known: {})",
                    ALL_SCHEDULES.map(Schedule::name).join(", ")
                )
            })
    }
}

impl std::fmt::Display for Schedule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values worked out by hand for epochs = 100.
    #[test]
    fn schedule_values() {
        let e = 100;
        assert_eq!(Schedule::AlwaysActual.epsilon(50, e), 1.0);
        assert_eq!(Schedule::AlwaysGenerated.epsilon(0, e), 0.0);
        // linear: 1 − 2k/100 → k = 25: 0.5; k = 50: 0; k = 80: clipped to 0
        assert!((Schedule::Linear.epsilon(25, e) - 0.5).abs() < 1e-12);
        assert_eq!(Schedule::Linear.epsilon(50, e), 0.0);
        assert_eq!(Schedule::Linear.epsilon(80, e), 0.0);
        assert_eq!(Schedule::Linear.epsilon(0, e), 1.0);
        // exponential: 0.9^k → k = 0: 1; k = 10: 0.3486784401
        assert_eq!(Schedule::Exponential.epsilon(0, e), 1.0);
        assert!((Schedule::Exponential.epsilon(10, e) - 0.348_678_440_1).abs() < 1e-10);
        // inverse sigmoid: 1 − 1/(1 + e^(−(k − 25)/4)) → k = 25: 0.5;
        // k = 0: 1 − 1/(1 + e^6.25) = 0.998073; k = 50: 1 − 1/(1 + e^−6.25) = 0.001927
        assert!((Schedule::InverseSigmoid.epsilon(25, e) - 0.5).abs() < 1e-12);
        assert!((Schedule::InverseSigmoid.epsilon(0, e) - 0.998_073).abs() < 1e-6);
        assert!((Schedule::InverseSigmoid.epsilon(50, e) - 0.001_927).abs() < 1e-6);
        // past the last epoch every schedule but "always actual" is 0 (eq. 2)
        assert_eq!(Schedule::Exponential.epsilon(101, e), 0.0);
    }

    #[test]
    fn decreasing() {
        for s in ALL_SCHEDULES {
            let v: Vec<f64> = (0..=100).map(|k| s.epsilon(k, 100)).collect();
            assert!(
                v.windows(2).all(|w| w[1] <= w[0]),
                "{s} is not non-increasing"
            );
        }
    }
}
