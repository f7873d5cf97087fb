"""`wakefield serve wind`: the scenario's wind field behind a Zenoh queryable.

Besides ``sample`` and ``info`` it answers ``grid`` (a horizontal snapshot for viewers, see
``wakefield.fields.wind.grid_snapshot``: JSON request ``{"t", "z", "nx", "ny", "bounds"}``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from services.common import run_field_service
from wakefield.config.scenario import LoadedScenario
from wakefield.fields.base import Field
from wakefield.fields.wind import grid_snapshot


def make_grid(field: Field) -> Callable[[dict], dict]:
    """The grid-snapshot callable served on ``.../fields/wind/grid``."""

    def grid(meta: dict) -> dict:
        return grid_snapshot(field, meta)

    return grid


def main(loaded: LoadedScenario, *, zenoh_args: dict[str, Any] | None = None) -> int:
    return run_field_service(
        "wind", loaded, zenoh_args=zenoh_args, chunked_grid=True, grid=make_grid
    )
