"""Write small HEC-RAS 2D unsteady plans (geometry + results) in HEC-RAS's HDF5 layout.

For tests and for synthetic sites: :func:`rect_mesh` builds a mesh of rectangular cells (optionally
masked to any shape), :func:`area_from_functions` fills it from analytic velocity, water-surface
and bed functions, :func:`write_plan` writes the file(s) that :func:`wakefield.fields.water.hecras
.read_plan` (and HEC-RAS tools such as RAS Mapper readers) understand.  Values are given in SI and
converted to ft, ft/s when ``units="US"``.

Layout written (see ``hecras.py`` for the conventions): per area ``FacePoints Coordinate``,
``Faces FacePoint Indexes``, ``Faces Cell Indexes``, ``Faces NormalUnitVector and Length``,
``Cells Center Coordinate`` (real cells, then one ghost cell per boundary face at the face's
midpoint), ``Cells Face and Orientation Info/Values``, ``Cells Minimum Elevation`` (NaN for ghost
cells); results ``Time`` (days), ``Time Date Stamp``, ``Time Date Stamp (ms)``, per area
``Water Surface``, ``Face Velocity`` and optionally ``Cell Velocity - Velocity X/Y``; ghost
columns of cell results hold junk (-9999), as ghost cells do in real files.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

import h5py
import numpy as np

from wakefield.fields.water.hecras import FT, GEOM, TS, TS_AREAS, face_normals_from_points

GHOST_JUNK = -9999.0


@dataclass
class Mesh:
    """A 2D mesh in HEC-RAS terms (SI, projected coordinates in m)."""

    cell_xy: np.ndarray  # (n, 2) real cell centres
    facepoint_xy: np.ndarray  # (nfp, 2)
    face_facepoints: np.ndarray  # (nf, 2): A, B with the normal (B - A turned clockwise)
    face_cells: np.ndarray  # (nf, 2): from cell column 0 to column 1; ghost cells are >= n

    @property
    def n_cells(self) -> int:
        return int(self.cell_xy.shape[0])

    @property
    def n_ghost(self) -> int:
        return int(np.sum(self.face_cells[:, 1] >= self.n_cells))

    def face_midpoints(self) -> np.ndarray:
        f = self.face_facepoints
        return 0.5 * (self.facepoint_xy[f[:, 0]] + self.facepoint_xy[f[:, 1]])

    def normals(self) -> tuple[np.ndarray, np.ndarray]:
        return face_normals_from_points(self.facepoint_xy, self.face_facepoints)


def rect_mesh(
    nx: int,
    ny: int,
    dx: float,
    dy: float,
    *,
    x0: float = 0.0,
    y0: float = 0.0,
    keep: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> Mesh:
    """A mesh of ``nx`` x ``ny`` rectangular cells from (x0, y0); ``keep(x, y)`` masks cells."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    cx = x0 + (i + 0.5) * dx
    cy = y0 + (j + 0.5) * dy
    mask = np.ones((nx, ny), dtype=bool) if keep is None else np.asarray(keep(cx, cy), dtype=bool)
    cell_id = -np.ones((nx, ny), dtype=np.int64)
    cell_id[mask] = np.arange(int(mask.sum()))
    cell_xy = np.column_stack([cx[mask], cy[mask]])
    n = cell_xy.shape[0]
    node_id = -np.ones((nx + 1, ny + 1), dtype=np.int64)

    def node(a: int, b: int) -> int:
        if node_id[a, b] < 0:
            node_id[a, b] = node_list.__len__()
            node_list.append((x0 + a * dx, y0 + b * dy))
        return int(node_id[a, b])

    node_list: list[tuple[float, float]] = []
    faces: list[tuple[int, int, int, int]] = []  # (p, q, c0, c1) with c1 = -1 for boundary
    for a in range(nx + 1):  # vertical edges x = x0 + a dx
        for b in range(ny):
            left = cell_id[a - 1, b] if a > 0 else -1
            right = cell_id[a, b] if a < nx else -1
            if left < 0 and right < 0:
                continue
            c0, c1 = (left, right) if left >= 0 else (right, -1)
            faces.append((node(a, b), node(a, b + 1), c0, c1))
    for b in range(ny + 1):  # horizontal edges y = y0 + b dy
        for a in range(nx):
            below = cell_id[a, b - 1] if b > 0 else -1
            above = cell_id[a, b] if b < ny else -1
            if below < 0 and above < 0:
                continue
            c0, c1 = (below, above) if below >= 0 else (above, -1)
            faces.append((node(a, b), node(a + 1, b), c0, c1))
    fp = np.array(node_list, dtype=np.float64)
    fa = np.array(faces, dtype=np.int64)
    ffp = fa[:, :2].copy()
    fc = fa[:, 2:].copy()
    ghost = fc[:, 1] < 0
    fc[ghost, 1] = n + np.arange(int(ghost.sum()))
    # order A, B so that the normal (B - A turned clockwise) points away from cell column 0
    mid = 0.5 * (fp[ffp[:, 0]] + fp[ffp[:, 1]])
    nrm, _ = face_normals_from_points(fp, ffp)
    flip = np.sum(nrm * (mid - cell_xy[fc[:, 0]]), axis=1) < 0
    ffp[flip] = ffp[flip][:, ::-1]
    return Mesh(cell_xy=cell_xy, facepoint_xy=fp, face_facepoints=ffp, face_cells=fc)


@dataclass
class AreaData:
    """One 2D area's mesh and results, SI."""

    name: str
    mesh: Mesh
    water_surface: np.ndarray  # (nt, n) m
    bed: np.ndarray | None = None  # (n,) m
    face_velocity: np.ndarray | None = None  # (nt, nf) m/s, along the face normals
    cell_velocity: np.ndarray | None = None  # (nt, n, 2) m/s


VelocityFn = Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray]]
ScalarFn = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


def area_from_functions(
    name: str,
    mesh: Mesh,
    times: Sequence[float],
    *,
    velocity: VelocityFn,
    water_surface: ScalarFn,
    bed: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> AreaData:
    """Fill a mesh from functions of (x, y, t): cell values at the cell centres, face velocities
    as the normal component of ``velocity`` at the face midpoints."""
    cx, cy = mesh.cell_xy.T
    mid = mesh.face_midpoints()
    nrm, _ = mesh.normals()
    ws, cv, fv = [], [], []
    for t in times:
        u, v = velocity(cx, cy, float(t))
        cv.append(np.column_stack([np.broadcast_to(u, cx.shape), np.broadcast_to(v, cx.shape)]))
        fu, fvv = velocity(mid[:, 0], mid[:, 1], float(t))
        fv.append(nrm[:, 0] * fu + nrm[:, 1] * fvv)
        ws.append(np.broadcast_to(water_surface(cx, cy, float(t)), cx.shape))
    return AreaData(
        name=name,
        mesh=mesh,
        water_surface=np.array(ws, dtype=np.float64),
        bed=None if bed is None else np.broadcast_to(bed(cx, cy), cx.shape).astype(np.float64),
        face_velocity=np.array(fv, dtype=np.float64),
        cell_velocity=np.array(cv, dtype=np.float64),
    )


def _stamp(d: datetime, ms: bool) -> bytes:
    s = d.strftime("%d%b%Y %H:%M:%S").upper()
    return (s + f":{d.microsecond // 1000:03d}" if ms else s).encode()


def write_plan(
    path: str | Path,
    *,
    areas: Sequence[AreaData],
    times: Sequence[float],
    units: str = "SI",
    start: datetime = datetime(2000, 1, 1),
    results_path: str | Path | None = None,
    cell_velocity: bool = True,
    face_velocity: bool = True,
    layout: str = "full",
    projection: str | None = None,
) -> Path:
    """Write a HEC-RAS 2D unsteady plan to ``path``.

    ``times``: output times in seconds from ``start``.  ``units``: ``SI`` or ``US`` (ft, ft/s).
    ``results_path``: write the results into this second file (geometry stays in ``path``).
    ``cell_velocity`` / ``face_velocity``: write those datasets (when the area has them).
    ``layout``: ``full`` (per-area ``Cells Center Coordinate``, ``Faces Cell Indexes`` and face
    normals) or ``cell_points`` (cell centres concatenated in ``Geometry/2D Flow Areas/Cell
    Points`` split by ``Cell Info``, without ``Faces Cell Indexes`` and normals, as in the
    geometry of HEC-RAS 6.5's Bald Eagle Creek example).  Returns ``path``.
    """
    if units not in ("SI", "US"):
        raise ValueError(f"units must be 'SI' or 'US', got {units!r}")
    if layout not in ("full", "cell_points"):
        raise ValueError(f"layout must be 'full' or 'cell_points', got {layout!r}")
    k = 1.0 / FT if units == "US" else 1.0
    t = np.asarray(times, dtype=np.float64)
    nt = t.size
    path = Path(path)
    rpath = Path(results_path) if results_path is not None else path
    system = "US Customary" if units == "US" else "SI Units"
    names = [a.name for a in areas]
    width = max(16, *(len(nm) for nm in names))
    dt = np.dtype([("Name", f"S{width}"), ("Cell Count", "<i4")])
    table = np.array(
        [(nm.encode(), a.mesh.n_cells) for nm, a in zip(names, areas, strict=True)], dtype=dt
    )

    def root(h: h5py.File) -> None:
        h.attrs["File Type"] = np.bytes_("HEC-RAS Results")
        h.attrs["File Version"] = np.bytes_("HEC-RAS 6.5")
        h.attrs["Units System"] = np.bytes_(system)
        if projection:
            h.attrs["Projection"] = np.bytes_(projection)

    with h5py.File(path, "w") as hg:
        root(hg)
        hg.create_dataset(f"{GEOM}/Attributes", data=table)
        pinfo = hg.require_group("Plan Data/Plan Information")
        pinfo.attrs["Plan Name"] = np.bytes_(path.stem)
        cell_points, cell_info, start_row = [], [], 0
        for a in areas:
            m = a.mesh
            g = hg.require_group(f"{GEOM}/{a.name}")
            n, ng = m.n_cells, m.n_ghost
            nrm, length = m.normals()
            ghost_faces = np.nonzero(m.face_cells[:, 1] >= n)[0]
            ghost_xy = m.face_midpoints()[ghost_faces]
            g.create_dataset("FacePoints Coordinate", data=m.facepoint_xy * k)
            g.create_dataset("Faces FacePoint Indexes", data=m.face_facepoints.astype("<i4"))
            # per cell: its faces with orientation +1 (column 0) or -1 (column 1)
            fc = m.face_cells
            cells = np.concatenate([fc[:, 0], fc[:, 1]])
            facei = np.concatenate([np.arange(fc.shape[0])] * 2)
            orient = np.concatenate([np.ones(fc.shape[0]), -np.ones(fc.shape[0])]).astype(int)
            order = np.lexsort((facei, cells))
            counts = np.bincount(cells, minlength=n + ng)
            info = np.column_stack([np.cumsum(counts) - counts, counts]).astype("<i4")
            vals = np.column_stack([facei[order], orient[order]]).astype("<i4")
            g.create_dataset("Cells Face and Orientation Info", data=info)
            g.create_dataset("Cells Face and Orientation Values", data=vals)
            if a.bed is not None:
                bed = np.concatenate([a.bed * k, np.full(ng, np.nan)]).astype("<f4")
                g.create_dataset("Cells Minimum Elevation", data=bed)
            if layout == "full":
                g.create_dataset(
                    "Cells Center Coordinate", data=np.vstack([m.cell_xy, ghost_xy]) * k
                )
                g.create_dataset("Faces Cell Indexes", data=fc.astype("<i4"))
                nl = np.column_stack([nrm, length * k]).astype("<f4")
                g.create_dataset("Faces NormalUnitVector and Length", data=nl)
            cell_points.append(m.cell_xy * k)
            cell_info.append((start_row, n))
            start_row += n
        if layout == "cell_points":
            hg.create_dataset(f"{GEOM}/Cell Points", data=np.vstack(cell_points))
            hg.create_dataset(f"{GEOM}/Cell Info", data=np.array(cell_info, dtype="<i4"))

    mode = "a" if rpath == path else "w"
    with h5py.File(rpath, mode) as hr:
        if rpath != path:
            root(hr)
            hr.create_dataset(f"{GEOM}/Attributes", data=table)
        stamps = [start + timedelta(seconds=float(s)) for s in t]
        hr.create_dataset(f"{TS}/Time", data=t / 86400.0)
        hr.create_dataset(
            f"{TS}/Time Date Stamp", data=np.array([_stamp(d, False) for d in stamps])
        )
        hr.create_dataset(
            f"{TS}/Time Date Stamp (ms)", data=np.array([_stamp(d, True) for d in stamps])
        )
        for a in areas:
            n, ng = a.mesh.n_cells, a.mesh.n_ghost
            r = hr.require_group(f"{TS_AREAS}/{a.name}")

            def cells(v: np.ndarray, n: int = n, ng: int = ng) -> np.ndarray:
                v = np.asarray(v, dtype=np.float64).reshape(nt, n)
                return np.hstack([v * k, np.full((nt, ng), GHOST_JUNK)]).astype("<f4")

            r.create_dataset("Water Surface", data=cells(a.water_surface))
            if face_velocity and a.face_velocity is not None:
                fv = np.asarray(a.face_velocity, dtype=np.float64).reshape(nt, -1) * k
                r.create_dataset("Face Velocity", data=fv.astype("<f4"))
            if cell_velocity and a.cell_velocity is not None:
                r.create_dataset("Cell Velocity - Velocity X", data=cells(a.cell_velocity[..., 0]))
                r.create_dataset("Cell Velocity - Velocity Y", data=cells(a.cell_velocity[..., 1]))
    return path
