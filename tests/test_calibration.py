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


# -- log-reader defects: held GNSS, world-frame velocities, no velocity, torn cells, last sample


def test_noise_of_a_5hz_gnss_logged_at_10hz():
    # a 5 Hz receiver (sigma 0.02 m/s) logged at 10 Hz repeats every fix; on the repeated
    # series d2 sees only half the samples' noise: the estimate would be ~4x low.  The reader
    # drops the repeats first.  1000 fixes give the std to about +-5 %: 15 % tolerance.
    rng = np.random.default_rng(1)
    t5 = np.arange(0.0, 200.0, 0.2)
    fix = 0.5 * np.sin(0.2 * t5) + rng.normal(0, 0.02, len(t5))
    t10 = np.arange(0.0, 200.0, 0.1)
    held = fix[np.minimum(np.searchsorted(t5, t10 + 1e-9, side="right") - 1, len(fix) - 1)]
    z = np.zeros(len(t10))
    tr = build_trial(
        "g",
        "g.tlog",
        t10,
        {"x": (t10, z), "y": (t10, z), "yaw": (t10, z), "u": (t10, held)},
        {"a": (t10, np.full(len(t10), 1500.0))},
    )
    assert tr.noise["u"] == pytest.approx(0.02, rel=0.15)
    assert tr.rates["u"] == pytest.approx(5.0, rel=0.02)
    assert rsd.noise_level([tr])["u"] == pytest.approx(0.02, rel=0.15)


def _csv(tmp_path, header, rows, mapping):
    p = tmp_path / "log.csv"
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    m = tmp_path / "map.yaml"
    m.write_text(mapping)
    return p, m


def test_csv_world_frame_velocities_and_derived_velocities(tmp_path):
    # a boat heading north-east (compass 45 deg) at 2 m/s with a 0.3 m/s slip to starboard:
    # north/east velocities from its heading; surge/sway must come back exactly
    t = np.arange(0.0, 30.0, 0.1)
    psi = math.radians(45.0)  # compass
    u, v_stbd = 2.0, 0.3
    vn = u * math.cos(psi) - v_stbd * math.sin(psi)
    ve = u * math.sin(psi) + v_stbd * math.cos(psi)
    rows = [
        f"{ti:.1f},{vn * ti:.4f},{ve * ti:.4f},45.0,{vn:.4f},{ve:.4f},0.0,1700,1700" for ti in t
    ]
    head = "t,north,east,hdg,vn,ve,rate,pl,pr"
    base = (
        "time: {column: t}\nposition_frame: ned\nx: {column: north}\ny: {column: east}\n"
        "heading: {column: hdg}\nheading_units: deg\nheading_convention: compass\n"
        "yaw_rate: {column: rate}\nactuators: {left: {column: pl}, right: {column: pr}}\n"
    )
    p, m = _csv(tmp_path, head, rows, base + "velocity_north: {column: vn}\n"
                "velocity_east: {column: ve}\n")  # fmt: skip
    tr = read_trial(p, ["left", "right"], mapping=m)
    assert np.nanmax(np.abs(tr.data["u"] - u)) < 1e-3
    assert np.nanmax(np.abs(tr.data["v"] + v_stbd)) < 1e-3  # to port = - starboard
    assert any(i["kind"] == "derived" for i in tr.issues)
    # no velocity at all: derived from the positions (said so), not silently zero
    p, m = _csv(tmp_path, head, rows, base)
    tr = read_trial(p, ["left", "right"], mapping=m)
    d = next(i for i in tr.issues if i["kind"] == "derived")
    assert "position" in d["detail"]
    # a Savitzky-Golay derivative of a straight track at 1e-4 m rounding: exact to 1 mm/s
    assert np.nanmax(np.abs(tr.data["u"][5:-5] - u)) < 1e-3
    assert tr.segments  # derived, still usable


def test_csv_torn_rows_and_non_numeric_cells_are_recorded(tmp_path):
    t = np.arange(0.0, 10.0, 0.1)
    rows = [f"{ti:.1f},{ti:.3f},0.0,90.0,1.0,0.0,0.0,1600,1600" for ti in t]
    rows[17] = rows[17].replace(",1.0,", ",n/a,")  # non-numeric surge
    rows[40] = rows[40][:12]  # a torn row (the logger died mid-line)
    head = "t,x,y,hdg,surge,sway,rate,pl,pr"
    mp = (
        "time: {column: t}\nx: {column: x}\ny: {column: y}\nheading: {column: hdg}\n"
        "heading_units: deg\nsurge: {column: surge}\nsway: {column: sway}\n"
        "yaw_rate: {column: rate}\nactuators: {left: {column: pl}, right: {column: pr}}\n"
    )
    p, m = _csv(tmp_path, head, rows, mp)
    tr = read_trial(p, ["left", "right"], mapping=m)
    kinds = {i["kind"]: i for i in tr.issues}
    assert kinds["cells"]["column"] == "surge" and kinds["cells"]["lines"] == [19]
    assert kinds["torn"]["lines"] == [42]  # file line numbers (header = line 1)
    # a single missing cell is a dropout (interpolated over), not a broken log
    assert tr.data["u"][17] == pytest.approx(1.0) and tr.segments == [(0, len(tr.t))]


def test_tlog_has_no_false_gap_at_its_end(trial, tmp_path):
    meas, _ = trial
    path = syn.write_tlog(meas, tmp_path / "t.tlog")
    got = read_trial(path, ["left", "right"])
    assert not [i for i in got.issues if i["kind"] == "gap" and i["t0"] > got.t[-1] - 1.0]


# -- effects: physical ranges and what each does to the boat, the commands or the sensors


def test_every_parameter_has_a_physical_range():
    from wakefield.calibration.effects import CATALOG, admissible, apply_boat

    boat = load_boat(BOAT)
    for e in CATALOG:
        if not e.applies(boat):
            continue
        lo, hi = e.bounds(boat)
        assert np.all(lo < hi), e.name
        assert np.all((e.x0(boat) >= lo) & (e.x0(boat) <= hi)), e.name  # "off" is admissible
        if e.name.endswith("damping") or e.name in (
            "actuator_lag", "sensor_latency", "deadband", "esc_startup"
        ):  # fmt: skip
            assert np.all(lo >= 0.0), e.name  # a damping, a lag, a delay never below zero
        # the boat at either end of the range is still a physically admissible boat file
        for p in (lo, hi):
            assert admissible(apply_boat(boat, [(e, p)])) == [], (e.name, p)
    # and a boat the catalog could never produce is refused with the reason
    bad = boat.model_copy(
        update={"hydrodynamics": boat.hydrodynamics.model_copy(
            update={"linear_damping": tuple(tuple(30.0 * (i == j) for j in range(6))
                                            if i != 5 else (0, 80.0, 0, 0, 0, 8.0)
                                            for i in range(6))})}
    )  # fmt: skip
    assert any("dissipative" in b for b in admissible(bad))


def test_effect_hooks():
    from wakefield.calibration.effects import BY_NAME

    boat = load_boat(BOAT)
    # a weak second thruster: the first keeps its table (the total thrust falls)
    b = BY_NAME["thrust_asymmetry"].boat(boat, np.array([-0.3]))
    assert b.thrusters[0].table == boat.thrusters[0].table
    assert b.thrusters[1].table[-1][1] == pytest.approx(0.7 * boat.thrusters[1].table[-1][1])
    # a rate limit ramps a full-range step over its ramp time and passes small steps
    rl = BY_NAME["actuator_rate_limit"]
    assert rl.applies(boat)
    a = {"left": np.r_[np.full(5, 1100.0), np.full(30, 1900.0)], "right": np.full(35, 1500.0)}
    out = rl.commands(a, 0.1, np.array([1.0]))
    assert out["left"][5] == pytest.approx(1180.0) and out["left"][14] == pytest.approx(1900.0)
    assert np.all(out["right"] == 1500.0)
    # an ESC start-up of 0.3 s: a 0.2 s pulse from rest gives nothing, a 0.5 s command loses
    # its first 0.3 s, a step between two running commands passes whole, a reversal starts
    # again; 0.25 s: the third sample runs for half of it, at the command giving half its thrust
    es = BY_NAME["esc_startup"]
    n = 1500.0
    left = np.r_[[n] * 3, [1800.0] * 2, [n] * 3, [1800.0] * 5, [1900.0] * 2, [1200.0] * 5]
    a = {"left": left, "right": np.full(len(left), n)}
    out = es.commands(a, 0.1, np.array([0.3]), boat)["left"]
    assert np.all(out[:8] == n)  # the pulse is gone
    assert np.all(out[8:11] == n) and np.all(out[11:15] == left[11:15])  # 0.3 s lost, then whole
    assert np.all(out[15:18] == n) and np.all(out[18:] == 1200.0)  # the reversal restarts
    half = es.commands(a, 0.1, np.array([0.25]), boat)["left"]
    pw, th = zip(*boat.thrusters[0].table, strict=True)
    assert half[10] > n and np.interp(half[10], pw, th) == pytest.approx(
        0.5 * np.interp(1800.0, pw, th), rel=1e-3
    )
    assert np.all(es.commands(a, 0.1, np.array([0.0]), boat)["left"] == left)
    # a thrust that fades with time: the table at 120 s is (1 - 2 k) of the declared one
    tr = syn.generate(boat, syn.program(boat, 5.0, seed=1), [], seed=1)[0]
    tr.t = tr.t + 115.0
    fb = BY_NAME["thrust_fade_time"].window_boat(boat, np.array([0.05]), tr, 50)
    assert fb.thrusters[0].table[-1][1] == pytest.approx(0.9 * boat.thrusters[0].table[-1][1])
    # sensor effects: initial() undoes observe() at the window start
    ctx = {"t": np.arange(3) * 0.1, "thrust": np.array([0.8, 0.8, 0.8]), "meas0": {}}
    sim = {"yaw": np.full(3, 0.3), "u": np.full(3, 2.0), "v": np.full(3, 0.1), "r": np.zeros(3)}
    for name, p in (("heading_offset", 0.1), ("compass_thrust_deviation", 0.2),
                    ("yaw_rate_bias", 0.02)):  # fmt: skip
        e = BY_NAME[name]
        seen = e.observe(sim, ctx, np.array([p]))
        back = e.initial({k: float(v[0]) for k, v in seen.items()}, ctx, np.array([p]))
        for k in ("yaw", "u", "v", "r"):
            assert back[k] == pytest.approx(float(sim[k][0]), abs=1e-12), (name, k)
    # a compass deflected by 0.2 rad at full thrust reads 0.16 rad off at 80 % thrust
    seen = BY_NAME["compass_thrust_deviation"].observe(sim, ctx, np.array([0.2]))
    assert seen["yaw"][0] == pytest.approx(0.3 + 0.16)


def test_thruster_out_of_the_water_is_refused(tmp_path):
    from wakefield.calibration.cli import calibrate, immersion

    boat = load_boat(BOAT)
    assert all(e == pytest.approx(1.0) for e in immersion(boat).values())
    # at keel level the BlueBoat's T200 (radius 0.038 m) centre sits 1.25 cm under water:
    # the engine's linear immersion model keeps 0.5 + 0.0125 / 0.076 = 66 % of its thrust
    keel = boat.model_copy(
        update={"thrusters": [t.model_copy(update={"position": (*t.position[:2], 0.0)})
                              for t in boat.thrusters]}
    )  # fmt: skip
    assert all(e == pytest.approx(0.66, abs=0.03) for e in immersion(keel).values())
    high = boat.model_copy(
        update={"thrusters": [t.model_copy(update={"position": (*t.position[:2], 0.1)})
                              for t in boat.thrusters]}
    )  # fmt: skip
    f = tmp_path / "high.yaml"
    import yaml

    f.write_text(yaml.safe_dump(high.model_dump(mode="json", exclude_defaults=True)))
    with pytest.raises(ConfigError) as e:
        calibrate(f, [tmp_path / "none.tlog"], out=tmp_path / "o", progress=False)
    assert "high.yaml" in str(e.value) and "thrusters[left].position" in str(e.value)


def test_latency_is_replayed_on_every_sample(trial):
    # a latency L: the boat starts at the true time t0 - L with the commands of that time.  So
    # the replay with L = 0.3 s must equal, sample for sample, the replay without latency of the
    # same log with its commands logged 3 samples later; and no sample of a window is left
    # without a prediction (every candidate is scored on the same samples)
    from wakefield.calibration.effects import BY_NAME
    from wakefield.calibration.logs import Trial
    from wakefield.calibration.replay import make_windows, simulate_many

    meas, _ = trial
    boat = load_boat(BOAT)
    late = Trial(
        meas.name,
        meas.source,
        meas.t,
        meas.data,
        {k: np.r_[np.full(3, v[0]), v[:-3]] for k, v in meas.actuators.items()},
        meas.segments,
    )
    wins = [w for w in make_windows([meas], 3.0) if w.i0 >= 3]
    lat = BY_NAME["sensor_latency"]
    a = simulate_many(boat, [meas], wins, [[(lat, np.array([0.3]))]], dt=0.02)[0]
    b = simulate_many(boat, [late], wins, [[]], dt=0.02)[0]
    for sa, sb in zip(a, b, strict=True):
        for k in ("x", "y", "yaw", "u", "v", "r"):
            assert np.all(np.isfinite(sa[k])) and np.all(np.abs(sa[k]) < 1e3)
            # same physics, same order of operations: equal to rounding
            assert np.max(np.abs(sa[k] - sb[k])) < 1e-9, k


def test_csv_without_sog_column_gets_it_from_surge_and_sway(tmp_path):
    t = np.arange(0.0, 10.0, 0.1)
    rows = [f"{ti:.1f},{ti:.3f},0.0,90.0,3.0,4.0,0.0,1600,1600" for ti in t]
    mp = (
        "time: {column: t}\nx: {column: x}\ny: {column: y}\nheading: {column: hdg}\n"
        "heading_units: deg\nsurge: {column: surge}\nsway: {column: sway}\n"
        "yaw_rate: {column: rate}\nactuators: {left: {column: pl}, right: {column: pr}}\n"
    )
    p, m = _csv(tmp_path, "t,x,y,hdg,surge,sway,rate,pl,pr", rows, mp)
    tr = read_trial(p, ["left", "right"], mapping=m)
    assert np.nanmax(np.abs(tr.data["sog"] - 5.0)) < 1e-9


def test_a_fit_that_ends_worse_than_off_is_discarded():
    # a residual that is least with the effect off (z = 0); a fit started far away and stopped
    # after one evaluation ends worse than "off": the effect must be reported off, said so
    from wakefield.calibration.effects import BY_NAME
    from wakefield.calibration.fit import Problem, fit
    from wakefield.calibration.replay import Window

    boat = load_boat(BOAT)
    gain = BY_NAME["thrust_gain"]
    n = 20

    class Fake(Problem):
        def many(self, windows, variants):
            out = []
            for active in variants:
                z = (active[-1][1][0] - 1.0) / 0.1 if active else 0.0
                res = {c: np.zeros(n) for c in ("x", "y", "yaw", "v", "r", "sog")}
                res["u"] = np.full(n, z) + 0.01 * np.sin(np.arange(n))
                res.update(window=np.repeat([0, 1], n // 2), k=np.tile(np.arange(n // 2), 2),
                           i=np.arange(n), trial=np.zeros(n, int))  # fmt: skip
                out.append(res)
            return out

    prob = Fake(boat, [], {"u": 1.0})
    wins = [Window(0, 0, n // 2), Window(0, n // 2, n)]
    r0 = prob.many(wins, [[]])[0]
    mask = rsd.measured_mask(r0, {"u": 1.0})
    r_off = prob.vec(r0, mask)
    fr = fit(prob, wins, [], [gain], mask, z0=np.array([3.0]), max_nfev=1, r_off=r_off)
    assert fr.convergence["off_kept"] and fr.fitted[0][1][0] == pytest.approx(1.0)
    assert fr.sse == pytest.approx(float(r_off @ r_off))
    # and with room to converge the same fit finds "off" by itself
    fr = fit(prob, wins, [], [gain], mask, z0=np.array([3.0]), max_nfev=20, r_off=r_off)
    assert not fr.convergence["off_kept"] and fr.fitted[0][1][0] == pytest.approx(1.0, abs=1e-3)
