//! A load generator: S sessions of N vehicles, each driven for K steps, unary or streaming, with
//! per-step round-trip latencies. Behind `platoon bench server`; also the Rust client that tests
//! and users can copy from. [`bare_step`] times the model step alone on the same inputs, the
//! floor under a round trip.

use crate::pb;
use crate::pb::car_following_client::CarFollowingClient;
use crate::served::DEFAULT_LEADER_LENGTH;
use platoon_core::{
    CarFollowingModel, FollowerInput, Metres, MetresPerSecond, MetresPerSecondSquared,
};
use std::time::{Duration, Instant};
use tonic::metadata::MetadataValue;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Channel, Endpoint};
use tonic::{Request, Status};

/// Adds `authorization: Bearer <token>` to every call when a token is set.
#[derive(Clone, Debug, Default)]
pub struct BearerToken(Option<MetadataValue<tonic::metadata::Ascii>>);

impl BearerToken {
    /// A token interceptor (`None` = add nothing).
    pub fn new(token: Option<&str>) -> Result<Self, Status> {
        token
            .map(|t| {
                format!("Bearer {t}")
                    .parse()
                    .map_err(|_| Status::invalid_argument("the token is not valid ASCII metadata"))
            })
            .transpose()
            .map(Self)
    }
}

impl tonic::service::Interceptor for BearerToken {
    fn call(&mut self, mut req: Request<()>) -> Result<Request<()>, Status> {
        if let Some(v) = &self.0 {
            req.metadata_mut().insert("authorization", v.clone());
        }
        Ok(req)
    }
}

/// The client type: the generated client with the token interceptor.
pub type Client = CarFollowingClient<InterceptedService<Channel, BearerToken>>;

/// Connects to `addr` (e.g. `http://127.0.0.1:50051`) with TCP_NODELAY, adding `token` to calls.
pub async fn connect(
    addr: &str,
    token: Option<&str>,
) -> Result<Client, Box<dyn std::error::Error + Send + Sync>> {
    let channel = Endpoint::from_shared(addr.to_string())?
        .tcp_nodelay(true)
        .connect()
        .await?;
    Ok(
        CarFollowingClient::with_interceptor(channel, BearerToken::new(token)?)
            .max_decoding_message_size(64 << 20)
            .max_encoding_message_size(64 << 20),
    )
}

/// Unary `Step` calls or one `StepStream`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// One `Step` call per step.
    Unary,
    /// One bidirectional stream per session.
    Stream,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mode::Unary => "unary",
            Mode::Stream => "stream",
        })
    }
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct LoadConfig {
    /// `http://host:port`.
    pub addr: String,
    /// Bearer token, if the server needs one.
    pub token: Option<String>,
    /// Concurrent sessions (each on its own connection, as separate simulations would be).
    pub sessions: usize,
    /// Vehicles per session.
    pub vehicles: usize,
    /// Measured steps per session (after `warmup` unmeasured ones).
    pub steps: usize,
    /// Unmeasured steps first.
    pub warmup: usize,
    /// Unary or stream.
    pub mode: Mode,
    /// The session's dt (must match the model's).
    pub dt_s: f64,
}

/// What a run measured.
#[derive(Clone, Debug)]
pub struct LoadReport {
    /// Round-trip time of every measured step, all sessions together.
    pub latencies: Vec<Duration>,
    /// Wall time of the measured part (from the first measured step to the last answer).
    pub wall: Duration,
    /// Vehicle-steps answered in the measured part.
    pub vehicle_steps: u64,
}

impl LoadReport {
    /// The q-quantile (0..=1) of the latencies (nearest rank).
    pub fn quantile(&self, q: f64) -> Duration {
        let mut l = self.latencies.clone();
        l.sort_unstable();
        if l.is_empty() {
            return Duration::ZERO;
        }
        let i = ((q * l.len() as f64).ceil() as usize).clamp(1, l.len()) - 1;
        l[i]
    }

    /// Vehicle-steps per second over the measured wall time.
    pub fn throughput(&self) -> f64 {
        self.vehicle_steps as f64 / self.wall.as_secs_f64().max(1e-9)
    }
}

/// Platoon-like inputs for step `k`: speeds around 5–25 m/s with a slow oscillation (a
/// stop-and-go wave passing), spacings 8–40 m, each vehicle with its own phase.
pub fn step_request(session_id: &str, k: u64, vehicles: usize) -> pb::StepRequest {
    let mut r = pb::StepRequest {
        session_id: session_id.to_string(),
        step_index: k,
        vehicle_ids: (0..vehicles as u64).collect(),
        speed_mps: Vec::with_capacity(vehicles),
        leader_speed_mps: Vec::with_capacity(vehicles),
        spacing_m: Vec::with_capacity(vehicles),
        ..Default::default()
    };
    let t = k as f64 * 0.5;
    for i in 0..vehicles {
        let phase = i as f64 * 0.37;
        let v = 15.0 + 10.0 * (0.05 * t + phase).sin();
        let vl = 15.0 + 10.0 * (0.05 * t + phase + 0.2).sin();
        r.speed_mps.push(v);
        r.leader_speed_mps.push(vl);
        r.spacing_m
            .push(8.0 + 1.2 * v + 4.0 * (0.1 * t + phase).cos().abs());
    }
    r
}

/// The model step alone on what the server computes for [`step_request`]'s inputs: `vehicles`
/// vehicles, each with a leader at the default leader length (as a session converts them), the
/// state carried from step to step; `warmup` unmeasured steps, then `steps` timed ones, in this
/// thread. The report's latencies are those of the [`CarFollowingModel::step`] calls alone (the
/// inputs are built outside the timing): the least a server step of that size can cost.
pub fn bare_step(
    model: &dyn CarFollowingModel,
    vehicles: usize,
    steps: usize,
    warmup: usize,
) -> LoadReport {
    let mut state = vec![0.0f32; vehicles * model.state_len()];
    let mut accel = vec![MetresPerSecondSquared::ZERO; vehicles];
    let mut inputs = Vec::with_capacity(vehicles);
    let mut latencies = Vec::with_capacity(steps);
    let mut wall = Duration::ZERO;
    for k in 0..(warmup + steps) as u64 {
        let r = step_request("bare", k, vehicles);
        inputs.clear();
        inputs.extend((0..vehicles).map(|i| FollowerInput {
            speed: MetresPerSecond(r.speed_mps[i]),
            leader_speed: MetresPerSecond(r.leader_speed_mps[i]),
            spacing: Metres(r.spacing_m[i]),
            leader_length: DEFAULT_LEADER_LENGTH,
        }));
        let t0 = Instant::now();
        model.step(std::hint::black_box(&inputs), &mut state, &mut accel);
        let dt = t0.elapsed();
        std::hint::black_box(&accel);
        if k >= warmup as u64 {
            latencies.push(dt);
            wall += dt;
        }
    }
    LoadReport {
        latencies,
        wall,
        vehicle_steps: (steps * vehicles) as u64,
    }
}

async fn run_session(cfg: LoadConfig) -> Result<(Vec<Duration>, Instant, Instant), Status> {
    let mut client = connect(&cfg.addr, cfg.token.as_deref())
        .await
        .map_err(|e| Status::unavailable(format!("connecting to {}: {e}", cfg.addr)))?;
    let open = client
        .open_session(pb::OpenSessionRequest {
            dt_s: cfg.dt_s,
            client_name: "platoon bench server".into(),
            ..Default::default()
        })
        .await?
        .into_inner();
    let id = open.session_id;
    let total = cfg.warmup + cfg.steps;
    let mut lat = Vec::with_capacity(cfg.steps);
    // Requests are built before timing: the benchmark measures the server and the wire.
    let requests: Vec<pb::StepRequest> = (0..total as u64)
        .map(|k| step_request(&id, k, cfg.vehicles))
        .collect();
    let mut start = Instant::now();
    match cfg.mode {
        Mode::Unary => {
            for (k, req) in requests.into_iter().enumerate() {
                if k == cfg.warmup {
                    start = Instant::now();
                }
                let t0 = Instant::now();
                let resp = client.step(req).await?.into_inner();
                if k >= cfg.warmup {
                    lat.push(t0.elapsed());
                }
                if resp.acceleration_mps2.len() != cfg.vehicles {
                    return Err(Status::internal("answer has the wrong number of vehicles"));
                }
            }
        }
        Mode::Stream => {
            let (tx, rx) = tokio::sync::mpsc::channel::<pb::StepRequest>(1);
            let mut inbound = client
                .step_stream(tokio_stream::wrappers::ReceiverStream::new(rx))
                .await?
                .into_inner();
            for (k, req) in requests.into_iter().enumerate() {
                if k == cfg.warmup {
                    start = Instant::now();
                }
                let t0 = Instant::now();
                tx.send(req)
                    .await
                    .map_err(|_| Status::unavailable("stream closed"))?;
                let resp = inbound
                    .message()
                    .await?
                    .ok_or_else(|| Status::unavailable("stream ended early"))?;
                if k >= cfg.warmup {
                    lat.push(t0.elapsed());
                }
                if resp.acceleration_mps2.len() != cfg.vehicles {
                    return Err(Status::internal("answer has the wrong number of vehicles"));
                }
            }
            drop(tx);
        }
    }
    let end = Instant::now();
    client
        .close_session(pb::CloseSessionRequest { session_id: id })
        .await?;
    Ok((lat, start, end))
}

/// Runs the load: every session concurrently, on the current tokio runtime.
pub async fn run(cfg: &LoadConfig) -> Result<LoadReport, Status> {
    let tasks: Vec<_> = (0..cfg.sessions)
        .map(|_| tokio::spawn(run_session(cfg.clone())))
        .collect();
    let mut latencies = Vec::new();
    let (mut first, mut last): (Option<Instant>, Option<Instant>) = (None, None);
    for t in tasks {
        let (lat, s, e) = t
            .await
            .map_err(|e| Status::internal(format!("session task: {e}")))??;
        latencies.extend(lat);
        first = Some(first.map_or(s, |f| f.min(s)));
        last = Some(last.map_or(e, |l| l.max(e)));
    }
    let wall = match (first, last) {
        (Some(f), Some(l)) => l.saturating_duration_since(f),
        _ => Duration::ZERO,
    };
    Ok(LoadReport {
        vehicle_steps: (cfg.sessions * cfg.steps * cfg.vehicles) as u64,
        latencies,
        wall,
    })
}
