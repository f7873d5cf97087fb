"""A water-current field from HEC-RAS 2D results: linear in space on the cell-centre
triangulation, linear in time between output steps.

Space: per 2D area, a Delaunay triangulation of the real cell centres (``scipy.spatial.Delaunay``,
built once); points are located in the kept triangles with matplotlib's trapezoid-map finder
(O(log n) per point), and their barycentric weights are reused for every component and both
bracketing output times.  Triangles are kept only where the mesh is: a triangle survives when each
pair of its three cells shares at least one face point (they are neighbours in the HEC-RAS mesh);
triangles that bridge a bank, an island or the gap between two areas join cells that do not touch
and are dropped.  Between the outermost cell centres and the mesh perimeter (outside every kept
triangle) a point takes the value of the cell that contains it: each cell polygon is split into
the fan of triangles (centre, face point A, face point B) and located the same way, so the domain
ends at the HEC-RAS perimeter (curved perimeter faces are taken as straight).  On Bald Eagle
Creek the kept Delaunay triangles cover 70.6 of the mesh's 80.5 km2; the fan covers the rest.

Time: plan time ``tau = time_offset_s + speedup * t`` (seconds since the first output), clamped to
the output range or wrapped when ``loop``; values are linear between the two bracketing outputs.

Wet/dry: a cell is wet when its depth (water surface - bed) exceeds ``dry_depth``; a point is
inside when it lies in a kept triangle and the interpolated wet fraction is >= 0.5.  Files without
bed elevations (``Cells Minimum Elevation``) have no depth: every cell counts as wet and depth is
``inf``.  Outside: velocity 0, ``inside`` False, depth ``inf`` (unknown) outside the mesh or the
interpolated depth of the dry cells inside it.  The current is depth-averaged: the same at any z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from matplotlib.tri import TrapezoidMapTriFinder, Triangulation
from scipy.spatial import Delaunay, QhullError

from wakefield.fields.base import FieldInfo, check_points
from wakefield.fields.water.hecras import Area, Plan


@dataclass
class _AreaGrid:
    area: Area
    xy: np.ndarray  # world-frame cell centres (n, 2)
    tri: Delaunay | None  # None: the cell centres do not span a triangulation
    keep: np.ndarray  # (nsimplex,) bool
    velocity: np.ndarray  # (nt, n, 2) world frame
    depth: np.ndarray | None  # (nt, n)
    surface: np.ndarray | None  # (nt, n) water surface elevation, m (file datum)
    wet: np.ndarray  # (nt, n) float 0/1
    finder: TrapezoidMapTriFinder | None  # location in the kept triangles, O(log n) per point
    fan: TrapezoidMapTriFinder | None  # the cells' fan triangles (None: could not be built)
    fan_cell: np.ndarray  # (nfan,) cell of each fan triangle


def _find(finder: TrapezoidMapTriFinder, xy: np.ndarray) -> np.ndarray:
    """Triangle index of each point (-1: none).  Large batches are located in the order of a
    coarse 256 x 256 grid (nearby points one after the other keep the search in cache: 2-3x
    faster for 100 000 scattered points) and returned in the caller's order."""
    n = xy.shape[0]
    if n < 4096:
        return np.asarray(finder(xy[:, 0], xy[:, 1]), dtype=np.int64)
    lo = xy.min(axis=0)
    span = np.maximum(xy.max(axis=0) - lo, 1e-12)
    ij = np.minimum((255.999 * (xy - lo) / span).astype(np.int64), 255)
    order = np.argsort(ij[:, 1] * 256 + ij[:, 0], kind="stable")
    out = np.empty(n, dtype=np.int64)
    out[order] = finder(xy[order, 0], xy[order, 1])
    return out


def mesh_neighbour_triangles(area: Area, simplices: np.ndarray) -> np.ndarray:
    """True for triangles whose three cells pairwise share a face point in the mesh."""
    n = area.n_cells
    cells, faces = area.cell_faces()
    nfp = area.facepoint_xy.shape[0]
    rows = np.concatenate([cells, cells])
    cols = np.concatenate(area.face_facepoints[faces].T)
    C = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n, nfp))
    C.data[:] = 1.0
    adj = (C @ C.T).tocoo()
    keys = np.unique(adj.row.astype(np.int64) * n + adj.col)
    ok = np.ones(simplices.shape[0], dtype=bool)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        k = simplices[:, a].astype(np.int64) * n + simplices[:, b]
        pos = np.clip(np.searchsorted(keys, k), 0, keys.size - 1)
        ok &= keys[pos] == k
    return ok


class HecRasField:
    """Water currents from a HEC-RAS plan placed in the world frame."""

    kind = "water"

    def __init__(
        self,
        plan: Plan,
        *,
        origin_projected: tuple[float, float] | None = None,
        rotation_deg: float = 0.0,
        time_offset_s: float = 0.0,
        speedup: float = 1.0,
        loop: bool = False,
        z_surface: float | None = None,
        dry_depth: float = 0.01,
    ) -> None:
        if plan.times_s is None:
            raise ValueError("the plan was read without results")
        self.plan = plan
        lf = plan.length_factor
        if origin_projected is None:  # default: the centre of the data's bounds
            b = plan.bounds_projected()
            self.origin_m = 0.5 * (b[0] + b[1])
        else:
            self.origin_m = np.asarray(origin_projected, dtype=np.float64) * lf
        self.rotation_deg = float(rotation_deg)
        # world x axis at rotation_deg counter-clockwise from the projected easting axis:
        # world = R(-theta) (P - P0); a vector rotates the same way.
        th = np.radians(self.rotation_deg)
        self._R = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
        self.time_offset_s = float(time_offset_s)
        self.speedup = float(speedup)
        self.loop = bool(loop)
        self.z_surface = z_surface
        self.dry_depth = float(dry_depth)
        self.times = np.asarray(plan.times_s, dtype=np.float64)
        self._grids = [self._grid(a) for a in plan.areas]

    # -- placing -------------------------------------------------------------------------------
    def to_world(self, xy_projected_m: np.ndarray) -> np.ndarray:
        """Projected coordinates (m) to world x, y."""
        return (np.asarray(xy_projected_m) - self.origin_m) @ self._R.T

    def _grid(self, a: Area) -> _AreaGrid:
        xy = self.to_world(a.cell_xy)
        try:
            tri = Delaunay(xy)
            keep = mesh_neighbour_triangles(a, tri.simplices)
        except QhullError:  # too few cells, or all in a line: cell values only (the fans)
            tri, keep = None, np.zeros(0, dtype=bool)
        vel = a.velocity if self.rotation_deg == 0.0 else a.velocity @ self._R.T
        depth = a.depth()
        wet = (
            (depth > self.dry_depth).astype(np.float64)
            if depth is not None
            else np.ones(a.water_surface.shape)
        )
        finder = None
        if tri is not None and keep.any():
            finder = TrapezoidMapTriFinder(
                Triangulation(xy[:, 0], xy[:, 1], tri.simplices, mask=~keep)
            )
        fan, fan_cell = self._fan(a, xy)
        return _AreaGrid(a, xy, tri, keep, vel, depth, a.water_surface, wet, finder, fan, fan_cell)

    def _fan(self, a: Area, xy: np.ndarray) -> tuple[TrapezoidMapTriFinder | None, np.ndarray]:
        """Point location in the cell polygons, as fans of (centre, A, B) per face."""
        cells, faces = a.cell_faces()
        ends = a.face_facepoints[faces]
        nfp = a.facepoint_xy.shape[0]
        pts = np.vstack([self.to_world(a.facepoint_xy), xy])
        tris = np.column_stack([nfp + cells, ends[:, 0], ends[:, 1]])
        P = pts[tris]
        cross = (P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1]) - (
            P[:, 1, 1] - P[:, 0, 1]
        ) * (P[:, 2, 0] - P[:, 0, 0])
        tris[cross < 0] = tris[cross < 0][:, [0, 2, 1]]  # counter-clockwise
        ok = np.abs(cross) > 0
        try:
            finder = TrapezoidMapTriFinder(Triangulation(pts[:, 0], pts[:, 1], tris[ok]))
        except (ValueError, RuntimeError):  # pragma: no cover - a mesh matplotlib refuses
            return None, np.zeros(0, dtype=np.int64)
        return finder, cells[ok]

    # -- time ----------------------------------------------------------------------------------
    def plan_time(self, t: float) -> float:
        """Plan time (s since the first output) used at simulation time ``t``."""
        tau = self.time_offset_s + self.speedup * float(t)
        t0, t1 = self.times[0], self.times[-1]
        if self.loop and t1 > t0:
            return float(t0 + np.mod(tau - t0, t1 - t0))
        return float(np.clip(tau, t0, t1))

    def _bracket(self, t: float) -> tuple[int, int, float]:
        tau = self.plan_time(t)
        if self.times.size == 1:
            return 0, 0, 0.0
        k = int(np.clip(np.searchsorted(self.times, tau, side="right") - 1, 0, self.times.size - 2))
        w = (tau - self.times[k]) / (self.times[k + 1] - self.times[k])
        return k, k + 1, float(np.clip(w, 0.0, 1.0))

    # -- sampling ------------------------------------------------------------------------------
    @staticmethod
    def _locate(g: _AreaGrid, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(found, cells (N, 3), weights (N, 3)) of each point: barycentric in a kept triangle,
        else the value of the cell whose polygon contains it."""
        if g.finder is not None:
            s = _find(g.finder, xy)
        else:
            s = np.full(xy.shape[0], -1, dtype=np.int64)
        verts = np.zeros((xy.shape[0], 3), dtype=np.int64)
        bary = np.zeros((xy.shape[0], 3))
        hit = s >= 0
        if np.any(hit):
            verts[hit] = g.tri.simplices[s[hit]]
            v = g.xy[verts[hit]]  # (m, 3, 2) triangle corners
            x, y = xy[hit, 0], xy[hit, 1]
            x1, y1, x2, y2, x3, y3 = (v[:, a, b] for a in range(3) for b in range(2))
            det = (y2 - y3) * (x1 - x3) + (x3 - x2) * (y1 - y3)
            b1 = ((y2 - y3) * (x - x3) + (x3 - x2) * (y - y3)) / det
            b2 = ((y3 - y1) * (x - x3) + (x1 - x3) * (y - y3)) / det
            bary[hit] = np.column_stack([b1, b2, 1.0 - b1 - b2])
        miss = np.nonzero(~hit)[0]
        if miss.size and g.fan is not None:
            f = _find(g.fan, xy[miss])
            sel = miss[f >= 0]
            verts[sel] = g.fan_cell[f[f >= 0]][:, None]
            bary[sel] = [1.0, 0.0, 0.0]
            hit[sel] = True
        return hit, verts, bary

    # -- sampling ------------------------------------------------------------------------------
    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        n = pts.shape[0]
        vel = np.zeros((n, 3))
        depth = np.full(n, np.inf)
        inside = np.zeros(n, dtype=bool)
        surface = np.full(n, np.nan)
        done = np.zeros(n, dtype=bool)
        k0, k1, w = self._bracket(t)
        for g in self._grids:
            todo = np.nonzero(~done)[0]
            if todo.size == 0:
                break
            xy = pts[todo, :2]
            hit, verts, bary = self._locate(g, xy)
            if not np.any(hit):
                continue
            idx = todo[hit]
            verts, bary = verts[hit], bary[hit]

            def interp(values: np.ndarray, verts: np.ndarray = verts, bary: np.ndarray = bary):
                # linear in time between outputs k0 and k1, barycentric in space
                v0 = values[k0][verts]
                v1 = values[k1][verts] if w > 0.0 else v0
                vv = (1.0 - w) * v0 + w * v1
                if vv.ndim == 3:
                    return np.einsum("ij,ijk->ik", bary, vv)
                return np.einsum("ij,ij->i", bary, vv)

            wet = interp(g.wet) >= 0.5
            uv = interp(g.velocity)
            vel[idx, :2] = np.where(wet[:, None], uv, 0.0)
            if g.depth is not None:
                depth[idx] = interp(g.depth)
            if self.z_surface is not None:
                surface[idx] = interp(g.surface) - self.z_surface
            inside[idx] = wet
            done[idx] = True
        out = {"velocity": vel, "depth": depth, "inside": inside}
        if self.z_surface is not None:
            out["surface_z"] = np.where(done, surface, 0.0)
        return out

    # -- description ---------------------------------------------------------------------------
    def world_bounds(self) -> np.ndarray:
        """[[xmin, ymin], [xmax, ymax]] of all cell centres and face points in the world frame."""
        pts = np.vstack(
            [self.to_world(np.vstack([a.cell_xy, a.facepoint_xy])) for a in self.plan.areas]
        )
        return np.array([pts.min(axis=0), pts.max(axis=0)])

    def max_speed(self) -> float:
        return float(max(np.hypot(*g.velocity.T).max() for g in self._grids))

    def info(self) -> FieldInfo:
        b = self.world_bounds()
        depths = [g.depth.max() for g in self._grids if g.depth is not None]
        zmin = -float(max(depths)) if depths else 0.0
        if self.loop:
            trange = None
        else:
            trange = [
                float((self.times[0] - self.time_offset_s) / self.speedup),
                float((self.times[-1] - self.time_offset_s) / self.speedup),
            ]
        p = self.plan
        areas = []
        for g in self._grids:
            wb = np.vstack([g.xy.min(axis=0), g.xy.max(axis=0)])
            areas.append(
                {
                    "name": g.area.name,
                    "cells": g.area.n_cells,
                    "faces": g.area.n_faces,
                    "velocity_source": g.area.velocity_source,
                    "bounds_world": wb.tolist(),
                    "triangles_kept": int(g.keep.sum()),
                    "triangles_dropped": int((~g.keep).sum()),
                }
            )
        return FieldInfo(
            kind="water",
            description=f"HEC-RAS 2D plan {p.file} ({len(areas)} areas)",
            bounds=[[float(b[0, 0]), float(b[0, 1]), zmin], [float(b[1, 0]), float(b[1, 1]), 0.0]],
            time_range=trange,
            units={"velocity": "m/s", "depth": "m", "source": p.units_system},
            source=p.file,
            source_sha256=p.sha256,
            extra={
                "type": "hecras",
                "areas": areas,
                "results_file": p.results_file,
                "results_sha256": p.results_sha256,
                "plan_start": p.start.isoformat() if p.start else None,
                "output_times": int(self.times.size),
                "plan_time_range_s": [float(self.times[0]), float(self.times[-1])],
                "origin_projected_m": self.origin_m.tolist(),
                "rotation_deg": self.rotation_deg,
                "time_offset_s": self.time_offset_s,
                "speedup": self.speedup,
                "loop": self.loop,
                "max_speed_m_s": self.max_speed(),
                "interpolation": "linear on the cell-centre Delaunay triangulation, "
                "triangles kept where the three cells share face points; linear in time",
            },
        )
