"""Keep one boat state per 1/rate_hz slot (no Rerun import: used in Zenoh callbacks)."""

from __future__ import annotations

import math


class Decimator:
    """States on a fixed grid t = 0, 1/rate, 2/rate ... are kept, one per boat and slot.

    The grid makes the kept times line up with ``trajectory.csv`` (written at the output rate)
    whatever the publication jitter; a state is due when ``t`` reaches the boat's next slot.
    """

    def __init__(self, rate_hz: float) -> None:
        if not rate_hz > 0:
            raise ValueError("rate_hz must be positive")
        self.rate_hz = float(rate_hz)
        self._next_t: dict[str, float] = {}

    def due(self, key: str, t: float) -> bool:
        return t >= self._next_t.get(key, -math.inf) - 1e-9

    def advance(self, key: str, t: float) -> None:
        """Mark the slot of ``t`` as taken: the next due time is the following grid point."""
        self._next_t[key] = (math.floor(t * self.rate_hz + 1e-6) + 1) / self.rate_hz
