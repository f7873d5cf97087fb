"""Lift and drag on foils: rudder, keel (water) and sail (air).

The foil sees the fluid velocity relative to its centre of effort (CE), in the body frame (FLU:
x forward, y port, z up).  The engine computes it as (seed eq. 3, generalised to 3-D)::

    v_rel = R^T v_fluid_world - (v + omega x r_CE)

Only the part of ``v_rel`` in the plane perpendicular to the span acts on the foil.  Drag is along
that flow, lift perpendicular to it (seed eq. 2, written with vectors)::

    F = 1/2 rho A |v_p| (C_L(alpha) (v_p x s) + C_D(alpha) v_p)

with ``s`` the unit span axis and ``alpha`` the angle of attack between the incoming flow and the
chord.  The seed's own coefficients (C_L ~ sin 2a, C_D ~ 1 - cos 2a; its text swaps the names) are
the post-stall flat-plate limit; below stall we use the finite-wing lifting-line slope.

Sign convention: the foil's ``angle`` (the joint named by ``joint``) turns the chord about the span
axis by the right-hand rule.  For a vertical foil (span +z) a positive angle moves the leading edge
to port and the trailing edge to starboard: for a rudder aft of the centre of gravity that yaws the
boat clockwise (to starboard).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from wakefield.config.loader import Strict
from wakefield.models.compiled import CompiledCache

_TWO_PI = 2.0 * math.pi


class FoilConfig(Strict):
    """One foil of a boat (boat file key ``foils[i]``)."""

    name: str
    kind: Literal["rudder", "keel", "sail"]
    fluid: Literal["water", "air"] | None = None  # default: air for a sail, water otherwise
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # centre of effort, body frame, m
    area: float = Field(gt=0, description="planform area, m^2")
    span_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # unit vector, body frame
    chord_axis: tuple[float, float, float] = (1.0, 0.0, 0.0)  # trailing -> leading edge, angle 0
    joint: str | None = None  # actuator that sets the foil angle (rad) about the span axis
    angle_limits_deg: tuple[float, float] = (-90.0, 90.0)
    aspect_ratio: float = Field(2.0, gt=0, description="span^2 / area (geometric)")
    cl_max: float = Field(1.3, gt=0, description="maximum lift coefficient before stall")
    stall_deg: float | None = Field(
        None, gt=0, lt=90, description="stall angle; default where the linear lift hits cl_max"
    )
    stall_width_deg: float = Field(6.0, gt=0, le=30, description="width of the stall blend")
    cd0: float = Field(0.02, ge=0, description="zero-lift (profile) drag coefficient")
    oswald: float = Field(0.9, gt=0, le=1, description="span efficiency for induced drag")
    # Scale k of the flat-plate normal force C_N = 2 k sin(a); default from the aspect ratio
    # (Hoerner's plates normal to the flow, see ``flat_plate_cd90``).
    post_stall_k: float | None = Field(None, gt=0, description="flat-plate normal-force scale")
    # [[alpha_deg, CL, CD], ...] strictly increasing alpha; overrides the built-in curve.
    table: tuple[tuple[float, float, float], ...] | None = None

    @field_validator("span_axis", "chord_axis")
    @classmethod
    def _unit(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        n = math.sqrt(sum(x * x for x in v))
        if n < 1e-9:
            raise ValueError("axis must be a non-zero vector")
        return (v[0] / n, v[1] / n, v[2] / n)

    @field_validator("table")
    @classmethod
    def _table(cls, v):
        if v is None:
            return v
        if len(v) < 2:
            raise ValueError("a foil table needs at least two rows [alpha_deg, CL, CD]")
        a = [row[0] for row in v]
        if any(b <= a_ for a_, b in zip(a, a[1:], strict=False)):
            raise ValueError("table alpha_deg must be strictly increasing")
        if a[0] < -180 or a[-1] > 180:
            raise ValueError("table alpha_deg must lie within [-180, 180]")
        if a[0] >= 0 and a[-1] < 90:
            raise ValueError("a one-sided table (alpha >= 0) must reach 90 deg")
        if a[0] < 0 and (a[0] > -90 or a[-1] < 90):
            raise ValueError("a two-sided table must cover -90..90 deg")
        return v

    @model_validator(mode="after")
    def _axes(self) -> FoilConfig:
        s, c = np.array(self.span_axis), np.array(self.chord_axis)
        if abs(float(s @ c)) > 1e-6:
            raise ValueError("chord_axis must be perpendicular to span_axis")
        lo, hi = self.angle_limits_deg
        if lo > hi:
            raise ValueError("angle_limits_deg must be [min, max]")
        return self

    @property
    def fluid_name(self) -> str:
        """The fluid the foil works in: ``air`` or ``water``."""
        return self.fluid or ("air" if self.kind == "sail" else "water")


def lift_slope(aspect_ratio: float) -> float:
    """Finite-wing lift slope dC_L/dalpha (1/rad): 2 pi AR / (AR + 2) (lifting-line estimate,
    e.g. Anderson, Fundamentals of Aerodynamics, eq. 5.69 with the Helmbold-type correction)."""
    return _TWO_PI * aspect_ratio / (aspect_ratio + 2.0)


# Drag of a rectangular flat plate normal to the flow against 1 / aspect ratio (Hoerner 1965,
# Fluid-Dynamic Drag, ch. 3, fig. 23: 1.98 for the 2-D plate, about 1.2 for AR 1..5).
_HOERNER_INV_AR = (0.0, 0.05, 0.1, 0.2, 0.5, 1.0)
_HOERNER_CD90 = (1.98, 1.50, 1.30, 1.20, 1.19, 1.18)


def flat_plate_cd90(aspect_ratio: float) -> float:
    """Drag coefficient of a flat plate of ``aspect_ratio`` normal to the flow (Hoerner)."""
    return float(np.interp(1.0 / aspect_ratio, _HOERNER_INV_AR, _HOERNER_CD90))


class _Compiled:
    """Per-foil constants, computed once, so the per-step call is a few float operations."""

    __slots__ = (
        "cfg", "a0", "stall", "width", "cl_max", "cd0", "k_ind", "k_ps", "s", "c0", "n0", "r",
        "lo", "hi", "tab_a", "tab_cl", "tab_cd", "one_sided", "full_circle", "s3", "c03", "n03",
        "area",
    )  # fmt: skip

    def __init__(self, cfg: FoilConfig) -> None:
        self.cfg = cfg
        self.a0 = lift_slope(cfg.aspect_ratio)
        self.cl_max = cfg.cl_max
        stall = math.radians(cfg.stall_deg) if cfg.stall_deg else cfg.cl_max / self.a0
        self.stall = min(stall, math.radians(80.0))
        self.width = math.radians(cfg.stall_width_deg)
        self.cd0 = cfg.cd0
        self.k_ind = 1.0 / (math.pi * cfg.oswald * cfg.aspect_ratio)
        k = cfg.post_stall_k
        self.k_ps = 0.5 * flat_plate_cd90(cfg.aspect_ratio) if k is None else k
        s = np.array(cfg.span_axis)
        c0 = np.array(cfg.chord_axis)
        self.s = s
        self.c0 = c0
        self.n0 = np.cross(s, c0)
        self.r = np.array(cfg.position)
        self.s3 = tuple(float(x) for x in s)
        self.c03 = tuple(float(x) for x in c0)
        self.n03 = tuple(float(x) for x in self.n0)
        self.area = float(cfg.area)
        self.lo, self.hi = (math.radians(x) for x in cfg.angle_limits_deg)
        if cfg.table is not None:
            t = np.array(cfg.table, dtype=float)
            self.tab_a, self.tab_cl, self.tab_cd = (
                np.radians(t[:, 0]),
                t[:, 1].copy(),
                t[:, 2].copy(),
            )
            self.one_sided = bool(t[0, 0] >= 0.0)
            self.full_circle = bool(t[-1, 0] >= 179.999)
        else:
            self.tab_a = self.tab_cl = self.tab_cd = None
            self.one_sided = self.full_circle = False

    def coefficients(self, alpha: float) -> tuple[float, float]:
        # alpha wrapped to (-pi, pi]
        a = math.remainder(alpha, _TWO_PI)
        if self.tab_a is not None:
            return self._table(a)
        # A symmetric foil's coefficients repeat every pi (reverse flow over the trailing edge):
        # reduce to b in [-pi/2, pi/2].
        b = a
        if b > 0.5 * math.pi:
            b -= math.pi
        elif b < -0.5 * math.pi:
            b += math.pi
        # Attached flow: linear lift up to cl_max, lifting-line induced drag.
        cl_att = max(-self.cl_max, min(self.cl_max, self.a0 * b))
        cd_att = self.cd0 + self.k_ind * cl_att * cl_att
        # Separated flow: flat-plate normal force C_N = 2 k sin(b) (Hoerner, Fluid-Dynamic Drag,
        # ch. 3), i.e. C_L = 2 k sin b cos b, C_D = 2 k sin^2 b + C_D0 (the seed's sin 2a and
        # 1 - cos 2a forms); 2 k = C_D at 90 deg, 1.98 for a 2-D plate, ~1.2 for AR <= 5.
        sb, cb = math.sin(b), math.cos(b)
        cl_sep = 2.0 * self.k_ps * sb * cb
        cd_sep = 2.0 * self.k_ps * sb * sb + self.cd0
        # Smooth blend around the stall angle (logistic weight, as in Beard & McLain, Small
        # Unmanned Aircraft, 2012, eq. 4.10), so the force stays continuous for the integrator.
        # The weight is ~2 % at the stall angle and ~98 % one stall width past it.
        x = (abs(b) - self.stall - 0.5 * self.width) / (0.125 * self.width)
        if x > 40.0:
            w = 1.0
        elif x < -40.0:
            w = 0.0
        else:
            w = 1.0 / (1.0 + math.exp(-x))
        return (1.0 - w) * cl_att + w * cl_sep, (1.0 - w) * cd_att + w * cd_sep

    def _table(self, a: float) -> tuple[float, float]:
        sign = 1.0
        if not self.full_circle:
            if a > 0.5 * math.pi and self.tab_a[-1] < math.pi - 1e-9:
                a -= math.pi
            elif a < -0.5 * math.pi:
                a += math.pi
        if self.one_sided and a < 0.0:
            a, sign = -a, -1.0
        cl = float(np.interp(a, self.tab_a, self.tab_cl))
        cd = float(np.interp(a, self.tab_a, self.tab_cd))
        return sign * cl, cd

    def force(self, v: np.ndarray, angle: float, rho: float) -> np.ndarray:
        angle = min(self.hi, max(self.lo, float(angle)))
        s0, s1, s2 = self.s3
        # flow in the plane perpendicular to the span
        vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
        vs = vx * s0 + vy * s1 + vz * s2
        px, py, pz = vx - vs * s0, vy - vs * s1, vz - vs * s2
        speed2 = px * px + py * py + pz * pz
        if speed2 < 1e-18:
            return np.zeros(3)
        speed = math.sqrt(speed2)
        # chord c turned by `angle` about the span (Rodrigues; c0 is perpendicular to s) and the
        # in-plane normal n = s x c
        ca, sa = math.cos(angle), math.sin(angle)
        c0x, c0y, c0z = self.c03
        n0x, n0y, n0z = self.n03
        cx, cy, cz = c0x * ca + n0x * sa, c0y * ca + n0y * sa, c0z * ca + n0z * sa
        nx, ny, nz = n0x * ca - c0x * sa, n0y * ca - c0y * sa, n0z * ca - c0z * sa
        # alpha: angle from the head-on flow direction (-c) to the flow, positive about s
        cos_a = -(px * cx + py * cy + pz * cz)
        sin_a = px * nx + py * ny + pz * nz
        cl, cd = self.coefficients(math.atan2(sin_a, cos_a))
        # F = 1/2 rho A |v_p| (C_L v_p x s + C_D v_p)   (seed eq. 2 as vectors)
        k = 0.5 * rho * self.area * speed
        lx, ly, lz = py * s2 - pz * s1, pz * s0 - px * s2, px * s1 - py * s0
        return np.array((k * (cl * lx + cd * px), k * (cl * ly + cd * py), k * (cl * lz + cd * pz)))


_compiled: CompiledCache[_Compiled] = CompiledCache(_Compiled)


def lift_drag_coefficients(cfg: FoilConfig, alpha: float) -> tuple[float, float]:
    """Lift and drag coefficients (C_L, C_D) at angle of attack ``alpha`` (rad).

    Built-in curve (symmetric section, period pi): C_L = a0 alpha (a0 = 2 pi AR / (AR + 2)),
    limited to ``cl_max``, with induced drag C_D = C_D0 + C_L^2 / (pi e AR); past ``stall_deg``
    a smooth blend to the flat plate C_L = 2 k sin a cos a, C_D = 2 k sin^2 a + C_D0.  A ``table``
    replaces the curve (linear interpolation; a table starting at 0 deg is mirrored: C_L odd,
    C_D even; a table not reaching 180 deg is repeated every 180 deg).
    """
    return _compiled(cfg).coefficients(float(alpha))


def angle_of_attack(cfg: FoilConfig, v_rel_body: np.ndarray, angle: float) -> float:
    """Angle of attack (rad) of the flow ``v_rel_body`` on the foil set at ``angle`` (rad)."""
    comp = _compiled(cfg)
    angle = min(comp.hi, max(comp.lo, float(angle)))
    v = np.asarray(v_rel_body, dtype=float)
    p = v - (v @ comp.s) * comp.s
    c = comp.c0 * math.cos(angle) + comp.n0 * math.sin(angle)
    n = np.cross(comp.s, c)
    return math.atan2(float(p @ n), float(-(p @ c)))


def foil_force(cfg: FoilConfig, v_rel_body: np.ndarray, angle: float, rho: float) -> np.ndarray:
    """Force (3,) on the foil, body frame (N).

    ``v_rel_body``: fluid velocity relative to the foil's centre of effort, body frame (m/s);
    ``angle``: foil angle about the span axis (rad, clipped to ``angle_limits_deg``);
    ``rho``: fluid density (kg/m^3).  Zero when the in-plane relative speed is zero.
    """
    return _compiled(cfg).force(v_rel_body, angle, rho)


def foil_wrench(cfg: FoilConfig, v_rel_body: np.ndarray, angle: float, rho: float) -> np.ndarray:
    """Wrench (6,) [X, Y, Z, K, M, N] about the body origin, body frame: the foil force applied at
    its centre of effort (moment r_CE x F)."""
    comp = _compiled(cfg)
    f = comp.force(v_rel_body, angle, rho)
    r = comp.r
    out = np.empty(6)
    out[:3] = f
    out[3] = r[1] * f[2] - r[2] * f[1]
    out[4] = r[2] * f[0] - r[0] * f[2]
    out[5] = r[0] * f[1] - r[1] * f[0]
    return out


def best_trim_angle(
    cfg: FoilConfig,
    v_rel_body: np.ndarray,
    rho: float,
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0),
    step_deg: float = 1.0,
) -> float:
    """Foil angle (rad) within the limits that maximises the force along ``direction`` (body
    frame): the sail trim that gives the most drive.  A grid search every 5 deg over the limits,
    refined every ``step_deg`` within 5 deg of the best coarse angle.  Where no angle drives (head
    to wind) the least drag wins: the foil lines up with the flow (luffs); equal drives go to the
    smallest angle, and without flow the foil stays at 0."""
    comp = _compiled(cfg)
    v = np.asarray(v_rel_body, dtype=float)
    lo, hi = comp.lo, comp.hi
    if float(v @ v) < 1e-12:  # no flow: leave the foil at its neutral angle
        return min(hi, max(lo, 0.0))
    dx, dy, dz = (float(x) for x in direction)

    def drive(a: float) -> float:
        f = comp.force(v, a, rho)
        return float(f[0]) * dx + float(f[1]) * dy + float(f[2]) * dz

    def argmax(cands: list[float]) -> float:
        # ties (a symmetric flow, e.g. head to wind) go to the smallest |angle|
        cands = sorted(set(cands), key=abs)
        best, best_f = cands[0], drive(cands[0])
        for a in cands[1:]:
            f = drive(a)
            if f > best_f + 1e-12:
                best, best_f = a, f
        return best

    coarse = math.radians(5.0)
    n = max(2, int(math.ceil((hi - lo) / coarse)) + 1)
    grid = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    if lo < 0.0 < hi:
        grid.append(0.0)
    best = argmax(grid)
    fine = math.radians(step_deg)
    m = int(math.ceil(coarse / fine))
    return float(argmax([min(hi, max(lo, best + fine * j)) for j in range(-m, m + 1)]))
