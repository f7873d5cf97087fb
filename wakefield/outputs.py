"""A run's output folder: ``trajectory.csv``, ``events.jsonl``, ``summary.json``, ``config.json``.

Rows are flushed as they are written, so a run that fails half-way leaves readable partial
outputs; ``summary.json`` is written at the end, also after an error (with ``"status": "failed"``).
"""

from __future__ import annotations

import csv
import json
import math
import platform
import shutil
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from wakefield import __version__
from wakefield.config.scenario import LoadedScenario
from wakefield.state import BoatState

TRAJECTORY_COLUMNS = [
    "t", "boat", "x", "y", "z", "roll", "pitch", "yaw",
    "u", "v", "w", "p", "q", "r", "sog",
]  # fmt: skip


class BoatStats:
    """Distance and speeds of one boat, accumulated from its output rows."""

    def __init__(self) -> None:
        self.distance = 0.0
        self.n = 0
        self.speed_sum = 0.0
        self.max_speed = 0.0
        self.last_xy: np.ndarray | None = None
        self.collisions = 0
        self.final: list[float] | None = None

    def add(self, s: BoatState) -> None:
        xy = s.position[:2]
        if self.last_xy is not None:
            self.distance += float(np.hypot(*(xy - self.last_xy)))
        self.last_xy = xy.copy()
        self.n += 1
        self.speed_sum += s.sog
        self.max_speed = max(self.max_speed, s.sog)
        self.final = [float(s.position[0]), float(s.position[1]), float(s.rpy[2])]

    def to_dict(self) -> dict[str, Any]:
        return {
            "distance_m": self.distance,
            "mean_speed_mps": self.speed_sum / self.n if self.n else 0.0,
            "max_speed_mps": self.max_speed,
            "collisions": self.collisions,
            "final_x_y_yaw": self.final,
        }


class RunRecorder:
    """Writes one run's outputs into ``out_dir`` as the simulation goes."""

    def __init__(
        self,
        out_dir: Path,
        loaded: LoadedScenario,
        *,
        actuator_names: Iterable[str],
        mode: str,
        extra_config: dict[str, Any] | None = None,
    ) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.loaded = loaded
        self.mode = mode
        self.act_cols = sorted(set(actuator_names))
        self.stats: dict[str, BoatStats] = {b.id: BoatStats() for b in loaded.scenario.boats}
        self.events = 0
        self.events_by_type: dict[str, int] = {}
        self.nonfinite: dict[str, dict[str, Any]] = {}  # field -> points, samples, first
        self.t_last = 0.0
        self.wall0 = time.perf_counter()
        self._write_config(extra_config or {})
        self._traj_fh = (self.out_dir / "trajectory.csv").open("w", newline="")
        self._traj = csv.writer(self._traj_fh)
        self._traj.writerow(TRAJECTORY_COLUMNS + [f"act_{a}" for a in self.act_cols])
        self._events_fh = (self.out_dir / "events.jsonl").open("w")
        self._rows_since_flush = 0
        self.closed = False

    def _write_config(self, extra: dict[str, Any]) -> None:
        sc = self.loaded.scenario
        try:
            shutil.copyfile(self.loaded.path, self.out_dir / "scenario.yaml")
        except OSError:
            pass
        cfg = {
            "scenario_file": str(self.loaded.path),
            "config_hash": self.loaded.config_hash(),
            "seed": sc.seed,
            "scenario": sc.model_dump(mode="json"),
            "wakefield_version": __version__,
            "python": platform.python_version(),
            "mode": self.mode,
            **extra,
        }
        (self.out_dir / "config.json").write_text(json.dumps(cfg, indent=2, default=str))

    def write_state(self, s: BoatState) -> None:
        row = [f"{s.t:.6f}", s.boat, *(f"{x:.6f}" for x in s.position)]
        row += [f"{x:.6f}" for x in s.rpy]
        row += [f"{x:.6f}" for x in s.nu]
        row.append(f"{s.sog:.6f}")
        row += [f"{s.actuators[a]:.6f}" if a in s.actuators else "" for a in self.act_cols]
        self._traj.writerow(row)
        self.stats[s.boat].add(s)
        self.t_last = max(self.t_last, s.t)
        self._rows_since_flush += 1
        if self._rows_since_flush >= 50:
            self.flush()

    def write_event(self, ev: dict[str, Any]) -> None:
        self._events_fh.write(json.dumps(ev, default=float) + "\n")
        self.events += 1
        kind = str(ev.get("type", "unknown"))
        self.events_by_type[kind] = self.events_by_type.get(kind, 0) + 1
        if kind == "field_nonfinite":  # NaN/inf in a field sample, held as calm by the world
            nf = self.nonfinite.setdefault(str(ev.get("field")), {
                "points": 0, "samples": 0, "keys": [], "first_t": ev.get("t"),
                "first_row": ev.get("first_row")})  # fmt: skip
            nf["points"] += int(ev.get("points", 0))
            nf["samples"] += 1
            if ev.get("key") not in nf["keys"]:
                nf["keys"].append(ev.get("key"))
        if kind == "collision" and ev.get("boat") in self.stats:
            self.stats[ev["boat"]].collisions += 1
        self._events_fh.flush()

    def flush(self) -> None:
        self._traj_fh.flush()
        self._events_fh.flush()
        self._rows_since_flush = 0

    def close(self, *, status: str = "ok", error: str | None = None, **extra: Any) -> dict:
        """Write ``summary.json`` (always) and close the files.  Returns the summary."""
        if self.closed:
            return {}
        self.closed = True
        self.flush()
        self._traj_fh.close()
        self._events_fh.close()
        wall = time.perf_counter() - self.wall0
        sc = self.loaded.scenario
        summary = {
            "status": status,
            "error": error,
            "scenario": sc.name,
            "scenario_file": str(self.loaded.path),
            "seed": sc.seed,
            "config_hash": self.loaded.config_hash(),
            "mode": self.mode,
            "duration_s": self.t_last,
            "requested_duration_s": sc.duration,
            "wall_time_s": wall,
            "real_time_factor": self.t_last / wall if wall > 0 else math.inf,
            "events": self.events,
            "events_by_type": self.events_by_type,
            "nonfinite_samples": self.nonfinite,
            "boats": {k: v.to_dict() for k, v in self.stats.items()},
            **extra,
        }
        (self.out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
        return summary
