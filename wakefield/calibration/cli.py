"""``wakefield calibrate --boat BOAT.yaml --log TRIAL... [--validate TRIAL...] [--mapping MAP.yaml]
--out DIR``: replay measured trials, find the residual, trace it to missing effects, report the
error before and after (``docs/calibration.md``)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.calibration import residuals as rsd
from wakefield.calibration.effects import admissible, apply_boat, mechanism, variants
from wakefield.calibration.logs import Trial, read_trial
from wakefield.calibration.replay import Counter, make_windows, simulate_many
from wakefield.calibration.report import plot, write_boat, write_json, write_markdown
from wakefield.calibration.select import select
from wakefield.config.scenario import PhysicsConfig, StartPose
from wakefield.errors import ConfigError, DataError, WakefieldError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--boat", required=True, help="boat file (YAML) to calibrate")
    p.add_argument("--log", nargs="+", required=True, help="training trials (.tlog, .bin, .csv)")
    p.add_argument("--validate", nargs="*", default=[], help="validation trials (never fitted)")
    p.add_argument("--mapping", help="YAML mapping of the CSV columns (needed for .csv logs)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--window", type=float, default=3.0, help="replay window, s (default 3)")
    p.add_argument("--dt", type=float, default=0.02, help="physics step, s (default 0.02)")
    p.add_argument("--max-duration", type=float, help="use only the first S seconds of each log")
    p.add_argument("--effects", nargs="*", help="restrict the catalog to these effects")
    p.add_argument(
        "--min-gain",
        type=float,
        default=0.05,
        help="held-out error reduction an effect must bring (default 0.05)",
    )
    p.add_argument("--max-effects", type=int, default=6, help="at most this many (default 6)")
    p.add_argument(
        "--verify",
        type=int,
        default=3,
        help="candidates fitted per round after the score test, besides their look-alikes "
        "(default 3)",
    )
    p.add_argument(
        "--max-nfev", type=int, default=20, help="evaluations per least-squares fit (default 20)"
    )
    p.add_argument(
        "--round-nfev",
        type=int,
        default=6,
        help="evaluations per fit within a selection round (they rank the candidates; the "
        "joint refit runs to --max-nfev; default 6)",
    )
    p.add_argument(
        "--min-t",
        type=float,
        default=2.0,
        help="paired held-out statistic an effect needs per channel and against each look-alike",
    )
    p.add_argument(
        "--design",
        nargs="*",
        default=[],
        help="names of trials looked at while designing the catalog or the boat file (declared "
        "in the report; they must not be among --validate)",
    )
    p.add_argument(
        "--keep-idle",
        action="store_true",
        help="keep the idle start and end of each log (default: trimmed to 5 s)",
    )
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


HORIZONS = (("3 s", 3.0), ("10 s", 10.0), ("open loop", None))


def _errors(boat, trials, windows, models: list, dt) -> list[tuple[dict, dict, list]]:
    """(stats, residuals, sims) of every model (a list of active effects) on ``windows``, all
    models in one world."""
    sims = simulate_many(boat, trials, windows, models, dt=dt)
    data = [tr.data for tr in trials]
    out = []
    for s in sims:
        res = rsd.pairs(data, windows, s)
        out.append((rsd.stats(res), res, s))
    return out


def immersion(boat) -> dict[str, float]:
    """Share of its thrust each water thruster keeps at the boat's equilibrium draft in calm
    water (the engine's immersion model: linear in the depth of the thrust centre over the
    propeller diameter), read from a World through its public API."""
    from wakefield.sim.world import World

    upd: dict = {"sensors": type(boat.sensors)()}
    if "battery" in type(boat).model_fields:
        upd["battery"] = None
    cfg = boat.model_copy(update=upd)
    out = {}
    with World(PhysicsConfig(dt=0.01)) as w:
        w.add_boat("b", cfg, StartPose())
        st = w.boat_state("b")
        m = w.model("b")
        from wakefield.models.rigid_body import quat_to_matrix

        R = quat_to_matrix(st.quaternion)
        for th in m.thrusters:
            if th.medium != "water":
                continue
            z = float(st.position[2] + (R @ th.position)[2])
            out[th.name] = float(th.immersion_factor(-z))
    return out


def _remaining(after_val: dict, noise: dict, structure: dict) -> str:
    out = []
    for c in ("u", "v", "r", "yaw"):
        if c not in after_val or c not in noise:
            continue
        ratio = after_val[c]["rmse"] / noise[c]
        if ratio < 2.0:
            out.append(
                f"{c}: RMSE {after_val[c]['rmse']:.3g} is {ratio:.1f} x the measurement "
                f"noise ({noise[c]:.2g}): at the noise level."
            )
            continue
        s = structure.get(c, {})
        corr = sorted(s.get("correlation", {}).items(), key=lambda kv: -abs(kv[1]))[:3]
        cs = ", ".join(f"{k} {v:+.2f}" for k, v in corr)
        hd = ", ".join(f"{k} {v:+.3g}" for k, v in s.get("by_heading", {}).items())
        out.append(
            f"{c}: RMSE {after_val[c]['rmse']:.3g} is {ratio:.1f} x the measurement noise "
            f"({noise[c]:.2g}), above it; strongest correlations: {cs}; lag-1 "
            f"autocorrelation {s.get('autocorrelation_lag1', 0):.2f}; mean residual by "
            f"heading: {hd}.  No catalog effect explains it."
        )
    return "\n".join(f"- {x}" for x in out)


def calibrate(
    boat_file: str | Path,
    logs: Sequence[str | Path],
    validate: Sequence[str | Path] = (),
    *,
    out: str | Path,
    mapping: str | Path | None = None,
    window_s: float = 3.0,
    dt: float = 0.02,
    max_duration: float | None = None,
    effects: Sequence[str] | None = None,
    min_gain: float = 0.05,
    max_effects: int = 6,
    max_nfev: int = 20,
    round_nfev: int = 6,
    verify: int = 3,
    min_t: float = 2.0,
    design: Sequence[str] = (),
    horizons: bool = True,
    plots: bool = True,
    progress: bool = True,
    trim_idle: bool = True,
    trials: tuple[list[Trial], list[Trial]] | None = None,
) -> dict[str, Any]:
    """Run a whole calibration and write its outputs in ``out``; returns report.json's content."""
    from wakefield.config.boat import load_boat

    t_wall = time.perf_counter()
    steps0 = Counter.boat_steps
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    boat = load_boat(boat_file)
    acts = [t.name for t in boat.thrusters] + [j.name for j in boat.joints]
    warnings: list[str] = []
    imm = immersion(boat)
    for name, e in imm.items():
        if e < 0.5:
            raise ConfigError(
                str(boat_file),
                f"thrusters[{name}].position",
                f"a thrust centre under water: at the boat's equilibrium draft it is "
                f"{'above' if e == 0 else 'too close to'} the waterline and the engine's "
                f"immersion model keeps {e:.0%} of its thrust; lower the thruster's z (body "
                "frame, from the keel) or check the hull's draft and the propeller radius",
            )
        if e < 0.999:
            warnings.append(
                f"thruster {name}: only {e:.0%} of its thrust at the equilibrium draft (its "
                "propeller disc is partly out of the water in the engine's immersion model); "
                "check thrusters[].position z and radius in the boat file"
            )
    if trials is None:
        train = [read_trial(p, acts, mapping=mapping) for p in logs]
        val = [read_trial(p, acts, mapping=mapping) for p in validate]
    else:
        train, val = trials
    overlap = {t.name for t in val} & set(design)
    if overlap:
        raise DataError(
            ", ".join(sorted(overlap)),
            "--validate / --design",
            "validation trials that played no part in designing the catalog (they are listed "
            "in --design)",
        )
    if trim_idle:
        train = [t.trim_idle() for t in train]
        val = [t.trim_idle() for t in val]
    if max_duration:
        train = [t.crop(max_duration) for t in train]
        val = [t.crop(max_duration) for t in val]
    for tr in train + val:
        missing = [a for a in acts if a not in tr.actuators]
        if missing:
            raise DataError(
                tr.source,
                f"actuators {missing}",
                f"a command for every actuator of the boat {acts}",
            )
        if not tr.segments:
            raise DataError(
                tr.source,
                "whole log",
                f"at least one usable stretch of 5 s; problems: {tr.issues[:5]}",
            )
        for c, what in (("u", "surge"), ("v", "sway"), ("r", "yaw rate")):
            if not np.any(np.isfinite(tr.data[c])):
                raise DataError(
                    tr.source,
                    what,
                    f"a measured or derivable {what}: without it every replay window would start "
                    "from rest (map surge/sway, or north/east velocities, or a position to "
                    "differentiate, and a yaw rate)",
                )
    report: dict[str, Any] = {
        "status": "running",
        "boat": {"name": boat.name, "file": str(boat_file)},
        "logs": {"train": [t.source for t in train], "validate": [t.source for t in val]},
        "protocol": {
            "design": list(design),
            "fit": [t.name for t in train],
            "validate": [t.name for t in val]
            or ["(none: held-out windows of the fitting trials, not independent)"],
            "rule": "effects are chosen and fitted on the fit trials only (alternate windows "
            "fit / held out); the validation trials are replayed once, at the end",
        },
        "settings": {
            "verify": verify,
            "window_s": window_s,
            "dt": dt,
            "min_gain": min_gain,
            "min_t": min_t,
            "max_effects": max_effects,
            "max_nfev": max_nfev,
            "round_nfev": round_nfev,
            "max_duration": max_duration,
            "trim_idle": trim_idle,
        },
        "warnings": warnings,
        "thrust_immersion": imm,
        "issues": {t.name: t.issues for t in train + val if t.issues},
        "segments": {
            t.name: [[float(t.t[a]), float(t.t[b - 1])] for a, b in t.segments] for t in train + val
        },
        "sensor_rates_hz": {t.name: t.rates for t in train + val},
    }
    w_train = make_windows(train, window_s)
    if val:
        v_trials, w_val = val, make_windows(val, window_s)
    else:  # held-out windows of the training logs
        v_trials, w_val = train, w_train[1::2]
    noise = rsd.noise_level(train)
    report["noise"] = noise
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(desc="calibrate (replayed)", unit=" boat-s", file=sys.stderr, mininterval=1.0)
    rate = 1.0 / train[0].dt

    def tick(n: int) -> None:
        if bar is not None:
            bar.update(round(n / rate, 1))

    try:
        ((b_train, res_train, _),) = _errors(boat, train, w_train, [[]], dt)
        ((b_val, res_val0, sims_val0),) = _errors(boat, v_trials, w_val, [[]], dt)
        report["before"] = {"train": b_train, "validate": b_val}
        write_json(outp, report)
        weights = rsd.weights(res_train, noise)
        report["weights"] = weights
        sel = select(
            boat,
            train,
            weights,
            noise=noise,
            window_s=window_s,
            dt=dt,
            candidates=effects,
            min_gain=min_gain,
            min_t=min_t,
            max_effects=max_effects,
            max_nfev=max_nfev,
            round_nfev=round_nfev,
            verify=verify,
            progress=tick,
        )
        ((a_train, _, _),) = _errors(boat, train, w_train, [sel.accepted], dt)
        ((a_val, res_val1, sims_val1),) = _errors(boat, v_trials, w_val, [sel.accepted], dt)
        if horizons:
            rows = {}
            models = {"declared": [], "fitted": sel.round_values, "final": sel.accepted}
            for label, h in HORIZONS:
                ws = w_val if h == window_s else make_windows(v_trials, h)
                got = _errors(boat, v_trials, ws, list(models.values()), dt)
                rows[label] = {m: g[0] for m, g in zip(models, got, strict=True)}
                rows[label]["windows"] = len(ws)
            report["horizons"] = rows
    finally:
        if bar is not None:
            bar.close()
    report["after"] = {"train": a_train, "validate": a_val}
    gains = {s["name"]: s for s in sel.steps}
    forms = {f["accepted"]: f for f in sel.forms}
    report["effects_added"] = [
        {
            "name": e.name,
            "kind": e.kind,
            "description": e.description,
            "parameters": e.values(v),
            "uncertainty": {p.name: float(x) for p, x in zip(e.params, s, strict=True)},
            "units": {p.name: p.unit for p in e.params},
            "range": {
                p.name: [float(lo), float(hi)]
                for p, lo, hi in zip(e.params, *e.bounds(boat), strict=True)
            },
            "in_boat_file": e.kind == "boat" and e.in_boat_file,
            "held_out_gain": gains.get(e.name, {}).get("held_out_gain"),
            "delta_bic": gains.get(e.name, {}).get("delta_bic"),
            "round": gains.get(e.name, {}).get("round"),
            "mechanism": mechanism(e.name),
            # "undecided": a variant of the same mechanism fits as well (report["forms"]);
            # "not compared": its mechanism has other forms, none fitted when it was judged
            "form": forms[e.name]["form"]
            if e.name in forms
            else ("not compared" if variants(e.name) else "only form"),
        }
        for e, v, s in sel.fitted
    ]
    report["discrimination"] = sel.discrimination
    report["undecided"] = sel.undecided
    report["forms"] = sel.forms
    report["candidates"] = sel.candidates
    report["stopped"] = sel.stopped
    report["convergence"] = sel.convergence
    report["refused"] = list(sel.refused)
    struct = rsd.structure(res_val1, v_trials, [t.data for t in v_trials])
    report["structure_after"] = struct
    report["remaining"] = _remaining(a_val, noise, struct)
    cfg_after = apply_boat(boat, sel.accepted)
    bad = admissible(cfg_after)
    report["admissible"] = not bad
    if bad:
        report["refused"].append(
            {"what": "boat_calibrated.yaml", "why": "not physically admissible: " + "; ".join(bad)}
        )
    report["cost"] = {
        "wall_s": time.perf_counter() - t_wall,
        "boat_steps": Counter.boat_steps - steps0,
    }
    report["status"] = "done"
    write_json(outp, report)
    files = []
    if plots and w_val:
        k = w_val[0].trial
        idx = [i for i, w in enumerate(w_val) if w.trial == k]
        files = plot(
            outp,
            v_trials[k].name,
            v_trials[k].t,
            v_trials[k].data,
            [sims_val0[i] for i in idx],
            [sims_val1[i] for i in idx],
            [w_val[i] for i in idx],
            f"{boat.name}: {v_trials[k].name}, measured vs simulated",
        )
    write_markdown(outp, report, files)
    if not bad:
        write_boat(
            outp,
            str(boat_file),
            cfg_after,
            sel.accepted,
            sel.fitted,
            ", ".join(Path(t.source).name for t in train),
        )
    elif (outp / "boat_calibrated.yaml").exists():
        (outp / "boat_calibrated.yaml").unlink()
    return report


def main(ns: argparse.Namespace) -> int:
    try:
        rep = calibrate(
            ns.boat,
            ns.log,
            ns.validate,
            out=ns.out,
            mapping=ns.mapping,
            window_s=ns.window,
            dt=ns.dt,
            max_duration=ns.max_duration,
            effects=ns.effects,
            min_gain=ns.min_gain,
            max_effects=ns.max_effects,
            max_nfev=ns.max_nfev,
            verify=ns.verify,
            round_nfev=ns.round_nfev,
            min_t=ns.min_t,
            design=ns.design,
            plots=not ns.no_plots,
            progress=not ns.quiet,
            trim_idle=not ns.keep_idle,
        )
    except WakefieldError as exc:
        print(f"wakefield calibrate: {exc}", file=sys.stderr)
        return 2
    names = [e["name"] for e in rep["effects_added"]] or ["none"]
    b, a = rep["before"]["validate"], rep["after"]["validate"]
    print(f"effects added: {', '.join(names)}")
    for c in ("sog", "u", "v", "r", "yaw", "pos"):
        if c in b and c in a:
            print(f"  {c:4s} validation RMSE {b[c]['rmse']:.4f} -> {a[c]['rmse']:.4f}")
    print(f"report: {Path(ns.out) / 'report.md'}")
    return 0


def _entry(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="wakefield calibrate", description=__doc__)
    add_arguments(p)
    return main(p.parse_args(argv))


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(_entry())
