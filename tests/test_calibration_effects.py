"""Undeclared-effect tests: synthetic trials made with an effect the boat file does not declare
(sensor noise, 10 Hz sampling, dropouts, written as .tlog and CSV) are given to ``calibrate``
without telling it the effect; the right effect must be found first, its parameter recovered and
the validation error brought down to what the true model achieves on the same noisy data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wakefield.calibration import residuals as rsd
from wakefield.calibration import synthetic as syn
from wakefield.calibration.cli import calibrate
from wakefield.calibration.effects import BY_NAME, CATALOG
from wakefield.calibration.logs import read_trial
from wakefield.calibration.replay import make_windows, replay
from wakefield.config.boat import load_boat

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "blueboat.yaml"
WINDOW = 3.0

# hidden value and recovery tolerance per effect.  Tolerances: a few standard errors of the
# estimate on 24 s of data with the noise of synthetic.NOISE, measured on these trials, rounded
# up; each is well under the hidden value itself, so "effect off" can never pass.
HIDDEN = {
    "current": ([0.2, -0.1], 0.05),  # m/s
    "steady_wind": ([6.0, -4.0], 0.5),  # m/s (7.2 m/s: a moderate breeze)
    "actuator_lag": ([0.5], 0.15),  # s
    "deadband": ([110.0], 15.0),  # us (declared: 25; the ramps step 4-6 us per sample)
    "thrust_gain": ([0.7], 0.08),
    "thrust_speed_loss": ([0.25], 0.02),  # s/m: full-throttle thrust gone at 4 m/s
    "reverse_thrust_gain": ([0.6], 0.03),
    "thrust_asymmetry": ([0.15], 0.05),
    "payload": ([8.0], 3.0),  # kg on 15 kg
    "surge_linear_damping": ([20.0], 8.0),  # N s/m
    "surge_quadratic_damping": ([10.0], 2.0),  # N s^2/m^2 (declared: 11.4)
    "yaw_linear_damping": ([10.0], 4.0),  # N m s
    "yaw_speed_damping": ([6.0], 2.0),  # N s^2 (at 2 m/s as much as N_r = 12)
    "sway_yaw_coupling": ([8.0], 1.5),  # N s
    "heading_offset": ([0.15], 0.03),  # rad
    "sensor_latency": ([0.4], 0.12),  # s
}
FAST = {"current", "heading_offset", "thrust_asymmetry"}


# effects that need manoeuvres the default programme does not make (persistent excitation)
ASTERN = {"reverse_thrust_gain"}  # tight turns with one thruster astern


def _trials(tmp: Path, hidden, astern: bool = False):
    boat = load_boat(BOAT)
    train, _ = syn.generate(
        boat, syn.program(boat, 24.0, seed=1, astern=astern), hidden, seed=1, name="train"
    )
    val, _ = syn.generate(
        boat, syn.program(boat, 15.0, seed=2, astern=astern), hidden, seed=2, name="val"
    )
    syn.write_tlog(train, tmp / "train.tlog")
    syn.write_csv(val, tmp / "val.csv")
    (tmp / "map.yaml").write_text(syn.CSV_MAPPING)
    return boat


def _calibrate(tmp: Path) -> dict:
    """``calibrate`` on the trials of ``_trials``, not told which effect is hidden."""
    return calibrate(
        BOAT,
        [tmp / "train.tlog"],
        [tmp / "val.csv"],
        out=tmp / "out",
        mapping=tmp / "map.yaml",
        window_s=WINDOW,
        plots=False,
        progress=False,
    )


def _oracle(boat, val_path: Path, mapping: Path, hidden) -> dict:
    """Validation error of the true model (hidden effect on) on the same noisy data."""
    tr = read_trial(val_path, ["left", "right"], mapping=mapping)
    wins = make_windows([tr], WINDOW)
    sims, data = replay(boat, [tr], wins, hidden)
    return rsd.stats(rsd.pairs(data, wins, sims))


def test_catalog_is_covered():
    assert {e.name for e in CATALOG} == set(HIDDEN)


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=() if n in FAST else pytest.mark.slow) for n in HIDDEN]
)
def test_hidden_effect_is_found(name, tmp_path):
    vals, tol = HIDDEN[name]
    hidden = [(BY_NAME[name], np.array(vals))]
    boat = _trials(tmp_path, hidden, astern=name in ASTERN)
    rep = _calibrate(tmp_path)
    added = rep["effects_added"]
    assert added, f"nothing added; candidates: {rep['candidates']}"
    first = min(added, key=lambda e: e["round"])
    assert first["name"] == name, [(e["name"], e["parameters"]) for e in added]
    got = np.array(list(first["parameters"].values()))
    assert np.all(np.abs(got - np.array(vals)) <= tol), (got, vals)
    # the stated uncertainty is honest: the true value within 3.5 of it (the windows' noisy
    # initial states bias the estimate a little, which no residual-based error bar sees)
    sd = np.array(list(first["uncertainty"].values()))
    assert np.all(np.abs(got - np.array(vals)) <= 3.5 * sd), (got, sd, vals)
    # near the noise level: within 30 % (+ a sensor resolution) of the true model's error on
    # the same validation data, for every channel, and below the error before calibration
    oracle = _oracle(boat, tmp_path / "val.csv", tmp_path / "map.yaml", hidden)
    after, before = rep["after"]["validate"], rep["before"]["validate"]
    for c in ("u", "v", "r", "yaw", "pos"):
        floor = 1.3 * oracle[c]["rmse"] + rsd.FLOOR.get(c, 0.01)
        assert after[c]["rmse"] <= floor, (c, after[c]["rmse"], oracle[c]["rmse"])
    assert sum(after[c]["rmse"] / before[c]["rmse"] for c in ("u", "r", "pos")) < 3.0
    assert (tmp_path / "out" / "boat_calibrated.yaml").is_file()


def test_no_hidden_effect_adds_nothing(tmp_path):
    _trials(tmp_path, [])
    rep = _calibrate(tmp_path)
    assert rep["effects_added"] == [], rep["effects_added"]
    assert rep["status"] == "done"
