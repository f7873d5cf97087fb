"""Cost of the Rerun viewer gateway.

1. Replay: N boat states (JSON, as they arrive over Zenoh) through the gateway's logging path
   (decode, decimate, log to an .rrd file); prints microseconds per state.
2. Run (``--run SCENARIO``): ``wakefield run`` with and without ``--rerun save``, alternated
   ``--repeat`` times; prints the wall times and the gateway's overhead in percent.

Short by default (a few seconds); e.g.::

    python benchmarks/bench_viewer.py
    python benchmarks/bench_viewer.py --run scenarios/river_crossing.yaml --duration 30 --repeat 3
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")

import rerun as rr  # noqa: E402

from gateways.rerun.viewer import WorldLogger  # noqa: E402
from wakefield.codec import decode_json, encode_json  # noqa: E402
from wakefield.config.scenario import load_scenario  # noqa: E402

SCENARIO = """
name: bench-viewer
boats:
{boats}
obstacles:
  - {{name: p, type: cylinder, position: [5, 5, 0], radius: 0.5}}
"""


def _state(boat: str, t: float) -> dict:
    w = 0.1
    yaw = w * t + math.pi / 2
    return {
        "v": 1,
        "boat": boat,
        "t": t,
        "position": [20 * math.cos(w * t), 20 * math.sin(w * t), 0.0],
        "quaternion": [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)],
        "rpy": [0.01, 0.02, yaw],
        "nu": [2.0, 0.0, 0.0, 0.0, 0.0, w],
        "velocity_world": [-2 * math.sin(w * t), 2 * math.cos(w * t), 0.0],
        "sog": 2.0,
        "actuators": {"left": 1700.0, "right": 1650.0},
        "forces": {
            "hydrodynamic": [-10.0, 1.0, 0.0, 0.0, 0.0, -0.4],
            "buoyancy": [0.0, 0.0, 490.0, 0.1, 0.2, 0.0],
            "wind": [1.0, 0.5, 0.0, 0.0, 0.0, 0.1],
            "propulsion": [12.0, 0.0, 0.0, 0.0, 0.0, 0.5],
        },
        "mode": "auto",
    }


def replay(n_states: int, boats: int, in_rate_hz: float, log_rate_hz: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        ids = [f"b{i}" for i in range(boats)]
        entries = "\n".join(f"  - {{id: {b}, boat: none.yaml}}" for b in ids)
        (Path(tmp) / "s.yaml").write_text(SCENARIO.format(boats=entries))
        loaded = load_scenario(Path(tmp) / "s.yaml")
        rec = rr.RecordingStream("wakefield-bench")
        rrd = Path(tmp) / "bench.rrd"
        rec.save(rrd)
        logger = WorldLogger(rec, loaded, rate_hz=log_rate_hz)
        logger.log_static()
        msgs = [
            encode_json(_state(b, i / in_rate_hz))
            for i in range(max(1, n_states // boats))
            for b in ids
        ]
        t0 = time.perf_counter()
        for m in msgs:
            d = decode_json(m)
            if logger.wants(d["boat"], d["t"]):
                logger.on_state(d)
        logger.flush()
        t_log = time.perf_counter() - t0
        t1 = time.perf_counter()
        rec.flush()
        rec.disconnect()
        t_flush = time.perf_counter() - t1
        size = rrd.stat().st_size
    n = len(msgs)
    print(f"replay: {n} states in at {in_rate_hz:g} Hz, {logger.logged_states} logged at "
          f"{log_rate_hz:g} Hz ({boats} boats)")  # fmt: skip
    print(f"  {1e6 * t_log / n:.1f} us per incoming state, "
          f"{1e6 * t_log / max(logger.logged_states, 1):.1f} us per logged state; "
          f"flush {1e3 * t_flush:.0f} ms; {size / max(logger.logged_states, 1):.0f} B per "
          f"logged state in the .rrd")  # fmt: skip
    sim_s = n / boats / in_rate_hz
    print(f"  = {100 * t_log / sim_s:.3f} % of one core per simulated second (real time)")


def _run_once(scenario: Path, duration: float | None, rerun: bool, out: Path) -> float:
    argv = [sys.executable, "-m", "wakefield", "run", str(scenario), "--no-plots",
            "--no-progress", "--out", str(out)]  # fmt: skip
    if duration:
        argv += ["--duration", str(duration)]
    if rerun:
        argv += ["--rerun", "save"]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"wakefield run failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return wall


def run_pair(scenario: Path, duration: float | None, repeat: int) -> None:
    """Wall times with and without the gateway, and the gateway's own CPU time.

    On a shared machine the wall-time difference is noisy; the gateway's CPU seconds (from its
    ``rerun_stats.json``) over the run's wall time is the steadier measure of its cost.
    """
    without, with_, cpu_share = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeat):
            without.append(_run_once(scenario, duration, False, Path(tmp) / f"a{i}"))
            with_.append(_run_once(scenario, duration, True, Path(tmp) / f"b{i}"))
            rrd = Path(tmp) / f"b{i}" / "recording.rrd"
            summ = json.loads((Path(tmp) / f"b{i}" / "summary.json").read_text())
            stats_path = Path(tmp) / f"b{i}" / "rerun_stats.json"
            stats = json.loads(stats_path.read_text()) if stats_path.exists() else {}
            mb = rrd.stat().st_size / 1e6 if rrd.exists() else float("nan")
            sim = summ.get("duration_s", float("nan"))
            cpu = float(stats.get("cpu_s", float("nan")))
            cpu_share.append(100 * cpu / with_[-1])
            print(f"  run {i}: without {without[-1]:.2f} s, with rerun {with_[-1]:.2f} s "
                  f"(sim {sim:.1f} s, .rrd {mb:.2f} MB, {stats.get('states_logged')} states "
                  f"logged, gateway CPU {cpu:.2f} s after start-up, "
                  f"{stats.get('cpu_total_s', float('nan')):.2f} s in all)")  # fmt: skip
    a, b = statistics.median(without), statistics.median(with_)
    print(f"run: {scenario.name}: median wall {a:.2f} s without, {b:.2f} s with --rerun save: "
          f"wall difference {100 * (b - a) / a:+.1f} %; gateway CPU after start-up "
          f"{statistics.median(cpu_share):.1f} % of the run's wall time")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=6000, help="states to replay")
    ap.add_argument("--boats", type=int, default=2)
    ap.add_argument("--in-rate", type=float, default=20.0, help="publication rate, Hz")
    ap.add_argument("--rate", type=float, default=10.0, help="gateway logging rate, Hz")
    ap.add_argument("--run", type=Path, help="also time `wakefield run` with/without rerun")
    ap.add_argument("--duration", type=float, help="simulated seconds for --run")
    ap.add_argument("--repeat", type=int, default=1)
    ns = ap.parse_args()
    replay(ns.states, ns.boats, ns.in_rate, ns.rate)
    if ns.run:
        run_pair(ns.run, ns.duration, ns.repeat)


if __name__ == "__main__":
    main()
