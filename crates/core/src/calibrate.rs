//! Calibrating IDM on recorded platoons: the five parameters (a, b, v0, s0, T; δ = 4) that
//! minimise a platoon-generation error, by Nelder–Mead with bounds and seeded restarts.
//!
//! The car-following literature compares learned models against IDM *calibrated on the same
//! training data* (Punzo et al. 2021; Treiber & Kesting, *Traffic Flow Dynamics*, ch. 16): this
//! is that baseline. The objective is the one the LSTM is selected on: the closed-loop MAE of
//! position over the windows, leader prescribed, followers generated from each other
//! ([`crate::generate`](mod@crate::generate)).
//!
//! ## Nelder–Mead, as used here
//!
//! The standard simplex method (Nelder & Mead 1965; coefficients reflection 1, expansion 2,
//! contraction ½, shrink ½, as in Lagarias et al. 1998) on the parameters scaled to [0, 1]
//! within their [`IdmBounds`]; a point outside the box is clamped onto it before it is evaluated,
//! so every evaluated parameter set is within the bounds. Each restart starts from a simplex
//! around a point drawn uniformly in the box (restart 0: around the paper's parameters) with
//! edges of 0.15 of the box, and stops after `iterations` iterations or when the simplex's
//! objective values agree to `1e-4` m. The fit windows choose each restart's optimum; the
//! validation windows choose among the restarts, so the evaluation windows are never looked at.

use crate::generate::{GenerationOptions, generate};
use crate::idm::{Idm, IdmParams};
use crate::metrics::{Metrics, WindowErrors};
use crate::platoon::PlatoonWindow;
use crate::rng::SplitMix64;
use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
use serde::{Deserialize, Serialize};

/// Lower and upper bounds of (a, b, v0, s0, T), in that order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdmBounds {
    /// Lower bounds: a m/s², b m/s², v0 m/s, s0 m, T s.
    pub low: [f64; 5],
    /// Upper bounds.
    pub high: [f64; 5],
}

impl IdmBounds {
    /// Ranges from the calibration literature for cars (Treiber & Kesting, Table 11.2 and
    /// ch. 16; Punzo et al. 2021): a 0.3–4 m/s², b 0.5–5 m/s², v0 5–45 m/s, s0 0.5–6 m,
    /// T 0.3–3 s.
    pub const LITERATURE: IdmBounds = IdmBounds {
        low: [0.3, 0.5, 5.0, 0.5, 0.3],
        high: [4.0, 5.0, 45.0, 6.0, 3.0],
    };

    fn params_at(&self, u: &[f64; 5]) -> IdmParams {
        let p: Vec<f64> = (0..5)
            .map(|i| self.low[i] + u[i].clamp(0.0, 1.0) * (self.high[i] - self.low[i]))
            .collect();
        IdmParams {
            accel: MetresPerSecondSquared(p[0]),
            decel: MetresPerSecondSquared(p[1]),
            desired_speed: MetresPerSecond(p[2]),
            min_gap: Metres(p[3]),
            time_headway: Seconds(p[4]),
            delta: 4.0,
        }
    }

    fn unit_of(&self, p: &IdmParams) -> [f64; 5] {
        let v = [
            p.accel.get(),
            p.decel.get(),
            p.desired_speed.get(),
            p.min_gap.get(),
            p.time_headway.get(),
        ];
        std::array::from_fn(|i| {
            ((v[i] - self.low[i]) / (self.high[i] - self.low[i])).clamp(0.0, 1.0)
        })
    }
}

/// How to calibrate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationConfig {
    /// The parameter box.
    pub bounds: IdmBounds,
    /// Independent Nelder–Mead runs (restart 0 starts at the paper's parameters).
    pub restarts: usize,
    /// Iterations per run.
    pub iterations: usize,
    /// Seed of the restarts' starting points.
    pub seed: u64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            bounds: IdmBounds::LITERATURE,
            restarts: 4,
            iterations: 150,
            seed: 1,
        }
    }
}

/// One restart's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Restart {
    /// The parameters it ended at.
    pub params: IdmParams,
    /// Their MAE on the fit windows (m).
    pub fit_mae_m: f64,
    /// Their MAE on the validation windows (m).
    pub validation_mae_m: f64,
    /// Objective evaluations it took.
    pub evaluations: usize,
}

/// The calibration's outcome: the chosen parameters and every restart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The parameters of the restart with the lowest validation MAE.
    pub params: IdmParams,
    /// Index of that restart.
    pub chosen: usize,
    /// Every restart, in order.
    pub restarts: Vec<Restart>,
}

/// The closed-loop position MAE of IDM with `params` over `windows` (m); +inf when generation
/// fails (it does not for well-formed windows).
pub fn generation_mae(
    params: &IdmParams,
    windows: &[PlatoonWindow],
    default_length: Metres,
) -> f64 {
    if windows.is_empty() {
        return f64::INFINITY;
    }
    let idm = Idm::with_params("idm", *params);
    match generate(&idm, windows, GenerationOptions { default_length }) {
        Ok(g) => {
            let e: Vec<WindowErrors> = windows
                .iter()
                .zip(&g)
                .map(|(w, g)| WindowErrors::new(w, g))
                .collect();
            let m = Metrics::from_errors(&e);
            if m.mae_m.is_finite() {
                m.mae_m
            } else {
                f64::INFINITY
            }
        }
        Err(_) => f64::INFINITY,
    }
}

/// Calibrates IDM on `fit`, choosing among restarts on `validation` (see the module doc).
/// `progress` is called after each restart with its index and result.
pub fn calibrate(
    fit: &[PlatoonWindow],
    validation: &[PlatoonWindow],
    cfg: &CalibrationConfig,
    default_length: Metres,
    progress: &mut dyn FnMut(usize, &Restart),
) -> Calibration {
    let b = cfg.bounds;
    let mut rng = SplitMix64::new(cfg.seed);
    let mut restarts = Vec::new();
    for r in 0..cfg.restarts.max(1) {
        let start = if r == 0 {
            b.unit_of(&IdmParams::PAPER)
        } else {
            std::array::from_fn(|_| rng.next_f64())
        };
        let mut evaluations = 0usize;
        let mut f = |u: &[f64; 5]| {
            evaluations += 1;
            generation_mae(&b.params_at(u), fit, default_length)
        };
        let (u, fit_mae) = nelder_mead(&mut f, start, 0.15, cfg.iterations, 1e-4);
        let params = b.params_at(&u);
        let restart = Restart {
            params,
            fit_mae_m: fit_mae,
            validation_mae_m: generation_mae(&params, validation, default_length),
            evaluations,
        };
        progress(r, &restart);
        restarts.push(restart);
    }
    let chosen = (0..restarts.len())
        .min_by(|&i, &j| {
            let key = |k: usize| {
                let v = restarts[k].validation_mae_m;
                if v.is_finite() {
                    v
                } else {
                    restarts[k].fit_mae_m
                }
            };
            key(i).total_cmp(&key(j))
        })
        .unwrap_or(0);
    Calibration {
        params: restarts[chosen].params,
        chosen,
        restarts,
    }
}

/// Nelder–Mead minimisation of `f` on [0, 1]^N (points clamped into the box), from a simplex of
/// `start` and `start + edge·e_i` (mirrored inside the box), for at most `iterations`
/// iterations or until the objective values of the simplex span ≤ `tol`. Returns the best point
/// and its value.
pub fn nelder_mead<const N: usize>(
    f: &mut dyn FnMut(&[f64; N]) -> f64,
    start: [f64; N],
    edge: f64,
    iterations: usize,
    tol: f64,
) -> ([f64; N], f64) {
    let clamp = |p: [f64; N]| p.map(|x| x.clamp(0.0, 1.0));
    let mut simplex: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    let s0 = clamp(start);
    simplex.push((s0, f(&s0)));
    for i in 0..N {
        let mut p = s0;
        p[i] = if p[i] + edge <= 1.0 {
            p[i] + edge
        } else {
            p[i] - edge
        };
        let p = clamp(p);
        simplex.push((p, f(&p)));
    }
    let lerp = |a: &[f64; N], b: &[f64; N], t: f64| -> [f64; N] {
        clamp(std::array::from_fn(|i| a[i] + t * (b[i] - a[i])))
    };
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[N].1 - simplex[0].1).abs() <= tol {
            break;
        }
        let centroid: [f64; N] =
            std::array::from_fn(|i| simplex[..N].iter().map(|(p, _)| p[i]).sum::<f64>() / N as f64);
        let worst = simplex[N];
        // Reflection: centroid + (centroid − worst).
        let xr = lerp(&centroid, &worst.0, -1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = lerp(&centroid, &worst.0, -2.0);
            let fe = f(&xe);
            simplex[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[N - 1].1 {
            simplex[N] = (xr, fr);
        } else {
            // Contraction, outside when the reflection improved on the worst, else inside.
            let (xc, fc) = if fr < worst.1 {
                let x = lerp(&centroid, &worst.0, -0.5);
                (x, f(&x))
            } else {
                let x = lerp(&centroid, &worst.0, 0.5);
                (x, f(&x))
            };
            if fc < worst.1.min(fr) {
                simplex[N] = (xc, fc);
            } else {
                let best = simplex[0].0;
                for v in simplex.iter_mut().skip(1) {
                    let p = lerp(&best, &v.0, 0.5);
                    *v = (p, f(&p));
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quadratic bowl with its minimum inside the box is found to high precision.
    #[test]
    fn nelder_mead_finds_a_bowl_minimum() {
        let target = [0.3, 0.7, 0.5];
        let mut f = |p: &[f64; 3]| (0..3).map(|i| (p[i] - target[i]).powi(2)).sum::<f64>();
        let (p, v) = nelder_mead(&mut f, [0.9, 0.1, 0.9], 0.15, 500, 1e-14);
        assert!(v < 1e-9, "{v}");
        for i in 0..3 {
            assert!((p[i] - target[i]).abs() < 1e-4, "{p:?}");
        }
    }

    /// A minimum outside the box ends on its boundary, never beyond.
    #[test]
    fn nelder_mead_respects_the_box() {
        let mut f = |p: &[f64; 2]| (p[0] - 2.0).powi(2) + (p[1] + 1.0).powi(2);
        let (p, _) = nelder_mead(&mut f, [0.5, 0.5], 0.15, 500, 1e-14);
        assert!((p[0] - 1.0).abs() < 1e-6 && p[1].abs() < 1e-6, "{p:?}");
    }

    #[test]
    fn bounds_round_trip_the_paper_parameters() {
        let b = IdmBounds::LITERATURE;
        let p = b.params_at(&b.unit_of(&IdmParams::PAPER));
        assert!((p.accel.get() - 1.4).abs() < 1e-12);
        assert!((p.time_headway.get() - 1.5).abs() < 1e-12);
        assert_eq!(p.delta, 4.0);
    }
}
