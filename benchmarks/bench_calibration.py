"""Cost of the calibration: the replay's cost per boat-step against a bare ``World.step`` loop of
the same boats (a ratio: this machine is shared and noisy), and the wall time of a whole
``wakefield calibrate``; with ``--blueboat`` the declared BlueBoat protocol of
``docs/validation.md`` (fit on the eight design runs, validate on 220 and 221) and its wall time
against the 2-minute goal.

    python benchmarks/bench_calibration.py             # replay cost + a short calibration
    python benchmarks/bench_calibration.py --blueboat  # + the 10 shared BlueBoat runs
                                                       #   (needs WAKEFIELD_DATA)

The calibration's cost is boat-steps (every window of every trial, times every model variant a
fit or a score test needs, times the physics steps per log sample); all of them go through
``World.step`` in a few worlds of many boats.  The report prints the boat-steps and the time
they would take at a given cost per boat-step (``--target-us``, default 5 us: the vectorised
world's goal), next to the measured time.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from wakefield.calibration import synthetic as syn
from wakefield.calibration.cli import calibrate
from wakefield.calibration.effects import BY_NAME
from wakefield.calibration.replay import Counter, make_windows, simulate_many
from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "blueboat.yaml"
FIT = (224, 232, 222, 228, 234, 216, 218, 226)
VALIDATE = (220, 221)


def bare_step_cost(boat, n_boats: int, n_steps: int) -> float:
    """Seconds per boat-step of World.step alone (no replay bookkeeping)."""
    from wakefield.sim.world import World

    # as the replay runs them: no sensors, no battery
    cfg = boat.model_copy(update={"sensors": type(boat.sensors)(), "battery": None})
    phys = PhysicsConfig(dt=0.02, field_rate_hz=10, output_rate_hz=10, publish_rate_hz=10,
                         control_rate_hz=10)  # fmt: skip
    with World(phys) as w:
        for j in range(n_boats):
            w.add_boat(f"b{j}", cfg, StartPose(x=5000.0 * j, u=1.0))
            w.set_command(f"b{j}", {"left": 1700.0, "right": 1650.0})
        w.step(1)  # compiles the kernel (first use in the process), outside the timing
        t0 = time.perf_counter()
        w.step(n_steps)
        return (time.perf_counter() - t0) / (n_boats * n_steps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--blueboat", action="store_true", help="also calibrate the 10 BlueBoat runs")
    ap.add_argument("--target-us", type=float, default=5.0)
    ap.add_argument("--out", default=None, help="output directory of the BlueBoat calibration")
    ns = ap.parse_args()
    print("machine: 2 cores, shared with other jobs; figures are noisy, compare the ratios")
    boat = load_boat(BOAT)
    hidden = [(BY_NAME["current"], np.array([0.2, -0.1]))]
    long, _ = syn.generate(boat, syn.program(boat, 150.0, seed=1), hidden, seed=1)
    wins = make_windows([long], 3.0)
    variants = [[], hidden, [(BY_NAME["yaw_speed_damping"], np.array([50.0]))]]
    bare = bare_step_cost(boat, len(wins) * len(variants), 150)
    s0 = Counter.boat_steps
    t0 = time.perf_counter()
    simulate_many(boat, [long], wins, variants, dt=0.02)
    per = (time.perf_counter() - t0) / (Counter.boat_steps - s0)
    print(
        f"replay of {len(wins)} windows x {len(variants)} variants: {per * 1e6:.1f} us per "
        f"boat-step (adding the boats, setting their commands and reading their state "
        f"included); bare World.step of {len(wins) * len(variants)} boats: {bare * 1e6:.1f} us; "
        f"ratio {per / bare:.2f}"
    )
    from wakefield.sim.world import World

    cfg = boat.model_copy(update={"sensors": type(boat.sensors)(), "battery": None})
    phys = PhysicsConfig(dt=0.02, field_rate_hz=10, output_rate_hz=10, publish_rate_hz=10,
                         control_rate_hz=10)  # fmt: skip
    n_add = len(wins) * len(variants)
    with World(phys) as w:
        t0 = time.perf_counter()
        w.add_boats([f"b{j}" for j in range(n_add)], cfg,
                    [StartPose(x=5000.0 * j) for j in range(n_add)])  # fmt: skip
        add = (time.perf_counter() - t0) / n_add
    print(
        f"adding a boat (World.add_boats of {n_add}): {add * 1e3:.2f} ms, "
        f"{add / 150 * 1e6:.1f} us per boat-step of a 3 s window"
    )
    tr, _ = syn.generate(boat, syn.program(boat, 30.0, seed=1), hidden, seed=1)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d)
        val, _ = syn.generate(boat, syn.program(boat, 15.0, seed=2), hidden, seed=2)
        syn.write_tlog(tr, p / "a.tlog")
        syn.write_tlog(val, p / "b.tlog")
        s0, t0 = Counter.boat_steps, time.perf_counter()
        rep = calibrate(
            BOAT,
            [p / "a.tlog"],
            [p / "b.tlog"],
            out=p / "out",
            plots=False,
            progress=False,
            effects=["current", "steady_wind", "thrust_gain"],
        )
        wall, steps = time.perf_counter() - t0, Counter.boat_steps - s0
    names = [e["name"] for e in rep["effects_added"]]
    print(
        f"calibrate (30 s train, 15 s validate, 3 candidates): {wall:.1f} s wall, {steps} "
        f"boat-steps ({wall / steps * 1e6:.0f} us each); at {ns.target_us:g} us per boat-step "
        f"the replays would take {steps * ns.target_us * 1e-6:.1f} s; added {names}"
    )
    if not ns.blueboat:
        return
    data = os.environ.get("WAKEFIELD_DATA")
    if not data:
        raise SystemExit("--blueboat needs WAKEFIELD_DATA (the shared data directory)")
    runs = Path(data) / "boats" / "blueboat"
    fit = [runs / f"fixed_{n:08d}.csv" for n in FIT]
    val = [runs / f"fixed_{n:08d}.csv" for n in VALIDATE]
    out = Path(ns.out) if ns.out else Path(tempfile.mkdtemp(prefix="bench-blueboat-"))
    s0, t0 = Counter.boat_steps, time.perf_counter()
    rep = calibrate(
        BOAT, fit, val, out=out, mapping=REPO / "mappings" / "blueboat.yaml",
        design=[p.stem for p in fit], progress=False,
    )  # fmt: skip
    wall, steps = time.perf_counter() - t0, Counter.boat_steps - s0
    print(
        f"calibrate on the 10 BlueBoat runs (fit {len(fit)}, validate {len(val)}): {wall:.0f} s "
        f"wall ({wall / 60:.1f} min; target 2 min), {steps} boat-steps "
        f"({wall / steps * 1e6:.0f} us each); at {ns.target_us:g} us per boat-step the replays "
        f"would take {steps * ns.target_us * 1e-6:.0f} s; report in {out}"
    )
    print("effects:", [(e["name"], e["parameters"], e["form"]) for e in rep["effects_added"]])
    for label, rows in rep.get("horizons", {}).items():
        for m in ("declared", "final"):
            st = rows[m]
            print(f"  validation {label:9s} {m:8s} pos {st['pos']['rmse']:.3f} m, yaw rate "
                  f"{st['r']['rmse']:.3f} rad/s, heading {st['yaw']['rmse']:.3f} rad")  # fmt: skip


if __name__ == "__main__":
    main()
