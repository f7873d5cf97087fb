"""External autopilots through the gateway, in lockstep over Zenoh's ``sim/step``.

The test plays PX4 (TCP client of the simulator MAVLink API: reads HIL_SENSOR / HIL_GPS /
HIL_STATE_QUATERNION, answers HIL_ACTUATOR_CONTROLS) and ArduPilot SITL (JSON interface: binary
servo frames in, JSON state lines out), and checks that the outputs move the boat the right way.
The physics is the kinematic fake (tests only): Nomoto yaw T r' + r = K delta with K = 0.8 rad/s,
T = 0.5 s; surge T_u u' + u = u_max throttle with u_max = 2 m/s, T_u = 2 s; dt = 0.05 s.
"""

from __future__ import annotations

import json
import math
import socket
import struct
import textwrap
import time

import pytest

import gateways.mavlink  # noqa: F401
from gateways.mavlink import mavlink
from gateways.mavlink.geo import GeoFrame
from gateways.mavlink.service import GatewayService, options_from_kwargs
from wakefield.config.scenario import load_scenario
from wakefield.keys import Keys
from wakefield.transport import open_session, zenoh_config

try:
    from test_mavlink_helpers import KinematicBoat, ZenohFakePhysics
except ImportError:  # tests/ as a package
    from tests.test_mavlink_helpers import KinematicBoat, ZenohFakePhysics

ORIGIN = (47.0, -122.0, 10.0)
DT = 0.05

M = mavlink


def yaw_after(t: float, steering: float, K: float = 0.8, T: float = 0.5) -> float:
    """Heading change of the first-order yaw model from rest: K d (t - T (1 - exp(-t/T)))."""
    return K * steering * (t - T * (1 - math.exp(-t / T)))


def dist_after(t: float, throttle: float, u_max: float = 2.0, Tu: float = 2.0) -> float:
    return u_max * throttle * (t - Tu * (1 - math.exp(-t / Tu)))


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hil")
    world = f"hil{int(time.time() * 1000) % 100000}"
    p = tmp / "scenario.yaml"
    p.write_text(
        textwrap.dedent(
            f"""
            name: hil-test
            world: {world}
            origin: {{lat_deg: {ORIGIN[0]}, lon_deg: {ORIGIN[1]}, alt_m: {ORIGIN[2]}}}
            boats:
              - {{id: px, boat: boat.yaml}}
              - {{id: ap, boat: boat.yaml}}
            """
        )
    )
    loaded = load_scenario(p)
    boats = [KinematicBoat("px"), KinematicBoat("ap", x=10.0, yaw=math.pi / 2)]
    opts = options_from_kwargs(
        base_port=0, px4=["px"], px4_port=0, ardupilot=["ap"], ardupilot_port=0
    )
    with open_session(zenoh_config(listen=["tcp/127.0.0.1:0"])) as session:
        physics = ZenohFakePhysics(session, Keys(world), boats, dt=DT, speedup=4.0).start()
        svc = GatewayService(session, loaded, opts).start()
        time.sleep(0.3)
        try:
            yield svc, physics, {b.id: b for b in boats}
        finally:
            svc.stop()
            physics.stop()


class Px4Peer:
    """The PX4 end of the TCP link: a MAVLink stream reader with a queue."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=3)
        self.mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
        self.queue: list = []

    def read_until(self, want: str, timeout: float = 3.0):
        end = time.monotonic() + timeout
        while True:
            while self.queue:
                m = self.queue.pop(0)
                if m.get_type() == want:
                    return m
            if time.monotonic() >= end:
                return None
            self.sock.settimeout(max(0.01, end - time.monotonic()))
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                return None
            self.queue += self.mav.parse_buffer(data) or []

    def send(self, msg) -> None:
        self.sock.sendall(msg.pack(self.mav))


def test_px4_hil_lockstep(rig):
    svc, physics, boats = rig
    assert svc.gateway.vehicles == {}  # both boats are external: no built-in vehicle
    br = next(b for b in svc.bridges if b.boat_id == "px")
    px4 = Px4Peer(br.port)
    mav = px4.mav
    try:
        sens = px4.read_until("HIL_SENSOR")
        assert sens is not None
        # At rest the accelerometer reads the reaction to gravity: -g on FRD z (float32).
        assert sens.zacc == pytest.approx(-9.81, abs=1e-5) and abs(sens.xacc) < 1e-6
        gps = px4.read_until("HIL_GPS")
        lat, lon, _ = GeoFrame(*ORIGIN).to_geodetic(0.0, 0.0)
        assert gps.lat == round(lat * 1e7) and gps.lon == round(lon * 1e7) and gps.fix_type == 3
        # Lockstep: without our answer the simulation does not move.
        t0 = physics.fake.t
        time.sleep(0.4)
        assert physics.fake.t == t0
        times = [sens.time_usec]
        n, thr, steer = 40, 0.8, 0.5
        for _ in range(n):
            px4.send(mav.hil_actuator_controls_encode(times[-1], [thr, steer] + [0.0] * 14, 1, 0))
            sens = px4.read_until("HIL_SENSOR")
            assert sens is not None
            times.append(sens.time_usec)
        # One field step (50 ms) per actuator frame, exactly.
        assert all(b - a == round(DT * 1e6) for a, b in zip(times, times[1:], strict=False))
        quat = px4.read_until("HIL_STATE_QUATERNION", timeout=0.5)  # same frame as the sensor
        b = boats["px"]
        T = n * DT
        # Forward and to port (counter-clockwise): yaw and distance follow the first-order
        # responses within 10 % (the step discretisation and the one-frame command lag).
        assert b.yaw == pytest.approx(yaw_after(T, steer), rel=0.1)
        assert math.hypot(b.x, b.y) == pytest.approx(dist_after(T, thr), rel=0.1)
        assert b.x > 0 and b.y > 0
        # HIL_STATE_QUATERNION: NED/FRD yaw = pi/2 - ENU yaw; w, x, y, z order.
        w, x, y, z = quat.attitude_quaternion
        yaw_ned = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        assert yaw_ned == pytest.approx(math.pi / 2 - b.yaw, abs=0.03)  # <= one step old
    finally:
        px4.sock.close()
    end = time.monotonic() + 5.0  # the gateway sees the disconnect, then resumes over Zenoh
    while physics.fake.paused and time.monotonic() < end:
        time.sleep(0.05)
    assert not physics.fake.paused  # disconnect resumes the physics


AP_FMT = struct.Struct("<HHI16H")


def test_ardupilot_json_lockstep(rig):
    svc, physics, boats = rig
    br = next(b for b in svc.bridges if b.boat_id == "ap")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(3.0)
    b = boats["ap"]
    yaw0, y0 = b.yaw, b.y
    # Rover defaults: SERVO1 steering (1100 us = left = port), SERVO3 throttle (1900 us = 0.8).
    pwm = [1100, 1500, 1900] + [0] * 13
    try:
        sock.sendto(b"\x00\x01garbage", ("127.0.0.1", br.port))  # ignored
        replies = []
        for k in range(1, 41):
            sock.sendto(AP_FMT.pack(18458, 20, k, *pwm), ("127.0.0.1", br.port))
            data, _ = sock.recvfrom(65536)
            assert data.startswith(b"\n") and data.endswith(b"\n")
            replies.append(json.loads(data))
        # A repeated frame count gets the same answer and does not step the physics.
        t_before = physics.fake.t
        sock.sendto(AP_FMT.pack(18458, 20, 40, *pwm), ("127.0.0.1", br.port))
        again = json.loads(sock.recvfrom(65536)[0])
        assert again == replies[-1] and physics.fake.t == t_before
        ts = [r["timestamp"] for r in replies]
        assert all(abs((b_ - a_) - DT) < 1e-9 for a_, b_ in zip(ts, ts[1:], strict=False))
        for key in ("imu", "position", "velocity", "attitude"):
            assert key in replies[-1]
        assert len(replies[-1]["imu"]["gyro"]) == 3 and len(replies[-1]["imu"]["accel_body"]) == 3
        T = 40 * DT
        steer, thr = 0.8, 0.8
        assert b.yaw - yaw0 == pytest.approx(yaw_after(T, steer), rel=0.1)  # turned to port
        assert b.y - y0 > 0.5 * dist_after(T, thr)  # heading north, forward
        # JSON state is NED: north = world y, yaw_ned = pi/2 - yaw_enu (one step old at most).
        last = replies[-1]
        assert last["position"][0] == pytest.approx(b.y, abs=0.11)
        assert last["attitude"][2] == pytest.approx(math.pi / 2 - b.yaw, abs=0.03)
        assert last["imu"]["gyro"][2] < 0  # CCW in ENU is negative yaw rate in FRD
        assert br.bad >= 1 and br.frames == 40
    finally:
        sock.close()


def test_ardupilot_skid_steer_pwm_on_real_physics(tmp_path):
    """ArduPilot skid steering (SERVO1 = ThrottleLeft, SERVO3 = ThrottleRight) on the real
    physics service: PWM goes to the thrusters unchanged and through the boat's measured curve."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    world = f"hilreal{int(time.time() * 1000) % 100000}"
    scen = tmp_path / "scenario.yaml"
    scen.write_text(
        textwrap.dedent(
            f"""
            name: hil-real
            world: {world}
            origin: {{lat_deg: {ORIGIN[0]}, lon_deg: {ORIGIN[1]}, alt_m: {ORIGIN[2]}}}
            physics: {{dt: 0.002, field_rate_hz: 20, publish_rate_hz: 20}}
            boats:
              - {{id: lutra, boat: {repo / "boats" / "differential.yaml"}}}
            """
        )
    )
    cfg = tmp_path / "mavlink.yaml"
    cfg.write_text(
        textwrap.dedent(
            """
            boats:
              lutra:
                autopilot: ardupilot
                outputs:
                  - {channel: 0, to: left, kind: pwm}
                  - {channel: 2, to: right, kind: pwm}
            """
        )
    )
    loaded = load_scenario(scen)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        hub = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    with open_session(zenoh_config(listen=[hub])) as session:
        env = {k: v for k, v in os.environ.items() if not k.startswith("WAKEFIELD_ZENOH")}
        physics = subprocess.Popen(
            [sys.executable, "-m", "wakefield", "serve", "physics", str(scen), "--connect", hub,
             "--listen", "tcp/127.0.0.1:0"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        opts = options_from_kwargs(base_port=0, ardupilot_port=0, mavlink_config=str(cfg))
        svc = GatewayService(session, loaded, opts).start()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.settimeout(5.0)
        try:
            end = time.monotonic() + 30
            while not list(session.liveliness().get(Keys(world).alive("physics"), timeout=1)):
                assert time.monotonic() < end, "physics did not start"
                time.sleep(0.2)
            br = svc.bridges[0]

            def frames(n: int, left: int, right: int, k0: int) -> list[dict]:
                out = []
                for k in range(k0, k0 + n):
                    pwm = [left, 0, right] + [0] * 13
                    sock.sendto(AP_FMT.pack(18458, 20, k, *pwm), ("127.0.0.1", br.port))
                    out.append(json.loads(sock.recvfrom(65536)[0]))
                return out

            r = frames(160, 1700, 1700, 1)  # 8 s, both at the highest measured PWM
            # Steady speed with both at 1700 us: horizontal pull 22.54 N (seed Table 3) against
            # quadratic drag X_uu = 11.33 -> u = sqrt(22.54 / 11.33) = 1.4105 m/s, the measured
            # top speed; after 8 s (> 9 drag time constants) within 1 % (trim and the tilted
            # thrust's small lift are not in this estimate; measured 1.409 m/s).
            vn, ve, _ = r[-1]["velocity"]
            assert math.hypot(vn, ve) == pytest.approx(math.sqrt(22.54 / 11.33), rel=0.01)
            yaw0 = r[-1]["attitude"][2]
            r = frames(40, 1700, 1500, 161)  # left thruster only: turn to starboard
            assert r[-1]["imu"]["gyro"][2] > 0.05  # FRD yaw rate > 0: clockwise from above
            assert (r[-1]["attitude"][2] - yaw0) % (2 * math.pi) < math.pi  # heading increased
        finally:
            sock.close()
            svc.stop()
            physics.send_signal(signal.SIGTERM)
            try:
                physics.wait(10)
            except subprocess.TimeoutExpired:
                physics.kill()
