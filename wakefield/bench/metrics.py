"""Per-run metrics of the GNC benchmark.

From a run's trace (sampled at the control rate) and its task:

- ``success``: waypoints / path / inspection: every waypoint passed in order within the time
  limit (acceptance circle, Fossen 2021 Eq. 12.57), plus, for ``path``, the cross-track error
  never above the task's ``max_cross_track`` and, for ``inspection``, no collision; station
  keeping: the target reached and the boat within ``hold_radius`` of it for the whole final
  ``hold_window`` share of the run;
- ``time_s``: when the last waypoint was passed (the time limit if never);
- ``path_length_m``: the distance sailed over ground;
- ``xte_rms_m`` / ``xte_max_m``: distance from the task path (start -> waypoints polyline), over
  the run up to completion; for station keeping, distance from the target after first reaching
  it;
- ``final_position_error_m``: distance from the last waypoint at the end;
- ``final_heading_error_deg``: the heading at the end against the direction of the last leg
  (empty for station keeping, which has no heading target);
- ``energy_J``: the integral of the propulsive power |thrust . v_through_water| dt;
- ``collisions``: contact episodes reported by the engine.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wakefield.bench.tasks import Task
from wakefield.experiments.common import Trace, polyline_distance


def progress_index(xy: np.ndarray, waypoints: np.ndarray, radius: float) -> np.ndarray:
    """For each sample, how many waypoints had been passed in order by then."""
    k, out = 0, np.zeros(len(xy), dtype=int)
    for i, (x, y) in enumerate(xy):
        while k < len(waypoints) and math.hypot(x - waypoints[k][0], y - waypoints[k][1]) <= radius:
            k += 1
        out[i] = k
    return out


def compute(task: Task, tr: Trace) -> dict[str, Any]:
    """The metrics of one run (module docstring)."""
    a = tr.arrays()
    t, xy = a["t"], tr.xy
    wps = np.asarray(task.waypoints, float)
    prog = progress_index(xy, wps, task.acceptance_radius)
    done = bool(prog[-1] >= len(wps)) if len(prog) else False
    n_end = int(np.argmax(prog >= len(wps))) + 1 if done else len(t)
    t_done = float(t[n_end - 1]) if done else float(task.duration)
    seg = np.hypot(*np.diff(xy, axis=0).T) if len(xy) > 1 else np.zeros(0)
    path_len = float(seg.sum())
    tgt = np.asarray(task.target, float)
    d_tgt = np.hypot(*(xy - tgt).T)
    if task.kind == "station":
        first = int(np.argmax(prog >= 1)) if prog[-1] >= 1 else len(t)
        xte = d_tgt[first:] if first < len(t) else d_tgt[-1:]
        win = t >= t[-1] - task.hold_window * task.duration
        success = bool(prog[-1] >= 1 and np.all(d_tgt[win] <= task.hold_radius))
        heading_err = None
    else:
        xte = polyline_distance(xy[:n_end], task.path)
        success = done
        if task.kind == "path" and task.max_cross_track is not None:
            success = success and float(xte.max()) <= task.max_cross_track
        leg = wps[-1] - (wps[-2] if len(wps) > 1 else np.asarray(task.start[:2]))
        psi_leg = math.atan2(leg[1], leg[0])
        e = (a["yaw"][-1] - psi_leg + math.pi) % (2 * math.pi) - math.pi
        heading_err = abs(math.degrees(e))
    collisions = len(tr.collisions())
    if task.kind == "inspection":
        success = success and collisions == 0
    energy = float(np.trapezoid(a["power"], t)) if len(t) > 1 else 0.0
    return {
        "success": success,
        "time_s": t_done,
        "path_length_m": path_len,
        "xte_rms_m": float(np.sqrt(np.mean(xte**2))),
        "xte_max_m": float(np.max(xte)),
        "final_position_error_m": float(d_tgt[-1]),
        "final_heading_error_deg": heading_err,
        "energy_J": energy,
        "collisions": collisions,
        "waypoints_passed": int(prog[-1]) if len(prog) else 0,
        "straight_line_m": float(np.hypot(*(np.diff(task.path, axis=0)).T).sum()),
    }
