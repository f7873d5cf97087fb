"""Calibration outputs in the run directory: ``report.json``, ``report.md``, plots and
``boat_calibrated.yaml``.  Each file is written as soon as its content is known, so a run that
fails half-way leaves readable partial outputs (``report.json`` carries ``"status"``)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from wakefield.calibration.effects import Active
from wakefield.calibration.residuals import STAT_CHANNELS

UNITS = {"sog": "m/s", "u": "m/s", "v": "m/s", "yaw": "rad", "r": "rad/s", "pos": "m"}


def write_json(out: Path, report: dict[str, Any]) -> Path:
    p = out / "report.json"
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(_clean(report), indent=2), encoding="utf-8")
    tmp.replace(p)
    return p


def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, np.floating | float):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _table(before: dict, after: dict, split: str) -> list[str]:
    rows = [
        "| channel | MAE before | MAE after | RMSE before | RMSE after | unit |",
        "|---|---|---|---|---|---|",
    ]
    b, a = before.get(split, {}), after.get(split, {})
    for c in STAT_CHANNELS:
        if c in b and c in a:
            rows.append(
                f"| {c} | {b[c]['mae']:.4f} | {a[c]['mae']:.4f} | {b[c]['rmse']:.4f} | "
                f"{a[c]['rmse']:.4f} | {UNITS[c]} |"
            )
    return rows


def write_markdown(out: Path, report: dict[str, Any], plots: Sequence[str]) -> Path:
    lines = [f"# Calibration of {report['boat']['name']}", ""]
    lines += [
        f"Boat file: `{report['boat']['file']}`; training logs: "
        + ", ".join(f"`{t}`" for t in report["logs"]["train"])
        + "; validation logs: "
        + (
            ", ".join(f"`{t}`" for t in report["logs"]["validate"])
            or "none (held-out windows of the training logs)"
        ),
        "",
        f"Replay: sliding windows of {report['settings']['window_s']} s re-initialised "
        f"from the measured state, physics step {report['settings']['dt']} s.",
        "",
    ]
    pr = report.get("protocol") or {}
    if pr:
        lines += [
            "## Protocol",
            "",
            f"- design (looked at while the catalog or the boat file was made): "
            f"{', '.join(pr.get('design') or []) or 'none declared'}",
            f"- fit (effects chosen and fitted): {', '.join(pr.get('fit') or [])}",
            f"- validation (replayed once, at the end): {', '.join(pr.get('validate') or [])}",
            f"- {pr.get('rule', '')}",
            "",
        ]
    for split in ("train", "validate"):
        lines += [f"## Error before and after, {split}", ""]
        lines += _table(report["before"], report["after"], split) + [""]
    lines += ["## Effects added", ""]
    if not report["effects_added"]:
        lines += ["None: no candidate lowered the held-out error enough (see below).", ""]
    for e in report["effects_added"]:
        ps = ", ".join(
            f"{k} = {v:.4g} ± {e['uncertainty'][k]:.2g} {e['units'][k]}"
            for k, v in e["parameters"].items()
        )
        gain = e.get("held_out_gain")
        form = (
            f" Form undecided: another form of `{e['mechanism']}` fits as well (below)."
            if e.get("form") == "undecided"
            else ""
        )
        lines.append(
            f"- **{e['name']}** ({e['kind']}): {ps}; {e['description']}; held-out "
            f"error removed {'-' if gain is None else f'{100 * gain:.1f} %'}.{form}"
        )
    lines += [
        "",
        "## Candidates",
        "",
        "| effect | round | predicted gain | held-out gain | dBIC | z | accepted |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in report["candidates"]:
        hg, db, z = c.get("held_out_gain"), c.get("delta_bic"), c.get("z_score")
        zs = "" if z is None else f"{z:.1f}" + (" (at a bound)" if c.get("at_bound") else "")
        lines.append(
            f"| {c['name']} | {c['round']} | {c['predicted_gain']:.3f} | "
            f"{'' if hg is None else f'{hg:.3f}'} | {'' if db is None else f'{db:.1f}'} | "
            f"{zs} | {'yes' if c['accepted'] else 'no'} |"
        )
    lines += ["", f"Stopped: {report.get('stopped') or 'not recorded'}", ""]
    lines += _discrimination(report)
    lines += _horizons(report)
    conv = report.get("convergence") or {}
    if conv:
        lines += [
            "## Optimiser",
            "",
            f"Joint refit: status {conv.get('status', '-')}, {conv.get('evaluations', '-')} "
            f"evaluations (limit {conv.get('max_nfev', '-')}), {conv.get('message', '')}.  "
            f"Whole calibration: {conv.get('worlds', '-')} worlds, "
            f"{conv.get('variants_replayed', '-')} model variants replayed; "
            f"{report.get('cost', {}).get('boat_steps', '-')} boat-steps, "
            f"{report.get('cost', {}).get('wall_s', float('nan')):.0f} s wall.",
            "",
        ]
    if report.get("refused"):
        lines += ["## Refused", ""]
        lines += [f"- {r['what']}: {r['why']}" for r in report["refused"]] + [""]
    if report.get("warnings"):
        lines += ["## Warnings", ""] + [f"- {w}" for w in report["warnings"]] + [""]
    lines += ["## What is left", "", report.get("remaining", ""), ""]
    if report.get("issues"):
        lines += ["## Log problems found (left out)", ""]
        for name, iss in report["issues"].items():
            for i in iss:
                lines.append(
                    f"- `{name}` {i['t0']:.1f}-{i['t1']:.1f} s: {i['kind']}: {i['detail']}"
                )
        lines.append("")
    if plots:
        lines += ["## Plots", ""] + [f"![{Path(p).stem}]({Path(p).name})" for p in plots] + [""]
    p = out / "report.md"
    p.write_text("\n".join(lines), encoding="utf-8")
    return p


def _forms(report: dict[str, Any]) -> list[str]:
    """Each accepted mechanism that has several forms in the catalog: every variant's fit."""
    fs = report.get("forms") or []
    if not fs:
        return []
    out = [
        "## Forms of the accepted mechanisms",
        "",
        "Variants of one mechanism (functional forms of the same physical effect) are not "
        "look-alikes of different mechanisms: when they cannot be told apart the mechanism is "
        "accepted in the variant with the best held-out score and its form is undecided.",
        "",
    ]
    for f in fs:
        out.append(
            f"**{f['mechanism']}** (round {f['round']}; {f['description']}): accepted as "
            f"`{f['accepted']}`, form **{f['form']}**."
        )
        out += [
            "",
            "| variant | fitted (± 1 σ) | held-out gain | passes on its own | t against the "
            "accepted |",
            "|---|---|---|---|---|",
        ]
        for name, v in f["variants"].items():
            vals = ", ".join(
                f"{k} = {x:.3g} ± {v['uncertainty'].get(k, float('nan')):.2g}"
                for k, x in v["values"].items()
            )
            ok = "yes" if v["passes_on_its_own"] else f"no ({v['refused_on_its_own']})"
            t = "-" if "t" not in v else f"{v['t']:.1f}"
            out.append(f"| {name} | {vals} | {100 * v['held_out_gain']:.1f} % | {ok} | {t} |")
        out += ["", f"What would decide the form: {f['decide']}.", ""]
    return out


def _discrimination(report: dict[str, Any]) -> list[str]:
    out = _forms(report)
    und = report.get("undecided") or []
    if und:
        out += [
            "## Undecided look-alikes",
            "",
            "The first of each pair passed every test on its own but the held-out windows "
            "could not tell it from its look-alike of another mechanism (paired t below the "
            "threshold): neither was added.",
            "",
        ]
        for u in und:
            a, b = u["pair"]
            va = ", ".join(f"{k} = {v:.3g}" for k, v in u["values"][a].items())
            vb = ", ".join(f"{k} = {v:.3g}" for k, v in u["values"][b].items())
            out.append(
                f"- round {u['round']}: **{a}** ({va}, held-out gain "
                f"{100 * u['held_out_gain'][a]:.1f} %) or **{b}** ({vb}, "
                f"{100 * u['held_out_gain'][b]:.1f} %): t = {u['t']:.1f}.  {u['evidence']}."
            )
        out.append("")
    for i, d in enumerate(report.get("discrimination") or []):
        if i == 0:
            out += ["## Look-alikes of each accepted effect (held-out windows)", ""]
        ch = ", ".join(f"{g} t {t:.1f}" for g, t in d.get("channel_t", {}).items())
        out.append(f"**{d['name']}** (round {d['round']}): lower held-out error on {ch or '-'}")
        out.append("")
        out += [
            "| look-alike | fitted | its held-out gain | t (look-alike worse) | evidence |",
            "|---|---|---|---|---|",
        ]
        for la in d.get("lookalikes", []):
            if not la.get("fitted"):
                out.append(f"| {la['lookalike']} | - | - | - | {la['note']} |")
                continue
            vals = ", ".join(f"{k} = {v:.3g}" for k, v in la["lookalike_values"].items())
            same = " (a variant of the same mechanism)" if la.get("same_mechanism") else ""
            out.append(
                f"| {la['lookalike']}{same} | {vals} | "
                f"{100 * la['lookalike_held_out_gain']:.1f} % | {la['t']:.1f} | {la['evidence']} |"
            )
        out.append("")
    return out


def _horizons(report: dict[str, Any]) -> list[str]:
    h = report.get("horizons")
    if not h:
        return []
    out = [
        "## Validation error by horizon (RMSE)",
        "",
        "| horizon | model | pos (m) | u (m/s) | v (m/s) | r (rad/s) | yaw (rad) | sog (m/s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, rows in h.items():
        for m in ("declared", "fitted", "final"):
            st = rows.get(m, {})
            cells = " | ".join(
                f"{st[c]['rmse']:.3f}" if c in st else "-"
                for c in ("pos", "u", "v", "r", "yaw", "sog")
            )
            out.append(f"| {label} ({rows.get('windows', '?')} windows) | {m} | {cells} |")
    return out + [""]


def plot(
    out: Path,
    name: str,
    t: np.ndarray,
    meas: dict,
    before: list[dict],
    after: list[dict],
    windows: Sequence,
    title: str,
) -> list[str]:
    """Measured vs simulated (before, after) per channel, and the residuals before and after."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chans = ("u", "v", "r", "yaw")
    fig, axes = plt.subplots(len(chans), 2, figsize=(12, 9), sharex=True)
    for row, c in enumerate(chans):
        ax, axr = axes[row]
        ax.plot(t, meas[c], "k.", ms=2, label="measured")
        for j, w in enumerate(windows):
            tt = t[w.i0 : w.i1]
            ax.plot(tt, before[j][c], "C3", lw=1, label="before" if j == 0 else None)
            ax.plot(tt, after[j][c], "C0", lw=1, label="after" if j == 0 else None)
            m = meas[c][w.i0 : w.i1]
            d0, d1 = before[j][c] - m, after[j][c] - m
            if c == "yaw":
                d0 = (d0 + math.pi) % (2 * math.pi) - math.pi
                d1 = (d1 + math.pi) % (2 * math.pi) - math.pi
            axr.plot(tt, d0, "C3", lw=1)
            axr.plot(tt, d1, "C0", lw=1)
        ax.set_ylabel(f"{c} [{UNITS[c]}]")
        axr.set_ylabel(f"residual {c}")
        axr.axhline(0.0, color="k", lw=0.5)
    axes[0][0].legend(loc="best", fontsize=8)
    axes[-1][0].set_xlabel("t [s]")
    axes[-1][1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    p = out / f"replay_{name}.png"
    fig.savefig(p, dpi=80)
    plt.close(fig)
    return [str(p)]


def write_boat(
    out: Path, boat_file: str, cfg_after, active: Active, fitted: list, source: str
) -> Path:
    """The calibrated boat file: the boat effects applied to the boat, every number's origin in
    the header; environment and sensor effects (not part of a boat) listed there too."""
    data = cfg_after.model_dump(mode="json", exclude_defaults=True)
    head = [
        f"# Calibrated from {boat_file} by `wakefield calibrate` on {source}.",
        "# Changed by the calibration (value ± 1 sigma, cluster-robust, docs/calibration.md):",
    ]
    for e, v, s in fitted:
        for p, x, sx in zip(e.params, v, s, strict=True):
            where = {
                "boat": "in this file"
                if e.in_boat_file
                else "NOT in this file: it varies along the trial, which a boat file cannot hold",
                "actuator": "NOT in this file: an ESC or autopilot output setting",
                "environment": "NOT in this file: a scenario field",
                "sensor": "NOT in this file: a property of the logs",
            }[e.kind]
            head.append(f"#   {e.name}.{p.name} = {x:.5g} ± {sx:.2g} {p.unit} ({where})")
    if not fitted:
        head.append("#   nothing: the declared model already explains the logs")
    head.append("# Every other number is the input boat file's (see its comments for sources).")
    p = out / "boat_calibrated.yaml"
    p.write_text("\n".join(head) + "\n" + yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p
