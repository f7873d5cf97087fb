"""The waves field over Zenoh: identical arrays, error replies, the viewer grid."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wakefield.codec import encode_arrays
from wakefield.errors import ServiceError
from wakefield.fields.registry import BuildContext
from wakefield.fields.waves import build, height_grid, make_grid
from wakefield.keys import Keys
from wakefield.run import free_port
from wakefield.transport import RemoteField, open_session, serve_field, zenoh_config

SPECS = [
    {"type": "jonswap", "hs": 1.5, "tp": 7.0, "direction_deg": 45.0},
    {"type": "regular", "amplitude": 0.1, "period": 3.0, "direction_deg": -90.0},
]


@pytest.fixture
def served(zenoh_pair):
    server, client = zenoh_pair
    keys = Keys("waves_test")
    field = build(SPECS, BuildContext(base_dir=Path("."), seed=4))
    srv = serve_field(server, field, keys=keys, max_points=2000, grid=make_grid(field))
    # declarations reach the other peer asynchronously: wait until all three queryables answer
    deadline = time.monotonic() + 5.0
    for key in (keys.field_info("waves"), keys.field_grid("waves"), keys.field_sample("waves")):
        while not list(client.get(key, payload=b"{}", timeout=1)):
            assert time.monotonic() < deadline, f"{key} never became reachable"
            time.sleep(0.02)
    srv.queries = srv.errors = 0  # the probe of the sample queryable is an error reply
    try:
        yield field, srv, client, keys
    finally:
        srv.close()


def test_remote_waves_answer_bit_identically(served):
    field, srv, client, keys = served
    remote = RemoteField(client, "waves", keys=keys, timeout=5)
    rng = np.random.default_rng(2)
    for n, t in [(1, 0.0), (1000, 123.25), (0, 5.0)]:
        pts = np.column_stack([rng.uniform(-80, 80, (n, 2)), rng.uniform(-3, 1, n)])
        a, b = field.sample(pts, t), remote.sample(pts, t)
        assert set(a) == set(b)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])  # float64 on the wire: exact
    info = remote.info()
    assert info == field.info()
    assert info.extra["n_components"] == 257 and info.seed == 4
    assert srv.errors == 0


def test_nan_or_too_many_points_get_an_error_reply_and_serving_goes_on(served):
    field, srv, client, keys = served
    remote = RemoteField(client, "waves", keys=keys, timeout=5)
    key = keys.field_sample("waves")
    for pts in (np.array([[0.0, np.nan, 0.0]]), np.zeros((2001, 3))):
        replies = list(
            client.get(key, payload=encode_arrays({"points": pts}, {"t": 0.0}), timeout=5)
        )
        assert len(replies) == 1 and replies[0].ok is None
    with pytest.raises(ServiceError, match="too many points"):
        remote.sample(np.zeros((2001, 3)), 0.0)
    assert srv.errors == 3
    ok = remote.sample(np.zeros((3, 3)), 1.0)  # still serving
    np.testing.assert_array_equal(ok["elevation"], field.sample(np.zeros((3, 3)), 1.0)["elevation"])


def test_grid_queryable_returns_the_height_field(served):
    field, _, client, keys = served
    remote = RemoteField(client, "waves", keys=keys, timeout=5)
    g = remote.grid(t=2.0, x0=5.0, y0=-5.0, size=60.0, n=33)
    ref = height_grid(field, 5.0, -5.0, 60.0, 33, 2.0)
    assert g["elevation"].shape == (33, 33)
    for key in ("x", "y", "elevation"):
        np.testing.assert_array_equal(g[key], ref[key])
    with pytest.raises(ServiceError, match="n must be"):
        remote.grid(t=0.0, n=5000)


def test_wakefield_serve_waves_in_a_child_process(tmp_path):
    """`python -m wakefield serve waves` answers with the sea the scenario describes."""
    scen = tmp_path / "sea.yaml"
    scen.write_text(
        "name: sea\nworld: waves_cli\nseed: 9\nfields:\n  waves:\n"
        "    - {type: jonswap, hs: 1.0, tp: 6.0, direction_deg: 20, n_frequencies: 16}\n"
    )
    port = free_port()
    env = {**os.environ, "WAKEFIELD_ZENOH_LISTEN": f"tcp/127.0.0.1:{port}"}
    env.pop("WAKEFIELD_ZENOH_CONNECT", None)
    env.pop("WAKEFIELD_ZENOH_CONFIG", None)
    log = (tmp_path / "service.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-m", "wakefield", "serve", "waves", str(scen)],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        keys = Keys("waves_cli")
        with open_session(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"])) as session:
            deadline = time.monotonic() + 60.0
            while not list(session.liveliness().get(keys.alive("waves"), timeout=1)):
                assert proc.poll() is None, (tmp_path / "service.log").read_text()
                assert time.monotonic() < deadline, "the waves service never became ready"
                time.sleep(0.1)
            remote = RemoteField(session, "waves", keys=keys, timeout=10)
            local = build(
                [
                    {
                        "type": "jonswap",
                        "hs": 1.0,
                        "tp": 6.0,
                        "direction_deg": 20,
                        "n_frequencies": 16,
                    }
                ],
                BuildContext(base_dir=tmp_path, seed=9),
            )
            pts = np.array([[0.0, 0.0, -0.5], [30.0, -12.0, 0.0]])
            a, b = local.sample(pts, 42.0), remote.sample(pts, 42.0)
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])
            assert remote.info().extra["n_components"] == 64
            assert remote.grid(n=8)["elevation"].shape == (8, 8)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
