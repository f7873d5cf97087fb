"""Replay speed of the calibration (boat-seconds simulated per second of CPU) and the cost of one
calibration on a short synthetic trial.  Short by default; ``--long`` for a 60 s trial."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from wakefield.calibration import synthetic as syn
from wakefield.calibration.cli import calibrate
from wakefield.calibration.effects import BY_NAME
from wakefield.calibration.replay import make_windows, replay
from wakefield.config.boat import load_boat

BOAT = Path(__file__).resolve().parents[1] / "boats" / "blueboat.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--long", action="store_true")
    ns = ap.parse_args()
    dur = 60.0 if ns.long else 20.0
    boat = load_boat(BOAT)
    hidden = [(BY_NAME["current"], np.array([0.2, -0.1]))]
    tr, _ = syn.generate(boat, syn.program(boat, dur, seed=1), hidden, seed=1)
    for w in (None, 3.0):
        wins = make_windows([tr], w)
        c0 = time.process_time()
        replay(boat, [tr], wins, [])
        c = time.process_time() - c0
        kind = "open loop" if w is None else f"{len(wins)} windows of {w} s"
        print(f"replay {dur:.0f} s ({kind}), dt 0.01 s: {c:.2f} s CPU, {dur / c:.0f} boat-s/s")
    val, _ = syn.generate(boat, syn.program(boat, 0.6 * dur, seed=2), hidden, seed=2)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d)
        syn.write_tlog(tr, p / "a.tlog")
        syn.write_tlog(val, p / "b.tlog")
        c0, w0 = time.process_time(), time.perf_counter()
        rep = calibrate(
            BOAT, [p / "a.tlog"], [p / "b.tlog"], out=p / "out", plots=False, progress=False
        )
        c, wall = time.process_time() - c0, time.perf_counter() - w0
    names = [e["name"] for e in rep["effects_added"]]
    print(
        f"calibrate ({dur:.0f} s train, {0.6 * dur:.0f} s validate): {c:.1f} s CPU, "
        f"{wall:.1f} s wall; added {names}"
    )


if __name__ == "__main__":
    main()
