"""End to end: ``wakefield run --rerun save`` on a short scenario; the .rrd matches trajectory.csv.

The physics publishes states at 20 Hz and writes ``trajectory.csv`` at 10 Hz; the gateway logs at
10 Hz on the same 0.1 s grid, so every logged pose has a row with the same ``t`` to compare with.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gateways.rerun.readback import entity_paths, read_columns

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "box_test.yaml"

SCENARIO = f"""
name: rerun-e2e
world: rerune2e
duration: 3.0
obstacles:
  - {{name: pillar, type: cylinder, position: [6.0, 6.0, 0.0], radius: 0.5}}
boats:
  - id: b1
    boat: {BOAT}
    controller: {{type: constant, actuators: {{left: 1750, right: 1650}}}}
  - id: b2
    boat: {BOAT}
    start: {{x: 0.0, y: 4.0, yaw_deg: 45}}
    controller: {{type: constant, actuators: {{left: 1700, right: 1700}}}}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("e2e")
    (tmp / "scenario.yaml").write_text(SCENARIO)
    out = tmp / "run"
    env = dict(os.environ, RERUN_TELEMETRY_ENABLED="false")
    argv = [sys.executable, "-m", "wakefield", "run", str(tmp / "scenario.yaml"),
            "--rerun", "save", "--out", str(out), "--no-progress"]  # fmt: skip
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=240, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


def _trajectory(path: Path) -> dict[str, dict[float, list[float]]]:
    rows: dict[str, dict[float, list[float]]] = {}
    with path.open(newline="") as fh:
        for r in csv.DictReader(fh):
            rows.setdefault(r["boat"], {})[round(float(r["t"]), 6)] = [
                float(r["x"]), float(r["y"]), float(r["z"]), float(r["sog"])
            ]  # fmt: skip
    return rows


def test_run_writes_the_recording_and_the_report(run_dir):
    for name in ("recording.rrd", "trajectory.csv", "map.png", "speed_heading.png"):
        assert (run_dir / name).is_file(), f"{name} missing from {sorted(os.listdir(run_dir))}"
    paths = entity_paths(run_dir / "recording.rrd")
    for e in ("/world/boats/b1", "/world/boats/b2", "/world/boats/b1/hull",
              "/world/obstacles/pillar", "/plots/b1/speed", "/world/tracks/b1/00000"):  # fmt: skip
        assert e in paths, f"{e} missing"


def test_logged_poses_match_trajectory_csv(run_dir):
    traj = _trajectory(run_dir / "trajectory.csv")
    rrd = run_dir / "recording.rrd"
    for boat in ("b1", "b2"):
        rows = traj[boat]
        cols = read_columns(rrd, f"/world/boats/{boat}", "Transform3D:translation")
        t = np.round(cols["t"], 6)
        # every trajectory row (10 Hz over 3 s: 31 rows) has its logged pose at the same t; the
        # physics writes the final row at t = duration without publishing it, so that one may
        # be missing from the recording (and only that one)
        expected = sorted(rows)
        if len(t) == len(expected) - 1:
            expected = expected[:-1]
        assert len(t) == len(expected) >= 30, (len(t), len(rows))
        np.testing.assert_allclose(t, expected, atol=1e-9)
        got = np.array([v[0] for v in cols["value"]])
        want = np.array([rows[x][:3] for x in t])
        # float32 in the .rrd (~1e-7 relative) and 6 decimals in the CSV: 2e-5 m is ample
        np.testing.assert_allclose(got, want, atol=2e-5)
        assert np.ptp(want[:, 0]) + np.ptp(want[:, 1]) > 0.1  # the boat did move
        sog = read_columns(rrd, f"/plots/{boat}/speed", "Scalars:scalars")
        np.testing.assert_allclose([v[0] for v in sog["value"]], [rows[x][3] for x in t],
                                   atol=2e-6)  # fmt: skip
