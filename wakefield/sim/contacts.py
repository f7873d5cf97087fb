"""pybullet for what it is for: contacts, impacts and ray casts.

The world's static obstacles live in one pybullet world (DIRECT mode, gravity off, the physics
step).  A boat is a pybullet rigid body only while it is within reach of an obstacle or of
another boat of its episode: the world then hands it over (``own``), pybullet integrates it with
the wrench the kernel computes and resolves its contacts, and gives it back (``release``) once it
is clear.  Owned boats of different episodes never touch (a pairwise filter, set when both are
owned).

Rays are cast in a second pybullet world that holds the obstacles and one static *ray proxy* per
boat (its hull box): a laser scan places the proxies of the boats it may see at their poses, so
the contact world never carries bodies that are not being integrated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
import pybullet as p

from wakefield.config.scenario import Obstacle
from wakefield.models.rigid_body import rpy_to_quat
from wakefield.sim.kernel import _rot

# A contact pair that is apart for this long ends its episode (merges the bounces of one impact).
EPISODE_GAP_S = 0.05
# A contact that lasts this long (a boat pressed against a wall) is reported while it goes on.
EPISODE_MAX_S = 1.0
_PARK = (0.0, 0.0, -1.0e4)  # where a proxy waits out of every ray's reach
# m added to the boxes of the ray cull: obstacles' pybullet boxes (which hold its 0.04 m margin)
# and the boats' hull boxes (their exact extents)
_AABB_MARGIN = 0.1
_RAY_MARGIN = 0.05


@dataclass
class _Episode:
    t: float
    position: list[float]
    normal_speed: float
    impulse: float = 0.0
    last: float = 0.0
    reported: bool = False


@dataclass(frozen=True)
class HullShape:
    """A boat's collision box and its mass properties (about the CG)."""

    half: tuple[float, float, float]  # half extents, m
    centre: tuple[float, float, float]  # box centre from the CG, body, m
    mass: float
    inertia: tuple[float, float, float]
    restitution: float
    friction: float


class ContactSpace:
    """The pybullet world of one ``World`` (see the module docstring)."""

    def __init__(self, dt: float, obstacles: Sequence[Obstacle] = ()) -> None:
        self.dt = float(dt)
        self.c = p.connect(p.DIRECT)  # contacts
        self.rc = p.connect(p.DIRECT)  # rays
        c = self.c
        p.setGravity(0.0, 0.0, 0.0, physicsClientId=c)  # the model applies the weight itself
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt, numSubSteps=0, deterministicOverlappingPairs=1,
            physicsClientId=c,
        )  # fmt: skip
        self.obstacles: dict[int, str] = {}
        for ob in obstacles:
            self.obstacles[self._add_obstacle(ob, self.c)] = ob.name
            self._add_obstacle(ob, self.rc)
        # the obstacles' boxes in the ray world, for the cull of ``cast_rays``
        rc = self.rc
        bodies = [p.getBodyUniqueId(k, physicsClientId=rc) for k in range(p.getNumBodies(rc))]
        boxes = [p.getAABB(b, physicsClientId=rc) for b in bodies]
        self._ob_lo = np.array([b[0] for b in boxes], float).reshape(-1, 3) - _AABB_MARGIN
        self._ob_hi = np.array([b[1] for b in boxes], float).reshape(-1, 3) + _AABB_MARGIN
        self._placed: set[int] = set()  # proxies standing at a boat's pose
        self._half = np.zeros((0, 3))  # per boat: its box's half extents and centre (from CG)
        self._centre = np.zeros((0, 3))
        self.shapes: list[HullShape] = []
        self.groups: list[int] = []
        self.names: list[str] = []
        self.proxies: list[int] = []
        self.body_of: dict[int, int] = {}  # boat index -> dynamic body while owned
        self.boat_of: dict[int, int] = {}  # dynamic body -> boat index
        self._shape_ids: dict[tuple[HullShape, int], int] = {}
        self.episodes: dict[tuple[int, str], _Episode] = {}
        self.events: list[dict] = []

    # -- set-up ------------------------------------------------------------------------------
    @staticmethod
    def _add_obstacle(ob: Obstacle, c: int) -> int:
        if ob.type == "cylinder":
            shape = p.createCollisionShape(
                p.GEOM_CYLINDER, radius=ob.radius, height=ob.height, physicsClientId=c
            )
        else:
            shape = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=[0.5 * s for s in ob.size], physicsClientId=c
            )
        q = rpy_to_quat(0.0, 0.0, math.radians(ob.yaw_deg))
        body = p.createMultiBody(
            0.0, shape, -1, list(ob.position), list(q), useMaximalCoordinates=True,
            physicsClientId=c,
        )  # fmt: skip
        p.changeDynamics(body, -1, restitution=0.5, lateralFriction=0.5, physicsClientId=c)
        return body

    def _shape(self, hs: HullShape, c: int) -> int:
        sid = self._shape_ids.get((hs, c))
        if sid is None:
            sid = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=list(hs.half), collisionFramePosition=list(hs.centre),
                physicsClientId=c,
            )  # fmt: skip
            self._shape_ids[(hs, c)] = sid
        return sid

    def add_boat(self, name: str, hs: HullShape, group: int) -> int:
        """Register boat number ``len(self.shapes)``: its shape and a parked ray proxy."""
        i = len(self.shapes)
        self.shapes.append(hs)
        self.groups.append(int(group))
        self.names.append(name)
        proxy = p.createMultiBody(
            0.0, self._shape(hs, self.rc), -1, list(_PARK), [0.0, 0.0, 0.0, 1.0],
            useMaximalCoordinates=True, physicsClientId=self.rc,
        )  # fmt: skip
        self.proxies.append(proxy)
        self._half = np.concatenate([self._half, [hs.half]])
        self._centre = np.concatenate([self._centre, [hs.centre]])
        return i

    # -- hand-over ---------------------------------------------------------------------------
    def own(self, i: int, p_g: np.ndarray, q: np.ndarray, lin: np.ndarray, ang: np.ndarray):
        """Make boat ``i`` a pybullet rigid body at this state."""
        if i in self.body_of:
            return
        c, hs = self.c, self.shapes[i]
        body = p.createMultiBody(
            hs.mass, self._shape(hs, c), -1, list(p_g), list(q), useMaximalCoordinates=True,
            physicsClientId=c,
        )  # fmt: skip
        # (mass must be passed with the inertia: pybullet 3.2.7 otherwise corrupts the inverse
        # mass of a maximal-coordinates body)
        p.changeDynamics(
            body, -1, mass=hs.mass, localInertiaDiagonal=list(hs.inertia), linearDamping=0.0,
            angularDamping=0.0, restitution=hs.restitution, lateralFriction=hs.friction,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            ccdSweptSphereRadius=0.25 * min(hs.half), physicsClientId=c,
        )  # fmt: skip
        p.resetBaseVelocity(body, list(lin), list(ang), physicsClientId=c)
        g = self.groups[i]
        for j, other in self.body_of.items():
            if self.groups[j] != g:  # boats of other episodes pass through each other
                p.setCollisionFilterPair(body, other, -1, -1, 0, physicsClientId=c)
        self.body_of[i] = body
        self.boat_of[body] = i

    def release(self, i: int) -> None:
        """Boat ``i`` is clear: remove its rigid body (the kernel integrates it again)."""
        body = self.body_of.pop(i, None)
        if body is not None:
            p.removeBody(body, physicsClientId=self.c)
            self.boat_of.pop(body, None)

    @property
    def owned(self) -> list[int]:
        return list(self.body_of)

    # -- stepping ----------------------------------------------------------------------------
    def step(
        self,
        applied: np.ndarray,
        p_g: np.ndarray,
        q: np.ndarray,
        lin: np.ndarray,
        ang: np.ndarray,
        lin_prev: np.ndarray,
        ang_prev: np.ndarray,
    ) -> None:
        """Apply the kernel's wrench to every owned boat, step pybullet once, read them back."""
        c, WF = self.c, p.WORLD_FRAME
        force, torque = p.applyExternalForce, p.applyExternalTorque
        for i, body in self.body_of.items():
            force(body, -1, applied[i, :3].tolist(), p_g[i].tolist(), WF, physicsClientId=c)
            torque(body, -1, applied[i, 3:].tolist(), WF, physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
        getpose, getvel = p.getBasePositionAndOrientation, p.getBaseVelocity
        for i, body in self.body_of.items():
            lin_prev[i], ang_prev[i] = lin[i], ang[i]
            pos, orn = getpose(body, physicsClientId=c)
            lv, av = getvel(body, physicsClientId=c)
            p_g[i], q[i], lin[i], ang[i] = pos, orn, lv, av

    def contacts(
        self,
        t: float,
        p_g: np.ndarray,
        R: np.ndarray,
        lin_prev: np.ndarray,
        ang_prev: np.ndarray,
        K_inv: np.ndarray,
        contact: np.ndarray,
    ) -> set[int]:
        """Read the step's contact points: ``contact[i]`` (body frame, about the CG) for every
        boat touching something, collision events into ``events``; returns the boats in
        contact.  pybullet's contact acts on M_RB alone; it is reported as the force that gives
        the same acceleration in the full model, (M_RB + M_A) M_RB^-1 f (so a boat held
        against a wall by its thrust reports the thrust)."""
        touching: set[int] = set()
        seen: set[tuple[int, str]] = set()
        for cp in p.getContactPoints(physicsClientId=self.c):
            a, bb = cp[1], cp[2]
            fn = cp[9]
            if fn <= 0.0 and cp[8] > 0.0:
                continue
            for me, other, sign, pos in ((a, bb, 1.0, cp[5]), (bb, a, -1.0, cp[6])):
                i = self.boat_of.get(me)
                if i is None or self.body_of.get(i) != me:
                    continue
                touching.add(i)
                j = self.boat_of.get(other)
                oname = self.obstacles.get(other) or (
                    self.names[j] if j is not None else f"body{other}"
                )
                n = sign * np.asarray(cp[7])  # contact normal pushing on `me`
                f = fn * n + sign * (cp[10] * np.asarray(cp[11]) + cp[12] * np.asarray(cp[13]))
                r = np.asarray(pos) - p_g[i]
                wr = np.concatenate([f, np.cross(r, f)])
                wb = np.concatenate([wr[:3] @ R[i], wr[3:] @ R[i]])
                contact[i] += K_inv[i] @ wb
                key = (i, oname)
                ep = self.episodes.get(key)
                if ep is None:
                    vpt = lin_prev[i] + np.cross(ang_prev[i], r)  # velocity before the impact
                    ep = _Episode(t, [float(x) for x in pos], float(max(0.0, -vpt @ n)), last=t)
                    self.episodes[key] = ep
                if key not in seen:
                    ep.last = t
                seen.add(key)
                ep.impulse += fn * self.dt
        self.close_episodes(t)
        return touching

    def close_episodes(self, t: float) -> None:
        for key, ep in list(self.episodes.items()):
            if t - ep.last >= EPISODE_GAP_S:
                if not ep.reported:
                    self.events.append(self._event(key, ep))
                del self.episodes[key]
            elif not ep.reported and t - ep.t >= EPISODE_MAX_S:
                ev = self._event(key, ep)
                ev["ongoing"] = True
                self.events.append(ev)
                ep.reported = True

    def _event(self, key: tuple[int, str], ep: _Episode) -> dict:
        return {
            "t": ep.t,
            "type": "collision",
            "boat": self.names[key[0]],
            "obstacle": key[1],
            "position": ep.position,
            "impulse": ep.impulse,
            "normal_speed": ep.normal_speed,
        }

    # -- rays --------------------------------------------------------------------------------
    def place_proxies(self, idx: Sequence[int], p_g: np.ndarray, q: np.ndarray) -> None:
        """Put the ray proxies of boats ``idx`` at their poses (the others stay where they
        were last placed: call with every boat a ray may meet)."""
        for i in idx:
            p.resetBasePositionAndOrientation(
                self.proxies[i], p_g[i].tolist(), q[i].tolist(), physicsClientId=self.rc
            )

    def park_proxies(self, idx: Sequence[int]) -> None:
        for i in idx:
            p.resetBasePositionAndOrientation(
                self.proxies[i], list(_PARK), [0.0, 0.0, 0.0, 1.0], physicsClientId=self.rc
            )

    def cast_rays(
        self, starts: np.ndarray, ends: np.ndarray, i: int, reach: float, p_g: np.ndarray,
        q: np.ndarray, radius: np.ndarray, group: np.ndarray,
    ) -> np.ndarray:  # fmt: skip
        """Hit fractions (K,) of boat ``i``'s rays against the obstacles and the boats of its
        episode within ``reach`` (plus the bounding radii) of it, their proxies at their poses
        (``p_g``, ``q``, ``radius``, ``group``: the fleet's arrays); every other proxy is parked.
        When no ray meets the hull box of one of those boats or the axis-aligned box of an
        obstacle (each widened by a margin) nothing can be hit and pybullet is not asked: all
        fractions are 1."""
        near = near_boats(i, reach, p_g, radius, group)
        if not (
            segments_meet_hulls(starts, ends, near, p_g, q, self._half, self._centre, _RAY_MARGIN)
            or segments_meet_boxes(starts, ends, self._ob_lo, self._ob_hi)
        ):
            return np.ones(len(starts))
        wanted = {int(j) for j in near}
        self.park_proxies(sorted(self._placed - wanted))
        self.place_proxies(sorted(wanted), p_g, q)
        self._placed = wanted
        return self.ray_fractions(starts, ends)

    def ray_fractions(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Hit fractions (K,) of rays against the obstacles and the placed proxies (pybullet
        ``rayTestBatch``)."""
        out = np.ones(len(starts))
        maxb = p.MAX_RAY_INTERSECTION_BATCH_SIZE
        for i in range(0, len(starts), maxb):
            res = p.rayTestBatch(
                starts[i : i + maxb].tolist(), ends[i : i + maxb].tolist(), physicsClientId=self.rc
            )
            out[i : i + len(res)] = [r[2] if r[0] >= 0 else 1.0 for r in res]
        return out

    def close(self) -> None:
        for name in ("c", "rc"):
            c = getattr(self, name)
            if c is not None and c >= 0:
                try:
                    p.disconnect(physicsClientId=c)
                finally:
                    setattr(self, name, -1)


@numba.njit(cache=True)
def segments_meet_boxes(starts, ends, lo, hi):  # pragma: no cover - compiled
    """True if any segment ``starts[k] -> ends[k]`` (K, 3) meets any axis-aligned box
    ``[lo[b], hi[b]]`` (B, 3) (slab test)."""
    for b in range(lo.shape[0]):
        for k in range(starts.shape[0]):
            t0 = 0.0
            t1 = 1.0
            for c in range(3):
                s = starts[k, c]
                d = ends[k, c] - s
                if d == 0.0:
                    if s < lo[b, c] or s > hi[b, c]:
                        t0 = 2.0
                        break
                    continue
                ta = (lo[b, c] - s) / d
                tb = (hi[b, c] - s) / d
                if ta > tb:
                    ta, tb = tb, ta
                t0 = max(t0, ta)
                t1 = min(t1, tb)
                if t0 > t1:
                    break
            if t0 <= t1:
                return True
    return False


@numba.njit(cache=True)
def near_boats(i, reach, p_g, radius, group):  # pragma: no cover - compiled
    """The boats of boat ``i``'s group within ``reach + 2 radius + radius[i]`` of it."""
    near = np.empty(p_g.shape[0], dtype=np.int64)
    m = 0
    for j in range(p_g.shape[0]):
        if group[j] != group[i]:
            continue
        d2 = 0.0
        for c in range(3):
            d2 += (p_g[j, c] - p_g[i, c]) ** 2
        if math.sqrt(d2) <= reach + 2.0 * radius[j] + radius[i]:
            near[m] = j
            m += 1
    return near[:m]


@numba.njit(cache=True)
def segments_meet_hulls(starts, ends, near, p_g, q, half, centre, margin):  # pragma: no cover
    """True if any segment meets the hull box of one of the boats ``near`` at its pose (the
    segment taken into the box's frame, then the slab test against the half extents widened by
    ``margin``)."""
    lo = np.empty((1, 3))
    hi = np.empty((1, 3))
    s_b = np.empty((starts.shape[0], 3))
    e_b = np.empty((starts.shape[0], 3))
    R = np.empty((3, 3))
    c_w = np.empty(3)
    for j in near:
        _rot(q[j], R)
        for a in range(3):
            c_w[a] = (
                p_g[j, a] + R[a, 0] * centre[j, 0] + R[a, 1] * centre[j, 1] + R[a, 2] * centre[j, 2]
            )
            lo[0, a] = -half[j, a] - margin
            hi[0, a] = half[j, a] + margin
        for k in range(starts.shape[0]):  # R^T (p - c): world -> box frame
            for a in range(3):
                s_b[k, a] = (
                    R[0, a] * (starts[k, 0] - c_w[0])
                    + R[1, a] * (starts[k, 1] - c_w[1])
                    + R[2, a] * (starts[k, 2] - c_w[2])
                )
                e_b[k, a] = (
                    R[0, a] * (ends[k, 0] - c_w[0])
                    + R[1, a] * (ends[k, 1] - c_w[1])
                    + R[2, a] * (ends[k, 2] - c_w[2])
                )
        if segments_meet_boxes(s_b, e_b, lo, hi):
            return True
    return False
