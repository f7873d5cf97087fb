"""Water-current fields: HEC-RAS 2D results and analytic currents (see ``docs/water.md``).

``build(specs, ctx)`` turns the scenario's ``fields.water`` list into one ``Field`` of kind
``water`` (``SumField`` of the parts; ``tidal`` specs with ``mode: multiply`` scale the sum of the
others).  ``describe_file`` and ``plot_file`` back ``wakefield fields inspect|plot FILE.hdf``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.errors import ConfigError
from wakefield.fields.base import Field, SumField
from wakefield.fields.guards import MAX_CURRENT_SPEED
from wakefield.fields.registry import BuildContext, validate_spec
from wakefield.fields.water.analytic import (
    ChannelCurrent,
    TidalCurrent,
    TidalScaled,
    TurbulentCurrent,
    UniformCurrent,
    VortexCurrent,
)
from wakefield.fields.water.specs import SPECS

# The HEC-RAS reader (h5py, scipy's triangulation) and the NetCDF one (xarray) are imported by
# the functions that read such files: a scenario with analytic currents does not pay for them.

__all__ = ["build", "describe_file", "grid_snapshot", "plot_file"]

MAX_GRID_CELLS = 250_000


def _existing(ctx: BuildContext, rel: str, key: str) -> Path:
    p = ctx.resolve(rel)
    if not p.is_file():
        raise ConfigError(ctx.source_file, key, f"an existing file (not found: {p})")
    return p


def _build_one(spec: Any, ctx: BuildContext, key: str) -> Field:
    t = spec.type
    if t == "hecras":
        from wakefield.fields.water.hecras import read_plan
        from wakefield.fields.water.hecras_field import HecRasField

        plan = read_plan(
            _existing(ctx, spec.file, f"{key}.file"),
            results_file=(
                _existing(ctx, spec.results_file, f"{key}.results_file")
                if spec.results_file
                else None
            ),
            areas=spec.areas,
            units=spec.units,
            velocity=spec.velocity,
            bad_data=spec.bad_data,
        )
        return HecRasField(
            plan,
            origin_projected=spec.origin_projected,
            rotation_deg=spec.rotation_deg,
            time_offset_s=spec.time_offset_s,
            speedup=spec.speedup,
            loop=spec.loop,
            z_surface=spec.z_surface,
            dry_depth=spec.dry_depth,
            max_speed=spec.max_speed,
        )
    if t in ("roms", "cf_grid"):
        return _ocean_field(spec, ctx, key)
    if t == "uniform":
        return UniformCurrent(spec.velocity, spec.depth)
    if t == "channel":
        return ChannelCurrent(
            point=spec.point,
            direction_deg=spec.direction_deg,
            width=spec.width,
            max_speed=spec.max_speed,
            profile=spec.profile,
            exponent=spec.exponent,
            depth=spec.depth,
        )
    if t == "vortex":
        return VortexCurrent(
            center=spec.center,
            radius=spec.radius,
            max_speed=spec.max_speed,
            model=spec.model,
            clockwise=spec.clockwise,
            depth=spec.depth,
        )
    if t == "tidal":
        return TidalCurrent(
            amplitude=spec.amplitude,
            period=spec.period,
            phase_deg=spec.phase_deg,
            mean=spec.mean,
            direction_deg=spec.direction_deg,
        )
    if t == "turbulence":
        return TurbulentCurrent(
            std=spec.std,
            length_scale=spec.length_scale,
            time_scale=spec.time_scale,
            min_length=spec.min_length,
            modes=spec.modes,
            seed=spec.seed,
            run_seed=ctx.seed,
        )
    raise AssertionError(t)  # pragma: no cover - SPECS and this switch list the same types


def _ocean_field(spec: Any, ctx: BuildContext, key: str) -> Field:
    from wakefield.fields.water.ocean import OceanField, expand, read_cf_grid, read_roms

    names = spec.files if isinstance(spec.files, list) else [spec.files]
    files: list[Path] = []
    for i, name in enumerate(names):
        where = f"{key}.files" + (f"[{i}]" if isinstance(spec.files, list) else "")
        p = ctx.resolve(name)
        if any(c in str(p) for c in "*?["):
            found = expand(str(p))
            files += found
        else:
            files.append(_existing(ctx, str(p), where))
    common = {
        "origin": ctx.origin,
        "coordinates": spec.coordinates,
        "origin_projected": spec.origin_projected,
        "rotation_deg": spec.rotation_deg,
        "max_speed": spec.max_speed,
        "bad_data": spec.bad_data,
    }
    if spec.type == "roms":
        grid = _existing(ctx, spec.grid_file, f"{key}.grid_file") if spec.grid_file else None
        data = read_roms(files, grid_file=grid, **common)
    else:
        data = read_cf_grid(files, u=spec.u, v=spec.v, **common)
    return OceanField(
        data,
        time_offset_s=spec.time_offset_s,
        speedup=spec.speedup,
        loop=spec.loop,
        dry_depth=spec.dry_depth,
    )


def build(specs: Sequence[Mapping[str, Any]], ctx: BuildContext) -> Field:
    """The water field of a scenario's ``fields.water`` specs."""
    parts: list[Field] = []
    scales: list[Any] = []
    for i, raw in enumerate(specs):
        typ, spec, key = validate_spec(raw, SPECS, ctx, i)
        if typ == "tidal" and spec.mode == "multiply":
            scales.append((spec, key))
        else:
            parts.append(_build_one(spec, ctx, key))
    if not parts:
        raise ConfigError(
            ctx.source_file,
            f"{scales[0][1]}.mode" if scales else ctx.key_prefix,
            "at least one current to multiply ('tidal' with mode 'multiply' scales the others)",
        )
    field: Field = parts[0] if len(parts) == 1 else SumField("water", parts)
    for spec, _ in scales:
        field = TidalScaled(
            field,
            amplitude=spec.amplitude,
            period=spec.period,
            phase_deg=spec.phase_deg,
            mean=spec.mean,
        )
    return field


def grid_snapshot(field: Field, meta: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """A gridded snapshot for viewers: meta ``{"t", "nx", "ny", "bounds": [[x0, y0], [x1, y1]]}``
    (bounds default to the field's, else +-100 m).  Returns ``x (nx,)``, ``y (ny,)``,
    ``velocity (ny, nx, 3)``, ``depth (ny, nx)``, ``inside (ny, nx)``."""
    t = float(meta.get("t", 0.0))
    nx = int(meta.get("nx", 100))
    ny = int(meta.get("ny", 100))
    if nx < 1 or ny < 1 or nx * ny > MAX_GRID_CELLS:
        raise ValueError(f"grid of {nx} x {ny} points: need 1 <= nx * ny <= {MAX_GRID_CELLS}")
    b = meta.get("bounds")
    if b is None:
        fb = field.info().bounds
        b = [fb[0][:2], fb[1][:2]] if fb else [[-100.0, -100.0], [100.0, 100.0]]
    (x0, y0), (x1, y1) = np.asarray(b, dtype=np.float64)
    if not np.all(np.isfinite([x0, y0, x1, y1])):
        raise ValueError("grid bounds must be finite")
    x = np.linspace(x0, x1, nx)
    y = np.linspace(y0, y1, ny)
    X, Y = np.meshgrid(x, y)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    s = field.sample(pts, t)
    depth = np.where(np.isfinite(s["depth"]), s["depth"], -1.0)  # -1: unknown (no inf on wire)
    return {
        "x": x,
        "y": y,
        "velocity": s["velocity"].reshape(ny, nx, 3),
        "depth": depth.reshape(ny, nx),
        "inside": s["inside"].reshape(ny, nx),
    }


def _sibling_results(path: str | Path, results_file: str | Path | None) -> Path | None:
    """``X.pNN.timeseries.hdf`` beside ``X.pNN.hdf`` when no results file is named and the plan
    has no time series of its own (results exported to a second file)."""
    if results_file is not None:
        return Path(results_file)
    p = Path(path)
    sib = p.with_name(p.stem + ".timeseries" + p.suffix)
    if not sib.is_file():
        return None
    try:
        import h5py

        from wakefield.fields.water.hecras import TS_AREAS

        with h5py.File(p, "r") as h:
            own = TS_AREAS in h
    except OSError:
        return None  # read_plan reports the bad file itself
    return None if own else sib


def describe_file(
    path: str | Path,
    *,
    results_file: str | Path | None = None,
    max_speed: float = MAX_CURRENT_SPEED,
    bad_data: str = "error",
    dry_depth: float = 0.01,
) -> dict[str, Any]:
    """What a HEC-RAS file holds: areas, cells, faces, bounds, time range, units, and the
    maximum speed the field serves (wet, unmasked cells: the wet/dry rule of ``docs/water.md``).

    Results come from ``results_file``, else the file itself, else a sibling
    ``<name>.timeseries.hdf``.  A geometry-only file is described too (``results: None``);
    other bad files raise ``DataError``, and so do absurd values unless ``bad_data`` is
    ``mask``: then they are masked and counted under ``guards``.  NetCDF files (``.nc``: ROMS
    history files, CF grids) are described by ``wakefield.fields.water.ocean.describe_file``.
    """
    from wakefield.errors import DataError

    if str(path).lower().endswith((".nc", ".nc4", ".cdf")):
        from wakefield.fields.water import ocean

        return ocean.describe_file(
            path, max_speed=max_speed, bad_data=bad_data, dry_depth=dry_depth
        )

    from wakefield.fields.water.hecras import TS_AREAS, read_plan
    from wakefield.fields.water.hecras_field import HecRasField

    results_file = _sibling_results(path, results_file)
    try:
        plan = read_plan(path, results_file=results_file, bad_data=bad_data)
        has_results = True
        note = None
    except DataError as exc:
        if exc.where != TS_AREAS:  # only "there are no 2D results" is described, not a bad file
            raise
        plan = read_plan(path, results_file=results_file, results=False)
        has_results = False
        note = str(exc)
    field = (
        HecRasField(plan, origin_projected=(0.0, 0.0), max_speed=max_speed, dry_depth=dry_depth)
        if has_results
        else None
    )
    lf = plan.length_factor
    areas = []
    for i, a in enumerate(plan.areas):
        pts = np.vstack([a.cell_xy, a.facepoint_xy])
        d: dict[str, Any] = {
            "name": a.name,
            "cells": a.n_cells,
            "faces": a.n_faces,
            "bounds_projected_file_units": (np.array([pts.min(0), pts.max(0)]) / lf).tolist(),
            "bounds_projected_m": np.array([pts.min(0), pts.max(0)]).tolist(),
            "bed_elevation_m": (
                [float(a.bed.min()), float(a.bed.max())] if a.bed is not None else None
            ),
        }
        if field is not None:
            g = field._grids[i]
            sp_ = np.hypot(g.velocity[..., 0], g.velocity[..., 1])
            k, c = np.unravel_index(int(np.argmax(sp_)), sp_.shape)
            raw = np.hypot(a.velocity[..., 0], a.velocity[..., 1])
            d.update(
                velocity_source=a.velocity_source,
                max_speed_m_s=float(sp_[k, c]),
                max_speed_at={
                    "time_s": float(plan.times_s[k]),
                    "cell": int(c),
                    "xy_projected_m": a.cell_xy[c].tolist(),
                    "depth_m": float(g.depth[k, c]) if g.depth is not None else None,
                },
                max_speed_in_file_m_s=float(np.nanmax(raw)) if np.isfinite(raw).any() else None,
                wet_cell_outputs=int(g.wet.sum()),
                cell_outputs=int(g.wet.size),
                masked_cell_outputs=int(g.masked.sum()),
                water_surface_m=[
                    float(np.nanmin(a.water_surface)),
                    float(np.nanmax(a.water_surface)),
                ],
            )
            if g.depth is not None:
                d["max_depth_m"] = float(g.depth.max())
        areas.append(d)
    out: dict[str, Any] = {
        "file": str(path),
        "results_file": plan.results_file if has_results else None,
        "sha256": plan.sha256,
        "units_system": plan.units_system,
        "length_factor_m": lf,
        "projection": plan.projection,
        "areas": areas,
    }
    if field is not None:
        t = plan.times_s
        out["results"] = {
            "output_times": int(t.size),
            "times_from": plan.times_from,
            "start": plan.start.isoformat() if plan.start else None,
            "duration_s": float(t[-1] - t[0]),
            "interval_s": float(np.median(np.diff(t))) if t.size > 1 else None,
            "dry_depth_m": dry_depth,
            "max_speed_m_s": max(a["max_speed_m_s"] for a in areas),
            "max_speed_note": "the largest speed served: wet, unmasked cells only",
        }
        out["guards"] = field.guards.to_dict()
    else:
        out["results"] = None
        out["note"] = note
    return out


def plot_file(
    path: str | Path,
    out_png: str | Path,
    *,
    time_s: float | None = None,
    area: str | None = None,
    results_file: str | Path | None = None,
) -> Path:
    """A PNG map of current speed with arrows, at plan time ``time_s`` (s after the first output;
    default: the output with the highest speed), for one area or all.  Results as in
    :func:`describe_file`.  NetCDF files: ``wakefield.fields.water.ocean.plot_file``."""
    if str(path).lower().endswith((".nc", ".nc4", ".cdf")):
        from wakefield.fields.water import ocean

        return ocean.plot_file(path, out_png, time_s=time_s)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    from wakefield.fields.water.hecras import read_plan
    from wakefield.fields.water.hecras_field import HecRasField

    results_file = _sibling_results(path, results_file)
    plan = read_plan(path, results_file=results_file, areas=[area] if area else None)
    field = HecRasField(plan, origin_projected=(0.0, 0.0))  # world = projected metres
    if time_s is None:
        sp = [np.hypot(*g.velocity.T).max(axis=0) for g in field._grids]  # (nt,) per area
        time_s = float(plan.times_s[int(np.argmax(np.max(np.vstack(sp), axis=0)))])
    k0, k1, w = field.bracket(time_s)  # interpolate the cell values at that time
    fig, ax = plt.subplots(figsize=(10, 8), dpi=100)
    vmax = field.max_speed()
    im = None
    for g in field._grids:
        uv = (1 - w) * g.velocity[k0] + w * g.velocity[k1]  # zero at dry cells (the wet rule)
        if g.depth is not None:
            wet = (1 - w) * g.depth[k0] + w * g.depth[k1] > field.dry_depth
            uv = np.where(wet[:, None], uv, 0.0)
        speed = np.hypot(uv[:, 0], uv[:, 1])
        if g.tri is not None:
            tri = Triangulation(g.xy[:, 0], g.xy[:, 1], g.tri.simplices, mask=~g.keep)
            im = ax.tripcolor(tri, speed, shading="gouraud", cmap="viridis", vmin=0, vmax=vmax)
        else:
            im = ax.scatter(g.xy[:, 0], g.xy[:, 1], c=speed, cmap="viridis", vmin=0, vmax=vmax)
        step = max(1, g.xy.shape[0] // 800)
        ax.quiver(
            g.xy[::step, 0],
            g.xy[::step, 1],
            uv[::step, 0],
            uv[::step, 1],
            color="white",
            scale=vmax * 40 if vmax > 0 else None,
            width=0.0015,
        )
    if im is not None:
        fig.colorbar(im, ax=ax, label="current speed (m/s)")
    ax.set_aspect("equal")
    ax.set_xlabel("easting (m, projected)")
    ax.set_ylabel("northing (m, projected)")
    stamp = f"t = {time_s:.0f} s after the first output"
    ax.set_title(f"{Path(path).name}: {stamp}")
    out = Path(out_png)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
