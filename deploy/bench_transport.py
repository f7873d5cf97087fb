#!/usr/bin/env python3
"""What a router in the middle costs: field-query round trips, peer to peer vs through a router.

The physics makes one batched query per field per field step (20 Hz by default), so the round
trip of a query bounds how fast a world can run.  This prints the median and 95th percentile
round trip of ``--n`` water-field queries of ``--points`` points each, on loopback, for:
peer to peer (``wakefield run``), client -> router -> client (compose), the same through a router
with access control and logins (docker-compose.secure.yml), and with two replicas of the field
behind the same key.  Short by default (a few seconds)::

    python deploy/bench_transport.py [--n 300] [--points 64]
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from wakefield.fields.base import FieldInfo, check_points
from wakefield.keys import Keys
from wakefield.transport import RemoteField, open_session, serve_field, zenoh_config

DEPLOY = Path(__file__).resolve().parent
KEYS = Keys("bench")


class Ramp:
    kind = "water"

    def sample(self, points, t):
        p = check_points(points)
        n = len(p)
        return {"velocity": 0.01 * p, "depth": np.full(n, 5.0), "inside": np.ones(n, bool)}

    def info(self):
        return FieldInfo(kind="water", description="ramp", bounds=[[-1, -1, -1], [1, 1, 1]])


def _ep() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _time(remote: RemoteField, n: int, points: int) -> tuple[float, float]:
    pts = np.random.default_rng(0).uniform(-50, 50, (points, 3))
    for _ in range(10):  # warm-up: routes, buffers
        remote.sample(pts, 0.0)
    dt = []
    for i in range(n):
        t0 = time.perf_counter()
        remote.sample(pts, 0.05 * i)
        dt.append(time.perf_counter() - t0)
    return statistics.median(dt) * 1e3, float(np.percentile(dt, 95)) * 1e3


def run(layout: str, n: int, points: int) -> tuple[float, float]:
    ep = _ep()
    with ExitStack() as st:
        if layout == "peer":
            server = st.enter_context(open_session(zenoh_config(listen=[ep], env={})))
            client = st.enter_context(open_session(zenoh_config(connect=[ep], env={})))
            servers = [server]
        else:
            secure = layout == "router+acl"
            rconf = zenoh_config(
                config_file=str(DEPLOY / "zenoh" / ("acl.json5" if secure else "router.json5")),
                mode="router",
                listen=[ep],
            )
            secrets = Path(st.enter_context(tempfile.TemporaryDirectory())) / "s"
            if secure:  # the logins of a secure deployment, made as deploy/make_secrets.sh does
                subprocess.run(["bash", str(DEPLOY / "make_secrets.sh"), str(secrets)],
                               check=True, capture_output=True)  # fmt: skip
                dictionary = json.dumps(str(secrets / "logins.txt"))
                rconf.insert_json5("transport/auth/usrpwd/dictionary_file", dictionary)
            st.enter_context(open_session(rconf))

            def client_conf(role: str):
                env = {}
                if secure:
                    pw = str(secrets / f"{role}.password")
                    env = {"WAKEFIELD_ZENOH_USER": role, "WAKEFIELD_ZENOH_PASSWORD_FILE": pw}
                f = DEPLOY / "zenoh" / "client.json5"
                return zenoh_config(config_file=str(f), connect=[ep], env=env)

            replicas = 2 if layout == "router x2 replicas" else 1
            servers = [
                st.enter_context(open_session(client_conf("water"))) for _ in range(replicas)
            ]
            client = st.enter_context(open_session(client_conf("physics")))
        decls = [serve_field(s, Ramp(), keys=KEYS) for s in servers]
        time.sleep(0.5)
        remote = RemoteField(client, "water", keys=KEYS, timeout=5, lane="physics")
        out = _time(remote, n, points)
        for d in decls:
            d.close()
        return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=300, help="queries per layout")
    ap.add_argument("--points", type=int, default=64, help="points per query")
    ns = ap.parse_args()
    print(f"{ns.n} water queries of {ns.points} points on the physics lane, loopback; round "
          "trip in ms, and the median against peer to peer measured in this run")  # fmt: skip
    print(f"{'layout':22s} {'median':>8s} {'p95':>8s} {'x peer':>8s}")
    base = None
    for layout in ("peer", "router", "router+acl", "router x2 replicas"):
        med, p95 = run(layout, ns.n, ns.points)
        base = base or med
        print(f"{layout:22s} {med:8.3f} {p95:8.3f} {med / base:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
