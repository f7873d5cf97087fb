"""Forward selection of effects with look-alike discrimination: add one at a time while it helps
on data not used to fit it, and only when it beats the other explanations of the same residual.

The training windows are split alternately into fit windows and held-out windows.  Each round:

1. every candidate left gets a score test at "off" (``fit.sensitivity``, all candidates in one
   world): the Gauss-Newton step and the error reduction it predicts;
2. the ``verify`` best, and the look-alikes of each (``effects.LOOKALIKES``), are fitted on the
   fit windows and replayed on the held-out windows;
3. candidates are taken in order of held-out error; one is accepted when

   a. its held-out error falls by more than ``min_gain``, and its BIC on the fit windows falls
      (BIC = m_eff ln(SSE / m) + k ln(m_eff), m_eff = m (1 - rho) / (1 + rho));
   b. its parameter is more than ``min_z`` standard errors from "off" and inside its physical
      range (not on its edge: a parameter that runs to a physical limit is not an estimate);
   c. on EVERY channel it acts on (one of the effect's declared channels where it moves the
      prediction by more than that channel's measurement noise) the held-out error falls beyond
      noise: the paired statistic of the per-window error reductions,
      t = mean / (sd / sqrt(G)) over the G held-out windows, is at least ``min_t_channel`` (1:
      the mean reduction exceeds its own standard error);
   d. it beats every fitted look-alike on the held-out windows by the same paired statistic
      on the total (weighted, Huber) error, t >= ``min_t``.  A look-alike that is a *variant of
      the same mechanism* (``effects.MECHANISMS``: another functional form of the same physical
      effect, e.g. a constant and a speed-proportional yaw damping) does not block it: when
      the two cannot be told apart, the mechanism is accepted in the variant with the best
      held-out score (the candidate, judged first because its held-out gain is highest) and the
      report says the form is undecided, with each variant's fit, whether it passes on its own,
      and the data that would decide (``Selection.forms``).  The form counts as decided only
      when the candidate beats every variant with t >= ``min_t``.

It stops when no candidate passes, when ``max_effects`` are in, or when the catalog is spent,
and says which.  All accepted effects are then refitted together on every training window.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wakefield.calibration import residuals as rsd
from wakefield.calibration.effects import (
    MECHANISMS,
    Active,
    Effect,
    catalog_for,
    evidence,
    lookalikes,
    mechanism,
)
from wakefield.calibration.fit import Problem, fit, huber, sensitivity, unpack
from wakefield.calibration.logs import Trial
from wakefield.calibration.replay import make_windows

CHANNEL_GROUPS = {"u": ("u",), "v": ("v",), "yaw": ("yaw",), "r": ("r",), "pos": ("x", "y")}


def bic(r: np.ndarray, k: int) -> float:
    m = max(2, len(r))
    sse = max(float(r @ r), 1e-300)
    rho = min(0.95, max(0.0, rsd.lag1(r)))
    m_eff = max(2.0, m * (1 - rho) / (1 + rho))
    return m_eff * math.log(sse / m) + k * math.log(m_eff)


def window_sse(res: dict, w: dict, mask: dict, n_win: int) -> dict[str, np.ndarray]:
    """Per channel group and in total: the weighted Huber SSE of every window."""
    out = {}
    tot = np.zeros(n_win)
    for g, chans in CHANNEL_GROUPS.items():
        acc = np.zeros(n_win)
        for c in chans:
            if c not in w:
                continue
            m = mask[c]
            r = np.where(np.isfinite(res[c][m]), res[c][m], 0.0) * w[c]
            acc += np.bincount(res["window"][m], weights=huber(r) ** 2, minlength=n_win)
        out[g] = acc
        tot += acc
    out["total"] = tot
    return out


def paired_t(a: np.ndarray, b: np.ndarray) -> float:
    """t statistic of the mean of a - b over windows (a > b: b is better)."""
    d = np.asarray(a, float) - np.asarray(b, float)
    if len(d) < 2:
        return 0.0
    sd = float(np.std(d, ddof=1))
    if sd == 0.0:
        return math.copysign(math.inf, float(d.mean())) if d.mean() != 0 else 0.0
    return float(d.mean() / (sd / math.sqrt(len(d))))


def acts_on(res_c: dict, res_b: dict, mask: dict, noise: dict) -> list[str]:
    """Channel groups where the candidate moves the prediction by more than the noise (RMS of
    sim_candidate - sim_base = res_candidate - res_base, same measurements)."""
    out = []
    for g, chans in CHANNEL_GROUPS.items():
        d2, n = 0.0, 0
        for c in chans:
            if c not in mask:
                continue
            m = mask[c]
            d = res_c[c][m] - res_b[c][m]
            d = d[np.isfinite(d)]
            d2 += float(np.sum(d * d))
            n += len(d)
        if n == 0:
            continue
        rms = math.sqrt(d2 / n)
        nz = noise.get(g, noise.get(chans[0], rsd.FLOOR.get(chans[0], 0.01)))
        if rms > nz:
            out.append(g)
    return out


@dataclass
class Selection:
    accepted: Active = field(default_factory=list)
    fitted: list = field(default_factory=list)  # (effect, value, std) after the joint refit
    candidates: list[dict] = field(default_factory=list)
    steps: list[dict] = field(default_factory=list)  # per accepted effect: errors removed
    discrimination: list[dict] = field(default_factory=list)
    stopped: str = ""
    convergence: dict = field(default_factory=dict)
    refused: list[dict] = field(default_factory=list)
    round_values: Active = field(default_factory=list)  # before the joint refit
    # look-alike pairs (of different mechanisms) that could not be told apart: neither added
    undecided: list[dict] = field(default_factory=list)
    # per accepted effect with variants of its mechanism among its look-alikes: each variant's
    # fit and whether the form was decided (``form``: "decided" or "undecided")
    forms: list[dict] = field(default_factory=list)


def select(
    boat,
    trials: Sequence[Trial],
    weights: dict[str, float],
    *,
    noise: dict[str, float] | None = None,
    window_s: float = 3.0,
    dt: float = 0.02,
    candidates: Sequence[str] | None = None,
    min_gain: float = 0.05,
    min_z: float = 3.0,
    min_t: float = 2.0,
    min_t_channel: float = 1.0,
    verify: int = 3,
    max_effects: int = 6,
    max_nfev: int = 20,
    round_nfev: int = 6,
    progress: Callable[[int], None] | None = None,
    log: Callable[[str], None] = lambda s: None,
) -> Selection:
    """Greedy forward selection over the catalog (see the module docstring)."""
    noise = noise or {}
    prob = Problem(boat, trials, weights, dt=dt, on_sim=progress)
    wins = make_windows(trials, window_s)
    if len(wins) < 4:
        raise ValueError("need at least four replay windows (longer trials or a shorter window)")
    w_fit, w_held = wins[0::2], wins[1::2]
    G = len(w_held)
    pool: list[Effect] = catalog_for(boat, list(candidates) if candidates else None)
    sel = Selection()
    base = prob.many(w_fit + w_held, [[]])[0]
    base_fit, base_held = _split_res(base, len(w_fit))
    m_fit = rsd.measured_mask(base_fit, weights)
    m_held = rsd.measured_mask(base_held, weights)
    r_fit = prob.vec(base_fit, m_fit)
    r_held = prob.vec(base_held, m_held)
    k_params = 0
    round_no = 0
    while True:
        if not pool:
            sel.stopped = f"round {round_no}: every catalog effect was tried"
            break
        if len(sel.accepted) >= max_effects:
            sel.stopped = (
                f"after round {round_no}: the limit of {max_effects} effects (--max-effects) "
                "was reached; later candidates were not tried"
            )
            break
        round_no += 1
        sse_fit, sse_held = float(r_fit @ r_fit), float(r_held @ r_held)
        bic0 = bic(r_fit, k_params)
        ws_base = window_sse(base_held, weights, m_held, G)
        scores = sensitivity(prob, w_fit, sel.accepted, pool, m_fit, r_fit)
        scored = sorted(zip(pool, scores, strict=True), key=lambda s: -s[1][1])
        rec = {
            e.name: {"round": round_no, "predicted_gain": pred / sse_fit} for e, (_, pred) in scored
        }
        top = [(e, z) for e, (z, pred) in scored[:verify] if pred / sse_fit >= 0.5 * min_gain]
        by_name = {e.name: (e, z) for e, (z, _) in scored}
        info: dict[str, dict] = {}

        def evaluate(
            items: list,
            nfev: int = round_nfev,
            info=info,
            rec=rec,
            r_fit=r_fit,
            base_held=base_held,
            ws_base=ws_base,
            sse_fit=sse_fit,
            sse_held=sse_held,
            bic0=bic0,
            k_params=k_params,
            round_no=round_no,
        ) -> None:
            """Fit each candidate on the fit windows, then replay all of them on the fit and
            held-out windows in one world."""
            items = [(e, z) for e, z in items if e.name not in info]
            if not items:
                return
            fits = []
            for e, z in items:
                fits.append(
                    fit(
                        prob,
                        w_fit,
                        sel.accepted,
                        [e],
                        m_fit,
                        z0=z,
                        max_nfev=nfev,
                        r_off=r_fit,
                    )  # fmt: skip
                )
            outs = prob.many(w_fit + w_held, [fr.active for fr in fits])
            for (e, _), fr, res in zip(items, fits, outs, strict=True):
                name = e.name
                res_f, res_h = _split_res(res, len(w_fit))
                rf, rh = prob.vec(res_f, m_fit), prob.vec(res_h, m_held)
                gain = 1 - float(rh @ rh) / sse_held
                dbic = bic(rf, k_params + len(e.params)) - bic0
                vals, std = fr.fitted[-1][1], fr.fitted[-1][2]
                zscore = float(np.max(np.abs(vals - e.x0(boat)) / np.maximum(std, 1e-12)))
                lo, hi = e.bounds(boat)
                at_bound = bool(np.any(np.minimum(vals - lo, hi - vals) <= 1e-3 * (hi - lo)))
                ws = window_sse(res_h, weights, m_held, G)
                chans = [g for g in acts_on(res_h, base_held, m_held, noise) if g in e.channels]
                t_ch = {g: paired_t(ws_base[g], ws[g]) for g in chans}
                info[name] = dict(e=e, fr=fr, rf=rf, rh=rh, ws=ws, res_h=res_h)
                rec[name].update(
                    {
                        "fitted": e.values(vals),
                        "uncertainty": {
                            p.name: float(x) for p, x in zip(e.params, std, strict=True)
                        },
                        "fit_gain": 1 - float(rf @ rf) / sse_fit,
                        "held_out_gain": gain,
                        "held_out_t": paired_t(ws_base["total"], ws["total"]),
                        "delta_bic": dbic,
                        "z_score": zscore,
                        "at_bound": at_bound,
                        "acts_on": chans,
                        "channel_t": t_ch,
                        "convergence": fr.convergence,
                    }
                )
                log(f"round {round_no}: {name} {e.values(vals)} held-out gain {gain:.3f}")

        evaluate(top)
        judged: set[str] = set()
        polished: set[str] = set()
        accepted = None
        while True:
            order = [
                n for n in sorted(info, key=lambda n: -rec[n]["held_out_gain"]) if n not in judged
            ]
            if not order:
                break
            name = order[0]
            c = rec[name]
            why = _own_reasons(c, min_gain, min_z, min_t_channel)
            if why:  # refused on its own: its look-alikes need not be fitted
                judged.add(name)
                c.setdefault("refused", "; ".join(why))
                continue
            # its look-alikes are fitted before it is judged (lazily: only for a candidate
            # that passes on its own); one of them may then come first
            missing = [by_name[o] for o in lookalikes(name) if o in by_name and o not in info]
            if missing:
                evaluate(missing)
                continue
            # a comparison between look-alikes is fair only between converged fits: a fit that
            # stopped on its evaluation cap (--round-nfev) is continued to --max-nfev first
            capped = [
                n
                for n in [name, *lookalikes(name)]
                if n in info
                and n not in polished
                and rec[n]["convergence"].get("status") == "max_nfev reached"
            ]
            if capped:
                items = []
                for n in capped:
                    e_n, fr_n = info[n]["e"], info[n]["fr"]
                    v = fr_n.fitted[-1][1]
                    items.append(
                        (e_n, (v - e_n.x0(boat)) / np.array([p.scale for p in e_n.params]))
                    )
                    del info[n]
                    polished.add(n)
                    judged.discard(n)  # judged again on its converged fit
                    rec[n].pop("refused", None)
                evaluate(items, nfev=max_nfev)
                continue
            judged.add(name)
            disc = []
            form_variants = {}  # variants of name's mechanism compared with it
            form_open = False  # some variant could not be told apart
            for other in lookalikes(name):
                if other not in info:
                    disc.append({"lookalike": other, "fitted": False,
                                 "evidence": evidence(name, other),
                                 "note": "not fitted this round (already in the model, not "
                                         "applicable, or not offered)"})  # fmt: skip
                    continue
                t = paired_t(info[other]["ws"]["total"], info[name]["ws"]["total"])
                oc = rec[other]
                per = {
                    g: paired_t(info[other]["ws"][g], info[name]["ws"][g]) for g in CHANNEL_GROUPS
                }
                same = mechanism(other) == mechanism(name)
                disc.append(
                    {
                        "lookalike": other,
                        "fitted": True,
                        "lookalike_values": oc["fitted"],
                        "lookalike_held_out_gain": oc["held_out_gain"],
                        "t": t,
                        "channel_t": per,
                        "evidence": evidence(name, other),
                        "same_mechanism": same,
                    }
                )
                if same:
                    # a variant of the same mechanism: another form of one physical effect.
                    # It never blocks the mechanism; whether the form is decided is reported
                    o_why = _own_reasons(oc, min_gain, min_z, min_t_channel)
                    form_variants[other] = {
                        "values": oc["fitted"],
                        "uncertainty": oc["uncertainty"],
                        "held_out_gain": oc["held_out_gain"],
                        "passes_on_its_own": not o_why,
                        "refused_on_its_own": "; ".join(o_why),
                        "t": t,
                    }
                    if not t >= min_t:  # the form is decided only by a held-out win
                        form_open = True
                    continue
                if not t >= min_t:
                    why.append(f"not told apart from {other} (t {t:.1f} < {min_t:g})")
                    pair = {name, other}
                    if not any(set(u["pair"]) == pair for u in sel.undecided):
                        sel.undecided.append(
                            {
                                "round": round_no,
                                "pair": [name, other],
                                "values": {name: c["fitted"], other: oc["fitted"]},
                                "held_out_gain": {
                                    name: c["held_out_gain"],
                                    other: oc["held_out_gain"],
                                },
                                "t": t,
                                "evidence": evidence(name, other),
                            }
                        )
            c["discrimination"] = disc
            if why:
                c.setdefault("refused", "; ".join(why))
                continue
            if form_variants:
                mech = mechanism(name)
                c["form"] = {
                    "round": round_no,
                    "mechanism": mech,
                    "description": MECHANISMS.get(mech, {}).get("description", ""),
                    "accepted": name,
                    "form": "undecided" if form_open else "decided",
                    "variants": {
                        name: {
                            "values": c["fitted"],
                            "uncertainty": c["uncertainty"],
                            "held_out_gain": c["held_out_gain"],
                            "passes_on_its_own": True,
                            "refused_on_its_own": "",
                        },
                        **form_variants,
                    },
                    "min_t": min_t,
                    "decide": MECHANISMS.get(mech, {}).get("decide", ""),
                }
            accepted = name
            break
        if accepted is not None:
            e, fr = info[accepted]["e"], info[accepted]["fr"]
            rec[accepted]["accepted"] = True
            sel.accepted = fr.active
            sel.steps.append(
                {
                    "name": accepted,
                    "held_out_gain": rec[accepted]["held_out_gain"],
                    "delta_bic": rec[accepted]["delta_bic"],
                    "round": round_no,
                }
            )
            sel.discrimination.append(
                {"name": accepted, "round": round_no, "lookalikes": rec[accepted]["discrimination"],
                 "channel_t": rec[accepted]["channel_t"]}
            )  # fmt: skip
            if "form" in rec[accepted]:
                sel.forms.append(rec[accepted]["form"])
            k_params += len(e.params)
            pool = [p for p in pool if p is not e]
            r_fit, r_held = info[accepted]["rf"], info[accepted]["rh"]
            base_held = info[accepted]["res_h"]
        for name, d in rec.items():
            d.setdefault("accepted", False)
            sel.candidates.append({"name": name, **d})
        if accepted is None:
            sel.stopped = (
                f"round {round_no}: no candidate passed (held-out gain > {min_gain:.0%}, lower "
                f"BIC, z > {min_z:g}, inside its physical range, lower held-out error on every "
                f"channel it acts on (t >= {min_t_channel:g}) and better than its look-alikes "
                f"(t >= {min_t:g}))"
            )
            break
    sel.round_values = list(sel.accepted)
    if sel.accepted:
        effs = [e for e, _ in sel.accepted]
        z0 = np.concatenate(
            [(v - e.x0(boat)) / np.array([p.scale for p in e.params]) for e, v in sel.accepted]
        )
        res_all = prob.many(wins, [sel.accepted, []])
        m_all = rsd.measured_mask(res_all[1], weights)
        r_off = prob.vec(res_all[1], m_all)
        fr = fit(prob, wins, [], effs, m_all, z0=z0, max_nfev=max_nfev, local=True, r_off=r_off)
        sel.convergence = fr.convergence
        refit = fr.active
        # the joint refit must stay inside every physical range: else keep the round values
        ok = all(
            np.all((v > lo + 1e-3 * (hi - lo)) & (v < hi - 1e-3 * (hi - lo)))
            for (e, v), (lo, hi) in zip(refit, [e.bounds(boat) for e in effs], strict=True)
        )
        if ok and not fr.convergence.get("off_kept"):
            sel.accepted, sel.fitted = refit, fr.fitted
        else:
            sel.refused.append(
                {"what": "joint refit", "values": {e.name: e.values(v) for e, v in refit},
                 "why": "left a physical range or ended worse than without the effects; the "
                        "values of the selection rounds are kept"}
            )  # fmt: skip
            sel.fitted = [(e, v, np.full(len(v), np.nan)) for e, v in sel.accepted]
    sel.convergence["worlds"] = prob.n_worlds
    sel.convergence["variants_replayed"] = prob.n_variants
    return sel


def _own_reasons(c: dict, min_gain: float, min_z: float, min_t_channel: float) -> list[str]:
    """Why a fitted candidate fails on its own (rules a-c of the module docstring); empty: it
    passes on its own."""
    why = []
    if c["held_out_gain"] <= min_gain:
        why.append(f"held-out gain {c['held_out_gain']:.1%} <= {min_gain:.0%}")
    if c["delta_bic"] >= 0:
        why.append(f"BIC does not fall (dBIC {c['delta_bic']:+.1f})")
    if c["z_score"] <= min_z:
        why.append(f"not significant (z {c['z_score']:.1f} <= {min_z:g})")
    if c["at_bound"]:
        why.append("parameter at the edge of its physical range")
    if c["convergence"].get("off_kept"):
        why.append("its fit ended worse than the effect off")
    bad_ch = [g for g, t in c["channel_t"].items() if not t >= min_t_channel]
    if bad_ch:
        why.append(
            "held-out error not lower beyond noise on "
            + ", ".join(f"{g} (t {c['channel_t'][g]:.1f})" for g in bad_ch)
        )
    return why


def _split_res(res: dict, n_fit_windows: int) -> tuple[dict, dict]:
    """Split the residual dict of (fit + held) windows into two, windows renumbered."""
    a = res["window"] < n_fit_windows
    out = []
    for m, off in ((a, 0), (~a, n_fit_windows)):
        d = {k: v[m] for k, v in res.items()}
        d["window"] = d["window"] - off
        out.append(d)
    return out[0], out[1]


__all__ = ["Selection", "select", "bic", "paired_t", "window_sse", "unpack"]
