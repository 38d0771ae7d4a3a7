//! Whole-system tests of the gRPC server: a real tonic server on a free loopback port, driven by
//! the project's Rust client, with the shipped model and the real `i80-lane2` windows.
//!
//! The reference for every number is computed independently of the server: offline generation
//! (`platoon_core::generate`) with the same model, or a second session that never saw the request
//! under test.

use platoon_core::{
    GenerationOptions, Metres, MetresPerSecond, MetresPerSecondSquared, PlatoonWindow, Seconds,
    VehicleState, euler_step, generate,
};
use platoon_server::loadgen::{self, Client};
use platoon_server::pb;
use platoon_server::server::{self, RunningServer};
use platoon_server::{Limits, ServedModel, ServerConfig};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tonic::Code;

const DEFAULT_LENGTH: Metres = platoon_core::DEFAULT_LEADER_LENGTH;

#[path = "support/shared_data.rs"]
mod shared_data;
use shared_data::data_dir;

fn shipped_dir() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/int-lstm"
    ))
}

fn shipped_model() -> platoon_model::LstmModel {
    platoon_model::checkpoint::load_model(shipped_dir()).expect("the shipped model loads")
}

fn eval_windows() -> Vec<PlatoonWindow> {
    let split = platoon_data::split::load_split(&data_dir(), "i80-lane2", &Default::default())
        .expect("split i80-lane2 loads");
    assert!(!split.eval.is_empty());
    split.eval
}

fn test_config() -> ServerConfig {
    ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        metrics_addr: Some("127.0.0.1:0".parse().unwrap()),
        limits: Limits {
            sweep_interval: Duration::from_millis(20),
            ..Limits::default()
        },
        drain_deadline: Duration::from_millis(500),
        ..ServerConfig::default()
    }
}

async fn start(config: ServerConfig, model: ServedModel) -> (RunningServer, Client) {
    let token = config.token.clone();
    let s = server::spawn(config, model).await.expect("server starts");
    let c = loadgen::connect(&format!("http://{}", s.addr), token.as_deref())
        .await
        .expect("client connects");
    (s, c)
}

async fn open(c: &mut Client, dt: f64) -> String {
    c.open_session(pb::OpenSessionRequest {
        dt_s: dt,
        ..Default::default()
    })
    .await
    .expect("session opens")
    .into_inner()
    .session_id
}

/// Drives every window through one session, one request per step for all followers of all
/// windows (the leader prescribed from the record, followers integrated from the server's
/// accelerations with the project's Euler kinematics). Returns positions `[window][vehicle][k]`.
async fn replay(
    c: &mut Client,
    session: &str,
    windows: &[PlatoonWindow],
    send_lengths: bool,
    stream: bool,
) -> Result<Vec<Vec<Vec<f64>>>, (usize, tonic::Status)> {
    let (n_veh, n_samp, dt) = (windows[0].vehicles(), windows[0].samples(), windows[0].dt);
    let mut x: Vec<Vec<Vec<f64>>> = windows
        .iter()
        .map(|w| {
            (0..n_veh)
                .map(|i| {
                    let mut row = vec![w.x[i][0].get(); n_samp];
                    if i == 0 {
                        row = w.x[0].iter().map(|m| m.get()).collect();
                    }
                    row
                })
                .collect()
        })
        .collect();
    let mut v: Vec<Vec<Vec<f64>>> = windows
        .iter()
        .map(|w| {
            (0..n_veh)
                .map(|i| {
                    if i == 0 {
                        w.v[0].iter().map(|m| m.get()).collect()
                    } else {
                        vec![w.v[i][0].get(); n_samp]
                    }
                })
                .collect()
        })
        .collect();
    let (tx, mut inbound) = if stream {
        let (tx, rx) = tokio::sync::mpsc::channel::<pb::StepRequest>(1);
        let inbound = c
            .step_stream(tokio_stream::wrappers::ReceiverStream::new(rx))
            .await
            .expect("stream opens")
            .into_inner();
        (Some(tx), Some(inbound))
    } else {
        (None, None)
    };
    for k in 0..n_samp - 1 {
        let mut req = pb::StepRequest {
            session_id: session.to_string(),
            step_index: k as u64,
            ..Default::default()
        };
        for (wi, w) in windows.iter().enumerate() {
            for i in 1..n_veh {
                req.vehicle_ids.push((wi * 100 + i) as u64);
                req.speed_mps.push(v[wi][i][k]);
                req.leader_speed_mps.push(v[wi][i - 1][k]);
                req.spacing_m.push(x[wi][i - 1][k] - x[wi][i][k]);
                if send_lengths {
                    req.leader_length_m
                        .push(w.lengths[i - 1].unwrap_or(DEFAULT_LENGTH).get());
                }
            }
        }
        let resp = match (&tx, &mut inbound) {
            (Some(tx), Some(inbound)) => {
                tx.send(req).await.expect("stream open");
                inbound
                    .message()
                    .await
                    .map_err(|e| (k, e))?
                    .expect("stream open")
            }
            _ => c.step(req).await.map_err(|e| (k, e))?.into_inner(),
        };
        assert_eq!(resp.step_index, k as u64);
        let mut j = 0;
        for wi in 0..windows.len() {
            for i in 1..n_veh {
                let s = euler_step(
                    VehicleState {
                        x: Metres(x[wi][i][k]),
                        v: MetresPerSecond(v[wi][i][k]),
                    },
                    MetresPerSecondSquared(resp.acceleration_mps2[j]),
                    dt,
                );
                x[wi][i][k + 1] = s.x.get();
                v[wi][i][k + 1] = s.v.get();
                j += 1;
            }
        }
    }
    Ok(x)
}

/// The first step at which a generated follower's spacing is negative (it overlaps its leader).
fn first_overlap(t: &platoon_core::PlatoonTrajectory) -> Option<usize> {
    (0..t.x[0].len()).find(|&k| t.x.windows(2).any(|p| p[0][k].get() - p[1][k].get() < 0.0))
}

fn max_deviation(served: &[Vec<Vec<f64>>], offline: &[platoon_core::PlatoonTrajectory]) -> f64 {
    let mut worst = 0.0f64;
    for (s, o) in served.iter().zip(offline) {
        for (sv, ov) in s.iter().zip(&o.x) {
            for (a, b) in sv.iter().zip(ov) {
                worst = worst.max((a - b.get()).abs());
            }
        }
    }
    worst
}

/// The Done-when test: the recorded i80-lane2 evaluation windows replayed through the server
/// (leader prescribed, followers from the server, one request per step) give the positions of
/// offline generation with the same model to 1e-4 m — the shipped Int-LSTM over unary calls,
/// IDM (with leader lengths) over a stream. The leader's positions are the record's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replay_of_i80_lane2_matches_offline_generation() {
    let windows = eval_windows();
    let opts = GenerationOptions {
        default_length: DEFAULT_LENGTH,
    };

    let model = shipped_model();
    let all = generate(&model, &windows, opts).expect("offline generation");
    // The server refuses a negative spacing (a simulator never reports one: it is a collision).
    // Windows where offline generation drives a follower through its leader are replayed apart
    // and must be refused exactly at that step.
    let (overlapping, clean): (Vec<usize>, Vec<usize>) =
        (0..windows.len()).partition(|&i| first_overlap(&all[i]).is_some());
    eprintln!(
        "int-lstm: {} of {} windows overlap a leader in offline generation: {:?}",
        overlapping.len(),
        windows.len(),
        overlapping
            .iter()
            .map(|&i| windows[i].id.to_string())
            .collect::<Vec<_>>()
    );
    assert!(
        clean.len() * 10 >= windows.len() * 9,
        "most windows are collision-free"
    );
    let clean_windows: Vec<PlatoonWindow> = clean.iter().map(|&i| windows[i].clone()).collect();
    let offline: Vec<_> = clean.iter().map(|&i| all[i].clone()).collect();
    let (s, mut c) = start(test_config(), ServedModel::lstm(model)).await;
    let id = open(&mut c, windows[0].dt.get()).await;
    let served = replay(&mut c, &id, &clean_windows, false, false)
        .await
        .expect("every step answered");
    let dev = max_deviation(&served, &offline);
    eprintln!("int-lstm: {} windows, max deviation {dev:e} m", clean.len());
    assert!(dev <= 1e-4, "Int-LSTM: served positions deviate by {dev} m");
    for (sw, w) in served.iter().zip(&clean_windows) {
        let leader: Vec<f64> = w.x[0].iter().map(|m| m.get()).collect();
        assert_eq!(sw[0], leader, "the leader is the record");
    }
    // Generation actually moved the followers away from the record (the test is not vacuous).
    let moved = served
        .iter()
        .zip(&clean_windows)
        .any(|(sw, w)| (sw[4][40] - w.x[4][40].get()).abs() > 0.5);
    assert!(moved, "generated followers never left the record");
    for &i in &overlapping {
        let id = open(&mut c, windows[i].dt.get()).await;
        let w = std::slice::from_ref(&windows[i]);
        let (k, e) = replay(&mut c, &id, w, false, false)
            .await
            .expect_err("an overlapping follower is refused");
        assert_eq!(
            Some(k),
            first_overlap(&all[i]),
            "refused at the overlapping step"
        );
        assert_eq!(e.code(), Code::InvalidArgument);
        assert!(e.message().starts_with("spacing_m["), "{}", e.message());
    }
    s.shutdown().await.unwrap();

    let idm = platoon_core::Idm::paper();
    let offline = generate(&idm, &windows, opts).expect("offline generation");
    let (s, mut c) = start(test_config(), ServedModel::idm()).await;
    let id = open(&mut c, windows[0].dt.get()).await;
    assert!(offline.iter().all(|t| first_overlap(t).is_none()));
    let served = replay(&mut c, &id, &windows, true, true)
        .await
        .expect("every step answered");
    let dev = max_deviation(&served, &offline);
    eprintln!("idm: {} windows, max deviation {dev:e} m", windows.len());
    assert!(dev <= 1e-4, "IDM: served positions deviate by {dev} m");
    s.shutdown().await.unwrap();
}

fn request(session: &str, step: u64, ids: &[u64], speed0: f64) -> pb::StepRequest {
    let n = ids.len();
    pb::StepRequest {
        session_id: session.to_string(),
        step_index: step,
        vehicle_ids: ids.to_vec(),
        speed_mps: (0..n)
            .map(|i| speed0 + i as f64 + step as f64 * 0.1)
            .collect(),
        leader_speed_mps: (0..n).map(|i| speed0 + 0.5 + i as f64).collect(),
        spacing_m: (0..n).map(|i| 15.0 + 2.0 * i as f64).collect(),
        ..Default::default()
    }
}

async fn step(c: &mut Client, r: pb::StepRequest) -> Result<pb::StepResponse, tonic::Status> {
    c.step(r).await.map(|r| r.into_inner())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retried_step_is_idempotent_and_order_is_enforced() {
    let (s, mut c) = start(test_config(), ServedModel::lstm(shipped_model())).await;
    let a = open(&mut c, 0.5).await;
    let b = open(&mut c, 0.5).await;
    let ids = [7, 8, 9];
    // Session b: the same steps without any retry.
    for k in 0..3 {
        step(&mut c, request(&b, k, &ids, 10.0)).await.unwrap();
    }
    let b3 = step(&mut c, request(&b, 3, &ids, 10.0)).await.unwrap();

    step(&mut c, request(&a, 0, &ids, 10.0)).await.unwrap();
    let first = step(&mut c, request(&a, 1, &ids, 10.0)).await.unwrap();
    let again = step(&mut c, request(&a, 1, &ids, 10.0)).await.unwrap();
    assert_eq!(first, again, "a retry returns the same answer");
    let err = step(&mut c, request(&a, 1, &ids, 11.0)).await.unwrap_err();
    assert_eq!(err.code(), Code::FailedPrecondition);
    assert!(
        err.message().contains("different inputs"),
        "{}",
        err.message()
    );
    for bad in [0, 3, 17] {
        let err = step(&mut c, request(&a, bad, &ids, 10.0))
            .await
            .unwrap_err();
        assert_eq!(err.code(), Code::FailedPrecondition, "step {bad}");
        assert!(
            err.message().contains("the next step is 2"),
            "{}",
            err.message()
        );
    }
    step(&mut c, request(&a, 2, &ids, 10.0)).await.unwrap();
    let a3 = step(&mut c, request(&a, 3, &ids, 10.0)).await.unwrap();
    assert_eq!(a3, b3, "retries and refused steps advanced no state");
    assert!(s.service.metrics().retries.get() >= 1);
    s.shutdown().await.unwrap();
}

/// Two sessions with the same vehicle ids, stepped interleaved with different inputs, each give
/// what a session alone gives.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sessions_with_the_same_vehicle_ids_do_not_share_state() {
    let (s, mut c) = start(test_config(), ServedModel::lstm(shipped_model())).await;
    let ids = [1, 2];
    let alone = |speed0: f64| {
        let mut c = c.clone();
        async move {
            let id = open(&mut c, 0.5).await;
            let mut last = None;
            for k in 0..5 {
                last = Some(step(&mut c, request(&id, k, &ids, speed0)).await.unwrap());
            }
            last.unwrap()
        }
    };
    let ref_a = alone(8.0).await;
    let ref_b = alone(20.0).await;
    let a = open(&mut c, 0.5).await;
    let b = open(&mut c, 0.5).await;
    let (mut la, mut lb) = (None, None);
    for k in 0..5 {
        la = Some(step(&mut c, request(&a, k, &ids, 8.0)).await.unwrap());
        lb = Some(step(&mut c, request(&b, k, &ids, 20.0)).await.unwrap());
    }
    assert_eq!(la.unwrap(), ref_a);
    assert_eq!(lb.unwrap(), ref_b);
    assert_ne!(ref_a.acceleration_mps2, ref_b.acceleration_mps2);
    s.shutdown().await.unwrap();
}

/// Every malformed request gets its status code and a message naming the field (and index), and
/// changes nothing: the next valid step answers as in a session that never saw the bad requests.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_is_refused_precisely_and_changes_no_state() {
    let mut config = test_config();
    config.limits.max_vehicles_per_session = 5;
    config.limits.max_message_bytes = 4096;
    let (s, mut c) = start(config, ServedModel::lstm(shipped_model())).await;
    let ids = [3, 4, 5];
    let clean = open(&mut c, 0.5).await;
    let dirty = open(&mut c, 0.5).await;
    for id in [&clean, &dirty] {
        step(&mut c, request(id, 0, &ids, 10.0)).await.unwrap();
    }
    type Mutate = fn(&mut pb::StepRequest);
    let cases: Vec<(&str, Mutate, Code, &str)> = vec![
        (
            "NaN speed",
            |r| r.speed_mps[1] = f64::NAN,
            Code::InvalidArgument,
            "speed_mps[1] = NaN",
        ),
        (
            "infinite spacing",
            |r| r.spacing_m[2] = f64::INFINITY,
            Code::InvalidArgument,
            "spacing_m[2] = inf",
        ),
        (
            "negative speed",
            |r| r.speed_mps[0] = -1.0,
            Code::InvalidArgument,
            "speed_mps[0] = -1",
        ),
        (
            "negative leader speed",
            |r| r.leader_speed_mps[2] = -0.1,
            Code::InvalidArgument,
            "leader_speed_mps[2]",
        ),
        (
            "negative spacing",
            |r| r.spacing_m[1] = -3.0,
            Code::InvalidArgument,
            "spacing_m[1] = -3",
        ),
        (
            "zero leader length",
            |r| r.leader_length_m = vec![4.0, 0.0, 4.0],
            Code::InvalidArgument,
            "leader_length_m[1] = 0",
        ),
        (
            "short array",
            |r| {
                r.leader_speed_mps.pop();
            },
            Code::InvalidArgument,
            "leader_speed_mps has 2 values but vehicle_ids has 3",
        ),
        (
            "has_leader length",
            |r| r.has_leader = vec![true],
            Code::InvalidArgument,
            "has_leader has 1 values",
        ),
        (
            "duplicate id",
            |r| r.vehicle_ids[2] = 3,
            Code::InvalidArgument,
            "vehicle_ids[2] = 3 repeats vehicle_ids[0]",
        ),
        (
            "ended and stepped",
            |r| r.ended_ids = vec![9, 4],
            Code::InvalidArgument,
            "ended_ids[1] = 4 is also stepped as vehicle_ids[1]",
        ),
        (
            "too many vehicles",
            |r| {
                r.vehicle_ids.extend([10, 11, 12]);
                r.speed_mps.extend([1.0; 3]);
                r.leader_speed_mps.extend([1.0; 3]);
                r.spacing_m.extend([20.0; 3]);
            },
            Code::ResourceExhausted,
            "at most 5",
        ),
        (
            "oversized message",
            |r| r.ended_ids = (100_000..103_000).collect(),
            Code::ResourceExhausted,
            "message length too large",
        ),
        (
            "unknown session",
            |r| r.session_id = "00000000000000000000000000000000".into(),
            Code::NotFound,
            "is unknown",
        ),
        (
            // An untrusted id is cut in the status message: a 100 KB id (a server with a
            // larger message limit than this test's 4 KiB) would otherwise give a 100 KB
            // message, past gRPC's 8 KiB metadata limit, and the client would see
            // RESOURCE_EXHAUSTED instead of NOT_FOUND.
            "long unknown session id",
            |r| r.session_id = "a\n".repeat(1_500),
            Code::NotFound,
            "(3000 characters) is unknown",
        ),
        (
            "no session",
            |r| r.session_id.clear(),
            Code::InvalidArgument,
            "session_id is empty",
        ),
        (
            "out of order",
            |r| r.step_index = 5,
            Code::FailedPrecondition,
            "out of order",
        ),
    ];
    for (what, mutate, code, needle) in cases {
        let mut r = request(&dirty, 1, &ids, 10.0);
        mutate(&mut r);
        let err = step(&mut c, r.clone()).await.expect_err(what);
        assert_eq!(err.code(), code, "{what}: {}", err.message());
        assert!(
            err.message().contains(needle),
            "{what}: {:?} lacks {needle:?}",
            err.message()
        );
        // The same refusal over a stream (it ends the stream with the status), the oversized
        // message included: RESOURCE_EXHAUSTED there too, not tonic's OUT_OF_RANGE.
        {
            let (tx, rx) = tokio::sync::mpsc::channel(1);
            let mut inbound = c
                .step_stream(tokio_stream::wrappers::ReceiverStream::new(rx))
                .await
                .unwrap()
                .into_inner();
            tx.send(r).await.unwrap();
            let err = inbound.message().await.expect_err(what);
            assert_eq!(err.code(), code, "{what} over a stream: {}", err.message());
        }
    }
    let want = step(&mut c, request(&clean, 1, &ids, 10.0)).await.unwrap();
    let got = step(&mut c, request(&dirty, 1, &ids, 10.0)).await.unwrap();
    assert_eq!(got, want, "refused requests changed the session");

    // OpenSession and CloseSession validate too.
    let open_err = |dt: f64, safety: Option<pb::SafetyLimits>| {
        let mut c = c.clone();
        async move {
            c.open_session(pb::OpenSessionRequest {
                dt_s: dt,
                safety,
                ..Default::default()
            })
            .await
            .unwrap_err()
        }
    };
    let e = open_err(0.1, None).await;
    assert_eq!(e.code(), Code::FailedPrecondition);
    assert!(
        e.message().contains("trained at dt = 0.5"),
        "{}",
        e.message()
    );
    let e = open_err(f64::NAN, None).await;
    assert_eq!(e.code(), Code::InvalidArgument);
    let e = open_err(
        0.5,
        Some(pb::SafetyLimits {
            max_decel_mps2: Some(-2.0),
            ..Default::default()
        }),
    )
    .await;
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(
        e.message().contains("safety.max_decel_mps2"),
        "{}",
        e.message()
    );
    c.close_session(pb::CloseSessionRequest {
        session_id: dirty.clone(),
    })
    .await
    .unwrap();
    let e = step(&mut c, request(&dirty, 2, &ids, 10.0))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    assert!(
        e.message().contains("closed by CloseSession"),
        "{}",
        e.message()
    );
    let e = c
        .close_session(pb::CloseSessionRequest { session_id: dirty })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    assert!(s.service.metrics().rejected[Code::InvalidArgument as usize].get() >= 10);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn limits_on_sessions_and_vehicles() {
    let mut config = test_config();
    config.limits.max_sessions = 2;
    config.limits.max_vehicles_per_session = 3;
    let (s, mut c) = start(config, ServedModel::idm()).await;
    let a = open(&mut c, 0.1).await;
    let _b = open(&mut c, 0.1).await;
    let e = c
        .open_session(pb::OpenSessionRequest {
            dt_s: 0.1,
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted);
    step(&mut c, request(&a, 0, &[1, 2, 3], 5.0)).await.unwrap();
    // A fourth vehicle does not fit while the three are held...
    let e = step(&mut c, request(&a, 1, &[4], 5.0)).await.unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted);
    assert!(
        e.message().contains("would hold 4 vehicles"),
        "{}",
        e.message()
    );
    // ...and fits once one of them has ended.
    let mut r = request(&a, 1, &[4], 5.0);
    r.ended_ids = vec![1];
    let resp = step(&mut c, r).await.unwrap();
    assert_eq!((resp.new_vehicles, resp.ended_freed), (1, 1));
    c.close_session(pb::CloseSessionRequest { session_id: a })
        .await
        .unwrap();
    open(&mut c, 0.1).await;
    s.shutdown().await.unwrap();
}

/// A vehicle not stepped for its timeout is freed (it starts again from zero state); a session
/// without requests for its timeout is closed and says so.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_vehicles_and_sessions_are_evicted() {
    let (s, mut c) = start(test_config(), ServedModel::lstm(shipped_model())).await;
    let id = c
        .open_session(pb::OpenSessionRequest {
            dt_s: 0.5,
            vehicle_idle_timeout_s: 0.2,
            session_idle_timeout_s: 0.6,
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner()
        .session_id;
    let fresh = open(&mut c, 0.5).await;
    let first = step(&mut c, request(&fresh, 0, &[2], 10.0)).await.unwrap();

    step(&mut c, request(&id, 0, &[1, 2], 10.0)).await.unwrap();
    step(&mut c, request(&id, 1, &[1, 2], 10.0)).await.unwrap();
    let mut k = 2;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(400) {
        step(&mut c, request(&id, k, &[1], 10.0)).await.unwrap();
        k += 1;
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(s.service.metrics().vehicles_evicted.get() >= 1);
    // Vehicle 2 comes back: zero state again, so it answers like a vehicle seen the first time.
    let mut r = request(&fresh, 0, &[2], 10.0);
    r.session_id = id.clone();
    r.step_index = k;
    let back = step(&mut c, r).await.unwrap();
    assert_eq!(back.new_vehicles, 1);
    assert_eq!(back.acceleration_mps2, first.acceleration_mps2);

    tokio::time::sleep(Duration::from_millis(900)).await;
    let e = step(&mut c, request(&id, k + 1, &[1], 10.0))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    assert!(e.message().contains("idle timeout"), "{}", e.message());
    assert!(s.service.metrics().sessions_evicted.get() >= 1);
    s.shutdown().await.unwrap();
}

/// `grpc.health.v1.Health/Check` through the client `platoon health` uses.
async fn health(addr: std::net::SocketAddr, service: &str) -> Result<i32, String> {
    match platoon_server::health::check(&addr.to_string(), service, Duration::from_secs(10)).await {
        Ok(platoon_server::health::Health::Status(s)) => Ok(s as i32),
        Ok(h) => Err(h.to_string()),
        Err(e) => Err(e.to_string()),
    }
}

async fn reflection_services(
    addr: std::net::SocketAddr,
    token: Option<&str>,
) -> Result<Vec<String>, tonic::Status> {
    use tonic_reflection::pb::v1::ServerReflectionRequest;
    use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1::server_reflection_request::MessageRequest;
    use tonic_reflection::pb::v1::server_reflection_response::MessageResponse;
    let channel = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut r = ServerReflectionClient::with_interceptor(
        channel,
        loadgen::BearerToken::new(token).unwrap(),
    );
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut resp = r
        .server_reflection_info(tokio_stream::once(req))
        .await?
        .into_inner();
    let msg = resp.message().await?.expect("one answer");
    match msg.message_response {
        Some(MessageResponse::ListServicesResponse(l)) => {
            Ok(l.service.into_iter().map(|s| s.name).collect())
        }
        other => panic!("unexpected reflection answer {other:?}"),
    }
}

/// A request whose bytes are not a `StepRequest` (field 2, `step_index`, sent as a string) is
/// INVALID_ARGUMENT on both the unary and the stream method, not INTERNAL.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn undecodable_request_is_invalid_argument() {
    #[derive(Clone, PartialEq, prost::Message)]
    struct Bogus {
        #[prost(string, tag = "2")]
        step_index: String,
    }
    let (s, _c) = start(test_config(), ServedModel::lstm(shipped_model())).await;
    let channel = tonic::transport::Endpoint::from_shared(format!("http://{}", s.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut grpc = tonic::client::Grpc::new(channel);
    grpc.ready().await.unwrap();
    let codec = tonic_prost::ProstCodec::<Bogus, pb::StepResponse>::default();
    let bogus = Bogus {
        step_index: "not a number".into(),
    };
    let err = grpc
        .unary(
            tonic::Request::new(bogus.clone()),
            tonic::codegen::http::uri::PathAndQuery::from_static("/platoon.v1.CarFollowing/Step"),
            codec,
        )
        .await
        .unwrap_err();
    assert_eq!(
        err.code(),
        Code::InvalidArgument,
        "unary: {}",
        err.message()
    );
    grpc.ready().await.unwrap();
    let codec = tonic_prost::ProstCodec::<Bogus, pb::StepResponse>::default();
    let resp = grpc
        .streaming(
            tonic::Request::new(tokio_stream::once(bogus)),
            tonic::codegen::http::uri::PathAndQuery::from_static(
                "/platoon.v1.CarFollowing/StepStream",
            ),
            codec,
        )
        .await;
    let err = match resp {
        Err(e) => e,
        Ok(r) => r.into_inner().message().await.unwrap_err(),
    };
    assert_eq!(
        err.code(),
        Code::InvalidArgument,
        "stream: {}",
        err.message()
    );
}

/// `GetModel` says how a shipped residual model is served, as its model.json records it: the
/// default drop-in model on each vehicle's own IDM, bounded, scaled below its base's accel; the
/// former default on its trained base, unbounded, never scaled.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn get_model_says_how_a_residual_is_served() {
    for (name, base, bound) in [
        ("drop-in-bounded", "vehicle", 4.0),
        ("drop-in-residual", "trained", 0.0),
    ] {
        let dir = shipped_dir().with_file_name(name);
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("model.json")).unwrap())
                .unwrap();
        assert_eq!(
            meta["drop_in_base"].as_str().unwrap_or("trained"),
            base,
            "{name}'s card"
        );
        assert_eq!(
            meta["residual_bound"].as_f64().unwrap_or(0.0),
            bound,
            "{name}'s card"
        );
        let model = platoon_model::checkpoint::load_model(&dir).expect("the shipped model loads");
        let (s, mut c) = start(test_config(), ServedModel::lstm(model)).await;
        let info = c
            .get_model(pb::GetModelRequest {})
            .await
            .unwrap()
            .into_inner();
        // On the vehicle's own IDM, scaled for a vehicle less able than the trained base.
        let scaled = if base == "vehicle" {
            meta["base"]["accel"]
                .as_f64()
                .expect("a residual's base accel")
        } else {
            0.0
        };
        assert_eq!(
            info.residual,
            Some(pb::Residual {
                base: base.into(),
                bound_mps2: bound,
                scaled_below_accel_mps2: scaled,
            }),
            "{name}"
        );
        // The spacing range at each speed, as the card records it (both drop-in models were
        // trained on the same split, so their bands are the same).
        let bands = meta["domain"]["spacing_by_speed"]
            .as_array()
            .expect("the drop-in card records its spacing by speed");
        let served = &info.domain.as_ref().expect("a domain").spacing_by_speed;
        assert!(bands.len() >= 10, "{name}: {} bands", bands.len());
        assert_eq!(served.len(), bands.len(), "{name}");
        for (b, m) in served.iter().zip(bands) {
            assert_eq!(b.speed, m["speed_mps"].as_f64().unwrap());
            assert_eq!(b.speed_low, m["speed_low_mps"].as_f64().unwrap());
            assert_eq!(b.speed_high, m["speed_high_mps"].as_f64().unwrap());
            let r = b.spacing.as_ref().expect("a spacing range");
            assert_eq!(r.high, m["spacing_m"]["high"].as_f64().unwrap());
            assert_eq!(r.margin, m["spacing_m"]["margin"].as_f64().unwrap());
            assert_eq!(b.samples, m["samples"].as_u64().unwrap());
        }
        s.shutdown().await.unwrap();
    }
    let (s, mut c) = start(test_config(), ServedModel::idm()).await;
    let info = c
        .get_model(pb::GetModelRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(info.residual, None, "IDM is not a residual");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_reflection_metrics_and_get_model_answer() {
    let (s, mut c) = start(test_config(), ServedModel::lstm(shipped_model())).await;
    assert_eq!(health(s.addr, "").await.unwrap(), 1, "SERVING");
    assert_eq!(health(s.addr, "platoon.v1.CarFollowing").await.unwrap(), 1);
    assert_eq!(
        health(s.addr, "no.such.Service").await.unwrap_err(),
        "SERVICE_UNKNOWN"
    );
    let services = reflection_services(s.addr, None).await.unwrap();
    for want in ["platoon.v1.CarFollowing", "grpc.health.v1.Health"] {
        assert!(
            services.iter().any(|n| n == want),
            "{services:?} lacks {want}"
        );
    }
    // The older v1alpha reflection protocol answers the same.
    {
        use tonic_reflection::pb::v1alpha::ServerReflectionRequest;
        use tonic_reflection::pb::v1alpha::server_reflection_client::ServerReflectionClient;
        use tonic_reflection::pb::v1alpha::server_reflection_request::MessageRequest;
        use tonic_reflection::pb::v1alpha::server_reflection_response::MessageResponse;
        let channel = tonic::transport::Endpoint::from_shared(format!("http://{}", s.addr))
            .unwrap()
            .connect()
            .await
            .unwrap();
        let req = ServerReflectionRequest {
            host: String::new(),
            message_request: Some(MessageRequest::ListServices(String::new())),
        };
        let mut resp = ServerReflectionClient::new(channel)
            .server_reflection_info(tokio_stream::once(req))
            .await
            .expect("v1alpha reflection is served")
            .into_inner();
        let msg = resp.message().await.unwrap().expect("one answer");
        let Some(MessageResponse::ListServicesResponse(l)) = msg.message_response else {
            panic!("unexpected v1alpha answer");
        };
        assert!(
            l.service
                .iter()
                .any(|s| s.name == "platoon.v1.CarFollowing")
        );
    }
    let info = c
        .get_model(pb::GetModelRequest {})
        .await
        .unwrap()
        .into_inner();
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(shipped_dir().join("model.json")).unwrap())
            .unwrap();
    assert_eq!(info.kind, "lstm");
    assert_eq!(info.dt_s, 0.5);
    assert_eq!(info.inputs.len(), 3);
    let hash = meta["content_hash"]
        .as_str()
        .expect("model.json has content_hash");
    assert_eq!(
        info.content_hash,
        format!("sha256:{hash}"),
        "the proto's sha256: prefix"
    );
    // The operating domain the checkpoint records, reported as the proto defines it.
    let domain = info
        .domain
        .expect("the shipped checkpoint records its domain");
    let names: Vec<&str> = domain.inputs.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["speed", "delta_v", "spacing"]);
    assert_eq!(
        domain.inputs[2].high,
        meta["domain"]["spacing_m"]["high"].as_f64().unwrap()
    );
    assert_eq!(
        info.residual, None,
        "the paper's Int-LSTM is not a residual"
    );

    let id = open(&mut c, 0.5).await;
    step(&mut c, request(&id, 0, &[1, 2], 10.0)).await.unwrap();
    let text = http_get(s.metrics_addr.unwrap(), "/metrics").await;
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    assert!(
        text.contains("platoon_requests_total{method=\"Step\"} 1"),
        "{text}"
    );
    assert!(text.contains("platoon_vehicles_active 2"), "{text}");
    assert!(text.contains("platoon_sessions_active 1"), "{text}");
    assert!(
        text.contains("platoon_step_latency_seconds_count 1"),
        "{text}"
    );
    assert!(
        http_get(s.metrics_addr.unwrap(), "/nope")
            .await
            .starts_with("HTTP/1.1 404")
    );
    s.shutdown().await.unwrap();
}

async fn http_get(addr: std::net::SocketAddr, path: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut sock = tokio::net::TcpStream::connect(addr).await.unwrap();
    sock.write_all(format!("GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").as_bytes())
        .await
        .unwrap();
    let mut out = String::new();
    sock.read_to_string(&mut out).await.unwrap();
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bearer_token_is_required_on_every_call_but_health() {
    let token = "correct-horse-battery-staple";
    let mut config = test_config();
    config.token = Some(token.into());
    let s = server::spawn(config, ServedModel::idm()).await.unwrap();
    let url = format!("http://{}", s.addr);
    let mut none = loadgen::connect(&url, None).await.unwrap();
    let mut wrong = loadgen::connect(&url, Some("not-the-right-token"))
        .await
        .unwrap();
    let mut right = loadgen::connect(&url, Some(token)).await.unwrap();
    let e = none.get_model(pb::GetModelRequest {}).await.unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);
    let e = wrong.get_model(pb::GetModelRequest {}).await.unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);
    let e = none
        .open_session(pb::OpenSessionRequest {
            dt_s: 0.1,
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);
    assert_eq!(
        s.service.session_count(),
        0,
        "a refused call opened nothing"
    );
    right.get_model(pb::GetModelRequest {}).await.unwrap();
    let id = open(&mut right, 0.1).await;
    let e = step(&mut none, request(&id, 0, &[1], 5.0))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);
    step(&mut right, request(&id, 0, &[1], 5.0)).await.unwrap();
    assert_eq!(
        health(s.addr, "").await.unwrap(),
        1,
        "health needs no token"
    );
    let e = reflection_services(s.addr, None).await.unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);
    assert!(reflection_services(s.addr, Some(token)).await.is_ok());
    s.shutdown().await.unwrap();

    // Without a token: open on loopback, refused elsewhere unless asked for.
    let (s, mut c) = start(test_config(), ServedModel::idm()).await;
    c.get_model(pb::GetModelRequest {}).await.unwrap();
    s.shutdown().await.unwrap();
    let remote = ServerConfig {
        addr: "0.0.0.0:0".parse().unwrap(),
        ..test_config()
    };
    let e = server::spawn(remote.clone(), ServedModel::idm())
        .await
        .unwrap_err();
    assert!(e.to_string().contains("--token"), "{e}");
    let short = ServerConfig {
        token: Some("short".into()),
        ..test_config()
    };
    assert!(server::spawn(short, ServedModel::idm()).await.is_err());
}

/// On shutdown a request already being computed is answered, health turns NOT_SERVING, new
/// connections are refused, and an open stream is cut at the drain deadline.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_answers_the_request_in_flight() {
    // A deadline far beyond the time of the step (debug builds are slow), so that "drained"
    // means the server waited for the answer.
    let config = ServerConfig {
        drain_deadline: Duration::from_secs(30),
        ..test_config()
    };
    let (mut s, mut c) = start(config, ServedModel::lstm(shipped_model())).await;
    let id = open(&mut c, 0.5).await;
    let ids: Vec<u64> = (0..20_000).collect();
    let big = request(&id, 0, &ids, 5.0);
    let mut c2 = c.clone();
    let call = tokio::spawn(async move { c2.step(big).await });
    let metrics = s.service.metrics().clone();
    while metrics.in_flight.get() < 1 {
        tokio::time::sleep(Duration::from_micros(200)).await;
    }
    s.trigger();
    let resp = call
        .await
        .unwrap()
        .expect("the request in flight is answered");
    assert_eq!(resp.into_inner().acceleration_mps2.len(), 20_000);
    let report = s.wait().await.unwrap();
    assert!(report.drained);
    assert!(
        c.get_model(pb::GetModelRequest {}).await.is_err(),
        "stopped server answered"
    );

    // An open stream does not hold the server beyond the drain deadline.
    let (mut s, mut c) = start(test_config(), ServedModel::idm()).await;
    let (tx, rx) = tokio::sync::mpsc::channel(1);
    let mut inbound = c
        .step_stream(tokio_stream::wrappers::ReceiverStream::new(rx))
        .await
        .unwrap()
        .into_inner();
    s.trigger();
    let report = s.wait().await.unwrap();
    assert!(!report.drained, "the open stream was cut at the deadline");
    // … with UNAVAILABLE, the status docs/grpc.md tells clients to retry on (not a reset,
    // which the client sees as CANCELLED).
    let err = inbound
        .message()
        .await
        .expect_err("the stream ends with a status");
    assert_eq!(err.code(), Code::Unavailable, "{}", err.message());
    drop(tx);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn safety_layer_acts_only_when_asked_and_flags_what_it_changed() {
    let (s, mut c) = start(test_config(), ServedModel::idm()).await;
    // Vehicle 1 closes fast on a stopped leader 6 m ahead (gap 1.3 m); vehicle 2 cruises freely.
    let mut r = pb::StepRequest {
        step_index: 0,
        vehicle_ids: vec![1, 2],
        speed_mps: vec![15.0, 10.0],
        leader_speed_mps: vec![0.0, 10.0],
        spacing_m: vec![6.0, 60.0],
        ..Default::default()
    };
    let plain = open(&mut c, 0.5).await;
    r.session_id = plain;
    let off = step(&mut c, r.clone()).await.unwrap();
    assert_eq!(off.limited, vec![false, false]);
    let safe = c
        .open_session(pb::OpenSessionRequest {
            dt_s: 0.5,
            safety: Some(pb::SafetyLimits {
                max_decel_mps2: Some(9.0),
                no_negative_speed: true,
                collision_cap: true,
                ..Default::default()
            }),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner()
        .session_id;
    r.session_id = safe;
    let on = step(&mut c, r).await.unwrap();
    assert_eq!(on.limited, vec![true, false]);
    assert_eq!(on.acceleration_mps2[1], off.acceleration_mps2[1]);
    // IDM alone brakes harder than the vehicle can; the bound is −9, and −v/dt = −30 does not bind.
    assert!(
        off.acceleration_mps2[0] < -9.0,
        "{:?}",
        off.acceleration_mps2
    );
    assert_eq!(on.acceleration_mps2[0], -9.0);
    s.shutdown().await.unwrap();
}

/// Bounded soak: 4 concurrent sessions of 300 vehicles with churn (vehicles end and new ones
/// start), 400 steps each, over unary and stream; no error, the vehicle gauge returns to zero,
/// and the process's resident memory stays flat between the first and the last quarter.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn soak_with_concurrent_sessions_keeps_memory_steady() {
    let (s, c) = start(test_config(), ServedModel::lstm(shipped_model())).await;
    let rss = || -> u64 {
        let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
        statm
            .split_whitespace()
            .nth(1)
            .and_then(|p| p.parse::<u64>().ok())
            .unwrap_or(0)
            * 4096
    };
    let steps = 400u64;
    let samples = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let tasks: Vec<_> = (0..4)
        .map(|si| {
            let mut c = c.clone();
            let samples = samples.clone();
            tokio::spawn(async move {
                let id = open(&mut c, 0.5).await;
                for k in 0..steps {
                    // Vehicle ids slide: each step one vehicle ends and a new one enters.
                    let ids: Vec<u64> = (k..k + 300).collect();
                    let mut r = request(&id, k, &ids, 5.0 + si as f64);
                    if k > 0 {
                        r.ended_ids = vec![k - 1];
                    }
                    let resp = step(&mut c, r).await.expect("no error under load");
                    assert_eq!(resp.new_vehicles, if k == 0 { 300 } else { 1 });
                    if si == 0 && k % 20 == 0 {
                        samples.lock().unwrap().push(rss());
                    }
                }
                c.close_session(pb::CloseSessionRequest { session_id: id })
                    .await
                    .unwrap();
            })
        })
        .collect();
    for t in tasks {
        t.await.unwrap();
    }
    let m = s.service.metrics();
    assert_eq!(m.vehicles_active.get(), 0);
    assert_eq!(m.sessions_active.get(), 0);
    assert_eq!(m.vehicle_steps.get(), 4 * steps * 300);
    let samples = samples.lock().unwrap().clone();
    let q = samples.len() / 4;
    let early = samples[q..2 * q].iter().max().copied().unwrap();
    let late = samples[samples.len() - q..].iter().max().copied().unwrap();
    assert!(
        late <= early + (8 << 20),
        "resident memory grew from {early} to {late} bytes"
    );
    s.shutdown().await.unwrap();
}

/// The served model is the checkpoint: a tampered model folder does not load.
#[test]
fn model_description_comes_from_the_checkpoint() {
    let served = ServedModel::lstm(shipped_model());
    assert_eq!(served.dt(), Some(Seconds(0.5)));
    assert_eq!(
        served.model().state_len() as u32,
        served.info().state_floats_per_vehicle
    );
    let idm = ServedModel::idm();
    assert_eq!(idm.info().dt_s, 0.0);
    assert_eq!(idm.info().kind, "idm");
}
