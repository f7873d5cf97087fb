"""World ENU metres <-> WGS84 geodetic, and ENU/FLU <-> NED/FRD frame changes for MAVLink."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from wakefield.config.scenario import GeoOrigin
from wakefield.geo import enu_to_geodetic, enu_to_ned, geodetic_to_enu


class GeoFrame:
    """The scenario's origin: world (x east, y north, z up) is its local tangent plane."""

    def __init__(self, lat_deg: float, lon_deg: float, alt_m: float = 0.0) -> None:
        self.lat0, self.lon0, self.alt0 = float(lat_deg), float(lon_deg), float(alt_m)
        self.origin = GeoOrigin(lat_deg=self.lat0, lon_deg=self.lon0, alt_m=self.alt0)

    def to_geodetic(self, x: float, y: float, z: float = 0.0) -> tuple[float, float, float]:
        """ENU metres -> (lat_deg, lon_deg, alt_m above the ellipsoid)."""
        lat, lon, alt = enu_to_geodetic(x, y, z, self.origin)
        return float(lat), float(lon), float(alt)

    def to_enu(self, lat_deg: float, lon_deg: float, alt_m: float | None = None):
        """(lat_deg, lon_deg[, alt]) -> ENU metres (x, y, z)."""
        alt = self.alt0 if alt_m is None else alt_m
        e, n, u = geodetic_to_enu(lat_deg, lon_deg, alt, self.origin)
        return float(e), float(n), float(u)


def wrap_2pi(a: float) -> float:
    return float(a % (2.0 * math.pi))


def rpy_enu_to_ned(rpy: np.ndarray) -> tuple[float, float, float]:
    """Roll/pitch/yaw of body FLU in ENU -> roll/pitch/yaw of body FRD in NED (rad).

    FLU->FRD flips y and z; ENU->NED swaps x/y and flips z; so roll is unchanged, pitch
    changes sign and yaw_ned = pi/2 - yaw_enu (Fossen 2021, Sec. 2.1 frame conventions).
    """
    roll, pitch, yaw = (float(v) for v in rpy)
    return roll, -pitch, float((math.pi / 2 - yaw + math.pi) % (2 * math.pi) - math.pi)


def rates_flu_to_frd(p: float, q: float, r: float) -> tuple[float, float, float]:
    return float(p), -float(q), -float(r)


def vec_enu_to_ned(v) -> tuple[float, float, float]:
    n, e, d = enu_to_ned(v)
    return float(n), float(e), float(d)


def vec_flu_to_frd(v) -> tuple[float, float, float]:
    return float(v[0]), -float(v[1]), -float(v[2])


def quat_ned_frd(rpy_enu: np.ndarray) -> list[float]:
    """Attitude quaternion [w, x, y, z] of body FRD relative to NED (MAVLink's convention)."""
    roll, pitch, yaw = rpy_enu_to_ned(rpy_enu)
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    return [float(w), float(x), float(y), float(z)]
