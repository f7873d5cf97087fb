"""Rigid-body kinematics and kinetics (Fossen 2021, Handbook of Marine Craft Hydrodynamics and
Motion Control, ch. 2-3).

All matrices are in the body frame FLU (x forward, y port, z up).  FLU is right-handed like
Fossen's FRD, so the cross-product forms (S(a), C_RB from M_RB) hold unchanged.
"""

from __future__ import annotations

import math

import numpy as np


def Smtrx(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix S(a) with S(a) b = a x b (Fossen 2021, eq. 2.10)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation body -> world from roll, pitch, yaw (zyx convention, Fossen 2021 eq. 2.18).

    In ENU/FLU, yaw is counter-clockwise from east and positive roll lowers the starboard side.
    """
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ]
    )


def quat_to_matrix(q: tuple[float, float, float, float] | np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion ``q = [x, y, z, w]`` (body -> world)."""
    x, y, z, w = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.array(
        [
            [1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)],
            [2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)],
            [2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)],
        ]
    )


def rpy_to_quat(phi: float, theta: float, psi: float) -> np.ndarray:
    """Quaternion ``[x, y, z, w]`` of roll, pitch, yaw (zyx), same rotation as ``Rzyx``."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad, zyx) of a rotation matrix (inverse of ``Rzyx``, Fossen eq. 2.69)."""
    phi = math.atan2(R[2, 1], R[2, 2])
    theta = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    psi = math.atan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def M_RB(m: float, r_g: np.ndarray, I_g: np.ndarray) -> np.ndarray:
    """Rigid-body mass matrix about the body origin (Fossen 2021, eq. 3.44).

    ``r_g``: centre of gravity in the body frame (m); ``I_g``: (3, 3) inertia about the CG.
    """
    r_g = np.asarray(r_g, dtype=float)
    S = Smtrx(r_g)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = np.asarray(I_g, dtype=float) - m * S @ S
    return M


def coriolis_from_mass(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Coriolis-centripetal matrix C(nu) of a symmetric mass matrix M (Fossen 2021, Thm 3.2;
    the same form gives C_A from M_A, Fossen 2021 §6.3).  Skew-symmetric, so it does no work."""
    M = 0.5 * (M + M.T)
    a = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
    b = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    Sa = Smtrx(a)
    C[:3, 3:] = -Sa
    C[3:, :3] = -Sa
    C[3:, 3:] = -Smtrx(b)
    return C


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for two 3-vectors (faster than ``np.cross`` for one pair)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def coriolis_force(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) nu for the mass matrix M, without forming C (same as ``coriolis_from_mass @ nu``):
    [w x a; v x a + w x b] with [a; b] = M nu."""
    ab = M @ nu
    a, b = ab[:3], ab[3:]
    v, w = nu[:3], nu[3:]
    out = np.empty(6)
    out[:3] = cross3(w, a)  # -S(a) w = w x a
    out[3:] = cross3(v, a) + cross3(w, b)
    return out
