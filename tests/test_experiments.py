"""The seed's experiments (``wakefield experiment NAME``): their physical claims, on short runs.

Steps used: field-trial dt 0.005 s (its scenario), upstream / disturbances / river-crossing
0.01 s, bridge-inspection 0.005 s (contacts), sail polar 0.005 s; the analytic scenarios
(``scenarios/exp_*.yaml``) are passed explicitly so the tests do not depend on the study-site
data files.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.experiments import EXPERIMENTS, get
from wakefield.experiments import cli as exp_cli
from wakefield.experiments.common import SCENARIOS, cross_track, polyline_distance

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _results(out: Path) -> dict:
    doc = json.loads((out / "results.json").read_text())
    assert doc["seed"] is not None and len(doc["config_hash"]) == 16
    pngs = list(out.glob("*.png"))
    assert pngs and all(p.stat().st_size > 10_000 for p in pngs)  # a drawn figure, not a stub
    return doc["results"]


def test_field_trial_terminal_speeds(tmp_path: Path) -> None:
    mod = get("field-trial")
    mod.run(tmp_path, boats=["airboat", "differential"], duration=20.0)
    res = _results(tmp_path)
    # the claim: within 2 % of the seed's measured maximum speeds (Sec. 4.3)
    assert res["airboat"]["terminal_speed_mps"] == pytest.approx(0.67, rel=0.02)
    assert res["differential"]["terminal_speed_mps"] == pytest.approx(1.41, rel=0.02)
    # straight ahead: symmetric thrust gives no sideways drift (1 mm over 20 s)
    assert res["differential"]["lateral_drift_m"] < 1e-3
    # 90 % of U at t = atanh(0.9) (m + A11) / sqrt(T d) (Fossen surge-only closed form):
    # differential 1.472 * 13.97 / sqrt(22.54 * 11.33) = 1.29 s; within one 0.05 s sample and the
    # 0.3 % air drag
    assert res["differential"]["time_to_90pct_s"] == pytest.approx(1.29, abs=0.1)


def test_upstream_bank_is_faster(tmp_path: Path) -> None:
    get("upstream").run(tmp_path, boats=["differential"], scenario=SCENARIOS / "exp_upstream.yaml")
    r = _results(tmp_path)["differential"]
    bank, mid = r["bank"], r["mid"]
    assert bank["reached"] and mid["reached"]
    # river-navigation practice (seed Sec. 5.2): faster over ground and sooner along the bank
    assert bank["mean_speed_mps"] > mid["mean_speed_mps"]
    assert bank["time_s"] < mid["time_s"]
    assert r["bank_faster"]
    # speed over ground = speed through the water (1.41 m/s) minus the current: parabolic
    # profile 0.6 (1 - (24/30)^2) = 0.216 m/s at the bank line, 0.6 m/s mid-river.  5 %: the
    # start from rest (about 1 s) and the seeded turbulence (std 0.03 m/s) lower the means
    assert bank["mean_speed_mps"] == pytest.approx(1.41 - 0.216, rel=0.05)
    assert mid["mean_speed_mps"] == pytest.approx(1.41 - 0.6, rel=0.05)


def test_disturbances_both_worse_than_each(tmp_path: Path) -> None:
    get("disturbances").run(tmp_path, boats=["differential"])
    r = _results(tmp_path)["differential"]
    # no disturbance: the boat starts on the line pointing at the target and stays on it
    # (symmetric forces; 1 cm allows for round-off in the contact-free integration)
    assert r["none"]["xte_max_m"] < 0.01
    for k in ("xte_rms_m", "xte_max_m"):
        assert r["both"][k] > r["current"][k] > r["none"][k]
        assert r["both"][k] > r["wind"][k] > r["none"][k]
    assert r["both_exceeds_each"]
    assert all(r[c]["reached"] for c in ("none", "current", "wind", "both"))


def test_sail_polar_no_go_zone(tmp_path: Path) -> None:
    get("sail-polar").run(tmp_path, wind_speeds=[3.0], angles_deg=[0, 15, 45, 90], duration=30.0)
    r = _results(tmp_path)["sailboat"]
    pol = r["polar"]
    made = np.asarray(pol["twa_made_good_deg"][0])
    sog = np.asarray(pol["sog"][0])
    # the seed's no-go zone is +-30 deg (Sec. 5.3); +-3 deg: the boundary of the foil model's
    # drive is smooth and the course hold settles within a few degrees
    assert r["no_go_half_angle_deg"] == pytest.approx(30.0, abs=3.0)
    # commanded 15 deg off the wind, the boat falls off to the edge of the zone
    assert made[1] >= 27.0
    # head to wind: no drive, only the coasting start speed (0.3 m/s) decaying
    assert sog[0] < 0.1
    # beam reach holds its course (3 deg) and is the fastest of these angles
    assert made[3] == pytest.approx(90.0, abs=3.0)
    assert sog[3] == max(sog)


def test_bridge_inspection_collisions_on_the_pillars(tmp_path: Path) -> None:
    get("bridge-inspection").run(
        tmp_path,
        boats=["differential"],
        duration=40.0,
        scenario=SCENARIOS / "exp_bridge_inspection.yaml",
    )
    r = _results(tmp_path)["differential"]
    doc = json.loads((tmp_path / "results.json").read_text())
    pts = np.asarray(doc["photo_points"])
    assert r["photo_points"] == len(pts)
    radius = doc["photo_radius_m"]
    reached = np.asarray(r["closest_approach_m"]) <= radius
    assert r["photo_points_reached"] == int(reached.sum()) >= 1
    assert r["collisions"] == len(r["collision_events"])
    pillars = {"pillar_north": (0.0, 5.0), "pillar_south": (0.0, -5.0)}
    for ev in r["collision_events"]:
        # a contact point lies on the pillar's surface (radius 1 m); 5 cm for the penetration
        # pybullet allows and the hull's corner rounding
        cx, cy = pillars[ev["obstacle"]]
        assert math.hypot(ev["position"][0] - cx, ev["position"][1] - cy) == pytest.approx(
            1.0, abs=0.05
        )


def test_river_crossing_speeds(tmp_path: Path) -> None:
    get("river-crossing").run(
        tmp_path, boats=["differential"], scenario=SCENARIOS / "exp_river_crossing.yaml"
    )
    r = _results(tmp_path)["differential"]
    assert r["reached"]
    # start (60, 0) -> (20, 0) -> target (-40, 40): at least the length of the legs minus the
    # 3 m acceptance circle of the corner
    legs = 40.0 + math.hypot(60.0, 40.0)
    assert r["distance_m"] >= legs - 2 * 3.0
    assert r["mean_speed_mps"] == pytest.approx(r["distance_m"] / r["time_s"], rel=0.05)
    # peak in the canal: speed through the water 1.41 plus the 1.2 m/s canal current (Galilean);
    # up to 10 % more from the following wind and the turbulence (std 0.05 m/s)
    assert 1.41 + 1.2 <= r["peak_speed_mps"] <= 1.1 * (1.41 + 1.2)


def test_cli_runs_and_reports_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import argparse

    ap = argparse.ArgumentParser()
    exp_cli.add_arguments(ap)
    out = tmp_path / "ft"
    ns = ap.parse_args(["field-trial", "--out", str(out), "--boats", "differential",
                        "--duration", "3", "--seed", "9"])  # fmt: skip
    assert exp_cli.main(ns) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["seed"] == 9 and doc["experiment"] == "field-trial"
    ns = ap.parse_args(["field-trial", "--out", str(out), "--boats", "no_such_boat"])
    assert exp_cli.main(ns) == 2
    err = capsys.readouterr().err
    assert "no_such_boat" in err
    with pytest.raises(ValueError, match="known"):
        get("nope")
    assert set(EXPERIMENTS) == {"field-trial", "river-crossing", "upstream", "sail-polar",
                                "disturbances", "bridge-inspection"}  # fmt: skip


def test_geometry_helpers() -> None:
    xy = np.array([[0.0, 1.0], [5.0, -2.0], [10.0, 0.0]])
    np.testing.assert_allclose(cross_track(xy, (0, 0), (10, 0)), [1.0, -2.0, 0.0])
    # distance from an L-shaped polyline: beyond the corner it is the distance to the corner
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    d = polyline_distance(np.array([[5.0, 3.0], [12.0, -1.0], [9.0, 5.0]]), path)
    np.testing.assert_allclose(d, [3.0, math.hypot(2.0, 1.0), 1.0])


def test_site_scenarios_run_through_the_experiments(tmp_path: Path) -> None:
    from wakefield.experiments.common import SITE_DATA

    if not all(p.exists() for p in SITE_DATA):
        pytest.skip("study-site data (sites/riverside/*.hdf, *.vtu) not in this checkout")
    mod = get("river-crossing")
    assert mod.scenario_path().name == "site_crossing.yaml"
    mod.run(tmp_path, boats=["differential"], duration=4.0)
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["scenario"].endswith("site_crossing.yaml")
    r = doc["results"]["differential"]
    # 4 s from rest in the canal: moving downstream, at most boat speed plus the canal current
    # (about 1.2 m/s in the site's current at the start)
    assert 0.5 < r["peak_speed_mps"] < 1.41 + 1.5
