//! The paper's error metrics on positions (eqs. 3–6).
//!
//! For window n, follower i ∈ 2..I and step t ∈ 2..T (1-based, as in the paper; the leader i = 1
//! is prescribed and t = 1 is the shared initial state, so both are excluded):
//!
//! ```text
//! AE_n(i,t) = |x_i(t) − x̂_i(t)|                         (5)
//! PMaAE_n   = max_{i,t} AE_n(i,t)                         (6)
//! MAE       = mean_n mean_{i,t} AE_n(i,t)                 (3)
//! MMaAE     = mean_n PMaAE_n                              (4)
//! ```
//!
//! Eq. (3) as printed normalises the sums over i = 2..I and t = 2..T by 1/I and 1/T; we take the
//! mean over the (I−1)·(T−1) terms that are summed, which is what "mean absolute error" means. The
//! printed form would be smaller by the factor (I−1)(T−1)/(I·T) = 0.78 for I = 5, T = 41.

use crate::platoon::{PlatoonTrajectory, PlatoonWindow};
use serde::{Deserialize, Serialize};

/// Absolute position errors of one window, `[follower][step]` over followers 2..I and steps 2..T.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowErrors {
    /// AE, metres, `[I−1][T−1]`.
    pub ae: Vec<Vec<f64>>,
}

impl WindowErrors {
    /// Compares a generated trajectory with its record.
    ///
    /// # Panics
    /// When the shapes differ (a caller bug: generation keeps the record's shape).
    pub fn new(recorded: &PlatoonWindow, generated: &PlatoonTrajectory) -> Self {
        let metres = |x: &[Vec<crate::Metres>]| -> Vec<Vec<f64>> {
            x.iter()
                .map(|r| r.iter().map(|m| m.get()).collect())
                .collect()
        };
        Self::from_positions(&metres(&recorded.x), &metres(&generated.x))
            .expect("generation keeps the record's shape")
    }

    /// The same from plain positions, `[vehicle][sample]` in metres (vehicle 0 the leader):
    /// trajectories produced elsewhere (SUMO, `platoon score`). `None` unless both have the same
    /// vehicles and every vehicle the same number of samples.
    pub fn from_positions(recorded: &[Vec<f64>], generated: &[Vec<f64>]) -> Option<Self> {
        let samples = recorded.first().map_or(0, Vec::len);
        if recorded.len() != generated.len()
            || recorded.iter().chain(generated).any(|r| r.len() != samples)
        {
            return None;
        }
        let ae = (1..recorded.len())
            .map(|i| {
                (1..recorded[i].len())
                    .map(|t| (recorded[i][t] - generated[i][t]).abs())
                    .collect()
            })
            .collect();
        Some(Self { ae })
    }

    /// Mean AE over followers and steps (this window's term of eq. 3).
    pub fn mae(&self) -> f64 {
        let n: usize = self.ae.iter().map(Vec::len).sum();
        self.ae.iter().flatten().sum::<f64>() / n as f64
    }

    /// Platoon maximum absolute error (eq. 6).
    pub fn pmaae(&self) -> f64 {
        self.ae.iter().flatten().copied().fold(0.0, f64::max)
    }
}

/// Aggregated metrics over a set of windows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Number of windows N.
    pub windows: usize,
    /// MAE (eq. 3), metres.
    pub mae_m: f64,
    /// MMaAE (eq. 4), metres.
    pub mmaae_m: f64,
    /// Per window: its mean AE, metres.
    pub window_mae_m: Vec<f64>,
    /// Per window: PMaAE (eq. 6), metres.
    pub pmaae_m: Vec<f64>,
    /// Mean AE per follower (2..I) over windows and steps, metres.
    pub follower_mae_m: Vec<f64>,
    /// Mean AE over windows, `[follower 2..I][step 2..T]`, metres: the error heat map.
    pub heat_map_m: Vec<Vec<f64>>,
    /// Quantiles of the AE distribution (eq. 5) over all windows, followers and steps.
    pub ae_quantiles_m: Quantiles,
    /// Quantiles of the PMaAE distribution over windows.
    pub pmaae_quantiles_m: Quantiles,
}

/// A few quantiles of a distribution, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl Quantiles {
    /// Quantiles of a *sorted* sample (nearest rank); all zeros when empty.
    pub fn of_sorted(sorted: &[f64]) -> Self {
        let q = |p: f64| {
            if sorted.is_empty() {
                0.0
            } else {
                sorted[((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
            }
        };
        Self {
            p50: q(0.5),
            p90: q(0.9),
            p99: q(0.99),
            max: q(1.0),
        }
    }
}

/// Sorts a sample for CDFs and quantiles (errors are never NaN for finite trajectories; a NaN,
/// should a model produce one, sorts last so that it shows up as the maximum).
pub fn sorted(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(|a, b| a.total_cmp(b));
    values
}

impl Metrics {
    /// Aggregates per-window errors. All windows must have the same shape.
    pub fn from_errors(errors: &[WindowErrors]) -> Self {
        let n = errors.len();
        let window_mae_m: Vec<f64> = errors.iter().map(WindowErrors::mae).collect();
        let pmaae_m: Vec<f64> = errors.iter().map(WindowErrors::pmaae).collect();
        let mean = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let (fol, steps) = errors
            .first()
            .map_or((0, 0), |e| (e.ae.len(), e.ae.first().map_or(0, Vec::len)));
        let mut heat = vec![vec![0.0; steps]; fol];
        for e in errors {
            for (row, erow) in heat.iter_mut().zip(&e.ae) {
                for (h, a) in row.iter_mut().zip(erow) {
                    *h += a / n as f64;
                }
            }
        }
        let follower_mae_m = heat.iter().map(|r| mean(r)).collect();
        let all_ae = sorted(
            errors
                .iter()
                .flat_map(|e| e.ae.iter().flatten().copied())
                .collect(),
        );
        Self {
            windows: n,
            mae_m: mean(&window_mae_m),
            mmaae_m: mean(&pmaae_m),
            ae_quantiles_m: Quantiles::of_sorted(&all_ae),
            pmaae_quantiles_m: Quantiles::of_sorted(&sorted(pmaae_m.clone())),
            window_mae_m,
            pmaae_m,
            follower_mae_m,
            heat_map_m: heat,
        }
    }

    /// Every AE value, sorted, for a cumulative distribution plot.
    pub fn ae_sorted(errors: &[WindowErrors]) -> Vec<f64> {
        sorted(
            errors
                .iter()
                .flat_map(|e| e.ae.iter().flatten().copied())
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platoon::WindowId;
    use crate::units::{Metres, MetresPerSecond, Seconds};

    fn rec(x: Vec<Vec<f64>>) -> PlatoonWindow {
        PlatoonWindow {
            id: WindowId {
                source: "s".into(),
                span: 0,
                start: 0,
            },
            vehicle_ids: (0..x.len()).map(|i| i.to_string()).collect(),
            lengths: vec![None; x.len()],
            lane: None,
            t0: Seconds(0.0),
            dt: Seconds(0.5),
            v: x.iter()
                .map(|r| vec![MetresPerSecond(0.0); r.len()])
                .collect(),
            x: x.into_iter()
                .map(|r| r.into_iter().map(Metres).collect())
                .collect(),
            flags: vec![],
        }
    }
    fn traj(x: Vec<Vec<f64>>) -> PlatoonTrajectory {
        PlatoonTrajectory {
            v: x.iter()
                .map(|r| vec![MetresPerSecond(0.0); r.len()])
                .collect(),
            x: x.into_iter()
                .map(|r| r.into_iter().map(Metres).collect())
                .collect(),
        }
    }

    /// Two windows, I = 3 vehicles, T = 3 samples. Leader errors and t = 1 errors are ignored.
    ///
    /// Window A followers' AE (steps 2, 3): vehicle 2: |2−3| = 1, |4−4| = 0; vehicle 3: 2, 3
    ///   → mean (1+0+2+3)/4 = 1.5, PMaAE 3.
    /// Window B: vehicle 2: 0, 0; vehicle 3: 0, 1 → mean 0.25, PMaAE 1.
    /// MAE = (1.5 + 0.25)/2 = 0.875; MMaAE = (3 + 1)/2 = 2.
    /// Positions from elsewhere (SUMO): AE over followers 2..I and steps 2..T, by hand.
    #[test]
    fn errors_from_plain_positions() {
        let rec = vec![vec![0.0, 1.0, 2.0]; 3];
        let generated = vec![
            vec![0.0, 1.0, 2.0],
            vec![0.0, 2.0, 2.0],
            vec![0.0, 1.0, 5.0],
        ];
        let e = WindowErrors::from_positions(&rec, &generated).unwrap();
        assert_eq!(e.ae, vec![vec![1.0, 0.0], vec![0.0, 3.0]]);
        assert_eq!((e.mae(), e.pmaae()), (1.0, 3.0));
        let other = WindowErrors {
            ae: vec![vec![0.0, 0.0], vec![0.0, 1.0]],
        };
        let m = Metrics::from_errors(&[e, other]);
        assert_eq!((m.mae_m, m.mmaae_m), ((1.0 + 0.25) / 2.0, 2.0));
        assert!(WindowErrors::from_positions(&rec, &generated[..2]).is_none());
        let mut ragged = rec.clone();
        ragged[2].pop();
        assert!(WindowErrors::from_positions(&ragged, &ragged).is_none());
    }

    #[test]
    fn hand_computed_example() {
        let ra = rec(vec![
            vec![10.0, 11.0, 12.0],
            vec![5.0, 2.0, 4.0],
            vec![0.0, 1.0, 2.0],
        ]);
        let ga = traj(vec![
            vec![99.0, 99.0, 99.0],
            vec![5.0, 3.0, 4.0],
            vec![7.0, 3.0, 5.0],
        ]);
        let rb = rec(vec![
            vec![10.0, 11.0, 12.0],
            vec![5.0, 6.0, 7.0],
            vec![0.0, 1.0, 2.0],
        ]);
        let gb = traj(vec![
            vec![10.0, 11.0, 12.0],
            vec![5.0, 6.0, 7.0],
            vec![0.0, 1.0, 3.0],
        ]);
        let errs = [WindowErrors::new(&ra, &ga), WindowErrors::new(&rb, &gb)];
        assert_eq!(errs[0].ae, vec![vec![1.0, 0.0], vec![2.0, 3.0]]);
        let m = Metrics::from_errors(&errs);
        assert_eq!(m.windows, 2);
        assert!((m.mae_m - 0.875).abs() < 1e-12);
        assert!((m.mmaae_m - 2.0).abs() < 1e-12);
        assert_eq!(m.pmaae_m, vec![3.0, 1.0]);
        // heat map: mean over the two windows per (follower, step)
        assert_eq!(m.heat_map_m, vec![vec![0.5, 0.0], vec![1.0, 2.0]]);
        assert_eq!(m.follower_mae_m, vec![0.25, 1.5]);
        assert_eq!(m.ae_quantiles_m.max, 3.0);
        assert_eq!(
            Metrics::ae_sorted(&errs),
            vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 3.0]
        );
    }

    #[test]
    fn quantiles_nearest_rank() {
        let q = Quantiles::of_sorted(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((q.p50, q.p90, q.max), (2.0, 4.0, 4.0));
    }
}
