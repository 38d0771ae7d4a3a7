//! Platoon extraction from raw NGSIM ([`NgsimData`]).
//!
//! # Definition
//!
//! A *span* is a chain of N vehicles v1 … vN (v1 the leader) of one site and recording period,
//! over a **maximal** interval of consecutive frames `first ..= last` such that at every frame of
//! it:
//!
//! - every member is observed (has a row in that frame);
//! - each follower's `Preceding` is the vehicle ahead of it in the chain;
//! - all members are in the same lane (`Lane_ID` ≠ 0), the same one over the whole interval (no
//!   lane change);
//!
//! and that lasts at least [`ExtractOptions::min_duration`]. The **duration** is
//! `(last − first) · 0.1 s`, i.e. from the first sample to the last, as [`Span::duration`]
//! measures it (a span of 201 samples lasts 20.0 s). The leader's own `Preceding` is not
//! constrained. A chain of n ≥ N cars gives n − N + 1 spans, which share vehicles.
//!
//! # Algorithm
//!
//! 1. Per follower, *runs*: maximal sequences of consecutive frames with one constant non-zero
//!    `Preceding` p, one constant lane, and p observed in the same lane in each of those frames
//!    → `(leader, follower, lane, first, last)`.
//! 2. Chains by depth-first search from every run, extending at the tail with the runs whose
//!    leader is the current last vehicle, intersecting the intervals and pruning as soon as the
//!    intersection is shorter than the minimum duration. An intersection of maximal runs is a
//!    maximal interval of the chain (a frame just past its end that satisfied every pair would lie
//!    in each run, hence in the intersection).
//!
//! # Output
//!
//! Spans in the tidy representation ([`Span`]): `t = Frame_ID / 10` s, `x = Local_Y` in metres,
//! `v = v_Vel` in m/s, `a = v_Acc` in m/s² (`v_src` = `a_src` = `given`), `length = v_Length` in
//! metres where non-zero, `lane = Lane_ID`, `driver = human`, `source` as given by the caller,
//! `platoon_id` = 0, 1, 2, … ordered by (location, period, start frame, vehicle ids). Data from
//! several periods share the `Frame_ID` clock; read one site and period per source if the spans
//! must be told apart by time.

use crate::ngsim::{NgsimData, NgsimVehicle, frame_time};
use crate::span::{Span, SpanVehicle};
use platoon_core::Seconds;
use std::collections::HashMap;

/// What to extract.
#[derive(Clone, Debug)]
pub struct ExtractOptions {
    /// Vehicles per span, leader included (N ≥ 2). Default 5.
    pub vehicles: usize,
    /// Minimum duration, first to last sample. Default 20 s.
    pub min_duration: Seconds,
}

impl Default for ExtractOptions {
    fn default() -> Self {
        Self {
            vehicles: 5,
            min_duration: Seconds(20.0),
        }
    }
}

/// A maximal interval in which `follower` follows `leader` in `lane` (indices into
/// [`NgsimData::vehicles`]).
#[derive(Clone, Copy, Debug)]
struct Run {
    leader: usize,
    follower: usize,
    lane: u16,
    first: u32,
    last: u32,
}

/// Extracts every span of `opts.vehicles` vehicles lasting at least `opts.min_duration`.
///
/// # Panics
///
/// If `opts.vehicles < 2` (a platoon needs a leader and a follower).
pub fn extract_spans(data: &NgsimData, source: &str, opts: &ExtractOptions) -> Vec<Span> {
    assert!(
        opts.vehicles >= 2,
        "a platoon span needs at least 2 vehicles, got {}",
        opts.vehicles
    );
    // Smallest `last − first` in frames that lasts min_duration (tolerant of 0.1 not being exact).
    let min_frames = (opts.min_duration.get() / 0.1 - 1e-6).ceil().max(0.0);
    let min_frames = if min_frames.is_finite() {
        min_frames as u64
    } else {
        0
    };

    let runs = find_runs(data);
    let mut by_leader: HashMap<usize, Vec<usize>> = HashMap::new();
    for (r, run) in runs.iter().enumerate() {
        by_leader.entry(run.leader).or_default().push(r);
    }

    let mut found: Vec<(Vec<usize>, u16, u32, u32)> = Vec::new();
    let mut chain = Vec::with_capacity(opts.vehicles);
    let search = Search {
        runs: &runs,
        by_leader: &by_leader,
        n: opts.vehicles,
        min_frames,
    };
    for run in &runs {
        if u64::from(run.last - run.first) < min_frames {
            continue;
        }
        chain.clear();
        chain.extend([run.leader, run.follower]);
        search.extend(&mut chain, run.lane, run.first, run.last, &mut found);
    }

    let key = |c: &(Vec<usize>, u16, u32, u32)| {
        let v = &data.vehicles[c.0[0]];
        (
            v.location.clone(),
            v.period_ms,
            c.2,
            c.0.iter().map(|&i| data.vehicles[i].id).collect::<Vec<_>>(),
        )
    };
    found.sort_by_cached_key(key);
    found
        .into_iter()
        .enumerate()
        .map(|(pid, (members, lane, first, last))| {
            to_span(data, source, pid as u32, &members, lane, first, last)
        })
        .collect()
}

struct Search<'a> {
    runs: &'a [Run],
    by_leader: &'a HashMap<usize, Vec<usize>>,
    n: usize,
    min_frames: u64,
}

impl Search<'_> {
    fn extend(
        &self,
        chain: &mut Vec<usize>,
        lane: u16,
        first: u32,
        last: u32,
        found: &mut Vec<(Vec<usize>, u16, u32, u32)>,
    ) {
        if chain.len() == self.n {
            found.push((chain.clone(), lane, first, last));
            return;
        }
        let Some(tail) = chain.last().copied() else {
            return;
        };
        let Some(next) = self.by_leader.get(&tail) else {
            return;
        };
        for &r in next {
            let run = &self.runs[r];
            let (a, b) = (first.max(run.first), last.min(run.last));
            if a > b
                || u64::from(b - a) < self.min_frames
                || run.lane != lane
                || chain.contains(&run.follower)
            {
                continue;
            }
            chain.push(run.follower);
            self.extend(chain, lane, a, b, found);
            chain.pop();
        }
    }
}

/// Step 1 of the algorithm: the runs of every follower, leaders looked up within the follower's
/// site and period.
fn find_runs(data: &NgsimData) -> Vec<Run> {
    let mut ids: HashMap<(Option<&str>, Option<i64>, u64), usize> =
        HashMap::with_capacity(data.vehicles.len());
    for (i, v) in data.vehicles.iter().enumerate() {
        ids.insert((v.location.as_deref(), v.period_ms, v.id), i);
    }
    let mut runs = Vec::new();
    for (fi, f) in data.vehicles.iter().enumerate() {
        let mut open: Option<Run> = None;
        let mut prev_frame: Option<u32> = None;
        for k in 0..f.len() {
            let frame = f.frame[k];
            let p = f.preceding[k];
            let lane = f.lane[k];
            let leader = (p != 0 && lane != 0 && u64::from(p) != f.id)
                .then(|| {
                    ids.get(&(f.location.as_deref(), f.period_ms, u64::from(p)))
                        .copied()
                })
                .flatten()
                .filter(|&li| observed_in_lane(&data.vehicles[li], frame, lane));
            let continues = open.as_ref().is_some_and(|r| {
                prev_frame.is_some_and(|pf| pf + 1 == frame)
                    && Some(r.leader) == leader
                    && r.lane == lane
            });
            if continues {
                if let Some(r) = open.as_mut() {
                    r.last = frame;
                }
            } else {
                runs.extend(open.take());
                open = leader.map(|li| Run {
                    leader: li,
                    follower: fi,
                    lane,
                    first: frame,
                    last: frame,
                });
            }
            prev_frame = Some(frame);
        }
        runs.extend(open);
    }
    runs
}

fn observed_in_lane(v: &NgsimVehicle, frame: u32, lane: u16) -> bool {
    v.find_frame(frame).is_some_and(|k| v.lane[k] == lane)
}

fn to_span(
    data: &NgsimData,
    source: &str,
    pid: u32,
    members: &[usize],
    lane: u16,
    first: u32,
    last: u32,
) -> Span {
    let t = (first..=last).map(frame_time).collect();
    let vehicles = members
        .iter()
        .map(|&i| {
            let v = &data.vehicles[i];
            // Every member is observed at every frame of the interval (runs guarantee it), and
            // frames are strictly increasing, so the interval is one contiguous slice.
            let k0 = v.find_frame(first).unwrap_or(0);
            let ks = k0..k0 + (last - first) as usize + 1;
            debug_assert_eq!(v.frame.get(ks.end - 1), Some(&last));
            SpanVehicle {
                id: v.id.to_string(),
                length: v.length,
                driver: "human".to_string(),
                x: ks.clone().map(|k| v.x(k)).collect(),
                v: ks.clone().map(|k| v.speed(k)).collect(),
                a: ks.map(|k| v.acceleration(k)).collect(),
                v_src: "given".to_string(),
                a_src: "given".to_string(),
            }
        })
        .collect();
    Span {
        source: source.to_string(),
        platoon_id: pid,
        lane: Some(u32::from(lane)),
        t,
        vehicles,
    }
}
