"""The default Rerun layout: 3-D view, top-view map, time-series plots and the event log."""

from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

from wakefield.config.scenario import LoadedScenario


def _extent(loaded: LoadedScenario) -> tuple[float, float, float]:
    """Centre (x, y) and half-size (m) of what the scenario puts on the map."""
    sc = loaded.scenario
    pts = [(b.start.x, b.start.y) for b in sc.boats]
    pts += [tuple(w) for b in sc.boats for w in b.controller.waypoints]
    pts += [(o.position[0], o.position[1]) for o in sc.obstacles]
    if not pts:
        return 0.0, 0.0, 20.0
    a = np.asarray(pts, dtype=np.float64)
    lo, hi = a.min(axis=0), a.max(axis=0)
    c = (lo + hi) / 2
    return float(c[0]), float(c[1]), float(max(10.0, 0.6 * np.max(hi - lo)))


def default_blueprint(loaded: LoadedScenario) -> rrb.Blueprint:
    """3-D scene and map (left), plots (right), events (bottom right)."""
    cx, cy, half = _extent(loaded)
    top = rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=(cx, cy - 0.01 * half, 2.5 * half),  # looking down, north up
        look_target=(cx, cy, 0.0),
        eye_up=(0.0, 1.0, 0.0),
    )
    boats = loaded.scenario.boats
    # the 3-D camera follows the first boat (the user can pick another in the viewer)
    follow = rrb.EyeControls3D(tracking_entity=f"world/boats/{boats[0].id}") if boats else None
    scene = rrb.Spatial3DView(origin="world", name="3-D", eye_controls=follow)
    map_view = rrb.Spatial3DView(
        origin="world",
        name="Map (top view)",
        contents=["+ world/**", "- world/fields/waves"],
        eye_controls=top,
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="plots", contents="plots/*/speed", name="Speed over ground"),
        rrb.TimeSeriesView(origin="plots", contents="plots/*/heading", name="Heading"),
        rrb.TimeSeriesView(
            origin="plots", contents=["plots/*/roll", "plots/*/pitch"], name="Roll and pitch"
        ),
        rrb.TimeSeriesView(origin="plots", contents="plots/*/actuators/**", name="Actuators"),
        rrb.TimeSeriesView(origin="plots", contents="plots/*/forces/**", name="Forces by source"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(scene, map_view, row_shares=[3, 2]),
            rrb.Vertical(plots, rrb.TextLogView(origin="events", name="Events"), row_shares=[4, 1]),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )
