//! Drop-in driving: what a car-following model needs around it to be used in a simulator the way
//! SUMO's own models are.
//!
//! A learned model is fitted to some traffic (the shipped Int-LSTM: congested I-80, 95 % of speeds
//! below 12.5 m/s). Asked to drive on a free road at 30 m/s, behind a truck, or at a red light, it
//! answers from outside everything it has seen. SUMO's models all guarantee a *safe speed* and
//! respect the vehicle type and the road; [`decide`] gives any model the same frame:
//!
//! 1. **Operating domain.** A model records the region of inputs its training data covers
//!    ([`OperatingDomain`]: per-input quantiles, and the spacing's quantiles at each speed,
//!    [`SpacingBand`], since recorded drivers keep longer spacings the faster they drive). Inside
//!    it the model drives; outside it a documented fallback drives; in a margin around it the two
//!    are blended linearly ([`OperatingDomain::weight`]), so no acceleration jumps at the edge.
//!    The learned model's own inputs are clamped to the domain plus its margin
//!    ([`OperatingDomain::clamp`]), so its carried state never sees values it was not trained on.
//! 2. **Fallback: IDM with the vehicle's own parameters** ([`fallback_accel`]): a = accel, b =
//!    decel, v0 = the allowed speed, s0 = minGap, T = tau, δ = 4 — the parametrisation of SUMO's
//!    IDM. Without a leader (or a stop point) only its free-road term acts,
//!    a·(1 − (v/v0)⁴): the free-road law. A leader far beyond the domain's spacing range is
//!    outside the domain (weight 0), so a leader appearing or disappearing there changes IDM's
//!    interaction term only, which is already close to zero at that distance.
//! 3. **Limits of the vehicle and the road** ([`VehicleLimits`]): a ≤ accel; a ≥ −decel (what
//!    the driver does by choice); the next speed ≤ the allowed speed (vType maxSpeed, lane speed
//!    limit × speedFactor), reached at no more than decel.
//! 4. **Safe speed** ([`safe_speed`]): the next speed is capped so that the vehicle can still stop
//!    behind its obstacle — the leader, or a standing stop point (a red light's stop line, the
//!    end of a lane it may not leave) — keeping `min_gap`, braking at the mean of decel and
//!    emergency decel ([`reserve_decel`]: half the emergency capacity kept in reserve) behind a
//!    leader assumed to brake as hard ([`planned_obstacle`], which says why not softer); Krauss'
//!    and Gipps' condition, written for Euler steps of dt — and so that no step ends with the
//!    gap below `min_gap` on the way either ([`next_step_speed`]). The cap binds only where the
//!    command breaks the condition, and then brakes as hard as it needs, up to the emergency
//!    deceleration (what SUMO does). Measured on recorded drivers (`platoon safety-audit`, SUMO's
//!    default car): the whole frame changes 6.8 % of their steps at dt 0.5 s (with the earlier
//!    cap, which slowed at decel towards the speed from which the vehicle could stop at its
//!    comfortable decel: 8.4 %); this cap alone 5.3 % at dt 0.5 s and 0.45 % at dt 0.1 s — the
//!    difference is the one step the vehicle cannot react within.
//! 5. **Yellow commitment** ([`Situation::pass_by`]): a vehicle that could not stop for a yellow
//!    light at its decel is committed to cross (SUMO's rule); it then accelerates at least
//!    enough to cross the line before red ([`clearing_accel`]), within accel, below the allowed
//!    speed and the safe speed behind a leader.
//!
//! Units are SI; gaps are bumper to bumper. Everything here is plain arithmetic on one vehicle:
//! the server runs it per vehicle after the batched model step, and offline generation can run it
//! too.

use crate::model::FollowerInput;
use crate::platoon::PlatoonWindow;
use crate::units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
use serde::{Deserialize, Serialize};

/// Length assumed for a leader whose length is unknown, and the reference length a stop point is
/// presented with: 4.7 m, the mean length of the EMD-reconstructed I-80 vehicles.
pub const DEFAULT_LEADER_LENGTH: Metres = Metres(4.7);

/// Spacing given to a learned model for a vehicle with no leader, with the leader speed set to
/// the vehicle's own speed: a leader far ahead at the same speed. 120 m is beyond every spacing
/// of the I-80 training windows, so the model sees "no interaction".
pub const FREE_ROAD_SPACING: Metres = Metres(120.0);

/// Two step lengths are the same when they differ by no more than this (s): dt travels as text
/// and as `f64` sums of steps, and 1e-9 s is far below any simulator's resolution.
pub const DT_TOLERANCE_S: f64 = 1e-9;

/// Whether two step lengths are the same (within [`DT_TOLERANCE_S`]).
pub fn same_dt(a: Seconds, b: Seconds) -> bool {
    (a.get() - b.get()).abs() <= DT_TOLERANCE_S
}

/// The range of one input that the training data covers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputRange {
    /// Lower quantile of the training inputs.
    pub low: f64,
    /// Upper quantile of the training inputs.
    pub high: f64,
    /// Width of the blend band on each side: the model's weight falls linearly from 1 at the
    /// range's edge to 0 at `margin` beyond it.
    pub margin: f64,
}

impl InputRange {
    /// The range both cover, with the narrower blend band (empty overlaps collapse to a point at
    /// the larger low end, so the model's weight falls off at once there).
    pub fn intersection(&self, other: &InputRange) -> InputRange {
        let low = self.low.max(other.low);
        InputRange {
            low,
            high: self.high.min(other.high).max(low),
            margin: self.margin.min(other.margin),
        }
    }

    /// 1 inside `[low, high]`, 0 at `margin` or further outside, linear in between.
    pub fn weight(&self, x: f64) -> f64 {
        let outside = if x < self.low {
            self.low - x
        } else if x > self.high {
            x - self.high
        } else {
            return 1.0;
        };
        if self.margin <= 0.0 {
            return 0.0;
        }
        (1.0 - outside / self.margin).clamp(0.0, 1.0)
    }

    /// `x` clamped to `[low − margin, high + margin]`.
    pub fn clamp(&self, x: f64) -> f64 {
        x.clamp(self.low - self.margin, self.high + self.margin)
    }
}

/// The region of inputs a model's training data covers: for each of speed v, Δv and spacing,
/// the range between two quantiles of the training inputs (all followers, all steps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OperatingDomain {
    /// The lower quantile level (e.g. 0.01; the upper one is `1 − quantile`).
    pub quantile: f64,
    /// Own speed v (m/s).
    pub speed_mps: InputRange,
    /// Δv = leader speed − own speed (m/s).
    pub delta_v_mps: InputRange,
    /// Front-to-front spacing (m), over all speeds: what the model's inputs are clamped to.
    pub spacing_m: InputRange,
    /// How many input samples the ranges were measured on.
    pub samples: u64,
    /// The spacing range at each speed ([`SpacingBand`], ascending, [`SPEED_BAND_MPS`] apart):
    /// where it is recorded, the model's spacing weight is that of the range at the vehicle's
    /// speed ([`OperatingDomain::spacing_at`]), not of `spacing_m`. Speed and spacing are far from
    /// independent in recorded driving (the drop-in split's 99 % spacing is 44 m at 9 m/s and
    /// 96 m at 25 m/s, its 1 % spacing 8.7 m and 18.5 m), so the box of the three marginal
    /// ranges holds states no driver was recorded in: 80 m behind a leader at 10 m/s, say, where
    /// the model was never shown a driver closing such a gap. Empty in cards measured before the
    /// bands were.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spacing_by_speed: Vec<SpacingBand>,
}

/// The spacing range the training data covers around the speed `speed_mps`: the `quantile` and
/// `1 − quantile` levels of the spacings recorded at speeds in `[speed_low_mps,
/// speed_high_mps)`, with a blend margin of a quarter of its width (at least 5 m), as
/// [`OperatingDomain::spacing_m`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpacingBand {
    /// The speed the range holds at (m/s): between two bands' speeds it is interpolated.
    pub speed_mps: f64,
    /// The lowest speed of the inputs it was measured on (m/s).
    pub speed_low_mps: f64,
    /// Their upper speed (m/s), exclusive.
    pub speed_high_mps: f64,
    /// The spacing range (m) recorded at those speeds.
    pub spacing_m: InputRange,
    /// How many inputs it was measured on (at least [`MIN_BAND_SAMPLES`]).
    pub samples: u64,
}

/// The spacing bands' speeds lie [`SPEED_BAND_MPS`] apart (1, 3, 5, … m/s).
pub const SPEED_BAND_MPS: f64 = 2.0;

/// Each band's range is measured on the inputs within half this of its speed (m/s): ±3 m/s, the
/// band and its two neighbours. A model's answer is smooth in its speed input, so what it learned
/// at 11 and 15 m/s informs 13 m/s; and bands measured on their own 2 m/s alone follow the
/// sources' mix instead of the drivers (the drop-in split's 99 % spacing is 52 m at 10–12 m/s,
/// 34 m at 12–14 m/s where congested I-80 dominates, 59 m at 14–16 m/s).
pub const BAND_WINDOW_MPS: f64 = 6.0;

/// The fewest inputs a band needs to have a spacing range of its own; sparser bands are left
/// out, and the range at their speeds is that of the nearest recorded band (their speeds are
/// mostly beyond the speed range, where the speed weight falls anyway).
pub const MIN_BAND_SAMPLES: usize = 1000;

/// The highest speed counted as standing still when a domain is measured (m/s): the data
/// records standstill when its lowest speed is at most this ([`OperatingDomain::measure`]).
pub const STANDING_SPEED: f64 = 0.1;

/// The quantile level [`OperatingDomain::measure`] uses by default: 1 % and 99 %.
pub const DOMAIN_QUANTILE: f64 = 0.01;

/// Every input a follower of `window` was shown in the record: followers 1.. (vehicle `i`
/// behind `i − 1`), every sample.
pub fn window_inputs(window: &PlatoonWindow) -> impl Iterator<Item = FollowerInput> + '_ {
    (1..window.vehicles()).flat_map(move |i| {
        let length = window.lengths[i - 1].unwrap_or(DEFAULT_LEADER_LENGTH);
        (0..window.samples()).map(move |k| FollowerInput {
            speed: window.v[i][k],
            leader_speed: window.v[i - 1][k],
            spacing: window.x[i - 1][k] - window.x[i][k],
            leader_length: length,
        })
    })
}

impl OperatingDomain {
    /// Where both domains hold (an ensemble trusts its members only where all of them were
    /// trained): each input's [`InputRange::intersection`], the stricter quantile, the fewer
    /// samples.
    pub fn intersection(&self, other: &OperatingDomain) -> OperatingDomain {
        OperatingDomain {
            quantile: self.quantile.max(other.quantile),
            speed_mps: self.speed_mps.intersection(&other.speed_mps),
            delta_v_mps: self.delta_v_mps.intersection(&other.delta_v_mps),
            spacing_m: self.spacing_m.intersection(&other.spacing_m),
            samples: self.samples.min(other.samples),
            // The bands both record (the same speeds), intersected; bands of one only are left
            // out, and where neither has any left the marginal spacing range holds.
            spacing_by_speed: self
                .spacing_by_speed
                .iter()
                .filter_map(|a| {
                    other
                        .spacing_by_speed
                        .iter()
                        .find(|b| (a.speed_mps - b.speed_mps).abs() < 1e-9)
                        .map(|b| SpacingBand {
                            spacing_m: a.spacing_m.intersection(&b.spacing_m),
                            speed_low_mps: a.speed_low_mps.max(b.speed_low_mps),
                            speed_high_mps: a.speed_high_mps.min(b.speed_high_mps),
                            samples: a.samples.min(b.samples),
                            ..*a
                        })
                })
                .collect(),
        }
    }

    /// Measures the domain of `inputs` (every input a model was trained on): the `quantile` and
    /// `1 − quantile` levels of each input, each with a blend margin of a quarter of its width
    /// (at least 1 m/s for v, 0.5 m/s for Δv and 5 m for spacing). `None` without inputs.
    ///
    /// One exception, at standstill: where the data records vehicles standing (its lowest speed
    /// at most [`STANDING_SPEED`]) and the lower speed quantile lies within one margin of zero,
    /// the speed range starts at 0. The lowest `quantile` of the speeds then lies between
    /// standstill and the quantile — recorded driving, not extrapolation — and a queue standing
    /// at a red light is a state the model was trained on (the `drop-in` split's 1 % quantile is
    /// 0.48 m/s, with some 9,700 of its samples below it, so its queues were all blended).
    ///
    /// The spacing is also measured per speed band ([`SpacingBand`]: one every [`SPEED_BAND_MPS`]
    /// from standstill, each on the inputs within [`BAND_WINDOW_MPS`]/2 of its speed, those with
    /// at least [`MIN_BAND_SAMPLES`] inputs), with the same quantiles and margins.
    pub fn measure(inputs: impl IntoIterator<Item = FollowerInput>, quantile: f64) -> Option<Self> {
        let (mut v, mut dv, mut s) = (Vec::new(), Vec::new(), Vec::new());
        // Spacings by speed bin (SPEED_BAND_MPS wide from standstill), only the bins with inputs.
        let mut bins: std::collections::BTreeMap<u64, Vec<f64>> = Default::default();
        for i in inputs {
            if i.speed.is_finite() && i.leader_speed.is_finite() && i.spacing.is_finite() {
                v.push(i.speed.get());
                dv.push(i.delta_v().get());
                s.push(i.spacing.get());
                let k = (i.speed.get().max(0.0) / SPEED_BAND_MPS) as u64;
                bins.entry(k).or_default().push(i.spacing.get());
            }
        }
        if v.is_empty() {
            return None;
        }
        let range = |x: &mut Vec<f64>, floor: f64| {
            x.sort_by(f64::total_cmp);
            let q = |p: f64| x[((x.len() - 1) as f64 * p).round() as usize];
            let (low, high) = (q(quantile), q(1.0 - quantile));
            InputRange {
                low,
                high,
                margin: (0.25 * (high - low)).max(floor),
            }
        };
        // Band k holds at (k + ½)·SPEED_BAND_MPS, measured on the bins within BAND_WINDOW_MPS/2
        // of it: every k up to the highest bin whose window holds a bin with inputs.
        let reach = ((BAND_WINDOW_MPS / SPEED_BAND_MPS - 1.0) / 2.0).round() as u64;
        let last = bins.keys().next_back().copied().unwrap_or(0);
        let candidates: std::collections::BTreeSet<u64> = bins
            .keys()
            .flat_map(|&b| b.saturating_sub(reach)..=(b + reach).min(last))
            .collect();
        let spacing_by_speed = candidates
            .into_iter()
            .filter_map(|k| {
                let (lo, hi) = (k.saturating_sub(reach), (k + reach).min(last));
                let mut w: Vec<f64> = bins.range(lo..=hi).flat_map(|(_, b)| b).copied().collect();
                (w.len() >= MIN_BAND_SAMPLES).then(|| SpacingBand {
                    speed_mps: (k as f64 + 0.5) * SPEED_BAND_MPS,
                    speed_low_mps: lo as f64 * SPEED_BAND_MPS,
                    speed_high_mps: (hi + 1) as f64 * SPEED_BAND_MPS,
                    samples: w.len() as u64,
                    spacing_m: range(&mut w, 5.0),
                })
            })
            .collect();
        let samples = v.len() as u64;
        let mut speed = range(&mut v, 1.0);
        if v[0] <= STANDING_SPEED && speed.low < speed.margin {
            speed.low = 0.0;
        }
        Some(Self {
            quantile,
            speed_mps: speed,
            delta_v_mps: range(&mut dv, 0.5),
            spacing_m: range(&mut s, 5.0),
            samples,
            spacing_by_speed,
        })
    }

    /// The spacing range that holds at speed `v` (m/s): [`OperatingDomain::spacing_m`] where no
    /// bands are recorded; else the bands' ranges interpolated linearly (low, high and margin)
    /// between the centres of the two bands around `v`, and the nearest band's beyond the first
    /// or the last centre — continuous in `v`.
    pub fn spacing_at(&self, v: f64) -> InputRange {
        let b = &self.spacing_by_speed;
        let (Some(first), Some(last)) = (b.first(), b.last()) else {
            return self.spacing_m;
        };
        if v <= first.speed_mps {
            return first.spacing_m;
        }
        if v >= last.speed_mps {
            return last.spacing_m;
        }
        let k = b.partition_point(|x| x.speed_mps <= v);
        let (a, c) = (&b[k - 1], &b[k]);
        let t = (v - a.speed_mps) / (c.speed_mps - a.speed_mps);
        let lerp = |x: f64, y: f64| x + t * (y - x);
        InputRange {
            low: lerp(a.spacing_m.low, c.spacing_m.low),
            high: lerp(a.spacing_m.high, c.spacing_m.high),
            margin: lerp(a.spacing_m.margin, c.spacing_m.margin),
        }
    }

    /// The model's interaction range (m): the spacing beyond which the domain gives the model no
    /// weight at any speed (the largest upper end plus margin of the spacing range and of every
    /// speed band's). A leader further ahead leaves the vehicle on a free road, as far as the
    /// model is concerned (what the share accounting counts as free road).
    pub fn interaction_range_m(&self) -> f64 {
        self.spacing_by_speed
            .iter()
            .map(|b| b.spacing_m.high + b.spacing_m.margin)
            .fold(self.spacing_m.high + self.spacing_m.margin, f64::max)
    }

    /// The model's interaction range at speed `v` (m/s): the spacing beyond which the domain
    /// gives the model no weight at that speed, whatever Δv (the upper end plus margin of
    /// [`OperatingDomain::spacing_at`]). A leader further ahead leaves the vehicle on a free
    /// road as far as the model is concerned: no driver of its data at that speed was recorded
    /// so far behind a leader (the drop-in model's: at 5 m/s beyond about 40 m, an 8 s headway).
    /// The share accounting counts such a step as free road; at most
    /// [`OperatingDomain::interaction_range_m`].
    pub fn interaction_range_at_m(&self, v: f64) -> f64 {
        let r = self.spacing_at(v);
        r.high + r.margin
    }

    /// The model's weight for `input`: the product of the three per-input weights, the spacing's
    /// that of the range at the vehicle's speed ([`OperatingDomain::spacing_at`]); 1 well inside,
    /// 0 outside the margins, continuous everywhere.
    pub fn weight(&self, input: &FollowerInput) -> f64 {
        let v = input.speed.get();
        self.speed_mps.weight(v)
            * self.delta_v_mps.weight(input.delta_v().get())
            * self.spacing_at(v).weight(input.spacing.get())
    }

    /// `input` with v, Δv and spacing clamped to the domain plus its margins (the leader's speed
    /// follows the clamped Δv).
    pub fn clamp(&self, input: &FollowerInput) -> FollowerInput {
        let v = self.speed_mps.clamp(input.speed.get());
        let dv = self.delta_v_mps.clamp(input.delta_v().get());
        FollowerInput {
            speed: MetresPerSecond(v),
            leader_speed: MetresPerSecond((v + dv).max(0.0)),
            spacing: Metres(self.spacing_m.clamp(input.spacing.get())),
            leader_length: input.leader_length,
        }
    }
}

/// What the vehicle type and the road allow one vehicle (SUMO: `getAllowedSpeed`, the vType's
/// accel, decel, emergencyDecel, minGap and tau).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleLimits {
    /// The speed the vehicle may drive: min(vType maxSpeed, lane speed limit × speedFactor).
    pub allowed_speed: MetresPerSecond,
    /// The largest acceleration (vType accel).
    pub accel: MetresPerSecondSquared,
    /// The comfortable deceleration, positive (vType decel).
    pub decel: MetresPerSecondSquared,
    /// The largest deceleration in an emergency, positive (vType emergencyDecel).
    pub emergency_decel: MetresPerSecondSquared,
    /// The bumper gap kept to a standing obstacle (vType minGap).
    pub min_gap: Metres,
    /// The desired time headway of the fallback IDM (vType tau).
    pub time_headway: Seconds,
}

impl VehicleLimits {
    /// The paper's IDM car (Table III) on a 30 m/s road, emergency decel 9 m/s² (SUMO's default
    /// for passenger cars): the defaults for every field a client does not send.
    pub const PAPER_CAR: VehicleLimits = VehicleLimits {
        allowed_speed: MetresPerSecond(30.0),
        accel: MetresPerSecondSquared(1.4),
        decel: MetresPerSecondSquared(2.0),
        emergency_decel: MetresPerSecondSquared(9.0),
        min_gap: Metres(2.0),
        time_headway: Seconds(1.5),
    };
}

impl Default for VehicleLimits {
    fn default() -> Self {
        Self::PAPER_CAR
    }
}

/// One vehicle's situation at a decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Situation {
    /// Own speed and the leader as seen (for a vehicle without a leader: any leader fields,
    /// ignored).
    pub input: FollowerInput,
    /// Whether there is a leader.
    pub has_leader: bool,
    /// The leader's comfortable deceleration (its vType decel), assumed when it brakes.
    pub leader_decel: MetresPerSecondSquared,
    /// Distance from the front bumper to a point the vehicle must stop before (a red or yellow
    /// light's stop line, the end of a lane it may not continue on); `None` if there is none.
    pub stop_distance: Option<Metres>,
    /// A stop line the vehicle is committed to cross before a deadline: a yellow light it could
    /// not stop for at its decel (SUMO's rule), which turns red after `time`. `None` if none.
    pub pass_by: Option<PassPoint>,
    /// What the vehicle type and the road allow.
    pub limits: VehicleLimits,
}

/// A line to cross in time ([`Situation::pass_by`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassPoint {
    /// Distance from the front bumper to the line (m, ≥ 0).
    pub distance: Metres,
    /// Time left before the light turns red (s, > 0): the line must be behind the vehicle at the
    /// end of the last simulation step that ends by then.
    pub time: Seconds,
}

/// The least acceleration, held from now, that puts the front bumper across a line `distance`
/// ahead within the `steps` Euler steps of `dt` left (v' = v + a·dt, x' = x + v'·dt, so k steps
/// cover k·v·dt + a·dt²·k(k+1)/2); ≤ 0 when the current speed already makes it; +inf when no
/// step is left.
pub fn clearing_accel(distance: f64, v: f64, steps: u32, dt: f64) -> f64 {
    if steps == 0 {
        return f64::INFINITY;
    }
    let k = f64::from(steps);
    // A centimetre beyond the line, so that "at the line" is not taken for "across it".
    (distance + 0.01 - k * v * dt) / (dt * dt * k * (k + 1.0) / 2.0)
}

/// The nearest thing ahead to stop behind: bumper gap, its speed, the deceleration it brakes with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Bumper-to-bumper gap (m).
    pub gap: f64,
    /// Its speed (m/s).
    pub speed: f64,
    /// Its braking deceleration (m/s², positive).
    pub decel: f64,
}

impl Situation {
    /// The nearest obstacle: the leader, or the stop point where it is nearer.
    pub fn obstacle(&self) -> Option<Obstacle> {
        self.nearest().map(|(o, _)| o)
    }

    /// Whether the obstacle the model is shown ([`Situation::model_input`]) is the stop point
    /// (nearer than the leader, or without one).
    pub fn stop_is_nearest(&self) -> bool {
        matches!(self.nearest(), Some((_, true)))
    }

    /// The nearest obstacle and whether it is the stop point.
    fn nearest(&self) -> Option<(Obstacle, bool)> {
        let leader = self.has_leader.then(|| Obstacle {
            gap: self.input.gap().get(),
            speed: self.input.leader_speed.get(),
            decel: self.leader_decel.get(),
        });
        let stop = self.stop_distance.map(|d| Obstacle {
            gap: d.get(),
            speed: 0.0,
            decel: 0.0,
        });
        match (leader, stop) {
            (Some(l), Some(s)) if s.gap < l.gap => Some((s, true)),
            (Some(l), _) => Some((l, false)),
            (None, Some(s)) => Some((s, true)),
            (None, None) => None,
        }
    }

    /// What a car-following model is shown: the leader at its true bumper gap as a car of
    /// [`DEFAULT_LEADER_LENGTH`] (any leader length, trucks included, looks like the cars of the
    /// training data at the same gap), or, where a stop point is nearer, a standing leader of
    /// that length at the stop point; without either, the free road of [`FREE_ROAD_SPACING`]
    /// at the vehicle's own speed. The flag says whether there is an obstacle.
    pub fn model_input(&self) -> (FollowerInput, bool) {
        let speed = self.input.speed;
        match self.nearest() {
            Some((o, true)) => (
                FollowerInput {
                    speed,
                    leader_speed: MetresPerSecond(0.0),
                    spacing: Metres(o.gap) + DEFAULT_LEADER_LENGTH,
                    leader_length: DEFAULT_LEADER_LENGTH,
                },
                true,
            ),
            // The leader at its true bumper gap, as a car of the reference length: a model
            // fitted on cars reads front-to-front spacing, and behind a 12 m truck that spacing
            // would be 7 m longer at the same gap (and the model would close in by as much).
            Some(_) => (
                FollowerInput {
                    speed,
                    leader_speed: self.input.leader_speed,
                    spacing: self.input.gap() + DEFAULT_LEADER_LENGTH,
                    leader_length: DEFAULT_LEADER_LENGTH,
                },
                true,
            ),
            None => (
                FollowerInput {
                    speed,
                    leader_speed: speed,
                    spacing: FREE_ROAD_SPACING,
                    leader_length: DEFAULT_LEADER_LENGTH,
                },
                false,
            ),
        }
    }
}

/// The largest speed v' for the next step after which the vehicle can still stop behind the
/// obstacle: the obstacle brakes at its `decel` from now (a standing one has speed 0), the vehicle
/// moves one step at v' and then brakes at `own_decel`, and the bumper gap stays ≥ `min_gap`.
///
/// With Euler steps of dt, braking from v at b covers v²/(2b) − v·dt/2 exactly for v a multiple
/// of b·dt, and up to b·dt²/8 more otherwise (the last, partial step); the condition
/// v'·dt/2 + v'²/(2·b) ≤ room with room = gap − min_gap + d_obstacle − b·dt²/8 gives
/// v' = (−b·dt + √(b²dt² + 8·b·room))/2, so the bumper gap never ends below `min_gap`. 0 when
/// there is no room. (Without the b·dt²/8 term a car with SUMO's default decel of 4.5 m/s²
/// stopped up to 0.14 m inside min_gap, which SUMO counts as a collision for vTypes whose
/// collisionMinGapFactor is 1, Krauss among them.)
pub fn safe_speed(obstacle: &Obstacle, own_decel: f64, min_gap: f64, dt: f64) -> f64 {
    let d_obstacle = if obstacle.decel > 0.0 && obstacle.speed > 0.0 {
        (obstacle.speed * obstacle.speed / (2.0 * obstacle.decel) - obstacle.speed * dt / 2.0)
            .max(0.0)
    } else {
        0.0
    };
    let b = own_decel;
    let room = obstacle.gap - min_gap + d_obstacle - b * dt * dt / 8.0;
    if room <= 0.0 || own_decel <= 0.0 {
        return 0.0;
    }
    (-(b * dt) + ((b * dt).powi(2) + 8.0 * b * room).sqrt()) / 2.0
}

/// The largest speed v' for the next step after which the bumper gap is still ≥ `min_gap` at
/// the end of that step, the obstacle braking at its `decel` during it: gap − v'·dt +
/// max(0, v_obstacle − decel·dt)·dt ≥ min_gap (Euler: each moves at its next speed).
///
/// [`safe_speed`] keeps `min_gap` where both have stopped; with a moving obstacle it counts the
/// obstacle's braking distance as room, so the gap may pass below `min_gap` on the way and widen
/// again. SUMO counts any step that ends below minGap as a collision for vTypes whose
/// collisionMinGapFactor is 1 (Krauss among them): a driven bus (minGap 3 m) 3.09 m behind a
/// braking car ended a step at 2.9989 m on a generated spider network. Below 0 when the gap is
/// already short of `min_gap` by more than the obstacle moves in a step.
pub fn next_step_speed(obstacle: &Obstacle, min_gap: f64, dt: f64) -> f64 {
    let obstacle_next = (obstacle.speed - obstacle.decel.max(0.0) * dt).max(0.0);
    (obstacle.gap - min_gap) / dt + obstacle_next
}

/// The fallback model: IDM with the vehicle's own parameters (see the module documentation).
/// `input` is what [`Situation::model_input`] shows; without an obstacle only the free-road term.
pub fn fallback_accel(input: &FollowerInput, has_obstacle: bool, limits: &VehicleLimits) -> f64 {
    let v = input.speed.get();
    let a = limits.accel.get();
    let v0 = limits.allowed_speed.get().max(0.1);
    let free = 1.0 - (v / v0).powi(4);
    if !has_obstacle {
        return a * free;
    }
    let b = limits.decel.get();
    let approach = v - input.leader_speed.get();
    let s_star = limits.min_gap.get()
        + (v * limits.time_headway.get() + v * approach / (2.0 * (a * b).sqrt())).max(0.0);
    let s = input.gap().get().max(crate::idm::MIN_GAP.get());
    a * (free - (s_star / s).powi(2))
}

/// SUMO's default IDM sub-step length (`stepping`, s): its IDM runs
/// `max(1, round(dt / stepping))` Euler sub-steps per simulation step.
pub const SUMO_IDM_STEPPING: Seconds = Seconds(0.25);

/// SUMO's IDM (`carFollowModel="IDM"`, δ = 4) with the vehicle's own parameters: its speed at
/// the end of the next step of `dt`, the way SUMO 1.15 computes it (`MSCFModel_IDM::_v`):
/// `max(1, ⌊dt/stepping + ½⌋)` sub-steps, each `v += a·dt/n` with
/// `a = accel·(1 − (v/v0)⁴ − (s*/s)²)`, `s* = minGap + max(0, v·tau + v·(v − v_l)/(2√(accel·decel)))`,
/// and the gap shrinking by `max(0, (v − v_l)·dt/n)`; v0 = the allowed speed (vType maxSpeed,
/// lane limit × speedFactor).
///
/// - behind a leader (`followSpeed`): s = the bumper gap, v_l = the leader's speed;
/// - on a free road (`freeSpeed`): no minGap term, a leader 10⁶ m ahead at v0;
/// - before a stop point (`stopSpeed`): a standing leader at the point (0 below 1 cm);
///
/// the smallest of those that apply, never below `v − emergencyDecel·dt` nor 0.
pub fn sumo_idm_speed(situation: &Situation, dt: Seconds, stepping: Seconds) -> f64 {
    let lim = &situation.limits;
    let dt = dt.get();
    let n = ((dt / stepping.get() + 0.5).floor() as i64).max(1);
    let (a, b) = (lim.accel.get(), lim.decel.get());
    let two_sqrt_ab = 2.0 * (a * b).sqrt();
    let v0 = lim.allowed_speed.get().max(f64::EPSILON);
    let (tau, min_gap) = (lim.time_headway.get(), lim.min_gap.get());
    let v = situation.input.speed.get();
    // MSCFModel_IDM::_v; `gap` already holds minGap where `respect_min_gap`.
    let idm = |mut gap: f64, pred: f64, respect_min_gap: bool| {
        let mut speed = v;
        for _ in 0..n {
            let s_star = (speed * tau + speed * (speed - pred) / two_sqrt_ab).max(0.0)
                + if respect_min_gap { min_gap } else { 0.0 };
            gap = gap.max(f64::EPSILON);
            let acc = a * (1.0 - (speed / v0).powi(4) - (s_star * s_star) / (gap * gap));
            speed = (speed + acc * dt / n as f64).max(0.0);
            gap -= ((speed - pred) * dt / n as f64).max(0.0);
        }
        speed.max(0.0)
    };
    let mut next = if situation.has_leader {
        idm(
            situation.input.gap().get(),
            situation.input.leader_speed.get(),
            true,
        )
    } else {
        idm(1e6, v0, false)
    };
    if let Some(d) = situation.stop_distance {
        let d = d.get();
        next = next.min(if d < 0.01 {
            0.0
        } else {
            idm(d + min_gap, 0.0, true)
        });
    }
    next.max(v - lim.emergency_decel.get() * dt).max(0.0)
}

/// What [`decide`] chose for one vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The acceleration to apply over the next dt (m/s²).
    pub accel: MetresPerSecondSquared,
    /// The model's share in it before the limits (1 = the model alone, 0 = the fallback alone).
    pub model_weight: f64,
    /// Whether the allowed speed or the safe speed changed the blended answer (not the
    /// kinematics' floor: a standing vehicle whose answer would reverse it is held at 0, as
    /// `v(t+1) = max(0, v + a·dt)` holds it, and that is no limit).
    pub limited: bool,
    /// Whether it brakes harder than the vehicle's comfortable decel (only the safe speed asks
    /// for that).
    pub emergency: bool,
}

/// Decides one vehicle's acceleration for the next `dt` from the model's answer `model_accel`
/// (computed on [`Situation::model_input`], clamped to the domain; NaN when there is none yet),
/// following the module documentation. Without a domain the model is trusted everywhere it has
/// an obstacle.
pub fn decide(
    model_accel: f64,
    situation: &Situation,
    domain: Option<&OperatingDomain>,
    dt: Seconds,
) -> Decision {
    decide_in(model_accel, situation, domain, dt, Frame::Full)
}

/// Who keeps the safety rules around a drop-in decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Frame {
    /// The server: the whole frame of the module documentation (steps 1–5).
    #[default]
    Full,
    /// The simulator (SUMO with its checks on, speed mode 27): its safe speed behind the leader,
    /// its junction, signal and stop rules, its emergency braking act on the answer. The server
    /// keeps what belongs to the model: steps 1–3 (domain and blend, fallback, the vehicle's
    /// accel, decel and allowed speed), without the safe-speed cap and the yellow commitment.
    Simulator,
}

/// [`decide`] within `frame`.
pub fn decide_in(
    model_accel: f64,
    situation: &Situation,
    domain: Option<&OperatingDomain>,
    dt: Seconds,
    frame: Frame,
) -> Decision {
    let dt = dt.get();
    let lim = &situation.limits;
    let (input, has_obstacle) = situation.model_input();
    // No obstacle, or no answer from the model yet (NaN: a vehicle between two model decisions
    // that has not had its first), and the fallback drives alone.
    let weight = match (has_obstacle && model_accel.is_finite(), domain) {
        (false, _) => 0.0,
        (true, Some(d)) => d.weight(&input),
        (true, None) => 1.0,
    };
    let model = if weight > 0.0 { model_accel } else { 0.0 };
    let fallback = if weight < 1.0 {
        fallback_accel(&input, has_obstacle, lim)
    } else {
        0.0
    };
    let v = input.speed.get();
    let decel = lim.decel.get();
    // A leader nearer than a red light does not lift the light: the stop point binds too.
    let stop_behind_leader = match (situation.has_leader, situation.stop_distance) {
        (true, Some(d)) if d.get() >= situation.input.gap().get() => Some(d),
        _ => None,
    };
    let fallback = match stop_behind_leader {
        Some(d) if weight < 1.0 => {
            let stop = Situation {
                has_leader: false,
                stop_distance: Some(d),
                ..*situation
            };
            fallback.min(fallback_accel(&stop.model_input().0, true, lim))
        }
        _ => fallback,
    };
    // What the driver chooses, within what the vehicle does by choice.
    let mut a = (weight * model + (1.0 - weight) * fallback)
        .min(lim.accel.get())
        .max(-decel);
    // Committed to cross a yellow light's line: at least the acceleration that crosses it before
    // red, where the vehicle can (within its accel; the allowed speed and the safe speed behind
    // a leader below still bind). A model that drives slower than SUMO's would otherwise be
    // caught by the red in the middle of its commitment.
    if let Some(p) = situation.pass_by.filter(|_| frame == Frame::Full) {
        let steps = (p.time.get() / dt + 1e-6).floor().max(0.0) as u32;
        let need = clearing_accel(p.distance.get(), v, steps, dt);
        if need > a && need.is_finite() {
            a = need.min(lim.accel.get());
        }
    }
    let chosen = a;
    // The road and the vehicle type: never above the allowed speed (slowing to it at ≤ decel).
    a = a.min(((lim.allowed_speed.get() - v) / dt).max(-decel));
    // The safe speed, behind the leader and before the stop point: the one limit allowed to
    // brake beyond decel.
    if frame == Frame::Simulator {
        return Decision {
            accel: MetresPerSecondSquared(a.max(-v / dt)),
            model_weight: weight,
            limited: a.max(-v / dt) != chosen.max(-v / dt),
            emergency: false,
        };
    }
    let obstacles = [
        situation.has_leader.then(|| Obstacle {
            gap: situation.input.gap().get(),
            speed: situation.input.leader_speed.get(),
            decel: situation.leader_decel.get(),
        }),
        situation.stop_distance.map(|d| Obstacle {
            gap: d.get(),
            speed: 0.0,
            decel: 0.0,
        }),
    ];
    // The stopping condition with the braking the frame plans with, b ([`reserve_decel`]), for
    // both: after this step the vehicle can stop braking at b behind the leader braking at b or
    // at its own decel, whichever is harder ([`planned_obstacle`]); and no step ends below
    // minGap ([`next_step_speed`]).
    let b = reserve_decel(lim);
    for o in obstacles.iter().flatten() {
        let o = planned_obstacle(o, b);
        let v_safe = safe_speed(&o, b, lim.min_gap.get(), dt)
            .min(next_step_speed(&o, lim.min_gap.get(), dt).max(0.0));
        a = a.min((v_safe - v) / dt);
    }
    a = a.max(-lim.emergency_decel.get()).max(-v / dt);
    Decision {
        accel: MetresPerSecondSquared(a),
        model_weight: weight,
        limited: a != chosen.max(-v / dt),
        emergency: a < -decel - 1e-9,
    }
}

/// The most severe braking the full frame plans with (Gipps's b): the mean of decel and
/// emergency decel, so that half of the emergency capacity stays in reserve.
pub fn reserve_decel(lim: &VehicleLimits) -> f64 {
    let decel = lim.decel.get();
    0.5 * (decel + lim.emergency_decel.get().max(decel))
}

/// The obstacle as the full frame plans with it: braking at `b` (the vehicle's own
/// [`reserve_decel`]) or at its own decel, whichever is harder.
///
/// Why not Gipps's b̂ < b (the leader assumed to brake at its comfortable decel, softer than
/// the follower's b), which real drivers come closer to (`platoon safety-audit`: 4.6 % of
/// recorded human steps changed against 7.0 % with this condition, SUMO's default car, dt
/// 0.5 s)? The frame must hold whatever the model asks, and in a platoon each leader is itself
/// a follower that brakes at up to b: ten followers asking for full acceleration behind a leader
/// braking at its decel collided (the fifth 0.50 m into its leader, dt 0.1 s;
/// `platoon_of_greedy_models_stays_collision_free`). With the same b for both the stopping
/// condition bounds the whole braking, not only its end, and the gap never falls below minGap.
pub fn planned_obstacle(o: &Obstacle, b: f64) -> Obstacle {
    Obstacle {
        decel: o.decel.max(b),
        ..*o
    }
}

/// Why the drop-in frame changed a command ([`audit`]), the binding limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Change {
    /// Not changed (within 1e-9 m/s²).
    None,
    /// The vehicle type's accel or comfortable decel (what the driver does by choice).
    VehicleLimits,
    /// The allowed speed (the road's limit × speed factor, the vType's maxSpeed).
    AllowedSpeed,
    /// The stopping condition ([`safe_speed`]): after this step the vehicle could no longer stop
    /// braking at [`reserve_decel`] behind the leader braking as hard ([`planned_obstacle`]),
    /// keeping minGap (Krauss's safe speed, Gipps's braking condition).
    StoppingDistance,
    /// The bumper gap at the end of the step ([`next_step_speed`]) would be below minGap.
    EndOfStepGap,
}

impl Change {
    /// Every change, in order.
    pub const ALL: [Change; 5] = [
        Change::None,
        Change::VehicleLimits,
        Change::AllowedSpeed,
        Change::StoppingDistance,
        Change::EndOfStepGap,
    ];

    /// A short name for tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Change::None => "unchanged",
            Change::VehicleLimits => "vehicle_limits",
            Change::AllowedSpeed => "allowed_speed",
            Change::StoppingDistance => "stopping_distance",
            Change::EndOfStepGap => "end_of_step_gap",
        }
    }
}

/// The server's full frame ([`decide`], no domain: the command at full weight) applied to
/// `command`, an acceleration someone chose behind a leader (a recorded driver's, to ask whether
/// the frame is stricter than real drivers), and the limit that changed it. Without a leader or
/// stop point the fallback drives and the command is not the one judged: call it with one.
pub fn audit(command: f64, situation: &Situation, dt: Seconds) -> (Decision, Change) {
    let d = decide(command, situation, None, dt);
    let got = d.accel.get();
    if (got - command).abs() <= 1e-9 {
        return (d, Change::None);
    }
    let lim = &situation.limits;
    let (dt, v) = (dt.get(), situation.input.speed.get());
    let chosen = command.min(lim.accel.get()).max(-lim.decel.get());
    let allowed = chosen.min(((lim.allowed_speed.get() - v) / dt).max(-lim.decel.get()));
    if got >= allowed - 1e-9 {
        let change = if allowed < chosen - 1e-9 {
            Change::AllowedSpeed
        } else {
            Change::VehicleLimits
        };
        return (d, change);
    }
    // An obstacle bound it: the stricter of the two conditions.
    let change = situation
        .obstacle()
        .map(|o| {
            let b = reserve_decel(lim);
            let o = planned_obstacle(&o, b);
            let stop = safe_speed(&o, b, lim.min_gap.get(), dt);
            let gap = next_step_speed(&o, lim.min_gap.get(), dt);
            if stop <= gap {
                Change::StoppingDistance
            } else {
                Change::EndOfStepGap
            }
        })
        .unwrap_or(Change::VehicleLimits);
    (d, change)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn domain() -> OperatingDomain {
        OperatingDomain {
            quantile: 0.01,
            speed_mps: InputRange {
                low: 0.0,
                high: 14.0,
                margin: 3.5,
            },
            delta_v_mps: InputRange {
                low: -4.0,
                high: 4.0,
                margin: 2.0,
            },
            spacing_m: InputRange {
                low: 6.0,
                high: 40.0,
                margin: 8.5,
            },
            samples: 1,
            spacing_by_speed: Vec::new(),
        }
    }

    fn situation(v: f64, vl: f64, spacing: f64, has_leader: bool) -> Situation {
        Situation {
            input: FollowerInput {
                speed: MetresPerSecond(v),
                leader_speed: MetresPerSecond(vl),
                spacing: Metres(spacing),
                leader_length: Metres(4.7),
            },
            has_leader,
            leader_decel: MetresPerSecondSquared(2.0),
            stop_distance: None,
            pass_by: None,
            limits: VehicleLimits::PAPER_CAR,
        }
    }

    #[test]
    fn weight_is_continuous_at_the_edges() {
        let r = InputRange {
            low: 0.0,
            high: 10.0,
            margin: 2.0,
        };
        assert_eq!(r.weight(5.0), 1.0);
        assert_eq!(r.weight(10.0), 1.0);
        assert!((r.weight(11.0) - 0.5).abs() < 1e-12);
        assert_eq!(r.weight(12.0), 0.0);
        assert_eq!(r.weight(100.0), 0.0);
        assert!((r.weight(10.0 + 1e-9) - 1.0).abs() < 1e-8);
        assert_eq!(r.clamp(50.0), 12.0);
    }

    #[test]
    fn measure_takes_quantiles_of_all_inputs() {
        let inputs = (0..=100).map(|i| FollowerInput {
            speed: MetresPerSecond(i as f64 / 10.0),
            leader_speed: MetresPerSecond(i as f64 / 10.0),
            spacing: Metres(10.0 + i as f64),
            leader_length: Metres(4.7),
        });
        let d = OperatingDomain::measure(inputs.clone(), 0.01).unwrap();
        // The data stands still (its lowest speed is 0) and the 1 % quantile, 0.1 m/s, is
        // within the margin (2.45 m/s) of it: the speed range starts at standstill.
        assert_eq!((d.speed_mps.low, d.speed_mps.high), (0.0, 9.9));
        assert!((d.speed_mps.margin - 2.45).abs() < 1e-12);
        assert_eq!((d.spacing_m.low, d.spacing_m.high), (11.0, 109.0));
        assert_eq!(d.delta_v_mps.margin, 0.5);
        assert_eq!(d.samples, 101);
        assert!(OperatingDomain::measure([], 0.01).is_none());
        // Data that never stands (5–15 m/s) keeps its quantile.
        let moving = inputs.map(|i| FollowerInput {
            speed: MetresPerSecond(5.0 + i.speed.get()),
            ..i
        });
        let d = OperatingDomain::measure(moving, 0.01).unwrap();
        assert_eq!(d.speed_mps.low, 5.1);
    }

    /// The spacing is measured per speed band: a band's range is its own speeds' quantiles, the
    /// range between band centres is interpolated, and the weight follows the band at the speed.
    #[test]
    fn spacing_bands_follow_the_speed() {
        // 3,000 inputs at 1 m/s with spacings 5–15 m, 3,000 at 9 m/s with 40–60 m, and 10 at
        // 17 m/s (too few for a band of their own).
        let input = |v: f64, s: f64| FollowerInput {
            speed: MetresPerSecond(v),
            leader_speed: MetresPerSecond(v),
            spacing: Metres(s),
            leader_length: Metres(4.7),
        };
        let inputs = (0..3000)
            .map(|i| input(1.0, 5.0 + 10.0 * i as f64 / 2999.0))
            .chain((0..3000).map(|i| input(9.0, 40.0 + 20.0 * i as f64 / 2999.0)))
            .chain((0..10).map(|_| input(17.0, 100.0)));
        let d = OperatingDomain::measure(inputs, 0.01).unwrap();
        let b = &d.spacing_by_speed;
        // A band every 2 m/s, each on the inputs within ±3 m/s: 1 and 3 m/s see the slow cars,
        // 7, 9 and 11 m/s the fast ones; 5 m/s sees none, 15–19 m/s only the ten.
        let speeds: Vec<f64> = b.iter().map(|x| x.speed_mps).collect();
        assert_eq!(speeds, [1.0, 3.0, 7.0, 9.0, 11.0]);
        assert_eq!((b[0].speed_low_mps, b[0].speed_high_mps), (0.0, 4.0));
        assert_eq!((b[3].speed_low_mps, b[3].speed_high_mps), (6.0, 12.0));
        assert_eq!(b[0].samples, 3000);
        let (slow, fast) = (b[0].spacing_m, b[3].spacing_m);
        assert!((slow.low - 5.1).abs() < 0.01 && (slow.high - 14.9).abs() < 0.01);
        assert!((fast.low - 40.2).abs() < 0.01 && (fast.high - 59.8).abs() < 0.01);
        assert_eq!(slow.margin, 5.0); // a quarter of 9.8 m, floored at 5 m
        assert_eq!(b[1].spacing_m, slow);
        // At the bands' speeds their own ranges, halfway between two the mean of both, beyond
        // the first and the last the nearest band's.
        assert_eq!(d.spacing_at(0.0), slow);
        assert_eq!(d.spacing_at(3.0), slow);
        let mid = d.spacing_at(5.0);
        assert!((mid.low - 0.5 * (slow.low + fast.low)).abs() < 1e-9);
        assert!((mid.high - 0.5 * (slow.high + fast.high)).abs() < 1e-9);
        assert_eq!(d.spacing_at(9.0), fast);
        assert_eq!(d.spacing_at(30.0), fast);
        let near = |a: InputRange, c: InputRange| {
            (a.low - c.low).abs() < 1e-6 && (a.high - c.high).abs() < 1e-6
        };
        assert!(near(d.spacing_at(7.0 - 1e-9), d.spacing_at(7.0 + 1e-9)));
        // 50 m at 1 m/s was never recorded (weight 0) though the marginal range holds it; at
        // 9 m/s it is inside; 10 m at 9 m/s is far below the band's low end.
        let w = |v: f64, s: f64| d.weight(&input(v, s));
        assert!(d.spacing_m.weight(50.0) == 1.0);
        assert_eq!(w(1.0, 50.0), 0.0);
        assert_eq!(w(9.0, 50.0), 1.0);
        assert_eq!(w(9.0, 10.0), 0.0);
        assert_eq!(w(1.0, 10.0), 1.0);
        // The interaction range is the farthest reach of any range.
        let reach = |r: InputRange| r.high + r.margin;
        let farthest = b
            .iter()
            .map(|x| reach(x.spacing_m))
            .fold(reach(d.spacing_m), f64::max);
        assert_eq!(d.interaction_range_m(), farthest);
        // At a speed, the reach of the range there: 1 m/s reaches 14.9 + 5 m, where the
        // weight at any Δv ends; no farther than the farthest.
        assert!((d.interaction_range_at_m(1.0) - 19.9).abs() < 0.01);
        assert_eq!(w(1.0, 19.9 + 0.01), 0.0);
        assert!(w(1.0, 19.9 - 0.1) > 0.0);
        assert_eq!(d.interaction_range_at_m(9.0), reach(fast));
        for v in [0.0, 2.0, 5.0, 8.0, 30.0] {
            assert!(d.interaction_range_at_m(v) <= d.interaction_range_m());
        }
        // Serialised and read back the same; a card without bands reads as none.
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(serde_json::from_str::<OperatingDomain>(&json).unwrap(), d);
        let old = OperatingDomain {
            spacing_by_speed: Vec::new(),
            ..d.clone()
        };
        // Without bands, the reach is the marginal range's at every speed.
        assert_eq!(old.interaction_range_at_m(1.0), reach(old.spacing_m));
        let json = serde_json::to_string(&old).unwrap();
        assert!(!json.contains("spacing_by_speed"));
        assert_eq!(
            serde_json::from_str::<OperatingDomain>(&json)
                .unwrap()
                .spacing_at(1.0),
            d.spacing_m
        );
        // Intersected with itself, the bands stay; with a domain without bands, none are left.
        assert_eq!(d.intersection(&d).spacing_by_speed, d.spacing_by_speed);
        assert!(d.intersection(&old).spacing_by_speed.is_empty());
    }

    /// On a free road the vehicle follows IDM's free term to the allowed speed and never passes it.
    #[test]
    fn free_road_goes_to_the_allowed_speed_and_stays_below() {
        let d = domain();
        let mut v = 0.0;
        for _ in 0..600 {
            let s = situation(v, 0.0, 0.0, false);
            // A model that always wants to accelerate hard: outside its domain it has no say.
            let dec = decide(5.0, &s, Some(&d), Seconds(0.5));
            assert_eq!(dec.model_weight, 0.0);
            v = (v + dec.accel.get() * 0.5).max(0.0);
            assert!(v <= 30.0 + 1e-9, "{v}");
        }
        assert!(v > 28.5, "free-flow speed {v}");
    }

    /// Behind a standing obstacle, whatever the model asks, the vehicle stops short of it with at
    /// least min_gap, braking beyond decel only when it must.
    #[test]
    fn safe_speed_stops_behind_a_standing_leader() {
        let d = domain();
        let (mut x, mut v) = (0.0, 25.0);
        let leader_front = 200.0;
        let mut hardest: f64 = 0.0;
        for _ in 0..400 {
            let s = situation(v, 0.0, leader_front - x, true);
            let dec = decide(3.0, &s, Some(&d), Seconds(0.5));
            hardest = hardest.min(dec.accel.get());
            v = (v + dec.accel.get() * 0.5).max(0.0);
            x += v * 0.5;
            assert!(
                leader_front - 4.7 - x >= 2.0 - 1e-9,
                "gap {}",
                leader_front - 4.7 - x
            );
        }
        assert!(v < 1e-6);
        // A model that never brakes is stopped late, at the braking the frame plans with
        // (Gipps's b: the mean of decel 2 and emergency decel 9), not beyond it.
        let b = reserve_decel(&VehicleLimits::PAPER_CAR);
        assert!(
            hardest >= -b - 1e-9 && hardest < -2.0,
            "stopped at the reserve decel: {hardest}"
        );
    }

    /// Behind a leader braking gently, the gap never ends a step below min_gap on the way, not
    /// only once both have stopped (the generated spider network's bus behind a braking car:
    /// 3.09 m at 4.77 against 4.32 m/s, minGap 3 m, dt 0.2 s).
    #[test]
    fn no_step_ends_inside_min_gap_behind_a_braking_leader() {
        let dt = 0.2;
        let mut limits = VehicleLimits::PAPER_CAR;
        (limits.decel, limits.emergency_decel, limits.min_gap) = (
            MetresPerSecondSquared(4.0),
            MetresPerSecondSquared(7.0),
            Metres(3.0),
        );
        let (mut x, mut v) = (0.0, 5.273536);
        let (mut xl, mut vl) = (3.174635 + 4.8, 4.665916);
        for _ in 0..40 {
            let s = Situation {
                input: FollowerInput {
                    speed: MetresPerSecond(v),
                    leader_speed: MetresPerSecond(vl),
                    spacing: Metres(xl - x),
                    leader_length: Metres(4.8),
                },
                has_leader: true,
                leader_decel: MetresPerSecondSquared(3.0),
                stop_distance: None,
                pass_by: None,
                limits,
            };
            // The model asks to keep its speed; the leader brakes at 2.25 m/s², below its decel.
            // From this tight start (0.17 m above min_gap, closing at 0.6 m/s) the end-of-step
            // gap needs more than the reserve decel once, never more than the emergency decel.
            let dec = decide(0.0, &s, None, Seconds(dt));
            assert!(
                dec.accel.get() >= -7.0 - 1e-9,
                "no harder than the emergency decel: {}",
                dec.accel.get()
            );
            v = (v + dec.accel.get() * dt).max(0.0);
            vl = (vl - 2.25 * dt).max(0.0);
            x += v * dt;
            xl += vl * dt;
            assert!(xl - 4.8 - x >= 3.0 - 1e-9, "gap {}", xl - 4.8 - x);
        }
        let o = Obstacle {
            gap: 3.0855,
            speed: 4.3209,
            decel: 3.0,
        };
        // The stop condition alone allowed 4.303 m/s there (2.9989 m after the step).
        assert!(safe_speed(&o, 4.0, 3.0, dt) > 4.3);
        assert!((next_step_speed(&o, 3.0, dt) - (0.0855 / dt + 4.3209 - 0.6)).abs() < 1e-12);
    }

    /// A cut-in at a short gap: braking beyond decel, bounded by the emergency decel, flagged.
    #[test]
    fn cut_in_brakes_hard_but_within_emergency_decel() {
        // A car cuts in 2.5 m ahead, 10 m/s slower: stopping behind it at (decel + emergency
        // decel) / 2 needs more than the emergency decel gives: it brakes at the emergency decel.
        let s = situation(20.0, 10.0, 4.7 + 2.5, true);
        let dec = decide(0.0, &s, Some(&domain()), Seconds(0.5));
        assert!(dec.emergency && dec.limited);
        let o = Obstacle {
            gap: 2.5,
            speed: 10.0,
            decel: 2.0,
        };
        assert!((safe_speed(&o, 5.5, 2.0, 0.5) - 20.0) / 0.5 < -9.0);
        assert_eq!(dec.accel.get(), -9.0);
        // 20 m ahead and 5 m/s slower: stopping behind it (both braking at 5.5) needs the next
        // speed 18.2 m/s — harder than decel (2) for one step, within the emergency decel.
        let s = situation(20.0, 15.0, 4.7 + 20.0, true);
        let dec = decide(0.0, &s, None, Seconds(0.5));
        let o = planned_obstacle(
            &Obstacle {
                gap: 20.0,
                speed: 15.0,
                decel: 2.0,
            },
            5.5,
        );
        let want = (safe_speed(&o, 5.5, 2.0, 0.5) - 20.0) / 0.5;
        assert!(want < -2.0 && want > -9.0, "{want}");
        assert!((dec.accel.get() - want).abs() < 1e-12, "{dec:?}");
        assert!(dec.emergency && dec.limited);
        // 30 m ahead it can stop: the command stands.
        let s = situation(20.0, 15.0, 4.7 + 30.0, true);
        let dec = decide(0.0, &s, None, Seconds(0.5));
        assert_eq!(dec.accel.get(), 0.0);
        assert!(!dec.emergency && !dec.limited);
    }

    /// A slower leader too close to stop behind braking at decel, but far enough braking at
    /// (decel + emergency decel) / 2 (a car inserted at 29 m/s 80 m behind a truck at 25 m/s
    /// that may brake at 4 m/s²): the stopping condition holds, the command stands (the earlier
    /// frame slowed it at decel).
    #[test]
    fn close_but_not_critical_leader_is_left_alone() {
        let mut s = situation(29.1, 24.95, 80.66 + 2.0 + 4.7, true);
        s.leader_decel = MetresPerSecondSquared(4.0);
        let o = Obstacle {
            gap: 82.66,
            speed: 24.95,
            decel: 4.0,
        };
        assert!(safe_speed(&o, 2.0, 2.0, 0.5) < 29.1 - 2.0 * 0.5);
        let b = reserve_decel(&s.limits);
        assert!(safe_speed(&planned_obstacle(&o, b), b, 2.0, 0.5) > 29.1);
        // The command at full weight (no domain: the command is the one judged).
        let dec = decide(0.0, &s, None, Seconds(0.5));
        assert_eq!(dec.accel.get(), 0.0);
        assert!(!dec.emergency && !dec.limited);
    }

    /// The frame alone keeps a platoon collision-free whatever the model asks: ten followers
    /// whose model always asks for full acceleration, on SUMO's default car (decel 4.5,
    /// emergencyDecel 9, minGap 2.5), behind a leader at 30 m/s that brakes to a stop at its
    /// decel and, in a second run, at its emergency decel (harder than the 4.5 the followers
    /// assume of it), at steps of 0.1, 0.5 and 1.0 s: no step ends with a bumper gap below
    /// minGap, and nobody brakes beyond emergencyDecel (the chain's followers brake harder than
    /// their leaders are assumed to: each leader is a follower braking up to the reserve).
    #[test]
    fn platoon_of_greedy_models_stays_collision_free() {
        let mut lim = crate::sumo_idm::SUMO_DEFAULT_CAR;
        lim.allowed_speed = MetresPerSecond(33.0);
        for dt in [0.1, 0.5, 1.0] {
            for leader_brake in [lim.decel.get(), lim.emergency_decel.get()] {
                let n = 11;
                // Start at 30 m/s, 1 s apart (a short headway), and let the followers close in.
                let mut v = vec![30.0; n];
                let mut x: Vec<f64> = (0..n).map(|i| -(i as f64) * (30.0 + 7.2)).collect();
                let mut hardest: f64 = 0.0;
                for k in 0..((60.0 / dt) as usize) {
                    let t = k as f64 * dt;
                    let mut a = vec![0.0; n];
                    a[0] = if t < 20.0 { 0.0 } else { -leader_brake };
                    for i in 1..n {
                        let s = Situation {
                            input: FollowerInput {
                                speed: MetresPerSecond(v[i]),
                                leader_speed: MetresPerSecond(v[i - 1]),
                                spacing: Metres(x[i - 1] - x[i]),
                                leader_length: Metres(4.7),
                            },
                            has_leader: true,
                            leader_decel: lim.decel,
                            stop_distance: None,
                            pass_by: None,
                            limits: lim,
                        };
                        a[i] = decide(lim.accel.get(), &s, None, Seconds(dt)).accel.get();
                        hardest = hardest.min(a[i]);
                    }
                    for i in 0..n {
                        v[i] = (v[i] + a[i] * dt).max(0.0);
                        x[i] += v[i] * dt;
                    }
                    for i in 1..n {
                        let gap = x[i - 1] - 4.7 - x[i];
                        assert!(
                            gap >= 2.5 - 1e-6,
                            "dt {dt}, leader braking {leader_brake}: follower {i} at {gap} m, t {t}"
                        );
                    }
                }
                assert!(v.iter().all(|&s| s < 1e-9), "all stopped");
                assert!(hardest >= -9.0 - 1e-9, "{hardest}");
            }
        }
    }

    #[test]
    fn allowed_speed_caps_and_slows_at_decel() {
        let mut s = situation(20.0, 20.0, 30.0, true);
        s.limits.allowed_speed = MetresPerSecond(13.89);
        let dec = decide(1.0, &s, None, Seconds(0.5));
        assert_eq!(dec.accel.get(), -2.0);
        assert!(dec.limited && !dec.emergency);
    }

    /// A red light 40 m ahead on an empty road: stop before the line.
    #[test]
    fn stop_point_is_a_standing_leader() {
        let mut s = situation(10.0, 0.0, 0.0, false);
        s.stop_distance = Some(Metres(40.0));
        let (inp, obstacle) = s.model_input();
        assert!(obstacle);
        assert_eq!(inp.leader_speed.get(), 0.0);
        assert!((inp.gap().get() - 40.0).abs() < 1e-12);
        let (mut x, mut v) = (0.0, 10.0);
        for _ in 0..200 {
            s.input.speed = MetresPerSecond(v);
            s.stop_distance = Some(Metres(40.0 - x));
            let dec = decide(2.0, &s, Some(&domain()), Seconds(0.5));
            v = (v + dec.accel.get() * 0.5).max(0.0);
            x += v * 0.5;
        }
        assert!(x <= 40.0 - 2.0 + 0.07 && v < 1e-6, "stopped at {x}");
    }

    /// Inside the domain the model drives alone: its answer comes back unchanged.
    #[test]
    fn inside_the_domain_the_model_drives() {
        let s = situation(8.0, 8.0, 20.0, true);
        let dec = decide(0.3, &s, Some(&domain()), Seconds(0.5));
        assert_eq!(dec.model_weight, 1.0);
        assert_eq!(dec.accel.get(), 0.3);
        assert!(!dec.limited);
    }

    /// A leader that drives on through a red light does not take the follower with it.
    #[test]
    fn red_light_behind_a_moving_leader_still_stops() {
        // 6 m/s, the line 5 m ahead (the leader, faster, has just crossed it): too close to stop
        // at decel (2 m/s²) with min_gap 2 m; it stops before the line braking harder, never
        // beyond the emergency decel, min_gap short of it.
        let mut s = situation(6.0, 7.0, 4.7 + 2.0, true);
        let (mut x, mut v) = (0.0, 6.0);
        for _ in 0..20 {
            s.input.speed = MetresPerSecond(v);
            s.stop_distance = Some(Metres(5.0 - x));
            let dec = decide(0.5, &s, Some(&domain()), Seconds(0.5));
            assert!(dec.accel.get() >= -9.0 - 1e-12);
            v = (v + dec.accel.get() * 0.5).max(0.0);
            x += v * 0.5;
        }
        assert_eq!(v, 0.0);
        // min_gap short of the line, less the Euler discretisation of braking at 5.5 m/s²
        // (the braking distance v²/(2b) − v·dt/2 is exact for v a multiple of b·dt only).
        assert!(x <= 5.0 - 2.0 + 5.5 * 0.5 * 0.5 / 2.0, "{x}");
    }

    /// Committed on yellow 32 m before the line at 11.7 m/s with 2.5 s of yellow left (5 steps
    /// of 0.5 s): at the model's steady speed it would be caught by the red 2.7 m short (as seen in
    /// the arterial); with the floor it crosses in time, within accel, and a leader still binds.
    #[test]
    fn committed_on_yellow_crosses_before_red() {
        let pass = PassPoint {
            distance: Metres(32.0),
            time: Seconds(2.5),
        };
        // A leader 30 m ahead at the vehicle's own speed (inside the domain: the model drives).
        let run = |pass_by: Option<PassPoint>| {
            let (mut v, mut x) = (11.7, 0.0);
            for k in 0..5 {
                let mut s = situation(v, v, 30.0 + 4.7, true);
                s.limits.allowed_speed = MetresPerSecond(13.89);
                s.pass_by = pass_by.map(|p| PassPoint {
                    distance: Metres(p.distance.get() - x),
                    time: Seconds(p.time.get() - 0.5 * f64::from(k)),
                });
                // The model wants to hold its speed.
                let dec = decide(0.0, &s, Some(&domain()), Seconds(0.5));
                assert!(dec.accel.get() <= 1.4 + 1e-12);
                v = (v + dec.accel.get() * 0.5).max(0.0);
                x += v * 0.5;
                assert!(v <= 13.89 + 1e-9);
            }
            x
        };
        assert!(run(None) < 32.0, "without the floor it stays short");
        assert!(run(Some(pass)) > 32.0, "with the floor it crosses");
        // Exact for a constant acceleration over whole steps.
        let a = clearing_accel(10.0, 4.0, 2, 0.5);
        let x = (4.0 + a * 0.5) * 0.5 + (4.0 + 2.0 * a * 0.5) * 0.5;
        assert!((x - 10.01).abs() < 1e-12, "{x}");
        assert!(clearing_accel(1.0, 10.0, 1, 0.5) < 0.0);
        assert_eq!(clearing_accel(1.0, 10.0, 0, 0.5), f64::INFINITY);
        // A leader 1 m ahead (inside min_gap) at the same speed: the gap wins over the floor.
        let mut s = situation(11.7, 11.7, 1.0 + 4.7, true);
        s.pass_by = Some(pass);
        let dec = decide(0.0, &s, Some(&domain()), Seconds(0.5));
        assert!(dec.accel.get() < 0.0, "{dec:?}");
    }

    #[test]
    fn sumo_idm_with_one_sub_step_is_a_plain_euler_idm_step() {
        // stepping = dt: one sub-step, a = accel·(1 − (v/v0)⁴ − (s*/s)²) with SUMO's s*.
        let mut s = situation(12.0, 10.0, 30.0, true);
        s.limits = crate::sumo_idm::SUMO_DEFAULT_CAR;
        let l = s.limits;
        let (v, vl, gap) = (12.0, 10.0, 30.0 - 4.7);
        let s_star = l.min_gap.get()
            + (v * l.time_headway.get()
                + v * (v - vl) / (2.0 * (l.accel.get() * l.decel.get()).sqrt()))
            .max(0.0);
        let a =
            l.accel.get() * (1.0 - (v / l.allowed_speed.get()).powi(4) - (s_star / gap).powi(2));
        let next = sumo_idm_speed(&s, Seconds(0.5), Seconds(0.5));
        assert!(
            (next - (v + a * 0.5)).abs() < 1e-12,
            "{next} vs {}",
            v + a * 0.5
        );
        // SUMO's default stepping at dt 0.5 runs two sub-steps: a different, closer answer.
        let two = sumo_idm_speed(&s, Seconds(0.5), SUMO_IDM_STEPPING);
        assert!((two - next).abs() > 1e-6);
    }

    #[test]
    fn sumo_idm_free_road_and_stop_points() {
        let mut s = situation(5.0, 5.0, 0.0, false);
        s.limits = crate::sumo_idm::SUMO_DEFAULT_CAR;
        let mut v = 5.0;
        for _ in 0..400 {
            s.input.speed = MetresPerSecond(v);
            let next = sumo_idm_speed(&s, Seconds(0.5), SUMO_IDM_STEPPING);
            assert!(next >= v - 1e-12 && next <= 13.89 + 1e-9, "{v} -> {next}");
            v = next;
        }
        assert!(v > 13.5, "reaches the allowed speed: {v}");
        // A stop line closer than 1 cm: standing, as far as emergencyDecel allows.
        s.stop_distance = Some(Metres(0.005));
        let at_line = sumo_idm_speed(&s, Seconds(0.5), SUMO_IDM_STEPPING);
        assert!((at_line - (v - 9.0 * 0.5)).abs() < 1e-12, "{at_line}");
        s.input.speed = MetresPerSecond(2.0);
        assert_eq!(sumo_idm_speed(&s, Seconds(0.5), SUMO_IDM_STEPPING), 0.0);
        s.input.speed = MetresPerSecond(v);
        s.stop_distance = Some(Metres(5.0));
        let near = sumo_idm_speed(&s, Seconds(0.5), SUMO_IDM_STEPPING);
        assert!(
            near < v - 4.5 * 0.5 + 1e-9,
            "brakes hard for a line 5 m ahead: {near}"
        );
        assert!(
            near >= v - 9.0 * 0.5 - 1e-9,
            "never beyond emergencyDecel: {near}"
        );
    }

    #[test]
    fn simulator_frame_keeps_the_vehicle_limits_only() {
        // Close behind a standing leader: the full frame's safe speed brakes beyond decel, the
        // simulator frame leaves that to SUMO and stays within −decel.
        let s = situation(12.0, 0.0, 12.0, true);
        let full = decide_in(0.0, &s, Some(&domain()), Seconds(0.5), Frame::Full);
        let sim = decide_in(0.0, &s, Some(&domain()), Seconds(0.5), Frame::Simulator);
        assert!(full.accel.get() < -2.0 - 1e-9, "{full:?}");
        assert!(sim.accel.get() >= -2.0 - 1e-12, "{sim:?}");
        assert!(!sim.emergency);
        // Above the allowed speed both slow down at no more than decel.
        let mut fast = situation(35.0, 35.0, 200.0, true);
        fast.limits.allowed_speed = MetresPerSecond(30.0);
        let d = decide_in(0.0, &fast, Some(&domain()), Seconds(0.5), Frame::Simulator);
        assert!((d.accel.get() + 2.0).abs() < 1e-12 && d.limited, "{d:?}");
    }

    #[test]
    fn a_standing_vehicle_held_at_zero_is_not_limited() {
        // Standing 9 m behind a standing leader (inside the domain): the model answers a little
        // braking, which would reverse the car; the kinematics hold it at 0 (v + a·dt ≥ 0), in
        // either frame, and that is not a limit. Moving at 0.2 m/s it stops within the step:
        // not a limit either, unless the safe speed asks for more than stopping.
        for frame in [Frame::Full, Frame::Simulator] {
            let s = situation(0.0, 0.0, 9.0, true);
            let d = decide_in(-0.3, &s, Some(&domain()), Seconds(0.5), frame);
            assert_eq!(d.accel.get(), 0.0, "{frame:?} {d:?}");
            assert!(!d.limited && !d.emergency, "{frame:?} {d:?}");
            let s = situation(0.2, 0.0, 9.0, true);
            let d = decide_in(-1.0, &s, Some(&domain()), Seconds(0.5), frame);
            assert!((d.accel.get() + 0.4).abs() < 1e-12, "{frame:?} {d:?}");
            assert!(!d.limited, "{frame:?} {d:?}");
        }
        // Asked to move off at the allowed speed's edge, it is held there: a limit.
        let mut s = situation(12.0, 12.0, 30.0, true);
        s.limits.allowed_speed = MetresPerSecond(12.0);
        let d = decide_in(0.5, &s, Some(&domain()), Seconds(0.5), Frame::Simulator);
        assert!(
            d.model_weight == 1.0 && d.accel.get().abs() < 1e-12 && d.limited,
            "{d:?}"
        );
    }

    #[test]
    fn same_dt_tolerates_rounding_only() {
        assert!(same_dt(Seconds(0.1 + 0.2), Seconds(0.3)));
        assert!(!same_dt(Seconds(0.5), Seconds(0.5001)));
    }

    #[test]
    fn audit_names_the_limit_that_binds() {
        let dt = Seconds(0.5);
        // Far behind a leader at the same speed: a gentle command passes.
        let open = situation(10.0, 10.0, 60.0, true);
        assert_eq!(audit(0.3, &open, dt).1, Change::None);
        // Harder than the vType accel (1.4) or decel (2.0): its limits.
        assert_eq!(audit(3.0, &open, dt).1, Change::VehicleLimits);
        assert_eq!(audit(-3.0, &open, dt).1, Change::VehicleLimits);
        // Above the allowed speed (30 m/s).
        assert_eq!(
            audit(1.0, &situation(29.8, 29.8, 200.0, true), dt).1,
            Change::AllowedSpeed
        );
        // Closing in on a slow leader 12 m ahead at 15 m/s: it could not stop behind it.
        let (d, c) = audit(0.0, &situation(15.0, 5.0, 12.0, true), dt);
        assert_eq!(c, Change::StoppingDistance);
        assert!(d.accel.get() < 0.0);
        // Standing 1 m short of minGap behind a standing leader, asked to creep on.
        let (_, c) = audit(0.5, &situation(0.0, 0.0, 4.7 + 1.0, true), dt);
        assert!(
            matches!(c, Change::StoppingDistance | Change::EndOfStepGap),
            "{c:?}"
        );
    }
}
