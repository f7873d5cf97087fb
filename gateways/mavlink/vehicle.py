"""One simulated boat as a MAVLink vehicle that looks like ArduPilot Rover in boat mode.

Protocols followed (MAVLink common.xml / ardupilotmega.xml as shipped with pymavlink 2.4.50):
heartbeat, parameter, command, mission, message-interval and manual-control microservices
(https://mavlink.io/en/services/).  Custom modes are ArduPilot Rover's (``ROVER_MODES``).

The vehicle owns one UDP socket.  Telemetry goes to the configured ground-station address and
to every peer that sent a valid message recently (so ``udpout`` clients such as MAVProxy work
too).  No transport to the physics here: ``on_state`` takes a ``BoatState`` and returns the
command to publish.
"""

from __future__ import annotations

import hashlib
import logging
import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gateways.mavlink import mavlink
from gateways.mavlink.geo import (
    GeoFrame,
    quat_ned_frd,
    rates_flu_to_frd,
    rpy_enu_to_ned,
    vec_enu_to_ned,
)
from wakefield.control.autopilot import Autopilot, AutopilotSettings, MissionNav
from wakefield.errors import ServiceError
from wakefield.state import BoatState

log = logging.getLogger("wakefield.mavlink")

ROVER_MODES = {
    "MANUAL": 0,
    "ACRO": 1,
    "STEERING": 3,
    "HOLD": 4,
    "LOITER": 5,
    "FOLLOW": 6,
    "SIMPLE": 7,
    "AUTO": 10,
    "RTL": 11,
    "SMART_RTL": 12,
    "GUIDED": 15,
    "INITIALISING": 16,
}
MODE_NAMES = {v: k for k, v in ROVER_MODES.items()}
SUPPORTED_MODES = ("MANUAL", "HOLD", "GUIDED", "AUTO", "RTL")

M = mavlink
GLOBAL_FRAMES = {
    M.MAV_FRAME_GLOBAL,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    M.MAV_FRAME_GLOBAL_INT,
    M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}
NAV_POINT_CMDS = {
    M.MAV_CMD_NAV_WAYPOINT,
    M.MAV_CMD_NAV_LOITER_UNLIM,
    M.MAV_CMD_NAV_LOITER_TIME,
    M.MAV_CMD_NAV_LOITER_TURNS,
    M.MAV_CMD_NAV_SPLINE_WAYPOINT,
}

# Default telemetry rates (Hz), close to ArduPilot's SRx_ defaults for a GCS link.
DEFAULT_RATES: dict[int, float] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 4.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 2.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 2.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 1.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.2,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 0.0,
}
# REQUEST_DATA_STREAM stream ids -> messages (ArduPilot's grouping).
STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS,
        M.MAVLINK_MSG_ID_GPS_RAW_INT,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
    ),
    M.MAV_DATA_STREAM_RC_CHANNELS: (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,),
    M.MAV_DATA_STREAM_POSITION: (
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE,),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
}
STREAMS[M.MAV_DATA_STREAM_ALL] = tuple(m for v in STREAMS.values() for m in v)

CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)
RC_OVERRIDE_TIMEOUT = 3.0  # s of wall time, ArduPilot's RC_OVERRIDE_TIME default
PEER_TIMEOUT = 10.0  # s: stop sending telemetry to a peer that went quiet


def load_signing_key(path: str | Path) -> bytes:
    """A 32-byte MAVLink 2 signing key from a file: 64 hex digits, or a passphrase.

    A passphrase is hashed with SHA-256, as MAVProxy's ``signing setup`` does.
    """
    text = Path(path).read_text(encoding="utf-8").strip()
    try:
        key = bytes.fromhex(text)
        if len(key) == 32:
            return key
    except ValueError:
        pass
    return hashlib.sha256(text.encode()).digest()


@dataclass
class VehicleConfig:
    """Where and how one boat talks MAVLink."""

    boat_id: str
    sysid: int = 1
    compid: int = 1
    bind: str = "127.0.0.1"
    local_port: int = 0  # 0: ephemeral
    gcs_host: str = "127.0.0.1"
    gcs_port: int | None = 14550  # where telemetry goes before any peer has spoken
    gcs_sysids: tuple[int, ...] = (255, 245, 250)  # QGC/MAVProxy 255, MAVSDK 245
    signing_key: bytes | None = None
    failsafe_timeout: float = 5.0  # s without GCS heartbeat -> HOLD; 0 = off
    settings: AutopilotSettings = field(default_factory=AutopilotSettings)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class _Upload:
    count: int
    mission_type: int
    peer: tuple
    sysid: int
    compid: int
    use_int: bool = True
    items: list[dict] = field(default_factory=list)
    last: float = 0.0
    retries: int = 0


class MavVehicle:
    """MAVLink endpoint and autopilot of one boat (thread-safe: one lock for everything)."""

    def __init__(self, cfg: VehicleConfig) -> None:
        self.cfg = cfg
        self.geo = GeoFrame(*cfg.origin)
        self.lock = threading.RLock()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((cfg.bind, cfg.local_port))
        except OSError as exc:
            self.sock.close()
            raise ServiceError(
                f"boat {cfg.boat_id}: cannot bind UDP {cfg.bind}:{cfg.local_port} "
                f"({exc.strerror or exc}); choose another --local-port"
            ) from exc
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.mav = M.MAVLink(None, srcSystem=cfg.sysid, srcComponent=cfg.compid)
        self.mav.robust_parsing = True
        if cfg.signing_key is not None:
            self.mav.signing.secret_key = cfg.signing_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((max(time.time(), 1420070400) - 1420070400) * 1e5)
            self.mav.signing.allow_unsigned_callback = lambda _mav, _msgid: False
        self.ap = Autopilot(cfg.settings)
        self.state: BoatState | None = None
        self.external: str | None = None  # "px4" / "ardupilot" drives the actuators
        self.peers: dict[tuple, float] = {}
        self.intervals = dict(DEFAULT_RATES)
        self.next_due: dict[int, float] = {}
        self.next_heartbeat = 0.0
        self.mission_items: list[dict] = []
        self.upload: _Upload | None = None
        self.last_gcs_heartbeat: float | None = None
        self.failsafe = False
        self.fs_enable = cfg.failsafe_timeout > 0
        self.fs_timeout = cfg.failsafe_timeout if cfg.failsafe_timeout > 0 else 5.0
        self.rc_time = 0.0
        self.stats = {"rx": 0, "bad": 0, "denied": 0, "tx": 0}
        self._was_armed = False
        self._deferred: list[int] = []
        self.reached_log: list[tuple[int, float, float, float]] = []  # seq, t, x, y
        self.gnss: dict | None = None  # latest reading of the boat's GNSS sensor, if it has one
        self.gnss_wall = 0.0
        self.params = self._make_params()
        self.param_names = list(self.params)

    # -- parameters -------------------------------------------------------------------------
    def _make_params(self) -> dict[str, tuple[int, Callable[[], float], Callable[[float], bool]]]:
        s = self.cfg.settings
        f32, i32 = M.MAV_PARAM_TYPE_REAL32, M.MAV_PARAM_TYPE_INT32

        def gain(name: str):
            def set_(v: float) -> bool:
                s.gains[name] = float(v)
                self.ap.retune()
                return True

            return (f32, lambda: s.gains[name], set_)

        def setter(attr: str, lo: float, hi: float, scale: float = 1.0):
            def set_(v: float) -> bool:
                if not (lo <= v <= hi):
                    return False
                setattr(s, attr, float(v) / scale)
                self.ap.retune()
                return True

            return set_

        def set_law(v: float) -> bool:
            if int(v) not in (0, 1):
                return False
            s.law = "los" if int(v) == 1 else "orientation"
            self.ap.retune()
            return True

        def set_fs_enable(v: float) -> bool:
            self.fs_enable = bool(int(v))
            return True

        def set_fs_timeout(v: float) -> bool:
            if v <= 0:
                return False
            self.fs_timeout = float(v)
            return True

        def set_gcs(v: float) -> bool:
            if not (1 <= int(v) <= 255):
                return False
            self.cfg.gcs_sysids = (int(v), *[x for x in self.cfg.gcs_sysids if x != int(v)])
            return True

        return {
            "WP_SPEED": (f32, lambda: s.speed, setter("speed", 0.01, 50.0)),
            "WP_RADIUS": (f32, lambda: s.acceptance_radius, setter("acceptance_radius", 0.1, 1e3)),
            "CRUISE_THROTTLE": (f32, lambda: s.throttle * 100, setter("throttle", 0, 100, 100.0)),
            "WF_NAV_LAW": (i32, lambda: 1.0 if s.law == "los" else 0.0, set_law),
            "WF_KP_HDG": gain("kp_heading"),
            "WF_KD_HDG": gain("kd_heading"),
            "WF_LOS_DELTA": gain("lookahead"),
            "WF_LOS_KI": gain("ki_los"),
            "WF_SPD_KP": gain("kp_speed"),
            "WF_SPD_KI": gain("ki_speed"),
            "WF_SPD_FF": gain("ff_speed"),
            "WF_SLOW_RAD": gain("slow_radius"),
            "FS_GCS_ENABLE": (i32, lambda: float(self.fs_enable), set_fs_enable),
            "FS_GCS_TIMEOUT": (f32, lambda: self.fs_timeout, set_fs_timeout),
            "SYSID_THISMAV": (i32, lambda: float(self.cfg.sysid), lambda v: False),
            "SYSID_MYGCS": (i32, lambda: float(self.cfg.gcs_sysids[0]), set_gcs),
        }

    def _send_param(self, name: str, addr=None) -> None:
        typ, get, _ = self.params[name]
        self.send(
            self.mav.param_value_encode(
                name.encode(),
                float(get()),
                typ,
                len(self.param_names),
                self.param_names.index(name),
            ),
            addr,
        )

    # -- sending ----------------------------------------------------------------------------
    def targets(self, now: float) -> list[tuple]:
        out = [a for a, t in self.peers.items() if now - t < PEER_TIMEOUT]
        if self.cfg.gcs_port:
            default = (self.cfg.gcs_host, self.cfg.gcs_port)
            if default not in out:
                out.append(default)
        return out

    def send(self, msg: Any, addr: tuple | None = None) -> None:
        with self.lock:
            try:
                buf = msg.pack(self.mav)
            except Exception as exc:  # a bug in an encode call must not stop the gateway
                log.warning("%s: cannot pack %s: %s", self.cfg.boat_id, msg.get_type(), exc)
                return
            for a in [addr] if addr else self.targets(time.monotonic()):
                try:
                    self.sock.sendto(buf, a)
                    self.stats["tx"] += 1
                except OSError:
                    pass

    def statustext(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        self.send(self.mav.statustext_encode(severity, text.encode()[:50]))

    # -- receiving --------------------------------------------------------------------------
    def poll(self, now: float) -> None:
        """Read every pending datagram."""
        for _ in range(256):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            self.handle_datagram(data, addr, now)

    def handle_datagram(self, data: bytes, addr: tuple, now: float) -> None:
        with self.lock:
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception:  # malformed input never stops the gateway
                msgs = []
                self.stats["bad"] += 1
            finally:
                # One datagram holds whole messages: drop leftovers so garbage cannot
                # desynchronise the parser for the next datagram.
                self.mav.buf = bytearray()
                self.mav.buf_index = 0
                self.mav.expected_length = M.HEADER_LEN_V1 + 2
                self.mav.have_prefix_error = False
            for msg in msgs:
                if msg.get_type() in ("BAD_DATA", "UNKNOWN"):
                    self.stats["bad"] += 1
                    continue
                try:
                    self.handle(msg, addr, now)
                except Exception as exc:
                    self.stats["bad"] += 1
                    log.debug("%s: %s from %s: %s", self.cfg.boat_id, msg.get_type(), addr, exc)

    def _for_me(self, msg: Any) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.cfg.sysid) and tc in (0, self.cfg.compid)

    def handle(self, msg: Any, addr: tuple, now: float) -> None:
        src = msg.get_srcSystem()
        if src not in self.cfg.gcs_sysids:
            self.stats["denied"] += 1
            return
        self.stats["rx"] += 1
        self.peers[addr] = now
        if len(self.peers) > 16:  # bounded: forget the quietest peer
            del self.peers[min(self.peers, key=self.peers.get)]
        typ = msg.get_type()
        if typ == "HEARTBEAT":
            self.last_gcs_heartbeat = now
            if self.failsafe:
                self.failsafe = False
                self.statustext("GCS failsafe cleared")
            return
        if not self._for_me(msg):
            return
        h = getattr(self, "_on_" + typ.lower(), None)
        if h is not None:
            h(msg, addr, now)

    def _on_timesync(self, msg: Any, addr: tuple, now: float) -> None:
        if msg.tc1 == 0:  # a request: answer with our clock (ns), as ArduPilot does
            self.send(self.mav.timesync_encode(time.monotonic_ns(), msg.ts1), addr)

    # -- commands ---------------------------------------------------------------------------
    def _ack(self, msg: Any, command: int, result: int, addr: tuple) -> None:
        self.send(
            self.mav.command_ack_encode(
                command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            ),
            addr,
        )

    def _on_command_long(self, msg: Any, addr: tuple, now: float) -> None:
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
        self._ack(msg, msg.command, self.command(msg.command, p, False, addr, now), addr)
        self._flush_deferred(addr)

    def _on_command_int(self, msg: Any, addr: tuple, now: float) -> None:
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z]
        self._ack(msg, msg.command, self.command(msg.command, p, True, addr, now), addr)
        self._flush_deferred(addr)

    def _flush_deferred(self, addr: tuple) -> None:
        """Messages a command asked for go out after its COMMAND_ACK (as ArduPilot does)."""
        pending, self._deferred = self._deferred, []
        for mid in pending:
            self.send_once(mid, addr)

    def _latlon(self, p: list[float], is_int: bool) -> tuple[float, float]:
        if is_int:
            return p[4] / 1e7, p[5] / 1e7
        return float(p[4]), float(p[5])

    def set_mode(self, name: str) -> bool:
        if name not in SUPPORTED_MODES:
            return False
        if self.external:
            return False  # an external autopilot owns the actuators
        ok = self.ap.set_mode(name)
        if ok:
            self.statustext(f"Mode {name}")
        return ok

    def command(self, cmd: int, p: list[float], is_int: bool, addr: tuple, now: float) -> int:
        R = M
        if cmd == R.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] >= 0.5 and self.state is None:
                return R.MAV_RESULT_TEMPORARILY_REJECTED  # no state from the physics yet
            self.ap.arm(p[0] >= 0.5)
            self.statustext("Armed" if p[0] >= 0.5 else "Disarmed")
            return R.MAV_RESULT_ACCEPTED
        if cmd == R.MAV_CMD_DO_SET_MODE:
            name = MODE_NAMES.get(int(p[1]), "")
            if not int(p[0]) & R.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return R.MAV_RESULT_UNSUPPORTED
            return R.MAV_RESULT_ACCEPTED if self.set_mode(name) else R.MAV_RESULT_DENIED
        if cmd == R.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return R.MAV_RESULT_ACCEPTED if self.set_mode("RTL") else R.MAV_RESULT_DENIED
        if cmd == R.MAV_CMD_MISSION_START:
            if not self.ap.mission:
                return R.MAV_RESULT_DENIED
            if p[0] >= 1:
                self.ap.set_mission_current(int(p[0]))
            return R.MAV_RESULT_ACCEPTED if self.set_mode("AUTO") else R.MAV_RESULT_DENIED
        if cmd == R.MAV_CMD_DO_PAUSE_CONTINUE:
            ok = self.set_mode("AUTO" if p[0] >= 0.5 else "HOLD")
            return R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_DENIED
        if cmd == R.MAV_CMD_DO_SET_MISSION_CURRENT:
            ok = self.ap.set_mission_current(int(p[0]))
            if ok:
                self._send_mission_current()
            return R.MAV_RESULT_ACCEPTED if ok else R.MAV_RESULT_DENIED
        if cmd == R.MAV_CMD_DO_CHANGE_SPEED:
            if p[1] <= 0:
                return R.MAV_RESULT_DENIED
            self.ap.set_speed(float(p[1]))
            return R.MAV_RESULT_ACCEPTED
        if cmd == R.MAV_CMD_DO_SET_HOME:
            if p[0] >= 0.5:
                if self.state is None:
                    return R.MAV_RESULT_TEMPORARILY_REJECTED
                self.ap.home = np.asarray(self.state.position[:2], dtype=float).copy()
            else:
                lat, lon = self._latlon(p, is_int)
                x, y, _ = self.geo.to_enu(lat, lon)
                self.ap.home = np.array([x, y])
            self._send_home(None)
            return R.MAV_RESULT_ACCEPTED
        if cmd == R.MAV_CMD_DO_REPOSITION:
            lat, lon = self._latlon(p, is_int)
            if not (math.isfinite(lat) and math.isfinite(lon)) or (lat == 0 and lon == 0):
                return R.MAV_RESULT_DENIED
            if self.external:
                return R.MAV_RESULT_DENIED
            x, y, _ = self.geo.to_enu(lat, lon)
            self.ap.set_guided_target(x, y)
            return R.MAV_RESULT_ACCEPTED
        if cmd == R.MAV_CMD_SET_MESSAGE_INTERVAL:
            mid, us = int(p[0]), float(p[1])
            if mid not in DEFAULT_RATES and mid != R.MAVLINK_MSG_ID_HEARTBEAT:
                return R.MAV_RESULT_UNSUPPORTED
            if us < 0:
                self.intervals[mid] = 0.0
            elif us == 0:
                self.intervals[mid] = DEFAULT_RATES.get(mid, 1.0)
            else:
                self.intervals[mid] = min(50.0, 1e6 / us)
            self.next_due[mid] = 0.0
            return R.MAV_RESULT_ACCEPTED
        if cmd == R.MAV_CMD_GET_MESSAGE_INTERVAL:
            mid = int(p[0])
            rate = self.intervals.get(mid, 1.0 if mid == R.MAVLINK_MSG_ID_HEARTBEAT else 0.0)
            self.send(self.mav.message_interval_encode(mid, int(1e6 / rate) if rate else -1), addr)
            return R.MAV_RESULT_ACCEPTED
        if cmd in (R.MAV_CMD_REQUEST_MESSAGE, R.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            mid = R.MAVLINK_MSG_ID_AUTOPILOT_VERSION if cmd != R.MAV_CMD_REQUEST_MESSAGE else p[0]
            if not self.can_send(int(mid)):
                return R.MAV_RESULT_UNSUPPORTED
            self._deferred.append(int(mid))
            return R.MAV_RESULT_ACCEPTED
        return R.MAV_RESULT_UNSUPPORTED

    def _on_set_mode(self, msg: Any, addr: tuple, now: float) -> None:
        if msg.target_system != self.cfg.sysid:
            return
        name = MODE_NAMES.get(int(msg.custom_mode), "")
        ok = self.set_mode(name)
        res = M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_DENIED
        self._ack(msg, M.MAVLINK_MSG_ID_SET_MODE, res, addr)

    def _on_request_data_stream(self, msg: Any, addr: tuple, now: float) -> None:
        for mid in STREAMS.get(int(msg.req_stream_id), ()):
            self.intervals[mid] = float(msg.req_message_rate) if msg.start_stop else 0.0
            self.next_due[mid] = 0.0

    # -- parameters -------------------------------------------------------------------------
    def _on_param_request_list(self, msg: Any, addr: tuple, now: float) -> None:
        for name in self.param_names:
            self._send_param(name, addr)

    @staticmethod
    def _pid(raw: Any) -> str:
        if isinstance(raw, bytes):
            raw = raw.decode("ascii", "replace")
        return str(raw).split("\x00")[0].strip()

    def _on_param_request_read(self, msg: Any, addr: tuple, now: float) -> None:
        name = self._pid(msg.param_id)
        if name not in self.params and 0 <= msg.param_index < len(self.param_names):
            name = self.param_names[msg.param_index]
        if name in self.params:
            self._send_param(name, addr)

    def _on_param_set(self, msg: Any, addr: tuple, now: float) -> None:
        name = self._pid(msg.param_id)
        if name not in self.params:
            return  # unknown: no PARAM_VALUE (the GCS times out, as with ArduPilot)
        v = float(msg.param_value)
        if math.isfinite(v):
            ok = self.params[name][2](v)
            if not ok:
                self.statustext(f"{name}: value {v:g} refused", M.MAV_SEVERITY_WARNING)
        self._send_param(name, None)  # broadcast the value in force

    # -- mission protocol -------------------------------------------------------------------
    def _mission_ack(self, msg: Any, result: int, mission_type: int, addr: tuple) -> None:
        self.send(
            self.mav.mission_ack_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), result, mission_type
            ),
            addr,
        )

    def _on_mission_count(self, msg: Any, addr: tuple, now: float) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        if mt != M.MAV_MISSION_TYPE_MISSION:
            res = M.MAV_MISSION_ACCEPTED if msg.count == 0 else M.MAV_MISSION_UNSUPPORTED
            self._mission_ack(msg, res, mt, addr)
            return
        if msg.count == 0:
            self._set_mission([])
            self._mission_ack(msg, M.MAV_MISSION_ACCEPTED, mt, addr)
            return
        if msg.count > 700:
            self._mission_ack(msg, M.MAV_MISSION_NO_SPACE, mt, addr)
            return
        self.upload = _Upload(int(msg.count), mt, addr, msg.get_srcSystem(), msg.get_srcComponent())
        self._request_next(now)

    def _request_next(self, now: float) -> None:
        u = self.upload
        if u is None:
            return
        seq = len(u.items)
        enc = self.mav.mission_request_int_encode if u.use_int else self.mav.mission_request_encode
        self.send(enc(u.sysid, u.compid, seq, u.mission_type), u.peer)
        u.last = now

    def _item_dict(self, msg: Any, is_int: bool) -> dict:
        x, y = msg.x, msg.y
        if not is_int and msg.frame in GLOBAL_FRAMES:
            x, y = int(round(msg.x * 1e7)), int(round(msg.y * 1e7))
        return {
            "seq": int(msg.seq),
            "frame": int(msg.frame),
            "command": int(msg.command),
            "current": int(msg.current),
            "autocontinue": int(msg.autocontinue),
            "params": [float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)],
            "x": x,
            "y": y,
            "z": float(msg.z),
        }

    def _on_mission_item_int(self, msg: Any, addr: tuple, now: float, is_int: bool = True) -> None:
        u = self.upload
        if u is None and int(msg.current) == 2:
            self._guided_item(msg, addr, is_int)  # "guided mode" waypoint (MAVProxy 'guided')
            return
        if u is None or int(getattr(msg, "mission_type", 0)) != u.mission_type:
            return
        if not is_int:
            u.use_int = False
        if msg.seq != len(u.items):
            self._request_next(now)  # out of order: ask again for the one we need
            return
        u.items.append(self._item_dict(msg, is_int))
        u.retries = 0
        if len(u.items) < u.count:
            self._request_next(now)
            return
        items, self.upload = u.items, None
        ok = self._set_mission(items)
        self._mission_ack(
            msg, M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_INVALID, u.mission_type, addr
        )

    def _guided_item(self, msg: Any, addr: tuple, is_int: bool) -> None:
        """A mission item with ``current = 2`` outside an upload: a guided target (ArduPilot)."""
        it = self._item_dict(msg, is_int)
        ok = self.ap.mode == "GUIDED" and not self.external and it["frame"] in GLOBAL_FRAMES
        if ok:
            x, y, _ = self.geo.to_enu(it["x"] / 1e7, it["y"] / 1e7)
            ok = math.isfinite(x) and math.isfinite(y)
            if ok:
                self.ap.set_guided_target(x, y)
        self._mission_ack(msg, M.MAV_MISSION_ACCEPTED if ok else M.MAV_MISSION_ERROR, 0, addr)

    def _on_mission_item(self, msg: Any, addr: tuple, now: float) -> None:
        self._on_mission_item_int(msg, addr, now, is_int=False)

    def _on_mission_request_list(self, msg: Any, addr: tuple, now: float) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        n = len(self.mission_items) if mt == M.MAV_MISSION_TYPE_MISSION else 0
        self.send(
            self.mav.mission_count_encode(msg.get_srcSystem(), msg.get_srcComponent(), n, mt), addr
        )

    def _on_mission_request_int(self, msg: Any, addr: tuple, now: float, is_int=True) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        if mt != M.MAV_MISSION_TYPE_MISSION or not (0 <= msg.seq < len(self.mission_items)):
            self._mission_ack(msg, M.MAV_MISSION_INVALID_SEQUENCE, mt, addr)
            return
        it = self.mission_items[msg.seq]
        cur = int(it["seq"] == self.ap.mission_current)
        args = (msg.get_srcSystem(), msg.get_srcComponent(), it["seq"], it["frame"], it["command"])
        x, y = it["x"], it["y"]
        if is_int:
            m = self.mav.mission_item_int_encode(
                *args, cur, it["autocontinue"], *it["params"], int(x), int(y), it["z"], mt
            )
        else:
            if it["frame"] in GLOBAL_FRAMES:
                x, y = x / 1e7, y / 1e7
            m = self.mav.mission_item_encode(
                *args, cur, it["autocontinue"], *it["params"], float(x), float(y), it["z"], mt
            )
        self.send(m, addr)

    def _on_mission_request(self, msg: Any, addr: tuple, now: float) -> None:
        self._on_mission_request_int(msg, addr, now, is_int=False)

    def _on_mission_clear_all(self, msg: Any, addr: tuple, now: float) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        if mt in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_ALL):
            self._set_mission([])
        self._mission_ack(msg, M.MAV_MISSION_ACCEPTED, mt, addr)

    def _on_mission_set_current(self, msg: Any, addr: tuple, now: float) -> None:
        if self.ap.set_mission_current(int(msg.seq)):
            self._send_mission_current()

    def _on_mission_ack(self, msg: Any, addr: tuple, now: float) -> None:
        pass  # end of a download: nothing to do

    def _set_mission(self, items: list[dict]) -> bool:
        """Store a mission and turn its navigation items into world points.

        As on ArduPilot, item 0 is the home position and is not navigated to.
        """
        navs: list[MissionNav] = []
        speed: float | None = None
        for it in items[1:]:
            c, f = it["command"], it["frame"]
            if c == M.MAV_CMD_DO_CHANGE_SPEED and it["params"][1] > 0:
                speed = it["params"][1]
            elif c in NAV_POINT_CMDS:
                if f in GLOBAL_FRAMES:
                    x, y, _ = self.geo.to_enu(it["x"] / 1e7, it["y"] / 1e7)
                elif f == M.MAV_FRAME_LOCAL_NED:
                    x, y = float(it["y"]), float(it["x"])
                elif f == M.MAV_FRAME_LOCAL_ENU:
                    x, y = float(it["x"]), float(it["y"])
                else:
                    return False
                if not (math.isfinite(x) and math.isfinite(y)):
                    return False
                navs.append(MissionNav(it["seq"], x, y, speed))
            elif c == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                home = self.ap.home if self.ap.home is not None else np.zeros(2)
                navs.append(MissionNav(it["seq"], float(home[0]), float(home[1]), speed))
        self.mission_items = list(items)
        self.ap.set_mission(navs)
        self._send_mission_current()
        return True

    def _send_mission_current(self) -> None:
        n = len(self.mission_items)
        if n == 0:
            st = M.MISSION_STATE_NO_MISSION
        elif self.ap.mission_complete:
            st = M.MISSION_STATE_COMPLETE
        elif self.ap.mode == "AUTO":
            st = M.MISSION_STATE_ACTIVE
        else:
            st = M.MISSION_STATE_NOT_STARTED
        self.send(self.mav.mission_current_encode(self.ap.mission_current, n, st))

    # -- guided and manual ------------------------------------------------------------------
    def _on_set_position_target_global_int(self, msg: Any, addr: tuple, now: float) -> None:
        if self.ap.mode != "GUIDED" or msg.type_mask & 0b111 == 0b111:
            return  # ArduPilot accepts position targets in GUIDED only
        x, y, _ = self.geo.to_enu(msg.lat_int / 1e7, msg.lon_int / 1e7)
        self.ap.set_guided_target(x, y)

    def _on_set_position_target_local_ned(self, msg: Any, addr: tuple, now: float) -> None:
        if self.ap.mode != "GUIDED" or msg.type_mask & 0b111 == 0b111 or self.state is None:
            return
        f = msg.coordinate_frame
        pos = self.state.position
        if f == M.MAV_FRAME_LOCAL_NED:
            x, y = msg.y, msg.x
        elif f == M.MAV_FRAME_LOCAL_OFFSET_NED:
            x, y = pos[0] + msg.y, pos[1] + msg.x
        elif f in (M.MAV_FRAME_BODY_OFFSET_NED, M.MAV_FRAME_BODY_FRD):
            yaw = float(self.state.rpy[2])  # body FRD offset: forward msg.x, right msg.y
            fx, ly = msg.x, -msg.y
            x = pos[0] + fx * math.cos(yaw) - ly * math.sin(yaw)
            y = pos[1] + fx * math.sin(yaw) + ly * math.cos(yaw)
        else:
            return
        self.ap.set_guided_target(float(x), float(y))

    def _on_rc_channels_override(self, msg: Any, addr: tuple, now: float) -> None:
        # Rover RCMAP defaults: channel 1 steering (high = right), channel 3 throttle with trim
        # 1500 (below: reverse).  0 and 65535 mean "no change" (MAVLink spec).
        thr, st = self.ap.manual
        c1, c3 = msg.chan1_raw, msg.chan3_raw
        if c1 not in (0, 65535):
            st = -(min(max(c1, 1100), 1900) - 1500) / 400.0
        if c3 not in (0, 65535):
            thr = (min(max(c3, 1000), 2000) - 1500) / 500.0
        self.ap.set_manual(thr, st)
        self.rc_time = now

    def _on_manual_control(self, msg: Any, addr: tuple, now: float) -> None:
        # ArduPilot Rover: y = steering (-1000..1000, + right), z = throttle (0..1000, 500 stop).
        self.ap.set_manual(
            (min(max(msg.z, 0), 1000) - 500) / 500.0, -max(-1000, min(1000, msg.y)) / 1000.0
        )
        self.rc_time = now

    # -- periodic ---------------------------------------------------------------------------
    def tick(self, now: float) -> None:
        with self.lock:
            if now >= self.next_heartbeat:
                self.next_heartbeat = now + 1.0
                self._send_heartbeat()
            for mid, rate in self.intervals.items():
                if rate <= 0 or self.state is None:
                    continue
                if now >= self.next_due.get(mid, 0.0):
                    self.next_due[mid] = now + 1.0 / rate
                    self.send_once(mid, None)
            u = self.upload
            if u is not None and now - u.last > 1.0:
                u.retries += 1
                if u.retries > 5:
                    self.upload = None
                else:
                    self._request_next(now)
            if (
                self.ap.mode == "MANUAL"
                and self.rc_time
                and now - self.rc_time > RC_OVERRIDE_TIMEOUT
            ):
                self.ap.set_manual(0.0, 0.0)  # stale override: stop
            self._check_failsafe(now)

    def _check_failsafe(self, now: float) -> None:
        if not self.fs_enable or self.last_gcs_heartbeat is None or self.failsafe:
            return
        if now - self.last_gcs_heartbeat > self.fs_timeout:
            self.failsafe = True
            if self.ap.armed and self.ap.mode != "HOLD" and not self.external:
                self.ap.set_mode("HOLD")
            self.statustext("GCS failsafe: HOLD", M.MAV_SEVERITY_CRITICAL)
            log.warning("%s: ground-station heartbeat lost, HOLD", self.cfg.boat_id)

    def _base_mode(self) -> int:
        b = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.ap.armed:
            b |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if self.ap.mode == "MANUAL":
            b |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if self.ap.mode in ("GUIDED", "AUTO", "RTL"):
            b |= M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.ap.mode == "AUTO":
            b |= M.MAV_MODE_FLAG_AUTO_ENABLED
        return b

    def _send_heartbeat(self) -> None:
        if self.state is None:
            status = M.MAV_STATE_BOOT
        elif self.failsafe:
            status = M.MAV_STATE_CRITICAL
        else:
            status = M.MAV_STATE_ACTIVE if self.ap.armed else M.MAV_STATE_STANDBY
        mode = ROVER_MODES["INITIALISING"] if self.state is None else ROVER_MODES[self.ap.mode]
        self.send(
            self.mav.heartbeat_encode(
                M.MAV_TYPE_SURFACE_BOAT,
                M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                self._base_mode(),
                mode,
                status,
            )
        )

    def _home_geo(self) -> tuple[float, float, float, np.ndarray]:
        home = self.ap.home if self.ap.home is not None else np.zeros(2)
        lat, lon, alt = self.geo.to_geodetic(float(home[0]), float(home[1]), 0.0)
        return lat, lon, alt, home

    def _send_home(self, addr) -> None:
        lat, lon, alt, home = self._home_geo()
        self.send(
            self.mav.home_position_encode(
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                float(home[1]),
                float(home[0]),
                0.0,
                [1.0, 0.0, 0.0, 0.0],
                0.0,
                0.0,
                0.0,
            ),
            addr,
        )

    ON_REQUEST = (
        M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
        M.MAVLINK_MSG_ID_HEARTBEAT,
        M.MAVLINK_MSG_ID_HOME_POSITION,
        M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
        M.MAVLINK_MSG_ID_PARAM_VALUE,
    )

    def can_send(self, mid: int) -> bool:
        return mid in self.ON_REQUEST or mid in DEFAULT_RATES

    def send_once(self, mid: int, addr) -> bool:
        """Send message ``mid`` now; False when this vehicle cannot produce it."""
        R = M
        if mid == R.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self.send(
                self.mav.autopilot_version_encode(
                    CAPABILITIES,
                    (4 << 24) | (5 << 16) | (0 << 8) | 255,  # reports as Rover 4.5.0 official
                    0,
                    0,
                    0,
                    [0] * 8,
                    [0] * 8,
                    [0] * 8,
                    0,
                    0,
                    self.cfg.sysid,
                ),
                addr,
            )
            return True
        if mid == R.MAVLINK_MSG_ID_HEARTBEAT:
            self._send_heartbeat()
            return True
        if mid == R.MAVLINK_MSG_ID_HOME_POSITION:
            self._send_home(addr)
            return True
        if mid == R.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            self.send(
                self.mav.gps_global_origin_encode(
                    int(round(self.geo.lat0 * 1e7)),
                    int(round(self.geo.lon0 * 1e7)),
                    int(round(self.geo.alt0 * 1000)),
                ),
                addr,
            )
            return True
        if mid == R.MAVLINK_MSG_ID_MISSION_CURRENT:
            self._send_mission_current()
            return True
        for name in self.param_names if mid == R.MAVLINK_MSG_ID_PARAM_VALUE else ():
            self._send_param(name, addr)
        if mid == R.MAVLINK_MSG_ID_PARAM_VALUE:
            return True
        s = self.state
        if s is None:
            return mid in DEFAULT_RATES
        tb = int(max(0.0, s.t) * 1000) & 0xFFFFFFFF
        tu = int(max(0.0, s.t) * 1e6)
        lat, lon, alt = self.geo.to_geodetic(*[float(v) for v in s.position])
        vn, ve, vd = vec_enu_to_ned(s.velocity_world)
        roll, pitch, yaw = rpy_enu_to_ned(s.rpy)
        p, q, r = rates_flu_to_frd(*s.nu[3:6])
        hdg = math.degrees(yaw) % 360.0
        sog = float(math.hypot(vn, ve))
        cog = math.degrees(math.atan2(ve, vn)) % 360.0 if sog > 0.05 else hdg
        if mid == R.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            m = self.mav.global_position_int_encode(
                tb,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                int(round(float(s.position[2]) * 1000)),
                int(round(vn * 100)),
                int(round(ve * 100)),
                int(round(vd * 100)),
                int(round(hdg * 100)) % 36000,
            )
        elif mid == R.MAVLINK_MSG_ID_GPS_RAW_INT and self._gnss_fresh():
            g = self.gnss or {}
            gn, ge, _ = (float(v) for v in g.get("vel_ned", (0.0, 0.0, 0.0)))
            gs = math.hypot(gn, ge)
            m = self.mav.gps_raw_int_encode(
                int(max(0.0, float(g.get("t", s.t))) * 1e6),
                int(g.get("fix", R.GPS_FIX_TYPE_3D_FIX)),
                int(round(float(g["lat_deg"]) * 1e7)),
                int(round(float(g["lon_deg"]) * 1e7)),
                int(round(float(g.get("alt_m", 0.0)) * 1000)),
                80,
                120,
                int(round(gs * 100)),
                int(round((math.degrees(math.atan2(ge, gn)) % 360.0) * 100)) % 36000,
                12,
            )
        elif mid == R.MAVLINK_MSG_ID_GPS_RAW_INT:
            m = self.mav.gps_raw_int_encode(
                tu,
                R.GPS_FIX_TYPE_3D_FIX,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                80,
                120,
                int(round(sog * 100)),
                int(round(cog * 100)) % 36000,
                12,
            )
        elif mid == R.MAVLINK_MSG_ID_ATTITUDE:
            m = self.mav.attitude_encode(tb, roll, pitch, yaw, p, q, r)
        elif mid == R.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            m = self.mav.attitude_quaternion_encode(tb, *quat_ned_frd(s.rpy), p, q, r)
        elif mid == R.MAVLINK_MSG_ID_VFR_HUD:
            thr = int(round(100 * abs(self._last_throttle)))
            m = self.mav.vfr_hud_encode(sog, sog, int(round(hdg)) % 360, thr, alt, -vd)
        elif mid == R.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            x, y, z = vec_enu_to_ned(s.position)
            m = self.mav.local_position_ned_encode(tb, x, y, z, vn, ve, vd)
        elif mid == R.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = (
                R.MAV_SYS_STATUS_SENSOR_3D_GYRO
                | R.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                | R.MAV_SYS_STATUS_SENSOR_3D_MAG
                | R.MAV_SYS_STATUS_SENSOR_GPS
                | R.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
            )
            m = self.mav.sys_status_encode(
                sensors, sensors, sensors, 0, 12600, -1, 100, 0, 0, 0, 0, 0, 0
            )
        elif mid == R.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
            m = self.mav.servo_output_raw_encode(tu & 0xFFFFFFFF, 0, *self.servo_pwm())
        else:
            return False
        self.send(m, addr)
        return True

    def _gnss_fresh(self) -> bool:
        return self.gnss is not None and time.monotonic() - self.gnss_wall < 2.0

    def on_sensor(self, name: str, reading: dict) -> None:
        """A sensor reading of this boat: a GNSS fix feeds GPS_RAW_INT (with its noise)."""
        if "lat_deg" in reading and "lon_deg" in reading:
            with self.lock:
                self.gnss, self.gnss_wall = reading, time.monotonic()

    def on_event(self, ev: dict) -> None:
        """A physics event of this boat: collisions are reported to the ground station."""
        if ev.get("type") == "collision":
            other = ev.get("with") or ev.get("other") or ev.get("obstacle") or "an obstacle"
            self.statustext(f"Collision with {other}", M.MAV_SEVERITY_WARNING)

    def servo_pwm(self) -> list[int]:
        """16 servo outputs: the boat's actuators in the physics' order, as PWM (us).

        Thrusters already are PWM; joint angles (rad) are shown as 1500 + 500 * angle / (pi/2).
        """
        out = [0] * 16
        acts = list(self.state.actuators.items()) if self.state else []
        for i, (_, v) in enumerate(acts[:16]):
            pwm = v if 500.0 <= abs(v) <= 2500.0 else 1500.0 + 500.0 * v / (math.pi / 2)
            out[i] = int(min(65534, max(0, round(pwm))))
        return out

    _last_throttle = 0.0

    # -- the physics side -------------------------------------------------------------------
    def on_state(self, state: BoatState) -> dict | None:
        """Run the autopilot on a new state; the command to publish, or None."""
        with self.lock:
            first = self.state is None
            self.state = state
            if first:
                self.ap.home = np.asarray(state.position[:2], dtype=float).copy()
                self._send_home(None)
            if self.external:
                return None
            thr, st = self.ap.update(state, state.t)
            self._last_throttle = thr
            for ev in self.ap.events():
                if ev["type"] == "mission_reached":
                    pos = state.position
                    self.reached_log.append((int(ev["seq"]), state.t, float(pos[0]), float(pos[1])))
                    self.send(self.mav.mission_item_reached_encode(int(ev["seq"])))
                    self._send_mission_current()
                elif ev["type"] == "mode":
                    self._send_heartbeat()
                    self._send_mission_current()
            armed = self.ap.armed
            if not armed and not self._was_armed:
                return None
            self._was_armed = armed
            return {
                "v": 1,
                "throttle": float(thr),
                "steering": float(st),
                "source": "mavlink",
                "mode": self.ap.mode if armed else "DISARMED",
            }

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass
