"""The controller plug-in contract of the GNC benchmark, and the built-in baselines.

A controller is a Python class with two methods (see ``docs/gnc_bench.md``)::

    class MyController:
        name = "mine"
        def reset(self, *, task: dict, boat: dict, seed: int) -> None: ...
        def act(self, obs: dict, t: float) -> dict: ...

``reset`` is called once before a run with the task (``Task.to_obs()``: waypoints, path,
target, acceptance radius, cruise speed, obstacles), the boat file as a dict (its mixer,
thrusters, joints) and the run's seed.  ``act`` is called at the scenario's ``control_rate_hz``
(20 Hz) with ``obs`` (``"t"``, ``"state"``: ``BoatState.to_dict()`` - position, quaternion,
rpy, nu, velocity_world, sog, actuators; ``"task"``: as in ``reset``; ``"progress"``: index of
the next waypoint the benchmark counts) and must return either
``{"throttle": -1..1, "steering": -1..1}`` (mapped by the boat's mixer; steering > 0 turns to
port) or ``{"actuators": {name: value}}`` (PWM in us, joint angles in rad).  A controller must
be deterministic for a given seed.  ``--controller package.module:Class`` loads any class with
this contract; ``orientation`` and ``los`` are the built-in ones.
"""

from __future__ import annotations

import importlib
import math
from typing import Any, Protocol, runtime_checkable

import numpy as np

from wakefield.config.scenario import ControllerConfig
from wakefield.control.guidance import WaypointGuidance
from wakefield.state import BoatState


@runtime_checkable
class Controller(Protocol):
    """The observe/act contract (module docstring)."""

    name: str

    def reset(self, *, task: dict[str, Any], boat: dict[str, Any], seed: int) -> None: ...

    def act(self, obs: dict[str, Any], t: float) -> dict[str, Any]: ...


class GuidanceController:
    """Adapter of the built-in waypoint laws (``wakefield.control.guidance``) to the contract.

    ``orientation``: the seed's law (bow at the next waypoint, PD on heading, fixed throttle).
    ``los``: lookahead line-of-sight path following (Fossen 2021 Sec. 12.4.2) with a speed loop.
    For station keeping, the law is re-armed on its waypoint whenever the boat drifts out of the
    task's acceptance circle (both laws stop the motors once inside it).
    """

    def __init__(self, law: str, *, gains: dict[str, float] | None = None,
                 throttle: float = 1.0) -> None:  # fmt: skip
        if law not in ("orientation", "los"):
            raise ValueError(f"unknown built-in law {law!r}; expected orientation or los")
        self.name = law
        self.law = law
        self.gains = dict(gains or {})
        self.throttle = float(throttle)
        self.g: WaypointGuidance | None = None
        self.task: dict[str, Any] = {}

    def reset(self, *, task: dict[str, Any], boat: dict[str, Any], seed: int) -> None:
        self.task = task
        cfg = ControllerConfig(
            type=self.law,
            waypoints=[tuple(w) for w in task["waypoints"]],
            speed=float(task.get("speed", 1.0)),
            throttle=self.throttle,
            acceptance_radius=float(task.get("acceptance_radius", 2.0)),
            gains=self.gains,
        )
        self.g = WaypointGuidance(cfg)

    def act(self, obs: dict[str, Any], t: float) -> dict[str, Any]:
        assert self.g is not None, "reset() first"
        st = BoatState.from_dict(obs["state"])
        if self.task.get("kind") == "station" and self.g.done:
            tgt = np.asarray(self.task["target"], float)
            if math.hypot(*(st.position[:2] - tgt)) > self.task.get("acceptance_radius", 1.0):
                self.g.reset(self.g.waypoints, start_index=len(self.g.waypoints) - 1)
        thr, steer = self.g.update(st, t)
        return {"throttle": thr, "steering": steer}


BUILTIN = {
    "orientation": lambda: GuidanceController("orientation"),
    # course feedback: the LOS loop closed on the course over ground, which compensates drift
    # from current and wind (Fossen 2021 Sec. 12.4.1); on the heading a steady drift makes the
    # boat miss the acceptance circles
    "los": lambda: GuidanceController("los", gains={"course_feedback": 1.0}),
}


def make(name: str) -> Controller:
    """A built-in controller by name, or ``package.module:Class`` (instantiated without args)."""
    if name in BUILTIN:
        return BUILTIN[name]()
    if ":" in name:
        mod, _, cls = name.partition(":")
        try:
            obj = getattr(importlib.import_module(mod), cls)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"controller {name!r}: cannot load {cls} from {mod} ({exc})") from exc
        ctrl = obj()
        for meth in ("reset", "act"):
            if not callable(getattr(ctrl, meth, None)):
                raise ValueError(f"controller {name!r} has no {meth}() (see docs/gnc_bench.md)")
        if not getattr(ctrl, "name", None):
            ctrl.name = name
        return ctrl
    raise ValueError(
        f"unknown controller {name!r}; built-in: {', '.join(BUILTIN)}, or package.module:Class"
    )
