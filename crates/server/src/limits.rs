//! The limits and defaults that protect a long-running server, in one place: the service
//! enforces them, the configuration (`platoon serve`'s flags) sets them.

use std::time::Duration;

/// Longest idle timeout a client may ask for (and a server may be configured with).
pub const MAX_TIMEOUT: Duration = Duration::from_secs(24 * 3600);

/// Limits and defaults that protect a long-running server.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Most sessions open at once.
    pub max_sessions: usize,
    /// Most vehicles one session may hold.
    pub max_vehicles_per_session: usize,
    /// Largest request accepted, in bytes of encoded protobuf.
    pub max_message_bytes: usize,
    /// Default idle timeout of a vehicle.
    pub vehicle_idle: Duration,
    /// Default idle timeout of a session.
    pub session_idle: Duration,
    /// How often idle sessions and vehicles are looked for.
    pub sweep_interval: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 256,
            max_vehicles_per_session: 50_000,
            max_message_bytes: 16 << 20,
            vehicle_idle: Duration::from_secs(60),
            session_idle: Duration::from_secs(600),
            sweep_interval: Duration::from_secs(1),
        }
    }
}
