"""What every service process shares: signals, the liveliness token, a clean exit."""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable
from typing import Any

from wakefield.config.scenario import LoadedScenario
from wakefield.fields.registry import scenario_field
from wakefield.keys import Keys
from wakefield.transport import open_session, serve_field, zenoh_config
from wakefield.transport.fields import limit_heap_growth

log = logging.getLogger("wakefield.service")


class StopFlag:
    """Set by SIGINT or SIGTERM; services poll or wait on it."""

    def __init__(self) -> None:
        self.event = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum: int, frame: Any) -> None:
        log.info("signal %d: stopping", signum)
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self.event.wait(timeout)


def run_field_service(
    kind: str,
    loaded: LoadedScenario,
    *,
    zenoh_args: dict[str, Any] | None = None,
    grid: Callable[[Any], Callable[[dict], dict]] | None = None,
    chunked_grid: bool = False,
    stop: StopFlag | None = None,
) -> int:
    """Build the scenario's ``kind`` field and serve it until SIGINT/SIGTERM.  Returns 0.

    ``grid(field)`` makes the viewers' grid callable; with ``chunked_grid`` it gets the
    server's chunked view of the field (its samples give way to the physics' queries), else the
    field itself (the grid then holds the field for its whole computation)."""
    stop = stop or StopFlag()
    limit_heap_growth()  # large queries give their memory back when done
    field = scenario_field(loaded, kind)
    keys = Keys(loaded.scenario.world)
    with open_session(zenoh_config(**(zenoh_args or {}))) as session:
        if grid is not None and chunked_grid:
            server = serve_field(session, field, keys=keys, grid_factory=grid)
        else:
            server = serve_field(session, field, keys=keys, grid=grid(field) if grid else None)
        token = session.liveliness().declare_token(keys.alive(kind))
        log.info("%s service ready: %s", kind, field.info().description)
        try:
            stop.wait()
        finally:
            token.undeclare()
            server.close()
        log.info("%s service served %d queries (%d refused)", kind, server.queries, server.errors)
    return 0
