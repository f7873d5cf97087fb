"""What the viewer draws that does not move: boat hull boxes, actuator mounts, obstacles, paths.

Boat files are read with the boat schema (``wakefield.config.boat``): the hull box, its extra
elements, thruster positions and directions, and which joint is a rudder, sail or fan azimuth.
A file that does not validate is read leniently (a hull's ``length``, ``width``/``beam``,
``height``/``depth`` under ``hull`` or per element under ``hulls``; ``position`` of thrusters);
one that cannot be read at all is drawn as the default 1.06 x 0.48 x 0.15 m box.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.config.loader import load_yaml
from wakefield.errors import WakefieldError

log = logging.getLogger(__name__)

DEFAULT_HULL = (1.06, 0.48, 0.15)  # length, width, height (m): the seed's small differential boat


@dataclass(frozen=True)
class HullBox:
    """One hull element as a box in the body frame (FLU, m)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]  # full extents along body x, y, z


@dataclass(frozen=True)
class BoatShape:
    """What the viewer needs to draw one boat type."""

    name: str
    hulls: list[HullBox]
    mounts: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    thruster_yaw: dict[str, float] = field(default_factory=dict)  # rad, CCW from forward
    joint_kind: dict[str, str] = field(default_factory=dict)  # rudder, sail, azimuth, keel
    # laser scanners: name -> (mount position body FLU m, yaw of the scan's zero angle, rad)
    lasers: dict[str, tuple[tuple[float, float, float], float]] = field(default_factory=dict)
    validated: bool = False  # True if read through the boat schema (sensors are then known)

    @property
    def length(self) -> float:
        return max(h.center[0] + h.size[0] / 2 for h in self.hulls) - min(
            h.center[0] - h.size[0] / 2 for h in self.hulls
        )

    @property
    def width(self) -> float:
        return max(h.center[1] + h.size[1] / 2 for h in self.hulls) - min(
            h.center[1] - h.size[1] / 2 for h in self.hulls
        )

    def mount(self, actuator: str) -> tuple[float, float, float]:
        """Body position of an actuator: from the boat file, else guessed from its name."""
        if actuator in self.mounts:
            return self.mounts[actuator]
        name = actuator.lower()
        x = -self.length / 2  # thrusters, rudders and fans sit at the stern
        y = 0.0
        if any(k in name for k in ("left", "port")):
            y = self.width / 4
        elif any(k in name for k in ("right", "starboard", "stbd")):
            y = -self.width / 4
        if "sail" in name:
            x = 0.0
        return (x, y, 0.0)

    def kind_of(self, actuator: str) -> str | None:
        """``thruster``, a joint kind (``rudder``, ``sail``, ``azimuth``...) or None if unknown."""
        if actuator in self.thruster_yaw:
            return "thruster"
        if actuator in self.joint_kind:
            return self.joint_kind[actuator]
        return None


def default_shape(name: str = "default") -> BoatShape:
    length, width, height = DEFAULT_HULL
    return BoatShape(name, [HullBox((0.0, 0.0, height / 2), (length, width, height))])


def _num(d: Mapping[str, Any], *keys: str) -> float | None:
    for k in keys:
        v = d.get(k)
        if isinstance(v, int | float) and not isinstance(v, bool) and v > 0:
            return float(v)
    return None


def _vec3(v: Any) -> tuple[float, float, float] | None:
    if isinstance(v, Sequence) and not isinstance(v, str) and len(v) in (2, 3):
        try:
            xs = [float(x) for x in v]
        except (TypeError, ValueError):
            return None
        return (xs[0], xs[1], xs[2] if len(xs) == 3 else 0.0)
    return None


def _hull(d: Mapping[str, Any], fallback: tuple[float, float, float]) -> HullBox:
    length = _num(d, "length", "loa", "lpp") or fallback[0]
    width = _num(d, "width", "beam", "breadth") or fallback[1]
    height = _num(d, "height", "depth") or fallback[2]
    c = _vec3(d.get("position") or d.get("center") or d.get("offset")) or (0.0, 0.0, 0.0)
    draft = _num(d, "draft", "draught") or 0.0
    # the box spans from the keel (draft below the waterline) to the top of the hull
    return HullBox((c[0], c[1], c[2] - draft + height / 2), (length, width, height))


def shape_from_dict(name: str, raw: Any) -> BoatShape:
    """Best-effort shape from a boat file's parsed YAML (never raises)."""
    if not isinstance(raw, Mapping):
        return default_shape(name)
    hulls: list[HullBox] = []
    h = raw.get("hull")
    top = _hull(h, DEFAULT_HULL) if isinstance(h, Mapping) else None
    elements = raw.get("hulls")
    if elements is None and isinstance(h, Mapping):
        elements = h.get("elements")
    if isinstance(elements, Sequence) and not isinstance(elements, str):
        base = top.size if top is not None else DEFAULT_HULL
        hulls = [_hull(e, base) for e in elements if isinstance(e, Mapping)]
    if not hulls:
        hulls = [top] if top is not None else default_shape(name).hulls
    mounts: dict[str, tuple[float, float, float]] = {}
    for key in ("actuators", "thrusters", "propulsion"):
        group = raw.get(key)
        items: list[tuple[str, Any]] = []
        if isinstance(group, Mapping):
            items = [(str(k), v) for k, v in group.items()]
        elif isinstance(group, Sequence) and not isinstance(group, str):
            items = [
                (str(g.get("name", i)), g) for i, g in enumerate(group) if isinstance(g, Mapping)
            ]
        for aname, spec in items:
            if isinstance(spec, Mapping):
                pos = _vec3(spec.get("position"))
                if pos is not None:
                    mounts[aname] = pos
    return BoatShape(str(raw.get("name", name)), hulls, mounts)


def shape_from_config(cfg: Any) -> BoatShape:
    """Shape of a validated ``wakefield.config.boat.BoatConfig``."""
    h = cfg.hull
    hulls = [HullBox((h.x_center, 0.0, h.z_bottom + h.height / 2), (h.length, h.beam, h.height))]
    hulls += [HullBox(tuple(e.center), tuple(e.size)) for e in h.extra_elements]
    mounts: dict[str, tuple[float, float, float]] = {}
    yaw: dict[str, float] = {}
    kinds: dict[str, str] = {}
    for t in cfg.thrusters:
        mounts[t.name] = tuple(t.position)
        yaw[t.name] = math.radians(t.yaw_deg)
        if t.azimuth_joint:
            mounts.setdefault(t.azimuth_joint, tuple(t.position))
            kinds[t.azimuth_joint] = "azimuth"
    for f in cfg.foils:
        if f.joint:
            mounts.setdefault(f.joint, tuple(f.position))
            kinds.setdefault(f.joint, f.kind)
    for j in cfg.joints:
        kinds.setdefault(j.name, "joint")
    lasers = {}
    las = getattr(getattr(cfg, "sensors", None), "laser", None)
    if las is not None:
        lasers[las.name] = (tuple(las.position), math.radians(las.yaw_deg))
    return BoatShape(cfg.name, hulls, mounts, yaw, kinds, lasers, validated=True)


def load_boat_shape(path: Path) -> BoatShape:
    """Shape of the boat file at ``path``: validated if possible, else read leniently, else the
    default box (the viewer never refuses a boat the physics accepted)."""
    try:
        from wakefield.config.boat import load_boat

        return shape_from_config(load_boat(path))
    except ImportError:  # pragma: no cover - the boat schema ships with the package
        pass
    except WakefieldError as exc:
        log.debug("boat file did not validate, reading it leniently: %s", exc)
    try:
        raw = load_yaml(path)
    except WakefieldError as exc:
        log.warning("boat file not readable for the viewer, drawing a default box: %s", exc)
        return default_shape(path.stem)
    return shape_from_dict(path.stem, raw)


def hull_half_sizes_centers(shape: BoatShape) -> tuple[np.ndarray, np.ndarray]:
    centers = np.array([h.center for h in shape.hulls], dtype=np.float64)
    half = np.array([h.size for h in shape.hulls], dtype=np.float64) / 2
    return half, centers


def planned_path(
    start: tuple[float, float], waypoints: Sequence[Sequence[float]], loop: bool
) -> np.ndarray:
    """The polyline a waypoint controller is asked to follow, from the start pose."""
    pts = [tuple(start)] + [(float(w[0]), float(w[1])) for w in waypoints]
    if loop and len(waypoints) > 1:
        pts.append((float(waypoints[0][0]), float(waypoints[0][1])))
    return np.asarray(pts, dtype=np.float64).reshape(-1, 2)


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw_rad`` about world z."""
    return (0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2))
