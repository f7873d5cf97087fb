"""Currents on a CF-convention regular grid: a file written here with xarray (lat/lon, depth
levels, land and sea-bed NaNs) against an independent scipy interpolation; a projected grid; the
guards."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pymap3d
import pytest
import xarray as xr
from scipy.interpolate import RegularGridInterpolator

from wakefield.config.scenario import GeoOrigin
from wakefield.errors import DataError
from wakefield.fields.registry import BuildContext, build_field

ORIGIN = GeoOrigin(lat_deg=45.05, lon_deg=7.07, alt_m=0.0)
LAT = np.linspace(45.0, 45.1, 11)
LON = np.linspace(7.0, 7.15, 16)
DEPTH = np.array([0.5, 5.0, 20.0, 60.0])
HOURS = np.array([0.0, 1.0, 2.0])


def _uv(t, d, la, lo):
    """Linear in each coordinate separately (both interpolations reproduce it exactly)."""
    u = 0.3 + 2.0 * (lo - 7.0) - 1.5 * (la - 45.0) - 0.004 * d + 0.01 * t
    v = -0.1 + 1.0 * (la - 45.0) + 0.5 * (lo - 7.0) + 0.002 * d - 0.02 * t
    return u, v


def _write(path, *, u_edit=None):
    T, D, LA, LO = np.meshgrid(HOURS, DEPTH, LAT, LON, indexing="ij")
    u, v = _uv(T, D, LA, LO)
    land = (LA >= LAT[9]) & (LO >= LON[13])  # a corner of land, every level
    shelf = (D >= 60.0) & (LO <= LON[2])  # the deepest level under the sea bed in the west
    u[land | shelf] = np.nan
    v[land | shelf] = np.nan
    if u_edit is not None:
        u_edit(u)
    attrs = {"units": "m s-1"}
    ds = xr.Dataset(
        {
            "uo": (
                ("time", "depth", "lat", "lon"),
                u,
                {"standard_name": "eastward_sea_water_velocity", **attrs},
            ),
            "vo": (
                ("time", "depth", "lat", "lon"),
                v,
                {"standard_name": "northward_sea_water_velocity", **attrs},
            ),
        },
        coords={
            "time": ("time", pd.Timestamp("2020-03-01") + pd.to_timedelta(HOURS, "h")),
            "depth": ("depth", DEPTH, {"standard_name": "depth", "positive": "down", "units": "m"}),
            "lat": ("lat", LAT, {"standard_name": "latitude", "units": "degrees_north"}),
            "lon": ("lon", LON, {"standard_name": "longitude", "units": "degrees_east"}),
        },
        attrs={"Conventions": "CF-1.8"},
    )
    ds.to_netcdf(path, engine="scipy")  # classic NetCDF-3
    return u, v


def _axes(lat, lon):
    """World (x, y) of local east and north at (lat, lon): finite differences of pymap3d."""
    d = 1e-5

    def enu(la, lo):
        return np.array(pymap3d.geodetic2enu(la, lo, 0.0, ORIGIN.lat_deg, ORIGIN.lon_deg, 0.0))

    out = []
    for dla, dlo in ((0.0, d), (d, 0.0)):
        w = enu(lat + dla, lon + dlo) - enu(lat - dla, lon - dlo)
        out.append(w[:2] / np.linalg.norm(w, axis=0))
    return out


def _ctx(tmp_path):
    return BuildContext(base_dir=tmp_path, seed=0, source_file="s.yaml", origin=ORIGIN)


def test_cf_grid_against_scipy_interpolation(tmp_path):
    u, v = _write(tmp_path / "cur.nc")
    f = build_field("water", [{"type": "cf_grid", "files": "cur.nc"}], _ctx(tmp_path))
    assert f.info().extra["variables"] == ["uo", "vo"]
    grid = (HOURS * 3600.0, DEPTH, LAT, LON)
    ru = RegularGridInterpolator(grid, u)
    rv = RegularGridInterpolator(grid, v)
    rng = np.random.default_rng(4)
    n = 300
    # inside the water away from land and the shelf: lat < LAT[8], lon in (LON[3], LON[12])
    q = np.column_stack(
        [
            rng.uniform(0, 7200, n),
            rng.uniform(0.5, 60.0, n),
            rng.uniform(LAT[0], LAT[8], n),
            rng.uniform(LON[3], LON[12], n),
        ]
    )
    x, y, _ = pymap3d.geodetic2enu(q[:, 2], q[:, 3], 0.0, ORIGIN.lat_deg, ORIGIN.lon_deg, 0.0)
    ex, ey = _axes(q[:, 2], q[:, 3])
    for k in range(n):
        s = f.sample(np.array([[x[k], y[k], -q[k, 1]]]), q[k, 0])
        eu, ev = ru(q[k]).item(), rv(q[k]).item()
        ref = eu * ex[:, k] + ev * ey[:, k]
        # linear fields, linear interpolations: equal up to the curvature of the lat/lon ->
        # metres map over one 1 km cell (~0.2 m of position, ~4e-6 m/s here)
        np.testing.assert_allclose(s["velocity"][0, :2], ref, atol=2e-5)
        assert s["inside"][0]
    # on land: dry; under the shelf's sea bed (60 m missing in the west) the 20 m value holds
    lx, ly, _ = pymap3d.geodetic2enu(45.098, 7.148, 0, ORIGIN.lat_deg, ORIGIN.lon_deg, 0)
    s = f.sample(np.array([[lx, ly, -1.0]]), 0.0)
    assert not s["inside"][0] and s["velocity"][0].tolist() == [0.0, 0.0, 0.0]
    sx, sy, _ = pymap3d.geodetic2enu(LAT[4], LON[1], 0, ORIGIN.lat_deg, ORIGIN.lon_deg, 0)
    deep = f.sample(np.array([[sx, sy, -50.0]]), 0.0)["velocity"][0]
    at20 = f.sample(np.array([[sx, sy, -20.0]]), 0.0)["velocity"][0]
    np.testing.assert_allclose(deep, at20, atol=1e-12)
    assert f.sample(np.array([[sx, sy, -1.0]]), 0.0)["depth"][0] == pytest.approx(20.0)


def test_projected_grid_and_guards(tmp_path):
    x = np.arange(0.0, 500.0, 100.0) + 400000.0
    y = np.arange(0.0, 400.0, 100.0) + 5000000.0
    X, Y = np.meshgrid(x, y)
    u = np.stack([0.2 + 1e-3 * (X - x[0]), 0.2 + 1e-3 * (X - x[0])])  # two times
    u[1, 2, 3] = 35.0  # absurd at one node of the second output
    ds = xr.Dataset(
        {
            "u": (("time", "y", "x"), u, {"standard_name": "eastward_sea_water_velocity"}),
            "v": (("time", "y", "x"), 0 * u, {"standard_name": "northward_sea_water_velocity"}),
        },
        coords={
            "time": ("time", [0.0, 600.0], {"units": "seconds since 2021-01-01", "axis": "T"}),
            "x": ("x", x, {"standard_name": "projection_x_coordinate", "units": "m"}),
            "y": ("y", y, {"standard_name": "projection_y_coordinate", "units": "m"}),
        },
    )
    ds.to_netcdf(tmp_path / "xy.nc", engine="scipy")
    spec = {"type": "cf_grid", "files": "xy.nc", "origin_projected": [x[0], y[0]]}
    with pytest.raises(DataError) as ei:
        build_field("water", [spec], _ctx(tmp_path))
    assert "below 20 m/s" in ei.value.expected and "j=2, i=3" in ei.value.expected
    f = build_field("water", [{**spec, "bad_data": "mask"}], _ctx(tmp_path))
    assert f.info().extra["guards"]["masked"] == 1
    # surface-only product: depth unknown (inf), inside wherever there is water
    s = f.sample(np.array([[150.0, 50.0, 0.0], [300.0, 200.0, 0.0]]), 0.0)
    np.testing.assert_allclose(s["velocity"][:, 0], [0.35, 0.5], atol=1e-12)
    assert np.isinf(s["depth"]).all() and s["inside"].all()
    # the masked node (x = 300, y = 200 at t = 600 s) is dry
    assert not f.sample(np.array([[300.0, 200.0, 0.0]]), 600.0)["inside"][0]


def test_report_map_places_the_grid_around_the_scenario_origin(tmp_path):
    """The report's current background is the field the run used: lat/lon data in metres
    around the scenario's origin, not around (0, 0)."""
    from wakefield.config.scenario import Scenario
    from wakefield.report.plots import build_water

    _write(tmp_path / "cur.nc")
    spec = [{"type": "cf_grid", "files": "cur.nc"}]
    sc = Scenario.model_validate(
        {"name": "cf", "origin": ORIGIN.model_dump(), "fields": {"water": spec}}
    )
    background = build_water(sc, tmp_path, "s.yaml")
    run = build_field("water", spec, _ctx(tmp_path))
    p = np.array([[0.0, 0.0, -1.0], [300.0, -800.0, -2.0]])  # in the water near the origin
    want = run.sample(p, 600.0)
    assert want["inside"].all()
    got = background.sample(p, 600.0)
    np.testing.assert_array_equal(got["velocity"], want["velocity"])
