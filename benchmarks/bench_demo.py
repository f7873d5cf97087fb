"""Real-time factor of the demo scenario in both modes, and the cost of one batched field query.

    python benchmarks/bench_demo.py [--duration 30] [--scenario scenarios/demo.yaml]

Prints figures only (no pass/fail): machines are noisy, so speed is measured here, not in tests.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def run_mode(scenario: Path, duration: float, inproc: bool) -> dict:
    with tempfile.TemporaryDirectory() as d:
        argv = [sys.executable, "-m", "wakefield", "run", str(scenario), "--duration",
                str(duration), "--out", d, "--no-progress", "--no-plots"]  # fmt: skip
        if inproc:
            argv.append("--inproc")
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        summary = json.loads((Path(d) / "summary.json").read_text())
    return {
        "rtf_loop": summary["real_time_factor"],
        "rtf_command": duration / wall,
        "field_query_ms": 1e3 * summary["field_query_time_s"] / max(1, summary["field_queries"]),
    }


def zenoh_round_trip(ns=(1, 100, 1000, 10000), repeats=200) -> dict[int, float]:
    """Median round trip (ms) of a batched query to a trivial field in another process."""
    from wakefield.keys import Keys
    from wakefield.run import free_port
    from wakefield.transport import RemoteField, open_session, zenoh_config

    port = free_port()
    server_code = f"""
import time, numpy as np
from wakefield.fields.base import CalmField
from wakefield.keys import Keys
from wakefield.transport import open_session, serve_field, zenoh_config
with open_session(zenoh_config(listen=["tcp/127.0.0.1:{port}"])) as s:
    srv = serve_field(s, CalmField("water"), keys=Keys("bench"))
    token = s.liveliness().declare_token(Keys("bench").alive("water"))
    time.sleep(3600)
"""
    proc = subprocess.Popen([sys.executable, "-c", server_code])
    out: dict[int, float] = {}
    try:
        with open_session(zenoh_config(connect=[f"tcp/127.0.0.1:{port}"])) as s:
            deadline = time.monotonic() + 20
            while not list(s.liveliness().get(Keys("bench").alive("water"), timeout=0.5)):
                if time.monotonic() > deadline:
                    raise RuntimeError("bench server did not come up")
            remote = RemoteField(s, "water", keys=Keys("bench"))
            for n in ns:
                pts = np.random.default_rng(0).uniform(-50, 50, (n, 3))
                remote.sample(pts, 0.0)
                times = []
                for i in range(repeats):
                    t0 = time.perf_counter()
                    remote.sample(pts, 0.05 * i)
                    times.append(time.perf_counter() - t0)
                out[n] = 1e3 * float(np.median(times))
    finally:
        proc.terminate()
        proc.wait(10)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default=str(REPO / "scenarios" / "demo.yaml"))
    ap.add_argument("--duration", type=float, default=30.0)
    args = ap.parse_args()
    print("Zenoh round trip of one batched field query, across processes (median):")
    for n, ms in zenoh_round_trip().items():
        print(f"  {n:6d} points: {ms:7.3f} ms  ({ms * 1e3 / n:8.3f} us/point)")
    for inproc in (True, False):
        r = run_mode(Path(args.scenario), args.duration, inproc)
        name = "in-process " if inproc else "services   "
        print(f"demo {name}: real-time factor {r['rtf_loop']:6.1f} (loop), "
              f"{r['rtf_command']:6.1f} (whole command incl. start-up); "
              f"{r['field_query_ms']:.3f} ms per field step (all kinds)")  # fmt: skip


if __name__ == "__main__":
    main()
