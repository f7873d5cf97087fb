"""Short thrust pulses from rest in measured trials, and how the boat and the model answer them.

    python -m wakefield.calibration.pulses --boat boats/blueboat.yaml \\
        --mapping mappings/blueboat.yaml --log RUN.csv... \\
        [--model yaw_speed_damping=50 esc_startup=0.3] [--model actuator_lag=0.3 ...]

A pulse is a stretch of at most ``--max-pulse`` seconds (0.5) in which some thruster's command
is outside its dead band, after at least ``--rest`` seconds (0.3) with every command inside it;
it is *opposed* when one thruster pushes ahead and another astern.  For each pulse the table
gives the largest change of the measured yaw rate in the 1.5 s from its start, and the same
for a replay of that stretch (from 0.5 s before the pulse, re-initialised from the measured
state) with the boat file and with each ``--model`` (effects of the catalog at given values,
space separated, all in one world).  This is the evidence behind ``esc_startup``
(``docs/validation.md``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from wakefield.calibration.effects import BY_NAME, Active
from wakefield.calibration.logs import Trial, read_trial
from wakefield.calibration.replay import Window, simulate_many

AFTER_S = 1.5  # the answer to a pulse is looked for over this long
BEFORE_S = 0.5  # replays start this long before the pulse


def find_pulses(boat, tr: Trial, max_pulse: float = 0.5, rest: float = 0.3) -> list[dict]:
    """The short pulses from rest of one trial (see the module docstring)."""
    on = np.zeros(len(tr.t), dtype=bool)
    sides = []
    for t in boat.thrusters:
        a = np.asarray(tr.actuators[t.name], dtype=float)
        d = a - t.neutral_us
        s = np.where(np.abs(d) > t.deadband_us, np.sign(d), 0.0)
        sides.append(s)
        on |= s != 0
    n_rest = int(round(rest / tr.dt))
    out = []
    i = 0
    while i < len(on):
        if not on[i]:
            i += 1
            continue
        j = i
        while j < len(on) and on[j]:
            j += 1
        if (j - i) * tr.dt <= max_pulse + 1e-9 and i >= n_rest and not on[i - n_rest : i].any():
            sg = [set(s[i:j][s[i:j] != 0].tolist()) for s in sides]
            opposed = any(1.0 in a and -1.0 in b for a in sg for b in sg)
            out.append({"trial": tr.name, "i0": i, "i1": j, "t": float(tr.t[i]),
                        "duration": (j - i) * tr.dt, "opposed": bool(opposed),
                        "commands": {t.name: tr.actuators[t.name][i:j].round().tolist()
                                     for t in boat.thrusters}})  # fmt: skip
        i = j
    return out


def _peak(r: np.ndarray, k0: int) -> float:
    """Largest |r - r(pulse start)| over the stretch."""
    seg = r[k0:]
    seg = seg[np.isfinite(seg)]
    return float(np.max(np.abs(seg - seg[0]))) if len(seg) else float("nan")


def answers(
    boat, trials: Sequence[Trial], models: dict[str, Active], **kw
) -> tuple[list[dict], dict[str, list[float]]]:
    """Every pulse of ``trials`` with the measured and simulated peak yaw-rate change."""
    pulses, wins = [], []
    for k, tr in enumerate(trials):
        for p in find_pulses(boat, tr, **kw):
            a = max(0, p["i0"] - int(round(BEFORE_S / tr.dt)))
            b = min(len(tr.t), p["i0"] + int(round(AFTER_S / tr.dt)) + 1)
            if b - a < 4 or not np.isfinite(tr.data["r"][a]):
                continue
            p["measured"] = _peak(tr.data["r"][a:b], p["i0"] - a)
            pulses.append(p)
            wins.append(Window(k, a, b))
    names = ["boat file", *models]
    sims = simulate_many(boat, trials, wins, [[], *models.values()]) if wins else []
    peaks: dict[str, list[float]] = {n: [] for n in names}
    for n, s in zip(names, sims, strict=True):
        for p, w, sw in zip(pulses, wins, s, strict=True):
            v = _peak(sw["r"], p["i0"] - w.i0)
            p.setdefault("simulated", {})[n] = v
            peaks[n].append(v)
    return pulses, peaks


def _model(spec: Sequence[str]) -> Active:
    out = []
    for item in spec:
        name, _, vals = item.partition("=")
        if name not in BY_NAME or not vals:
            raise SystemExit(f"--model {item!r}: expected EFFECT=VALUE[,VALUE] with an effect of "
                             f"{sorted(BY_NAME)}")  # fmt: skip
        out.append((BY_NAME[name], np.array([float(x) for x in vals.split(",")])))
    return out


def main(argv: list[str] | None = None) -> int:
    from wakefield.config.boat import load_boat

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--boat", required=True)
    ap.add_argument("--mapping")
    ap.add_argument("--log", nargs="+", required=True)
    ap.add_argument("--model", nargs="+", action="append", default=[])
    ap.add_argument("--max-pulse", type=float, default=0.5)
    ap.add_argument("--rest", type=float, default=0.3)
    ns = ap.parse_args(argv)
    boat = load_boat(ns.boat)
    acts = [t.name for t in boat.thrusters]
    trials = [read_trial(p, acts, mapping=ns.mapping) for p in ns.log]
    models = {" + ".join(m): _model(m) for m in ns.model}
    pulses, peaks = answers(boat, trials, models, max_pulse=ns.max_pulse, rest=ns.rest)
    names = list(peaks)
    print("| run | t (s) | length (s) | opposed | commands (us) | measured |r| change (rad/s) | "
          + " | ".join(names) + " |")  # fmt: skip
    print("|---" * (6 + len(names)) + "|")
    for p in pulses:
        cmd = " / ".join(str(int(v[0])) for v in p["commands"].values())
        sim = " | ".join(f"{p['simulated'][n]:.3f}" for n in names)
        opp = "yes" if p["opposed"] else "no"
        print(f"| {Path(p['trial']).name} | {p['t']:.1f} | {p['duration']:.1f} | {opp} | "
              f"{cmd} | {p['measured']:.3f} | {sim} |")  # fmt: skip
    if pulses:
        opp = [k for k, p in enumerate(pulses) if p["opposed"]]
        med = np.median([pulses[k]["measured"] for k in opp]) if opp else float("nan")
        sims = ", ".join(f"{n} {np.median([peaks[n][k] for k in opp]):.3f}" for n in names)
        print(f"\n{len(pulses)} pulses from rest, {len(opp)} opposed; median |r| change of the "
              f"opposed ones: measured {med:.3f} rad/s, {sims}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
