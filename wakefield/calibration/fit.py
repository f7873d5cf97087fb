"""Least squares of effect parameters through the replay (``scipy.optimize.least_squares``, trust
region reflective with bounds), with uncertainty from the Jacobian.

The fit works in normalised coordinates z = (value - x0) / scale (``Param.scale``), so one finite
difference step suits every parameter.  Uncertainty: the larger of

* the classical cov = s^2 c (J^T J)^-1 with s^2 = 2 cost / (m - n) and c = (1 + rho) / (1 - rho)
  the variance inflation of residuals with lag-one autocorrelation rho, and
* the cluster-robust (sandwich) cov = (J^T J)^-1 (sum_w J_w^T r_w r_w^T J_w) (J^T J)^-1 with the
  replay windows as clusters (Liang and Zeger 1986; Cameron and Miller 2015), times the
  small-sample factor G/(G-1) (m-1)/(m-n): within a window every residual carries the error of
  the window's measured initial state, so the windows, not the samples, are the independent
  units.

Neither covers the bias of starting every window from a noisy measured state (errors in
variables); docs/calibration.md reports how often the true value of a synthetic trial falls
within the stated uncertainty.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from wakefield.calibration import residuals as rsd
from wakefield.calibration.effects import Active, Effect
from wakefield.calibration.logs import Trial
from wakefield.calibration.replay import Window, replay


class Problem:
    """A boat, its trials and windows, the channel weights and the effects already accepted."""

    def __init__(
        self,
        boat,
        trials: Sequence[Trial],
        weights: dict[str, float],
        *,
        dt: float = 0.01,
        on_sim: Callable[[int], None] | None = None,
    ) -> None:
        self.boat, self.trials, self.w, self.dt = boat, list(trials), weights, dt
        self.on_sim = on_sim
        self.n_sims = 0

    def residuals(self, windows: Sequence[Window], active: Active) -> dict[str, np.ndarray]:
        sims, data = replay(self.boat, self.trials, windows, active, dt=self.dt)
        self.n_sims += 1
        if self.on_sim is not None:
            self.on_sim(sum(w.i1 - w.i0 for w in windows))
        return rsd.pairs(data, windows, sims)

    def vector(self, windows: Sequence[Window], active: Active, mask: dict) -> np.ndarray:
        return huber(rsd.vector(self.residuals(windows, active), self.w, mask))


HUBER_C = 1.5  # in units of the declared model's RMS residual of each channel


def huber(r: np.ndarray, c: float = HUBER_C) -> np.ndarray:
    """Pseudo-residuals whose squares are Huber's loss: quadratic up to ``c``, linear beyond, so
    that a few windows that run away (a spin the model does not reproduce) do not decide alone."""
    a = np.abs(r)
    big = a > c
    out = r.copy()
    out[big] = np.sign(r[big]) * np.sqrt(2 * c * a[big] - c * c)
    return out


@dataclass
class FitResult:
    active: Active  # fixed + fitted effects with their values
    fitted: list[tuple[Effect, np.ndarray, np.ndarray]]  # (effect, value, 1-sigma)
    sse: float
    m: int
    nfev: int
    message: str


def _split(
    free: Sequence[Effect], boat
) -> tuple[list, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    x0s, lo, hi, sc = [], [], [], []
    for e in free:
        x0 = e.x0(boat)
        a, b = e.bounds(boat)
        s = np.array([p.scale for p in e.params])
        x0s.append(x0)
        lo.append((a - x0) / s)
        hi.append((b - x0) / s)
        sc.append(s)
    return x0s, np.concatenate(lo), np.concatenate(hi), np.concatenate(sc), np.concatenate(x0s)


def unpack(free: Sequence[Effect], boat, z: np.ndarray) -> Active:
    x0s, _, _, sc, x0 = _split(free, boat)
    vals = x0 + sc * z
    out, k = [], 0
    for e in free:
        n = len(e.params)
        out.append((e, vals[k : k + n]))
        k += n
    return out


def fit(
    prob: Problem,
    windows: Sequence[Window],
    fixed: Active,
    free: Sequence[Effect],
    mask: dict,
    *,
    z0: np.ndarray | None = None,
    max_nfev: int = 8,
    local: bool = False,
) -> FitResult:
    """Fit the parameters of ``free`` (others held at ``fixed``) on ``windows``."""
    boat = prob.boat
    _, lo, hi, sc, _ = _split(free, boat)
    z_start = np.zeros(len(lo)) if z0 is None else np.clip(z0, lo + 1e-9, hi - 1e-9)
    z_start = np.clip(z_start, lo + 1e-9, hi - 1e-9)

    def fun(z: np.ndarray) -> np.ndarray:
        return prob.vector(windows, list(fixed) + unpack(free, boat, z), mask)

    if len(free) == 1 and len(z_start) == 1 and not free[0].smooth:
        a, b = lo[0], hi[0]
        if local and z0 is not None:  # a refit: search one scale either side of the estimate
            a, b = max(a, z_start[0] - 1.0), min(b, z_start[0] + 1.0)
        res = _scalar(fun, a, b, max_nfev)
    else:
        res = least_squares(
            fun,
            z_start,
            bounds=(lo, hi),
            method="trf",
            diff_step=0.05,
            x_scale=1.0,
            max_nfev=max_nfev,
            xtol=1e-3,
            ftol=1e-4,
        )
    r = res.fun
    m, n = len(r), len(z_start)
    J = res.jac
    rho = rsd.lag1(r)
    infl = (1 + rho) / (1 - rho) if rho < 0.99 else 100.0
    s2 = 2 * res.cost / max(1, m - n)
    H = J.T @ J
    if np.linalg.cond(H) < 1e12:
        cov = np.linalg.inv(H) * s2 * max(1.0, infl)
        std = sc * np.sqrt(np.clip(np.diag(cov), 0, None))
    else:  # the data do not determine the parameter(s)
        std = np.full(n, np.inf)
    # the larger of the two: windows are the independent units, and 8-20 of them make a noisy
    # sandwich that can come out below the inflated classical estimate
    std = np.maximum(std, _cluster_std(J, r, _groups(windows, mask, prob.w), sc, n))
    if getattr(res, "plateau", None) is not None:
        std = np.maximum(np.nan_to_num(std, posinf=0.0), sc * res.plateau)
    fitted_active = unpack(free, boat, res.x)
    fitted, k = [], 0
    for e, v in fitted_active:
        nn = len(e.params)
        fitted.append((e, v, std[k : k + nn]))
        k += nn
    return FitResult(
        list(fixed) + fitted_active, fitted, float(2 * res.cost), m, int(res.nfev), str(res.message)
    )


def _groups(windows: Sequence[Window], mask: dict, weights: dict) -> np.ndarray:
    """The window of every entry of the residual vector (same order as ``rsd.vector``)."""
    win = np.concatenate([np.full(w.i1 - w.i0, j) for j, w in enumerate(windows)])
    return np.concatenate([win[mask[c]] for c in weights])


def _cluster_std(J: np.ndarray, r: np.ndarray, g: np.ndarray, sc: np.ndarray, n: int):
    """Cluster-robust (sandwich) standard errors with the replay windows as clusters."""
    H = J.T @ J
    if np.linalg.cond(H) >= 1e12:
        return np.full(n, np.inf)
    Hi = np.linalg.inv(H)
    ids = np.unique(g)
    S = np.zeros((n, n))
    for k in ids:
        s = J[g == k].T @ r[g == k]
        S += np.outer(s, s)
    G, m = len(ids), len(r)
    corr = G / max(1, G - 1) * (m - 1) / max(1, m - n)
    cov = corr * Hi @ S @ Hi
    return sc * np.sqrt(np.clip(np.diag(cov), 0, None))


class _Res:
    def __init__(self, x, fun, jac, nfev, message):
        self.x, self.fun, self.jac, self.nfev, self.message = x, fun, jac, nfev, message
        self.plateau: float | None = None
        self.cost = 0.5 * float(fun @ fun)


def _scalar(fun, lo: float, hi: float, max_nfev: int) -> _Res:
    """Bounded golden-section/Brent search of one parameter (``minimize_scalar``), for errors that
    are staircases in it; the Jacobian for the uncertainty is a central difference over +-1
    (the parameter's typical scale: wider than the steps, so it sees the trend, not a tread)."""
    from scipy.optimize import minimize_scalar

    cache: dict[float, np.ndarray] = {}

    def f(z: float) -> float:
        r = cache.get(z)
        if r is None:
            r = cache[z] = fun(np.array([z]))
        return float(r @ r)

    out = minimize_scalar(
        f,
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 0.05, "maxiter": max(6, 2 * max_nfev)},
    )
    z = float(out.x)
    f0 = f(z)
    plateau = None
    if all(abs(f(min(hi, max(lo, z + d))) - f0) <= 1e-9 * max(f0, 1e-300) for d in (-0.25, 0.25)):
        # a flat tread: the data cannot tell these values apart; take its middle, and its
        # half-width / sqrt(3) (a uniform distribution over the tread) as the uncertainty
        edges = []
        for end in (lo, hi):
            a, b = z, end  # f(a) == f0; find where it stops being so
            if abs(f(b) - f0) <= 1e-9 * max(f0, 1e-300):
                edges.append(b)
                continue
            for _ in range(4):
                m = 0.5 * (a + b)
                a, b = (m, b) if abs(f(m) - f0) <= 1e-9 * max(f0, 1e-300) else (a, m)
            edges.append(a)
        z = 0.5 * (edges[0] + edges[1])
        plateau = 0.5 * abs(edges[1] - edges[0]) / np.sqrt(3.0)
    r = fun(np.array([z])) if z not in cache else cache[z]
    h = 1.0
    a, b = max(lo, z - h), min(hi, z + h)
    J = ((fun(np.array([b])) - fun(np.array([a]))) / max(b - a, 1e-9)).reshape(-1, 1)
    res = _Res(np.array([z]), r, J, len(cache) + 2, str(out.message))
    res.plateau = plateau
    return res


def sensitivity(
    prob: Problem,
    windows: Sequence[Window],
    fixed: Active,
    cand: Effect,
    mask: dict,
    r0: np.ndarray,
) -> tuple[np.ndarray, float]:
    """Score test of one candidate at "off": one-sided finite differences give J; the Gauss-Newton
    step z* = -(J^T J)^-1 J^T r0 (clipped to the bounds) and the SSE reduction it predicts."""
    boat = prob.boat
    _, lo, hi, _, _ = _split([cand], boat)
    n = len(lo)
    J = np.zeros((len(r0), n))
    for j in range(n):
        h = 1.0 if hi[j] >= 1.0 else -1.0
        z = np.zeros(n)
        z[j] = h
        J[:, j] = (prob.vector(windows, list(fixed) + unpack([cand], boat, z), mask) - r0) / h
    g = J.T @ r0
    H = J.T @ J
    z = -np.linalg.lstsq(H, g, rcond=None)[0]
    z = np.clip(z, lo, hi)
    pred = float(r0 @ r0 - np.sum((r0 + J @ z) ** 2))
    return z, pred
