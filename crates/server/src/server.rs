//! Configuration, authentication, health, reflection and graceful shutdown around the service.

pub use crate::limits::Limits;
use crate::metrics::Metrics;
use crate::pb;
use crate::pb::car_following_server::CarFollowingServer;
use crate::served::ServedModel;
use crate::service::CarFollowingService;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::net::TcpListener;
use tokio::sync::oneshot;
use tonic::service::interceptor::InterceptedService;
use tonic::{Request, Status};

/// How to run the server.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Where gRPC listens (port 0 = any free port).
    pub addr: SocketAddr,
    /// Where `GET /metrics` listens; `None` = no metrics endpoint.
    pub metrics_addr: Option<SocketAddr>,
    /// Bearer token required on every call except health; `None` = no authentication.
    pub token: Option<String>,
    /// Allow listening on a non-loopback address without a token.
    pub allow_unauthenticated: bool,
    /// The limits.
    pub limits: Limits,
    /// After a shutdown signal, how long in-flight calls and open streams may take to finish.
    pub drain_deadline: Duration,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 50051)),
            metrics_addr: Some(SocketAddr::from(([127, 0, 0, 1], 9464))),
            token: None,
            allow_unauthenticated: false,
            limits: Limits::default(),
            drain_deadline: Duration::from_secs(10),
        }
    }
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// A configuration value is unusable; names the flag.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// Binding a listener failed.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The cause.
        source: std::io::Error,
    },
    /// The gRPC reflection service could not be built from the descriptor set.
    #[error("gRPC reflection: {0}")]
    Reflection(String),
    /// The transport failed while serving.
    #[error("gRPC transport: {0}")]
    Transport(#[from] tonic::transport::Error),
}

impl ServerConfig {
    /// Checks every value before anything binds.
    pub fn validate(&self) -> Result<(), ServerError> {
        let bad = |m: String| Err(ServerError::Config(m));
        let l = &self.limits;
        if l.max_sessions == 0 {
            return bad("--max-sessions must be at least 1".into());
        }
        if l.max_vehicles_per_session == 0 || l.max_vehicles_per_session > u32::MAX as usize {
            return bad("--max-vehicles must be between 1 and 4294967295".into());
        }
        if l.max_message_bytes < 1024 {
            return bad("--max-message-bytes must be at least 1024".into());
        }
        for (flag, d) in [
            ("--vehicle-idle-timeout", l.vehicle_idle),
            ("--session-idle-timeout", l.session_idle),
            ("sweep interval", l.sweep_interval),
        ] {
            if d.is_zero() || d > crate::limits::MAX_TIMEOUT {
                return bad(format!(
                    "{flag} must be between 0 and 24 h (exclusive of 0)"
                ));
            }
        }
        if let Some(t) = &self.token
            && (t.len() < 16 || !t.bytes().all(|b| b.is_ascii_graphic()))
        {
            return bad(
                "--token must be at least 16 printable ASCII characters without spaces".into(),
            );
        }
        let remote = |a: &SocketAddr| !a.ip().is_loopback();
        if self.token.is_none() && !self.allow_unauthenticated {
            if remote(&self.addr) {
                return bad(format!(
                    "--listen {} is not a loopback address: give --token (or PLATOON_TOKEN) so that \
                     only your clients can call, or --allow-unauthenticated",
                    self.addr
                ));
            }
            if let Some(m) = self.metrics_addr.filter(remote) {
                return bad(format!(
                    "--metrics-listen {m} is not a loopback address; the metrics endpoint has no \
                     authentication: keep it on loopback or pass --allow-unauthenticated"
                ));
            }
        }
        if Some(self.addr) == self.metrics_addr && self.addr.port() != 0 {
            return bad("--listen and --metrics-listen must differ".into());
        }
        Ok(())
    }
}

/// Checks `authorization: Bearer <token>` in constant time.
#[derive(Clone)]
struct Auth {
    expected: Option<Arc<[u8]>>,
}

impl tonic::service::Interceptor for Auth {
    fn call(&mut self, req: Request<()>) -> Result<Request<()>, Status> {
        let Some(expected) = &self.expected else {
            return Ok(req);
        };
        let got = req
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::as_bytes);
        match got {
            Some(g) if constant_time_eq(g, expected) => Ok(req),
            Some(_) => Err(Status::unauthenticated("the bearer token is wrong")),
            None => Err(Status::unauthenticated(
                "this server requires `authorization: Bearer <token>` metadata",
            )),
        }
    }
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// tonic refuses a request larger than the decoding limit with OUT_OF_RANGE and an undecodable
/// one with INTERNAL; gRPC's own servers (and this contract) say RESOURCE_EXHAUSTED and
/// INVALID_ARGUMENT. Unary refusals are trailers-only responses, so the status is in the headers
/// and can be corrected here; inside an open stream the service maps the same faults itself
/// (`service::inbound_status`).
fn refusals_with_grpc_codes(
    mut r: tonic::codegen::http::Response<tonic::body::Body>,
) -> tonic::codegen::http::Response<tonic::body::Body> {
    let h = r.headers_mut();
    // tonic reports an oversized request as OUT_OF_RANGE: RESOURCE_EXHAUSTED is gRPC's code for
    // a limit; an undecodable request is the client's fault: INVALID_ARGUMENT, not INTERNAL.
    for (from, needles, to) in [
        ("11", &["too%20large", "too large"][..], "8"),
        ("13", &["decode", "Decode"][..], "3"),
    ] {
        let hit = h.get("grpc-status").is_some_and(|v| v == from)
            && h.get("grpc-message")
                .and_then(|m| m.to_str().ok())
                .is_some_and(|m| needles.iter().any(|n| m.contains(n)));
        if hit {
            h.insert(
                "grpc-status",
                tonic::codegen::http::HeaderValue::from_static(to),
            );
        }
    }
    r
}

/// A server started by [`spawn`]: its addresses, metrics, and the way to stop it.
#[derive(Debug)]
pub struct RunningServer {
    /// The gRPC address actually bound.
    pub addr: SocketAddr,
    /// The metrics address actually bound.
    pub metrics_addr: Option<SocketAddr>,
    /// The service (session table and metrics), for inspection.
    pub service: CarFollowingService,
    shutdown: Option<oneshot::Sender<()>>,
    done: tokio::task::JoinHandle<Result<ShutdownReport, ServerError>>,
}

/// How a shutdown went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShutdownReport {
    /// Whether every call and stream finished before the drain deadline.
    pub drained: bool,
    /// From the signal to the end.
    pub took: Duration,
}

impl RunningServer {
    /// Starts a graceful shutdown: health turns NOT_SERVING, no new connections, in-flight calls
    /// finish (up to the drain deadline). Waits for the end.
    pub async fn shutdown(mut self) -> Result<ShutdownReport, ServerError> {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        self.wait().await
    }

    /// Waits until the server stops (after a signal given through [`RunningServer::trigger`]).
    pub async fn wait(self) -> Result<ShutdownReport, ServerError> {
        match self.done.await {
            Ok(r) => r,
            Err(e) => Err(ServerError::Config(format!("server task failed: {e}"))),
        }
    }

    /// Gives the shutdown signal without waiting.
    pub fn trigger(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
    }
}

/// Validates `config`, binds, and serves `model` in the background of the current tokio
/// runtime until [`RunningServer::shutdown`].
pub async fn spawn(config: ServerConfig, model: ServedModel) -> Result<RunningServer, ServerError> {
    config.validate()?;
    let listener = TcpListener::bind(config.addr)
        .await
        .map_err(|source| ServerError::Bind {
            addr: config.addr,
            source,
        })?;
    let addr = listener.local_addr().map_err(|source| ServerError::Bind {
        addr: config.addr,
        source,
    })?;
    let metrics = Arc::new(Metrics::default());
    let (metrics_task, metrics_addr) = match config.metrics_addr {
        None => (None, None),
        Some(maddr) => {
            let l = TcpListener::bind(maddr)
                .await
                .map_err(|source| ServerError::Bind {
                    addr: maddr,
                    source,
                })?;
            let bound = l.local_addr().map_err(|source| ServerError::Bind {
                addr: maddr,
                source,
            })?;
            (
                Some(tokio::spawn(crate::metrics::serve_http(l, metrics.clone()))),
                Some(bound),
            )
        }
    };

    let info = model.info().clone();
    let service = CarFollowingService::new(model, config.limits, metrics);
    let auth = Auth {
        expected: config.token.as_ref().map(|t| Arc::from(t.as_bytes())),
    };
    let grpc = InterceptedService::new(
        CarFollowingServer::new(service.clone())
            .max_decoding_message_size(config.limits.max_message_bytes)
            .max_encoding_message_size(config.limits.max_message_bytes),
        auth.clone(),
    );
    let reflection_builder = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let reflection = reflection_builder()
        .build_v1()
        .map_err(|e| ServerError::Reflection(e.to_string()))?;
    let reflection = InterceptedService::new(reflection, auth.clone());
    // v1alpha too: older grpcurl releases and many clients still ask it.
    let reflection_alpha = reflection_builder()
        .build_v1alpha()
        .map_err(|e| ServerError::Reflection(e.to_string()))?;
    let reflection_alpha = InterceptedService::new(reflection_alpha, auth);
    let (health, health_service) = tonic_health::server::health_reporter();
    health
        .set_serving::<CarFollowingServer<CarFollowingService>>()
        .await;

    // Sweeper: idle sessions and vehicles.
    let sweeper = {
        let service = service.clone();
        let every = config.limits.sweep_interval;
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(every);
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                tick.tick().await;
                service.sweep(Instant::now());
            }
        })
    };

    let (tx, rx) = oneshot::channel::<()>();
    let (signalled_tx, signalled_rx) = oneshot::channel::<Instant>();
    let drain = config.drain_deadline;
    let incoming = tonic::transport::server::TcpIncoming::from(listener).with_nodelay(Some(true));
    tracing::info!(
        %addr, metrics = ?metrics_addr, model = %info.name, hash = %info.content_hash,
        dt_s = info.dt_s, auth = config.token.is_some(), "serving"
    );
    let signalled_at = Arc::new(std::sync::OnceLock::<Instant>::new());
    let stream_closer = service.clone();
    let done = tokio::spawn(async move {
        let health_on_stop = health.clone();
        let at = signalled_at.clone();
        let signal = async move {
            let _ = rx.await;
            let now = Instant::now();
            let _ = at.set(now);
            let _ = signalled_tx.send(now);
            tracing::info!(
                drain_deadline_s = drain.as_secs_f64(),
                "shutting down: draining"
            );
            health_on_stop
                .set_not_serving::<CarFollowingServer<CarFollowingService>>()
                .await;
        };
        let serve = tonic::transport::Server::builder()
            .layer(tower::util::MapResponseLayer::new(refusals_with_grpc_codes))
            .tcp_nodelay(true)
            .http2_keepalive_interval(Some(Duration::from_secs(30)))
            .add_service(health_service)
            .add_service(reflection)
            .add_service(reflection_alpha)
            .add_service(grpc)
            .serve_with_incoming_shutdown(incoming, signal);
        tokio::pin!(serve);
        let deadline = async {
            match signalled_rx.await {
                Ok(at) => {
                    tokio::time::sleep(drain).await;
                    at
                }
                // The server ended by itself: never fire.
                Err(_) => std::future::pending().await,
            }
        };
        let report = tokio::select! {
            r = &mut serve => {
                r?;
                let took = signalled_at.get().map_or(Duration::ZERO, |t| t.elapsed());
                ShutdownReport { drained: true, took }
            }
            at = deadline => {
                tracing::warn!("drain deadline passed with calls still open; ending open streams with UNAVAILABLE");
                stream_closer.close_streams();
                // Let the streams carry their status out before the connections go.
                let _ = tokio::time::timeout(Duration::from_secs(1), &mut serve).await;
                ShutdownReport { drained: false, took: at.elapsed() }
            }
        };
        sweeper.abort();
        if let Some(t) = metrics_task {
            t.abort();
        }
        tracing::info!(drained = report.drained, "stopped");
        Ok(report)
    });
    Ok(RunningServer {
        addr,
        metrics_addr,
        service,
        shutdown: Some(tx),
        done,
    })
}
