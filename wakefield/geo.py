"""Local tangent plane (ENU) around the scenario's geodetic origin <-> WGS84 latitude/longitude.

The world frame is East-North-Up on the plane tangent to the WGS84 ellipsoid at ``origin``
(``wakefield.config.scenario.GeoOrigin``).  The conversions go through Earth-centred, Earth-fixed
coordinates exactly (pymap3d, WGS84), so they have no small-area approximation error.  ECEF ->
geodetic goes through PROJ (pyproj): the same exact conversion, a few microseconds for one point
where pymap3d's array code takes a few hundred (a GNSS fix is one point).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pymap3d

from wakefield.config.scenario import GeoOrigin

WGS84 = pymap3d.Ellipsoid.from_name("wgs84")


@lru_cache(maxsize=1)
def _ecef_to_geodetic():
    """PROJ's WGS84 geocentric (EPSG:4978) -> geographic 3-D (EPSG:4979), (lon, lat, h) order."""
    from pyproj import Transformer

    return Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)


def enu_to_geodetic(
    x: float | np.ndarray, y: float | np.ndarray, z: float | np.ndarray, origin: GeoOrigin
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World (x east, y north, z up, m) -> (lat_deg, lon_deg, alt_m above the ellipsoid)."""
    ex, ey, ez = pymap3d.enu2ecef(
        x, y, z, origin.lat_deg, origin.lon_deg, origin.alt_m, ell=WGS84, deg=True
    )
    if np.ndim(ex) == 0:  # one point: plain floats are PROJ's fast path
        ex, ey, ez = float(ex), float(ey), float(ez)
    lon, lat, alt = _ecef_to_geodetic().transform(ex, ey, ez)
    return np.asarray(lat), np.asarray(lon), np.asarray(alt)


def geodetic_to_enu(
    lat_deg: float | np.ndarray,
    lon_deg: float | np.ndarray,
    alt_m: float | np.ndarray,
    origin: GeoOrigin,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lat_deg, lon_deg, alt_m) -> world (x east, y north, z up, m)."""
    e, n, u = pymap3d.geodetic2enu(
        lat_deg, lon_deg, alt_m, origin.lat_deg, origin.lon_deg, origin.alt_m, ell=WGS84, deg=True
    )
    return np.asarray(e), np.asarray(n), np.asarray(u)


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """A vector (..., 3) in ENU -> NED: (north, east, down)."""
    v = np.asarray(v, dtype=float)
    return np.stack((v[..., 1], v[..., 0], -v[..., 2]), axis=-1)


def ned_to_enu(v: np.ndarray) -> np.ndarray:
    """A vector (..., 3) in NED -> ENU: (east, north, up)."""
    v = np.asarray(v, dtype=float)
    return np.stack((v[..., 1], v[..., 0], -v[..., 2]), axis=-1)


def meridian_radius(lat_deg: float) -> float:
    """Meridional radius of curvature M(phi) = a (1 - e^2) / (1 - e^2 sin^2 phi)^(3/2), m."""
    a, e2 = WGS84.semimajor_axis, WGS84.eccentricity**2
    s = np.sin(np.radians(lat_deg))
    return float(a * (1 - e2) / (1 - e2 * s * s) ** 1.5)


def prime_vertical_radius(lat_deg: float) -> float:
    """Prime-vertical radius of curvature N(phi) = a / sqrt(1 - e^2 sin^2 phi), m."""
    a, e2 = WGS84.semimajor_axis, WGS84.eccentricity**2
    s = np.sin(np.radians(lat_deg))
    return float(a / np.sqrt(1 - e2 * s * s))
