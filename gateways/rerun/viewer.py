"""Log a Wakefield world to a Rerun recording: boats, tracks, fields, obstacles, plots, events.

This module knows nothing of Zenoh: it turns already-decoded messages (``BoatState.to_dict()``,
events, laser scans, field samples) into Rerun archetypes on an explicit ``rr.RecordingStream``.
All of it is logged from one thread (the timeline cursor ``sim_time`` is per thread).

Entity paths::

    world/boats/<id>             Transform3D (pose), children hull (static), actuators, forces,
                                 laser/<sensor>
    world/tracks/<id>/<k>        LineStrips3D segments coloured by speed, in pieces
    world/obstacles/<name>       Cylinders3D / Boxes3D (static)
    world/waypoints/<id>         Points3D + planned path LineStrips3D (static)
    world/fields/water|wind      Arrows3D on a grid around the boats
    world/fields/waves           Mesh3D height field around the boats
    world/events/<id>            Points3D where collisions happened
    plots/<id>/...               speed, heading, roll, pitch, actuators, forces by source
    events/<id>                  TextLog of collisions, mode changes, waypoints
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun as rr

from gateways.rerun.decimate import Decimator
from gateways.rerun.shapes import BoatShape, default_shape, hull_half_sizes_centers, planned_path
from wakefield.config.scenario import LoadedScenario

log = logging.getLogger(__name__)

TIMELINE = "sim_time"
SPEED_RANGE = (0.0, 3.0)  # m/s: colour scale of tracks (the seed's Fig. 8 peaks at ~3 m/s)
FORCE_SOURCES_COLORS = {
    "hydrodynamic": (31, 119, 180),
    "hydro": (31, 119, 180),
    "buoyancy": (44, 160, 44),
    "wind": (148, 103, 189),
    "waves": (23, 190, 207),
    "propulsion": (214, 39, 40),
}
TRACK_PIECE = 50  # segments per track entity (5 s at 10 Hz)
ANGLE_HINTS = ("rudder", "fan", "sail", "azimuth", "angle", "servo")
WATER_COLOR = (40, 110, 200, 160)
HULL_COLOR = (230, 120, 30)
ACTUATOR_COLOR = (220, 40, 40)
OBSTACLE_COLOR = (120, 120, 120)
WAYPOINT_COLOR = (250, 200, 0)


# viridis at 0, 1/8, ..., 1 (matplotlib's colour map, sampled); interpolated to 256 entries here
# so that the gateway does not import matplotlib (0.3 s of start-up)
_VIRIDIS_ANCHORS = np.array(
    [[68, 1, 84], [71, 44, 122], [59, 82, 139], [44, 113, 142], [33, 145, 140],
     [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], dtype=np.float64,
)  # fmt: skip


def _viridis_lut() -> np.ndarray:
    x = np.linspace(0.0, 1.0, len(_VIRIDIS_ANCHORS))
    u = np.linspace(0.0, 1.0, 256)
    lut = np.column_stack([np.interp(u, x, _VIRIDIS_ANCHORS[:, c]) for c in range(3)])
    return lut.round().astype(np.uint8)


_LUT = _viridis_lut()


def speed_colors(values: Any, vmin: float, vmax: float) -> np.ndarray:
    """RGB (N, 3) uint8 of ``values`` on the viridis scale between vmin and vmax."""
    v = np.atleast_1d(np.asarray(values, dtype=np.float64))
    span = max(vmax - vmin, 1e-9)
    idx = np.clip(((v - vmin) / span * 255).round(), 0, 255).astype(np.int64)
    return _LUT[idx]


def grid_mesh_triangles(nx: int, ny: int) -> np.ndarray:
    """Triangle indices (2 (nx-1)(ny-1), 3) of a regular nx x ny vertex grid (row-major in y)."""
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="xy")
    a = (j * nx + i).ravel()
    b, c, d = a + 1, a + nx, a + nx + 1
    return np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.uint32)


class WorldLogger:
    """Logs one scenario's world into ``rec``; states are decimated to ``rate_hz`` per boat.

    Boat states are buffered and sent every ``batch_rows`` states (and on ``flush()``).
    """

    def __init__(
        self,
        rec: rr.RecordingStream,
        loaded: LoadedScenario,
        *,
        rate_hz: float = 10.0,
        shapes: Mapping[str, BoatShape] | None = None,
        speed_range: tuple[float, float] = SPEED_RANGE,
        batch_rows: int = 200,
        decimator: Decimator | None = None,
    ) -> None:
        # raises on a rate that is not positive; shared with the gateway's callbacks if given
        self.decimator = decimator if decimator is not None else Decimator(rate_hz)
        self.rec = rec
        self.loaded = loaded
        self.rate_hz = float(rate_hz)
        self.shapes = dict(shapes or {})
        self.speed_range = speed_range
        self._last_pos: dict[str, np.ndarray] = {}
        self._force_names: set[tuple[str, str]] = set()
        self._tracks: dict[str, tuple[list, list, int]] = {}
        self._rows: dict[tuple[str, str], list[tuple[float, Any]]] = {}
        self._pending = 0
        self.batch_rows = batch_rows
        self._wave_grid: tuple[int, int] | None = None
        self._laser_styled: set[str] = set()
        self.logged_states = 0
        self.dropped_states = 0
        self.last_t = 0.0

    # ---- static scene -------------------------------------------------------------------------
    def shape(self, boat: str) -> BoatShape:
        if boat not in self.shapes:
            self.shapes[boat] = default_shape(boat)
        return self.shapes[boat]

    def log_static(self) -> None:
        """Obstacles, hull shapes, waypoints, planned paths and plot styles (static)."""
        rec, sc = self.rec, self.loaded.scenario
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)  # x east, y north, z up
        for ob in sc.obstacles:
            x, y, z = ob.position
            yaw = math.radians(ob.yaw_deg)
            rot = rr.RotationAxisAngle(axis=[0, 0, 1], radians=yaw)
            if ob.type == "cylinder":
                r = float(ob.radius or 0.0)
                rec.log(
                    f"world/obstacles/{ob.name}",
                    rr.Cylinders3D(
                        lengths=[ob.height],
                        radii=[r],
                        centers=[[x, y, z]],
                        colors=[OBSTACLE_COLOR],
                        labels=[ob.name],
                    ),
                    static=True,
                )
            else:
                sx, sy, sz = ob.size or (1.0, 1.0, 1.0)
                rec.log(
                    f"world/obstacles/{ob.name}",
                    rr.Boxes3D(
                        half_sizes=[[sx / 2, sy / 2, sz / 2]],
                        centers=[[x, y, z]],
                        rotation_axis_angles=[rot],
                        colors=[OBSTACLE_COLOR],
                        labels=[ob.name],
                        fill_mode="solid",
                    ),
                    static=True,
                )
        for b in sc.boats:
            shape = self.shape(b.id)
            half, centers = hull_half_sizes_centers(shape)
            rec.log(
                f"world/boats/{b.id}/hull",
                rr.Boxes3D(
                    half_sizes=half,
                    centers=centers,
                    colors=[HULL_COLOR],
                    fill_mode="solid",
                ),
                static=True,
            )
            ctl = b.controller
            if ctl.waypoints:
                wp = np.asarray(ctl.waypoints, dtype=np.float64)
                path = planned_path((b.start.x, b.start.y), ctl.waypoints, ctl.loop)
                rec.log(
                    f"world/waypoints/{b.id}/points",
                    rr.Points3D(
                        np.column_stack([wp, np.zeros(len(wp))]),
                        radii=[0.3],
                        colors=[WAYPOINT_COLOR],
                        labels=[f"{b.id} wp{i}" for i in range(len(wp))],
                    ),
                    static=True,
                )
                rec.log(
                    f"world/waypoints/{b.id}/path",
                    rr.LineStrips3D(
                        [np.column_stack([path, np.zeros(len(path))])], colors=[WAYPOINT_COLOR]
                    ),
                    static=True,
                )
            for name, unit in (
                ("speed", "sog (m/s)"),
                ("heading", "heading (deg, CCW from east)"),
                ("roll", "roll (deg)"),
                ("pitch", "pitch (deg)"),
            ):
                rec.log(f"plots/{b.id}/{name}", rr.SeriesLines(names=[f"{b.id} {unit}"]),
                        static=True)  # fmt: skip

    # ---- dynamic data -------------------------------------------------------------------------
    def _set_time(self, t: float) -> None:
        self.rec.set_time(TIMELINE, duration=float(t))
        self.last_t = max(self.last_t, float(t))

    def wants(self, boat: str, t: float) -> bool:
        """True if a state of ``boat`` at ``t`` is due (states on a 1/rate_hz grid are kept)."""
        return self.decimator.due(boat, t)

    def on_state(self, d: Mapping[str, Any]) -> bool:
        """Log one ``BoatState.to_dict()`` message if it is due; return whether it was logged.

        Rows are buffered and sent in columns (``flush``): one ``rec.log`` costs 40-300 us,
        a row of a column batch a few us.
        """
        boat = str(d["boat"])
        t = float(d["t"])
        if not self.wants(boat, t):
            self.dropped_states += 1
            return False
        self._buffer_state(boat, t, d)  # raises (and buffers nothing) on a malformed state
        self.decimator.advance(boat, t)
        self.logged_states += 1
        self._pending += 1
        if self._pending >= self.batch_rows:
            self.flush()
        return True

    def _row(self, kind: str, entity: str, t: float, payload: Any) -> None:
        self._rows.setdefault((kind, entity), []).append((t, payload))

    def _buffer_state(self, boat: str, t: float, d: Mapping[str, Any]) -> None:
        pos = np.asarray(d["position"], dtype=np.float64)
        quat = np.asarray(d.get("quaternion", (0.0, 0.0, 0.0, 1.0)), dtype=np.float64)
        rpy = np.asarray(d.get("rpy", (0.0, 0.0, 0.0)), dtype=np.float64)
        vw = np.asarray(d.get("velocity_world", (0.0, 0.0, 0.0)), dtype=np.float64)
        sog = float(d.get("sog", math.hypot(vw[0], vw[1])))
        if pos.shape != (3,) or quat.shape != (4,) or rpy.shape != (3,):
            raise ValueError("state needs position[3], quaternion[4] and rpy[3]")
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)) and math.isfinite(sog)):
            raise ValueError("state has non-finite position, quaternion or sog")
        if not math.isfinite(t):
            raise ValueError("state time is not finite")
        self.last_t = max(self.last_t, t)
        self._row("transform", f"world/boats/{boat}", t, (pos, quat))
        color = speed_colors(sog, *self.speed_range)[0]
        prev = self._last_pos.get(boat)
        if prev is not None:
            self._buffer_track(boat, t, prev, pos, color)
        self._last_pos[boat] = pos
        self._row("scalars", f"plots/{boat}/speed", t, (sog,))
        self._row("scalars", f"plots/{boat}/heading", t, (math.degrees(float(rpy[2])),))
        self._row("scalars", f"plots/{boat}/roll", t, (math.degrees(float(rpy[0])),))
        self._row("scalars", f"plots/{boat}/pitch", t, (math.degrees(float(rpy[1])),))
        actuators = d.get("actuators") or {}
        if actuators:
            self._buffer_actuators(boat, t, actuators)
        forces = d.get("forces") or {}
        if forces:
            self._buffer_forces(boat, t, forces)

    def _buffer_track(
        self, boat: str, t: float, prev: np.ndarray, pos: np.ndarray, color: np.ndarray
    ) -> None:
        """Append one speed-coloured segment to the boat's track.

        The track is cut into pieces of ``TRACK_PIECE`` segments, each its own entity
        (``world/tracks/<id>/<k>``) whose rows hold the piece so far: a piece appears once the
        time cursor passes its first segment, so scrubbing back shows the track as it was.
        """
        segs, cols, k = self._tracks.get(boat, ([], [], 0))
        if len(segs) >= TRACK_PIECE:
            segs, cols, k = [], [], k + 1  # the next piece starts where this one ended
        segs.append(np.stack([prev, pos]))
        cols.append(color)
        self._tracks[boat] = (segs, cols, k)
        self._row("track", f"world/tracks/{boat}/{k:05d}", t, (np.array(segs), np.array(cols)))

    def _buffer_actuators(self, boat: str, t: float, actuators: Mapping[str, float]) -> None:
        shape = self.shape(boat)
        scale = 0.5 * shape.length
        origins, vectors, labels = [], [], []
        for name, value in actuators.items():
            try:
                v = float(value)
            except (TypeError, ValueError):
                continue  # a malformed command value is not drawn
            self._row("scalars", f"plots/{boat}/actuators/{name}", t, (v,))
            mount = shape.mount(name)
            kind = shape.kind_of(name)
            if kind is None:  # not in the boat file: guess from the name and the value
                if any(h in name.lower() for h in ANGLE_HINTS) and abs(v) <= 2 * math.pi:
                    kind = "rudder" if "rudder" in name.lower() else "azimuth"
                elif 500.0 <= v <= 2500.0:
                    kind = "thruster"
                else:
                    continue
            if kind == "thruster":
                # PWM: 1500 us neutral, +-400 us full ahead/astern (ArduPilot/T200 convention)
                a = shape.thruster_yaw.get(name, 0.0) + self._azimuth(boat, name, actuators)
                k = scale * (v - 1500.0) / 400.0
                vec = (k * math.cos(a), k * math.sin(a), 0.0)
            elif kind in ("rudder", "sail", "keel"):
                # a foil angle about body z; the blade (or boom) trails aft of its post
                vec = (-scale * math.cos(v), -scale * math.sin(v), 0.0)
            else:  # a fan azimuth or other joint: points along the angle
                vec = (scale * math.cos(v), scale * math.sin(v), 0.0)
            origins.append(mount)
            vectors.append(vec)
            labels.append(name)
        if origins:
            colors = [ACTUATOR_COLOR] * len(origins)
            self._row("arrows", f"world/boats/{boat}/actuators", t,
                      (origins, vectors, colors, labels))  # fmt: skip

    def _azimuth(self, boat: str, thruster: str, actuators: Mapping[str, float]) -> float:
        """Angle of the joint that turns ``thruster`` (0 if it has none)."""
        shape = self.shape(boat)
        pos = shape.mounts.get(thruster)
        for j, kind in shape.joint_kind.items():
            if kind == "azimuth" and shape.mounts.get(j) == pos and j in actuators:
                return float(actuators[j])
        return 0.0

    def _buffer_forces(self, boat: str, t: float, forces: Mapping[str, Sequence[float]]) -> None:
        shape = self.shape(boat)
        per_newton = shape.length / 50.0  # 50 N drawn as one boat length
        origins, vectors, colors, labels = [], [], [], []
        for source, wrench in forces.items():
            try:
                w = [float(x) for x in wrench]
            except (TypeError, ValueError):
                continue
            if len(w) < 6:
                continue
            key = (boat, source)
            if key not in self._force_names:
                self._force_names.add(key)
                self.rec.log(
                    f"plots/{boat}/forces/{source}",
                    rr.SeriesLines(
                        names=[f"{boat} {source} {c}" for c in ("Fx (N)", "Fy (N)", "Mz (N m)")]
                    ),
                    static=True,
                )
            self._row("scalars", f"plots/{boat}/forces/{source}", t, (w[0], w[1], w[5]))
            # horizontal part only: buoyancy's hundreds of newtons up would hide the rest
            origins.append((0.0, 0.0, 0.0))
            vectors.append((w[0] * per_newton, w[1] * per_newton, 0.0))
            colors.append(FORCE_SOURCES_COLORS.get(source, (128, 128, 128)))
            labels.append(source)
        if vectors:
            self._row("arrows", f"world/boats/{boat}/forces", t,
                      (origins, vectors, colors, labels))  # fmt: skip

    def _send(self, key: tuple[str, str], items: list[tuple[float, Any]]) -> int:
        """Send the rows of one entity as one column batch."""
        kind, entity = key
        ts = np.array([it[0] for it in items], dtype=np.float64)
        index = [rr.TimeColumn(TIMELINE, duration=ts)]
        payloads = [it[1] for it in items]
        if kind == "transform":
            cols = rr.Transform3D.columns(
                translation=np.array([p[0] for p in payloads]),
                quaternion=np.array([p[1] for p in payloads]),
            )
        elif kind == "scalars":
            k = len(payloads[0])
            flat = np.array([v for p in payloads for v in p], dtype=np.float64)
            cols = rr.Scalars.columns(scalars=flat).partition([k] * len(payloads))
        elif kind == "track":
            lengths = [len(p[0]) for p in payloads]
            cols = rr.LineStrips3D.columns(
                strips=np.concatenate([p[0] for p in payloads]),
                colors=np.concatenate([p[1] for p in payloads]),
                radii=np.full(sum(lengths), 0.06),
            ).partition(lengths)
        elif kind == "points":
            lengths = [len(p) for p in payloads]
            cols = rr.Points3D.columns(
                positions=np.concatenate(payloads) if payloads else np.zeros((0, 3))
            ).partition(lengths)
        else:  # arrows
            lengths = [len(p[0]) for p in payloads]
            cols = rr.Arrows3D.columns(
                origins=np.array([o for p in payloads for o in p[0]], dtype=np.float64),
                vectors=np.array([v for p in payloads for v in p[1]], dtype=np.float64),
                colors=np.array([c for p in payloads for c in p[2]], dtype=np.uint8),
                labels=[lb for p in payloads for lb in p[3]],
            ).partition(lengths)
        self.rec.send_columns(entity, indexes=index, columns=cols)
        return len(items)

    def flush(self) -> int:
        """Send the buffered rows as columns; returns the number of rows sent.

        An entity whose rows cannot be sent (a shape changed mid-batch) is dropped with a
        warning; the others still go out.
        """
        rows, self._rows, self._pending = self._rows, {}, 0
        sent = 0
        for key, items in rows.items():
            try:
                sent += self._send(key, items)
            except (ValueError, TypeError) as exc:
                log.warning("rerun: %d rows of %s not logged: %s", len(items), key[1], exc)
        return sent

    def on_event(self, boat: str, d: Mapping[str, Any]) -> None:
        """A collision, mode change or waypoint event (``{t, type, ...}``)."""
        t = float(d.get("t", self.last_t))
        self._set_time(t)
        kind = str(d.get("type", "event"))
        extra = ", ".join(f"{k}={v}" for k, v in d.items() if k not in ("t", "type", "v"))
        level = rr.TextLogLevel.WARN if kind == "collision" else rr.TextLogLevel.INFO
        self.rec.log(f"events/{boat}", rr.TextLog(f"{boat} {kind}: {extra}", level=level))
        if kind == "collision" and boat in self._last_pos:
            self.rec.log(
                f"world/events/{boat}",
                rr.Points3D([self._last_pos[boat]], radii=[0.4], colors=[(255, 0, 0)]),
            )

    def on_laser(self, boat: str, sensor: str, d: Mapping[str, Any]) -> int:
        """A laser scan ``{t, angle_min, angle_increment, ranges[]}`` as body-frame points
        (``None``, zero or non-finite ranges are no return and are left out)."""
        raw = d.get("ranges") or []
        ranges = np.asarray([math.nan if r is None else r for r in raw], dtype=np.float64)
        ang = float(d.get("angle_min", 0.0)) + float(d.get("angle_increment", 0.0)) * np.arange(
            ranges.size
        )
        ok = np.isfinite(ranges) & (ranges > 0)
        # scan angles are in the sensor frame: turned by its mount yaw, offset by its position
        (mx, my, mz), myaw = self.shape(boat).lasers.get(sensor, ((0.0, 0.0, 0.0), 0.0))
        a = ang[ok] + myaw
        pts = np.column_stack(
            [mx + ranges[ok] * np.cos(a), my + ranges[ok] * np.sin(a), np.full(ok.sum(), mz)]
        )
        t = float(d.get("t", self.last_t))
        if not math.isfinite(t):
            raise ValueError("scan time is not finite")
        entity = f"world/boats/{boat}/laser/{sensor}"
        if entity not in self._laser_styled:
            # colour and size never change: static, once (the points are a partial update)
            self._laser_styled.add(entity)
            self.rec.log(
                entity, rr.Points3D.from_fields(radii=[0.05], colors=[(255, 60, 60)]), static=True
            )
        self.last_t = max(self.last_t, t)
        self._row("points", entity, t, pts)
        return int(pts.shape[0])

    def log_vector_field(
        self, kind: str, t: float, points: np.ndarray, velocity: np.ndarray, *, scale: float = 1.0
    ) -> None:
        """Water current or wind as arrows (``scale`` metres drawn per m/s)."""
        p = np.asarray(points, dtype=np.float64)
        v = np.asarray(velocity, dtype=np.float64)
        speed = np.linalg.norm(v[:, :2], axis=1)
        vmax = max(float(speed.max(initial=0.0)), 1e-6)
        colors = speed_colors(speed, 0.0, vmax)
        self._set_time(t)
        self.rec.log(
            f"world/fields/{kind}",
            rr.Arrows3D(origins=p, vectors=v * scale, colors=colors, radii=[0.03]),
        )

    def log_wave_surface(
        self, t: float, xs: np.ndarray, ys: np.ndarray, elevation: np.ndarray
    ) -> None:
        """Wave surface eta(x, y) on the grid ``xs`` x ``ys`` as a coloured mesh."""
        nx, ny = len(xs), len(ys)
        X, Y = np.meshgrid(xs, ys, indexing="xy")
        Z = np.asarray(elevation, dtype=np.float64).reshape(ny, nx)
        amp = max(float(np.abs(Z).max(initial=0.0)), 1e-3)
        colors = np.empty((nx * ny, 4), dtype=np.uint8)
        shade = np.clip(0.5 + 0.5 * Z.ravel() / amp, 0, 1)
        colors[:, 0] = (30 + 120 * shade).astype(np.uint8)
        colors[:, 1] = (90 + 120 * shade).astype(np.uint8)
        colors[:, 2] = 200
        colors[:, 3] = 170
        if self._wave_grid != (nx, ny):
            # the triangles of a fixed grid never change: log them once, static (partial update)
            self._wave_grid = (nx, ny)
            self.rec.log(
                "world/fields/waves",
                rr.Mesh3D.from_fields(triangle_indices=grid_mesh_triangles(nx, ny)),
                static=True,
            )
        self._set_time(t)
        self.rec.log(
            "world/fields/waves",
            rr.Mesh3D.from_fields(
                vertex_positions=np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]),
                vertex_colors=colors,
            ),
        )

    def boat_positions(self) -> np.ndarray:
        """Last logged positions (K, 3) of the boats (empty before any state)."""
        if not self._last_pos:
            return np.zeros((0, 3))
        return np.array(list(self._last_pos.values()))
