"""The seed's field trial (§4.3) and manoeuvres: straight runs from rest to the measured
terminal speeds, the differential boat turning on the spot, the rudder boat turning."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose
from wakefield.models.propulsion import ThrustCurve
from wakefield.models.sensors import SensorsConfig
from wakefield.models.windload import wind_load
from wakefield.sim import World

BOATS = Path(__file__).resolve().parents[1] / "boats"


def _boat(name: str):
    # no battery: the seed's model and the closed forms have none (its sag: test_battery_physics)
    return load_boat(BOATS / f"{name}.yaml").model_copy(
        update={"sensors": SensorsConfig(), "battery": None}
    )


def _run(name: str, cmd: dict, duration: float, dt: float = 0.002, every: float = 0.1):
    with World(PhysicsConfig(dt=dt)) as w:
        w.add_boat("b", _boat(name), StartPose())
        w.set_command("b", cmd)
        rec = []
        for _ in range(round(duration / every)):
            w.step(round(every / dt))
            rec.append(w.boat_state("b"))
        return w.model("b"), rec, w.actuator_state("b")["thrust"]


@pytest.mark.parametrize(
    ("name", "cmd", "u_measured"),
    [
        ("airboat", {"fan": 2000}, 0.67),  # seed §4.3 and Table 2
        ("differential", {"left": 1700, "right": 1700}, 1.41),
    ],
)
def test_field_trial_speed_curve(name: str, cmd: dict, u_measured: float) -> None:
    m, rec, thrust = _run(name, cmd, duration=25.0)
    t = np.array([s.t for s in rec])
    u = np.array([s.nu[0] for s in rec])
    # declared model along x: (m + A11) du/dt = T - d u^2, where d = X_uu plus the air drag of
    # the hull moving through still air (windage: 1/2 rho_a |C_X(0)| A_F, ~0.3 % of X_uu)
    T = sum(thrust[tt.name] * math.cos(tt.tilt) for tt in m.thrusters)
    k_air = abs(wind_load(m.windage, np.array([-1.0, 0.0, 0.0]), 1.0, 1.225)[0])
    d = m.hydro.d_q[0] + k_air
    M = m.mass + m.hydro.M_A[0, 0]
    U = math.sqrt(T / d)
    analytic = U * np.tanh(t * math.sqrt(T * d) / M)  # closed form from rest
    # terminal speed within 2 % of the measured maximum speed (issue): the seed's drag
    # coefficient was chosen to give it, so this reproduces the seed's model
    assert u[-1] == pytest.approx(u_measured, rel=0.02)
    assert u[-1] == pytest.approx(U, rel=1e-3)  # the declared model's sqrt(T/d): measured 1e-4
    # the speed-vs-time curve follows the closed form to 0.3 % of U everywhere (trim and the
    # 15 deg thrust tilt change the draft slightly; measured 0.24 % airboat, 0.03 % Lutra Prop)
    assert np.max(np.abs(u - analytic)) < 0.003 * U
    assert np.all(np.abs([s.nu[1] for s in rec]) < 1e-3)  # straight ahead


def test_thrust_falls_with_advance_speed_to_the_closed_form_terminal_speed() -> None:
    # zero_thrust_speed V0: T = T0 (1 - V_a / V0 sqrt(T_max / T0)) along the thrust line, so the
    # steady state T_h (1 - a U) = d U^2, a = cos(tilt) sqrt(T_max / T0) / V0, is a quadratic in U
    base = _boat("differential")
    V0 = 3.0
    boat = base.model_copy(
        update={
            "thrusters": [t.model_copy(update={"zero_thrust_speed": V0}) for t in base.thrusters],
            "battery": None,
        }
    )  # fmt: skip  (no battery: the law alone)
    with World(PhysicsConfig(dt=0.002)) as w:
        w.add_boat("b", boat, StartPose())
        w.set_command("b", {"left": 1700, "right": 1700})
        w.step(round(40.0 / 0.002))
        m, s, thrust = w.model("b"), w.boat_state("b"), w.actuator_state("b")["thrust"]
    th = m.thrusters[0]
    T0 = thrust[th.name]  # axial, at zero advance speed
    th.thrust = T0  # the model's own factor, checked below at this thrust
    T_h = sum(thrust[t.name] * math.cos(t.tilt) for t in m.thrusters)
    k_air = abs(wind_load(m.windage, np.array([-1.0, 0.0, 0.0]), 1.0, 1.225)[0])
    d = m.hydro.d_q[0] + k_air
    a = math.cos(th.tilt) * math.sqrt(th.t_max / T0) / V0
    U = (-T_h * a + math.sqrt((T_h * a) ** 2 + 4 * d * T_h)) / (2 * d)
    assert s.nu[0] == pytest.approx(U, rel=1e-4)  # measured: 2.5e-5
    assert U < 0.8 * math.sqrt(T_h / d)  # well below the bollard-pull model's 1.41 m/s
    # the factor itself: none when still, none against the thrust's sense, none past V0
    assert th.advance_factor(0.0) == 1.0 and th.advance_factor(-1.0) == 1.0
    assert th.advance_factor(V0 * math.sqrt(T0 / th.t_max)) == pytest.approx(0.0, abs=1e-12)
    assert th.advance_factor(10 * V0) == 0.0


def test_differential_turns_on_the_spot() -> None:
    boat = _boat("differential")
    tc = boat.thrusters[0]
    curve = ThrustCurve(
        tc.table, neutral=tc.neutral_us, deadband=tc.deadband_us,
        reverse_ratio=tc.reverse_ratio, pwm_limits=tc.pwm_limits,
    )  # fmt: skip
    # opposite and equal thrust: forward 1553 on the right (8.23 N, seed Table 3 halved), and
    # the reverse PWM giving the same pull (reverse is 75 % as strong, so about 1416)
    fwd = curve(1553)
    pwms = np.linspace(1300, 1495, 3901)
    rev = float(pwms[np.argmin([abs(curve(p) + fwd) for p in pwms])])
    assert curve(rev) == pytest.approx(-fwd, rel=1e-3)
    m, rec, _ = _run("differential", {"left": rev, "right": 1553}, duration=12.0)
    r = np.array([s.nu[5] for s in rec])
    pos = np.array([s.position[:2] for s in rec])
    # yaw moment of the pair about the CG (the thrust lines are 2 x 0.12 m apart; the table
    # is the horizontal pull), balanced by N_r r + N_rr r^2 at the steady rate
    N = 2 * 0.12 * fwd
    a, b = m.hydro.d_q[5], m.hydro.D_l[5, 5]
    r_ss = (-b + math.sqrt(b * b + 4 * a * N)) / (2 * a)
    # the forces reach the balance: measured 1.7e-4 after 12 s, so 0.2 %
    assert r[-1] == pytest.approx(r_ss, rel=2e-3)
    assert r[-1] > 0  # right pushes ahead, left astern: counter-clockwise, to port
    # on the spot: the body origin circles the CG (4 cm away) and goes nowhere
    assert np.max(np.linalg.norm(pos - pos[0], axis=1)) < 0.1
    turned = np.unwrap([s.rpy[2] for s in rec])[-1]
    assert turned > 2 * math.pi  # more than a full turn in 12 s


def test_rudder_boat_turns_with_the_rudder() -> None:
    results = {}
    for steer in (1.0, -1.0):
        # 5 ms: a steady turn; the stiffest mode (heave, omega = 13 rad/s) has omega dt = 0.07
        with World(PhysicsConfig(dt=0.005)) as w:
            w.add_boat("b", _boat("rudder"), StartPose())
            w.set_command("b", w.mix("b", 1.0, 0.0))
            w.step(2000)  # 10 s straight to speed
            w.set_command("b", w.mix("b", 1.0, steer))
            w.step(4000)  # 20 s with full rudder
            s = w.boat_state("b")
            others = sum(v[5] for k, v in s.forces.items() if k != "foils")
            results[steer] = (s.nu[5], s.forces["foils"][5], others, s)
    r_port, n_rudder, n_others, s = results[1.0]
    # steering > 0 turns to port (counter-clockwise)
    assert r_port > 0.05
    # mirror symmetry of the hull and rudder: the starboard turn is the same (measured
    # exactly; 0.1 %)
    assert results[-1.0][0] == pytest.approx(-r_port, rel=1e-3)
    # steady turn reached: the rudder's yaw moment is balanced by the others (hull damping and
    # Munk moment, windage; the propeller on the centreline gives none), measured 2e-8: 0.1 %
    assert n_rudder == pytest.approx(-n_others, rel=1e-3)
    assert abs(s.forces["propulsion"][5]) < 1e-6
    assert abs(s.forces["hydrodynamics"][5]) > 0.9 * abs(n_rudder)  # mostly hull damping


def test_set_velocity_reads_back_as_nu() -> None:
    """A replay starts a boat mid-manoeuvre: the velocity set is the velocity the state reports."""
    boats = Path(__file__).resolve().parents[1] / "boats"
    world = World(PhysicsConfig(dt=0.01))
    try:
        world.add_boat("b", load_boat(boats / "differential.yaml"), StartPose(yaw_deg=30.0))
        nu = [0.8, -0.2, 0.0, 0.0, 0.0, 0.3]
        world.set_velocity("b", nu)
        np.testing.assert_allclose(world.boat_state("b").nu, nu, atol=1e-9)
        with pytest.raises(ValueError, match="6 finite"):
            world.set_velocity("b", [1.0, 2.0])
    finally:
        world.close()
