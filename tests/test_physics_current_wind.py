"""Drift in a uniform current and in a steady wind, against the closed forms of the declared
model (quadratic damping)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose
from wakefield.models.sensors import SensorsConfig
from wakefield.models.windload import steady_drift_speed
from wakefield.sim import World

BOATS = Path(__file__).resolve().parents[1] / "boats"


def uniform(kind: str, pts: np.ndarray, vel) -> dict:
    n = len(pts)
    out = {"velocity": np.tile(np.asarray(vel, dtype=float), (n, 1)), "inside": np.ones(n, bool)}
    if kind == "water":
        out["depth"] = np.full(n, np.inf)
    return out


def drift(boat, *, current=(0.0, 0.0, 0.0), wind=(0.0, 0.0, 0.0), duration, dt=0.005):
    with World(PhysicsConfig(dt=dt)) as w:
        w.add_boat("b", boat, StartPose())
        pts = w.field_points()
        w.set_fields(
            {
                "water": uniform("water", pts["water"], current),
                "wind": uniform("wind", pts["wind"], wind),
            },
            0.0,
        )  # uniform and steady: holding the sample is exact
        rec = []
        for _ in range(round(duration / 0.5)):
            w.step(round(0.5 / dt))
            s = w.boat_state("b")
            rec.append((s.t, *s.velocity_world[:2]))
        return w.model("b"), np.array(rec)


@pytest.mark.parametrize("axis", [0, 1])
def test_boat_drifts_up_to_the_current(axis: int) -> None:
    # windage off: in still air the boat would also feel the air drag of its own motion
    boat = load_boat(BOATS / "differential.yaml").model_copy(
        update={"sensors": SensorsConfig(), "windage": None}
    )
    U = 0.5
    cur = [0.0, 0.0, 0.0]
    cur[axis] = U
    m, r = drift(boat, current=cur, duration=60.0)
    # Fossen's relative-velocity model along one axis, s = U - u:  M ds/dt = -(b s + a s^2),
    # M = m + A; closed form (Riccati) s(t) = (b/a) / ((1 + b / (a U)) exp(b t / M) - 1),
    # which is U / (1 + a U t / M) for b = 0 (pure quadratic)
    a = m.hydro.d_q[axis]
    b = m.hydro.D_l[axis, axis]
    M = m.mass + m.hydro.M_A[axis, axis]
    t, u = r[:, 0], r[:, 1 + axis]
    if b > 0:
        closed = U - (b / a) / ((1 + b / (a * U)) * np.exp(b * t / M) - 1)
    else:
        closed = U - U / (1 + a * U * t / M)
    # 0.2 % of U: the body-frame axes turn slightly (trim, sway-yaw round-off) - nothing else
    # (measured 0.084 %)
    assert np.max(np.abs(u - closed)) < 0.002 * U
    assert u[-1] == pytest.approx(U, rel=0.05)  # >= 0.48 m/s after 60 s: up to the current
    assert np.all(np.abs(r[:, 2 - axis]) < 1e-3)  # and only along the current


@pytest.mark.parametrize("direction", ["surge", "sway"])
def test_wind_drift_balances_water_drag(direction: str) -> None:
    boat = load_boat(BOATS / "differential.yaml").model_copy(update={"sensors": SensorsConfig()})
    # the closed form is for a wind that stays abeam: put the centre of lateral area over the
    # CG (x = -0.04 m), or the beam wind turns the boat (weathervaning, a real effect)
    ref = (boat.mass.cg[0], 0.0, boat.windage.ref_point[2])
    boat = boat.model_copy(update={"windage": boat.windage.model_copy(update={"ref_point": ref})})
    W = 5.0
    wind = (W, 0.0, 0.0) if direction == "surge" else (0.0, W, 0.0)  # from astern / starboard
    m, r = drift(boat, wind=wind, duration=40.0)
    axis = 0 if direction == "surge" else 1
    d = m.hydro.d_q[axis]
    # closed form: k (W - U)^2 = b U + d U^2 with k = 1/2 rho_air |C| A of the windage model
    b = m.hydro.D_l[axis, axis]
    U = steady_drift_speed(
        boat.windage, W, d, direction, d_linear=b, rho_air=1.225, freeboard_ratio=1.0
    )
    # 0.1 %: the approach to U after 40 s and the freeboard change from the wind's heel and
    # trim (measured 3e-5)
    assert r[-1, 1 + axis] == pytest.approx(U, rel=1e-3)
    assert 0.1 < U < 0.5  # a sensible drift for a 5 m/s wind
