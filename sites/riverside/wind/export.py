"""Export the Riverside OpenFOAM run to the shipped VTU file, ``sites/riverside/wind.vtu``.

    python sites/riverside/wind/export.py [CASE_DIR] [--zmax 16] [--out FILE]

Reads the latest time of the case (``U`` and the cell centres ``C`` written by
``postProcess -func writeCellCentres``) with the wind package's OpenFOAM reader (foamlib), and
writes point data ``U`` at the cell centres with the wind package's VTU writer (meshio).

The blockMesh grid is rectilinear and the obstacles are cells cut out of it, so the export puts
the cell centres back on the full grid: the cut-out (solid) cells get U = 0, which lets readers
use trilinear grid interpolation and makes the wind vanish inside the bridge deck, pillars and
buildings.  Only the layers up to ``--zmax`` are kept (boats, bridge and buildings are below
15 m), and a layer at z = 0 repeats the first cell layer (the wind is held constant below the
first cell centre, 0.25 m) so that points on the water surface are inside the data.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from wakefield.fields.wind.readers import read_openfoam, write_vtu

HERE = Path(__file__).resolve().parent
OUT = HERE.parent / "wind.vtu"


def full_grid(points: np.ndarray, values: np.ndarray, zmax: float) -> tuple[np.ndarray, ...]:
    """Cell centres and velocities on the full rectilinear grid (missing cells: U = 0)."""
    tol = 1e-6
    axes = [np.unique(np.round(points[:, k] / tol).astype(np.int64)) * tol for k in range(3)]
    axes[2] = axes[2][axes[2] <= zmax + tol]
    shape = tuple(a.size for a in axes)
    keep = points[:, 2] <= zmax + tol
    idx = [np.searchsorted(axes[k], points[keep, k] - tol) for k in range(3)]
    grid = np.zeros((*shape, 3))
    filled = np.zeros(shape, dtype=bool)
    grid[idx[0], idx[1], idx[2]] = values[keep]
    filled[idx[0], idx[1], idx[2]] = True
    # the ground layer z = 0 takes the first cell layer's values
    z = np.concatenate([[0.0], axes[2]])
    grid = np.concatenate([grid[:, :, :1], grid], axis=2)
    filled = np.concatenate([filled[:, :, :1], filled], axis=2)
    X, Y, Z = np.meshgrid(axes[0], axes[1], z, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    return pts, grid.reshape(-1, 3), filled.ravel()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case", nargs="?", default="/tmp/riverside_wind", help="OpenFOAM case dir")
    p.add_argument("--zmax", type=float, default=16.0, help="highest cell layer kept, m")
    p.add_argument("--out", default=str(OUT))
    args = p.parse_args(argv)
    data = read_openfoam(args.case, field="U", times="latest")
    pts, vel, filled = full_grid(data.points, data.values[-1], args.zmax)
    write_vtu(args.out, pts, vel)
    speed = np.linalg.norm(vel, axis=1)
    print(
        f"read {data.points.shape[0]} cells at t = {data.times[-1]:g}; wrote {args.out}:"
        f" {pts.shape[0]} points ({int((~filled).sum())} solid), max speed {speed.max():.2f} m/s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
