"""Propellers and fans: PWM -> thrust tables, dead band, reverse asymmetry, first-order motor lag,
mounting position and direction (azimuth and tilt, optional azimuth joint), and emergence.

Thrust of one thruster (body frame, N)::

    T_cmd = table(pwm)                      measured curve, linear interpolation (np.interp)
          = 0                               inside the dead band |pwm - neutral| <= deadband
          = -k_rev table(2 neutral - pwm)   below neutral, when the table has no reverse points
    T' = (T_cmd - T) / tau                  motor lag, integrated exactly over one step
    F  = T * e(immersion) * d(azimuth + joint, tilt)

With ``zero_thrust_speed`` V_0 the table is the bollard pull and the thrust falls with the
advance speed V_a (the inflow along the thrust line, relative to the water or, for a fan, the
air), from K_T = K_T0 (1 - J/J_0), J = V_a / (n D) and n proportional to sqrt(|T_table|)
(Fossen 2021 §9.1)::

    T = T_table (1 - V_a / V_0 sqrt(T_max / |T_table|))   clipped at 0, V_a in the thrust's sense

(V_0 = n_max D J_0: the speed at which full throttle would give no thrust; T_max the table's
largest |thrust|.)  Against the thrust's sense (reversing while moving ahead) the table holds.

``e`` is 1 for a propeller well under the local wave surface and 0 once its centre is a radius
above it (linear in between); a fan (``medium: air``) is the other way round.  When the measured
table is the horizontal thrust of a tilted propeller (``table_is_horizontal``) the axial thrust is
table / cos(tilt), so the tilt adds a vertical component and keeps the measured horizontal thrust.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


class ThrustCurve:
    """PWM (us) -> axial thrust (N) of one thruster."""

    def __init__(
        self,
        table: Sequence[Sequence[float]],
        *,
        neutral: float = 1500.0,
        deadband: float = 0.0,
        reverse_ratio: float = 1.0,
        pwm_limits: tuple[float, float] = (1000.0, 2000.0),
        scale: float = 1.0,
    ) -> None:
        t = np.asarray(table, dtype=float)
        if t.ndim != 2 or t.shape[1] != 2 or len(t) < 2:
            raise ValueError("a thrust table needs at least two rows [pwm_us, thrust_N]")
        if np.any(np.diff(t[:, 0]) <= 0):
            raise ValueError("thrust table PWM values must be strictly increasing")
        self.pwm = t[:, 0]
        self.thrust = t[:, 1] * scale
        self.neutral = float(neutral)
        self.deadband = float(deadband)
        self.reverse_ratio = float(reverse_ratio)
        self.lo, self.hi = float(pwm_limits[0]), float(pwm_limits[1])
        self.has_reverse = bool(self.pwm[0] < self.neutral)
        self._last: tuple[float, float] = (math.nan, 0.0)

    def __call__(self, pwm: float) -> float:
        if pwm == self._last[0]:  # commands change at the control rate, not every step
            return self._last[1]
        out = self._eval(pwm)
        self._last = (pwm, out)
        return out

    def _eval(self, pwm: float) -> float:
        p = min(self.hi, max(self.lo, float(pwm)))
        if abs(p - self.neutral) <= self.deadband:
            return 0.0
        if p < self.neutral and not self.has_reverse:
            # forward/reverse asymmetry: the reverse branch is the mirrored forward curve scaled
            return -self.reverse_ratio * float(
                np.interp(2.0 * self.neutral - p, self.pwm, self.thrust)
            )
        return float(np.interp(p, self.pwm, self.thrust))


class Thruster:
    """One thruster of a boat (built from ``wakefield.config.boat.ThrusterConfig``)."""

    def __init__(self, cfg: Any, r_g: np.ndarray) -> None:
        self.name: str = cfg.name
        self.medium: str = cfg.medium
        tilt = math.radians(cfg.tilt_deg)
        scale = 1.0 / math.cos(tilt) if cfg.table_is_horizontal else 1.0
        self.curve = ThrustCurve(
            cfg.table,
            neutral=cfg.neutral_us,
            deadband=cfg.deadband_us,
            reverse_ratio=cfg.reverse_ratio,
            pwm_limits=tuple(cfg.pwm_limits),
            scale=scale,
        )
        self.neutral = float(cfg.neutral_us)
        self.position = np.asarray(cfg.position, dtype=float)  # body, from the body origin
        self.r = self.position - r_g  # lever arm about the CG
        self.r_list = tuple(float(x) for x in self.r)
        self.wrench_key: tuple[float, float] = (math.nan, math.nan)  # cache of the engine
        self.wrench = np.zeros(6)
        self.yaw = math.radians(cfg.yaw_deg)
        self.tilt = tilt
        self.joint: str | None = cfg.azimuth_joint
        self.tau = float(cfg.time_constant)
        self.radius = float(cfg.radius)
        self.thrust = 0.0  # current (lagged) axial thrust at zero advance speed, N
        self.v0 = cfg.zero_thrust_speed
        self.t_max = float(np.max(np.abs(self.curve.thrust))) if self.v0 else 0.0
        self._alpha = 1.0
        self._dt = -1.0
        self._dir_cache: tuple[float, np.ndarray] = (math.nan, np.zeros(3))

    def direction(self, joint_angle: float = 0.0) -> np.ndarray:
        """Unit thrust direction, body frame: azimuth (CCW about body z) then tilt up."""
        if joint_angle == self._dir_cache[0]:
            return self._dir_cache[1]
        d = self._direction(joint_angle)
        self._dir_cache = (joint_angle, d)
        return d

    def _direction(self, joint_angle: float) -> np.ndarray:
        a = self.yaw + joint_angle
        ct = math.cos(self.tilt)
        return np.array([ct * math.cos(a), ct * math.sin(a), math.sin(self.tilt)])

    def immersion_factor(self, immersion: float) -> float:
        """Share of the thrust kept at ``immersion`` = local surface elevation - centre height."""
        e = min(1.0, max(0.0, 0.5 + immersion / (2.0 * self.radius)))
        return e if self.medium == "water" else 1.0 - e

    def update(self, pwm: float, dt: float) -> float:
        """Advance the motor lag by ``dt`` at command ``pwm``; returns the axial thrust (N)."""
        target = self.curve(pwm)
        if self.tau <= 0.0:
            self.thrust = target
        else:
            if dt != self._dt:
                self._alpha = 1.0 - math.exp(-dt / self.tau)
                self._dt = dt
            self.thrust += (target - self.thrust) * self._alpha
        return self.thrust

    def advance_factor(self, v_a: float) -> float:
        """Share of the bollard thrust left at advance speed ``v_a`` (m/s, along the thrust
        direction: positive when the thruster moves the way it pushes)."""
        T = self.thrust
        if self.v0 is None or T == 0.0 or v_a * T <= 0.0:
            return 1.0
        return max(0.0, 1.0 - abs(v_a) / self.v0 * math.sqrt(self.t_max / abs(T)))

    def force(self, joint_angle: float, immersion: float) -> np.ndarray:
        """Body-frame force (3,) of the current thrust."""
        return self.thrust * self.immersion_factor(immersion) * self.direction(joint_angle)
