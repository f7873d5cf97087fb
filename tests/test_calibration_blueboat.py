"""The real BlueBoat trials ($WAKEFIELD_DATA/boats/blueboat): the mapping reads them in the
world's conventions, and a short calibration lowers the validation error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.calibration.cli import calibrate
from wakefield.calibration.logs import read_trial
from wakefield.config.boat import load_boat

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "blueboat.yaml"
MAPPING = REPO / "mappings" / "blueboat.yaml"

pytestmark = pytest.mark.data


def _run(data_dir: Path, n: int) -> Path:
    p = data_dir / "boats" / "blueboat" / f"fixed_{n:08d}.csv"
    if not p.is_file():
        pytest.skip(f"{p} is missing")
    return p


def test_mapping_matches_the_track(data_dir):
    tr = read_trial(_run(data_dir, 222), ["left", "right"], mapping=MAPPING)
    d = tr.data
    ve, vn = np.gradient(d["x"], tr.t), np.gradient(d["y"], tr.t)
    fast = np.hypot(ve, vn) > 1.0
    assert fast.sum() > 20
    # heading (CCW from east) vs course over ground on the straight run: within 6 deg (the
    # author's GNSS/compass disagree by ~3 deg: crab angle and compass deviation)
    dh = (d["yaw"] - np.arctan2(vn, ve) + math.pi) % (2 * math.pi) - math.pi
    assert abs(math.degrees(np.median(dh[fast]))) < 6.0
    # surge ~ speed over ground; yaw rate ~ d yaw / dt (same sign after the mapping)
    assert np.median(d["u"][fast] / np.hypot(ve, vn)[fast]) == pytest.approx(1.0, abs=0.05)
    tr2 = read_trial(_run(data_dir, 228), ["left", "right"], mapping=MAPPING)  # a spin
    dyaw = np.gradient(tr2.data["yaw"], tr2.t)
    assert np.corrcoef(dyaw, tr2.data["r"])[0, 1] > 0.95
    # the port (left) thruster pushing harder turns the boat clockwise (r < 0): the yaw rate
    # follows the thrust difference right - left of the T200 curve (0.5 s later)
    boat = load_boat(BOAT)
    pw, th = zip(*boat.thrusters[0].table, strict=True)
    a2 = tr2.actuators
    dT = np.interp(a2["right"], pw, th) - np.interp(a2["left"], pw, th)
    assert np.corrcoef(tr2.data["r"][5:], dT[:-5])[0, 1] > 0.9
    # straight-ahead run: after the inverted left channel both commands are ahead together
    a = tr.actuators
    on = (a["left"] > 1550) | (a["right"] > 1550)
    assert np.all((a["left"][on] > 1500) & (a["right"][on] > 1500))


@pytest.mark.slow
def test_calibration_lowers_validation_error(data_dir, tmp_path):
    # a reduced version of docs/validation.md (the full one is benchmarks/bench_calibration.py
    # --blueboat): the yaw-damping mechanism only, in its two forms, fitted on turns at speed
    # and a spin (232, 228) and checked on a third design run (234)
    rep = calibrate(
        BOAT,
        [_run(data_dir, 232), _run(data_dir, 228)],
        [_run(data_dir, 234)],
        out=tmp_path,
        mapping=MAPPING,
        effects=["yaw_linear_damping", "yaw_speed_damping"],
        max_effects=1,
        round_nfev=6,
        max_nfev=12,
        horizons=False,
        plots=False,
        progress=False,
    )
    # the declared yaw damping (N_r = 8 N m s, an estimate) is far too weak: either form of
    # the missing damping removes more than half of the held-out error, N_r coming out several
    # times the estimate.  The two are forms of one mechanism that these runs cannot tell apart
    # (|t| < 2): the mechanism is added in the form with the best held-out score, and the
    # report says the form is undecided (docs/calibration.md §4)
    (form,) = rep["forms"]
    assert form["mechanism"] == "yaw_damping" and form["form"] == "undecided", form
    var = form["variants"]
    assert set(var) == {"yaw_linear_damping", "yaw_speed_damping"}
    assert all(v["held_out_gain"] > 0.5 for v in var.values()), var
    assert var["yaw_linear_damping"]["values"]["N_r"] > 5 * 8.0, var
    other = next(n for n in var if n != form["accepted"])
    assert abs(var[other]["t"]) < 2.0
    assert var[form["accepted"]]["held_out_gain"] >= var[other]["held_out_gain"]
    added = rep["effects_added"]
    assert [e["name"] for e in added] == [form["accepted"]] and added[0]["form"] == "undecided"
    assert rep["undecided"] == []  # variants of one mechanism are not undecided look-alikes
    # on the run not fitted the yaw rate and the heading are predicted better
    b, a = rep["before"]["validate"], rep["after"]["validate"]
    for c in ("r", "yaw"):
        assert a[c]["rmse"] < b[c]["rmse"], c
