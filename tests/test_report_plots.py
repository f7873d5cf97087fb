"""Report PNGs of a run folder: they exist, are real images, and show what they should."""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from wakefield.errors import DataError
from wakefield.fields.base import FieldInfo, check_points
from wakefield.report.plots import current_background, make_report, read_trajectory

SCENARIO = """
name: report-test
seed: 1
duration: 20
fields:
  water: [{type: no_such_water_model}]
obstacles:
  - {name: pillar, type: cylinder, position: [12.0, 6.0, 0.0], radius: 1.0}
  - {name: quay, type: box, position: [-4.0, 10.0, 0.0], size: [2.0, 8.0, 1.0], yaw_deg: 20}
boats:
  - id: alpha
    boat: boat.yaml
    controller: {type: los, waypoints: [[20, 0], [20, 15], [0, 15]], loop: true}
  - id: bravo
    boat: boat.yaml
    start: {x: 0.0, y: -5.0}
"""

HEADER = "t,boat,x,y,z,roll,pitch,yaw,u,v,w,p,q,r,sog,act_thr_left"


class RiverCurrent:
    """Channel: u = 1.2 (1 - ((y - 5) / 10)^2) m/s for |y - 5| < 10; outside the data elsewhere."""

    kind = "water"

    def sample(self, points, t):
        p = check_points(points)
        eta = (p[:, 1] - 5.0) / 10.0
        inside = np.abs(eta) < 1.0
        u = np.where(inside, 1.2 * (1.0 - eta**2), 0.0)
        vel = np.column_stack([u, np.zeros(len(p)), np.zeros(len(p))])
        return {"velocity": vel, "depth": np.full(len(p), 3.0), "inside": inside}

    def info(self):
        return FieldInfo(kind="water", description="parabolic channel")


def _write_run(run: Path) -> None:
    """A 20 s run: alpha speeds up along a curve (0.5 -> 2.5 m/s), bravo turns in place."""
    run.mkdir(parents=True, exist_ok=True)
    (run / "scenario.yaml").write_text(SCENARIO)
    rows = [HEADER]
    for i in range(201):
        t = 0.1 * i
        x, y = 1.0 * t + 0.05 * t * t, 8.0 * math.sin(t / 6.0)
        vx, vy = 1.0 + 0.1 * t, 8.0 / 6.0 * math.cos(t / 6.0)
        yaw = math.atan2(vy, vx)
        sog = math.hypot(vx, vy)
        rows.append(f"{t:.6f},alpha,{x:.6f},{y:.6f},0,0,0,{yaw:.6f},{sog:.6f},0,0,0,0,0,"
                    f"{sog:.6f},1600")  # fmt: skip
        yb = 0.5 * t - math.pi  # spins through +-180 deg several times
        rows.append(f"{t:.6f},bravo,0,-5,0,0,0,{yb:.6f},0.2,0,0,0,0,0.5,0.2,")
    (run / "trajectory.csv").write_text("\n".join(rows) + "\n")
    (run / "events.jsonl").write_text(json.dumps({"t": 10.0, "boat": "alpha", "type": "collision"}))


def _check_png(path: Path, min_size=(400, 300)) -> np.ndarray:
    assert path.is_file(), f"{path} not written"
    img = mpimg.imread(path)
    h, w = img.shape[:2]
    assert w >= min_size[0] and h >= min_size[1], f"{path}: {w}x{h} px"
    rgb = img[..., :3].reshape(-1, 3)
    colours = np.unique((rgb * 255).round().astype(np.uint8), axis=0)
    # a real plot has axes, text, lines and colour maps: many distinct colours and spread
    assert len(colours) > 50, f"{path}: only {len(colours)} distinct colours"
    assert rgb.std(axis=0).mean() > 0.05, f"{path}: almost uniform image"
    return img


def _bluish(img: np.ndarray) -> float:
    """Fraction of pixels where blue clearly dominates (the current-speed background)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return float(((b - r > 0.15) & (b > g)).mean())


def test_report_pngs_exist_and_are_real_images(tmp_path):
    run = tmp_path / "run"
    _write_run(run)
    paths = make_report(run, water=RiverCurrent())
    assert [p.name for p in paths] == ["map.png", "speed_heading.png"]
    img = _check_png(run / "map.png")
    _check_png(run / "speed_heading.png")
    # the Blues colour map of the current background covers much of the map (~24 % here)
    assert _bluish(img) > 0.15, f"only {_bluish(img):.1%} blue pixels: no current background?"


def test_unbuildable_water_field_gives_a_map_without_background(tmp_path):
    run = tmp_path / "run"
    _write_run(run)  # the scenario names a water model that does not exist
    make_report(run)
    img = _check_png(run / "map.png")
    # no background: only the colour bar and the bluish part of the viridis track (~1 %)
    assert _bluish(img) < 0.03


def test_background_comes_from_the_scenario_water_field(tmp_path):
    run = tmp_path / "run"
    _write_run(run)
    channel = (
        "water: [{type: channel, point: [0, 5], width: 20.0, max_speed: 1.2, profile: parabolic}]"
    )
    (run / "scenario.yaml").write_text(
        SCENARIO.replace("water: [{type: no_such_water_model}]", channel)
    )
    make_report(run)  # builds the field from the scenario copy through the registry
    img = _check_png(run / "map.png")
    assert _bluish(img) > 0.15, f"only {_bluish(img):.1%} blue pixels: no current background?"


def test_current_background_is_the_field_speed(tmp_path):
    xs, ys, speed, _ = current_background(RiverCurrent(), (0.0, 10.0, -10.0, 20.0), 0.0, n=41)
    assert speed.shape == (len(ys), len(xs)) and len(xs) == 41
    Y = ys[:, None] * np.ones_like(xs)[None, :]
    eta = (Y - 5.0) / 10.0
    expected = np.where(np.abs(eta) < 1.0, 1.2 * (1 - eta**2), np.nan)
    # exact analytic profile sampled at the grid points (no interpolation in between)
    np.testing.assert_allclose(speed, expected, rtol=1e-12, equal_nan=True)
    assert np.nanmax(speed) == pytest.approx(1.2, rel=2e-3)  # centre line y = 5 is near a row


def test_trajectory_reader_groups_by_boat_and_names_bad_columns(tmp_path):
    run = tmp_path / "run"
    _write_run(run)
    tracks = read_trajectory(run / "trajectory.csv")
    assert set(tracks) == {"alpha", "bravo"} and len(tracks["alpha"].t) == 201
    assert tracks["alpha"].sog[-1] == pytest.approx(math.hypot(3.0, 8 / 6 * math.cos(20 / 6)))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,boat,x,y,yaw\n0,a,0,0,0\n")
    with pytest.raises(DataError, match="sog"):
        read_trajectory(bad)
    bad.write_text("t,boat,x,y,yaw,sog\n0,a,0,zero,0,1\n")
    with pytest.raises(DataError, match=r"line 2, column 'y'"):
        read_trajectory(bad)


def test_plot_cli_redraws_a_past_run(tmp_path, capsys):
    from wakefield.cli import main

    run = tmp_path / "run"
    _write_run(run)
    assert main(["plot", str(run)]) == 0
    assert "map.png" in capsys.readouterr().out
    _check_png(run / "speed_heading.png")
