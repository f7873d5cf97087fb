"""The gateway: every boat's MAVLink vehicle, one I/O thread, no Zenoh (``service.py`` wires it).

``Gateway.on_state`` is fed boat states (from any thread); commands for the physics come out
through the ``publish(boat_id, cmd_dict)`` callback.
"""

from __future__ import annotations

import logging
import selectors
import threading
import time
from collections.abc import Callable

from gateways.mavlink.vehicle import MavVehicle, VehicleConfig
from wakefield.state import BoatState

log = logging.getLogger("wakefield.mavlink")


class Gateway:
    """MAVLink vehicles of several boats served from one thread."""

    def __init__(
        self,
        configs: list[VehicleConfig],
        publish: Callable[[str, dict], None],
    ) -> None:
        sysids = [c.sysid for c in configs]
        if len(set(sysids)) != len(sysids):
            raise ValueError(f"MAVLink system ids must be unique, got {sysids}")
        self.publish = publish
        self.vehicles: dict[str, MavVehicle] = {}
        try:
            for c in configs:
                self.vehicles[c.boat_id] = MavVehicle(c)
        except Exception:
            self.close()
            raise
        self._sel = selectors.DefaultSelector()
        for v in self.vehicles.values():
            self._sel.register(v.sock, selectors.EVENT_READ, v)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.extra_tick: list[Callable[[float], None]] = []

    def on_state(self, state: BoatState) -> None:
        v = self.vehicles.get(state.boat)
        if v is None:
            return
        cmd = v.on_state(state)
        if cmd is not None:
            try:
                self.publish(state.boat, cmd)
            except Exception as exc:
                log.warning("cannot publish command for %s: %s", state.boat, exc)

    def on_sensor(self, boat: str, name: str, reading: dict) -> None:
        v = self.vehicles.get(boat)
        if v is not None:
            v.on_sensor(name, reading)

    def on_event(self, boat: str, ev: dict) -> None:
        v = self.vehicles.get(boat)
        if v is not None:
            v.on_event(ev)

    def step(self, timeout: float = 0.01) -> None:
        """One turn of the loop: read datagrams, then periodic telemetry and checks."""
        try:
            ready = self._sel.select(timeout)
        except (OSError, ValueError):
            ready = []
        now = time.monotonic()
        for key, _ in ready:
            key.data.poll(now)
        for v in self.vehicles.values():
            try:
                v.tick(now)
            except Exception as exc:  # keep serving the other boats
                log.warning("%s: tick failed: %s", v.cfg.boat_id, exc)
        for f in self.extra_tick:
            f(now)

    def run(self) -> None:
        while not self._stop.is_set():
            self.step()

    def start(self) -> Gateway:
        self._thread = threading.Thread(target=self.run, name="mavlink-gateway", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.close()

    def close(self) -> None:
        for v in self.vehicles.values():
            v.close()
        sel = getattr(self, "_sel", None)
        if sel is not None:
            sel.close()

    def __enter__(self) -> Gateway:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
