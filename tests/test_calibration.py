"""Log readers (.tlog, .bin, mapped CSV), broken-log detection, residual statistics and the
command line of ``wakefield calibrate``."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.calibration import residuals as rsd
from wakefield.calibration import synthetic as syn
from wakefield.calibration.cli import add_arguments, main
from wakefield.calibration.logs import CsvMapping, build_trial, read_csv, read_trial
from wakefield.config.boat import load_boat
from wakefield.errors import ConfigError, DataError

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "blueboat.yaml"


@pytest.fixture(scope="module")
def trial():
    boat = load_boat(BOAT)
    meas, truth = syn.generate(boat, syn.program(boat, 12.0, seed=3), [], seed=3)
    return meas, truth


@pytest.mark.parametrize("fmt", ["tlog", "bin", "csv"])
def test_readers_round_trip(trial, fmt, tmp_path):
    meas, _ = trial
    path = {"tlog": syn.write_tlog, "bin": syn.write_bin, "csv": syn.write_csv}[fmt](
        meas, tmp_path / f"t.{fmt}"
    )
    (tmp_path / "m.yaml").write_text(syn.CSV_MAPPING)
    got = read_trial(path, ["left", "right"], mapping=tmp_path / "m.yaml")
    n = min(len(got.t), len(meas.t))
    # tolerances: the resolution of each format: GLOBAL_POSITION_INT / GPS lat-lon 1e-7 deg
    # (1.1 cm north, 0.5 cm east at 63 deg N) plus the 1-2 ms offset between the messages of one
    # sample at up to 3 m/s (0.6 cm); velocities in cm/s (0.5 cm/s rounding, and the .bin's
    # ground course); the .bin has no yaw rate (differentiated heading: noise 0.01 rad * sqrt(2)
    # / 0.1 s = 0.14 rad/s, so only its mean is checked)
    tol = {"x": 0.02, "y": 0.02, "yaw": 0.003, "u": 0.01, "v": 0.01, "r": 1e-4}
    if fmt == "csv":
        tol = {k: 1e-3 for k in tol}
    for k, tl in tol.items():
        d = got.data[k][:n] - meas.data[k][:n]
        if k in ("x", "y") and fmt != "csv":
            d = d - d[np.flatnonzero(np.isfinite(d))[0]]  # the log's origin is its first fix
        if fmt == "bin" and k == "r":
            assert abs(np.nanmean(d)) < 0.02
            continue
        assert np.nanmax(np.abs(d)) < tl, (k, np.nanmax(np.abs(d)))
    for a in ("left", "right"):
        # PWM is an integer on every format (the mirrored CSV channel too)
        assert np.max(np.abs(got.actuators[a][:n] - meas.actuators[a][:n])) <= 0.5 + 1e-9
    assert got.segments, got.issues


def test_csv_errors_name_file_and_column(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("time,x\n0,1\n0.1,2\n")
    m = CsvMapping.model_validate(
        {
            "time": {"column": "time"},
            "x": {"column": "x"},
            "y": {"column": "north"},
            "actuators": {"left": {"column": "pwm"}},
        }
    )
    with pytest.raises(DataError) as e:
        read_csv(p, m, "map.yaml")
    assert "bad.csv" in str(e.value) and "'north'" in str(e.value) and "map.yaml" in str(e.value)
    bad_map = tmp_path / "m.yaml"
    bad_map.write_text("time: {column: t}\nactuators: {left: {colum: a}}\n")
    with pytest.raises(ConfigError) as e:
        read_trial(p, ["left"], mapping=bad_map)
    assert "m.yaml" in str(e.value) and "actuators.left" in str(e.value)
    with pytest.raises(DataError, match="mapping"):
        read_trial(p, ["left"])
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(DataError, match="GLOBAL_POSITION_INT"):
        read_trial(junk, ["left", "right"])


def test_broken_and_dry_segments_are_reported():
    t = np.arange(0.0, 40.0, 0.1)
    n = len(t)
    x = 1.5 * t
    x[150:] += 100.0  # a fix jump at 15 s
    yaw = np.zeros(n)
    keep = np.ones(n, bool)
    keep[250:262] = False  # 1.2 s without any navigation data at 25 s
    pwm = np.full(n, 1700.0)
    x[300:] = x[299]  # from 30 s: full thrust but no motion (out of the water)
    ch = {
        k: (t[keep], v[keep])
        for k, v in (("x", x), ("y", np.zeros(n)), ("yaw", yaw), ("u", np.full(n, 1.5)))
    }
    tr = build_trial("t", "t.csv", t, ch, {"left": (t, pwm), "right": (t, pwm)})
    kinds = {i["kind"] for i in tr.issues}
    assert {"jump", "gap", "dry"} <= kinds, tr.issues
    # the usable stretches: 0-15 s and 15.1-25 s; the dry end and the 25-26.2 s hole are out
    ends = [(tr.t[a], tr.t[b - 1]) for a, b in tr.segments]
    assert all(b <= 30.0 for _, b in ends) and len(ends) == 2, ends
    dry = next(i for i in tr.issues if i["kind"] == "dry")
    # the speed is smoothed over 2 s before the test: the onset is found up to 1 s late
    assert 30.0 <= dry["t0"] <= 31.1, dry


def test_stats_and_noise_estimate():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 60.0, 0.1)
    smooth = np.sin(0.3 * t)
    tr = build_trial(
        "n",
        "n",
        t,
        {"x": (t, smooth + rng.normal(0, 0.05, len(t))), "y": (t, 0 * t), "yaw": (t, 0 * t)},
        {"a": (t, np.full(len(t), 1500.0))},
    )
    # second-difference estimator: the smooth part adds (0.3^2 * 0.1^2)^2 ~ 1e-6: negligible;
    # 600 samples give the std to about +-6 % (1/sqrt(2 n)) -> 15 % tolerance
    assert rsd.noise_level([tr])["x"] == pytest.approx(0.05, rel=0.15)
    res = {c: np.array([0.0, 1.0, -1.0, 3.0]) for c in ("x", "y", "yaw", "u", "v", "r", "sog")}
    res["pos"] = np.hypot(res["x"], res["y"])
    res["k"] = np.array([0, 1, 2, 3])
    s = rsd.stats(res)["u"]  # the first sample of a window is the initial state: not counted
    assert s["mae"] == pytest.approx(5 / 3) and s["rmse"] == pytest.approx(math.sqrt(11 / 3))
    assert s["bias"] == pytest.approx(1.0)


def test_cli_on_bin_with_nothing_to_find(trial, tmp_path):
    meas, _ = trial
    syn.write_bin(meas, tmp_path / "a.bin")
    p = argparse.ArgumentParser()
    add_arguments(p)
    ns = p.parse_args(
        [
            "--boat",
            str(BOAT),
            "--log",
            str(tmp_path / "a.bin"),
            "--out",
            str(tmp_path / "out"),
            "--quiet",
            "--effects",
            "current",
            "thrust_gain",
        ]
    )
    assert main(ns) == 0
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["status"] == "done" and rep["effects_added"] == []
    for split in ("train", "validate"):
        for c in ("u", "r", "pos"):
            assert {"mae", "rmse"} <= set(rep["before"][split][c]) and c in rep["after"][split]
    md = (tmp_path / "out" / "report.md").read_text()
    assert "| u |" in md and "replay_" in md
    assert (tmp_path / "out" / "boat_calibrated.yaml").is_file()
    load_boat(tmp_path / "out" / "boat_calibrated.yaml")  # a valid boat file
    bad = p.parse_args(
        [
            "--boat",
            str(BOAT),
            "--log",
            str(tmp_path / "nope.tlog"),
            "--out",
            str(tmp_path / "o2"),
            "--quiet",
        ]
    )
    assert main(bad) == 2
