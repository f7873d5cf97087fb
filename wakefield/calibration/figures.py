"""One figure per look-alike pair of the catalog (``effects.LOOKALIKES``): the declared boat and
each of the two effects replayed through the same manoeuvre, so the evidence that separates them
shows (``docs/calibration.md``).

    python -m wakefield.calibration.figures --boat boats/blueboat.yaml --out docs/img

The manoeuvre (20 s at 10 Hz): a throttle step from rest to 70 %, a turn to port, a small
throttle step, a short astern pull, idle, and a 0.2 s opposed nudge from rest at 17 s.  All
effects run as boats of one world.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from wakefield.calibration.effects import BY_NAME, LOOKALIKES
from wakefield.calibration.logs import Trial
from wakefield.calibration.replay import Window, simulate_many

# a value of each effect large enough to see, inside its physical range
DEMO = {
    "actuator_lag": [0.6],
    "sensor_latency": [0.6],
    "velocity_filter": [0.6],
    "actuator_rate_limit": [2.0],
    "esc_startup": [0.4],
    "deadband": [80.0],
    "payload": [15.0],
    "steady_wind": [-8.0, 0.0],
    "current": [-0.3, 0.0],
    "heading_offset": [0.15],
    "compass_thrust_deviation": [0.25],
    "thrust_fade_time": [0.08],
    "thrust_fade_energy": [0.4],
    "thrust_speed_loss": [0.15],
    "thrust_gain": [0.8],
    "surge_quadratic_damping": [16.0],
    "surge_linear_damping": [15.0],
    "yaw_linear_damping": [25.0],
    "yaw_speed_damping": [12.0],
    "yaw_rate_bias": [0.03],
    "thrust_asymmetry": [-0.25],
    "sway_yaw_coupling": [8.0],
    "reverse_thrust_gain": [0.5],
}


def manoeuvre(boat, duration: float = 20.0, t_start: float = 60.0) -> Trial:
    """The commands through the boat's mixer; the trial starts ``t_start`` s into a log (so a
    fade with time has something to act on)."""
    from wakefield.config.scenario import PhysicsConfig, StartPose
    from wakefield.sim.world import World

    t = np.arange(0.0, duration + 1e-9, 0.1)
    plan = [(0.0, 0.7, 0.0), (5.0, 0.5, 0.5), (9.0, 0.9, 0.0), (13.0, -0.4, 0.0), (15.0, 0.0, 0.0),
            (16.95, 0.0, 0.9), (17.15, 0.0, 0.0)]  # fmt: skip
    cfg = boat.model_copy(update={"sensors": type(boat.sensors)()})
    with World(PhysicsConfig(dt=0.01)) as w:
        w.add_boat("b", cfg, StartPose())
        mixes = [(t0, w.mix("b", thr, st)) for t0, thr, st in plan]
    acts = {k: np.zeros(len(t)) for k in mixes[0][1]}
    for i, ti in enumerate(t):
        cmd = [m for t0, m in mixes if ti >= t0][-1]
        for k, v in cmd.items():
            acts[k][i] = v
    z = np.zeros(len(t))
    data = {k: z.copy() for k in ("x", "y", "yaw", "u", "v", "r", "sog")}
    return Trial("manoeuvre", "<figure>", t + t_start, data, acts, [(0, len(t))])


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wakefield.config.boat import load_boat

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--boat", default="boats/blueboat.yaml")
    ap.add_argument("--out", default="docs/img")
    ns = ap.parse_args(argv)
    boat = load_boat(ns.boat)
    out = Path(ns.out)
    out.mkdir(parents=True, exist_ok=True)
    tr = manoeuvre(boat)
    names = sorted({n for pair in LOOKALIKES for n in pair if BY_NAME[n].applies(boat)})
    variants = [[]] + [[(BY_NAME[n], np.array(DEMO[n], dtype=float))] for n in names]
    sims = simulate_many(boat, [tr], [Window(0, 0, len(tr.t))], variants, dt=0.02)
    by = {n: sims[i + 1][0] for i, n in enumerate(names)}
    base = sims[0][0]
    t = tr.t - tr.t[0]
    files = []
    for pair, text in LOOKALIKES.items():
        a, b = sorted(pair)
        if a not in by or b not in by:
            continue
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.2))
        for ax, ch, unit in zip(axes, ("u", "r", "yaw"), ("m/s", "rad/s", "rad"), strict=True):
            ax.plot(t, base[ch], "k", lw=1, label="declared")
            ax.plot(t, by[a][ch], "C0", lw=1.4, label=f"{a} {DEMO[a]}")
            ax.plot(t, by[b][ch], "C3--", lw=1.4, label=f"{b} {DEMO[b]}")
            ax.set_title(f"{ch} [{unit}]", fontsize=9)
            ax.set_xlabel("t [s]")
        axes[0].legend(fontsize=7, loc="best")
        fig.suptitle(text, fontsize=8, wrap=True)
        fig.tight_layout()
        p = out / f"calib_pair_{a}__{b}.png"
        fig.savefig(p, dpi=70)
        plt.close(fig)
        files.append(p)
    for p in files:
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
