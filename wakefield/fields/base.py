"""The one contract every environmental field implements.

World frame: x east, y north, z up (metres), origin at the scenario's geodetic origin, z = 0 the
still-water level.  Time ``t`` is simulation time in seconds.  All values are SI.

``sample(points, t)`` takes an ``(N, 3)`` float array and returns a dict of arrays whose first
dimension is N.  The keys per field kind are fixed (``SAMPLE_KEYS``) so that the physics can use
any implementation, local or remote (``wakefield.transport.RemoteField``), without knowing which.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

FIELD_KINDS = ("water", "wind", "waves")

# Keys and trailing shapes of a sample reply, per kind.  A field may add keys of its own; these
# are the ones every implementation of the kind returns.
SAMPLE_KEYS: dict[str, dict[str, tuple[int, ...]]] = {
    # current velocity (m/s), water depth below the still-water level (m, inf where unknown),
    # inside: True where the point is inside the wetted domain of the data.
    "water": {"velocity": (3,), "depth": (), "inside": ()},
    # wind velocity (m/s), inside: True inside the CFD domain (False: far-field fallback).
    "wind": {"velocity": (3,), "inside": ()},
    # surface elevation eta (m), d eta/dt (m/s), slope (d eta/dx, d eta/dy), orbital velocity and
    # acceleration of the water particles at the point (m/s, m/s^2; zero above the surface).
    "waves": {
        "elevation": (),
        "elevation_rate": (),
        "slope": (2,),
        "velocity": (3,),
        "acceleration": (3,),
    },
}

MAX_POINTS = 1_000_000  # a query with more points than this is refused


@dataclass(frozen=True)
class FieldInfo:
    """What a field covers: answered by ``info()`` and by the ``.../info`` queryable."""

    kind: str
    description: str = ""
    # World-frame bounds [[xmin, ymin, zmin], [xmax, ymax, zmax]]; None = unbounded.
    bounds: list[list[float]] | None = None
    # Simulation-time range [t0, t1] covered by data; None = all times.
    time_range: list[float] | None = None
    units: dict[str, str] = field(default_factory=dict)
    source: str | None = None
    source_sha256: str | None = None
    seed: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FieldInfo:
        known = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        return cls(**known)


@runtime_checkable
class Field(Protocol):
    """An environmental field: a pure, deterministic function of (points, t)."""

    kind: str

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        """Values at ``points`` ((N, 3), world frame, m) and time ``t`` (s)."""
        ...

    def info(self) -> FieldInfo:
        """Domain, time range, units, source and seed."""
        ...


def check_points(points: Any, *, max_points: int = MAX_POINTS) -> np.ndarray:
    """Return ``points`` as a C-contiguous float64 (N, 3) array, or raise ``ValueError``.

    NaN or infinite coordinates and more than ``max_points`` points are refused.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {p.shape}")
    if p.shape[0] > max_points:
        raise ValueError(f"too many points: {p.shape[0]} > {max_points}")
    if not np.isfinite(p).all():  # (the array's own method: this runs on every query)
        raise ValueError("points contain NaN or infinite coordinates")
    return p if p.flags.c_contiguous else np.ascontiguousarray(p)


def zero_sample(kind: str, n: int) -> dict[str, np.ndarray]:
    """The sample of a calm, empty field of ``kind`` at ``n`` points."""
    out: dict[str, np.ndarray] = {}
    for key, shape in SAMPLE_KEYS[kind].items():
        if key == "inside":
            out[key] = np.ones(n, dtype=bool)
        elif key == "depth":
            out[key] = np.full(n, np.inf)
        else:
            out[key] = np.zeros((n, *shape))
    return out


class CalmField:
    """No current, no wind, flat water: the field used when a scenario leaves a kind out."""

    def __init__(self, kind: str) -> None:
        if kind not in FIELD_KINDS:
            raise ValueError(f"unknown field kind {kind!r}; expected one of {FIELD_KINDS}")
        self.kind = kind

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        return zero_sample(self.kind, check_points(points).shape[0])

    def info(self) -> FieldInfo:
        return FieldInfo(kind=self.kind, description="calm (no data)")


class SumField:
    """Superposition of fields of one kind.

    Additive keys (velocities, elevation, slopes) are summed; ``inside`` is the logical AND;
    ``depth`` is the minimum (the shallowest source wins).  Keys only some parts return are
    passed through from the first part that has them.
    """

    def __init__(self, kind: str, parts: Sequence[Field], description: str = "") -> None:
        if not parts:
            raise ValueError("SumField needs at least one part")
        for p in parts:
            if p.kind != kind:
                raise ValueError(f"cannot add a {p.kind!r} field into a {kind!r} sum")
        self.kind = kind
        self.parts = list(parts)
        self._description = description

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        out: dict[str, np.ndarray] = {}
        for part in self.parts:
            s = part.sample(pts, t)
            for key, val in s.items():
                if key not in out:
                    out[key] = np.array(val, copy=True)
                elif key == "inside":
                    out[key] = out[key] & val
                elif key == "depth":
                    out[key] = np.minimum(out[key], val)
                elif val.dtype.kind == "f":
                    out[key] = out[key] + val
        return out

    def info(self) -> FieldInfo:
        infos = [p.info() for p in self.parts]
        return FieldInfo(
            kind=self.kind,
            description=self._description or " + ".join(i.description for i in infos),
            bounds=next((i.bounds for i in infos if i.bounds is not None), None),
            time_range=next((i.time_range for i in infos if i.time_range is not None), None),
            units={k: v for i in infos for k, v in i.units.items()},
            source=next((i.source for i in infos if i.source), None),
            source_sha256=next((i.source_sha256 for i in infos if i.source_sha256), None),
            seed=next((i.seed for i in infos if i.seed is not None), None),
            extra={"parts": [i.to_dict() for i in infos]},
        )
