//! Platoon spans at the source's native rate, as the tidy format holds them.

use platoon_core::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};

/// One vehicle of a [`Span`], sampled at the span's times.
#[derive(Clone, Debug, PartialEq)]
pub struct SpanVehicle {
    /// Vehicle id, unique within the source (NGSIM `Vehicle_ID` as text; OpenACC ids are names
    /// such as `040719_platoon10_pos1_AudiA8`).
    pub id: String,
    /// Vehicle length where the source gives it.
    pub length: Option<Metres>,
    /// `human` or `ACC`.
    pub driver: String,
    /// Front-bumper position, one reference per span, increasing in the direction of travel.
    pub x: Vec<Metres>,
    /// Speed as published (`v_src = given`) or by finite differences (`fd`).
    pub v: Vec<MetresPerSecond>,
    /// Acceleration, same provenance rules as speed.
    pub a: Vec<MetresPerSecondSquared>,
    /// Provenance of `v`: `given` or `fd`.
    pub v_src: String,
    /// Provenance of `a`: `given` or `fd`.
    pub a_src: String,
}

/// A platoon of vehicles, each following the one ahead in one lane, over one interval.
///
/// `vehicles[0]` is the leader. All vehicles share the sample times `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    /// Source name, e.g. `ngsim_i80_keshuw95`.
    pub source: String,
    /// Span number within the source.
    pub platoon_id: u32,
    /// NGSIM lane (1 = leftmost) where known.
    pub lane: Option<u32>,
    /// Sample times, strictly increasing, evenly spaced at the native rate.
    pub t: Vec<Seconds>,
    /// The vehicles in platoon order.
    pub vehicles: Vec<SpanVehicle>,
}

impl Span {
    /// The native sample interval (median of successive differences, robust to float noise).
    pub fn native_dt(&self) -> Seconds {
        let mut d: Vec<f64> = self.t.windows(2).map(|w| (w[1] - w[0]).get()).collect();
        if d.is_empty() {
            return Seconds(0.0);
        }
        d.sort_by(f64::total_cmp);
        Seconds(d[d.len() / 2])
    }

    /// Duration from first to last sample.
    pub fn duration(&self) -> Seconds {
        match (self.t.first(), self.t.last()) {
            (Some(a), Some(b)) => *b - *a,
            _ => Seconds(0.0),
        }
    }

    /// Whether the span comes from NGSIM I-80 (any processing of it).
    pub fn is_ngsim_i80(&self) -> bool {
        self.source.starts_with("ngsim_i80")
    }

    /// The vehicle ids in platoon order.
    pub fn vehicle_ids(&self) -> Vec<String> {
        self.vehicles.iter().map(|v| v.id.clone()).collect()
    }
}
