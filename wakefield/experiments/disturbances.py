"""``disturbances`` (seed Sec. 5.4, Fig. 11): one straight line, four disturbance cases.

The scenario's boat runs its straight-line mission (first waypoint leg: start -> last waypoint)
four times: with no field at all, with the current only, with the wind only, and with both.
The cross-track error is the signed distance from the straight line start -> target (m, > 0 to
port of the path), reported as RMS and maximum of its magnitude over the run.  Without any
disturbance the boat stays on the line; with both disturbances pushing the same way the error is
larger than with either alone (the seed's green line).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.experiments.common import (
    SCENARIOS,
    all_done,
    cross_track,
    draw_current,
    entries_for,
    pyplot,
    run_trace,
    scenario_with,
    track_stats,
    write_results,
)

NAME = "disturbances"
SCENARIO = SCENARIOS / "exp_disturbances.yaml"
DEFAULT_BOATS = ("differential", "rudder", "airboat")  # no wind in 'none': the sailboat stays put
DT = 0.01
CASES = {
    "none": ("water", "wind", "waves"),
    "current": ("wind", "waves"),
    "wind": ("water", "waves"),
    "both": ("waves",),
}  # fmt: skip  (kinds dropped per case)


def run(
    out: Path,
    *,
    boats: Sequence[str] | None = None,
    scenario: str | Path | None = None,
    seed: int | None = None,
    duration: float | None = None,
    dt: float = DT,
) -> dict[str, Any]:
    """Run the four cases per boat type; write ``disturbances.png`` and ``results.json``."""
    boats = list(boats or DEFAULT_BOATS)
    base = scenario_with(scenario or SCENARIO, seed=seed, duration=duration,
                         physics={"dt": dt})  # fmt: skip
    e0 = base.scenario.boats[0]
    a = (e0.start.x, e0.start.y)
    b = tuple(e0.controller.waypoints[-1])
    res: dict[str, Any] = {}
    runs: dict[str, dict] = {}
    for bt in boats:
        r: dict[str, Any] = {}
        for case, drop in CASES.items():
            loaded = scenario_with(base, boats=entries_for(base, bt)[:1], drop_fields=drop)
            tr = run_trace(loaded, stop=all_done)[e0.id]
            runs.setdefault(bt, {})[case] = tr
            xte = np.abs(cross_track(tr.xy, a, b))
            c = e0.controller
            st = track_stats(tr, b, c.acceptance_radius, len(c.waypoints) - 1)
            r[case] = {
                "xte_rms_m": float(np.sqrt(np.mean(xte**2))),
                "xte_max_m": float(np.max(xte)),
                **{k: st[k] for k in ("reached", "time_s", "distance_m", "mean_speed_mps")},
            }
        both = r["both"]
        r["both_exceeds_each"] = bool(
            all(both[k] > max(r["current"][k], r["wind"][k]) for k in ("xte_rms_m", "xte_max_m"))
        )
        res[bt] = r
    plt = pyplot()
    fig, axes = plt.subplots(len(boats), 1, figsize=(8, 3.2 * len(boats)), squeeze=False)
    colors = {"none": "k", "current": "red", "wind": "violet", "both": "green"}
    for ax, bt in zip(axes[:, 0], boats, strict=True):
        trs = runs[bt]
        xs = [x for tr in trs.values() for x in tr.x]
        ys = [y for tr in trs.values() for y in tr.y] + [a[1] - 5, a[1] + 5]
        ext = [min(xs) - 5, max(xs) + 5, min(ys) - 5, max(ys) + 5]
        draw_current(ax, base, ext)
        ax.plot([a[0], b[0]], [a[1], b[1]], ":", color="0.4", label="path")
        for case, tr in trs.items():
            rm = res[bt][case]["xte_rms_m"]
            ax.plot(tr.x, tr.y, color=colors[case], label=f"{case} (RMS xte {rm:.2f} m)")
        ax.set_xlim(ext[:2])
        ax.set_ylim(ext[2:])
        ax.set_aspect("equal")
        ax.set_title(f"{bt}: straight line under disturbances")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "disturbances.png", dpi=110)
    plt.close(fig)
    write_results(out, NAME, base, res, boats=boats, figure="disturbances.png",
                  path={"start": list(a), "target": list(b)})  # fmt: skip
    return res
