"""Points per second of a batched water-field query: in-process and over Zenoh across processes.

    python benchmarks/bench_water.py [--cells 20000] [--seconds 1.0] [--no-zenoh]

The field is a synthetic HEC-RAS plan (a river reach of rectangular cells with an island, face
velocities only, 13 outputs) plus turbulence, written to a temporary folder; with
``WAKEFIELD_DATA`` set, the real Bald Eagle Creek plan is measured in-process too.  The Zenoh
figures start ``python -m wakefield serve water SCENARIO.yaml`` as a child process listening on
a loopback port and query it from this one.  Prints figures only (no pass/fail).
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


def rate(sample, pts: np.ndarray, seconds: float) -> tuple[float, float]:
    """(points per second, median ms per query) over about ``seconds`` of repeated queries."""
    sample(pts, 0.0)  # warm up
    times = []
    t_end = time.perf_counter() + seconds
    t = 0.0
    while time.perf_counter() < t_end or len(times) < 3:
        t0 = time.perf_counter()
        sample(pts, t)
        times.append(time.perf_counter() - t0)
        t += 0.05
    med = float(np.median(times))
    return pts.shape[0] / med, med * 1e3


def report(label: str, sample, bounds, seconds: float) -> None:
    for n in SIZES:
        pps, ms = rate(sample, points_in(bounds, n, seed=n), seconds)
        print(f"{label:<34} {n:>8} points  {pps:>12,.0f} points/s  {ms:>9.3f} ms/query")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=20_000, help="cells of the synthetic reach")
    ap.add_argument("--seconds", type=float, default=1.0, help="measuring time per figure")
    ap.add_argument("--no-zenoh", action="store_true", help="in-process figures only")
    ns = ap.parse_args()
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
        report("in-process (hecras + turbulence)", field.sample, info.bounds, ns.seconds)
        hec = field.parts[0]
        report("in-process (hecras only)", hec.sample, info.bounds, ns.seconds)
        data = os.environ.get("WAKEFIELD_DATA")
        d = Path(data) / "hecras" if data else None
        if d and (d / "BaldEagleDamBrk.p18.hdf").is_file():
            spec = {
                "type": "hecras",
                "file": "BaldEagleDamBrk.p18.hdf",
                "results_file": "BaldEagleDamBrk.p18.timeseries.hdf",
            }
            be = build_field("water", [spec], BuildContext(base_dir=d, seed=0))
            report("in-process (Bald Eagle, 4425 cells)", be.sample, be.info().bounds, ns.seconds)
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


if __name__ == "__main__":
    raise SystemExit(main())
