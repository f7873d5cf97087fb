"""Hydrostatics that follow the waves: the hull as a set of box elements, each with its own
submerged volume under the local wave surface.

Each element is a box in the body frame (centre, size along body x, y, z).  Under it the water
surface is the plane through the sampled elevation with the sampled slope,
eta(x, y) = eta_i + s_i . ((x, y) - (x_i, y_i)).  Measured along the body z axis from the bottom
face, the wet height over the bottom face is linear in the face coordinates (xi, zeta):

    f(xi, zeta) = d_i + g_xi xi + g_zeta zeta

The element's submerged volume is A d_i (d_i clipped to [0, height]); the centroid of the wet part
is shifted in the face by (g_xi l_x^2, g_zeta l_y^2) / (12 d_i) - that shift is the element's own
waterplane inertia, so the restoring moment is exact for a box whose waterline stays inside the
element, whatever the element count - and lifted by d_i / 2.  Near the dry or the submerged limit
the shift is faded out linearly.  The force is rho g V along the local surface normal
(-s_x, -s_y, 1)/|.|, which is the Froude-Krylov pressure force of long waves (its horizontal part
is rho V a_x of deep-water particles at the surface); in still water it is Archimedes' law.

Accuracy vs cost: the volume of each element is exact for a plane surface; the error is the
curvature of the wave over one element (relative error ~ (k l)^2 / 24 in the heave force for an
element of length l) and the hull shape approximated by boxes.  The cost is about 30 vector
operations over the N elements per step (see ``benchmarks/bench_physics.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import brentq, root

from wakefield.models.rigid_body import Rzyx


class BuoyancyElements:
    """Box elements of a hull (body frame, positions relative to the body origin)."""

    def __init__(self, centers: np.ndarray, sizes: np.ndarray, r_g: Sequence[float]) -> None:
        c = np.atleast_2d(np.asarray(centers, dtype=float))
        s = np.atleast_2d(np.asarray(sizes, dtype=float))
        if c.shape != s.shape or c.shape[1] != 3 or len(c) == 0:
            raise ValueError("buoyancy element centres and sizes must be matching (N, 3) arrays")
        if np.any(s <= 0):
            raise ValueError("buoyancy element sizes must be positive")
        self.centers = c
        self.sizes = s
        self.r_g = np.asarray(r_g, dtype=float)
        self.n = len(c)
        self.lx, self.ly, self.h = s[:, 0], s[:, 1], s[:, 2]
        self.area = self.lx * self.ly
        self.total_volume = float(np.sum(self.area * self.h))
        # bottom-face centres relative to the CG (the engine works about the CG)
        self.bottom = c - np.column_stack([np.zeros(self.n), np.zeros(self.n), 0.5 * self.h])
        self.bottom_g = self.bottom - self.r_g
        self._kx = self.lx**2 / 12.0
        self._ky = self.ly**2 / 12.0
        self._hx = 0.5 * self.lx
        self._hy = 0.5 * self.ly
        self._H = np.column_stack([self._hx, self._hy])
        self._K2 = np.column_stack([self._kx, self._ky])
        self._c_buf = np.empty((self.n, 3))
        self._slope_ref: np.ndarray | None = None
        self._rho_g = math.nan
        self._S = np.zeros((self.n, 3))
        self._S[:, 2] = 1.0
        self._rgi = np.ones(self.n)

    def _normal_dirs(self, slope: np.ndarray, rho_g: float) -> np.ndarray:
        """(-s_x, -s_y, 1) per element and rho g / |.|, cached while the slope array is the
        same object (the engine keeps one array per field sample)."""
        if slope is not self._slope_ref or rho_g != self._rho_g:
            self._slope_ref, self._rho_g = slope, rho_g
            self._S[:, 0] = -slope[:, 0]
            self._S[:, 1] = -slope[:, 1]
            self._rgi = rho_g / np.sqrt(1.0 + slope[:, 0] ** 2 + slope[:, 1] ** 2)
        return self._S

    def wrench(
        self,
        R: np.ndarray,
        p_g: np.ndarray,
        eta: np.ndarray,
        slope: np.ndarray,
        rho_g: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Buoyancy on every element.

        ``R``: body -> world rotation, ``p_g``: world position of the CG, ``eta`` (N,) surface
        elevation and ``slope`` (N, 2) at the elements' (x, y), ``rho_g`` = rho * g.
        Returns (wrench (6,) about the CG in the body frame, submerged volume (N,), wet height
        d (N,)).
        """
        S = self._normal_dirs(slope, rho_g)  # (N, 3) rows (-s_x, -s_y, 1)
        SR = S @ R  # rows: R^T (-s_x, -s_y, 1), the unnormalised normal in the body frame
        # boats past 84 deg of heel: keep the column model finite
        inv33 = 1.0 / max(R[2, 2], 0.1)
        # wet height over the bottom-face centre, along body z; its slopes over the face are
        # d f / d xi = (s . R[:2, 0] - R[2, 0]) / R33 = -SR[:, 0] / R33 (and zeta: column 1)
        f = (eta - (self.bottom_g @ R[2] + p_g[2])) * inv33
        d = np.minimum(np.maximum(f, 0.0), self.h)
        vol = self.area * d
        spread = (np.abs(SR[:, :2]) * self._H).sum(axis=1) * inv33 + 1e-12
        w = np.minimum(np.maximum(np.minimum(f, self.h - f) / spread, 0.0), 1.0)
        wd = w / np.maximum(d, 1e-9) * -inv33
        # centroid of the wet part, body frame, relative to the CG:
        # bottom centre + (g_xi lx^2, g_zeta ly^2) / (12 d) faded by w, + d/2 up
        C = self._c_buf
        np.multiply(SR[:, :2], wd[:, None] * self._K2, out=C[:, :2])
        np.multiply(d, 0.5, out=C[:, 2])
        C += self.bottom_g
        # rho g V along the unit surface normal, body frame
        F = (vol * self._rgi)[:, None] * SR
        G = C.T @ F  # sum_i c_i F_i^T: the moments are its antisymmetric part
        out = np.empty(6)
        out[:3] = F.sum(axis=0)
        out[3] = G[1, 2] - G[2, 1]
        out[4] = G[2, 0] - G[0, 2]
        out[5] = G[0, 1] - G[1, 0]
        return out, vol, d

    def column_points(self, R: np.ndarray, p_g: np.ndarray) -> np.ndarray:
        """World (x, y, 0) of every element centre: where the waves are sampled."""
        pts = (self.centers - self.r_g) @ R.T + p_g
        pts[:, 2] = 0.0
        return pts


def hull_grid(
    length: float,
    beam: float,
    height: float,
    nx: int,
    ny: int,
    *,
    bow_fraction: float = 0.0,
    bow_beam: float = 0.0,
    x_center: float = 0.0,
    z_bottom: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Box elements for a flat-bottomed, wall-sided hull of ``length`` x ``beam`` x ``height``.

    ``nx`` slices along the length, ``ny`` across the beam; the forward ``bow_fraction`` of the
    length narrows linearly to ``bow_beam`` at the stem (each slice keeps the beam at its centre).
    The body origin is at midship (``x_center``) on the centreline, ``z_bottom`` at the keel.
    Returns (centres (nx*ny, 3), sizes (nx*ny, 3)).
    """
    if nx < 1 or ny < 1:
        raise ValueError("nx and ny must be at least 1")
    lx = length / nx
    xs = x_center - 0.5 * length + lx * (np.arange(nx) + 0.5)
    x_bow0 = x_center + 0.5 * length - bow_fraction * length
    centers, sizes = [], []
    for x in xs:
        b = beam
        if bow_fraction > 0 and x > x_bow0:
            frac = (x - x_bow0) / (bow_fraction * length)
            b = beam + (bow_beam - beam) * frac
        ly = b / ny
        for j in range(ny):
            y = -0.5 * b + ly * (j + 0.5)
            centers.append((x, y, z_bottom + 0.5 * height))
            sizes.append((lx, ly, height))
    return np.array(centers), np.array(sizes)


def equilibrium(
    elements: BuoyancyElements,
    mass: float,
    g: float,
    rho: float,
    yaw: float = 0.0,
    extra_body_wrench: np.ndarray | None = None,
) -> tuple[float, float, float]:
    """Heave (world z of the CG), roll and pitch (rad) at which the boat floats at rest in flat
    water: buoyancy + weight (+ a constant body-frame wrench about the CG) balance in heave, roll
    and pitch.  Solved with ``scipy.optimize.root`` (hybrid Powell)."""
    rho_g = rho * g
    n = elements.n
    zero_eta, zero_s = np.zeros(n), np.zeros((n, 2))
    extra = np.zeros(6) if extra_body_wrench is None else np.asarray(extra_body_wrench, float)

    def residual(x: np.ndarray) -> np.ndarray:
        z, phi, theta = x
        R = Rzyx(phi, theta, yaw)
        wb, _, _ = elements.wrench(R, np.array([0.0, 0.0, z]), zero_eta, zero_s, rho_g)
        # totals in the world frame: buoyancy + weight + extra
        F = R @ (wb[:3] + extra[:3]) + np.array([0.0, 0.0, -mass * g])
        M = R @ (wb[3:] + extra[3:])
        return np.array([F[2] / (mass * g), M[0] / (mass * g), M[1] / (mass * g)])

    if rho * elements.total_volume <= mass:
        raise ValueError(
            f"the boat sinks: mass {mass} kg > rho V = {rho * elements.total_volume:.4g} kg "
            f"(buoyancy elements hold {elements.total_volume:.4g} m^3)"
        )

    def heave(z: float) -> float:
        wb, _, _ = elements.wrench(
            Rzyx(0.0, 0.0, yaw), np.array([0.0, 0.0, z]), zero_eta, zero_s, rho_g
        )
        return wb[2] + extra[2] - mass * g

    # first guess: upright heave balance by bracketing (the heave force is monotonic in z)
    top = float(np.max(elements.bottom_g[:, 2] + elements.h))
    bottom = float(np.min(elements.bottom_g[:, 2]))
    z0 = brentq(heave, -top, -bottom, xtol=1e-12)
    sol = root(residual, np.array([z0, 0.0, 0.0]), method="hybr", options={"xtol": 1e-12})
    if np.max(np.abs(residual(sol.x))) > 1e-9:
        raise ValueError(
            f"no floating equilibrium found (mass {mass} kg vs hull volume "
            f"{elements.total_volume:.4g} m^3 = {rho * elements.total_volume:.4g} kg): "
            f"{sol.message}"
        )
    return float(sol.x[0]), float(sol.x[1]), float(sol.x[2])
