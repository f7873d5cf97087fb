"""Access control of a shared router (deploy/zenoh/acl.json5): who may drive a boat.

A real router process (deploy/zenoh_router.py with acl.json5) on loopback, with the logins that
deploy/make_secrets.sh makes, and sessions that log in as a deployed service does (client.json5,
``WAKEFIELD_ZENOH_USER`` and the role's own password file).  Negative checks are ordered: the
refused message is sent first, then an allowed one on the same path; once the allowed one has
arrived, the refused one would have arrived before it if the router had let it through.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from wakefield.errors import ServiceError
from wakefield.fields.base import FieldInfo, check_points
from wakefield.keys import Keys
from wakefield.transport import RemoteField, open_session, serve_field, zenoh_config

DEPLOY = Path(__file__).resolve().parents[1] / "deploy"
KEYS = Keys("acltest")
SECRETS: Path | None = None  # set by the router fixture


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def acl_router(tmp_path_factory):
    """The access-controlled router on a free loopback port; yields its endpoint."""
    global SECRETS
    ep = f"tcp/127.0.0.1:{_free_port()}"
    tmp = tmp_path_factory.mktemp("acl")
    SECRETS = tmp / "secrets"
    subprocess.run(["bash", str(DEPLOY / "make_secrets.sh"), str(SECRETS)], check=True,
                   capture_output=True, timeout=60)  # fmt: skip
    log = tmp / "router.log"
    with log.open("w") as fh:
        proc = subprocess.Popen(
            [sys.executable, str(DEPLOY / "zenoh_router.py"), "-c", str(DEPLOY / "zenoh/acl.json5"),
             "--listen", ep,
             "--set", f'transport/auth/usrpwd/dictionary_file="{SECRETS / "logins.txt"}"'],
            stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 20
            while "zenoh router ready" not in log.read_text():
                assert proc.poll() is None, log.read_text()
                assert time.monotonic() < deadline, "router not ready in 20 s"
                time.sleep(0.05)
            yield ep
        finally:
            proc.terminate()
            proc.wait(10)


def login(ep: str, user: str | None) -> zenoh.Config:
    """A client config as a deployed service has it: client.json5, and the login of ``user``
    from the environment with its own password file (None: no credentials)."""
    env = {}
    if user is not None:
        env = {"WAKEFIELD_ZENOH_USER": user,
               "WAKEFIELD_ZENOH_PASSWORD_FILE": str(SECRETS / f"{user}.password")}  # fmt: skip
    return zenoh_config(config_file=str(DEPLOY / "zenoh/client.json5"), connect=[ep], env=env)


class Inbox:
    """Samples received by a subscriber, with a wait for one payload."""

    def __init__(self) -> None:
        self.payloads: list[bytes] = []
        self._cv = threading.Condition()

    def __call__(self, sample: zenoh.Sample) -> None:
        with self._cv:
            self.payloads.append(sample.payload.to_bytes())
            self._cv.notify_all()

    def wait_for(self, payload: bytes, timeout: float = 5.0) -> bool:
        with self._cv:
            return self._cv.wait_for(lambda: payload in self.payloads, timeout)


def _put_until_seen(session: zenoh.Session, key: str, payload: bytes, inbox: Inbox) -> bool:
    """Publish until the subscriber sees it (declarations take a moment to reach the router)."""
    for _ in range(40):
        session.put(key, payload)
        if inbox.wait_for(payload, 0.25):
            return True
    return False


def test_client_without_credentials_is_refused(acl_router):
    anonymous = login(acl_router, None)
    bad = login(acl_router, "viewer")
    bad.insert_json5("transport/auth/usrpwd/password", '"wrong-password"')
    for conf in (anonymous, bad):
        conf.insert_json5("connect/timeout_ms", '{"client": 1000}')  # refused: do not retry 30 s
        with pytest.raises(zenoh.ZError):
            zenoh.open(conf)


def test_only_operator_and_mavlink_can_command_a_boat(acl_router):
    cmd = KEYS.boat_cmd("b1")
    inbox = Inbox()
    with (
        open_session(login(acl_router, "physics")) as physics,
        open_session(login(acl_router, "operator")) as operator,
        open_session(login(acl_router, "viewer")) as viewer,
        open_session(login(acl_router, "water")) as fields,
        open_session(login(acl_router, "mavlink")) as mavlink,
    ):
        sub = physics.declare_subscriber(KEYS.all_cmds, inbox)
        assert _put_until_seen(operator, cmd, b'{"v":1,"throttle":0.1}', inbox)
        # refused first, allowed after: the allowed one arriving proves the refused one was dropped
        for _ in range(10):  # repeated: a put before the route is known could be lost anyway
            viewer.put(cmd, b'{"v":1,"throttle":1.0,"source":"viewer"}')
            fields.put(cmd, b'{"v":1,"throttle":1.0,"source":"fields"}')
            time.sleep(0.05)
        assert _put_until_seen(mavlink, cmd, b'{"v":1,"throttle":0.2}', inbox)
        time.sleep(0.3)
        assert [p for p in inbox.payloads if b"source" in p] == []
        # a viewer cannot listen to commands either (they are the physics' input)
        spy = Inbox()
        viewer_sub = viewer.declare_subscriber(KEYS.all_cmds, spy)
        time.sleep(0.3)
        assert _put_until_seen(operator, cmd, b'{"v":1,"throttle":0.3}', inbox)
        time.sleep(0.3)
        assert spy.payloads == []
        viewer_sub.undeclare()
        sub.undeclare()


def test_physics_publishes_states_that_viewers_receive_but_cannot_forge(acl_router):
    state = KEYS.boat_state("b1")
    inbox = Inbox()
    with (
        open_session(login(acl_router, "physics")) as physics,
        open_session(login(acl_router, "viewer")) as viewer,
        open_session(login(acl_router, "operator")) as operator,
    ):
        sub = viewer.declare_subscriber(KEYS.all_states, inbox)
        assert _put_until_seen(physics, state, b'{"t":0.0}', inbox)
        for _ in range(10):
            operator.put(state, b'{"t":99.0,"forged":true}')
            time.sleep(0.05)
        assert _put_until_seen(physics, state, b'{"t":0.05}', inbox)
        time.sleep(0.3)
        assert [p for p in inbox.payloads if b"forged" in p] == []
        sub.undeclare()


class _Ramp:
    """A small deterministic water field (velocity = 0.01 * position, depth 7 m)."""

    kind = "water"

    def sample(self, points, t):
        p = check_points(points)
        return {
            "velocity": 0.01 * p,
            "depth": np.full(len(p), 7.0),
            "inside": np.ones(len(p), bool),
        }

    def info(self):
        return FieldInfo(kind="water", description="ramp", bounds=[[-1, -1, -1], [1, 1, 1]])


def test_fields_serve_physics_and_liveliness_passes_but_a_viewer_cannot_serve(acl_router):
    with (
        open_session(login(acl_router, "water")) as fields,
        open_session(login(acl_router, "physics")) as physics,
        open_session(login(acl_router, "viewer")) as viewer,
    ):
        srv = serve_field(fields, _Ramp(), keys=KEYS)
        token = fields.liveliness().declare_token(KEYS.alive("water"))
        # a viewer pretending to be the wind service: its queryable never gets the query
        fake = serve_field(viewer, type("W", (_Ramp,), {"kind": "wind"})(), keys=KEYS)
        time.sleep(0.5)
        alive = []
        for _ in range(20):
            alive = list(physics.liveliness().get(KEYS.alive("water"), timeout=1.0))
            if alive:
                break
            time.sleep(0.1)
        assert len(alive) == 1 and alive[0].ok is not None
        pts = np.array([[100.0, -50.0, -1.0], [3.0, 4.0, 0.0]])
        got = RemoteField(physics, "water", keys=KEYS, timeout=3, lane="physics").sample(pts, 1.0)
        np.testing.assert_array_equal(got["velocity"], 0.01 * pts)  # exact: float64 on the wire
        with pytest.raises(ServiceError):
            RemoteField(physics, "wind", keys=KEYS, timeout=1, lane="physics").sample(pts, 1.0)
        assert fake.queries == 0
        fake.close()
        token.undeclare()
        srv.close()


def test_the_ros2_gateway_commands_and_serves_its_stats_but_cannot_forge_or_serve_fields(
    acl_router,
):
    """The ``ros2`` role: it reads states and sends commands the physics receives, answers its
    own statistics to an operator; a state it forges and a field it serves never reach anyone."""
    cmd, state = KEYS.boat_cmd("b1"), KEYS.boat_state("b1")
    stats = f"{KEYS.prefix}/ros2/stats"
    cmds, states = Inbox(), Inbox()
    with (
        open_session(login(acl_router, "physics")) as physics,
        open_session(login(acl_router, "ros2")) as ros2,
        open_session(login(acl_router, "operator")) as operator,
        open_session(login(acl_router, "viewer")) as viewer,
    ):
        physics.declare_subscriber(KEYS.all_cmds, cmds)
        ros2.declare_subscriber(KEYS.all_states, states)
        assert _put_until_seen(physics, state, b'{"t":0.0}', states)  # it reads the states
        assert _put_until_seen(ros2, cmd, b'{"v":1,"throttle":0.4}', cmds)  # and commands
        q = ros2.declare_queryable(stats, lambda query: query.reply(query.key_expr, b'{"n":1}'))
        fake = serve_field(ros2, type("W", (_Ramp,), {"kind": "wind"})(), keys=KEYS)
        spy = Inbox()
        viewer.declare_subscriber(KEYS.all_states, spy)
        for _ in range(10):  # forged first; the physics' state after it proves it was dropped
            ros2.put(state, b'{"t":99.0,"forged":true}')
            time.sleep(0.05)
        assert _put_until_seen(physics, state, b'{"t":0.05}', spy)
        time.sleep(0.3)
        assert [p for p in spy.payloads if b"forged" in p] == []
        got: list[bytes] = []
        for _ in range(20):
            got = [r.ok.payload.to_bytes() for r in operator.get(stats, timeout=1.0) if r.ok]
            if got:
                break
            time.sleep(0.1)
        assert got == [b'{"n":1}']
        pts = np.array([[1.0, 2.0, -1.0]])
        with pytest.raises(ServiceError):
            RemoteField(physics, "wind", keys=KEYS, timeout=1, lane="physics").sample(pts, 1.0)
        assert fake.queries == 0
        fake.close()
        q.undeclare()
