"""The simulation loop: fields in batches, controllers, physics steps, outputs.

The same loop runs in-process (fields are local objects) and in the physics service (fields are
``RemoteField`` proxies); it cannot tell which, so both give the same trajectory for one seed.

Per field step (``physics.field_rate_hz``) the loop asks every field once for all the points of
all boats (one batched query per field), hands the samples to the world, which holds them (and
extrapolates the waves) until the next field step.  Controllers run at ``control_rate_hz``,
outputs at ``output_rate_hz``; every rate is a whole number of physics steps.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from services.physics.engine import PhysicsWorld
from wakefield.config.boat import load_boat
from wakefield.config.scenario import BoatEntry, LoadedScenario
from wakefield.control.guidance import make_controller
from wakefield.fields.base import Field
from wakefield.state import BoatState

Hook = Callable[[float, dict[str, BoatState]], None]


class Simulation:
    """One world: its boats, controllers and the fields they see."""

    def __init__(
        self,
        loaded: LoadedScenario,
        fields: Mapping[str, Field],
        *,
        boats: Sequence[BoatEntry] | None = None,
    ) -> None:
        self.loaded = loaded
        sc = loaded.scenario
        self.cfg = sc.physics
        self.fields = dict(fields)
        self.world = PhysicsWorld(sc.physics, sc.obstacles, seed=sc.seed, origin=sc.origin)
        self.entries: list[BoatEntry] = []
        self.boat_files: dict[str, Any] = {}
        self.controllers: dict[str, Any] = {}
        self.external: dict[str, dict[str, Any]] = {}  # boat -> latest external command
        self.modes: dict[str, str] = {}
        for b in sc.boats if boats is None else boats:
            self.spawn(b)
        self.n_field = self.cfg.steps_per(self.cfg.field_rate_hz)
        self.n_ctrl = self.cfg.steps_per(self.cfg.control_rate_hz)
        self.n_out = self.cfg.steps_per(self.cfg.output_rate_hz)
        self.n_pub = self.cfg.steps_per(self.cfg.publish_rate_hz)
        self.k = 0  # physics steps taken
        self.field_queries = 0
        self.field_time = 0.0
        self.pending_events: list[dict] = []

    def spawn(self, entry: BoatEntry) -> None:
        """Add a boat (at its start pose, at the current time)."""
        if entry.id in self.boat_files:
            raise ValueError(f"boat {entry.id!r} exists already")
        boat = load_boat(self.loaded.resolve(entry.boat))
        self.world.add_boat(entry.id, boat, entry.start)
        self.entries.append(entry)
        self.boat_files[entry.id] = boat
        self.controllers[entry.id] = make_controller(entry.controller)
        self.modes[entry.id] = entry.controller.type
        if entry.controller.type == "constant" and entry.controller.actuators:
            self.world.set_command(entry.id, dict(entry.controller.actuators))

    @property
    def t(self) -> float:
        return self.k * self.cfg.dt

    @property
    def boat_ids(self) -> list[str]:
        return [b.id for b in self.entries]

    # -- inputs ------------------------------------------------------------------------------
    def command(self, boat_id: str, msg: Mapping[str, Any]) -> None:
        """An external command (``{"actuators": {...}}`` or ``{"throttle", "steering"}``).

        It takes effect at the next control tick and overrides the on-board controller.
        """
        if boat_id not in self.boat_files:
            raise ValueError(f"unknown boat {boat_id!r}; boats here: {self.boat_ids}")
        if "actuators" in msg:
            acts = msg["actuators"]
            if not isinstance(acts, Mapping):
                raise ValueError("'actuators' must be an object of name: value")
            cmd = {str(k): float(v) for k, v in acts.items()}
        elif "throttle" in msg or "steering" in msg:
            thr = float(np.clip(float(msg.get("throttle", 0.0)), -1.0, 1.0))
            steer = float(np.clip(float(msg.get("steering", 0.0)), -1.0, 1.0))
            cmd = {"__mix__": (thr, steer)}
        else:
            raise ValueError("a command needs 'actuators' or 'throttle'/'steering'")
        if not all(np.isfinite(v) for v in np.ravel(list(cmd.values()))):
            raise ValueError("command values must be finite numbers")
        self.external[boat_id] = cmd
        mode = str(msg.get("mode", "external"))
        if self.modes.get(boat_id) != mode:
            self.modes[boat_id] = mode
            self.pending_events.append({"t": self.t, "type": "mode", "boat": boat_id, "mode": mode})

    # -- the loop ----------------------------------------------------------------------------
    def _query_fields(self) -> None:
        t0 = time.perf_counter()
        points = self.world.field_points()
        samples = {}
        for kind, pts in points.items():
            if kind in self.fields and len(pts):
                samples[kind] = self.fields[kind].sample(pts, self.t)
        self.world.set_fields(samples, self.t)
        self.field_queries += 1
        self.field_time += time.perf_counter() - t0

    def _control(self) -> None:
        for boat_id in self.boat_ids:
            ext = self.external.get(boat_id)
            if ext is not None:
                if "__mix__" in ext:
                    self.world.set_command(boat_id, self.world.mix(boat_id, *ext["__mix__"]))
                else:
                    self.world.set_command(boat_id, ext)
                continue
            ctrl = self.controllers.get(boat_id)
            if ctrl is not None:
                thr, steer = ctrl.update(self.world.state(boat_id), self.t)
                self.world.set_command(boat_id, self.world.mix(boat_id, thr, steer))
                for ev in ctrl.reached_events():
                    self.pending_events.append({**ev, "boat": boat_id})

    def states(self) -> dict[str, BoatState]:
        out = {}
        for boat_id in self.boat_ids:
            s = self.world.state(boat_id)
            s.mode = self.modes.get(boat_id, "")
            out[boat_id] = s
        return out

    def pop_events(self) -> list[dict]:
        evs = self.pending_events + self.world.pop_events()
        self.pending_events = []
        return evs

    def advance(
        self,
        n_steps: int,
        *,
        on_output: Hook | None = None,
        on_publish: Hook | None = None,
        on_events: Callable[[list[dict]], None] | None = None,
    ) -> None:
        """Advance ``n_steps`` physics steps, calling the hooks when their rate falls due."""
        end = self.k + n_steps
        while self.k < end:
            k = self.k
            if k % self.n_field == 0:
                self._query_fields()
            if k % self.n_ctrl == 0:
                self._control()
            due_out = on_output is not None and k % self.n_out == 0
            due_pub = on_publish is not None and k % self.n_pub == 0
            if due_out or due_pub:
                states = self.states()
                if due_out:
                    on_output(self.t, states)
                if due_pub:
                    on_publish(self.t, states)
            if on_events is not None and (due_out or due_pub):
                evs = self.pop_events()
                if evs:
                    on_events(evs)
            # step until the next tick of any rate
            nxt = min(
                end,
                *(k - k % n + n for n in (self.n_field, self.n_ctrl, self.n_out, self.n_pub)),
            )
            self.world.step(nxt - k)
            self.k = nxt

    def close(self) -> None:
        self.world.close()
