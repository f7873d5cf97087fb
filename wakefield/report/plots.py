"""Report plots of a run folder: the map of the trajectories and speed/heading against time.

``make_report(run_dir)`` reads ``trajectory.csv`` (and ``config.json`` or the ``scenario.yaml``
copy for obstacles, waypoints and the water field, ``events.jsonl`` for collisions) and writes

* ``map.png``: each boat's track coloured by its speed over ground (like the seed paper's
  Fig. 8) over the current speed |v| of the scenario's water field (when it can be built), with
  obstacles, waypoints and collisions;
* ``speed_heading.png``: speed over ground and yaw against time, one line per boat.

World frame: x east, y north (m); yaw counter-clockwise from east.
"""

from __future__ import annotations

import csv
import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
from matplotlib.transforms import Affine2D  # noqa: E402

from wakefield.config.loader import load_yaml, validate  # noqa: E402
from wakefield.config.scenario import Scenario  # noqa: E402
from wakefield.errors import ConfigError, DataError  # noqa: E402
from wakefield.fields.base import Field  # noqa: E402
from wakefield.fields.registry import build_field, scenario_context  # noqa: E402

log = logging.getLogger(__name__)

REQUIRED_COLUMNS = ("t", "boat", "x", "y", "yaw", "sog")
DPI = 110


@dataclass
class Track:
    """One boat's rows of ``trajectory.csv``."""

    boat: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    sog: np.ndarray


def read_trajectory(path: Path) -> dict[str, Track]:
    """Tracks per boat from ``trajectory.csv``; ``DataError`` naming the column if it is bad."""
    try:
        fh = path.open(newline="")
    except OSError as exc:
        raise DataError(str(path), "", f"a readable trajectory.csv ({exc.strerror})") from exc
    with fh:
        reader = csv.DictReader(fh)
        cols = reader.fieldnames or []
        missing = [c for c in REQUIRED_COLUMNS if c not in cols]
        if missing:
            raise DataError(
                str(path), f"columns {missing}", f"a header with {list(REQUIRED_COLUMNS)}"
            )
        rows: dict[str, list[list[float]]] = {}
        for lineno, row in enumerate(reader, start=2):
            try:
                vals = [float(row[c]) for c in ("t", "x", "y", "yaw", "sog")]
            except (TypeError, ValueError):
                bad = next(c for c in ("t", "x", "y", "yaw", "sog") if not _is_float(row.get(c)))
                raise DataError(
                    str(path), f"line {lineno}, column {bad!r}", f"a number, got {row.get(bad)!r}"
                ) from None
            rows.setdefault(row["boat"], []).append(vals)
    if not rows:
        raise DataError(str(path), "rows", "at least one trajectory row")
    out = {}
    for boat, r in rows.items():
        a = np.asarray(r, dtype=np.float64)
        a = a[np.argsort(a[:, 0], kind="stable")]
        out[boat] = Track(boat, a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4])
    return out


def _is_float(v: Any) -> bool:
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


def load_run_scenario(run_dir: Path) -> tuple[Scenario | None, Path, str]:
    """The run's scenario, the folder its relative paths resolve against, and its file name.

    ``config.json`` (the resolved config and the original scenario path) is preferred; else the
    ``scenario.yaml`` copy, whose relative paths then resolve against the run folder.
    """
    cfg_path = run_dir / "config.json"
    if cfg_path.is_file():
        try:
            cfg = json.loads(cfg_path.read_text())
            src = str(cfg.get("scenario_file") or cfg_path)
            sc = validate(Scenario, cfg["scenario"], file=cfg_path, key="scenario")
            return sc, Path(src).parent, src
        except (ValueError, KeyError, TypeError, ConfigError) as exc:
            log.warning("%s not usable for the report (%s); trying scenario.yaml", cfg_path, exc)
    copy = run_dir / "scenario.yaml"
    if copy.is_file():
        try:
            return validate(Scenario, load_yaml(copy), file=copy), run_dir, str(copy)
        except ConfigError as exc:
            log.warning("report without scenario details: %s", exc)
    return None, run_dir, str(run_dir)


def build_water(scenario: Scenario | None, base_dir: Path, source: str) -> Field | None:
    """The scenario's water field, or None when it has none or it cannot be built."""
    if scenario is None or not scenario.fields.get("water"):
        return None
    ctx = scenario_context(scenario, "water", base_dir, source)  # the run's origin, seed
    try:
        return build_field("water", scenario.fields["water"], ctx)
    except Exception as exc:  # a background is a convenience: the map is drawn without it
        log.warning("map without current background: %s", exc)
        return None


def current_background(
    water: Field, bounds: tuple[float, float, float, float], t: float, n: int = 120, z: float = -0.1
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Grid ``xs, ys`` and current ``speed`` |v_xy| (ny, nx; NaN outside the data) plus velocity.

    Sampled at depth ``-z`` just below the surface, at simulation time ``t``.
    """
    x0, x1, y0, y1 = bounds
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    nx = n
    ny = max(2, min(4 * n, int(round(n * aspect))))
    xs = np.linspace(x0, x1, nx)
    ys = np.linspace(y0, y1, ny)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    s = water.sample(pts, t)
    vel = np.asarray(s["velocity"], dtype=np.float64).reshape(ny, nx, 3)
    speed = np.hypot(vel[..., 0], vel[..., 1])
    inside = np.asarray(s.get("inside", np.ones(X.size, bool)), dtype=bool).reshape(ny, nx)
    speed = np.where(inside, speed, np.nan)
    return xs, ys, speed, vel


def _bounds(tracks: Mapping[str, Track], scenario: Scenario | None) -> tuple[float, ...]:
    xs = [np.concatenate([tr.x for tr in tracks.values()])]
    ys = [np.concatenate([tr.y for tr in tracks.values()])]
    if scenario is not None:
        for b in scenario.boats:
            if b.controller.waypoints:
                w = np.asarray(b.controller.waypoints, dtype=np.float64)
                xs.append(w[:, 0])
                ys.append(w[:, 1])
        for o in scenario.obstacles:
            r = o.radius or max((o.size or (1.0, 1.0, 1.0))[:2]) / 2
            xs.append(np.array([o.position[0] - r, o.position[0] + r]))
            ys.append(np.array([o.position[1] - r, o.position[1] + r]))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    span = max(float(np.ptp(x)), float(np.ptp(y)), 10.0)
    m = 0.08 * span + 2.0
    return (float(x.min()) - m, float(x.max()) + m, float(y.min()) - m, float(y.max()) + m)


def _read_collisions(run_dir: Path) -> list[dict[str, Any]]:
    p = run_dir / "events.jsonl"
    out: list[dict[str, Any]] = []
    if not p.is_file():
        return out
    for line in p.read_text().splitlines():
        try:
            ev = json.loads(line)
        except ValueError:
            continue
        if isinstance(ev, dict) and ev.get("type") == "collision":
            out.append(ev)
    return out


def plot_map(
    run_dir: Path,
    tracks: Mapping[str, Track],
    scenario: Scenario | None,
    water: Field | None,
    out: Path,
) -> Path:
    """``map.png``: tracks coloured by speed over the current speed background."""
    bounds = _bounds(tracks, scenario)
    aspect = (bounds[3] - bounds[2]) / max(bounds[1] - bounds[0], 1e-9)
    height = float(np.clip(7.5 * aspect + 2.2, 4.5, 11.0))
    fig, ax = plt.subplots(figsize=(8.5, height), dpi=DPI, layout="constrained")
    t_mid = float(np.median(np.concatenate([tr.t for tr in tracks.values()])))
    note = "no water field"
    if water is not None:
        try:
            xs, ys, speed, vel = current_background(water, bounds, t_mid)
            if np.isfinite(speed).any():
                mesh = ax.pcolormesh(xs, ys, speed, cmap="Blues", shading="auto", alpha=0.6,
                                     vmin=0.0)  # fmt: skip
                fig.colorbar(mesh, ax=ax, location="bottom", shrink=0.6, pad=0.01, aspect=40,
                             label="current speed (m/s)")  # fmt: skip
                step = max(1, len(xs) // 20)
                v = np.where(np.isfinite(speed)[..., None], vel, np.nan)[::step, ::step]
                ax.quiver(xs[::step], ys[::step], v[..., 0], v[..., 1], color="0.25",
                          width=0.0025, alpha=0.8)  # fmt: skip
                note = f"current at t = {t_mid:.1f} s"
            else:
                note = "water field has no data in this area"
        except Exception as exc:  # a broken field must not lose the trajectory plot
            log.warning("current background not drawn: %s", exc)
            note = "current background unavailable"
    all_sog = np.concatenate([tr.sog for tr in tracks.values()])
    vmax = max(float(np.nanmax(all_sog)), 0.1) if all_sog.size else 1.0
    norm = plt.Normalize(0.0, vmax)
    lc = None
    for tr in tracks.values():
        if tr.x.size >= 2:
            seg = np.stack([np.column_stack([tr.x[:-1], tr.y[:-1]]),
                            np.column_stack([tr.x[1:], tr.y[1:]])], axis=1)  # fmt: skip
            lc = LineCollection(seg, cmap="viridis", norm=norm, linewidths=3.0, zorder=5)
            # a thin dark outline keeps the speed colours readable over the current background
            lc.set_path_effects([pe.Stroke(linewidth=4.6, foreground="0.1"), pe.Normal()])
            lc.set_array(0.5 * (tr.sog[:-1] + tr.sog[1:]))
            ax.add_collection(lc)
        ax.plot(tr.x[0], tr.y[0], "o", color="k", ms=5, zorder=6)
        ax.annotate(tr.boat, (tr.x[0], tr.y[0]), textcoords="offset points", xytext=(5, 5))
        ax.plot(tr.x[-1], tr.y[-1], ">", color="k", ms=6, zorder=6)
    if lc is not None:
        fig.colorbar(lc, ax=ax, location="right", shrink=0.8, pad=0.01,
                     label="boat speed over ground (m/s)")  # fmt: skip
    if scenario is not None:
        for o in scenario.obstacles:
            if o.type == "cylinder":
                ax.add_patch(Circle(o.position[:2], o.radius or 0.5, color="0.3", zorder=3))
            else:
                sx, sy = (o.size or (1.0, 1.0, 1.0))[:2]
                rect = Rectangle((-sx / 2, -sy / 2), sx, sy, color="0.3", zorder=3)
                rect.set_transform(
                    Affine2D().rotate_deg(o.yaw_deg).translate(*o.position[:2]) + ax.transData
                )
                ax.add_patch(rect)
        for b in scenario.boats:
            wp = b.controller.waypoints
            if wp:
                path = [(b.start.x, b.start.y), *wp]
                if b.controller.loop and len(wp) > 1:
                    path.append(tuple(wp[0]))
                p = np.asarray(path, dtype=np.float64)
                ax.plot(p[:, 0], p[:, 1], "--", color="orange", lw=1)
                w = np.asarray(wp, dtype=np.float64)
                ax.plot(w[:, 0], w[:, 1], "D", color="orange", ms=5, mec="k")
    for ev in _read_collisions(run_dir):
        tr = tracks.get(str(ev.get("boat", "")))
        if tr is not None and tr.t.size:
            i = int(np.argmin(np.abs(tr.t - float(ev.get("t", 0.0)))))
            ax.plot(tr.x[i], tr.y[i], "x", color="red", ms=9, mew=2, zorder=7)
    ax.set_xlim(bounds[0], bounds[1])
    ax.set_ylim(bounds[2], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    name = scenario.name if scenario is not None else run_dir.name
    ax.set_title(f"{name}: tracks coloured by speed; {note}", fontsize="medium")
    fig.savefig(out)
    plt.close(fig)
    return out


def _wrap_deg(yaw: np.ndarray) -> np.ndarray:
    """Yaw in degrees in (-180, 180], with NaN at the wraps so no line jumps across the plot."""
    d = (np.degrees(yaw) + 180.0) % 360.0 - 180.0
    jumps = np.abs(np.diff(d)) > 180.0
    if not jumps.any():
        return d
    return np.insert(d, np.nonzero(jumps)[0] + 1, np.nan)


def _insert_nan_t(t: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    d = (np.degrees(yaw) + 180.0) % 360.0 - 180.0
    jumps = np.abs(np.diff(d)) > 180.0
    if not jumps.any():
        return t
    idx = np.nonzero(jumps)[0] + 1
    return np.insert(t, idx, 0.5 * (t[idx - 1] + t[idx]))


def plot_speed_heading(tracks: Mapping[str, Track], out: Path, title: str) -> Path:
    """``speed_heading.png``: speed over ground and yaw against time."""
    fig, (a1, a2) = plt.subplots(
        2, 1, figsize=(8.0, 5.5), dpi=DPI, sharex=True, layout="constrained"
    )
    for tr in tracks.values():
        (line,) = a1.plot(tr.t, tr.sog, lw=1.5, label=tr.boat)
        a2.plot(_insert_nan_t(tr.t, tr.yaw), _wrap_deg(tr.yaw), lw=1.5, color=line.get_color())
    a1.set_ylabel("speed over ground (m/s)")
    a1.set_ylim(bottom=0.0)
    a1.grid(alpha=0.3)
    a1.legend(loc="best", fontsize="small")
    a2.set_ylabel("yaw (deg, CCW from east)")
    a2.set_ylim(-180, 180)
    a2.set_yticks([-180, -90, 0, 90, 180])
    a2.set_xlabel("simulation time (s)")
    a2.grid(alpha=0.3)
    a1.set_title(title)
    fig.savefig(out)
    plt.close(fig)
    return out


def make_report(run_dir: Path, *, water: Field | None = None) -> list[Path]:
    """Write ``map.png`` and ``speed_heading.png`` into ``run_dir``; return their paths.

    ``water`` replaces the scenario's water field for the background (tests, tools).
    """
    run_dir = Path(run_dir)
    tracks = read_trajectory(run_dir / "trajectory.csv")
    scenario, base_dir, source = load_run_scenario(run_dir)
    if water is None:
        water = build_water(scenario, base_dir, source)
    name = scenario.name if scenario is not None else run_dir.name
    paths = [
        plot_map(run_dir, tracks, scenario, water, run_dir / "map.png"),
        plot_speed_heading(tracks, run_dir / "speed_heading.png", f"{name}: speed and heading"),
    ]
    for p in paths:
        log.info("wrote %s", p)
    return paths
