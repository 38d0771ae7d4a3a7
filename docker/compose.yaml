# The server and one SUMO run against it, on one machine.
#
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit
#   docker compose -f docker/compose.yaml cp sumo:/out ./out-compose     # or read the volume
#
# Without a registry (podman, docker/check.sh): build both images first (docker/README.md), then
# `podman-compose -f docker/compose.yaml up --abort-on-container-exit` uses them.
#
# `sumo` waits for the server's gRPC health check, runs the shipped ring road (22 cars, 600 s)
# with the learned model, writes summary.json and timespace.png to the `platoon-out` volume and
# exits. Another scenario: `docker compose -f docker/compose.yaml run --rm sumo scenario
# --server server:50051 --config onramp --out /out/onramp`.
name: platoon

services:
  server:
    build:
      context: ..
      dockerfile: docker/server.Dockerfile
    image: platoon-server:0.1.0
    environment:
      PLATOON_MODEL: int-lstm
      # The network below is internal (no published port, no route out): the only client is
      # the `sumo` service, so the demo runs without a token. Anywhere a port is published,
      # remove this line and set PLATOON_TOKEN instead (on both services: the bridge reads it).
      PLATOON_ALLOW_UNAUTHENTICATED: "true"
    networks: [sim]
    healthcheck:
      # The same check as the image's HEALTHCHECK: grpc.health.v1 where PLATOON_LISTEN says.
      test: ["CMD", "/usr/local/bin/platoon", "health", "--timeout", "2"]
      interval: 5s
      timeout: 3s
      retries: 5
      start_period: 10s
    # SIGTERM drains in-flight calls for PLATOON_DRAIN_DEADLINE (10 s) before the server stops.
    stop_grace_period: 15s

  sumo:
    build:
      context: ..
      dockerfile: docker/sumo.Dockerfile
    image: platoon-sumo:0.1.0
    depends_on:
      server:
        condition: service_healthy
    # The bridge waits up to 60 s for the server itself: podman-compose 1.6.0 on podman 4.3
    # ignores `service_healthy` and starts both at once.
    command: ["scenario", "--server", "server:50051", "--connect-timeout", "60", "--config", "ring",
              "--out", "/out/ring"]
    networks: [sim]
    volumes:
      - platoon-out:/out

networks:
  sim:
    internal: true

volumes:
  platoon-out:
