# syntax=docker/dockerfile:1
#
# The inference server, `platoon serve`, with the shipped models.
#
#   docker build -f docker/server.Dockerfile -t platoon-server:0.1.0 .      # from the repo root
#   docker run --rm -p 50051:50051 -e PLATOON_TOKEN="$(openssl rand -hex 24)" platoon-server:0.1.0
#
# Authentication (a choice, see docker/README.md): the image listens on 0.0.0.0, and
# `platoon serve` refuses a non-loopback address without a token. The image sets neither
# PLATOON_TOKEN nor PLATOON_ALLOW_UNAUTHENTICATED, so a container started without one of them
# exits at once with a message naming both: a published port is never open to anyone by accident.
# Give PLATOON_TOKEN (>= 16 printable characters) at run time; only docker/compose.yaml, whose
# network is internal (no published port, no route out), sets PLATOON_ALLOW_UNAUTHENTICATED=true.
# The gRPC health service needs no token, so the HEALTHCHECK below works either way.
#
# Building needs registry access for the three images below (this project's CI machine has
# none; the file is checked by tests/sumo/test_deploy.py, not built there).

# --- Stage 1: the release binary ---------------------------------------------------------------
# Pure-Rust dependency tree (protox compiles the .proto, no protoc, no C libraries): the slim
# image is enough. The tag matches rust-version in Cargo.toml; bookworm = the runtime's glibc.
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY crates ./crates
COPY proto ./proto
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin platoon \
    && install -m 0755 target/release/platoon /platoon

# --- Stage 2: the gRPC health probe --------------------------------------------------------------
# The official static grpc_health_probe (grpc.health.v1 client), pinned. This stage pulls from
# ghcr.io at build time: it needs registry access like the others.
FROM ghcr.io/grpc-ecosystem/grpc-health-probe:v0.4.38 AS probe

# --- Stage 3: runtime ----------------------------------------------------------------------------
FROM debian:bookworm-slim
# The binary links only glibc, libm and libgcc_s, all in the slim base: no packages to add.
RUN groupadd --system --gid 10001 platoon \
    && useradd --system --uid 10001 --gid platoon --home-dir /nonexistent --shell /usr/sbin/nologin platoon
COPY --from=build /platoon /usr/local/bin/platoon
COPY --from=probe /ko-app/grpc-health-probe /usr/local/bin/grpc_health_probe
COPY models /opt/platoon/models

# Shipped models (`--model int-lstm`) are looked up in PLATOON_MODELS_DIR; a checkpoint folder
# of your own can be mounted anywhere and named by path (PLATOON_MODEL=/models/mine).
ENV PLATOON_MODELS_DIR=/opt/platoon/models \
    PLATOON_MODEL=int-lstm \
    PLATOON_LISTEN=0.0.0.0:50051 \
    PLATOON_METRICS_LISTEN=0.0.0.0:9464 \
    PLATOON_LOG_FORMAT=json
# 50051: gRPC (platoon.v1.CarFollowing, grpc.health.v1, reflection); 9464: GET /metrics.
EXPOSE 50051 9464
USER 10001:10001
# SERVING once the model is loaded; NOT_SERVING while draining after SIGTERM (the named service;
# the empty service "" stays SERVING until the process ends). The port is PLATOON_LISTEN's.
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
    CMD ["/usr/local/bin/grpc_health_probe", "-addr=127.0.0.1:50051", "-service=platoon.v1.CarFollowing", "-connect-timeout=2s", "-rpc-timeout=2s"]
# SIGTERM starts a graceful drain of PLATOON_DRAIN_DEADLINE (10 s): give `docker stop` more.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/platoon", "serve"]
