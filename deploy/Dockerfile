# syntax=docker/dockerfile:1
# One image for every Wakefield service; each container runs `wakefield serve <service> ...`.
#
#   docker build -f deploy/Dockerfile -t wakefield:0.1.0 .        (from the repository root)
#   docker run --rm wakefield:0.1.0 serve water /wakefield/scenarios/demo.yaml
#
# Stage 1 builds the wheels and a virtual environment with compilers at hand; stage 2 is the slim
# runtime with that environment only (no compilers, no pip cache), running as an unprivileged user.
# The base is pinned by tag; pin it by digest too for reproducible builds:
#   docker buildx imagetools inspect python:3.11.7-slim-bookworm   (copy the index digest)
#   docker build --build-arg PYTHON_IMAGE=python:3.11.7-slim-bookworm@sha256:<digest> ...
# Python dependencies are pinned in deploy/requirements.lock (python deploy/make_lock.py).

ARG PYTHON_IMAGE=python:3.11.7-slim-bookworm

FROM ${PYTHON_IMAGE} AS builder
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
# compilers for the dependencies that ship no wheel for this platform (pybullet)
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential=12.9 \
    && rm -rf /var/lib/apt/lists/*
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:$PATH
RUN python -m venv /opt/venv
COPY deploy/requirements.lock /tmp/requirements.lock
RUN pip install --no-compile -r /tmp/requirements.lock
WORKDIR /src
COPY pyproject.toml README.md ./
COPY wakefield ./wakefield
COPY services ./services
COPY gateways ./gateways
# the project itself: no dependency resolution here, everything is pinned above
RUN pip install --no-deps --no-compile . \
    && python -m compileall -q /opt/venv/lib

FROM ${PYTHON_IMAGE} AS runtime
LABEL org.opencontainers.image.title="wakefield" \
      org.opencontainers.image.description="USV simulator services (Zenoh)" \
      org.opencontainers.image.licenses="Apache-2.0"
RUN groupadd --system --gid 1000 wakefield \
    && useradd --system --uid 1000 --gid wakefield --create-home --home-dir /home/wakefield \
       --shell /usr/sbin/nologin wakefield \
    && mkdir -p /runs /data \
    && chown wakefield:wakefield /runs
COPY --from=builder /opt/venv /opt/venv
COPY deploy/healthcheck.py deploy/zenoh_router.py /opt/wakefield/
# Zenoh configurations only: no login, password or key is in deploy/zenoh (make_secrets.sh writes
# them to deploy/secrets, which the build context leaves out; compose mounts them at run time)
COPY deploy/zenoh /etc/wakefield/zenoh
COPY scenarios /wakefield/scenarios
COPY boats /wakefield/boats
COPY sites /wakefield/sites
ENV VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    RERUN_TELEMETRY_ENABLED=false \
    WAKEFIELD_ZENOH_CONFIG=/etc/wakefield/zenoh/client.json5 \
    WAKEFIELD_DATA=/data
# numeric, so that runtimes without /etc/passwd lookups (Kubernetes runAsNonRoot) accept it
USER 1000:1000
WORKDIR /home/wakefield
# 7447: Zenoh (when a service listens itself); 14550-14559/udp: MAVLink; 9876/9090: Rerun
EXPOSE 7447/tcp 14550-14559/udp 9876/tcp 9090/tcp
# The service's own liveliness token: healthcheck.py finds which service the container runs
# (`serve <name>` in its command line); compose files name it explicitly as well.
HEALTHCHECK --interval=10s --timeout=8s --start-period=60s --retries=3 \
    CMD ["python", "/opt/wakefield/healthcheck.py", "--auto"]
ENTRYPOINT ["wakefield"]
CMD ["--help"]
