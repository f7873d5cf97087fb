"""The seed's own comparison (USVsim paper, Section 4.3): each Lutra boat starts still and runs
straight at its maximum PWM (2000 airboat, 1700 differential); the speed profile error is
reported as mean absolute error and standard deviation (the seed: 0.0312 / 0.0481 m/s airboat,
0.0507 / 0.0742 m/s differential, field trial vs simulation).

There is no measured Lutra time series here, so the reference is the seed's declared model
itself, solved in closed form: (m + A11) du/dt = T - X_uu u^2 from rest gives
u(t) = U tanh(t sqrt(T X_uu) / (m + A11)), U = sqrt(T / X_uu), with T the thrust table at the
maximum PWM (seed Table 3 / its airboat curve) and X_uu the seed's drag coefficient (Table 2).
The full simulator (buoyancy, trim, tilted thrust, wind load of the hull moving through still
air) is replayed through ``wakefield.calibration.replay`` at dt = 0.01 s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.calibration.logs import Trial
from wakefield.calibration.replay import Window, simulate
from wakefield.config.boat import load_boat

REPO = Path(__file__).resolve().parents[1]


def speed_profile_error(boat_name: str, cmd: dict[str, float], duration: float = 20.0):
    boat = load_boat(REPO / "boats" / f"{boat_name}.yaml")
    t = np.arange(0.0, duration + 1e-9, 0.1)
    n = len(t)
    z = np.zeros(n)
    data = {k: z.copy() for k in ("x", "y", "yaw", "u", "v", "r", "sog")}
    acts = {k: np.full(n, v) for k, v in cmd.items()}
    tr = Trial("seed", "<seed>", t, data, acts, [(0, n)])
    sim = simulate(boat, [tr], [Window(0, 0, n)], [], data=[data])[0]
    m = boat.mass.mass + boat.hydrodynamics.added_mass[0]
    d = boat.hydrodynamics.quadratic_damping[0]
    T = 0.0
    for th in boat.thrusters:
        if th.name in cmd:
            pw = [r[0] for r in th.table]
            T += float(np.interp(cmd[th.name], pw, [r[1] for r in th.table]))
    U = math.sqrt(T / d)
    ref = U * np.tanh(t * math.sqrt(T * d) / m)
    err = sim["sog"] - ref
    return float(np.mean(np.abs(err))), float(np.std(err)), U, float(sim["sog"][-1])


def test_differential_speed_profile():
    mae, std, U, u_end = speed_profile_error("differential", {"left": 1700.0, "right": 1700.0})
    # seed Table 2: 1.41 m/s maximum speed; the simulated boat must reach it within 2 %
    assert U == pytest.approx(1.41, rel=0.01)
    assert u_end == pytest.approx(U, rel=0.02)
    # the simulator against its own declared model: measured 0.0013 / 0.0008 m/s, far under the
    # seed's field-trial error (0.0507 m/s); the remainder is the heave/trim transient at the
    # start and the hull's wind load; 0.005 m/s leaves room for integrator changes, not for a
    # wrong drag law or thrust (a 5 % thrust error alone gives ~0.02 m/s)
    assert mae < 0.005 and std < 0.005, (mae, std)


def test_airboat_speed_profile():
    mae, std, U, u_end = speed_profile_error("airboat", {"fan": 2000.0, "fan_azimuth": 0.0})
    assert U == pytest.approx(0.673, rel=0.01)  # seed: sqrt(3.13 / 6.9)
    # the hull's wind load (moving through still air) lowers the top speed a little: <= 5 %
    assert 0.95 * U <= u_end <= 1.01 * U, (u_end, U)
    assert mae < 0.005 and std < 0.005, (mae, std)  # measured 0.0017 / 0.0008 m/s
