"""A boat at 3 m/s into a bridge pillar: the contact is detected, reported once with its impulse,
the boat bounces and does not tunnel through."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import Obstacle, PhysicsConfig, StartPose
from wakefield.models.rigid_body import quat_to_matrix
from wakefield.models.sensors import SensorsConfig
from wakefield.models.windload import wind_load
from wakefield.sim import World

BOATS = Path(__file__).resolve().parents[1] / "boats"


def test_pillar_collision_at_3_m_s() -> None:
    boat = load_boat(BOATS / "differential.yaml").model_copy(update={"sensors": SensorsConfig()})
    R_p, gap, u0 = 0.25, 0.02, 3.0
    bow = 0.5 * boat.hull.length  # bow of the collision box, body x
    x_p = bow + gap + R_p
    pillar = Obstacle(name="pillar", type="cylinder", position=(x_p, 0.0, 0.0), radius=R_p)
    with World(PhysicsConfig(dt=0.001), [pillar]) as w:
        w.add_boat("b", boat, StartPose(u=u0))
        m = w.model("b")
        xs, us = [], []
        for _ in range(1000):  # 1 s
            w.step(1)
            s = w.boat_state("b")
            cg = s.position + quat_to_matrix(s.quaternion) @ m.r_g
            xs.append(cg[0])
            us.append(s.velocity_world[0])
        events = w.pop_events()
    xs, us = np.array(xs), np.array(us)
    assert len(events) == 1  # one event per contact episode, not one per step
    ev = events[0]
    assert ev["type"] == "collision" and ev["boat"] == "b" and ev["obstacle"] == "pillar"
    # it hits the pillar face at x_p - R_p on the centreline
    assert ev["position"][0] == pytest.approx(x_p - R_p, abs=0.01)
    assert abs(ev["position"][1]) < 0.01
    # the speed at contact: the closed form of the coasting boat over the 2 cm gap,
    # u = u0 / (1 + d u0 t / M), t ~ gap / u0; 1 % for the speed sampled at the first contact
    # step (one 1 ms step of travel is 1 % of the gap's time; measured -0.08 %)
    d = m.hydro.d_q[0] + abs(wind_load(m.windage, np.array([-1.0, 0, 0]), 1.0, 1.225)[0])
    M = m.mass + m.hydro.M_A[0, 0]
    u_hit = u0 / (1 + d * u0 * (gap / u0) / M)
    assert ev["normal_speed"] == pytest.approx(u_hit, rel=0.01)
    # the impulse is the rigid-body momentum change (contacts see M_RB, not M_RB + M_A): 5 %
    # covers the water and air drag during the contact and the speed sampled once per step
    # (measured -2.2 %)
    i_hit = int(np.argmax(us < 0))
    du = us[i_hit - 5 : i_hit].max() - us[i_hit : i_hit + 5].min()
    assert ev["impulse"] == pytest.approx(m.mass * du, rel=0.05)
    assert us[i_hit + 5] < 0  # it bounces back
    # no tunnelling: the bow never goes more than one 1 ms step of travel (3 mm) into the
    # pillar (measured 0.8 mm)
    bow_cg = bow - m.r_g[0]
    assert xs.max() + bow_cg < x_p - R_p + 0.003
    assert xs[-1] < xs.max()


def test_boat_pressed_on_a_quay_wall_is_reported_as_ongoing() -> None:
    boat = load_boat(BOATS / "differential.yaml").model_copy(update={"sensors": SensorsConfig()})
    bow = 0.5 * boat.hull.length
    wall = Obstacle(name="quay", type="box", position=(bow + 0.05 + 0.5, 0.0, 0.0), size=(1, 20, 4))
    with World(PhysicsConfig(dt=0.001), [wall]) as w:
        w.add_boat("b", boat, StartPose())
        w.set_command("b", {"left": 1700, "right": 1700})
        w.step(2500)  # reaches the wall after ~0.3 s, then stays pressed on it
        events = w.pop_events()
        s = w.boat_state("b")
    # a bounce or two (restitution) before it settles, then one ongoing contact: a handful of
    # events for 2500 steps in contact, not one per step
    assert 1 <= len(events) <= 3
    assert all(e["obstacle"] == "quay" for e in events)
    assert [e.get("ongoing", False) for e in events].count(True) == 1
    assert events[-1]["ongoing"]
    # pressed on the wall: the contact force balances the thrust (22.54 N, seed Table 3) to 2 %
    # (the boat is at rest, so no drag)
    assert -s.forces["contact"][0] == pytest.approx(22.54, rel=0.02)
    assert abs(s.nu[0]) < 1e-3


def _scan(w: World, boat_id: str) -> list:
    """The last laser scan of ``boat_id`` after 0.1 s more."""
    w.step(100)
    scans = [r for b, name, r in w.pop_sensor_readings() if b == boat_id and name == "laser"]
    return scans[-1]["ranges"]


def test_laser_sees_the_boats_of_its_episode_and_no_ghost() -> None:
    # boat "a" looks east along its centreline at hull height; boat "b" lies 6 m ahead, level,
    # heading east: the ray meets b's collision box at its stern face
    from wakefield.models.sensors import LaserConfig

    las = LaserConfig(n_rays=1, noise_std=0.0, position=(0.3, 0.0, 0.0), range_max=30.0)
    seeing = load_boat(BOATS / "differential.yaml").model_copy(
        update={"sensors": SensorsConfig(laser=las)}
    )
    blind = load_boat(BOATS / "differential.yaml").model_copy(update={"sensors": SensorsConfig()})
    with World(PhysicsConfig(dt=0.001)) as w:
        w.add_boat("a", seeing, StartPose())
        w.add_boat("b", blind, StartPose(x=6.0))
        w.add_boat("c", blind, StartPose(x=3.0), group=1)  # another episode, in the way
        m = w.model("b")
        r = _scan(w, "a")[0]
        sb = w.boat_state("b")
        cg_b = sb.position + quat_to_matrix(sb.quaternion) @ m.r_g
        stern = cg_b[0] + w.space.shapes[1].centre[0] - w.space.shapes[1].half[0]
        sa = w.boat_state("a")
        laser_x = sa.position[0] + 0.3
        # the boats pitch by a few mrad while they settle: 1 cm
        assert r == pytest.approx(stern - laser_x, abs=0.01)
        w.set_pose("b", (6.0, 40.0, 0.0))  # b leaves: its proxy must not stay behind
        assert _scan(w, "a") == [None]
        w.set_pose("b", (6.0, 0.0, 0.0))
        assert _scan(w, "a")[0] == pytest.approx(r, abs=0.01)


def test_ray_cull_never_hides_a_hit() -> None:
    # rays around a rolled, pitched and yawed boat: where the cull answers "nothing to hit"
    # pybullet, asked with the proxy in place, finds nothing either; elsewhere both agree
    boat = load_boat(BOATS / "differential.yaml").model_copy(update={"sensors": SensorsConfig()})
    rng = np.random.default_rng(3)
    with World(PhysicsConfig(dt=0.001)) as w:
        w.add_boat("a", boat, StartPose())
        w.set_pose("a", (1.0, -2.0, 0.05), (0.2, -0.1, 0.7))
        a = w.fleet.arrays
        centre = a["p_g"][0]
        hits = 0
        for _ in range(400):
            s = centre + rng.uniform(-1.5, 1.5, 3)
            e = centre + rng.uniform(-1.5, 1.5, 3)
            starts, ends = s[None], e[None]
            got = w.space.cast_rays(starts, ends, 0, 5.0, a["p_g"], a["q"], a["radius"], a["group"])
            w.space.place_proxies([0], a["p_g"], a["q"])
            true = w.space.ray_fractions(starts, ends)
            assert got[0] == true[0]
            hits += true[0] < 1.0
    assert 20 < hits < 380  # both cases met (31 hits with this seed)
