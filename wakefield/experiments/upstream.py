"""``upstream`` (seed Sec. 5.2, Fig. 9): against the current along the bank and in mid-river.

The scenario has two boats, ``bank`` and ``mid``, each with a waypoint mission upstream; the
experiment swaps in each boat type and runs both until they pass their last waypoint (or the
scenario's duration runs out).  River-navigation practice, and the seed's result (bank 144.9 s at
1.10 m/s, mid-river 187.2 s at 0.85 m/s): the bank run is faster, because the speed over ground
upstream is the speed through the water minus the local current, slowest near the banks.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.experiments.common import (
    SCENARIOS,
    all_done,
    draw_current,
    entries_for,
    pyplot,
    run_trace,
    scenario_with,
    track_stats,
    write_results,
)

NAME = "upstream"
DEFAULT_BOATS = ("differential", "rudder", "airboat")  # the sailboat cannot hold a course upwind
DT = 0.01  # s: straight runs below 1.5 m/s (field-trial speeds agree to 0.1 % with dt 0.005)


def scenario_path() -> Path:
    """The analytic river.  The study site's canal (``scenarios/site_upstream.yaml``, usable with
    ``--scenario``) also shows the bank effect above the bridge, but at about 1.2 m/s mid-canal
    the 1.41 m/s boat barely makes headway there (0.50 m/s along the bank, 0.20 mid-canal), so the
    default is a slower river closer to the seed's Fig. 9."""
    return SCENARIOS / "exp_upstream.yaml"


def run(
    out: Path,
    *,
    boats: Sequence[str] | None = None,
    scenario: str | Path | None = None,
    seed: int | None = None,
    duration: float | None = None,
    dt: float = DT,
) -> dict[str, Any]:
    """Run bank vs mid-river per boat type; write ``upstream.png`` and ``results.json``."""
    boats = list(boats or DEFAULT_BOATS)
    base = scenario_with(scenario or scenario_path(), seed=seed, duration=duration,
                         physics={"dt": dt})  # fmt: skip
    ids = [b.id for b in base.scenario.boats]
    if not {"bank", "mid"} <= set(ids):
        raise ValueError(f"{base.path}: upstream needs boats 'bank' and 'mid', found {ids}")
    res: dict[str, Any] = {}
    runs: dict[str, dict] = {}
    for bt in boats:
        loaded = scenario_with(base, boats=entries_for(base, bt))
        traces = run_trace(loaded, stop=all_done)
        runs[bt] = traces
        r: dict[str, Any] = {}
        for e in loaded.scenario.boats:
            c = e.controller
            r[e.id] = track_stats(
                traces[e.id], c.waypoints[-1], c.acceptance_radius, len(c.waypoints) - 1
            )
        b, m = r["bank"], r["mid"]
        r["bank_faster"] = bool(
            b["mean_speed_mps"] > m["mean_speed_mps"]
            and (b["reached"] and (not m["reached"] or b["time_s"] < m["time_s"]))
        )
        res[bt] = r
    plt = pyplot()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 8))
    trs = [tr for v in runs.values() for tr in v.values()]
    xs = [x for tr in trs for x in tr.x]
    ys = [y for tr in trs for y in tr.y]
    pad = 10.0
    ext = [min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad]
    im = draw_current(ax, base, ext)
    if im is not None:
        fig.colorbar(im, ax=ax, label="current speed (m/s)", shrink=0.8)
    for i, (bt, v) in enumerate(runs.items()):
        for bid, tr in v.items():
            ls = "-" if bid == "bank" else "--"
            n = int(np.searchsorted(tr.t, res[bt][bid]["time_s"], side="right"))  # to arrival
            ax.plot(tr.x[:n], tr.y[:n], ls, color=f"C{i}", label=f"{bt} {bid}")
            ax2.plot(tr.t[:n], tr.sog[:n], ls, color=f"C{i}", label=f"{bt} {bid}")
    ax.set_xlim(ext[:2])
    ax.set_ylim(ext[2:])
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.legend(fontsize=7)
    ax.set_title("Upstream: along the bank (solid) vs mid-river (dashed)")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("speed over ground (m/s)")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "upstream.png", dpi=110)
    plt.close(fig)
    seed_ref = {"bank": {"time_s": 144.9, "mean_speed_mps": 1.10},
                "mid": {"time_s": 187.2, "mean_speed_mps": 0.85}}  # fmt: skip
    write_results(out, NAME, base, res, boats=boats, figure="upstream.png", seed_paper=seed_ref)
    return res
