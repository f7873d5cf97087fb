"""Water checks on the real HEC-RAS plan of the shared data (``$WAKEFIELD_DATA/hecras``).

The references are independent reads of the files with h5py: HEC-RAS's own velocities at its
reference points (a separate output file), and a per-cell least-squares reconstruction written
here with ``numpy.linalg.lstsq`` (the code path of tests/test_water_data.py).  Without the data
the checks are reported as skipped ("no data").
"""

from __future__ import annotations

import re

import numpy as np

from wakefield.validate.core import Context, Result, check

GEOM = "BaldEagleDamBrk.p18.hdf"
RES = "BaldEagleDamBrk.p18.timeseries.hdf"
REFS = "BaldEagleDamBrk.reflines-refpts.p18.hdf"
ORIGIN_FT = (2_000_000.0, 320_000.0)
T_DATA = "tests/test_water_data.py"


@check("water", cost=2.0, needs_data=True)
def hecras_reference_points(ctx: Context) -> list[Result]:
    """Bald Eagle Creek: reconstructed cell velocities at HEC-RAS's reference points."""
    import h5py

    from wakefield.fields.water.hecras import TS, read_plan

    d = ctx.data("hecras")
    for f in (GEOM, RES, REFS):
        ctx.data("hecras", f)
    plan = read_plan(d / GEOM, results_file=d / RES)
    with h5py.File(d / REFS) as h:
        v = h[f"{TS}/Reference Points/Velocity"][()]
        attrs = dict(h[f"{TS}/Reference Points/Velocity"].attrs)
    worst, peak = 0.0, 0.0
    for j, (ai, ci) in enumerate(zip(attrs["2D Areas"], attrs["Cells"], strict=True)):
        uv = plan.areas[int(ai)].velocity[:, int(ci)]
        worst = max(worst, float(np.abs(np.hypot(uv[:, 0], uv[:, 1]) / 0.3048 - v[:, j]).max()))
        peak = max(peak, float(np.abs(v[:, j]).max()))
    ulp = float(np.spacing(np.float32(peak)))
    return [
        Result(
            "water.hecras_reference_points",
            "HEC-RAS face-velocity reconstruction vs HEC-RAS's "
            f"own cell values at its {v.shape[1]} reference points, {v.shape[0]} outputs (max "
            "|Δ|)",
            worst,
            "ft/s",
            tol=2 * ulp,
            tol_kind="le",
            fmt=".1e",
            ref_text="the results file",
            test=f"{T_DATA}::test_reconstruction_matches_hec_ras_reference_points",
            details={"peak_ft_s": peak, "float32_ulp_at_peak": ulp},
            note=f"tolerance: two float32 ulps at the peak speed {peak:.2f} ft/s (the file "
            "stores float32)",
        )  # fmt: skip
    ]


def _lstsq_speed(a: dict, k: int) -> float:
    fp, ffp = a["fp"], a["ffp"]
    dd = fp[ffp[:, 1]] - fp[ffp[:, 0]]
    L = np.hypot(dd[:, 0], dd[:, 1])
    nrm = np.column_stack([dd[:, 1], -dd[:, 0]]) / L[:, None]
    best = 0.0
    for c in range(a["n"]):
        s, m = a["cinfo"][c]
        f = a["cvals"][s : s + m, 0]
        w = np.sqrt(L[f])
        u = np.linalg.lstsq(nrm[f] * w[:, None], a["fv"][k, f] * w, rcond=None)[0]
        best = max(best, float(np.hypot(*u)))
    return best


@check("water", cost=3.0, needs_data=True)
def hecras_max_speed(ctx: Context) -> list[Result]:
    """Bald Eagle Creek: the field's maximum speed vs an independent least squares from h5py."""
    import h5py

    from wakefield.fields.registry import BuildContext, build_field
    from wakefield.fields.water.hecras import TS, read_plan

    d = ctx.data("hecras")
    ctx.data("hecras", GEOM)
    ctx.data("hecras", RES)
    bctx = BuildContext(base_dir=d, seed=0, source_file="scn.yaml", key_prefix="fields.water")
    spec = {"type": "hecras", "file": GEOM, "results_file": RES, "origin_projected": ORIGIN_FT}
    info = build_field("water", [spec], bctx).info()
    with h5py.File(d / GEOM) as h:
        wkt = h.attrs["Projection"].decode()
        foot = float(re.findall(r'UNIT\["Foot_US",([0-9.]+)\]', wkt)[-1])
        attrs = h["Geometry/2D Flow Areas/Attributes"][()]
        g = h["Geometry/2D Flow Areas/BaldEagleCr"]
        a = {
            "fp": g["FacePoints Coordinate"][()],
            "ffp": g["Faces FacePoint Indexes"][()],
            "cinfo": g["Cells Face and Orientation Info"][()],
            "cvals": g["Cells Face and Orientation Values"][()],
            "n": int(attrs["Cell Count"][0]),
        }
    with h5py.File(d / RES) as h:
        a["fv"] = h[f"{TS}/2D Flow Areas/BaldEagleCr/Face Velocity"][()].astype(np.float64)
    plan = read_plan(d / GEOM, results_file=d / RES)
    sp = np.hypot(plan.areas[0].velocity[..., 0], plan.areas[0].velocity[..., 1])
    k = int(np.unravel_index(np.argmax(sp), sp.shape)[0])
    ind = _lstsq_speed(a, k) * 0.3048
    return [
        Result(
            "water.hecras_max_speed",
            "Bald Eagle Creek: maximum speed of the field vs an independent per-cell least squares",
            float(info.extra["max_speed_m_s"]),
            "m/s",
            reference=ind,
            ref_text="h5py + numpy.linalg.lstsq",
            tol=1e-9,
            tol_kind="rel",
            fmt=".4f",
            test=f"{T_DATA}::test_us_units_bounds_and_max_speed_match_an_independent_read",
            details={"foot_m": foot, "output_index": k},
            note="float32 data, float64 arithmetic on both sides",
        )  # fmt: skip
    ]
