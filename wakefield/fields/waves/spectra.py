"""Sea spectra, directional spreading and the linear dispersion relation.

Frequency spectra are one-sided, in terms of the angular frequency ``omega`` (rad/s): the
variance of the surface elevation is ``m0 = integral S(omega) d omega`` and the significant wave
height ``Hs = 4 sqrt(m0)``.

References
----------
- DNV-RP-C205 (2021) *Environmental conditions and environmental loads*, Sec. 3.5.5
  (Pierson-Moskowitz and JONSWAP spectra), Sec. 3.5.8 (directional spreading).
- Fossen (2021) *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Sec. 10.2.
- Hasselmann et al. (1973) JONSWAP, *Dtsch. Hydrogr. Z.* A8(12): fetch-limited growth laws.
- Longuet-Higgins, Cartwright & Smith (1963): the cos-2s spreading function.
- Stewart (2008) *Introduction to Physical Oceanography*, Sec. 16.3: U19.5 = 1.026 U10.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid, quad
from scipy.optimize import newton
from scipy.special import gammaln

G_DEFAULT = 9.81

# JONSWAP peak-width parameters (DNV-RP-C205 Sec. 3.5.5): sigma_a below, sigma_b above the peak.
SIGMA_A = 0.07
SIGMA_B = 0.09


def jonswap_shape(omega: np.ndarray, omega_p: float, gamma: float) -> np.ndarray:
    """Unscaled JONSWAP shape ``omega^-5 exp(-5/4 (omega/omega_p)^-4) gamma^r``.

    DNV-RP-C205 Sec. 3.5.5; ``gamma = 1`` gives the Pierson-Moskowitz shape.
    """
    w = np.asarray(omega, dtype=np.float64)
    out = np.zeros_like(w)
    pos = w > 0
    wp = w[pos]
    x = omega_p / wp
    base = wp**-5.0 * np.exp(-1.25 * x**4)
    if gamma != 1.0:
        sigma = np.where(wp <= omega_p, SIGMA_A, SIGMA_B)
        r = np.exp(-0.5 * ((wp - omega_p) / (sigma * omega_p)) ** 2)
        base = base * gamma**r
    out[pos] = base
    return out


@dataclass(frozen=True)
class JonswapSpectrum:
    """``S(omega) = scale * jonswap_shape(omega, omega_p, gamma)`` (m^2 s / rad).

    Build it with :meth:`from_hs_tp`: scaled numerically so that ``4 sqrt(m0) = Hs`` exactly,
    instead of with the approximate DNV normalising factor ``A_gamma = 1 - 0.287 ln gamma``.
    """

    omega_p: float
    gamma: float
    scale: float
    name: str = "jonswap"

    @classmethod
    def from_hs_tp(cls, hs: float, tp: float, gamma: float, name: str = "jonswap"):
        omega_p = 2.0 * math.pi / tp
        m0_unit = _shape_m0(omega_p, gamma)
        return cls(omega_p=omega_p, gamma=gamma, scale=hs**2 / 16.0 / m0_unit, name=name)

    def __call__(self, omega: np.ndarray) -> np.ndarray:
        return self.scale * jonswap_shape(omega, self.omega_p, self.gamma)

    @property
    def m0(self) -> float:
        return self.scale * _shape_m0(self.omega_p, self.gamma)

    @property
    def hs(self) -> float:
        return 4.0 * math.sqrt(self.m0)

    @property
    def tp(self) -> float:
        return 2.0 * math.pi / self.omega_p


def _shape_m0(omega_p: float, gamma: float) -> float:
    """Zeroth moment of the unscaled JONSWAP shape over (0, inf), by adaptive quadrature."""
    f = lambda w: float(jonswap_shape(np.array([w]), omega_p, gamma)[0])  # noqa: E731
    pts = [0.8 * omega_p, omega_p, 1.2 * omega_p]
    lo, _ = quad(f, 0.2 * omega_p, 1.2 * omega_p, points=pts[:2], limit=200)
    hi, _ = quad(f, 1.2 * omega_p, np.inf, limit=200)
    return lo + hi


def pierson_moskowitz_from_wind(u10: float, g: float = G_DEFAULT) -> tuple[float, float]:
    """Fully developed sea for a 10 m wind speed: ``(Hs, Tp)``.

    Pierson & Moskowitz (1964) with the wind at 19.5 m: ``Hs = 0.21 U^2/g``,
    ``omega_p = 0.877 g/U``; ``U19.5 = 1.026 U10`` (Stewart 2008, Sec. 16.3).
    """
    u = 1.026 * u10
    return 0.21 * u**2 / g, 2.0 * math.pi * u / (0.877 * g)


def fetch_limited(u10: float, fetch: float, g: float = G_DEFAULT) -> tuple[float, float, bool]:
    """Fetch-limited wind sea ``(Hs, Tp, fully_developed)`` from the JONSWAP growth laws.

    Hasselmann et al. (1973), with the dimensionless fetch ``X = g F / U10^2``:
    ``g^2 m0 / U10^4 = 1.6e-7 X`` (so ``g Hs / U10^2 = 1.6e-3 X^(1/2)``) and
    ``fp U10 / g = 3.5 X^(-0.33)`` (so ``g Tp / U10 = 0.286 X^(0.33)``).  Neither grows beyond the
    fully developed Pierson-Moskowitz sea of the same wind; when the fetch is that long
    ``fully_developed`` is True and the PM values are returned.
    """
    x = g * fetch / u10**2
    hs = 1.6e-3 * math.sqrt(x) * u10**2 / g
    tp = x**0.33 * u10 / (3.5 * g)
    hs_pm, tp_pm = pierson_moskowitz_from_wind(u10, g)
    if hs >= hs_pm or tp >= tp_pm:
        return hs_pm, tp_pm, True
    return hs, tp, False


def cos2s_log_density(dtheta: np.ndarray, s: float) -> np.ndarray:
    """Log of the cos-2s spreading function (Longuet-Higgins et al. 1963; DNV-RP-C205 3.5.8).

    ``D(theta) = Gamma(s+1) / (2 sqrt(pi) Gamma(s+1/2)) cos^{2s}((theta - theta_m)/2)`` on
    ``(-pi, pi]``; it integrates to one and its first circular moment is ``s/(s+1)``.
    """
    c = np.abs(np.cos(0.5 * np.asarray(dtheta, dtype=np.float64)))
    with np.errstate(divide="ignore"):
        logc = np.log(c)
    norm = gammaln(s + 1.0) - gammaln(s + 0.5) - math.log(2.0 * math.sqrt(math.pi))
    return norm + 2.0 * s * logc


def cos2s_quantiles(u: np.ndarray, s: float, n_grid: int = 4097) -> np.ndarray:
    """Directions (rad, relative to the mean) at cumulative probabilities ``u`` in (0, 1)."""
    if s == 0.0:
        return (np.asarray(u) - 0.5) * 2.0 * math.pi
    th = np.linspace(-math.pi, math.pi, n_grid)
    dens = np.exp(cos2s_log_density(th, s))
    cdf = cumulative_trapezoid(dens, th, initial=0.0)
    cdf /= cdf[-1]
    # the cdf is flat where the density underflows: keep the strictly increasing part
    keep = np.concatenate([[True], np.diff(cdf) > 0])
    return np.interp(u, cdf[keep], th[keep])


def wavenumber(omega: np.ndarray, depth: float, g: float = G_DEFAULT) -> np.ndarray:
    """Solve the linear dispersion relation ``omega^2 = g k tanh(k h)`` for ``k`` (rad/m).

    Fossen (2021) Sec. 10.2; DNV-RP-C205 Sec. 3.2.2.  Deep water (``depth = inf``):
    ``k = omega^2/g``.  Finite depth: Newton's method (scipy) from Guo's (2002) explicit
    approximation, converged to machine precision.
    """
    w = np.asarray(omega, dtype=np.float64)
    k_deep = w**2 / g
    if not math.isfinite(depth):
        return k_deep
    h = float(depth)
    pos = w > 0
    wp = w[pos]
    x = wp * math.sqrt(h / g)
    # Guo (2002): k h ~ x^2 (1 - exp(-x^(5/2)))^(-2/5), good to 0.75 %.
    k0 = x**2 * (1.0 - np.exp(-(x**2.5))) ** -0.4 / h

    def f(k: np.ndarray) -> np.ndarray:
        return g * k * np.tanh(k * h) - wp**2

    def fp(k: np.ndarray) -> np.ndarray:
        kh = np.minimum(k * h, 350.0)
        return g * np.tanh(kh) + g * kh / np.cosh(kh) ** 2

    k = np.zeros_like(w)
    if wp.size:
        k[pos] = newton(f, k0, fprime=fp, tol=1e-14, maxiter=50)
    return k
