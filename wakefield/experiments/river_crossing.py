"""``river-crossing`` (seed Sec. 5.1, Fig. 8): from the narrow fast canal to the open water.

The scenario's first boat follows its waypoint mission with the current and the wind behind it;
the experiment swaps in each boat type and reports the distance travelled, the time, and the
mean and peak speed over ground (the seed: 452.38 m, 376.98 s, mean 1.2 m/s, peak 3.04 m/s on
its site), and draws the trajectory coloured by speed over the current's speed.  The sailboat
sails it too: the wind is behind it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wakefield.experiments.common import (
    BOAT_TYPES,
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
    write_results,
)

NAME = "river-crossing"
DEFAULT_BOATS = BOAT_TYPES
DT = 0.01


def scenario_path() -> Path:
    return default_scenario("exp_river_crossing.yaml", "site_crossing.yaml")


def run(
    out: Path,
    *,
    boats: Sequence[str] | None = None,
    scenario: str | Path | None = None,
    seed: int | None = None,
    duration: float | None = None,
    dt: float = DT,
) -> dict[str, Any]:
    """Run the crossing per boat type; write ``river_crossing.png`` and ``results.json``."""
    boats = list(boats or DEFAULT_BOATS)
    base = scenario_with(scenario or scenario_path(), seed=seed, duration=duration,
                         physics={"dt": dt})  # fmt: skip
    e0 = base.scenario.boats[0]
    target = e0.controller.waypoints[-1]
    res: dict[str, Any] = {}
    runs = {}
    for bt in boats:
        loaded = scenario_with(base, boats=entries_for(base, bt)[:1])
        tr = run_trace(loaded, stop=all_done)[e0.id]
        runs[bt] = tr
        c = e0.controller
        res[bt] = track_stats(tr, target, c.acceptance_radius, len(c.waypoints) - 1)
    plt = pyplot()
    vmax = max(max(tr.sog) for tr in runs.values())
    wps = list(e0.controller.waypoints)
    xs = [x for tr in runs.values() for x in tr.x] + [w[0] for w in wps]
    ys = [y for tr in runs.values() for y in tr.y] + [w[1] for w in wps]
    ext = [min(xs) - 10, max(xs) + 10, min(ys) - 10, max(ys) + 10]
    fig, axes = panel_grid(len(boats), ext)
    for ax, bt in zip(axes, boats, strict=True):
        draw_current(ax, base, ext)
        draw_obstacles(ax, base)
        lc = speed_map(ax, runs[bt], vmax=vmax)
        ax.plot([w[0] for w in wps], [w[1] for w in wps], "k+", ms=9, label="waypoints")
        r = res[bt]
        ax.set_title(f"{bt}: {r['distance_m']:.0f} m in {r['time_s']:.0f} s, "
                     f"mean {r['mean_speed_mps']:.2f}, peak {r['peak_speed_mps']:.2f} m/s",
                     fontsize=9)  # fmt: skip
        ax.set_xlim(ext[:2])
        ax.set_ylim(ext[2:])
        ax.set_aspect("equal")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
    fig.colorbar(lc, ax=list(axes), label="speed over ground (m/s)", shrink=0.8)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "river_crossing.png", dpi=110)
    plt.close(fig)
    seed_ref = {"distance_m": 452.38, "time_s": 376.98, "mean_speed_mps": 1.2,
                "peak_speed_mps": 3.04}  # fmt: skip
    write_results(out, NAME, base, res, boats=boats, figure="river_crossing.png",
                  seed_paper=seed_ref)  # fmt: skip
    return res
