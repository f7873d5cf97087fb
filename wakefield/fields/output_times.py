"""From simulation time to the outputs of a data file (HEC-RAS plans, ocean-model history files).

An offset and a speed-up map simulation time to the file's own time, which is held at the first
and last outputs or, with ``loop``, wraps around; a time between two outputs blends them
linearly.  Shared by the fields that read time series of outputs.
"""

from __future__ import annotations

import numpy as np


class OutputTimes:
    """Mixin for a field with ``times`` (its outputs' times, s, ascending), ``time_offset_s``,
    ``speedup`` and ``loop``."""

    times: np.ndarray
    time_offset_s: float
    speedup: float
    loop: bool

    def plan_time(self, t: float) -> float:
        """File time (s) used at simulation time ``t``."""
        tau = self.time_offset_s + self.speedup * float(t)
        t0, t1 = self.times[0], self.times[-1]
        if self.loop and t1 > t0:
            return float(t0 + np.mod(tau - t0, t1 - t0))
        return float(np.clip(tau, t0, t1))

    def bracket(self, t: float) -> tuple[int, int, float]:
        """The outputs before and after ``plan_time(t)`` and the weight of the later one."""
        tau = self.plan_time(t)
        if self.times.size == 1:
            return 0, 0, 0.0
        k = int(np.clip(np.searchsorted(self.times, tau, side="right") - 1, 0, self.times.size - 2))
        w = (tau - self.times[k]) / (self.times[k + 1] - self.times[k])
        return k, k + 1, float(np.clip(w, 0.0, 1.0))
