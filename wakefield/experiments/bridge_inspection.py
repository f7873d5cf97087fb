"""``bridge-inspection`` (seed Sec. 5.5, Fig. 12): photo points around the pillars.

The scenario's first boat visits its waypoints (the photo points) with its on-board controller
under fast current and wind, among the scenario's obstacles (the pillars).  A photo point counts
as reached when the boat passes within ``photo_radius`` (default: the controller's acceptance
radius) of it; collisions are the engine's contact events (one per contact episode, named by
obstacle).  The figure shows the planned path (dashed), the track coloured by speed, the photo
points (green reached, red missed) and the collisions (C1, C2, ... as in the seed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.experiments.common import (
    all_done,
    default_scenario,
    draw_current,
    draw_obstacles,
    entries_for,
    panel_grid,
    pyplot,
    run_trace,
    scenario_with,
    speed_map,
    track_stats,
    waypoints_passed,
    write_results,
)

NAME = "bridge-inspection"
DEFAULT_BOATS = ("differential", "rudder", "airboat")  # the sailboat cannot tack among pillars
DT = 0.005  # s: contacts with the pillars


def scenario_path() -> Path:
    return default_scenario("exp_bridge_inspection.yaml", "site_bridge.yaml")


def run(
    out: Path,
    *,
    boats: Sequence[str] | None = None,
    scenario: str | Path | None = None,
    seed: int | None = None,
    duration: float | None = None,
    dt: float = DT,
    photo_radius: float | None = None,
) -> dict[str, Any]:
    """Run the inspection per boat type; write ``bridge_inspection.png`` and ``results.json``."""
    boats = list(boats or DEFAULT_BOATS)
    base = scenario_with(scenario or scenario_path(), seed=seed, duration=duration,
                         physics={"dt": dt})  # fmt: skip
    e0 = base.scenario.boats[0]
    pts = np.asarray(e0.controller.waypoints, dtype=float)
    rad = float(photo_radius if photo_radius is not None else e0.controller.acceptance_radius)
    res: dict[str, Any] = {}
    runs = {}
    for bt in boats:
        loaded = scenario_with(base, boats=entries_for(base, bt)[:1])
        tr = run_trace(loaded, stop=all_done)[e0.id]
        runs[bt] = tr
        xy = tr.xy
        dmin = np.min(np.hypot(xy[:, None, 0] - pts[None, :, 0], xy[:, None, 1] - pts[None, :, 1]),
                      axis=0)  # fmt: skip
        cols = tr.collisions()
        # in order, by the acceptance circles or by the controller's own waypoint events
        n_ev = len({e["index"] for e in tr.events if e.get("type") == "waypoint"})
        passed = max(waypoints_passed(tr, pts, e0.controller.acceptance_radius), n_ev)
        st = track_stats(tr)
        res[bt] = {
            "photo_points": len(pts),
            "photo_points_reached": int(np.sum(dmin <= rad)),
            "reached": [bool(x) for x in dmin <= rad],
            "closest_approach_m": dmin.tolist(),
            "collisions": len(cols),
            "collision_events": [
                {k: c[k] for k in ("t", "obstacle", "position", "normal_speed") if k in c}
                for c in cols
            ],
            "waypoints_passed_in_order": passed,
            "mission_complete": passed == len(pts),
            **{k: st[k] for k in ("time_s", "distance_m", "mean_speed_mps", "peak_speed_mps")},
        }
    plt = pyplot()
    xs = [x for tr in runs.values() for x in tr.x] + list(pts[:, 0])
    ys = [y for tr in runs.values() for y in tr.y] + list(pts[:, 1])
    ext = [min(xs) - 6, max(xs) + 6, min(ys) - 6, max(ys) + 6]
    fig, axes = panel_grid(len(boats), ext)
    vmax = max(max(tr.sog) for tr in runs.values())
    lc = None
    for ax, bt in zip(axes, boats, strict=True):
        draw_current(ax, base, ext)
        draw_obstacles(ax, base)
        tr = runs[bt]
        s0 = e0.start
        ax.plot([s0.x, *pts[:, 0]], [s0.y, *pts[:, 1]], "--", color="0.3", lw=1, label="planned")
        lc = speed_map(ax, tr, vmax=vmax, lw=2.0)
        ok = np.asarray(res[bt]["reached"])
        ax.plot(pts[ok, 0], pts[ok, 1], "o", color="green", ms=6, label="photo point reached")
        ax.plot(pts[~ok, 0], pts[~ok, 1], "o", color="red", ms=6, label="photo point missed")
        for i, c in enumerate(res[bt]["collision_events"]):
            ax.annotate(f"C{i + 1}", c["position"][:2], color="red", fontsize=9, weight="bold")
        r = res[bt]
        ax.set_title(f"{bt}: {r['photo_points_reached']}/{r['photo_points']} photo points, "
                     f"{r['collisions']} collisions", fontsize=9)  # fmt: skip
        ax.set_xlim(ext[:2])
        ax.set_ylim(ext[2:])
        ax.set_aspect("equal")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        ax.legend(fontsize=7, loc="lower left")
    if lc is not None:
        fig.colorbar(lc, ax=list(axes), label="speed over ground (m/s)", shrink=0.8)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "bridge_inspection.png", dpi=110)
    plt.close(fig)
    write_results(out, NAME, base, res, boats=boats, figure="bridge_inspection.png",
                  photo_radius_m=rad, photo_points=pts.tolist())  # fmt: skip
    return res
