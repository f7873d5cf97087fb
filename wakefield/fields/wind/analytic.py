"""Analytic wind: uniform wind, boundary-layer profiles, seeded turbulence and discrete gusts.

Directions: ``direction_from_deg`` is the meteorological convention, the compass bearing the wind
blows FROM, in degrees clockwise from north (0 = a north wind blowing towards the south,
90 = an east wind blowing towards the west).  In the world frame (x east, y north) a wind of
speed U from bearing b has velocity ``-U * (sin b, cos b, 0)``.

Below the still-water level (z < 0) every analytic wind is zero.
"""

from __future__ import annotations

import math

import numpy as np

from wakefield.fields.base import FieldInfo, check_points

__all__ = [
    "GustEventWind",
    "KaimalGusts",
    "ProfileWind",
    "UniformWind",
    "downwind_unit",
    "iec_length_scale",
    "kaimal_spectrum",
    "profile_factor",
]

UNITS = {"velocity": "m/s"}


def downwind_unit(direction_from_deg: float) -> np.ndarray:
    """Unit vector (world frame) the wind blows TO, for a wind from compass bearing ``b``."""
    b = math.radians(direction_from_deg)
    return np.array([-math.sin(b), -math.cos(b), 0.0])


def profile_factor(
    z: np.ndarray,
    *,
    law: str = "log",
    reference_height: float = 10.0,
    z0: float = 2e-4,
    alpha: float = 0.12,
) -> np.ndarray:
    """U(z) / U(reference_height) of the atmospheric boundary layer (DNV-RP-C205, sec. 2.3.2).

    log law: ``ln(z / z0) / ln(z_ref / z0)`` for z > z0, else 0;
    power law: ``(z / z_ref) ** alpha`` for z > 0, else 0.
    """
    z = np.asarray(z, dtype=np.float64)
    out = np.zeros_like(z)
    if law == "log":
        m = z > z0
        out[m] = np.log(z[m] / z0) / math.log(reference_height / z0)
    elif law == "power":
        m = z > 0
        out[m] = (z[m] / reference_height) ** alpha
    else:
        raise ValueError(f"unknown profile law {law!r}; expected 'log' or 'power'")
    return out


class UniformWind:
    """The same wind everywhere above the water."""

    kind = "wind"

    def __init__(self, speed: float, direction_from_deg: float = 0.0) -> None:
        self.speed = float(speed)
        self.direction_from_deg = float(direction_from_deg)
        self._v = self.speed * downwind_unit(direction_from_deg)

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        p = check_points(points)
        vel = np.where((p[:, 2] >= 0)[:, None], self._v[None, :], 0.0)
        return {"velocity": vel, "inside": np.ones(p.shape[0], dtype=bool)}

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="wind",
            description=f"uniform wind {self.speed:g} m/s from {self.direction_from_deg:g} deg",
            units=UNITS,
            extra={
                "type": "uniform",
                "speed": self.speed,
                "direction_from_deg": self.direction_from_deg,
            },
        )


class ProfileWind:
    """Mean wind with a logarithmic or power-law height profile (speed given at z_ref)."""

    kind = "wind"

    def __init__(
        self,
        speed: float,
        direction_from_deg: float = 0.0,
        *,
        law: str = "log",
        reference_height: float = 10.0,
        z0: float = 2e-4,
        alpha: float = 0.12,
    ) -> None:
        self.speed = float(speed)
        self.direction_from_deg = float(direction_from_deg)
        self.law, self.reference_height, self.z0, self.alpha = law, reference_height, z0, alpha
        self._e = downwind_unit(direction_from_deg)

    def speed_at(self, z: np.ndarray) -> np.ndarray:
        """Mean wind speed at heights ``z`` (m above still water)."""
        return self.speed * profile_factor(
            z, law=self.law, reference_height=self.reference_height, z0=self.z0, alpha=self.alpha
        )

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        p = check_points(points)
        vel = self.speed_at(p[:, 2])[:, None] * self._e[None, :]
        return {"velocity": vel, "inside": np.ones(p.shape[0], dtype=bool)}

    def info(self) -> FieldInfo:
        par = f"z0={self.z0:g} m" if self.law == "log" else f"alpha={self.alpha:g}"
        return FieldInfo(
            kind="wind",
            description=(
                f"{self.law}-law wind {self.speed:g} m/s at {self.reference_height:g} m"
                f" from {self.direction_from_deg:g} deg ({par})"
            ),
            units=UNITS,
            extra={
                "type": "profile",
                "speed": self.speed,
                "direction_from_deg": self.direction_from_deg,
                "law": self.law,
                "reference_height": self.reference_height,
                "z0": self.z0,
                "alpha": self.alpha,
            },
        )


def iec_length_scale(height: float) -> float:
    """Kaimal integral length scale of the longitudinal component, IEC 61400-1 (Annex C).

    L_u = 8.1 * Lambda_1 with the turbulence scale parameter Lambda_1 = 0.7 * min(z, 60 m).
    """
    return 8.1 * 0.7 * min(float(height), 60.0)


# Length scales of the lateral and vertical components relative to the longitudinal one
# (IEC 61400-1 Annex C: L_v = 2.7 Lambda_1, L_w = 0.66 Lambda_1, L_u = 8.1 Lambda_1).
_LENGTH_RATIOS = np.array([1.0, 2.7 / 8.1, 0.66 / 8.1])


def kaimal_spectrum(
    f: np.ndarray, std: float, length_scale: float, mean_speed: float
) -> np.ndarray:
    """One-sided Kaimal spectrum S(f) in (m/s)^2/Hz, IEC 61400-1 form (Annex C):

    ``S(f) = std^2 * 4 L / U / (1 + 6 f L / U) ** (5/3)``; it integrates to ``std^2`` over
    [0, inf).  (DNV-RP-C205 writes the same spectrum with coefficients 6.868 and 10.32.)
    """
    a = length_scale / mean_speed
    f = np.asarray(f, dtype=np.float64)
    return std**2 * 4.0 * a / (1.0 + 6.0 * f * a) ** (5.0 / 3.0)


class KaimalGusts:
    """Seeded turbulence about a mean wind: zero-mean velocity fluctuations.

    Each component (longitudinal, lateral, vertical) is a periodic series of ``record_length``
    seconds built by the spectral-representation method (random phases, deterministic
    amplitudes ``sqrt(2 S(f_k) df)``, inverse real FFT) from the Kaimal spectrum, then scaled so
    that the record's standard deviation is exactly the target (the band [1/T, 1/(2 dt)] holds
    ``band_variance_fraction`` of the spectrum's variance; the rest is spread over the band).
    Between record samples the series is interpolated linearly.  With ``frozen`` the field varies
    in space by Taylor's frozen-turbulence hypothesis: u'(x, t) = u'(t - x . e / U).
    """

    kind = "wind"

    def __init__(
        self,
        *,
        mean_speed: float,
        std: float,
        direction_from_deg: float = 0.0,
        std_ratios: tuple[float, float, float] = (1.0, 0.0, 0.0),
        length_scale: float | None = None,
        reference_height: float = 10.0,
        record_length: float = 3600.0,
        dt: float = 0.05,
        frozen: bool = False,
        seed: int | tuple[int, ...] = 0,
    ) -> None:
        if mean_speed <= 0:
            raise ValueError("mean_speed must be positive")
        self.mean_speed = float(mean_speed)
        self.std = float(std)
        self.direction_from_deg = float(direction_from_deg)
        self.std_ratios = tuple(float(r) for r in std_ratios)
        self.length_scale = float(length_scale or iec_length_scale(reference_height))
        self.record_length = float(record_length)
        self.dt = float(dt)
        self.frozen = bool(frozen)
        self.seed = seed
        n = int(round(self.record_length / self.dt))
        if n < 16:
            raise ValueError("record_length / dt must be at least 16 samples")
        self.n = n
        self.period = n * self.dt
        self.t_grid = np.arange(n) * self.dt
        freqs = np.fft.rfftfreq(n, self.dt)
        df = 1.0 / self.period
        rng = np.random.default_rng(seed)
        series = np.zeros((3, n))
        self.band_variance_fraction: list[float] = []
        for k in range(3):
            sigma = self.std * self.std_ratios[k]
            L = self.length_scale * _LENGTH_RATIOS[k]
            phases = rng.uniform(0.0, 2.0 * np.pi, freqs.size)  # drawn for every component
            if sigma <= 0:
                self.band_variance_fraction.append(1.0)
                continue
            S = kaimal_spectrum(freqs, sigma, L, self.mean_speed)
            amp = np.sqrt(2.0 * S * df)
            amp[0] = 0.0  # zero mean
            if n % 2 == 0:
                amp[-1] = 0.0  # no Nyquist term (its phase cannot be kept)
            X = 0.5 * n * amp * np.exp(1j * phases)
            x = np.fft.irfft(X, n)
            var_band = 0.5 * float(np.sum(amp**2))
            self.band_variance_fraction.append(var_band / sigma**2)
            series[k] = x * (sigma / math.sqrt(var_band))
        self.series = series  # (3, n) longitudinal, lateral, vertical (m/s)
        e = downwind_unit(direction_from_deg)
        self._basis = np.stack([e, np.array([-e[1], e[0], 0.0]), np.array([0.0, 0.0, 1.0])])

    def target_spectrum(self, f: np.ndarray, component: int = 0) -> np.ndarray:
        """The Kaimal spectrum the ``component`` series is drawn from, (m/s)^2/Hz."""
        return kaimal_spectrum(
            f,
            self.std * self.std_ratios[component],
            self.length_scale * _LENGTH_RATIOS[component],
            self.mean_speed,
        )

    def fluctuations(self, t: np.ndarray) -> np.ndarray:
        """(3, len(t)) longitudinal, lateral and vertical fluctuations at times ``t`` (s)."""
        x = np.asarray(t, dtype=np.float64) / self.dt
        i0 = np.floor(x)
        w = x - i0
        i = np.mod(i0.astype(np.int64), self.n)
        j = np.where(i + 1 == self.n, 0, i + 1)  # periodic: the last sample joins the first
        return self.series[:, i] * (1.0 - w) + self.series[:, j] * w

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        p = check_points(points)
        if self.frozen:
            tau = t - (p @ self._basis[0]) / self.mean_speed
        else:
            tau = np.full(p.shape[0], float(t))
        comp = self.fluctuations(tau)  # (3, N)
        vel = np.einsum("kn,kc->nc", comp, self._basis)
        vel[p[:, 2] < 0] = 0.0
        return {"velocity": vel, "inside": np.ones(p.shape[0], dtype=bool)}

    def info(self) -> FieldInfo:
        return FieldInfo(
            kind="wind",
            description=(
                f"Kaimal gusts std {self.std:g} m/s about {self.mean_speed:g} m/s"
                f" from {self.direction_from_deg:g} deg"
            ),
            units=UNITS,
            seed=int(self.seed[0]) if isinstance(self.seed, tuple) else int(self.seed),
            extra={
                "type": "gusts",
                "spectrum": "Kaimal (IEC 61400-1 Annex C)",
                "std": self.std,
                "std_ratios": list(self.std_ratios),
                "mean_speed": self.mean_speed,
                "length_scale": self.length_scale,
                "record_length": self.period,
                "dt": self.dt,
                "frozen": self.frozen,
                "band_variance_fraction": self.band_variance_fraction,
                "seed_sequence": list(self.seed) if isinstance(self.seed, tuple) else [self.seed],
            },
        )


class GustEventWind:
    """A discrete gust: a speed increment that rises, holds and decays (cosine ramps).

    ``dU(t) = peak * s(t)`` with s = (1 - cos(pi tau / rise)) / 2 during the rise, 1 during the
    hold, (1 + cos(pi tau / decay)) / 2 during the decay, 0 otherwise.
    """

    kind = "wind"

    def __init__(
        self,
        *,
        start: float,
        rise: float,
        hold: float,
        decay: float,
        peak: float,
        direction_from_deg: float = 0.0,
    ) -> None:
        self.start, self.rise, self.hold, self.decay = start, rise, hold, decay
        self.peak = float(peak)
        self.direction_from_deg = float(direction_from_deg)
        self._e = downwind_unit(direction_from_deg)

    def shape(self, t: float) -> float:
        """The gust's time shape s(t) in [0, 1]."""
        tau = t - self.start
        if tau < 0:
            return 0.0
        if tau < self.rise:
            return 0.5 * (1.0 - math.cos(math.pi * tau / self.rise))
        tau -= self.rise
        if tau <= self.hold:
            return 1.0
        tau -= self.hold
        if tau < self.decay:
            return 0.5 * (1.0 + math.cos(math.pi * tau / self.decay))
        return 0.0

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        p = check_points(points)
        v = self.peak * self.shape(float(t)) * self._e
        vel = np.where((p[:, 2] >= 0)[:, None], v[None, :], 0.0)
        return {"velocity": vel, "inside": np.ones(p.shape[0], dtype=bool)}

    def info(self) -> FieldInfo:
        end = self.start + self.rise + self.hold + self.decay
        return FieldInfo(
            kind="wind",
            description=(
                f"gust +{self.peak:g} m/s from {self.direction_from_deg:g} deg,"
                f" t = {self.start:g}..{end:g} s"
            ),
            units=UNITS,
            extra={
                "type": "gust_event",
                "start": self.start,
                "rise": self.rise,
                "hold": self.hold,
                "decay": self.decay,
                "peak": self.peak,
                "direction_from_deg": self.direction_from_deg,
            },
        )
