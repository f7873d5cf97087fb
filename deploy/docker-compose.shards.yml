# Two physics shards sharing one set of field services and one clock, on top of
# docker-compose.yml.  Shard i owns the scenario's boats whose index % 2 == i; shard 0 is the clock
# master and shard 1 follows its clock (it never runs ahead).  The field services are stateless,
# so they can run as several replicas behind the same key: here the waves (the costliest field to
# evaluate) run twice; raise `replicas` of any field service the same way.
#
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.shards.yml up
#
# Outputs: runs/<WAKEFIELD_RUN_NAME>/shard-0 and shard-1 (each with the rows of its own boats).
# For more shards: copy physics-1 as physics-2 ... with --shard 2/N, and use N in every --shard.
# On several hosts, run a shard (and field replicas) per host behind router-to-router.json5.

x-shard: &shard
  image: ${WAKEFIELD_IMAGE:-wakefield:0.1.0}
  init: true
  restart: on-failure
  user: "${WAKEFIELD_UID:-1000}:${WAKEFIELD_GID:-1000}"
  environment:
    WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/client.json5
    WAKEFIELD_ZENOH_CONNECT: ${WAKEFIELD_ROUTER:-tcp/router:7447}
    WAKEFIELD_SCENARIO: ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
    WAKEFIELD_DATA: /data
    PYTHONUNBUFFERED: "1"
  volumes:
    - ${WAKEFIELD_SCENARIOS_DIR:-../scenarios}:/wakefield/scenarios:ro
    - ${WAKEFIELD_BOATS_DIR:-../boats}:/wakefield/boats:ro
    - ${WAKEFIELD_SITES_DIR:-../sites}:/wakefield/sites:ro
    - ${WAKEFIELD_DATA_DIR:-./data}:/data:ro
    - ./zenoh:/etc/wakefield/zenoh:ro
    - ${WAKEFIELD_RUNS_DIR:-./runs}:/runs

services:
  waves:
    deploy:
      replicas: 2

  # shard 0: the clock master; it starts once shard 1 listens to its clock
  physics:
    command:
      - serve
      - physics
      - ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
      - --shard
      - 0/2
      - --out
      - /runs/${WAKEFIELD_RUN_NAME:-latest}/shard-0
      - --overwrite
    depends_on:
      physics-1:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "physics-0"]

  physics-1:
    <<: *shard
    command:
      - serve
      - physics
      - ${WAKEFIELD_SCENARIO:-/wakefield/scenarios/demo.yaml}
      - --shard
      - 1/2
      - --out
      - /runs/${WAKEFIELD_RUN_NAME:-latest}/shard-1
      - --overwrite
    depends_on:
      router:
        condition: service_healthy
      water:
        condition: service_healthy
      wind:
        condition: service_healthy
      waves:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "/opt/wakefield/healthcheck.py", "physics-1"]
      interval: 10s
      timeout: 8s
      retries: 3
      start_period: 60s
