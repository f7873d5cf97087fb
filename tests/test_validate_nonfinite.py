"""A NaN in a field sample is not silent calm: it becomes ``field_nonfinite`` events and a counter
in ``summary.json`` (which field, how many points, the first time and row)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import wakefield.sim.simulation as simulation
from wakefield.config.scenario import load_scenario
from wakefield.run import run_inproc

REPO = Path(__file__).resolve().parents[1]

SCENARIO = """\
name: nan-water
seed: 1
duration: 1.0
physics: {{dt: 0.005, field_rate_hz: 20, output_rate_hz: 10}}
fields:
  water: [{{type: uniform, velocity: [0.5, 0.0]}}]
boats:
  - id: inside
    boat: {boats}/differential.yaml
    start: {{x: 0, y: 0, yaw_deg: 0}}
  - id: outside
    boat: {boats}/differential.yaml
    start: {{x: 50, y: 0, yaw_deg: 0}}
"""


class HolesInTheData:
    """The scenario's current, NaN east of x = 20 m (as a gridded field outside its data)."""

    kind = "water"

    def __init__(self, inner) -> None:
        self.inner = inner

    def sample(self, points, t):
        s = dict(self.inner.sample(points, t))
        v = np.array(s["velocity"], dtype=float)
        v[np.asarray(points)[:, 0] > 20.0] = np.nan
        s["velocity"] = v
        return s

    def info(self):
        return self.inner.info()


def test_nan_samples_are_events_and_counted_in_the_summary(tmp_path, monkeypatch) -> None:
    scen = tmp_path / "nan.yaml"
    scen.write_text(SCENARIO.format(boats=REPO / "boats"))
    loaded = load_scenario(scen)
    real = simulation.local_fields

    def fields_with_holes(ld):
        f = real(ld)
        f["water"] = HolesInTheData(f["water"])
        return f

    monkeypatch.setattr(simulation, "local_fields", fields_with_holes)
    out = tmp_path / "run"
    summary = run_inproc(loaded, out, progress=False)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["nonfinite_samples"] == summary["nonfinite_samples"]
    nf = on_disk["nonfinite_samples"]
    assert set(nf) == {"water"}  # only the current had holes; no foils, one point per boat
    # one field step at t = 0 and one every 50 ms up to 0.95 s: 20 samples, one bad point each
    # (the outside boat's hull centre), reported with its row in the batch (row 1)
    assert nf["water"]["samples"] == 20
    assert nf["water"]["points"] == nf["water"]["samples"]
    assert nf["water"]["keys"] == ["velocity"] and nf["water"]["first_row"] == 1
    assert on_disk["events_by_type"]["field_nonfinite"] == nf["water"]["samples"]
    evs = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    bad = [e for e in evs if e["type"] == "field_nonfinite"]
    assert len(bad) == nf["water"]["samples"] and all(e["field"] == "water" for e in bad)
    # the NaN point is held calm (no current), the other boat drifts with the 0.5 m/s current
    rows = (out / "trajectory.csv").read_text().splitlines()[1:]
    last = {r.split(",")[1]: float(r.split(",")[2]) for r in rows}
    assert abs(last["outside"] - 50.0) < 1e-3
    assert last["inside"] > 0.05  # from rest: 8 cm in the first second
