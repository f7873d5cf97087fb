"""Points per second of batched wind queries, in-process and over Zenoh.

    python benchmarks/bench_wind.py [--repeat 3] [--no-zenoh] [--sizes 1,100,10000,100000]

Fields: a boundary-layer profile plus frozen Kaimal gusts (analytic), a CFD field on a regular
grid (trilinear) and one on scattered points (Delaunay), each with far-field fallback.  The CFD
fields are also printed against a plain scipy baseline computed in the same run on the same
points: ``RegularGridInterpolator`` on the grid, ``LinearNDInterpolator`` (its triangulation
built beforehand) on the scattered points, each on one snapshot (less than the field does: no
time interpolation, placement or far field), as a ratio field / baseline.  One BLAS thread, as in
the services.  The Zenoh figures start ``python -m wakefield serve wind SCENARIO.yaml`` as a child
process listening on a loopback port and query it through ``RemoteField`` (the wire cost: encode,
Zenoh, decode).  Kept short by default: the machine is shared and its figures are noisy.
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
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from wakefield.fields.registry import BuildContext, build_field  # noqa: E402
from wakefield.fields.wind import write_paraview_csv, write_vtu  # noqa: E402

REF = {"reference_speed": 8.0, "reference_direction_from_deg": 270.0}


def _make_data(tmp: Path) -> dict[str, list[dict]]:
    x, y, z = np.meshgrid(
        np.linspace(-150, 150, 61), np.linspace(-100, 100, 41), np.linspace(0, 40, 21)
    )
    grid = np.column_stack([x.ravel(), y.ravel(), z.ravel()])  # 52 521 points
    u = np.column_stack([8 + 0.01 * grid[:, 1], 0.02 * grid[:, 0], 0.001 * grid[:, 2]])
    write_vtu(tmp / "grid.vtu", grid, u)
    scat = np.random.default_rng(1).uniform([-150, -100, 0], [150, 100, 40], (20_000, 3))
    us = np.column_stack([8 + 0.01 * scat[:, 1], 0.02 * scat[:, 0], 0.001 * scat[:, 2]])
    write_paraview_csv(tmp / "scattered.csv", scat, us)
    return {
        "profile+gusts": [
            {"type": "profile", "speed": 8.0, "direction_from_deg": 250.0},
            {"type": "gusts", "mean_speed": 8.0, "turbulence_intensity": 0.12, "frozen": True},
        ],
        "cfd grid 52k (trilinear)": [{"type": "vtu", "path": "grid.vtu", "speed": 10.0, **REF}],
        "cfd scattered 20k (Delaunay)": [
            {"type": "paraview_csv", "path": "scattered.csv", "speed": 10.0, **REF}
        ],
    }


def _queries(n: int) -> np.ndarray:
    return np.random.default_rng(n).uniform([-200, -120, 0], [200, 120, 40], (n, 3))


CPU: dict[tuple[int, int], float] = {}  # (id of the sample function, n) -> points per CPU s


def _rate(sample, n: int, repeat: int) -> float:
    """Points per second, best of ``repeat``; the points per second of this process's CPU time
    (``time.process_time``: one core's work, less what the shared machine gave to other jobs)
    are kept in ``CPU``."""
    pts = _queries(n)
    sample(pts, 0.5)  # warm-up (lazy set-up, connections)
    best = np.inf
    best_cpu = np.inf
    for r in range(repeat):
        t0 = time.perf_counter()
        c0 = time.process_time()
        sample(pts, 1.0 + 0.1 * r)
        best_cpu = min(best_cpu, time.process_time() - c0)
        best = min(best, time.perf_counter() - t0)
    CPU[(id(sample), n)] = n / max(best_cpu, 1e-9)
    return n / best


def _baselines(tmp: Path) -> dict[str, object]:
    """The plain scipy interpolators of the two CFD data sets (one snapshot each)."""
    from scipy.interpolate import LinearNDInterpolator, RegularGridInterpolator

    from wakefield.fields.wind import read_paraview_csv, read_vtu

    g = read_vtu(tmp / "grid.vtu")
    axes = [np.unique(g.points[:, k]) for k in range(3)]
    idx = [np.searchsorted(axes[k], g.points[:, k]) for k in range(3)]
    vals = np.zeros((*[a.size for a in axes], 3))
    vals[idx[0], idx[1], idx[2]] = g.values[0]
    rgi = RegularGridInterpolator(axes, vals, bounds_error=False, fill_value=0.0)
    c = read_paraview_csv(tmp / "scattered.csv")
    lnd = LinearNDInterpolator(c.points, c.values[0], fill_value=0.0)
    return {
        "cfd grid 52k (trilinear)": lambda p, t: rgi(p),
        "cfd scattered 20k (Delaunay)": lambda p, t: lnd(p),
    }


def _print_row(name: str, sizes: list[int], rates: list[float]) -> None:
    cells = "".join(f"{r:>14,.0f}" if np.isfinite(r) else f"{'-':>14}" for r in rates)
    print(f"{name:<44}{cells}")


def _header(title: str, sizes: list[int]) -> None:
    print(f"\n{title} (points/s, best of the repeats)")
    print(f"{'field':<44}" + "".join(f"{'N=' + format(n, ','):>14}" for n in sizes))


def _bench_zenoh(tmp: Path, specs: list[dict], sizes: list[int], repeat: int, name: str) -> None:
    from wakefield.keys import Keys
    from wakefield.run import free_port
    from wakefield.transport import RemoteField, open_session, zenoh_config
    from wakefield.transport.fields import MAX_QUERY_POINTS

    scen = tmp / f"scen_{abs(hash(name))}.yaml"
    scen.write_text(
        yaml.safe_dump({"name": "bench-wind", "world": "benchwind", "fields": {"wind": specs}})
    )
    ep = f"tcp/127.0.0.1:{free_port()}"
    env = {**os.environ, "WAKEFIELD_ZENOH_LISTEN": ep, "PYTHONPATH": str(REPO)}
    env.pop("WAKEFIELD_ZENOH_CONNECT", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "wakefield", "serve", "wind", str(scen)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        keys = Keys("benchwind")
        with open_session(zenoh_config(connect=[ep])) as session:
            deadline = time.monotonic() + 60
            while not list(session.liveliness().get(keys.alive("wind"), timeout=1.0)):
                if proc.poll() is not None or time.monotonic() > deadline:
                    print(f"{name}: the wind service did not start")
                    return
                time.sleep(0.2)
            remote = RemoteField(session, "wind", keys=keys, timeout=30)
            for _ in range(50):  # the queryable may reach us a moment after the token
                try:
                    remote.info()
                    break
                except Exception:
                    time.sleep(0.1)
            rates = [
                _rate(remote.sample, n, repeat) if n <= MAX_QUERY_POINTS else np.nan for n in sizes
            ]
            _print_row(name, sizes, rates)
            if max(sizes) > MAX_QUERY_POINTS:
                print(f"  (-: over the {MAX_QUERY_POINTS:,} points one query may hold)")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="1,100,10000,100000")
    ap.add_argument("--no-zenoh", action="store_true")
    ns = ap.parse_args()
    sizes = [int(s) for s in ns.sizes.split(",")]
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)
    print(
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} when starting (a shared "
        "machine: wall-clock figures fall as the load rises; the ratios are of one run)"
    )
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        cases = _make_data(tmp)
        ctx = BuildContext(base_dir=tmp, seed=1, source_file="bench", key_prefix="fields.wind")
        base = _baselines(tmp)
        _header("in-process", sizes)
        for name, specs in cases.items():
            t0 = time.perf_counter()
            field = build_field("wind", specs, ctx)
            setup = time.perf_counter() - t0
            t0 = time.perf_counter()
            field.sample(np.zeros((1, 3)), 0.0)
            first = time.perf_counter() - t0
            sample = field.sample
            rates = [_rate(sample, n, ns.repeat) for n in sizes]
            _print_row(f"{name} [build {setup:.2f} s, first {first:.2f} s]", sizes, rates)
            _print_row("  per CPU second", sizes, [CPU[(id(sample), n)] for n in sizes])
            if name in base:
                b = [_rate(base[name], n, ns.repeat) for n in sizes]
                _print_row("  scipy baseline (one snapshot)", sizes, b)
                ratio = "".join(f"{r / q:>13.1f}x" for r, q in zip(rates, b, strict=True))
                print(f"{'  ratio field / baseline':<44}{ratio}")
        if not ns.no_zenoh:
            _header("over Zenoh (wakefield serve wind, loopback TCP)", sizes)
            for name, specs in cases.items():
                _bench_zenoh(tmp, specs, sizes, ns.repeat, name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
