"""A pymavlink ground station against the gateway: telemetry, parameters, modes, guided
targets, RC override / manual control, missions, GCS sysid filtering and the heartbeat failsafe.

The physics is the kinematic fake of ``test_mavlink_helpers`` (in-process, no Zenoh), run 5x
faster than wall clock.
"""

from __future__ import annotations

import math
import socket
import time

import pytest

from gateways.mavlink import mavutil  # MAVLink 2 selected before mavutil loads
from gateways.mavlink.gateway import Gateway
from gateways.mavlink.geo import GeoFrame
from gateways.mavlink.vehicle import VehicleConfig

try:
    from test_mavlink_helpers import FakePhysics, KinematicBoat
except ImportError:  # tests/ as a package
    from tests.test_mavlink_helpers import FakePhysics, KinematicBoat


M = mavutil.mavlink
ORIGIN = (44.5, 8.9, 0.0)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Gcs:
    """A minimal ground station on a pymavlink UDP listener."""

    def __init__(self, port: int, sysid: int = 255) -> None:
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=sysid, source_component=190
        )
        self.mav = self.conn.mav

    last_beat = 0.0

    def heartbeat(self) -> None:
        self.last_beat = time.monotonic()
        self.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def wait(self, typ: str, cond=lambda m: True, timeout: float = 5.0, beat: bool = True):
        end = time.monotonic() + timeout
        next_beat = 0.0
        while time.monotonic() < end:
            if beat and time.monotonic() >= next_beat:
                self.heartbeat()
                next_beat = time.monotonic() + 0.5
            m = self.conn.recv_match(type=typ, blocking=True, timeout=0.1)
            if m is not None and cond(m):
                return m
        return None

    def idle(self, seconds: float = 0.0, until=None) -> None:
        """Keep the link alive (heartbeats, drain) for ``seconds`` or until ``until()``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until is not None and until()):
            self.heartbeat()
            t = time.monotonic()
            while time.monotonic() - t < 0.2:
                self.conn.recv_match(blocking=True, timeout=0.05)

    def command(self, cmd: int, *p: float, timeout: float = 3.0):
        p = list(p) + [0.0] * (7 - len(p))
        self.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout)
        return None if ack is None else ack.result

    def set_mode(self, name: str) -> int | None:
        modes = {"MANUAL": 0, "ACRO": 1, "HOLD": 4, "LOITER": 5, "AUTO": 10, "RTL": 11,
                 "GUIDED": 15}  # fmt: skip
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes[name])

    def close(self) -> None:
        self.conn.close()


@pytest.fixture
def rig():
    port = free_udp_port()
    gcs = Gcs(port)
    boat = KinematicBoat("b1", x=5.0, y=-3.0, yaw=0.3)
    holder: dict = {}
    cfg = VehicleConfig("b1", sysid=1, gcs_port=port, origin=ORIGIN, failsafe_timeout=5.0)
    gw = Gateway([cfg], publish=lambda b, c: holder["fake"].command(b, c))
    fake = holder["fake"] = FakePhysics([boat], gw.on_state, dt=0.05, speedup=5.0)
    gw.start()
    fake.start()
    assert gcs.wait("HEARTBEAT", lambda m: m.custom_mode == 4) is not None  # HOLD once live
    yield gcs, gw.vehicles["b1"], fake, boat
    fake.stop()
    gw.stop()
    gcs.close()


def test_heartbeat_and_telemetry_match_state(rig):
    gcs, veh, fake, boat = rig
    hb = gcs.wait("HEARTBEAT")
    assert hb.type == M.MAV_TYPE_SURFACE_BOAT and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    # The boat is at rest (disarmed): the position must match to the 1e-7 deg resolution
    # of GLOBAL_POSITION_INT (about 1.1 cm).
    lat, lon, _ = GeoFrame(*ORIGIN).to_geodetic(5.0, -3.0)
    gp = gcs.wait("GLOBAL_POSITION_INT")
    assert abs(gp.lat / 1e7 - lat) < 1.5e-7 and abs(gp.lon / 1e7 - lon) < 1.5e-7
    # ATTITUDE is NED/FRD: yaw_ned = pi/2 - yaw_enu (float32 on the wire: 1e-6 rad).
    att = gcs.wait("ATTITUDE")
    assert att.yaw == pytest.approx(math.pi / 2 - 0.3, abs=1e-6)
    assert gp.hdg == round(math.degrees(math.pi / 2 - 0.3) * 100)
    lp = gcs.wait("LOCAL_POSITION_NED")
    assert (lp.x, lp.y) == pytest.approx((-3.0, 5.0), abs=1e-5)
    for typ in ("SYS_STATUS", "GPS_RAW_INT", "VFR_HUD", "HOME_POSITION", "SERVO_OUTPUT_RAW"):
        assert gcs.wait(typ) is not None, typ
    # AUTOPILOT_VERSION on request, with the MAVLink 2 and mission-int capabilities.
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    av = gcs.wait("AUTOPILOT_VERSION")
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    # Message interval: ATTITUDE at 20 Hz -> about 20 messages per wall second.
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 50000) == 0
    gcs.wait("ATTITUDE")
    t0, n = time.monotonic(), 0
    while time.monotonic() - t0 < 1.0:
        if gcs.conn.recv_match(type="ATTITUDE", blocking=True, timeout=0.1):
            n += 1
    # 20 Hz nominal (5x the 4 Hz default); a loaded CI machine may lose a few to scheduling.
    assert 12 <= n <= 24
    assert gcs.command(12345) == M.MAV_RESULT_UNSUPPORTED
    gcs.mav.timesync_send(0, 123456789)
    ts = gcs.wait("TIMESYNC", lambda m: m.ts1 == 123456789)
    assert ts is not None and ts.tc1 > 0


def test_parameters(rig):
    gcs, veh, *_ = rig
    gcs.mav.param_request_list_send(1, 1)
    names = {}
    for _ in range(200):
        m = gcs.wait("PARAM_VALUE", timeout=1.0)
        if m is None:
            break
        names[m.param_id] = m
        if len(names) == m.param_count:
            break
    assert {"WP_SPEED", "WP_RADIUS", "WF_NAV_LAW", "WF_LOS_DELTA", "FS_GCS_ENABLE"} <= set(names)
    assert len(names) == next(iter(names.values())).param_count
    gcs.mav.param_set_send(1, 1, b"WP_SPEED", 2.5, M.MAV_PARAM_TYPE_REAL32)
    m = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WP_SPEED")
    assert m.param_value == pytest.approx(2.5) and veh.ap.settings.speed == 2.5
    gcs.mav.param_set_send(1, 1, b"WF_LOS_DELTA", 12.0, M.MAV_PARAM_TYPE_REAL32)
    gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WF_LOS_DELTA")
    assert veh.ap.settings.gains["lookahead"] == 12.0
    gcs.mav.param_set_send(1, 1, b"WP_SPEED", -1.0, M.MAV_PARAM_TYPE_REAL32)  # out of range
    m = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WP_SPEED")
    assert m.param_value == pytest.approx(2.5)
    gcs.mav.param_request_read_send(1, 1, b"WF_NAV_LAW", -1)
    m = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WF_NAV_LAW")
    assert m.param_value == 1.0  # los


def test_modes_guided_target_and_rc_override(rig):
    gcs, veh, fake, boat = rig
    assert gcs.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED
    assert gcs.set_mode("ACRO") == M.MAV_RESULT_FAILED  # not a mode here: Rover's answer
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    hb = gcs.wait("HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb.custom_mode == 15
    # Guided target in LOCAL_NED: 12 m north, 20 m east of the origin -> ENU (20, 12).
    gcs.mav.set_position_target_local_ned_send(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 12.0, 20.0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    t_end = fake.t + 40.0
    gcs.idle(40.0, until=lambda: fake.t >= t_end)
    # Arrived within the 2 m acceptance radius (plus one 0.05 s step at <= 2 m/s); a boat then
    # loiters at its stopping point (still GUIDED), inside LOIT_RADIUS = 2 m of it.
    assert veh.ap.mode == "GUIDED" and veh.ap.loiter is not None
    assert math.hypot(boat.x - 20.0, boat.y - 12.0) < 2.0 + 0.1 + 2.0
    # A global target is accepted in GUIDED too.
    lat, lon, _ = GeoFrame(*ORIGIN).to_geodetic(20.0, 30.0)
    gcs.mav.set_position_target_global_int_send(
        0, 1, 1, 6, 0b110111111000, int(lat * 1e7), int(lon * 1e7), 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    gcs.idle(3.0, until=lambda: veh.ap.guided_target is not None
             and abs(veh.ap.guided_target[1] - 30.0) < 0.02)  # fmt: skip
    assert veh.ap.guided_target == pytest.approx([20.0, 30.0], abs=0.02)
    # MAVProxy's "guided" command: a MISSION_ITEM_INT with current = 2.
    lat, lon, _ = GeoFrame(*ORIGIN).to_geodetic(-5.0, 7.0)
    gcs.mav.mission_item_int_send(
        1, 1, 0, 6, M.MAV_CMD_NAV_WAYPOINT, 2, 0, 0, 0, 0, 0,
        int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0,
    )  # fmt: skip
    assert gcs.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert veh.ap.guided_target == pytest.approx([-5.0, 7.0], abs=0.02)
    # MANUAL with RC override: channel 3 = 2000 us is full ahead, channel 1 = 1900 us full right.
    assert gcs.set_mode("MANUAL") == M.MAV_RESULT_ACCEPTED
    gcs.mav.rc_channels_override_send(1, 1, 1500, 0, 2000, 0, 0, 0, 0, 0)
    gcs.idle(3.0, until=lambda: boat.throttle == 1.0)  # commands reach the boat over Zenoh
    assert boat.throttle == 1.0 and boat.steering == 0.0
    gcs.mav.rc_channels_override_send(1, 1, 1900, 0, 1750, 0, 0, 0, 0, 0)
    gcs.idle(3.0, until=lambda: boat.steering == -1.0 and boat.r < 0)
    assert boat.throttle == 0.5 and boat.steering == -1.0  # right turn: clockwise
    assert boat.r < 0
    # MANUAL_CONTROL, Rover convention: z 0..1000 (500 = stop), y +-1000 (+ = right).
    gcs.mav.manual_control_send(1, 0, -500, 1000, 0, 0)
    gcs.idle(3.0, until=lambda: boat.steering == 0.5)
    assert boat.throttle == 1.0 and boat.steering == 0.5
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    gcs.idle(3.0, until=lambda: boat.throttle == 0.0)
    assert boat.throttle == 0.0 and boat.steering == 0.0  # disarmed: one stop command


def test_other_sysids_are_ignored(rig):
    gcs, veh, fake, boat = rig
    intruder = Gcs(0, sysid=42)
    intruder.conn.close()
    # Talk straight to the vehicle's socket from an unlisted system id.
    other = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{veh.port}", source_system=42, source_component=1
    )
    other.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    end = time.monotonic() + 5.0
    while veh.stats["denied"] < 1 and time.monotonic() < end:
        time.sleep(0.05)
    assert not veh.ap.armed and veh.stats["denied"] >= 1
    other.close()


def test_mission_upload_download_clear_and_progress(rig):
    gcs, veh, fake, boat = rig
    geo = GeoFrame(*ORIGIN)
    pts = [(0.0, 0.0), (15.0, -3.0), (15.0, 12.0), (3.0, 12.0)]  # item 0 = home
    gcs.mav.mission_count_send(1, 1, len(pts), 0)
    for i, (x, y) in enumerate(pts):
        req = gcs.wait("MISSION_REQUEST_INT", lambda m, i=i: m.seq == i)
        assert req is not None, i
        lat, lon, _ = geo.to_geodetic(x, y)
        gcs.mav.mission_item_int_send(
            1, 1, i, 6, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
            int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, 0,
        )  # fmt: skip
    ack = gcs.wait("MISSION_ACK")
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert [m.seq for m in veh.ap.mission] == [1, 2, 3]
    assert veh.ap.mission[1].x == pytest.approx(15.0, abs=0.02)  # 1e-7 deg ~ 1 cm
    # Download it back.
    gcs.mav.mission_request_list_send(1, 1, 0)
    cnt = gcs.wait("MISSION_COUNT")
    assert cnt.count == 4
    gcs.mav.mission_request_int_send(1, 1, 2, 0)
    it = gcs.wait("MISSION_ITEM_INT", lambda m: m.seq == 2)
    lat, lon, _ = geo.to_geodetic(15.0, 12.0)
    assert it.x == round(lat * 1e7) and it.y == round(lon * 1e7)
    # Run it: MISSION_ITEM_REACHED 1, 2, 3 and MISSION_CURRENT follows; then HOLD.
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert gcs.command(M.MAV_CMD_MISSION_START, 0, 0) == 0
    reached = []
    end = time.monotonic() + 45
    while time.monotonic() < end and len(reached) < 3:
        m = gcs.wait("MISSION_ITEM_REACHED", timeout=1.0)
        if m is not None:
            reached.append(m.seq)
    assert reached == [1, 2, 3]
    # Mission end (MIS_DONE_BEHAVE 0): Rover stays in AUTO and stops; MISSION_CURRENT says done.
    mc = gcs.wait("MISSION_CURRENT", lambda m: m.mission_state == M.MISSION_STATE_COMPLETE)
    assert mc is not None and veh.ap.mode == "AUTO"
    gcs.idle(3.0, until=lambda: boat.throttle == 0.0)  # the stop command is on its way
    assert boat.throttle == 0.0
    assert math.hypot(boat.x - 3.0, boat.y - 12.0) < 2.0 + 0.1 + 1.0  # + coasting
    # Set current, then clear.
    gcs.mav.mission_set_current_send(1, 1, 2)
    assert gcs.wait("MISSION_CURRENT", lambda m: m.seq == 2) is not None
    gcs.mav.mission_clear_all_send(1, 1, 0)
    assert gcs.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert veh.ap.mission == [] and veh.mission_items == []


def test_heartbeat_loss_failsafe_holds(rig):
    gcs, veh, fake, boat = rig
    for name in ("FS_GCS_TIMEOUT", "FS_TIMEOUT"):
        gcs.mav.param_set_send(1, 1, name.encode(), 1.0, M.MAV_PARAM_TYPE_REAL32)
        assert gcs.wait("PARAM_VALUE", lambda m, n=name: m.param_id == n).param_value == 1.0
    assert gcs.set_mode("GUIDED") == 0 and gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    gcs.mav.set_position_target_local_ned_send(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 100.0, 100.0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    gcs.wait("HEARTBEAT")
    assert veh.ap.mode == "GUIDED"
    t_end = fake.t + 5.0
    gcs.idle(5.0, until=lambda: fake.t >= t_end)
    assert boat.throttle > 0.0
    # Stop the GCS heartbeats: FS_GCS_TIMEOUT = 1 s later the failsafe condition starts, and
    # FS_TIMEOUT = 1 s after that Rover takes FS_ACTION (2 = HOLD).
    txt = gcs.wait("STATUSTEXT", lambda m: m.text == "GCS Failsafe", timeout=5.0, beat=False)
    # Not before the 2 s (the gateway checks every 10 ms; 3.5 s bounds the delivery and
    # scheduling delays of a loaded machine).
    assert txt is not None and 2.0 <= time.monotonic() - gcs.last_beat < 3.5
    hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == 4, timeout=2.0, beat=False)
    assert hb is not None and hb.system_status == M.MAV_STATE_CRITICAL
    end = time.monotonic() + 3.0  # no heartbeats meanwhile: the failsafe stays on
    while boat.throttle != 0.0 and time.monotonic() < end:
        time.sleep(0.05)
    assert boat.throttle == 0.0 and veh.ap.mode == "HOLD"
    # Heartbeats back: failsafe cleared; the boat stays in HOLD (Rover: STANDBY) until told.
    txt = gcs.wait("STATUSTEXT", lambda m: m.text == "GCS Failsafe Cleared", timeout=3.0)
    assert txt is not None
    gcs.wait("HEARTBEAT", lambda m: m.system_status == M.MAV_STATE_STANDBY, timeout=3.0)
    assert not veh.failsafe and veh.ap.mode == "HOLD"


def test_gnss_sensor_feeds_gps_raw_and_collisions_are_reported(rig):
    gcs, veh, *_ = rig
    # A GNSS fix from the physics' sensor (with its own noise) replaces the true position in
    # GPS_RAW_INT; GLOBAL_POSITION_INT stays the true state (an EKF's output).
    veh.on_sensor("gnss", {"t": 1.0, "lat_deg": 44.5001, "lon_deg": 8.9002, "alt_m": 0.5,
                           "vel_ned": [0.3, 0.4, 0.0], "fix": 3})  # fmt: skip
    raw = gcs.wait("GPS_RAW_INT", lambda m: m.lat == 445001000)
    assert raw is not None and raw.lon == 89002000 and raw.vel == 50  # |(0.3, 0.4)| m/s in cm/s
    veh.on_event({"t": 2.0, "type": "collision", "boat": "b1", "obstacle": "pier"})
    txt = gcs.wait("STATUSTEXT", lambda m: "Collision" in m.text)
    assert txt is not None and "pier" in txt.text and txt.severity == M.MAV_SEVERITY_WARNING
