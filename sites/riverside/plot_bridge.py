"""Plot the current and the wind around the Riverside bridge from the shipped files.

    python sites/riverside/plot_bridge.py [--out docs/img/site_bridge.png]

Samples both fields through the scenario readers (``type: hecras`` and ``type: vtu``) on a
grid around the bridge: current speed (depth-averaged) and wind speed at 2 m.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from wakefield.fields.registry import BuildContext, build_field

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
WIND_SPEC = {
    "type": "vtu",
    "path": "wind.vtu",
    "reference_speed": 5.0,
    "reference_direction_from_deg": 270.0,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(REPO / "docs" / "img" / "site_bridge.png"))
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ctx = BuildContext(base_dir=HERE, seed=0, source_file="plot_bridge.py")
    water = build_field(
        "water",
        [{"type": "hecras", "file": "riverside.p01.hdf", "origin_projected": [0.0, 0.0]}],
        ctx,
    )
    wind = build_field("wind", [WIND_SPEC], ctx)
    x = np.linspace(-130.0, -70.0, 241)
    y = np.linspace(-16.0, 16.0, 129)
    X, Y = np.meshgrid(x, y)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    sw = water.sample(pts, 0.0)
    cur = np.where(sw["inside"], np.linalg.norm(sw["velocity"], axis=1), np.nan).reshape(X.shape)
    pts[:, 2] = 2.0
    wv = wind.sample(pts, 0.0)["velocity"]
    wsp = np.linalg.norm(wv, axis=1).reshape(X.shape)
    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True)
    for ax, val, label in (
        (axes[0], cur, "current speed (m/s)"),
        (axes[1], wsp, "wind at 2 m (m/s)"),
    ):
        im = ax.pcolormesh(X, Y, val, shading="auto", cmap="viridis")
        fig.colorbar(im, ax=ax, label=label)
        for cx, cy in ((-100.0, -5.0), (-100.0, 5.0)):
            ax.add_patch(plt.Circle((cx, cy), 0.75, color="w", fill=False, lw=1.5))
        ax.axhline(12.5, color="k", lw=0.8)
        ax.axhline(-12.5, color="k", lw=0.8)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
    s = (slice(None, None, 8), slice(None, None, 8))
    axes[0].quiver(X[s], Y[s], sw["velocity"][:, 0].reshape(X.shape)[s],
                   sw["velocity"][:, 1].reshape(X.shape)[s], color="w", scale=30)  # fmt: skip
    axes[0].set_title("Riverside bridge: ANUGA current (riverside.p01.hdf), pillars in white")
    axes[1].set_title("OpenFOAM wind (wind.vtu), 5 m/s at 10 m from the west; deck x -103..-97")
    axes[1].set_xlabel("x (m)")
    fig.savefig(args.out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
