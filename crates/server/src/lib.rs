//! The `platoon` gRPC inference server.
//!
//! A simulator opens one session per simulation and, once per simulation step, sends every vehicle
//! it wants driven as columnar arrays (`proto/platoon/v1/car_following.proto`); the server answers
//! with one acceleration per vehicle and keeps each vehicle's LSTM state between steps.
//!
//! - [`served`]: the model served and its description (`GetModel`);
//! - [`batch`]: a step request checked and converted (`TryFrom<pb::StepRequest>`), its answer;
//! - [`error`]: why a step was refused, and its one mapping to a gRPC status;
//! - [`session`]: one simulation's state, stepped by batches;
//! - [`service`]: the tonic service (sessions, limits, eviction, metrics);
//! - [`limits`]: the limits and defaults a server runs with;
//! - [`server`]: configuration, authentication, health, reflection, graceful shutdown;
//! - [`health`]: the `grpc.health.v1` client behind `platoon health`;
//! - [`metrics`]: Prometheus counters and the `/metrics` endpoint;
//! - [`loadgen`]: the load generator behind `platoon bench server`.

pub mod batch;
mod dropin;
pub mod error;
pub mod health;
pub mod limits;
pub mod loadgen;
pub mod metrics;
pub mod served;
pub mod server;
pub mod service;
pub mod session;

/// The generated protobuf messages and gRPC stubs of `platoon.v1`.
#[allow(missing_docs, clippy::all)]
pub mod pb {
    tonic::include_proto!("platoon.v1");

    /// The encoded file descriptor set of the contract, served by gRPC reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] =
        include_bytes!(concat!(env!("OUT_DIR"), "/platoon_descriptor.bin"));
}

pub use served::ServedModel;
pub use server::{Limits, RunningServer, ServerConfig, ServerError};

/// 64 bits from the operating system's generator (session ids, hash keys).
pub(crate) fn random_u64() -> u64 {
    getrandom::u64().unwrap_or_else(|_| {
        // The OS generator is unavailable only on exotic systems; fall back to the clock,
        // which still differs per call (ids stay unique, just not unguessable).
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64)
    })
}

/// A number from a request as it may appear in an error message or a log: at most 12
/// significant digits (a `dt_s` of 1e300 would otherwise print with 301 digits).
pub(crate) fn bounded_number(x: f64) -> String {
    if x.is_finite() && x != 0.0 && !(1e-6..1e9).contains(&x.abs()) {
        format!("{x:.6e}")
    } else {
        let s = format!("{x}");
        if s.len() > 16 { format!("{x:.12}") } else { s }
    }
}

/// An untrusted string as it may appear in an error message or a log line: quoted, escaped
/// (a newline cannot forge a log line, no control character reaches a terminal) and cut to
/// `max` characters with the full length noted (a 100 KB id must not become a 100 KB status
/// message, past gRPC's 8 KiB metadata limit).
pub(crate) fn bounded_text(s: &str, max: usize) -> String {
    let count = s.chars().count();
    let head: String = s.chars().take(max).collect();
    if count > max {
        format!("{:?}… ({count} characters)", head)
    } else {
        format!("{head:?}")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn bounded_text_escapes_and_cuts() {
        assert_eq!(super::bounded_text("a\nb", 10), "\"a\\nb\"");
        let long = "x".repeat(100_000);
        let b = super::bounded_text(&long, 64);
        assert!(b.len() < 100 && b.ends_with("(100000 characters)"), "{b}");
    }

    #[test]
    fn bounded_number_is_short() {
        assert_eq!(super::bounded_number(1e300), "1.000000e300");
        assert_eq!(super::bounded_number(-1.0), "-1");
        assert_eq!(super::bounded_number(0.5), "0.5");
        assert!(super::bounded_number(f64::NAN).len() <= 16);
        assert!(super::bounded_number(1.0 / 3.0).len() <= 16);
    }
}
