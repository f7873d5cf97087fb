"""Guidance and control laws for the on-board autopilot (pure numpy; no transport)."""

from wakefield.control.guidance import (
    DEFAULT_GAINS,
    WaypointGuidance,
    make_controller,
    wrap_pi,
)

__all__ = ["DEFAULT_GAINS", "WaypointGuidance", "make_controller", "wrap_pi"]
