"""Hydrodynamic added mass and damping on the velocity relative to the water (Fossen 2021, ch. 6
and §10.3).

    tau_hyd = -C_A(nu_r) nu_r - D_l nu_r - D_n(nu_r) nu_r - |u_r| D_s nu_r,   nu_r = nu - nu_c

D_s = diag(d_s) holds damping that grows with the forward speed u_r, as the lift of a hull or
keel does (the manoeuvring derivatives Y_|u|v, N_|u|r; Fossen 2021 §6.4).

``nu_c`` is the current velocity at the hull in the body frame (its angular part is zero for an
irrotational current).  The added-mass inertia term -M_A nu_dot is not part of ``tau_hyd``: the
engine moves it to the left-hand side, (M_RB + M_A) nu_dot (see ``docs/physics.md``).  Matrices
are about the centre of gravity, body frame FLU; diagonal terms are the same as in Fossen's FRD.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wakefield.models.rigid_body import coriolis_force


def _matrix(value: Sequence[float] | Sequence[Sequence[float]], name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape == (6,):
        return np.diag(a)
    if a.shape == (6, 6):
        return a
    raise ValueError(f"{name} must have 6 values (diagonal) or 6x6, got shape {a.shape}")


class Hydrodynamics:
    """Added mass M_A, linear damping D_l and diagonal quadratic damping D_n (all positive)."""

    def __init__(
        self,
        added_mass: Sequence[float] | Sequence[Sequence[float]],
        linear: Sequence[float] | Sequence[Sequence[float]],
        quadratic: Sequence[float],
        speed: Sequence[float] | None = None,
    ) -> None:
        self.M_A = _matrix(added_mass, "added_mass")
        self.M_A = 0.5 * (self.M_A + self.M_A.T)  # the potential-flow M_A is symmetric
        self.D_l = _matrix(linear, "linear damping")
        q = np.asarray(quadratic, dtype=float)
        if q.shape != (6,):
            raise ValueError(f"quadratic damping must have 6 values, got shape {q.shape}")
        self.d_q = q
        self.d_s = np.zeros(6) if speed is None else np.asarray(speed, dtype=float)
        if self.d_s.shape != (6,):
            raise ValueError(f"speed damping must have 6 values, got shape {self.d_s.shape}")
        self.has_coriolis = bool(np.any(self.M_A))
        # fast path for the usual diagonal matrices: plain float arithmetic on six numbers
        self.diagonal = bool(
            np.all(self.M_A == np.diag(np.diag(self.M_A)))
            and np.all(self.D_l == np.diag(np.diag(self.D_l)))
        )
        self._a = tuple(float(x) for x in np.diag(self.M_A))
        self._dl = tuple(float(x) for x in np.diag(self.D_l))
        self._dq = tuple(float(x) for x in q)
        self._ds = tuple(float(x) for x in self.d_s)

    def coriolis(self, nu_r: np.ndarray) -> np.ndarray:
        """-C_A(nu_r) nu_r: the added-mass Coriolis-centripetal force (Fossen 2021 §6.3), incl.
        the Munk moment."""
        if not self.has_coriolis:
            return np.zeros(6)
        return -coriolis_force(self.M_A, nu_r)

    def damping(self, nu_r: np.ndarray) -> np.ndarray:
        """-(D_l + D_n(nu_r) + |u_r| D_s) nu_r with D_n = diag(d_q |nu_r|) (Fossen 2021 §6.4)."""
        return -(self.D_l @ nu_r) - (self.d_q * np.abs(nu_r) + self.d_s * abs(nu_r[0])) * nu_r

    def tau(self, nu_r: np.ndarray) -> np.ndarray:
        """Total hydrodynamic wrench (6,) about the CG, body frame."""
        if not self.diagonal:
            return self.coriolis(nu_r) + self.damping(nu_r)
        u, v, w, p, q, r = nu_r.tolist()
        A1, A2, A3, A4, A5, A6 = self._a
        a1, a2, a3, b1, b2, b3 = A1 * u, A2 * v, A3 * w, A4 * p, A5 * q, A6 * r
        # C_A(nu_r) nu_r = [omega x a; v x a + omega x b], [a; b] = M_A nu_r (as
        # rigid_body.coriolis_force), then -(D_l + D_n) nu_r
        c = (
            q * a3 - r * a2,
            r * a1 - p * a3,
            p * a2 - q * a1,
            v * a3 - w * a2 + q * b3 - r * b2,
            w * a1 - u * a3 + r * b1 - p * b3,
            u * a2 - v * a1 + p * b2 - q * b1,
        )
        dl, dq, ds, au = self._dl, self._dq, self._ds, abs(u)
        x = (u, v, w, p, q, r)
        return np.array([-c[i] - (dl[i] + dq[i] * abs(x[i]) + ds[i] * au) * x[i] for i in range(6)])
