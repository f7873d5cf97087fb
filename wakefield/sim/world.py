"""The world: boats, obstacles and contacts, stepped all at once.

Every boat's marine wrench (gravity, wave-following buoyancy, hydrodynamics relative to the
water, propulsion, foils, hull wind load; ``wakefield.models``) and its rigid-body update are
evaluated for all boats in one compiled pass over arrays (``kernel`` over ``fleet``); the added
mass is on the left-hand side, (M_RB + M_A) nu_dot = tau - C_RB(nu) nu (``docs/physics.md``).
pybullet resolves contacts and casts rays (``contacts``): a boat within reach of an obstacle or
of another boat of its episode is integrated by pybullet with the same wrench for as long as it
is close.

Fields arrive in batches (``set_fields``) at the points ``field_points`` asked for; between two
batches the waves are extrapolated to first order in space and time,
eta(x + dx, t + dt) ~ eta + slope . dx + eta_t dt, and currents and wind are held.

Sensors, contacts and controllers cost nothing on steps where they are not due: the compiled
loop runs uninterrupted up to the next sensor sample (or the next boat coming within reach of
something), and only boats pybullet owns pay for pybullet.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from wakefield.config.scenario import GeoOrigin, Obstacle, PhysicsConfig, StartPose
from wakefield.errors import DivergenceError
from wakefield.models.battery import Battery
from wakefield.models.boat import SOURCES, BoatModel
from wakefield.models.rigid_body import matrix_to_rpy, quat_to_matrix, rpy_to_quat
from wakefield.models.sensors import Gnss, Imu, Laser, sensor_rng
from wakefield.sim import kernel
from wakefield.sim.contacts import ContactSpace, HullShape
from wakefield.sim.fleet import Fleet
from wakefield.state import BoatState, WorldState

_ORIGIN = GeoOrigin()  # frozen: safe as a shared default
# A free boat is handed to pybullet when its bounding sphere comes within this distance (plus
# twice its travel in one step) of an obstacle or of another boat of its episode, and handed
# back at twice the distance; pybullet's own contact threshold is 0.02 m.
CONTACT_MARGIN = 0.1
# Batteries are integrated (current drawn, charge, voltage -> thrust factor) at this period, s:
# the pack's voltage changes over minutes; the sag follows a throttle change within a period.
BATTERY_PERIOD = 0.1


class ImuRecords(NamedTuple):
    """IMU samples for ``kernel.step_boats`` to record on its way (``rec_*`` arguments): the
    step and boat of each, and the kernel's outputs there."""

    steps: np.ndarray  # (n,) physics step of each sample, ascending
    boats: np.ndarray  # (n,) boat index
    kinematics: np.ndarray  # (n, 5, 3) out: body-origin kinematics (kernel.origin_kinematics)
    quaternions: np.ndarray  # (n, 4) out: attitude at the step
    sensors: list  # (entry, Imu) of each sample

    @classmethod
    def empty(cls) -> ImuRecords:
        z = np.zeros(0, np.int64)
        return cls(z, z.copy(), np.zeros((0, 5, 3)), np.zeros((0, 4)), [])


def check_divergence(st: WorldState, limits: Any) -> None:
    """Raise ``DivergenceError`` for the first boat whose state is not finite or leaves the
    envelope ``limits`` (``DivergenceLimits``)."""
    checks = (
        ("position", st.position, None),
        ("attitude quaternion", st.quaternion, None),
        ("linear velocity nu[0:3]", st.nu[:, :3], limits.max_speed),
        ("angular velocity nu[3:6]", st.nu[:, 3:], limits.max_angular_rate),
    )
    for name, a, bound in checks:
        bad = ~np.all(np.isfinite(a), axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DivergenceError(st.boats[i], name, a[i], st.t, "is not finite")
        if bound is not None:
            n = np.linalg.norm(a, axis=1)
            if np.any(n > bound):
                i = int(np.argmax(n > bound))
                raise DivergenceError(
                    st.boats[i], name, a[i], st.t, f"has magnitude {n[i]:.4g} > {bound:g}"
                )
    z = st.position[:, 2]
    if np.any(np.abs(z) > limits.max_heave):
        i = int(np.argmax(np.abs(z) > limits.max_heave))
        raise DivergenceError(
            st.boats[i], "height z", z[i], st.t, f"is more than {limits.max_heave:g} m from the "
            "still-water level",
        )  # fmt: skip


@dataclass(frozen=True)
class FieldRequest:
    """Points at which the fields are asked (``World.field_request``): per kind the (N, 3)
    world points, the waves' (x, y) the held samples are extrapolated from, and how many boats
    the request covers."""

    points: dict[str, np.ndarray]
    wave_xy: np.ndarray
    n_boats: int


@dataclass
class _Entry:
    id: str
    index: int
    cfg: Any  # the boat file
    start: StartPose
    group: int
    sensors: list[tuple[str, Any]]
    battery: Battery | None = None


def _copy_model(m: BoatModel) -> BoatModel:
    """A boat's own copy of a force model built for another boat of the same file: the
    constants (tables, elements, matrices) are shared, the per-boat state is its own (actuator
    commands and joint angles, each thruster's motor state, each foil's last inflow, the last
    forces); ``add_boats`` uses it instead of building the model again for every boat."""
    c = copy.copy(m)
    c.commands = dict(m.commands)
    c.joint_pos = dict(m.joint_pos)
    c.thrusters = []
    for t in m.thrusters:
        tc = copy.copy(t)
        tc.wrench = t.wrench.copy()
        c.thrusters.append(tc)
    c.water_foils = [copy.copy(f) for f in m.water_foils]
    c.air_foils = [copy.copy(f) for f in m.air_foils]
    for f in c.water_foils + c.air_foils:
        f.v_rel = f.v_rel.copy()
    c.last_forces = {k: v.copy() for k, v in m.last_forces.items()}
    return c


def _thrust_many(curve: Any, pwm: np.ndarray) -> np.ndarray:
    """``ThrustCurve.__call__`` (``models/propulsion.py``) on an array of commands."""
    p = np.clip(pwm, curve.lo, curve.hi)
    out = np.interp(p, curve.pwm, curve.thrust)
    if not curve.has_reverse:
        rev = p < curve.neutral
        out[rev] = -curve.reverse_ratio * np.interp(
            2.0 * curve.neutral - p[rev], curve.pwm, curve.thrust
        )
    out[np.abs(p - curve.neutral) <= curve.deadband] = 0.0
    return out


def _rotations(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices body -> world of quaternions (N, 4) [x, y, z, w]."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[:, 0, 1] = 2.0 * (x * y - w * z)
    R[:, 0, 2] = 2.0 * (x * z + w * y)
    R[:, 1, 0] = 2.0 * (x * y + w * z)
    R[:, 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[:, 1, 2] = 2.0 * (y * z - w * x)
    R[:, 2, 0] = 2.0 * (x * z - w * y)
    R[:, 2, 1] = 2.0 * (y * z + w * x)
    R[:, 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


class World:
    """Boats, obstacles and contacts of one simulation (see the module docstring).

    ``seed`` seeds the sensors' noise; ``origin`` is the geodetic origin of the local ENU frame.
    ``integrator="pybullet"`` hands every boat to pybullet at every step (the reference the
    compiled integrator is checked against, and the baseline of the benchmarks).
    """

    def __init__(
        self,
        physics: PhysicsConfig,
        obstacles: Sequence[Obstacle] = (),
        *,
        seed: int = 0,
        origin: GeoOrigin = _ORIGIN,
        integrator: str = "compiled",
    ) -> None:
        if integrator not in ("compiled", "pybullet"):
            raise ValueError(f"integrator must be 'compiled' or 'pybullet', got {integrator!r}")
        self.cfg = physics
        self.dt = float(physics.dt)
        self.seed = int(seed)
        self.origin = origin
        self.integrator = integrator
        self.fleet = Fleet(self.dt, physics.rho_water * physics.g)
        self.space = ContactSpace(self.dt, obstacles)
        self._obstacles_arrays(obstacles)
        self._k = 0
        self._entries: list[_Entry] = []
        self._index: dict[str, int] = {}
        self._readings: list[tuple[str, str, dict]] = []
        self._events: list[dict] = []
        self._contact = np.zeros((0, 6))
        self._last_request: FieldRequest | None = None
        self._layout: dict[str, Any] | None = None
        self._args: tuple | None = None
        self._args_n = -1
        self._pair, self._pair_n = False, -1
        self._next_sensor_k = 1 << 62
        self._next_unrecorded_k = 1 << 62  # the same, the IMUs left out (the kernel records)
        self._sensor_next: list[list] = []  # [next step, entry, kind, sensor] per sensor
        self._no_records = ImuRecords.empty()
        self._battery_every = max(1, round(BATTERY_PERIOD / self.dt))
        self._kin = np.zeros((5, 3))  # scratch of kernel.origin_kinematics
        self._battery_k = 0  # step of the last battery update
        self._rows_cache: dict[tuple[int, str], tuple[int, Any] | None] = {}  # set_commands
        self.nonfinite_samples: dict[str, int] = {}

    def _obstacles_arrays(self, obstacles: Sequence[Obstacle]) -> None:
        n = len(obstacles)
        self._ob_kind = np.array([0 if o.type == "cylinder" else 1 for o in obstacles], np.int64)
        self._ob_pos = np.array([o.position for o in obstacles], float).reshape(n, 3)
        yaw = np.radians([o.yaw_deg for o in obstacles]).reshape(n)
        self._ob_cos, self._ob_sin = np.cos(yaw), np.sin(yaw)
        half = [
            (o.radius, o.radius, 0.5 * o.height)
            if o.type == "cylinder"
            else tuple(0.5 * s for s in o.size)
            for o in obstacles
        ]
        self._ob_half = np.array(half, float).reshape(n, 3)

    # -- set-up ------------------------------------------------------------------------------
    def add_boat(self, boat_id: str, boat: Any, start: StartPose, *, group: int = 0) -> None:
        """Add a boat floating at rest at its equilibrium draft and trim at ``start``.

        ``group``: its episode; boats of different groups never touch (independent episodes
        side by side in one world)."""
        if boat_id in self._index:
            raise ValueError(f"boat {boat_id!r} exists already")
        cfg = self.cfg
        model = BoatModel(boat, g=cfg.g, rho_water=cfg.rho_water, rho_air=cfg.rho_air)
        i = self.fleet.add(model, group)
        h = boat.hull
        centre = np.array([h.x_center, 0.0, h.z_bottom + 0.5 * h.height]) - model.r_g
        self.space.add_boat(
            boat_id,
            HullShape(
                half=(0.5 * h.length, 0.5 * h.beam, 0.5 * h.height),
                centre=tuple(float(x) for x in centre),
                mass=model.mass,
                inertia=tuple(float(x) for x in model.inertia),
                restitution=h.restitution,
                friction=h.friction,
            ),
            group,
        )
        e = _Entry(boat_id, i, boat, start, int(group), [])
        self._entries.append(e)
        self._index[boat_id] = i
        self._contact = np.vstack([self._contact, np.zeros(6)])
        self._layout = None
        self._make_sensors(e)
        self._make_battery(e)
        self.place(boat_id, start)

    def add_boats(
        self,
        boat_ids: Sequence[str],
        boat: Any,
        starts: Sequence[StartPose],
        *,
        nu: np.ndarray | None = None,
        group: int = 0,
    ) -> None:
        """Add many boats of one boat file at once: the same boats, poses and velocities as
        ``add_boat`` for each (then ``set_velocity`` with the rows of ``nu``, (N, 6) body-frame
        velocities, when given), with the force model built once and copied, and the placement
        done on all of them together (a replay of many windows adds thousands of boats)."""
        ids = [str(b) for b in boat_ids]
        starts = list(starts)
        if len(starts) != len(ids):
            raise ValueError(f"add_boats: {len(ids)} boat ids but {len(starts)} start poses")
        clash = sorted({b for b in ids if b in self._index} | {b for b in ids if ids.count(b) > 1})
        if clash:
            raise ValueError(f"boat(s) {clash} exist already or are given twice")
        n = len(ids)
        if nu is not None:
            nu = np.asarray(nu, dtype=float)
            if nu.shape != (n, 6) or not np.all(np.isfinite(nu)):
                raise ValueError(f"nu must be ({n}, 6) finite numbers, got shape {nu.shape}")
        if n == 0:
            return
        cfg = self.cfg
        proto = BoatModel(boat, g=cfg.g, rho_water=cfg.rho_water, rho_air=cfg.rho_air)
        h = boat.hull
        centre = np.array([h.x_center, 0.0, h.z_bottom + 0.5 * h.height]) - proto.r_g
        shape = HullShape(
            half=(0.5 * h.length, 0.5 * h.beam, 0.5 * h.height),
            centre=tuple(float(x) for x in centre),
            mass=proto.mass,
            inertia=tuple(float(x) for x in proto.inertia),
            restitution=h.restitution,
            friction=h.friction,
        )
        first = len(self.fleet)
        for k, (bid, start) in enumerate(zip(ids, starts, strict=True)):
            model = proto if k == 0 else _copy_model(proto)
            i = self.fleet.add(model, group)
            self.space.add_boat(bid, shape, group)
            e = _Entry(bid, i, boat, start, int(group), [])
            self._entries.append(e)
            self._index[bid] = i
            self._make_sensors(e, schedule=False)
            self._make_battery(e)
        self._schedule_sensors()
        self._contact = np.vstack([self._contact, np.zeros((n, 6))])
        self._layout = None
        # as place(): at rest at the equilibrium draft and trim, then the velocities
        f = self.fleet
        f.flush()
        rows = np.arange(first, first + n)
        z, phi, theta = proto.equilibrium
        q = np.array([rpy_to_quat(phi, theta, math.radians(st.yaw_deg)) for st in starts])
        R = _rotations(q)
        r_g = proto.r_g
        p_g = np.array([[st.x, st.y, 0.0] for st in starts]) + R @ r_g
        p_g[:, 2] = z
        if nu is None:
            nu = np.zeros((n, 6))
            nu[:, 0] = [st.u for st in starts]
        ang = np.einsum("nij,nj->ni", R, nu[:, 3:])
        lin = np.einsum("nij,nj->ni", R, nu[:, :3]) + np.cross(ang, R @ r_g)
        f.q[rows], f.p_g[rows] = q, p_g
        f.lin[rows], f.ang[rows] = lin, ang
        f.lin_prev[rows], f.ang_prev[rows] = lin, ang

    def _make_battery(self, e: _Entry) -> None:
        cfg = getattr(e.cfg, "battery", None)
        e.battery = Battery(cfg) if cfg is not None else None
        if e.battery is not None:
            self.fleet.flush()
            e.battery.step({}, 0.0)  # the rest current (electronics) and its voltage
            self.fleet.thrust_scale[e.index] = e.battery.thrust_factor

    def _batteries(self) -> None:
        """Every battery draws its thrusters' current since the last update; the new voltage
        sets the boat's thrust factor (``models/battery.py``)."""
        dt = (self._k - self._battery_k) * self.dt
        self._battery_k = self._k
        a = self.fleet.arrays
        for e in self._entries:
            b = e.battery
            if b is None:
                continue
            m = self.fleet.models[e.index]
            t0 = int(a["t0"][e.index])
            scale = float(a["thrust_scale"][e.index])
            thrust = a["th_thrust"][t0 : t0 + len(m.thrusters)].tolist()
            delivered = {t.name: f * scale for t, f in zip(m.thrusters, thrust, strict=True)}
            a["thrust_scale"][e.index] = b.step(delivered, dt)

    def _make_sensors(self, e: _Entry, schedule: bool = True) -> None:
        s, g = e.cfg.sensors, self.cfg.g
        e.sensors = []
        if s.gnss is not None:
            rng = sensor_rng(self.seed, e.index, s.gnss.name, s.gnss.seed)
            e.sensors.append(("gnss", Gnss(s.gnss, self.origin, rng)))
        if s.imu is not None:
            rng = sensor_rng(self.seed, e.index, s.imu.name, s.imu.seed)
            e.sensors.append(("imu", Imu(s.imu, rng, g)))
        if s.laser is not None:
            rng = sensor_rng(self.seed, e.index, s.laser.name, s.laser.seed)
            e.sensors.append(("laser", Laser(s.laser, rng)))
        if schedule:
            self._schedule_sensors()

    @property
    def _has_battery(self) -> bool:
        return any(e.battery is not None for e in self._entries)

    @property
    def t(self) -> float:
        """Simulation time, s."""
        return self._k * self.dt

    @property
    def boat_ids(self) -> list[str]:
        return [e.id for e in self._entries]

    def _i(self, boat_id: str) -> int:
        i = self._index.get(boat_id)
        if i is None:
            raise ValueError(f"unknown boat {boat_id!r}; boats here: {self.boat_ids}")
        return i

    def model(self, boat_id: str) -> BoatModel:
        """The force model of a boat: its constants, mixer and actuator names (inspection)."""
        return self.fleet.models[self._i(boat_id)]

    def sensor_models(self, boat_id: str) -> list[tuple[str, Any]]:
        """A boat's sensor models as (kind, model) pairs: ``gnss``, ``imu``, ``laser`` (the
        objects the world samples on their own clocks; for inspection and benchmarks)."""
        return list(self._entries[self._i(boat_id)].sensors)

    # -- placing boats -----------------------------------------------------------------------
    def _nu(self, i: int) -> np.ndarray:
        f = self.fleet
        R = quat_to_matrix(f.q[i])
        arm = -(R @ f.r_g[i])  # CG -> body origin, world
        v_o = f.lin[i] + np.cross(f.ang[i], arm)
        return np.concatenate([v_o @ R, f.ang[i] @ R])

    def set_velocity(self, boat_id: str, nu: Sequence[float]) -> None:
        """Set a boat's body-frame velocity ``nu = [u, v, w, p, q, r]`` (FLU, at the body
        origin), e.g. to start a replay from a measured state mid-manoeuvre."""
        i = self._i(boat_id)
        nu = np.asarray(nu, dtype=float)
        if nu.shape != (6,) or not np.all(np.isfinite(nu)):
            raise ValueError(f"nu must be 6 finite numbers, got {nu!r}")
        f = self.fleet
        R = quat_to_matrix(f.q[i])
        arm = R @ f.r_g[i]  # body origin -> CG, world
        ang = R @ nu[3:]
        lin = R @ nu[:3] + np.cross(ang, arm)
        f.lin[i], f.ang[i] = lin, ang
        f.lin_prev[i], f.ang_prev[i] = lin, ang
        self._resync(i)

    def set_pose(
        self, boat_id: str, position: Sequence[float], rpy: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Put a boat's body origin at ``position`` (world ENU, m) with attitude ``rpy`` (roll,
        pitch, yaw, rad); its body-frame velocity ``nu`` is kept."""
        i = self._i(boat_id)
        pos, ang = np.asarray(position, dtype=float), np.asarray(rpy, dtype=float)
        if (
            pos.shape != (3,)
            or ang.shape != (3,)
            or not (np.all(np.isfinite(pos)) and np.all(np.isfinite(ang)))
        ):
            raise ValueError(f"boat {boat_id!r}: pose needs 3 finite numbers each for position "
                             f"and rpy, got {pos!r}, {ang!r}")  # fmt: skip
        nu = self._nu(i)
        f = self.fleet
        q = rpy_to_quat(*ang)
        f.q[i] = q
        f.p_g[i] = pos + quat_to_matrix(q) @ f.r_g[i]
        self.set_velocity(boat_id, nu)

    def place(self, boat_id: str, start: StartPose) -> None:
        """Put a boat at ``start`` floating at rest at its equilibrium draft and trim (surge
        ``start.u``), as ``add_boat`` does."""
        i = self._i(boat_id)
        m = self.fleet.models[i]
        z, phi, theta = m.equilibrium
        R = quat_to_matrix(rpy_to_quat(phi, theta, math.radians(start.yaw_deg)))
        p_g = np.array([start.x, start.y, 0.0]) + R @ m.r_g
        p_g[2] = z
        self.set_pose(boat_id, p_g - R @ m.r_g, matrix_to_rpy(R))
        self.set_velocity(boat_id, [start.u, 0.0, 0.0, 0.0, 0.0, 0.0])

    def _resync(self, i: int) -> None:
        """A state set from outside: pybullet takes it too if it owns the boat."""
        if i in self.space.body_of:
            self.space.release(i)
            f = self.fleet
            self.space.own(i, f.p_g[i], f.q[i], f.lin[i], f.ang[i])

    # -- commands ----------------------------------------------------------------------------
    def set_command(self, boat_id: str, cmd: Mapping[str, float]) -> None:
        """Actuator name -> value (thrusters: PWM us; joints: rad); others keep their value."""
        i = self._i(boat_id)
        m = self.fleet.models[i]
        m.set_command(cmd, boat_id)
        f = self.fleet
        ts, js = self.fleet.rows("thruster", i), self.fleet.rows("joint", i)
        for k, t in enumerate(m.thrusters):
            if t.name in cmd:
                f.th_target[ts.start + k] = t.curve(m.commands[t.name])
        for k, name in enumerate(m.joints):
            if name in cmd:
                f.jt_target[js.start + k] = m.commands[name]

    def set_commands(
        self, boat_ids: Sequence[str], names: Sequence[str], values: np.ndarray
    ) -> None:
        """``set_command`` for many boats at once: ``values[b, a]`` is the command of actuator
        ``names[a]`` of boat ``boat_ids[b]`` (thrusters: PWM us; joints: rad), the others keep
        theirs.  Every boat must have every named actuator.  The thrust tables are evaluated
        together for the boats that share one (``add_boats``)."""
        v = np.asarray(values, dtype=float)
        names = list(names)
        if v.shape != (len(boat_ids), len(names)):
            raise ValueError(
                f"set_commands: values must be ({len(boat_ids)}, {len(names)}), got {v.shape}"
            )
        if not np.all(np.isfinite(v)):
            raise ValueError("set_commands: commands must be finite")
        f = self.fleet
        f.flush()
        idx = [self._i(b) for b in boat_ids]
        groups: dict[int, tuple[Any, list[int], list[float]]] = {}
        for a_i, a in enumerate(names):
            col = v[:, a_i].tolist()
            for b, (i, x) in enumerate(zip(idx, col, strict=True)):
                m = f.models[i]
                row = self._thruster_row(i, a)
                if row is None:  # a joint, or a name the boat lacks (set_command says which)
                    self.set_command(boat_ids[b], {a: x})
                    continue
                r, curve = row
                m.commands[a] = x
                g = groups.setdefault(id(curve), (curve, [], []))
                g[1].append(r)
                g[2].append(x)
        for curve, rows, xs in groups.values():
            f.th_target[rows] = _thrust_many(curve, np.array(xs))

    def _thruster_row(self, i: int, name: str) -> tuple[int, Any] | None:
        """(row in the fleet's thruster arrays, thrust curve) of boat ``i``'s thruster
        ``name``, or None when it has none of that name (cached)."""
        cache = self._rows_cache
        key = (i, name)
        if key not in cache:
            m = self.fleet.models[i]
            t0 = int(self.fleet.arrays["t0"][i])
            k = next((k for k, t in enumerate(m.thrusters) if t.name == name), None)
            cache[key] = None if k is None else (t0 + k, m.thrusters[k].curve)
        return cache[key]

    def mix(self, boat_id: str, throttle: float, steering: float) -> dict[str, float]:
        """The boat type's mixer: throttle, steering (-1..1, > 0 to port) -> actuator commands."""
        i = self._i(boat_id)
        m = self.fleet.models[i]
        if m.air_foils:  # the sail trim reads the apparent wind of the last step
            fs = self.fleet.rows("foil", i)
            for k, fo in enumerate(m.water_foils + m.air_foils):
                fo.v_rel = self.fleet.fo_vrel[fs.start + k].copy()
        return m.mix(throttle, steering)

    def set_actuator_state(
        self,
        boat_id: str,
        thrust: Mapping[str, float] | None = None,
        joints: Mapping[str, float] | None = None,
    ) -> None:
        """Set the actuators' internal state: the lagged thrust of thrusters (N) and the actual
        angle of joints (rad), e.g. to start a replay with the motors already spun up."""
        i = self._i(boat_id)
        m = self.fleet.models[i]
        f = self.fleet
        ts, js = f.rows("thruster", i), f.rows("joint", i)
        names = [t.name for t in m.thrusters]
        jn = list(m.joints)
        for k, v in (thrust or {}).items():
            if k not in names or not math.isfinite(float(v)):
                raise ValueError(f"boat {boat_id!r}: thrust state {k!r}={v!r}: expected a finite "
                                 f"value for one of {sorted(names)}")  # fmt: skip
            f.th_thrust[ts.start + names.index(k)] = float(v)
        for k, v in (joints or {}).items():
            if k not in jn or not math.isfinite(float(v)):
                raise ValueError(f"boat {boat_id!r}: joint state {k!r}={v!r}: expected a finite "
                                 f"value for one of {sorted(jn)}")  # fmt: skip
            lo, hi, _ = m.joints[k]
            f.jt_pos[js.start + jn.index(k)] = min(hi, max(lo, float(v)))

    def actuator_state(self, boat_id: str) -> dict[str, dict[str, float]]:
        """The actuators' internal state: ``{"thrust": {thruster: lagged table thrust, N},
        "joints": {joint: angle, rad}}``."""
        i = self._i(boat_id)
        m, f = self.fleet.models[i], self.fleet
        ts, js = f.rows("thruster", i), f.rows("joint", i)
        return {
            "thrust": {t.name: float(f.th_thrust[ts.start + k]) for k, t in
                       enumerate(m.thrusters)},
            "joints": {n: float(f.jt_pos[js.start + k]) for k, n in enumerate(m.joints)},
        }  # fmt: skip

    # -- fields ------------------------------------------------------------------------------
    def _build_layout(self) -> dict[str, Any]:
        """Where each boat's field points sit in the batched samples, and which rows of the
        fleet's arrays each sample row feeds."""
        f = self.fleet
        f.flush()
        parts: dict[str, dict[str, list]] = {
            k: {"boat": [], "local": []} for k in ("waves", "water", "wind")
        }
        wave_el, wave_th, water_foil, wind_foil = [], [], [], []
        offs = {"waves": 0, "water": 0, "wind": 0}
        for i, m in enumerate(f.models):
            es, fs = f.rows("element", i), f.rows("foil", i)
            nwf = len(m.water_foils)
            blocks = {
                "waves": np.vstack([m.elements.centers, m.thruster_points]),
                "water": np.vstack([m.hull_water_point, m.water_foil_points]),
                "wind": np.vstack([m.hull_air_point, m.air_foil_points]),
            }
            for kind, pts in blocks.items():
                parts[kind]["boat"].append(np.full(len(pts), i))
                parts[kind]["local"].append(pts - m.r_g)  # from the CG
            o = offs["waves"]
            wave_el.append(np.arange(o, o + (es.stop - es.start)))
            wave_th.append(np.arange(o + es.stop - es.start, o + len(blocks["waves"])))
            water_foil.append((offs["water"] + 1 + np.arange(nwf), fs.start + np.arange(nwf)))
            naf = len(m.air_foils)
            wind_foil.append((offs["wind"] + 1 + np.arange(naf), fs.start + nwf + np.arange(naf)))
            for kind, pts in blocks.items():
                offs[kind] += len(pts)
        lay: dict[str, Any] = {}
        for kind, d in parts.items():
            lay[kind] = (
                np.concatenate(d["boat"]).astype(np.int64) if d["boat"] else np.zeros(0, np.int64),
                np.vstack(d["local"]) if d["local"] else np.zeros((0, 3)),
            )
        cat = np.concatenate
        empty = np.zeros(0, np.int64)
        lay["wave_el"] = cat(wave_el).astype(np.int64) if wave_el else empty
        lay["wave_th"] = cat(wave_th).astype(np.int64) if wave_th else empty
        lay["all_e"] = np.arange(len(lay["wave_el"]))  # every element and thruster row
        lay["all_t"] = np.arange(len(lay["wave_th"]))
        for name, pairs in (("water_foil", water_foil), ("wind_foil", wind_foil)):
            rows = cat([a for a, _ in pairs]).astype(np.int64) if pairs else empty
            dest = cat([b for _, b in pairs]).astype(np.int64) if pairs else empty
            lay[name] = (rows, dest)
        lay["hull_rows"] = {
            kind: np.flatnonzero(np.r_[True, np.diff(lay[kind][0]) != 0]) if len(lay[kind][0])
            else empty
            for kind in ("water", "wind")
        }  # fmt: skip
        return lay

    def field_points(self, ahead: float = 0.0) -> dict[str, np.ndarray]:
        """World points per field kind, all boats concatenated in ``boat_ids`` order.

        waves: (x, y, 0) under every buoyancy element, then every thruster; water: the hull's
        underwater centre, then every water foil's centre of effort; wind: the hull's above-water
        centre, then every air foil's centre of effort.  ``ahead`` (s): where the points will be
        after that time at the boats' present velocities (to ask the fields early).
        """
        return self.field_request(ahead).points

    def field_request(self, ahead: float = 0.0) -> FieldRequest:
        """``field_points(ahead)`` with what ``set_fields`` needs to hold samples taken there."""
        if self._layout is None:
            self._layout = self._build_layout()
        lay, f = self._layout, self.fleet
        f.flush()
        a = f.arrays
        out = {
            kind: kernel.field_points(
                a["q"], a["p_g"], a["lin"], float(ahead), *lay[kind], kind == "waves"
            )
            for kind in ("waves", "water", "wind")
        }
        req = FieldRequest(out, out["waves"][:, :2].copy(), len(f))
        self._last_request = req
        return req

    def _take(self, sample: Mapping[str, np.ndarray], kind: str, key: str, n: int, shape: tuple):
        if key not in sample:
            raise ValueError(f"{kind} sample has no {key!r} (keys: {sorted(sample)})")
        a = np.asarray(sample[key], dtype=float)
        if a.shape[1:] != shape or a.shape[0] < n:
            raise ValueError(
                f"{kind} sample {key!r} has shape {a.shape}, expected ({n}, "
                f"{', '.join(map(str, shape))}) at the points of field_points()"
            )
        a = a[:n]
        if np.isfinite(a).all():  # the usual case: one reduction
            return a
        # a field answers NaN outside its data: calm there, counted and reported
        bad = ~np.isfinite(a)
        rows = np.flatnonzero(bad.reshape(n, -1).any(axis=1))
        self.nonfinite_samples[kind] = self.nonfinite_samples.get(kind, 0) + len(rows)
        self._events.append({
            "t": self.t, "type": "field_nonfinite", "field": kind, "key": key,
            "points": int(len(rows)), "first_row": int(rows[0]),
        })  # fmt: skip
        return np.where(bad, 0.0, a)

    def field_rows(self) -> dict[str, list[np.ndarray]]:
        """Per field kind, the rows of each boat in the points of ``field_points()``."""
        if self._layout is None:
            self._layout = self._build_layout()
        lay = self._layout
        if "rows" not in lay:
            out = {}
            for kind in ("waves", "water", "wind"):
                b = lay[kind][0]
                out[kind] = [np.flatnonzero(b == i) for i in range(len(self.fleet))]
            lay["rows"] = out
        return lay["rows"]

    def set_fields(
        self,
        samples: Mapping[str, Mapping[str, np.ndarray]],
        t_sample: float,
        *,
        boats: Sequence[int] | None = None,
        request: FieldRequest | None = None,
    ) -> None:
        """Hold the samples taken at the points of the last ``field_points()`` call at time
        ``t_sample``; a kind left out is calm.  Non-finite values are calm too, and counted
        (``nonfinite_samples``) and reported as ``field_nonfinite`` events.  ``boats`` (boat
        indices): only these boats take the new samples, the others keep theirs.  ``request``:
        the ``field_request`` the samples answer (default: the last one)."""
        lay, f = self._layout, self.fleet
        req = request if request is not None else self._last_request
        if lay is None or req is None or req.n_boats == 0:
            return
        if req.n_boats != len(f):  # boats added since the request: calm until the next
            return
        wave_xy = req.wave_xy
        rho_g = self.cfg.rho_water * self.cfg.g
        el, th = lay["wave_el"], lay["wave_th"]
        if boats is None:
            sel_e, sel_t = lay["all_e"], lay["all_t"]
            sel_b = slice(None)
            sel_f = {k: slice(None) for k in ("water", "wind")}
        else:
            mine = np.zeros(len(f), dtype=bool)
            mine[np.asarray(boats, dtype=np.int64)] = True
            sel_b = np.flatnonzero(mine)
            sel_e = np.flatnonzero(mine[lay["waves"][0][el]])
            sel_t = np.flatnonzero(mine[lay["waves"][0][th]])
            sel_f = {k: np.flatnonzero(mine[lay[k][0][lay[f"{k}_foil"][0]]]) for k in
                     ("water", "wind")}  # fmt: skip
        waves = samples.get("waves")
        n = len(lay["waves"][0])
        if waves is not None:
            eta = self._take(waves, "waves", "elevation", n, ())
            rate = self._take(waves, "waves", "elevation_rate", n, ())
            slope = self._take(waves, "waves", "slope", n, (2,))
            # eta(t, xy) = c0 + eta_t t + slope . xy, through the sample at (t_s, xy_s), t on
            # each boat's own clock (integer steps: an episode replays a fresh world exactly)
            k_s = int(round(t_sample / self.dt))
            a = f.arrays
            kernel.hold_waves(
                k_s, self.dt, a["k_origin"], lay["waves"][0], eta, rate, slope, wave_xy, el,
                sel_e, th, sel_t, rho_g, a["el_c0"], a["el_rate"], a["el_slope"], a["el_S"],
                a["el_rgi"], a["th_c0"], a["th_rate"], a["th_slope"],
            )  # fmt: skip
            f.has_waves[sel_b] = True
        else:
            f.el_c0[sel_e] = 0.0
            f.el_rate[sel_e] = 0.0
            f.el_slope[sel_e] = 0.0
            f.el_S[sel_e] = (0.0, 0.0, 1.0)
            f.el_rgi[sel_e] = rho_g
            f.th_c0[sel_t] = 0.0
            f.th_rate[sel_t] = 0.0
            f.th_slope[sel_t] = 0.0
            f.has_waves[sel_b] = False
        for kind, hull in (("water", f.current), ("wind", f.wind)):
            sample = samples.get(kind)
            rows, dest = lay[f"{kind}_foil"]
            rows, dest = rows[sel_f[kind]], dest[sel_f[kind]]
            hull_rows = lay["hull_rows"][kind]
            if boats is not None:
                hull_rows = hull_rows[sel_b]
            if sample is None:
                hull[sel_b] = 0.0
                f.fo_vel[dest] = 0.0
                continue
            vel = self._take(sample, kind, "velocity", len(lay[kind][0]), (3,))
            hull[sel_b] = vel[hull_rows]
            f.fo_vel[dest] = vel[rows]

    # -- stepping ----------------------------------------------------------------------------
    def _kernel_args(self) -> tuple:
        """The arrays ``kernel.step_boats`` reads, in its order (cached: they are changed in
        place; adding a boat rebuilds them)."""
        f = self.fleet
        f.flush()
        if self._args is None or self._args_n != len(f):
            a, cfg = f.arrays, self.cfg
            pair = self._pair_check()
            self._args = (
                self.dt, cfg.g, cfg.rho_water, cfg.rho_air, a["owned"],
                a["p_g"], a["q"], a["lin"], a["ang"], a["lin_prev"], a["ang_prev"],
                a["k_origin"], a["thrust_scale"],
                a["mass"], a["inertia"], a["Minv"], a["K"], a["M_A"], a["D_l"], a["d_q"], a["d_s"],
                a["r_g"], a["current"], a["wind"], a["has_waves"], a["wind_kind"], a["wind_p"],
                a["wind_tab"], a["n_wind_tab"], a["wind_ref"], a["r_air"], a["hull_height"],
                a["freeboard0"], a["hull_area"], a["e0"], a["e1"], a["n_hull"], a["t0"], a["t1"],
                a["j0"], a["j1"], a["f0"], a["f1"],
                a["el_center"], a["el_bottom"], a["el_h"], a["el_area"], a["el_H"], a["el_K2"],
                a["el_c0"], a["el_rate"], a["el_slope"], a["el_S"], a["el_rgi"],
                a["th_r"], a["th_dir"], a["th_joint"], a["th_alpha"], a["th_radius"],
                a["th_air"], a["th_v0"], a["th_tmax"], a["th_target"], a["th_thrust"], a["th_c0"],
                a["th_rate"], a["th_slope"],
                a["jt_lo"], a["jt_hi"], a["jt_rate"], a["jt_target"], a["jt_pos"],
                a["fo_air"], a["fo_r"], a["fo_s"], a["fo_c0"], a["fo_n0"], a["fo_area"],
                a["fo_joint"], a["fo_lo"], a["fo_hi"], a["fo_p"], a["fo_tab"], a["fo_ntab"],
                a["fo_one_sided"], a["fo_full"], a["fo_vel"], a["fo_vrel"],
                a["box_c"], a["radius"], a["group"], CONTACT_MARGIN, self._ob_kind, self._ob_pos,
                self._ob_cos, self._ob_sin, self._ob_half, pair, a["near"],
                a["F_src"], a["sub_vol"], a["applied"],
            )  # fmt: skip
            self._args_n = len(f)
        return self._args

    def _kernel(self, n: int, stop_if_near: bool, records: ImuRecords | None = None) -> int:
        args = self._kernel_args()
        rec = self._no_records if records is None else records
        return kernel.step_boats(
            n, self._k, *args[:5], stop_if_near, *args[5:], rec.steps, rec.boats, rec.kinematics,
            rec.quaternions,
        )  # fmt: skip

    def _pair_check(self) -> bool:
        """Whether some episode has two boats that might touch (cached per boat count)."""
        n = len(self.fleet)
        if self._pair_n != n:
            g = self.fleet.group
            self._pair = bool(n > 1 and len(np.unique(g)) < n)
            self._pair_n = n
        return self._pair

    def _near(self, scale: float) -> np.ndarray:
        f = self.fleet
        near = np.zeros(len(f), dtype=np.bool_)
        kernel.proximity(
            f.p_g, f.q, f.lin, f.box_c, f.radius, f.group, self.dt, CONTACT_MARGIN, scale,
            self._ob_kind, self._ob_pos, self._ob_cos, self._ob_sin, self._ob_half,
            self._pair_check(), near,
        )  # fmt: skip
        return near

    def _hand_over(self, touching: set[int]) -> None:
        """Give pybullet the boats within reach of something; take back those clear of all."""
        f = self.fleet
        if self.integrator == "pybullet":
            want = set(range(len(f)))
        else:
            near = self._near(1.0)
            keep = self._near(2.0)
            want = {int(i) for i in np.flatnonzero(near)}
            want |= {i for i in self.space.owned if keep[i] or i in touching}
        for i in self.space.owned:
            if i not in want:
                self.space.release(i)
                f.owned[i] = False
        for i in sorted(want):
            if i not in self.space.body_of:
                self.space.own(i, f.p_g[i], f.q[i], f.lin[i], f.ang[i])
                f.owned[i] = True

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``physics.dt``."""
        f = self.fleet
        f.flush()
        can_touch = self.integrator == "pybullet" or len(self._ob_kind) > 0 or self._pair_check()
        end = self._k + int(n)
        if self.integrator == "pybullet" and not self.space.body_of:
            self._hand_over(set())
        while self._k < end:
            next_battery = self._battery_k + self._battery_every
            if not self.space.body_of:
                # the kernel records the IMUs' samples on its way: it stops for the others only
                chunk = min(end, self._next_unrecorded_k, next_battery) - self._k
                records = self._imu_records(self._k + chunk)
                done = self._kernel(chunk, can_touch, records)
                self._k += done
                if records is not None:
                    self._imu_samples(records, self._k)
                if done < chunk:  # a boat came within reach of something
                    self._hand_over(set())
            else:
                self._kernel(1, False)
                self.space.step(f.applied, f.p_g, f.q, f.lin, f.ang, f.lin_prev, f.ang_prev)
                self._k += 1
                self._contact[:] = 0.0
                R = _rotations(f.q)
                touching = self.space.contacts(
                    self.t, f.p_g, R, f.lin_prev, f.ang_prev, f.K_inv, self._contact
                )
                self._hand_over(touching)
            if self._k >= self._next_sensor_k:
                self._sensors()
            if self._k >= next_battery and self._has_battery:
                self._batteries()
            elif self._k >= next_battery:
                self._battery_k = self._k
        if not self.space.body_of and self.space.episodes:
            self._contact[:] = 0.0
            self.space.close_episodes(self.t)

    # -- sensors -----------------------------------------------------------------------------
    def _sensor_step(self, s: Any) -> int:
        """The first step k (after now) with k dt + 1e-9 >= the sensor's next sample time (the
        sensor clock's own test, ``models/sensors.py``)."""
        return self._first_step(s.next_due, self._k)

    def _first_step(self, T: float, after: int) -> int:
        """The first step k > ``after`` with k dt + 1e-9 >= ``T``."""
        k = max(after + 1, int(math.floor((T - 1e-9) / self.dt)))
        while k * self.dt + 1e-9 < T:
            k += 1
        return k

    def _schedule_sensors(self) -> None:
        """Every sensor's next step; the world steps uninterrupted up to the earliest."""
        self._sensor_next = [
            [self._sensor_step(s), e, kind, s] for e in self._entries for kind, s in e.sensors
        ]
        self._next_times()

    def _next_times(self) -> None:
        nxt = self._sensor_next
        self._next_sensor_k = min((x[0] for x in nxt), default=1 << 62)
        self._next_unrecorded_k = min((x[0] for x in nxt if x[2] != "imu"), default=1 << 62)

    def _imu_records(self, k_end: int) -> ImuRecords | None:
        """The IMU samples due at steps up to ``k_end``, for the kernel to record, in step
        order; None if none.  The steps follow each sensor's own clock (its ``due_after`` each
        sample, then ``_first_step``, as ``_sensor_step`` does one sample at a time)."""
        if self._next_sensor_k > k_end:
            return None
        due: list[tuple[int, int, Any, Any]] = []
        for item in self._sensor_next:
            k, e, kind, s = item
            if kind != "imu":
                continue
            while k <= k_end:
                due.append((k, e.index, e, s))
                k = self._first_step(s.due_after(k * self.dt), k)
        if not due:
            return None
        due.sort(key=lambda d: d[0])
        n = len(due)
        return ImuRecords(
            np.array([d[0] for d in due], dtype=np.int64),
            np.array([d[1] for d in due], dtype=np.int64),
            np.zeros((n, 5, 3)),
            np.zeros((n, 4)),
            [(d[2], d[3]) for d in due],
        )

    def _imu_samples(self, records: ImuRecords, k_done: int) -> None:
        """Measure the IMU samples the kernel recorded, up to the step it reached."""
        ks, kin, quat, who = records.steps, records.kinematics, records.quaternions, records.sensors
        dt = self.dt
        for r in range(len(ks)):
            k = int(ks[r])
            if k > k_done:
                break  # the kernel stopped short: these are still due
            e, s = who[r]
            t = k * dt
            if s.due(t):
                _, _, w_b, a_o, alpha_b = kin[r].tolist()
                reading = s.measure(t, a_o, quat[r].tolist(), w_b, alpha_b)
                if reading is not None:
                    self._readings.append((e.id, s.cfg.name, reading))
        for item in self._sensor_next:
            if item[2] == "imu" and item[0] <= k_done:
                item[0] = self._sensor_step(item[3])
        self._next_times()

    def _sensors(self) -> None:
        t, k = self.t, self._k
        a = self.fleet.arrays
        last = None
        for item in self._sensor_next:
            if item[0] > k:
                continue
            _, e, kind, s = item
            if s.due(t):
                i = e.index
                if last != i:  # the body origin's kinematics, once per boat (plain floats)
                    q = a["q"][i].tolist()
                    kin = self._kin
                    kernel.origin_kinematics(
                        i, self.dt, a["p_g"], a["q"], a["lin"], a["ang"], a["lin_prev"],
                        a["ang_prev"], a["r_g"], kin,
                    )  # fmt: skip
                    p_o, v_o, w_b, a_o, alpha_b = kin.tolist()
                    last = i
                if kind == "gnss":
                    r = s.measure(t, p_o, v_o, q, w_b)
                elif kind == "imu":
                    r = s.measure(t, a_o, q, w_b, alpha_b)
                else:
                    r = s.measure(t, p_o, q, self._ray_fn(i, s.cfg.range_max))
                if r is not None:
                    self._readings.append((e.id, s.cfg.name, r))
            item[0] = self._sensor_step(s)
        self._next_times()

    def _ray_fn(self, i: int, reach: float):
        """Rays of boat ``i``'s laser against the obstacles and the boats of its episode within
        reach (their proxies at their poses); boats of other episodes are not there."""
        f = self.fleet

        def fn(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
            f.flush()
            a = f.arrays
            return self.space.cast_rays(
                starts, ends, i, reach, a["p_g"], a["q"], a["radius"], a["group"]
            )

        return fn

    # -- outputs -----------------------------------------------------------------------------
    def state(self) -> WorldState:
        """Every boat's state as arrays, rows in ``boat_ids`` order (body origins)."""
        f = self.fleet
        f.flush()
        R = _rotations(f.q)
        arm = -np.einsum("nij,nj->ni", R, f.r_g)  # CG -> body origin, world
        v_o = f.lin + np.cross(f.ang, arm)
        nu = np.concatenate(
            [np.einsum("nij,ni->nj", R, v_o), np.einsum("nij,ni->nj", R, f.ang)], axis=1
        )
        rpy = np.column_stack([
            np.arctan2(R[:, 2, 1], R[:, 2, 2]),
            -np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0)),
            np.arctan2(R[:, 1, 0], R[:, 0, 0]),
        ])  # fmt: skip
        return WorldState(
            t=self.t,
            boats=self.boat_ids,
            position=f.p_g + arm,
            quaternion=f.q.copy(),
            rpy=rpy,
            nu=nu,
            velocity_world=v_o,
        )

    def check_divergence(self) -> None:
        """Raise ``DivergenceError`` naming the boat and the quantity when a boat's state is not
        finite or leaves the envelope of ``physics.limits``."""
        a, lim = self.fleet.arrays, self.cfg.limits
        self.fleet.flush()
        # a cheap screen on the raw arrays (CG speeds, with the lever arm's share as margin)
        # before the exact check on the body-origin state
        ok = kernel.state_screen(
            a["p_g"], a["q"], a["lin"], a["ang"], a["r_g"], lim.max_speed, lim.max_angular_rate,
            lim.max_heave,
        )  # fmt: skip
        if not ok:
            check_divergence(self.state(), lim)

    def boat_state(self, boat_id: str) -> BoatState:
        """State of the body origin; forces by source, body frame about the CG."""
        i = self._i(boat_id)
        f = self.fleet
        f.flush()
        a = f.arrays
        x = kernel.body_state(i, a["p_g"], a["q"], a["lin"], a["ang"], a["r_g"])
        F = a["F_src"][i].tolist()
        forces = dict(zip(SOURCES, F, strict=True))
        forces["contact"] = self._contact[i].tolist()
        m = f.models[i]
        acts = {t.name: m.commands[t.name] for t in m.thrusters}
        if m.joints:
            j0 = int(a["j0"][i])
            pos = a["jt_pos"][j0 : j0 + len(m.joints)].tolist()
            acts.update(zip(m.joints, pos, strict=True))
        return BoatState(
            boat=boat_id,
            t=self.t,
            position=x[0:3],
            quaternion=a["q"][i].copy(),
            rpy=x[3:6],
            nu=x[6:12],
            velocity_world=x[12:15],
            actuators=acts,
            forces=forces,
            battery=self._entries[i].battery.as_dict() if self._entries[i].battery else None,
        )

    def marine_wrench(self) -> dict[str, np.ndarray]:
        """Every boat's marine wrench at the current state, by source (``models.boat.SOURCES``:
        (N, 6) each, body frame about the CG), as the next step will see it.  Like a step, it
        moves the motors and joints one ``dt`` towards their commands; time stands still."""
        f = self.fleet
        f.flush()
        owned = f.owned.copy()
        f.owned[:] = True  # wrench only, no integration
        try:
            self._kernel(1, False)
        finally:
            f.owned[:] = owned
        return {k: f.F_src[:, s].copy() for s, k in enumerate(SOURCES)}

    def held_current(self, boat_id: str) -> np.ndarray:
        """The water velocity (world, m/s) the physics holds at the boat's hull (the last field
        sample; zero in calm water)."""
        return self.fleet.current[self._i(boat_id)].copy()

    def submerged_volume(self, boat_id: str) -> float:
        """Submerged volume of the last step, m^3."""
        return float(self.fleet.sub_vol[self._i(boat_id)])

    def pop_events(self) -> list[dict]:
        """Collision events (one per contact episode) and field warnings since the last call."""
        out = self._events + self.space.events
        self._events, self.space.events = [], []
        return sorted(out, key=lambda e: e["t"])

    def pop_sensor_readings(self) -> list[tuple[str, str, dict]]:
        """(boat, sensor name, reading) that fell due since the last call."""
        out, self._readings = self._readings, []
        return out

    # -- reset -------------------------------------------------------------------------------
    @property
    def k(self) -> int:
        """Physics steps taken since the last ``reset``."""
        return self._k

    def reset_boat(self, boat_id: str, start: StartPose | None = None) -> None:
        """One boat back to ``start`` (default: where it was added) at rest, its actuators
        neutral and at rest, out of any contact; time and the other boats go on."""
        i = self._i(boat_id)
        e = self._entries[i]
        f = self.fleet
        f.flush()
        self.space.release(i)
        f.owned[i] = False
        for key in [k for k in self.space.episodes if k[0] == i]:
            del self.space.episodes[key]
        m = f.models[i]
        m.reset_actuators()
        ts, js = f.rows("thruster", i), f.rows("joint", i)
        f.th_thrust[ts] = 0.0
        f.th_target[ts] = [t.curve(m.commands[t.name]) for t in m.thrusters]
        f.jt_pos[js] = 0.0
        f.jt_target[js] = [m.commands[n] for n in m.joints]
        f.F_src[i] = 0.0
        f.k_origin[i] = self._k  # its clock restarts
        self._contact[i] = 0.0
        self._make_battery(e)
        if start is not None:
            e.start = start
        self.place(boat_id, e.start)

    def reset(self, seed: int | None = None) -> None:
        """Back to t = 0: every boat at its start pose, at rest, actuators neutral, events and
        contacts cleared, sensor noise re-drawn from ``seed`` (default: the world's seed)."""
        if seed is not None:
            self.seed = int(seed)
        self._k = 0
        for i in self.space.owned:
            self.space.release(i)
        self.space.episodes, self.space.events = {}, []
        self._events, self._readings = [], []
        f = self.fleet
        f.flush()
        f.owned[:] = False
        f.k_origin[:] = 0
        f.th_thrust[:] = 0.0
        f.jt_pos[:] = 0.0
        f.F_src[:] = 0.0
        self._contact[:] = 0.0
        for e in self._entries:
            m = f.models[e.index]
            m.reset_actuators()
            ts, js = f.rows("thruster", e.index), f.rows("joint", e.index)
            f.th_target[ts] = [t.curve(m.commands[t.name]) for t in m.thrusters]
            f.jt_target[js] = [m.commands[n] for n in m.joints]
            self.place(e.id, e.start)
        self.set_fields({}, 0.0)
        self._last_request = None
        self._battery_k = 0
        for e in self._entries:
            self._make_sensors(e)
            self._make_battery(e)

    def close(self) -> None:
        self.space.close()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def warm_up(fields: bool = True) -> float:
    """Compile (or load from numba's cache) the kernels a run uses; returns the seconds it took.

    The physics kernels (a world of two boats by an obstacle) and, with ``fields``, those of the
    fields: the site scenario ``scenarios/site_bridge.yaml`` (HEC-RAS mesh, VTU wind, gusts) and
    the demo (spectral waves).  The first call on a machine compiles (tens of seconds,
    ``benchmarks/bench_physics.py`` section 1); later processes load the cache in about a second.
    Call it before starting processes that should not all compile at once."""
    import time

    from wakefield.config.boat import load_boat
    from wakefield.config.scenario import Obstacle, load_scenario

    t0 = time.perf_counter()
    root = Path(__file__).resolve().parents[2]
    boat = load_boat(root / "boats" / "differential.yaml")
    pillar = Obstacle(name="p", type="cylinder", position=(0.0, 3.0, 0.0), radius=0.5)
    with World(PhysicsConfig(), [pillar]) as w:
        w.add_boat("a", boat, StartPose())
        w.add_boat("b", boat, StartPose(x=5.0))
        w.step(2)
        w.marine_wrench()
    if fields:
        from wakefield.sim.simulation import local_fields

        pts = np.array([[0.0, 0.0, -0.1], [1.0, 2.0, 1.0]])
        for name in ("site_bridge.yaml", "demo.yaml"):
            path = root / "scenarios" / name
            if path.exists():
                for f in local_fields(load_scenario(path)).values():
                    f.sample(pts, 0.0)
    return time.perf_counter() - t0
