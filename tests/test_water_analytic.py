"""Analytic currents against their formulas, and the scenario builder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wakefield.errors import ConfigError
from wakefield.fields.base import SumField
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.water.analytic import (
    ChannelCurrent,
    TurbulentCurrent,
    VortexCurrent,
)

CTX = BuildContext(base_dir=Path("."), seed=7, source_file="scn.yaml", key_prefix="fields.water")


def P(*xy):
    return np.array([[x, y, 0.0] for x, y in xy])


def test_uniform_and_sum():
    f = build_field("water", [{"type": "uniform", "velocity": [0.3, -0.1], "depth": 4}], CTX)
    s = f.sample(P((0, 0), (1e4, -1e4)), 5.0)
    np.testing.assert_array_equal(s["velocity"], [[0.3, -0.1, 0.0]] * 2)
    assert s["depth"].tolist() == [4.0, 4.0] and s["inside"].all()
    two = build_field(
        "water",
        [{"type": "uniform", "velocity": [0.3, 0]}, {"type": "uniform", "velocity": [0, 0.2]}],
        CTX,
    )
    assert isinstance(two, SumField)
    np.testing.assert_allclose(two.sample(P((1, 2)), 0)["velocity"], [[0.3, 0.2, 0.0]])
    assert np.isinf(two.sample(P((1, 2)), 0)["depth"][0])  # no depth given: unknown


def test_channel_profile_fast_in_the_middle_zero_at_banks():
    # a channel running north (90 deg) through (10, 0), 20 m wide, 1.5 m/s on the axis
    c = ChannelCurrent(point=(10, 0), direction_deg=90, width=20, max_speed=1.5, depth=3)
    s = c.sample(P((10, 5), (0, 5), (15, 5), (25, 5)), 0.0)
    np.testing.assert_allclose(s["velocity"][0], [0, 1.5, 0], atol=1e-15)
    np.testing.assert_allclose(s["velocity"][1], [0, 0, 0], atol=1e-15)  # on the bank
    # 1/7 power law: 5 m from a 10 m half width -> (0.5)^(1/7) of the axis speed
    assert s["velocity"][2, 1] == pytest.approx(1.5 * 0.5 ** (1 / 7), rel=1e-12)
    assert s["inside"].tolist() == [True, True, True, False]
    assert s["depth"].tolist() == [3.0, 3.0, 3.0, 0.0]
    par = ChannelCurrent(
        point=(0, 0), direction_deg=0, width=20, max_speed=2.0, profile="parabolic"
    )
    # parabolic: u = U (1 - (2 s / W)^2); s = 5 -> 0.75 U
    assert par.sample(P((3, 5)), 0)["velocity"][0, 0] == pytest.approx(1.5, rel=1e-12)


@pytest.mark.parametrize("model", ["rankine", "lamb_oseen"])
def test_vortex_peak_and_far_field(model):
    v = VortexCurrent(center=(5, 5), radius=10, max_speed=2.0, model=model)
    r = np.linspace(0.5, 60, 2000)
    s = v.sample(np.column_stack([5 + r, np.full_like(r, 5), 0 * r]), 0.0)
    vt = s["velocity"][:, 1]  # east of the centre, counter-clockwise flow is northward
    assert np.all(s["velocity"][:, 0] == pytest.approx(0.0, abs=1e-12))
    i = int(np.argmax(vt))
    assert r[i] == pytest.approx(10.0, abs=0.05)  # the peak at R, within the 0.03 m sampling
    assert vt[i] == pytest.approx(2.0, rel=2e-3)  # the sample nearest R (Rankine: a cusp)
    at_r = v.sample(P((15, 5)), 0.0)["velocity"][0, 1]
    assert at_r == pytest.approx(2.0, rel=1e-9)  # exactly V at r = R (1.12091 rc to 6 digits)
    # far field: potential vortex v = Gamma / (2 pi r); at r = 60 m the Lamb-Oseen core term
    # exp(-60^2/rc^2) is 1e-12, so both models give Gamma/(2 pi 60) with their own Gamma
    gamma = 2 * np.pi * 10 * 2.0 if model == "rankine" else 2 * np.pi * 10 * 2.0 / 0.715332
    assert vt[-1] == pytest.approx(gamma / (2 * np.pi * 60), rel=1e-4)
    cw = VortexCurrent(center=(5, 5), radius=10, max_speed=2.0, model=model, clockwise=True)
    assert cw.sample(P((15, 5)), 0)["velocity"][0, 1] == pytest.approx(-2.0, rel=1e-4)


def test_tidal_add_and_multiply():
    add = build_field(
        "water", [{"type": "tidal", "amplitude": 0.5, "period": 100, "direction_deg": 90}], CTX
    )
    np.testing.assert_allclose(add.sample(P((0, 0)), 0.0)["velocity"], [[0, 0.5, 0]], atol=1e-15)
    np.testing.assert_allclose(add.sample(P((0, 0)), 50.0)["velocity"], [[0, -0.5, 0]], atol=1e-12)
    mul = build_field(
        "water",
        [
            {"type": "uniform", "velocity": [1.0, 0.0], "depth": 2},
            {"type": "tidal", "amplitude": 1.0, "period": 100, "mode": "multiply"},
        ],
        CTX,
    )
    # f(t) = cos(2 pi t / T): the river reverses at half period and stops at a quarter
    assert mul.sample(P((0, 0)), 0.0)["velocity"][0, 0] == pytest.approx(1.0)
    assert mul.sample(P((0, 0)), 25.0)["velocity"][0, 0] == pytest.approx(0.0, abs=1e-12)
    assert mul.sample(P((0, 0)), 50.0)["velocity"][0, 0] == pytest.approx(-1.0)
    assert mul.sample(P((0, 0)), 50.0)["depth"][0] == 2.0  # only velocity is scaled
    assert mul.info().extra["tidal"]["mode"] == "multiply"


def test_turbulence_std_divergence_and_determinism():
    spec = {"type": "turbulence", "std": 0.2, "length_scale": 10.0, "time_scale": 30, "seed": 4}
    f = build_field("water", [spec], CTX)
    g = build_field("water", [spec], CTX)
    other = build_field("water", [{**spec, "seed": 5}], CTX)
    rng = np.random.default_rng(0)
    pts = np.column_stack(
        [rng.uniform(0, 2000, 20000), rng.uniform(0, 2000, 20000), np.zeros(20000)]
    )
    a = f.sample(pts, 12.0)["velocity"]
    np.testing.assert_array_equal(a, g.sample(pts, 12.0)["velocity"])  # same seeds: identical
    assert not np.allclose(a, other.sample(pts, 12.0)["velocity"])
    # std per component: a 2 km square holds ~200 integral scales, 20 000 points; the sample
    # std was within 1.2 % of 0.2 m/s for 20 seeds, so 5 % leaves margin but catches a wrong
    # normalisation (a factor sqrt(2) is 41 %)
    assert a[:, 0].std() == pytest.approx(0.2, rel=0.05)
    assert a[:, 1].std() == pytest.approx(0.2, rel=0.05)
    assert abs(a[:, :2].mean()) < 0.05
    # divergence-free: central differences with h = 0.1 mm have an O(h^2) truncation error,
    # measured 4.8e-8 1/s (it scales 100x per 10x h), against |du/dx| up to 0.57 1/s
    t: TurbulentCurrent = f
    h = 1e-4
    x = pts[:200]
    dudx = (
        t.sample(x + [h, 0, 0], 3.0)["velocity"][:, 0]
        - t.sample(x - [h, 0, 0], 3.0)["velocity"][:, 0]
    ) / (2 * h)
    dvdy = (
        t.sample(x + [0, h, 0], 3.0)["velocity"][:, 1]
        - t.sample(x - [0, h, 0], 3.0)["velocity"][:, 1]
    ) / (2 * h)
    assert np.abs(dudx + dvdy).max() < 1e-6
    assert np.abs(dudx).max() > 1e-2  # the field does vary
    # and changes in time
    assert not np.allclose(a, f.sample(pts, 40.0)["velocity"])
    assert f.info().seed == 4 and f.info().extra["run_seed"] == 7


def test_builder_errors_name_file_and_key():
    cases = [
        ([{"type": "whirlpool"}], "fields.water[0].type"),
        ([{"velocity": [1, 0]}], "fields.water[0].type"),
        (
            [
                {"type": "uniform", "velocity": [1, 0]},
                {"type": "vortex", "radius": 0, "max_speed": 1},
            ],
            "fields.water[1].radius",
        ),
        ([{"type": "channel", "width": 10, "max_speed": 1, "widht": 3}], "fields.water[0].widht"),
        ([{"type": "hecras", "file": "no/such/plan.p01.hdf"}], "fields.water[0].file"),
        ([{"type": "tidal", "amplitude": 1, "mode": "multiply"}], "fields.water[0].mode"),
        (["uniform"], "fields.water[0]"),
    ]
    for specs, key in cases:
        with pytest.raises(ConfigError) as ei:
            build_field("water", specs, CTX)
        assert ei.value.file == "scn.yaml"
        assert ei.value.key == key
