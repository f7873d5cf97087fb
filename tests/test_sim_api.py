"""The public API of the simulation core (``wakefield.sim``): placing boats, commands, reset with
a seed, state as arrays, divergence checks.  No test here touches a private attribute."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose, load_scenario
from wakefield.errors import DivergenceError
from wakefield.sim import Simulation, World

ROOT = Path(__file__).resolve().parents[1]
BOATS = ROOT / "boats"


def _demo(duration: float = 2.0) -> Simulation:
    loaded = load_scenario(ROOT / "scenarios" / "demo.yaml").with_overrides(duration=duration)
    return Simulation.from_scenario(loaded, sensors=False)


def test_set_pose_places_the_body_origin_and_keeps_nu() -> None:
    with World(PhysicsConfig(dt=0.002)) as w:
        w.add_boat("b", load_boat(BOATS / "differential.yaml"), StartPose(u=0.5))
        w.set_pose("b", [3.0, -4.0, 0.02], [0.01, -0.02, math.radians(120.0)])
        s = w.boat_state("b")
        np.testing.assert_allclose(s.position, [3.0, -4.0, 0.02], atol=1e-12)
        np.testing.assert_allclose(s.rpy, [0.01, -0.02, math.radians(120.0)], atol=1e-12)
        np.testing.assert_allclose(s.nu, [0.5, 0, 0, 0, 0, 0], atol=1e-12)
        with pytest.raises(ValueError, match="finite"):
            w.set_pose("b", [math.nan, 0.0, 0.0])


def test_state_arrays_match_the_boat_messages() -> None:
    with World(PhysicsConfig(dt=0.002)) as w:
        boat = load_boat(BOATS / "differential.yaml")
        for i in range(3):
            w.add_boat(f"b{i}", boat, StartPose(x=4.0 * i, yaw_deg=40.0 * i, u=0.3 * i))
        w.set_command("b1", {"left": 1700, "right": 1600})
        w.step(200)
        st = w.state()
        assert st.boats == ["b0", "b1", "b2"]
        assert st.t == pytest.approx(0.4)
        for i, bid in enumerate(st.boats):
            s = w.boat_state(bid)
            np.testing.assert_allclose(st.position[i], s.position, atol=1e-12)
            np.testing.assert_allclose(st.nu[i], s.nu, atol=1e-12)
            np.testing.assert_allclose(st.sog[i], s.sog, atol=1e-12)


def test_reset_with_a_seed_reproduces_a_run() -> None:
    """The same seed gives the same trajectory after a reset; another seed gives another sea."""

    def run(sim: Simulation) -> np.ndarray:
        sim.step(1000)
        return sim.state().position.copy()

    with _demo() as sim:
        a = run(sim)
        sim.reset(seed=7)
        b = run(sim)
        sim.reset(seed=42)  # the demo's own seed
        c = run(sim)
        assert sim.t == pytest.approx(1.0)
    np.testing.assert_array_equal(a, c)
    assert np.max(np.abs(a - b)) > 1e-6  # other wave phases and gusts move the boat otherwise


def test_unknown_actuator_is_refused_with_the_valid_names() -> None:
    with _demo() as sim:
        with pytest.raises(ValueError, match=r"unknown actuator.*'left'"):
            sim.command("lutra", {"actuators": {"rudder": 0.1}})
        sim.step(10)  # the refused command changed nothing


def test_divergence_names_the_boat_and_the_quantity() -> None:
    with World(PhysicsConfig(dt=0.002)) as w:
        boat = load_boat(BOATS / "differential.yaml")
        w.add_boat("ok", boat, StartPose())
        w.add_boat("wild", boat, StartPose(x=10.0))
        w.check_divergence()
        w.set_velocity("wild", [80.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        with pytest.raises(DivergenceError, match=r"'wild'.*linear velocity.*> 50"):
            w.check_divergence()
        w.set_velocity("wild", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        w.set_pose("wild", [10.0, 0.0, 35.0])
        with pytest.raises(DivergenceError, match=r"'wild'.*height z"):
            w.check_divergence()


def test_boats_touch_only_within_their_group() -> None:
    """Two boats driven into each other collide when they share a group (an episode) and pass
    through each other when they do not."""
    boat = load_boat(BOATS / "differential.yaml")
    events = {}
    for groups in ((0, 0), (0, 1)):
        with World(PhysicsConfig(dt=0.002)) as w:
            w.add_boat("a", boat, StartPose(x=0.0, u=1.0), group=groups[0])
            w.add_boat("b", boat, StartPose(x=4.0, yaw_deg=180.0, u=1.0), group=groups[1])
            for bid in ("a", "b"):
                w.set_command(bid, {"left": 1700, "right": 1700})
            w.step(2000)  # 4 s: they meet after about 1.4 s
            events[groups] = [e for e in w.pop_events() if e["type"] == "collision"]
            xa = w.boat_state("a").position[0]
    assert len(events[(0, 0)]) >= 1  # head on, same episode
    assert events[(0, 1)] == []  # other episodes: no contact
    assert xa > 4.0  # and boat a went straight through where b was


def test_an_unstable_boat_stops_the_loop_with_its_name(tmp_path: Path) -> None:
    """A boat file whose surge damping makes the explicit step unstable (dt D / (m + A11) >> 2):
    the loop's divergence check names the boat and the quantity instead of running on NaN."""
    import yaml

    raw = yaml.safe_load((BOATS / "differential.yaml").read_text())
    raw["hydrodynamics"]["linear_damping"][0] = 5.0e4
    (tmp_path / "stiff.yaml").write_text(yaml.safe_dump(raw))
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({
        "name": "unstable", "duration": 5.0, "physics": {"dt": 0.01, "field_rate_hz": 20},
        "boats": [{"id": "wobbly", "boat": "stiff.yaml", "start": {"u": 1.0}}],
    }))  # fmt: skip
    with Simulation.from_scenario(load_scenario(tmp_path / "s.yaml")) as sim:
        with pytest.raises(DivergenceError, match=r"'wobbly'.*linear velocity"):
            sim.step(500)
        assert sim.t < 1.0  # caught within a few field steps, not at the end


def _imu_boat(rate_hz: float):
    boat = load_boat(BOATS / "differential.yaml")
    imu = boat.sensors.imu.model_copy(update={"rate_hz": rate_hz})
    return boat.model_copy(update={"sensors": boat.sensors.model_copy(update={"imu": imu})})


@pytest.mark.parametrize("rate_hz", [100.0, 30.0])
def test_imu_samples_on_its_clock_whatever_the_steps_asked(rate_hz: float) -> None:
    """The step kernel records the IMU's samples on its way (it does not stop for them): the
    samples come at the sensor clock's times (the first step at or after k / rate) and are the
    same whether the world is stepped 1 step or 700 steps at a time."""
    reads = {}
    for per_call in (1, 700):
        with World(PhysicsConfig(dt=0.001), seed=3) as w:
            w.add_boat("b", _imu_boat(rate_hz), StartPose(u=0.8, yaw_deg=30.0))
            w.set_command("b", {"left": 1800, "right": 1650})  # turning: rates and accelerations
            for _ in range(2100 // per_call):
                w.step(per_call)
            reads[per_call] = [r for b, name, r in w.pop_sensor_readings() if name == "imu"]
    times = [r["t"] for r in reads[1]]
    # the sensor clock: sample k is taken at the first step n >= 1 with n dt >= k / rate (the
    # world samples after a step: the t = 0 sample comes after the first one)
    expect = [max(1, math.ceil(k / rate_hz / 0.001 - 1e-6)) * 0.001 for k in range(len(times))]
    assert len(times) == math.floor(2.1 * rate_hz) + 1
    np.testing.assert_allclose(times, expect, atol=1e-12)
    assert reads[1] == reads[700]
    # a turning boat: the gyro sees the yaw rate (body z), the accelerometer about +g
    last = reads[1][-1]
    assert abs(last["gyro"][2]) > 0.05
    assert last["accel"][2] == pytest.approx(9.81, abs=0.5)


def test_sensor_models_are_the_boats_own_in_its_file_order() -> None:
    boat = load_boat(BOATS / "differential.yaml")
    declared = [k for k in ("gnss", "imu", "laser") if getattr(boat.sensors, k) is not None]
    with World(PhysicsConfig(dt=0.002)) as w:
        w.add_boat("a", boat, StartPose())
        w.add_boat("b", boat.model_copy(update={"sensors": type(boat.sensors)()}), StartPose())
        assert declared and [k for k, _ in w.sensor_models("a")] == declared
        assert w.sensor_models("b") == []
        with pytest.raises(ValueError, match="unknown boat"):
            w.sensor_models("c")
