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

from wakefield.fields.base import FIELD_KINDS, CalmField, Field


@dataclass(frozen=True)
class BuildContext:
    """What a field builder may need beyond its own spec."""

    base_dir: Path  # relative file names in a spec resolve against this (the scenario's folder)
    seed: int  # the run's seed; a field derives its own stream from it (and its spec's ``seed``)
    source_file: str = "<scenario>"  # for error messages: the scenario file the spec came from
    key_prefix: str = "fields"  # for error messages: where the specs sit in that file

    def resolve(self, path: str | Path) -> Path:
        p = Path(path).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)


def build_field(kind: str, specs: Sequence[Mapping[str, Any]] | None, ctx: BuildContext) -> Field:
    """Return the field of ``kind`` described by ``specs`` (calm when there are none)."""
    if kind not in FIELD_KINDS:
        raise ValueError(f"unknown field kind {kind!r}; expected one of {FIELD_KINDS}")
    if not specs:
        return CalmField(kind)
    module = importlib.import_module(f"wakefield.fields.{kind}")
    return module.build(list(specs), ctx)
