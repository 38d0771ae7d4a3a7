//! `platoon serve`: the gRPC inference server.

use crate::models;
use anyhow::{Context, Result, bail};
use platoon_server::{Limits, ServedModel, ServerConfig};
use std::io::Write as _;
use std::net::SocketAddr;
use std::time::Duration;

/// Flags of `platoon serve`. Every flag can also be given as an environment variable
/// (`PLATOON_…`); all values are checked before anything binds.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// The model: `int-lstm` (shipped, default), `idm` (built-in, stateless, any dt), another
    /// shipped model (`idm-calibrated`), a model folder (`platoon train`'s checkpoint or
    /// `platoon calibrate`'s IDM file), or an ensemble `A+B` (the mean of their accelerations).
    /// `GetModel` answers the model's own card (kind, hash, dt, inputs, domain, record).
    #[arg(long, env = "PLATOON_MODEL", default_value = models::SHIPPED_MODEL)]
    pub model: String,
    /// gRPC address. Loopback by default; any other address needs --token (or
    /// --allow-unauthenticated). Port 0 picks a free port (printed on stdout).
    #[arg(long, env = "PLATOON_LISTEN", default_value = "127.0.0.1:50051")]
    pub listen: SocketAddr,
    /// Prometheus metrics address (`GET /metrics`), or `off`.
    #[arg(long, env = "PLATOON_METRICS_LISTEN", default_value = "127.0.0.1:9464")]
    pub metrics_listen: String,
    /// Bearer token required (as `authorization: Bearer TOKEN`) on every call except health.
    #[arg(long, env = "PLATOON_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Serve on a non-loopback address without a token.
    #[arg(long, env = "PLATOON_ALLOW_UNAUTHENTICATED")]
    pub allow_unauthenticated: bool,
    /// Most sessions (simulations) open at once.
    #[arg(long, env = "PLATOON_MAX_SESSIONS", default_value_t = Limits::default().max_sessions)]
    pub max_sessions: usize,
    /// Most vehicles one session may hold.
    #[arg(long, env = "PLATOON_MAX_VEHICLES", default_value_t = Limits::default().max_vehicles_per_session)]
    pub max_vehicles: usize,
    /// Largest request accepted, in bytes.
    #[arg(long, env = "PLATOON_MAX_MESSAGE_BYTES", default_value_t = Limits::default().max_message_bytes)]
    pub max_message_bytes: usize,
    /// Free a vehicle's state after this many seconds without a step (sessions may ask for
    /// another value).
    #[arg(long, env = "PLATOON_VEHICLE_IDLE_TIMEOUT", default_value_t = 60.0)]
    pub vehicle_idle_timeout: f64,
    /// Close a session after this many seconds without a request.
    #[arg(long, env = "PLATOON_SESSION_IDLE_TIMEOUT", default_value_t = 600.0)]
    pub session_idle_timeout: f64,
    /// On SIGINT/SIGTERM, seconds that in-flight calls and open streams get to finish.
    #[arg(long, env = "PLATOON_DRAIN_DEADLINE", default_value_t = 10.0)]
    pub drain_deadline: f64,
    /// Worker threads of the async runtime (inference runs on a separate blocking pool).
    #[arg(long, env = "PLATOON_THREADS")]
    pub threads: Option<usize>,
}

fn seconds(flag: &str, x: f64) -> Result<Duration> {
    if !(x.is_finite() && x > 0.0 && x <= 86_400.0) {
        bail!("{flag} = {x}: must be a number of seconds in (0, 86400]");
    }
    Ok(Duration::from_secs_f64(x))
}

impl ServeArgs {
    /// The server configuration these flags describe (validated by the server before binding).
    pub fn config(&self) -> Result<ServerConfig> {
        let metrics_addr =
            match self.metrics_listen.as_str() {
                "off" | "none" | "" => None,
                a => Some(a.parse::<SocketAddr>().with_context(|| {
                    format!("--metrics-listen {a:?}: expected HOST:PORT or `off`")
                })?),
            };
        Ok(ServerConfig {
            addr: self.listen,
            metrics_addr,
            token: self.token.clone(),
            allow_unauthenticated: self.allow_unauthenticated,
            limits: Limits {
                max_sessions: self.max_sessions,
                max_vehicles_per_session: self.max_vehicles,
                max_message_bytes: self.max_message_bytes,
                vehicle_idle: seconds("--vehicle-idle-timeout", self.vehicle_idle_timeout)?,
                session_idle: seconds("--session-idle-timeout", self.session_idle_timeout)?,
                ..Limits::default()
            },
            drain_deadline: seconds("--drain-deadline", self.drain_deadline)?,
        })
    }
}

/// Loads a model for serving: the one registry ([`models::load`]; ensembles `A+B` too), described
/// to clients by its own card.
pub fn load_served(spec: &str) -> Result<ServedModel> {
    Ok(ServedModel::new(std::sync::Arc::from(models::load(spec)?)))
}

/// Waits for SIGINT or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(s) => s,
                Err(e) => {
                    tracing::warn!("cannot listen for SIGTERM ({e}); only SIGINT stops the server");
                    let _ = ctrl_c.await;
                    return;
                }
            };
        tokio::select! {
            _ = ctrl_c => tracing::info!("SIGINT received"),
            _ = term.recv() => tracing::info!("SIGTERM received"),
        }
    }
    #[cfg(not(unix))]
    {
        let _ = ctrl_c.await;
    }
}

/// Runs the server until SIGINT/SIGTERM.
pub fn run(args: &ServeArgs) -> Result<()> {
    let config = args.config()?;
    config.validate()?;
    let model = load_served(&args.model)?;
    let mut rt = tokio::runtime::Builder::new_multi_thread();
    if let Some(t) = args.threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        rt.worker_threads(t);
    }
    let rt = rt
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    rt.block_on(async move {
        let mut server = platoon_server::server::spawn(config, model).await?;
        // One line on stdout that scripts (and the tests) can wait for.
        let metrics = server
            .metrics_addr
            .map_or_else(|| "off".to_string(), |a| a.to_string());
        println!("listening grpc={} metrics={metrics}", server.addr);
        let _ = std::io::stdout().flush();
        shutdown_signal().await;
        server.trigger();
        let report = server.wait().await?;
        tracing::info!(
            drained = report.drained,
            took_s = report.took.as_secs_f64(),
            "server stopped"
        );
        Ok::<(), anyhow::Error>(())
    })
}
