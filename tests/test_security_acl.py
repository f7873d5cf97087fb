"""Hostile requests with each login of the shipped access control, and the shipped TLS setup.

A real router (deploy/zenoh_router.py with deploy/zenoh/acl.json5, logins from
deploy/make_secrets.sh); in this process a water field service logged in as ``water`` and a
recorded physics logged in as ``physics`` (the real service classes).  Every other login then
tries what it should not be able to do: read a file through ``spawn``, stop or reset the run,
take the physics' own field lane, flood the fields, serve a field it does not own.  Each attempt
is refused (by the router, or by the service with a one-line error), and the physics keeps
stepping with the same field values.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from wakefield.codec import encode_arrays, encode_json
from wakefield.config.scenario import load_scenario
from wakefield.fields.base import FieldInfo, check_points
from wakefield.keys import Keys
from wakefield.run import free_port
from wakefield.transport import open_session, serve_field, zenoh_config

REPO = Path(__file__).resolve().parents[1]
DEPLOY = REPO / "deploy"
WORLD = "hostile"
KEYS = Keys(WORLD)
ROLES = ("viewer", "operator", "rerun", "mavlink", "water", "wind", "waves")

SCENARIO = f"""\
name: hostile
world: {WORLD}
seed: 5
duration: 30.0
physics: {{dt: 0.002, field_rate_hz: 20, output_rate_hz: 10}}
fields:
  water: [{{type: uniform, velocity: [0.3, 0.0]}}]
boats:
  - id: b1
    boat: {REPO / "boats" / "differential.yaml"}
    controller: {{type: constant, actuators: {{left: 1600, right: 1600}}}}
"""


def start_router(tmp: Path, config: str, endpoint: str, secrets: Path, tls: bool = False):
    sets = [f'transport/auth/usrpwd/dictionary_file="{secrets / "logins.txt"}"']
    if tls:
        sets += [f'transport/link/tls/listen_certificate="{secrets / "router.pem"}"',
                 f'transport/link/tls/listen_private_key="{secrets / "router.key"}"']  # fmt: skip
    log = tmp / f"router-{config}.log"
    argv = [sys.executable, str(DEPLOY / "zenoh_router.py"), "-c", str(DEPLOY / "zenoh" / config),
            "--listen", endpoint, *[a for s in sets for a in ("--set", s)]]  # fmt: skip
    fh = log.open("w")
    proc = subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    deadline = time.monotonic() + 20
    while "zenoh router ready" not in log.read_text():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(log.read_text())
        time.sleep(0.05)
    return proc, fh


@pytest.fixture(scope="module")
def secrets(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("secrets") / "s"
    subprocess.run(["bash", str(DEPLOY / "make_secrets.sh"), str(d)], check=True,
                   capture_output=True, timeout=60)  # fmt: skip
    return d


def login(endpoint: str, role: str | None, secrets: Path, tls: bool = False) -> zenoh.Config:
    env: dict[str, str] = {}
    if role is not None:
        env = {"WAKEFIELD_ZENOH_USER": role,
               "WAKEFIELD_ZENOH_PASSWORD_FILE": str(secrets / f"{role}.password")}  # fmt: skip
    if tls:
        env["WAKEFIELD_ZENOH_TLS_CA"] = str(secrets / "ca.pem")
    conf = zenoh_config(config_file=str(DEPLOY / "zenoh/client.json5"), connect=[endpoint], env=env)
    conf.insert_json5("connect/timeout_ms", '{"client": 5000}')
    return conf


class Water:
    """A uniform current whose queries are counted (to see who reached it)."""

    kind = "water"

    def __init__(self, kind: str = "water") -> None:
        self.kind = kind

    def sample(self, points, t):
        p = check_points(points, max_points=10**7)
        v = np.tile([0.3, 0.0, 0.0], (len(p), 1))
        return {"velocity": v, "depth": np.full(len(p), 5.0), "inside": np.ones(len(p), bool)}

    def info(self):
        return FieldInfo(kind=self.kind, description="test current")


def first_reply(session, key: str, payload: bytes = b"", timeout: float = 2.0):
    for rep in session.get(key, payload=payload, timeout=timeout):
        if rep.ok is not None:
            return "ok", rep.ok.payload.to_bytes()
        return "err", rep.err.payload.to_bytes()
    return "none", b""


@pytest.fixture(scope="module")
def deployment(tmp_path_factory, secrets):
    """Router, water service and physics (paused, recorded), each with its own login."""
    from services.physics.service import PhysicsService
    from wakefield.outputs import RunRecorder

    tmp = tmp_path_factory.mktemp("hostile")
    ep = f"tcp/127.0.0.1:{free_port()}"
    router, fh = start_router(tmp, "acl.json5", ep, secrets)
    scen = tmp / "hostile.yaml"
    scen.write_text(SCENARIO)
    loaded = load_scenario(scen)
    try:
        with (
            open_session(login(ep, "water", secrets)) as s_water,
            open_session(login(ep, "physics", secrets)) as s_phys,
            open_session(login(ep, "operator", secrets)) as s_op,
        ):
            srv = serve_field(s_water, Water(), keys=KEYS)
            token = s_water.liveliness().declare_token(KEYS.alive("water"))
            svc = PhysicsService(s_phys, loaded, paused=True, field_timeout=5, field_retry=20)
            svc.fields["water"].wait_ready(20)
            svc.recorder = RunRecorder(tmp / "out", loaded, actuator_names=["left", "right"],
                                       mode="services")  # fmt: skip
            stop = threading.Event()
            th = threading.Thread(target=svc.run, args=(loaded.scenario.duration, stop))
            th.start()
            deadline = time.monotonic() + 20
            while first_reply(s_op, KEYS.control("step"), encode_json({"steps": 1}))[0] != "ok":
                assert time.monotonic() < deadline, "the operator cannot step the physics"
            try:
                yield {"ep": ep, "svc": svc, "srv": srv, "operator": s_op, "thread": th}
            finally:
                stop.set()
                th.join(10)
                svc.recorder.close(status="stopped")
                svc.close()
                token.undeclare()
                srv.close()
    finally:
        router.terminate()
        router.wait(10)
        fh.close()


@pytest.mark.parametrize("role", ROLES)
def test_no_login_reads_a_file_stops_the_run_or_takes_the_physics_lane(deployment, secrets, role):
    d = deployment
    svc, srv = d["svc"], d["srv"]
    t_before, served_before = svc.sim.t, srv.queries
    counts_before = dict(svc.control_counts)
    with open_session(login(d["ep"], role, secrets)) as s:
        time.sleep(0.3)  # declarations reach the router
        # spawn with a path: the router refuses the query, or the physics refuses the path
        req = json.dumps({"id": "x", "boat": "/etc/passwd"}).encode()
        kind, body = first_reply(s, KEYS.control("spawn"), req)
        assert kind in ("none", "err"), (role, body)
        assert b"root:" not in body and len(body) < 400
        assert kind == "none" or role in ("operator", "mavlink")  # only those may send control
        # pause and reset: only the logins with control rights may (theirs is no attack)
        if role not in ("operator", "mavlink"):
            for op in ("pause", "reset"):
                assert first_reply(s, KEYS.control(op))[0] == "none", (role, op)
        # the physics' own lane is the physics' alone
        q = encode_arrays({"points": np.zeros((10, 3))}, {"t": 0.0})
        assert first_reply(s, KEYS.field_physics("water"), q)[0] == "none", role
        # other clients' lane: bounded (an oversized query is refused by the service)
        big = encode_arrays({"points": np.zeros((200_000, 3))}, {"t": 0.0})
        kind, body = first_reply(s, KEYS.field_sample("water"), big, timeout=5)
        if role in ("viewer", "operator", "rerun"):
            assert kind == "err" and b"65536" in body, (role, body)
        else:
            assert kind == "none", role
        # a field service of another kind cannot stand in for the water service
        if role in ("wind", "waves", "viewer"):
            fake = serve_field(s, Water(), keys=KEYS)  # claims the water keys
            time.sleep(0.3)
            for _ in range(3):
                ok = first_reply(d["operator"], KEYS.control("step"), encode_json({"steps": 2}))
                assert ok[0] == "ok"
            assert fake.queries == 0, role
            fake.close()
    # the run goes on, with fields from the real service only; no one else paused or reset it
    kind, body = first_reply(d["operator"], KEYS.control("step"), encode_json({"steps": 2}))
    assert kind == "ok" and json.loads(body)["t"] > t_before
    assert srv.queries > served_before and d["thread"].is_alive()
    if role not in ("operator", "mavlink"):
        for op in ("pause", "reset", "spawn"):
            assert svc.control_counts.get(op, 0) == counts_before.get(op, 0), (role, op)


def test_tls_router_with_logins(tmp_path, secrets):
    port = free_port()
    router, fh = start_router(tmp_path, "acl-tls.json5", f"tls/127.0.0.1:{port}", secrets, tls=True)
    ep = f"tls/localhost:{port}"  # the name the test CA's router certificate carries
    try:
        got: list[bytes] = []
        with (
            open_session(login(ep, "viewer", secrets, tls=True)) as viewer,
            open_session(login(ep, "physics", secrets, tls=True)) as physics,
        ):
            viewer.declare_subscriber(
                KEYS.all_states, lambda smp: got.append(smp.payload.to_bytes())
            )
            deadline = time.monotonic() + 10
            while not got and time.monotonic() < deadline:
                physics.put(KEYS.boat_state("b1"), b'{"t": 1.0}')
                time.sleep(0.1)
            assert got and got[0] == b'{"t": 1.0}'
        for conf in (
            login(ep, "viewer", secrets, tls=False),  # no CA: the certificate is not trusted
            login(f"tcp/127.0.0.1:{port}", "viewer", secrets),  # no TLS at all
        ):
            conf.insert_json5("connect/timeout_ms", '{"client": 1000}')
            with pytest.raises(zenoh.ZError):
                zenoh.open(conf)
    finally:
        router.terminate()
        router.wait(10)
        fh.close()
