"""The catalog of candidate physical effects a boat model may lack (``docs/calibration.md``).

Each effect is a real model term the simulator runs with, not a curve fit:

* ``boat`` effects change the boat file (thrust tables, motor lag, dead band, mass, damping) and
  are written into ``boat_calibrated.yaml``; a few change it per replay window because the term
  varies along the trial (a thrust that fades with time or with the energy drawn), which the
  boat file cannot hold: those are reported, not written;
* ``actuator`` effects change the commands between the log and the motors (a slew-rate limit of
  the ESC or of the autopilot's output stage);
* ``environment`` effects are fields the boat moves through (a uniform water current or a
  steady wind, given to ``World.set_fields`` exactly as the water and wind services would);
* ``sensor`` effects are properties of the measurement chain: a heading offset, a latency of the
  navigation data against the actuator log, a gyro bias, velocities low-pass filtered before
  they were logged, a compass deflected by the motors' currents.  They act on what the
  simulated sensors would report (``observe``) and on the state a replay starts from
  (``initial``), never on the measured data the replay is compared with.

Parameters are absolute physical values inside their physical range (``Param.lo``/``hi``: a
damping is >= 0, a mass > 0, a lag >= 0, a thrust gain what a T200-class thruster can give);
``x0`` is the value the boat file (or the world) already implies, i.e. "effect off".  A fit that
ends on the edge of that range is refused by the selection (``select.py``), and a calibrated
boat file that is not physically admissible (``admissible``) is never written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Param:
    name: str
    unit: str
    lo: float  # physical range (the fit's bounds)
    hi: float
    scale: float  # typical magnitude: the fit works in (value - x0) / scale


class Effect:
    """Base class: every hook is a no-op."""

    name = ""
    kind = "boat"  # boat | actuator | environment | sensor
    description = ""
    params: tuple[Param, ...] = ()
    channels: tuple[str, ...] = ("u", "v", "yaw", "r", "pos")  # what it acts on (report)
    shifts_time = False  # a latency: the replay's command timeline is shifted
    smooth = True  # False: the error is a staircase in the parameter (no useful gradient)
    in_boat_file = True  # boat effects that the boat file can hold
    per_window = False  # the boat edit depends on the window (``window_boat``)
    kink = False  # the response has a kink at "off" (the score test probes both sides)
    # the physical mechanism this effect is one functional form of (``MECHANISMS``); effects
    # of one mechanism are its variants, not look-alikes of each other (``select.py``)
    mechanism = ""

    def applies(self, boat: Any) -> bool:
        return True

    def x0(self, boat: Any) -> np.ndarray:
        return np.zeros(len(self.params))

    def bounds(self, boat: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.array([p.lo for p in self.params]), np.array([p.hi for p in self.params])

    def boat(self, cfg: Any, p: np.ndarray) -> Any:
        return cfg

    def window_boat(self, cfg: Any, p: np.ndarray, trial: Any, i0: int) -> Any:
        """The boat of one replay window starting at sample ``i0`` of ``trial``."""
        return cfg

    def commands(
        self, acts: dict[str, np.ndarray], dt: float, p: np.ndarray, boat: Any = None
    ) -> dict:
        """Logged commands -> what the motors get (actuator effects); ``boat``: the boat file
        the commands drive (its thrusters' neutral, dead band and tables)."""
        return acts

    def current(self, p: np.ndarray) -> np.ndarray | None:
        return None

    def wind(self, p: np.ndarray) -> np.ndarray | None:
        return None

    def observe(self, sim: dict, ctx: dict, p: np.ndarray) -> dict:
        """True (simulated) -> what the sensors report, for one window (sensor effects).
        ``ctx``: ``t`` (s), ``thrust`` (per-sample mean |thrust| share of full, 0..1), ``meas0``
        (the measured initial state)."""
        return sim

    def initial(self, s: dict[str, float], ctx: dict, p: np.ndarray) -> dict[str, float]:
        """Measured initial state -> true initial state (inverse of ``observe`` at t0)."""
        return s

    def corrupt(self, data: dict[str, np.ndarray], t: np.ndarray, p: np.ndarray) -> dict:
        """True -> measured for a whole trial (the legacy synthetic generator)."""
        return data

    def values(self, p: np.ndarray) -> dict[str, float]:
        return {q.name: float(v) for q, v in zip(self.params, p, strict=True)}


def _thrusters(cfg: Any, fn) -> Any:
    return cfg.model_copy(update={"thrusters": [fn(i, t) for i, t in enumerate(cfg.thrusters)]})


def _scaled_table(t: Any, k: float, astern_only: bool = False) -> Any:
    rows = [(pw, th * k if th < 0 or not astern_only else th) for pw, th in t.table]
    return t.model_copy(update={"table": rows})


def _water_thrusters(cfg: Any) -> list[Any]:
    return [t for t in cfg.thrusters if t.medium == "water"]


class Current(Effect):
    name = "current"
    kind = "environment"
    description = "uniform steady water current (east, north): the hull moves relative to it"
    params = (Param("east", "m/s", -1.5, 1.5, 0.1), Param("north", "m/s", -1.5, 1.5, 0.1))
    channels = ("u", "v", "pos")

    def current(self, p):
        return np.array([p[0], p[1], 0.0])


class SteadyWind(Effect):
    name = "steady_wind"
    kind = "environment"
    description = (
        "uniform steady wind (east, north) acting on the hull's declared windage "
        "(Fossen 2021 eqs. 10.11-10.16)"
    )
    params = (Param("east", "m/s", -20.0, 20.0, 1.0), Param("north", "m/s", -20.0, 20.0, 1.0))
    channels = ("u", "v", "pos")

    def applies(self, boat):
        return boat.windage is not None  # no windage declared: a wind could not push the boat

    def wind(self, p):
        return np.array([p[0], p[1], 0.0])


class ActuatorLag(Effect):
    name = "actuator_lag"
    description = "first-order motor/ESC lag of the thrust (thrusters' time_constant, s)"
    params = (Param("time_constant", "s", 0.0, 2.0, 0.2),)
    channels = ("u", "r", "yaw", "pos")

    def x0(self, boat):
        return np.array([float(np.mean([t.time_constant for t in boat.thrusters]))])

    def boat(self, cfg, p):
        return _thrusters(cfg, lambda i, t: t.model_copy(update={"time_constant": float(p[0])}))


class ActuatorRateLimit(Effect):
    name = "actuator_rate_limit"
    kind = "actuator"
    description = (
        "slew-rate limit of the thruster commands (ESC ramp or the autopilot's output slew): "
        "the time a full-range step (pwm_limits) takes, s; small steps pass unchanged"
    )
    params = (Param("ramp_time", "s", 0.0, 3.0, 0.2),)
    channels = ("u", "r", "yaw", "pos")

    def __init__(self) -> None:
        self._span = 800.0

    def applies(self, boat):
        if boat.thrusters:
            lo, hi = boat.thrusters[0].pwm_limits
            self._span = float(hi - lo)
        return bool(boat.thrusters)

    def commands(self, acts, dt, p, boat=None):
        if p[0] <= 1e-6:
            return acts
        span = self._span
        if boat is not None and boat.thrusters:
            lo, hi = boat.thrusters[0].pwm_limits
            span = float(hi - lo)
        step = span / float(p[0]) * dt  # us per log sample
        out = {}
        for k, a in acts.items():
            a = np.asarray(a, dtype=float)
            y = a.copy()
            for i in range(1, len(a)):
                y[i] = y[i - 1] + min(step, max(-step, a[i] - y[i - 1]))
            out[k] = y
        return out


def _effective_pwm(t: Any, pwm: np.ndarray, share: np.ndarray) -> np.ndarray:
    """The command that gives ``share`` (0..1) of the table thrust of ``pwm`` over one held log
    sample, on the same side of neutral: a motor running for part of a sample delivers that
    part of the sample's impulse.  Inverted from the thruster's own curve (dead band and
    table as the engine evaluates them)."""
    from wakefield.models.propulsion import ThrustCurve

    curve = ThrustCurve(
        t.table, neutral=t.neutral_us, deadband=t.deadband_us, reverse_ratio=t.reverse_ratio,
        pwm_limits=tuple(t.pwm_limits),
    )  # fmt: skip
    n, db = float(t.neutral_us), float(t.deadband_us)
    lo, hi = (float(x) for x in t.pwm_limits)
    out = np.array(pwm, dtype=float)
    for side, (a, b) in ((1.0, (n + db, hi)), (-1.0, (n - db, lo))):
        sel = (share > 0.0) & (share < 1.0) & (side * (out - n) > db)
        if not sel.any() or abs(b - a) < 1e-9:
            continue
        grid = np.linspace(a, b, 401)[1:]  # outside the dead band, away from neutral
        T = np.abs([curve(float(x)) for x in grid])  # grows away from neutral
        want = share[sel] * np.abs([curve(float(x)) for x in out[sel]])
        T = np.maximum.accumulate(T)
        out[sel] = np.where(want <= T[0] * 1e-3, n, np.interp(want, T, grid))
    out[share <= 0.0] = n
    return out


class EscStartup(Effect):
    name = "esc_startup"
    kind = "actuator"
    description = (
        "start-up of a sensorless ESC: a motor at rest (its command inside the dead band) or "
        "reversing gives no thrust until its command has been outside the dead band, on one "
        "side of neutral, for startup_time s (rotor alignment and open-loop spin-up before the "
        "back-EMF can be sensed); a running motor follows the command at once"
    )
    # a T200 on a BLHeli_S ESC spins up from rest in about 0.1-0.3 s; 1 s would be a fault
    params = (Param("startup_time", "s", 0.0, 1.0, 0.1),)
    channels = ("u", "r", "yaw", "pos")

    def applies(self, boat):
        return bool(boat.thrusters)

    def commands(self, acts, dt, p, boat=None):
        S = float(p[0])
        if S <= 1e-6 or boat is None:
            return acts
        by = {t.name: t for t in boat.thrusters}
        out = dict(acts)
        for k, a in acts.items():
            t = by.get(k)
            if t is None:
                continue
            a = np.asarray(a, dtype=float)
            side = np.where(np.abs(a - t.neutral_us) > t.deadband_us, np.sign(a - t.neutral_us), 0)
            run = np.zeros(len(a))  # time the motor has been driven on this side, sample start
            for i in range(1, len(a)):
                if side[i] != 0 and side[i] == side[i - 1]:
                    run[i] = run[i - 1] + dt
            # share of sample i during which the motor has started: it runs from run = S on
            share = np.clip((run + dt - S) / dt, 0.0, 1.0)
            share[side == 0] = 1.0  # at neutral: nothing to lose
            out[k] = _effective_pwm(t, a, share) if np.any(share < 1.0) else a
        return out


class Deadband(Effect):
    name = "deadband"
    description = "ESC dead band around neutral: no thrust for |PWM - neutral| <= deadband_us"
    params = (Param("deadband_us", "us", 0.0, 200.0, 60.0),)
    smooth = False  # logged PWM takes few values: the error changes in steps
    channels = ("u", "r", "yaw", "pos")

    def x0(self, boat):
        return np.array([float(np.mean([t.deadband_us for t in boat.thrusters]))])

    def boat(self, cfg, p):
        return _thrusters(cfg, lambda i, t: t.model_copy(update={"deadband_us": float(p[0])}))


class ThrustGain(Effect):
    name = "thrust_gain"
    description = (
        "all thrust tables scaled by one factor (supply voltage other than the "
        "table's, worn or fouled propellers)"
    )
    # a T200 at 20 V gives about 1.35 x its 16 V table; below 0.2 the boat would not move
    params = (Param("gain", "-", 0.2, 1.5, 0.1),)
    channels = ("u", "r", "yaw", "pos")

    def x0(self, boat):
        return np.array([1.0])

    def boat(self, cfg, p):
        return _thrusters(cfg, lambda i, t: _scaled_table(t, float(p[0])))


class ReverseThrustGain(Effect):
    name = "reverse_thrust_gain"
    description = (
        "the reverse branch of every thrust table scaled by one factor (a propeller pulls "
        "differently astern; tables read off a chart or measured ahead only)"
    )
    params = (Param("gain", "-", 0.2, 1.5, 0.1),)
    channels = ("u", "r", "yaw", "pos")

    def applies(self, boat):
        return any(th < 0 for t in boat.thrusters for _, th in t.table)

    def x0(self, boat):
        return np.array([1.0])

    def boat(self, cfg, p):
        return _thrusters(cfg, lambda i, t: _scaled_table(t, float(p[0]), astern_only=True))


class ThrustSpeedLoss(Effect):
    name = "thrust_speed_loss"
    description = (
        "propeller thrust falling with the advance speed (K_T linear in J, Fossen 2021 §9.1): "
        "k = 1 / zero_thrust_speed, the bollard-pull table holding only at rest"
    )
    params = (Param("k", "s/m", 0.0, 1.0, 0.05),)
    channels = ("u", "pos")

    def x0(self, boat):
        v0 = [t.zero_thrust_speed for t in boat.thrusters if t.zero_thrust_speed]
        return np.array([float(np.mean([1.0 / v for v in v0])) if v0 else 0.0])

    def boat(self, cfg, p):
        v0 = 1.0 / float(p[0]) if p[0] > 1e-6 else None
        return _thrusters(cfg, lambda i, t: t.model_copy(update={"zero_thrust_speed": v0}))


def thrust_share(cfg: Any, acts: dict[str, np.ndarray]) -> np.ndarray:
    """Per log sample, the mean |thrust| of the water thrusters as a share of their full thrust
    (0..1), from the declared tables: what a motor's current, and so its magnetic field and the
    energy it draws, follow."""
    shares = []
    for t in _water_thrusters(cfg):
        if t.name not in acts:
            continue
        pw, th = zip(*t.table, strict=True)
        full = max(abs(x) for x in th) or 1.0
        shares.append(np.abs(np.interp(acts[t.name], pw, th)) / full)
    return np.mean(shares, axis=0) if shares else np.zeros(0)


class ThrustFadeTime(Effect):
    name = "thrust_fade_time"
    description = (
        "thrust that fades along the trial (battery sag, weed gathering on the propellers): "
        "every table x (1 - k t), t the time since the log started, k per minute; constant "
        "within a replay window"
    )
    params = (Param("k", "1/min", 0.0, 0.2, 0.01),)
    channels = ("u", "pos")
    in_boat_file = False
    per_window = True

    def window_boat(self, cfg, p, trial, i0):
        g = max(0.2, 1.0 - float(p[0]) * float(trial.t[i0]) / 60.0)
        return _thrusters(cfg, lambda i, t: _scaled_table(t, g))


class ThrustFadeEnergy(Effect):
    name = "thrust_fade_energy"
    description = (
        "thrust that fades with the energy drawn (a battery's voltage falls with its charge "
        "used): every table x (1 - k E), E the thrust impulse of all thrusters since the log "
        "started (kN s, the declared tables' |thrust| integrated over time)"
    )
    params = (Param("k", "1/(kN s)", 0.0, 0.5, 0.02),)
    channels = ("u", "pos")
    in_boat_file = False
    per_window = True

    def window_boat(self, cfg, p, trial, i0):
        cache = trial.__dict__.setdefault("_impulse", {})
        key = id(cfg.thrusters[0].table) if cfg.thrusters else 0
        E = cache.get(key)
        if E is None:
            T = np.zeros(len(trial.t))
            for t in _water_thrusters(cfg):
                if t.name in trial.actuators:
                    pw, th = zip(*t.table, strict=True)
                    T += np.abs(np.interp(trial.actuators[t.name], pw, th))
            E = cache[key] = np.r_[0.0, np.cumsum(T[:-1]) * trial.dt] / 1000.0
        g = max(0.2, 1.0 - float(p[0]) * float(E[i0]))
        return _thrusters(cfg, lambda i, t: _scaled_table(t, g))


class ThrustAsymmetry(Effect):
    name = "thrust_asymmetry"
    description = (
        "one propeller weaker than the other: a < 0 the second thruster's table x (1 + a), "
        "a > 0 the first's x (1 - a); the other keeps its table (the total thrust falls)"
    )
    params = (Param("a", "-", -0.6, 0.6, 0.05),)
    channels = ("r", "yaw", "v")
    kink = True

    def applies(self, boat):
        return len(boat.thrusters) == 2

    def boat(self, cfg, p):
        a = float(p[0])
        g = (1.0 - max(a, 0.0), 1.0 + min(a, 0.0))
        return _thrusters(cfg, lambda i, t: _scaled_table(t, g[i]))


class Payload(Effect):
    name = "payload"
    description = "mass error: extra (or missing) payload at the CG, inertia scaled with it (kg)"
    params = (Param("delta_mass", "kg", -5.0, 30.0, 1.0),)
    channels = ("u", "r", "yaw", "pos")

    def bounds(self, boat):
        m = boat.mass.mass
        return np.array([-0.5 * m]), np.array([2.0 * m])  # the boat keeps half its mass

    def boat(self, cfg, p):
        m0 = cfg.mass.mass
        m = m0 + float(p[0])
        upd: dict[str, Any] = {"mass": m}
        if cfg.mass.inertia is not None:
            upd["inertia"] = tuple(i * m / m0 for i in cfg.mass.inertia)
        return cfg.model_copy(update={"mass": cfg.mass.model_copy(update=upd)})


def _linear(cfg: Any) -> np.ndarray:
    D = np.array(cfg.hydrodynamics.linear_damping, dtype=float)
    return np.diag(D) if D.ndim == 1 else D


def _set_linear(cfg: Any, i: int, value: float, j: int | None = None) -> Any:
    """D_l[i, j] = value (``j`` None: the diagonal); an off-diagonal term makes D_l 6x6."""
    h = cfg.hydrodynamics
    D = np.array(h.linear_damping, dtype=float)
    if D.ndim == 1 and j is None:
        D[i] = value
        new = tuple(float(x) for x in D)
    else:
        D = np.diag(D) if D.ndim == 1 else D
        D[i, i if j is None else j] = value
        new = tuple(tuple(float(x) for x in row) for row in D)
    return cfg.model_copy(update={"hydrodynamics": h.model_copy(update={"linear_damping": new})})


def _set_diagonal(cfg: Any, key: str, i: int, value: float) -> Any:
    """hydrodynamics.<key>[i] = value for the six-value damping entries."""
    h = cfg.hydrodynamics
    vals = list(getattr(h, key))
    vals[i] = value
    return cfg.model_copy(update={"hydrodynamics": h.model_copy(update={key: tuple(vals)})})


class SurgeDamping(Effect):
    name = "surge_linear_damping"
    mechanism = "surge_damping"
    description = "linear surge damping X_u (N per m/s, the total), Fossen 2021 eq. 6.70"
    params = (Param("X_u", "N s/m", 0.0, 200.0, 5.0),)
    channels = ("u", "pos")

    def x0(self, boat):
        return np.array([float(_linear(boat)[0, 0])])

    def boat(self, cfg, p):
        return _set_linear(cfg, 0, float(p[0]))


class YawDamping(Effect):
    name = "yaw_linear_damping"
    mechanism = "yaw_damping"
    description = "linear yaw damping N_r (N m per rad/s, the total)"
    params = (Param("N_r", "N m s", 0.0, 300.0, 2.0),)
    channels = ("r", "yaw")

    def x0(self, boat):
        return np.array([float(_linear(boat)[5, 5])])

    def boat(self, cfg, p):
        return _set_linear(cfg, 5, float(p[0]))


class YawSpeedDamping(Effect):
    name = "yaw_speed_damping"
    mechanism = "yaw_damping"
    description = (
        "a yaw damping that grows with the forward speed, N = -N_|u|r |u| r (the side force of "
        "slender hulls or a keel is lift, proportional to the speed; Fossen 2021 §6.4); total"
    )
    params = (Param("N_ur", "N s^2", 0.0, 300.0, 2.0),)
    channels = ("r", "yaw")

    def x0(self, boat):
        return np.array([float(boat.hydrodynamics.speed_damping[5])])

    def boat(self, cfg, p):
        return _set_diagonal(cfg, "speed_damping", 5, float(p[0]))


class SurgeQuadraticDamping(Effect):
    name = "surge_quadratic_damping"
    mechanism = "surge_damping"
    description = "quadratic surge drag X_|u|u (N per (m/s)^2, the total), Fossen 2021 eq. 6.70"
    params = (Param("X_uu", "N s^2/m^2", 0.0, 60.0, 1.0),)
    channels = ("u", "pos")

    def x0(self, boat):
        return np.array([float(boat.hydrodynamics.quadratic_damping[0])])

    def bounds(self, boat):
        x = float(boat.hydrodynamics.quadratic_damping[0])
        return np.array([0.0]), np.array([max(60.0, 4.0 * x)])

    def boat(self, cfg, p):
        return _set_diagonal(cfg, "quadratic_damping", 0, float(p[0]))


class SwayYawCoupling(Effect):
    name = "sway_yaw_coupling"
    description = (
        "linear sway-yaw coupling N_v: a yaw moment from sway velocity (Fossen 2021 eq. 6.70, "
        "off-diagonal D_l[5, 1]; an asymmetric hull or keel, or a centre of lateral resistance "
        "away from the body origin); bounded so that D_l stays dissipative"
    )
    params = (Param("N_v", "N s", -30.0, 30.0, 1.0),)
    channels = ("r", "yaw", "v")

    def x0(self, boat):
        return np.array([float(_linear(boat)[5, 1])])

    def bounds(self, boat):
        D = _linear(boat)
        # the symmetric part of D_l stays positive semi-definite in the (v, r) block:
        # (N_v + Y_r)^2 / 4 <= Y_v N_r
        lim = 2.0 * math.sqrt(max(0.0, D[1, 1] * D[5, 5])) - D[1, 5]
        lim = max(1.0, min(30.0, lim))
        return np.array([-lim]), np.array([lim])

    def boat(self, cfg, p):
        return _set_linear(cfg, 5, float(p[0]), j=1)


def _rotate_uv(d: dict, ang) -> None:
    if "u" in d and "v" in d:
        c, s = np.cos(ang), np.sin(ang)
        u, v = d["u"], d["v"]
        d["u"], d["v"] = c * u - s * v, s * u + c * v


class HeadingOffset(Effect):
    name = "heading_offset"
    kind = "sensor"
    description = (
        "compass/heading sensor offset: measured yaw = true yaw + offset (and the GNSS "
        "velocity resolved in the body with the measured heading)"
    )
    params = (Param("offset", "rad", -0.6, 0.6, 0.05),)
    channels = ("yaw", "u", "v")

    def observe(self, sim, ctx, p):
        d = dict(sim)
        d["yaw"] = d["yaw"] + p[0]
        _rotate_uv(d, -float(p[0]))
        return d

    def initial(self, s, ctx, p):
        d = dict(s)
        d["yaw"] = d["yaw"] - p[0]
        _rotate_uv(d, float(p[0]))
        return d

    def corrupt(self, data, t, p):
        return self.observe(data, {}, p)


class CompassThrustDeviation(Effect):
    name = "compass_thrust_deviation"
    kind = "sensor"
    description = (
        "compass deflected by the motors' currents: measured yaw = true yaw + c s, s the mean "
        "|thrust| share of full (what the current follows), c in rad at full thrust; the "
        "GNSS velocity is resolved with that heading"
    )
    params = (Param("c", "rad", -0.5, 0.5, 0.05),)
    channels = ("yaw", "u", "v")

    def observe(self, sim, ctx, p):
        d = dict(sim)
        dev = float(p[0]) * ctx["thrust"]
        d["yaw"] = d["yaw"] + dev
        _rotate_uv(d, -dev)
        return d

    def initial(self, s, ctx, p):
        d = dict(s)
        dev = float(p[0]) * float(ctx["thrust"][0])
        d["yaw"] = d["yaw"] - dev
        _rotate_uv(d, dev)
        return d


class YawRateBias(Effect):
    name = "yaw_rate_bias"
    kind = "sensor"
    description = "gyro bias: measured yaw rate = true yaw rate + b (rad/s)"
    params = (Param("b", "rad/s", -0.1, 0.1, 0.005),)
    channels = ("r",)

    def observe(self, sim, ctx, p):
        d = dict(sim)
        d["r"] = d["r"] + p[0]
        return d

    def initial(self, s, ctx, p):
        d = dict(s)
        d["r"] = d["r"] - p[0]
        return d


def lowpass(y: np.ndarray, dt: float, tau: float, y0: float) -> np.ndarray:
    """First-order low-pass (exact discretisation for a signal held over each sample) from
    ``y0``: what an estimator or a logging pipeline's filter outputs."""
    if tau <= 1e-6:
        return y
    from scipy.signal import lfilter

    a = math.exp(-dt / tau)
    zi = np.array([a * y0])
    out, _ = lfilter([1.0 - a], [1.0, -a], y, zi=zi)
    return out


class VelocityFilter(Effect):
    name = "velocity_filter"
    kind = "sensor"
    description = (
        "surge, sway, speed and yaw rate low-pass filtered before they were logged (an "
        "estimator's output or a derived signal): first-order, time constant s"
    )
    params = (Param("time_constant", "s", 0.0, 2.0, 0.1),)
    channels = ("u", "v", "r")

    def observe(self, sim, ctx, p):
        d = dict(sim)
        dt = float(ctx["t"][1] - ctx["t"][0]) if len(ctx["t"]) > 1 else 0.1
        for k in ("u", "v", "r", "sog"):
            if k in d:
                y0 = ctx["meas0"].get(k, d[k][0])
                d[k] = lowpass(d[k], dt, float(p[0]), y0 if np.isfinite(y0) else d[k][0])
        return d


class SensorLatency(Effect):
    name = "sensor_latency"
    kind = "sensor"
    description = (
        "navigation data (GNSS, attitude) late against the actuator log by a latency, s: the "
        "replay starts from the first measured state at the true time t0 - latency, with the "
        "commands of that time, so every sample of a window is predicted"
    )
    params = (Param("latency", "s", 0.0, 1.5, 0.1),)
    channels = ("u", "v", "yaw", "r", "pos")
    shifts_time = True

    def corrupt(self, data, t, p):
        d = dict(data)
        for k in NAV:
            if k in d:
                y = d[k]
                ok = np.isfinite(y)
                if ok.sum() >= 2:
                    d[k] = np.interp(t - p[0], t[ok], y[ok], left=np.nan, right=np.nan)
        return d


NAV = ("x", "y", "yaw", "u", "v", "r", "sog")


CATALOG: tuple[Effect, ...] = (
    Current(),
    SteadyWind(),
    ActuatorLag(),
    ActuatorRateLimit(),
    EscStartup(),
    Deadband(),
    ThrustGain(),
    ThrustSpeedLoss(),
    ThrustFadeTime(),
    ThrustFadeEnergy(),
    ReverseThrustGain(),
    ThrustAsymmetry(),
    Payload(),
    SurgeDamping(),
    SurgeQuadraticDamping(),
    YawDamping(),
    YawSpeedDamping(),
    SwayYawCoupling(),
    HeadingOffset(),
    CompassThrustDeviation(),
    YawRateBias(),
    VelocityFilter(),
    SensorLatency(),
)

BY_NAME = {e.name: e for e in CATALOG}

# Look-alikes: explanations a residual could equally point to, and what separates them.  Every
# accepted effect must beat each of its look-alikes on held-out windows (select.py).
LOOKALIKES: dict[frozenset, str] = {
    frozenset(("actuator_lag", "sensor_latency")): (
        "a lag smooths and delays the response to a command step (the rate of change of the "
        "response is continuous, the delay grows with the step's size in time constants); a "
        "latency shifts the whole response by one fixed time, the initial state included"
    ),
    frozenset(("actuator_lag", "velocity_filter")): (
        "a motor lag slows the boat itself, so position and heading are late too; a filter on "
        "the logged velocities leaves position and heading on time and only smooths u, v, r"
    ),
    frozenset(("actuator_lag", "actuator_rate_limit")): (
        "a lag answers every step in the same time whatever its size; a rate limit passes small "
        "steps at once and turns large ones into ramps whose duration grows with the step"
    ),
    frozenset(("esc_startup", "actuator_lag")): (
        "a lag smooths every command but keeps its impulse: a short pulse from rest still turns "
        "the boat, later and softer; a start-up loses the first startup_time of every command "
        "from rest, so a shorter pulse does nothing, and a running motor answers at once"
    ),
    frozenset(("esc_startup", "actuator_rate_limit")): (
        "a slew limit ramps every large step, also between two running commands, for a time "
        "that grows with the step; a start-up acts only from rest or on a reversal, for a fixed "
        "time whatever the step, then passes the command whole"
    ),
    frozenset(("esc_startup", "deadband")): (
        "a dead band removes small commands whatever their duration; a start-up removes short "
        "commands from rest whatever their size"
    ),
    frozenset(("actuator_lag", "payload")): (
        "extra mass slows the response to every force, hull drag and current included; a motor "
        "lag slows only the response to the commands"
    ),
    frozenset(("sensor_latency", "velocity_filter")): (
        "a latency shifts position and heading as much as the velocities; a filter leaves them "
        "on time"
    ),
    frozenset(("sensor_latency", "steady_wind")): (
        "a latency acts only when the state changes; a wind pushes the boat at steady speed "
        "too, through the windage, as a function of heading"
    ),
    frozenset(("thrust_fade_time", "thrust_speed_loss")): (
        "a loss over time grows along the trial whatever the speed; a loss with speed follows "
        "the speed, fast legs early and late alike"
    ),
    frozenset(("thrust_fade_energy", "thrust_speed_loss")): (
        "a loss with energy grows with the impulse drawn so far; a loss with speed follows the "
        "speed of each moment"
    ),
    frozenset(("thrust_fade_time", "thrust_fade_energy")): (
        "with time the loss grows at idle too; with energy it grows only while the motors pull"
    ),
    frozenset(("thrust_fade_time", "thrust_gain")): (
        "a constant gain scales every moment of the trial alike; a fade leaves the start "
        "untouched and grows"
    ),
    frozenset(("thrust_fade_energy", "thrust_gain")): (
        "a constant gain scales every moment of the trial alike; a fade grows with the energy used"
    ),
    frozenset(("thrust_speed_loss", "surge_quadratic_damping")): (
        "a drag acts whatever the command, also when coasting; a thrust loss with speed acts "
        "only while the propellers push"
    ),
    frozenset(("thrust_gain", "surge_quadratic_damping")): (
        "both set the top speed; a gain also changes the acceleration from rest and the turn "
        "rate a thrust difference gives, a drag only the speed"
    ),
    frozenset(("surge_linear_damping", "surge_quadratic_damping")): (
        "a linear drag matters at low speed, a quadratic one at high speed: the speed "
        "profile at several throttles tells them apart"
    ),
    frozenset(("current", "steady_wind")): (
        "a current carries the boat at its own velocity whatever the heading, through the "
        "relative velocity; a wind pushes through the windage with a force that depends on "
        "the heading and on the relative wind"
    ),
    frozenset(("current", "heading_offset")): (
        "a heading offset rotates the measured velocity by a fixed angle in the body frame "
        "(sway proportional to surge); a current adds a fixed world-frame velocity"
    ),
    frozenset(("heading_offset", "compass_thrust_deviation")): (
        "an offset is the same at rest and at full thrust; a deviation from the motors' "
        "currents follows the thrust"
    ),
    frozenset(("current", "compass_thrust_deviation")): (
        "a deviation follows the thrust in the body frame; a current is fixed in the world"
    ),
    frozenset(("yaw_linear_damping", "yaw_speed_damping")): (
        "a constant N_r damps slow and fast turns alike; N_|u|r damps in proportion to speed, "
        "so a spin in place turns freely"
    ),
    frozenset(("yaw_rate_bias", "thrust_asymmetry")): (
        "a gyro bias shows at rest and leaves the heading untouched; a weak thruster turns the "
        "boat in proportion to thrust, heading and all"
    ),
    frozenset(("thrust_asymmetry", "sway_yaw_coupling")): (
        "an asymmetry turns the boat whenever it pulls; a sway-yaw coupling only while it "
        "slips sideways"
    ),
    frozenset(("reverse_thrust_gain", "thrust_asymmetry")): (
        "a reverse gain acts only on a thruster astern, on either side; an asymmetry on one "
        "side, ahead and astern"
    ),
}

# Mechanisms with more than one functional form in the catalog.  Variants of one mechanism are
# not look-alikes of different mechanisms: when they all pass on their own and the data cannot
# tell them apart, the mechanism is accepted in its best variant and its form reported
# undecided (select.py; docs/calibration.md §4).  Every other effect is its own mechanism.
MECHANISMS: dict[str, dict[str, str]] = {
    "yaw_damping": {
        "description": "the hull's resistance to turning (missing yaw damping)",
        "decide": "slow turns and spins in place next to turns at speed: a constant N_r brakes "
        "a spin in place as hard as a turn at speed, a speed-proportional N_|u|r hardly at all",
    },
    "surge_damping": {
        "description": "the hull's resistance in surge (missing surge drag)",
        "decide": "steady speeds at several throttles, slow and fast: a linear drag dominates "
        "at low speed, a quadratic one at high speed",
    },
}


def mechanism(name: str) -> str:
    """The mechanism an effect is a form of (its own name when it is the only form)."""
    e = BY_NAME.get(name)
    return (e.mechanism if e is not None else "") or name


def variants(name: str) -> list[str]:
    """The other catalog effects of ``name``'s mechanism."""
    m = mechanism(name)
    return sorted(e.name for e in CATALOG if e.name != name and mechanism(e.name) == m)


def lookalikes(name: str) -> list[str]:
    return sorted(n for pair in LOOKALIKES for n in pair if name in pair and n != name)


def evidence(a: str, b: str) -> str:
    return LOOKALIKES.get(frozenset((a, b)), "")


def catalog_for(boat: Any, names: list[str] | None = None) -> list[Effect]:
    """The catalog effects that apply to ``boat`` (optionally only ``names``)."""
    if names:
        bad = [n for n in names if n not in BY_NAME]
        if bad:
            raise ValueError(f"unknown effect(s) {bad}; catalog: {sorted(BY_NAME)}")
        effs = [BY_NAME[n] for n in names]
    else:
        effs = list(CATALOG)
    return [e for e in effs if e.applies(boat)]


Active = list[tuple[Effect, np.ndarray]]


def apply_boat(cfg: Any, active: Active) -> Any:
    for e, p in active:
        cfg = e.boat(cfg, p)
    return cfg


def total_latency(active: Active) -> float:
    return float(sum(p[0] for e, p in active if e.shifts_time))


def total_current(active: Active) -> np.ndarray | None:
    cur = [c for e, p in active if (c := e.current(p)) is not None]
    return np.sum(cur, axis=0) if cur else None


def total_wind(active: Active) -> np.ndarray | None:
    w = [c for e, p in active if (c := e.wind(p)) is not None]
    return np.sum(w, axis=0) if w else None


def admissible(cfg: Any) -> list[str]:
    """What makes a boat file physically impossible (empty: admissible): masses and inertias
    > 0, damping diagonals >= 0 and a dissipative linear damping (symmetric part of D_l
    positive semi-definite), motor lags and dead bands >= 0, thrust tables whose forward rows
    push ahead and reverse rows astern."""
    bad = []
    if not cfg.mass.mass > 0:
        bad.append(f"mass {cfg.mass.mass} kg (must be > 0)")
    if any(not i > 0 for i in cfg.mass.inertia_diag):
        bad.append(f"inertia {cfg.mass.inertia_diag} (must be > 0)")
    h = cfg.hydrodynamics
    D = _linear(cfg)
    if np.any(np.diag(D) < 0):
        bad.append(f"linear damping diagonal {np.diag(D).tolist()} (must be >= 0)")
    ev = np.linalg.eigvalsh(0.5 * (D + D.T))
    if ev.min() < -1e-9 * max(1.0, float(np.abs(ev).max())):
        bad.append(f"linear damping not dissipative (eigenvalue {ev.min():.3g} of its symmetric "
                   "part < 0)")  # fmt: skip
    for key in ("quadratic_damping", "speed_damping"):
        if min(getattr(h, key)) < 0:
            bad.append(f"{key} {list(getattr(h, key))} (must be >= 0)")
    for t in cfg.thrusters:
        if t.time_constant < 0 or t.deadband_us < 0:
            bad.append(f"thruster {t.name}: time_constant/deadband_us must be >= 0")
        for pw, th in t.table:
            if (pw - t.neutral_us) * th < 0:
                bad.append(f"thruster {t.name}: row [{pw}, {th}] pushes the wrong way")
                break
    return bad
