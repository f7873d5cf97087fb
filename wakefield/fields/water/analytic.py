"""Analytic water currents: uniform, channel flow, vortex, tidal oscillation, turbulence.

All are depth-averaged horizontal currents (velocity z = 0), functions of (x, y, t) only.  Each
is a ``Field`` of kind ``water``; several are superposed with ``SumField``.
"""

from __future__ import annotations

import numpy as np

from wakefield.fields.base import Field, FieldInfo, check_points


def _sample(n: int, uv: np.ndarray, depth: float | None, inside: np.ndarray | None = None):
    vel = np.zeros((n, 3))
    vel[:, :2] = uv
    return {
        "velocity": vel,
        "depth": np.full(n, np.inf if depth is None else float(depth)),
        "inside": np.ones(n, dtype=bool) if inside is None else inside,
    }


def _unit(direction_deg: float) -> np.ndarray:
    a = np.radians(direction_deg)
    return np.array([np.cos(a), np.sin(a)])


class UniformCurrent:
    """The same current everywhere: ``velocity`` [vx, vy] (m/s, world frame)."""

    kind = "water"

    def __init__(self, velocity: tuple[float, float], depth: float | None = None) -> None:
        self.velocity = np.asarray(velocity, dtype=np.float64)
        self.depth = depth

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        n = check_points(points).shape[0]
        return _sample(n, self.velocity[None, :], self.depth)

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="water",
            description=f"uniform current {self.velocity.tolist()} m/s",
            units={"velocity": "m/s", "depth": "m"},
            extra={"type": "uniform", "velocity": self.velocity.tolist(), "depth": self.depth},
        )


class ChannelCurrent:
    """Flow along a straight channel, fastest on its axis and zero at the banks.

    The axis passes through ``point`` in direction ``direction_deg`` (counter-clockwise from east;
    the flow goes that way); ``width`` is bank to bank.  With s the signed distance from the axis
    and d = W/2 - |s| the distance from the nearer bank, the speed is

    * ``power``: u = U_max (d / (W/2))**(1/n), the open-channel power law (n = 7 is the classic
      one-seventh law, Chow 1959 "Open-Channel Hydraulics" sec. 8-3) applied across the channel;
    * ``parabolic``: u = U_max (1 - (2 s / W)**2) (laminar, Poiseuille-like profile).

    Outside the banks: no current, ``inside`` False, depth 0 (the banks are land).
    """

    kind = "water"

    def __init__(
        self,
        *,
        point: tuple[float, float],
        direction_deg: float,
        width: float,
        max_speed: float,
        profile: str = "power",
        exponent: float = 7.0,
        depth: float | None = None,
    ) -> None:
        self.point = np.asarray(point, dtype=np.float64)
        self.direction_deg = float(direction_deg)
        self.e = _unit(direction_deg)
        self.width = float(width)
        self.max_speed = float(max_speed)
        self.profile = profile
        self.exponent = float(exponent)
        self.depth = depth

    def speed(self, s: np.ndarray) -> np.ndarray:
        """Speed at signed cross-channel distance ``s`` from the axis (m)."""
        half = 0.5 * self.width
        d = np.clip(half - np.abs(s), 0.0, half)
        if self.profile == "parabolic":
            return self.max_speed * (1.0 - (np.minimum(np.abs(s), half) / half) ** 2)
        return self.max_speed * (d / half) ** (1.0 / self.exponent)

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        r = pts[:, :2] - self.point
        s = r[:, 0] * -self.e[1] + r[:, 1] * self.e[0]  # left of the flow direction is positive
        inside = np.abs(s) <= 0.5 * self.width
        u = np.where(inside, self.speed(s), 0.0)
        out = _sample(pts.shape[0], u[:, None] * self.e[None, :], self.depth, inside)
        out["depth"] = np.where(inside, out["depth"], 0.0)
        return out

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="water",
            description=f"channel flow {self.max_speed} m/s max, {self.width} m wide "
            f"({self.profile})",
            units={"velocity": "m/s", "depth": "m"},
            extra={
                "type": "channel",
                "point": self.point.tolist(),
                "direction_deg": self.direction_deg,
                "width": self.width,
                "max_speed": self.max_speed,
                "profile": self.profile,
                "exponent": self.exponent,
            },
        )


# Lamb-Oseen: v(r) = Gamma / (2 pi r) (1 - exp(-r^2 / rc^2)) peaks at r = 1.12091 rc
# (the root of 1 + 2 x = exp(x) with x = r^2/rc^2, x = 1.25643); Saffman 1992 "Vortex Dynamics".
_LO_X = 1.2564312086261696
_LO_R = np.sqrt(_LO_X)


class VortexCurrent:
    """A vortex (eddy) centred at ``center`` with maximum tangential speed ``max_speed`` at
    ``radius``.

    * ``rankine``: solid-body rotation v = V r/R inside R, potential vortex v = V R/r outside;
    * ``lamb_oseen``: v = Gamma/(2 pi r) (1 - exp(-r^2/rc^2)), rc = R / 1.12091 and Gamma chosen
      so that the peak V is at R.

    Counter-clockwise seen from above unless ``clockwise``.
    """

    kind = "water"

    def __init__(
        self,
        *,
        center: tuple[float, float],
        radius: float,
        max_speed: float,
        model: str = "rankine",
        clockwise: bool = False,
        depth: float | None = None,
    ) -> None:
        self.center = np.asarray(center, dtype=np.float64)
        self.radius = float(radius)
        self.max_speed = float(max_speed)
        self.model = model
        self.sign = -1.0 if clockwise else 1.0
        self.depth = depth
        if model == "lamb_oseen":
            self.rc = self.radius / _LO_R
            self.gamma = 2 * np.pi * self.radius * self.max_speed / (1 - np.exp(-_LO_X))

    def tangential(self, r: np.ndarray) -> np.ndarray:
        R, V = self.radius, self.max_speed
        if self.model == "lamb_oseen":
            with np.errstate(invalid="ignore", divide="ignore"):
                v = self.gamma / (2 * np.pi * r) * (1 - np.exp(-(r**2) / self.rc**2))
            return np.where(r > 0, v, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(r <= R, V * r / R, V * R / np.maximum(r, R))

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        d = pts[:, :2] - self.center
        r = np.hypot(d[:, 0], d[:, 1])
        v = self.sign * self.tangential(r)
        with np.errstate(invalid="ignore", divide="ignore"):
            tx = np.where(r > 0, -d[:, 1] / r, 0.0)
            ty = np.where(r > 0, d[:, 0] / r, 0.0)
        return _sample(pts.shape[0], np.column_stack([v * tx, v * ty]), self.depth)

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="water",
            description=f"{self.model} vortex {self.max_speed} m/s at r = {self.radius} m",
            units={"velocity": "m/s", "depth": "m"},
            extra={
                "type": "vortex",
                "center": self.center.tolist(),
                "radius": self.radius,
                "max_speed": self.max_speed,
                "model": self.model,
                "clockwise": self.sign < 0,
            },
        )


def tidal_factor(t: float, *, mean: float, amplitude: float, period: float, phase_deg: float):
    """f(t) = mean + amplitude cos(2 pi t / T + phase): a single tidal constituent (e.g. M2,
    T = 44 714 s), as in harmonic tidal analysis (Pugh & Woodworth 2014, ch. 4)."""
    return mean + amplitude * np.cos(2 * np.pi * t / period + np.radians(phase_deg))


class TidalCurrent:
    """A uniform current oscillating in time along ``direction_deg``: u(t) = f(t) e."""

    kind = "water"

    def __init__(
        self,
        *,
        amplitude: float,
        period: float,
        phase_deg: float = 0.0,
        mean: float = 0.0,
        direction_deg: float = 0.0,
    ) -> None:
        self.kw = {"mean": mean, "amplitude": amplitude, "period": period, "phase_deg": phase_deg}
        self.direction_deg = float(direction_deg)
        self.e = _unit(direction_deg)

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        n = check_points(points).shape[0]
        return _sample(n, (tidal_factor(t, **self.kw) * self.e)[None, :], None)

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="water",
            description=f"tidal current {self.kw['amplitude']} m/s, period {self.kw['period']} s",
            units={"velocity": "m/s"},
            extra={"type": "tidal", "mode": "add", "direction_deg": self.direction_deg, **self.kw},
        )


class TidalScaled:
    """Another water field with its velocity multiplied by f(t) (a reversing tidal river)."""

    kind = "water"

    def __init__(
        self,
        base: Field,
        *,
        amplitude: float,
        period: float,
        phase_deg: float = 0.0,
        mean: float = 0.0,
    ) -> None:
        self.base = base
        self.kw = {"mean": mean, "amplitude": amplitude, "period": period, "phase_deg": phase_deg}

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        out = dict(self.base.sample(points, t))
        out["velocity"] = out["velocity"] * tidal_factor(t, **self.kw)
        return out

    def info(self) -> FieldInfo:
        i = self.base.info()
        d = i.to_dict()
        d["description"] = f"({i.description}) x tidal factor"
        d["extra"] = {**i.extra, "tidal": {"mode": "multiply", **self.kw}}
        return FieldInfo.from_dict(d)


class TurbulentCurrent:
    """A deterministic, seeded, divergence-free fluctuating current (kinematic simulation).

    u'(x, t) = sum_n A_n d_n cos(k_n . x - omega_n t + phi_n), d_n = (-sin th_n, cos th_n),
    k_n = k_n (cos th_n, sin th_n): each mode is perpendicular to its wavevector, so the field is
    divergence-free (Kraichnan 1970, Phys. Fluids 13; Fung et al. 1992, J. Fluid Mech. 236).
    Wavenumbers are log-spaced from 0.1/L to 2 pi / ``min_length``; each shell has two modes at
    right angles (th and th + 90 deg, random th) with equal amplitude, so both horizontal
    components have the same variance.  Amplitudes follow the von Karman energy spectrum
    E(k) ~ (k L)^4 / (1 + (k L)^2)^(17/6) (DNV-RP-C205 sec. 2.3.5 form; -5/3 inertial range),
    A_n^2 = 2 sigma^2 E(k_n) dk_n / sum E dk, giving std ``std`` (m/s) per horizontal component.
    Frequencies omega_n = (2 pi / T) (k_n L)^(2/3): Kolmogorov eddy-turnover scaling with
    ``time_scale`` T at the integral scale.  The phases and angles come from
    ``numpy.random.default_rng(SeedSequence([run seed, spec seed]))``.
    """

    kind = "water"

    def __init__(
        self,
        *,
        std: float,
        length_scale: float,
        time_scale: float,
        min_length: float | None = None,
        modes: int = 32,
        seed: int = 0,
        run_seed: int = 0,
    ) -> None:
        self.std = float(std)
        self.length_scale = L = float(length_scale)
        self.time_scale = float(time_scale)
        self.min_length = float(min_length) if min_length else L / 20.0
        self.modes = int(modes)
        self.seed, self.run_seed = int(seed), int(run_seed)
        ss = np.random.SeedSequence([self.run_seed & (2**63 - 1), self.seed & (2**63 - 1)])
        rng = np.random.default_rng(ss)
        k_edges = np.geomspace(0.1 / L, 2 * np.pi / self.min_length, self.modes + 1)
        k = np.sqrt(k_edges[:-1] * k_edges[1:])
        dk = np.diff(k_edges)
        E = (k * L) ** 4 / (1 + (k * L) ** 2) ** (17.0 / 6.0)
        w = E * dk / np.sum(E * dk)
        A = np.sqrt(2 * self.std**2 * w)
        th = rng.uniform(0, 2 * np.pi, self.modes)
        th = np.concatenate([th, th + np.pi / 2])
        self.k = np.concatenate([k, k])
        self.A = np.concatenate([A, A])
        self.kvec = self.k[:, None] * np.column_stack([np.cos(th), np.sin(th)])
        self.dirs = np.column_stack([-np.sin(th), np.cos(th)])
        self.omega = 2 * np.pi / self.time_scale * (self.k * L) ** (2.0 / 3.0)
        self.phase = rng.uniform(0, 2 * np.pi, 2 * self.modes)

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        uv = np.zeros((pts.shape[0], 2))
        chunk = 65536
        for i in range(0, pts.shape[0], chunk):
            xy = pts[i : i + chunk, :2]
            arg = xy @ self.kvec.T - self.omega[None, :] * float(t) + self.phase[None, :]
            uv[i : i + chunk] = (np.cos(arg) * self.A[None, :]) @ self.dirs
        return _sample(pts.shape[0], uv, None)

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="water",
            description=f"turbulence std {self.std} m/s, L = {self.length_scale} m "
            f"(von Karman, {2 * self.modes} modes)",
            units={"velocity": "m/s"},
            seed=self.seed,
            extra={
                "type": "turbulence",
                "spectrum": "von_karman",
                "std": self.std,
                "length_scale": self.length_scale,
                "time_scale": self.time_scale,
                "min_length": self.min_length,
                "modes": 2 * self.modes,
                "run_seed": self.run_seed,
            },
        )
