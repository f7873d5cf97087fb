"""Wind load on the hull (Fossen 2021 section 10.1, Blendermann 1994 coefficients)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wakefield.config.loader import validate
from wakefield.errors import ConfigError
from wakefield.models.windload import (
    BLENDERMANN_1994,
    WindageConfig,
    steady_drift_speed,
    wind_coefficients,
    wind_load,
)

RHO_A = 1.225
# Lutra hull: 1.06 m long, 0.48 m wide; about 0.10 m of freeboard (0.15 m tall hull, ~5 cm draft)
LUTRA = dict(A_F=0.48 * 0.10, A_L=1.06 * 0.10, L_oa=1.06, s_H=0.05, s_L=0.03)
CD_T, CD_BOW, CD_STERN, DELTA, KAPPA = BLENDERMANN_1994["speed_boat"]


def wind_from(deg: float, speed: float) -> np.ndarray:
    """Air velocity relative to the boat (body FLU) for a wind coming from ``deg`` (0 = bow,
    +90 = port)."""
    a = math.radians(deg)
    return -speed * np.array([math.cos(a), math.sin(a), 0.0])


def test_small_boat_row_is_blendermanns_speed_boat() -> None:
    # Fossen (2021) Table 10.1, "Speed boat": CD_t 0.90, CD_lAF(0) 0.55, CD_lAF(pi) 0.60,
    # delta 0.60, kappa 1.1
    assert BLENDERMANN_1994["small_boat"] == (0.90, 0.55, 0.60, 0.60, 1.1)


def test_zero_at_zero_wind_and_zero_freeboard() -> None:
    cfg = WindageConfig(**LUTRA)
    assert np.all(wind_load(cfg, np.zeros(3), 1.0, RHO_A) == 0.0)
    assert np.all(wind_load(cfg, wind_from(30, 5.0), 0.0, RHO_A) == 0.0)
    # a purely vertical relative wind has no horizontal load in this model
    assert np.all(wind_load(cfg, np.array([0.0, 0.0, 3.0]), 1.0, RHO_A) == 0.0)


def test_head_and_stern_wind() -> None:
    cfg = WindageConfig(**LUTRA)
    V = 5.0
    q = 0.5 * RHO_A * V**2
    w = wind_load(cfg, wind_from(0.0, V), 1.0, RHO_A)
    # head wind: X = -q A_F CD_lAF(0), the rest zero (den = 1 at gamma = 0)
    assert w[0] == pytest.approx(-q * LUTRA["A_F"] * CD_BOW, rel=1e-12)  # -0.404 N
    np.testing.assert_allclose(w[1:], 0.0, atol=1e-12)
    w = wind_load(cfg, wind_from(180.0, V), 1.0, RHO_A)
    assert w[0] == pytest.approx(q * LUTRA["A_F"] * CD_STERN, rel=1e-12)
    np.testing.assert_allclose(w[1:], 0.0, atol=1e-12)


def test_beam_wind() -> None:
    cfg = WindageConfig(**LUTRA)
    V = 4.0
    q = 0.5 * RHO_A * V**2
    w = wind_load(cfg, wind_from(90.0, V), 1.0, RHO_A)  # from port
    Y = -q * LUTRA["A_L"] * CD_T  # pushed to starboard (-y): den = 1 at 90 deg
    assert w[0] == pytest.approx(0.0, abs=1e-12)
    assert w[1] == pytest.approx(Y, rel=1e-12)
    # C_K = kappa s_H / H_m C_Y  ->  K = kappa s_H |Y|, starboard side down (K > 0 in FLU)
    assert w[3] == pytest.approx(KAPPA * LUTRA["s_H"] * abs(Y), rel=1e-12)
    # C_N = (s_L / L) C_Y at 90 deg: the force acts at the centroid, s_L ahead of midships
    assert w[5] == pytest.approx(LUTRA["s_L"] * Y, rel=1e-12)


def test_oblique_wind_matches_blendermann_by_hand() -> None:
    cfg = WindageConfig(**LUTRA)
    g = math.radians(45.0)
    CD_l = CD_BOW * LUTRA["A_F"] / LUTRA["A_L"]
    den = 1 - 0.5 * DELTA * (1 - CD_l / CD_T) * math.sin(2 * g) ** 2
    CX, CY, CK, CN = wind_coefficients(cfg, g)
    assert CX == pytest.approx(-CD_BOW * math.cos(g) / den, rel=1e-12)
    assert CY == pytest.approx(CD_T * math.sin(g) / den, rel=1e-12)
    H_m = LUTRA["A_L"] / LUTRA["L_oa"]
    assert CK == pytest.approx(KAPPA * LUTRA["s_H"] / H_m * CY, rel=1e-12)
    assert CN == pytest.approx((LUTRA["s_L"] / 1.06 - 0.18 * (g - math.pi / 2)) * CY, rel=1e-12)
    # A wind from the port bow: pushed aft and to starboard, bow turned away from the wind
    w = wind_load(cfg, wind_from(45.0, 5.0), 1.0, RHO_A)
    assert w[0] < 0 and w[1] < 0 and w[5] < 0


@pytest.mark.parametrize("deg", [20.0, 45.0, 90.0, 120.0, 160.0])
def test_port_and_starboard_winds_are_mirror_images(deg: float) -> None:
    cfg = WindageConfig(**LUTRA)
    a = wind_load(cfg, wind_from(deg, 6.0), 1.0, RHO_A)
    b = wind_load(cfg, wind_from(-deg, 6.0), 1.0, RHO_A)
    assert a[0] == pytest.approx(b[0], rel=1e-12)
    for i in (1, 3, 5):  # Y, K, N change sign
        assert a[i] == pytest.approx(-b[i], rel=1e-12, abs=1e-15)


def test_quadratic_in_speed_and_scaled_by_freeboard() -> None:
    cfg = WindageConfig(**LUTRA)
    w1 = wind_load(cfg, wind_from(60.0, 2.0), 1.0, RHO_A)
    w2 = wind_load(cfg, wind_from(60.0, 4.0), 1.0, RHO_A)
    np.testing.assert_allclose(w2, 4.0 * w1, rtol=1e-12)
    # half the freeboard: half the projected areas, and the centroid half as high, so the forces
    # and N halve and the heeling moment K quarters.  The coefficients do not change because
    # A_F / A_L stays the same.
    wh = wind_load(cfg, wind_from(60.0, 2.0), 0.5, RHO_A)
    np.testing.assert_allclose(wh[[0, 1, 5]], 0.5 * w1[[0, 1, 5]], rtol=1e-12)
    assert wh[3] == pytest.approx(0.25 * w1[3], rel=1e-12)


def test_reference_point_moves_the_moments() -> None:
    ref = (-0.1, 0.0, -0.05)  # midship waterline 10 cm aft and 5 cm below the body origin
    a = WindageConfig(**LUTRA)
    b = WindageConfig(**LUTRA, ref_point=ref)
    v = wind_from(70.0, 5.0)
    wa, wb = wind_load(a, v, 1.0, RHO_A), wind_load(b, v, 1.0, RHO_A)
    np.testing.assert_allclose(wb[:3], wa[:3], rtol=1e-12)
    np.testing.assert_allclose(wb[3:], wa[3:] + np.cross(ref, wa[:3]), rtol=1e-12)


def test_table_coefficients() -> None:
    table = [[0, -0.5, 0.0, 0.0, 0.0], [90, 0.0, 0.8, 0.1, 0.02], [180, 0.6, 0.0, 0.0, 0.0]]
    cfg = validate(WindageConfig, {**LUTRA, "coefficients": table}, file="b.yaml", key="windage")
    cx, cy, ck, cn = wind_coefficients(cfg, math.radians(45.0))
    assert (cx, cy, ck, cn) == pytest.approx((-0.25, 0.4, 0.05, 0.01), rel=1e-12)
    cx, cy, ck, cn = wind_coefficients(cfg, math.radians(-45.0))
    assert (cx, cy, ck, cn) == pytest.approx((-0.25, -0.4, -0.05, -0.01), rel=1e-12)
    V = 3.0
    w = wind_load(cfg, wind_from(90.0, V), 1.0, RHO_A)
    assert w[1] == pytest.approx(-0.5 * RHO_A * V**2 * LUTRA["A_L"] * 0.8, rel=1e-12)


def test_bad_windage_names_the_key() -> None:
    with pytest.raises(ConfigError) as e:
        validate(
            WindageConfig,
            {**LUTRA, "coefficients": "blendermann_rowboat"},
            file="b.yaml",
            key="windage",
        )
    assert e.value.key == "windage.coefficients"
    with pytest.raises(ConfigError) as e:
        validate(
            WindageConfig,
            {**LUTRA, "coefficients": [[0, 0, 0, 0, 0], [90, 1, 1, 1, 1]]},
            file="b.yaml",
            key="windage",
        )
    assert "0 to 180" in e.value.expected
    with pytest.raises(ConfigError) as e:
        validate(WindageConfig, {"A_F": 0.1, "L_oa": 1.0}, file="b.yaml", key="windage")
    assert e.value.key == "windage.A_L"


def test_steady_drift_speed_closed_form() -> None:
    cfg = WindageConfig(**LUTRA)
    W, d = 8.0, 11.33  # wind speed, Lutra Prop quadratic surge drag (seed Table 2)
    U = steady_drift_speed(cfg, W, d, "surge")
    # k (W - U)^2 = d U^2  ->  U = W sqrt(k) / (sqrt(k) + sqrt(d)),  k = 1/2 rho A_F CD_lAF(pi)
    k = 0.5 * RHO_A * LUTRA["A_F"] * CD_STERN
    assert U == pytest.approx(W * math.sqrt(k) / (math.sqrt(k) + math.sqrt(d)), rel=1e-12)
    # with linear damping too, U balances the quadratic equation
    d_l = 2.0
    U = steady_drift_speed(cfg, W, d, "sway", d_linear=d_l)
    k = 0.5 * RHO_A * LUTRA["A_L"] * CD_T
    assert k * (W - U) ** 2 == pytest.approx(d_l * U + d * U**2, rel=1e-10)
    assert 0 < U < W
