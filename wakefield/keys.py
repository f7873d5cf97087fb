"""Zenoh key expressions: the one place that spells them.  See ``docs/protocol.md``.

Everything of one simulated world lives under ``wakefield/<world>/``; several worlds can share a
Zenoh network without seeing each other.
"""

from __future__ import annotations

import re

PROTOCOL_VERSION = 1
ROOT = "wakefield"
_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def check_name(name: str, what: str = "name") -> str:
    """World, boat, sensor and service names are plain chunks: letters, digits, ``_`` and ``-``."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"{what} {name!r} must match [A-Za-z0-9_-]+")
    return name


class Keys:
    """Key expressions of one world."""

    def __init__(self, world: str = "default") -> None:
        self.world = check_name(world, "world")
        self.prefix = f"{ROOT}/{self.world}"

    # fields (queryables, binary)
    def field_sample(self, kind: str) -> str:
        return f"{self.prefix}/fields/{kind}/sample"

    def field_physics(self, kind: str) -> str:
        """The physics' own lane: the request and reply of ``field_sample``, served first."""
        return f"{self.prefix}/fields/{kind}/physics"

    def field_info(self, kind: str) -> str:
        return f"{self.prefix}/fields/{kind}/info"

    def field_grid(self, kind: str) -> str:
        return f"{self.prefix}/fields/{kind}/grid"

    # boats (pub/sub)
    def boat_state(self, boat: str) -> str:
        return f"{self.prefix}/boats/{check_name(boat, 'boat')}/state"

    def boat_cmd(self, boat: str) -> str:
        return f"{self.prefix}/boats/{check_name(boat, 'boat')}/cmd"

    def boat_sensor(self, boat: str, sensor: str) -> str:
        return f"{self.prefix}/boats/{check_name(boat, 'boat')}/sensors/{check_name(sensor)}"

    def boat_events(self, boat: str) -> str:
        return f"{self.prefix}/boats/{check_name(boat, 'boat')}/events"

    @property
    def all_states(self) -> str:
        return f"{self.prefix}/boats/*/state"

    @property
    def all_cmds(self) -> str:
        return f"{self.prefix}/boats/*/cmd"

    @property
    def all_sensors(self) -> str:
        return f"{self.prefix}/boats/*/sensors/*"

    @property
    def all_events(self) -> str:
        return f"{self.prefix}/boats/*/events"

    # simulation clock (pub/sub) and control (queryables, JSON)
    @property
    def clock(self) -> str:
        return f"{self.prefix}/clock"

    def control(self, op: str) -> str:
        return f"{self.prefix}/sim/{check_name(op, 'operation')}"

    # liveliness tokens
    def alive(self, service: str) -> str:
        return f"{self.prefix}/alive/{service}"

    @property
    def all_alive(self) -> str:
        return f"{self.prefix}/alive/**"


CONTROL_OPS = ("status", "pause", "resume", "step", "reset", "spawn")
