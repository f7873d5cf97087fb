"""Points per second of a batched water-field query: in-process and over Zenoh across processes.

    python benchmarks/bench_water.py [--cells 20000] [--seconds 1.0] [--no-zenoh]

The field is a synthetic HEC-RAS plan (a river reach of rectangular cells with an island, face
velocities only, 13 outputs) plus turbulence, written to a temporary folder; with
``WAKEFIELD_DATA`` set, the real Bald Eagle Creek plan and the ROMS test files are measured
in-process too.  Every HEC-RAS figure for 1e4-1e6 points is printed next to a plain scipy
baseline computed in the same run on the same points: ``cKDTree`` nearest cell centre, then that
cell's velocity linearly in time (less than the field does: no triangles, no wet/dry rule), as a
ratio field / baseline.  One BLAS thread, as in the services.  The first call's numba compile (or
cache load) time is printed.  ``--boats`` prints what the field queries of a physics with 100
boats cost per field step.  The Zenoh figures start ``python -m wakefield serve water
SCENARIO.yaml`` as a child process listening on a loopback port and query it from this one.
Prints figures only (no pass/fail); figures on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wakefield.config.scenario import load_scenario
from wakefield.errors import ServiceError
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.water.hecras_write import area_from_functions, rect_mesh, write_plan
from wakefield.keys import Keys
from wakefield.run import free_port
from wakefield.transport import RemoteField, open_session, zenoh_config

SIZES = (1, 1_000, 100_000)
BIG = (10_000, 100_000, 1_000_000)
REPO = Path(__file__).resolve().parents[1]


def write_site(folder: Path, cells: int) -> Path:
    """A 2:1 reach of about ``cells`` cells of 5 m, with an island; returns the scenario file."""
    ny = max(4, int(np.sqrt(cells / 2)))
    nx = 2 * ny
    w, h = nx * 5.0, ny * 5.0
    mesh = rect_mesh(
        nx, ny, 5.0, 5.0, keep=lambda x, y: (x - w / 2) ** 2 + (y - h / 2) ** 2 > (h / 6) ** 2
    )
    times = np.arange(13) * 600.0

    def vel(x, y, t):
        return 0.8 * np.sin(np.pi * y / h) * (1 + 0.1 * np.sin(t / 3600)), 0.05 * np.cos(x / 40)

    area = area_from_functions(
        "reach",
        mesh,
        times,
        velocity=vel,
        water_surface=lambda x, y, t: 5.0 + 0 * x,
        bed=lambda x, y: 1.0 + 0 * x,
    )
    write_plan(folder / "site.p01.hdf", areas=[area], times=times, cell_velocity=False)
    scn = folder / "bench_water.yaml"
    scn.write_text(
        "name: bench-water\nworld: benchwater\nseed: 1\nfields:\n  water:\n"
        "    - {type: hecras, file: site.p01.hdf, origin_projected: [0, 0], loop: true}\n"
        "    - {type: turbulence, std: 0.05, length_scale: 20}\n"
    )
    return scn


def points_in(bounds, n: int, seed: int = 0) -> np.ndarray:
    (x0, y0, _), (x1, y1, _) = bounds
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), np.zeros(n)])


def rate(sample, pts: np.ndarray, seconds: float, cpu: bool = False):
    """(points per second, median ms per query) over about ``seconds`` of repeated queries;
    with ``cpu`` also the points per second of this process's CPU time (``time.process_time``:
    what one core does, less the time the shared machine gave to other jobs)."""
    sample(pts, 0.0)  # warm up
    times, cpus = [], []
    t_end = time.perf_counter() + seconds
    t = 0.0
    while time.perf_counter() < t_end or len(times) < 3:
        t0 = time.perf_counter()
        c0 = time.process_time()
        sample(pts, t)
        cpus.append(time.process_time() - c0)
        times.append(time.perf_counter() - t0)
        t += 0.05
    med = float(np.median(times))
    if cpu:
        return pts.shape[0] / med, med * 1e3, pts.shape[0] / max(float(np.median(cpus)), 1e-9)
    return pts.shape[0] / med, med * 1e3


def report(label: str, sample, bounds, seconds: float, sizes=SIZES) -> None:
    for n in sizes:
        pps, ms = rate(sample, points_in(bounds, n, seed=n), seconds)
        print(f"{label:<34} {n:>8} points  {pps:>12,.0f} points/s  {ms:>9.3f} ms/query")


def kdtree_baseline(hec):
    """The plain scipy baseline: nearest cell centre (cKDTree), its velocity linear in time."""
    from scipy.spatial import cKDTree

    xy = np.concatenate([g.xy for g in hec._grids])
    vel = np.concatenate([g.velocity for g in hec._grids], axis=1)  # (nt, n, 2)
    tree = cKDTree(xy)

    def sample(pts: np.ndarray, t: float) -> np.ndarray:
        k0, k1, w = hec.bracket(t)
        _, i = tree.query(pts[:, :2])
        return (1 - w) * vel[k0, i] + w * vel[k1, i]

    return sample


def compare(label: str, hec, seconds: float) -> None:
    """Field vs the cKDTree baseline on the same points, 1e4-1e6 points."""
    base = kdtree_baseline(hec)
    b = hec.info().bounds
    for n in BIG:
        pts = points_in(b, n, seed=n)
        secs = max(seconds, 0.3) if n < 1_000_000 else seconds
        f_pps, f_ms, f_cpu = rate(hec.sample, pts, secs, cpu=True)
        b_pps, _ = rate(base, pts, secs)
        print(
            f"{label:<34} {n:>8} points  {f_pps:>11,.0f} points/s ({f_cpu:>11,.0f} per CPU s)"
            f"  {f_ms:>8.2f} ms/query   scipy cKDTree {b_pps:>11,.0f} points/s"
            f"   ratio {f_pps / b_pps:5.2f}"
        )
    # the same number of points as the smallest batch, in the first quarter of the x range: what
    # the scatter of a batch over the whole mesh costs in cache misses
    n = BIG[0]
    (x0, y0, _), (x1, y1, _) = b
    pts = points_in(((x0, y0, 0.0), (x0 + 0.25 * (x1 - x0), y1, 0.0)), n, seed=n)
    f_pps, f_ms, f_cpu = rate(hec.sample, pts, max(seconds, 0.3), cpu=True)
    print(
        f"{label + ', x in first quarter':<34} {n:>8} points  {f_pps:>11,.0f} points/s"
        f" ({f_cpu:>11,.0f} per CPU s)  {f_ms:>8.2f} ms/query"
    )


def boat_points(n_boats: int, bounds, seed: int = 0) -> dict[str, np.ndarray]:
    """The points the physics asks per field step for ``n_boats`` boats of
    boats/differential.yaml (``services/physics/engine.py`` ``field_points``): waves at the
    buoyancy element columns and the thrusters (z = 0), water at the hull's underwater point
    and each water foil, wind at the hull's above-water point and each air foil.  Boats sit at
    random places and headings inside ``bounds``."""
    from wakefield.config.boat import load_boat

    boat = load_boat(REPO / "boats" / "differential.yaml")
    h = boat.hull
    water_foils = sum(
        1 for f in boat.foils if (f.fluid or ("air" if f.kind == "sail" else "water")) == "water"
    )
    air_foils = len(boat.foils) - water_foils
    rng = np.random.default_rng(seed)
    (x0, y0, _), (x1, y1, _) = bounds
    gx, gy = np.meshgrid(
        (np.arange(h.nx) + 0.5) / h.nx * h.length - h.length / 2,
        (np.arange(h.ny) + 0.5) / h.ny * h.beam - h.beam / 2,
    )
    body = np.vstack(
        [np.column_stack([gx.ravel(), gy.ravel()]), [t.position[:2] for t in boat.thrusters]]
    )
    waves, water, wind = [], [], []
    for _ in range(n_boats):
        c = rng.uniform([x0, y0], [x1, y1])
        psi = rng.uniform(0, 2 * np.pi)
        R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
        waves.append(np.column_stack([body @ R.T + c, np.zeros(len(body))]))
        water.append(np.tile([*c, -0.0135], (1 + water_foils, 1)))
        wind.append(np.tile([*c, 0.09], (1 + air_foils, 1)))
    return {"waves": np.vstack(waves), "water": np.vstack(water), "wind": np.vstack(wind)}


def boats_line(label: str, fields: dict, bounds, n_boats: int = 100, rate_hz: float = 20.0):
    """What the three batched queries of one field step cost for ``n_boats`` boats."""
    pts = boat_points(n_boats, bounds)
    cost, cpu = {}, {}
    for kind, f in fields.items():
        f.sample(pts[kind], 0.0)  # warm up (compile or cache load)
        times, cpus = [], []
        for k in range(60):
            t0 = time.perf_counter()
            c0 = time.process_time()
            f.sample(pts[kind], 0.05 * k)
            cpus.append(time.process_time() - c0)
            times.append(time.perf_counter() - t0)
        cost[kind] = float(np.median(times)) * 1e3
        cpu[kind] = float(np.median(cpus)) * 1e3
    total, total_cpu = sum(cost.values()), sum(cpu.values())
    budget = 1e3 / rate_hz
    parts = ", ".join(f"{k} {len(pts[k])} pts {v:.3f} ms" for k, v in cost.items())
    print(
        f"{label}: {n_boats} boats, one field step: {parts}; total {total:.2f} ms = "
        f"{100 * total / budget:.1f} % of the {budget:.0f} ms step at {rate_hz:g} Hz "
        f"(CPU time {total_cpu:.2f} ms = {100 * total_cpu / budget:.1f} %)"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=20_000, help="cells of the synthetic reach")
    ap.add_argument("--seconds", type=float, default=1.0, help="measuring time per figure")
    ap.add_argument("--no-zenoh", action="store_true", help="in-process figures only")
    ap.add_argument("--boats", action="store_true", help="only the 100-boat field-step figures")
    ns = ap.parse_args()
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)
    print(
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} when starting (a shared "
        "machine: wall-clock figures fall as the load rises; the ratios are of one run)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        scn = write_site(Path(tmp), ns.cells)
        loaded = load_scenario(scn)
        ctx = BuildContext(base_dir=loaded.base_dir, seed=1, source_file=str(scn))
        t0 = time.perf_counter()
        field = build_field("water", loaded.scenario.fields["water"], ctx)
        build_s = time.perf_counter() - t0
        info = field.info()
        cells = info.extra["parts"][0]["extra"]["areas"][0]["cells"]
        print(f"synthetic reach: {cells} cells, built in {build_s:.2f} s (read + triangulate)")
        hec = field.parts[0]
        from wakefield.fields.mesh import layered_sample

        how = "loaded from numba's cache" if layered_sample.stats.cache_hits else "compiled"
        print(
            f"kernels {how} while building (in the build time above; a cold compile: run with "
            "NUMBA_CACHE_DIR=$(mktemp -d))"
        )
        data = os.environ.get("WAKEFIELD_DATA")
        d = Path(data) / "hecras" if data else None
        be = None
        if d and (d / "BaldEagleDamBrk.p18.hdf").is_file():
            spec = {
                "type": "hecras",
                "file": "BaldEagleDamBrk.p18.hdf",
                "results_file": "BaldEagleDamBrk.p18.timeseries.hdf",
            }
            be = build_field("water", [spec], BuildContext(base_dir=d, seed=0))
        demo_boats(hec, be)
        if ns.boats:
            return 0
        compare("in-process (hecras, synthetic reach)", hec, ns.seconds)
        if be is not None:
            compare("in-process (Bald Eagle, 4425 cells)", be, ns.seconds)
        report("in-process (hecras + turbulence)", field.sample, info.bounds, ns.seconds)
        report("in-process (hecras only)", hec.sample, info.bounds, ns.seconds)
        roms = Path(data) / "netcdf" / "roms_xroms" if data else None
        if roms and (roms / "ocean_his_0001.nc").is_file():
            spec = {"type": "roms", "files": "ocean_his_000*.nc"}
            ro = build_field("water", [spec], BuildContext(base_dir=roms, seed=0))
            b = ro.info().bounds
            report("in-process (ROMS 9x14x3, 4 outputs)", ro.sample, b, ns.seconds, BIG[:2])
        if ns.no_zenoh:
            return 0
        port = free_port()
        env = {**os.environ, "WAKEFIELD_ZENOH_LISTEN": f"tcp/127.0.0.1:{port}"}
        env.pop("WAKEFIELD_ZENOH_CONNECT", None)
        argv = [sys.executable, "-m", "wakefield", "serve", "water", str(scn)]
        log = open(Path(tmp) / "service.log", "wb")  # a file, not a pipe nobody drains
        proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            with open_session(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"])) as session:
                remote = RemoteField(session, "water", keys=Keys("benchwater"), timeout=10)
                deadline = time.monotonic() + 60
                while True:
                    try:
                        remote.info()
                        break
                    except ServiceError:
                        if proc.poll() is not None or time.monotonic() > deadline:
                            err = (Path(tmp) / "service.log").read_text()
                            print(f"water service did not start:\n{err}")
                            return 1
                        time.sleep(0.2)
                report("zenoh, other process", remote.sample, info.bounds, ns.seconds)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
            log.close()
    return 0


def demo_boats(hec, bald_eagle) -> None:
    """The 100-boat field step for the demo's fields, and with HEC-RAS water instead."""
    from wakefield.config.scenario import load_scenario
    from wakefield.fields.registry import scenario_field

    demo = load_scenario(REPO / "scenarios" / "demo.yaml")
    fields = {k: scenario_field(demo, k) for k in ("waves", "water", "wind")}
    box = [[-50.0, -25.0, 0.0], [250.0, 25.0, 0.0]]  # the demo's river reach
    boats_line("demo.yaml (channel, profile + gusts, JONSWAP 192 comp.)", fields, box)
    for name, w in (("synthetic 19k-cell reach", hec), ("Bald Eagle Creek", bald_eagle)):
        if w is None:
            continue
        f = {**fields, "water": w}
        b = w.info().bounds
        boats_line(f"demo.yaml with HEC-RAS water ({name})", f, b)


if __name__ == "__main__":
    raise SystemExit(main())
