"""Least privilege and bounded requests: what a client can make the physics and the field services
do, tested in this process against the real service classes over loopback Zenoh sessions.

* ``sim/spawn`` takes a boat *name* the scenario declares: a path (a system file, an endless
  device, a boat file the scenario does not name) is refused at once, and the reply never
  carries a file's contents.  A spawn during a recorded run keeps the physics running and is in
  the outputs (events, summary, rows).
* Commands, control requests and field queries are bounded; what passes a bound is refused with
  a one-line error and counted, and the service goes on.
* A field service answers the physics' own lane while other clients' oversized or slow queries
  run, and the largest documented query succeeds.
"""

from __future__ import annotations

import csv
import json
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import zenoh

from wakefield.codec import encode_arrays, encode_json
from wakefield.config.scenario import load_scenario
from wakefield.fields.base import FieldInfo, check_points
from wakefield.keys import Keys
from wakefield.run import free_port
from wakefield.transport import open_session, serve_field, zenoh_config

REPO = Path(__file__).resolve().parents[1]
WORLD = "sectest"
KEYS = Keys(WORLD)

SCENARIO = f"""\
name: sec
world: {WORLD}
seed: 3
duration: 2.0
physics: {{dt: 0.002, field_rate_hz: 20, output_rate_hz: 10}}
boats:
  - id: b1
    boat: {REPO / "boats" / "differential.yaml"}
    start: {{x: 0, y: 0, yaw_deg: 0}}
    controller: {{type: constant, actuators: {{left: 1700, right: 1700}}}}
"""


def ask(session, key: str, payload: bytes | str = b"", timeout: float = 5.0):
    """(ok payload or None, error payload or None) of the first reply; (None, None) if none."""
    if isinstance(payload, str):
        payload = payload.encode()
    for rep in session.get(key, payload=payload, timeout=timeout):
        if rep.ok is not None:
            return rep.ok.payload.to_bytes(), None
        return None, rep.err.payload.to_bytes()
    return None, None


def wait_answer(session, key: str, timeout: float = 10.0) -> None:
    """Until the queryable has reached this session (declarations travel asynchronously)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ok, err = ask(session, key, timeout=0.5)
        if ok is not None or err is not None:
            return
        time.sleep(0.05)
    raise AssertionError(f"no queryable on {key}")


@pytest.fixture
def physics(tmp_path):
    """A recorded physics service in a thread, paused (driven by ``sim/step``), and a client."""
    from services.physics.service import PhysicsService
    from wakefield.outputs import RunRecorder

    scen = tmp_path / "sec.yaml"
    scen.write_text(SCENARIO)
    loaded = load_scenario(scen)
    ep = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "out"
    with (
        open_session(zenoh_config(listen=[ep])) as s_phys,
        open_session(zenoh_config(connect=[ep])) as client,
    ):
        svc = PhysicsService(s_phys, loaded, paused=True)
        svc.recorder = RunRecorder(out, loaded, actuator_names=["left", "right"], mode="services")
        stop = threading.Event()
        errors: list[BaseException] = []

        def loop() -> None:
            try:
                svc.run(loaded.scenario.duration, stop)
            except BaseException as exc:  # what a crash of the physics would be
                errors.append(exc)

        th = threading.Thread(target=loop, daemon=True)
        th.start()
        wait_answer(client, KEYS.control("status"))
        try:
            yield svc, client, out, th, errors
        finally:
            stop.set()
            th.join(10)
            if not svc.recorder.closed:
                svc.recorder.close(status="stopped")
            svc.close()


def step(client, n: int = 1):
    return ask(client, KEYS.control("step"), encode_json({"steps": n}))


def test_spawn_takes_a_declared_boat_name_never_a_path(physics, tmp_path):
    svc, client, out, th, errors = physics
    secret = tmp_path / "secret.yaml"
    secret.write_text("name: not-a-boat\nmarker: TOP-SECRET-CONTENT\n")
    hostile = [str(secret), "/etc/passwd", "/dev/zero", "../../../../etc/passwd",
               str(REPO / "boats" / "airboat.yaml"), "airboat", "x" * 5000]  # fmt: skip
    for boat in hostile:
        t0 = time.monotonic()
        ok, err = ask(client, KEYS.control("spawn"), json.dumps({"id": "intruder", "boat": boat}))
        assert ok is None and err is not None, boat
        text = json.loads(err)["error"]
        assert "TOP-SECRET" not in text and "root:" not in text, text
        assert len(text) <= 300 and time.monotonic() - t0 < 3.0  # refused, not read
    # a name the scenario declares: its file stem, or the file as the scenario spells it
    req = {"id": "b2", "boat": "differential", "start": {"x": 20, "y": 5}}
    ok, err = ask(client, KEYS.control("spawn"), json.dumps(req))
    assert err is None and json.loads(ok)["boats"] == ["b1", "b2"]
    # a spawn during a recorded run: the physics keeps stepping, the new boat is in the rows
    for _ in range(3):
        ok, err = step(client)
        assert err is None, err
    assert th.is_alive() and not errors, errors
    svc.recorder.flush()
    with (out / "trajectory.csv").open() as fh:
        boats = {r["boat"] for r in csv.DictReader(fh)}
    assert boats == {"b1", "b2"}
    ev = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    assert {"type": "control", "op": "spawn", "boat": "b2"}.items() <= ev[0].items()


def test_spawn_that_would_break_the_run_is_refused_and_the_physics_goes_on(physics):
    svc, client, out, th, errors = physics
    boat = str(REPO / "boats" / "differential.yaml")  # as the scenario writes it
    bad = [
        {"id": "b3", "boat": boat, "start": {"x": 40},
         "controller": {"type": "constant", "actuators": {"nonexistent": 1500}}},
        {"id": "b4", "boat": boat, "start": {"x": 0.2, "y": 0.1}},  # onto b1
        {"id": "b5", "boat": boat, "start": {"x": float("nan")}},
        {"id": "b1", "boat": boat, "start": {"x": 60}},  # exists
        {"id": "bad/id", "boat": boat},
    ]  # fmt: skip
    for req in bad:
        ok, err = ask(client, KEYS.control("spawn"), json.dumps(req))
        assert ok is None and err is not None, req
    ok, err = step(client, 2)
    assert err is None and json.loads(ok)["boats"] == ["b1"]
    assert th.is_alive() and not errors


def test_commands_are_bounded_and_refused_ones_counted(physics):
    svc, client, out, th, errors = physics
    cmd = KEYS.boat_cmd("b1")
    ok, _ = step(client)  # the route of the commands is known before they are sent
    junk = [
        b"not json", b"[1, 2]", json.dumps({"v": 2, "throttle": 0.1}).encode(),
        json.dumps({"v": 1, "actuators": {"nonexistent": 1500}}).encode(),
        json.dumps({"v": 1, "actuators": {"left": "abc"}}).encode(),
        json.dumps({"v": 1, "throttle": 0.5, "mode": "m" * 500_000}).encode(),
        json.dumps({"v": 1, "throttle": 0.5, "mode": {"nested": 1}}).encode(),
        json.dumps({"v": 1, "actuators": {f"a{i}": 1500 for i in range(40)}}).encode(),
    ]  # fmt: skip
    before = svc.rejected
    for payload in junk:
        # blocking: the default (drop) may lose a message under load (the 500 kB one travels
        # in fragments), and the test counts what the physics refuses, not what Zenoh drops
        client.put(cmd, payload, congestion_control=zenoh.CongestionControl.BLOCK)
    deadline = time.monotonic() + 5
    while svc.rejected - before < len(junk) and time.monotonic() < deadline:
        step(client)
    assert svc.rejected - before == len(junk)
    assert th.is_alive() and not errors
    svc.recorder.flush()
    assert (out / "events.jsonl").stat().st_size < 10_000  # no 500 kB mode was recorded


def test_reset_starts_an_episode_and_step_stops_at_the_duration(physics):
    svc, client, out, th, errors = physics
    ok, err = step(client, 5)
    assert err is None and json.loads(ok)["t"] == pytest.approx(0.25)
    ok, err = ask(client, KEYS.control("reset"))
    assert err is None and json.loads(ok)["t"] == 0.0
    ok, err = step(client, 100_000)  # far more than the 2 s scenario holds
    assert err is None and json.loads(ok)["t"] == pytest.approx(2.0)  # and not one step more
    th.join(10)  # the run is over: the loop ends by itself, not by a crash
    assert not th.is_alive() and not errors and svc.sim.t == pytest.approx(2.0)
    summary = svc.recorder.close(status="ok", control=dict(getattr(svc, "control_counts", {})))
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    episodes = [int(r["episode"]) for r in rows]
    assert episodes[0] == 0 and episodes[-1] == 1 and episodes == sorted(episodes)
    first = [float(r["t"]) for r in rows if r["episode"] == "0"]
    second = [float(r["t"]) for r in rows if r["episode"] == "1"]
    assert max(first) == pytest.approx(0.2) and second[0] == 0.0 and max(second) == 2.0
    ops = [json.loads(x).get("op") for x in (out / "events.jsonl").read_text().splitlines()]
    assert ops == ["step", "reset", "step"]
    assert summary["episodes"] == 2 and summary["control"] == {"step": 2, "reset": 1}


def test_control_requests_are_bounded(physics):
    svc, client, out, th, errors = physics
    for op, payload in [
        ("step", json.dumps({"steps": 0})), ("step", json.dumps({"steps": "many"})),
        ("step", json.dumps({"steps": 10**9})), ("step", json.dumps({"steps": True})),
        ("spawn", json.dumps({"id": "b9", "boat": "differential", "junk": "x" * 20_000})),
        ("spawn", "[]"), ("reset", b"\xff\xfe"),
    ]:  # fmt: skip
        ok, err = ask(client, KEYS.control(op), payload)
        assert ok is None and err is not None and len(json.loads(err)["error"]) <= 300, op
    ok, err = ask(client, KEYS.control("status"))
    assert err is None and json.loads(ok)["boats"] == ["b1"]


# -- field services -----------------------------------------------------------------------
class SlowWater:
    """A water field that costs ``per_point`` seconds of wall time per point (a heavy mesh)."""

    kind = "water"

    def __init__(self, per_point: float = 0.0, extra: int = 0) -> None:
        self.per_point = per_point
        self.extra = extra  # bytes of an additional per-point array in the reply

    def sample(self, points, t):
        p = check_points(points, max_points=10**7)
        time.sleep(self.per_point * len(p))
        out = {"velocity": 0.01 * p, "depth": np.full(len(p), 3.0), "inside": np.ones(len(p), bool)}
        if self.extra:
            out["blob"] = np.zeros((len(p), self.extra // 8))
        return out

    def info(self):
        return FieldInfo(kind="water", description="slow test field")


@pytest.fixture
def field_pair():
    ep = f"tcp/127.0.0.1:{free_port()}"
    with (
        open_session(zenoh_config(listen=[ep])) as server,
        open_session(zenoh_config(connect=[ep])) as c1,
        open_session(zenoh_config(connect=[ep])) as c2,
    ):
        yield server, c1, c2


def _query(n: int, t: float = 0.0) -> bytes:
    return encode_arrays({"points": np.zeros((n, 3))}, {"t": t})


def test_the_documented_maximum_succeeds_and_more_is_refused_before_any_work(field_pair):
    from wakefield.fields.registry import scenario_field
    from wakefield.transport.fields import CHUNK_POINTS, MAX_QUERY_POINTS, RemoteField

    server, client, _ = field_pair
    doc = (REPO / "docs" / "protocol.md").read_text()
    assert f"{MAX_QUERY_POINTS:,}".replace(",", " ") in doc  # the bound is documented
    # the field with the largest replies (80 bytes a point), as a scenario builds it
    scen = load_scenario(REPO / "scenarios" / "demo.yaml")
    waves = scenario_field(scen, "waves")
    keys = Keys("bounds")
    srv = serve_field(server, waves, keys=keys)
    remote = RemoteField(client, "waves", keys=keys, timeout=60)
    remote.wait_ready()
    pts = np.random.default_rng(1).uniform(-100, 100, (MAX_QUERY_POINTS, 3))
    out = remote.sample(pts, 1.0)
    assert out["elevation"].shape == (MAX_QUERY_POINTS,)
    # other clients' queries are computed a chunk at a time: each chunk as the field gives it
    # (the waves field's own results depend on the batch size at the 1e-4 relative level)
    first = waves.sample(pts[:CHUNK_POINTS], 1.0)
    np.testing.assert_array_equal(out["slope"][:CHUNK_POINTS], first["slope"])
    key = keys.field_sample("waves")
    for n in (MAX_QUERY_POINTS + 1, 1_000_000):
        t0 = time.monotonic()
        ok, err = ask(client, key, _query(n), timeout=30)
        assert ok is None and str(MAX_QUERY_POINTS) in json.loads(err)["error"]
        assert time.monotonic() - t0 < 5.0  # refused on its size, nothing computed
    srv.close()


def test_a_reply_over_the_transport_cap_is_refused_before_it_is_computed(field_pair):
    server, client, _ = field_pair
    keys = Keys("cap")
    field = SlowWater(extra=2048)  # 2 kB a point: 65 536 points would be 134 MB
    srv = serve_field(server, field, keys=keys)
    wait_answer(client, keys.field_info("water"))
    t0 = time.monotonic()
    ok, err = ask(client, keys.field_sample("water"), _query(60_000), timeout=30)
    assert (
        ok is None and "MiB" in json.loads(err)["error"] and "at most" in json.loads(err)["error"]
    )
    assert time.monotonic() - t0 < 5.0
    ok, err = ask(client, keys.field_sample("water"), _query(1000))  # a fitting one still works
    assert err is None
    srv.close()


def test_the_physics_lane_is_answered_while_other_clients_flood_the_service(field_pair):
    server, hostile, physics = field_pair
    keys = Keys("lanes")
    # 15 us a point: a 65 536-point query takes 1 s, in chunks of 4 096 (0.06 s each)
    srv = serve_field(server, SlowWater(per_point=15e-6), keys=keys)
    wait_answer(physics, keys.field_info("water"))
    wait_answer(physics, keys.field_physics("water"))
    results: list = []

    def flood() -> None:
        results.append(ask(hostile, keys.field_sample("water"), _query(65_536), timeout=60))

    floods = [threading.Thread(target=flood) for _ in range(6)]
    for th in floods:
        th.start()
    time.sleep(0.3)
    lat = []
    for i in range(10):  # the physics' own queries, 50 points each, while the flood runs
        t0 = time.monotonic()
        ok, err = ask(physics, keys.field_physics("water"), _query(50, t=0.05 * i), timeout=10)
        lat.append(time.monotonic() - t0)
        assert err is None
    for th in floods:
        th.join(60)
    # one chunk (0.06 s) at most ahead of each physics query, not a whole query (1 s) or the
    # four a first-come-first-served queue would hold (4 s)
    assert max(lat) < 0.8, lat
    busy = [r for r in results if r[1] is not None and json.loads(r[1]).get("retry")]
    done = [r for r in results if r[0] is not None]
    assert len(busy) >= 2 and len(done) >= 1  # at most MAX_PUBLIC_PENDING waited
    srv.close()


# -- network defaults ---------------------------------------------------------------------
def _listening(pid: int) -> set[str]:
    return {c.laddr.ip for c in psutil.Process(pid).net_connections("tcp") if c.status == "LISTEN"}


def test_default_zenoh_settings_listen_on_loopback_only_without_multicast(monkeypatch):
    import os

    for k in [k for k in os.environ if k.startswith("WAKEFIELD_ZENOH")]:
        monkeypatch.delenv(k)
    conf = zenoh_config()
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]
    before = _listening(os.getpid())
    with open_session(conf):
        new = _listening(os.getpid()) - before
        assert new and all(ip.startswith("127.") for ip in new), new
    wide = zenoh_config(public=True)
    assert json.loads(wide.get_json("listen/endpoints")) != ["tcp/127.0.0.1:0"]


def test_serve_refuses_to_listen_beyond_loopback_without_public(tmp_path, capsys, monkeypatch):
    from wakefield.cli import main

    scen = tmp_path / "s.yaml"
    scen.write_text(SCENARIO)
    for args, env in [
        (["--listen", "tcp/0.0.0.0:7447"], {}),
        (["--listen", "tcp/[::]:0"], {}),
        ([], {"WAKEFIELD_ZENOH_LISTEN": "tcp/192.168.1.10:7447"}),
    ]:
        for k, v in env.items():
            monkeypatch.setenv(k, v)
        assert main(["serve", "water", str(scen), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert "--public" in err and len(err.splitlines()) == 1, err
        for k in env:
            monkeypatch.delenv(k)


def test_logins_come_from_the_environment_or_a_mounted_file(tmp_path):
    from wakefield.transport.session import ZenohSettingsError

    pw = tmp_path / "viewer.password"
    pw.write_text("s3cret-from-a-file\n")
    conf = zenoh_config(env={"WAKEFIELD_ZENOH_USER": "viewer",
                             "WAKEFIELD_ZENOH_PASSWORD_FILE": str(pw)})  # fmt: skip
    auth = json.loads(conf.get_json("transport/auth/usrpwd"))
    assert auth["user"] == "viewer" and auth["password"] == "s3cret-from-a-file"
    with pytest.raises(ZenohSettingsError, match="cannot read"):
        zenoh_config(env={"WAKEFIELD_ZENOH_USER": "v",
                          "WAKEFIELD_ZENOH_PASSWORD_FILE": str(tmp_path / "missing")})  # fmt: skip
    with pytest.raises(ZenohSettingsError, match="without WAKEFIELD_ZENOH_USER"):
        zenoh_config(env={"WAKEFIELD_ZENOH_PASSWORD": "x"})
