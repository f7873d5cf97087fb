"""Geometry of the synthetic Riverside site (world ENU metres, z = 0 still water level).

A straight canal (25 m wide, x from -200 to 0) opens into a 200 m x 200 m basin (x 0..200);
a slower river (60 m wide) joins the basin from the north (x 60..120, y 100..200); the basin
drains through its east side.  A road bridge crosses the canal at x = -100 on two round pillars
(1.5 m diameter, at y = -5 and y = +5).  The same numbers are used by the ANUGA case
(``solve.py``), the OpenFOAM case (``../wind``) and the scenarios' ``obstacles``.
"""

from __future__ import annotations

import math

import numpy as np

CANAL_X = (-200.0, 0.0)
CANAL_HALF_WIDTH = 12.5
BASIN_X = (0.0, 200.0)
BASIN_Y = (-100.0, 100.0)
RIVER_X = (60.0, 120.0)
RIVER_Y = (100.0, 200.0)

BRIDGE_X = -100.0
PILLARS = [(-100.0, -5.0), (-100.0, 5.0)]  # centres, m
PILLAR_RADIUS = 0.75  # m

# discharges, m^3/s (canal: fast; river: slow)
Q_CANAL = 70.0
Q_RIVER = 30.0
MANNING_N = 0.035  # s m^-1/3, a natural channel with some stones and weeds (Chow 1959, 5-6)

# bed elevations, m (negative: below still water)
CANAL_BED_AXIS = -3.0
CANAL_BED_BANK = -1.5
RIVER_BED_AXIS = -2.5
RIVER_BED_BANK = -1.5
BASIN_BED = -4.0

# outline, counter-clockwise, with one boundary tag per segment
OUTLINE: list[tuple[float, float]] = [
    (-200.0, -12.5),
    (0.0, -12.5),
    (0.0, -100.0),
    (200.0, -100.0),
    (200.0, 100.0),
    (120.0, 100.0),
    (120.0, 200.0),
    (60.0, 200.0),
    (60.0, 100.0),
    (0.0, 100.0),
    (0.0, 12.5),
    (-200.0, 12.5),
]
SEGMENT_TAGS = ["wall", "wall", "wall", "outflow", "wall", "wall", "river_in"] + ["wall"] * 4
SEGMENT_TAGS.append("canal_in")


def boundary_tags() -> dict[str, list[int]]:
    """ANUGA ``boundary_tags``: tag -> segment indices of :data:`OUTLINE`."""
    out: dict[str, list[int]] = {}
    for i, tag in enumerate(SEGMENT_TAGS):
        out.setdefault(tag, []).append(i)
    return out


def circle(cx: float, cy: float, r: float, n: int = 16) -> list[tuple[float, float]]:
    """A regular n-gon (counter-clockwise) inscribed in the circle."""
    return [
        (cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n))
        for k in range(n)
    ]


def rect(x0: float, x1: float, y0: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def bed(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bed elevation (m): parabolic cross-sections in the canal and the river, flat basin."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    z = np.full(np.broadcast(x, y).shape, BASIN_BED)
    canal = x < 0.0
    s = np.clip(np.abs(y) / CANAL_HALF_WIDTH, 0.0, 1.0)
    zc = CANAL_BED_AXIS + (CANAL_BED_BANK - CANAL_BED_AXIS) * s**2
    z = np.where(canal, zc, z)
    river = y > BASIN_Y[1]
    half = 0.5 * (RIVER_X[1] - RIVER_X[0])
    s = np.clip(np.abs(x - 0.5 * (RIVER_X[0] + RIVER_X[1])) / half, 0.0, 1.0)
    zr = RIVER_BED_AXIS + (RIVER_BED_BANK - RIVER_BED_AXIS) * s**2
    return np.where(river, zr, z)
