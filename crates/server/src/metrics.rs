//! Prometheus metrics: lock-free counters, gauges and one latency histogram, rendered in the text
//! exposition format and served over plain HTTP (`GET /metrics`).

use std::fmt::Write as _;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;

/// A monotonically increasing count.
#[derive(Debug, Default)]
pub struct Counter(AtomicU64);

impl Counter {
    /// Adds one.
    pub fn inc(&self) {
        self.add(1);
    }
    /// Adds `n`.
    pub fn add(&self, n: u64) {
        self.0.fetch_add(n, Ordering::Relaxed);
    }
    /// The current value.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// A value that goes up and down.
#[derive(Debug, Default)]
pub struct Gauge(AtomicI64);

impl Gauge {
    /// Adds `n` (may be negative).
    pub fn add(&self, n: i64) {
        self.0.fetch_add(n, Ordering::Relaxed);
    }
    /// The current value.
    pub fn get(&self) -> i64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Upper bounds of the latency buckets, in seconds (50 µs … 1 s).
pub const LATENCY_BUCKETS_S: [f64; 14] = [
    50e-6, 100e-6, 200e-6, 300e-6, 500e-6, 750e-6, 1e-3, 2e-3, 5e-3, 10e-3, 25e-3, 100e-3, 250e-3,
    1.0,
];

/// A cumulative histogram with [`LATENCY_BUCKETS_S`].
#[derive(Debug, Default)]
pub struct Histogram {
    buckets: [AtomicU64; LATENCY_BUCKETS_S.len()],
    count: AtomicU64,
    sum_ns: AtomicU64,
}

impl Histogram {
    /// Records one observation.
    pub fn observe(&self, d: Duration) {
        let s = d.as_secs_f64();
        if let Some(i) = LATENCY_BUCKETS_S.iter().position(|b| s <= *b) {
            self.buckets[i].fetch_add(1, Ordering::Relaxed);
        }
        self.count.fetch_add(1, Ordering::Relaxed);
        self.sum_ns.fetch_add(
            d.as_nanos().min(u128::from(u64::MAX)) as u64,
            Ordering::Relaxed,
        );
    }
    /// Observations so far.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }
}

/// Every metric the server exports.
#[derive(Debug, Default)]
pub struct Metrics {
    /// Requests by method (index = [`Method`]).
    pub requests: [Counter; 5],
    /// Refused requests by gRPC code (index = code number, 0..=16).
    pub rejected: [Counter; 17],
    /// Server-side time of one step (validation, inference, answer), unary and stream.
    pub step_latency: Histogram,
    /// Vehicle-steps computed.
    pub vehicle_steps: Counter,
    /// Steps answered from the retry cache.
    pub retries: Counter,
    /// Vehicles whose acceleration the safety layer changed.
    pub limited: Counter,
    /// Drop-in vehicle-steps outside the model's operating domain (model weight < 1).
    pub out_of_domain: Counter,
    /// Drop-in vehicle-steps braking harder than the vehicle's decel (safe speed).
    pub emergency_braking: Counter,
    /// Drop-in vehicle-steps by who answered them (index = [`DropInDriver`]).
    pub drop_in_steps: [Counter; 4],
    /// Open sessions.
    pub sessions_active: Gauge,
    /// Vehicles held over all sessions.
    pub vehicles_active: Gauge,
    /// Sessions closed for being idle.
    pub sessions_evicted: Counter,
    /// Vehicles freed for being idle.
    pub vehicles_evicted: Counter,
    /// Requests being handled now.
    pub in_flight: Gauge,
}

/// Who answered a drop-in vehicle-step, for [`Metrics::drop_in_steps`]: the model at full
/// weight, blended with the fallback at its domain's edge, or the fallback alone — on a free road
/// (no leader or stop point within the model's interaction range at the vehicle's speed,
/// `OperatingDomain::interaction_range_at_m`) or behind an obstacle outside the model's domain.
/// (What the server answered; the SUMO bridge's summary says which answers it applied.)
#[derive(Clone, Copy, Debug)]
pub enum DropInDriver {
    /// The model at full weight.
    Learned = 0,
    /// Model and fallback blended.
    Blended = 1,
    /// The fallback's free-road law.
    FreeRoad = 2,
    /// The fallback behind an obstacle outside the model's domain.
    OutOfDomain = 3,
}

impl DropInDriver {
    /// From a decision's model weight and whether the vehicle had a leader or a stop point within
    /// the model's interaction range.
    pub fn of(model_weight: f64, has_obstacle: bool) -> Self {
        if !has_obstacle && model_weight <= 0.0 {
            DropInDriver::FreeRoad
        } else if model_weight >= 1.0 {
            DropInDriver::Learned
        } else if model_weight > 0.0 {
            DropInDriver::Blended
        } else {
            DropInDriver::OutOfDomain
        }
    }
}

const DRIVER_NAMES: [&str; 4] = ["learned", "blended", "free_road", "out_of_domain"];

/// The RPC methods, for [`Metrics::requests`].
#[derive(Clone, Copy, Debug)]
pub enum Method {
    /// `GetModel`.
    GetModel = 0,
    /// `OpenSession`.
    OpenSession = 1,
    /// `Step`.
    Step = 2,
    /// One message of `StepStream`.
    StepStream = 3,
    /// `CloseSession`.
    CloseSession = 4,
}

const METHOD_NAMES: [&str; 5] = [
    "GetModel",
    "OpenSession",
    "Step",
    "StepStream",
    "CloseSession",
];

const CODE_NAMES: [&str; 17] = [
    "OK",
    "CANCELLED",
    "UNKNOWN",
    "INVALID_ARGUMENT",
    "DEADLINE_EXCEEDED",
    "NOT_FOUND",
    "ALREADY_EXISTS",
    "PERMISSION_DENIED",
    "RESOURCE_EXHAUSTED",
    "FAILED_PRECONDITION",
    "ABORTED",
    "OUT_OF_RANGE",
    "UNIMPLEMENTED",
    "INTERNAL",
    "UNAVAILABLE",
    "DATA_LOSS",
    "UNAUTHENTICATED",
];

impl Metrics {
    /// Counts a request of `method`.
    pub fn request(&self, method: Method) {
        self.requests[method as usize].inc();
    }

    /// Counts a refused request.
    pub fn reject(&self, code: tonic::Code) {
        let i = (code as usize).min(self.rejected.len() - 1);
        self.rejected[i].inc();
    }

    /// The Prometheus text exposition of every metric.
    pub fn render(&self) -> String {
        let mut out = String::new();
        let w = &mut out;
        let _ = writeln!(
            w,
            "# HELP platoon_requests_total gRPC requests received, by method."
        );
        let _ = writeln!(w, "# TYPE platoon_requests_total counter");
        for (name, c) in METHOD_NAMES.iter().zip(&self.requests) {
            let _ = writeln!(w, "platoon_requests_total{{method=\"{name}\"}} {}", c.get());
        }
        let _ = writeln!(
            w,
            "# HELP platoon_drop_in_vehicle_steps_total Drop-in vehicle-steps, by who answered: \
             the model at full weight, blended, the fallback on a free road or outside the domain."
        );
        let _ = writeln!(w, "# TYPE platoon_drop_in_vehicle_steps_total counter");
        for (name, c) in DRIVER_NAMES.iter().zip(&self.drop_in_steps) {
            let _ = writeln!(
                w,
                "platoon_drop_in_vehicle_steps_total{{driver=\"{name}\"}} {}",
                c.get()
            );
        }
        let _ = writeln!(
            w,
            "# HELP platoon_rejected_total Requests refused, by gRPC status code."
        );
        let _ = writeln!(w, "# TYPE platoon_rejected_total counter");
        for (name, c) in CODE_NAMES.iter().zip(&self.rejected) {
            if c.get() > 0 {
                let _ = writeln!(w, "platoon_rejected_total{{code=\"{name}\"}} {}", c.get());
            }
        }
        let h = &self.step_latency;
        let _ = writeln!(
            w,
            "# HELP platoon_step_latency_seconds Server-side time of one step (validation, inference, answer)."
        );
        let _ = writeln!(w, "# TYPE platoon_step_latency_seconds histogram");
        let mut cumulative = 0;
        for (b, c) in LATENCY_BUCKETS_S.iter().zip(&h.buckets) {
            cumulative += c.load(Ordering::Relaxed);
            let _ = writeln!(
                w,
                "platoon_step_latency_seconds_bucket{{le=\"{b}\"}} {cumulative}"
            );
        }
        let count = h.count();
        let _ = writeln!(
            w,
            "platoon_step_latency_seconds_bucket{{le=\"+Inf\"}} {count}"
        );
        let _ = writeln!(
            w,
            "platoon_step_latency_seconds_sum {}",
            h.sum_ns.load(Ordering::Relaxed) as f64 * 1e-9
        );
        let _ = writeln!(w, "platoon_step_latency_seconds_count {count}");
        for (name, kind, help, value) in [
            (
                "platoon_vehicle_steps_total",
                "counter",
                "Vehicle-steps computed.",
                self.vehicle_steps.get() as i64,
            ),
            (
                "platoon_step_retries_total",
                "counter",
                "Steps answered again from the retry cache.",
                self.retries.get() as i64,
            ),
            (
                "platoon_safety_limited_total",
                "counter",
                "Accelerations changed by the safety layer.",
                self.limited.get() as i64,
            ),
            (
                "platoon_out_of_domain_total",
                "counter",
                "Drop-in vehicle-steps outside the model's operating domain.",
                self.out_of_domain.get() as i64,
            ),
            (
                "platoon_emergency_braking_total",
                "counter",
                "Drop-in vehicle-steps braking beyond the vehicle's decel (safe speed).",
                self.emergency_braking.get() as i64,
            ),
            (
                "platoon_sessions_active",
                "gauge",
                "Open sessions.",
                self.sessions_active.get(),
            ),
            (
                "platoon_vehicles_active",
                "gauge",
                "Vehicles whose state is held, over all sessions.",
                self.vehicles_active.get(),
            ),
            (
                "platoon_sessions_evicted_total",
                "counter",
                "Sessions closed after their idle timeout.",
                self.sessions_evicted.get() as i64,
            ),
            (
                "platoon_vehicles_evicted_total",
                "counter",
                "Vehicles freed after their idle timeout.",
                self.vehicles_evicted.get() as i64,
            ),
            (
                "platoon_requests_in_flight",
                "gauge",
                "Requests being handled now.",
                self.in_flight.get(),
            ),
        ] {
            let _ = writeln!(w, "# HELP {name} {help}");
            let _ = writeln!(w, "# TYPE {name} {kind}");
            let _ = writeln!(w, "{name} {value}");
        }
        out
    }
}

/// One HTTP/1.1 response that closes the connection.
fn http_response(status: &str, content_type: &str, body: &str) -> String {
    format!(
        "HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
}

/// Serves `GET /metrics` (and `GET /` as the same) on `listener` until the task is dropped.
/// A deliberately small HTTP/1.1 responder: one request per connection, then close.
pub async fn serve_http(listener: TcpListener, metrics: std::sync::Arc<Metrics>) {
    loop {
        let Ok((mut sock, _)) = listener.accept().await else {
            continue;
        };
        let metrics = metrics.clone();
        tokio::spawn(async move {
            let mut buf = vec![0u8; 4096];
            let mut len = 0;
            // Read until the end of the request head (or a full buffer, or 2 s).
            let read = tokio::time::timeout(Duration::from_secs(2), async {
                while len < buf.len() {
                    match sock.read(&mut buf[len..]).await {
                        Ok(0) | Err(_) => break,
                        Ok(k) => {
                            len += k;
                            if buf[..len].windows(4).any(|w| w == b"\r\n\r\n") {
                                break;
                            }
                        }
                    }
                }
            })
            .await;
            if read.is_err() {
                return;
            }
            let head = String::from_utf8_lossy(&buf[..len]);
            let mut parts = head.split_whitespace();
            let (method, path) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
            let response = if method == "GET" && (path == "/metrics" || path == "/") {
                http_response("200 OK", "text/plain; version=0.0.4", &metrics.render())
            } else {
                http_response(
                    "404 Not Found",
                    "text/plain",
                    "only GET /metrics is served here\n",
                )
            };
            let _ = sock.write_all(response.as_bytes()).await;
            let _ = sock.shutdown().await;
        });
    }
}
