"""Build a field of one kind from the scenario's list of field specs.

Each kind lives in its own package, ``wakefield.fields.<kind>`` (``water``, ``wind``, ``waves``),
which exposes ``build(specs, ctx) -> Field``.  A spec is a mapping with a ``type`` key
(``uniform``, ``hecras``, ``jonswap`` ...); the package validates the rest.  Several specs of one
kind are superposed (``SumField``).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wakefield.config.loader import validate
from wakefield.errors import ConfigError
from wakefield.fields.base import FIELD_KINDS, CalmField, Field


@dataclass(frozen=True)
class BuildContext:
    """What a field builder may need beyond its own spec."""

    base_dir: Path  # relative file names in a spec resolve against this (the scenario's folder)
    seed: int  # the run's seed; a field derives its own stream from it (and its spec's ``seed``)
    source_file: str = "<scenario>"  # for error messages: the scenario file the spec came from
    key_prefix: str = "fields"  # for error messages: where the specs sit in that file
    # the scenario's geodetic origin (wakefield.config.scenario.GeoOrigin): latitude/longitude
    # data go to world metres around it (wakefield.geo); None = the scenario default (0, 0)
    origin: Any = None

    def resolve(self, path: str | Path) -> Path:
        p = Path(path).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)


def scenario_context(scenario: Any, kind: str, base_dir: Path, source_file: str) -> BuildContext:
    """What the ``kind`` field of a scenario (``wakefield.config.scenario.Scenario``) is built
    with: ``base_dir`` for relative paths, its seed and geodetic origin, and ``source_file``
    for error messages."""
    return BuildContext(
        base_dir=base_dir,
        seed=scenario.seed,
        source_file=source_file,
        key_prefix=f"fields.{kind}",
        origin=scenario.origin,
    )


def scenario_field(loaded: Any, kind: str) -> Field:
    """The ``kind`` field of a loaded scenario (``wakefield.config.scenario.LoadedScenario``):
    its specs, its folder for relative paths, its seed, and its file for error messages."""
    ctx = scenario_context(loaded.scenario, kind, loaded.base_dir, str(loaded.path))
    return build_field(kind, loaded.scenario.fields.get(kind), ctx)


def validate_spec(
    raw: Any, types: Mapping[str, type], ctx: BuildContext, index: int
) -> tuple[str, Any, str]:
    """Validate the ``index``-th spec of a kind against the model its ``type`` names.

    Returns ``(type, spec, key)`` with ``key`` the spec's place in the scenario file, for
    later error messages.
    """
    key = f"{ctx.key_prefix}[{index}]"
    if not isinstance(raw, Mapping):
        raise ConfigError(ctx.source_file, key, "a mapping with a 'type' key")
    typ = raw.get("type")
    if typ not in types:
        raise ConfigError(ctx.source_file, f"{key}.type", f"one of {sorted(types)} (got {typ!r})")
    return typ, validate(types[typ], dict(raw), file=ctx.source_file, key=key), key


def build_field(kind: str, specs: Sequence[Mapping[str, Any]] | None, ctx: BuildContext) -> Field:
    """Return the field of ``kind`` described by ``specs`` (calm when there are none)."""
    if kind not in FIELD_KINDS:
        raise ValueError(f"unknown field kind {kind!r}; expected one of {FIELD_KINDS}")
    if not specs:
        return CalmField(kind)
    module = importlib.import_module(f"wakefield.fields.{kind}")
    return module.build(list(specs), ctx)
