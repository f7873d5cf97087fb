"""Boat shapes from validated boat files, and the actuator arrows drawn from them."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")

import rerun as rr  # noqa: E402

from gateways.rerun.readback import read_columns  # noqa: E402
from gateways.rerun.shapes import load_boat_shape, planned_path  # noqa: E402
from gateways.rerun.viewer import WorldLogger  # noqa: E402
from wakefield.config.scenario import load_scenario  # noqa: E402

RUDDER_BOAT = """
name: rudderboat
hull: {length: 2.0, beam: 0.8, height: 0.4, x_center: 0.1, z_bottom: -0.2,
       extra_elements: [{name: keel, center: [0.0, 0.0, -0.35], size: [0.6, 0.1, 0.3]}]}
mass: {mass: 80.0, inertia: [4.0, 20.0, 20.0]}
thrusters:
  - {name: main, position: [-0.9, 0.0, -0.1], table: [[1500, 0.0], [1900, 30.0]]}
joints:
  - {name: rudder}
foils:
  - {name: blade, kind: rudder, position: [-1.0, 0.0, -0.15], area: 0.02, joint: rudder}
mixer: {type: rudder, thrusters: [main], joint: rudder}
sensors:
  laser: {name: scan, n_rays: 3, fov_deg: 90, position: [0.5, 0.0, 0.3], yaw_deg: 90}
"""


def test_validated_boat_file_gives_hull_elements_and_mounts(tmp_path):
    (tmp_path / "boat.yaml").write_text(RUDDER_BOAT)
    shape = load_boat_shape(tmp_path / "boat.yaml")
    assert shape.name == "rudderboat"
    # hull box: centre (x_center, 0, z_bottom + height / 2) = (0.1, 0, 0.0); keel element as given
    assert shape.hulls[0].center == pytest.approx((0.1, 0.0, 0.0))
    assert shape.hulls[0].size == pytest.approx((2.0, 0.8, 0.4))
    assert shape.hulls[1].center == pytest.approx((0.0, 0.0, -0.35))
    assert shape.length == pytest.approx(2.0) and shape.width == pytest.approx(0.8)
    assert shape.mount("main") == (-0.9, 0.0, -0.1)
    assert shape.mount("rudder") == (-1.0, 0.0, -0.15)  # the joint sits where its foil is
    assert shape.kind_of("main") == "thruster" and shape.kind_of("rudder") == "rudder"


def test_actuator_arrows_follow_pwm_and_rudder_angle(tmp_path):
    (tmp_path / "boat.yaml").write_text(RUDDER_BOAT)
    (tmp_path / "s.yaml").write_text("name: s\nboats: [{id: r1, boat: boat.yaml}]\n")
    loaded = load_scenario(tmp_path / "s.yaml")
    rec = rr.RecordingStream("wakefield-test")
    rec.save(tmp_path / "a.rrd")
    logger = WorldLogger(rec, loaded, shapes={"r1": load_boat_shape(tmp_path / "boat.yaml")})
    logger.log_static()
    state = {
        "boat": "r1",
        "t": 0.0,
        "position": [1.0, 2.0, 0.0],
        "quaternion": [0.0, 0.0, 0.0, 1.0],
        "rpy": [0.0, 0.0, 0.0],
        "velocity_world": [1.0, 0.0, 0.0],
        "sog": 1.0,
        "actuators": {"main": 1700.0, "rudder": 0.3},
    }
    assert logger.on_state(state)
    logger.flush()
    rec.flush()
    rec.disconnect()
    o = np.asarray(
        read_columns(tmp_path / "a.rrd", "/world/boats/r1/actuators", "Arrows3D:origins")["value"][
            0
        ]
    )
    v = np.asarray(
        read_columns(tmp_path / "a.rrd", "/world/boats/r1/actuators", "Arrows3D:vectors")["value"][
            0
        ]
    )
    scale = 0.5 * 2.0  # half a boat length per full command
    # thruster: 200 us above neutral of +-400 us full scale -> half of `scale`, along body x
    np.testing.assert_allclose(o[0], [-0.9, 0.0, -0.1], atol=1e-6)
    np.testing.assert_allclose(v[0], [0.5 * scale, 0.0, 0.0], atol=1e-6)
    # rudder at +0.3 rad (trailing edge to port turns the boat to port): blade trails aft
    np.testing.assert_allclose(o[1], [-1.0, 0.0, -0.15], atol=1e-6)
    np.testing.assert_allclose(
        v[1], [-scale * math.cos(0.3), -scale * math.sin(0.3), 0.0], atol=1e-6
    )


def test_planned_path_starts_at_the_start_and_closes_a_loop():
    p = planned_path((1.0, 2.0), [(5, 2), (5, 6)], loop=True)
    np.testing.assert_array_equal(p, [[1, 2], [5, 2], [5, 6], [5, 2]])
    assert planned_path((0.0, 0.0), [(3, 4)], loop=True).shape == (2, 2)  # one point: no loop


def test_laser_points_are_placed_at_the_sensor_mount(tmp_path):
    (tmp_path / "boat.yaml").write_text(RUDDER_BOAT)
    (tmp_path / "s.yaml").write_text("name: s\nboats: [{id: r1, boat: boat.yaml}]\n")
    rec = rr.RecordingStream("wakefield-test")
    rec.save(tmp_path / "l.rrd")
    logger = WorldLogger(rec, load_scenario(tmp_path / "s.yaml"),
                         shapes={"r1": load_boat_shape(tmp_path / "boat.yaml")})  # fmt: skip
    # 3 rays over 90 deg of a scanner looking to port (yaw 90 deg); the middle ray: no return
    scan = {"t": 0.5, "angle_min": -math.pi / 4, "angle_increment": math.pi / 4,
            "ranges": [2.0, None, 4.0]}  # fmt: skip
    assert logger.on_laser("r1", "scan", scan) == 2
    logger.flush()
    rec.flush()
    rec.disconnect()
    p = np.asarray(read_columns(tmp_path / "l.rrd", "/world/boats/r1/laser/scan",
                                "Points3D:positions")["value"][0])  # fmt: skip
    c = math.sqrt(0.5)
    # ray at 90 - 45 = 45 deg and at 90 + 45 = 135 deg, from the mount (0.5, 0, 0.3)
    np.testing.assert_allclose(p, [[0.5 + 2 * c, 2 * c, 0.3], [0.5 - 4 * c, 4 * c, 0.3]], atol=1e-6)
