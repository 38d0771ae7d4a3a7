# syntax=docker/dockerfile:1
#
# SUMO (Debian's package, 1.15 with libsumo) + the bridge, `python3 -m platoon_bridge`.
#
#   docker build -f docker/sumo.Dockerfile -t platoon-sumo:0.1.0 .          # from the repo root
#   docker run --rm platoon-sumo:0.1.0 scenario --sumo-only --config ring --out /out/ring
#   docker run --rm -v "$PWD/../shared/data:/data:ro" -e PLATOON_DATA_DIR=/data \
#       platoon-sumo:0.1.0 replay --server HOST:50051 --token "$TOKEN" --out /out/replay
#
# Without a registry (podman here, docker/check.sh): a base image made locally (docker/README.md),
#
#   podman build --build-arg BASE_IMAGE=localhost/debian:bookworm --format docker \
#       --ignorefile docker/sumo.Dockerfile.dockerignore -f docker/sumo.Dockerfile -t platoon-sumo:0.1.0 .
#
# Debian's SUMO Python bindings import only under Debian's /usr/bin/python3, and the gRPC stubs
# must come from Debian's protoc (PyPI's grpcio-tools writes stubs that Debian's grpcio 1.51
# cannot run): everything here is apt, from the Debian mirror the base image's apt uses.
ARG BASE_IMAGE=debian:bookworm-slim
# The `platoon` binary and the shipped models come from the server image (build it first):
# the bridge asks the binary for the replay's windows (`platoon data windows`), and
# `--spawn-server MODEL` runs it in this container.
ARG SERVER_IMAGE=platoon-server:0.1.0
FROM ${SERVER_IMAGE} AS platoon
# The binary runs (a check at build time). It also makes this stage an image of its own: buildah
# (podman build --layers=false) deletes a stage's image after the build, and a bare FROM stage's
# image is the server image itself.
RUN ["/usr/local/bin/platoon", "--version"]

FROM ${BASE_IMAGE}
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        python3 sumo sumo-tools python3-grpcio python3-protobuf protobuf-compiler protobuf-compiler-grpc python3-matplotlib \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/platoon
# The bridge finds the contract in ../proto relative to its package (platoon_bridge/stubs.py).
COPY proto ./proto
COPY sumo_scenarios ./sumo_scenarios
# The generated-network sweep (scripts/sweep_generated.sh), run as a Job too (k8s/sweep-job.yaml).
COPY scripts/sweep_generated.sh ./scripts/sweep_generated.sh
COPY --from=platoon /usr/local/bin/platoon /usr/local/bin/platoon
COPY --from=platoon /opt/platoon/models /opt/platoon/models
# SUMO_HOME: SUMO's tools (randomTrips.py, which the sweep uses) look for it. The caches of
# fontconfig and matplotlib (the time-space plots) go to /tmp: the user has no home.
ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    SUMO_HOME=/usr/share/sumo \
    XDG_CACHE_HOME=/tmp/cache \
    MPLCONFIGDIR=/tmp/matplotlib \
    PYTHONPATH=/opt/platoon/sumo_scenarios \
    PYTHONDONTWRITEBYTECODE=1 \
    PLATOON_MODELS_DIR=/opt/platoon/models \
    PLATOON_DATA_DIR=/data
# Generate the stubs at build time, as root: at run time they are up to date (the .proto's
# SHA-256 matches) and the non-root user never needs to write into the package. The compiled
# observer of --sumo-only runs (platoon_bridge/observe.py) is built here too, into a cache the
# user reads, with a compiler removed in the same layer: none is in the image.
ENV PLATOON_BRIDGE_CACHE=/opt/platoon/cache
RUN python3 -m platoon_bridge stubs --force
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends g++ \
    && python3 sumo_scenarios/platoon_bridge/observe.py \
    && apt-get purge -y --auto-remove g++ \
    && rm -rf /var/lib/apt/lists/*

RUN groupadd --system --gid 10001 platoon \
    && useradd --system --uid 10001 --gid platoon --home-dir /nonexistent --shell /usr/sbin/nologin platoon \
    && mkdir -p /out /data && chown platoon:platoon /out
# Outputs go under /out (a volume in docker/compose.yaml); recorded data, which cannot ship with
# the project, is mounted read-only at /data for `replay` and `regress`.
VOLUME ["/out"]
USER 10001:10001
WORKDIR /out
ENTRYPOINT ["python3", "-m", "platoon_bridge"]
CMD ["--help"]
