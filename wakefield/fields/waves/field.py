"""Linear (Airy) wave kinematics of a table of components at batched points and time.

For components ``c`` with amplitude ``a``, wave number ``k``, direction ``theta``, frequency
``omega`` and phase ``phi`` (Fossen 2021 Sec. 10.2; DNV-RP-C205 Sec. 3.2, linear wave theory)::

    psi     = k (x cos theta + y sin theta) - omega t + phi
    eta     = sum a cos psi
    eta_t   = sum a omega sin psi
    slope   = -sum a k (cos theta, sin theta) sin psi
    u_h     =  sum a omega  Fc(z') cos psi (cos theta, sin theta)
    w       =  sum a omega  Fs(z') sin psi
    du_h/dt =  sum a omega^2 Fc(z') sin psi (cos theta, sin theta)
    dw/dt   = -sum a omega^2 Fs(z') cos psi

with ``Fc = cosh k(z'+h) / sinh kh`` and ``Fs = sinh k(z'+h) / sinh kh`` (both ``exp(k z')`` in
deep water).  The accelerations are the local (Eulerian) ones, consistent with linear theory.

Stretching: Wheeler (1970).  A point at ``z`` between the sea bed and the instantaneous surface
is evaluated at ``z' = h (z - eta) / (h + eta)`` (deep water: ``z' = z - eta``), which maps the
wetted column ``[-h, eta]`` onto ``[-h, 0]``, so the crest is not over-predicted as with linear
extrapolation.  Above the surface (``z > eta``) velocity and acceleration are zero; below the
sea bed they are those at the bed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wakefield.fields.base import FieldInfo, check_points
from wakefield.fields.waves.components import Components

# Elements of each (points x components) work array: small blocks stay in cache and are reused
# by the allocator (large temporaries cost page faults on every call: measured 2.5x slower).
CHUNK_ELEMENTS = 1 << 14


class WaveField:
    """The waves field: one table of components, kinematics by direct summation."""

    kind = "waves"

    def __init__(
        self,
        components: Components,
        *,
        depth: float = math.inf,
        seed: int | None = None,
        description: str = "",
        parts: list[dict[str, Any]] | None = None,
    ) -> None:
        self.components = components
        self.depth = float(depth)
        self.seed = seed
        self._description = description
        self._parts = parts or []
        c = components
        self._a = c.amplitude
        self._kx = c.k * np.cos(c.theta)
        self._ky = c.k * np.sin(c.theta)
        self._k = c.k
        self._kx32 = self._kx.astype(np.float32)
        self._ky32 = self._ky.astype(np.float32)
        self._omega = c.omega
        self._phase = c.phase
        aw = c.amplitude * c.omega
        aw2 = aw * c.omega
        ct, st = np.cos(c.theta), np.sin(c.theta)
        # weights of the sin psi terms: eta_t, d eta/dx, d eta/dy
        self._w_sin = np.stack([aw, -c.amplitude * self._kx, -c.amplitude * self._ky], axis=1)
        self._w_uv = np.stack([aw * ct, aw * st], axis=1)  # with Fc cos psi
        self._w_axy = np.stack([aw2 * ct, aw2 * st], axis=1)  # with Fc sin psi
        self._aw = aw
        self._aw2 = aw2
        if math.isfinite(self.depth):
            self._inv_sinh = 1.0 / (1.0 - np.exp(-2.0 * c.k * self.depth))

    # ------------------------------------------------------------------ Field contract
    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        """Elevation, its rate and slope, orbital velocity and acceleration at ``points``."""
        pts = check_points(points)
        n = pts.shape[0]
        out = {
            "elevation": np.zeros(n),
            "elevation_rate": np.zeros(n),
            "slope": np.zeros((n, 2)),
            "velocity": np.zeros((n, 3)),
            "acceleration": np.zeros((n, 3)),
        }
        if self._a.size == 0 or n == 0:
            return out
        step = max(1, CHUNK_ELEMENTS // self._a.size)
        for i0 in range(0, n, step):
            self._sample_chunk(pts[i0 : i0 + step], float(t), out, slice(i0, i0 + step))
        return out

    def info(self) -> FieldInfo:
        c = self.components
        main = max(self._parts, key=lambda p: p.get("hs", 0.0), default={})
        return FieldInfo(
            kind=self.kind,
            description=self._description,
            units={
                "elevation": "m",
                "elevation_rate": "m/s",
                "slope": "1",
                "velocity": "m/s",
                "acceleration": "m/s^2",
            },
            seed=self.seed,
            extra={
                "spectra": [p.get("type") for p in self._parts],
                "hs": 4.0 * math.sqrt(c.m0),
                "tp": main.get("tp"),
                "direction_deg": main.get("direction_deg"),
                "depth": self.depth if math.isfinite(self.depth) else None,
                "n_components": c.size,
                "component_table": [c.size, 5],
                "stretching": "wheeler",
                "parts": self._parts,
            },
        )

    # ------------------------------------------------------------------ helpers
    def _phase_matrix(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """Phases ``psi`` (n, C), float32, reduced about the centroid of the points.

        ``psi = k.(x - xc) + [k.xc + phi - omega t]``: the bracket is per component and reduced
        modulo 2 pi in double precision, so the single-precision part only carries ``k.(x - xc)``
        (absolute phase error about ``6e-8 |k.(x - xc)|`` rad).  Single-precision sin/cos are
        several times faster than double precision ones with numpy's SIMD kernels.
        """
        xc = float(np.mean(x)) if x.size else 0.0
        yc = float(np.mean(y)) if y.size else 0.0
        base = np.mod(self._kx * xc + self._ky * yc + self._phase - self._omega * t, 2 * math.pi)
        psi = np.multiply.outer((x - xc).astype(np.float32), self._kx32)
        psi += np.multiply.outer((y - yc).astype(np.float32), self._ky32)
        psi += base.astype(np.float32)
        return psi

    def elevation(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """Surface elevation only (m) at horizontal positions ``x, y`` (1-D arrays)."""
        x = np.asarray(x, dtype=np.float64).ravel()
        y = np.asarray(y, dtype=np.float64).ravel()
        out = np.empty(x.size)
        step = max(1, CHUNK_ELEMENTS // max(1, self._a.size))
        for i0 in range(0, x.size, step):
            s = slice(i0, i0 + step)
            out[s] = np.cos(self._phase_matrix(x[s], y[s], t)) @ self._a
        return out

    def _depth_factors(self, zs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``Fc, Fs`` of shape (n, C) at stretched depths ``zs`` (n,), ``-h <= zs <= 0``."""
        e1 = np.exp(np.multiply.outer(zs, self._k))
        if not math.isfinite(self.depth):
            return e1, e1
        # cosh k(z+h)/sinh kh = (e^{kz} + e^{-k(z+2h)}) / (1 - e^{-2kh}), overflow-free
        e2 = np.exp(-np.multiply.outer(zs + 2.0 * self.depth, self._k))
        return (e1 + e2) * self._inv_sinh, (e1 - e2) * self._inv_sinh

    def _sample_chunk(self, p: np.ndarray, t: float, out: dict[str, np.ndarray], s: slice) -> None:
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        psi = self._phase_matrix(x, y, t)
        cos = np.cos(psi)
        sin = np.sin(psi, out=psi)
        eta = cos @ self._a
        rates = sin @ self._w_sin
        out["elevation"][s] = eta
        out["elevation_rate"][s] = rates[:, 0]
        out["slope"][s] = rates[:, 1:]
        wet = z <= eta
        if not np.any(wet):
            return
        h = self.depth
        if math.isfinite(h):
            zs = np.clip(h * (z - eta) / np.maximum(h + eta, 1e-9), -h, 0.0)  # Wheeler
        else:
            zs = np.minimum(z - eta, 0.0)
        fc, fs = self._depth_factors(zs)
        vel = np.empty((p.shape[0], 3))
        acc = np.empty((p.shape[0], 3))
        vel[:, :2] = (cos * fc) @ self._w_uv
        acc[:, :2] = (sin * fc) @ self._w_axy
        vel[:, 2] = (sin * fs) @ self._aw
        acc[:, 2] = -((cos * fs) @ self._aw2)
        vel[~wet] = 0.0
        acc[~wet] = 0.0
        out["velocity"][s] = vel
        out["acceleration"][s] = acc
