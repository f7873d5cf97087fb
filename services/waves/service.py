"""`wakefield serve waves`: the scenario's waves field behind a Zenoh queryable."""

from __future__ import annotations

from typing import Any

from services.common import run_field_service
from wakefield.config.scenario import LoadedScenario


def main(loaded: LoadedScenario, *, zenoh_args: dict[str, Any] | None = None) -> int:
    return run_field_service("waves", loaded, zenoh_args=zenoh_args)
