//! The `platoon` gRPC inference server.
//!
//! A simulator opens one session per simulation and, once per simulation step, sends every vehicle
//! it wants driven as columnar arrays (`proto/platoon/v1/car_following.proto`); the server answers
//! with one acceleration per vehicle and keeps each vehicle's LSTM state between steps.
//!
//! - [`served`]: the model served and its description (`GetModel`);
//! - [`session`]: one simulation's state and the whole-request validation of a step;
//! - [`service`]: the tonic service (sessions, limits, eviction, metrics);
//! - [`server`]: configuration, authentication, health, reflection, graceful shutdown;
//! - [`metrics`]: Prometheus counters and the `/metrics` endpoint;
//! - [`loadgen`]: the load generator behind `platoon bench server`.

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
