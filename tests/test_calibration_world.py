"""The two batched World calls the calibration's replay uses (``World.add_boats``,
``World.set_commands``): they must give exactly what the one-boat calls give, boat by boat."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose
from wakefield.sim.world import World, _thrust_many

REPO = Path(__file__).resolve().parents[1]
PHYS = PhysicsConfig(
    dt=0.02, field_rate_hz=10, output_rate_hz=10, publish_rate_hz=10, control_rate_hz=10
)


def _boat(name: str):
    b = load_boat(REPO / "boats" / f"{name}.yaml")
    upd: dict = {"sensors": type(b.sensors)()}
    if "battery" in type(b).model_fields:
        upd["battery"] = None
    return b.model_copy(update=upd)


def test_add_boats_is_add_boat_for_each():
    boat = _boat("blueboat")
    rng = np.random.default_rng(3)
    n = 12
    starts = [
        StartPose(x=5000.0 * i + rng.normal(), y=rng.normal(), yaw_deg=rng.uniform(-180, 180),
                  u=rng.uniform(0, 1))
        for i in range(n)
    ]  # fmt: skip
    nu = rng.normal(size=(n, 6)) * [1.0, 0.3, 0.0, 0.0, 0.0, 0.5]
    cmd = rng.uniform(1100, 1900, size=(n, 2))
    with World(PHYS) as a, World(PHYS) as b:
        for i, s in enumerate(starts):
            a.add_boat(f"b{i}", boat, s)
            a.set_velocity(f"b{i}", nu[i])
            a.set_command(f"b{i}", {"left": cmd[i, 0], "right": cmd[i, 1]})
        b.add_boats([f"b{i}" for i in range(n)], boat, starts, nu=nu)
        b.set_commands(b.boat_ids, ["left", "right"], cmd)
        assert a.boat_ids == b.boat_ids
        # the same state arrays: identical but for rounding (place() goes through a
        # quaternion -> rpy -> quaternion round trip that add_boats skips)
        for k, x in a.fleet.arrays.items():
            y = b.fleet.arrays[k]
            assert x.shape == y.shape, k
            assert np.allclose(x, y, rtol=0.0, atol=1e-12), k
        a.step(100)
        b.step(100)
        sa, sb = a.state(), b.state()
        assert np.allclose(sa.position, sb.position, rtol=0, atol=1e-9)
        assert np.allclose(sa.nu, sb.nu, rtol=0, atol=1e-9)
        # each boat has its own commands (the force model is copied, not shared)
        assert [b.model(i).commands for i in b.boat_ids] == [
            a.model(i).commands for i in a.boat_ids
        ]
        with pytest.raises(ValueError, match="exist already"):
            b.add_boats(["b3"], boat, [StartPose()])
        with pytest.raises(ValueError, match=r"\(1, 6\)"):
            b.add_boats(["new"], boat, [StartPose()], nu=np.zeros((2, 6)))


def test_set_commands_is_set_command_for_each():
    for name in ("rudder", "airboat"):  # a thruster and a rudder joint; a fan and a joint
        boat = _boat(name)
        n = 5
        with World(PHYS) as a, World(PHYS) as b:
            for i in range(n):
                a.add_boat(f"b{i}", boat, StartPose(x=5000.0 * i))
            b.add_boats([f"b{i}" for i in range(n)], boat, [StartPose(x=5000.0 * i)
                                                            for i in range(n)])  # fmt: skip
            acts = a.model("b0").actuator_names
            rng = np.random.default_rng(1)
            for _ in range(3):
                vals = np.column_stack([
                    rng.uniform(1000, 2000, n) if x not in a.model("b0").joints
                    else rng.uniform(-1.0, 1.0, n)  # beyond the joint limits: clipped
                    for x in acts
                ])  # fmt: skip
                for i in range(n):
                    a.set_command(f"b{i}", dict(zip(acts, vals[i], strict=True)))
                b.set_commands(b.boat_ids, acts, vals)
                assert np.array_equal(a.fleet.th_target, b.fleet.th_target), name
                assert np.array_equal(a.fleet.jt_target, b.fleet.jt_target), name
                assert all(a.model(i).commands == b.model(i).commands for i in a.boat_ids)
            with pytest.raises(ValueError, match="nope"):
                b.set_commands(["b0"], ["nope"], np.array([[1500.0]]))
            with pytest.raises(ValueError, match="must be"):
                b.set_commands(["b0", "b1"], acts, np.zeros((1, len(acts))))


def test_thrust_of_many_commands_is_the_curve():
    # a table with reverse rows and a dead band (BlueBoat), one mirrored with a reverse ratio
    # (rudder boat), one forward only (airboat): every branch of ThrustCurve
    for name in ("blueboat", "rudder", "airboat"):
        with World(PHYS) as w:
            w.add_boat("b", _boat(name), StartPose())
            for t in w.model("b").thrusters:
                pwm = np.r_[np.linspace(900.0, 2100.0, 241), t.neutral, t.neutral + 10.0]
                ref = np.array([t.curve._eval(float(p)) for p in pwm])
                assert np.array_equal(_thrust_many(t.curve, pwm), ref), (name, t.name)
