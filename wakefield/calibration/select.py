"""Forward selection of effects: add one at a time while it helps on data not used to fit it.

The training windows are split alternately into fit windows and held-out windows.  Each round:

1. every candidate left gets a score test at "off" (``fit.sensitivity``: one replay per
   parameter: the Gauss-Newton step and the error reduction it predicts);
2. the ``verify`` best are fitted (least squares) on the fit windows and replayed on the
   held-out windows;
3. the one with the lowest held-out error is accepted when its held-out error falls by more
   than ``min_gain`` AND its Bayesian information criterion on the fit windows falls,
   BIC = m_eff ln(SSE / m) + k ln(m_eff) with
   m_eff = m (1 - rho) / (1 + rho) the effective number of (autocorrelated) residuals, AND its
   parameter differs from "off" by more than ``min_z`` standard errors.

It stops when no candidate passes.  All accepted effects are then refitted together on every
training window, with uncertainties (``fit.fit``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wakefield.calibration import residuals as rsd
from wakefield.calibration.effects import Active, Effect, catalog_for
from wakefield.calibration.fit import Problem, fit, huber, sensitivity
from wakefield.calibration.logs import Trial
from wakefield.calibration.replay import make_windows


def bic(r: np.ndarray, k: int) -> float:
    m = max(2, len(r))
    sse = max(float(r @ r), 1e-300)
    rho = min(0.95, max(0.0, rsd.lag1(r)))
    m_eff = max(2.0, m * (1 - rho) / (1 + rho))
    return m_eff * math.log(sse / m) + k * math.log(m_eff)


@dataclass
class Selection:
    accepted: Active = field(default_factory=list)
    fitted: list = field(default_factory=list)  # (effect, value, std) after the joint refit
    candidates: list[dict] = field(default_factory=list)
    steps: list[dict] = field(default_factory=list)  # per accepted effect: errors removed
    stopped: str = ""


def select(
    boat,
    trials: Sequence[Trial],
    weights: dict[str, float],
    *,
    window_s: float = 6.0,
    dt: float = 0.01,
    candidates: Sequence[str] | None = None,
    min_gain: float = 0.05,
    min_z: float = 3.0,
    verify: int = 2,
    max_effects: int = 3,
    max_nfev: int = 8,
    progress: Callable[[int], None] | None = None,
    log: Callable[[str], None] = lambda s: None,
) -> Selection:
    """Greedy forward selection over the catalog (see the module docstring)."""
    prob = Problem(boat, trials, weights, dt=dt, on_sim=progress)
    wins = make_windows(trials, window_s)
    if len(wins) < 2:
        raise ValueError("need at least two replay windows (longer trials or a shorter window)")
    w_fit, w_held = wins[0::2], wins[1::2]
    pool: list[Effect] = catalog_for(boat, list(candidates) if candidates else None)
    sel = Selection()
    base_fit = prob.residuals(w_fit, [])
    base_held = prob.residuals(w_held, [])
    m_fit = rsd.measured_mask(base_fit, weights)
    m_held = rsd.measured_mask(base_held, weights)
    r_fit = huber(rsd.vector(base_fit, weights, m_fit))
    r_held = huber(rsd.vector(base_held, weights, m_held))
    k_params = 0
    round_no = 0
    while pool and len(sel.accepted) < max_effects:
        round_no += 1
        sse_fit, sse_held = float(r_fit @ r_fit), float(r_held @ r_held)
        bic0 = bic(r_fit, k_params)
        scored = []
        for e in pool:
            z, pred = sensitivity(prob, w_fit, sel.accepted, e, m_fit, r_fit)
            scored.append((pred, e, z))
        scored.sort(key=lambda s: -s[0])
        rec = {
            pred_e.name: {"round": round_no, "predicted_gain": pred / sse_fit}
            for pred, pred_e, _ in scored
        }
        tried = []
        for pred, e, z in scored[:verify]:
            if pred / sse_fit < 0.5 * min_gain:
                continue
            fr = fit(prob, w_fit, sel.accepted, [e], m_fit, z0=z, max_nfev=max_nfev)
            rf = prob.vector(w_fit, fr.active, m_fit)
            rh = prob.vector(w_held, fr.active, m_held)
            gain = 1 - float(rh @ rh) / sse_held
            dbic = bic(rf, k_params + len(e.params)) - bic0
            vals, std = fr.fitted[-1][1], fr.fitted[-1][2]
            zscore = float(np.max(np.abs(vals - e.x0(boat)) / np.maximum(std, 1e-12)))
            lo, hi = e.bounds(boat)
            # a parameter that ran to its bound is not an estimate: the data want more than the
            # effect allows, i.e. something else is missing
            at_bound = bool(np.any(np.minimum(vals - lo, hi - vals) <= 1e-3 * (hi - lo)))
            rec[e.name].update(
                {
                    "fitted": e.values(vals),
                    "fit_gain": 1 - float(rf @ rf) / sse_fit,
                    "held_out_gain": gain,
                    "delta_bic": dbic,
                    "z_score": zscore,
                    "at_bound": at_bound,
                }
            )
            log(
                f"round {round_no}: {e.name} {e.values(vals)} held-out gain {gain:.3f}, "
                f"dBIC {dbic:.1f}"
            )
            if zscore > min_z and not at_bound:
                tried.append((gain, dbic, e, fr, rf, rh))
        tried.sort(key=lambda s: -s[0])
        accepted = False
        if tried and tried[0][0] > min_gain and tried[0][1] < 0:
            gain, dbic, e, fr, rf, rh = tried[0]
            accepted = True
            rec[e.name]["accepted"] = True
            sel.accepted = fr.active
            sel.steps.append(
                {"name": e.name, "held_out_gain": gain, "delta_bic": dbic, "round": round_no}
            )
            k_params += len(e.params)
            pool = [p for p in pool if p is not e]
            r_fit, r_held = rf, rh
        for name, d in rec.items():
            d.setdefault("accepted", False)
            sel.candidates.append({"name": name, **d})
        if not accepted:
            sel.stopped = (
                f"round {round_no}: no candidate lowers the held-out error by more "
                f"than {min_gain:.0%} with a lower BIC and a significant parameter inside its "
                "bounds"
            )
            break
    if sel.accepted:
        effs = [e for e, _ in sel.accepted]
        z0 = np.concatenate(
            [(v - e.x0(boat)) / np.array([p.scale for p in e.params]) for e, v in sel.accepted]
        )
        m_all = rsd.measured_mask(prob.residuals(wins, sel.accepted), weights)
        fr = fit(prob, wins, [], effs, m_all, z0=z0, max_nfev=max_nfev, local=True)
        sel.accepted = fr.active
        sel.fitted = fr.fitted
    return sel
