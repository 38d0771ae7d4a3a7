//! Platoon extraction from raw NGSIM, checked against the spans the data set's publisher extracted
//! from the same recording, and for validity and maximality at other sizes.

mod common;

use platoon_core::Seconds;
use platoon_data::Span;
use platoon_data::extract::{ExtractOptions, extract_spans};
use platoon_data::ngsim::{NgsimData, NgsimOptions, read_ngsim};
use platoon_data::tidy::{read_spans, write_spans};
use std::collections::HashMap;
use std::sync::OnceLock;

/// The raw camera-6 file, read once per test binary.
fn raw() -> &'static NgsimData {
    static DATA: OnceLock<NgsimData> = OnceLock::new();
    DATA.get_or_init(|| {
        read_ngsim(&common::raw_coifman(), &NgsimOptions::default(), None)
            .expect("raw NGSIM file reads")
    })
}

fn start(s: &Span) -> f64 {
    s.t.first().expect("span has samples").get()
}

fn end(s: &Span) -> f64 {
    s.t.last().expect("span has samples").get()
}

#[test]
fn defaults_find_the_two_published_coifman_spans() {
    let ours = extract_spans(
        raw(),
        "ngsim_i80_coifman_li2017",
        &ExtractOptions::default(),
    );
    let theirs = read_spans(&common::tidy_coifman()).expect("tidy file reads");
    assert_eq!(
        theirs.len(),
        2,
        "the tidy Coifman & Li file holds two spans"
    );
    assert_eq!(
        ours.len(),
        theirs.len(),
        "ours: {:?}",
        ours.iter().map(Span::vehicle_ids).collect::<Vec<_>>()
    );
    for (o, t) in ours.iter().zip(&theirs) {
        assert_eq!(
            o.vehicle_ids(),
            t.vehicle_ids(),
            "vehicles in platoon order"
        );
        assert_eq!(o.lane, t.lane);
        assert!(
            (start(o) - start(t)).abs() <= 0.1 + 1e-9,
            "start {} vs {}",
            start(o),
            start(t)
        );
        assert!(
            (end(o) - end(t)).abs() <= 0.1 + 1e-9,
            "end {} vs {}",
            end(o),
            end(t)
        );
        assert!(o.duration().get() >= 20.0 - 1e-9);
        // Where the sample times coincide, the values are the same published numbers (the tidy
        // file prints 4 decimals).
        let index: HashMap<i64, usize> =
            t.t.iter()
                .enumerate()
                .map(|(k, s)| ((s.get() * 10.0).round() as i64, k))
                .collect();
        let mut matched = 0;
        for (k, s) in o.t.iter().enumerate() {
            let Some(&j) = index.get(&((s.get() * 10.0).round() as i64)) else {
                continue;
            };
            matched += 1;
            for (ov, tv) in o.vehicles.iter().zip(&t.vehicles) {
                assert!(
                    (ov.x[k] - tv.x[j]).get().abs() < 1e-3,
                    "x of {} at {s}",
                    ov.id
                );
                assert!(
                    (ov.v[k] - tv.v[j]).get().abs() < 1e-3,
                    "v of {} at {s}",
                    ov.id
                );
                assert!(
                    (ov.a[k] - tv.a[j]).get().abs() < 1e-3,
                    "a of {} at {s}",
                    ov.id
                );
                assert_eq!(ov.length, tv.length);
            }
        }
        assert!(
            matched + 2 >= t.t.len(),
            "only {matched} of {} samples coincide",
            t.t.len()
        );
    }
    // Spans are numbered in order of start time.
    assert_eq!(
        ours.iter().map(|s| s.platoon_id).collect::<Vec<_>>(),
        [0, 1]
    );
    assert!(start(&ours[0]) <= start(&ours[1]));
}

#[test]
fn extracted_spans_survive_a_tidy_round_trip() {
    let spans = extract_spans(
        raw(),
        "ngsim_i80_coifman_li2017",
        &ExtractOptions::default(),
    );
    assert!(!spans.is_empty());
    let mut file = tempfile::NamedTempFile::new().expect("tempfile");
    write_spans(&mut file, &spans).expect("write");
    let back = read_spans(file.path()).expect("read back");
    assert_eq!(back.len(), spans.len());
    for (a, b) in spans.iter().zip(&back) {
        assert_eq!(
            (a.source.as_str(), a.platoon_id, a.lane),
            (b.source.as_str(), b.platoon_id, b.lane)
        );
        assert_eq!(a.t.len(), b.t.len());
        for (ta, tb) in a.t.iter().zip(&b.t) {
            assert!((*ta - *tb).get().abs() <= 0.05 + 1e-9);
        }
        assert_eq!(a.vehicles.len(), b.vehicles.len());
        for (va, vb) in a.vehicles.iter().zip(&b.vehicles) {
            assert_eq!(
                (&va.id, &va.driver, &va.v_src, &va.a_src),
                (&vb.id, &vb.driver, &vb.v_src, &vb.a_src)
            );
            match (va.length, vb.length) {
                (Some(x), Some(y)) => assert!((x - y).get().abs() <= 5e-4 + 1e-9),
                (x, y) => assert_eq!(x, y),
            }
            let close = |x: f64, y: f64| (x - y).abs() <= 5e-5 + 1e-9;
            for k in 0..a.t.len() {
                assert!(
                    close(va.x[k].get(), vb.x[k].get()),
                    "x {} vs {}",
                    va.x[k].get(),
                    vb.x[k].get()
                );
                assert!(close(va.v[k].get(), vb.v[k].get()));
                assert!(close(va.a[k].get(), vb.a[k].get()));
            }
        }
    }
}

/// Whether `ids` (leader first) form a chain at `frame`, in `lane`, by the raw data.
fn chain_holds(data: &NgsimData, ids: &[u64], lane: u16, frame: u32) -> bool {
    let vehicles: Vec<_> = ids
        .iter()
        .map(|&id| {
            data.vehicles
                .iter()
                .find(|v| v.id == id)
                .expect("vehicle exists")
        })
        .collect();
    let rows: Option<Vec<usize>> = vehicles.iter().map(|v| v.find_frame(frame)).collect();
    let Some(rows) = rows else { return false };
    vehicles.iter().zip(&rows).all(|(v, &k)| v.lane[k] == lane)
        && vehicles
            .windows(2)
            .zip(rows.windows(2))
            .all(|(w, r)| u64::from(w[1].preceding[r[1]]) == w[0].id)
}

#[test]
fn other_sizes_find_more_spans_each_valid_and_maximal() {
    let data = raw();
    let ids = |s: &Span| -> Vec<u64> {
        s.vehicle_ids()
            .iter()
            .map(|i| i.parse().expect("numeric id"))
            .collect()
    };
    let defaults = extract_spans(data, "x", &ExtractOptions::default());
    let mut previous = defaults.len();
    for (n, t) in [(3, 20.0), (5, 10.0), (4, 10.0), (3, 10.0), (2, 10.0)] {
        let opts = ExtractOptions {
            vehicles: n,
            min_duration: Seconds(t),
        };
        let spans = extract_spans(data, "x", &opts);
        assert!(
            spans.len() > previous,
            "N = {n}, T = {t} s: {} spans, not more than {previous}",
            spans.len()
        );
        previous = spans.len();
        for (i, s) in spans.iter().enumerate() {
            assert_eq!(s.platoon_id as usize, i);
            assert_eq!(s.vehicles.len(), n);
            assert!(
                s.duration().get() >= t - 1e-9,
                "span {i} lasts {}",
                s.duration().get()
            );
            let lane = u16::try_from(s.lane.expect("lane known")).expect("small lane");
            let ids = ids(s);
            let first = (start(s) * 10.0).round() as u32;
            let last = (end(s) * 10.0).round() as u32;
            assert_eq!(
                s.t.len(),
                (last - first + 1) as usize,
                "one sample per frame"
            );
            for f in first..=last {
                assert!(
                    chain_holds(data, &ids, lane, f),
                    "span {i} {ids:?} broken at frame {f}"
                );
            }
            assert!(
                !chain_holds(data, &ids, lane, first - 1),
                "span {i} {ids:?} extends before {first}"
            );
            assert!(
                !chain_holds(data, &ids, lane, last + 1),
                "span {i} {ids:?} extends after {last}"
            );
        }
        // Deterministic order: by start, then leader id.
        assert!(spans.windows(2).all(|w| start(&w[0]) <= start(&w[1])));
    }
}

#[test]
fn every_five_vehicle_span_contains_two_four_vehicle_spans() {
    let data = raw();
    let opts = |n| ExtractOptions {
        vehicles: n,
        min_duration: Seconds(10.0),
    };
    let five = extract_spans(data, "x", &opts(5));
    let four = extract_spans(data, "x", &opts(4));
    assert!(!five.is_empty());
    for s in &five {
        let ids = s.vehicle_ids();
        for sub in [&ids[..4], &ids[1..]] {
            let found = four.iter().any(|q| {
                q.vehicle_ids() == sub && start(q) <= start(s) + 1e-9 && end(q) >= end(s) - 1e-9
            });
            assert!(
                found,
                "{sub:?} over {}–{} s is not inside any 4-vehicle span",
                start(s),
                end(s)
            );
        }
    }
}

#[test]
fn a_longer_minimum_finds_nothing_here() {
    // The camera-6 section is 84 m long: nothing stays 60 s in it as a 5-vehicle platoon.
    let spans = extract_spans(
        raw(),
        "x",
        &ExtractOptions {
            vehicles: 5,
            min_duration: Seconds(60.0),
        },
    );
    assert!(spans.is_empty());
}

#[test]
fn chains_never_cross_sites_or_periods() {
    // Vehicles 1 ← 2 ← 3 (2 follows 1, 3 follows 2) at site a in one period; at site b and in a
    // later period of site a, vehicle 2 exists too, again with Preceding = 1, but vehicle 1 does
    // not: it must not be paired with site a's vehicle 1.
    let header =
        "Vehicle_ID,Frame_ID,Global_Time,Local_Y,v_Length,v_Vel,v_Acc,Lane_ID,Preceding,Location";
    let mut text = String::from(header);
    text.push('\n');
    let base = 1_113_433_200_000_i64; // a whole minute, ms since the epoch
    for (loc, period, ids) in [("a", 0, &[1u64, 2, 3][..]), ("b", 0, &[2]), ("a", 15, &[2])] {
        for f in 10..=40u32 {
            for &id in ids {
                let gt = base + period * 60_000 + i64::from(f) * 100;
                let y = 1000.0 - 50.0 * id as f64 + f64::from(f);
                let prec = id - 1;
                text.push_str(&format!("{id},{f},{gt},{y},15,10,0,2,{prec},{loc}\n"));
            }
        }
    }
    let file = tempfile::NamedTempFile::new().expect("tempfile");
    std::fs::write(file.path(), text).expect("write");
    let data = read_ngsim(file.path(), &NgsimOptions::default(), None).expect("reads");
    assert_eq!(data.vehicles.len(), 5);
    let spans = extract_spans(
        &data,
        "synthetic",
        &ExtractOptions {
            vehicles: 2,
            min_duration: Seconds(1.0),
        },
    );
    let got: Vec<_> = spans
        .iter()
        .map(|s| (s.vehicle_ids(), start(s), end(s)))
        .collect();
    let ids = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_eq!(
        got,
        [(ids(&["1", "2"]), 1.0, 4.0), (ids(&["2", "3"]), 1.0, 4.0)]
    );
    let three = extract_spans(
        &data,
        "synthetic",
        &ExtractOptions {
            vehicles: 3,
            min_duration: Seconds(3.0),
        },
    );
    assert_eq!(three.len(), 1);
    assert_eq!(
        three[0].vehicles[0].length.map(|l| l.get()),
        Some(15.0 * 0.3048)
    );
    assert_eq!(
        three[0].vehicles[2].x[0].get(),
        (1000.0 - 150.0 + 10.0) * 0.3048
    );
}
