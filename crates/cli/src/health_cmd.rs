//! `platoon health`: asks a server's `grpc.health.v1` service, for people, scripts, the server
//! image's `HEALTHCHECK` and compose's healthcheck (the image needs no separate probe binary).

use anyhow::Result;
use platoon_server::health;
use std::process::ExitCode;
use std::time::Duration;

/// Flags of `platoon health`.
#[derive(clap::Args, Debug)]
pub struct HealthArgs {
    /// The server, HOST:PORT or http://HOST:PORT. Defaults to where `platoon serve` listens
    /// with the same environment ($PLATOON_LISTEN); an unspecified address (0.0.0.0, [::]) is
    /// asked on loopback, so inside the server's container the default is right.
    #[arg(long, env = "PLATOON_LISTEN", default_value = "127.0.0.1:50051")]
    pub addr: String,
    /// The service asked: `platoon.v1.CarFollowing` (SERVING once the model is loaded,
    /// NOT_SERVING from the start of a drain) or `""` (the server as a whole, SERVING until
    /// the process ends).
    #[arg(long, default_value = health::SERVICE)]
    pub service: String,
    /// Seconds for connecting and answering together.
    #[arg(long, default_value_t = 3.0)]
    pub timeout: f64,
}

/// Prints the status; exit 0 when SERVING, 1 otherwise (not serving, unknown service, no
/// connection, no answer in time): the convention of Docker's and compose's healthchecks.
pub fn run(a: &HealthArgs) -> Result<ExitCode> {
    if !(a.timeout.is_finite() && a.timeout > 0.0 && a.timeout <= 3600.0) {
        anyhow::bail!("--timeout {}: must be seconds in (0, 3600]", a.timeout);
    }
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let shown = if a.service.is_empty() {
        "\"\" (the server)"
    } else {
        &a.service
    };
    match rt.block_on(health::check(
        &a.addr,
        &a.service,
        Duration::from_secs_f64(a.timeout),
    )) {
        Ok(h) => {
            println!("{h} {shown} at {}", a.addr);
            Ok(if h.is_serving() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        Err(e @ health::HealthError::Address { .. }) => Err(e.into()),
        Err(e) => {
            println!("UNREACHABLE {shown}: {e}");
            Ok(ExitCode::FAILURE)
        }
    }
}
