"""Physics checks: closed forms of the declared model, on the code paths of tests/test_physics_*.py.

Each check builds a ``wakefield.sim.World`` as its test does, measures, and compares with a
closed form (hydrostatics of a box, Riccati drift, tanh speed curve, moment balances) or the
seed's measured value.
"""

from __future__ import annotations

import math

import numpy as np

from wakefield.validate.core import REPO, Context, Result, check

BOATS = REPO / "boats"
RHO, G = 1000.0, 9.81
T_HYDRO = "tests/test_physics_hydrostatics.py"
T_WAVES = "tests/test_physics_waves.py"
T_DRIFT = "tests/test_physics_current_wind.py"
T_TRIALS = "tests/test_physics_trials.py"
T_COLL = "tests/test_physics_collision.py"


def _boat(name: str, **hydro):
    from wakefield.config.boat import load_boat
    from wakefield.models.sensors import SensorsConfig

    # no battery: the closed forms and the seed's model have none (its sag is checked by
    # tests/test_battery_physics.py)
    b = load_boat(BOATS / f"{name}.yaml").model_copy(
        update={"sensors": SensorsConfig(), "battery": None}
    )
    if hydro:
        b = b.model_copy(update={"hydrodynamics": b.hydrodynamics.model_copy(update=hydro)})
    return b


def _world(dt: float, obstacles=()):
    from wakefield.config.scenario import PhysicsConfig
    from wakefield.sim import World

    return World(PhysicsConfig(dt=dt), list(obstacles))


def _pose(**kw):
    from wakefield.config.scenario import StartPose

    return StartPose(**kw)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ---------------------------------------------------------------------------------- statics
@check("physics", cost=1.5)
def displacement(ctx: Context) -> list[Result]:
    """Displaced mass at rest against the boat's mass, every file in boats/."""
    from wakefield.config.boat import load_boat

    worst, per = 0.0, {}
    files = sorted(BOATS.glob("*.yaml"))
    for f in files:
        b = load_boat(f)
        b = b.model_copy(update={"sensors": type(b.sensors)()})
        with _world(0.002) as w:
            w.add_boat("b", b, _pose())
            w.step(500)
            displaced = RHO * w.submerged_volume("b")
        err = abs(displaced / b.mass.mass - 1.0)
        per[f.name] = err
        worst = max(worst, err)
    return [
        Result(
            "physics.displacement",
            f"displaced mass / boat mass − 1 at rest, worst of the {len(files)} boat files",
            worst,
            "",
            tol=1e-12,
            tol_kind="le",
            fmt=".1e",
            ref_text="Archimedes",
            test="tests/test_boats.py::test_boat_floats_at_the_draft_its_mass_implies",
            details={"per_file": per},
            note="the equilibrium draft is solved to round-off (a few ulps)",
            repro=1e-12,
        )  # fmt: skip
    ]


@check("physics", cost=2.0)
def rest_drift(ctx: Context) -> list[Result]:
    """Drift of every Lutra boat over 60 s at rest in calm water."""
    worst = 0.0
    for names, dt in ((["differential"], 0.001), (["airboat", "rudder", "sailboat"], 0.01)):
        with _world(dt) as w:
            for i, n in enumerate(names):
                w.add_boat(n, _boat(n), _pose(x=10.0 * i, yaw_deg=30.0 * i + 10.0))
            p0 = {n: w.boat_state(n).position.copy() for n in names}
            w.step(round(60.0 / dt))
            for n in names:
                worst = max(worst, float(np.linalg.norm(w.boat_state(n).position - p0[n])))
    return [
        Result(
            "physics.rest_drift",
            "drift at rest over 60 s (differential at 1 ms; airboat, "
            "rudder, sailboat at 10 ms), worst",
            worst,
            "m",
            tol=1e-9,
            tol_kind="le",
            fmt=".1e",
            ref_text="0 (equilibrium)",
            test=f"{T_HYDRO}::test_boats_at_rest_stay_put",
            note="the rest state is an exact equilibrium of the model: round-off only",
            repro=1e-9,
        )  # fmt: skip
    ]


# ------------------------------------------------------------------------- box free decay
def _period_and_peaks(t: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray]:
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    peaks = np.array([x[a:b].max() for a, b in zip(up[:-1], up[1:], strict=True)])
    return float(np.mean(np.diff(tc))), peaks


def _box_free_decay(dof: str, steps: int, dt: float = 0.001, **hydro):
    with _world(dt) as w:
        w.add_boat("box", _boat("box_test", **hydro), _pose())
        m = w.model("box")
        st = w.boat_state("box")
        if dof == "heave":
            w.set_pose("box", st.position + np.array([0.0, 0.0, 0.01]), st.rpy)
        else:
            w.set_pose("box", st.position, [math.radians(2.0), 0.0, 0.0])
        t, x = [], []
        for _ in range(steps):
            w.step(1)
            s = w.boat_state("box")
            t.append(s.t)
            x.append(s.position[2] + m.r_g[2] if dof == "heave" else s.rpy[0])
    return m, np.array(t), np.array(x)


@check("physics", cost=3.0)
def box_free_decay(ctx: Context) -> list[Result]:
    """Box test hull: heave and roll natural periods and free-decay ratios against hydrostatics."""
    out = []
    m, t, z = _box_free_decay("heave", 3500)
    k = RHO * G * 1.0 * 0.5
    M = m.mass + m.hydro.M_A[2, 2]
    T_n = 2 * math.pi * math.sqrt(M / k)
    zeta = m.hydro.D_l[2, 2] / (2 * math.sqrt(k * M))
    T_d = T_n / math.sqrt(1 - zeta**2)
    period, peaks = _period_and_peaks(t, z - m.equilibrium[0])
    dec = math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2))
    heave = (t, z - m.equilibrium[0], T_d, zeta)
    out += [
        Result(
            "physics.box_heave_period", "box hull heave period vs damped 2π√((m+A33)/(ρgA_wp))"
            "/√(1−ζ²)", period / T_d - 1.0, "%", reference=0.0, ref_text=f"T_d = {T_d:.4f} s",
            tol=1e-3, tol_kind="abs", fmt="+.3f", scale=100.0,
            test=f"{T_HYDRO}::test_box_heave_period_and_decay",
            details={"period_s": period, "T_n_s": T_n, "T_d_s": T_d, "zeta": zeta},
            note="0.1 %: the zero-crossing estimate over 4 cycles sampled at 1 ms; the undamped "
            "period is 0.125 % shorter",
        ),
        Result(
            "physics.box_heave_decay", "box heave: mean ratio of successive peaks",
            float(np.mean(peaks[1:] / peaks[:-1])), "", reference=dec,
            ref_text="exp(−2πζ/√(1−ζ²))", tol=0.001, tol_kind="abs", fmt=".4f",
            test=f"{T_HYDRO}::test_box_heave_period_and_decay",
        ),
    ]  # fmt: skip
    m, t, phi = _box_free_decay("roll", 4500)
    B, T, KG = 0.5, 0.1, 0.1
    GM = B**2 / (12 * T) + T / 2 - KG
    V = m.mass / RHO
    I44 = m.inertia[0] + m.hydro.M_A[3, 3]
    T_n = 2 * math.pi * math.sqrt(I44 / (RHO * G * V * GM))
    zeta = m.hydro.D_l[3, 3] / (2 * math.sqrt(RHO * G * V * GM * I44))
    T_d = T_n / math.sqrt(1 - zeta**2)
    period, peaks = _period_and_peaks(t, phi)
    dec = math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2))
    out += [
        Result(
            "physics.box_roll_period", "box hull roll period vs damped 2π√((I44+A44)/(ρgV GM_T))"
            "/√(1−ζ²)", period / T_d - 1.0, "%", reference=0.0, ref_text=f"T_d = {T_d:.4f} s",
            tol=1e-3, tol_kind="abs", fmt="+.3f", scale=100.0,
            test=f"{T_HYDRO}::test_box_roll_period_and_decay",
            details={"period_s": period, "T_n_s": T_n, "T_d_s": T_d, "zeta": zeta, "GM_m": GM},
            note="0.1 %: the crossing estimate and the tan²φ term of the heeled box (0.1 % at "
            "2°, smaller as the roll decays)",
        ),
        Result(
            "physics.box_roll_decay", "box roll: mean ratio of successive peaks",
            float(np.mean(peaks[1:] / peaks[:-1])), "", reference=dec,
            ref_text="exp(−2πζ/√(1−ζ²))", tol=0.001, tol_kind="abs", fmt=".4f",
            test=f"{T_HYDRO}::test_box_roll_period_and_decay",
        ),
    ]  # fmt: skip
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    th, zh, T_d, zeta = heave
    w_n = 2 * math.pi / T_d * math.sqrt(1 - zeta**2)
    ax.plot(th, 1000 * zh, label="simulated heave (mm)")
    ax.plot(th, 1000 * 0.01 * np.exp(-zeta * w_n * th), "k--", lw=1, label="analytic envelope")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=8)
    ax.set_title("Box hull heave free decay")
    fig.tight_layout()
    fig.savefig(ctx.png("box_heave_decay.png"), dpi=100)
    plt.close(fig)
    return out


@check("physics", cost=2.5)
def large_added_mass(ctx: Context) -> list[Result]:
    """Heave with A33 = 20 m keeps the analytic period at 1 ms and 10 ms (no acceleration
    feedback)."""
    out = []
    for dt, steps in ((0.001, 6500), (0.01, 650)):
        m, t, z = _box_free_decay(
            "heave", steps, dt=dt, added_mass=(2.5, 10.0, 1000.0, 0.4, 1.0, 1.0),
            linear_damping=(5.0, 10.0, 0.0, 1.37, 5.0, 2.0),
        )  # fmt: skip
        w_n = math.sqrt(RHO * G * 0.5 / (50.0 + 1000.0))
        T_n = 2 * math.pi / w_n
        # semi-implicit Euler's own period for x'' = -w^2 x: cos(w_d dt) = 1 - (w dt)^2 / 2,
        # T_d / T_n - 1 = w dt / acos(1 - (w dt)^2 / 2) - 1 = -(w dt)^2 / 24 + ...
        scheme = w_n * dt / math.acos(1 - (w_n * dt) ** 2 / 2) - 1.0
        period, peaks = _period_and_peaks(t, z - m.equilibrium[0])
        out.append(
            Result(
                f"physics.large_added_mass_dt{round(dt * 1000)}ms", f"heave period / "
                f"2π√((m+A33)/(ρgA_wp)) − 1 with A33 = 20 m, undamped, dt = {dt * 1000:g} ms",
                period / T_n - 1.0, "", reference=scheme,
                ref_text="semi-implicit Euler's exact period", tol=1e-7, tol_kind="abs",
                fmt="+.3e", test=f"{T_HYDRO}::test_large_added_mass_is_stable",
                details={"T_n_s": T_n, "amplitude_min": float(peaks.min()),
                         "amplitude_max": float(peaks.max())},
                note="an explicit added-mass feedback would diverge at this ratio; the "
                "tolerance is the zero-crossing estimate's",
            )
        )  # fmt: skip
    return out


# ------------------------------------------------------------------------------- waves
def _airy(points: np.ndarray, t: float, a: float, lam: float, heading_deg: float) -> dict:
    k = 2 * math.pi / lam
    w = math.sqrt(G * k)
    d = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
    ph = k * (points[:, :2] @ d) - w * t
    c, s = np.cos(ph), np.sin(ph)
    decay = np.exp(k * np.minimum(points[:, 2], 0.0))
    vel = np.zeros((len(points), 3))
    acc = np.zeros((len(points), 3))
    vel[:, :2] = (a * w * decay * c)[:, None] * d
    vel[:, 2] = a * w * decay * s
    acc[:, :2] = (a * w * w * decay * s)[:, None] * d
    acc[:, 2] = -a * w * w * decay * c
    return {"elevation": a * c, "elevation_rate": a * w * s, "slope": (-a * k * s)[:, None] * d,
            "velocity": vel, "acceleration": acc}  # fmt: skip


def _run_waves(boat, a, lam, dt, every, periods=6):
    from wakefield.models.rigid_body import quat_to_matrix

    T = 2 * math.pi / math.sqrt(G * 2 * math.pi / lam)
    n = round(periods * T / dt / every)
    with _world(dt) as w:
        w.add_boat("b", boat, _pose())
        m = w.model("b")
        z0 = m.equilibrium[0]
        rec = []
        for _ in range(n):
            pts = w.field_points()
            w.set_fields({"waves": _airy(pts["waves"], w.t, a, lam, 180.0)}, w.t)
            w.step(every)
            s = w.boat_state("b")
            cg = s.position + quat_to_matrix(s.quaternion) @ m.r_g
            wave = _airy(cg[None, :], s.t, a, lam, 180.0)
            rec.append((s.t, cg[2] - z0, s.rpy[1], wave["slope"][0, 0]))
    r = np.array(rec)
    return m, r[r[:, 0] > r[-1, 0] - 3 * T]


def _heave_rao(m, lam: float) -> float:
    """The declared model's quasi-linear heave ratio: waterplane average of the wave through
    the 1-DOF heave dynamics (tests/test_physics_waves.py)."""
    k = 2 * math.pi / lam
    w = math.sqrt(G * k)
    A = m.elements.area[: m.n_hull_elements]
    x = m.elements.centers[: m.n_hull_elements, 0]
    avg = abs(np.sum(A * np.exp(1j * k * x))) / A.sum()
    k33 = RHO * G * A.sum()
    M = m.mass + m.hydro.M_A[2, 2]
    return avg * k33 / abs(k33 - M * w * w + 1j * m.hydro.D_l[2, 2] * w)


def _lutra(**hull):
    b = _boat("differential")
    if hull:
        b = b.model_copy(update={"hull": b.hull.model_copy(update=hull)})
    return b


@check("physics", cost=6.0)
def waves_response(ctx: Context) -> list[Result]:
    """Heave and pitch of the Lutra Prop in long (20 m) and short (0.2 m) head waves."""
    a, lam = 0.05, 20.0
    m, r = _run_waves(_lutra(), a, lam, dt=0.002, every=5)
    heave = 0.5 * np.ptp(r[:, 1]) / a
    rao = _heave_rao(m, lam)
    k = 2 * math.pi / lam
    pitch = 0.5 * np.ptp(r[:, 2]) / (a * k)
    corr = float(np.corrcoef(r[:, 2], -r[:, 3])[0, 1])
    a2, lam2 = 0.005, 0.2
    m2, r2 = _run_waves(_lutra(nx=48), a2, lam2, dt=0.001, every=5, periods=10)
    short = 0.5 * np.ptp(r2[:, 1]) / a2
    rao2 = _heave_rao(m2, lam2)
    return [
        Result(
            "physics.heave_long_waves", "heave / wave amplitude in 20 m head waves",
            heave, "", reference=rao, ref_text="model's quasi-linear ratio", tol=0.001,
            tol_kind="rel", fmt=".3f", test=f"{T_WAVES}::test_long_head_waves_carry_the_boat",
            note="0.1 %: surge in the waves shifts the encounter frequency slightly; the "
            "field extrapolation between the 100 Hz samples errs by 0.02 %",
        ),
        Result(
            "physics.pitch_long_waves", "pitch amplitude / wave slope amplitude a·k in 20 m "
            "head waves", pitch, "", reference=1.0, ref_text="long-wave limit", tol=0.03,
            tol_kind="rel", fmt=".3f", test=f"{T_WAVES}::test_long_head_waves_carry_the_boat",
            details={"correlation_with_slope": corr},
            note="3 %: the quasi-static correction of the hull's restoring (BM_L / GM_L) and "
            "the pitch dynamics at this encounter frequency are of that order",
        ),
        Result(
            "physics.pitch_phase_long_waves", "correlation of pitch with −(wave slope under "
            "the CG)", corr, "", tol=0.98, tol_kind="ge", fmt=".4f", ref_text="in phase",
            test=f"{T_WAVES}::test_long_head_waves_carry_the_boat",
        ),
        Result(
            "physics.heave_short_waves", "heave / wave amplitude in 0.2 m head waves "
            "(48 elements)", short, "", reference=rao2, ref_text="model's waterplane average",
            tol=0.01, tol_kind="abs", fmt=".3f",
            test=f"{T_WAVES}::test_short_waves_barely_move_the_boat",
        ),
    ]  # fmt: skip


# --------------------------------------------------------------------- drift in current/wind
def _uniform(kind: str, pts: np.ndarray, vel) -> dict:
    n = len(pts)
    out = {"velocity": np.tile(np.asarray(vel, dtype=float), (n, 1)), "inside": np.ones(n, bool)}
    if kind == "water":
        out["depth"] = np.full(n, np.inf)
    return out


def _drift(boat, *, current=(0.0, 0.0, 0.0), wind=(0.0, 0.0, 0.0), duration, dt=0.005):
    with _world(dt) as w:
        w.add_boat("b", boat, _pose())
        pts = w.field_points()
        w.set_fields({"water": _uniform("water", pts["water"], current),
                      "wind": _uniform("wind", pts["wind"], wind)}, 0.0)  # fmt: skip
        rec = []
        for _ in range(round(duration / 0.5)):
            w.step(round(0.5 / dt))
            s = w.boat_state("b")
            rec.append((s.t, *s.velocity_world[:2]))
        return w.model("b"), np.array(rec)


@check("physics", cost=1.5)
def drift_current(ctx: Context) -> list[Result]:
    """Drift up to a uniform 0.5 m/s current against the Riccati closed form, along x and y."""
    boat = _boat("differential").model_copy(update={"windage": None})
    U = 0.5
    worst = 0.0
    for axis in (0, 1):
        cur = [0.0, 0.0, 0.0]
        cur[axis] = U
        m, r = _drift(boat, current=cur, duration=60.0)
        a, b = m.hydro.d_q[axis], m.hydro.D_l[axis, axis]
        M = m.mass + m.hydro.M_A[axis, axis]
        t, u = r[:, 0], r[:, 1 + axis]
        if b > 0:
            closed = U - (b / a) / ((1 + b / (a * U)) * np.exp(b * t / M) - 1)
        else:
            closed = U - U / (1 + a * U * t / M)
        worst = max(worst, float(np.max(np.abs(u - closed))) / U)
    return [
        Result(
            "physics.drift_current",
            "drift in a 0.5 m/s current: max |u − closed form| / U over 60 s (surge and sway)",
            worst,
            "%",
            tol=0.002,
            tol_kind="le",
            fmt=".3f",
            scale=100.0,
            ref_text="Riccati closed form",
            test=f"{T_DRIFT}::test_boat_drifts_up_to_the_current",
            note="0.2 %: the body axes turn slightly (trim, sway-yaw round-off)",
        )  # fmt: skip
    ]


@check("physics", cost=1.5)
def drift_wind(ctx: Context) -> list[Result]:
    """Drift in a steady 5 m/s wind (astern, abeam) against k (W − U)² = b U + d U²."""
    from wakefield.models.windload import steady_drift_speed

    base = _boat("differential")
    ref = (base.mass.cg[0], 0.0, base.windage.ref_point[2])
    boat = base.model_copy(update={"windage": base.windage.model_copy(update={"ref_point": ref})})
    W = 5.0
    worst, per = 0.0, {}
    for direction, axis, wind in (("surge", 0, (W, 0.0, 0.0)), ("sway", 1, (0.0, W, 0.0))):
        m, r = _drift(boat, wind=wind, duration=40.0)
        U = steady_drift_speed(
            boat.windage, W, m.hydro.d_q[axis], direction, d_linear=m.hydro.D_l[axis, axis],
            rho_air=1.225, freeboard_ratio=1.0,
        )  # fmt: skip
        err = r[-1, 1 + axis] / U - 1.0
        per[direction] = {"U_closed": U, "U_sim": float(r[-1, 1 + axis]), "error": err}
        worst = max(worst, abs(err))
    return [
        Result(
            "physics.drift_wind",
            "drift in a steady 5 m/s wind after 40 s vs the closed form, worst of astern and abeam",
            worst,
            "%",
            tol=0.001,
            tol_kind="le",
            fmt=".3f",
            scale=100.0,
            ref_text="k (W−U)² = b U + d U²",
            details=per,
            test=f"{T_DRIFT}::test_wind_drift_balances_water_drag",
            note="0.1 %: the approach to U after 40 s and the freeboard change from the "
            "wind's heel and trim (measured: 0.003 %)",
        )  # fmt: skip
    ]


# ------------------------------------------------------------------------- field trials
def _run_cmd(name: str, cmd: dict, duration: float, dt: float = 0.002, every: float = 0.1):
    with _world(dt) as w:
        w.add_boat("b", _boat(name), _pose())
        w.set_command("b", cmd)
        rec = []
        for _ in range(round(duration / every)):
            w.step(round(every / dt))
            rec.append(w.boat_state("b"))
        return w.model("b"), rec, w.actuator_state("b")["thrust"]


@check("physics", cost=1.5)
def terminal_speed(ctx: Context) -> list[Result]:
    """Lutra boats from rest at full PWM: terminal speed and speed curve of the seed's model."""
    from wakefield.models.windload import wind_load

    out, curves = [], {}
    for name, cmd, meas, label in (
        ("airboat", {"fan": 2000}, 0.67, "Lutra Airboat, fan PWM 2000"),
        ("differential", {"left": 1700, "right": 1700}, 1.41, "Lutra Prop, PWM 1700"),
    ):
        m, rec, thrust = _run_cmd(name, cmd, duration=25.0)
        t = np.array([s.t for s in rec])
        u = np.array([s.nu[0] for s in rec])
        T = sum(thrust[tt.name] * math.cos(tt.tilt) for tt in m.thrusters)
        d = m.hydro.d_q[0] + abs(wind_load(m.windage, np.array([-1.0, 0.0, 0.0]), 1.0, 1.225)[0])
        M = m.mass + m.hydro.M_A[0, 0]
        U = math.sqrt(T / d)
        closed = U * np.tanh(t * math.sqrt(T * d) / M)
        curves[name] = (t, u, closed)
        out += [
            Result(
                f"physics.terminal_speed_{name}", f"{label}: terminal speed (reproduces the "
                "seed's model)", float(u[-1]), "m/s", reference=meas,
                ref_text="seed's measured maximum; X_uu chosen to give it", tol=0.02,
                tol_kind="rel", fmt=".3f", test=f"{T_TRIALS}::test_field_trial_speed_curve",
                note="the seed's drag coefficient is the one that gives the measured speed: "
                "this row shows the solver reproduces the seed's model, not that the model "
                "matches the boat; a measured speed-time series of the boat would test it",
            ),
            Result(
                f"physics.terminal_speed_{name}_model", f"{label}: terminal speed / √(T/d) − 1 "
                "(the declared model's)", float(u[-1]) / U - 1.0, "%", reference=0.0,
                ref_text=f"U = {U:.4f} m/s", tol=1e-3, tol_kind="abs", fmt="+.3f",
                scale=100.0, test=f"{T_TRIALS}::test_field_trial_speed_curve",
            ),
            Result(
                f"physics.speed_curve_{name}", f"{label}: max |u(t) − U tanh(t√(T d)/(m+A11))|"
                " / U over 25 s", float(np.max(np.abs(u - closed))) / U, "%", tol=0.003,
                tol_kind="le", fmt=".2f", scale=100.0, ref_text="closed form from rest",
                test=f"{T_TRIALS}::test_field_trial_speed_curve",
                note="0.3 %: trim and the 15° thrust tilt change the draft slightly",
            ),
        ]  # fmt: skip
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i, (name, (t, u, closed)) in enumerate(curves.items()):
        ax.plot(t, u, color=f"C{i}", label=f"{name} simulated")
        ax.plot(t, closed, "k--", lw=1, label="closed form" if i == 0 else None)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("surge speed (m/s)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(ctx.png("speed_curves.png"), dpi=100)
    plt.close(fig)
    return out


@check("physics", cost=1.0)
def advance_speed(ctx: Context) -> list[Result]:
    """Thrust falling with advance speed: steady speed against the closed-form root."""
    from wakefield.models.windload import wind_load

    base = _boat("differential")
    V0 = 3.0
    boat = base.model_copy(update={"thrusters": [
        t.model_copy(update={"zero_thrust_speed": V0}) for t in base.thrusters]})  # fmt: skip
    with _world(0.002) as w:
        w.add_boat("b", boat, _pose())
        w.set_command("b", {"left": 1700, "right": 1700})
        w.step(round(40.0 / 0.002))
        m, s, thrust = w.model("b"), w.boat_state("b"), w.actuator_state("b")["thrust"]
    th = m.thrusters[0]
    T0 = thrust[th.name]
    T_h = sum(thrust[t.name] * math.cos(t.tilt) for t in m.thrusters)
    d = m.hydro.d_q[0] + abs(wind_load(m.windage, np.array([-1.0, 0.0, 0.0]), 1.0, 1.225)[0])
    a = math.cos(th.tilt) * math.sqrt(th.t_max / T0) / V0
    U = (-T_h * a + math.sqrt((T_h * a) ** 2 + 4 * d * T_h)) / (2 * d)
    return [
        Result(
            "physics.advance_speed",
            "differential with zero_thrust_speed 3 m/s: steady speed "
            "vs the root of T_h (1 − a U) = d U²",
            float(s.nu[0]) / U - 1.0,
            "",
            reference=0.0,
            ref_text=f"U = {U:.4f} m/s",
            tol=1e-4,
            tol_kind="abs",
            fmt="+.1e",
            test=f"{T_TRIALS}::test_thrust_falls_with_advance_speed_to_the_closed_form_"
            "terminal_speed",
        )  # fmt: skip
    ]


@check("physics", cost=1.5)
def turning(ctx: Context) -> list[Result]:
    """Differential boat turning on the spot and the rudder boat's steady turns."""
    from wakefield.models.propulsion import ThrustCurve

    tc = _boat("differential").thrusters[0]
    curve = ThrustCurve(tc.table, neutral=tc.neutral_us, deadband=tc.deadband_us,
                        reverse_ratio=tc.reverse_ratio, pwm_limits=tc.pwm_limits)  # fmt: skip
    fwd = curve(1553)
    pwms = np.linspace(1300, 1495, 3901)
    rev = float(pwms[np.argmin([abs(curve(p) + fwd) for p in pwms])])
    m, rec, _ = _run_cmd("differential", {"left": rev, "right": 1553}, duration=12.0)
    r = rec[-1].nu[5]
    N = 2 * 0.12 * fwd
    a, b = m.hydro.d_q[5], m.hydro.D_l[5, 5]
    r_ss = (-b + math.sqrt(b * b + 4 * a * N)) / (2 * a)
    res = {}
    for steer in (1.0, -1.0):
        with _world(0.005) as w:
            w.add_boat("b", _boat("rudder"), _pose())
            w.set_command("b", w.mix("b", 1.0, 0.0))
            w.step(2000)
            w.set_command("b", w.mix("b", 1.0, steer))
            w.step(4000)
            s = w.boat_state("b")
            others = sum(v[5] for k, v in s.forces.items() if k != "foils")
            res[steer] = (s.nu[5], s.forces["foils"][5], others)
    r_port, n_rudder, n_others = res[1.0]
    return [
        Result(
            "physics.spin_rate", "differential, opposite equal thrust: steady yaw rate vs "
            "N_r r + N_rr r² = N", r / r_ss - 1.0, "%", reference=0.0,
            ref_text=f"r = {r_ss:.4f} rad/s", tol=0.002, tol_kind="abs", fmt="+.3f",
            scale=100.0, test=f"{T_TRIALS}::test_differential_turns_on_the_spot",
        ),
        Result(
            "physics.rudder_symmetry", "rudder boat: starboard / port steady turn rate − 1",
            -res[-1.0][0] / r_port - 1.0, "%", reference=0.0, ref_text="mirror symmetry",
            tol=0.001, tol_kind="abs", fmt="+.3f", scale=100.0,
            test=f"{T_TRIALS}::test_rudder_boat_turns_with_the_rudder",
        ),
        Result(
            "physics.rudder_balance", "rudder boat steady turn: rudder yaw moment / −(the "
            "others) − 1", n_rudder / -n_others - 1.0, "%", reference=0.0,
            ref_text="moment balance", tol=0.001, tol_kind="abs", fmt="+.3f", scale=100.0,
            test=f"{T_TRIALS}::test_rudder_boat_turns_with_the_rudder",
        ),
    ]  # fmt: skip


# ------------------------------------------------------------------------------ contacts
@check("physics", cost=3.0)
def pillar_impact(ctx: Context) -> list[Result]:
    """A boat at 3 m/s into a pillar: one event, the impulse m·Δv, no tunnelling."""
    from wakefield.config.scenario import Obstacle
    from wakefield.models.rigid_body import quat_to_matrix
    from wakefield.models.windload import wind_load

    boat = _boat("differential")
    R_p, gap, u0 = 0.25, 0.02, 3.0
    bow = 0.5 * boat.hull.length
    x_p = bow + gap + R_p
    pillar = Obstacle(name="pillar", type="cylinder", position=(x_p, 0.0, 0.0), radius=R_p)
    with _world(0.001, [pillar]) as w:
        w.add_boat("b", boat, _pose(u=u0))
        m = w.model("b")
        xs, us = [], []
        for _ in range(1000):
            w.step(1)
            s = w.boat_state("b")
            xs.append((s.position + quat_to_matrix(s.quaternion) @ m.r_g)[0])
            us.append(s.velocity_world[0])
        events = w.pop_events()
    xs, us = np.array(xs), np.array(us)
    d = m.hydro.d_q[0] + abs(wind_load(m.windage, np.array([-1.0, 0, 0]), 1.0, 1.225)[0])
    M = m.mass + m.hydro.M_A[0, 0]
    u_hit = u0 / (1 + d * gap / M)
    i_hit = int(np.argmax(us < 0))
    du = us[i_hit - 5 : i_hit].max() - us[i_hit : i_hit + 5].min()
    ev = events[0] if events else {"impulse": math.nan, "normal_speed": math.nan}
    depth = xs.max() + (bow - m.r_g[0]) - (x_p - R_p)
    with _world(0.001, [_quay(bow)]) as w:
        w.add_boat("b", boat, _pose())
        w.set_command("b", {"left": 1700, "right": 1700})
        w.step(2500)
        quay = w.boat_state("b").forces["contact"][0]
    return [
        Result("physics.pillar_events", "pillar at 3 m/s: collision events reported",
               len(events), "", reference=1.0, ref_text="one contact episode", tol=0.0,
               tol_kind="abs", fmt=".0f", test=f"{T_COLL}::test_pillar_collision_at_3_m_s"),
        Result("physics.pillar_impulse", "pillar at 3 m/s: event impulse / (m_RB Δv) − 1",
               ev["impulse"] / (m.mass * du) - 1.0, "%", reference=0.0,
               ref_text="rigid-body momentum change", tol=0.05, tol_kind="abs", fmt="+.1f",
               scale=100.0, test=f"{T_COLL}::test_pillar_collision_at_3_m_s",
               note="5 %: water and air drag during the contact; the speed is sampled once "
               "per 1 ms step"),
        Result("physics.pillar_speed", "pillar at 3 m/s: approach speed / coasting closed "
               "form − 1", ev["normal_speed"] / u_hit - 1.0, "%", reference=0.0,
               ref_text="u0 / (1 + d·gap / M)", tol=0.01, tol_kind="abs", fmt="+.2f",
               scale=100.0, test=f"{T_COLL}::test_pillar_collision_at_3_m_s"),
        Result("physics.pillar_penetration", "pillar at 3 m/s: deepest bow position inside the "
               "pillar face", float(depth), "m", tol=0.003, tol_kind="le", fmt=".4f",
               ref_text="no tunnelling", test=f"{T_COLL}::test_pillar_collision_at_3_m_s",
               note="3 mm: one 1 ms step of travel at 3 m/s"),
        Result("physics.quay_contact_force", "boat pressed on a quay wall at full thrust: "
               "contact force", float(-quay), "N", reference=22.54,
               ref_text="thrust, seed Table 3", tol=0.02, tol_kind="rel", fmt=".2f",
               test=f"{T_COLL}::test_boat_pressed_on_a_quay_wall_is_reported_as_ongoing"),
    ]  # fmt: skip


def _quay(bow: float):
    from wakefield.config.scenario import Obstacle

    return Obstacle(name="quay", type="box", position=(bow + 0.05 + 0.5, 0.0, 0.0), size=(1, 20, 4))


@check("physics", cost=2.0)
def waves_at_field_rate(ctx: Context) -> list[Result]:
    """The long head wave from the project's wave field at the default 20 Hz field rate."""
    from pathlib import Path

    from wakefield.config.scenario import PhysicsConfig
    from wakefield.fields import waves
    from wakefield.fields.registry import BuildContext
    from wakefield.models.rigid_body import quat_to_matrix

    a, lam = 0.05, 20.0
    period = 2 * math.pi / math.sqrt(G * 2 * math.pi / lam)
    spec = {"type": "regular", "amplitude": a, "period": period, "direction_deg": 180.0}
    field = waves.build([spec], BuildContext(base_dir=Path("."), seed=0))
    cfg = PhysicsConfig(dt=0.002)
    every = cfg.steps_per(cfg.field_rate_hz)
    with _world(cfg.dt) as w:
        w.add_boat("b", _lutra(), _pose())
        m = w.model("b")
        z = []
        for _ in range(round(6 * period / (every * cfg.dt))):
            pts = w.field_points()
            w.set_fields({"waves": field.sample(pts["waves"], w.t)}, w.t)
            w.step(every)
            s = w.boat_state("b")
            z.append((s.t, (s.position + quat_to_matrix(s.quaternion) @ m.r_g)[2]))
    z = np.array(z)
    z = z[z[:, 0] > z[-1, 0] - 3 * period, 1]
    return [
        Result(
            "physics.heave_field_rate",
            "heave / amplitude, 20 m head waves from the wave "
            "field at the default 20 Hz field rate",
            0.5 * float(np.ptp(z)) / a,
            "",
            reference=_heave_rao(m, lam),
            ref_text="model's quasi-linear ratio",
            tol=0.005,
            tol_kind="rel",
            fmt=".3f",
            test=f"{T_WAVES}::test_wave_field_at_the_default_field_rate",
            note="0.5 %: the first-order extrapolation over 50 ms adds up to (ω dt)²/2 = 0.4 %",
        )  # fmt: skip
    ]
