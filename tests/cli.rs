//! Whole-system tests of the `platoon` binary on the real shared data.
//!
//! Each test runs the built binary as a user would and checks its outputs against facts derived
//! independently of the code under test: the data set's own index file, and the trajectories the
//! run wrote (from which the metrics are recomputed here).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "support/shared_data.rs"]
mod shared_data;
use shared_data::data_dir;

fn platoon(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .env("PLATOON_DATA_DIR", data_dir())
        .env("PLATOON_LOG", "warn")
        .output()
        .expect("run platoon")
}

fn ok(args: &[&str]) -> String {
    let out = platoon(args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "platoon {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The lane-2 I-80 spans according to the data set's own index (`platoon_index.csv`).
fn lane2_spans_from_index() -> Vec<(String, f64)> {
    let mut r = csv::Reader::from_path(data_dir().join("platoons/platoon_index.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (src, lane, t0, t1) = (col("source"), col("lane"), col("t_start_s"), col("t_end_s"));
    r.records()
        .map(|r| r.unwrap())
        .filter(|r| r[src].starts_with("ngsim_i80") && &r[lane] == "2")
        .map(|r| {
            (
                r[src].to_string(),
                r[t1].parse::<f64>().unwrap() - r[t0].parse::<f64>().unwrap(),
            )
        })
        .collect()
}

#[test]
fn eval_idm_writes_consistent_metrics_and_plots() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("idm");
    let stdout = ok(&[
        "eval",
        "--model",
        "idm",
        "--split",
        "i80-lane2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(stdout.contains("MAE (m)"), "prints a table:\n{stdout}");

    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["model"], "idm");
    assert_eq!(m["split"], "i80-lane2");

    // Window count from the index: a span of duration D gives floor((D − 0.5 s) / 20 s) windows
    // (windows start one resampled sample in, so that every speed is a backward difference).
    let spans = lane2_spans_from_index();
    assert_eq!(spans.len(), 24, "the data README promises 24 lane-2 spans");
    let expected: usize = spans
        .iter()
        .map(|(_, d)| ((d - 0.5 + 1e-6) / 20.0).floor() as usize)
        .sum();
    assert_eq!(m["windows"].as_u64().unwrap() as usize, expected);

    // Recompute MAE and MMaAE from the trajectories the run wrote.
    let mut r = csv::Reader::from_path(dir.join("trajectories.csv")).unwrap();
    let mut per_window: BTreeMap<String, Vec<(usize, f64, f64, f64)>> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec.unwrap();
        per_window.entry(rec[0].to_string()).or_default().push((
            rec[1].parse().unwrap(),
            rec[3].parse().unwrap(),
            rec[4].parse().unwrap(),
            rec[5].parse().unwrap(),
        ));
    }
    assert_eq!(per_window.len(), expected);
    let (mut mae_sum, mut max_sum) = (0.0, 0.0);
    for rows in per_window.values() {
        let t_first = rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        let mut ae = Vec::new();
        for &(pos, t, xr, xg) in rows {
            if pos == 1 {
                assert_eq!(xr, xg, "the leader is prescribed");
            } else if t > t_first + 1e-9 {
                ae.push((xr - xg).abs());
            } else {
                assert_eq!(xr, xg, "followers start from the record");
            }
        }
        assert_eq!(ae.len(), 4 * 40);
        mae_sum += ae.iter().sum::<f64>() / ae.len() as f64;
        max_sum += ae.iter().copied().fold(0.0, f64::max);
    }
    let n = per_window.len() as f64;
    // trajectories.csv rounds positions to 0.1 mm
    assert!((m["mae_m"].as_f64().unwrap() - mae_sum / n).abs() < 1e-3);
    assert!((m["mmaae_m"].as_f64().unwrap() - max_sum / n).abs() < 1e-3);
    assert!(m["unflagged"]["windows"].as_u64().unwrap() <= m["windows"].as_u64().unwrap());

    for plot in [
        "ae_cdf.svg",
        "pmaae_cdf.svg",
        "heat_map.svg",
        "trajectories.svg",
    ] {
        let text = std::fs::read_to_string(dir.join(plot)).unwrap();
        assert!(
            text.contains("<svg") && text.trim_end().ends_with("</svg>"),
            "{plot} is a whole SVG"
        );
    }
    let no_tmp = std::fs::read_dir(&dir)
        .unwrap()
        .all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".tmp"));
    assert!(no_tmp, "no temporary file left behind");
}

/// `platoon data windows` (what the SUMO bridge replays) writes the evaluation windows of the
/// split: as many as the data set's index implies, 5 vehicles × 41 samples at 0.5 s each, speeds
/// the backward differences of the positions, numbers exact enough to recompute them.
#[test]
fn data_windows_exports_the_split_windows() {
    let out = tempfile::tempdir().unwrap();
    let file = out.path().join("windows.csv");
    ok(&[
        "data",
        "windows",
        "--split",
        "i80-lane2",
        "--out",
        file.to_str().unwrap(),
    ]);
    let mut r = csv::Reader::from_path(&file).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (win, pos, k, x, v, dt) = (
        col("window"),
        col("position_in_platoon"),
        col("k"),
        col("x_m"),
        col("v_mps"),
        col("dt_s"),
    );
    let mut windows: BTreeMap<String, BTreeMap<usize, Vec<(f64, f64)>>> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec.unwrap();
        assert_eq!(&rec[dt], "0.5");
        let samples = windows
            .entry(rec[win].to_string())
            .or_default()
            .entry(rec[pos].parse().unwrap())
            .or_default();
        assert_eq!(rec[k].parse::<usize>().unwrap(), samples.len());
        samples.push((rec[x].parse().unwrap(), rec[v].parse().unwrap()));
    }
    let expected: usize = lane2_spans_from_index()
        .iter()
        .map(|(_, d)| ((d - 0.5 + 1e-6) / 20.0).floor() as usize)
        .sum();
    assert_eq!(windows.len(), expected);
    for (id, vehicles) in &windows {
        assert_eq!(vehicles.len(), 5, "{id}");
        for samples in vehicles.values() {
            assert_eq!(samples.len(), 41, "{id}");
            for w in samples.windows(2) {
                let backward = (w[1].0 - w[0].0) / 0.5;
                assert!((w[1].1 - backward).abs() < 1e-9, "{id}: {w:?}");
            }
        }
    }
}

/// `platoon score` on `eval`'s own trajectories gives `eval`'s metrics (to the file's 1e-4 m
/// rounding), and refuses a window with a sample missing, naming the file and the window.
#[test]
fn score_reproduces_eval_from_its_trajectories() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("idm");
    ok(&["eval", "--model", "idm", "--out", dir.to_str().unwrap()]);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("metrics.json")).unwrap()).unwrap();
    let traj = dir.join("trajectories.csv");
    let scored: serde_json::Value = serde_json::from_str(&ok(&[
        "score",
        "--trajectories",
        traj.to_str().unwrap(),
        "--generated",
        "x_generated_m",
    ]))
    .unwrap();
    let s = &scored["scores"]["x_generated_m"];
    assert_eq!(s["windows"], m["windows"]);
    // The window to plot is the one eval plotted.
    let k = scored["oscillation_window"].as_u64().unwrap() as usize;
    let id = scored["windows"][k].as_str().unwrap();
    let svg = std::fs::read_to_string(dir.join("trajectories.svg")).unwrap();
    assert!(svg.contains(id), "eval plotted another window than {id}");
    for (got, want) in [(s, &m), (&s["unflagged"], &m["unflagged"])] {
        assert_eq!(got["windows"], want["windows"]);
        for key in ["mae_m", "mmaae_m"] {
            let (a, b) = (got[key].as_f64().unwrap(), want[key].as_f64().unwrap());
            assert!((a - b).abs() < 1e-4, "{key}: {a} vs {b}");
        }
    }
    // The first sample of vehicle 2 of the first window left out.
    let text = std::fs::read_to_string(&traj).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let second = lines
        .iter()
        .position(|l| l.split(',').nth(1) == Some("2"))
        .unwrap();
    lines.remove(second);
    let bad = out.path().join("bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let o = platoon(&[
        "score",
        "--trajectories",
        bad.to_str().unwrap(),
        "--generated",
        "x_generated_m",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("bad.csv: window") && err.contains("sample counts"),
        "{err}"
    );
}

#[test]
fn data_summary_counts_match_the_index() {
    let stdout = ok(&["data", "summary"]);
    // spans per source, from the index
    let mut r = csv::Reader::from_path(data_dir().join("platoons/platoon_index.csv")).unwrap();
    let mut spans: HashMap<String, usize> = HashMap::new();
    for rec in r.records() {
        *spans.entry(rec.unwrap()[0].to_string()).or_default() += 1;
    }
    for (source, n) in spans {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&source))
            .unwrap_or_else(|| panic!("{source} missing:\n{stdout}"));
        let got: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert_eq!(got, n, "spans of {source}");
    }
    assert!(stdout.contains("split i80-lane2"), "{stdout}");
}

#[test]
fn bad_invocations_fail_with_a_precise_message() {
    let out = platoon(&["eval", "--model", "nope", "--out", "/tmp/never-written"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown model `nope`"), "{err}");
    assert!(
        !Path::new("/tmp/never-written").exists(),
        "nothing written on a bad model"
    );

    let empty = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "eval",
            "--model",
            "idm",
            "--data-dir",
            empty.path().to_str().unwrap(),
            "--out",
        ])
        .arg(empty.path().join("o"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("platoons"), "names the missing folder: {err}");
}

/// Train a tiny model end to end, evaluate it with the same command users run, and check that
/// evaluation refuses a model trained at another dt and a checkpoint changed after saving.
#[test]
fn train_then_eval_a_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("m");
    let stdout = ok(&[
        "train",
        "--variant",
        "int-lstm",
        "--epochs",
        "2",
        "--max-windows",
        "16",
        "--seed",
        "3",
        "--name",
        "my-lstm",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert!(stdout.contains("kept epoch"), "{stdout}");
    for f in [
        "weights.safetensors",
        "model.json",
        "training_log.csv",
        "training_curve.svg",
    ] {
        assert!(model.join(f).is_file(), "{f} written");
    }
    let log = std::fs::read_to_string(model.join("training_log.csv")).unwrap();
    assert_eq!(
        log.lines().count(),
        3,
        "header + one line per epoch:\n{log}"
    );
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(model.join("model.json")).unwrap()).unwrap();
    assert_eq!(meta["training"]["config"]["seed"], 3);
    assert_eq!(meta["training"]["split"], "i80-lane2");
    assert_eq!(meta["name"], "my-lstm", "--name names the card");
    let files = |meta: &serde_json::Value| -> Vec<String> {
        meta["training"]["data_files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["file"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(files(&meta).iter().all(|f| f.starts_with("ngsim_i80")));
    // A split over every source records every file it read.
    let every = tmp.path().join("every");
    ok(&[
        "train",
        "--split",
        "drop-in",
        "--epochs",
        "1",
        "--max-windows",
        "8",
        "--out",
        every.to_str().unwrap(),
    ]);
    let meta_every: serde_json::Value =
        serde_json::from_slice(&std::fs::read(every.join("model.json")).unwrap()).unwrap();
    let f = files(&meta_every);
    assert!(
        f.iter().any(|f| f.starts_with("openacc_astazero")) && f.len() > files(&meta).len(),
        "{f:?}"
    );

    let out = tmp.path().join("eval");
    ok(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["model"], "my-lstm");
    assert!(m["mae_m"].as_f64().unwrap().is_finite());

    // Another dt than the model was trained at: refused, with both dts named.
    let o = platoon(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--dt",
        "0.3",
        "--out",
        tmp.path().join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("0.5") && err.contains("0.3"), "{err}");

    // A checkpoint edited after saving: refused.
    let meta_path = model.join("model.json");
    let text =
        std::fs::read_to_string(&meta_path)
            .unwrap()
            .replacen("\"dt_s\": 0.5", "\"dt_s\": 0.25", 1);
    std::fs::write(&meta_path, text).unwrap();
    let o = platoon(&[
        "eval",
        "--model",
        model.to_str().unwrap(),
        "--out",
        tmp.path().join("y").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("hash"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The shipped model is the default of `eval`, loads with its content hash checked, and generates
/// the evaluation platoons closer to the record than IDM does, on both of the paper's metrics.
#[test]
fn shipped_int_lstm_beats_idm() {
    let tmp = tempfile::tempdir().unwrap();
    let read = |dir: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join("metrics.json")).unwrap()).unwrap()
    };
    let (lstm, idm) = (tmp.path().join("lstm"), tmp.path().join("idm"));
    ok(&["eval", "--out", lstm.to_str().unwrap()]);
    ok(&["eval", "--model", "idm", "--out", idm.to_str().unwrap()]);
    let (l, i) = (read(&lstm), read(&idm));
    assert_eq!(
        l["model"], "int-lstm",
        "eval's default model is the shipped Int-LSTM"
    );
    assert_eq!(l["windows"], i["windows"]);
    for metric in ["mae_m", "mmaae_m"] {
        let (a, b) = (l[metric].as_f64().unwrap(), i[metric].as_f64().unwrap());
        assert!(
            a < b,
            "shipped int-lstm {metric} {a} is not below IDM's {b}"
        );
    }
}

/// `platoon serve` as an operator runs it: it binds a free port, prints where it listens,
/// answers on the metrics endpoint, and stops cleanly (exit 0) on SIGTERM; a configuration that
/// would expose it without a token is refused before anything binds.
#[test]
fn serve_starts_reports_its_address_and_stops_on_sigterm() {
    use std::io::{BufRead, BufReader, Read, Write};
    let out = platoon(&["serve", "--listen", "0.0.0.0:0", "--metrics-listen", "off"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not a loopback address") && err.contains("--token"),
        "{err}"
    );
    let out = platoon(&["serve", "--model", "/nonexistent/model"]);
    assert!(!out.status.success());

    let mut child = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--metrics-listen",
            "127.0.0.1:0",
        ])
        .env("PLATOON_LOG", "info")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start platoon serve");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    // "listening grpc=127.0.0.1:PORT metrics=127.0.0.1:PORT"
    let field = |k: &str| -> std::net::SocketAddr {
        line.split_whitespace()
            .find_map(|w| w.strip_prefix(k))
            .unwrap_or_else(|| panic!("no {k} in {line:?}"))
            .parse()
            .unwrap()
    };
    let (grpc, metrics) = (field("grpc="), field("metrics="));
    assert_ne!(grpc.port(), 0);
    std::net::TcpStream::connect(grpc).expect("gRPC port accepts connections");
    // `platoon health`, as the image's HEALTHCHECK runs it: the listen address is the default.
    let serving = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .arg("health")
        .env("PLATOON_LISTEN", grpc.to_string())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&serving.stdout);
    assert!(serving.status.success(), "{said}");
    assert!(
        said.starts_with("SERVING platoon.v1.CarFollowing"),
        "{said}"
    );
    let unknown = platoon(&[
        "health",
        "--addr",
        &grpc.to_string(),
        "--service",
        "no.Such",
    ]);
    assert_eq!(unknown.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unknown.stdout).starts_with("SERVICE_UNKNOWN"));
    let mut m = std::net::TcpStream::connect(metrics).unwrap();
    m.write_all(b"GET /metrics HTTP/1.1\r\n\r\n").unwrap();
    let mut body = String::new();
    m.read_to_string(&mut body).unwrap();
    assert!(body.contains("platoon_sessions_active 0"), "{body}");
    // The shell's built-in `kill`: present wherever `sh` is, unlike procps' binary.
    let status = Command::new("sh")
        .args(["-c", &format!("kill -TERM {}", child.id())])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = child.wait().unwrap();
    assert!(exit.success(), "serve exited with {exit} on SIGTERM");
    let gone = platoon(&["health", "--addr", &grpc.to_string(), "--timeout", "2"]);
    assert_eq!(gone.status.code(), Some(1));
    let said = String::from_utf8_lossy(&gone.stdout);
    assert!(
        said.starts_with("UNREACHABLE") && said.contains("refused"),
        "{said}"
    );
    // Its log went to a pipe: no terminal colour codes in it.
    let mut log = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut log)
        .unwrap();
    assert!(log.contains("serving"), "{log}");
    assert!(
        !log.contains('\u{1b}'),
        "ANSI codes in a piped log: {log:?}"
    );
}

/// A user's own file, scored with `eval --data`: the real 10 Hz EMD I-80 spans as written by the
/// tidy writer, and 30 Hz (timestamps rounded to milliseconds, as published 30 Hz data often is)
/// and 25 Hz copies made from them by linear interpolation in time. All three give the same
/// windows; 30 Hz hits every 0.5 s sample exactly (every 15th), so it scores as the 10 Hz file;
/// 25 Hz interpolates (0.5 s = 12.5 samples) and scores within a few centimetres.
#[test]
fn eval_data_scores_a_users_file_at_any_rate() {
    use platoon_core::{Metres, MetresPerSecond, Seconds};
    use platoon_data::span::{Span, SpanVehicle};
    let spans =
        platoon_data::tidy::read_spans(&data_dir().join("platoons/ngsim_i80_emd_durraniu.csv.gz"))
            .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let at_rate = |hz: f64, round_ms: bool| -> Vec<Span> {
        spans
            .iter()
            .map(|s| {
                let (t0, t1) = (s.t[0].get(), s.t[s.t.len() - 1].get());
                let n = ((t1 - t0) * hz).floor() as usize + 1;
                let times: Vec<f64> = (0..n).map(|k| t0 + k as f64 / hz).collect();
                let interp = |xs: &[f64], t: f64| {
                    let u = (t - t0) * 10.0;
                    let j = (u.floor() as usize).min(xs.len() - 2);
                    xs[j] + (xs[j + 1] - xs[j]) * (u - j as f64)
                };
                Span {
                    t: times
                        .iter()
                        .map(|&t| {
                            Seconds(if round_ms {
                                (t * 1000.0).round() / 1000.0
                            } else {
                                t
                            })
                        })
                        .collect(),
                    vehicles: s
                        .vehicles
                        .iter()
                        .map(|v| {
                            let x: Vec<f64> = v.x.iter().map(|m| m.get()).collect();
                            let vs: Vec<f64> = v.v.iter().map(|m| m.get()).collect();
                            SpanVehicle {
                                x: times.iter().map(|&t| Metres(interp(&x, t))).collect(),
                                v: times
                                    .iter()
                                    .map(|&t| MetresPerSecond(interp(&vs, t)))
                                    .collect(),
                                a: vec![Default::default(); times.len()],
                                ..v.clone()
                            }
                        })
                        .collect(),
                    ..s.clone()
                }
            })
            .collect()
    };
    let write = |name: &str, spans: &[Span]| -> PathBuf {
        let p = tmp.path().join(name);
        platoon_data::tidy::write_spans(std::fs::File::create(&p).unwrap(), spans).unwrap();
        p
    };
    let score = |file: &Path| -> serde_json::Value {
        let out = tmp.path().join(format!(
            "out-{}",
            file.file_name().unwrap().to_str().unwrap()
        ));
        ok(&[
            "eval",
            "--model",
            "idm",
            "--data",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap()
    };
    let m10 = score(&write("mine10.csv", &spans));
    let m30 = score(&write("mine30.csv", &at_rate(30.0, true)));
    let m25 = score(&write("mine25.csv", &at_rate(25.0, false)));
    let windows = m10["windows"].as_u64().unwrap();
    assert!(windows > 10, "{m10}");
    assert_eq!(m30["windows"], m10["windows"]);
    assert_eq!(m25["windows"], m10["windows"]);
    let mae = |m: &serde_json::Value| m["mae_m"].as_f64().unwrap();
    assert!(
        (mae(&m30) - mae(&m10)).abs() < 1e-3,
        "30 Hz {} vs 10 Hz {}",
        mae(&m30),
        mae(&m10)
    );
    assert!(
        (mae(&m25) - mae(&m10)).abs() < 0.05,
        "25 Hz {} vs 10 Hz {}",
        mae(&m25),
        mae(&m10)
    );

    // Malformed: a hole in time, an uneven step, a missing column — each named precisely.
    let mut holed = spans.clone();
    let s = &mut holed[0];
    let cut = 100..110;
    let hole_at = s.t[cut.start - 1].get();
    s.t.drain(cut.clone());
    for v in &mut s.vehicles {
        v.x.drain(cut.clone());
        v.v.drain(cut.clone());
        v.a.drain(cut.clone());
    }
    let holed_file = write("holed.csv", &holed);
    let out = platoon(&[
        "eval",
        "--model",
        "idm",
        "--data",
        holed_file.to_str().unwrap(),
        "--out",
        tmp.path().join("h").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("holed.csv"), "{err}");
    assert!(
        err.contains(&format!("span {}/{}", holed[0].source, holed[0].platoon_id)),
        "{err}"
    );
    assert!(err.contains(&format!("t = {hole_at} s")), "{err}");
    let mut jittered = spans.clone();
    jittered[1].t[50] = Seconds(jittered[1].t[50].get() + 0.04);
    let jit = write("jitter.csv", &jittered);
    let out = platoon(&[
        "eval",
        "--model",
        "idm",
        "--data",
        jit.to_str().unwrap(),
        "--out",
        tmp.path().join("j").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("not evenly spaced"),
        "{err}"
    );
    let text = std::fs::read_to_string(&holed_file)
        .unwrap()
        .replacen("x_m,", "", 1);
    let nocol = tmp.path().join("nocol.csv");
    std::fs::write(&nocol, text).unwrap();
    let out = platoon(&[
        "eval",
        "--model",
        "idm",
        "--data",
        nocol.to_str().unwrap(),
        "--out",
        tmp.path().join("c").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("x_m") && err.contains("nocol.csv"),
        "{err}"
    );
}

/// `platoon calibrate` writes an IDM model folder that `eval --model` accepts like any other
/// model, that is no worse than the paper's parameters on the fit windows it was fitted on
/// (restart 0 starts there), and that is refused once tampered with.
#[test]
fn calibrate_writes_a_model_that_eval_uses() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("idm-cal");
    let stdout = ok(&[
        "calibrate",
        "--restarts",
        "1",
        "--iterations",
        "8",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(stdout.contains("chosen"), "{stdout}");
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("model.json")).unwrap()).unwrap();
    assert_eq!(meta["kind"], "idm");
    let r0 = &meta["training"]["restarts"][0];
    let paper_fit = {
        let sp =
            platoon_data::split::load_split(&data_dir(), "i80-lane2", &Default::default()).unwrap();
        platoon_core::calibrate::generation_mae(
            &platoon_core::IdmParams::PAPER,
            &sp.fit,
            platoon_core::Metres(4.7),
        )
    };
    assert!(
        r0["fit_mae_m"].as_f64().unwrap() <= paper_fit + 1e-9,
        "{r0} vs paper {paper_fit}"
    );
    let out = tmp.path().join("ev");
    ok(&[
        "eval",
        "--model",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["model"], "idm-calibrated");
    let text = std::fs::read_to_string(dir.join("model.json")).unwrap();
    let tampered = text.replacen("\"delta\": 4.0", "\"delta\": 2.0", 1);
    assert_ne!(text, tampered);
    std::fs::write(dir.join("model.json"), tampered).unwrap();
    let bad = platoon(&[
        "eval",
        "--model",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("hash"));
}

/// `platoon safety-audit` on a real file: the counts partition the judged steps, the table's
/// `all` row is the sum of the rows (one per source and follower driver), and so is the sum of
/// the per-driver totals, a file audited alone gives its source's row of the whole folder, and
/// a stricter frame (a larger minGap) changes more of the same recorded steps.
#[test]
fn safety_audit_counts_recorded_steps_the_frame_would_change() {
    let dir = tempfile::tempdir().unwrap();
    let file = data_dir().join("platoons/ngsim_i80_emd_durraniu.csv.gz");
    let audit = |extra: &[&str], name: &str| -> serde_json::Value {
        let json = dir.path().join(name);
        let mut args = vec!["safety-audit", "--json", json.to_str().unwrap()];
        args.extend_from_slice(extra);
        let table = ok(&args);
        assert!(table.contains("| all |"), "{table}");
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
    };
    let changed = |r: &serde_json::Value| -> (u64, u64) {
        let all = &r["all"];
        let steps = all["steps"].as_u64().unwrap();
        let unchanged = all["by_change"]["unchanged"].as_u64().unwrap_or(0);
        (steps - unchanged, steps)
    };
    let whole = audit(&[], "whole.json");
    let mut sum = 0;
    for (source, c) in whole["by_source"].as_object().unwrap() {
        let steps = c["steps"].as_u64().unwrap();
        let by: u64 = c["by_change"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert_eq!(by, steps, "{source}: the causes partition the steps");
        sum += steps;
    }
    assert_eq!(whole["all"]["steps"].as_u64().unwrap(), sum);
    let by_driver: u64 = whole["by_driver"]
        .as_object()
        .unwrap()
        .values()
        .map(|c| c["steps"].as_u64().unwrap())
        .sum();
    assert_eq!(by_driver, sum, "the driver totals partition the steps");
    // OpenACC has both kinds of follower; every NGSIM driver is human.
    let steps_of = |row: &str| whole["by_source"][row]["steps"].as_u64().unwrap_or(0);
    assert!(steps_of("openacc_astazero (ACC)") > 1000);
    assert!(steps_of("openacc_astazero (human)") > 1000);
    assert_eq!(steps_of("ngsim_i80_emd_durraniu (ACC)"), 0);
    let f = file.to_str().unwrap();
    let one = audit(&["--file", f], "one.json");
    assert_eq!(
        one["all"], whole["by_source"]["ngsim_i80_emd_durraniu (human)"],
        "the file alone is its source's row"
    );
    let (c_default, steps) = changed(&one);
    assert!(steps > 1000, "{steps} steps judged");
    let (c_lax, s_lax) = changed(&audit(&["--file", f, "--min-gap", "0.5"], "lax.json"));
    let (c_strict, s_strict) = changed(&audit(&["--file", f, "--min-gap", "10"], "strict.json"));
    assert_eq!(
        (s_lax, s_strict),
        (steps, steps),
        "the same steps are judged"
    );
    assert!(
        c_lax <= c_default && c_default < c_strict,
        "changed steps: minGap 0.5 m {c_lax}, 2.5 m {c_default}, 10 m {c_strict}"
    );
    let bad = platoon(&["safety-audit", "--file", f, "--dt", "0"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--dt 0"));
}
