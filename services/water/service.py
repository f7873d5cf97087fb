"""`wakefield serve water`: the scenario's water field behind a Zenoh queryable.

Queryables: ``.../fields/water/sample`` (batched points), ``.../info`` (areas, world bounds, time
range, units, source file and hash) and ``.../grid`` (a gridded snapshot for viewers, request
JSON ``{"t", "nx", "ny", "bounds"}``; see ``wakefield.fields.water.grid_snapshot``).
"""

from __future__ import annotations

from typing import Any

from services.common import run_field_service
from wakefield.config.scenario import LoadedScenario
from wakefield.fields.water import grid_snapshot


def grid(field: Any):
    """The grid callable ``run_field_service`` serves: ``meta -> dict of arrays``."""
    return lambda meta: grid_snapshot(field, meta)


def main(
    loaded: LoadedScenario, *, zenoh_args: dict[str, Any] | None = None, seed: int | None = None
) -> int:
    """Serve until SIGINT/SIGTERM (``seed`` is already applied to ``loaded`` by the CLI)."""
    return run_field_service("water", loaded, zenoh_args=zenoh_args, chunked_grid=True, grid=grid)
