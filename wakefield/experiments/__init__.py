"""The seed paper's experiments, each as ``wakefield experiment <name> --out DIR``.

One module per experiment, each with ``run(out, *, boats=None, ...) -> dict`` writing a PNG and
``results.json`` (seed, config hash, numbers) into ``out``:

- ``field-trial`` (``field_trial``): seed Sec. 4.3, Fig. 7;
- ``river-crossing`` (``river_crossing``): Sec. 5.1, Fig. 8;
- ``upstream`` (``upstream``): Sec. 5.2, Fig. 9;
- ``sail-polar`` (``sail_polar``, runs on ``polar``): Sec. 5.3, Fig. 10;
- ``disturbances`` (``disturbances``): Sec. 5.4, Fig. 11;
- ``bridge-inspection`` (``bridge_inspection``): Sec. 5.5, Fig. 12.

See ``docs/experiments.md``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

EXPERIMENTS: dict[str, str] = {
    "field-trial": "field_trial",
    "river-crossing": "river_crossing",
    "upstream": "upstream",
    "sail-polar": "sail_polar",
    "disturbances": "disturbances",
    "bridge-inspection": "bridge_inspection",
}


def get(name: str) -> ModuleType:
    """The module of experiment ``name`` (``ValueError`` naming the known ones otherwise)."""
    mod = EXPERIMENTS.get(name)
    if mod is None:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    return importlib.import_module(f"wakefield.experiments.{mod}")
