"""The Riverside study site (sites/riverside): the shipped ANUGA current (HEC-RAS-layout plan) and
OpenFOAM wind (VTU) load through the real readers and show the site's physics; the site
scenarios validate.  The solvers are not rerun here (see docs/site.md)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.config.scenario import load_scenario
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.water.hecras import read_plan

REPO = Path(__file__).resolve().parents[1]
SITE = REPO / "sites" / "riverside"
PLAN = SITE / "riverside.p01.hdf"
WIND = SITE / "wind.vtu"
SCENARIOS = sorted((REPO / "scenarios").glob("site_*.yaml"))

# the site geometry shared with the ANUGA case (loaded by path: sites/ is not a package)
_spec = importlib.util.spec_from_file_location("riverside_geometry", SITE / "current/geometry.py")
geo = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(geo)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(REPO / "scenarios" / "site_crossing.yaml")


def _ctx(sc, kind: str) -> BuildContext:
    return BuildContext(
        base_dir=sc.base_dir, seed=sc.scenario.seed, source_file=str(sc.path), key_prefix=kind
    )


@pytest.fixture(scope="module")
def water(scenario):
    return build_field("water", scenario.scenario.fields["water"], _ctx(scenario, "fields.water"))


@pytest.fixture(scope="module")
def wind(scenario):
    spec = [s for s in scenario.scenario.fields["wind"] if s["type"] == "vtu"]
    return build_field("wind", spec, _ctx(scenario, "fields.wind"))


def _pts(x, y, z=0.0) -> np.ndarray:
    x, y, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), float(z))
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def _speed(field, p: np.ndarray, t: float = 0.0) -> np.ndarray:
    return np.linalg.norm(field.sample(p, t)["velocity"], axis=1)


def test_files_are_small_and_plan_has_the_solver_outputs():
    total = PLAN.stat().st_size + WIND.stat().st_size
    assert total < 5e6  # the budget for shipped results
    plan = read_plan(PLAN)
    assert [a.name for a in plan.areas] == ["Riverside"]
    assert plan.length_factor == 1.0  # SI file (m)
    assert plan.times_s.size >= 5  # several outputs, so time interpolation is exercised
    assert 2000 < plan.areas[0].n_cells < 10000


def test_current_is_inside_the_mesh_and_pillars_are_holes(water):
    s = water.sample(_pts([-150.0, -100.0, 100.0, 90.0], [0.0, 0.0, 0.0, 150.0]), 0.0)
    assert s["inside"].all()
    # the pillars are holes of the ANUGA mesh: no water at their centres
    holes = water.sample(_pts([p[0] for p in geo.PILLARS], [p[1] for p in geo.PILLARS]), 0.0)
    assert not holes["inside"].any()
    land = water.sample(_pts([-100.0, -50.0], [30.0, -150.0]), 0.0)  # beyond the banks
    assert not land["inside"].any()


def test_depth_matches_bed_and_still_water_level(water):
    # the water surface stays near z = 0 (held at the outlet; the canal's slope drives the flow),
    # so depth ~ -bed: 3.0 m on the canal axis, 4.0 m in the basin; 10 % covers the surface
    # set-up of the canal (a few cm)
    d = water.sample(_pts([-150.0, 100.0], [0.0, 0.0]), 0.0)["depth"]
    assert d[0] == pytest.approx(-geo.CANAL_BED_AXIS, rel=0.1)
    assert d[1] == pytest.approx(-geo.BASIN_BED, rel=0.1)


def test_time_interpolation_is_linear_between_outputs(water):
    plan_dt = float(np.diff(water.times)[0])
    p = _pts(np.linspace(-190.0, -10.0, 40), 3.0)
    a = water.sample(p, 0.0)["velocity"]
    b = water.sample(p, plan_dt)["velocity"]
    m = water.sample(p, 0.5 * plan_dt)["velocity"]
    np.testing.assert_allclose(m, 0.5 * (a + b), atol=1e-9)  # linear in time, to round-off


def test_canal_is_fast_and_open_water_slow(water):
    canal = _speed(water, _pts(np.linspace(-180.0, -20.0, 33), 0.0))
    xs, ys = np.meshgrid(np.linspace(80.0, 190.0, 12), np.linspace(-90.0, 90.0, 13))
    basin = _speed(water, _pts(xs, ys))
    # the canal carries Q = 70 m^3/s through a 62.5 m^2 section: mean 1.12 m/s
    assert 0.9 < canal.mean() < 1.6
    # the same discharge (plus the river's 30) spread over the 200 m x 4 m basin: ~0.1 m/s
    assert basin.mean() < 0.3
    assert canal.mean() > 4.0 * basin.mean()


def test_current_between_pillars_faster_than_along_banks(water):
    x = geo.BRIDGE_X
    between = _speed(water, _pts(x, [-1.0, 0.0, 1.0]))
    banks = _speed(water, _pts(x, [-11.5, 11.5]))
    # shallower banks (1.73 m at |y| = 11.5 vs 3 m on the axis) and Manning friction: in uniform
    # flow u ~ h^(2/3), a ratio (3 / 1.73)^(2/3) = 1.44 (the profile the inflow imposes); the
    # scheme's numerical diffusion and the pillars' blockage change it (the shipped run: 1.33 vs
    # 0.99 m/s, ratio 1.34), so assert a clear margin of 20 %
    assert between.min() > 1.2 * banks.max()
    # and the pillars narrow the section: the flow between them is faster than 30 m upstream
    upstream = _speed(water, _pts(x - 30.0, [-1.0, 0.0, 1.0]))
    assert between.mean() > upstream.mean()


def test_bank_water_slower_above_the_bridge(water):
    # the upstream reach of the site_upstream scenario: along y = -10 (2.0 m deep) the current is
    # slower than mid-canal (3.0 m); uniform flow would give (2.0 / 3.0)^(2/3) = 0.76, numerical
    # diffusion flattens it somewhat, so assert at most 0.9
    x = np.linspace(-180.0, -120.0, 25)
    bank = _speed(water, _pts(x, -10.0)).mean()
    mid = _speed(water, _pts(x, 0.0)).mean()
    assert bank < 0.9 * mid


@pytest.mark.parametrize("x", [-150.0, -50.0])
def test_canal_discharge_is_conserved(water, x):
    # Q = integral of depth * u over the section (trapezoid rule, 401 points); at steady state it
    # equals the 70 m^3/s imposed upstream by the inlet operator.  10 %: the linear interpolation
    # of depth * u between ~1.5 m cell centres across a parabolic bed, plus the residual
    # unsteadiness of the spun-up run.
    y = np.linspace(-12.45, 12.45, 401)
    s = water.sample(_pts(x, y), 0.0)
    assert s["inside"].all()
    q = np.trapezoid(s["depth"] * s["velocity"][:, 0], y)
    assert q == pytest.approx(geo.Q_CANAL, rel=0.1)


def test_wind_loads_and_follows_the_inlet_log_law(wind):
    # 1 m downstream of the inlet the CFD still has the Richards-Hoxey inlet profile
    # U(z) = u*/kappa ln(z/z0), u* = 0.41 * 5 / ln(10/0.01); 10 % covers the profile's drift
    # along the fetch (a known property of k-epsilon ABL runs) and the first-cell wall function
    kappa, z0 = 0.41, 0.01
    ustar = kappa * 5.0 / math.log(10.0 / z0)
    for z in (2.0, 5.0, 10.0):
        s = wind.sample(_pts(-200.0, 0.0, z), 0.0)
        assert s["inside"].all()
        expect = ustar / kappa * math.log(z / z0)
        assert s["velocity"][0, 0] == pytest.approx(expect, rel=0.1)


def test_wind_is_slower_in_the_lee_of_a_building(wind):
    # building 1: x -171..-151, y 18..34, 12 m high; wind from the west at 5 m/s (10 m)
    up = _speed(wind, _pts(-185.0, 26.0, 3.0))[0]
    lee = _speed(wind, _pts(-148.0, 26.0, 3.0))[0]
    beside = _speed(wind, _pts(-148.0, 0.0, 3.0))[0]  # over the canal, out of the wake
    assert up > 2.5  # the log law gives 3.3 m/s at 3 m
    assert lee < 0.5 * up  # the recirculation behind a bluff building (wake deficit > 50 %)
    assert beside > 0.8 * up
    # no wind inside the solid blocks (the export sets the cut-out cells to U = 0)
    assert _speed(wind, _pts(-161.0, 26.0, 5.0))[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_site_scenarios_validate_and_build(path):
    sc = load_scenario(path)
    assert sc.scenario.fields["water"][0]["type"] == "hecras"
    assert any(s["type"] == "vtu" for s in sc.scenario.fields["wind"])
    for kind in ("water", "wind"):
        f = build_field(kind, sc.scenario.fields[kind], _ctx(sc, f"fields.{kind}"))
        assert f.sample(_pts(-150.0, 0.0, 1.0), 0.0)["inside"].all()
    pillars = sorted(
        (o.position[0], o.position[1], o.radius) for o in sc.scenario.obstacles if o.radius
    )
    assert pillars == sorted((x, y, geo.PILLAR_RADIUS) for x, y in geo.PILLARS)
    for b in sc.scenario.boats:
        assert sc.resolve(b.boat).is_file()
