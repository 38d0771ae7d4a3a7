//! `platoon bench server`: the gRPC server under load from its own Rust client.

use crate::serve_cmd::load_served;
use anyhow::{Context, Result, bail};
use platoon_server::loadgen::{self, LoadConfig, Mode};
use platoon_server::{Limits, ServerConfig};
use std::time::Duration;

/// Flags of `platoon bench server`.
#[derive(clap::Args, Debug)]
pub struct BenchServerArgs {
    /// Connect to a running server (`http://HOST:PORT`) instead of starting one in this process.
    #[arg(long)]
    pub addr: Option<String>,
    /// Bearer token for --addr.
    #[arg(long, env = "PLATOON_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Model of the in-process server.
    #[arg(long, default_value = crate::models::SHIPPED_MODEL)]
    pub model: String,
    /// Concurrent sessions, comma-separated (one row each).
    #[arg(long, value_delimiter = ',', default_value = "1,8")]
    pub sessions: Vec<usize>,
    /// Vehicles per session, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,100,1000,10000")]
    pub vehicles: Vec<usize>,
    /// `unary`, `stream`, or both (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "unary,stream")]
    pub mode: Vec<String>,
    /// Measured steps per session and row (fewer for 10000 vehicles: at least 20).
    #[arg(long, default_value_t = 400)]
    pub steps: usize,
    /// Server async worker threads (in-process server).
    #[arg(long, default_value_t = 2)]
    pub server_threads: usize,
}

fn mode(s: &str) -> Result<Mode> {
    match s {
        "unary" => Ok(Mode::Unary),
        "stream" => Ok(Mode::Stream),
        _ => bail!("--mode {s:?}: expected unary or stream"),
    }
}

/// Runs every row and prints the table.
pub fn run(a: &BenchServerArgs) -> Result<()> {
    let modes: Vec<Mode> = a.mode.iter().map(|m| mode(m)).collect::<Result<_>>()?;
    if a.sessions.contains(&0) || a.vehicles.contains(&0) || a.steps == 0 {
        bail!("--sessions, --vehicles and --steps must be at least 1");
    }
    // The server gets its own runtime (its own threads), as a separate process would.
    let server_rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(a.server_threads.max(1))
        .thread_name("server")
        .enable_all()
        .build()?;
    let (addr, dt_s, model_name, _server) = match &a.addr {
        Some(addr) => {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()?;
            let info = rt.block_on(async {
                let mut c = loadgen::connect(addr, a.token.as_deref())
                    .await
                    .map_err(|e| anyhow::anyhow!("connecting to {addr}: {e}"))?;
                Ok::<_, anyhow::Error>(
                    c.get_model(platoon_server::pb::GetModelRequest {})
                        .await?
                        .into_inner(),
                )
            })?;
            (
                addr.clone(),
                if info.dt_s > 0.0 { info.dt_s } else { 0.5 },
                info.name,
                None,
            )
        }
        None => {
            let model = load_served(&a.model)?;
            let dt = model.dt().map_or(0.5, |d| d.get());
            let name = model.info().name.clone();
            let config = ServerConfig {
                addr: "127.0.0.1:0".parse()?,
                metrics_addr: None,
                limits: Limits {
                    max_message_bytes: 64 << 20,
                    ..Limits::default()
                },
                ..ServerConfig::default()
            };
            let server = server_rt
                .block_on(platoon_server::server::spawn(config, model))
                .context("starting the in-process server")?;
            (format!("http://{}", server.addr), dt, name, Some(server))
        }
    };
    let client_rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    println!(
        "server bench: model {model_name}, {} (client: one thread; each session on its own connection)",
        if a.addr.is_some() {
            addr.as_str()
        } else {
            "in-process server on loopback"
        }
    );
    println!(
        "{:>8} {:>8} {:>7} {:>7} {:>10} {:>10} {:>10} {:>16}",
        "sessions", "vehicles", "mode", "steps", "p50 ms", "p99 ms", "max ms", "vehicle-steps/s"
    );
    for &s in &a.sessions {
        for &n in &a.vehicles {
            for &m in &modes {
                // Keep each row to a few seconds: fewer steps for big batches.
                let steps = if n >= 10_000 {
                    (a.steps / 10).max(20)
                } else {
                    a.steps
                };
                let cfg = LoadConfig {
                    addr: addr.clone(),
                    token: a.token.clone(),
                    sessions: s,
                    vehicles: n,
                    steps,
                    warmup: (steps / 10).max(2),
                    mode: m,
                    dt_s,
                };
                let r = client_rt
                    .block_on(loadgen::run(&cfg))
                    .map_err(|e| anyhow::anyhow!("{s} sessions × {n} vehicles, {m}: {e}"))?;
                let ms = |d: Duration| d.as_secs_f64() * 1e3;
                println!(
                    "{:>8} {:>8} {:>7} {:>7} {:>10.3} {:>10.3} {:>10.3} {:>16.0}",
                    s,
                    n,
                    m.to_string(),
                    steps,
                    ms(r.quantile(0.5)),
                    ms(r.quantile(0.99)),
                    ms(r.quantile(1.0)),
                    r.throughput()
                );
            }
        }
    }
    Ok(())
}
