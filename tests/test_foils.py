"""Foil lift and drag: hand-computed values, directions, stall, tables, wrench, config errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wakefield.config.loader import validate
from wakefield.errors import ConfigError
from wakefield.models.foils import (
    FoilConfig,
    angle_of_attack,
    best_trim_angle,
    flat_plate_cd90,
    foil_force,
    foil_wrench,
    lift_drag_coefficients,
)

RHO_W, RHO_A = 1000.0, 1.225


def sail(**kw) -> FoilConfig:
    return FoilConfig(name="sail", kind="sail", area=1.0, joint="sail", **kw)


def rudder(**kw) -> FoilConfig:
    # Rudder of the seed's rudder boat: 4 cm wide, 6 cm tall (AR = 0.06^2 / 0.0024 = 1.5)
    kw.setdefault("position", (-0.5, 0.0, -0.05))
    return FoilConfig(
        name="rudder", kind="rudder", area=0.04 * 0.06, aspect_ratio=1.5, joint="rudder", **kw
    )


def test_fluid_defaults_by_kind() -> None:
    assert sail().fluid_name == "air"
    assert rudder().fluid_name == "water"


def test_attached_flow_coefficients_match_lifting_line() -> None:
    # AR = 2: a0 = 2 pi AR / (AR + 2) = pi per rad; induced drag CL^2 / (pi e AR), e = 0.9.
    cfg = sail()
    a = math.radians(10.0)
    cl, cd = lift_drag_coefficients(cfg, a)
    cl_hand = math.pi * a  # 0.5483
    assert cl == pytest.approx(cl_hand, rel=1e-3)  # the stall blend weight is < 1e-6 here
    assert cd == pytest.approx(0.02 + cl_hand**2 / (math.pi * 0.9 * 2.0), rel=1e-3)
    # odd lift, even drag
    cl_n, cd_n = lift_drag_coefficients(cfg, -a)
    assert cl_n == pytest.approx(-cl, rel=1e-12) and cd_n == pytest.approx(cd, rel=1e-12)


def test_post_stall_is_the_flat_plate() -> None:
    # Well past stall: C_L = 2 k sin a cos a, C_D = 2 k sin^2 a + C_D0 (the seed's sin 2a and
    # 1 - cos 2a forms) with 2 k = C_D of the plate normal to the flow: Hoerner's 1.19 at AR 2
    assert flat_plate_cd90(2.0) == pytest.approx(1.19, abs=1e-12)
    assert flat_plate_cd90(1e9) == pytest.approx(1.98, abs=1e-6)  # 2-D plate
    for cfg, k2 in ((sail(), 1.19), (sail(post_stall_k=1.0), 2.0)):
        for deg in (45.0, 60.0, 90.0):
            a = math.radians(deg)
            cl, cd = lift_drag_coefficients(cfg, a)
            assert cl == pytest.approx(k2 * math.sin(a) * math.cos(a), abs=1e-6)
            assert cd == pytest.approx(k2 * math.sin(a) ** 2 + 0.02, abs=1e-6)


def test_stall_lift_drops_and_sail_clmax_is_plausible() -> None:
    cfg = sail()
    angles = np.radians(np.arange(0.0, 90.0, 0.25))
    cl = np.array([lift_drag_coefficients(cfg, a)[0] for a in angles])
    i = int(np.argmax(cl))
    # issue: a sail's C_L max about 1.2-1.5
    assert 1.2 <= cl[i] <= 1.5
    # the peak is at the stall angle cl_max / a0 = 1.3 / pi = 23.7 deg (within the 0.25 deg grid
    # and the blend, which starts 2 % in at the stall angle)
    assert math.degrees(angles[i]) == pytest.approx(math.degrees(1.3 / math.pi), abs=1.0)
    # 8 deg past stall the lift has fallen by more than 25 % (flat plate: 0.53 at 31.7 deg)
    cl_past = lift_drag_coefficients(cfg, angles[i] + math.radians(8.0))[0]
    assert cl_past < 0.75 * cl[i]


def test_explicit_stall_angle() -> None:
    # AR = 6: a0 = 2 pi 6 / 8 = 4.71 per rad; stall forced at 12 deg (C_L 0.99 < cl_max)
    cfg = sail(stall_deg=12.0, cl_max=1.5, aspect_ratio=6.0)
    cl_11 = lift_drag_coefficients(cfg, math.radians(11.0))[0]
    cl_20 = lift_drag_coefficients(cfg, math.radians(20.0))[0]
    # still attached at 11 deg: the blend weight there is 0.2 %
    assert cl_11 == pytest.approx(1.5 * math.pi * math.radians(11.0), rel=1e-2)
    # stalled at 20 deg: the AR-6 flat plate 1.233 sin 20 cos 20 = 0.396
    # (the blend weight is 0.9987 there: 0.13 % of the attached 1.5 is left, 0.5 % of 0.396)
    k2 = flat_plate_cd90(6.0)
    assert cl_20 == pytest.approx(
        k2 * math.sin(math.radians(20.0)) * math.cos(math.radians(20)), rel=6e-3
    )


def test_force_matches_seed_equation_2() -> None:
    # Seed eq. (2), foil at angle 0, flow arriving at angle of attack a:
    # F_x = q A (C_L sin a - C_D cos a),  F_y = q A (C_L cos a + C_D sin a)
    cfg = sail()
    V = 3.0
    q = 0.5 * RHO_A * V**2
    for deg in (5.0, 10.0, 20.0, 40.0, 75.0):
        a = math.radians(deg)
        v = V * np.array([-math.cos(a), math.sin(a), 0.0])
        f = foil_force(cfg, v, 0.0, RHO_A)
        cl, cd = lift_drag_coefficients(cfg, a)
        assert angle_of_attack(cfg, v, 0.0) == pytest.approx(a, abs=1e-12)
        assert f[0] == pytest.approx(q * (cl * math.sin(a) - cd * math.cos(a)), rel=1e-9)
        assert f[1] == pytest.approx(q * (cl * math.cos(a) + cd * math.sin(a)), rel=1e-9)
        assert f[2] == 0.0


def test_hand_computed_force_on_a_turned_rudder() -> None:
    # Boat moving ahead at 1.41 m/s (differential boat's top speed) in still water: the water
    # comes from ahead.  Rudder turned +10 deg: alpha = 10 deg; lift to port, drag aft.
    cfg = rudder()
    V = 1.41
    f = foil_force(cfg, np.array([-V, 0.0, 0.0]), math.radians(10.0), RHO_W)
    a0 = 2 * math.pi * 1.5 / 3.5
    cl = a0 * math.radians(10.0)  # 0.4787
    cd = 0.02 + cl**2 / (math.pi * 0.9 * 1.5)
    qA = 0.5 * RHO_W * V**2 * 0.0024  # 2.386 N
    assert f[0] == pytest.approx(-qA * cd, rel=1e-3)
    assert f[1] == pytest.approx(qA * cl, rel=1e-3)  # 1.14 N to port
    # at the stern, lift to port yaws the boat clockwise (to starboard): N < 0
    w = foil_wrench(cfg, np.array([-V, 0.0, 0.0]), math.radians(10.0), RHO_W)
    assert w[5] == pytest.approx(-0.5 * f[1], rel=1e-12)


def test_lift_is_perpendicular_to_flow_and_drag_along_it() -> None:
    cfg = sail()
    rng = np.random.default_rng(1)
    for _ in range(20):
        v = rng.normal(0, 3, 3)
        ang = rng.uniform(-1.5, 1.5)
        f = foil_force(cfg, v, ang, RHO_A)
        vp = v.copy()
        vp[2] = 0.0  # span is z: only the horizontal flow acts
        d = vp / np.linalg.norm(vp)
        alpha = angle_of_attack(cfg, v, ang)
        cl, cd = lift_drag_coefficients(cfg, alpha)
        q = 0.5 * RHO_A * float(vp @ vp)
        drag = f @ d
        lift = f - drag * d
        assert drag == pytest.approx(q * cd, rel=1e-9)  # drag along the flow, never negative
        assert np.linalg.norm(lift) == pytest.approx(q * abs(cl), rel=1e-9, abs=1e-12)
        assert f[2] == 0.0  # no force along the span


def test_no_force_without_flow_or_with_flow_along_the_span() -> None:
    cfg = sail()
    assert np.all(foil_force(cfg, np.zeros(3), 0.3, RHO_A) == 0.0)
    assert np.all(foil_wrench(cfg, np.array([0.0, 0.0, 5.0]), 0.3, RHO_A) == 0.0)


def test_symmetric_foil_gives_mirrored_force() -> None:
    cfg = rudder()
    v = np.array([-1.0, 0.0, 0.0])
    fp = foil_force(cfg, v, 0.2, RHO_W)
    fm = foil_force(cfg, v, -0.2, RHO_W)
    assert fp[0] == pytest.approx(fm[0], rel=1e-12)
    assert fp[1] == pytest.approx(-fm[1], rel=1e-12)
    # at zero angle a head-on flow only drags: F = -q A C_D0
    f0 = foil_force(cfg, v, 0.0, RHO_W)
    assert f0[0] == pytest.approx(-0.5 * RHO_W * 0.0024 * 0.02, rel=1e-12)
    assert abs(f0[1]) < 1e-15


def test_angle_is_clipped_to_the_limits() -> None:
    cfg = rudder(angle_limits_deg=(-35.0, 35.0))
    v = np.array([-1.0, 0.2, 0.0])
    np.testing.assert_allclose(
        foil_force(cfg, v, 2.0, RHO_W), foil_force(cfg, v, math.radians(35.0), RHO_W), rtol=1e-12
    )


def test_wrench_is_r_cross_f() -> None:
    cfg = sail(position=(0.1, 0.0, 0.9))
    v = np.array([-2.0, -3.0, 0.5])  # apparent wind from the port bow
    f = foil_force(cfg, v, 0.4, RHO_A)
    w = foil_wrench(cfg, v, 0.4, RHO_A)
    np.testing.assert_allclose(w[:3], f, rtol=1e-12)
    np.testing.assert_allclose(w[3:], np.cross([0.1, 0.0, 0.9], f), rtol=1e-12, atol=1e-15)
    # a sail high up pushed to starboard heels the boat starboard-down: K > 0
    assert w[1] < 0 and w[3] > 0


def test_horizontal_keel_axes() -> None:
    # A foil with its span along y (a horizontal fin): only x-z flow acts, lift along z.
    cfg = FoilConfig(name="fin", kind="keel", area=0.1, span_axis=(0, 1, 0), chord_axis=(1, 0, 0))
    f = foil_force(cfg, np.array([-1.0, 0.7, 0.0]), 0.1, RHO_W)
    assert f[1] == 0.0 and abs(f[2]) > 0.0


def test_table_override() -> None:
    table = ((0.0, 0.0, 0.01), (10.0, 1.0, 0.05), (90.0, 0.0, 1.2))
    cfg = sail(table=table)
    cl, cd = lift_drag_coefficients(cfg, math.radians(5.0))
    assert (cl, cd) == pytest.approx((0.5, 0.03), rel=1e-12)  # linear between the rows
    cl, cd = lift_drag_coefficients(cfg, math.radians(-5.0))
    assert (cl, cd) == pytest.approx((-0.5, 0.03), rel=1e-12)  # one-sided table is mirrored
    cl, cd = lift_drag_coefficients(cfg, math.radians(170.0))  # reverse flow: period 180 deg
    assert (cl, cd) == pytest.approx((-1.0, 0.05), rel=1e-12)
    v = np.array([-2.0, 0.0, 0.0])
    f = foil_force(cfg, v, math.radians(10.0), RHO_A)
    q = 0.5 * RHO_A * 4.0
    np.testing.assert_allclose(f, [-q * 0.05, q * 1.0, 0.0], rtol=1e-12)


def test_bad_configs_name_the_key() -> None:
    good = {"name": "s", "kind": "sail", "area": 1.0}
    bad_tables = [
        [[0, 0, 0], [0, 1, 0]],  # not increasing
        [[0, 0, 0], [45, 1, 0.1]],  # does not reach 90
    ]
    for t in bad_tables:
        with pytest.raises(ConfigError) as e:
            validate(FoilConfig, {**good, "table": t}, file="boats/x.yaml", key="foils[0]")
        assert e.value.file == "boats/x.yaml" and e.value.key == "foils[0].table"
    with pytest.raises(ConfigError) as e:
        validate(FoilConfig, {**good, "chord_axis": [0, 0, 1]}, file="b.yaml", key="foils[1]")
    assert "perpendicular" in e.value.expected
    with pytest.raises(ConfigError) as e:
        validate(FoilConfig, {**good, "area": -1}, file="b.yaml", key="foils[2]")
    assert e.value.key == "foils[2].area"


def test_best_trim_drives_the_boat_on_a_beam_reach() -> None:
    # Apparent wind from port beam: the most drive is the sail's C_L max times q A, lift forward
    cfg = sail()
    V = 4.0
    v = np.array([0.0, -V, 0.0])
    ang = best_trim_angle(cfg, v, RHO_A)
    f = foil_force(cfg, v, ang, RHO_A)
    cl_max = max(lift_drag_coefficients(cfg, math.radians(a))[0] for a in np.arange(0, 40, 0.1))
    q = 0.5 * RHO_A * V**2
    assert f[0] == pytest.approx(q * cl_max, rel=0.01)  # 1 deg grid: cos(1 deg) and CL slope
    # head to wind there is no drive at any trim: the force along x is never positive
    f_best = foil_force(cfg, np.array([-V, 0, 0]), best_trim_angle(cfg, [-V, 0, 0], RHO_A), RHO_A)
    assert f_best[0] <= 1e-12
