"""Run the Riverside current with ANUGA (2-D shallow-water equations, finite volumes) and export
the results as a HEC-RAS-layout plan, ``sites/riverside/riverside.p01.hdf``.

    python sites/riverside/current/solve.py [--final 900] [--spinup 600] [--every 50]

Case: the outline, bed and pillars of ``geometry.py``; Manning friction; discharges imposed with
``anuga.Inlet_operator`` near the upstream ends of the canal and of the river; water level 0 m
held at the basin outlet (``Transmissive_n_momentum_zero_t_momentum_set_stage_boundary``);
reflective banks and pillars (the pillars are holes in the mesh).  Start from still water at
z = 0; the outputs from ``--spinup`` to ``--final`` every ``--every`` seconds are exported
(plan time 0 = the first exported output).

Export: ANUGA's unknowns live at the triangle centroids, so every triangle becomes a HEC-RAS
cell (centre = centroid, ``Cells Minimum Elevation`` = centroid bed, ``Water Surface`` = stage,
``Cell Velocity`` = momentum / depth); every triangle edge becomes a face whose velocity is the
normal component of the mean of ANUGA's edge velocities on both sides (0 on banks and pillars).
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import geometry as geo  # noqa: E402

from wakefield.fields.water.hecras_write import AreaData, Mesh, write_plan  # noqa: E402

OUT = HERE.parent / "riverside.p01.hdf"
WALL_TAGS = ("wall", "interior", "pillar", "river_in", "canal_in")
MIN_DEPTH = 1e-3  # m, below which a velocity is taken as 0


def make_domain(args: argparse.Namespace):  # -> anuga.Domain
    """The ANUGA domain: mesh, bed, friction, boundaries and inflows."""
    import anuga

    fine = geo.rect(geo.BRIDGE_X - 15, geo.BRIDGE_X + 15, -12.5, 12.5)
    canal = geo.rect(-200.0, 0.0, -12.5, 12.5)
    mouth = geo.rect(0.0, 40.0, -30.0, 30.0)
    holes = [geo.circle(x, y, geo.PILLAR_RADIUS) for x, y in geo.PILLARS]
    domain = anuga.create_domain_from_regions(
        geo.OUTLINE,
        boundary_tags=geo.boundary_tags(),
        maximum_triangle_area=args.area_basin,
        interior_regions=[[canal, args.area_canal], [fine, args.area_bridge], [mouth, 10.0]],
        interior_holes=holes,
        hole_tags=[{"pillar": list(range(len(h)))} for h in holes],
        mesh_filename=str(Path(args.work) / "riverside.msh"),
    )
    domain.set_name("riverside")
    domain.set_datadir(str(args.work))
    domain.set_flow_algorithm("DE1")
    # quantity functions get coordinates relative to the mesh's geo-reference (lower-left corner)
    x0 = domain.geo_reference.get_xllcorner()
    y0 = domain.geo_reference.get_yllcorner()
    domain.set_quantity("elevation", lambda x, y: geo.bed(x + x0, y + y0), location="centroids")
    domain.set_quantity("friction", geo.MANNING_N, location="centroids")
    domain.set_quantity("stage", 0.0, location="centroids")
    # start the canal in uniform (normal) flow, the rest at rest: Manning with one energy slope S
    # across the section, u(y) = h^(2/3) S^(1/2) / n (Chow 1959, eq. 5-6), S set by
    # Q = S^(1/2) / n * integral h^(5/3) dy; the lateral profile then needs no spin-up
    ys = np.linspace(-geo.CANAL_HALF_WIDTH, geo.CANAL_HALF_WIDTH, 2001)
    hs = -geo.bed(np.full_like(ys, -1.0), ys)
    k_s = geo.Q_CANAL / np.trapezoid(hs ** (5.0 / 3.0), ys)  # = S^(1/2) / n

    def canal_momentum(x, y):
        h = -geo.bed(x + x0, y + y0)
        return np.where(x + x0 < 0.0, k_s * h ** (5.0 / 3.0), 0.0)

    domain.set_quantity("xmomentum", canal_momentum, location="centroids")
    wall = anuga.Reflective_boundary(domain)
    outflow = anuga.Transmissive_n_momentum_zero_t_momentum_set_stage_boundary(
        domain, function=lambda t: 0.0
    )
    tags = {tag: wall for tag in domain.get_boundary_tags()}
    tags["outflow"] = outflow
    domain.set_boundary(tags)
    # the canal inflow in five strips across the section, each carrying its share of the
    # normal-flow discharge (q ~ h^(5/3)), so that the lateral profile enters in equilibrium
    # (ANUGA has no lateral mixing to build it within the canal's 200 m)
    edges = np.linspace(-12.4, 12.4, 6)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (ys >= a) & (ys <= b)
        q = k_s * np.trapezoid(hs[sel] ** (5.0 / 3.0), ys[sel])
        u = q / np.trapezoid(hs[sel], ys[sel])  # the strip's mean normal-flow velocity
        line = [[-195.0, a + 0.05], [-195.0, b - 0.05]]
        anuga.Inlet_operator(domain, line, Q=float(q), velocity=[float(u), 0.0])
    anuga.Inlet_operator(domain, [[60.1, 195.0], [119.9, 195.0]], Q=geo.Q_RIVER)
    return domain


def hecras_mesh(domain) -> tuple[Mesh, np.ndarray, np.ndarray, np.ndarray]:
    """Faces of the triangle mesh; also (triangle, edge) of column 0 and 1 of every face (-1: none)
    and the boundary tag of every face ('' inside)."""
    nodes = domain.get_nodes(absolute=True)
    tris = np.asarray(domain.triangles)
    neigh = np.asarray(domain.neighbours)
    neigh_edge = np.asarray(domain.neighbour_edges)
    cent = domain.get_centroid_coordinates(absolute=True)
    n = tris.shape[0]
    faces, side0, side1, tag = [], [], [], []
    for k in range(n):
        for e in range(3):
            j = int(neigh[k, e])
            if 0 <= j < k:
                continue  # already added from j
            # edge e is opposite vertex e; triangles are counter-clockwise, so (B - A) turned
            # clockwise is the outward normal of triangle k (HEC-RAS: from column 0 to column 1)
            a, b = int(tris[k, (e + 1) % 3]), int(tris[k, (e + 2) % 3])
            faces.append((a, b))
            side0.append((k, e))
            side1.append((j, int(neigh_edge[k, e])) if j >= 0 else (-1, -1))
            tag.append("" if j >= 0 else domain.boundary.get((k, e), "wall"))
    ffp = np.array(faces, dtype=np.int64)
    s0 = np.array(side0, dtype=np.int64)
    s1 = np.array(side1, dtype=np.int64)
    fc = np.column_stack([s0[:, 0], s1[:, 0]])
    ghost = fc[:, 1] < 0
    fc[ghost, 1] = n + np.arange(int(ghost.sum()))
    mesh = Mesh(cell_xy=np.asarray(cent), facepoint_xy=nodes, face_facepoints=ffp, face_cells=fc)
    return mesh, s0, s1, np.array(tag)


def snapshot(domain) -> dict[str, np.ndarray]:
    """Centroid stage and velocity, edge velocities (one output time)."""
    q = domain.quantities
    stage_c = q["stage"].centroid_values.copy()
    h_c = stage_c - q["elevation"].centroid_values
    h_e = q["stage"].edge_values - q["elevation"].edge_values
    out = {"stage": stage_c}
    for name, key in (("u", "xmomentum"), ("v", "ymomentum")):
        mc = q[key].centroid_values
        me = q[key].edge_values
        out[name] = np.where(h_c > MIN_DEPTH, mc / np.maximum(h_c, MIN_DEPTH), 0.0)
        out[name + "_e"] = np.where(h_e > MIN_DEPTH, me / np.maximum(h_e, MIN_DEPTH), 0.0)
    return out


def face_velocity(mesh: Mesh, s0: np.ndarray, s1: np.ndarray, tag: np.ndarray, snap) -> np.ndarray:
    nrm, _ = mesh.normals()
    inner = s1[:, 0] >= 0
    u = snap["u_e"][s0[:, 0], s0[:, 1]]
    v = snap["v_e"][s0[:, 0], s0[:, 1]]
    j, e = np.where(inner, s1[:, 0], 0), np.where(inner, s1[:, 1], 0)
    u = np.where(inner, 0.5 * (u + snap["u_e"][j, e]), u)
    v = np.where(inner, 0.5 * (v + snap["v_e"][j, e]), v)
    fv = nrm[:, 0] * u + nrm[:, 1] * v
    closed = np.isin(tag, WALL_TAGS)
    return np.where(closed, 0.0, fv)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--final", type=float, default=800.0, help="s of simulated time")
    p.add_argument("--spinup", type=float, default=500.0, help="s before the first export")
    p.add_argument("--every", type=float, default=50.0, help="s between exported outputs")
    p.add_argument("--area-basin", type=float, default=60.0, help="max triangle area, m^2")
    p.add_argument("--area-canal", type=float, default=2.0)
    p.add_argument("--area-bridge", type=float, default=0.6)
    p.add_argument("--work", default="/tmp/riverside_anuga", help="scratch dir (sww, mesh)")
    p.add_argument("--out", default=str(OUT))
    args = p.parse_args(argv)
    Path(args.work).mkdir(parents=True, exist_ok=True)
    import anuga

    t0 = time.perf_counter()
    domain = make_domain(args)
    mesh, s0, s1, tag = hecras_mesh(domain)
    print(f"anuga {anuga.__version__}: {mesh.n_cells} triangles, {len(tag)} faces")
    times, snaps = [], []
    for t in domain.evolve(yieldstep=args.every, finaltime=args.final):
        if t >= args.spinup - 1e-9:
            snaps.append(snapshot(domain))
            times.append(t)
            s = snaps[-1]
            print(f"t={t:6.0f} s  max speed {np.hypot(s['u'], s['v']).max():.2f} m/s", flush=True)
    elapsed = time.perf_counter() - t0
    bed = domain.quantities["elevation"].centroid_values.copy()
    area = AreaData(
        name="Riverside",
        mesh=mesh,
        water_surface=np.array([s["stage"] for s in snaps]),
        bed=bed,
        face_velocity=np.array([face_velocity(mesh, s0, s1, tag, s) for s in snaps]),
        cell_velocity=np.array([np.column_stack([s["u"], s["v"]]) for s in snaps]),
    )
    rel = np.asarray(times) - times[0]
    write_plan(args.out, areas=[area], times=rel, units="SI", start=datetime(2024, 5, 6, 12, 0))
    print(f"wrote {args.out}: {len(times)} outputs; solver + export {elapsed:.0f} s wall")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
