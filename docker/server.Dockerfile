# syntax=docker/dockerfile:1
#
# The inference server, `platoon serve`, with the shipped models. From the repository root:
#
#   docker build -f docker/server.Dockerfile -t platoon-server:0.1.0 .       # Rust built inside
#   docker run --rm -p 127.0.0.1:50051:50051 -e PLATOON_TOKEN="$(openssl rand -hex 24)" platoon-server:0.1.0
#
# Without a registry (podman here, docker/check.sh): a binary built outside, and a base image
# made locally (docker/README.md):
#
#   cargo build --release --locked --bin platoon && install -D -s target/release/platoon docker/dist/platoon
#   podman build --format docker --target prebuilt --build-arg RUNTIME_IMAGE=localhost/debian:bookworm \
#       -f docker/server.Dockerfile -t platoon-server:0.1.0 .
#
# Authentication (a choice, see docker/README.md): the image listens on 0.0.0.0, and
# `platoon serve` refuses a non-loopback address without a token. The image sets neither
# PLATOON_TOKEN nor PLATOON_ALLOW_UNAUTHENTICATED, so a container started without one of them
# exits at once with a message naming both: a published port is never open to anyone by accident.
# Give PLATOON_TOKEN (>= 16 printable characters) at run time; only docker/compose.yaml, whose
# network is internal (no published port, no route out), sets PLATOON_ALLOW_UNAUTHENTICATED=true.
# The gRPC health service needs no token, so the HEALTHCHECK below works either way.

# The base images, as build arguments: today's defaults need a registry; here they are local.
# RUST_IMAGE's tag matches rust-version in Cargo.toml; bookworm = the runtime's glibc.
ARG RUST_IMAGE=rust:1.95-slim-bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

# --- The release binary, built inside (the default target, `server`) ---------------------------
# Pure-Rust dependency tree (protox compiles the .proto, no protoc, no C libraries): the slim
# image is enough. Not built with `--target prebuilt` (unused stages are skipped).
FROM ${RUST_IMAGE} AS binary
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY crates ./crates
COPY proto ./proto
COPY tests ./tests
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin platoon \
    && install -s -m 0755 target/release/platoon /platoon

# --- What both targets share ---------------------------------------------------------------------
FROM ${RUNTIME_IMAGE} AS runtime
# The binary links only glibc, libm and libgcc_s, all in the slim (and the minbase) image: no
# packages to add. It is its own health probe (`platoon health`): nothing else is downloaded.
RUN groupadd --system --gid 10001 platoon \
    && useradd --system --uid 10001 --gid platoon --home-dir /nonexistent --shell /usr/sbin/nologin platoon
COPY models /opt/platoon/models
# Shipped models (`--model int-lstm`) are looked up in PLATOON_MODELS_DIR; a checkpoint folder
# of your own can be mounted anywhere and named by path (PLATOON_MODEL=/models/mine).
# `platoon health` reads PLATOON_LISTEN too: it asks where the server listens.
ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    PLATOON_MODELS_DIR=/opt/platoon/models \
    PLATOON_MODEL=int-lstm \
    PLATOON_LISTEN=0.0.0.0:50051 \
    PLATOON_METRICS_LISTEN=0.0.0.0:9464 \
    PLATOON_LOG_FORMAT=json
# 50051: gRPC (platoon.v1.CarFollowing, grpc.health.v1, reflection); 9464: GET /metrics.
EXPOSE 50051 9464
USER 10001:10001
# SERVING once the model is loaded; NOT_SERVING while draining after SIGTERM (the named service;
# the empty service "" stays SERVING until the process ends). (podman keeps a HEALTHCHECK only
# in `--format docker` images.)
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
    CMD ["/usr/local/bin/platoon", "health", "--timeout", "2"]
# SIGTERM starts a graceful drain of PLATOON_DRAIN_DEADLINE (10 s): give `docker stop` more.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/platoon", "serve"]

# --- `--target prebuilt`: the binary built outside, at docker/dist/platoon -----------------------
FROM runtime AS prebuilt
COPY docker/dist/platoon /usr/local/bin/platoon

# --- The default target: the binary built in the first stage ---------------------------------------
FROM runtime AS server
COPY --from=binary /platoon /usr/local/bin/platoon
