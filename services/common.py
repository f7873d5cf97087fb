"""What every service process shares: signals, the liveliness token, a clean exit."""

from __future__ import annotations

import faulthandler
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from wakefield.config.scenario import LoadedScenario
from wakefield.fields.registry import scenario_field
from wakefield.keys import Keys
from wakefield.transport import open_session, serve_field, zenoh_config
from wakefield.transport.fields import limit_heap_growth

log = logging.getLogger("wakefield.service")


STOP_GRACE_S = 20.0  # a clean stop that takes longer than this is cut short


class StopFlag:
    """Set by SIGINT, SIGTERM or SIGHUP; services poll or wait on it.

    A stop never hangs the process: ``grace`` seconds after the first signal it exits
    whatever its threads are doing (a Zenoh client whose router has gone can block in its
    undeclarations; its outputs are written before that point)."""

    def __init__(self, grace: float = STOP_GRACE_S) -> None:
        self.event = threading.Event()
        self.grace = grace
        self.signum: int | None = None  # the first signal; SIGHUP: the parent died
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, self._handler)

    @property
    def parent_died(self) -> bool:
        """Stopped by the parent-death signal ``wakefield run`` gives its children."""
        return self.signum == signal.SIGHUP

    def _handler(self, signum: int, frame: Any) -> None:
        log.info("signal %d: stopping", signum)
        if not self.event.is_set():
            self.signum = signum
            if self.grace > 0:
                threading.Thread(target=self._cut_short, args=(signum,), daemon=True).start()
        self.event.set()

    def _cut_short(self, signum: int) -> None:
        time.sleep(self.grace)
        log.warning(
            "not stopped %.0f s after signal %d: exiting now; where each thread was:",
            self.grace,
            signum,
        )
        logging.shutdown()
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)  # what held it up
        os._exit(128 + signum)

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
    stop = stop or StopFlag(grace=5.0)  # nothing to write: a field holds no state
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
