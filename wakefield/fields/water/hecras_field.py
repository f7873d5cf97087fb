"""A water-current field from HEC-RAS 2D results: linear in space on the cell-centre
triangulation, linear in time between output steps.

Space: per 2D area, a Delaunay triangulation of the real cell centres (``scipy.spatial.Delaunay``,
built once); points are located with a bucket grid over the triangles
(``wakefield.fields.mesh.SimplexLocator``, O(1) per point) and evaluated in one compiled pass:
barycentric weights, both bracketing output times, velocity, depth and the wet/dry rule
together.  Triangles are kept only where the mesh is: a triangle survives when each
pair of its three cells shares at least one face point (they are neighbours in the HEC-RAS mesh);
triangles that bridge a bank, an island or the gap between two areas join cells that do not touch
and are dropped.  Between the outermost cell centres and the mesh perimeter (outside every kept
triangle) a point takes the value of the cell that contains it: each cell polygon is split into
the fan of triangles (centre, face point A, face point B) and located the same way, so the domain
ends at the HEC-RAS perimeter (curved perimeter faces are taken as straight).  On Bald Eagle
Creek the kept Delaunay triangles cover 70.6 of the mesh's 80.5 km2; the fan covers the rest.

Time: plan time ``tau = time_offset_s + speedup * t`` (seconds since the first output), clamped to
the output range or wrapped when ``loop``; values are linear between the two bracketing outputs.

Wet/dry, one rule for depth and velocity together (``docs/water.md``): a cell output is wet when
its depth (water surface - bed) exceeds ``dry_depth`` and the guards did not mask it; a dry or
masked cell output carries zero velocity (and a masked one zero depth).  The served depth is the
space-time interpolation of the cell depths; a point is wet (``inside``) exactly where that depth
exceeds ``dry_depth``, and only there is the (equally interpolated) velocity served.  Files without
bed elevations (``Cells Minimum Elevation``) have no depth: every unmasked cell is wet and depth is
``inf``.  Outside the mesh: velocity 0, ``inside`` False, depth ``inf`` (unknown).  The current is
depth-averaged: the same at any z.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.spatial import Delaunay, QhullError

from wakefield.fields.base import FieldInfo, check_points
from wakefield.fields.guards import MAX_CURRENT_SPEED
from wakefield.fields.mesh import SimplexLocator, layered_sample, node_records
from wakefield.fields.output_times import OutputTimes
from wakefield.fields.water.hecras import Area, Plan, guard_plan

# m, deeper than any sea: node depth of areas without a bed (served as inf)
UNKNOWN_DEPTH = 1e6


@dataclass
class _AreaGrid:
    area: Area
    xy: np.ndarray  # world-frame cell centres (n, 2)
    tri: Delaunay | None  # None: the cell centres do not span a triangulation
    keep: np.ndarray  # (nsimplex,) bool
    velocity: np.ndarray  # (nt, n, 2) world frame, zero at dry or masked cell outputs
    depth: np.ndarray | None  # (nt, n), zero at masked cell outputs
    surface: np.ndarray | None  # (nt, n) water surface elevation, m (file datum)
    wet: np.ndarray  # (nt, n) bool: depth > dry_depth and not masked
    masked: np.ndarray  # (nt, n) bool: masked by the guards
    offset: int  # index of the area's first cell among all areas' cells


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


class HecRasField(OutputTimes):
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
        max_speed: float = MAX_CURRENT_SPEED,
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
        self.max_speed_bound = float(max_speed)
        self.times = np.asarray(plan.times_s, dtype=np.float64)
        masks, self.guards = guard_plan(plan, max_speed=max_speed, dry_depth=self.dry_depth)
        self._grids: list[_AreaGrid] = []
        corners, nodes, groups = [], [], []
        offset = 0
        for a, bad in zip(plan.areas, masks, strict=True):
            g, parts = self._grid(a, bad, offset)
            self._grids.append(g)
            for c, t in parts:  # priority: area order, in each its triangles, then its fans
                corners.append(c)
                nodes.append(t)
                groups.append(np.full(len(c), len(groups)))
            offset += a.n_cells
        self._locator = SimplexLocator(
            np.concatenate(corners) if corners else np.zeros((0, 3, 2)),
            groups=np.concatenate(groups) if groups else None,
        )
        tri_nodes = np.concatenate(nodes) if nodes else np.zeros((0, 3), np.int64)
        self._tri_nodes = np.ascontiguousarray(tri_nodes[self._locator.perm], dtype=np.int64)
        nt = self.times.size
        # one node-major record for the kernel (node, output, depth / surface / u, v): see
        # wakefield/fields/mesh.py
        vel = np.concatenate([g.velocity for g in self._grids], axis=1)  # (nt, n, 2)
        depth = np.concatenate(
            [
                g.depth if g.depth is not None else np.full(g.wet.shape, UNKNOWN_DEPTH)
                for g in self._grids
            ],
            axis=1,
        )
        surface = np.concatenate([np.nan_to_num(g.surface) for g in self._grids], axis=1)
        self._rec = node_records(
            vel.transpose(1, 0, 2).reshape(offset, nt, 1, 2), depth.T, surface.T
        )
        self._zlev = np.zeros((offset, 1, 1))
        self._lev_lo = np.zeros(offset, dtype=np.int64)
        self.sample(np.zeros((1, 3)), 0.0)  # compile (or load) the kernel while building

    # -- placing -------------------------------------------------------------------------------
    def to_world(self, xy_projected_m: np.ndarray) -> np.ndarray:
        """Projected coordinates (m) to world x, y."""
        return (np.asarray(xy_projected_m) - self.origin_m) @ self._R.T

    def _grid(self, a: Area, bad: np.ndarray, offset: int) -> tuple[_AreaGrid, list[Any]]:
        """The area's cells in the world frame with the wet/dry rule applied, and its triangles:
        corners (m, 3, 2) and cells (m, 3), kept Delaunay triangles first, then the fans."""
        xy = self.to_world(a.cell_xy)
        try:
            tri = Delaunay(xy)
            keep = mesh_neighbour_triangles(a, tri.simplices)
        except QhullError:  # too few cells, or all in a line: cell values only (the fans)
            tri, keep = None, np.zeros(0, dtype=bool)
        depth = a.depth()
        if depth is not None:
            depth = np.where(bad, 0.0, np.nan_to_num(depth))
            wet = (depth > self.dry_depth) & ~bad
        else:
            wet = ~bad
        vel = a.velocity if self.rotation_deg == 0.0 else a.velocity @ self._R.T
        vel = np.where(wet[..., None], vel, 0.0)
        g = _AreaGrid(a, xy, tri, keep, vel, depth, a.water_surface, wet, bad, offset)
        parts = []
        if tri is not None and keep.any():
            simp = tri.simplices[keep]
            parts.append((xy[simp], simp + offset))
        fc, fn = self._fan(a, xy)
        parts.append((fc, fn + offset))
        return g, parts

    def _fan(self, a: Area, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cell polygons as fans of triangles (centre, face point A, face point B): corners
        (m, 3, 2) and the cell of each, three times (m, 3), so they carry the cell's value."""
        cells, faces = a.cell_faces()
        ends = a.face_facepoints[faces]
        fp = self.to_world(a.facepoint_xy)
        P = np.stack([xy[cells], fp[ends[:, 0]], fp[ends[:, 1]]], axis=1)
        cross = (P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1]) - (
            P[:, 1, 1] - P[:, 0, 1]
        ) * (P[:, 2, 0] - P[:, 0, 0])
        ok = np.abs(cross) > 0
        return P[ok], np.repeat(cells[ok, None], 3, axis=1)

    # -- sampling (plan time and the outputs around it: OutputTimes) ------------------------
    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        n = pts.shape[0]
        vel = np.empty((n, 3))
        depth = np.empty(n)
        inside = np.empty(n, dtype=bool)
        found = np.empty(n, dtype=bool)
        has_surface = self.z_surface is not None
        surface = np.empty(n if has_surface else 0)
        k0, k1, w = self.bracket(t)
        loc = self._locator
        layered_sample(
            pts,
            *loc.arrays(),
            self._tri_nodes,
            k0,
            k1,
            w,
            self._rec,
            self._zlev,
            self._lev_lo,
            True,
            self.dry_depth,
            has_surface,
            vel,
            depth,
            inside,
            found,
            surface,
        )
        depth[depth > 0.1 * UNKNOWN_DEPTH] = np.inf
        out = {"velocity": vel, "depth": depth, "inside": inside}
        if has_surface:
            out["surface_z"] = np.where(found, surface - self.z_surface, 0.0)
        return out

    # -- description ---------------------------------------------------------------------------
    def world_bounds(self) -> np.ndarray:
        """[[xmin, ymin], [xmax, ymax]] of all cell centres and face points in the world frame."""
        pts = np.vstack(
            [self.to_world(np.vstack([a.cell_xy, a.facepoint_xy])) for a in self.plan.areas]
        )
        return np.array([pts.min(axis=0), pts.max(axis=0)])

    def served_max_speed(self) -> dict[str, Any]:
        """The largest speed the field serves, and where: with linear interpolation it is the
        largest over the wet, unmasked cell outputs (dry and masked ones carry zero)."""
        best: dict[str, Any] = {"max_speed_m_s": 0.0, "at": None}
        for g in self._grids:
            sp_ = np.hypot(g.velocity[..., 0], g.velocity[..., 1])
            if sp_.size == 0:
                continue
            k, c = np.unravel_index(int(np.argmax(sp_)), sp_.shape)
            if sp_[k, c] > best["max_speed_m_s"]:
                best = {
                    "max_speed_m_s": float(sp_[k, c]),
                    "at": {
                        "area": g.area.name,
                        "cell": int(c),
                        "time_s": float(self.times[k]),
                        "xy_projected_m": g.area.cell_xy[c].tolist(),
                        "depth_m": float(g.depth[k, c]) if g.depth is not None else None,
                    },
                }
        return best

    def max_speed(self) -> float:
        return float(self.served_max_speed()["max_speed_m_s"])

    def info(self) -> FieldInfo:
        b = self.world_bounds()
        depths = [g.depth.max() for g in self._grids if g.depth is not None and g.depth.size]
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
                "times_from": p.times_from,
                **self.served_max_speed(),
                "dry_depth_m": self.dry_depth,
                "guards": self.guards.to_dict(),
                "interpolation": "linear on the cell-centre Delaunay triangulation, "
                "triangles kept where the three cells share face points; linear in time",
            },
        )
