"""The Rerun gateway logs what it hears on Zenoh; the .rrd read back with Rerun's own API matches.

A fake physics publishes analytic boat states (20 Hz), an event and a laser scan; a test field
answers the water queryable.  The gateway runs as its own process (``wakefield serve rerun``), is
stopped with SIGTERM and must have flushed ``recording.rrd``, which is read back with
``rerun.chunk.RrdReader`` and its dataframe view.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")

from gateways.rerun import service  # noqa: E402
from gateways.rerun.readback import entity_paths, read_columns  # noqa: E402
from gateways.rerun.viewer import WorldLogger, grid_mesh_triangles  # noqa: E402
from wakefield.config.scenario import load_scenario  # noqa: E402
from wakefield.fields.base import FieldInfo, check_points  # noqa: E402
from wakefield.keys import Keys  # noqa: E402
from wakefield.state import BoatState  # noqa: E402
from wakefield.transport import open_session, serve_field, zenoh_config  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

SCENARIO = """
name: viewer-test
world: {world}
seed: 3
duration: 3.0
fields:
  water: [{{type: uniform, velocity: [0.5, 0.0]}}]
  waves: [{{type: regular, height: 0.4, period: 3.0}}]
obstacles:
  - {{name: pillar, type: cylinder, position: [5.0, 5.0, 0.0], radius: 0.5, height: 3.0}}
  - {{name: quay, type: box, position: [-10.0, 0.0, 0.0], size: [2.0, 20.0, 1.5], yaw_deg: 30}}
boats:
  - id: alpha
    boat: boat.yaml
    controller: {{type: los, waypoints: [[10, 0], [10, 10], [0, 10]], loop: true}}
  - id: bravo
    boat: missing_boat.yaml
    start: {{x: 3.0, y: -2.0, yaw_deg: 90}}
"""

BOAT = """
name: twin
hull: {length: 1.2, beam: 0.9, height: 0.3}
hulls:
  - {position: [0.0, 0.3, 0.0]}
  - {position: [0.0, -0.3, 0.0]}
"""


class ShearCurrent:
    """u = 0.1 y, v = 0.05 x (m/s): not constant, so a mix-up of points would show."""

    kind = "water"

    def sample(self, points, t):
        p = check_points(points)
        vel = np.stack([0.1 * p[:, 1], 0.05 * p[:, 0], np.zeros(len(p))], axis=1)
        return {"velocity": vel, "depth": np.full(len(p), 4.0), "inside": np.ones(len(p), bool)}

    def info(self):
        return FieldInfo(kind="water", description="shear")


class TravellingWave:
    """eta = 0.2 cos(k x - w t), k = 0.5 rad/m, w = 2 rad/s (not a dispersion-correct wave:
    any function of x, y and t checks that the mesh is the field at the logged time)."""

    kind = "waves"

    def sample(self, points, t):
        p = check_points(points)
        n = len(p)
        ph = 0.5 * p[:, 0] - 2.0 * t
        slope = np.column_stack([-0.1 * np.sin(ph), np.zeros(n)])
        zero = np.zeros((n, 3))
        return {"elevation": 0.2 * np.cos(ph), "elevation_rate": 0.4 * np.sin(ph),
                "slope": slope, "velocity": zero, "acceleration": zero}  # fmt: skip

    def info(self):
        return FieldInfo(kind="waves", description="travelling cosine")


def _state(boat: str, t: float) -> BoatState:
    """Analytic motion: alpha on a circle of radius 8 m at 0.25 rad/s, bravo straight north."""
    if boat == "alpha":
        w, r = 0.25, 8.0
        pos = np.array([r * math.cos(w * t), r * math.sin(w * t), 0.01 * math.sin(t)])
        vel = np.array([-r * w * math.sin(w * t), r * w * math.cos(w * t), 0.0])
        yaw = w * t + math.pi / 2
    else:
        pos = np.array([3.0, -2.0 + 1.5 * t, 0.0])
        vel = np.array([0.0, 1.5, 0.0])
        yaw = math.pi / 2
    return BoatState(
        boat=boat,
        t=t,
        position=pos,
        quaternion=np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]),
        rpy=np.array([0.02 * math.sin(t), 0.01, yaw]),
        nu=np.array([float(np.hypot(*vel[:2])), 0, 0, 0, 0, 0.25]),
        velocity_world=vel,
        actuators={"thr_left": 1600.0 + 10 * t, "thr_right": 1550.0, "rudder": 0.1},
        forces={"propulsion": [20.0, 0, 0, 0, 0, 1.0], "hydrodynamic": [-15.0, 1, 0, 0, 0, -0.5]},
        mode="auto",
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_alive(session, key: str, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"gateway exited with code {proc.returncode} before it was ready")
        if list(session.liveliness().get(key, timeout=0.3)):
            return
        time.sleep(0.05)
    raise AssertionError(f"no liveliness token {key} within {timeout} s")


@pytest.fixture(scope="module", params=["save", "connect"])
def recorded(request, tmp_path_factory):
    """Run ``wakefield serve rerun`` against a fake physics, stop it with SIGTERM like ``wakefield
    run`` does; return (rrd path, published states).  ``save``: the gateway writes the .rrd;
    ``connect``: it streams to a running Rerun viewer process (``rerun --save``, headless), which
    writes what it received."""
    mode = request.param
    tmp = tmp_path_factory.mktemp(f"rerun_{mode}")
    world = f"viewertest_{mode}"
    (tmp / "scenario.yaml").write_text(SCENARIO.format(world=world))
    (tmp / "boat.yaml").write_text(BOAT)
    load_scenario(tmp / "scenario.yaml")  # the file must validate before the gateway reads it
    keys = Keys(world)
    ep = f"tcp/127.0.0.1:{_free_port()}"
    published: dict[str, list[dict]] = {"alpha": [], "bravo": []}
    env = dict(os.environ, RERUN_TELEMETRY_ENABLED="false", PYTHONUNBUFFERED="1")
    argv = [sys.executable, "-m", "wakefield", "-v", "serve", "rerun", str(tmp / "scenario.yaml"),
            "--connect", ep, "--mode", mode, "--out", str(tmp), "--rate-hz", "10"]  # fmt: skip
    viewer = None
    if mode == "connect":
        vport = _free_port()
        viewer = subprocess.Popen(
            [service.rerun_cli_path(), "--bind", "127.0.0.1", "--port", str(vport),
             "--save", str(tmp / "recording.rrd")],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        _wait_port(vport, viewer)
        argv += ["--url", f"rerun+http://127.0.0.1:{vport}/proxy"]
    with open_session(zenoh_config(listen=[ep])) as session:
        srv = serve_field(session, ShearCurrent(), keys=keys)
        srv_waves = serve_field(session, TravellingWave(), keys=keys)
        log = (tmp / "gateway.log").open("w")
        proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
        try:
            _wait_alive(session, keys.alive("rerun"), proc)
            # the token comes as soon as the gateway is subscribed (states queue from then on);
            # wait for the recording to be open too, so that the field queries run while we
            # publish
            deadline = time.monotonic() + 30
            while "rerun gateway ready" not in (tmp / "gateway.log").read_text():
                assert time.monotonic() < deadline, (tmp / "gateway.log").read_text()
                assert proc.poll() is None, (tmp / "gateway.log").read_text()
                time.sleep(0.05)
            time.sleep(0.3)
            pubs = {b: session.declare_publisher(keys.boat_state(b)) for b in published}
            # garbage first: the gateway must drop it and keep going
            pubs["alpha"].put(b"\xff not json")
            pubs["alpha"].put(json.dumps({"v": 1, "boat": "alpha"}))  # no t, no position
            pubs["bravo"].put(json.dumps([1, 2, 3]))
            # a due state with a 2-D position: refused, and it must not take the t = 0 slot
            pubs["alpha"].put(json.dumps({"v": 1, "boat": "alpha", "t": 0.0, "position": [1, 2]}))
            for i in range(61):  # 0 .. 3 s at 20 Hz
                t = i * 0.05
                for b, pub in pubs.items():
                    d = _state(b, t).to_dict()
                    pub.put(json.dumps(d))
                    published[b].append(d)
                if i == 30:
                    session.put(
                        keys.boat_events("alpha"),
                        json.dumps({"t": t, "type": "collision", "with": "pillar"}),
                    )
                    ranges = [1.0, 2.0, float("inf"), 3.0, 4.0, 0.0, 5.0, 6.0, 7.0]
                    scan = {"t": t, "angle_min": -math.pi / 2, "angle_increment": math.pi / 8}
                    scan["ranges"] = ranges
                    session.put(keys.boat_sensor("alpha", "lidar"), json.dumps(scan))
                time.sleep(0.01)  # a paced publisher, like the physics at a real-time factor
            time.sleep(1.0)  # let the last messages and the field queries land
        finally:
            proc.send_signal(signal.SIGTERM)  # what `wakefield run` does at the end
            try:
                rc = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                rc = proc.wait()
            log.close()
            srv.close()
            srv_waves.close()
            if viewer is not None:  # the viewer writes out what it received, then exits
                viewer.send_signal(signal.SIGINT)
                try:
                    viewer.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    viewer.kill()
                    viewer.wait()
    assert rc == 0, (tmp / "gateway.log").read_text()
    return tmp / "recording.rrd", published


def _wait_port(port: int, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"the Rerun viewer exited with code {proc.returncode}"
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.1)
    raise AssertionError(f"no Rerun viewer listening on port {port} after {timeout} s")


def test_rrd_has_the_expected_entities(recorded):
    rrd, _ = recorded
    assert rrd.is_file() and rrd.stat().st_size > 1000
    paths = entity_paths(rrd)
    for expected in [
        "/world/boats/alpha",
        "/world/boats/bravo",
        "/world/boats/alpha/hull",
        "/world/boats/alpha/actuators",
        "/world/boats/alpha/forces",
        "/world/boats/alpha/laser/lidar",
        "/world/obstacles/pillar",
        "/world/obstacles/quay",
        "/world/waypoints/alpha/path",
        "/world/tracks/alpha/00000",
        "/world/fields/water",
        "/plots/alpha/speed",
        "/plots/alpha/heading",
        "/plots/alpha/roll",
        "/plots/alpha/actuators/thr_left",
        "/plots/alpha/forces/propulsion",
        "/events/alpha",
        "/world/events/alpha",
    ]:
        assert expected in paths, f"{expected} missing from {sorted(paths)}"
    assert "/world/waypoints/bravo/path" not in paths  # bravo has no waypoints


def test_rrd_carries_the_default_blueprint(recorded):
    import rerun.chunk as rrc

    rrd, _ = recorded
    reader = rrc.RrdReader(rrd)
    assert len(reader.blueprints()) == 1
    store = reader.stream(store=reader.blueprints()[0]).collect()
    views = {str(c.entity_path).split("/")[2] for c in store.schema()
             if str(getattr(c, "entity_path", "")).startswith("/view/")}  # fmt: skip
    # 3-D, top view, speed, heading, roll/pitch, actuators, forces, events
    assert len(views) == 8


def test_positions_decimated_to_10_hz_match_the_published_states(recorded):
    rrd, published = recorded
    for boat in ("alpha", "bravo"):
        cols = read_columns(rrd, f"/world/boats/{boat}", "Transform3D:translation")
        t = cols["t"]
        # 61 states at 20 Hz over 0..3 s, logged on the 0.1 s grid: exactly 31 samples
        assert len(t) == 31
        np.testing.assert_allclose(t, np.arange(31) * 0.1, atol=1e-9)
        pub = {round(d["t"], 6): d["position"] for d in published[boat]}
        want = np.array([pub[round(x, 6)] for x in t])
        got = np.array([v[0] for v in cols["value"]])
        # Rerun stores translations as float32: 8 m * 2^-24 ~ 5e-7 m; 1e-5 m is ample
        np.testing.assert_allclose(got, want, atol=1e-5)


def test_stats_count_the_refused_messages(recorded):
    rrd, _ = recorded
    stats = json.loads((rrd.parent / "rerun_stats.json").read_text())
    # 4 bad messages (not JSON, no t, not an object, 2-D position); 2 x 31 states logged
    assert stats["refused"] == 4
    assert stats["states_logged"] == 62
    assert stats["states_decimated"] == 122 - 62  # every other one of the 20 Hz states


def test_speed_plot_and_hull_boxes(recorded):
    rrd, published = recorded
    cols = read_columns(rrd, "/plots/alpha/speed", "Scalars:scalars")
    assert len(cols["t"]) == 31
    # circle of radius 8 m at 0.25 rad/s: sog = 2.0 m/s exactly (float64 scalars)
    np.testing.assert_allclose([v[0] for v in cols["value"]], 2.0, rtol=1e-12)
    hull = read_columns(rrd, "/world/boats/alpha/hull", "Boxes3D:half_sizes", static=True)
    # two hull elements of 1.2 x 0.9 x 0.3 m from boat.yaml; bravo's file is missing -> default box
    np.testing.assert_allclose(hull["value"][0], [[0.6, 0.45, 0.15], [0.6, 0.45, 0.15]], atol=1e-6)
    hb = read_columns(rrd, "/world/boats/bravo/hull", "Boxes3D:half_sizes", static=True)
    np.testing.assert_allclose(hb["value"][0], [[0.53, 0.24, 0.075]], atol=1e-6)


def test_water_arrows_are_the_field_at_the_grid_points(recorded):
    rrd, _ = recorded
    orig = read_columns(rrd, "/world/fields/water", "Arrows3D:origins")
    vec = read_columns(rrd, "/world/fields/water", "Arrows3D:vectors")
    assert len(orig["t"]) >= 1
    p = np.asarray(orig["value"][0], dtype=np.float64)
    v = np.asarray(vec["value"][0], dtype=np.float64)
    assert p.shape == (121, 3)  # 11 x 11 grid
    expected = np.stack([0.1 * p[:, 1], 0.05 * p[:, 0], np.zeros(len(p))], axis=1)
    # vectors are drawn at a fixed scale (m per m/s): the ratio is one constant for all arrows
    mask = np.linalg.norm(expected, axis=1) > 0.1
    ratio = np.linalg.norm(v[mask], axis=1) / np.linalg.norm(expected[mask], axis=1)
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-5)  # float32 storage
    cosang = np.sum(v[mask] * expected[mask], axis=1) / (
        np.linalg.norm(v[mask], axis=1) * np.linalg.norm(expected[mask], axis=1)
    )
    np.testing.assert_allclose(cosang, 1.0, atol=1e-6)


def test_wave_mesh_is_the_surface_at_the_logged_time(recorded):
    rrd, _ = recorded
    mesh = read_columns(rrd, "/world/fields/waves", "Mesh3D:vertex_positions")
    # queried every 1 s of sim time over 3 s, at most every 0.5 s of wall time
    assert 1 <= len(mesh["t"]) <= 4
    for t, rows in zip(mesh["t"], mesh["value"], strict=True):
        v = np.asarray(rows, dtype=np.float64)
        assert v.shape == (441, 3)  # 21 x 21 vertices
        # float32 vertices: 1e-5 m on a +-0.2 m surface a few tens of metres from the origin
        np.testing.assert_allclose(v[:, 2], 0.2 * np.cos(0.5 * v[:, 0] - 2.0 * t), atol=1e-5)


def test_laser_points_and_collision_event(recorded):
    rrd, _ = recorded
    pts = read_columns(rrd, "/world/boats/alpha/laser/lidar", "Points3D:positions")
    assert len(pts["t"]) == 1 and pts["t"][0] == pytest.approx(1.5)
    p = np.asarray(pts["value"][0])
    # 9 beams, one inf and one zero range dropped: 7 points; first beam 1 m at -90 deg
    assert p.shape == (7, 3)
    np.testing.assert_allclose(p[0], [0.0, -1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), [1, 2, 3, 4, 5, 6, 7], rtol=1e-6)
    ev = read_columns(rrd, "/events/alpha", "TextLog:text")
    assert len(ev["t"]) == 1 and "collision" in ev["value"][0][0] and "pillar" in ev["value"][0][0]


def test_logger_rejects_bad_rate_and_builds_a_mesh(tmp_path):
    (tmp_path / "s.yaml").write_text("name: x\n")
    loaded = load_scenario(tmp_path / "s.yaml")
    with pytest.raises(ValueError, match="rate_hz"):
        WorldLogger(None, loaded, rate_hz=0)  # type: ignore[arg-type]
    tri = grid_mesh_triangles(3, 2)
    # a 3 x 2 vertex grid has 2 quads = 4 triangles, all indices in range and each quad covered
    assert tri.shape == (4, 3) and tri.max() == 5 and tri.min() == 0
    assert sorted(set(tri.ravel().tolist())) == [0, 1, 2, 3, 4, 5]


class _NoLogger:
    def flush(self) -> None:
        pass


def _raise_timeout(*_: object) -> None:
    raise TimeoutError("pump still blocked 10 s after a 0.05 s wait")


def test_pump_returns_when_a_signal_handler_outlasts_its_wait(tmp_path):
    """The stop signal lands while the gateway waits for a message; a handler slower than the
    wait must not leave the logging loop blocked (it would then never see the stop)."""
    import threading

    (tmp_path / "s.yaml").write_text("name: x\n")
    loaded = load_scenario(tmp_path / "s.yaml")
    with open_session(zenoh_config(listen=[f"tcp/127.0.0.1:{_free_port()}"])) as session:
        gw = service.Gateway(session, loaded, shapes={}, decimator=service.Decimator(10.0))
        gw.logger = _NoLogger()  # type: ignore[assignment]
        old = signal.signal(signal.SIGUSR1, lambda *_: time.sleep(0.2))  # slower than the wait
        timer = threading.Timer(0.01, os.kill, (os.getpid(), signal.SIGUSR1))
        signal.signal(signal.SIGALRM, _raise_timeout)  # breaks a blocked wait: the test fails
        signal.alarm(10)
        try:
            t0 = time.monotonic()
            timer.start()
            assert gw.pump(timeout=0.05) == 0
            assert time.monotonic() - t0 < 5.0
        finally:
            signal.alarm(0)
            timer.cancel()
            signal.signal(signal.SIGUSR1, old)
            signal.signal(signal.SIGALRM, signal.SIG_DFL)
            gw.close()


def test_open_recording_refuses_an_unknown_mode(tmp_path):
    (tmp_path / "s.yaml").write_text("name: x\n")
    with pytest.raises(ValueError, match="mode"):
        service.open_recording(load_scenario(tmp_path / "s.yaml"), mode="stream")


def test_serve_mode_listens_on_loopback_only(tmp_path):
    import psutil

    (tmp_path / "s.yaml").write_text("name: x\n")
    port = _free_port()
    rec, uri = service.open_recording(load_scenario(tmp_path / "s.yaml"), mode="serve", port=port)
    try:
        assert uri == f"rerun+http://127.0.0.1:{port}/proxy"
        mine = [c for c in psutil.Process().net_connections(kind="tcp")
                if c.status == psutil.CONN_LISTEN and c.laddr.port == port]  # fmt: skip
        assert mine and all(c.laddr.ip == "127.0.0.1" for c in mine), mine
    finally:
        rec.disconnect()


def test_connect_mode_without_a_viewer_fails_clearly(tmp_path):
    from wakefield.errors import ServiceError

    (tmp_path / "s.yaml").write_text("name: x\n")
    port = _free_port()  # nothing listens there
    with pytest.raises(ServiceError, match=f"no Rerun viewer at rerun\\+http://127.0.0.1:{port}"):
        service.open_recording(load_scenario(tmp_path / "s.yaml"), mode="connect", port=port)
    with pytest.raises(ServiceError, match="expected rerun"):
        service.check_viewer("http://localhost:9876")


def test_web_viewer_is_hosted_on_loopback_only(tmp_path):
    import psutil

    (tmp_path / "s.yaml").write_text("name: x\n")
    grpc_port, web_port = _free_port(), _free_port()
    rec, url = service.open_recording(
        load_scenario(tmp_path / "s.yaml"), mode="serve", port=grpc_port, web_port=web_port
    )
    try:
        assert url == (f"http://127.0.0.1:{web_port}/?url="
                       f"rerun+http://127.0.0.1:{grpc_port}/proxy")  # fmt: skip
        kids = psutil.Process().children(recursive=True)
        conns = [c for p in kids for c in p.net_connections(kind="tcp")]
        listening = [c for c in conns if c.status == psutil.CONN_LISTEN]
        ports = {c.laddr.port: c.laddr.ip for c in listening}
        assert ports.get(grpc_port) == "127.0.0.1" and ports.get(web_port) == "127.0.0.1", ports
    finally:
        rec.disconnect()
        service.stop_web_viewers()
