"""The wind field over Zenoh answers exactly as the in-process one (queryable and service)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from services.wind.service import make_grid
from wakefield.config.scenario import load_scenario
from wakefield.errors import ServiceError
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.wind import grid_snapshot, write_paraview_csv
from wakefield.keys import Keys
from wakefield.transport import RemoteField, open_session, serve_field, zenoh_config

REPO = Path(__file__).resolve().parents[1]


def _wind_specs(tmp: Path) -> list[dict]:
    x, y, z = np.meshgrid(np.linspace(-20, 20, 6), np.linspace(-10, 10, 4), [0.0, 5.0, 15.0])
    pts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    u = np.column_stack([4.0 + 0.1 * pts[:, 1], 0.05 * pts[:, 0], 0.01 * pts[:, 2]])
    write_paraview_csv(tmp / "bridge.csv", pts, u)
    return [
        {
            "type": "paraview_csv",
            "path": "bridge.csv",
            "reference_speed": 4.0,
            "reference_direction_from_deg": 270.0,
            "speed": 6.0,
            "direction_from_deg": 240.0,
            "far_field": {"type": "profile", "speed": 6.0, "direction_from_deg": 240.0},
        },
        {"type": "gusts", "mean_speed": 6.0, "turbulence_intensity": 0.12, "frozen": True},
        {"type": "gust_event", "start": 2.0, "rise": 1.0, "hold": 1.0, "decay": 2.0, "peak": 3.0},
    ]


def _wait_until_served(remote: RemoteField, timeout: float = 10.0) -> None:
    """Queryable declarations take a moment to reach the other peer: ask ``info`` until it
    answers."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            remote.info()
            return
        except ServiceError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def _points(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform([-40, -20, -1], [40, 20, 20], size=(n, 3))


def test_served_wind_is_bit_identical_to_the_local_one(zenoh_pair, tmp_path):
    server, client = zenoh_pair
    keys = Keys("wind_t1")
    ctx = BuildContext(base_dir=tmp_path, seed=11, source_file="s.yaml", key_prefix="fields.wind")
    local = build_field("wind", _wind_specs(tmp_path), ctx)
    srv = serve_field(server, local, keys=keys, grid=make_grid(local))
    try:
        remote = RemoteField(client, "wind", keys=keys, timeout=5)
        _wait_until_served(remote)
        for n, t in [(1, 0.0), (500, 2.7), (2000, 61.3)]:
            pts = _points(n, seed=n)
            a, b = local.sample(pts, t), remote.sample(pts, t)
            assert set(a) == {"velocity", "inside"} == set(b)
            for k in a:
                np.testing.assert_array_equal(a[k], b[k])  # float64 on the wire: exact
            if n > 1:  # both the CFD box and the far field are hit
                assert not a["inside"].all() and a["inside"].any()
        info = remote.info()
        assert info == local.info()
        cfd = info.extra["parts"][0]
        assert cfd["source"].endswith("bridge.csv") and cfd["extra"]["reference_speed"] == 4.0
        assert cfd["extra"]["direction_from_deg"] == 240.0
        assert info.seed == 11
        g = remote.grid(t=3.0, z=5.0, nx=12, ny=7)
        ref = grid_snapshot(local, {"t": 3.0, "z": 5.0, "nx": 12, "ny": 7})
        for k in ref:
            np.testing.assert_array_equal(g[k], ref[k])
        assert g["velocity"].shape == (7, 12, 3)
    finally:
        srv.close()


def test_wakefield_serve_wind_process(tmp_path):
    from wakefield.run import free_port

    scen = {
        "name": "wind-serve",
        "world": "windproc",
        "seed": 5,
        "fields": {"wind": _wind_specs(tmp_path)},
    }
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(scen))
    ep = f"tcp/127.0.0.1:{free_port()}"
    env = {**os.environ, "WAKEFIELD_ZENOH_LISTEN": ep, "PYTHONPATH": str(REPO)}
    for k in ("WAKEFIELD_ZENOH_CONNECT", "WAKEFIELD_ZENOH_CONFIG", "WAKEFIELD_ZENOH_MODE"):
        env.pop(k, None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "wakefield", "serve", "wind", str(path)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        loaded = load_scenario(path)
        ctx = BuildContext(loaded.base_dir, loaded.scenario.seed, str(path), "fields.wind")
        local = build_field("wind", loaded.scenario.fields["wind"], ctx)
        keys = Keys("windproc")
        with open_session(zenoh_config(connect=[ep])) as client:
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline:  # the liveliness token says it is ready
                if list(client.liveliness().get(keys.alive("wind"), timeout=1.0)):
                    break
                if proc.poll() is not None:
                    pytest.fail(f"service exited: {proc.stderr.read().decode()[-2000:]}")
                time.sleep(0.2)
            else:
                pytest.fail("wind service not alive within 30 s")
            remote = RemoteField(client, "wind", keys=keys, timeout=10)
            _wait_until_served(remote)
            pts = _points(300, seed=9)
            for t in (0.0, 3.3):
                a, b = local.sample(pts, t), remote.sample(pts, t)
                for k in a:
                    np.testing.assert_array_equal(a[k], b[k])
            assert remote.info().seed == 5
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
