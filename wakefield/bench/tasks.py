"""Benchmark tasks: station keeping, waypoint sequence, path following, bridge inspection.

A task is a mission in the world frame (x east, y north, m): a start pose, the waypoints the
controller is given, the path its cross-track error is measured from (start -> waypoints), a
time limit, the obstacles, and a success rule (``metrics.success``).  Per seed the start pose is
jittered (``Task.start_for(seed)``) so that ten seeds are ten different runs even in calm water.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Task:
    name: str
    description: str
    start: tuple[float, float, float]  # x, y (m), yaw (deg, CCW from east)
    waypoints: tuple[tuple[float, float], ...]
    duration: float  # s, time limit
    acceptance_radius: float = 2.0  # m: a waypoint counts as reached inside this circle
    speed: float = 1.0  # m/s: cruise speed asked of speed-controlled laws
    kind: str = "waypoints"  # waypoints | station | path | inspection
    # path tasks: the largest cross-track error (m) a successful run may have
    max_cross_track: float | None = None
    # station keeping: the hold radius (m) and the share of the run (from the end) it is judged on
    hold_radius: float = 3.0
    hold_window: float = 0.5
    obstacles: tuple[dict[str, Any], ...] = ()
    start_jitter: tuple[float, float] = (1.0, 15.0)  # m, deg (uniform +-)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> np.ndarray:
        """The reference polyline: start -> every waypoint (world, m)."""
        return np.vstack([[self.start[0], self.start[1]], np.asarray(self.waypoints, float)])

    @property
    def target(self) -> tuple[float, float]:
        return tuple(self.waypoints[-1])

    def start_for(self, seed: int) -> tuple[float, float, float]:
        """The start pose of ``seed``: the nominal one, shifted by a seeded uniform jitter."""
        dp, dy = self.start_jitter
        if dp == 0 and dy == 0:
            return self.start
        rng = np.random.default_rng([int(seed), 0x7A5C])
        ox, oy = rng.uniform(-dp, dp, 2)
        return (self.start[0] + ox, self.start[1] + oy, self.start[2] + rng.uniform(-dy, dy))

    def with_start(self, start: tuple[float, float, float]) -> Task:
        return replace(self, start=start)

    def to_obs(self) -> dict[str, Any]:
        """What a controller is told about the task (``obs["task"]``)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "waypoints": [list(w) for w in self.waypoints],
            "path": self.path.tolist(),
            "target": list(self.target),
            "acceptance_radius": self.acceptance_radius,
            "speed": self.speed,
            "hold_radius": self.hold_radius,
            "obstacles": [dict(o) for o in self.obstacles],
        }


PILLARS = (
    {"name": "pillar_north", "type": "cylinder", "position": [0.0, 5.0, 0.0], "radius": 1.0,
     "height": 6.0},
    {"name": "pillar_south", "type": "cylinder", "position": [0.0, -5.0, 0.0], "radius": 1.0,
     "height": 6.0},
)  # fmt: skip

TASKS: dict[str, Task] = {
    "station_keeping": Task(
        name="station_keeping",
        description="reach (0, 0) from 8 m away and hold it within 3 m for the rest of 60 s",
        start=(-6.0, -5.0, 0.0),
        waypoints=((0.0, 0.0),),
        duration=60.0,
        acceptance_radius=1.0,
        speed=0.8,
        kind="station",
    ),
    "waypoints": Task(
        name="waypoints",
        description="a 25 m square of four waypoints, in order, within 120 s",
        start=(0.0, 0.0, 0.0),
        waypoints=((25.0, 0.0), (25.0, 25.0), (0.0, 25.0), (0.0, 0.0)),
        duration=120.0,
        acceptance_radius=2.0,
    ),
    "path_following": Task(
        name="path_following",
        description="a lawn-mower path 40 m + 10 m + 40 m, within 5 m of it, within 120 s",
        start=(0.0, 0.0, 0.0),
        waypoints=((40.0, 0.0), (40.0, 10.0), (0.0, 10.0)),
        duration=120.0,
        acceptance_radius=2.0,
        kind="path",
        max_cross_track=5.0,
    ),
    "bridge_inspection": Task(
        name="bridge_inspection",
        description="six photo points around two bridge pillars, no collision, within 150 s",
        start=(0.0, 15.0, -90.0),
        waypoints=(
            (0.0, 8.5),
            (-3.5, 5.0),
            (0.0, 0.0),
            (-3.5, -5.0),
            (0.0, -8.5),
            (3.5, -5.0),
            (3.5, 5.0),
        ),  # fmt: skip
        duration=150.0,
        acceptance_radius=1.5,
        kind="inspection",
        obstacles=PILLARS,
    ),
}


def get_task(name: str) -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known: {', '.join(TASKS)}")
    return TASKS[name]
