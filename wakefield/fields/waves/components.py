"""Discretise a directional spectrum into a table of linear wave components.

Each component ``c`` is a progressive Airy wave
``eta_c = a_c cos(k_c (x cos theta_c + y sin theta_c) - omega_c t + phi_c)``.

Method (documented in ``docs/waves.md``):

- The band ``[omega_lo, omega_hi]`` holding all but ``1e-4`` (below) and ``5e-3`` (above) of the
  spectrum's variance is cut into ``N`` geometrically spaced bins (constant ``d omega / omega``:
  finer near the peak than equal spacing for the same count).  The variance ``E_i`` of each bin
  is the exact integral of ``S`` over it.
- Each bin gets ``M`` components.  Component ``(i, j)`` has its own frequency drawn uniformly
  inside bin ``i`` and its own direction drawn inside the ``j``-th of ``M`` equal-probability
  slices of the spreading function (stratified sampling), so all ``N M`` frequencies differ and
  every component carries the same share ``E_i / M`` of its bin: ``a = sqrt(2 E_i / M)``.
- Phases are uniform on ``[0, 2 pi)``.

Because the frequencies are incommensurate random numbers the sum never repeats exactly; with
equal spacing ``d omega`` it would repeat after ``2 pi / d omega`` (under 3 minutes for 64 bins
over the 0.48-2.81 rad/s band of a Tp = 8 s JONSWAP sea), which is why it is not used.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np
from scipy.integrate import cumulative_trapezoid

from wakefield.fields.waves.spectra import cos2s_quantiles, wavenumber

LOW_TAIL = 1e-4  # variance fraction left out below the band
HIGH_TAIL = 5e-3  # variance fraction left out above the band (the omega^-5 tail is long)


@dataclass(frozen=True)
class Components:
    """A table of linear wave components (all arrays of shape (C,))."""

    amplitude: np.ndarray  # a (m)
    omega: np.ndarray  # angular frequency (rad/s)
    k: np.ndarray  # wave number (rad/m), from the dispersion relation
    theta: np.ndarray  # direction of travel, rad CCW from east
    phase: np.ndarray  # phi (rad)

    @property
    def size(self) -> int:
        return int(self.amplitude.size)

    @property
    def m0(self) -> float:
        """Variance of the elevation represented by the table, ``sum a^2 / 2`` (m^2)."""
        return float(np.sum(self.amplitude**2) / 2.0)

    @staticmethod
    def concat(parts: list[Components]) -> Components:
        names = [f.name for f in fields(Components)]
        return Components(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})


def frequency_band(
    spectrum: Callable[[np.ndarray], np.ndarray], omega_p: float
) -> tuple[float, float]:
    """``[omega_lo, omega_hi]`` leaving ``LOW_TAIL`` and ``HIGH_TAIL`` of the variance outside."""
    w = np.geomspace(0.2 * omega_p, 40.0 * omega_p, 20001)
    cdf = cumulative_trapezoid(spectrum(w), w, initial=0.0)
    cdf /= cdf[-1]
    return float(np.interp(LOW_TAIL, cdf, w)), float(np.interp(1.0 - HIGH_TAIL, cdf, w))


def bin_energy(spectrum: Callable[[np.ndarray], np.ndarray], edges: np.ndarray) -> np.ndarray:
    """Variance of each bin ``[edges[i], edges[i+1]]``: the integral of ``S`` on a fine grid."""
    sub = 64
    fine = np.concatenate(
        [np.linspace(edges[i], edges[i + 1], sub, endpoint=False) for i in range(edges.size - 1)]
        + [edges[-1:]]
    )
    cum = cumulative_trapezoid(spectrum(fine), fine, initial=0.0)
    return np.diff(cum[::sub])


def discretise(
    spectrum: Callable[[np.ndarray], np.ndarray],
    omega_p: float,
    *,
    direction: float,
    spreading: float | None,
    n_frequencies: int,
    n_directions: int,
    depth: float,
    g: float,
    rng: np.random.Generator,
    band: tuple[float, float] | None = None,
) -> Components:
    """Components of a directional sea ``S(omega) D(theta)`` (see the module docstring).

    ``spreading`` is the cos-2s exponent ``s``; ``None`` makes a long-crested sea (all
    components travel towards ``direction``, rad).
    """
    lo, hi = band if band is not None else frequency_band(spectrum, omega_p)
    n, m = int(n_frequencies), int(n_directions) if spreading is not None else 1
    edges = np.geomspace(lo, hi, n + 1)
    energy = bin_energy(spectrum, edges)  # (n,)
    # Draw in a fixed order so that the table depends only on the generator's seed.
    u_freq = rng.random((n, m))
    u_dir = rng.random((n, m))
    phase = rng.uniform(0.0, 2.0 * math.pi, (n, m))
    omega = edges[:-1, None] + u_freq * np.diff(edges)[:, None]
    if spreading is None:
        theta = np.full((n, m), direction)
    else:
        strata = (np.arange(m)[None, :] + u_dir) / m
        theta = direction + cos2s_quantiles(strata, float(spreading))
    amp = np.broadcast_to(np.sqrt(2.0 * energy / m)[:, None], (n, m))
    omega = omega.ravel()
    return Components(
        amplitude=np.ascontiguousarray(amp.ravel()),
        omega=omega,
        k=wavenumber(omega, depth, g),
        theta=np.mod(theta.ravel() + math.pi, 2.0 * math.pi) - math.pi,
        phase=phase.ravel(),
    )


def regular(
    amplitude: float, period: float, direction: float, phase: float, depth: float, g: float
) -> Components:
    """One monochromatic component."""
    omega = np.array([2.0 * math.pi / period])
    return Components(
        amplitude=np.array([amplitude]),
        omega=omega,
        k=wavenumber(omega, depth, g),
        theta=np.array([direction]),
        phase=np.array([phase]),
    )
