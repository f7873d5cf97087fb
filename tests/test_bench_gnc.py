"""The GNC benchmark harness: a tiny parallel batch, metric sanity, the plug-in contract.

Physics step 0.01 s (the harness default; PhysicsConfig allows up to 0.02 s).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.bench import controllers as ctl
from wakefield.bench.levels import get_level, load_levels
from wakefield.bench.metrics import compute, progress_index
from wakefield.bench.runner import COLUMNS, RunSpec, run_batch, run_one
from wakefield.bench.tasks import TASKS, Task
from wakefield.errors import ConfigError
from wakefield.experiments.common import Trace

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

# one straight 30 m leg east, started exactly on it and pointing along it (no start jitter)
STRAIGHT = Task(
    name="straight",
    description="30 m east",
    start=(0.0, 0.0, 0.0),
    waypoints=((30.0, 0.0),),
    duration=40.0,
    kind="path",
    max_cross_track=1.0,
    start_jitter=(0.0, 0.0),
)


class Straight:
    """A plug-in controller: full throttle, no steering (the contract of docs/gnc_bench.md)."""

    name = "straight"

    def reset(self, *, task: dict, boat: dict, seed: int) -> None:
        self.mixer = boat["mixer"]["type"]
        self.target = task["target"]

    def act(self, obs: dict, t: float) -> dict:
        assert set(obs) >= {"t", "state", "task"} and obs["task"]["target"] == self.target
        return {"throttle": 1.0, "steering": 0.0}


def test_tiny_batch_csv_and_league(tmp_path: Path) -> None:
    rows = run_batch(["orientation", "los"], ["path_following"], ["calm"], 2, tmp_path, jobs=2,
                     progress=False)  # fmt: skip
    assert len(rows) == 4 and not any(r["error"] for r in rows)
    with (tmp_path / "results.csv").open() as f:
        rd = list(csv.DictReader(f))
    assert list(rd[0]) == COLUMNS and len(rd) == 4
    md = (tmp_path / "league.md").read_text()
    assert "| place | controller |" in md and "orientation" in md and "los" in md
    task = TASKS["path_following"]
    for r in rows:
        assert r["success"], r  # calm water: both baselines finish the lawn-mower path
        # every waypoint circle must be entered: the track is at least the polyline length
        # less two acceptance radii per corner cut
        n = len(task.waypoints)
        assert r["path_length_m"] >= r["straight_line_m"] - 2 * task.acceptance_radius * n
        assert r["final_position_error_m"] <= task.acceptance_radius
        assert r["collisions"] == 0 and r["energy_J"] > 0
        # at most the time limit, at least the polyline at the boat's top speed (1.41 m/s)
        assert r["path_length_m"] / 1.41 - 4.0 <= r["time_s"] <= task.duration


def test_on_path_in_calm_water_has_no_cross_track_and_energy_balances() -> None:
    r = run_one(RunSpec("los", "straight", "calm", 0), task=STRAIGHT, with_trace=True)
    # on the path, pointing along it, no disturbance: symmetric thrust keeps it on the line
    # (1 cm: round-off only)
    assert r["success"] and r["xte_max_m"] < 0.01
    assert r["final_heading_error_deg"] < 0.5
    tr = r["trace"].arrays()
    # work of the thrust = drag work + kinetic energy (surge only, Fossen 2021 Sec. 6.4):
    # int T u dt = int X_uu u^3 dt + (m + A11) u_end^2 / 2 with X_uu = 11.33, m + A11 = 13.97;
    # 3 %: the hull's air drag (0.3 %), the trapezoid rule at 20 Hz and the stop at the circle
    drag = float(np.trapezoid(11.33 * np.abs(tr["u"]) ** 3, tr["t"]))
    ke = 0.5 * 13.97 * tr["u"][-1] ** 2
    assert r["energy_J"] == pytest.approx(drag + ke, rel=0.03)


def test_metrics_on_synthetic_tracks() -> None:
    tr = Trace()
    for i in range(301):
        t = 0.1 * i
        tr.t.append(t)
        tr.x.append(t)
        tr.y.append(1.0)  # 1 m to the left of the path all the way
        tr.yaw.append(0.0)
        tr.u.append(1.0)
        tr.sog.append(1.0)
        tr.power.append(2.0)
    m = compute(STRAIGHT, tr)
    assert m["xte_rms_m"] == pytest.approx(1.0) and m["xte_max_m"] == pytest.approx(1.0)
    assert m["path_length_m"] == pytest.approx(30.0)
    assert m["energy_J"] == pytest.approx(2.0 * 30.0)  # 2 W for 30 s
    # the circle (radius 2) around (30, 0) is entered when x >= 30 - sqrt(3)
    assert m["time_s"] == pytest.approx(30.0 - math.sqrt(3.0), abs=0.1)
    assert m["success"] and m["final_position_error_m"] == pytest.approx(1.0)
    wps = np.array([[5.0, 0.0], [9.0, 0.0]])
    assert list(progress_index(np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 0.0]]), wps, 0.5)) == [
        0,
        1,
        2,
    ]
    assert m["final_heading_error_deg"] == pytest.approx(0.0)


def test_plugin_controller_and_bad_inputs(tmp_path: Path) -> None:
    r = run_one(RunSpec(f"{__name__}:Straight", "straight", "calm", 0), task=STRAIGHT)
    assert r["success"] and r["controller"] == f"{__name__}:Straight"
    assert isinstance(ctl.make("los"), ctl.Controller)
    with pytest.raises(ValueError, match="unknown controller"):
        ctl.make("pid9000")
    with pytest.raises(ValueError, match="cannot load"):
        ctl.make("wakefield.bench.controllers:Nope")
    with pytest.raises(ConfigError, match="stormy"):
        get_level("stormy")
    bad = tmp_path / "levels.yaml"
    bad.write_text("calm:\n  wind: {sped: 3}\n")
    with pytest.raises(ConfigError) as ei:
        load_levels(bad)
    assert ei.value.key == "calm.wind.sped" and str(bad) in str(ei.value)
    with pytest.raises(ValueError, match="unknown task"):
        run_batch(["los"], ["swim"], ["calm"], 1, tmp_path)


def test_levels_are_ordered_and_seeded() -> None:
    lv = load_levels()
    assert list(lv) == ["calm", "moderate", "harsh"]
    assert lv["calm"].current.speed < lv["moderate"].current.speed < lv["harsh"].current.speed
    assert lv["calm"].wind.speed < lv["moderate"].wind.speed < lv["harsh"].wind.speed
    assert lv["calm"].waves.hs < lv["moderate"].waves.hs < lv["harsh"].waves.hs
    assert lv["calm"].field_specs(3) == {}
    a, b = lv["moderate"].field_specs(1), lv["moderate"].field_specs(2)
    assert a == lv["moderate"].field_specs(1) and a != b  # same seed same draw, seeds differ
    v = a["water"][0]["velocity"]
    assert math.hypot(*v) == pytest.approx(0.3)
