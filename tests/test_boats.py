"""The boat files: they load, float at the draft their mass implies, carry the seed's numbers,
map throttle/steering sensibly and fail clearly when wrong."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from wakefield.config.boat import load_boat
from wakefield.config.scenario import Obstacle, PhysicsConfig, StartPose
from wakefield.errors import ConfigError
from wakefield.models.propulsion import Thruster
from wakefield.sim import World

BOATS = Path(__file__).resolve().parents[1] / "boats"
NAMES = sorted(p.stem for p in BOATS.glob("*.yaml"))  # every boat file
# hull + payload, seed §4.1 / Table 2 and §3.4; box_test: the chosen 50 kg; blueboat: the Blue
# Robotics specification with battery
MASS = {"airboat": 12.0, "differential": 12.7, "rudder": 12.7, "sailboat": 39.7, "box_test": 50.0,
        "blueboat": 15.0}  # fmt: skip


def test_every_boat_file_has_its_mass_here() -> None:
    assert set(NAMES) == set(MASS), "a boat file was added: give its mass from its source"


@pytest.mark.parametrize("name", NAMES)
def test_boat_floats_at_the_draft_its_mass_implies(name: str) -> None:
    boat = load_boat(BOATS / f"{name}.yaml")
    assert boat.mass.mass == pytest.approx(MASS[name])
    boat = boat.model_copy(update={"sensors": type(boat.sensors)()})
    with World(PhysicsConfig(dt=0.002)) as w:
        w.add_boat("b", boat, StartPose())
        w.step(500)  # 1 s at rest
        displaced = 1000.0 * w.submerged_volume("b")
    # Archimedes: displaced mass = boat mass; the bound is 1 %, the equilibrium draft is
    # solved to round-off (measured 9e-16)
    assert displaced == pytest.approx(MASS[name], rel=1e-12)


def test_lutra_drag_coefficients_are_quadratic() -> None:
    """Seed Table 2: only u_max = sqrt(T / d) reproduces the measured maximum speeds."""
    for name, pwm, u_meas in (("airboat", 2000, 0.67), ("differential", 1700, 1.41)):
        boat = load_boat(BOATS / f"{name}.yaml")
        thrust = 0.0
        for tc in boat.thrusters:
            t = Thruster(tc, np.zeros(3))
            t.update(pwm, 0.001)
            thrust += t.thrust * math.cos(t.tilt)  # horizontal part
        d = boat.hydrodynamics.quadratic_damping[0]
        assert boat.hydrodynamics.linear_damping[0] == 0.0
        # measured max speed to 2 % (the bound for the field trial)
        assert math.sqrt(thrust / d) == pytest.approx(u_meas, rel=0.02)
        assert thrust / d != pytest.approx(u_meas, rel=0.2)  # the linear law would not


def test_bad_boat_file_names_file_and_key(tmp_path: Path) -> None:
    data = yaml.safe_load((BOATS / "differential.yaml").read_text())
    del data["thrusters"][1]["table"]
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as exc:
        load_boat(f)
    assert exc.value.file == str(f)
    assert exc.value.key == "thrusters[1].table"
    data = yaml.safe_load((BOATS / "rudder.yaml").read_text())
    data["foils"][0]["joint"] = "tiller"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="tiller"):
        load_boat(f)


def _world(names: list[str], dt: float = 0.002, **kw) -> World:
    w = World(PhysicsConfig(dt=dt), **kw)
    for i, n in enumerate(names):
        b = load_boat(BOATS / f"{n}.yaml")
        w.add_boat(n, b, StartPose(x=5.0 * i))
    return w


def test_commands_and_mixers() -> None:
    with _world(["differential", "rudder", "airboat", "sailboat"]) as w:
        with pytest.raises(ValueError, match=r"valid names: \['left', 'right'\]"):
            w.set_command("differential", {"propeller": 1600})
        with pytest.raises(ValueError, match="unknown boat"):
            w.set_command("nope", {})
        # initially neutral
        st = w.boat_state("differential")
        assert st.actuators == {"left": 1500.0, "right": 1500.0}
        # steering > 0 turns to port: the starboard (right) propeller pushes harder
        cmd = w.mix("differential", 0.0, 1.0)
        assert cmd["right"] == pytest.approx(1700.0) and cmd["left"] == pytest.approx(1300.0)
        assert w.mix("differential", 1.0, 0.0) == {"left": 1700.0, "right": 1700.0}
        # rudder boat: the foil model turns a positive rudder angle clockwise (wakefield.models
        # .foils), so a port turn needs a negative angle
        cmd = w.mix("rudder", 1.0, 1.0)
        assert cmd["thruster"] == 1700.0 and cmd["rudder"] == pytest.approx(-math.radians(30))
        # airboat: the stern fan turned to starboard (negative azimuth) pushes the stern to
        # starboard and turns the bow to port
        cmd = w.mix("airboat", 1.0, 1.0)
        assert cmd["fan"] == 2000.0 and cmd["fan_azimuth"] == pytest.approx(-math.radians(45))
        # joint commands are clipped to the joint limits
        w.set_command("rudder", {"rudder": 2.0})
        w.step(1)
        assert w.boat_state("rudder").actuators["rudder"] < math.radians(35.0) + 1e-12


def test_sensors_rates_and_readings() -> None:
    pillar = Obstacle(name="wall", type="box", position=(8.0, 0.0, 0.0), size=(1.0, 10.0, 4.0))
    with _world(["differential"], obstacles=[pillar]) as w:
        w.step(500)  # 1 s
        readings = w.pop_sensor_readings()
    by = {}
    for _boat_id, name, r in readings:
        by.setdefault(name, []).append(r)
    # rates from the boat file: gnss 5 Hz, imu 100 Hz, laser 10 Hz; samples at the first step
    # (t = dt) and at every period up to t = 1 s inclusive: rate + 1
    assert len(by["gnss"]) == 6
    assert len(by["imu"]) == 101
    assert len(by["laser"]) == 11
    acc = np.array([r["accel"] for r in by["imu"]])
    # at rest and level the accelerometer reads +g up (specific force); noise density
    # 2e-3 m/s^2/sqrt(Hz) at 100 Hz -> 0.02 m/s^2 per sample, 0.002 on the mean of 100
    assert acc[:, 2].mean() == pytest.approx(9.81, abs=0.01)
    assert abs(acc[:, 0].mean()) < 0.01
    lat = by["gnss"][-1]["lat_deg"]
    assert lat == pytest.approx(0.0, abs=1e-6)  # origin (0, 0): within 0.1 m
    # the laser at x = 0.3 m sees the wall face at x = 7.5 m straight ahead: 7.2 m
    scan = by["laser"][-1]
    mid = len(scan["ranges"]) // 2
    assert scan["ranges"][mid] == pytest.approx(7.5 - 0.3, abs=0.05)  # noise 1 cm
