//! The `platoon.v1.CarFollowing` service: session table, limits, eviction, metrics.

use crate::batch::StepBatch;
use crate::limits::{Limits, MAX_TIMEOUT};
use crate::metrics::{Method, Metrics};
use crate::pb;
use crate::pb::car_following_server::CarFollowing;
use crate::served::ServedModel;
use crate::session::{Safety, Session, SessionOptions};
use platoon_core::Seconds;
use std::collections::{HashMap, VecDeque};
use std::pin::Pin;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

/// How many closed or evicted session ids are remembered, to tell a late client why its session
/// is gone.
const TOMBSTONES: usize = 4096;

type SessionRef = Arc<Mutex<Session>>;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding a session lock would be a bug; the data is still consistent
    // (steps are validated before mutating), so keep serving rather than poison every call.
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The most vehicles a step may have to run on the async worker that received it (larger ones
/// run on tokio's blocking pool). About 0.16–0.3 ms of single-thread inference with the AVX2
/// kernel (`platoon bench inference`); the drop-in checks add about as much again.
pub const INLINE_STEP_MAX_VEHICLES: usize = 1024;

/// The service state shared by every connection.
#[derive(Debug)]
pub struct Shared {
    model: Arc<ServedModel>,
    limits: Limits,
    metrics: Arc<Metrics>,
    sessions: Mutex<HashMap<String, SessionRef>>,
    tombstones: Mutex<(HashMap<String, &'static str>, VecDeque<String>)>,
    /// Set at the drain deadline: open streams end with UNAVAILABLE (which docs/grpc.md tells
    /// clients to retry on) instead of being reset.
    closing: tokio::sync::watch::Sender<bool>,
}

/// The tonic service; cheap to clone.
#[derive(Clone, Debug)]
pub struct CarFollowingService {
    shared: Arc<Shared>,
}

impl CarFollowingService {
    /// A service for `model` under `limits`, counting into `metrics`.
    pub fn new(model: ServedModel, limits: Limits, metrics: Arc<Metrics>) -> Self {
        Self {
            shared: Arc::new(Shared {
                model: Arc::new(model),
                limits,
                metrics,
                sessions: Mutex::new(HashMap::new()),
                tombstones: Mutex::new((HashMap::new(), VecDeque::new())),
                closing: tokio::sync::watch::Sender::new(false),
            }),
        }
    }

    /// The metrics it counts into.
    pub fn metrics(&self) -> &Arc<Metrics> {
        &self.shared.metrics
    }

    /// Open sessions.
    pub fn session_count(&self) -> usize {
        lock(&self.shared.sessions).len()
    }

    /// Closes idle sessions and frees idle vehicles; returns (sessions, vehicles) evicted.
    /// Sessions busy with a step are skipped (they are not idle).
    pub fn sweep(&self, now: Instant) -> (usize, usize) {
        let sessions: Vec<(String, SessionRef)> = lock(&self.shared.sessions)
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let (mut closed, mut freed) = (0, 0);
        for (id, s) in sessions {
            let Ok(mut s) = s.try_lock() else { continue };
            let idle = now.saturating_duration_since(s.last_active());
            if idle > s.options().session_idle {
                s.release();
                drop(s);
                if self.remove(&id, "was closed by the server after its idle timeout") {
                    closed += 1;
                    tracing::info!(session = %id, idle_s = idle.as_secs_f64(), "session evicted");
                }
            } else {
                freed += s.evict_idle_vehicles(now);
            }
        }
        let m = &self.shared.metrics;
        m.sessions_evicted.add(closed as u64);
        m.vehicles_evicted.add(freed as u64);
        (closed, freed)
    }

    fn remove(&self, id: &str, why: &'static str) -> bool {
        let removed = lock(&self.shared.sessions).remove(id).is_some();
        if removed {
            self.shared.metrics.sessions_active.add(-1);
            let mut t = lock(&self.shared.tombstones);
            let (map, order) = &mut *t;
            map.insert(id.to_string(), why);
            order.push_back(id.to_string());
            while order.len() > TOMBSTONES {
                if let Some(old) = order.pop_front() {
                    map.remove(&old);
                }
            }
        }
        removed
    }

    fn lookup(&self, id: &str) -> Result<SessionRef, Status> {
        if id.is_empty() {
            return Err(Status::invalid_argument(
                "session_id is empty: call OpenSession first and pass its id",
            ));
        }
        if let Some(s) = lock(&self.shared.sessions).get(id) {
            return Ok(s.clone());
        }
        let why = lock(&self.shared.tombstones).0.get(id).copied();
        Err(Status::not_found(match why {
            Some(why) => format!("session_id {} {why}", crate::bounded_text(id, 64)),
            None => format!("session_id {} is unknown", crate::bounded_text(id, 64)),
        }))
    }

    /// Counts the outcome of a call.
    /// Ends every open `StepStream` with UNAVAILABLE (the drain deadline has passed).
    pub fn close_streams(&self) {
        self.shared.closing.send_replace(true);
    }

    fn outcome<T>(&self, r: Result<T, Status>) -> Result<T, Status> {
        if let Err(e) = &r {
            self.shared.metrics.reject(e.code());
            tracing::debug!(code = ?e.code(), message = e.message(), "request refused");
        }
        r
    }

    /// One step of one session, off the async executor's threads.
    async fn step_one(
        &self,
        req: pb::StepRequest,
        method: Method,
    ) -> Result<pb::StepResponse, Status> {
        let m = self.shared.metrics.clone();
        m.request(method);
        m.in_flight.add(1);
        let t0 = Instant::now();
        let req_vehicles = req.vehicle_ids.len();
        let result = match self.lookup(&req.session_id) {
            Err(e) => Err(e),
            Ok(session) => {
                // The request is checked and converted before the session is locked.
                let run = move || {
                    let batch = StepBatch::try_from(req)?;
                    Ok(lock(&session).step(batch, Instant::now())?.into())
                };
                // A small step runs on the async worker that received it: handing it to the
                // blocking pool and back costs two thread wake-ups, more than the step itself
                // below a few hundred vehicles. A large one goes to the blocking pool, so that
                // it does not hold a worker that other connections need.
                if req_vehicles <= INLINE_STEP_MAX_VEHICLES {
                    run()
                } else {
                    tokio::task::spawn_blocking(run)
                        .await
                        .unwrap_or_else(|e| Err(Status::internal(format!("step task failed: {e}"))))
                }
            }
        };
        if result.is_ok() {
            m.step_latency.observe(t0.elapsed());
        }
        m.in_flight.add(-1);
        self.outcome(result)
    }

    fn open(&self, req: pb::OpenSessionRequest) -> Result<pb::OpenSessionResponse, Status> {
        let limits = &self.shared.limits;
        let model = &self.shared.model;
        if !(req.dt_s.is_finite() && req.dt_s > 0.0) {
            return Err(Status::invalid_argument(format!(
                "dt_s = {}: must be finite and > 0 (the simulation step length in seconds)",
                crate::bounded_number(req.dt_s)
            )));
        }
        let drop_in = req.drop_in.is_some_and(|d| d.enabled);
        let frame = if req
            .drop_in
            .is_some_and(|d| d.enabled && d.simulator_keeps_safety)
        {
            platoon_core::Frame::Simulator
        } else {
            platoon_core::Frame::Full
        };
        // A drop-in session runs the model at its own dt inside any simulation step (action
        // steps); a raw session is the model alone, at the dt it was trained at.
        if let Some(mdt) = model.dt()
            && !drop_in
            && !platoon_core::same_dt(mdt, Seconds(req.dt_s))
        {
            return Err(Status::failed_precondition(format!(
                "dt_s = {} but model {} was trained at dt = {} s; run the simulation at step length {} s, \
                 open the session with drop_in (the model then decides every {} s), or serve a model \
                 trained at that dt",
                crate::bounded_number(req.dt_s),
                model.info().name,
                mdt.get(),
                mdt.get(),
                mdt.get(),
            )));
        }
        if drop_in && req.dt_s > 3600.0 {
            return Err(Status::invalid_argument(format!(
                "dt_s = {}: a drop-in session steps at most 3600 s at once",
                crate::bounded_number(req.dt_s)
            )));
        }
        let timeout = |name: &str, x: f64, default: Duration| -> Result<Duration, Status> {
            if !(x.is_finite() && x >= 0.0) || x > MAX_TIMEOUT.as_secs_f64() {
                return Err(Status::invalid_argument(format!(
                    "{name} = {x}: must be between 0 (server default) and {} s",
                    MAX_TIMEOUT.as_secs()
                )));
            }
            Ok(if x == 0.0 {
                default
            } else {
                Duration::from_secs_f64(x)
            })
        };
        let vehicle_idle = timeout(
            "vehicle_idle_timeout_s",
            req.vehicle_idle_timeout_s,
            limits.vehicle_idle,
        )?;
        let session_idle = timeout(
            "session_idle_timeout_s",
            req.session_idle_timeout_s,
            limits.session_idle,
        )?;
        let safety = match &req.safety {
            None => Safety::default(),
            Some(s) => {
                let positive = |name: &str, x: Option<f64>| -> Result<Option<f64>, Status> {
                    match x {
                        Some(v) if !(v.is_finite() && v > 0.0) => Err(Status::invalid_argument(
                            format!("safety.{name} = {v}: must be finite and > 0"),
                        )),
                        other => Ok(other),
                    }
                };
                let min_gap = positive("min_gap_m", s.min_gap_m)?;
                Safety {
                    max_accel: positive("max_accel_mps2", s.max_accel_mps2)?,
                    max_decel: positive("max_decel_mps2", s.max_decel_mps2)?,
                    no_negative_speed: s.no_negative_speed,
                    collision_min_gap: s.collision_cap.then_some(min_gap.unwrap_or(0.5)),
                }
            }
        };
        let id = new_session_id()?;
        let opts = SessionOptions {
            dt: Seconds(req.dt_s),
            safety,
            vehicle_idle,
            session_idle,
            max_vehicles: limits.max_vehicles_per_session,
            drop_in,
            frame,
        };
        let session = Session::new(id.clone(), model.clone(), opts, self.shared.metrics.clone());
        {
            let mut sessions = lock(&self.shared.sessions);
            if sessions.len() >= limits.max_sessions {
                return Err(Status::resource_exhausted(format!(
                    "{} sessions are open, the server's limit (--max-sessions); close one first",
                    sessions.len()
                )));
            }
            sessions.insert(id.clone(), Arc::new(Mutex::new(session)));
        }
        self.shared.metrics.sessions_active.add(1);
        tracing::info!(
            session = %id, client = %crate::bounded_text(&req.client_name, 128), dt_s = req.dt_s, safety = safety.any(), drop_in,
            "session opened"
        );
        Ok(pb::OpenSessionResponse {
            session_id: id,
            model: Some(model.info().clone()),
            vehicle_idle_timeout_s: vehicle_idle.as_secs_f64(),
            session_idle_timeout_s: session_idle.as_secs_f64(),
            max_vehicles: limits.max_vehicles_per_session as u32,
        })
    }

    fn close(&self, req: pb::CloseSessionRequest) -> Result<pb::CloseSessionResponse, Status> {
        let session = self.lookup(&req.session_id)?;
        let mut s = lock(&session);
        let resp = pb::CloseSessionResponse {
            steps: s.steps(),
            vehicles: s.vehicles() as u32,
        };
        s.release();
        drop(s);
        if !self.remove(&req.session_id, "was closed by CloseSession") {
            // Closed concurrently by another call or the sweeper.
            return Err(self.lookup(&req.session_id).err().unwrap_or_else(|| {
                Status::not_found(format!(
                    "session_id {} is closed",
                    crate::bounded_text(&req.session_id, 64)
                ))
            }));
        }
        tracing::info!(session = %req.session_id, steps = resp.steps, "session closed");
        Ok(resp)
    }
}

/// 128 random bits from the operating system, as 32 hex digits.
fn new_session_id() -> Result<String, Status> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| {
        Status::internal(format!(
            "no operating-system randomness for a session id: {e}"
        ))
    })?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

type StepStream = Pin<Box<dyn Stream<Item = Result<pb::StepResponse, Status>> + Send>>;

#[tonic::async_trait]
impl CarFollowing for CarFollowingService {
    async fn get_model(
        &self,
        _req: Request<pb::GetModelRequest>,
    ) -> Result<Response<pb::ModelInfo>, Status> {
        self.shared.metrics.request(Method::GetModel);
        Ok(Response::new(self.shared.model.info().clone()))
    }

    async fn open_session(
        &self,
        req: Request<pb::OpenSessionRequest>,
    ) -> Result<Response<pb::OpenSessionResponse>, Status> {
        self.shared.metrics.request(Method::OpenSession);
        self.outcome(self.open(req.into_inner())).map(Response::new)
    }

    async fn step(
        &self,
        req: Request<pb::StepRequest>,
    ) -> Result<Response<pb::StepResponse>, Status> {
        self.step_one(req.into_inner(), Method::Step)
            .await
            .map(Response::new)
    }

    type StepStreamStream = StepStream;

    async fn step_stream(
        &self,
        req: Request<Streaming<pb::StepRequest>>,
    ) -> Result<Response<StepStream>, Status> {
        let mut inbound = req.into_inner();
        let svc = self.clone();
        let mut closing = self.shared.closing.subscribe();
        let out = async_stream(move |tx| async move {
            loop {
                let msg = tokio::select! {
                    m = inbound.next() => m,
                    _ = async { closing.wait_for(|c| *c).await.map(|_| ()) } => {
                        let _ = tx
                            .send(Err(Status::unavailable(
                                "the server is shutting down (drain deadline passed): reconnect \
                                 to a server and retry the step with the same step_index",
                            )))
                            .await;
                        break;
                    }
                };
                let Some(msg) = msg else { break };
                let res = match msg {
                    Ok(r) => svc.step_one(r, Method::StepStream).await,
                    Err(e) => Err(svc.outcome::<()>(Err(inbound_status(e))).unwrap_err()),
                };
                let stop = res.is_err();
                if tx.send(res).await.is_err() || stop {
                    break;
                }
            }
        });
        Ok(Response::new(out))
    }

    async fn close_session(
        &self,
        req: Request<pb::CloseSessionRequest>,
    ) -> Result<Response<pb::CloseSessionResponse>, Status> {
        self.shared.metrics.request(Method::CloseSession);
        self.outcome(self.close(req.into_inner()))
            .map(Response::new)
    }
}

/// The status for a message a stream could not read, as the unary path answers the same fault:
/// tonic reports an oversized message as OUT_OF_RANGE (unary: RESOURCE_EXHAUSTED, see
/// `server::refusals_with_grpc_codes`) and an undecodable one as INTERNAL, though the
/// fault is the client's (INVALID_ARGUMENT).
fn inbound_status(e: Status) -> Status {
    let m = e.message();
    match e.code() {
        tonic::Code::OutOfRange if m.contains("too large") => Status::resource_exhausted(format!(
            "{m} (the server's --max-message-bytes; split the step or raise the limit)"
        )),
        tonic::Code::Internal if m.contains("decode") || m.contains("Decode") => {
            Status::invalid_argument(format!("the message is not a valid StepRequest: {m}"))
        }
        _ => e,
    }
}

/// A response stream fed by a task: `body` gets the sender; the stream ends when it returns.
fn async_stream<F, Fut>(body: F) -> StepStream
where
    F: FnOnce(tokio::sync::mpsc::Sender<Result<pb::StepResponse, Status>>) -> Fut,
    Fut: std::future::Future<Output = ()> + Send + 'static,
{
    // Capacity 2: a client that stops reading stalls its own stream, not the server.
    let (tx, rx) = tokio::sync::mpsc::channel(2);
    tokio::spawn(body(tx));
    Box::pin(tokio_stream::wrappers::ReceiverStream::new(rx))
}
