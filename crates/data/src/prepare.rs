//! Preparation as in the paper: resample to the decision interval dt, derive position-consistent
//! speeds, cut fixed-length windows, and flag recording artefacts.
//!
//! ## Speeds are backward differences of positions
//!
//! The project integrates with Euler, `x(t+1) = x(t) + v(t+1)·dt` (see `platoon_core::kinematics`).
//! After resampling the positions to dt, the speed at resampled sample k ≥ 1 is
//!
//! ```text
//! v_k = (x_k − x_{k−1}) / dt
//! ```
//!
//! so that integrating those speeds reproduces the recorded positions exactly (to float rounding),
//! and a model that predicted the recorded accelerations would reproduce the record. Sample 0 of a
//! span has no predecessor, so **windows start at resampled sample 1 or later**: every speed a
//! model sees, including a window's initial state, is a backward difference at dt. A span needs
//! `dt` more than the window length to give a window (20.5 s for a 20 s window); spans shorter
//! than that are counted in the split report, not silently lost.
//!
//! ## One resampling rule for any native rate
//!
//! The resampled positions are the positions at t₀ + k·dt (t₀ = the span's first sample), each
//! linearly interpolated in time between the two recorded samples around it. Where dt is a whole
//! multiple of the native interval (10 Hz to 0.5 s: every 5th sample; 30 Hz: every 15th) that is
//! every `dt / native_dt`-th recorded sample exactly (decimation, no interpolation); where it is
//! not (15 Hz or 25 Hz to 0.5 s is whole, 15 Hz to 0.2 s is not), it interpolates. The native
//! interval is the mean interval of the span, so that timestamps rounded to a few decimals, as
//! published 30 Hz data often is (0.033, 0.067, 0.1 …), are neither "uneven" nor a rate
//! mismatch: a span is refused only for a step more than 25 % away from that interval (a missing
//! sample, a hole in time), with the time where it happens. Optional smoothing ([`PrepareOptions::smoothing`])
//! applies a centred moving average to the native-rate positions first; it is off by default
//! because backward differences over 0.5 s already average five 10 Hz intervals, and the paper's
//! own data was a reconstruction, not smoothed again.
//!
//! ## Artefacts are flagged, not dropped
//!
//! NGSIM has known artefacts (overlapping vehicles, position jumps). Each window carries flags:
//! - `spacing<4m`: some front-to-front spacing under 4 m, i.e. shorter than a car;
//! - `|a|>8`: some acceleration implied by the speeds, `(v_{k+1} − v_k)/dt`, beyond ±8 m/s²
//!   (more than a car can brake or accelerate; a position jump);
//! - `v<0`: a position that moves backwards (noise at standstill). Euler floors speeds at zero,
//!   so such a window's record cannot be reproduced exactly by any model.
//!
//! Evaluation reports metrics on all windows and on the unflagged ones, so an artefact can never
//! hide a model's behaviour nor silently shrink the test set.

use crate::span::Span;
use platoon_core::{Metres, MetresPerSecond, PlatoonWindow, Seconds, WindowId};

/// Flag: some spacing under this.
pub const MIN_PLAUSIBLE_SPACING: Metres = Metres(4.0);
/// Flag: some |acceleration| over this, m/s².
pub const MAX_PLAUSIBLE_ACCEL: f64 = 8.0;

/// How to prepare spans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrepareOptions {
    /// Decision interval (the paper's 0.5 s).
    pub dt: Seconds,
    /// Samples per window (41 = 20 s at 0.5 s).
    pub window_samples: usize,
    /// Width of a centred moving average applied to native-rate positions, or `None`.
    pub smoothing: Option<Seconds>,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        Self {
            dt: Seconds(0.5),
            window_samples: 41,
            smoothing: None,
        }
    }
}

impl PrepareOptions {
    /// Window length in seconds.
    pub fn window_duration(&self) -> Seconds {
        self.dt * (self.window_samples.saturating_sub(1) as f64)
    }
    /// A stride in seconds as a number of resampled samples (at least 1).
    pub fn stride_samples(&self, stride: Seconds) -> usize {
        ((stride.get() / self.dt.get()).round() as usize).max(1)
    }
}

/// Why a span cannot be prepared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrepareError {
    /// The span's samples are not evenly spaced.
    #[error(
        "span {span}: samples are not evenly spaced: a step of {gap} s at t = {at} s where the span's \
         interval is {native} s (a missing sample or a hole in time; split the span there)"
    )]
    Uneven {
        /// `source/platoon_id`.
        span: String,
        /// The irregular interval.
        gap: f64,
        /// Where.
        at: f64,
        /// The span's mean interval.
        native: f64,
    },
    /// Too few samples to resample.
    #[error("span {span}: {samples} samples; a span needs at least 2")]
    TooShort {
        /// `source/platoon_id`.
        span: String,
        /// How many it has.
        samples: usize,
    },
}

/// A step is uneven when it differs from the span's mean interval by more than this fraction.
pub const UNEVEN_TOLERANCE: f64 = 0.25;

/// A span resampled to dt, `[vehicles][samples]`; speeds are backward differences (sample 0's
/// speed is the recorded one and is never used as a model input, see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Resampled {
    /// Time of sample 0.
    pub t0: Seconds,
    /// dt.
    pub dt: Seconds,
    /// Positions.
    pub x: Vec<Vec<Metres>>,
    /// Speeds.
    pub v: Vec<Vec<MetresPerSecond>>,
}

/// Resamples a span to `opts.dt` (the rule of the module documentation).
pub fn resample(span: &Span, opts: &PrepareOptions) -> Result<Resampled, PrepareError> {
    let name = format!("{}/{}", span.source, span.platoon_id);
    let n = span.t.len();
    if n < 2 {
        return Err(PrepareError::TooShort {
            span: name,
            samples: n,
        });
    }
    let t0 = span.t[0].get();
    let native = (span.t[n - 1].get() - t0) / (n - 1) as f64;
    for w in span.t.windows(2) {
        let gap = (w[1] - w[0]).get();
        if gap <= 0.0 || gap.is_nan() || (gap - native).abs() > UNEVEN_TOLERANCE * native {
            return Err(PrepareError::Uneven {
                span: name,
                gap,
                at: w[0].get(),
                native,
            });
        }
    }
    let dt = opts.dt.get();
    let ratio = dt / native;
    let step = ratio.round() as usize;
    let whole = step >= 1 && (ratio - step as f64).abs() <= 1e-3;
    let half = opts
        .smoothing
        .map_or(0, |w| ((w.get() / native) / 2.0).floor() as usize);
    // Interpolation: for each resampled time, the recorded sample at or before it and the weight
    // of the next one.
    let at: Vec<(usize, f64)> = if whole {
        Vec::new()
    } else {
        let t_end = span.t[n - 1].get() + 1e-9;
        let mut out = Vec::new();
        let mut j = 0;
        let mut k = 0usize;
        loop {
            let t = t0 + k as f64 * dt;
            if t > t_end {
                break;
            }
            while j + 1 < n - 1 && span.t[j + 1].get() <= t {
                j += 1;
            }
            let (a, b) = (span.t[j].get(), span.t[j + 1].get());
            out.push((j, ((t - a) / (b - a)).clamp(0.0, 1.0)));
            k += 1;
        }
        out
    };
    let mut x = Vec::with_capacity(span.vehicles.len());
    let mut v = Vec::with_capacity(span.vehicles.len());
    for veh in &span.vehicles {
        let pos: Vec<Metres> = if half > 0 {
            moving_average(&veh.x, half)
        } else {
            veh.x.clone()
        };
        let xs: Vec<Metres> = if whole {
            pos.iter().copied().step_by(step).collect()
        } else {
            at.iter()
                .map(|&(j, f)| pos[j] + (pos[j + 1] - pos[j]) * f)
                .collect()
        };
        let mut vs = Vec::with_capacity(xs.len());
        vs.push(veh.v.first().copied().unwrap_or_default());
        vs.extend(xs.windows(2).map(|w| (w[1] - w[0]) / opts.dt));
        x.push(xs);
        v.push(vs);
    }
    Ok(Resampled {
        t0: span.t[0],
        dt: opts.dt,
        x,
        v,
    })
}

/// Centred moving average over `2·half + 1` samples, the window shrunk symmetrically at the ends
/// so that the first and last samples stay as recorded.
fn moving_average(x: &[Metres], half: usize) -> Vec<Metres> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let h = half.min(i).min(n - 1 - i);
            let sum: f64 = x[i - h..=i + h].iter().map(|m| m.get()).sum();
            Metres(sum / (2 * h + 1) as f64)
        })
        .collect()
}

/// Cuts windows of `opts.window_samples` from a resampled span, starting at sample 1 and then
/// every `stride` samples.
pub fn windows(
    span: &Span,
    r: &Resampled,
    opts: &PrepareOptions,
    stride: usize,
) -> Vec<PlatoonWindow> {
    let n = r.x.first().map_or(0, Vec::len);
    let len = opts.window_samples;
    let mut out = Vec::new();
    let mut start = 1;
    while start + len <= n {
        let x: Vec<Vec<Metres>> = r.x.iter().map(|s| s[start..start + len].to_vec()).collect();
        let v: Vec<Vec<MetresPerSecond>> =
            r.v.iter().map(|s| s[start..start + len].to_vec()).collect();
        let flags = flags(&x, &v, r.dt);
        out.push(PlatoonWindow {
            id: WindowId {
                source: span.source.clone(),
                span: span.platoon_id,
                start,
            },
            vehicle_ids: span.vehicle_ids(),
            lengths: span.vehicles.iter().map(|v| v.length).collect(),
            lane: span.lane,
            t0: r.t0 + r.dt * start as f64,
            dt: r.dt,
            x,
            v,
            flags,
        });
        start += stride.max(1);
    }
    out
}

/// The artefact flags of a window (see the module doc).
pub fn flags(x: &[Vec<Metres>], v: &[Vec<MetresPerSecond>], dt: Seconds) -> Vec<String> {
    let mut f = Vec::new();
    let close = x.windows(2).any(|p| {
        p[0].iter()
            .zip(&p[1])
            .any(|(l, fo)| *l - *fo < MIN_PLAUSIBLE_SPACING)
    });
    if close {
        f.push(format!("spacing<{}m", MIN_PLAUSIBLE_SPACING.get()));
    }
    let jump = v.iter().any(|s| {
        s.windows(2)
            .any(|w| ((w[1] - w[0]) / dt).get().abs() > MAX_PLAUSIBLE_ACCEL)
    });
    if jump {
        f.push(format!("|a|>{MAX_PLAUSIBLE_ACCEL}"));
    }
    if v.iter().any(|s| s.iter().any(|v| v.get() < 0.0)) {
        f.push("v<0".to_string());
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::span::SpanVehicle;
    use platoon_core::{CarFollowingModel, MetresPerSecondSquared, VehicleState, euler_step};

    fn span(xs: Vec<Vec<f64>>, native: f64) -> Span {
        let n = xs[0].len();
        Span {
            source: "test".into(),
            platoon_id: 7,
            lane: Some(2),
            t: (0..n).map(|k| Seconds(100.0 + k as f64 * native)).collect(),
            vehicles: xs
                .into_iter()
                .enumerate()
                .map(|(i, x)| SpanVehicle {
                    id: (i + 10).to_string(),
                    length: None,
                    driver: "human".into(),
                    v: vec![MetresPerSecond(9.0); x.len()],
                    a: vec![MetresPerSecondSquared(0.0); x.len()],
                    x: x.into_iter().map(Metres).collect(),
                    v_src: "given".into(),
                    a_src: "given".into(),
                })
                .collect(),
        }
    }

    /// 10 Hz positions x = t² (t in s from the span start): at dt = 0.5 s the samples are
    /// x = 0, 0.25, 1, 2.25, … and the backward differences (0.25−0)/0.5 = 0.5, (1−0.25)/0.5 = 1.5, …
    #[test]
    fn decimates_and_differences_backwards() {
        let xs: Vec<f64> = (0..=20).map(|k| (k as f64 * 0.1).powi(2)).collect();
        let r = resample(&span(vec![xs], 0.1), &PrepareOptions::default()).unwrap();
        let x: Vec<f64> = r.x[0].iter().map(|m| m.get()).collect();
        let want = [0.0, 0.25, 1.0, 2.25, 4.0];
        assert_eq!(x.len(), want.len());
        for (a, b) in x.iter().zip(want) {
            assert!((a - b).abs() < 1e-12);
        }
        let v: Vec<f64> = r.v[0].iter().map(|s| s.get()).collect();
        assert_eq!(v[0], 9.0, "sample 0 keeps the recorded speed");
        for (a, b) in v[1..].iter().zip([0.5, 1.5, 2.5, 3.5]) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    /// The property the whole pipeline relies on: Euler with the accelerations implied by the
    /// resampled speeds reproduces every resampled position of a real-looking noisy trajectory.
    #[test]
    fn euler_reproduces_positions() {
        let xs: Vec<f64> = (0..=300)
            .map(|k| 3.0 * k as f64 * 0.1 + 0.3 * (k as f64 * 0.37).sin())
            .collect();
        let r = resample(&span(vec![xs], 0.1), &PrepareOptions::default()).unwrap();
        let (x, v) = (&r.x[0], &r.v[0]);
        let mut s = VehicleState { x: x[1], v: v[1] };
        for k in 1..x.len() - 1 {
            let a: MetresPerSecondSquared = (v[k + 1] - v[k]) / r.dt;
            s = euler_step(s, a, r.dt);
            assert!((s.x - x[k + 1]).abs().get() < 1e-9, "step {k}");
        }
        let _ = platoon_core::Idm::paper().name(); // the interface is object-safe and in scope
    }

    #[test]
    fn windows_start_at_one_and_flag_artefacts() {
        // 25 s at 10 Hz; leader 3 m ahead (a spacing artefact).
        let lead: Vec<f64> = (0..=250).map(|k| 3.0 + k as f64 * 0.1 * 10.0).collect();
        let foll: Vec<f64> = (0..=250).map(|k| k as f64 * 0.1 * 10.0).collect();
        let s = span(vec![lead, foll], 0.1);
        let o = PrepareOptions::default();
        let r = resample(&s, &o).unwrap();
        assert_eq!(r.x[0].len(), 51);
        let w = windows(&s, &r, &o, o.stride_samples(Seconds(2.0)));
        // starts 1, 5, 9 (9 + 41 = 50 ≤ 51); 13 + 41 = 54 > 51
        assert_eq!(
            w.iter().map(|w| w.id.start).collect::<Vec<_>>(),
            vec![1, 5, 9]
        );
        assert_eq!(w[0].t0, Seconds(100.5));
        assert_eq!(w[0].samples(), 41);
        assert_eq!(w[0].flags, vec!["spacing<4m".to_string()]);
        assert!((w[0].v[1][0].get() - 10.0).abs() < 1e-9);
    }

    /// dt not a whole number of native samples (0.3 s data to 0.5 s): positions interpolated
    /// linearly in time; a vehicle at constant speed keeps it exactly.
    #[test]
    fn interpolates_where_dt_is_not_a_whole_number_of_samples() {
        let xs: Vec<f64> = (0..30).map(|k| 3.0 * k as f64 * 0.3).collect();
        let r = resample(&span(vec![xs], 0.3), &PrepareOptions::default()).unwrap();
        // 0 .. 8.7 s recorded: samples at 0, 0.5, … 8.5 s.
        assert_eq!(r.x[0].len(), 18);
        for (k, x) in r.x[0].iter().enumerate() {
            assert!(
                (x.get() - 3.0 * 0.5 * k as f64).abs() < 1e-9,
                "sample {k}: {x}"
            );
        }
        assert!(r.v[0][1..].iter().all(|v| (v.get() - 3.0).abs() < 1e-9));
    }

    /// Timestamps rounded to milliseconds at 30 Hz are even; a missing sample is not, and the
    /// error names the time.
    #[test]
    fn rounded_timestamps_are_even_and_a_hole_is_not() {
        let n = 301;
        let mut sp = span(
            vec![(0..n).map(|k| k as f64 / 30.0 * 10.0).collect()],
            1.0 / 30.0,
        );
        for t in &mut sp.t {
            *t = Seconds((t.get() * 1000.0).round() / 1000.0);
        }
        let r = resample(&sp, &PrepareOptions::default()).unwrap();
        assert_eq!(r.x[0].len(), 21, "every 15th of 301 samples");
        assert!(r.v[0][1..].iter().all(|v| (v.get() - 10.0).abs() < 0.01));
        sp.t.remove(150);
        sp.vehicles[0].x.remove(150);
        sp.vehicles[0].v.remove(150);
        let err = resample(&sp, &PrepareOptions::default()).unwrap_err();
        assert!(matches!(err, PrepareError::Uneven { .. }), "{err}");
        assert!(err.to_string().contains("t = 104.967 s"), "{err}");
    }

    #[test]
    fn smoothing_keeps_ends_and_averages_inside() {
        let x = [0.0, 3.0, 0.0, 3.0, 0.0].map(Metres);
        let m = moving_average(&x, 1);
        assert_eq!(
            m,
            vec![
                Metres(0.0),
                Metres(1.0),
                Metres(2.0),
                Metres(1.0),
                Metres(0.0)
            ]
        );
    }
}
