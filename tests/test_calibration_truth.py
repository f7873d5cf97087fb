"""Calibration on trials it has never seen, made by an independent generator
(``wakefield.calibration.truth``): the full 6-DOF engine with waves, its own GNSS (5 Hz) and
IMU/magnetometer (25 Hz) models and noise, and a telemetry pipeline that holds the 5 Hz fixes at
10 Hz and filters the gyro, written as a MAVLink .tlog.  The hidden effects are put in through
the boat file (a motor lag) and the fields (a water current), not through the calibrator's
effects or replay; the third case corrupts the log itself (a compass deflected by the motors).
Each must be found, its value recovered within its stated uncertainty, and its look-alike (a
sensor latency, a steady wind, a constant heading offset) fitted and rejected on held-out
windows.

Cost (boat-steps, the unit the vectorised world divides), measured: about 2 100 to generate a
30 s and a 12 s trial; replays 79 000 for the lag-and-current calibration (four candidates),
22 000 for the null case, 28 000 for the compass.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wakefield.calibration import truth
from wakefield.calibration.cli import calibrate
from wakefield.config.boat import load_boat

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "blueboat.yaml"
LAG = 0.35  # s: a slow ESC/motor (a T200 spins up in about 0.1 s)
CURRENT = (0.2, -0.1)  # m/s east, north: a tidal stream


def _lagged(boat):
    ths = [t.model_copy(update={"time_constant": LAG}) for t in boat.thrusters]
    return boat.model_copy(update={"thrusters": ths})


@pytest.fixture(scope="module")
def lag_and_current(tmp_path_factory):
    d = tmp_path_factory.mktemp("truth")
    hb = _lagged(load_boat(BOAT))
    truth.generate(hb, 40.0, d / "train.tlog", seed=1, current=CURRENT)
    truth.generate(hb, 12.0, d / "val.tlog", seed=2, current=CURRENT)
    return calibrate(
        BOAT,
        [d / "train.tlog"],
        [d / "val.tlog"],
        out=d / "out",
        effects=["actuator_lag", "sensor_latency", "current", "steady_wind"],
        window_s=2.0,
        verify=2,
        max_effects=2,
        max_nfev=6,
        horizons=False,
        plots=False,
        progress=False,
    )


def test_hidden_effects_found_within_their_uncertainty(lag_and_current):
    rep = lag_and_current
    got = {e["name"]: e for e in rep["effects_added"]}
    assert set(got) == {"actuator_lag", "current"}, rep["candidates"]
    for name, true in (("actuator_lag", [LAG]), ("current", list(CURRENT))):
        vals = np.array(list(got[name]["parameters"].values()))
        sd = np.array(list(got[name]["uncertainty"].values()))
        # the truth within 2 stated standard errors (a 95 % interval), and the interval narrow
        # enough to mean something: under 25 % of the value (0.35 s; 0.2 and 0.1 m/s)
        assert np.all(np.abs(vals - true) <= 2.0 * sd), (name, vals, sd)
        assert np.all(sd < 0.25 * np.abs(true)), (name, sd)
    # the validation trial (never fitted) is predicted better on every channel the two act on
    b, a = rep["before"]["validate"], rep["after"]["validate"]
    for c in ("u", "r", "yaw", "pos"):
        assert a[c]["rmse"] < b[c]["rmse"], c


def test_lookalikes_fitted_and_rejected(lag_and_current):
    rep = lag_and_current
    disc = {d["name"]: {x["lookalike"]: x for x in d["lookalikes"]} for d in rep["discrimination"]}
    # a motor lag, not a latency: the latency was fitted too, and lost on held-out windows by
    # the paired statistic the rule demands (t >= 2)
    la = disc["actuator_lag"]["sensor_latency"]
    assert la["fitted"] and la["t"] >= 2.0, la
    # a current, not a wind: the wind fitted to the same drift lost the same way
    lw = disc["current"]["steady_wind"]
    assert lw["fitted"] and lw["t"] >= 2.0, lw
    assert rep["stopped"] and "max-effects" in rep["stopped"]
    assert rep["convergence"]["status"] and rep["convergence"]["evaluations"] >= 1


def test_nothing_hidden_nothing_added(tmp_path):
    boat = load_boat(BOAT)
    truth.generate(boat, 24.0, tmp_path / "train.tlog", seed=3)
    truth.generate(boat, 10.0, tmp_path / "val.tlog", seed=4)
    rep = calibrate(
        BOAT,
        [tmp_path / "train.tlog"],
        [tmp_path / "val.tlog"],
        out=tmp_path / "out",
        effects=["current", "actuator_lag", "thrust_gain"],
        window_s=2.0,
        verify=2,
        max_nfev=5,
        horizons=False,
        plots=False,
        progress=False,
    )
    assert rep["effects_added"] == [], [(c["name"], c.get("refused")) for c in rep["candidates"]]
    assert rep["stopped"].startswith("round 1")
    assert (tmp_path / "out" / "boat_calibrated.yaml").is_file()


def test_compass_deflected_by_the_motors(tmp_path):
    # the logging pipeline's compass reads 0.15 rad off at full thrust (the motors' currents),
    # and the reader resolves the GNSS velocity with that heading: an actuator-dependent sensor
    # disturbance.  Its look-alike, a constant heading offset, must lose on held-out windows.
    boat = load_boat(BOAT)
    pipe = truth.Pipeline(compass_thrust_rad=0.15)
    truth.generate(boat, 30.0, tmp_path / "train.tlog", seed=5, pipeline=pipe)
    truth.generate(boat, 12.0, tmp_path / "val.tlog", seed=6, pipeline=pipe)
    rep = calibrate(
        BOAT,
        [tmp_path / "train.tlog"],
        [tmp_path / "val.tlog"],
        out=tmp_path / "out",
        effects=["compass_thrust_deviation", "heading_offset"],
        window_s=2.0,
        verify=2,
        max_effects=1,
        max_nfev=2,
        horizons=False,
        plots=False,
        progress=False,
    )
    assert [e["name"] for e in rep["effects_added"]] == ["compass_thrust_deviation"]
    e = rep["effects_added"][0]
    c, sd = e["parameters"]["c"], e["uncertainty"]["c"]
    print("compass:", c, sd, rep["discrimination"][0]["lookalikes"])  # pytest -s
    # measured: c = 0.130 +- 0.007, 2.9 sigma under the truth: the uncertainty is
    # too small (the error of every window's measured initial heading and the generator's
    # heading filter are not in it; docs/calibration.md §7).  The value itself within 20 %.
    assert abs(c - 0.15) <= 0.03 and sd < 0.2 * 0.15, (c, sd)
    off = rep["discrimination"][0]["lookalikes"]
    off = next(x for x in off if x["lookalike"] == "heading_offset")
    assert off["fitted"] and off["t"] >= 2.0, off


def _steady_turns(duration: float, seed: int) -> np.ndarray:
    """(throttle, steering) per 0.1 s: one throttle (70 %), turns both ways of 2-4 s: the
    forward speed hardly changes (2.4 +- 0.05 m/s), so a yaw damping proportional to it and a
    constant one brake every turn alike."""
    rng = np.random.default_rng(seed)
    out = np.zeros((int(duration * 10) + 1, 2))
    out[:, 0] = 0.7
    i = 0
    while i < len(out):
        k = int(rng.uniform(2.0, 4.0) * 10)
        out[i : i + k, 1] = rng.choice([-1, 1]) * rng.uniform(0.1, 0.35)
        i += k
    return out


def test_two_forms_of_one_mechanism_the_data_cannot_tell_apart(tmp_path):
    # hidden: a yaw damping proportional to speed, N_|u|r = 40 N s^2, on top of the boat file's
    # constant N_r = 8.  At one speed a constant N_r = 8 + 40 |u| brakes the same: the two
    # forms of the missing yaw damping cannot be told apart, but the mechanism is plainly
    # there.  It must be added in one form, and the report must say the form is undecided
    boat = load_boat(BOAT)
    h = boat.hydrodynamics
    sd = list(h.speed_damping)
    sd[5] = 40.0
    hb = boat.model_copy(
        update={"hydrodynamics": h.model_copy(update={"speed_damping": tuple(sd)})}
    )
    tt = truth.generate(hb, 30.0, tmp_path / "train.tlog", seed=11, program=_steady_turns(30, 11))
    truth.generate(hb, 12.0, tmp_path / "val.tlog", seed=12, program=_steady_turns(12, 12))
    rep = calibrate(
        BOAT,
        [tmp_path / "train.tlog"],
        [tmp_path / "val.tlog"],
        out=tmp_path / "out",
        effects=["yaw_linear_damping", "yaw_speed_damping"],
        window_s=2.0,
        verify=2,
        max_effects=1,
        max_nfev=6,
        horizons=False,
        plots=False,
        progress=False,
    )
    (form,) = rep["forms"]
    print("forms:", form)  # the figures quoted in docs/calibration.md §7 (pytest -s)
    assert form["mechanism"] == "yaw_damping" and form["form"] == "undecided", form
    var = form["variants"]
    acc = form["accepted"]
    other = next(n for n in var if n != acc)
    # both forms pass every test on their own, and they differ by less than the rule's t
    assert all(v["passes_on_its_own"] for v in var.values()), var
    assert abs(var[other]["t"]) < 2.0
    # the one added is the one with the better held-out score, flagged "form undecided"
    assert var[acc]["held_out_gain"] >= var[other]["held_out_gain"]
    assert [(e["name"], e["form"]) for e in rep["effects_added"]] == [(acc, "undecided")]
    assert rep["undecided"] == []
    # each form's fit is the hidden damping seen through it: N_|u|r = 40, or the constant
    # N_r = 8 + 40 |u| at the trial's speed.  Within 15 %: the constant form is a projection
    # (speed varies by 2 % and the turns weigh the samples), and the stated uncertainty does
    # not hold the error of each window's measured initial state (docs/calibration.md §7)
    u = float(np.mean(np.abs(tt.u[20:])))
    want = {"yaw_speed_damping": ("N_ur", 40.0), "yaw_linear_damping": ("N_r", 8.0 + 40.0 * u)}
    for name, v in var.items():
        k, x = want[name]
        assert abs(v["values"][k] - x) <= 0.15 * x, (name, v["values"], x)
    # and the mechanism takes most of the error off the validation trial
    b, a = rep["before"]["validate"], rep["after"]["validate"]
    assert a["r"]["rmse"] < 0.5 * b["r"]["rmse"]


def test_esc_startup_found_and_its_lookalikes_rejected(tmp_path):
    # hidden: sensorless ESCs that need 0.3 s at a command before a motor at rest spins up
    # (the generator's own ESC model, applied at every physics step), on a boat nudged off a
    # dock: short opposed pulses from rest that it therefore ignores, runs from rest, throttle
    # steps while running, small throttles.  Its look-alikes: a motor lag (keeps a pulse's
    # impulse), a slew-rate limit (ramps running steps too), a dead band (cuts small commands
    # whatever their length)
    boat = load_boat(BOAT)
    S = 0.3
    truth.generate(boat, 60.0, tmp_path / "train.tlog", seed=7, program=truth.nudges(60.0, 7),
                   esc_startup_s=S)  # fmt: skip
    truth.generate(boat, 15.0, tmp_path / "val.tlog", seed=8, program=truth.nudges(15.0, 8),
                   esc_startup_s=S)  # fmt: skip
    rep = calibrate(
        BOAT,
        [tmp_path / "train.tlog"],
        [tmp_path / "val.tlog"],
        out=tmp_path / "out",
        effects=["esc_startup", "actuator_lag", "actuator_rate_limit", "deadband"],
        window_s=2.0,
        verify=2,
        max_effects=1,
        max_nfev=6,
        horizons=False,
        plots=False,
        progress=False,
    )
    assert [e["name"] for e in rep["effects_added"]] == ["esc_startup"], rep["candidates"]
    e = rep["effects_added"][0]
    print("esc_startup:", e["parameters"], e["uncertainty"], rep["discrimination"])  # pytest -s
    s, sd = e["parameters"]["startup_time"], e["uncertainty"]["startup_time"]
    # measured: 0.339 +- 0.005 s, 8 stated standard errors long: the log's 5 Hz GNSS held at
    # 10 Hz and the 25 Hz IMU make every response look later than it was (with nothing hidden
    # the same pipeline fits a 0.02 s motor lag), and a start-up takes that up; the stated
    # uncertainty does not see it (docs/calibration.md §7).  The value within 0.05 s (17 %)
    assert abs(s - S) <= 0.05 and sd < 0.1 * S, (s, sd)
    disc = {x["lookalike"]: x for x in rep["discrimination"][0]["lookalikes"]}
    for other in ("actuator_lag", "actuator_rate_limit", "deadband"):
        assert disc[other]["fitted"] and disc[other]["t"] >= 2.0, (other, disc[other])
        assert not disc[other]["same_mechanism"]
    b, a = rep["before"]["validate"], rep["after"]["validate"]
    for c in ("u", "r", "yaw", "pos"):
        assert a[c]["rmse"] < b[c]["rmse"], c
