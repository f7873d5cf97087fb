"""Unit checks of the numpy force models against closed forms (no time stepping)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wakefield.config.boat import ThrusterConfig
from wakefield.models.buoyancy import BuoyancyElements, equilibrium, hull_grid
from wakefield.models.hydrodynamics import Hydrodynamics
from wakefield.models.propulsion import ThrustCurve, Thruster
from wakefield.models.rigid_body import (
    M_RB,
    Rzyx,
    coriolis_force,
    coriolis_from_mass,
    matrix_to_rpy,
    quat_to_matrix,
    rpy_to_quat,
)

RHO, G = 1000.0, 9.81


def test_rotations_agree() -> None:
    rpy = (0.3, -0.2, 2.5)
    R1 = Rzyx(*rpy)
    R2 = quat_to_matrix(rpy_to_quat(*rpy))
    assert np.allclose(R1, R2, atol=1e-12)  # two forms of one rotation: round-off only
    assert np.allclose(matrix_to_rpy(R1), rpy, atol=1e-12)
    assert np.allclose(R1.T @ R1, np.eye(3), atol=1e-12)


def test_mass_matrix_parallel_axis() -> None:
    m, r = 10.0, np.array([0.1, -0.2, 0.3])
    M = M_RB(m, r, np.diag([1.0, 2.0, 3.0]))
    # Fossen eq. 3.44: the inertia about the origin is I_g + m (|r|^2 I - r r^T) (Steiner)
    steiner = np.diag([1.0, 2.0, 3.0]) + m * (r @ r * np.eye(3) - np.outer(r, r))
    assert np.allclose(M[3:, 3:], steiner, atol=1e-12)
    assert np.allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_added_mass_coriolis_does_no_work() -> None:
    rng = np.random.default_rng(1)
    A = rng.normal(size=(6, 6))
    M_A = A @ A.T
    nu = rng.normal(size=6)
    C = coriolis_from_mass(M_A, nu)
    assert np.allclose(C, -C.T, atol=1e-12)  # skew-symmetric (Fossen 2021 Thm 3.2)
    assert abs(nu @ coriolis_force(M_A, nu)) < 1e-10  # nu^T C nu = 0: no power
    assert np.allclose(C @ nu, coriolis_force(M_A, nu), atol=1e-12)
    # Munk moment of a slender body, diagonal M_A: N = -(A22 - A11) u v in Fossen's FRD axes;
    # in FLU the yaw axis and v both flip, so the sign of N = -(C_A nu)_6 is the same
    h = Hydrodynamics([1.0, 5.0, 0, 0, 0, 0], [0] * 6, [0] * 6)
    u, v = 2.0, 0.5
    assert h.coriolis(np.array([u, v, 0, 0, 0, 0]))[5] == pytest.approx(-(5.0 - 1.0) * u * v)


def test_quadratic_damping_law() -> None:
    h = Hydrodynamics([0] * 6, [0] * 6, [11.33, 15.7, 0, 0, 0, 2.0])
    tau = h.damping(np.array([1.41, -0.2, 0, 0, 0, 0.5]))
    assert tau[0] == pytest.approx(-11.33 * 1.41**2)  # X = -X_uu |u| u
    assert tau[1] == pytest.approx(15.7 * 0.04)
    assert tau[5] == pytest.approx(-2.0 * 0.25)


def test_speed_damping_grows_with_forward_speed() -> None:
    # N = -(N_r + N_|u|r |u|) r: a yaw damping that is lift, proportional to the speed (and the
    # same for Y_|u|v); the per-element fast path of tau() agrees with the matrix form
    h = Hydrodynamics([1.5, 3.0, 15, 0.5, 1.3, 0.7], [0, 30, 0, 0, 0, 8], [11.4, 40, 0, 0, 0, 5],
                      [0, 12.0, 0, 0, 0, 6.0])  # fmt: skip
    for u in (0.0, 1.0, -2.5):
        nu = np.array([u, 0.3, 0.0, 0.0, 0.0, -0.4])
        tau = h.damping(nu)
        assert tau[5] == pytest.approx(-(8 + 6.0 * abs(u)) * -0.4 + 5 * 0.16)  # r < 0
        assert tau[1] == pytest.approx(-(30 + 12.0 * abs(u)) * 0.3 - 40 * 0.09)
        assert tau[0] == pytest.approx(-11.4 * abs(u) * u)  # no surge entry: d_s[0] = 0
        np.testing.assert_allclose(h.tau(nu), h.coriolis(nu) + tau, rtol=1e-12, atol=1e-12)


def test_thrust_table_deadband_and_reverse() -> None:
    c = ThrustCurve(
        [[1500, 0.0], [1553, 8.23], [1600, 8.965], [1700, 11.27]],
        deadband=5,
        reverse_ratio=0.75,
        pwm_limits=(1300, 1700),
    )
    assert c(1700) == pytest.approx(11.27)  # a table point is returned exactly
    assert c(1650) == pytest.approx(0.5 * (8.965 + 11.27))  # linear interpolation
    assert c(1504) == 0.0  # inside the dead band
    assert c(1400) == pytest.approx(-0.75 * c(1600))  # asymmetric reverse branch
    assert c(1800) == pytest.approx(11.27)  # clipped to the PWM limits


def _thruster(**kw) -> Thruster:
    base = dict(name="t", position=(-0.45, 0.12, -0.05), table=[[1500, 0.0], [1700, 11.27]])
    base.update(kw)
    return Thruster(ThrusterConfig(**base), np.zeros(3))


def test_tilted_thruster_keeps_measured_horizontal_thrust() -> None:
    t = _thruster(tilt_deg=15.0, table_is_horizontal=True)
    t.update(1700, 0.001)
    f = t.force(0.0, immersion=1.0)
    assert f[0] == pytest.approx(11.27)  # the table is the measured horizontal pull
    assert f[2] == pytest.approx(11.27 * math.tan(math.radians(15.0)))  # tilt adds lift
    assert f[1] == pytest.approx(0.0, abs=1e-12)


def test_motor_lag_is_first_order() -> None:
    t = _thruster(time_constant=0.2)
    dt = 0.001
    for _ in range(200):  # one time constant
        t.update(1700, dt)
    assert t.thrust == pytest.approx(11.27 * (1 - math.exp(-1.0)), rel=1e-9)  # exact stepping


def test_emergence_cuts_thrust() -> None:
    prop = _thruster(radius=0.03)
    fan = _thruster(medium="air", radius=0.1)
    assert prop.immersion_factor(0.05) == 1.0  # well under the surface
    assert prop.immersion_factor(-0.03) == 0.0  # centre a radius above the surface: out
    assert prop.immersion_factor(0.0) == pytest.approx(0.5)
    assert fan.immersion_factor(-0.2) == 1.0  # fan in the air
    assert fan.immersion_factor(0.1) == 0.0  # fan dipped in a wave


def test_azimuth_joint_turns_thrust() -> None:
    t = _thruster(azimuth_joint="az")
    d = t.direction(math.radians(30))
    assert np.allclose(d, [math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])


@pytest.mark.parametrize("ny", [1, 10])
def test_box_restoring_moment_matches_metacentric_height(ny: int) -> None:
    """Heeled box: K = rho g V GM_T sin(phi), GM_T = B^2 / (12 T) + T/2 - KG (wall-sided)."""
    L, B, H, KG, m = 1.0, 0.5, 0.3, 0.1, 50.0
    c, s = hull_grid(L, B, H, 10, ny)
    el = BuoyancyElements(c, s, [0.0, 0.0, KG])
    z, _, _ = equilibrium(el, m, G, RHO)
    T = m / (RHO * L * B)
    phi = math.radians(2.0)
    R = Rzyx(phi, 0.0, 0.0)
    # heave the box so the volume stays m / rho (wall-sided: no change at small angles)
    wb, vol, _ = el.wrench(R, np.array([0.0, 0.0, z]), np.zeros(el.n), np.zeros((el.n, 2)), RHO * G)
    GM = B**2 / (12 * T) + T / 2 - KG
    # the moment about the CG of the (vertical) buoyancy, world x component
    K = (R @ wb[3:])[0]
    expected = -RHO * G * (m / RHO) * GM * math.sin(phi)
    # wall-sided formula has a tan^2 term: GM (1 + BM/(2 GM) tan^2 phi) -> 0.08 % at 2 deg;
    # the element model is exact for a box otherwise, so 0.5 % covers it for any ny
    assert K == pytest.approx(expected, rel=5e-3)
    assert vol.sum() == pytest.approx(m / RHO, rel=1e-9)


def test_equilibrium_draft_of_box() -> None:
    c, s = hull_grid(1.0, 0.5, 0.3, 4, 4)
    el = BuoyancyElements(c, s, [0.0, 0.0, 0.1])
    z, phi, theta = equilibrium(el, 50.0, G, RHO)
    # draft m / (rho L B) = 0.1 m, so the CG (0.1 m above the keel) sits at the waterline
    assert z == pytest.approx(0.0, abs=1e-9)
    assert abs(phi) < 1e-9 and abs(theta) < 1e-9


def test_sinking_boat_is_refused() -> None:
    c, s = hull_grid(1.0, 0.5, 0.1, 2, 2)
    el = BuoyancyElements(c, s, [0.0, 0.0, 0.05])
    with pytest.raises(ValueError, match="sinks"):
        equilibrium(el, 60.0, G, RHO)


def test_propellers_out_of_the_water_give_no_thrust() -> None:
    from pathlib import Path

    from wakefield.config.boat import load_boat
    from wakefield.models.boat import BoatModel

    boat = load_boat(Path(__file__).resolve().parents[1] / "boats" / "differential.yaml")
    m = BoatModel(boat)
    z, phi, theta = m.equilibrium
    R = Rzyx(phi, theta, 0.0)
    p_g = np.array([0.0, 0.0, z])
    m.set_command({"left": 1700, "right": 1700})
    env = m.calm()
    m.wrench(R, p_g, np.zeros(3), np.zeros(3), env, 0.001)
    assert m.last_forces["propulsion"][0] == pytest.approx(22.54)  # seed Table 3, both props
    # a wave trough 0.3 m deep under the stern: the propellers (7.7 cm under the still
    # waterline) are in the air
    env.eta_thrusters = np.full(2, -0.3)
    m.wrench(R, p_g, np.zeros(3), np.zeros(3), env, 0.001)
    assert np.all(m.last_forces["propulsion"] == 0.0)
