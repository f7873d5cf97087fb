"""Still water: rest, draft, heave and roll natural periods and free decay of the box test hull."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose
from wakefield.models.sensors import SensorsConfig
from wakefield.sim import World

BOATS = Path(__file__).resolve().parents[1] / "boats"
RHO, G = 1000.0, 9.81


def _boat(name: str, **hydro):
    b = load_boat(BOATS / f"{name}.yaml")
    b = b.model_copy(update={"sensors": SensorsConfig()})
    if hydro:
        b = b.model_copy(update={"hydrodynamics": b.hydrodynamics.model_copy(update=hydro)})
    return b


def _period_and_peaks(t: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean period from upward zero crossings (linear interpolation) and the positive peaks."""
    up = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    peaks = np.array([x[a:b].max() for a, b in zip(up[:-1], up[1:], strict=True)])
    return float(np.mean(np.diff(tc))), peaks


@pytest.mark.parametrize(
    ("names", "dt"),
    [
        # the case: the default 1 ms step, 60 s
        (["differential"], 0.001),
        # the other boats at 10 ms: at rest the state is an exact equilibrium of the model, so
        # the drift is round-off whatever the step (and 10x cheaper to run)
        (["airboat", "rudder", "sailboat"], 0.01),
    ],
)
def test_boats_at_rest_stay_put(names: list[str], dt: float) -> None:
    """60 s, no inputs, calm: every boat drifts less than 1 mm (issue bound)."""
    with World(PhysicsConfig(dt=dt)) as w:
        for i, n in enumerate(names):
            w.add_boat(n, _boat(n), StartPose(x=10.0 * i, yaw_deg=30.0 * i + 10.0))
        p0 = {n: w.boat_state(n).position.copy() for n in names}
        w.step(round(60.0 / dt))
        for n in names:
            drift = np.linalg.norm(w.boat_state(n).position - p0[n])
            # the rest state is an exact equilibrium of the model: round-off only (measured
            # 4e-14 m; the bound is 1 mm)
            assert drift < 1e-9, f"{n} drifted {drift:.3g} m"


def _box_free_decay(dof: str, steps: int, dt: float = 0.001, **hydro):
    boat = _boat("box_test", **hydro)
    with World(PhysicsConfig(dt=dt)) as w:
        w.add_boat("box", boat, StartPose())
        m = w.model("box")
        st = w.boat_state("box")  # displace the body from its equilibrium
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


def test_box_heave_period_and_decay() -> None:
    m, t, z = _box_free_decay("heave", 3500)
    L, B = 1.0, 0.5
    A33 = m.hydro.M_A[2, 2]
    k = RHO * G * L * B
    T_n = 2 * math.pi * math.sqrt((m.mass + A33) / k)  # T = 2 pi sqrt((m + A33)/(rho g Awp))
    period, peaks = _period_and_peaks(t, z - m.equilibrium[0])
    zeta = m.hydro.D_l[2, 2] / (2 * math.sqrt(k * (m.mass + A33)))
    # the element model is exact for a wall-sided box: against the damped period
    # T_n / sqrt(1 - zeta^2) (0.125 % longer than T_n) the measured error is -0.020 %; 0.1 % is
    # the zero-crossing estimate over 4 cycles sampled at 1 ms (issue: 5 %)
    assert period == pytest.approx(T_n / math.sqrt(1 - zeta**2), rel=1e-3)
    decrement = math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2))
    ratios = peaks[1:] / peaks[:-1]
    assert np.all(ratios < 1)  # free decay: every peak smaller than the last
    # linear damping: log decrement exp(-2 pi zeta / sqrt(1 - zeta^2)) = 0.730 per cycle;
    # measured 5e-5 from it, 0.001 for the peak sampled once per 1 ms step
    assert np.mean(ratios) == pytest.approx(decrement, abs=1e-3)


def test_box_roll_period_and_decay() -> None:
    m, t, phi = _box_free_decay("roll", 4500)
    B, T, KG = 0.5, 0.1, 0.1
    GM = B**2 / (12 * T) + T / 2 - KG  # wall-sided box: BM + KB - KG = 0.1583 m
    V = m.mass / RHO
    I44 = m.inertia[0] + m.hydro.M_A[3, 3]
    T_n = 2 * math.pi * math.sqrt(I44 / (RHO * G * V * GM))
    period, peaks = _period_and_peaks(t, phi)
    zeta = m.hydro.D_l[3, 3] / (2 * math.sqrt(RHO * G * V * GM * I44))
    # exact hydrostatics for a box up to the tan^2 term (0.1 % at 2 deg, less as it decays):
    # against the damped period the measured error is -0.021 %; 0.1 % (issue: 5 %)
    assert period == pytest.approx(T_n / math.sqrt(1 - zeta**2), rel=1e-3)
    assert np.all(peaks[1:] < peaks[:-1])
    decrement = math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2))
    assert np.mean(peaks[1:] / peaks[:-1]) == pytest.approx(decrement, abs=1e-3)


def test_large_added_mass_is_stable() -> None:
    """A33 = 20 m: explicit acceleration feedback would diverge; the mass transformation gives
    the analytic period at 1 ms and at 10 ms."""
    for dt, steps in ((0.001, 6500), (0.01, 650)):
        m, t, z = _box_free_decay(
            "heave", steps, dt=dt, added_mass=(2.5, 10.0, 1000.0, 0.4, 1.0, 1.0),
            linear_damping=(5.0, 10.0, 0.0, 1.37, 5.0, 2.0),
        )  # fmt: skip
        w_n = math.sqrt(RHO * G * 0.5 / (50.0 + 1000.0))
        T_n = 2 * math.pi / w_n
        period, peaks = _period_and_peaks(t, z - m.equilibrium[0])
        # undamped: semi-implicit Euler's own period, cos(w_d dt) = 1 - (w dt)^2 / 2, i.e.
        # T_d / T_n - 1 = -(w dt)^2 / 24 = -1.9e-7 (1 ms) and -1.9e-5 (10 ms); measured to
        # 3e-8, so 1e-7 (the zero-crossing estimate's)
        scheme = w_n * dt / math.acos(1 - (w_n * dt) ** 2 / 2) - 1
        assert period / T_n - 1 == pytest.approx(scheme, abs=1e-7)
        # amplitude kept over two cycles (symplectic integrator, no blow-up): measured 5e-5
        assert np.all(np.abs(peaks / 0.01 - 1) < 1e-4)
