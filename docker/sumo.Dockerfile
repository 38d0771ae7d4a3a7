# syntax=docker/dockerfile:1
#
# SUMO (Debian's package, 1.15 with libsumo) + the bridge, `python3 -m platoon_bridge`.
#
#   docker build -f docker/sumo.Dockerfile -t platoon-sumo:0.1.0 .          # from the repo root
#   docker run --rm platoon-sumo:0.1.0 scenario --sumo-only --config ring --out /out/ring
#   docker run --rm -v "$PWD/../shared/data:/data:ro" -e PLATOON_DATA_DIR=/data \
#       platoon-sumo:0.1.0 replay --server HOST:50051 --token "$TOKEN" --out /out/replay
#
# Debian's SUMO Python bindings import only under Debian's /usr/bin/python3, and the gRPC stubs
# must come from Debian's protoc (PyPI's grpcio-tools writes stubs that Debian's grpcio 1.51
# cannot run): everything here is apt. Building needs registry access (debian image) and the
# Debian mirrors.
FROM debian:bookworm-slim
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        python3 sumo sumo-tools python3-grpcio python3-protobuf protobuf-compiler protobuf-compiler-grpc python3-matplotlib \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/platoon
# The bridge finds the contract in ../proto relative to its package (platoon_bridge/stubs.py).
COPY proto ./proto
COPY sumo_scenarios ./sumo_scenarios
ENV PYTHONPATH=/opt/platoon/sumo_scenarios \
    PYTHONDONTWRITEBYTECODE=1 \
    PLATOON_DATA_DIR=/data
# Generate the stubs at build time, as root: at run time they are up to date (the .proto's
# SHA-256 matches) and the non-root user never needs to write into the package.
RUN python3 -m platoon_bridge stubs --force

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
