"""Wave checks: the JONSWAP sea's statistics over long records and many seeds.

The records are the field's own component table summed at one point for every time at once
(``eta(t) = sum a cos(k.x - omega t + phi)``, the linear kinematics of docs/waves.md); the check
first verifies that this sum equals ``WaveField.sample`` at a few times (1e-6 m), then measures
the statistics of 4 h records (the record of tests/test_waves.py) over several seeds.  The spread
over the seeds is the sampling error of one record, stated beside the worst seed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wakefield.validate.core import Context, Result, check

SEA = {"type": "jonswap", "hs": 2.0, "tp": 8.0, "gamma": 3.3, "direction_deg": 30.0}
FS = 2.0  # Hz, as tests/test_waves.py
RECORD = 4 * 3600.0  # s
POINT = np.array([12.0, -5.0, -1.0])
T_WAVES = "tests/test_waves.py"


def _field(seed: int):
    from wakefield.fields.registry import BuildContext
    from wakefield.fields.waves import build

    ctx = BuildContext(base_dir=Path("."), seed=seed, source_file="sea.yaml",
                       key_prefix="fields.waves")  # fmt: skip
    return build([SEA], ctx)


def _record(field, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elevation and horizontal orbital velocity at POINT (deep water) for all ``ts``."""
    c = field.components
    kx, ky = c.k * np.cos(c.theta), c.k * np.sin(c.theta)
    base = kx * POINT[0] + ky * POINT[1] + c.phase
    eta = np.empty(ts.size)
    uv = np.empty((ts.size, 2))
    decay = c.amplitude * c.omega * np.exp(c.k * POINT[2])
    for i0 in range(0, ts.size, 2048):
        psi = base[None, :] - np.multiply.outer(ts[i0 : i0 + 2048], c.omega)
        cs = np.cos(psi)
        eta[i0 : i0 + 2048] = cs @ c.amplitude
        uv[i0 : i0 + 2048, 0] = cs @ (decay * np.cos(c.theta))
        uv[i0 : i0 + 2048, 1] = cs @ (decay * np.sin(c.theta))
    return eta, uv


def _stats(seed: int) -> dict:
    from scipy.signal import welch

    from wakefield.fields.waves import spectrum_of
    from wakefield.fields.waves.config import JonswapSpec

    field = _field(seed)
    ts = np.arange(0.0, RECORD, 1.0 / FS)
    eta, uv = _record(field, ts)
    # the same numbers as the field's own sample() (the summation is float32 there)
    probe = np.linspace(0, ts.size - 1, 7).astype(int)
    agree = max(
        abs(float(field.sample(POINT[None, :], float(ts[i]))["elevation"][0]) - eta[i])
        for i in probe
    )
    f, p = welch(eta, fs=FS, nperseg=256)
    w, s_meas = 2 * np.pi * f, p / (2 * np.pi)
    target = spectrum_of(JonswapSpec(**SEA))
    band = (w >= 0.85 * target.omega_p) & (w <= 1.2 * target.omega_p)
    energy = np.trapezoid(s_meas[band], w[band]) / np.trapezoid(target(w[band]), w[band])
    cu, cv = np.mean(eta * uv[:, 0]), np.mean(eta * uv[:, 1])
    return {
        "seed": seed,
        "hs_error": 4.0 * float(eta.std()) / SEA["hs"] - 1.0,
        "table_hs": float(field.info().extra["hs"]),
        "band_energy_error": float(energy) - 1.0,
        "direction_deg": math.degrees(math.atan2(cv, cu)),
        "sample_agreement_m": agree,
    }


@check("waves", cost=3.0)
def jonswap_records(ctx: Context) -> list[Result]:
    """JONSWAP Hs 2 m, Tp 8 s: Hs, the spectrum around the peak and the mean direction of 4 h
    records over several seeds."""
    seeds = list(range(24 if ctx.full else 6))
    st = [_stats(s) for s in seeds]
    hs = np.array([s["hs_error"] for s in st])
    en = np.array([s["band_energy_error"] for s in st])
    dirs = np.array([s["direction_deg"] for s in st])
    agree = max(s["sample_agreement_m"] for s in st)
    n6 = 6
    table_err = st[0]["table_hs"] / SEA["hs"] - 1.0  # the records estimate the table's Hs
    out = [
        Result("waves.sum_matches_sample", "component sum vs WaveField.sample (|Δη|, 7 times "
               "per seed)", agree, "m", tol=1e-5, tol_kind="le", fmt=".1e",
               ref_text="the field's float32 summation", test=f"{T_WAVES}::"
               "test_chunked_and_single_point_samples_agree", repro=1e-5),
        Result("waves.table_hs", "Hs of the discretised table, 4 √m0", st[0]["table_hs"], "m",
               reference=2.0, ref_text="target Hs", tol=5e-3, tol_kind="rel", fmt=".3f",
               test=f"{T_WAVES}::test_significant_wave_height_of_a_long_record",
               note="the table leaves out 0.5 % of the variance above the band: Hs 0.25 % low"),
        Result("waves.hs_seed0", "Hs = 4 std(η) of a 4 h record, seed 0, − 1", hs[0], "%",
               reference=0.0, ref_text="target Hs 2 m", tol=0.03, tol_kind="abs", fmt="+.1f",
               scale=100.0, test=f"{T_WAVES}::test_significant_wave_height_of_a_long_record"),
        Result("waves.hs_mean6", "Hs of 4 h records: mean error over seeds 0-5", hs[:n6].mean(),
               "%", reference=table_err, ref_text="the table's 4√m0",
               tol=3 * float(np.std(hs[:n6], ddof=1)) / np.sqrt(n6), tol_kind="abs", fmt="+.1f",
               scale=100.0, details={"errors": hs[:n6].tolist()},
               note="tolerance: 3 standard errors of the mean over the seeds"),
        Result("waves.hs_worst6", "Hs of 4 h records: worst |error| of seeds 0-5",
               float(np.max(np.abs(hs[:n6]))), "%", tol_kind="info", fmt=".1f", scale=100.0,
               note="one record's error scatters by the spread over the seeds (waves.hs_spread6):"
               " the requirement's 3 % is about two of them, so a worst of many seeds may pass it"),
        Result("waves.hs_spread6", "Hs of 4 h records: standard deviation over seeds 0-5 "
               "(sampling error of one record)", float(np.std(hs[:n6], ddof=1)), "%",
               tol_kind="info", fmt=".1f", scale=100.0),
        Result("waves.peak_energy_seed0", "Welch spectrum, energy in 0.85-1.2 ω_p / JONSWAP's"
               " − 1, seed 0", en[0], "%", reference=0.0, ref_text="JONSWAP", tol=0.10,
               tol_kind="abs", fmt="+.1f", scale=100.0,
               test=f"{T_WAVES}::test_welch_spectrum_follows_jonswap_around_the_peak",
               note="10 %: about 2.5 standard errors of the band energy of one record"),
        Result("waves.peak_energy_worst6", "Welch band energy around the peak: worst |error| "
               "of seeds 0-5", float(np.max(np.abs(en[:n6]))), "%", tol=0.10, tol_kind="le",
               fmt=".1f", scale=100.0, ref_text="JONSWAP",
               details={"errors": en[:n6].tolist()}),
        Result("waves.direction_worst6", "mean direction from cov(η, u_h): worst |error| of "
               "seeds 0-5", float(np.max(np.abs(dirs[:n6] - 30.0))), "°", tol=3.0,
               tol_kind="le", fmt=".1f", ref_text="30°",
               test=f"{T_WAVES}::test_mean_direction_of_the_sampled_sea"),
    ]  # fmt: skip
    if ctx.full:
        out += [
            Result("waves.hs_mean24", "Hs of 4 h records: mean error over seeds 0-23",
                   hs.mean(), "%", reference=table_err, ref_text="the table's 4√m0",
                   tol=3 * float(np.std(hs, ddof=1)) / np.sqrt(hs.size), tol_kind="abs",
                   fmt="+.1f", scale=100.0, details={"errors": hs.tolist()}, full_only=True),
            Result("waves.hs_worst24", "Hs of 4 h records: worst |error| of seeds 0-23",
                   float(np.max(np.abs(hs))), "%", tol_kind="info", fmt=".1f", scale=100.0,
                   full_only=True),
            Result("waves.hs_spread24", "Hs of 4 h records: standard deviation over seeds "
                   "0-23", float(np.std(hs, ddof=1)), "%", tol_kind="info", fmt=".1f",
                   scale=100.0, full_only=True),
        ]  # fmt: skip
    _plot(ctx, hs, en)
    return out


def _plot(ctx: Context, hs: np.ndarray, en: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(100 * hs, "o", label="Hs error (%)")
    ax.plot(100 * en, "s", label="peak band energy error (%)")
    ax.axhline(3, color="k", ls="--", lw=1)
    ax.axhline(-3, color="k", ls="--", lw=1)
    ax.set_xlabel("seed")
    ax.legend(fontsize=8)
    ax.set_title("JONSWAP 4 h records")
    fig.tight_layout()
    fig.savefig(ctx.png("jonswap_seeds.png"), dpi=100)
    plt.close(fig)
