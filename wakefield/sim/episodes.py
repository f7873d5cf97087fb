"""Many independent episodes side by side in one world.

Each episode is one boat of the world's ``group`` of that episode: it has its own seed, its own
fields (built for that seed: wave phases, gusts, current turbulence), its own clock (time since
its last reset) and its own events; boats of different episodes never touch (``World`` groups).
All episodes are stepped together - one compiled pass over all boats per physics step - so N
episodes cost about N boats, not N processes.  This is the engine of the vectorised Gymnasium
environments (``wakefield.envs``) and of the GNC harness (``wakefield.bench``).

The loop is the one of ``Simulation`` (fields first at their rate, then commands, then physics
steps), per episode on its own clock, so an episode reproduces ``Simulation`` on the same
scenario and seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wakefield.config.scenario import LoadedScenario, StartPose
from wakefield.fields.base import Field
from wakefield.sim.simulation import local_fields
from wakefield.sim.world import World
from wakefield.state import BoatState, WorldState

# seed -> the episode's scenario (one boat, its start, its fields' specs); the physics settings
# and obstacles of the first one hold for all
ScenarioFactory = Callable[[int], LoadedScenario]


@dataclass
class Episode:
    """One episode's bookkeeping."""

    index: int
    boat_id: str
    seed: int
    loaded: LoadedScenario
    fields: dict[str, Field]
    k0: int  # world step of its last reset
    events: list[dict] = field(default_factory=list)
    resets: int = 0


class Episodes:
    """N episodes of scenarios from ``factory(seed)`` in one world (see the module docstring).

    ``seeds``: the first seed of every episode.  ``sensors=False`` (the default) leaves the
    boats' sensors out.
    """

    def __init__(self, factory: ScenarioFactory, seeds: Sequence[int], *, sensors: bool = False):
        if not seeds:
            raise ValueError("Episodes needs at least one seed")
        self.factory = factory
        first = factory(int(seeds[0]))
        sc = first.scenario
        if len(sc.boats) != 1:
            raise ValueError(f"{first.path}: an episode scenario must have exactly one boat")
        self.cfg = sc.physics
        self.n_field = self.cfg.steps_per(self.cfg.field_rate_hz)
        self.n_ctrl = self.cfg.steps_per(self.cfg.control_rate_hz)
        self.world = World(sc.physics, sc.obstacles, seed=sc.seed, origin=sc.origin)
        self.with_sensors = sensors
        self.episodes: list[Episode] = []
        self.field_queries = 0
        self.field_time = 0.0
        self._ahead: dict[int, tuple] = {}  # episode -> (step, request, samples) asked ahead
        from wakefield.config.boat import load_boat

        for e, seed in enumerate(seeds):
            loaded = first if e == 0 else factory(int(seed))
            entry = loaded.scenario.boats[0]
            boat = load_boat(loaded.resolve(entry.boat))
            if not sensors:
                boat = boat.model_copy(update={"sensors": type(boat.sensors)()})
            bid = f"e{e}"
            self.world.add_boat(bid, boat, entry.start, group=e)
            self.episodes.append(Episode(e, bid, int(seed), loaded, local_fields(loaded), 0))
            self._apply_start_commands(self.episodes[-1])

    def __len__(self) -> int:
        return len(self.episodes)

    @property
    def k(self) -> int:
        """Physics steps the world has taken."""
        return self.world.k

    def t(self, e: int) -> float:
        """Time of episode ``e`` since its last reset, s."""
        return (self.k - self.episodes[e].k0) * self.cfg.dt

    # -- resets ------------------------------------------------------------------------------
    def _apply_start_commands(self, ep: Episode) -> None:
        ctl = ep.loaded.scenario.boats[0].controller
        if ctl.type == "constant" and ctl.actuators:
            self.world.set_command(ep.boat_id, dict(ctl.actuators))

    def reset(self, e: int, seed: int | None = None) -> None:
        """Start episode ``e`` again from its scenario's start (a new seed: new start jitter
        and new fields); the other episodes go on undisturbed."""
        ep = self.episodes[e]
        if seed is not None and int(seed) != ep.seed:
            ep.seed = int(seed)
            ep.loaded = self.factory(ep.seed)
            ep.fields = local_fields(ep.loaded)
        start: StartPose = ep.loaded.scenario.boats[0].start
        self.world.reset_boat(ep.boat_id, start)
        self._apply_start_commands(ep)
        ep.k0 = self.k
        ep.events = []
        ep.resets += 1
        self._ahead.pop(e, None)  # asked for the old course

    # -- inputs ------------------------------------------------------------------------------
    def command(self, e: int, msg: Mapping[str, Any]) -> None:
        """``{"throttle": -1..1, "steering": -1..1}`` through the boat's mixer, or
        ``{"actuators": {name: value}}`` (PWM us, rad)."""
        bid = self.episodes[e].boat_id
        if "actuators" in msg:
            self.world.set_command(bid, {str(k): float(v) for k, v in msg["actuators"].items()})
        else:
            thr = float(np.clip(float(msg.get("throttle", 0.0)), -1.0, 1.0))
            steer = float(np.clip(float(msg.get("steering", 0.0)), -1.0, 1.0))
            self.world.set_command(bid, self.world.mix(bid, thr, steer))

    # -- the loop ----------------------------------------------------------------------------
    def _sample(self, req: Any, due: list[int], times: list[float]) -> dict[str, dict]:
        """The due episodes' fields at their rows of ``req``, each at its own time, as full-size
        sample arrays (other rows zero)."""
        lay = self.world.field_rows()
        samples: dict[str, dict[str, np.ndarray]] = {}
        for kind, pts in req.points.items():
            parts: dict[str, np.ndarray] = {}
            for e, t in zip(due, times, strict=True):
                f = self.episodes[e].fields.get(kind)
                rows = lay[kind][e]
                if f is None or not len(rows):
                    continue
                for key, val in f.sample(pts[rows], t).items():
                    val = np.asarray(val)
                    if key not in parts:
                        parts[key] = np.zeros((len(pts), *val.shape[1:]), dtype=val.dtype)
                    parts[key][rows] = val
            if parts:
                samples[kind] = parts
        return samples

    def _query_fields(self, due: list[int]) -> None:
        """Hold the due episodes' field samples: those asked one field step ahead (as
        ``Simulation`` does, at the points the boats were heading for), or asked now after a
        reset; then ask ahead for their next field step."""
        t0 = time.perf_counter()
        ready = [e for e in due if self._ahead.get(e, (None,))[0] == self.k]
        fresh = [e for e in due if e not in ready]
        groups: dict[int, tuple[Any, dict, list[int]]] = {}  # asked together: held together
        for e in ready:
            _, req, samples = self._ahead.pop(e)
            groups.setdefault(id(req), (req, samples, []))[2].append(e)
        for req, samples, boats in groups.values():
            self.world.set_fields(samples, self.world.t, boats=boats, request=req)
        if fresh:
            req = self.world.field_request()
            samples = self._sample(req, fresh, [self.t(e) for e in fresh])
            self.world.set_fields(samples, self.world.t, boats=fresh, request=req)
        ahead = self.n_field * self.cfg.dt
        req = self.world.field_request(ahead)
        times = [(self.k + self.n_field - self.episodes[e].k0) * self.cfg.dt for e in due]
        samples = self._sample(req, due, times)
        for e in due:
            self._ahead[e] = (self.k + self.n_field, req, samples)
        self.field_queries += 1
        self.field_time += time.perf_counter() - t0

    def step(self, n_steps: int) -> None:
        """Advance every episode ``n_steps`` physics steps (fields when due on each episode's
        own clock); collision events go to their episode."""
        end = self.k + int(n_steps)
        while self.k < end:
            due = [e for e, ep in enumerate(self.episodes) if (self.k - ep.k0) % self.n_field == 0]
            if due:
                if self.k > 0:
                    self.world.check_divergence()
                self._query_fields(due)
            nxt = min([end] + [
                self.k + self.n_field - (self.k - ep.k0) % self.n_field for ep in self.episodes
            ])  # fmt: skip
            self.world.step(nxt - self.k)
            for ev in self.world.pop_events():
                b = ev.get("boat", "")
                if b.startswith("e") and b[1:].isdigit() and int(b[1:]) < len(self.episodes):
                    self.episodes[int(b[1:])].events.append(ev)

    # -- outputs -----------------------------------------------------------------------------
    def state(self) -> WorldState:
        """Every episode's boat as arrays, row e = episode e."""
        return self.world.state()

    def boat_state(self, e: int) -> BoatState:
        s = self.world.boat_state(self.episodes[e].boat_id)
        s.t = self.t(e)
        return s

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> Episodes:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
