"""Local tangent plane <-> WGS84: round trip, analytic radii of curvature, a measured USV log."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from wakefield.config.scenario import GeoOrigin
from wakefield.geo import (
    enu_to_geodetic,
    enu_to_ned,
    geodetic_to_enu,
    meridian_radius,
    ned_to_enu,
    prime_vertical_radius,
)

# The seed's test lake near Porto Alegre (30 deg 04' 57.9" S, 51 deg 03' 23.9" W)
LAKE = GeoOrigin(lat_deg=-(30 + 4 / 60 + 57.9 / 3600), lon_deg=-(51 + 3 / 60 + 23.9 / 3600))


@pytest.mark.parametrize("origin", [LAKE, GeoOrigin(lat_deg=63.4, lon_deg=10.3, alt_m=220.0)])
def test_round_trip_within_5_km(origin: GeoOrigin) -> None:
    rng = np.random.default_rng(0)
    p = rng.uniform(-5000, 5000, (200, 3)) * (1, 1, 0.01)
    lat, lon, alt = enu_to_geodetic(p[:, 0], p[:, 1], p[:, 2], origin)
    x, y, z = geodetic_to_enu(lat, lon, alt, origin)
    err = np.hypot(np.hypot(x - p[:, 0], y - p[:, 1]), z - p[:, 2])
    assert err.max() < 1e-4  # the issue asks < 1 cm; the ECEF route is exact to float precision


@pytest.mark.parametrize("origin", [LAKE, GeoOrigin(lat_deg=89.9, lon_deg=-170.0, alt_m=5.0)])
def test_proj_route_agrees_with_pymap3d(origin: GeoOrigin) -> None:
    """ECEF -> geodetic through PROJ against pymap3d's closed form (You 2000), one point (a GNSS
    fix) and arrays: the same to 1e-11 deg (1 um) and 1 um of height."""
    import pymap3d

    from wakefield.geo import WGS84

    p = np.random.default_rng(1).uniform(-3000, 3000, (50, 3)) * (1, 1, 0.01)
    ref = pymap3d.enu2geodetic(p[:, 0], p[:, 1], p[:, 2], origin.lat_deg, origin.lon_deg,
                               origin.alt_m, ell=WGS84, deg=True)  # fmt: skip
    got = enu_to_geodetic(p[:, 0], p[:, 1], p[:, 2], origin)
    one = [enu_to_geodetic(float(x), float(y), float(z), origin) for x, y, z in p[:3]]
    for k, tol in ((0, 1e-11), (1, 1e-11), (2, 1e-6)):
        np.testing.assert_allclose(got[k], ref[k], rtol=0, atol=tol)
        np.testing.assert_allclose([float(o[k]) for o in one], ref[k][:3], rtol=0, atol=tol)
    assert np.ndim(one[0][0]) == 0 and got[0].shape == (50,)


def test_one_km_north_and_east() -> None:
    o = GeoOrigin(lat_deg=45.0, lon_deg=10.0)
    d = 1000.0
    lat, lon, alt = enu_to_geodetic(0.0, d, 0.0, o)
    # The arc length along the meridian is d = integral of M(phi) dphi; M grows by ~10 m over the
    # 1 km, so take it at the mid latitude (the rest is third order).  A point d along the
    # tangent plane is d - d^3 / (3 R^2) along the ground: 8 um, negligible.
    M = meridian_radius(45.0 + 0.5 * math.degrees(d / meridian_radius(45.0)))  # 6 367 391 m
    assert float(lat) - 45.0 == pytest.approx(math.degrees(d / M), abs=1e-10)  # 1e-10 deg = 11 um
    assert float(lon) == pytest.approx(10.0, abs=1e-12)
    # about 1 / 111.2 deg of latitude per km (mean 111.2 km per degree; 111.13 km at 45 deg)
    assert float(lat) - 45.0 == pytest.approx(1 / 111.2, rel=2e-3)
    # the tangent plane rises above the ellipsoid as d^2 / (2 R): 7.9 cm at 1 km
    assert float(alt) == pytest.approx(d**2 / (2 * M), abs=1e-4)
    lat, lon, alt = enu_to_geodetic(d, 0.0, 0.0, o)
    N = prime_vertical_radius(45.0)
    assert float(lon) - 10.0 == pytest.approx(
        math.degrees(d / (N * math.cos(math.radians(45)))), abs=1e-9
    )
    assert float(alt) == pytest.approx(d**2 / (2 * N), abs=1e-4)


def test_ned_enu() -> None:
    v = np.array([1.0, 2.0, 3.0])  # east, north, up
    np.testing.assert_array_equal(enu_to_ned(v), [2.0, 1.0, -3.0])
    np.testing.assert_array_equal(ned_to_enu(enu_to_ned(v)), v)


@pytest.mark.data
def test_matches_the_blueboat_log(data_dir) -> None:
    # The BlueBoat trials give lat/lon and the logger's own local north-east positions.  Over the
    # run's 20 m x 50 m the two agree to the logger's rounding of lat/lon (1e-7 deg ~ 1 cm in
    # latitude, 0.5 cm in longitude at 63.4 deg N): we allow 1 cm.
    path = data_dir / "boats" / "blueboat" / "fixed_00000224.csv"
    rows = [r for r in csv.DictReader(path.open()) if r["lat"] and r["x_ned"]]
    lat = np.array([float(r["lat"]) for r in rows])
    lon = np.array([float(r["lon"]) for r in rows])
    alt = np.array([float(r["alt"]) for r in rows])
    north = np.array([float(r["x_ned"]) for r in rows])
    east = np.array([float(r["y_ned"]) for r in rows])
    o = GeoOrigin(lat_deg=lat[0], lon_deg=lon[0], alt_m=alt[0])
    e, n, _ = geodetic_to_enu(lat, lon, np.full_like(lat, alt[0]), o)
    assert np.ptp(east) > 40.0  # the run does span tens of metres
    assert np.abs(n - (north - north[0])).max() < 0.01
    assert np.abs(e - (east - east[0])).max() < 0.01
