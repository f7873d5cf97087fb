"""``wakefield run``: the services run as separate processes, agree with ``--inproc``, and the
orchestrator leaves no process behind whatever happens."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

REPO = Path(__file__).resolve().parents[1]

SCENARIO = """\
name: tiny
seed: {seed}
duration: {duration}
physics: {{dt: 0.001, field_rate_hz: 20, output_rate_hz: 10}}
fields:
  water: [{{type: uniform, velocity: [0.2, 0.1]}}]
  wind: [{{type: uniform, speed: 3.0, direction_from_deg: 270}}]
  waves: [{{type: regular, height: 0.1, period: 2.0, direction_deg: 0}}]
boats:
  - id: b1
    boat: {boats}/differential.yaml
    start: {{x: 0, y: 0, yaw_deg: 0}}
    controller: {{type: los, waypoints: [[10, 0], [10, 10]], speed: 1.0}}
"""


def write_scenario(tmp_path: Path, *, seed: int = 7, duration: float = 4.0, **kw) -> Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(SCENARIO.format(seed=seed, duration=duration, boats=REPO / "boats", **kw))
    return p


def wakefield(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "wakefield", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
    )


def read_traj(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    num = [i for i, h in enumerate(header) if h != "boat"]
    data = np.array([[float(r[i]) if r[i] else np.nan for i in num] for r in body])
    return [header[i] for i in num], data


@pytest.fixture(scope="module")
def both_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runs")
    scen = write_scenario(tmp)
    out = {}
    for mode in ("inproc", "services"):
        d = tmp / mode
        args = ["run", str(scen), "--out", str(d), "--no-progress", "--no-plots"]
        res = wakefield(*args, *(["--inproc"] if mode == "inproc" else []))
        assert res.returncode == 0, res.stderr[-3000:] + res.stdout[-2000:]
        out[mode] = d
    return out


def test_services_run_matches_inproc(both_runs):
    cols_a, a = read_traj(both_runs["inproc"] / "trajectory.csv")
    cols_b, b = read_traj(both_runs["services"] / "trajectory.csv")
    assert cols_a == cols_b
    assert a.shape == b.shape and a.shape[0] >= 40  # 4 s at 10 Hz, + the final row
    # Field values travel as binary float64, the loop and the query times are the same, so the
    # two runs are the same computation: equal to the 6 decimals trajectory.csv keeps.
    np.testing.assert_allclose(a, b, rtol=0, atol=2e-6)
    assert np.nanmax(np.abs(a[:, cols_a.index("x")])) > 0.5  # and the boat did move


def test_summary_records_seed_config_and_processes(both_runs):
    s = json.loads((both_runs["services"] / "summary.json").read_text())
    assert s["status"] == "ok" and s["seed"] == 7 and len(s["config_hash"]) == 16
    assert abs(s["duration_s"] - 4.0) < 1e-9
    assert s["real_time_factor"] > 0
    procs = s["processes"]
    assert {"water", "wind", "waves", "physics"} <= set(procs)
    for pid in procs.values():  # none left after the run
        assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    # the physics got its fields from the services: their info came back over Zenoh
    assert s["field_info"]["waves"]["kind"] == "waves"
    cfg = json.loads((both_runs["services"] / "config.json").read_text())
    assert cfg["seed"] == 7 and cfg["scenario"]["name"] == "tiny"
    for name in ("water", "wind", "waves", "physics"):
        assert (both_runs["services"] / "logs" / f"{name}.log").exists()


def _children_of(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _start_long_run(tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    scen = write_scenario(tmp_path, duration=600.0)
    out = tmp_path / "long"
    proc = subprocess.Popen(
        [sys.executable, "-m", "wakefield", "run", str(scen), "--out", str(out),
         "--no-progress", "--no-plots", "--realtime", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
        # as from a terminal, whatever started this test (a background job ignores SIGINT)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        names = [" ".join(c.cmdline()) for c in _children_of(proc.pid)]
        if any("serve physics" in n for n in names) and (out / "trajectory.csv").exists():
            if (out / "trajectory.csv").stat().st_size > 200:
                return proc, out
        time.sleep(0.2)
    proc.kill()
    raise AssertionError("long run did not start")


@pytest.fixture
def long_run(tmp_path):
    """A 600 s real-time run; whatever a test does to it, nothing is left running afterwards."""
    proc, out = _start_long_run(tmp_path)
    kids = _children_of(proc.pid)
    try:
        yield proc, out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for c in kids:
            try:
                c.kill()
            except psutil.NoSuchProcess:
                pass


def test_a_crashing_physics_fails_the_run_stops_the_others_and_keeps_the_summary(long_run):
    proc, out = long_run
    kids = _children_of(proc.pid)
    physics = next(c for c in kids if "serve physics" in " ".join(c.cmdline()))
    physics.send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 3
    assert "physics was killed by SIGKILL" in err
    gone, alive = psutil.wait_procs(kids, timeout=10)
    assert not alive, f"left behind: {alive}"
    # what was computed before the crash is still readable, and the hub wrote the summary
    _, traj = read_traj(out / "trajectory.csv")
    assert traj.shape[0] > 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "SIGKILL" in s["error"] and s["summary_by"] == "hub"
    assert s["duration_s"] == pytest.approx(traj[-1, 0], abs=1e-6)  # rebuilt from the rows


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl_c", "sigterm"])
def test_ctrl_c_or_sigterm_stops_every_child(long_run, sig):
    proc, out = long_run
    kids = _children_of(proc.pid)
    assert len(kids) >= 4
    proc.send_signal(sig)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    gone, alive = psutil.wait_procs(kids, timeout=10)
    assert not alive, f"left behind: {alive}"
    s = json.loads((out / "summary.json").read_text())  # partial outputs stay readable
    assert s["status"] in ("stopped", "failed")


def test_bad_field_spec_is_a_clear_error_from_the_service(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(
        "name: bad\nduration: 2\nfields:\n  water: [{type: uniform, velocity: fast}]\n"
        f"boats: [{{id: b1, boat: {REPO / 'boats' / 'differential.yaml'}}}]\n"
    )
    res = wakefield("run", str(p), "--out", str(tmp_path / "o"), "--no-progress", "--no-plots")
    assert res.returncode != 0
    assert "service 'water' exited" in res.stderr
    assert "fields.water[0]" in res.stderr and str(p) in res.stderr
