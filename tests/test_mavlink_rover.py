"""ArduPilot Rover behaviours of the gateway's vehicle, against a pymavlink ground station and the
kinematic fake physics (in-process, 8x wall clock): loiter, hostile inputs and ArduPilot's result
codes, neutral thrust while disarmed, concurrent uploads, home on arming, simulation-time
TIMESYNC/SYSTEM_TIME, status messages, Rover parameters, message intervals, MAVROS's system id,
the failsafe rules; and the telemetry encoders and unit seam on their own.

The expected codes and behaviours are ArduPilot's (Rover/mode_loiter.cpp, mode_guided.cpp,
mode_rtl.cpp, GCS_Mavlink.cpp; libraries/GCS_MAVLink/MissionItemProtocol.cpp; AP_Mission).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from gateways.mavlink import mavlink, mavutil, units
from gateways.mavlink import mission as mission_mod
from gateways.mavlink import telemetry as tm
from gateways.mavlink.gateway import Gateway
from gateways.mavlink.geo import GeoFrame
from gateways.mavlink.vehicle import VehicleConfig
from wakefield.state import BoatState

try:
    from test_mavlink_gcs import Gcs, free_udp_port
    from test_mavlink_helpers import FakePhysics, KinematicBoat
except ImportError:  # tests/ as a package
    from tests.test_mavlink_gcs import Gcs, free_udp_port
    from tests.test_mavlink_helpers import FakePhysics, KinematicBoat

M = mavlink
ORIGIN = (44.5, 8.9, 0.0)
GEO = GeoFrame(*ORIGIN)
BATTERY = {"voltage_v": 15.2, "current_a": 12.34, "soc": 0.62, "consumed_mah": 3456.0,
           "remaining_pct": 62.0}  # fmt: skip


class Rig:
    def __init__(self, current=(0.0, 0.0), speedup=8.0, **cfg) -> None:
        self.port = free_udp_port()
        self.gcs = Gcs(self.port)
        self.boat = KinematicBoat("b1", x=5.0, y=-3.0, yaw=0.3, current=current)
        vc = VehicleConfig("b1", sysid=1, gcs_port=self.port, origin=ORIGIN, **cfg)
        self.gw = Gateway([vc], publish=lambda b, c: self.fake.command(b, c))
        self.fake = FakePhysics([self.boat], self.gw.on_state, dt=0.05, speedup=speedup)
        self.veh = self.gw.vehicles["b1"]
        self.gw.start()
        self.fake.start()
        assert self.gcs.wait("HEARTBEAT", lambda m: m.custom_mode == 4) is not None

    def idle_sim(self, seconds: float) -> None:
        t_end = self.fake.t + seconds
        self.gcs.idle(60.0, until=lambda: self.fake.t >= t_end)

    def param(self, name: str, value: float) -> float:
        self.gcs.mav.param_set_send(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)
        return self.gcs.wait("PARAM_VALUE", lambda m: m.param_id == name).param_value

    def close(self) -> None:
        self.fake.stop()
        self.gw.stop()
        self.gcs.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def item(
    gcs: Gcs, seq: int, lat_e7: int, lon_e7: int, command=M.MAV_CMD_NAV_WAYPOINT, p=(0, 0, 0, 0)
):
    gcs.mav.mission_item_int_send(1, 1, seq, 6, command, 0, 1, *p, lat_e7, lon_e7, 0.0, 0)


def e7(x: float, y: float) -> tuple[int, int]:
    lat, lon, _ = GEO.to_geodetic(x, y)
    return units.deg_to_e7(lat), units.deg_to_e7(lon)


def upload(gcs: Gcs, pts, sysid_gcs: Gcs | None = None) -> int | None:
    gcs.mav.mission_count_send(1, 1, len(pts), 0)
    for i, (x, y) in enumerate(pts):
        if gcs.wait("MISSION_REQUEST_INT", lambda m, i=i: m.seq == i) is None:
            return None
        item(gcs, i, *e7(x, y))
    ack = gcs.wait("MISSION_ACK")
    return None if ack is None else ack.type


def test_guided_arrival_loiters_against_a_current():
    """Item 1: a boat in GUIDED loiters at the stopping point after arrival and holds it within
    LOIT_RADIUS in a 0.3 m/s cross current (HOLD would drift 0.3 m/s x 40 s = 12 m)."""
    r = Rig(current=(0.0, 0.3))
    try:
        gcs, veh, boat = r.gcs, r.veh, r.boat
        assert gcs.set_mode("GUIDED") == 0 and gcs.command(400, 1) == 0
        gcs.mav.set_position_target_local_ned_send(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 10.0, 20.0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )
        # Rover's arrival notification in GUIDED: MISSION_ITEM_REACHED 0.
        assert gcs.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 0, timeout=20) is not None
        assert veh.ap.mode == "GUIDED" and veh.ap.loiter is not None
        point = veh.ap.loiter.point.copy()
        dmax = 0.0
        t_end = r.fake.t + 40.0
        while r.fake.t < t_end:
            gcs.idle(0.2)
            dmax = max(dmax, math.hypot(boat.x - point[0], boat.y - point[1]))
        assert veh.ap.mode == "GUIDED"
        # LOIT_RADIUS 2 m + what the speed loop lets the current carry it past the radius
        # before the boat answers (0.3 m/s over the ~1 s Nomoto/surge lags of the fake): 0.5 m.
        assert dmax < 2.0 + 0.5
        # LOITER mode holds the same way; RTL arrives and loiters (still RTL, "Reached destination")
        assert gcs.set_mode("LOITER") == 0
        r.idle_sim(20.0)
        p2 = veh.ap.loiter.point
        assert math.hypot(boat.x - p2[0], boat.y - p2[1]) < 2.5
        assert gcs.set_mode("RTL") == 0
        txt = gcs.wait("STATUSTEXT", lambda m: m.text == "Reached destination", timeout=30)
        assert txt is not None and veh.ap.mode == "RTL" and veh.ap.loiter is not None
        r.idle_sim(20.0)
        home = veh.ap.home
        assert math.hypot(boat.x - home[0], boat.y - home[1]) < 2.0 + 2.5
    finally:
        r.close()


def test_hostile_mission_items_get_ardupilot_codes_and_change_nothing(rig):
    """Item 2: impossible, NaN and unknown mission items are refused with AP_Mission's codes and
    the stored mission stays as it was."""
    gcs, veh = rig.gcs, rig.veh
    assert upload(gcs, [(0, 0), (10, 0), (10, 10)]) == M.MAV_MISSION_ACCEPTED
    before = [dict(i) for i in veh.mission_items]
    nav_before = list(veh.ap.mission)
    cases = [
        ((900_000_001, 89_000_000), M.MAV_CMD_NAV_WAYPOINT, M.MAV_MISSION_INVALID_PARAM5_X),
        ((445_000_000, 1_800_000_001), M.MAV_CMD_NAV_WAYPOINT, M.MAV_MISSION_INVALID_PARAM6_Y),
        ((445_000_000, 89_000_000), 9999, M.MAV_MISSION_UNSUPPORTED),
    ]
    for (lat, lon), cmd, code in cases:
        gcs.mav.mission_count_send(1, 1, 2, 0)
        assert gcs.wait("MISSION_REQUEST_INT", lambda m: m.seq == 0) is not None
        item(gcs, 0, *e7(0, 0))
        assert gcs.wait("MISSION_REQUEST_INT", lambda m: m.seq == 1) is not None
        item(gcs, 1, lat, lon, command=cmd)
        ack = gcs.wait("MISSION_ACK")
        assert ack is not None and ack.type == code, (cmd, lat, lon)
    # A NaN latitude in a float MISSION_ITEM (once silently dropped) and NaN in param1.
    for args, code in [
        ((0, 0, 0, 0, math.nan, 8.9, 0.0), M.MAV_MISSION_INVALID_PARAM5_X),
        ((math.nan, 0, 0, 0, 44.5, 8.9, 0.0), M.MAV_MISSION_INVALID_PARAM1),
    ]:
        gcs.mav.mission_count_send(1, 1, 1, 0)
        assert gcs.wait("MISSION_REQUEST_INT", lambda m: m.seq == 0) is not None
        gcs.mav.mission_item_send(1, 1, 0, 6, M.MAV_CMD_NAV_WAYPOINT, 0, 1, *args, 0)
        ack = gcs.wait("MISSION_ACK")
        assert ack is not None and ack.type == code
    assert veh.mission_items == before and veh.ap.mission == nav_before


def test_hostile_commands_get_ardupilot_results_and_keep_state(rig):
    """Item 2: DO_REPOSITION / SET_POSITION_TARGET_GLOBAL_INT at latitude 100 deg, NaN in
    DO_SET_HOME and in other COMMAND_LONGs: answered as ArduPilot does, state unchanged."""
    gcs, veh = rig.gcs, rig.veh
    home = veh.ap.home.copy()
    assert gcs.set_mode("GUIDED") == 0
    # DO_REPOSITION with latitude 100 deg: DENIED (COMMAND_LONG degrees and COMMAND_INT 1e7).
    assert gcs.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, 100.0, 8.9, 0) == M.MAV_RESULT_DENIED
    gcs.mav.command_int_send(1, 1, 6, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, 0,
                             1_000_000_000, 89_000_000, 0.0)  # fmt: skip
    ack = gcs.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_REPOSITION)
    assert ack.result == M.MAV_RESULT_DENIED and veh.ap.guided_target is None
    # Position target at latitude 100 deg: ignored (Rover drops it without an answer).
    gcs.mav.set_position_target_global_int_send(
        0, 1, 1, 6, 0b110111111000, 1_000_000_000, 89_000_000, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    gcs.idle(0.3)
    assert veh.ap.guided_target is None
    # NaN home: DENIED, home unchanged, telemetry keeps flowing (it once broke the tick).
    nan = math.nan
    assert gcs.command(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, nan, nan, 0) == M.MAV_RESULT_DENIED
    assert veh.ap.home == pytest.approx(home)
    assert gcs.wait("HOME_POSITION", timeout=6) is not None
    # NaN in other commands still gets an ACK (ArduPilot answers every command).
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, nan, nan) == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, nan, nan) == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, nan) == M.MAV_RESULT_UNSUPPORTED
    assert gcs.command(31999) == M.MAV_RESULT_UNSUPPORTED  # unknown command
    assert not veh.ap.armed and veh.ap.mode == "GUIDED"
    # Outside GUIDED, DO_REPOSITION needs the change-mode flag (param2 bit 0), as Rover.
    assert gcs.set_mode("HOLD") == 0
    lat, lon, _ = GEO.to_geodetic(8.0, 9.0)
    assert gcs.command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, lat, lon, 0) == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, lat, lon, 0) == M.MAV_RESULT_ACCEPTED
    # COMMAND_LONG carries degrees as float32: 44.5 deg is resolved to 4e-6 deg, 0.4 m.
    assert veh.ap.mode == "GUIDED" and veh.ap.guided_target == pytest.approx([8.0, 9.0], abs=0.5)


def test_disarmed_boat_gets_neutral_commands(rig):
    """Item 3: with the gateway on, a disarmed boat is commanded neutral (overriding the
    scenario's on-board controller) from the first state on, not left to it."""
    gcs, veh, boat = rig.gcs, rig.veh, rig.boat
    gcs.idle(0.5)
    assert getattr(boat, "commands", 0) > 0 and not veh.ap.armed
    assert boat.last_cmd["throttle"] == 0.0 and boat.last_cmd["steering"] == 0.0
    assert boat.last_cmd["mode"] == "DISARMED"


def test_concurrent_upload_is_denied_until_the_first_ends_or_times_out(rig, monkeypatch):
    """Item 4: a second GCS's MISSION_COUNT during an upload gets MAV_MISSION_DENIED, the first
    upload completes; after the first GCS goes quiet for the upload timeout it is cancelled."""
    gcs = rig.gcs
    other = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{rig.veh.port}", source_system=245, source_component=190
    )
    try:
        gcs.mav.mission_count_send(1, 1, 2, 0)
        assert gcs.wait("MISSION_REQUEST_INT", lambda m: m.seq == 0) is not None
        other.mav.mission_count_send(1, 1, 5, 0)
        ack = other.recv_match(type="MISSION_ACK", blocking=True, timeout=3)
        assert ack is not None and ack.type == M.MAV_MISSION_DENIED
        # A download by the other GCS is refused too while the upload runs.
        other.mav.mission_request_list_send(1, 1, 0)
        ack = other.recv_match(type="MISSION_ACK", blocking=True, timeout=3)
        assert ack is not None and ack.type == M.MAV_MISSION_DENIED
        item(gcs, 0, *e7(0, 0))
        assert gcs.wait("MISSION_REQUEST_INT", lambda m: m.seq == 1) is not None
        item(gcs, 1, *e7(5, 5))
        assert gcs.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
        assert len(rig.veh.mission_items) == 2
        # Timeout (ArduPilot: 8 s; shortened here): the silent uploader gets CANCELLED and
        # the other GCS may upload.
        monkeypatch.setattr(mission_mod, "UPLOAD_TIMEOUT", 1.0)
        gcs.mav.mission_count_send(1, 1, 3, 0)
        ack = gcs.wait("MISSION_ACK", timeout=4)
        assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
        other.mav.mission_count_send(1, 1, 1, 0)
        req = other.recv_match(type="MISSION_REQUEST_INT", blocking=True, timeout=3)
        assert req is not None and req.seq == 0
        assert len(rig.veh.mission_items) == 2  # the cancelled upload changed nothing
    finally:
        other.close()


def test_home_is_set_on_arming_and_rtl_returns_there(rig):
    """Item 5: home follows the disarmed boat and is set where it arms."""
    gcs, veh, boat = rig.gcs, rig.veh, rig.boat
    with rig.fake.lock:
        boat.x, boat.y = 20.0, 15.0  # moved (towed) while disarmed, 21 m from the start
    rig.idle_sim(0.5)
    assert gcs.command(400, 1) == 0
    hp = gcs.wait("HOME_POSITION", lambda m: abs(m.y - 20.0) < 0.5, timeout=6)
    assert hp is not None and (hp.x, hp.y) == pytest.approx((15.0, 20.0), abs=0.3)  # NED
    assert veh.ap.home == pytest.approx([20.0, 15.0], abs=0.3)
    assert gcs.command(M.MAV_CMD_GET_HOME_POSITION) == M.MAV_RESULT_ACCEPTED
    assert gcs.wait("HOME_POSITION") is not None


def test_timesync_and_system_time_are_simulation_time(rig):
    """Item 6: TIMESYNC's tc1 and SYSTEM_TIME's time_boot_ms run on simulation time, like every
    telemetry stamp (the fake runs 8x faster than the wall clock)."""
    gcs, fake = rig.gcs, rig.fake
    rig.idle_sim(4.0)
    gp = gcs.wait("GLOBAL_POSITION_INT")
    t_gp = fake.t
    gcs.mav.timesync_send(0, 987654321)
    ts = gcs.wait("TIMESYNC", lambda m: m.ts1 == 987654321)
    t_ts = fake.t
    st = gcs.wait("SYSTEM_TIME")
    t_st = fake.t
    assert ts is not None and st is not None
    # Each within 1 s of simulation time of the fake's clock when it arrived (a few 10 ms of
    # wall time, 8x faster in simulation time); the host clock would be off by minutes or more.
    assert ts.tc1 / 1e9 == pytest.approx(t_ts, abs=1.0)
    assert st.time_boot_ms / 1e3 == pytest.approx(t_st, abs=1.0)
    assert gp.time_boot_ms / 1e3 == pytest.approx(t_gp, abs=1.0)
    # UNIX time: the start of the run plus simulation time (time_boot_ms is whole milliseconds,
    # time_unix_usec microseconds: they differ by less than 1 ms and 1 us)
    assert st.time_unix_usec / 1e6 == pytest.approx(rig.veh.unix_at_start + st.time_boot_ms / 1e3,
                                                    abs=1.001e-3)  # fmt: skip


def test_status_messages_battery_and_armable(rig):
    """Item 7: BATTERY_STATUS and SYS_STATUS from the state's battery, NAV_CONTROLLER_OUTPUT in
    the autopilot modes, RC_CHANNELS, EKF_STATUS_REPORT, the pre-arm bit MAVSDK's is_armable
    reads, and the geofence health bit (MAVProxy reports a breach when it is clear)."""
    gcs, boat = rig.gcs, rig.boat
    ss = gcs.wait("SYS_STATUS")
    assert ss.voltage_battery == 12600 and ss.current_battery == -1  # documented fallback
    assert ss.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert ss.onboard_control_sensors_health & M.MAV_SYS_STATUS_GEOFENCE
    with rig.fake.lock:
        boat.battery = dict(BATTERY)
    ss = gcs.wait("SYS_STATUS", lambda m: m.voltage_battery != 12600)
    assert (ss.voltage_battery, ss.current_battery, ss.battery_remaining) == (15200, 1234, 62)
    bs = gcs.wait("BATTERY_STATUS", lambda m: m.voltages[0] == 15200)
    assert bs.current_battery == 1234 and bs.current_consumed == 3456
    assert bs.battery_remaining == 62 and bs.voltages[1] == 65535
    ek = gcs.wait("EKF_STATUS_REPORT")
    assert ek.flags & M.EKF_POS_HORIZ_ABS and ek.flags & M.EKF_VELOCITY_HORIZ
    assert gcs.wait("RC_CHANNELS") is not None
    assert gcs.set_mode("GUIDED") == 0 and gcs.command(400, 1) == 0
    gcs.mav.set_position_target_local_ned_send(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 30.0, 5.0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    nco = gcs.wait("NAV_CONTROLLER_OUTPUT", lambda m: m.wp_dist > 10)
    # Target 30 m north, 0 m east of the boat at (5, -3) ENU: bearing atan2(0, 33) ~ 0 deg.
    assert nco is not None and abs(nco.target_bearing) <= 2
    assert gcs.set_mode("MANUAL") == 0
    gcs.mav.rc_channels_override_send(1, 1, 1700, 0, 1800, 0, 0, 0, 0, 0)
    rc = gcs.wait("RC_CHANNELS", lambda m: m.chan3_raw == 1800)
    assert rc is not None and rc.chan1_raw == 1700


def test_rover_parameters_exist_with_units_ranges_and_act():
    """Item 8: the Rover names a user tunes exist with ArduPilot's ranges and act on the
    built-in autopilot (no sockets needed: the parameter seam alone)."""
    from gateways.mavlink.params import apply, rover_params
    from wakefield.control.autopilot import AutopilotSettings

    s = AutopilotSettings(speed=1.0, throttle=0.6, acceptance_radius=2.0)
    t = rover_params(s, sysid=1, gcs_sysid=255, fs_enable=True, fs_timeout=5.0)
    names = ["CRUISE_SPEED", "CRUISE_THROTTLE", "WP_SPEED", "WP_RADIUS", "TURN_RADIUS",
             "LOIT_RADIUS", "LOIT_TYPE", "RTL_SPEED", "FS_ACTION", "FS_TIMEOUT", "FS_GCS_ENABLE",
             "FS_GCS_TIMEOUT", "ATC_STR_RAT_P", "ATC_STR_RAT_I", "ATC_STR_RAT_FF", "ATC_SPEED_P",
             "ATC_SPEED_I", "FRAME_CLASS"]  # fmt: skip
    assert all(n in t for n in names)
    assert t["FRAME_CLASS"] == 2 and not t.set("FRAME_CLASS", 1)  # a boat
    assert t.params["CRUISE_THROTTLE"].type == M.MAV_PARAM_TYPE_INT8
    # Defaults reproduce the scenario's steering law: kp = ANG_P (FF + P), kd = P.
    apply(t, s)
    assert s.gains["kp_heading"] == pytest.approx(1.0) and s.gains["kd_heading"] == 0.3
    assert not t.set("LOIT_RADIUS", 25.0) and t.set("LOIT_RADIUS", 4.0)  # range 0..20 m
    assert not t.set("WP_SPEED", math.nan)
    t.set("ATC_STR_RAT_P", 0.5)
    t.set("WP_SPEED", 0.0)  # 0: CRUISE_SPEED is used
    t.set("CRUISE_SPEED", 1.7)
    t.set("RTL_SPEED", 0.8)
    apply(t, s)
    assert s.gains["kd_heading"] == 0.5 and s.speed == pytest.approx(1.7)
    assert s.loiter_radius == 4.0 and s.rtl_speed == pytest.approx(0.8)


def test_parameters_over_the_wire_and_refused_modes(rig):
    gcs, veh = rig.gcs, rig.veh
    assert rig.param("LOIT_RADIUS", 3.0) == 3.0 and veh.ap.settings.loiter_radius == 3.0
    assert rig.param("LOIT_RADIUS", 50.0) == 3.0  # out of range: the value in force comes back
    gcs.mav.param_request_read_send(1, 1, b"CRUISE_SPEED", -1)
    assert gcs.wait("PARAM_VALUE", lambda m: m.param_id == "CRUISE_SPEED") is not None
    # Item 9: a refused mode answers FAILED (Rover's set_mode failing), not DENIED.
    assert gcs.set_mode("ACRO") == M.MAV_RESULT_FAILED
    assert gcs.set_mode("AUTO") == M.MAV_RESULT_FAILED  # no mission


def test_message_intervals_and_heartbeat_reset(rig):
    """Item 9: resetting HEARTBEAT's interval keeps it at 1 Hz; 50 Hz requests are delivered."""
    gcs = rig.gcs

    def rate(typ: str, seconds: float) -> float:
        gcs.conn.recv_match(type=typ, blocking=True, timeout=1)
        n, t0 = 0, time.monotonic()
        while time.monotonic() - t0 < seconds:
            if gcs.conn.recv_match(type=typ, blocking=True, timeout=0.05) is not None:
                n += 1
        return n / seconds

    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 0) == 0
    # 1 Hz: 3 or 4 heartbeats in 3.5 s (was 7 before: two schedulers).
    assert 0.8 <= rate("HEARTBEAT", 3.5) <= 1.2
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20000) == 0
    # 50 Hz requested; a loaded 2-core machine may lose a few to scheduling: 40..55.
    assert 40 <= rate("ATTITUDE", 2.0) <= 55


def test_mavros_sysid_is_accepted_and_idle_disarmed_boat_has_no_failsafe(rig):
    """Item 9: MAVROS's default system id 1 (component 191) is obeyed; a disarmed boat idling in
    HOLD raises no failsafe when the GCS goes quiet (Rover: no failsafe action in HOLD)."""
    gcs, veh = rig.gcs, rig.veh
    mavros = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{veh.port}", source_system=1, source_component=191
    )
    try:
        mavros.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 15, 0, 0, 0, 0, 0)
        ack = mavros.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
        assert ack is not None and ack.result == 0 and veh.ap.mode == "GUIDED"
    finally:
        mavros.close()
    assert gcs.set_mode("HOLD") == 0
    rig.param("FS_GCS_TIMEOUT", 1.0)
    rig.param("FS_TIMEOUT", 1.0)
    txt = gcs.wait("STATUSTEXT", lambda m: "Failsafe" in m.text, timeout=3.5, beat=False)
    assert txt is None and not veh.failsafe


# -- the seams alone -----------------------------------------------------------------------------
def _state(**kw) -> BoatState:
    d = dict(boat="b", t=12.345, position=np.array([3.0, 4.0, 0.1]),
             quaternion=np.array([0, 0, 0, 1.0]), rpy=np.array([0.0, 0.0, 0.5]),
             nu=np.zeros(6), velocity_world=np.array([1.0, 2.0, 0.0]))  # fmt: skip
    d.update(kw)
    return BoatState(**d)


def _decode(msg):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return mav.decode(bytearray(msg.pack(mav)))


def test_battery_encoding_from_a_state_with_a_battery():
    """SYS_STATUS and BATTERY_STATUS carry the state's battery in mV / cA / mAh / %, and the
    documented fallback (12.6 V, current unknown, 100 %) without one."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    s = _state(battery=dict(BATTERY))
    ss = _decode(tm.sys_status(mav, s, True))
    assert (ss.voltage_battery, ss.current_battery, ss.battery_remaining) == (15200, 1234, 62)
    bs = _decode(tm.battery_status(mav, s))
    assert list(bs.voltages) == [15200] + [65535] * 9
    assert (bs.current_battery, bs.current_consumed, bs.battery_remaining) == (1234, 3456, 62)
    assert bs.type == M.MAV_BATTERY_TYPE_LION
    bs = _decode(tm.battery_status(mav, _state()))
    assert bs.voltages[0] == 12600 and bs.current_battery == -1 and bs.current_consumed == -1
    ss = _decode(tm.sys_status(mav, _state(), False))
    assert not ss.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK


def test_unit_seam_and_position_encoding():
    assert units.deg_to_e7(44.5) == 445_000_000 and units.e7_to_deg(445_000_000) == 44.5
    assert not units.valid_lat_e7(900_000_001) and units.valid_lat_e7(-900_000_000)
    assert not units.valid_lon_e7(math.nan)
    assert units.rad_to_cdeg(-math.pi / 2) == 27000 and units.rad_to_cdeg(math.nan) == 65535
    assert units.v_to_mv(15.2) == 15200 and units.v_to_mv(math.nan) == 65535
    assert units.a_to_ca(None) == -1 and units.a_to_ca(12.344) == 1234
    assert units.s_to_ms32(12.345) == 12345 and units.ms_to_cms(1e9) == 32767
    # simulation step times are whole milliseconds, whatever their binary error (int(t * 1000)
    # made 0.001 k into k - 1 for 874 of the first 200 000)
    assert all(units.s_to_ms32(k * 0.001) == k for k in range(200_000))
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    gp = _decode(tm.global_position_int(mav, _state(), GEO))
    lat, lon, _ = GEO.to_geodetic(3.0, 4.0)
    assert (gp.lat, gp.lon) == (round(lat * 1e7), round(lon * 1e7))
    assert (gp.vx, gp.vy, gp.time_boot_ms) == (200, 100, 12345)  # NED cm/s: north 2, east 1
    assert gp.hdg == round(math.degrees(math.pi / 2 - 0.5) * 100)
