# The Wakefield service graph on one host: a Zenoh router, the field services (water, wind,
# waves), the physics, the MAVLink gateway and the Rerun gateway.  See docs/deploy.md.
#
#   docker compose -f deploy/docker-compose.yml up --build
#   WAKEFIELD_SCENARIO=/wakefield/scenarios/other.yaml docker compose -f deploy/docker-compose.yml up
#
# Every Wakefield container runs the same image (deploy/Dockerfile) with a different
# `wakefield serve ...` command, as a Zenoh client of the router.  Paths in commands are paths in
# the container: the repository's scenarios/, boats/ and sites/ are mounted on /wakefield/scenarios,
# /wakefield/boats and /wakefield/sites (side by side, so a scenario's ../boats/x.yaml resolves),
# other data files (HEC-RAS, OpenFOAM ...) on /data, run outputs on /runs.
#
# Variables (shell or deploy/.env):
#   WAKEFIELD_SCENARIO    scenario file, path in the container
#   WAKEFIELD_RUN_NAME    output folder under runs/ of the physics (default: latest)
#   WAKEFIELD_ROUTER      Zenoh endpoint of the router for the services (default tcp/router:7447)
#   WAKEFIELD_ZENOH_PORT  host port of the router (default 7447)
#   WAKEFIELD_SCENARIOS_DIR, WAKEFIELD_BOATS_DIR, WAKEFIELD_SITES_DIR
#                         host folders mounted instead of the repository's scenarios/, boats/, sites/
#   WAKEFIELD_DATA_DIR    host folder with the field data files (default deploy/data)
#   WAKEFIELD_RUNS_DIR    host folder for the outputs (default deploy/runs; writable by WAKEFIELD_UID)
#   WAKEFIELD_GCS_HOST    where MAVLink telemetry goes first (default: the Docker host)
#   WAKEFIELD_UID/GID     user the physics writes its outputs as (default 1000:1000)
#   WAKEFIELD_IMAGE       image name:tag (default wakefield:0.1.0, built from deploy/Dockerfile)
# Project name: `-p wakefield` or COMPOSE_PROJECT_NAME=wakefield (no top-level `name:`, so that
# older compose versions validate the file too).

x-wakefield: &wakefield
  image: ${WAKEFIELD_IMAGE:-wakefield:0.1.0}
  build:
    context: ..
    dockerfile: deploy/Dockerfile
  init: true
  restart: unless-stopped
  environment: &wakefield-env
    WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/client.json5
    WAKEFIELD_ZENOH_CONNECT: ${WAKEFIELD_ROUTER:-tcp/router:7447}
    WAKEFIELD_SCENARIO: ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
    WAKEFIELD_DATA: /data
    RERUN_TELEMETRY_ENABLED: "false"
    PYTHONUNBUFFERED: "1"
  volumes:
    - &scenarios-volume ${WAKEFIELD_SCENARIOS_DIR:-../scenarios}:/wakefield/scenarios:ro
    - &boats-volume ${WAKEFIELD_BOATS_DIR:-../boats}:/wakefield/boats:ro
    - &sites-volume ${WAKEFIELD_SITES_DIR:-../sites}:/wakefield/sites:ro
    - &data-volume ${WAKEFIELD_DATA_DIR:-./data}:/data:ro
    - &zenoh-volume ./zenoh:/etc/wakefield/zenoh:ro
  depends_on: &after-router
    router:
      condition: service_healthy

# The liveliness health check of a Wakefield service: <<: *health, then test: with its name.
x-health: &health
  interval: 10s
  timeout: 8s
  retries: 3
  start_period: 60s

services:
  router:
    image: eclipse/zenoh:1.10.2
    restart: unless-stopped
    # REST admin API on the container's loopback only: it is the health check, not an entry point
    command: ["-c", "/etc/zenoh/router.json5", "--rest-http-port", "127.0.0.1:8000"]
    volumes:
      - ./zenoh:/etc/zenoh:ro
    ports:
      - "${WAKEFIELD_ZENOH_PORT:-7447}:7447/tcp"
    healthcheck:
      test: ["CMD", "wget", "-q", "-O", "/dev/null", "http://127.0.0.1:8000/@/local/router"]
      interval: 5s
      timeout: 3s
      retries: 5
      start_period: 10s

  water:
    <<: *wakefield
    command: ["serve", "water", "${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "water"]

  wind:
    <<: *wakefield
    command: ["serve", "wind", "${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "wind"]

  waves:
    <<: *wakefield
    command: ["serve", "waves", "${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}"]
    healthcheck:
      <<: *health
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "waves"]

  # The clock master.  With --out it writes trajectory.csv, summary.json ... to
  # runs/<WAKEFIELD_RUN_NAME>/ and exits at the scenario's duration (so: restart on failure only).
  # --overwrite: a run of the same name (and a restart after a failure) replaces the last one.
  physics:
    <<: *wakefield
    command:
      - serve
      - physics
      - ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
      - --out
      - /runs/${WAKEFIELD_RUN_NAME:-latest}
      - --overwrite
    restart: on-failure
    user: "${WAKEFIELD_UID:-1000}:${WAKEFIELD_GID:-1000}"
    volumes:
      - *scenarios-volume
      - *boats-volume
      - *sites-volume
      - *data-volume
      - *zenoh-volume
      - ${WAKEFIELD_RUNS_DIR:-./runs}:/runs
    depends_on:
      <<: *after-router
      water:
        condition: service_healthy
      wind:
        condition: service_healthy
      waves:
        condition: service_healthy
    healthcheck:
      <<: *health
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "physics"]

  # Ground stations (QGroundControl, MAVProxy, pymavlink scripts) talk MAVLink over UDP: boat i
  # listens on port 14550 + i of this host (e.g. MAVProxy --master=udpout:HOST:14550) and, until
  # a ground station speaks, sends its telemetry to WAKEFIELD_GCS_HOST:14550 + i.
  mavlink:
    <<: *wakefield
    command:
      - serve
      - mavlink
      - ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
      - --bind
      - 0.0.0.0
      - --local-port
      - "14550"
      - --port-step
      - "1"
      - --gcs-host
      - ${WAKEFIELD_GCS_HOST:-host.docker.internal}
    extra_hosts:
      - "host.docker.internal:host-gateway"
    ports:
      - "14550-14559:14550-14559/udp"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "mavlink"]

  # Rerun: gRPC stream on 9876 and the web viewer on 9090, e.g.
  # http://localhost:9090/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9876%2Fproxy
  rerun:
    <<: *wakefield
    command:
      - serve
      - rerun
      - ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
      - --mode
      - serve
      - --bind
      - 0.0.0.0
      - --port
      - "9876"
      - --web-port
      - "9090"
    ports:
      - "9876:9876/tcp"
      - "9090:9090/tcp"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "rerun"]
