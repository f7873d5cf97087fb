"""A field behind a Zenoh queryable answers exactly as the in-process object, and survives abuse."""

from __future__ import annotations

import numpy as np
import pytest

from wakefield.codec import encode_arrays
from wakefield.errors import ServiceError
from wakefield.fields.base import FieldInfo, SumField, check_points
from wakefield.keys import Keys
from wakefield.transport import RemoteField, serve_field


class SwirlField:
    """A test field with structure in space and time (not constant, so a mix-up would show)."""

    kind = "water"

    def sample(self, points, t):
        p = check_points(points)
        vel = np.stack([np.sin(p[:, 1] + t), np.cos(p[:, 0] - 0.3 * t), 0.01 * p[:, 2]], axis=1)
        return {
            "velocity": vel,
            "depth": 5.0 + 0.1 * p[:, 0],
            "inside": p[:, 0] < 50.0,
        }

    def info(self):
        return FieldInfo(kind="water", description="swirl", bounds=[[-1, -1, -1], [1, 1, 1]],
                         seed=3)  # fmt: skip


def _rng_points(n, seed=0):
    return np.random.default_rng(seed).uniform(-100, 100, size=(n, 3))


def test_remote_field_answers_bit_identically(zenoh_pair):
    server, client = zenoh_pair
    keys = Keys("t1")
    local = SwirlField()
    srv = serve_field(server, local, keys=keys)
    remote = RemoteField(client, "water", keys=keys, timeout=5)
    remote.wait_ready()  # a new declaration reaches the other peer asynchronously
    for n, t in [(1, 0.0), (1000, 12.5), (0, 3.0)]:
        pts = _rng_points(n, seed=n)
        a, b = local.sample(pts, t), remote.sample(pts, t)
        assert set(a) == set(b)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])  # exact: binary float64 on the wire
    assert remote.info() == local.info()
    assert srv.queries == 3 and srv.errors == 0  # info queries are not counted
    srv.close()


def test_bad_queries_get_error_replies_and_the_server_keeps_serving(zenoh_pair):
    server, client = zenoh_pair
    keys = Keys("t2")
    srv = serve_field(server, SwirlField(), keys=keys, max_points=100)
    key = keys.field_sample("water")
    remote = RemoteField(client, "water", keys=keys, timeout=5)
    remote.wait_ready()  # sample is declared before info: once info answers, sample does too

    def ask(payload):
        replies = list(client.get(key, payload=payload, timeout=5))
        assert len(replies) == 1
        return replies[0]

    bad = [
        b"",
        b"garbage",
        encode_arrays({"nope": np.zeros((2, 3))}, {"t": 0.0}),
        encode_arrays({"points": np.zeros((2, 2))}, {"t": 0.0}),
        encode_arrays({"points": np.full((2, 3), np.nan)}, {"t": 0.0}),
        encode_arrays({"points": np.zeros((101, 3))}, {"t": 0.0}),  # over max_points
        encode_arrays({"points": np.zeros((2, 3))}, {"t": "soon"}),
    ]
    for payload in bad:
        rep = ask(payload)
        assert rep.ok is None and rep.err is not None
    with pytest.raises(ServiceError, match="too many points"):
        remote.sample(np.zeros((101, 3)), 0.0)
    out = remote.sample(np.zeros((2, 3)), 1.0)  # still serving
    assert out["velocity"].shape == (2, 3)
    assert srv.errors == len(bad) + 1
    srv.close()


def test_no_service_is_a_clear_error(zenoh_pair):
    _, client = zenoh_pair
    remote = RemoteField(client, "wind", keys=Keys("nobody"), timeout=0.5)
    with pytest.raises(ServiceError, match="no reply"):
        remote.sample(np.zeros((1, 3)), 0.0)


def test_sum_field_adds_velocities_and_ands_inside():
    f = SumField("water", [SwirlField(), SwirlField()])
    pts = _rng_points(50)
    a, s = SwirlField().sample(pts, 2.0), f.sample(pts, 2.0)
    np.testing.assert_allclose(s["velocity"], 2 * a["velocity"])
    np.testing.assert_array_equal(s["inside"], a["inside"])
    np.testing.assert_allclose(s["depth"], a["depth"])


def test_run_children_link_directly_and_still_need_the_runs_login():
    """``wakefield run``'s children are peers of its hub (a router): each hears of the others
    from the hub and opens a direct link, so a query goes straight from one to the other; a
    process without the run's login joins nothing."""
    import time

    import zenoh

    from wakefield.run import RunLogin, child_env, free_port
    from wakefield.transport import open_session, zenoh_config

    login = RunLogin()
    hub = f"tcp/127.0.0.1:{free_port()}"
    env = child_env(hub, login.env)
    try:
        with open_session(zenoh_config(mode="router", listen=[hub], env=login.env)):
            with open_session(zenoh_config(env=env)) as a, open_session(zenoh_config(env=env)) as b:
                b.declare_queryable("t/direct", lambda q: q.reply(q.key_expr, b"ok"))
                deadline = time.monotonic() + 10.0
                while time.monotonic() < deadline:
                    if b.info.zid() in a.info.peers_zid() and a.info.zid() in b.info.peers_zid():
                        break
                    time.sleep(0.05)
                assert b.info.zid() in a.info.peers_zid(), "no direct link between the peers"
                replies = [r.ok.payload.to_bytes() for r in a.get("t/direct", timeout=5.0) if r.ok]
                assert replies == [b"ok"]
                stranger = dict(env)
                for k in ("WAKEFIELD_ZENOH_USER", "WAKEFIELD_ZENOH_PASSWORD"):
                    stranger.pop(k)
                conf = zenoh_config(env=stranger)
                conf.insert_json5("connect/timeout_ms", "1000")
                try:
                    with zenoh.open(conf) as c:
                        time.sleep(0.5)
                        assert not list(c.get("t/direct", timeout=1.0))
                except zenoh.ZError:
                    pass  # refused outright: also fine
    finally:
        login.close()
