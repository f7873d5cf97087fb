"""`wakefield serve waves`: the scenario's waves field behind a Zenoh queryable.

Besides ``sample`` and ``info`` it answers ``grid`` (JSON request ``{t, x0, y0, size, n}``, reply
arrays ``x, y, elevation``) for viewers; see ``docs/waves.md``.
"""

from __future__ import annotations

from typing import Any

from services.common import run_field_service
from wakefield.config.scenario import LoadedScenario
from wakefield.fields.waves import make_grid


def main(
    loaded: LoadedScenario,
    *,
    zenoh_args: dict[str, Any] | None = None,
    seed: int | None = None,
) -> int:
    """Serve until SIGINT/SIGTERM.  ``seed`` is accepted because ``wakefield serve --seed``
    passes it on; it is already applied to ``loaded`` by the command line."""
    if seed is not None and seed != loaded.scenario.seed:
        loaded = loaded.with_overrides(seed=seed)
    return run_field_service("waves", loaded, zenoh_args=zenoh_args, grid=make_grid)
