"""External autopilots drive the actuators: PX4's simulator MAVLink API and ArduPilot's JSON SITL.

Both run in lockstep: the physics is paused, and advanced one field step (``sim/step``) per
autopilot output frame, so the simulation waits for the autopilot.

- PX4 (docs.px4.io v1.16, "Simulation" / "Simulator MAVLink API"): the simulator is a TCP server
  on port 4560 (+ instance); PX4 connects.  Per step the simulator sends ``HIL_SENSOR`` (and
  ``HIL_GPS`` at ``gps_rate_hz``, ``HIL_STATE_QUATERNION`` as ground truth) and waits for
  ``HIL_ACTUATOR_CONTROLS`` (controls in [-1, 1]; motors of a PX4 rover in [0, 1] or [-1, 1]).
- ArduPilot (ardupilot ``libraries/SITL/examples/JSON/readme.md``, commit 045bdf55): SITL
  (``--model JSON:127.0.0.1``) sends binary servo frames ``<HHI16H`` (magic 18458) or
  ``<HHI32H`` (magic 29569) to UDP port 9002 (+10 per instance); the physics replies to the
  sender with one JSON line (``timestamp``, ``imu.gyro``, ``imu.accel_body``, ``position``,
  ``velocity`` NED, ``attitude``), preceded and terminated by ``"\\n"``.

Outputs are mapped per boat to actuators by an ``OutputMap``: each channel goes to ``throttle`` /
``steering`` (the physics' mixer), to a thruster as PWM (us, which the physics turns into thrust
through the boat's measured curve), or to a joint as an angle (rad).
"""

from __future__ import annotations

import json
import logging
import math
import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, Self

import numpy as np
from scipy.spatial.transform import Rotation

from gateways.mavlink import mavlink
from gateways.mavlink.geo import GeoFrame, quat_ned_frd, rpy_enu_to_ned, vec_enu_to_ned
from wakefield.errors import ServiceError
from wakefield.state import BoatState

log = logging.getLogger("wakefield.mavlink.hil")
M = mavlink

AP_MAGIC_16, AP_MAGIC_32 = 18458, 29569
AP_FMT_16, AP_FMT_32 = struct.Struct("<HHI16H"), struct.Struct("<HHI32H")
# Earth magnetic field, NED, gauss (a mid-latitude value; PX4 only needs a consistent vector).
MAG_NED = np.array([0.21, 0.0, 0.42])
G = 9.81


def _bind(sock: socket.socket, host: str, port: int, what: str) -> None:
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ServiceError(f"{what}: cannot bind {host}:{port} ({exc.strerror or exc})") from exc


# -- output mapping ------------------------------------------------------------------------------
@dataclass
class Output:
    """One autopilot output channel (0-based) and where it goes.

    ``kind``: ``norm`` -> ``to`` is ``throttle`` or ``steering`` in [-1, 1];
    ``pwm`` -> thruster ``to`` gets PWM (us); ``angle`` -> joint ``to`` gets ``value * scale`` rad.
    ``reverse`` flips the sign (e.g. Rover's SERVO1: high PWM = turn right = steering < 0).
    """

    channel: int
    to: str
    kind: Literal["norm", "pwm", "angle"] = "norm"
    scale: float = 1.0
    reverse: bool = False


@dataclass
class OutputMap:
    outputs: list[Output] = field(default_factory=list)

    @classmethod
    def from_spec(cls, spec: list[dict] | None, default: OutputMap) -> OutputMap:
        if not spec:
            return default
        return cls([Output(**o) for o in spec])

    def command(self, values: list[float], unit: Literal["norm", "pwm"]) -> dict:
        """Build a physics command from output values (``norm`` in [-1, 1] or PWM us)."""
        mix: dict[str, float] = {}
        acts: dict[str, float] = {}
        for o in self.outputs:
            if o.channel >= len(values):
                continue
            v = float(values[o.channel])
            if not math.isfinite(v) or (unit == "pwm" and v == 0):
                continue  # channel not driven
            x = (v - 1500.0) / 500.0 if unit == "pwm" else v  # normalised [-1, 1]
            x = max(-1.0, min(1.0, -x if o.reverse else x))
            if o.kind == "norm":
                mix[o.to] = x * o.scale
            elif o.kind == "pwm":
                acts[o.to] = 1500.0 + 500.0 * x * o.scale
            else:
                acts[o.to] = x * o.scale
        cmd: dict[str, Any] = {"v": 1, "source": "mavlink-hil"}
        if mix:
            cmd["throttle"] = max(-1.0, min(1.0, mix.get("throttle", 0.0)))
            cmd["steering"] = max(-1.0, min(1.0, mix.get("steering", 0.0)))
        if acts:
            cmd["actuators"] = acts
        return cmd


# PX4 rover/boat defaults: output 0 throttle, output 1 steering (our sign: + = port).
PX4_DEFAULT = OutputMap([Output(0, "throttle"), Output(1, "steering")])
# ArduPilot Rover defaults: SERVO1 steering (high = right), SERVO3 throttle.
ARDUPILOT_DEFAULT = OutputMap([Output(0, "steering", reverse=True), Output(2, "throttle")])


# -- what the bridges need from the physics ------------------------------------------------------
class Stepper(Protocol):
    def pause(self) -> None: ...
    def resume(self) -> None: ...
    def step(self, n: int = 1) -> float: ...


class StateBox:
    """Latest state of one boat; ``wait_newer`` blocks until a state after ``t`` arrives."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.state: BoatState | None = None

    def put(self, s: BoatState) -> None:
        with self.cond:
            self.state = s
            self.cond.notify_all()

    def wait_newer(self, t: float | None, timeout: float, t_min: float | None = None):
        """The first state later than ``t`` (and at least ``t_min``), or the latest on timeout.

        After a ``sim/step`` the physics publishes the state after the step, at the time its
        reply gives; states published before the physics paused may still be on their way and
        arrive after it.  So the bridges wait for a state newer than the one they sent *and* at
        least at the step's time (``t_min``): a late state from before the pause is never taken
        for the step's result.
        """
        end = time.monotonic() + timeout
        with self.cond:
            while True:
                s = self.state
                if s is not None and (t is None or s.t > t + 1e-9):
                    if t_min is None or s.t >= t_min - 1e-6:
                        return s
                left = end - time.monotonic()
                if left <= 0:
                    return s
                self.cond.wait(left)


class ImuSynth:
    """Specific force and rates in body FRD from successive states (finite differences).

    f = R_bw^T (a_w - g_w) with g_w = (0, 0, -g) in ENU (Fossen 2021 Eq. 14.2, accelerometer
    model without bias/noise); at rest the accelerometer reads (0, 0, -g) in FRD.
    """

    def __init__(self) -> None:
        self.prev: BoatState | None = None

    def __call__(self, s: BoatState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a_w = np.zeros(3)
        if self.prev is not None and s.t > self.prev.t:
            a_w = (np.asarray(s.velocity_world) - np.asarray(self.prev.velocity_world)) / (
                s.t - self.prev.t
            )
        self.prev = s
        R = Rotation.from_quat(np.asarray(s.quaternion, dtype=float))  # body FLU -> world ENU
        f_flu = R.inv().apply(a_w + np.array([0.0, 0.0, G]))
        frd = np.array([1.0, -1.0, -1.0])
        gyro = np.asarray(s.nu[3:6], dtype=float) * frd
        q = quat_ned_frd(s.rpy)
        mag = Rotation.from_quat([q[1], q[2], q[3], q[0]]).inv().apply(MAG_NED)
        return f_flu * frd, gyro, mag


# -- PX4 -----------------------------------------------------------------------------------------
class _Bridge:
    """What both simulator bridges share: one boat, its state box, the command publisher, the
    lockstep stepper and one worker thread (``_run``) started by ``start`` and joined by
    ``stop``."""

    kind = ""

    def __init__(
        self,
        boat_id: str,
        box: StateBox,
        publish: Callable[[str, dict], None],
        stepper: Stepper,
        mapping: OutputMap,
        steps_per_frame: int,
    ) -> None:
        self.boat_id, self.box, self.publish, self.stepper = boat_id, box, publish, stepper
        self.mapping = mapping
        self.steps_per_frame = steps_per_frame
        self.frames = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name=f"{self.kind}-{boat_id}", daemon=True
        )

    def start(self) -> Self:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=3)
        self._close()

    def _run(self) -> None:  # pragma: no cover - every bridge has its own
        raise NotImplementedError

    def _close(self) -> None:  # pragma: no cover
        pass


class Px4Bridge(_Bridge):
    """Serve PX4's simulator interface for one boat on TCP ``port`` (lockstep)."""

    kind = "px4"

    def __init__(
        self,
        boat_id: str,
        box: StateBox,
        publish: Callable[[str, dict], None],
        stepper: Stepper,
        geo: GeoFrame,
        *,
        bind: str = "127.0.0.1",
        port: int = 4560,
        mapping: OutputMap = PX4_DEFAULT,
        gps_rate_hz: float = 10.0,
        steps_per_frame: int = 1,
        reply_timeout: float = 1.0,
    ) -> None:
        super().__init__(boat_id, box, publish, stepper, mapping, steps_per_frame)
        self.geo = geo
        self.gps_period = 1.0 / gps_rate_hz
        self.reply_timeout = reply_timeout
        self.srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        _bind(self.srv, bind, port, f"boat {boat_id}: PX4 TCP")
        self.srv.listen(1)
        self.srv.settimeout(0.2)
        self.port = self.srv.getsockname()[1]
        self.mav = M.MAVLink(None, srcSystem=1, srcComponent=M.MAV_COMP_ID_ALL)
        self.mav.robust_parsing = True
        self.connected = threading.Event()

    def _close(self) -> None:
        self.srv.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                conn, addr = self.srv.accept()
            except (TimeoutError, OSError):
                continue
            log.info("PX4 connected for %s from %s", self.boat_id, addr)
            self.connected.set()
            try:
                self._session(conn)
            except (OSError, ConnectionError) as exc:
                log.info("PX4 link of %s closed: %s", self.boat_id, exc)
            finally:
                conn.close()
                self.connected.clear()
                try:
                    self.stepper.resume()
                except Exception:
                    pass

    def _sensor_msgs(self, s: BoatState, imu: ImuSynth, send_gps: bool) -> bytes:
        tu = int(round(s.t * 1e6))
        acc, gyro, mag = imu(s)
        lat, lon, alt = self.geo.to_geodetic(*[float(v) for v in s.position])
        vn, ve, vd = vec_enu_to_ned(s.velocity_world)
        p_hpa = 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588  # ISA barometric formula
        out = self.mav.hil_sensor_encode(
            tu, *acc, *gyro, *mag, p_hpa, 0.0, alt, 15.0, 0x1FFF, 0
        ).pack(self.mav)
        if send_gps:
            sog = math.hypot(vn, ve)
            cog = math.degrees(math.atan2(ve, vn)) % 360 if sog > 0.05 else 0.0
            out += self.mav.hil_gps_encode(
                tu,
                3,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(alt * 1000)),
                100,
                100,
                int(round(sog * 100)),
                int(round(vn * 100)),
                int(round(ve * 100)),
                int(round(vd * 100)),
                int(round(cog * 100)) % 36000,
                10,
            ).pack(self.mav)
        q = quat_ned_frd(s.rpy)
        out += self.mav.hil_state_quaternion_encode(
            tu,
            q,
            *gyro,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            int(round(vn * 100)),
            int(round(ve * 100)),
            int(round(vd * 100)),
            0,
            0,
            *[int(round(a / G * 1000)) for a in acc],
        ).pack(self.mav)
        return out

    def _read_controls(self, conn: socket.socket, deadline: float) -> list[float] | None:
        while time.monotonic() < deadline and not self._stop.is_set():
            conn.settimeout(max(0.01, min(0.2, deadline - time.monotonic())))
            try:
                data = conn.recv(65536)
            except TimeoutError:
                continue
            if not data:
                raise ConnectionError("PX4 closed the connection")
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception:
                msgs = []
            found = None
            for m in msgs:
                if m.get_type() == "HIL_ACTUATOR_CONTROLS":
                    found = [float(c) for c in m.controls]
            if found is not None:
                return found
        return None

    def _session(self, conn: socket.socket) -> None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.stepper.pause()
        s = self.box.wait_newer(None, 5.0)
        if s is None:
            raise ConnectionError("no boat state from the physics")
        imu = ImuSynth()
        last_gps = -1e9
        while not self._stop.is_set():
            send_gps = s.t - last_gps >= self.gps_period - 1e-9
            if send_gps:
                last_gps = s.t
            conn.sendall(self._sensor_msgs(s, imu, send_gps))
            if self.frames == 0 or self.frames % 50 == 0:
                conn.sendall(
                    self.mav.heartbeat_encode(M.MAV_TYPE_GENERIC, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                    .pack(self.mav)
                )  # fmt: skip
            controls = None
            while controls is None and not self._stop.is_set():
                controls = self._read_controls(conn, time.monotonic() + self.reply_timeout)
                if controls is None:  # autopilot still booting: the simulation waits
                    imu.prev = None
                    conn.sendall(self._sensor_msgs(s, imu, True))
            if controls is None:
                return
            self.publish(self.boat_id, self.mapping.command(controls, "norm"))
            t_step = self.stepper.step(self.steps_per_frame)
            s = self.box.wait_newer(s.t, 2.0, t_min=t_step) or s  # see StateBox.wait_newer
            self.frames += 1


# -- ArduPilot JSON ------------------------------------------------------------------------------
class ArduPilotJsonBridge(_Bridge):
    """ArduPilot SITL's JSON physics interface for one boat on UDP ``port`` (lockstep)."""

    kind = "ardupilot"

    def __init__(
        self,
        boat_id: str,
        box: StateBox,
        publish: Callable[[str, dict], None],
        stepper: Stepper,
        *,
        bind: str = "127.0.0.1",
        port: int = 9002,
        mapping: OutputMap = ARDUPILOT_DEFAULT,
        steps_per_frame: int = 1,
    ) -> None:
        super().__init__(boat_id, box, publish, stepper, mapping, steps_per_frame)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        _bind(self.sock, bind, port, f"boat {boat_id}: ArduPilot JSON UDP")
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.last_frame: int | None = None
        self.last_reply: bytes | None = None
        self.bad = 0
        self.paused = False
        self.imu = ImuSynth()

    def _close(self) -> None:
        self.sock.close()
        if self.paused:
            try:
                self.stepper.resume()
            except Exception:
                pass

    @staticmethod
    def parse(data: bytes) -> tuple[int, int, list[int]] | None:
        """(frame_rate, frame_count, pwm) of a servo frame, or None if it is not one."""
        if len(data) >= 2:
            magic = struct.unpack_from("<H", data)[0]
            for m, fmt in ((AP_MAGIC_16, AP_FMT_16), (AP_MAGIC_32, AP_FMT_32)):
                if magic == m and len(data) == fmt.size:
                    v = fmt.unpack(data)
                    return int(v[1]), int(v[2]), list(v[3:])
        return None

    def reply(self, s: BoatState) -> bytes:
        acc, gyro, _ = self.imu(s)
        msg = {
            "timestamp": float(s.t),
            "imu": {"gyro": [float(x) for x in gyro], "accel_body": [float(x) for x in acc]},
            "position": list(vec_enu_to_ned(s.position)),
            "velocity": list(vec_enu_to_ned(s.velocity_world)),
            "attitude": list(rpy_enu_to_ned(s.rpy)),
        }
        return ("\n" + json.dumps(msg) + "\n").encode()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(4096)
            except (TimeoutError, OSError):
                continue
            frame = self.parse(data)
            if frame is None:
                self.bad += 1
                continue
            _, count, pwm = frame
            try:
                if count == self.last_frame and self.last_reply is not None:
                    self.sock.sendto(self.last_reply, addr)  # duplicate: same answer
                    continue
                if self.last_frame is not None and count < self.last_frame:
                    log.info("ArduPilot SITL restarted (frame %d)", count)
                    self.imu = ImuSynth()
                if not self.paused:
                    self.stepper.pause()
                    self.paused = True
                prev = self.box.wait_newer(None, 5.0)
                if prev is None:
                    continue
                self.publish(self.boat_id, self.mapping.command(pwm, "pwm"))
                t_step = self.stepper.step(self.steps_per_frame)
                s = self.box.wait_newer(prev.t, 2.0, t_min=t_step) or prev  # see wait_newer
                self.last_frame, self.last_reply = count, self.reply(s)
                self.sock.sendto(self.last_reply, addr)
                self.frames += 1
            except Exception as exc:  # never let one bad frame stop the bridge
                self.bad += 1
                log.warning("ArduPilot frame for %s failed: %s", self.boat_id, exc)
