//! `platoon bench server`: the gRPC server under load from its own Rust client, beside the bare
//! model step on the same inputs, measured in the same run (in-process server only): the ratio
//! of the p50 round trip to the bare step's p50 is the server's overhead (the goal:
//! at most 1.2× at 1000 vehicles).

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
    // The bare step of each batch size, on a copy of the served model, before the server starts.
    let mut bare = std::collections::HashMap::new();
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
            for &n in &a.vehicles {
                let steps = row_steps(a.steps, n);
                let r = loadgen::bare_step(model.model(), n, steps, (steps / 10).max(2));
                bare.insert(n, r.quantile(0.5));
            }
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
        "{:>8} {:>8} {:>7} {:>7} {:>10} {:>10} {:>10} {:>16} {:>10} {:>9}",
        "sessions",
        "vehicles",
        "mode",
        "steps",
        "p50 ms",
        "p99 ms",
        "max ms",
        "vehicle-steps/s",
        "step ms",
        "p50/step"
    );
    for &s in &a.sessions {
        for &n in &a.vehicles {
            for &m in &modes {
                let steps = row_steps(a.steps, n);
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
                let (step, ratio) = match bare.get(&n) {
                    Some(&b) => (
                        format!("{:.3}", ms(b)),
                        format!("{:.2}×", r.quantile(0.5).as_secs_f64() / b.as_secs_f64()),
                    ),
                    None => ("-".into(), "-".into()),
                };
                println!(
                    "{:>8} {:>8} {:>7} {:>7} {:>10.3} {:>10.3} {:>10.3} {:>16.0} {:>10} {:>9}",
                    s,
                    n,
                    m.to_string(),
                    steps,
                    ms(r.quantile(0.5)),
                    ms(r.quantile(0.99)),
                    ms(r.quantile(1.0)),
                    r.throughput(),
                    step,
                    ratio
                );
            }
        }
    }
    if !bare.is_empty() {
        println!(
            "\nstep ms: p50 of the bare model step on the same inputs in this process \
             (CarFollowingModel::step, as the server calls it, measured before the server \
             started); p50/step: the round trip's p50 over it, the server's and the wire's share"
        );
    }
    Ok(())
}

/// Measured steps of a row of `n` vehicles: fewer for big batches, to keep each row to a few
/// seconds.
fn row_steps(steps: usize, n: usize) -> usize {
    if n >= 10_000 {
        (steps / 10).max(20)
    } else {
        steps
    }
}
