//! The client side of `grpc.health.v1`: what `platoon health`, the server image's
//! `HEALTHCHECK` and compose's healthcheck ask. The server's side is in [`crate::server`]: the
//! named service [`SERVICE`] is SERVING once the model is loaded and NOT_SERVING from the moment
//! a drain starts; the empty service `""` (the server as a whole) stays SERVING until the
//! process ends.

use std::time::Duration;
use tonic::transport::Endpoint;
use tonic_health::pb::HealthCheckRequest;
use tonic_health::pb::health_check_response::ServingStatus;
use tonic_health::pb::health_client::HealthClient;

/// The gRPC service name of the car-following contract, as health reports it.
pub const SERVICE: &str = "platoon.v1.CarFollowing";

/// What a health check found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Health {
    /// The server answered with this status for the service.
    Status(ServingStatus),
    /// The server does not know the service (gRPC `NOT_FOUND`).
    UnknownService,
}

impl Health {
    /// Whether the service is SERVING.
    pub fn is_serving(&self) -> bool {
        matches!(self, Health::Status(ServingStatus::Serving))
    }
}

impl std::fmt::Display for Health {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Health::Status(s) => f.write_str(s.as_str_name()),
            Health::UnknownService => f.write_str("SERVICE_UNKNOWN"),
        }
    }
}

/// Why no status came back.
#[derive(Debug, thiserror::Error)]
pub enum HealthError {
    /// `addr` is not a `HOST:PORT` or `http://HOST:PORT` address.
    #[error("`{addr}` is not an address (HOST:PORT or http://HOST:PORT): {reason}")]
    Address {
        /// The address given.
        addr: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Nothing accepted a connection at the address within the timeout.
    #[error("cannot connect to {uri}: {reason}")]
    Connect {
        /// The URI tried.
        uri: String,
        /// The transport's reason.
        reason: String,
    },
    /// The call failed (other than an unknown service).
    #[error("grpc.health.v1.Health/Check at {uri} failed: {code:?}: {message}")]
    Rpc {
        /// The URI called.
        uri: String,
        /// The gRPC status code.
        code: tonic::Code,
        /// Its message.
        message: String,
    },
    /// No answer within the timeout.
    #[error("no answer from {uri} within {timeout:?}")]
    Timeout {
        /// The URI called.
        uri: String,
        /// The limit.
        timeout: Duration,
    },
}

/// The URI to call for `addr`: `HOST:PORT` gets `http://`; an unspecified listen address
/// (`0.0.0.0`, `[::]`, what a server in a container binds) is asked on the loopback of its
/// family, so that the address a server is told to listen on is also the one to check.
pub fn uri_for(addr: &str) -> Result<String, HealthError> {
    let bad = |reason: &str| HealthError::Address {
        addr: addr.to_string(),
        reason: reason.to_string(),
    };
    let rest = addr.strip_prefix("http://").unwrap_or(addr);
    if rest.is_empty() || rest.contains('/') && !rest.ends_with('/') {
        return Err(bad("expected HOST:PORT"));
    }
    let rest = rest.trim_end_matches('/');
    let rest = match rest.parse::<std::net::SocketAddr>() {
        Ok(sa) if sa.ip().is_unspecified() => {
            let ip: std::net::IpAddr = if sa.is_ipv4() {
                std::net::Ipv4Addr::LOCALHOST.into()
            } else {
                std::net::Ipv6Addr::LOCALHOST.into()
            };
            std::net::SocketAddr::new(ip, sa.port()).to_string()
        }
        Ok(sa) => sa.to_string(),
        Err(_) => {
            let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("no :PORT"))?;
            if host.is_empty() {
                return Err(bad("no host"));
            }
            port.parse::<u16>()
                .map_err(|_| bad("the port is not a number in 0..65535"))?;
            rest.to_string()
        }
    };
    Ok(format!("http://{rest}"))
}

/// The error and its sources, `: `-separated (the transport's own message is only "transport
/// error"; the reason, e.g. "Connection refused", is at the end of the chain).
fn causes(e: &dyn std::error::Error) -> String {
    let mut parts = vec![e.to_string()];
    let mut next = e.source();
    while let Some(s) = next {
        let s_text = s.to_string();
        // hyper and tonic wrap the same message twice.
        if parts.last() != Some(&s_text) {
            parts.push(s_text);
        }
        next = s.source();
    }
    parts.join(": ")
}

/// Asks `grpc.health.v1.Health/Check` for `service` (`""` = the server as a whole) at `addr`;
/// `timeout` bounds the connection and the call together.
pub async fn check(addr: &str, service: &str, timeout: Duration) -> Result<Health, HealthError> {
    let uri = uri_for(addr)?;
    let call = async {
        let endpoint = Endpoint::from_shared(uri.clone()).map_err(|e| HealthError::Address {
            addr: addr.to_string(),
            reason: e.to_string(),
        })?;
        let channel = endpoint
            .connect_timeout(timeout)
            .tcp_nodelay(true)
            .connect()
            .await
            .map_err(|e| HealthError::Connect {
                uri: uri.clone(),
                reason: causes(&e),
            })?;
        let answer = HealthClient::new(channel)
            .check(HealthCheckRequest {
                service: service.to_string(),
            })
            .await;
        match answer {
            Ok(r) => Ok(Health::Status(r.into_inner().status())),
            Err(s) if s.code() == tonic::Code::NotFound => Ok(Health::UnknownService),
            Err(s) => Err(HealthError::Rpc {
                uri: uri.clone(),
                code: s.code(),
                message: s.message().to_string(),
            }),
        }
    };
    match tokio::time::timeout(timeout, call).await {
        Ok(r) => r,
        Err(_) => Err(HealthError::Timeout {
            uri: uri.clone(),
            timeout,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_become_uris() {
        assert_eq!(
            uri_for("127.0.0.1:50051").unwrap(),
            "http://127.0.0.1:50051"
        );
        assert_eq!(uri_for("0.0.0.0:50051").unwrap(), "http://127.0.0.1:50051");
        assert_eq!(uri_for("[::]:7").unwrap(), "http://[::1]:7");
        assert_eq!(
            uri_for("http://server:50051").unwrap(),
            "http://server:50051"
        );
        assert_eq!(uri_for("server:50051").unwrap(), "http://server:50051");
        for bad in [
            "",
            "server",
            ":50051",
            "server:http",
            "server:70000",
            "http://a:1/x",
        ] {
            let e = uri_for(bad).unwrap_err().to_string();
            assert!(e.contains(&format!("`{bad}`")), "{bad}: {e}");
        }
    }
}
