"""Analytic wind: directions, boundary-layer profiles, Kaimal gusts, discrete gusts, specs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

from wakefield.errors import ConfigError
from wakefield.fields.base import SumField
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.wind import KaimalGusts, build

CTX = BuildContext(base_dir=Path("."), seed=7, source_file="scen.yaml", key_prefix="fields.wind")


def test_direction_is_meteorological_from_compass_bearing():
    # a north wind (from 0 deg) blows towards the south: -y; an east wind (90) towards -x
    pts = np.array([[0.0, 0.0, 2.0]])
    north = build([{"type": "uniform", "speed": 5.0, "direction_from_deg": 0.0}], CTX)
    east = build([{"type": "uniform", "speed": 5.0, "direction_from_deg": 90.0}], CTX)
    sw = build([{"type": "uniform", "speed": 2.0, "direction_from_deg": 225.0}], CTX)
    np.testing.assert_allclose(north.sample(pts, 0)["velocity"], [[0, -5, 0]], atol=1e-12)
    np.testing.assert_allclose(east.sample(pts, 0)["velocity"], [[-5, 0, 0]], atol=1e-12)
    r = math.sqrt(2.0)  # south-west wind blows to the north-east
    np.testing.assert_allclose(sw.sample(pts, 0)["velocity"], [[r, r, 0]], atol=1e-12)
    # no wind under water
    np.testing.assert_array_equal(north.sample([[0, 0, -0.5]], 0)["velocity"], [[0, 0, 0]])


def test_log_profile_matches_its_formula():
    f = build([{"type": "profile", "speed": 10.0, "direction_from_deg": 270.0, "z0": 2e-4}], CTX)
    z = np.array([0.5, 2.0, 10.0, 30.0])
    v = f.sample(np.column_stack([np.zeros(4), np.zeros(4), z]), 0.0)["velocity"]
    # U(z) = U10 ln(z/z0) / ln(10/z0), DNV-RP-C205 2.3.2; hand values: ln(2/2e-4) = 9.2103,
    # ln(10/2e-4) = 10.8198 -> U(2) = 8.5125 m/s.  West wind blows towards +x.
    expected = 10.0 * np.log(z / 2e-4) / np.log(10.0 / 2e-4)
    np.testing.assert_allclose(v[:, 0], expected, rtol=1e-12)
    assert v[1, 0] == pytest.approx(8.5125, abs=1e-4)
    np.testing.assert_allclose(v[:, 1:], 0.0, atol=1e-12)
    assert v[2, 0] == pytest.approx(10.0, rel=1e-12)  # the reference height


def test_power_profile_matches_its_formula():
    f = build([{"type": "profile", "speed": 8.0, "law": "power", "alpha": 0.12}], CTX)
    z = np.array([1.0, 4.0, 10.0, 50.0])
    v = f.sample(np.column_stack([np.zeros(4), np.zeros(4), z]), 0.0)["velocity"]
    expected = 8.0 * (z / 10.0) ** 0.12  # U(z) = U10 (z/10)^alpha
    np.testing.assert_allclose(-v[:, 1], expected, rtol=1e-12)  # north wind: -y
    assert -v[0, 1] == pytest.approx(6.0686, abs=1e-4)  # 8 * exp(-0.12 ln 10) by hand


def _gusts(seed: int = 7, spec_seed: int = 0) -> KaimalGusts:
    ctx = BuildContext(base_dir=Path("."), seed=seed, source_file="s.yaml")
    spec = {"type": "gusts", "mean_speed": 10.0, "std": 1.5, "seed": spec_seed}
    g = build([spec], ctx)
    assert isinstance(g, KaimalGusts)
    return g


def test_gusts_have_the_target_std_over_a_long_record():
    g = _gusts()
    # The record is scaled to the target std over its length, so its std alone cannot fail.
    # Undo the scale (the field reports it as band_variance_fraction): the record's variance
    # must then be the Kaimal integral over its frequency lines 1/T .. f_Nyquist - 1/T, closed
    # form (1 + 6 a f1)^(-2/3) - (1 + 6 a f2)^(-2/3) over [df/2, f_N - df/2] (midpoint rule;
    # a = L/U).  The amplitudes are deterministic, so this holds for every seed: measured 4e-6.
    a, df, f_n = g.length_scale / g.mean_speed, 1 / g.period, 0.5 / g.dt
    band = (1 + 6 * a * 0.5 * df) ** (-2 / 3) - (1 + 6 * a * (f_n - 0.5 * df)) ** (-2 / 3)
    raw = g.fluctuations(np.arange(g.n) * g.dt)[0] * math.sqrt(g.band_variance_fraction[0])
    assert raw.var() / 1.5**2 == pytest.approx(band, rel=1e-3)
    # one full record (3600 s) sampled at 10 Hz between the record's own samples: the variance
    # is the target up to the damping of linear interpolation (< 1 %); the issue asks 5 %.
    t = np.arange(0.0, 3600.0, 0.1) + 0.0137
    u = g.fluctuations(t)
    assert u[0].std() == pytest.approx(1.5, rel=0.05)
    assert abs(u[0].mean()) < 0.02  # zero mean (the DC term is zero)
    np.testing.assert_array_equal(u[1:], 0.0)  # default: longitudinal only
    # the Field interface gives the same series along the downwind direction (from 0 -> -y)
    pts = np.array([[0.0, 0.0, 3.0], [50.0, -20.0, 8.0]])
    for tt in (0.0, 123.4, 3599.9):
        v = g.sample(pts, tt)["velocity"]
        np.testing.assert_allclose(v[:, 1], -g.fluctuations([tt])[0, 0], rtol=1e-12)


def test_gust_spectrum_follows_kaimal():
    g = _gusts()
    fs = 20.0  # the record's own samples (dt = 0.05 s): no interpolation in the estimate
    x = g.fluctuations(np.arange(int(3600 * fs)) / fs)[0]
    f, P = welch(x, fs=fs, nperseg=4096)
    S = g.target_spectrum(f)
    # Band 0.02-2 Hz in five log-spaced sub-bands.  Tolerance 15 % per sub-band: the lowest
    # holds only 2 Welch bins (df = 0.0049 Hz) averaged over 34 half-overlapping segments, a
    # relative standard error of ~13 % for a Gaussian process (less here: the amplitudes are
    # deterministic, only the phases random); and the record is rescaled by +2.4 % in variance
    # to put back what lies outside [1/T, f_Nyquist] (band_variance_fraction).  Whole band:
    # 6 %.  Over seeds 0-11 the worst sub-band was 9 % and the worst whole band 5 %.
    edges = np.logspace(np.log10(0.02), np.log10(2.0), 6)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        m = (f >= a) & (f < b)
        assert P[m].sum() / S[m].sum() == pytest.approx(1.0, abs=0.15), (a, b)
    m = (f >= 0.02) & (f < 2.0)
    assert P[m].sum() / S[m].sum() == pytest.approx(1.0, abs=0.06)
    assert g.band_variance_fraction[0] == pytest.approx(0.976, abs=0.002)


def test_kaimal_spectrum_integrates_to_the_variance():
    from scipy.integrate import quad

    from wakefield.fields.wind import kaimal_spectrum

    # int_0^inf 4a/(1+6af)^(5/3) df = 1 exactly (IEC 61400-1 Kaimal form)
    val, _ = quad(lambda f: float(kaimal_spectrum(f, 2.0, 56.7, 10.0)), 0, np.inf, limit=200)
    assert val == pytest.approx(4.0, rel=1e-6)


def test_same_seed_same_series_other_seed_other_series():
    t = np.linspace(0, 600, 2001)
    a = _gusts(seed=7).fluctuations(t)
    b = _gusts(seed=7).fluctuations(t)
    c = _gusts(seed=8).fluctuations(t)
    d = _gusts(seed=7, spec_seed=1).fluctuations(t)
    np.testing.assert_array_equal(a, b)
    # other seeds: independent series, correlation near 0 (|r| < 0.3 over 600 s of a process
    # with ~6 s integral time scale: ~100 independent samples, standard error ~0.1)
    for other in (c, d):
        assert not np.allclose(a, other)
        assert abs(np.corrcoef(a[0], other[0])[0, 1]) < 0.3


def test_frozen_turbulence_is_a_shift_along_the_wind():
    ctx = BuildContext(base_dir=Path("."), seed=1, source_file="s.yaml")
    spec = {
        "type": "gusts",
        "mean_speed": 8.0,
        "turbulence_intensity": 0.1,
        "direction_from_deg": 270.0,  # from the west: downwind +x
        "frozen": True,
        "std_ratios": [1.0, 0.8, 0.5],
    }
    g = build([spec], ctx)
    # Taylor: u'(x, t) = u'(0, t - x/U); 40 m downwind at t sees what x = 0 saw 5 s earlier
    v_up = g.sample([[0.0, 3.0, 5.0]], 10.0)["velocity"]
    v_dn = g.sample([[40.0, 3.0, 5.0]], 15.0)["velocity"]
    np.testing.assert_allclose(v_dn, v_up, rtol=1e-9, atol=1e-12)
    u = g.fluctuations(np.arange(0, 3600, 0.05))
    np.testing.assert_allclose(u.std(axis=1), [0.8, 0.64, 0.4], rtol=1e-9)  # 0.1 * 8 * ratios


def test_gust_event_shape():
    f = build(
        [
            {
                "type": "gust_event",
                "start": 10.0,
                "rise": 2.0,
                "hold": 3.0,
                "decay": 4.0,
                "peak": 6.0,
                "direction_from_deg": 180.0,  # from the south: +y
            }
        ],
        CTX,
    )
    p = [[0.0, 0.0, 2.0]]
    # (1 - cos(pi tau / rise)) / 2 rising, 1 holding, (1 + cos(pi tau / decay)) / 2 decaying
    for t, s in [(9.9, 0.0), (11.0, 0.5), (12.0, 1.0), (14.0, 1.0), (17.0, 0.5), (19.5, 0.0)]:
        assert f.sample(p, t)["velocity"][0, 1] == pytest.approx(6.0 * s, abs=1e-12), t


def test_specs_superpose():
    f = build_field(
        "wind",
        [
            {"type": "profile", "speed": 10.0, "direction_from_deg": 270.0},
            {"type": "uniform", "speed": 1.0, "direction_from_deg": 180.0},
        ],
        CTX,
    )
    assert isinstance(f, SumField)
    v = f.sample([[0.0, 0.0, 10.0]], 0.0)["velocity"]
    np.testing.assert_allclose(v, [[10.0, 1.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("spec", "key", "words"),
    [
        ({"type": "breeze"}, "fields.wind[0].type", "one of"),
        ({"type": "uniform"}, "fields.wind[0].speed", "required"),
        ({"type": "uniform", "speed": 3, "direction": 10}, "fields.wind[0].direction", "unknown"),
        ({"type": "gusts", "mean_speed": 5.0}, "fields.wind[0]", "exactly one of"),
        ({"type": "profile", "speed": -1}, "fields.wind[0].speed", "greater than or equal"),
    ],
)
def test_bad_specs_name_the_file_and_key(spec, key, words):
    with pytest.raises(ConfigError) as ei:
        build([spec], CTX)
    assert ei.value.file == "scen.yaml"
    assert ei.value.key == key
    assert words in ei.value.expected
