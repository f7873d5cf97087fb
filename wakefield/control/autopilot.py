"""The built-in autopilot: flight modes on top of the waypoint guidance laws.

Modes follow ArduPilot Rover (https://ardupilot.org/rover/docs/rover-control-modes.html):

- ``MANUAL``: throttle and steering straight from the pilot (RC override / manual control).
- ``HOLD``: throttle 0, steering 0 (a boat drifts; it does not hold position).
- ``GUIDED``: go to one target point, then stop (throttle 0) on arrival.
- ``AUTO``: follow the mission's navigation items; at the end switch to HOLD.
- ``RTL``: go back to home, then HOLD.

Disarmed, the outputs are always zero.  Everything runs on simulation time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wakefield.config.scenario import ControllerConfig
from wakefield.control.guidance import DEFAULT_GAINS, WaypointGuidance
from wakefield.state import BoatState

MODES = ("MANUAL", "HOLD", "GUIDED", "AUTO", "RTL")


@dataclass
class MissionNav:
    """A navigation point of a mission: its sequence number and world ENU position (m)."""

    seq: int
    x: float
    y: float
    speed: float | None = None  # m/s from a preceding DO_CHANGE_SPEED, if any


@dataclass
class AutopilotSettings:
    """The tunables exposed as parameters."""

    law: str = "los"  # "orientation" | "los"
    speed: float = 1.5  # m/s cruise speed (los)
    throttle: float = 0.6  # cruise throttle (orientation)
    acceptance_radius: float = 2.0  # m
    # Slow down within 8 m of the final point so the boat stops near it (Rover does the same).
    gains: dict[str, float] = field(default_factory=lambda: {**DEFAULT_GAINS, "slow_radius": 8.0})


class Autopilot:
    """Mode logic of one boat.  ``update`` returns ``(throttle, steering)`` in [-1, 1]."""

    def __init__(self, settings: AutopilotSettings | None = None) -> None:
        self.settings = settings or AutopilotSettings()
        self.armed = False
        self.mode = "HOLD"
        self.home: np.ndarray | None = None
        self.mission: list[MissionNav] = []
        self.mission_current = 0  # sequence number of the active mission item
        self.mission_complete = False  # the last item was reached (until a new start)
        self.manual = (0.0, 0.0)
        self.guided_target: np.ndarray | None = None
        self._guidance: WaypointGuidance | None = None
        self._seqs: list[int] = []
        self._events: list[dict] = []
        self._last_pos: np.ndarray | None = None

    # -- commands ---------------------------------------------------------------------------
    def arm(self, on: bool) -> bool:
        self.armed = bool(on)
        if not on:
            self.manual = (0.0, 0.0)
        return True

    def set_mode(self, mode: str) -> bool:
        """Switch mode; False (and no change) for an unknown mode or AUTO without a mission."""
        mode = mode.upper()
        if mode not in MODES:
            return False
        if mode == "AUTO" and not self.mission:
            return False
        if mode == "RTL" and self.home is None and self._last_pos is None:
            return False
        self.mode = mode
        if mode == "AUTO":
            self.mission_complete = False
        self._guidance = None  # rebuilt on the next update
        self._events.append({"type": "mode", "mode": mode})
        return True

    def set_guided_target(self, x: float, y: float) -> None:
        self.guided_target = np.array([x, y], dtype=float)
        self._guidance = None
        if self.mode != "GUIDED":
            self.set_mode("GUIDED")

    def set_mission(self, items: list[MissionNav]) -> None:
        self.mission = list(items)
        self.mission_complete = False
        self.mission_current = items[0].seq if items else 0
        if self.mode == "AUTO":
            self._guidance = None
            if not items:
                self.set_mode("HOLD")

    def set_mission_current(self, seq: int) -> bool:
        if self.mission and not any(m.seq >= seq for m in self.mission):
            return False
        self.mission_current = int(seq)
        self.mission_complete = False
        if self.mode == "AUTO":
            self._guidance = None
        return True

    def set_manual(self, throttle: float, steering: float) -> None:
        self.manual = (float(np.clip(throttle, -1, 1)), float(np.clip(steering, -1, 1)))

    def set_speed(self, speed: float) -> None:
        if speed > 0:
            self.settings.speed = float(speed)
            if self._guidance is not None:
                self._guidance.speed = float(speed)

    def retune(self) -> None:
        """Apply changed settings (gains, law) to the running guidance."""
        self._guidance = None

    def events(self) -> list[dict]:
        """Pop events since the last call: ``mission_reached {seq}``, ``mode {mode}``."""
        ev, self._events = self._events, []
        return ev

    # -- control ----------------------------------------------------------------------------
    def _make(self, points: list[tuple[float, float]], speed: float | None = None) -> None:
        s = self.settings
        cfg = ControllerConfig(
            type=s.law if s.law in ("orientation", "los") else "los",
            waypoints=points,
            speed=speed or s.speed,
            throttle=min(1.0, max(0.0, s.throttle)),
            acceptance_radius=s.acceptance_radius,
            gains={k: v for k, v in s.gains.items() if k in DEFAULT_GAINS},
        )
        self._guidance = WaypointGuidance(cfg)

    def _start_route(self, pos: np.ndarray) -> None:
        if self.mode == "AUTO":
            legs = [m for m in self.mission if m.seq >= self.mission_current]
            if not legs:
                self.set_mode("HOLD")
                return
            self._seqs = [m.seq for m in legs]
            self._make([(m.x, m.y) for m in legs], legs[0].speed)
            self.mission_current = legs[0].seq
            # The leg into the current item starts at the previous item, if there is one.
            prev = [m for m in self.mission if m.seq < self.mission_current]
            if prev and self._guidance is not None:
                self._guidance._prev = np.array([prev[-1].x, prev[-1].y])
        elif self.mode == "GUIDED":
            tgt = self.guided_target if self.guided_target is not None else pos
            self._seqs = []
            self._make([(float(tgt[0]), float(tgt[1]))])
        elif self.mode == "RTL":
            home = self.home if self.home is not None else pos
            self._seqs = []
            self._make([(float(home[0]), float(home[1]))])

    def update(self, state: BoatState, t: float) -> tuple[float, float]:
        pos = np.asarray(state.position[:2], dtype=float)
        self._last_pos = pos
        if self.home is None:
            self.home = pos.copy()
        if not self.armed:
            return 0.0, 0.0
        if self.mode == "MANUAL":
            return self.manual
        if self.mode == "HOLD":
            return 0.0, 0.0
        if self._guidance is None:
            self._start_route(pos)
            if self._guidance is None:
                return 0.0, 0.0
        g = self._guidance
        out = g.update(state, t)
        for ev in g.reached_events():
            if self.mode == "AUTO" and ev["index"] < len(self._seqs):
                seq = self._seqs[ev["index"]]
                self._events.append({"type": "mission_reached", "seq": seq, "t": ev["t"]})
                nxt = ev["index"] + 1
                if nxt < len(self._seqs):
                    self.mission_current = self._seqs[nxt]
                    sp = self.mission[[m.seq for m in self.mission].index(self._seqs[nxt])].speed
                    if sp:
                        g.speed = sp
            elif self.mode in ("GUIDED", "RTL"):
                self._events.append({"type": "target_reached", "mode": self.mode, "t": ev["t"]})
        if g.done:
            if self.mode == "AUTO":
                self.mission_complete = True
            if self.mode in ("AUTO", "RTL"):
                self.set_mode("HOLD")
            return 0.0, 0.0  # GUIDED stays in GUIDED and stops at the target
        return out

    @property
    def cross_track_error(self) -> float:
        return float(self._guidance.info["cross_track_error"]) if self._guidance else 0.0

    @property
    def target(self) -> list[float] | None:
        return self._guidance.info["target"] if self._guidance else None
