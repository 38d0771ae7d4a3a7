//! The readers on the real files (counts checked against independent facts) and on malformed
//! files made from real lines, plus a synthetic file in the data portal's combined-export layout.

mod common;

use flate2::read::MultiGzDecoder;
use platoon_data::DataError;
use platoon_data::ngsim::{NgsimOptions, read_ngsim};
use platoon_data::tidy::read_spans;
use std::collections::{HashMap, HashSet};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// The decompressed text of a gzip file.
fn gunzip(path: &Path) -> String {
    let mut text = String::new();
    MultiGzDecoder::new(std::fs::File::open(path).expect("open"))
        .read_to_string(&mut text)
        .expect("gunzip");
    text
}

/// The first `n` lines (header included) of a gzip file.
fn head(path: &Path, n: usize) -> Vec<String> {
    BufReader::new(MultiGzDecoder::new(
        std::fs::File::open(path).expect("open"),
    ))
    .lines()
    .take(n)
    .map(|l| l.expect("line"))
    .collect()
}

/// A temporary file with `lines` joined by newlines, named so that messages can be checked.
fn temp_csv(name: &str, lines: &[String]) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join(name);
    std::fs::write(&path, lines.join("\n") + "\n").expect("write");
    (dir, path)
}

/// Index of `name` in a header line.
fn col(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Replaces field `c` of a CSV line (no quoting in these files).
fn set_field(line: &str, c: usize, value: &str) -> String {
    let mut f: Vec<&str> = line.split(',').collect();
    f[c] = value;
    f.join(",")
}

/// Removes field `c` from every line.
fn drop_field(lines: &[String], c: usize) -> Vec<String> {
    lines
        .iter()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(c);
            f.join(",")
        })
        .collect()
}

/// Checks that an error's message names the file, the line and the column as `file:line:column`.
fn assert_located(err: &DataError, file: &str, line: u64, column: usize) {
    let msg = err.to_string();
    assert!(msg.contains(file), "{msg:?} does not name the file {file}");
    assert!(
        msg.contains(&format!(":{line}:{column}:")),
        "{msg:?} does not name line {line}, column {column}"
    );
}

// ---------------------------------------------------------------- raw NGSIM, real file

#[test]
fn raw_ngsim_real_file_parses() {
    let path = common::raw_coifman();
    let mut reports = Vec::new();
    let mut progress = |b: u64| reports.push(b);
    let data = read_ngsim(&path, &NgsimOptions::default(), Some(&mut progress)).expect("reads");

    // The README's facts.
    assert_eq!(data.stats.rows_read, 215_244);
    assert_eq!(data.vehicles.len(), 2_283);
    assert_eq!(
        (
            data.stats.rows_kept,
            data.stats.duplicates,
            data.stats.rows_other_location
        ),
        (215_244, 0, 0)
    );
    assert!(data.stats.locations.is_empty());

    // Independent facts from the text itself.
    let text = gunzip(&path);
    assert_eq!(data.stats.bytes, text.len() as u64, "decompressed bytes");
    let header = text.lines().next().expect("header");
    let (c_id, c_frame) = (col(header, "Vehicle_ID"), col(header, "Frame_ID"));
    let mut rows_per_vehicle: HashMap<u64, usize> = HashMap::new();
    let mut frames = HashSet::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        *rows_per_vehicle
            .entry(f[c_id].parse().expect("id"))
            .or_default() += 1;
        frames.insert(f[c_frame].parse::<u32>().expect("frame"));
    }
    assert_eq!(rows_per_vehicle.len(), data.vehicles.len());
    for v in &data.vehicles {
        assert_eq!(rows_per_vehicle[&v.id], v.len(), "rows of vehicle {}", v.id);
        assert!(
            v.frame.windows(2).all(|w| w[0] < w[1]),
            "vehicle {} sorted by frame",
            v.id
        );
        assert_eq!(
            (v.location.as_deref(), v.period_ms),
            (None, None),
            "no Location, Global_Time 0"
        );
        assert_eq!(v.length, None, "v_Length is 0 (unknown) in this file");
        assert!(v.v_ftps.iter().all(|&s| s >= 0.0));
    }
    assert!(
        data.vehicles.windows(2).all(|w| w[0].id < w[1].id),
        "vehicles sorted by id"
    );

    // The first data row, `1,743,0,0,0,1244.45,0,0,0,0,0,18.5129,0.2889,2,4227,11,0,0`, in SI.
    let v1 = &data.vehicles[0];
    assert_eq!(
        (v1.id, v1.frame[0], v1.lane[0], v1.preceding[0]),
        (1, 743, 2, 4227)
    );
    assert!((v1.time(0).get() - 74.3).abs() < 1e-9);
    assert!((v1.x(0).get() - 1244.45 * 0.3048).abs() < 1e-9);
    assert!((v1.speed(0).get() - 18.5129 * 0.3048).abs() < 1e-5);
    assert!((v1.acceleration(0).get() - 0.2889 * 0.3048).abs() < 1e-5);
    assert_eq!(v1.find_frame(745), Some(2));
    assert_eq!(v1.find_frame(742), None);

    // Progress: about every MiB, increasing, ending at the total.
    assert!(
        reports.len() as u64 >= data.stats.bytes / (1 << 20),
        "{} reports",
        reports.len()
    );
    assert!(reports.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(reports.last(), Some(&data.stats.bytes));
}

// ---------------------------------------------------------------- raw NGSIM, malformed

fn raw_lines() -> Vec<String> {
    head(&common::raw_coifman(), 6)
}

#[test]
fn raw_truncated_line_is_a_field_count_error() {
    let mut lines = raw_lines();
    lines[3] = lines[3].split(',').take(5).collect::<Vec<_>>().join(","); // file line 4
    let (_dir, path) = temp_csv("raw_truncated.csv", &lines);
    let err = read_ngsim(&path, &NgsimOptions::default(), None).expect_err("truncated");
    match &err {
        DataError::FieldCount {
            line,
            column,
            found,
            expected,
            ..
        } => {
            assert_eq!((*line, *column, *found, *expected), (4, 6, 5, 18));
        }
        other => panic!("expected FieldCount, got {other:?}"),
    }
    assert_located(&err, "raw_truncated.csv", 4, 6);
}

#[test]
fn raw_non_number_is_a_field_error() {
    let mut lines = raw_lines();
    let c = col(&lines[0], "v_Vel");
    lines[2] = set_field(&lines[2], c, "fast"); // file line 3
    let (_dir, path) = temp_csv("raw_nan.csv", &lines);
    let err = read_ngsim(&path, &NgsimOptions::default(), None).expect_err("non-number");
    match &err {
        DataError::Field {
            line,
            column,
            field,
            message,
            ..
        } => {
            assert_eq!((*line, *column, field.as_str()), (3, c + 1, "v_Vel"));
            assert!(message.contains("fast"), "{message}");
        }
        other => panic!("expected Field, got {other:?}"),
    }
    assert_located(&err, "raw_nan.csv", 3, c + 1);
}

#[test]
fn raw_impossible_values_are_field_errors() {
    for (name, value) in [
        ("v_Vel", "-3.5"),
        ("v_Length", "-1"),
        ("Local_Y", "inf"),
        ("Lane_ID", "-2"),
        ("Frame_ID", "7.5"),
    ] {
        let mut lines = raw_lines();
        let c = col(&lines[0], name);
        lines[5] = set_field(&lines[5], c, value); // file line 6
        let (_dir, path) = temp_csv("raw_bad.csv", &lines);
        match read_ngsim(&path, &NgsimOptions::default(), None) {
            Err(DataError::Field {
                line: 6,
                column,
                field,
                ..
            }) if column == c + 1 && field == name => {}
            other => panic!(
                "{name} = {value}: expected a Field error at 6:{}, got {other:?}",
                c + 1
            ),
        }
    }
}

#[test]
fn raw_missing_column_is_named() {
    let lines = raw_lines();
    let c = col(&lines[0], "Local_Y");
    let (_dir, path) = temp_csv("raw_no_y.csv", &drop_field(&lines, c));
    let err = read_ngsim(&path, &NgsimOptions::default(), None).expect_err("no Local_Y");
    match &err {
        DataError::MissingColumn { column, .. } => assert_eq!(column, "Local_Y"),
        other => panic!("expected MissingColumn, got {other:?}"),
    }
    assert!(err.to_string().contains("raw_no_y.csv") && err.to_string().contains("Local_Y"));
}

#[test]
fn raw_empty_file_is_empty() {
    let (_dir, path) = temp_csv("raw_empty.csv", &[]);
    std::fs::write(&path, "").expect("truncate");
    let err = read_ngsim(&path, &NgsimOptions::default(), None).expect_err("empty");
    assert!(matches!(err, DataError::Empty { .. }), "{err:?}");
    assert!(err.to_string().contains("raw_empty.csv"));
}

#[test]
fn raw_header_only_reads_as_no_vehicles() {
    let (_dir, path) = temp_csv("raw_header.csv", &raw_lines()[..1]);
    let data = read_ngsim(&path, &NgsimOptions::default(), None).expect("reads");
    assert!(data.vehicles.is_empty());
    assert_eq!(data.stats.rows_read, 0);
}

#[test]
fn location_requested_from_an_18_column_file_is_an_error() {
    let (_dir, path) = temp_csv("raw_18.csv", &raw_lines());
    let opts = NgsimOptions {
        location: Some("i-80".into()),
    };
    match read_ngsim(&path, &opts, None) {
        Err(DataError::MissingColumn { column, .. }) => assert_eq!(column, "Location"),
        other => panic!("expected MissingColumn Location, got {other:?}"),
    }
}

// ---------------------------------------------------------------- the portal's combined export

/// The portal's header (lower-case `v_length`, zone columns, `Location` last).
const PORTAL_HEADER: &str = "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,\
v_length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,\
Preceding,Following,Space_Headway,Time_Headway,Location";

/// Frame 0 of two recording periods of one site, 15 minutes apart, ms since the epoch.
const PERIOD_A: i64 = 1_113_433_200_000;
const PERIOD_B: i64 = PERIOD_A + 15 * 60_000;

fn portal_row(loc: &str, id: u64, frame: u32, period: i64, y: f64, lane: u32, prec: u64) -> String {
    let gt = period + i64::from(frame) * 100;
    format!(
        "{id},{frame},300,{gt},10.5,{y},6042000.1,2133000.2,14.5,6.9,2,30.25,-1.5,{lane},101,201,,,2,1,{prec},0,45.1,1.5,{loc}"
    )
}

/// Rows of a small combined export: i-80 vehicle 7 in two periods with overlapping frames,
/// i-80 vehicle 8 behind it in period A, us-101 vehicle 7 (same id, other site); shuffled
/// deterministically, with one exact duplicate row and one location spelled in capitals.
fn portal_rows() -> Vec<String> {
    let mut rows = Vec::new();
    for f in 100..110 {
        rows.push(portal_row(
            "i-80",
            7,
            f,
            PERIOD_A,
            500.0 + f64::from(f),
            3,
            0,
        ));
        rows.push(portal_row(
            "i-80",
            8,
            f,
            PERIOD_A,
            450.0 + f64::from(f),
            3,
            7,
        ));
        rows.push(portal_row(
            "i-80",
            7,
            f + 5,
            PERIOD_B,
            900.0 + f64::from(f),
            1,
            0,
        ));
        rows.push(portal_row(
            "us-101",
            7,
            f,
            PERIOD_A - 3 * 3_600_000,
            100.0 + f64::from(f),
            5,
            0,
        ));
    }
    rows.push(portal_row("I-80", 8, 104, PERIOD_A, 554.0, 3, 7)); // exact copy but for the case of Location
    rows.push(portal_row("i-80", 7, 103, PERIOD_A, 603.0, 3, 0)); // exact duplicate
    // Deterministic shuffle (a fixed permutation by multiplication modulo a prime).
    let n = rows.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| (i * 37) % 97);
    order.into_iter().map(|i| rows[i].clone()).collect()
}

#[test]
fn combined_export_selects_one_location_sorted_without_duplicates() {
    let mut lines = vec![PORTAL_HEADER.to_string()];
    lines.extend(portal_rows());
    let (_dir, path) = temp_csv("portal.csv", &lines);
    let data = read_ngsim(
        &path,
        &NgsimOptions {
            location: Some("I-80".into()),
        },
        None,
    )
    .expect("reads");

    let s = &data.stats;
    assert_eq!(s.rows_read, 42);
    assert_eq!(s.rows_other_location, 10, "the us-101 rows");
    assert_eq!((s.duplicates, s.conflicting_duplicates), (2, 0));
    assert_eq!(s.rows_kept, 30);
    let mut locs = s.locations.clone();
    locs.sort();
    assert_eq!(locs, ["i-80", "us-101"]);

    // Sorted by (location, period, id).
    let keys: Vec<_> = data.vehicles.iter().map(|v| (v.id, v.period_ms)).collect();
    assert_eq!(
        keys,
        [
            (7, Some(PERIOD_A)),
            (8, Some(PERIOD_A)),
            (7, Some(PERIOD_B))
        ]
    );
    for v in &data.vehicles {
        assert_eq!(v.len(), 10);
        assert!(
            v.location
                .as_deref()
                .is_some_and(|l| l.eq_ignore_ascii_case("i-80"))
        );
        assert!(
            v.frame.windows(2).all(|w| w[0] + 1 == w[1]),
            "sorted, one row per frame"
        );
        assert!(
            v.y_ft.windows(2).all(|w| w[0] < w[1]),
            "positions follow frames"
        );
        assert_eq!(
            v.length.map(|l| l.get()),
            Some(14.5 * 0.3048),
            "v_length, lower case"
        );
    }
    assert_eq!(data.vehicles[1].preceding[0], 7);
    assert_eq!(
        (data.vehicles[2].frame[0], data.vehicles[2].lane[0]),
        (105, 1),
        "period B"
    );
}

#[test]
fn combined_export_without_a_selection_keeps_every_site_apart() {
    let mut lines = vec![PORTAL_HEADER.to_string()];
    lines.extend(portal_rows());
    let (_dir, path) = temp_csv("portal_all.csv", &lines);
    let data = read_ngsim(&path, &NgsimOptions::default(), None).expect("reads");
    assert_eq!(data.vehicles.len(), 4);
    assert_eq!(data.stats.rows_kept, 40);
    let us = data
        .vehicles
        .iter()
        .filter(|v| v.location.as_deref() == Some("us-101"))
        .count();
    assert_eq!(us, 1);
}

#[test]
fn combined_export_unknown_location_lists_the_known_ones() {
    let mut lines = vec![PORTAL_HEADER.to_string()];
    lines.extend(portal_rows());
    let (_dir, path) = temp_csv("portal_typo.csv", &lines);
    let err = read_ngsim(
        &path,
        &NgsimOptions {
            location: Some("i80".into()),
        },
        None,
    )
    .expect_err("no such site");
    let msg = err.to_string();
    assert!(matches!(err, DataError::Inconsistent { .. }), "{err:?}");
    assert!(
        msg.contains("i80") && msg.contains("i-80") && msg.contains("us-101"),
        "{msg}"
    );
}

#[test]
fn global_time_jitter_does_not_split_a_vehicle() {
    // Frame 0 of the period falls 1 ms before a whole minute for some rows and on it for others.
    let mut lines = vec![PORTAL_HEADER.to_string()];
    for f in 0..20u32 {
        let jitter = if f % 2 == 0 { -1 } else { 0 };
        lines.push(portal_row(
            "peachtree",
            3,
            f,
            PERIOD_A + jitter,
            f64::from(f),
            2,
            0,
        ));
    }
    let (_dir, path) = temp_csv("portal_jitter.csv", &lines);
    let data = read_ngsim(&path, &NgsimOptions::default(), None).expect("reads");
    assert_eq!(
        data.vehicles.len(),
        1,
        "{:?}",
        data.vehicles
            .iter()
            .map(|v| v.period_ms)
            .collect::<Vec<_>>()
    );
    assert_eq!(data.vehicles[0].len(), 20);
}

#[test]
fn conflicting_duplicates_are_counted() {
    let mut lines = vec![PORTAL_HEADER.to_string()];
    lines.push(portal_row("i-80", 1, 10, PERIOD_A, 100.0, 2, 0));
    lines.push(portal_row("i-80", 1, 11, PERIOD_A, 101.0, 2, 0));
    lines.push(portal_row("i-80", 1, 10, PERIOD_A, 999.0, 2, 0)); // same vehicle and frame, other position
    let (_dir, path) = temp_csv("portal_conflict.csv", &lines);
    let data = read_ngsim(&path, &NgsimOptions::default(), None).expect("reads");
    assert_eq!(
        (data.stats.duplicates, data.stats.conflicting_duplicates),
        (1, 1)
    );
    assert_eq!(
        data.vehicles[0].y_ft,
        [100.0, 101.0],
        "the first row read is kept"
    );
}

// ---------------------------------------------------------------- tidy, real files

#[test]
fn tidy_real_files_parse_and_match_the_index() {
    let dir = common::data_dir().join("platoons");
    // The README's span counts.
    let expected = [
        ("ngsim_i80_coifman_li2017", 2),
        ("ngsim_i80_keshuw95", 71),
        ("ngsim_i80_emd_durraniu", 16),
    ];
    // platoon_index.csv: one row per span, written independently of the span files.
    let mut index: HashMap<(String, u32), csv::StringRecord> = HashMap::new();
    let mut rdr = csv::Reader::from_path(dir.join("platoon_index.csv")).expect("index");
    let h = rdr.headers().expect("index header").clone();
    let ix = |name: &str| h.iter().position(|c| c == name).expect("index column");
    let (i_src, i_pid, i_veh, i_t0, i_t1, i_n, i_lane) = (
        ix("source"),
        ix("platoon_id"),
        ix("vehicles"),
        ix("t_start_s"),
        ix("t_end_s"),
        ix("n_samples"),
        ix("lane"),
    );
    for r in rdr.records() {
        let r = r.expect("index row");
        index.insert((r[i_src].to_string(), r[i_pid].parse().expect("pid")), r);
    }
    for (source, n) in expected {
        let spans = read_spans(&dir.join(format!("{source}.csv.gz"))).expect("tidy file reads");
        assert_eq!(spans.len(), n, "{source}");
        for s in &spans {
            assert_eq!(s.source, source);
            let r = &index[&(source.to_string(), s.platoon_id)];
            assert_eq!(s.vehicle_ids().join(" "), &r[i_veh]);
            assert_eq!(s.t.len(), r[i_n].parse::<usize>().expect("n"));
            assert!((s.t[0].get() - r[i_t0].parse::<f64>().expect("t0")).abs() < 1e-6);
            assert!((s.t[s.t.len() - 1].get() - r[i_t1].parse::<f64>().expect("t1")).abs() < 1e-6);
            assert_eq!(
                s.lane.map(|l| l.to_string()).unwrap_or_default(),
                &r[i_lane]
            );
            assert!(
                s.vehicles
                    .iter()
                    .all(|v| v.x.len() == s.t.len() && v.v.len() == s.t.len())
            );
            assert!((s.native_dt().get() - 0.1).abs() < 1e-9);
        }
    }
}

// ---------------------------------------------------------------- tidy, malformed

fn tidy_lines() -> Vec<String> {
    head(&common::tidy_coifman(), 6)
}

#[test]
fn tidy_truncated_line_is_a_field_count_error() {
    let mut lines = tidy_lines();
    lines[4] = lines[4].split(',').take(9).collect::<Vec<_>>().join(","); // file line 5
    let (_dir, path) = temp_csv("tidy_truncated.csv", &lines);
    let err = read_spans(&path).expect_err("truncated");
    match &err {
        DataError::FieldCount {
            line,
            column,
            found,
            expected,
            ..
        } => {
            assert_eq!((*line, *column, *found, *expected), (5, 10, 9, 14));
        }
        other => panic!("expected FieldCount, got {other:?}"),
    }
    assert_located(&err, "tidy_truncated.csv", 5, 10);
}

#[test]
fn tidy_non_number_is_a_field_error() {
    let mut lines = tidy_lines();
    let c = col(&lines[0], "x_m");
    lines[3] = set_field(&lines[3], c, "12;5"); // file line 4
    let (_dir, path) = temp_csv("tidy_nan.csv", &lines);
    let err = read_spans(&path).expect_err("non-number");
    match &err {
        DataError::Field {
            line,
            column,
            field,
            message,
            ..
        } => {
            assert_eq!((*line, *column, field.as_str()), (4, c + 1, "x_m"));
            assert!(message.contains("12;5"), "{message}");
        }
        other => panic!("expected Field, got {other:?}"),
    }
    assert_located(&err, "tidy_nan.csv", 4, c + 1);
}

#[test]
fn tidy_missing_column_is_named() {
    let lines = tidy_lines();
    let c = col(&lines[0], "v_mps");
    let (_dir, path) = temp_csv("tidy_no_v.csv", &drop_field(&lines, c));
    let err = read_spans(&path).expect_err("no v_mps");
    match &err {
        DataError::MissingColumn { column, .. } => assert_eq!(column, "v_mps"),
        other => panic!("expected MissingColumn, got {other:?}"),
    }
    assert!(err.to_string().contains("tidy_no_v.csv") && err.to_string().contains("v_mps"));
}

#[test]
fn tidy_empty_file_is_empty() {
    let (_dir, path) = temp_csv("tidy_empty.csv", &[]);
    std::fs::write(&path, "").expect("truncate");
    let err = read_spans(&path).expect_err("empty");
    assert!(matches!(err, DataError::Empty { .. }), "{err:?}");
    assert!(err.to_string().contains("tidy_empty.csv"));
}

/// The drop-in model's split: evaluated are the very windows of i80-lane2 and the windows of
/// the two held-out AstaZero runs (one human, one ACC), and no training window shares a
/// vehicle with an evaluated one; every source trains.
#[test]
fn drop_in_split_holds_out_i80_lane2_and_two_astazero_runs() {
    use platoon_data::split::{SplitOptions, load_split};
    let opts = SplitOptions::default();
    let dir = common::data_dir();
    let drop_in = load_split(&dir, "drop-in", &opts).unwrap();
    let lane2 = load_split(&dir, "i80-lane2", &opts).unwrap();
    let ids = |ws: &[platoon_core::PlatoonWindow]| -> HashSet<String> {
        ws.iter().map(|w| w.id.to_string()).collect()
    };
    let i80_eval: HashSet<String> = drop_in
        .eval
        .iter()
        .filter(|w| w.id.source.starts_with("ngsim_i80"))
        .map(|w| w.id.to_string())
        .collect();
    assert_eq!(i80_eval, ids(&lane2.eval), "the i80-lane2 windows");
    let runs: HashSet<&str> = drop_in
        .eval
        .iter()
        .filter(|w| w.id.source == "openacc_astazero")
        .map(|w| {
            let leader = w.vehicle_ids[0].as_str();
            if leader.starts_with("040719_platoon10_") {
                "human run"
            } else if leader.starts_with("050719_platoon2_") {
                "ACC run"
            } else {
                panic!("{leader}: not a held-out run")
            }
        })
        .collect();
    assert_eq!(runs.len(), 2, "{runs:?}");
    let evaluated: HashSet<(&str, &str)> = drop_in
        .eval
        .iter()
        .flat_map(|w| {
            w.vehicle_ids
                .iter()
                .map(|v| (w.id.source.as_str(), v.as_str()))
        })
        .collect();
    for w in &drop_in.train {
        for v in &w.vehicle_ids {
            assert!(
                !evaluated.contains(&(w.id.source.as_str(), v.as_str())),
                "{} {v}",
                w.id
            );
        }
    }
    let trained: HashSet<&str> = drop_in.train.iter().map(|w| w.id.source.as_str()).collect();
    assert!(
        trained.contains("openacc_astazero") && trained.iter().any(|s| s.starts_with("ngsim_i80"))
    );
    assert!(!drop_in.validation.is_empty());
}
