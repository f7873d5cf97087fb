"""The water service over Zenoh (loopback): same answers as in-process, errors for bad queries."""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest

from services.common import StopFlag, run_field_service
from services.water import service as water_service
from wakefield.codec import encode_arrays
from wakefield.config.scenario import load_scenario
from wakefield.errors import ServiceError
from wakefield.fields.water.hecras_write import area_from_functions, rect_mesh, write_plan
from wakefield.keys import Keys
from wakefield.transport import RemoteField, open_session, serve_field, zenoh_config

TIMES = [0.0, 60.0, 120.0]


def _velocity(x, y, t):
    return 0.4 + 0.01 * (y - 2000.0) + 0.001 * t, 0.05 * np.sin(x / 20.0)


def _scenario(tmp_path, world):
    mesh = rect_mesh(16, 8, 5.0, 5.0, x0=1000.0, y0=2000.0)
    area = area_from_functions(
        "reach",
        mesh,
        TIMES,
        velocity=_velocity,
        water_surface=lambda x, y, t: 3.0 + 0 * x,
        bed=lambda x, y: 0 * x,
    )
    write_plan(tmp_path / "reach.p01.hdf", areas=[area], times=TIMES, cell_velocity=False)
    (tmp_path / "scn.yaml").write_text(
        f"""name: water-service-test
world: {world}
seed: 11
fields:
  water:
    - {{type: hecras, file: reach.p01.hdf, origin_projected: [1000, 2000], speedup: 2}}
    - {{type: turbulence, std: 0.05, length_scale: 10, seed: 2}}
"""
    )
    return load_scenario(tmp_path / "scn.yaml")


def _points(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-10, 90, n), rng.uniform(-5, 45, n), np.zeros(n)])


def test_remote_water_field_is_bit_identical_and_refuses_bad_queries(tmp_path, zenoh_pair):
    server, client = zenoh_pair
    loaded = _scenario(tmp_path, "w1")
    from wakefield.fields.registry import scenario_field

    local = scenario_field(loaded, "water")
    keys = Keys("w1")
    srv = serve_field(server, local, keys=keys, max_points=5000, grid=water_service.grid(local))
    remote = RemoteField(client, "water", keys=keys, timeout=5)
    remote.wait_ready()  # a new declaration reaches the other peer asynchronously
    for n, t in [(1, 0.0), (1000, 37.5), (0, 10.0)]:
        pts = _points(n, seed=n)
        a, b = local.sample(pts, t), remote.sample(pts, t)
        assert set(a) == set(b) == {"velocity", "depth", "inside"}
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])  # float64 on the wire: exact

    # NaN points, too many points, a bad time: error replies, and the service keeps serving
    # (raw queries: RemoteField itself refuses NaN before sending)
    def ask(points, t):
        payload = encode_arrays({"points": points}, {"t": t})
        return list(client.get(keys.field_sample("water"), payload=payload, timeout=5))

    for pts, t in [(np.array([[1.0, np.nan, 0.0]]), 0.0), (np.zeros((1, 3)), "noon")]:
        replies = ask(pts, t)
        assert len(replies) == 1 and replies[0].ok is None
    with pytest.raises(ServiceError, match="too many points"):
        remote.sample(np.zeros((5001, 3)), 0.0)
    assert remote.sample(_points(3), 1.0)["velocity"].shape == (3, 3)
    assert srv.errors == 3
    info = remote.info()
    parts = info.extra["parts"]
    assert parts[0]["extra"]["areas"][0]["name"] == "reach"
    assert parts[0]["extra"]["areas"][0]["velocity_source"] == "faces"
    assert len(info.source_sha256) == 64
    assert info.bounds[0][:2] == pytest.approx([0.0, 0.0]) and info.bounds[1][:2] == [80.0, 40.0]
    assert info.time_range == [0.0, 60.0]  # 120 s of plan at speed-up 2
    g = remote.grid(t=30.0, nx=9, ny=5, bounds=[[0, 0], [80, 40]])
    assert g["velocity"].shape == (5, 9, 3) and g["inside"].shape == (5, 9)
    # same values up to the summation order of the turbulence modes (BLAS, size-dependent)
    np.testing.assert_allclose(
        g["velocity"][2, 4],
        local.sample(np.array([[40.0, 20.0, 0.0]]), 30.0)["velocity"][0],
        rtol=0,
        atol=1e-14,
    )
    with pytest.raises(ServiceError, match="nx \\* ny"):
        remote.grid(nx=1000, ny=1000)
    srv.close()


def test_service_entry_point_serves_with_a_grid(tmp_path):
    """``run_field_service`` with the water service's grid, stopped by its stop flag."""
    from wakefield.run import free_port

    loaded = _scenario(tmp_path, "w2")
    ep = f"tcp/127.0.0.1:{free_port()}"
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    stop = StopFlag()
    try:
        th = threading.Thread(
            target=run_field_service,
            args=("water", loaded),
            kwargs={"zenoh_args": {"listen": [ep]}, "grid": water_service.grid, "stop": stop},
            daemon=True,
        )
        th.start()
        with open_session(zenoh_config(connect=[ep])) as client:
            remote = RemoteField(client, "water", keys=Keys("w2"), timeout=2)
            deadline = time.monotonic() + 20
            while True:
                try:
                    info = remote.info()
                    break
                except ServiceError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
            assert info.kind == "water"
            s = remote.sample(np.array([[40.0, 20.0, 0.0], [500.0, 0.0, 0.0]]), 0.0)
            assert s["inside"].tolist() == [True, False]
            assert remote.grid(nx=4, ny=3)["x"].tolist() == pytest.approx([0, 80 / 3, 160 / 3, 80])
        stop.event.set()
        th.join(timeout=10)
        assert not th.is_alive()
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def test_wakefield_serve_water_process(tmp_path):
    """``python -m wakefield serve water`` in its own process: ready, answers, exits on SIGTERM."""
    import os
    import subprocess
    import sys

    from wakefield.run import free_port

    loaded = _scenario(tmp_path, "w3")
    port = free_port()
    env = {**os.environ, "WAKEFIELD_ZENOH_LISTEN": f"tcp/127.0.0.1:{port}"}
    env.pop("WAKEFIELD_ZENOH_CONNECT", None)
    argv = [sys.executable, "-m", "wakefield", "serve", "water", str(loaded.path)]
    log = open(tmp_path / "service.log", "wb")  # a file, not a pipe nobody drains
    proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT)
    try:
        with open_session(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"])) as client:
            remote = RemoteField(client, "water", keys=Keys("w3"), timeout=2)
            deadline = time.monotonic() + 60
            while True:
                try:
                    info = remote.info()
                    break
                except ServiceError:
                    assert proc.poll() is None, (tmp_path / "service.log").read_text()
                    assert time.monotonic() < deadline, "water service did not answer in 60 s"
                    time.sleep(0.3)
            assert info.extra["parts"][0]["extra"]["areas"][0]["cells"] == 128
            s = remote.sample(np.array([[40.0, 20.0, 0.0]]), 0.0)
            assert s["inside"].tolist() == [True]
    finally:
        proc.terminate()
        try:
            rc = proc.wait(timeout=60)  # generous: CI machines are shared
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            pytest.fail("the water service did not exit within 60 s of SIGTERM")
        finally:
            log.close()
    assert rc == 0, (tmp_path / "service.log").read_text()
