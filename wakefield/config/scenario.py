"""Scenario files: the world, its fields, its obstacles and its boats.

A scenario is data (``scenarios/*.yaml``); see ``docs/scenarios.md`` for every key.  Field specs
are validated by the field packages themselves (``wakefield.fields.<kind>.build``); boat files by
``wakefield.config.boat``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from wakefield.config.loader import Strict, load_yaml, validate
from wakefield.errors import ConfigError
from wakefield.keys import check_name

MAX_SEED = 2**63 - 1  # seeds feed numpy's SeedSequence: whole numbers >= 0
MAX_DURATION_S = 1e7  # about 116 days of simulated time


class Finite(Strict):
    """A scenario object whose numbers must be finite (no .nan, .inf in the file)."""

    model_config = ConfigDict(**Strict.model_config, allow_inf_nan=False)


class GeoOrigin(Finite):
    """Geodetic position of the world origin (WGS84)."""

    lat_deg: float = Field(0.0, ge=-90, le=90)
    lon_deg: float = Field(0.0, ge=-180, le=180)
    alt_m: float = 0.0


class DivergenceLimits(Finite):
    """The envelope a boat's state must stay in (``physics.limits``); outside it the run stops
    with an error naming the boat and the quantity.  Defaults are far beyond any small boat: the
    fastest USVs make about 25 m/s, and a hull spinning at 50 rad/s or 20 m off the water has
    left the physics, not the sea."""

    max_speed: float = Field(50.0, gt=0, description="|v| of the body origin, m/s")
    max_angular_rate: float = Field(50.0, gt=0, description="|omega|, rad/s")
    max_heave: float = Field(20.0, gt=0, description="|z| of the body origin, m")


class PhysicsConfig(Finite):
    dt: float = Field(0.001, gt=0, le=0.02, description="physics step, s")
    field_rate_hz: float = Field(20.0, gt=0, le=1000, description="field queries per second")
    output_rate_hz: float = Field(10.0, gt=0, le=1000, description="trajectory rows per second")
    publish_rate_hz: float = Field(20.0, gt=0, le=1000, description="state publications per s")
    control_rate_hz: float = Field(20.0, gt=0, le=1000, description="on-board controller rate")
    g: float = Field(9.81, gt=0)
    rho_water: float = Field(1000.0, gt=0, description="kg/m^3 (fresh water)")
    rho_air: float = Field(1.225, gt=0, description="kg/m^3")
    realtime_factor: float | None = Field(
        None, gt=0, description="pace to wall clock at this speed-up; None = as fast as possible"
    )
    limits: DivergenceLimits = Field(default_factory=DivergenceLimits)

    @model_validator(mode="after")
    def _whole_multiples(self) -> PhysicsConfig:
        for name in ("field_rate_hz", "output_rate_hz", "control_rate_hz", "publish_rate_hz"):
            n = 1.0 / (getattr(self, name) * self.dt)
            if abs(n - round(n)) > 1e-6 or round(n) < 1:
                raise ValueError(f"1/({name} * dt) must be a whole number of steps, got {n:.4g}")
        return self

    def steps_per(self, rate_hz: float) -> int:
        return max(1, round(1.0 / (rate_hz * self.dt)))


class Obstacle(Finite):
    """A static obstacle.  ``cylinder``: vertical pillar; ``box``: quay wall or block."""

    name: str
    type: Literal["cylinder", "box"]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # centre, world frame, m
    radius: float | None = Field(None, gt=0)  # cylinder
    height: float = Field(4.0, gt=0)
    size: tuple[float, float, float] | None = None  # box full extents, m
    yaw_deg: float = 0.0

    @model_validator(mode="after")
    def _shape(self) -> Obstacle:
        if self.type == "cylinder" and self.radius is None:
            raise ValueError("a cylinder needs 'radius'")
        if self.type == "box" and self.size is None:
            raise ValueError("a box needs 'size' [x, y, z]")
        return self


class StartPose(Finite):
    x: float = 0.0
    y: float = 0.0
    yaw_deg: float = 0.0  # counter-clockwise from east
    u: float = 0.0  # initial surge speed, m/s


class ControllerConfig(Finite):
    """The on-board controller of a boat in a scenario (see ``wakefield.control``).

    ``constant``: hold fixed actuator commands (``actuators``).  ``waypoints``: the seed's
    orientation-based controller (``orientation``) or line-of-sight path following (``los``).
    """

    type: Literal["none", "constant", "orientation", "los"] = "none"
    actuators: dict[str, float] = Field(default_factory=dict)
    waypoints: list[tuple[float, float]] = Field(default_factory=list)
    speed: float = Field(1.0, gt=0, description="cruise speed for 'los', m/s")
    throttle: float = Field(1.0, ge=0, le=1, description="cruise throttle for 'orientation'")
    acceptance_radius: float = Field(2.0, gt=0)
    loop: bool = False
    gains: dict[str, float] = Field(default_factory=dict)

    @field_validator("gains")
    @classmethod
    def _known_gains(cls, v: dict[str, float]) -> dict[str, float]:
        from wakefield.control.guidance import DEFAULT_GAINS  # the gains live with the laws

        unknown = sorted(set(v) - set(DEFAULT_GAINS))
        if unknown:
            raise ValueError(f"unknown controller gains {unknown}; known: {sorted(DEFAULT_GAINS)}")
        return v


class BoatEntry(Finite):
    id: str
    boat: str  # path to a boat YAML, relative to the scenario file
    start: StartPose = StartPose()
    controller: ControllerConfig = ControllerConfig()

    @field_validator("id")
    @classmethod
    def _id(cls, v: str) -> str:
        return check_name(v, "boat id")


class Scenario(Finite):
    name: str
    description: str = ""
    world: str = "default"
    seed: int = Field(0, ge=0, le=MAX_SEED)
    duration: float = Field(60.0, gt=0, le=MAX_DURATION_S, description="s")
    origin: GeoOrigin = GeoOrigin()
    physics: PhysicsConfig = PhysicsConfig()
    fields: dict[Literal["water", "wind", "waves"], list[dict[str, Any]]] = Field(
        default_factory=dict
    )
    obstacles: list[Obstacle] = Field(default_factory=list)
    boats: list[BoatEntry] = Field(default_factory=list)

    @field_validator("world")
    @classmethod
    def _world(cls, v: str) -> str:
        return check_name(v, "world")

    @model_validator(mode="after")
    def _unique_ids(self) -> Scenario:
        ids = [b.id for b in self.boats]
        dup = {i for i in ids if ids.count(i) > 1}
        if dup:
            raise ValueError(f"boat ids must be unique, repeated: {sorted(dup)}")
        return self


class LoadedScenario:
    """A validated scenario with the file it came from (for relative paths and error messages)."""

    def __init__(self, scenario: Scenario, path: Path, raw: Any) -> None:
        self.scenario = scenario
        self.path = path
        self.base_dir = path.parent
        self.raw = raw

    def resolve(self, rel: str | Path) -> Path:
        p = Path(rel).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)

    def config_hash(self) -> str:
        """SHA-256 of the scenario as validated (stable key order), first 16 hex digits."""
        blob = json.dumps(self.scenario.model_dump(mode="json"), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def with_overrides(self, *, seed: int | None = None, duration: float | None = None):
        """The scenario with another seed or duration (command line), validated as in a file:
        a ``ConfigError`` names ``--seed`` / ``--duration`` and the value."""
        if seed is None and duration is None:
            return self
        upd: dict[str, Any] = {}
        if seed is not None:
            upd["seed"] = seed
        if duration is not None:
            upd["duration"] = duration
        try:
            sc = Scenario.model_validate({**self.scenario.model_dump(), **upd})
        except ValidationError as exc:
            key = str(exc.errors()[0]["loc"][0])
            what = (f"a whole number in 0..{MAX_SEED}" if key == "seed"
                    else f"a finite number of seconds in (0, {MAX_DURATION_S:g}]")  # fmt: skip
            raise ConfigError(
                str(self.path), f"--{key}", f"{what}, got {str(upd.get(key))[:40]}"
            ) from None
        return LoadedScenario(sc, self.path, self.raw)


def load_scenario(path: str | Path) -> LoadedScenario:
    p = Path(path)
    raw = load_yaml(p)
    return LoadedScenario(validate(Scenario, raw, file=p), p.resolve(), raw)
