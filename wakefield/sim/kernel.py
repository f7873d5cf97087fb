"""The per-step force model and rigid-body update of every boat of a world, in one compiled pass.

This is ``wakefield.models.boat.BoatModel.wrench`` (the readable numpy reference, one boat at a
time) evaluated for all boats over structure-of-arrays (``wakefield.sim.fleet``), compiled with
numba (``cache=True``: compiled once per machine, ~10 s, then loaded from ``__pycache__``).
Each block cites the same equations as the reference module it mirrors; ``tests/test_kernel.py``
checks the two against each other boat type by boat type, source by source.

Per boat and step, body frame FLU about the centre of gravity (CG), Fossen (2021) notation:

    tau = g(eta) + tau_buoyancy + tau_hyd(nu_r) + tau_prop + tau_foils + tau_wind
    (M_RB + M_A) nu_dot = tau - C_RB(nu) nu                        (seed eq. 1, Fossen eq. 6.1)

and a free-floating boat is advanced by semi-implicit (symplectic) Euler in the world frame, the
scheme pybullet (Bullet) uses for a rigid body:

    v_w += dt R (v_dot + w x v),   omega_w += dt R w_dot,   p += dt v_w,   q = exp(dt omega_w) q

A boat close to an obstacle or to another boat of its episode is instead handed to pybullet for
the step (``owned``): the kernel computes its wrench and the wrench pybullet must apply,
``K tau + (I - K) C_RB(nu) nu`` with ``K = M_RB (M_RB + M_A)^-1`` (``models/boat.py``), and
pybullet integrates it with the contacts.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
# sources of tau, in the order of wakefield.models.boat.SOURCES
GRAVITY, BUOYANCY, HYDRO, PROPULSION, FOILS, WIND = range(6)


@njit(cache=True, error_model="numpy", inline="always")
def _wrap(x: float) -> float:
    """x wrapped to [-pi, pi] (math.remainder(x, 2 pi))."""
    return x - _TWO_PI * round(x / _TWO_PI)


@njit(cache=True, error_model="numpy", inline="always")
def _rot(q: np.ndarray, R: np.ndarray) -> None:
    """R (3, 3) = rotation body -> world of the unit quaternion q = [x, y, z, w]."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    R[0, 0] = 1.0 - 2.0 * (yy + zz)
    R[0, 1] = 2.0 * (xy - wz)
    R[0, 2] = 2.0 * (xz + wy)
    R[1, 0] = 2.0 * (xy + wz)
    R[1, 1] = 1.0 - 2.0 * (xx + zz)
    R[1, 2] = 2.0 * (yz - wx)
    R[2, 0] = 2.0 * (xz - wy)
    R[2, 1] = 2.0 * (yz + wx)
    R[2, 2] = 1.0 - 2.0 * (xx + yy)


@njit(cache=True, error_model="numpy", inline="always")
def _body(R: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
    """out = R^T a (world -> body)."""
    for j in range(3):
        out[j] = R[0, j] * a[0] + R[1, j] * a[1] + R[2, j] * a[2]


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# -- foils (wakefield.models.foils) --------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _foil_coefficients(alpha, fp, tab, n_tab, one_sided, full_circle):
    """(C_L, C_D) at angle of attack alpha: lifting line below stall, flat plate past it, a
    logistic blend between (Beard & McLain 2012 eq. 4.10), or the foil's own table.
    ``fp`` = [a0, cl_max, stall, width, cd0, k_ind, k_ps]."""
    a = _wrap(alpha)
    if n_tab > 0:
        sign = 1.0
        if not full_circle:
            if a > _HALF_PI and tab[n_tab - 1, 0] < math.pi - 1e-9:
                a -= math.pi
            elif a < -_HALF_PI:
                a += math.pi
        if one_sided and a < 0.0:
            a, sign = -a, -1.0
        cl = np.interp(a, tab[:n_tab, 0], tab[:n_tab, 1])
        cd = np.interp(a, tab[:n_tab, 0], tab[:n_tab, 2])
        return sign * cl, cd
    a0, cl_max, stall, width, cd0, k_ind, k_ps = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], fp[6]
    b = a  # a symmetric section repeats every pi
    if b > _HALF_PI:
        b -= math.pi
    elif b < -_HALF_PI:
        b += math.pi
    cl_att = max(-cl_max, min(cl_max, a0 * b))  # C_L = a0 alpha, C_D = C_D0 + k C_L^2
    cd_att = cd0 + k_ind * cl_att * cl_att
    sb, cb = math.sin(b), math.cos(b)  # flat plate C_N = 2 k sin(a) (Hoerner)
    cl_sep = 2.0 * k_ps * sb * cb
    cd_sep = 2.0 * k_ps * sb * sb + cd0
    x = (abs(b) - stall - 0.5 * width) / (0.125 * width)
    if x > 40.0:
        w = 1.0
    elif x < -40.0:
        w = 0.0
    else:
        w = 1.0 / (1.0 + math.exp(-x))
    return (1.0 - w) * cl_att + w * cl_sep, (1.0 - w) * cd_att + w * cd_sep


@njit(cache=True, error_model="numpy")
def _foil_force(v, angle, rho, area, s, c0, n0, lo, hi, fp, tab, n_tab, one_sided, full_circle,
                out):  # fmt: skip
    """Force (3,) on a foil in the relative flow ``v`` (body):
    F = 1/2 rho A |v_p| (C_L (v_p x s) + C_D v_p), v_p the flow across the span (seed eq. 2)."""
    angle = min(hi, max(lo, angle))
    vs = v[0] * s[0] + v[1] * s[1] + v[2] * s[2]
    px, py, pz = v[0] - vs * s[0], v[1] - vs * s[1], v[2] - vs * s[2]
    speed2 = px * px + py * py + pz * pz
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if speed2 < 1e-18:
        return
    speed = math.sqrt(speed2)
    ca, sa = math.cos(angle), math.sin(angle)
    cx, cy, cz = c0[0] * ca + n0[0] * sa, c0[1] * ca + n0[1] * sa, c0[2] * ca + n0[2] * sa
    nx, ny, nz = n0[0] * ca - c0[0] * sa, n0[1] * ca - c0[1] * sa, n0[2] * ca - c0[2] * sa
    cos_a = -(px * cx + py * cy + pz * cz)
    sin_a = px * nx + py * ny + pz * nz
    cl, cd = _foil_coefficients(math.atan2(sin_a, cos_a), fp, tab, n_tab, one_sided, full_circle)
    k = 0.5 * rho * area * speed
    lx, ly, lz = _cross(px, py, pz, s[0], s[1], s[2])
    out[0] = k * (cl * lx + cd * px)
    out[1] = k * (cl * ly + cd * py)
    out[2] = k * (cl * lz + cd * pz)


# -- hull wind load (wakefield.models.windload, Fossen 2021 §10.1, Blendermann 1994) -------------
@njit(cache=True, error_model="numpy")
def _wind_load(ax, ay, fr, rho_air, wp, kind, wtab, n_wtab, ref, out):
    """Wind wrench (6,) about the body origin, FLU, from the relative air velocity (ax, ay) and
    the freeboard ratio ``fr``.  ``wp`` = [CD_t, CD_bow, CD_stern, delta, kappa, A_F, A_L, L_oa,
    s_H, s_L]; ``kind`` 1 = Blendermann, 2 = table [gamma, C_X, C_Y, C_K, C_N]."""
    for j in range(6):
        out[j] = 0.0
    V2 = ax * ax + ay * ay
    fr = max(0.0, fr)
    if V2 < 1e-18 or fr <= 0.0:
        return
    A_F, A_L, L_oa, s_H, s_L = wp[5] * fr, wp[6] * fr, wp[7], wp[8] * fr, wp[9]
    gamma = -math.atan2(ay, -ax)  # Fossen eq. 10.10 (FLU -> x forward, y starboard)
    g = _wrap(gamma)
    if kind == 2:
        sgn = -1.0 if g < 0 else 1.0
        a = abs(g)
        CX = np.interp(a, wtab[:n_wtab, 0], wtab[:n_wtab, 1])
        CY = sgn * np.interp(a, wtab[:n_wtab, 0], wtab[:n_wtab, 2])
        CK = sgn * np.interp(a, wtab[:n_wtab, 0], wtab[:n_wtab, 3])
        CN = sgn * np.interp(a, wtab[:n_wtab, 0], wtab[:n_wtab, 4])
    else:
        CD_t, delta, kappa = wp[0], wp[3], wp[4]
        CD_lAF = wp[1] if abs(g) <= _HALF_PI else wp[2]
        CD_l = CD_lAF * A_F / A_L
        s2 = math.sin(2.0 * g)
        den = 1.0 - 0.5 * delta * (1.0 - CD_l / CD_t) * s2 * s2
        CX = -CD_lAF * math.cos(g) / den
        CY = CD_t * math.sin(g) / den
        CK = kappa * (s_H / (A_L / L_oa)) * CY
        CN = (s_L / L_oa - 0.18 * (abs(g) - _HALF_PI)) * CY
    q = 0.5 * rho_air * V2
    X = q * CX * A_F  # Fossen eq. 10.11
    Y = -q * CY * A_L  # FRD -> FLU
    K = q * CK * A_L * (A_L / L_oa)
    N = -q * CN * A_L * L_oa
    out[0], out[1] = X, Y
    out[3] = K - ref[2] * Y
    out[4] = ref[2] * X
    out[5] = N + ref[0] * Y - ref[1] * X


# -- one boat's wrench, source by source (each writes its row of F_src[i]) ----------------------
@njit(cache=True, error_model="numpy")
def buoyancy(i, t, R, p_g, has_waves, e0, e1, n_hull, el_center, el_bottom, el_h, el_area, el_H,
             el_K2, el_c0, el_rate, el_slope, el_S, el_rgi, F_src):  # fmt: skip
    """Buoyancy elements under the local wave surface (models/buoyancy.py): rho g V along the
    surface normal at each element's wet centroid.  Returns (submerged volume of the hull
    elements, of all elements)."""
    inv33 = 1.0 / max(R[2, 2], 0.1)  # boats past 84 deg of heel: keep the column model finite
    pgx, pgy, pgz = p_g[i, 0], p_g[i, 1], p_g[i, 2]
    vol_hull = vol_all = 0.0
    X = Y = Z = K = M = N = 0.0
    e_hull = e0[i] + n_hull[i]
    waves = has_waves[i]
    for e in range(e0[i], e1[i]):
        # surface elevation at the element: held sample extrapolated to first order
        # eta = eta_s + eta_t (t - t_s) + slope . (xy - xy_s) = c0 + eta_t t + slope . xy
        eta = 0.0
        if waves:
            cx, cy, cz = el_center[e, 0], el_center[e, 1], el_center[e, 2]
            x = R[0, 0] * cx + R[0, 1] * cy + R[0, 2] * cz + pgx
            y = R[1, 0] * cx + R[1, 1] * cy + R[1, 2] * cz + pgy
            eta = el_c0[e] + el_rate[e] * t + el_slope[e, 0] * x + el_slope[e, 1] * y
        # SR = R^T (-s_x, -s_y, 1): the unnormalised surface normal in the body frame
        S0, S1, S2 = el_S[e, 0], el_S[e, 1], el_S[e, 2]
        sr0 = S0 * R[0, 0] + S1 * R[1, 0] + S2 * R[2, 0]
        sr1 = S0 * R[0, 1] + S1 * R[1, 1] + S2 * R[2, 1]
        sr2 = S0 * R[0, 2] + S1 * R[1, 2] + S2 * R[2, 2]
        bx, by, bz = el_bottom[e, 0], el_bottom[e, 1], el_bottom[e, 2]
        h = el_h[e]
        # wet height over the bottom-face centre, along body z
        f = (eta - (bx * R[2, 0] + by * R[2, 1] + bz * R[2, 2] + pgz)) * inv33
        d = min(max(f, 0.0), h)
        vol = el_area[e] * d
        vol_all += vol
        if e < e_hull:
            vol_hull += vol
        if vol == 0.0:
            continue
        # centroid of the wet part: bottom centre + (g_xi lx^2, g_zeta ly^2) / (12 d) faded
        # near the dry and the submerged limits, + d/2 up
        spread = (abs(sr0) * el_H[e, 0] + abs(sr1) * el_H[e, 1]) * inv33 + 1e-12
        wgt = min(max(min(f, h - f) / spread, 0.0), 1.0)
        wd = wgt / max(d, 1e-9) * -inv33
        c0 = sr0 * wd * el_K2[e, 0] + bx
        c1 = sr1 * wd * el_K2[e, 1] + by
        c2 = 0.5 * d + bz
        k = vol * el_rgi[e]  # rho g V / |n|
        fx, fy, fz = k * sr0, k * sr1, k * sr2
        X += fx
        Y += fy
        Z += fz
        K += c1 * fz - c2 * fy
        M += c2 * fx - c0 * fz
        N += c0 * fy - c1 * fx
    F_src[i, BUOYANCY, 0], F_src[i, BUOYANCY, 1], F_src[i, BUOYANCY, 2] = X, Y, Z
    F_src[i, BUOYANCY, 3], F_src[i, BUOYANCY, 4], F_src[i, BUOYANCY, 5] = K, M, N
    return vol_hull, vol_all


@njit(cache=True, error_model="numpy")
def hydrodynamics(i, R, v, w, current, M_A, D_l, d_q, d_s, F_src):
    """tau_hyd = -C_A(nu_r) nu_r - (D_l + D_n(nu_r) + |u_r| D_s) nu_r on nu_r = nu - nu_c,
    nu_c = R^T v_c (Fossen 2021 §6.3, §6.4, §10.3; models/hydrodynamics.py)."""
    c = current[i]
    n0 = v[0] - (R[0, 0] * c[0] + R[1, 0] * c[1] + R[2, 0] * c[2])
    n1 = v[1] - (R[0, 1] * c[0] + R[1, 1] * c[1] + R[2, 1] * c[2])
    n2 = v[2] - (R[0, 2] * c[0] + R[1, 2] * c[1] + R[2, 2] * c[2])
    nr = (n0, n1, n2, w[0], w[1], w[2])
    # C_A(nu_r) nu_r = [w x a; v x a + w x b], [a; b] = M_A nu_r
    ab = [0.0] * 6
    for r in range(6):
        acc = 0.0
        for k in range(6):
            acc += M_A[i, r, k] * nr[k]
        ab[r] = acc
    ca0, ca1, ca2 = _cross(w[0], w[1], w[2], ab[0], ab[1], ab[2])
    cb0, cb1, cb2 = _cross(n0, n1, n2, ab[0], ab[1], ab[2])
    cc0, cc1, cc2 = _cross(w[0], w[1], w[2], ab[3], ab[4], ab[5])
    C = (ca0, ca1, ca2, cb0 + cc0, cb1 + cc1, cb2 + cc2)
    au = abs(n0)
    for r in range(6):
        lin = 0.0
        for k in range(6):
            lin += D_l[i, r, k] * nr[k]
        F_src[i, HYDRO, r] = -C[r] - lin - (d_q[i, r] * abs(nr[r]) + d_s[i, r] * au) * nr[r]


@njit(cache=True, error_model="numpy")
def propulsion(i, t, R, v, w, p_g, has_waves, current, wind, thrust_scale, t0, t1, th_r, th_dir,
               th_joint, th_alpha, th_radius, th_air, th_v0, th_tmax, th_target, th_thrust,
               th_c0, th_rate, th_slope, jt_pos, F_src):  # fmt: skip
    """Thrusters (models/propulsion.py): first-order motor lag, emergence under the local wave
    surface, thrust loss with the advance speed (Fossen 2021 §9.1), direction (azimuth joint),
    times the boat's ``thrust_scale`` (its battery's voltage, models/battery.py)."""
    X = Y = Z = K = M = N = 0.0
    for k in range(t0[i], t1[i]):
        th_thrust[k] += (th_target[k] - th_thrust[k]) * th_alpha[k]  # exact over one step
        T = th_thrust[k]
        if T == 0.0:
            continue
        rx, ry, rz = th_r[k, 0], th_r[k, 1], th_r[k, 2]
        z = p_g[i, 2] + R[2, 0] * rx + R[2, 1] * ry + R[2, 2] * rz
        eta = 0.0
        if has_waves[i]:
            x = R[0, 0] * rx + R[0, 1] * ry + R[0, 2] * rz + p_g[i, 0]
            y = R[1, 0] * rx + R[1, 1] * ry + R[1, 2] * rz + p_g[i, 1]
            eta = th_c0[k] + th_rate[k] * t + th_slope[k, 0] * x + th_slope[k, 1] * y
        e = min(1.0, max(0.0, 0.5 + (eta - z) / (2.0 * th_radius[k])))
        if th_air[k]:
            e = 1.0 - e
        dx, dy, dz = th_dir[k, 0], th_dir[k, 1], th_dir[k, 2]
        j = th_joint[k]
        if j >= 0:  # azimuth joint: turn the horizontal part of the direction
            ca, sa = math.cos(jt_pos[j]), math.sin(jt_pos[j])
            dx, dy = ca * dx - sa * dy, sa * dx + ca * dy
        if th_v0[k] > 0.0:
            fl = wind[i] if th_air[k] else current[i]
            ux = v[0] - (R[0, 0] * fl[0] + R[1, 0] * fl[1] + R[2, 0] * fl[2])
            uy = v[1] - (R[0, 1] * fl[0] + R[1, 1] * fl[1] + R[2, 1] * fl[2])
            uz = v[2] - (R[0, 2] * fl[0] + R[1, 2] * fl[1] + R[2, 2] * fl[2])
            wx, wy, wz = _cross(w[0], w[1], w[2], rx, ry, rz)
            va = (ux + wx) * dx + (uy + wy) * dy + (uz + wz) * dz
            if va * T > 0.0:
                e *= max(0.0, 1.0 - abs(va) / th_v0[k] * math.sqrt(th_tmax[k] / abs(T)))
        e *= thrust_scale[i]
        fx, fy, fz = T * e * dx, T * e * dy, T * e * dz
        X += fx
        Y += fy
        Z += fz
        mx, my, mz = _cross(rx, ry, rz, fx, fy, fz)
        K += mx
        M += my
        N += mz
    F_src[i, PROPULSION, 0], F_src[i, PROPULSION, 1], F_src[i, PROPULSION, 2] = X, Y, Z
    F_src[i, PROPULSION, 3], F_src[i, PROPULSION, 4], F_src[i, PROPULSION, 5] = K, M, N


@njit(cache=True, error_model="numpy")
def foils(i, R, v, w, rho_water, rho_air, f0, f1, fo_air, fo_r, fo_s, fo_c0, fo_n0, fo_area,
          fo_joint, fo_lo, fo_hi, fo_p, fo_tab, fo_ntab, fo_one_sided, fo_full, fo_vel, fo_vrel,
          jt_pos, F_src, tmp3):  # fmt: skip
    """Lift and drag of rudders, keels and sails (models/foils.py) in the flow relative to their
    centre of effort, v_rel = R^T v_fluid - (v + w x r) (seed eq. 3)."""
    X = Y = Z = K = M = N = 0.0
    for k in range(f0[i], f1[i]):
        vf = fo_vel[k]
        rx, ry, rz = fo_r[k, 0], fo_r[k, 1], fo_r[k, 2]
        wx, wy, wz = _cross(w[0], w[1], w[2], rx, ry, rz)
        for j in range(3):
            fo_vrel[k, j] = R[0, j] * vf[0] + R[1, j] * vf[1] + R[2, j] * vf[2] - v[j]
        fo_vrel[k, 0] -= wx
        fo_vrel[k, 1] -= wy
        fo_vrel[k, 2] -= wz
        ang = jt_pos[fo_joint[k]] if fo_joint[k] >= 0 else 0.0
        rho = rho_air if fo_air[k] else rho_water
        _foil_force(fo_vrel[k], ang, rho, fo_area[k], fo_s[k], fo_c0[k], fo_n0[k], fo_lo[k],
                    fo_hi[k], fo_p[k], fo_tab[k], fo_ntab[k], fo_one_sided[k], fo_full[k],
                    tmp3)  # fmt: skip
        X += tmp3[0]
        Y += tmp3[1]
        Z += tmp3[2]
        mx, my, mz = _cross(rx, ry, rz, tmp3[0], tmp3[1], tmp3[2])
        K += mx
        M += my
        N += mz
    F_src[i, FOILS, 0], F_src[i, FOILS, 1], F_src[i, FOILS, 2] = X, Y, Z
    F_src[i, FOILS, 3], F_src[i, FOILS, 4], F_src[i, FOILS, 5] = K, M, N


@njit(cache=True, error_model="numpy")
def hull_wind(i, R, v, w, wind, vol_hull, rho_air, wind_kind, wind_p, wind_tab, n_wind_tab,
              wind_ref, r_air, r_g, hull_height, freeboard0, hull_area, F_src, out6):  # fmt: skip
    """Wind on the hull above the waterline (models/windload.py): the areas scale with the
    freeboard left, from the mean draft of the hull elements."""
    if wind_kind[i] == 0:
        for j in range(6):
            F_src[i, WIND, j] = 0.0
        return
    wi = wind[i]
    rx, ry, rz = r_air[i, 0], r_air[i, 1], r_air[i, 2]
    wx, wy, _ = _cross(w[0], w[1], w[2], rx, ry, rz)
    ax = R[0, 0] * wi[0] + R[1, 0] * wi[1] + R[2, 0] * wi[2] - (v[0] + wx)
    ay = R[0, 1] * wi[0] + R[1, 1] * wi[1] + R[2, 1] * wi[2] - (v[1] + wy)
    ratio = (hull_height[i] - vol_hull / hull_area[i]) / freeboard0[i]
    _wind_load(ax, ay, ratio, rho_air, wind_p[i], wind_kind[i], wind_tab[i], n_wind_tab[i],
               wind_ref[i], out6)  # fmt: skip
    # about the body origin -> about the CG
    mx, my, mz = _cross(r_g[i, 0], r_g[i, 1], r_g[i, 2], out6[0], out6[1], out6[2])
    out6[3] -= mx
    out6[4] -= my
    out6[5] -= mz
    for j in range(6):
        F_src[i, WIND, j] = out6[j]


# -- proximity: which boats pybullet must own for the contacts -------------------------------
@njit(cache=True, error_model="numpy")
def _obstacle_distance(px, py, pz, kind, pos, cos_y, sin_y, half):
    """Distance from a point to a static obstacle (0 inside): a vertical cylinder (kind 0, half
    = [radius, radius, half height]) or a box turned by yaw about z (kind 1, half extents)."""
    dx, dy, dz = px - pos[0], py - pos[1], pz - pos[2]
    if kind == 0:
        dxy = max(math.sqrt(dx * dx + dy * dy) - half[0], 0.0)
        dzz = max(abs(dz) - half[2], 0.0)
        return math.sqrt(dxy * dxy + dzz * dzz)
    lx = cos_y * dx + sin_y * dy
    ly = -sin_y * dx + cos_y * dy
    qx = max(abs(lx) - half[0], 0.0)
    qy = max(abs(ly) - half[1], 0.0)
    qz = max(abs(dz) - half[2], 0.0)
    return math.sqrt(qx * qx + qy * qy + qz * qz)


@njit(cache=True, error_model="numpy")
def proximity(
    p_g, q, lin, box_c, radius, group, dt, margin, scale,
    ob_kind, ob_pos, ob_cos, ob_sin, ob_half, pair_check, near,
):  # fmt: skip
    """near[i] = boat i's bounding sphere, grown by ``scale`` x (margin + 2 |v| dt), is within
    reach of an obstacle or of a boat of its own ``group``.  Returns the number of near boats."""
    n = len(radius)
    R = np.empty((3, 3))
    cen = np.empty((n, 3))
    reach = np.empty(n)
    for i in range(n):
        _rot(q[i], R)
        for j in range(3):
            cen[i, j] = (
                p_g[i, j] + R[j, 0] * box_c[i, 0] + R[j, 1] * box_c[i, 1] + (R[j, 2] * box_c[i, 2])
            )
        sp = math.sqrt(lin[i, 0] ** 2 + lin[i, 1] ** 2 + lin[i, 2] ** 2)
        reach[i] = radius[i] + scale * (margin + 2.0 * sp * dt)
        near[i] = False
        for o in range(len(ob_kind)):
            d = _obstacle_distance(cen[i, 0], cen[i, 1], cen[i, 2], ob_kind[o], ob_pos[o],
                                   ob_cos[o], ob_sin[o], ob_half[o])  # fmt: skip
            if d < reach[i]:
                near[i] = True
                break
    if pair_check and n > 1:
        # sort and sweep along x
        lo = cen[:, 0] - reach
        order = np.argsort(lo)
        for a in range(n):
            i = order[a]
            hi = cen[i, 0] + reach[i]
            for b in range(a + 1, n):
                j = order[b]
                if lo[j] > hi:
                    break
                if group[i] != group[j]:
                    continue
                dx, dy, dz = cen[i, 0] - cen[j, 0], cen[i, 1] - cen[j, 1], cen[i, 2] - cen[j, 2]
                if dx * dx + dy * dy + dz * dz < (reach[i] + reach[j]) ** 2:
                    near[i] = True
                    near[j] = True
    count = 0
    for i in range(n):
        if near[i]:
            count += 1
    return count


# -- the step --------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", nogil=True)
def step_boats(
    n_steps, k0, dt, g, rho_water, rho_air, owned, stop_if_near,
    # boat state (N)
    p_g, q, lin, ang, lin_prev, ang_prev, k_origin, thrust_scale,
    # boat constants (N)
    mass, inertia, Minv, K, M_A, D_l, d_q, d_s, r_g, current, wind, has_waves,
    wind_kind, wind_p, wind_tab, n_wind_tab, wind_ref, r_air, hull_height, freeboard0, hull_area,
    e0, e1, n_hull, t0, t1, j0, j1, f0, f1,
    # elements (E)
    el_center, el_bottom, el_h, el_area, el_H, el_K2, el_c0, el_rate, el_slope, el_S, el_rgi,
    # thrusters (T)
    th_r, th_dir, th_joint, th_alpha, th_radius, th_air, th_v0, th_tmax,
    th_target, th_thrust, th_c0, th_rate, th_slope,
    # joints (J)
    jt_lo, jt_hi, jt_rate, jt_target, jt_pos,
    # foils (F)
    fo_air, fo_r, fo_s, fo_c0, fo_n0, fo_area, fo_joint, fo_lo, fo_hi, fo_p, fo_tab, fo_ntab,
    fo_one_sided, fo_full, fo_vel, fo_vrel,
    # proximity
    box_c, radius, group, margin, ob_kind, ob_pos, ob_cos, ob_sin, ob_half, pair_check, near,
    # out
    F_src, sub_vol, applied,
    # recorded kinematics (R): after step rec_k[r], boat rec_i[r]'s body origin and attitude
    rec_k, rec_i, rec_kin, rec_q,
):  # fmt: skip
    """Advance every free boat ``n_steps`` steps of ``dt`` from step ``k0``; for boats ``owned``
    by pybullet compute only the wrench to apply (``applied`` (N, 6): world force, world torque
    about the CG) and the actuator states.  With ``stop_if_near`` the loop stops before a step
    at which a free boat comes within reach of an obstacle or another boat.  Returns the steps
    taken.

    ``rec_k`` (ascending) and ``rec_i`` ask for the body-origin kinematics of boat ``rec_i[r]``
    once the world is at step ``rec_k[r]``: ``rec_kin[r]`` gets what ``origin_kinematics``
    gives, ``rec_q[r]`` the quaternion (an IMU samples there without a return to Python)."""
    n = len(mass)
    R = np.empty((3, 3))
    v = np.empty(3)
    w = np.empty(3)
    tmp3 = np.empty(3)
    tmp6 = np.empty(6)
    nu_dot = np.empty(6)
    rhs = np.empty(6)
    rec_next = 0
    for step in range(n_steps):
        if stop_if_near:
            if proximity(p_g, q, lin, box_c, radius, group, dt, margin, 1.0, ob_kind, ob_pos,
                         ob_cos, ob_sin, ob_half, pair_check, near) > 0:  # fmt: skip
                for i in range(n):
                    if near[i] and not owned[i]:
                        return step
        k = k0 + step
        # joints slew towards their targets at their rate limit
        for jj in range(len(jt_pos)):
            d = jt_target[jj] - jt_pos[jj]
            lim = jt_rate[jj] * dt
            jt_pos[jj] += min(lim, max(-lim, d))
        for i in range(n):
            t = (k - k_origin[i]) * dt  # the boat's own clock (an episode's time)
            _rot(q[i], R)
            _body(R, lin[i], v)  # body velocity of the CG
            _body(R, ang[i], w)
            # gravity R^T (0, 0, -m g)
            mg = mass[i] * g
            F_src[i, GRAVITY, 0] = -mg * R[2, 0]
            F_src[i, GRAVITY, 1] = -mg * R[2, 1]
            F_src[i, GRAVITY, 2] = -mg * R[2, 2]
            vol_hull, sub_vol[i] = buoyancy(
                i, t, R, p_g, has_waves, e0, e1, n_hull, el_center, el_bottom, el_h, el_area,
                el_H, el_K2, el_c0, el_rate, el_slope, el_S, el_rgi, F_src,
            )  # fmt: skip
            hydrodynamics(i, R, v, w, current, M_A, D_l, d_q, d_s, F_src)
            propulsion(
                i, t, R, v, w, p_g, has_waves, current, wind, thrust_scale, t0, t1, th_r, th_dir,
                th_joint, th_alpha, th_radius, th_air, th_v0, th_tmax, th_target, th_thrust,
                th_c0, th_rate, th_slope, jt_pos, F_src,
            )  # fmt: skip
            foils(
                i, R, v, w, rho_water, rho_air, f0, f1, fo_air, fo_r, fo_s, fo_c0, fo_n0,
                fo_area, fo_joint, fo_lo, fo_hi, fo_p, fo_tab, fo_ntab, fo_one_sided, fo_full,
                fo_vel, fo_vrel, jt_pos, F_src, tmp3,
            )  # fmt: skip
            hull_wind(
                i, R, v, w, wind, vol_hull, rho_air, wind_kind, wind_p, wind_tab, n_wind_tab,
                wind_ref, r_air, r_g, hull_height, freeboard0, hull_area, F_src, tmp6,
            )  # fmt: skip
            m = mass[i]
            I0, I1, I2 = inertia[i, 0], inertia[i, 1], inertia[i, 2]
            # C_RB(nu) nu about the CG (Fossen 2021 eq. 3.60): [m w x v; w x (I_g w)]
            c0, c1, c2 = _cross(w[0], w[1], w[2], v[0], v[1], v[2])
            c3, c4, c5 = _cross(w[0], w[1], w[2], I0 * w[0], I1 * w[1], I2 * w[2])
            crb = (m * c0, m * c1, m * c2, c3, c4, c5)
            for r in range(6):
                tau = 0.0
                for src in range(6):
                    tau += F_src[i, src, r]
                rhs[r] = tau - crb[r]
            if owned[i]:
                # pybullet solves M_RB nu_dot + C_RB nu = K tau + (I - K) C_RB nu, i.e.
                # nu_dot = M^-1 (tau - C_RB nu): hand it K (tau - C_RB nu) + C_RB nu
                Ki = K[i]
                for r in range(6):
                    acc = crb[r]
                    for c in range(6):
                        acc += Ki[r, c] * rhs[c]
                    nu_dot[r] = acc
                for j in range(3):
                    applied[i, j] = R[j, 0] * nu_dot[0] + R[j, 1] * nu_dot[1] + R[j, 2] * nu_dot[2]
                    applied[i, 3 + j] = (
                        R[j, 0] * nu_dot[3] + R[j, 1] * nu_dot[4] + R[j, 2] * nu_dot[5]
                    )
                continue
            # (M_RB + M_A) nu_dot = tau - C_RB(nu) nu
            Mi = Minv[i]
            for r in range(6):
                acc = 0.0
                for c in range(6):
                    acc += Mi[r, c] * rhs[c]
                nu_dot[r] = acc
            # d/dt (R v) = R (v_dot + w x v): world accelerations, then semi-implicit Euler
            ax, ay, az = nu_dot[0] + c0, nu_dot[1] + c1, nu_dot[2] + c2
            for j in range(3):
                lin_prev[i, j] = lin[i, j]
                ang_prev[i, j] = ang[i, j]
                lin[i, j] += dt * (R[j, 0] * ax + R[j, 1] * ay + R[j, 2] * az)
                ang[i, j] += dt * (R[j, 0] * nu_dot[3] + R[j, 1] * nu_dot[4] + R[j, 2] * nu_dot[5])
                p_g[i, j] += dt * lin[i, j]
            # q <- exp(dt omega / 2) q (Bullet's btTransformUtil::integrateTransform)
            wx, wy, wz = ang[i, 0], ang[i, 1], ang[i, 2]
            wn = math.sqrt(wx * wx + wy * wy + wz * wz)
            if wn * dt < 1e-3:
                s = 0.5 * dt - dt * dt * dt * wn * wn / 48.0
            else:
                s = math.sin(0.5 * wn * dt) / wn
            dx, dy, dz, dw = wx * s, wy * s, wz * s, math.cos(0.5 * wn * dt)
            x, y, z, qw = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
            nx = dw * x + dx * qw + dy * z - dz * y
            ny = dw * y - dx * z + dy * qw + dz * x
            nz = dw * z + dx * y - dy * x + dz * qw
            nw = dw * qw - dx * x - dy * y - dz * z
            qn = math.sqrt(nx * nx + ny * ny + nz * nz + nw * nw)
            q[i, 0], q[i, 1], q[i, 2], q[i, 3] = nx / qn, ny / qn, nz / qn, nw / qn
        while rec_next < len(rec_k) and rec_k[rec_next] <= k + 1:
            if rec_k[rec_next] == k + 1:
                b = rec_i[rec_next]
                origin_kinematics(b, dt, p_g, q, lin, ang, lin_prev, ang_prev, r_g,
                                  rec_kin[rec_next])  # fmt: skip
                for c in range(4):
                    rec_q[rec_next, c] = q[b, c]
            rec_next += 1
    return n_steps


@njit(cache=True)
def _rot_arm(q, r_g, R, arm):  # pragma: no cover - compiled
    """R (3, 3) of the quaternion ``q`` and the arm from the CG to the body origin, world frame:
    ``arm = -R r_g``."""
    _rot(q, R)
    for j in range(3):
        arm[j] = -(R[j, 0] * r_g[0] + R[j, 1] * r_g[1] + R[j, 2] * r_g[2])


@njit(cache=True, error_model="numpy")
def origin_kinematics(i, dt, p_g, q, lin, ang, lin_prev, ang_prev, r_g, out):
    """The body origin's kinematics of boat ``i`` for its sensors, into ``out`` (5, 3): world
    position and velocity, body angular rate, world acceleration and body angular acceleration
    (the last two from the velocity change over the last step, moved from the CG to the origin:
    a_o = a_cg + alpha x r + omega x (omega x r), r = -R r_g)."""
    R = np.empty((3, 3))
    arm = np.empty(3)
    _rot_arm(q[i], r_g[i], R, arm)
    w0, w1, w2 = ang[i, 0], ang[i, 1], ang[i, 2]
    c0, c1, c2 = _cross(w0, w1, w2, arm[0], arm[1], arm[2])
    al0 = (ang[i, 0] - ang_prev[i, 0]) / dt
    al1 = (ang[i, 1] - ang_prev[i, 1]) / dt
    al2 = (ang[i, 2] - ang_prev[i, 2]) / dt
    t0, t1, t2 = _cross(al0, al1, al2, arm[0], arm[1], arm[2])
    u0, u1, u2 = _cross(w0, w1, w2, c0, c1, c2)
    cw = (c0, c1, c2)
    tw = (t0 + u0, t1 + u1, t2 + u2)
    al = (al0, al1, al2)
    for j in range(3):
        out[0, j] = p_g[i, j] + arm[j]
        out[1, j] = lin[i, j] + cw[j]
        out[2, j] = R[0, j] * w0 + R[1, j] * w1 + R[2, j] * w2
        out[3, j] = (lin[i, j] - lin_prev[i, j]) / dt + tw[j]
        out[4, j] = R[0, j] * al[0] + R[1, j] * al[1] + R[2, j] * al[2]


@njit(cache=True)
def state_screen(p_g, q, lin, ang, r_g, max_speed, max_rate, max_heave):  # pragma: no cover
    """True when every boat's CG state is finite and, with the lever arm |r_g| |omega| as
    margin, within the speed, angular-rate and heave limits (``World.check_divergence`` then
    has nothing to report)."""
    for i in range(p_g.shape[0]):
        arm = math.sqrt(r_g[i, 0] ** 2 + r_g[i, 1] ** 2 + r_g[i, 2] ** 2)
        w = math.sqrt(ang[i, 0] ** 2 + ang[i, 1] ** 2 + ang[i, 2] ** 2)
        v = math.sqrt(lin[i, 0] ** 2 + lin[i, 1] ** 2 + lin[i, 2] ** 2)
        finite = True
        for c in range(3):
            finite = finite and math.isfinite(p_g[i, c])
        for c in range(4):
            finite = finite and math.isfinite(q[i, c])
        if not (finite and v + w * arm < max_speed and w < max_rate):
            return False
        if not abs(p_g[i, 2]) + arm < max_heave:
            return False
    return True


# -- field points and held samples (World.field_request, World.set_fields) ---------------------
@njit(cache=True)
def field_points(q, p_g, lin, ahead, boat, local, flat):  # pragma: no cover - compiled
    """World points (K, 3) of the body points ``local`` (K, 3, from the CG) of boats ``boat``
    (K,): ``R local + p_g + ahead lin``; ``flat``: z = 0 (the waves' points)."""
    out = np.empty((boat.size, 3))
    R = np.empty((3, 3))
    last = -1
    for k in range(boat.size):
        i = boat[k]
        if i != last:
            _rot(q[i], R)
            last = i
        for a in range(3):
            x = R[a, 0] * local[k, 0] + R[a, 1] * local[k, 1] + R[a, 2] * local[k, 2]
            out[k, a] = x + (p_g[i, a] + ahead * lin[i, a] if ahead != 0.0 else p_g[i, a])
        if flat:
            out[k, 2] = 0.0
    return out


@njit(cache=True)
def hold_waves(
    k_s, dt, k_origin, boat, eta, rate, slope, xy, el, sel_e, th, sel_t, rho_g,
    el_c0, el_rate, el_slope, el_S, el_rgi, th_c0, th_rate, th_slope,
):  # pragma: no cover - compiled  # fmt: skip
    """Hold a wave sample (elevation ``eta``, its rate and slope at the points ``xy``, taken
    at step ``k_s``) for the elements ``sel_e`` and thrusters ``sel_t`` (point of each: ``el``,
    ``th``): eta(t, xy) = c0 + eta_t t + slope . xy through the sample, t on each boat's own
    clock (``k_origin``); ``el_S`` = (-s_x, -s_y, 1), ``el_rgi`` = rho g / |el_S|."""
    for j in sel_e:
        p = el[j]
        t_own = (k_s - k_origin[boat[p]]) * dt
        c0 = eta[p] - rate[p] * t_own - (slope[p, 0] * xy[p, 0] + slope[p, 1] * xy[p, 1])
        el_c0[j] = c0
        el_rate[j] = rate[p]
        el_slope[j, 0] = slope[p, 0]
        el_slope[j, 1] = slope[p, 1]
        el_S[j, 0] = -slope[p, 0]
        el_S[j, 1] = -slope[p, 1]
        el_S[j, 2] = 1.0
        el_rgi[j] = rho_g / math.sqrt(1.0 + slope[p, 0] ** 2 + slope[p, 1] ** 2)
    for j in sel_t:
        p = th[j]
        t_own = (k_s - k_origin[boat[p]]) * dt
        th_c0[j] = eta[p] - rate[p] * t_own - (slope[p, 0] * xy[p, 0] + slope[p, 1] * xy[p, 1])
        th_rate[j] = rate[p]
        th_slope[j, 0] = slope[p, 0]
        th_slope[j, 1] = slope[p, 1]


@njit(cache=True)
def body_state(i, p_g, q, lin, ang, r_g):  # pragma: no cover - compiled
    """Boat ``i``'s body-origin state (``World.boat_state``) as one array (15,): position
    (world, 0:3), roll, pitch, yaw (3:6, zyx, Fossen eq. 2.69), nu = (u, v, w, p, q, r) (body,
    6:12) and velocity (world, 12:15); the origin is at -R r_g from the CG."""
    R = np.empty((3, 3))
    arm = np.empty(3)
    _rot_arm(q[i], r_g[i], R, arm)
    out = np.empty(15)
    c0, c1, c2 = _cross(ang[i, 0], ang[i, 1], ang[i, 2], arm[0], arm[1], arm[2])
    v = (lin[i, 0] + c0, lin[i, 1] + c1, lin[i, 2] + c2)
    for j in range(3):
        out[j] = p_g[i, j] + arm[j]
        out[6 + j] = v[0] * R[0, j] + v[1] * R[1, j] + v[2] * R[2, j]  # R^T v
        out[9 + j] = ang[i, 0] * R[0, j] + ang[i, 1] * R[1, j] + ang[i, 2] * R[2, j]
        out[12 + j] = v[j]
    out[3] = math.atan2(R[2, 1], R[2, 2])
    out[4] = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    out[5] = math.atan2(R[1, 0], R[0, 0])
    return out
