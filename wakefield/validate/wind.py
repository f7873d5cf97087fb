"""Wind checks: Kaimal gusts measured without the generator's final rescale.

``KaimalGusts`` scales each record so that its standard deviation over the whole record is
exactly the target (it puts back the few per cent of the Kaimal variance that lie outside the
record's band), so the standard deviation of a scaled record cannot fail.  These checks undo that
scale (multiply by ``sqrt(band_variance_fraction)``, the factor the field reports) and compare
what is left with closed forms of the Kaimal spectrum:

* the record's variance against the integral of the spectrum over the record's frequency lines
  (deterministic: the generator's amplitudes do not depend on the seed);
* the variance over 10-minute windows, averaged over many seeds, against its expectation
  ``int S(f) (1 - sinc^2(pi f W)) df``: a statistic with a sampling error, stated;
* the Welch spectrum averaged over the seeds against ``S(f)`` in five frequency bands.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wakefield.validate.core import Context, Result, check

MEAN, STD = 10.0, 1.5  # m/s, the gusts of tests/test_wind_fields.py
WINDOW = 600.0  # s
T_WIND = "tests/test_wind_fields.py"


def _gusts(seed: int):
    from wakefield.fields.registry import BuildContext
    from wakefield.fields.wind import build

    ctx = BuildContext(base_dir=Path("."), seed=seed, source_file="s.yaml")
    return build([{"type": "gusts", "mean_speed": MEAN, "std": STD, "seed": 0}], ctx)


def _kaimal_integral(f1: float, f2: float, a: float) -> float:
    """int_f1^f2 S(f) df / std^2 for S = std^2 4a / (1 + 6 a f)^(5/3): closed form."""
    return (1 + 6 * a * f1) ** (-2 / 3) - (1 + 6 * a * f2) ** (-2 / 3)


@check("wind", cost=3.0)
def kaimal_gusts(ctx: Context) -> list[Result]:
    """Kaimal gusts (10 m/s, std 1.5 m/s) without the rescale: record variance, 10-minute
    variance over seeds, and the spectrum."""
    from scipy.integrate import quad
    from scipy.signal import welch

    from wakefield.fields.wind import kaimal_spectrum

    n_seeds = 128 if ctx.full else 32
    g0 = _gusts(0)
    a = g0.length_scale / g0.mean_speed
    df = 1.0 / g0.period
    f_nyq = 0.5 / g0.dt
    # lines k = 1 .. n/2 - 1 (no mean, no Nyquist term): midpoint rule over [df/2, f_nyq - df/2]
    band_ref = _kaimal_integral(0.5 * df, f_nyq - 0.5 * df, a)
    w_ref = quad(
        lambda f: float(kaimal_spectrum(f, 1.0, g0.length_scale, MEAN))
        * (1.0 - np.sinc(f * WINDOW) ** 2),
        0.5 * df, f_nyq - 0.5 * df, limit=400, points=[1 / WINDOW, 10 / WINDOW],
    )[0]  # fmt: skip
    fs = 1.0 / g0.dt
    n_win = int(round(WINDOW * fs))
    edges = np.logspace(np.log10(0.02), np.log10(2.0), 6)
    rec_var, win_var, spec, agree = [], [], [], 0.0
    for s in range(n_seeds):
        g = g0 if s == 0 else _gusts(s)
        unscale = math.sqrt(g.band_variance_fraction[0])
        t = np.arange(g.n) * g.dt
        x = g.fluctuations(t)[0] * unscale
        if s < 4:  # the Field interface gives the same series (from 0 deg: along -y)
            for tt in (t[17], t[g.n // 2], t[-3]):
                v = g.sample(np.array([[0.0, 0.0, 3.0]]), float(tt))["velocity"][0, 1]
                agree = max(agree, abs(-v * unscale - x[int(round(tt / g.dt))]))
        rec_var.append(float(np.mean(x**2) - np.mean(x) ** 2) / STD**2)
        w = x[: (g.n // n_win) * n_win].reshape(-1, n_win)
        win_var.extend((w.var(axis=1) / STD**2).tolist())
        f, P = welch(x, fs=fs, nperseg=4096)
        S = kaimal_spectrum(f, STD, g.length_scale, MEAN)
        spec.append([P[(f >= lo) & (f < hi)].sum() / S[(f >= lo) & (f < hi)].sum()
                     for lo, hi in zip(edges[:-1], edges[1:], strict=True)])  # fmt: skip
    rec_var = np.array(rec_var)
    out = [
        Result("wind.gust_sample_agreement", "gusts: sample() vs the record (|Δu|, m/s)",
               agree, "m/s", tol=1e-9, tol_kind="le", fmt=".1e", ref_text="same series",
               test=f"{T_WIND}::test_gusts_have_the_target_std_over_a_long_record"),
        Result("wind.gust_record_variance", "gusts, unscaled record: variance / σ² vs the "
               "Kaimal integral over the record's lines", float(rec_var[:32].max()), "",
               reference=band_ref, ref_text="∫S df closed form", tol=1e-3, tol_kind="rel",
               fmt=".4f", test=f"{T_WIND}::test_gust_spectrum_follows_kaimal",
               details={"spread_over_seeds": float(rec_var.max() - rec_var.min()),
                        "band_variance_fraction": g0.band_variance_fraction[0]},
               note="deterministic amplitudes √(2 S(f_k) df): the record variance does not "
               "depend on the seed (spread over seeds is round-off), so this checks the "
               "amplitudes and the FFT scaling against the spectrum's closed-form integral"),
    ]  # fmt: skip
    per_seed = len(win_var) // n_seeds
    for n, sfx in ((32, ""), (128, "_full")) if ctx.full else ((32, ""),):
        wv = np.array(win_var[: n * per_seed])
        sp = np.array(spec[:n])
        wv_mean = float(wv.mean())
        wv_se = float(wv.std(ddof=1) / math.sqrt(wv.size))
        sp_mean = sp.mean(axis=0)
        sp_se = sp.std(axis=0, ddof=1) / math.sqrt(n)
        worst = int(np.argmax(np.abs(sp_mean - 1.0)))
        full = bool(sfx)
        out += [
            Result(f"wind.gust_window_variance{sfx}", "gusts, unscaled: variance over 10-min "
                   f"windows / σ², mean over {wv.size} windows ({n} seeds)", wv_mean, "",
                   reference=w_ref, ref_text="∫S (1 − sinc²(π f W)) df",
                   tol=max(3 * wv_se / w_ref, 1e-3), tol_kind="rel", fmt=".4f", full_only=full,
                   test=f"{T_WIND}::test_gusts_have_the_target_std_over_a_long_record",
                   details={"standard_error": wv_se, "windows": int(wv.size)},
                   note=f"tolerance: 3 standard errors of the mean ({wv_se:.4f}, the sampling "
                   "error of the windows); one window's standard deviation scatters by "
                   f"{50 * wv.std(ddof=1) / wv_mean:.1f} %"),
            Result(f"wind.gust_spectrum{sfx}", "gusts, unscaled: Welch / Kaimal in five bands "
                   f"of 0.02-2 Hz, worst band mean over {n} seeds − 1",
                   float(sp_mean[worst] - 1.0), "%", reference=0.0, ref_text="Kaimal S(f)",
                   tol=float(3 * sp_se[worst]) + 0.01, tol_kind="abs", fmt="+.1f",
                   scale=100.0, full_only=full, test=f"{T_WIND}::test_gust_spectrum_follows_"
                   "kaimal", details={"band_edges_hz": edges.tolist(), "mean": sp_mean.tolist(),
                                      "standard_error": sp_se.tolist()},
                   note="tolerance: 3 standard errors over the seeds plus 1 % for the Hann "
                   "window's leakage at the low band (4096-sample segments, 0.005 Hz bins)"),
        ]  # fmt: skip
    _plot(ctx, g0)
    return out


def _plot(ctx: Context, g) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.signal import welch

    x = g.fluctuations(np.arange(g.n) * g.dt)[0] * math.sqrt(g.band_variance_fraction[0])
    f, P = welch(x, fs=1.0 / g.dt, nperseg=4096)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.loglog(f[1:], P[1:], label="unscaled record, Welch (seed 0)")
    ax.loglog(f[1:], g.target_spectrum(f[1:]), "k--", label="Kaimal target")
    ax.set_xlabel("f (Hz)")
    ax.set_ylabel("S (m²/s²/Hz)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(ctx.png("kaimal_spectrum.png"), dpi=100)
    plt.close(fig)
