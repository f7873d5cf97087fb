"""Synthetic trials with a hidden effect: the simulator runs with an effect the boat file does not
declare, the state is sampled at the log rate with realistic sensor noise and dropouts, and the
result is written as a MAVLink ``.tlog``, an ArduPilot dataflash ``.bin`` or a mapped CSV file.

Noise (1 sigma, white): position 0.03 m (RTK-grade GNSS), GNSS velocity 0.02 m/s, heading
0.01 rad (about 0.6 deg, a compass after filtering), yaw rate 0.01 rad/s (MEMS gyro).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wakefield.calibration.effects import Active
from wakefield.calibration.logs import CHANNELS, Trial, build_trial
from wakefield.calibration.replay import Window, simulate

NOISE = {"x": 0.03, "y": 0.03, "yaw": 0.01, "u": 0.02, "v": 0.02, "r": 0.01, "sog": 0.02}
ORIGIN = (63.4, 10.32)  # lat, lon of the synthetic trials (Trondheim fjord, like the BlueBoat)


@dataclass
class Program:
    """Actuator commands on the log grid."""

    t: np.ndarray
    actuators: dict[str, np.ndarray]


def program(
    boat_cfg, duration: float, seed: int, rate_hz: float = 10.0, *, astern: bool = False
) -> Program:
    """Random pieces of 1.5-3.5 s of throttle and steering through the boat's mixer: cruising,
    turns both ways and slow throttle ramps from neutral through the dead band; ``astern`` adds
    tight turns (twin thrusters: one ahead, one astern), which a reverse-thrust effect needs."""
    from wakefield.models.boat import BoatModel

    rng = np.random.default_rng(seed)
    model = BoatModel(boat_cfg)
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate_hz)
    acts: dict[str, list[float]] = {}
    i = 0
    piece = 0
    while i < len(t):
        n = int(rng.uniform(1.5, 3.5) * rate_hz)
        # astern: every other piece a tight turn, between the usual ones
        mode = 5 if astern and piece % 2 else (piece // 2 if astern else piece) % 5
        if mode == 4:  # a slow throttle ramp from neutral through the dead band
            top = float(rng.uniform(0.35, 0.5))
            for k in range(n):
                for a, v in model.mix(top * k / max(1, n - 1), 0.0).items():
                    acts.setdefault(a, []).append(v)
            i += n
            piece += 1
            continue
        elif mode == 2:
            thr = float(rng.uniform(0.3, 0.6))
            st = float(rng.choice([-1, 1]) * rng.uniform(0.15, 0.3))
        elif mode == 5:  # a tight turn: twin thrusters pull one ahead and one astern
            thr = float(rng.uniform(0.0, 0.3))
            st = float(rng.choice([-1, 1]) * rng.uniform(0.6, 0.9))
        else:
            thr, st = float(rng.uniform(0.4, 1.0)), float(rng.uniform(-0.08, 0.08))
        if piece == 0:
            thr, st = 0.8, 0.0
        cmd = model.mix(thr, st)
        for k, v in cmd.items():
            acts.setdefault(k, []).extend([v] * n)
        i += n
        piece += 1
    return Program(t, {k: np.array(v[: len(t)]) for k, v in acts.items()})


def generate(
    boat_cfg,
    prog: Program,
    hidden: Active = (),
    *,
    seed: int = 0,
    noise: dict[str, float] | None = None,
    dropout: float = 0.02,
    dt: float = 0.01,
    name: str = "synthetic",
) -> tuple[Trial, Trial]:
    """(measured, truth): the simulated trial with ``hidden`` effects on, sampled at the program's
    rate, with white noise, random single dropouts (fraction ``dropout``) and one 0.6 s gap."""
    rng = np.random.default_rng(seed + 1000)
    n = len(prog.t)
    z = np.zeros(n)
    seed_data = {
        "x": z.copy(),
        "y": z.copy(),
        "yaw": z.copy(),
        "u": z.copy(),
        "v": z.copy(),
        "r": z.copy(),
        "sog": z.copy(),
    }
    start = Trial(name, "<synthetic>", prog.t.copy(), seed_data, dict(prog.actuators), [(0, n)])
    sim = simulate(boat_cfg, [start], [Window(0, 0, n)], list(hidden), dt=dt, data=[seed_data])
    truth_data = {k: sim[0][k] for k in CHANNELS}
    truth = Trial(name, "<truth>", prog.t.copy(), truth_data, dict(prog.actuators), [(0, n)])
    meas = dict(truth_data)
    for e, p in hidden:
        meas = e.corrupt(meas, prog.t, p)
    sig = dict(NOISE if noise is None else noise)
    out = {}
    for k in CHANNELS:
        out[k] = meas[k] + rng.normal(0.0, sig.get(k, 0.0), n)
    keep = rng.random(n) >= dropout
    keep[:3] = True
    g0 = int(n * 0.6)
    keep[g0 : g0 + 6] = False  # a 0.6 s hole in the navigation data
    ts = prog.t[keep]
    ch = {k: (ts, out[k][keep]) for k in CHANNELS}
    acts = {k: (prog.t, v) for k, v in prog.actuators.items()}
    measured = build_trial(
        name, "<synthetic>", prog.t, ch, acts, rate_hz=1.0 / (prog.t[1] - prog.t[0])
    )
    return measured, truth


# -- writers -----------------------------------------------------------------------------------
def _raw(tr: Trial) -> dict[str, np.ndarray]:
    """Per log sample: lat, lon, NED velocity, yaw (compass) and yaw rate (about down)."""
    from wakefield.config.scenario import GeoOrigin
    from wakefield.geo import enu_to_geodetic

    d = tr.data
    lat, lon, _ = enu_to_geodetic(
        d["x"], d["y"], np.zeros_like(d["x"]), GeoOrigin(lat_deg=ORIGIN[0], lon_deg=ORIGIN[1])
    )
    c, s = np.cos(d["yaw"]), np.sin(d["yaw"])
    ve = c * d["u"] - s * d["v"]
    vn = s * d["u"] + c * d["v"]
    return {
        "lat": np.asarray(lat),
        "lon": np.asarray(lon),
        "vn": vn,
        "ve": ve,
        "yaw": (math.pi / 2 - d["yaw"]),
        "rate": -d["r"],
    }


def _servo_rows(tr: Trial) -> list[tuple[float, list[int]]]:
    names = list(tr.actuators)
    chans = [1, 3] if len(names) == 2 else list(range(1, len(names) + 1))
    rows = []
    for i, t in enumerate(tr.t):
        pw = [0] * 8
        for c, n in zip(chans, names, strict=True):
            pw[c - 1] = int(round(tr.actuators[n][i]))
        rows.append((float(t), pw))
    return rows


def write_tlog(tr: Trial, path: str | Path, boot_s: float = 100.0) -> Path:
    """A MAVLink 2 telemetry log: 8-byte big-endian microsecond timestamp + packet, as
    MAVProxy/QGC write them; GLOBAL_POSITION_INT, ATTITUDE and SERVO_OUTPUT_RAW at the log rate,
    navigation messages left out where the trial has a dropout."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    path = Path(path)
    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    raw = _raw(tr)
    unix0 = 1.7e9
    with path.open("wb") as f:

        def put(t: float, msg) -> None:
            f.write(struct.pack(">Q", int((unix0 + t) * 1e6)) + msg.pack(link))

        for i, (t, pw) in enumerate(_servo_rows(tr)):
            tb = boot_s + t
            ms = int(round(tb * 1000))
            put(t, mav.MAVLink_servo_output_raw_message(int(tb * 1e6) & 0xFFFFFFFF, 0, *pw))
            if not (np.isfinite(raw["lat"][i]) and np.isfinite(raw["yaw"][i])):
                continue
            put(
                t + 0.001,
                mav.MAVLink_global_position_int_message(
                    ms,
                    int(round(raw["lat"][i] * 1e7)),
                    int(round(raw["lon"][i] * 1e7)),
                    0,
                    0,
                    int(round(raw["vn"][i] * 100)),
                    int(round(raw["ve"][i] * 100)),
                    0,
                    65535,
                ),
            )
            put(
                t + 0.002,
                mav.MAVLink_attitude_message(
                    ms,
                    0.0,
                    0.0,
                    float((raw["yaw"][i] + math.pi) % (2 * math.pi) - math.pi),
                    0.0,
                    0.0,
                    float(raw["rate"][i]),
                ),
            )
    return path


def write_bin(tr: Trial, path: str | Path) -> Path:
    """A minimal ArduPilot dataflash log (FMT, GPS, ATT, RCOU messages) readable by pymavlink's
    DFReader; see ArduPilot ``libraries/AP_Logger/LogStructure.h`` for the record layout."""
    path = Path(path)
    raw = _raw(tr)
    fmts = {
        "GPS": (129, "QBIHBLLfff", "TimeUS,Status,GMS,GWk,NSats,Lat,Lng,Alt,Spd,GCrs"),
        "ATT": (130, "Qf", "TimeUS,Yaw"),
        "RCOU": (131, "QHHHH", "TimeUS,C1,C2,C3,C4"),
    }
    sizes = {"Q": 8, "L": 4, "f": 4, "H": 2, "B": 1, "I": 4}
    with path.open("wb") as f:

        def rec(mid: int, payload: bytes) -> None:
            f.write(b"\xa3\x95" + bytes([mid]) + payload)

        rec(
            128,
            struct.pack(
                "<BB4s16s64s", 128, 89, b"FMT", b"BBnNZ", b"Type,Length,Name,Format,Columns"
            ),
        )
        for name, (mid, fmt, cols) in fmts.items():
            ln = 3 + sum(sizes[c] for c in fmt)
            rec(
                128, struct.pack("<BB4s16s64s", mid, ln, name.encode(), fmt.encode(), cols.encode())
            )
        for i, (t, pw) in enumerate(_servo_rows(tr)):
            us = int((t + 100.0) * 1e6)
            rec(131, struct.pack("<QHHHH", us, *pw[:4]))
            if not (np.isfinite(raw["lat"][i]) and np.isfinite(raw["yaw"][i])):
                continue
            spd = float(math.hypot(raw["vn"][i], raw["ve"][i]))
            crs = math.degrees(math.atan2(raw["ve"][i], raw["vn"][i])) % 360.0
            gms = 300_000_000 + (us + 1000) // 1000  # GPS time of week, ms (week 2300)
            rec(
                129,
                struct.pack(
                    "<QBIHBiifff",
                    us + 1000,
                    3,
                    gms,
                    2300,
                    12,
                    int(round(raw["lat"][i] * 1e7)),
                    int(round(raw["lon"][i] * 1e7)),
                    0.0,
                    spd,
                    crs,
                ),
            )
            rec(130, struct.pack("<Qf", us + 2000, math.degrees(raw["yaw"][i]) % 360.0))
    return path


CSV_MAPPING = """\
# Mapping of the synthetic CSV logs (wakefield.calibration.synthetic.write_csv)
time: {column: time_s}
position_frame: ned
x: {column: north_m}
y: {column: east_m}
heading: {column: heading_deg}
heading_units: deg
heading_convention: compass
surge: {column: surge_ms}
sway: {column: sway_stbd_ms, sign: -1}
yaw_rate: {column: yaw_rate_cw, sign: -1}
actuators:
  left: {column: pwm_left}
  right: {column: pwm_right_inverted, invert: true}
"""


def write_csv(tr: Trial, path: str | Path) -> Path:
    """A CSV log in NED/compass conventions with an inverted right channel (``CSV_MAPPING``);
    dropouts are missing rows."""
    path = Path(path)
    d = tr.data
    names = list(tr.actuators)
    lines = [
        "time_s,north_m,east_m,heading_deg,surge_ms,sway_stbd_ms,yaw_rate_cw,pwm_left,"
        "pwm_right_inverted"
    ]
    for i, t in enumerate(tr.t):
        if not all(np.isfinite(d[k][i]) for k in ("x", "y", "yaw", "u", "v", "r")):
            continue
        left = tr.actuators[names[0]][i]
        right = 3000.0 - tr.actuators[names[1]][i]
        hdg = math.degrees(math.pi / 2 - d["yaw"][i]) % 360
        lines.append(
            f"{t:.3f},{d['y'][i]:.4f},{d['x'][i]:.4f},{hdg:.3f},"
            f"{d['u'][i]:.4f},{-d['v'][i]:.4f},{-d['r'][i]:.5f},{left:.0f},{right:.0f}"
        )
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
