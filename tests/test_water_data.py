"""Real HEC-RAS files (``$WAKEFIELD_DATA/hecras``): Bald Eagle Creek (US units, two 2D areas,
face velocities only), Muncie (geometry only) and FLODENCR (1D steady)."""

from __future__ import annotations

import re

import h5py
import numpy as np
import pytest

from wakefield.errors import DataError
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.water import describe_file, plot_file
from wakefield.fields.water.hecras import TS, read_plan

pytestmark = pytest.mark.data

GEOM = "BaldEagleDamBrk.p18.hdf"
RES = "BaldEagleDamBrk.p18.timeseries.hdf"
REFS = "BaldEagleDamBrk.reflines-refpts.p18.hdf"
ORIGIN_FT = (2_000_000.0, 320_000.0)  # world origin in the plan's projected coordinates (ft)


@pytest.fixture(scope="module")
def hecras(data_dir):
    d = data_dir / "hecras"
    if not (d / GEOM).is_file():
        pytest.skip(f"{d / GEOM} not found")
    return d


@pytest.fixture(scope="module")
def field(hecras):
    ctx = BuildContext(base_dir=hecras, seed=0, source_file="scn.yaml", key_prefix="fields.water")
    spec = {"type": "hecras", "file": GEOM, "results_file": RES, "origin_projected": ORIGIN_FT}
    return build_field("water", [spec], ctx)


def _independent(hecras):
    """Cell centres, face points and a per-cell least-squares cell velocity, straight from h5py
    (its own loop over cells with numpy.linalg.lstsq), in metres."""
    with h5py.File(hecras / GEOM) as h:
        wkt = h.attrs["Projection"].decode()
        foot = float(re.findall(r'UNIT\["Foot_US",([0-9.]+)\]', wkt)[-1])
        assert h.attrs["Units System"] == b"US Customary"
        attrs = h["Geometry/2D Flow Areas/Attributes"][()]
        info = h["Geometry/2D Flow Areas/Cell Info"][()]
        pts = h["Geometry/2D Flow Areas/Cell Points"][()]
        out = {}
        for i, name in enumerate(n.decode() for n in attrs["Name"]):
            g = h[f"Geometry/2D Flow Areas/{name}"]
            n = int(attrs["Cell Count"][i])
            s, c = info[i]
            out[name] = {
                "cells": pts[s : s + c][:n],
                "fp": g["FacePoints Coordinate"][()],
                "ffp": g["Faces FacePoint Indexes"][()],
                "cinfo": g["Cells Face and Orientation Info"][()],
                "cvals": g["Cells Face and Orientation Values"][()],
                "n": n,
            }
    with h5py.File(hecras / RES) as h:
        for name, a in out.items():
            a["fv"] = h[f"{TS}/2D Flow Areas/{name}/Face Velocity"][()].astype(np.float64)
    return foot, out


def _lstsq_speed(a, k):
    """Max cell speed at output k (ft/s): per cell, min sum L (n.u - V)^2 by lstsq."""
    fp, ffp = a["fp"], a["ffp"]
    d = fp[ffp[:, 1]] - fp[ffp[:, 0]]
    L = np.hypot(d[:, 0], d[:, 1])
    nrm = np.column_stack([d[:, 1], -d[:, 0]]) / L[:, None]
    best = 0.0
    for c in range(a["n"]):
        s, m = a["cinfo"][c]
        f = a["cvals"][s : s + m, 0]
        w = np.sqrt(L[f])
        u = np.linalg.lstsq(nrm[f] * w[:, None], a["fv"][k, f] * w, rcond=None)[0]
        best = max(best, float(np.hypot(*u)))
    return best


def test_us_units_bounds_and_max_speed_match_an_independent_read(hecras, field):
    foot, raw = _independent(hecras)
    info = field.info()
    assert [a["name"] for a in info.extra["areas"]] == ["BaldEagleCr", "Upper 2D Area"]
    assert [a["cells"] for a in info.extra["areas"]] == [3359, 1066]
    assert info.units["source"] == "US Customary"
    # bounds: all cell centres and face points, US survey feet -> m, minus the origin.
    allp = np.vstack([np.vstack([a["cells"], a["fp"]]) for a in raw.values()])
    lo = (allp.min(axis=0) - ORIGIN_FT) * foot
    hi = (allp.max(axis=0) - ORIGIN_FT) * foot
    np.testing.assert_allclose(info.bounds[0][:2], lo, atol=1e-6)  # same numbers, same order
    np.testing.assert_allclose(info.bounds[1][:2], hi, atol=1e-6)
    assert hi[0] - lo[0] == pytest.approx(36_180.0, abs=5.0)  # about 36 km of river
    # maximum speed over all outputs: the field's vs the independent lstsq at the output where
    # the field finds it (float32 data, float64 arithmetic on both sides: 1e-9 relative)
    plan = read_plan(hecras / GEOM, results_file=hecras / RES)
    a = plan.areas[0]
    sp = np.hypot(a.velocity[..., 0], a.velocity[..., 1])
    k = int(np.unravel_index(np.argmax(sp), sp.shape)[0])
    ind = _lstsq_speed(raw["BaldEagleCr"], k) * 0.3048
    assert info.extra["max_speed_m_s"] == pytest.approx(ind, rel=1e-9)
    assert info.extra["max_speed_m_s"] == pytest.approx(4.935, abs=1e-3)
    assert info.time_range == [0.0, 36 * 7200.0]  # 37 outputs every 2 h


def test_reconstruction_matches_hec_ras_reference_points(hecras, field):
    """HEC-RAS's own cell velocities at its reference points vs the face reconstruction.

    Measured: max difference 3.5e-7 ft/s over 37 outputs and 3 gauges (float32 rounding): the
    length-weighted least squares is what HEC-RAS computes.
    """
    plan = read_plan(hecras / GEOM, results_file=hecras / RES)
    with h5py.File(hecras / REFS) as h:
        v = h[f"{TS}/Reference Points/Velocity"][()]
        attrs = dict(h[f"{TS}/Reference Points/Velocity"].attrs)
        pts = h["Geometry/Reference Points/Points"][()]
        assert h[f"{TS}/Reference Points/Velocity"].attrs["Units"] == b"ft/s"
    g = plan.areas[0].velocity
    assert g.shape[0] == v.shape[0]
    for j, (ai, ci) in enumerate(zip(attrs["2D Areas"], attrs["Cells"], strict=True)):
        uv = plan.areas[int(ai)].velocity[:, int(ci)]
        # float32 storage of ft/s values up to 7 ft/s: 1e-5 ft/s is a few ulps
        np.testing.assert_allclose(np.hypot(uv[:, 0], uv[:, 1]) / 0.3048, v[:, j], atol=1e-5)
    # the field at the gauge positions (in the cell, 28-190 ft from its centre): linear
    # interpolation vs HEC-RAS's per-cell (piecewise constant) value.  Measured max difference
    # 0.0016, 0.128 and 0.009 m/s for gauges peaking at 0.012, 2.07 and 0.66 m/s; the bounds
    # (about 1.5x) catch a misplaced gauge or a wrong area, which would be off by the full speed
    origin = np.asarray(ORIGIN_FT)
    world = (pts - origin) * plan.length_factor
    for j, bound in enumerate([0.0025, 0.2, 0.015]):
        speeds = [
            np.hypot(*field.sample(np.array([[*world[j], 0.0]]), t)["velocity"][0, :2])
            for t in plan.times_s
        ]
        assert np.abs(np.array(speeds) - v[:, j] * 0.3048).max() < bound


def test_at_cell_centres_the_field_returns_the_cell_values(hecras, field):
    plan = read_plan(hecras / GEOM, results_file=hecras / RES)
    a = plan.areas[1]
    world = a.cell_xy - np.asarray(ORIGIN_FT) * plan.length_factor
    k = 20
    s = field.sample(np.column_stack([world, np.zeros(a.n_cells)]), plan.times_s[k])
    assert s["inside"].all()
    np.testing.assert_allclose(s["velocity"][:, :2], a.velocity[k], atol=1e-9)  # bary rounding
    assert np.all(np.isinf(s["depth"]))  # this plan has no bed elevations: depth unknown


def test_geometry_only_and_1d_steady_files_fail_clearly(hecras):
    with pytest.raises(DataError) as ei:
        read_plan(hecras / "Muncie.g05.hdf")
    assert ei.value.file.endswith("Muncie.g05.hdf")
    assert ei.value.where.startswith("Results/Unsteady")
    assert "geometry file without results" in ei.value.expected
    with pytest.raises(DataError) as ei:
        read_plan(hecras / "FLODENCR.p01.hdf")
    assert ei.value.where == "Geometry/2D Flow Areas/Attributes"
    assert "1D plan" in ei.value.expected and "steady" in ei.value.expected
    # the geometry file still describes itself (for `wakefield fields inspect`)
    d = describe_file(hecras / "Muncie.g05.hdf")
    assert d["results"] is None
    assert [(a["name"], a["cells"]) for a in d["areas"]] == [
        ("2D Interior Area", 5271),
        ("Perimeter_NW", 519),
    ]
    # Muncie stores normals and face-cell indexes; check them against the derivation
    from wakefield.fields.water.hecras import face_cells_from_orientation, face_normals_from_points

    a = read_plan(hecras / "Muncie.g05.hdf", results=False).areas[0]
    fc = face_cells_from_orientation(a.cell_face_info, a.cell_face_values, a.n_faces)
    np.testing.assert_array_equal(fc, a.face_cells)
    nrm, length = face_normals_from_points(a.facepoint_xy, a.face_facepoints)
    np.testing.assert_allclose(nrm, a.face_normal, atol=1e-6)  # float32 stored normals


def test_describe_and_plot(hecras, tmp_path):
    d = describe_file(hecras / GEOM)  # finds the results in the sibling .timeseries.hdf
    assert d["results_file"] == str(hecras / RES)
    assert d["units_system"] == "US Customary"
    assert d["results"]["output_times"] == 37
    assert d["results"]["interval_s"] == 7200.0
    assert d["results"]["max_speed_m_s"] == pytest.approx(4.935, abs=1e-3)
    png = plot_file(
        hecras / GEOM,
        tmp_path / "speed.png",
        results_file=hecras / RES,
        area="Upper 2D Area",
        time_s=86400.0,
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_face_velocities_point_downhill_along_the_derived_normals(hecras):
    """Sign check of the normals computed from face points (this plan stores none): water flows
    from the higher to the lower water surface, so V_f (WS_0 - WS_1) > 0 on a face from cell 0
    to cell 1.  Measured at output 25: 100 % and 99.9 % of the faces faster than 0.05 m/s in the
    two areas (the rest: local eddies); a flipped convention would give ~0 %."""
    plan = read_plan(hecras / GEOM, results_file=hecras / RES)
    for a in plan.areas:
        fc = a.face_cells
        real = fc[:, 1] < a.n_cells
        v = a.face_velocity[25, real]
        ws = a.water_surface[25]
        dws = ws[fc[real, 0]] - ws[fc[real, 1]]
        fast = np.abs(v) > 0.05
        assert fast.sum() > 500
        assert np.mean(v[fast] * dws[fast] > 0) > 0.99
