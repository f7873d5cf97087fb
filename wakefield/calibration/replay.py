"""Replay logged actuator commands through the in-process simulator (``wakefield.sim.World``).

Open loop: one boat from the measured initial state of a segment to its end.  Sliding windows:
the segment is cut into windows of ``W`` seconds and every window is re-initialised from the
measured state (position, heading, surge, sway, yaw rate), so that position drift does not swamp
the picture (multi-step prediction error).

Every window of every trial, and every *variant* of the model (a candidate effect at several
parameter values: the columns of a finite-difference Jacobian), runs as one boat of ONE world,
each far from the others (calm water and uniform fields make the offset irrelevant); the loop
reads all boats at once through ``World.state()`` arrays and sets their commands at once
(``World.set_commands``); boats of one boat file are added together (``World.add_boats``).
Only ``World``'s public API is used.

Commands are held between log samples (zero-order hold, as the autopilot does); the physics step
is ``dt`` (0.02 s by default: the log is 10 Hz, the hull's planar dynamics are much slower than
that step, and ``PhysicsConfig`` allows it).  With a sensor latency L the boat starts at the true
time t0 - L from the state measured at t0, with the commands of that time, and its output at
t0 - L + k dt_log is compared with the measurement at t0 + k dt_log: every sample of a window is
predicted, whatever L, so every candidate is scored on the same samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wakefield.calibration.effects import (
    Active,
    apply_boat,
    thrust_share,
    total_current,
    total_latency,
    total_wind,
)
from wakefield.calibration.logs import Trial
from wakefield.config.scenario import PhysicsConfig, StartPose

SPACING = 5000.0  # m between the windows' boats
OUT = ("x", "y", "yaw", "u", "v", "r", "sog")


@dataclass(frozen=True)
class Window:
    trial: int  # index into the trial list
    i0: int  # first sample
    i1: int  # one past the last sample


def make_windows(trials: Sequence[Trial], window_s: float | None) -> list[Window]:
    """Windows of ``window_s`` seconds over every usable segment (``None``: open loop, one window
    per segment).  A last piece shorter than half a window is merged into the previous one."""
    out = []
    for k, tr in enumerate(trials):
        for a, b in tr.segments:
            if window_s is None:
                out.append(Window(k, a, b))
                continue
            n = max(2, int(round(window_s / tr.dt)))
            starts = list(range(a, b - 1, n))
            if len(starts) > 1 and b - starts[-1] < n // 2:
                starts.pop()
            for j, s in enumerate(starts):
                e = starts[j + 1] + 1 if j + 1 < len(starts) else b
                out.append(Window(k, s, min(e, b)))
    return out


def _init_value(a: np.ndarray, i: int, default: float = 0.0) -> float:
    """The first finite value at or after ``i`` (a dropout at a window start)."""
    seg = a[i : i + 10]
    ok = np.flatnonzero(np.isfinite(seg))
    return float(seg[ok[0]]) if len(ok) else default


def _initial(d: dict[str, np.ndarray], i0: int) -> dict[str, float]:
    u = _init_value(d["u"], i0, _init_value(d["sog"], i0))
    return {
        "x": _init_value(d["x"], i0),
        "y": _init_value(d["y"], i0),
        "yaw": _init_value(d["yaw"], i0),
        "u": u,
        "v": _init_value(d["v"], i0),
        "r": _init_value(d["r"], i0),
        "sog": _init_value(d["sog"], i0, abs(u)),
    }


def _lag_thrust(model, acts: dict[str, np.ndarray], dt: float, k_end: float) -> dict[str, float]:
    """The thrust each lagged thruster has reached at (fractional) log index ``k_end`` from the
    commands before it (a window starts in mid-manoeuvre, not with the motors at rest)."""
    out = {}
    for th in model.thrusters:
        if th.tau <= 0.0 or th.name not in acts or k_end <= 0:
            continue
        a = 1.0 - math.exp(-dt / th.tau)
        kk = int(math.floor(k_end))
        k0 = max(0, kk - int(10.0 * th.tau / dt) - 1)
        cmd = acts[th.name]
        T = th.curve(float(cmd[k0]))
        for k in range(k0, kk):
            T += (th.curve(float(cmd[k])) - T) * a
        frac = k_end - kk
        if frac > 1e-9 and kk < len(cmd):
            T += (th.curve(float(cmd[kk])) - T) * (1.0 - math.exp(-frac * dt / th.tau))
        out[th.name] = T
    return out


class Counter:
    """Boat-steps simulated (the cost that the vectorised world divides)."""

    boat_steps = 0


def simulate_many(
    boat_cfg,
    trials: Sequence[Trial],
    windows: Sequence[Window],
    variants: Sequence[Active],
    *,
    dt: float = 0.02,
    data: Sequence[dict[str, np.ndarray]] | None = None,
) -> list[list[dict[str, np.ndarray]]]:
    """Replay ``windows`` under every variant (a list of active effects) in one world; per
    variant, per window, what the sensors would report at the window's log samples (same keys
    as ``Trial.data``)."""
    from wakefield.sim.world import World

    if not windows or not variants:
        return [[] for _ in variants]
    data = [tr.data for tr in trials] if data is None else data
    dt_log = round(trials[windows[0].trial].dt, 6)  # the grid's step, free of float noise
    for w in windows:
        if abs(trials[w.trial].dt - dt_log) > 1e-6:
            raise ValueError("all trials of one replay must share the same sample rate")
    n_sub = max(1, int(round(dt_log / dt)))
    dt = min(0.02, round(dt_log / n_sub, 9))
    phys = PhysicsConfig(
        dt=dt,
        field_rate_hz=1.0 / dt_log,
        output_rate_hz=1.0 / dt_log,
        publish_rate_hz=1.0 / dt_log,
        control_rate_hz=1.0 / dt_log,
    )
    nw = len(windows)
    boats: list[tuple[int, int]] = []  # (variant, window) per boat, world order
    phase, start_k = [], []  # physics sub-step of a sample at which commands change; first idx
    cmds: list[dict[str, np.ndarray]] = []
    env_rows: dict[str, list[np.ndarray]] = {"water": [], "wind": []}
    obs: list[tuple[Active, dict]] = []
    pending: list[tuple[object, list]] = []  # (boat file, its boats) in world order
    with World(phys) as world:
        for vi, active in enumerate(variants):
            active = list(active)
            cfg = apply_boat(boat_cfg, active)
            # no simulated sensors, no battery (a log does not say how charged the pack was; a
            # thrust that fades with the charge used is the catalog's thrust_fade_energy)
            upd: dict = {"sensors": type(cfg.sensors)()}
            if "battery" in type(cfg).model_fields:
                upd["battery"] = None
            cfg = cfg.model_copy(update=upd)
            lat = total_latency(active)
            m = int(round(lat / dt))  # the latency in physics steps
            # commands per trial after the actuator effects
            t_acts = []
            for tr in trials:
                a = {k: np.asarray(v, dtype=float) for k, v in tr.actuators.items()}
                for e, p in active:
                    if e.kind == "actuator":
                        a = e.commands(a, dt_log, p, cfg)
                t_acts.append(a)
            cur = total_current(active)
            wnd = total_wind(active)
            for j, w in enumerate(windows):
                tr = trials[w.trial]
                wcfg = cfg
                for e, p in active:
                    if e.per_window:
                        wcfg = e.window_boat(wcfg, p, tr, w.i0)
                s0 = _initial(data[w.trial], w.i0)
                acts = t_acts[w.trial]
                ctx = {
                    "t": tr.t[w.i0 : w.i1],
                    "thrust": thrust_share(boat_cfg, {k: v[w.i0 : w.i1] for k, v in acts.items()}),
                    "meas0": s0,
                }
                for e, p in reversed(active):
                    if e.kind == "sensor":
                        s0 = e.initial(s0, ctx, p)
                bid = f"b{len(boats)}"
                X = len(boats) * SPACING
                if not pending or pending[-1][0] is not wcfg:
                    pending.append((wcfg, []))
                # commands at true time t0 - L: log index i0 - m / n_sub (fractional)
                pending[-1][1].append(
                    (bid, StartPose(x=s0["x"] + X, y=s0["y"], yaw_deg=math.degrees(s0["yaw"])),
                     [s0["u"], s0["v"], 0.0, 0.0, 0.0, s0["r"]], acts, w.i0 - m / n_sub)
                )  # fmt: skip
                boats.append((vi, j))
                phase.append(m % n_sub)
                start_k.append(w.i0 + math.floor(-m / n_sub))
                cmds.append(acts)
                obs.append((active, ctx))
                env_rows["water"].append(np.zeros(3) if cur is None else np.asarray(cur))
                env_rows["wind"].append(np.zeros(3) if wnd is None else np.asarray(wnd))
        for wcfg, group in pending:  # boats of one boat file at once
            nu = np.array([g[2] for g in group])
            world.add_boats([g[0] for g in group], wcfg, [g[1] for g in group], nu=nu)
            for bid, _, _, acts, k_start in group:
                lag = _lag_thrust(world.model(bid), acts, dt_log, k_start)
                if lag:
                    world.set_actuator_state(bid, thrust=lag)
        nb = len(boats)
        any_env = {k: np.any(np.array(v) != 0.0) for k, v in env_rows.items()}
        if any(any_env.values()):
            pts = world.field_points()
            samples = {}
            for kind in ("water", "wind"):
                if not any_env[kind]:
                    continue
                per = len(pts[kind]) // nb  # same boat structure for every boat
                samples[kind] = {"velocity": np.repeat(np.array(env_rows[kind]), per, axis=0)}
            world.set_fields(samples, 0.0)
        lens = np.array([windows[j].i1 - windows[j].i0 for _, j in boats])
        n_max = int(lens.max())
        ids = world.boat_ids
        OUTk = {k: np.full((nb, n_max), np.nan) for k in OUT}
        yaw_prev = np.array([0.0] * nb)
        phases = np.array(phase)
        yaw0 = np.array([obs[b][1]["meas0"]["yaw"] for b in range(nb)])
        offs = np.arange(nb) * SPACING
        # every boat's commands as one (samples, actuators) matrix, shared by the windows of
        # a trial under one variant
        names = list(cmds[0])
        mats: dict[int, np.ndarray] = {}
        for c in cmds:
            if list(c) != names:
                raise ValueError("all trials of one replay must log the same actuators")
            if id(c) not in mats:
                mats[id(c)] = np.column_stack([np.asarray(c[a], dtype=float) for a in names])
        mat_of = [mats[id(c)] for c in cmds]
        last = np.array([len(mm) - 1 for mm in mat_of])
        start_arr = np.array(start_k)

        def command(bs: np.ndarray, k_log: np.ndarray) -> None:
            """Each boat of ``bs`` gets the logged command of its sample ``k_log``."""
            ii = np.clip(k_log, 0, last[bs]).tolist()
            vals = np.array([mat_of[b][i] for b, i in zip(bs.tolist(), ii, strict=True)])
            world.set_commands([ids[b] for b in bs.tolist()], names, vals)

        command(np.arange(nb), start_arr)  # the command in force at each boat's start
        for k in range(n_max):
            st = world.state()
            alive = lens > k
            yw = st.rpy[:, 2]
            if k == 0:
                yw = yw + 2 * math.pi * np.round((yaw0 - yw) / (2 * math.pi))
            else:
                yw = yaw_prev + (yw - yaw_prev + math.pi) % (2 * math.pi) - math.pi
            yaw_prev = yw
            OUTk["x"][alive, k] = st.position[alive, 0] - offs[alive]
            OUTk["y"][alive, k] = st.position[alive, 1]
            OUTk["yaw"][alive, k] = yw[alive]
            OUTk["u"][alive, k] = st.nu[alive, 0]
            OUTk["v"][alive, k] = st.nu[alive, 1]
            OUTk["r"][alive, k] = st.nu[alive, 5]
            OUTk["sog"][alive, k] = np.hypot(
                st.velocity_world[alive, 0], st.velocity_world[alive, 1]
            )
            if k == n_max - 1:
                break
            done = 0
            for s in sorted(set(phases[alive].tolist())):
                if s > done:
                    world.step(s - done)
                    done = s
                bs = np.flatnonzero(alive & (phases == s))
                # phase 0: sample k's command from its first step; phase p: the next
                # sample's command from step p on (the latency's fraction of a sample)
                if len(bs):
                    command(bs, start_arr[bs] + k + (0 if s == 0 else 1))
            world.step(n_sub - done)
            Counter.boat_steps += n_sub * nb
    out: list[list[dict[str, np.ndarray]]] = [[None] * nw for _ in variants]  # type: ignore
    for b, (vi, j) in enumerate(boats):
        n = int(lens[b])
        s = {k: OUTk[k][b, :n].copy() for k in OUT}
        active, ctx = obs[b]
        for e, p in active:
            if e.kind == "sensor":
                s = e.observe(s, ctx, p)
        for k in OUT:  # a diverged replay must look bad, not "not measured"
            s[k][~np.isfinite(s[k])] = 1e3
        out[vi][j] = s
    return out


def simulate(
    boat_cfg,
    trials: Sequence[Trial],
    windows: Sequence[Window],
    active: Active = (),
    *,
    dt: float = 0.02,
    data: list[dict[str, np.ndarray]] | None = None,
) -> list[dict[str, np.ndarray]]:
    """Replay ``windows`` with the effects ``active``; per window the simulated channels at the
    window's log samples (one variant of ``simulate_many``)."""
    return simulate_many(boat_cfg, trials, windows, [list(active)], dt=dt, data=data)[0]


def replay(
    boat_cfg,
    trials: Sequence[Trial],
    windows: Sequence[Window],
    active: Active = (),
    *,
    dt: float = 0.02,
) -> tuple[list[dict[str, np.ndarray]], list[dict[str, np.ndarray]]]:
    """(simulated, measured) per window, ready to compare."""
    sims = simulate(boat_cfg, trials, windows, list(active), dt=dt)
    return sims, [tr.data for tr in trials]
