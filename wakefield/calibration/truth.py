"""An independent generator of measured trials, for testing the calibration: the full 6-DOF
engine (``wakefield.sim.Simulation``: buoyancy, waves, current, wind) drives a boat whose file
carries the hidden effect, its own sensor models (GNSS at 5 Hz, IMU with magnetometer at 25 Hz,
each with its own noise) measure it, and a logging pipeline turns the readings into a MAVLink
``.tlog`` the way an autopilot's telemetry does: at 10 Hz, holding the last GNSS fix (a 5 Hz
receiver logged at 10 Hz), heading from the magnetometer (not tilt-compensated), the yaw rate
low-pass filtered, optionally a compass deflected by the motors' currents.

Nothing here uses the calibrator's replay, effects or log readers: the only shared code is the
simulator itself (and pymavlink to write the log).
"""

from __future__ import annotations

import math
import struct
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ORIGIN = (63.4, 10.32)


@dataclass
class Pipeline:
    """How the readings become a log (each a real logging pipeline's habit)."""

    log_hz: float = 10.0  # telemetry rate: GNSS held between fixes, gyro filtered over ticks
    gyro_filter_s: float = 0.05  # first-order low-pass of the logged yaw rate
    compass_thrust_rad: float = 0.0  # heading deflection at full thrust (motor currents)
    thrust_full: dict[str, float] = field(default_factory=dict)  # per thruster, N (for it)


@dataclass
class Truth:
    """The true states at the log ticks (for checking) and the log written."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    commands: dict[str, np.ndarray]
    path: Path | None = None


def commands(boat_cfg: Any, duration: float, seed: int, log_hz: float = 10.0) -> np.ndarray:
    """(throttle, steering) per log tick: pieces of 2-4 s: cruise at several throttles, turns
    both ways, throttle steps from rest and to rest (what a system-identification run does)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration * log_hz)) + 1
    out = np.zeros((n, 2))
    i, piece = 0, 0
    while i < n:
        k = int(rng.uniform(2.0, 4.0) * log_hz)
        mode = piece % 4
        if mode == 0:
            thr, st = rng.uniform(0.5, 1.0), rng.uniform(-0.05, 0.05)
        elif mode == 1:
            thr, st = rng.uniform(0.3, 0.6), rng.choice([-1, 1]) * rng.uniform(0.2, 0.4)
        elif mode == 2:
            thr, st = rng.uniform(0.0, 0.15), 0.0
        else:
            thr, st = rng.uniform(0.6, 0.9), rng.choice([-1, 1]) * rng.uniform(0.05, 0.15)
        out[i : i + k] = (thr, st)
        i += k
        piece += 1
    return out


def nudges(duration: float, seed: int, log_hz: float = 10.0) -> np.ndarray:
    """(throttle, steering) per log tick of a boat handled at low speed, as a pilot moves it off
    a dock: rests of 0.8-2 s, short opposed nudges from rest (0.1-0.3 s, steering 0.5-1 either
    way), runs from rest at 40-90 % throttle stepped to another throttle while running, small
    throttles near the dead band, and turns at speed."""
    rng = np.random.default_rng(seed)
    n = int(round(duration * log_hz)) + 1
    out = np.zeros((n, 2))
    i, piece = 0, 0
    while i < n:
        mode = piece % 6
        if mode in (0, 2, 4):  # a rest, then a nudge from rest
            i += int(rng.uniform(0.8, 2.0) * log_hz)
            k = int(rng.integers(1, 4))
            sgn = rng.choice([-1, 1])
            out[i : i + k] = (rng.uniform(-0.1, 0.1), sgn * rng.uniform(0.5, 1.0))
            i += k
        elif mode == 1:  # a run from rest, stepped while running
            i += int(rng.uniform(0.8, 1.5) * log_hz)
            k1, k2 = (int(rng.uniform(1.5, 2.5) * log_hz) for _ in range(2))
            out[i : i + k1] = (rng.uniform(0.4, 0.9), 0.0)
            out[i + k1 : i + k1 + k2] = (rng.uniform(0.3, 1.0), rng.uniform(-0.1, 0.1))
            i += k1 + k2
        elif mode == 3:  # a small throttle near the dead band
            k = int(rng.uniform(1.0, 2.0) * log_hz)
            out[i : i + k] = (rng.uniform(0.05, 0.2), 0.0)
            i += k
        else:  # a turn at speed
            k = int(rng.uniform(2.0, 3.0) * log_hz)
            out[i : i + k] = (rng.uniform(0.5, 0.8), rng.choice([-1, 1]) * rng.uniform(0.2, 0.4))
            i += k
        piece += 1
    return out[:n]


def _esc(cmd: dict[str, float], boat_cfg: Any, on: dict[str, float], dt: float, S: float):
    """What the motors get over one physics step from an ESC that needs ``S`` seconds of a
    command on one side of neutral before a motor at rest (or reversing) spins up; ``on``
    carries, per thruster, (side, time driven on it) from step to step."""
    out = dict(cmd)
    for t in boat_cfg.thrusters:
        if t.name not in cmd:
            continue
        d = float(cmd[t.name]) - float(t.neutral_us)
        side = 0.0 if abs(d) <= float(t.deadband_us) else math.copysign(1.0, d)
        s0, run = on.get(t.name, (0.0, 0.0))
        run = run if (side != 0.0 and side == s0) else 0.0
        if side != 0.0 and run < S - 1e-9:
            out[t.name] = float(t.neutral_us)  # still aligning and spinning up: no thrust
        on[t.name] = (side, run + dt)
    return out


def generate(
    boat_cfg: Any,
    duration: float,
    out: str | Path,
    *,
    seed: int = 0,
    program: np.ndarray | None = None,
    esc_startup_s: float = 0.0,
    current: Sequence[float] | None = None,
    wind: tuple[float, float] | None = None,  # speed m/s, from (compass deg)
    waves: tuple[float, float] | None = (0.08, 2.0),  # hs m, tp s
    pipeline: Pipeline | None = None,
    gnss_std: float = 0.02,
    dt: float = 0.02,
    thrust_fade_per_min: float = 0.0,
    chunk_s: float = 5.0,
    battery: bool = False,
) -> Truth:
    """Simulate ``duration`` s and write the log ``out`` (.tlog).  ``thrust_fade_per_min``:
    the boat file's thrust tables are scaled by (1 - k t / 60) chunk by chunk (a new world per
    ``chunk_s``, the state carried over through the public API), a fading thrust the boat file
    cannot hold.  ``battery``: keep the boat file's battery (its voltage sag then fades the
    thrust with the charge used).  ``program``: (throttle, steering) per log tick instead of
    ``commands`` (e.g. ``nudges``).  ``esc_startup_s``: the ESCs need that long at a command
    before a motor at rest spins up (``_esc``, applied at every physics step; the log holds the
    commands the autopilot sent)."""
    from wakefield.config.scenario import load_scenario
    from wakefield.sim.simulation import Simulation

    pipe = pipeline or Pipeline()
    cmds = commands(boat_cfg, duration, seed, pipe.log_hz) if program is None else program
    sensors = {
        "gnss": {"rate_hz": 5.0, "horizontal_std": gnss_std, "vertical_std": 0.05,
                 "velocity_std": 0.02, "seed": seed},
        "imu": {"rate_hz": 25.0, "magnetometer": True, "gyro_noise_density": 1.7e-3,
                "mag_noise_std": 1.5e-7, "mag_field": [0.0, 2.0e-5, 0.0], "seed": seed},
    }  # fmt: skip
    base = boat_cfg.model_dump(mode="json", exclude_defaults=True)
    base["sensors"] = sensors
    if not battery:  # a battery's voltage sag is a fading thrust: hidden only when asked for
        base.pop("battery", None)
    tmp = Path(tempfile.mkdtemp(prefix="wakefield-truth-"))
    n_log = len(cmds)
    n_sub = int(round(1.0 / (pipe.log_hz * dt)))
    rec = {k: np.zeros(n_log) for k in ("x", "y", "yaw", "u", "v", "r")}
    acts: dict[str, np.ndarray] = {}
    gnss: list[dict] = []
    imu: list[dict] = []
    state = None
    esc_on: dict[str, tuple[float, float]] = {}
    chunk = max(1, int(round((chunk_s if thrust_fade_per_min else duration + 1) * pipe.log_hz)))
    for c0 in range(0, n_log, chunk):
        c1 = min(n_log, c0 + chunk)
        bf = dict(base)
        bf["sensors"] = {k: {**v, "seed": int(seed) + c0} for k, v in sensors.items()}
        if thrust_fade_per_min:
            g = 1.0 - thrust_fade_per_min * (c0 / pipe.log_hz) / 60.0
            bf["thrusters"] = [
                {**t, "table": [[pw, th * g] for pw, th in t["table"]]} for t in base["thrusters"]
            ]
        (tmp / "boat.yaml").write_text(yaml.safe_dump(bf), encoding="utf-8")
        fields: dict[str, list] = {}
        if current is not None:
            fields["water"] = [{"type": "uniform", "velocity": [float(current[0]),
                                                                 float(current[1])]}]  # fmt: skip
        if wind is not None:
            fields["wind"] = [
                {"type": "uniform", "speed": float(wind[0]), "direction_from_deg": float(wind[1])}
            ]
        if waves is not None:
            fields["waves"] = [{"type": "jonswap", "hs": float(waves[0]), "tp": float(waves[1]),
                                "direction_deg": 30.0, "n_frequencies": 16}]  # fmt: skip
        sc = {
            "name": "truth",
            "seed": int(seed) + c0,
            "duration": float(duration) + 1.0,
            "origin": {"lat_deg": ORIGIN[0], "lon_deg": ORIGIN[1]},
            "physics": {"dt": dt, "field_rate_hz": 10, "output_rate_hz": pipe.log_hz,
                        "publish_rate_hz": pipe.log_hz,
                        # the ESC model changes the motors' command within a log tick
                        "control_rate_hz": 1.0 / dt if esc_startup_s else pipe.log_hz},
            "fields": fields,
            "boats": [{"id": "b", "boat": "boat.yaml", "start": {"x": 0.0, "y": 0.0}}],
        }  # fmt: skip
        (tmp / "sc.yaml").write_text(yaml.safe_dump(sc), encoding="utf-8")
        with Simulation.from_scenario(load_scenario(tmp / "sc.yaml")) as sim:
            t_off = c0 / pipe.log_hz
            if state is not None:
                pos, rpy, nu, thrust = state
                sim.set_pose("b", pos, rpy)
                sim.world.set_velocity("b", nu)
                sim.world.set_actuator_state("b", thrust=thrust)
            for k in range(c0, c1):
                cmd = sim.world.mix("b", float(cmds[k, 0]), float(cmds[k, 1]))
                st = sim.world.boat_state("b")
                rec["x"][k], rec["y"][k] = st.position[0], st.position[1]
                rec["yaw"][k] = st.rpy[2]
                rec["u"][k], rec["v"][k], rec["r"][k] = st.nu[0], st.nu[1], st.nu[5]
                for a, v in cmd.items():
                    acts.setdefault(a, np.zeros(n_log))[k] = v
                if esc_startup_s:
                    for _ in range(n_sub):
                        sim.set_command("b", _esc(cmd, boat_cfg, esc_on, dt, esc_startup_s))
                        sim.step(1)
                else:
                    sim.set_command("b", cmd)
                    sim.step(n_sub)
                for _, name, rd in sim.pop_sensor_readings():
                    rd = dict(rd, t=rd["t"] + t_off)
                    (gnss if name == "gnss" else imu).append(rd)
            st = sim.world.boat_state("b")
            state = (st.position, st.rpy, st.nu, sim.world.actuator_state("b")["thrust"])
    t = np.arange(n_log) / pipe.log_hz
    truth = Truth(t, rec["x"], rec["y"], np.unwrap(rec["yaw"]), rec["u"], rec["v"], rec["r"], acts)
    truth.path = write_tlog(Path(out), t, gnss, imu, acts, boat_cfg, pipe)
    return truth


def write_tlog(
    path: Path,
    t_log: np.ndarray,
    gnss: list[dict],
    imu: list[dict],
    acts: dict[str, np.ndarray],
    boat_cfg: Any,
    pipe: Pipeline,
) -> Path:
    """The telemetry an autopilot would stream at ``pipe.log_hz``: GLOBAL_POSITION_INT with the
    last GNSS fix (held), ATTITUDE with the magnetometer heading and the low-pass filtered gyro,
    SERVO_OUTPUT_RAW with the commands; ArduPilot Rover skid-steering channels 1 and 3."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    g_t = np.array([g["t"] for g in gnss])
    i_t = np.array([m["t"] for m in imu])
    gyro_r = np.array([m["gyro"][2] for m in imu])
    # heading: the gyro integrated, pulled toward the magnetometer's heading (level-boat formula)
    # with a 3 s time constant (a complementary filter, as an AHRS does)
    mag_h = np.unwrap([math.atan2(m["mag"][0], m["mag"][1]) for m in imu])
    heading = np.zeros(len(imu))
    h = mag_h[0]
    kk = 1.0 - math.exp(-float(np.median(np.diff(i_t))) / 3.0)
    for k in range(len(imu)):
        if k:
            h += gyro_r[k] * (i_t[k] - i_t[k - 1])
            h += kk * (mag_h[k] - h)
        heading[k] = h
    dt_imu = float(np.median(np.diff(i_t)))
    a = math.exp(-dt_imu / pipe.gyro_filter_s) if pipe.gyro_filter_s > 0 else 0.0
    filt = np.zeros_like(gyro_r)
    acc = gyro_r[0]
    for k, x in enumerate(gyro_r):
        acc = a * acc + (1 - a) * x
        filt[k] = acc
    names = [t.name for t in boat_cfg.thrusters]
    chans = [1, 3] if len(names) == 2 else list(range(1, len(names) + 1))
    full = []
    for th in boat_cfg.thrusters:
        pw, T = zip(*th.table, strict=True)
        full.append((np.array(pw), np.array(T), max(abs(x) for x in T)))
    boot, unix0 = 100.0, 1.7e9
    with path.open("wb") as f:

        def put(ts: float, msg) -> None:
            f.write(struct.pack(">Q", int((unix0 + ts) * 1e6)) + msg.pack(link))

        for k, ts in enumerate(t_log):
            tb = boot + ts
            pwm = [0] * 8
            share = 0.0
            for c, n, (pw, T, tf) in zip(chans, names, full, strict=True):
                pwm[c - 1] = int(round(acts[n][k]))
                share += abs(float(np.interp(acts[n][k], pw, T))) / tf / len(names)
            put(ts, mav.MAVLink_servo_output_raw_message(int(tb * 1e6) & 0xFFFFFFFF, 0, *pwm))
            j = int(np.searchsorted(g_t, ts + 1e-9, side="right")) - 1
            i = int(np.searchsorted(i_t, ts + 1e-9, side="right")) - 1
            if j < 0 or i < 0:
                continue
            g = gnss[j]
            vn, ve, _ = g["vel_ned"]
            ms = int(round(tb * 1000))
            put(ts + 0.001, mav.MAVLink_global_position_int_message(
                ms, int(round(g["lat_deg"] * 1e7)), int(round(g["lon_deg"] * 1e7)), 0, 0,
                int(round(vn * 100)), int(round(ve * 100)), 0, 65535))  # fmt: skip
            yaw = float(heading[i]) + pipe.compass_thrust_rad * share
            put(ts + 0.002, mav.MAVLink_attitude_message(
                ms, 0.0, 0.0, float((math.pi / 2 - yaw + math.pi) % (2 * math.pi) - math.pi),
                0.0, 0.0, float(-filt[i])))  # fmt: skip
    return path
