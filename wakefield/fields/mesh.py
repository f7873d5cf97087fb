"""Point location in triangles and tetrahedra, and the fused sampling kernels built on it.

``SimplexLocator`` puts a uniform grid of buckets over a set of simplices (triangles in 2-D,
tetrahedra in 3-D); each bucket lists, in ascending simplex order, the simplices whose bounding
box overlaps it.  A query point looks only at its bucket's list and takes the first simplex whose
barycentric coordinates are all >= ``-EPS``: O(1) per point, in a compiled (numba) loop.  The
order makes priorities simple: of two overlapping simplices the one with the lower index wins
(the HEC-RAS field lists its Delaunay triangles before the cell fans that cover the perimeter).
Barycentric coordinates use the inverse edge matrix of each simplex (the layout of
``scipy.spatial.Delaunay.transform``), computed once.

``layered_sample`` evaluates a current field given on mesh nodes: per point, the simplex and its
weights, then at each of the three corner nodes a vertical interpolation in the node's column of
levels, blended linearly in time between two outputs and in space with the weights (one pass, no
temporaries).  A 2-D (depth-averaged) field is the case of one level.  The wet/dry rule of
``docs/water.md`` is applied there: the served depth is the same space-time interpolation of the
node depths, the point is wet (``inside``) only where it exceeds the dry depth, and dry node
outputs carry zero velocity (set by the caller), so velocity and depth always agree.
"""

from __future__ import annotations

import math

import numba
import numpy as np

EPS = 1e-10  # barycentric tolerance: points on a shared edge or face are found
FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}  # no "no NaN / no inf" assumptions


def simplex_transforms(
    corners: np.ndarray, rel_tol: float = 1e-12
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per simplex (corners (S, d+1, d)): ``T`` (S, d, d), the inverse of the edge matrix
    ``[v_j - v_d]``, ``r`` (S, d) = ``v_d``, and ``ok`` (S,): False where the simplex is flat
    (|det| <= rel_tol (longest edge)^d) or not finite; those get T = 0 (never found)."""
    V = np.asarray(corners, dtype=np.float64)
    d = V.shape[2]
    A = np.swapaxes(V[:, :d, :] - V[:, d:, :], 1, 2)
    det = np.linalg.det(A) if V.shape[0] else np.zeros(0)
    edge = np.linalg.norm(A, axis=1).max(axis=1) if V.shape[0] else np.zeros(0)
    ok = np.isfinite(det) & (np.abs(det) > rel_tol * edge**d)
    T = np.zeros((V.shape[0], d, d))
    if ok.any():
        T[ok] = np.linalg.inv(A[ok])
    return T, np.ascontiguousarray(V[:, d, :]), ok


def fill_buckets(
    bmin: np.ndarray, bmax: np.ndarray, lo: np.ndarray, inv_h: np.ndarray, nb: np.ndarray, ok
) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists (start (B+1,), items) of the boxes ``[bmin, bmax]`` (S, d) overlapping each
    bucket of the grid (``lo``, ``inv_h`` buckets per unit, ``nb`` per axis; bucket index
    ``i + nb0 (j + nb1 k)``), in box order within a bucket; boxes with ``ok`` False are left
    out."""
    d = bmin.shape[1]
    idx = np.nonzero(np.asarray(ok, dtype=bool))[0]
    ilo = np.clip(np.floor((bmin[idx] - lo) * inv_h).astype(np.int64), 0, nb - 1)
    ihi = np.clip(np.floor((bmax[idx] - lo) * inv_h).astype(np.int64), 0, nb - 1)
    span = ihi - ilo + 1  # (S, d) buckets per axis
    count = np.prod(span, axis=1)
    owner = np.repeat(np.arange(idx.size), count)
    rank = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    bucket = np.zeros(rank.size, dtype=np.int64)
    stride = 1
    for k in range(d):  # unravel the rank over the box's span, axis 0 fastest
        sk = span[owner, k]
        bucket += (ilo[owner, k] + rank % sk) * stride
        rank //= sk
        stride *= int(nb[k])
    order = np.argsort(bucket, kind="stable")  # box order kept within a bucket
    items = idx[owner[order]].astype(np.int64)
    start = np.zeros(int(np.prod(nb)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(bucket, minlength=int(np.prod(nb))), out=start[1:])
    return start, items


def pack_transforms(T: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Per simplex (S, d*d + d): the rows of ``T`` (S, d, d), then ``r`` (S, d)."""
    return np.ascontiguousarray(np.concatenate([T.reshape(T.shape[0], -1), r], axis=1))


def node_records(
    vel: np.ndarray, depth: np.ndarray | None = None, scalar: np.ndarray | None = None
) -> np.ndarray:
    """The node-major record ``layered_sample`` reads, (n, nt, 2 + 2 nl): per node output the
    depth (0 if none), the extra scalar (0 if none), then (u, v) of each level; from ``vel``
    (n, nt, nl, 2), ``depth`` and ``scalar`` (n, nt).  The two outputs that bracket a time
    are then next to each other in memory (one cache line for a one-level field)."""
    n, nt, nl, _ = vel.shape
    rec = np.zeros((n, nt, 2 + 2 * nl))
    if depth is not None:
        rec[:, :, 0] = depth
    if scalar is not None:
        rec[:, :, 1] = scalar
    rec[:, :, 2:] = vel.reshape(n, nt, 2 * nl)
    return rec


class SimplexLocator:
    """Buckets over triangles (d = 2) or tetrahedra (d = 3); see the module docstring.

    ``corners`` (S, d+1, d) are the simplices' corner coordinates; ``location_corners`` may give
    other coordinates to decide which simplex a point is in (the wind field locates in a slightly
    joggled tetrahedralisation and weighs with the true points); ``pad`` widens every bounding box
    so that points within ``pad`` of a simplex are listed in its buckets.  ``groups`` (S,),
    non-decreasing, are priority classes: the simplices are stored sorted by group and, inside a
    group, in bucket order of their centroids (neighbours sit together in memory, which makes
    the scan of a bucket several times faster); ``perm`` maps the stored order to the caller's,
    so per-simplex data must be taken as ``data[locator.perm]``.  Simplices of one group must
    not overlap (a triangulation, a partition into cells): then the stored order changes nothing.
    """

    def __init__(
        self,
        corners: np.ndarray,
        *,
        location_corners: np.ndarray | None = None,
        pad: float = 0.0,
        groups: np.ndarray | None = None,
    ) -> None:
        C = np.ascontiguousarray(corners, dtype=np.float64)
        L = C if location_corners is None else np.ascontiguousarray(location_corners, float)
        if C.ndim == 3 and C.shape[0]:
            cen = L.mean(axis=1)
            lo0 = cen.min(axis=0)
            span0 = np.maximum(cen.max(axis=0) - lo0, 1e-300)
            cell = np.minimum((cen - lo0) / span0 * 1024, 1023).astype(np.int64)
            key = (
                cell[:, 1] * 1024 + cell[:, 0]
                if C.shape[2] == 2
                else ((cell[:, 2] * 1024 + cell[:, 1]) * 1024 + cell[:, 0])
            )
            g = np.zeros(C.shape[0], np.int64) if groups is None else np.asarray(groups, np.int64)
            self.perm = np.lexsort((key, g))
            C = np.ascontiguousarray(C[self.perm])
            L = np.ascontiguousarray(L[self.perm]) if location_corners is not None else C
        else:
            self.perm = np.arange(C.shape[0] if C.ndim == 3 else 0)
        self.d = d = C.shape[2]
        if d not in (2, 3) or C.shape[1] != d + 1 or L.shape != C.shape:
            raise ValueError(f"corners must be (S, 3, 2) or (S, 4, 3), got {C.shape}")
        self.n = C.shape[0]
        self.T, self.r, self.ok = simplex_transforms(L)
        self.Tw, self.rw, okw = simplex_transforms(C)
        if location_corners is not None:  # weights from the true corners where not flat
            self.Tw[~okw] = self.T[~okw]
            self.rw[~okw] = self.r[~okw]
        else:
            self.Tw, self.rw = self.T, self.r
        both = np.concatenate([C, L], axis=1) if location_corners is not None else C
        bmin = both.min(axis=1) - pad
        bmax = both.max(axis=1) + pad
        good = self.ok
        if good.any():
            lo = bmin[good].min(axis=0)
            hi = bmax[good].max(axis=0)
        else:
            lo, hi = np.zeros(d), np.ones(d)
        span = np.maximum(hi - lo, 1e-12 * max(1.0, float(np.abs(lo).max())))
        # bucket edge: the median simplex extent (a bucket then lists a few simplices), made
        # coarser if the buckets would outnumber the simplices more than 4 to 1
        ext = np.median(bmax[good] - bmin[good], axis=0) if good.any() else span
        h = max(0.5 * float(np.max(ext)), float(np.max(span)) * 1e-6)
        cap = 4 * int(good.sum()) + 64
        nb = np.ceil(span / h).astype(np.int64)
        while int(np.prod(nb)) > cap:
            h *= 1.25
            nb = np.ceil(span / h).astype(np.int64)
        nb = np.maximum(nb, 1)
        self.lo = lo
        self.nb = nb
        self.inv_h = nb / span
        self.start, self.items = fill_buckets(bmin, bmax, lo, self.inv_h, nb, good)
        # one record per simplex for the kernels, ``T`` row by row then ``r`` (one or two
        # cache lines per simplex visited instead of one per array)
        self.TR = pack_transforms(self.T, self.r)
        self.TRw = self.TR if location_corners is None else pack_transforms(self.Tw, self.rw)

    def arrays(self) -> tuple:
        """The locator as plain arrays, in the order the kernels take them: ``lo, inv_h, nb,
        start, items, TR`` (location records), ``TRw`` (weight records)."""
        return (self.lo, self.inv_h, self.nb, self.start, self.items, self.TR, self.TRw)

    def locate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Simplex of each point (the caller's index; -1: none) and its barycentric weights
        (N, d+1), from the true corners."""
        q = np.ascontiguousarray(q, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != self.d:
            raise ValueError(f"points must be (N, {self.d}), got {q.shape}")
        simplex = np.empty(q.shape[0], dtype=np.int64)
        bary = np.zeros((q.shape[0], self.d + 1))
        _locate(q, *self.arrays(), simplex, bary)
        found = simplex >= 0
        simplex[found] = self.perm[simplex[found]]
        return simplex, bary


@numba.njit(cache=True)
def find2(x, y, lo, inv_h, nb, start, items, TR):  # pragma: no cover - compiled
    """The first triangle containing (x, y), or -1 (``TR``: ``pack_transforms``)."""
    fi = (x - lo[0]) * inv_h[0]
    fj = (y - lo[1]) * inv_h[1]
    if not (fi >= 0.0 and fj >= 0.0 and fi <= nb[0] and fj <= nb[1]):
        return -1
    i = min(int(fi), nb[0] - 1)
    j = min(int(fj), nb[1] - 1)
    b = j * nb[0] + i
    for m in range(start[b], start[b + 1]):
        s = items[m]
        dx = x - TR[s, 4]
        dy = y - TR[s, 5]
        b0 = TR[s, 0] * dx + TR[s, 1] * dy
        if b0 < -EPS:
            continue
        b1 = TR[s, 2] * dx + TR[s, 3] * dy
        if b1 < -EPS or 1.0 - b0 - b1 < -EPS:
            continue
        return s
    return -1


@numba.njit(cache=True)
def find3(x, y, z, lo, inv_h, nb, start, items, TR):  # pragma: no cover - compiled
    """The first tetrahedron containing (x, y, z), or -1."""
    fi = (x - lo[0]) * inv_h[0]
    fj = (y - lo[1]) * inv_h[1]
    fk = (z - lo[2]) * inv_h[2]
    if not (fi >= 0 and fj >= 0 and fk >= 0 and fi <= nb[0] and fj <= nb[1] and fk <= nb[2]):
        return -1
    i = min(int(fi), nb[0] - 1)
    j = min(int(fj), nb[1] - 1)
    k = min(int(fk), nb[2] - 1)
    b = (k * nb[1] + j) * nb[0] + i
    for m in range(start[b], start[b + 1]):
        s = items[m]
        dx = x - TR[s, 9]
        dy = y - TR[s, 10]
        dz = z - TR[s, 11]
        b0 = TR[s, 0] * dx + TR[s, 1] * dy + TR[s, 2] * dz
        if b0 < -EPS:
            continue
        b1 = TR[s, 3] * dx + TR[s, 4] * dy + TR[s, 5] * dz
        if b1 < -EPS:
            continue
        b2 = TR[s, 6] * dx + TR[s, 7] * dy + TR[s, 8] * dz
        if b2 < -EPS or 1.0 - b0 - b1 - b2 < -EPS:
            continue
        return s
    return -1


@numba.njit(cache=True)
def _locate(q, lo, inv_h, nb, start, items, TR, TRw, simplex, bary):  # pragma: no cover
    d = q.shape[1]
    for n in range(q.shape[0]):
        if d == 2:
            s = find2(q[n, 0], q[n, 1], lo, inv_h, nb, start, items, TR)
        else:
            s = find3(q[n, 0], q[n, 1], q[n, 2], lo, inv_h, nb, start, items, TR)
        simplex[n] = s
        if s < 0:
            continue
        acc = 0.0
        for a in range(d):
            v = 0.0
            for c in range(d):
                v += TRw[s, a * d + c] * (q[n, c] - TRw[s, d * d + c])
            bary[n, a] = v
            acc += v
        bary[n, d] = 1.0 - acc


SORT_MIN = 2048  # batches from this size are sampled in bucket order


@numba.njit(cache=True)
def bucket_order(q, lo, inv_h, nb):  # pragma: no cover - compiled
    """The points (N, >= d) in bucket order (a counting sort, O(N)): consecutive points then read
    the same simplices and nodes, which keeps them in cache.  Batches smaller than ``SORT_MIN``
    keep their own order."""
    n = q.shape[0]
    d = nb.size  # the grid's dimensions (q may carry more columns, e.g. z)
    order = np.arange(n)
    if n < SORT_MIN:
        return order
    nbt = 1
    for c in range(d):
        nbt *= nb[c]
    key = np.empty(n, dtype=np.int64)
    counts = np.zeros(nbt + 2, dtype=np.int64)
    for p in range(n):
        k = 0
        stride = 1
        for c in range(d):
            f = (q[p, c] - lo[c]) * inv_h[c]
            if not (f >= 0.0 and f <= nb[c]):
                k = nbt
                break
            k += min(int(f), nb[c] - 1) * stride
            stride *= nb[c]
        key[p] = k
        counts[k + 1] += 1
    for k in range(nbt + 1):
        counts[k + 1] += counts[k]
    for p in range(n):
        k = key[p]
        order[counts[k]] = p
        counts[k] += 1
    return order


@numba.njit(cache=True)
def take_rows(a, order):  # pragma: no cover - compiled
    """``a[order]`` (N, k), C-contiguous."""
    out = np.empty((order.size, a.shape[1]), dtype=a.dtype)
    for i in range(order.size):
        p = order[i]
        for c in range(a.shape[1]):
            out[i, c] = a[p, c]
    return out


@numba.njit(cache=True)
def put_rows(src, order, dst):  # pragma: no cover - compiled
    """``dst[order] = src`` for (N, k) arrays."""
    for i in range(order.size):
        p = order[i]
        for c in range(src.shape[1]):
            dst[p, c] = src[i, c]


@numba.njit(cache=True)
def put_items(src, order, dst):  # pragma: no cover - compiled
    """``dst[order] = src`` for (N,) arrays."""
    for i in range(order.size):
        dst[order[i]] = src[i]


@numba.njit(cache=True)
def _column(rec, zlev, lev_lo, kz, k, node, z):  # pragma: no cover - compiled
    """Velocity (u, v) of ``node`` at output ``k`` and height ``z``: linear between the levels of
    its column (ascending z, valid from ``lev_lo[node]``), held beyond the top and bottom;
    ``rec`` from ``node_records`` (level m at columns 2 + 2m, 3 + 2m)."""
    nl = zlev.shape[2]
    lo = lev_lo[node]
    top = nl - 1
    if nl - lo <= 1 or z >= zlev[node, kz, top]:
        return rec[node, k, 2 + 2 * top], rec[node, k, 3 + 2 * top]
    if z <= zlev[node, kz, lo]:
        return rec[node, k, 2 + 2 * lo], rec[node, k, 3 + 2 * lo]
    m = lo
    while m < nl - 2 and zlev[node, kz, m + 1] < z:
        m += 1
    za = zlev[node, kz, m]
    zb = zlev[node, kz, m + 1]
    f = (z - za) / (zb - za) if zb > za else 0.0
    u = (1.0 - f) * rec[node, k, 2 + 2 * m] + f * rec[node, k, 4 + 2 * m]
    v = (1.0 - f) * rec[node, k, 3 + 2 * m] + f * rec[node, k, 5 + 2 * m]
    return u, v


@numba.njit(cache=True, fastmath=FAST)
def _layered_points(
    q,
    lo,
    inv_h,
    nb,
    start,
    items,
    TR,
    TRw,
    tri_nodes,
    k0,
    k1,
    w,
    rec,
    zlev,
    lev_lo,
    has_depth,
    dry_depth,
    has_scalar,
    out_vel,
    out_depth,
    out_inside,
    out_found,
    out_scalar,
):  # pragma: no cover - compiled
    """``layered_sample`` on the points in the order given."""
    w0 = 1.0 - w
    zt = zlev.shape[1] > 1
    one_level = zlev.shape[2] == 1
    for n in range(q.shape[0]):
        x, y, z = q[n, 0], q[n, 1], q[n, 2]
        s = find2(x, y, lo, inv_h, nb, start, items, TR)
        out_vel[n, 0] = 0.0
        out_vel[n, 1] = 0.0
        out_vel[n, 2] = 0.0
        if s < 0:
            out_depth[n] = math.inf
            out_inside[n] = False
            out_found[n] = False
            continue
        dx = x - TRw[s, 4]
        dy = y - TRw[s, 5]
        b0 = TRw[s, 0] * dx + TRw[s, 1] * dy
        b1 = TRw[s, 2] * dx + TRw[s, 3] * dy
        b2 = 1.0 - b0 - b1
        c0 = tri_nodes[s, 0]
        c1 = tri_nodes[s, 1]
        c2 = tri_nodes[s, 2]
        out_found[n] = True
        if has_scalar:
            out_scalar[n] = w0 * (
                b0 * rec[c0, k0, 1] + b1 * rec[c1, k0, 1] + b2 * rec[c2, k0, 1]
            ) + w * (b0 * rec[c0, k1, 1] + b1 * rec[c1, k1, 1] + b2 * rec[c2, k1, 1])
        if has_depth:
            d = w0 * (b0 * rec[c0, k0, 0] + b1 * rec[c1, k0, 0] + b2 * rec[c2, k0, 0]) + w * (
                b0 * rec[c0, k1, 0] + b1 * rec[c1, k1, 0] + b2 * rec[c2, k1, 0]
            )
            d = max(d, 0.0)
            out_depth[n] = d
            if not d > dry_depth:
                out_inside[n] = False
                continue
        else:
            out_depth[n] = math.inf
        out_inside[n] = True
        u = 0.0
        v = 0.0
        for corner in range(3):
            node = tri_nodes[s, corner]
            bw = b0 if corner == 0 else (b1 if corner == 1 else b2)
            for kk in range(2):
                k = k0 if kk == 0 else k1
                wk = bw * (w0 if kk == 0 else w)
                if wk == 0.0:
                    continue
                if one_level:  # depth-averaged: no vertical interpolation
                    u += wk * rec[node, k, 2]
                    v += wk * rec[node, k, 3]
                else:
                    uc, vc = _column(rec, zlev, lev_lo, k if zt else 0, k, node, z)
                    u += wk * uc
                    v += wk * vc
        out_vel[n, 0] = u
        out_vel[n, 1] = v


@numba.njit(cache=True)
def layered_sample(
    q,
    lo,
    inv_h,
    nb,
    start,
    items,
    TR,
    TRw,
    tri_nodes,
    k0,
    k1,
    w,
    rec,
    zlev,
    lev_lo,
    has_depth,
    dry_depth,
    has_scalar,
    out_vel,
    out_depth,
    out_inside,
    out_found,
    out_scalar,
):  # pragma: no cover - compiled
    """Sample a node field at points ``q`` (N, 3): see the module docstring.

    ``lo .. TRw``: ``SimplexLocator.arrays()``; ``tri_nodes`` (S, 3) the node of each corner;
    outputs ``k0``, ``k1`` blended with weight ``w`` on ``k1``; ``rec`` (n, nt, 2 + 2 nl) from
    ``node_records`` (dry node outputs with zero velocity); ``zlev`` (n, nt or 1, nl) level
    heights, ascending; ``lev_lo`` (n,) the lowest valid level.  Without ``has_depth`` every found
    point is wet and its depth is ``inf``; ``has_scalar`` interpolates the record's scalar (the
    HEC-RAS water surface) alike.  Outputs: velocity (N, 3), depth (N,) (``inf`` where not
    found), inside (N,), found (N,), scalar (N,; may be empty without ``has_scalar``).

    Batches from ``SORT_MIN`` points are copied into bucket order, sampled there and the
    results copied back: the sampling loop then reads and writes memory in sequence and the
    scattered accesses are left to short copying loops (2-3x faster for scattered batches than
    visiting the points in bucket order in place).
    """
    n = q.shape[0]
    if n < SORT_MIN:
        _layered_points(
            q, lo, inv_h, nb, start, items, TR, TRw, tri_nodes, k0, k1, w, rec, zlev, lev_lo,
            has_depth, dry_depth, has_scalar, out_vel, out_depth, out_inside, out_found,
            out_scalar,
        )  # fmt: skip
        return
    order = bucket_order(q, lo, inv_h, nb)
    qs = take_rows(q, order)
    v = np.empty((n, 3))
    dep = np.empty(n)
    ins = np.empty(n, dtype=np.bool_)
    fnd = np.empty(n, dtype=np.bool_)
    sca = np.empty(n if has_scalar else 0)
    _layered_points(
        qs, lo, inv_h, nb, start, items, TR, TRw, tri_nodes, k0, k1, w, rec, zlev, lev_lo,
        has_depth, dry_depth, has_scalar, v, dep, ins, fnd, sca,
    )  # fmt: skip
    put_rows(v, order, out_vel)
    put_items(dep, order, out_depth)
    put_items(ins, order, out_inside)
    put_items(fnd, order, out_found)
    if has_scalar:
        put_items(sca, order, out_scalar)
