"""Compiled (numba) sampling of CFD snapshots: trilinear on a rectilinear grid, linear on a
tetrahedralisation (or a triangulated horizontal slice), linear in time between two snapshots,
all in one pass per point.  Values are stored point-major, ``(point, snapshot, 3)``, so that the
two snapshots of a corner sit in one cache line.
"""

from __future__ import annotations

import numba
import numpy as np

from wakefield.fields.mesh import EPS, SORT_MIN, bucket_order, put_items, put_rows, take_rows


@numba.njit(cache=True)
def _cell(axis, x):  # pragma: no cover - compiled
    """Index i with axis[i] <= x <= axis[i+1] (x inside [axis[0], axis[-1]]) and the fraction."""
    n = axis.size
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if axis[mid] <= x:
            lo = mid
        else:
            hi = mid
    f = (x - axis[lo]) / (axis[lo + 1] - axis[lo])
    return lo, min(max(f, 0.0), 1.0)


@numba.njit(cache=True)
def to_cfd(p, origin, G, d):  # pragma: no cover - compiled
    """World points (N, 3) in the CFD frame: ``G (p - origin)``, the first ``d`` columns."""
    out = np.empty((p.shape[0], d))
    for n in range(p.shape[0]):
        x = p[n, 0] - origin[0]
        y = p[n, 1] - origin[1]
        z = p[n, 2] - origin[2]
        for c in range(d):
            out[n, c] = G[c, 0] * x + G[c, 1] * y + G[c, 2] * z
    return out


@numba.njit(cache=True)
def to_world(v, V):  # pragma: no cover - compiled
    """CFD-frame velocities (N, 3) in the world frame, in place: ``V v``."""
    for n in range(v.shape[0]):
        a, b, c = v[n, 0], v[n, 1], v[n, 2]
        v[n, 0] = V[0, 0] * a + V[0, 1] * b + V[0, 2] * c
        v[n, 1] = V[1, 0] * a + V[1, 1] * b + V[1, 2] * c
        v[n, 2] = V[2, 0] * a + V[2, 1] * b + V[2, 2] * c


@numba.njit(cache=True)
def grid_sample(pc, ax, ay, az, vals, i0, i1, w, tol, out, inside):  # pragma: no cover
    """Trilinear interpolation at CFD-frame points ``pc`` (N, 3) on the grid ``ax, ay, az``;
    ``vals`` (nx, ny, nz, T, 3).  Points more than ``tol`` outside the box are not inside."""
    w0 = 1.0 - w
    for n in range(pc.shape[0]):
        x, y, z = pc[n, 0], pc[n, 1], pc[n, 2]
        ok = (
            x >= ax[0] - tol
            and x <= ax[-1] + tol
            and y >= ay[0] - tol
            and y <= ay[-1] + tol
            and z >= az[0] - tol
            and z <= az[-1] + tol
        )
        inside[n] = ok
        if not ok:
            out[n, 0] = 0.0
            out[n, 1] = 0.0
            out[n, 2] = 0.0
            continue
        x = min(max(x, ax[0]), ax[-1])
        y = min(max(y, ay[0]), ay[-1])
        z = min(max(z, az[0]), az[-1])
        i, fx = _cell(ax, x)
        j, fy = _cell(ay, y)
        k, fz = _cell(az, z)
        for c in range(3):
            acc = 0.0
            for di in range(2):
                wx = fx if di else 1.0 - fx
                for dj in range(2):
                    wy = fy if dj else 1.0 - fy
                    for dk in range(2):
                        wz = fz if dk else 1.0 - fz
                        v = vals[i + di, j + dj, k + dk, i0, c]
                        if w != 0.0:
                            v = w0 * v + w * vals[i + di, j + dj, k + dk, i1, c]
                        acc += wx * wy * wz * v
            out[n, c] = acc


@numba.njit(cache=True)
def _walk(q, n, s, TR, neighbors, max_steps):  # pragma: no cover - compiled
    """Visibility walk from simplex ``s`` towards point ``q[n]`` in a Delaunay triangulation:
    step into the neighbour across the face with the most negative barycentric coordinate until
    none is negative (found), a hull face is crossed (outside: -1) or ``max_steps`` (-2)."""
    d = q.shape[1]
    for _ in range(max_steps):
        bmin = 0.0
        imin = -1
        bsum = 0.0
        for a in range(d):
            v = 0.0
            for c in range(d):
                v += TR[s, a * d + c] * (q[n, c] - TR[s, d * d + c])
            bsum += v
            if v < bmin:
                bmin = v
                imin = a
        if 1.0 - bsum < bmin:
            bmin = 1.0 - bsum
            imin = d
        if bmin >= -EPS:
            return s
        s = neighbors[s, imin]
        if s < 0:
            return -1
    return -2


@numba.njit(cache=True)
def _scattered_points(
    q,
    lo,
    inv_h,
    nb,
    seed,
    pstart,
    pitems,
    TR,
    TRw,
    neighbors,
    simplices,
    pts,
    vals,
    snap2,
    i0,
    i1,
    w,
    out,
    inside,
):  # pragma: no cover - compiled
    """``scattered_sample`` on the points in the order given."""
    d = q.shape[1]
    w0 = 1.0 - w
    S = TR.shape[0]
    for n in range(q.shape[0]):
        hit = -1
        b = 0
        stride = 1
        ok = True
        for c in range(d):
            f = (q[n, c] - lo[c]) * inv_h[c]
            if not (f >= 0.0 and f <= nb[c]):
                ok = False
                break
            b += min(int(f), nb[c] - 1) * stride
            stride *= nb[c]
        if ok:
            for m in range(pstart[b], pstart[b + 1]):
                p = pitems[m]
                dist = 0.0
                for c in range(d):
                    dist += (q[n, c] - pts[p, c]) ** 2
                if dist <= snap2:
                    hit = p
                    break
        if hit >= 0:
            inside[n] = True
            for c in range(3):
                v = vals[hit, i0, c]
                if w != 0.0:
                    v = w0 * v + w * vals[hit, i1, c]
                out[n, c] = v
            continue
        s = -1
        if ok and seed[b] >= 0:
            s = _walk(q, n, seed[b], TR, neighbors, 64)
            if s == -2:  # a long walk (should not happen): scan every simplex
                s = -1
                for ss in range(S):
                    if _walk(q, n, ss, TR, neighbors, 1) == ss:
                        s = ss
                        break
        if s < 0:
            inside[n] = False
            out[n, 0] = 0.0
            out[n, 1] = 0.0
            out[n, 2] = 0.0
            continue
        inside[n] = True
        bsum = 0.0
        for c in range(3):
            out[n, c] = 0.0
        for a in range(d + 1):
            if a < d:
                bw = 0.0
                for c in range(d):
                    bw += TRw[s, a * d + c] * (q[n, c] - TRw[s, d * d + c])
                bsum += bw
            else:
                bw = 1.0 - bsum
            p = simplices[s, a]
            for c in range(3):
                v = vals[p, i0, c]
                if w != 0.0:
                    v = w0 * v + w * vals[p, i1, c]
                out[n, c] += bw * v


@numba.njit(cache=True)
def scattered_sample(
    q,
    lo,
    inv_h,
    nb,
    seed,
    pstart,
    pitems,
    TR,
    TRw,
    neighbors,
    simplices,
    pts,
    vals,
    snap2,
    i0,
    i1,
    w,
    out,
    inside,
):  # pragma: no cover - compiled
    """Linear interpolation in the simplex containing each point of ``q`` (N, d), d = 2 or 3.

    Location: the bucket of the point gives a starting simplex (``seed``, the simplex at the
    bucket's centre), then a visibility walk in the (joggled) Delaunay triangulation
    (``TR``, ``neighbors``); weights from the true points (``TRw``; both records from
    ``wakefield.fields.mesh.pack_transforms``).  ``pts`` (M, d) are
    the data points, listed per bucket in ``pstart, pitems`` (in every bucket their snap ball
    touches): a query within ``sqrt(snap2)`` of one takes its value exactly, so the data points
    return the file's values (also on the hull).  ``vals`` (M, T, 3).

    Batches from ``SORT_MIN`` points are sampled on a copy in bucket order and the results
    copied back (``wakefield.fields.mesh.layered_sample``).
    """
    n = q.shape[0]
    if n < SORT_MIN:
        _scattered_points(
            q, lo, inv_h, nb, seed, pstart, pitems, TR, TRw, neighbors, simplices, pts,
            vals, snap2, i0, i1, w, out, inside,
        )  # fmt: skip
        return
    order = bucket_order(q, lo, inv_h, nb)
    qs = take_rows(q, order)
    o = np.empty((n, 3))
    ins = np.empty(n, dtype=np.bool_)
    _scattered_points(
        qs, lo, inv_h, nb, seed, pstart, pitems, TR, TRw, neighbors, simplices, pts,
        vals, snap2, i0, i1, w, o, ins,
    )  # fmt: skip
    put_rows(o, order, out)
    put_items(ins, order, inside)


def point_major(values: np.ndarray) -> np.ndarray:
    """(T, M, 3) snapshots as (M, T, 3), C-contiguous."""
    return np.ascontiguousarray(np.transpose(values, (1, 0, 2)))
