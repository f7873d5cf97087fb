"""``sail-polar`` (seed Sec. 5.3, Fig. 10): the sailboat's polar diagram and its no-go zone.

The runs are ``wakefield.experiments.polar.sail_polar`` (steady uniform wind on flat water, course
held by the rudder, sail trimmed by the mixer).  Inside the no-go zone the boat cannot hold the
commanded course: it falls off to the closest angle it can sail, or stops.  The no-go half-angle
reported here is the smallest angle between the mean track and the true wind over all runs that
still move (speed over ground at least a quarter of the best at that wind speed); the seed
says about 30 deg.  The figure
draws the speed over ground against the angle actually made good, both tacks, with the no-go
wedge shaded.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.experiments.common import boat_file, jsonable, pyplot

NAME = "sail-polar"
DEFAULT_BOATS = ("sailboat",)
WIND_SPEEDS = (2.0, 3.0, 4.0, 5.0)  # m/s
ANGLES = (0, 15, 30, 45, 60, 75, 90, 110, 135, 160, 180)  # deg, commanded true wind angle
SEED_NO_GO_DEG = 30.0  # seed Sec. 5.3


def no_go_angle(pol: dict[str, Any], moving_fraction: float = 0.25) -> float | None:
    """Smallest angle between the mean track and the true wind (deg) over the runs that still
    move: speed over ground at least ``moving_fraction`` of the best at that wind speed (a boat
    head to wind only coasts on its start speed)."""
    sog = np.asarray(pol["sog"], dtype=float)
    made = np.asarray(pol["twa_made_good_deg"], dtype=float)
    moving = sog >= moving_fraction * sog.max(axis=1, keepdims=True)
    return float(made[moving].min()) if moving.any() else None


def run(
    out: Path,
    *,
    boats: Sequence[str] | None = None,
    wind_speeds: Sequence[float] = WIND_SPEEDS,
    angles_deg: Sequence[float] = ANGLES,
    duration: float | None = None,
    dt: float = 0.005,
    seed: int | None = None,
    moving_fraction: float = 0.25,
    polars: dict[str, dict] | None = None,
) -> dict[str, Any]:
    """Run the polar per sailing boat; write ``sail_polar.png`` and ``results.json``.

    ``polars``: boat -> an earlier ``sail_polar`` result, to redo the figure and numbers without
    running it again.
    """
    import json

    from wakefield import __version__
    from wakefield.experiments.polar import sail_polar

    boats = list(boats or DEFAULT_BOATS)
    res: dict[str, Any] = {}
    for bt in boats:
        if polars is not None and bt in polars:
            pol = polars[bt]
        else:
            pol = sail_polar(boat_file(bt), wind_speeds, angles_deg, duration or 60.0, dt=dt,
                             seed=seed or 0)  # fmt: skip
        no_go = no_go_angle(pol, moving_fraction)
        res[bt] = {
            "no_go_half_angle_deg": no_go,
            "seed_no_go_half_angle_deg": SEED_NO_GO_DEG,
            "best": pol["best"],
            "polar": pol,
        }
    plt = pyplot()
    fig = plt.figure(figsize=(6.5 * len(boats), 6.5))
    for k, bt in enumerate(boats):
        pol = res[bt]["polar"]
        ax = fig.add_subplot(1, len(boats), k + 1, projection="polar")
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)
        rmax = max(max(s) for s in pol["sog"]) * 1.1
        ng = res[bt]["no_go_half_angle_deg"] or SEED_NO_GO_DEG
        wedge = np.radians(np.linspace(-ng, ng, 50))
        ax.fill_between(wedge, 0, rmax, color="red", alpha=0.15, label=f"no-go +-{ng:.0f} deg")
        for W, sg, mg in zip(pol["wind_speeds"], pol["sog"], pol["twa_made_good_deg"],
                             strict=True):  # fmt: skip
            keep = np.asarray(sg) >= moving_fraction * max(sg)  # stopped runs: no track angle
            a = np.radians(np.asarray(mg))[keep]
            s = np.asarray(sg)[keep]
            order = np.argsort(a)
            (line,) = ax.plot(a[order], s[order], marker="o", ms=3, label=f"wind {W:g} m/s")
            ax.plot(-a[order], s[order], marker="o", ms=3, color=line.get_color())  # other tack
        ax.set_rmax(rmax)
        ax.set_title(f"{bt}: speed over ground (m/s) vs true wind angle made good", fontsize=9)
        ax.legend(loc="lower left", bbox_to_anchor=(0.8, -0.05), fontsize=7)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "sail_polar.png", dpi=110)
    plt.close(fig)
    doc = {
        "experiment": NAME,
        "wakefield_version": __version__,
        "boat_files": {bt: str(boat_file(bt)) for bt in boats},
        "seed": seed or 0,
        "settings": {"wind_speeds": list(wind_speeds), "angles_deg": list(angles_deg),
                     "duration": duration or 60.0, "dt": dt, "moving_fraction": moving_fraction},
        "figure": "sail_polar.png",
        "results": jsonable(res),
    }  # fmt: skip
    import hashlib

    doc["config_hash"] = hashlib.sha256(
        json.dumps(doc["settings"], sort_keys=True).encode()
    ).hexdigest()[:16]
    (out / "results.json").write_text(json.dumps(doc, indent=2))
    return res
