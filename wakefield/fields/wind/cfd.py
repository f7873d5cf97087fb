"""A wind field from CFD snapshots: placed, scaled and rotated into the world, interpolated in
space and time, with a far-field fallback outside the CFD domain.

Placement: a point p_c of the CFD frame sits at ``origin + R(theta) * length_unit * p_c`` in the
world, R a counter-clockwise rotation about z by theta = ``rotation_deg`` (plus the direction
change below when ``rotate_with_domain``).

Re-use of one run for another wind: the CFD was run with inflow ``reference_speed`` from compass
bearing ``reference_direction_from_deg`` (given in the world frame, after placement).  The
scenario wind (``speed``, ``direction_from_deg``) is obtained by

* scaling every velocity by ``speed / reference_speed`` -- exact for the normalised flow only if
  it is independent of the Reynolds number, a good approximation for bluff bodies with sharp
  edges (bridge decks, pillars, buildings), poor for rounded bodies and for thermal effects;
* rotating the velocity vectors about the vertical by the change of direction, together with the
  CFD domain (``rotate_with_domain: true``, the default): this moves the obstacles the CFD saw,
  so it is only right for the CFD's own direction unless the geometry is symmetric under that
  rotation.  With ``rotate_with_domain: false`` only the vectors turn (the wakes stay where the
  CFD put them), a cruder approximation for small direction changes.

Interpolation: trilinear when the points form a rectilinear grid, else piecewise linear on a
Delaunay tetrahedralisation (``scipy.spatial.Delaunay``, built once); a single horizontal slice is
triangulated in (x, y) and used at every height.  (A 1e-7 joggle of the points keeps grid-like
point sets from making the tetrahedralisation degenerate; the weights use the true positions, and
the data points themselves return their values.)  Points are located with a bucket grid over the
simplices (``wakefield.fields.mesh``) and evaluated, both bracketing snapshots at once, in one
compiled pass (``wakefield.fields.wind.kernels``).  Linear in time between snapshots; before the
first and after the last the nearest snapshot holds (``time_mode: hold``) or the series repeats
(``loop``).
Outside the convex hull (or grid box) the far-field wind is returned with ``inside = False``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import Delaunay, QhullError, cKDTree

from wakefield.errors import DataError
from wakefield.fields.base import Field, FieldInfo, check_points
from wakefield.fields.guards import GuardReport
from wakefield.fields.mesh import fill_buckets, pack_transforms, simplex_transforms
from wakefield.fields.wind.kernels import (
    grid_sample,
    point_major,
    scattered_sample,
    to_cfd,
    to_world,
)
from wakefield.fields.wind.readers import VelocityData

__all__ = ["CfdWind", "regular_grid"]


def _rot(theta_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _apply(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``M @ x_i`` for every row of ``x`` (einsum: faster than ``x @ M.T`` for (N, 3) x 3x3)."""
    return np.einsum("ij,nj->ni", M, x)


def _axis_values(x: np.ndarray, tol: float) -> np.ndarray:
    xs = np.sort(x)
    keep = np.concatenate([[True], np.diff(xs) > tol])
    return xs[keep]


def regular_grid(points: np.ndarray) -> tuple[list[np.ndarray], np.ndarray] | None:
    """If ``points`` are the nodes of a full rectilinear grid, return its axes and, for every
    point, its flat index into the (nx, ny, nz) grid; else None."""
    ext = float(np.ptp(points, axis=0).max()) or 1.0
    tol = 1e-9 * ext
    axes = [_axis_values(points[:, k], tol) for k in range(3)]
    shape = tuple(a.size for a in axes)
    if math.prod(shape) != points.shape[0] or min(shape) < 2:
        return None
    idx = []
    for k in range(3):
        i = np.clip(np.searchsorted(axes[k], points[:, k] - tol), 0, shape[k] - 1)
        if np.any(np.abs(axes[k][i] - points[:, k]) > tol):
            return None
        idx.append(i)
    flat = np.ravel_multi_index(idx, shape)
    if np.unique(flat).size != flat.size:
        return None
    return axes, flat


class CfdWind:
    """Wind from CFD snapshots (see the module docstring for every approximation)."""

    kind = "wind"

    def __init__(
        self,
        data: VelocityData,
        *,
        reference_speed: float,
        reference_direction_from_deg: float,
        speed: float | None = None,
        direction_from_deg: float | None = None,
        origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
        rotation_deg: float = 0.0,
        length_unit: float = 1.0,
        rotate_with_domain: bool = True,
        far_field: Field | None = None,
        start_time: float = 0.0,
        time_mode: str = "hold",
        interpolation: str = "auto",
        guards: GuardReport | None = None,
    ) -> None:
        self.data = data
        self.guards = guards
        self.reference_speed = float(reference_speed)
        self.reference_direction_from_deg = float(reference_direction_from_deg)
        self.speed = float(self.reference_speed if speed is None else speed)
        self.direction_from_deg = float(
            self.reference_direction_from_deg if direction_from_deg is None else direction_from_deg
        )
        self.origin = np.asarray(origin, dtype=np.float64)
        self.length_unit = float(length_unit)
        self.start_time = float(start_time)
        self.time_mode = time_mode
        self.far_field = far_field
        # compass bearings grow clockwise, rotations counter-clockwise: a wind turned by +d deg
        # of bearing is the field rotated by -d deg about z
        turn = -(self.direction_from_deg - self.reference_direction_from_deg)
        self.velocity_rotation_deg = float(rotation_deg) + turn
        self.geometry_rotation_deg = float(rotation_deg) + (turn if rotate_with_domain else 0.0)
        self.rotate_with_domain = rotate_with_domain
        self._Rv = _rot(self.velocity_rotation_deg) * (self.speed / self.reference_speed)
        self._Rg_inv = _rot(-self.geometry_rotation_deg) / self.length_unit
        self._Rg = _rot(self.geometry_rotation_deg) * self.length_unit
        self.times = np.asarray(data.times, dtype=np.float64) - data.times[0] + self.start_time
        pts = data.points
        self._values = data.values  # (T, M, 3), CFD frame
        self.method = interpolation
        self._grid = None
        self._tri = None
        self._planar_z: float | None = None
        if interpolation in ("auto", "grid"):
            g = regular_grid(pts)
            if g is not None:
                axes, flat = g
                shape = tuple(a.size for a in axes)
                gv = np.empty((math.prod(shape), self._values.shape[0], 3))
                gv[flat] = point_major(self._values)
                self._grid = (axes, np.ascontiguousarray(gv.reshape((*shape, -1, 3))))
                self._grid_tol = 1e-9 * (float(np.ptp(pts, axis=0).max()) or 1.0)
                self.method = "grid"
            elif interpolation == "grid":
                raise DataError(data.source, "points", "a full rectilinear grid of points")
        if self._grid is None:
            ext = np.ptp(pts, axis=0)
            scale = max(float(ext.max()), 1e-300)
            flat_z = ext[2] <= 1e-9 * scale
            dims = 2 if flat_z else 3
            # A tiny deterministic joggle (1e-7 of the extent) keeps the tetrahedralisation of
            # grid-like (cospherical) cell centres non-degenerate, so that the point location
            # walk stays fast; queries within 1e-9 of the extent of a data point take that
            # point's value exactly (cKDTree), so the file's own points return its values.
            jog = np.random.default_rng(20240501).uniform(-1.0, 1.0, (pts.shape[0], dims))
            try:
                self._tri = Delaunay(pts[:, :dims] + 1e-7 * scale * jog)
            except (QhullError, ValueError) as exc:
                raise DataError(
                    data.source,
                    "points",
                    "points spanning a volume or a horizontal plane (not all on a line or a"
                    f" tilted plane): {str(exc).splitlines()[0]}",
                ) from None
            if flat_z:
                self._planar_z = float(pts[0, 2])
            # barycentric transforms (scipy's layout) of the joggled simplices, for the point
            # location walk, and of the same simplices at the true points, for the weights
            # (exact for a linear field); slivers that are flat at the true points keep the
            # joggled weights.
            # location: a walk in the joggled triangulation (no gaps or overlaps) from a seed
            # simplex per bucket; weights from the true points where a simplex is not flat there
            # (exact for a linear field)
            tri = self._tri
            simp = tri.simplices
            self._snap = 1e-9 * scale
            self._T, self._r, _ = simplex_transforms(tri.points[simp], rel_tol=0.0)
            Tw, rw, okw = simplex_transforms(pts[:, :dims][simp])
            Tw[~okw], rw[~okw] = self._T[~okw], self._r[~okw]
            self._Tw, self._rw = Tw, rw
            self._neighbors = np.ascontiguousarray(tri.neighbors, dtype=np.int64)
            self._simplices = np.ascontiguousarray(simp, dtype=np.int64)
            self._pts = np.ascontiguousarray(pts[:, :dims])
            lo = self._pts.min(axis=0) - 2 * self._snap
            span = np.maximum(self._pts.max(axis=0) + 2 * self._snap - lo, 1e-300)
            h = (float(np.prod(span)) / max(simp.shape[0] / 2, 1)) ** (1.0 / dims)
            nb = np.clip(np.ceil(span / h), 1, 4096).astype(np.int64)
            self._lo, self._nb, self._inv_h = lo, nb, nb / span
            centres = np.stack(
                np.meshgrid(
                    *[lo[k] + (np.arange(nb[k]) + 0.5) / self._inv_h[k] for k in range(dims)],
                    indexing="ij",
                ),
                axis=-1,
            )
            # flat order of the buckets: x fastest (b = i + nx (j + ny k))
            centres = np.transpose(centres, tuple(range(dims - 1, -1, -1)) + (dims,)).reshape(
                -1, dims
            )
            # scipy walks from the previous query's simplex: visit the centres in sorted order
            order = np.lexsort(centres.T[::-1])
            seed = np.empty(centres.shape[0], dtype=np.int64)
            seed[order] = tri.find_simplex(centres[order])
            miss = seed < 0
            if miss.any():  # outside the hull: start at a simplex of the nearest data point
                _, near = cKDTree(tri.points).query(centres[miss])
                seed[miss] = tri.vertex_to_simplex[near]
            self._seed = np.ascontiguousarray(seed, dtype=np.int64)
            self._pstart, self._pitems = fill_buckets(
                self._pts - self._snap,
                self._pts + self._snap,
                lo,
                self._inv_h,
                nb,
                np.ones(self._pts.shape[0], dtype=np.bool_),
            )
            self._pvals = point_major(self._values)
            self._store_in_bucket_order()
            self.method = "delaunay"
        world = pts @ self._Rg.T + self.origin
        self.bounds = [world.min(axis=0).tolist(), world.max(axis=0).tolist()]
        self._sha: str | None = None
        self.sample(np.zeros((1, 3)), 0.0)  # compile (or load) the kernels while building

    # -- time ------------------------------------------------------------------------------

    def _store_in_bucket_order(self) -> None:
        """Renumber the simplices (by the bucket of their centroid) and the data points (by their
        bucket) for the kernel: a walk's next simplex and the corners it reads then sit near each
        other in memory instead of where Qhull put them.  Same walks, same results."""

        def order(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            cell = np.clip(((x - self._lo) * self._inv_h).astype(np.int64), 0, self._nb - 1)
            key = np.ravel_multi_index(cell.T[::-1], self._nb[::-1])  # x fastest, as the kernel
            perm = np.argsort(key, kind="stable")
            inv = np.empty_like(perm)
            inv[perm] = np.arange(perm.size)
            return perm, inv

        pperm, pinv = order(self._pts)
        self._pts = np.ascontiguousarray(self._pts[pperm])
        self._pvals = np.ascontiguousarray(self._pvals[pperm])
        self._pstart, self._pitems = fill_buckets(
            self._pts - self._snap,
            self._pts + self._snap,
            self._lo,
            self._inv_h,
            self._nb,
            np.ones(self._pts.shape[0], dtype=np.bool_),
        )
        sperm, sinv = order(self._tri.points[self._simplices].mean(axis=1))
        self._simplices = np.ascontiguousarray(pinv[self._simplices[sperm]])
        nbr = self._neighbors[sperm]
        self._neighbors = np.ascontiguousarray(np.where(nbr >= 0, sinv[np.maximum(nbr, 0)], -1))
        self._seed = np.ascontiguousarray(np.where(self._seed >= 0, sinv[self._seed], -1))
        # one record per simplex (T row by row, then r) for the walk and for the weights
        self._TR = pack_transforms(self._T[sperm], self._r[sperm])
        self._TRw = pack_transforms(self._Tw[sperm], self._rw[sperm])

    def _time_weights(self, t: float) -> tuple[int, int, float]:
        ts = self.times
        if ts.size == 1:
            return 0, 0, 0.0
        if self.time_mode == "loop":
            # the series repeats with period span + one mean step (last -> first is a step too)
            period = ts[-1] - ts[0] + (ts[-1] - ts[0]) / (ts.size - 1)
            t = ts[0] + (t - ts[0]) % period
            if t > ts[-1]:
                w = (t - ts[-1]) / (period - (ts[-1] - ts[0]))
                return ts.size - 1, 0, float(w)
        if t <= ts[0]:
            return 0, 0, 0.0
        if t >= ts[-1]:
            return ts.size - 1, ts.size - 1, 0.0
        i = int(np.searchsorted(ts, t, side="right") - 1)
        return i, i + 1, float((t - ts[i]) / (ts[i + 1] - ts[i]))

    # -- sampling --------------------------------------------------------------------------

    def cfd_coordinates(self, points: np.ndarray) -> np.ndarray:
        """World points in the CFD's own frame and units."""
        return _apply(self._Rg_inv, check_points(points) - self.origin)

    def _interp_cfd(self, pc: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        i, j, w = self._time_weights(t)
        n = pc.shape[0]
        out = np.empty((n, 3))
        inside = np.empty(n, dtype=bool)
        if self._grid is not None:
            axes, gv = self._grid
            grid_sample(pc, *axes, gv, i, j, w, self._grid_tol, out, inside)
            return out, inside
        q = np.ascontiguousarray(pc[:, :2] if self._planar_z is not None else pc)
        scattered_sample(
            q,
            self._lo,
            self._inv_h,
            self._nb,
            self._seed,
            self._pstart,
            self._pitems,
            self._TR,
            self._TRw,
            self._neighbors,
            self._simplices,
            self._pts,
            self._pvals,
            self._snap**2,
            i,
            j,
            w,
            out,
            inside,
        )
        return out, inside

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        p = check_points(points)
        d = 2 if self._planar_z is not None else 3
        pc = to_cfd(p, self.origin, self._Rg_inv, d)  # compiled: einsum costs as much again
        vel, inside = self._interp_cfd(pc, float(t))
        to_world(vel, self._Rv)
        if not inside.all():
            out = ~inside
            if self.far_field is not None:
                vel[out] = self.far_field.sample(p[out], t)["velocity"]
            else:
                vel[out] = 0.0
        return {"velocity": vel, "inside": inside}

    def _source_sha(self) -> str | None:
        if self._sha is None and self.data.files:
            self._sha = self.data.sha256()
        return self._sha

    def info(self) -> FieldInfo:
        far = self.far_field.info().to_dict() if self.far_field is not None else None
        return FieldInfo(
            kind="wind",
            description=(
                f"{self.data.format} wind field ({self.data.points.shape[0]} points,"
                f" {self.times.size} times) scaled to {self.speed:g} m/s from"
                f" {self.direction_from_deg:g} deg"
            ),
            bounds=self.bounds,
            time_range=[float(self.times[0]), float(self.times[-1])],
            units={"velocity": "m/s"},
            source=self.data.source,
            source_sha256=self._source_sha(),
            extra={
                "type": self.data.format,
                "n_points": int(self.data.points.shape[0]),
                "cfd_times": [float(x) for x in self.data.times],
                "interpolation": self.method,
                "reference_speed": self.reference_speed,
                "reference_direction_from_deg": self.reference_direction_from_deg,
                "speed": self.speed,
                "direction_from_deg": self.direction_from_deg,
                "origin": self.origin.tolist(),
                "geometry_rotation_deg": self.geometry_rotation_deg,
                "velocity_rotation_deg": self.velocity_rotation_deg,
                "rotate_with_domain": self.rotate_with_domain,
                "length_unit": self.length_unit,
                "time_mode": self.time_mode,
                "far_field": far,
                "max_speed_m_s": float(np.linalg.norm(self._values, axis=2).max())
                * self.speed
                / self.reference_speed,
                "guards": self.guards.to_dict() if self.guards is not None else None,
                **self.data.extra,
            },
        )
