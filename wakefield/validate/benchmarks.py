"""Benchmark figures (``benchmarks/bench_physics.py --json``): machine-dependent, reported.

The figures are costs on the machine of the run (``validation.json`` records it) and ratios
against baselines run in the same process (the pybullet integrator, N separate environments).
They are ``info`` results: printed, never judged, and the README quotes them with the machine
and date of the run file they come from.  ``--full`` only (a few minutes).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

from wakefield.validate.core import REPO, Context, Result, check

SCRIPT = REPO / "benchmarks" / "bench_physics.py"


def _info(id_: str, title: str, value: float, unit: str, fmt: str) -> Result:
    return Result(f"benchmarks.{id_}", title, value, unit, tol_kind="info", fmt=fmt,
                  full_only=True, machine_dependent=True)  # fmt: skip


@check("benchmarks", cost=240.0, full_only=True, exclusive=True)
def physics(ctx: Context) -> list[Result]:
    """benchmarks/bench_physics.py: per-step costs and ratios (sections 2-5)."""
    ctx.out.mkdir(parents=True, exist_ok=True)
    js = ctx.out / "bench_physics.json"
    r = subprocess.run([sys.executable, str(SCRIPT), "--json", str(js), "--skip", "1"],
                       cwd=REPO, capture_output=True, text=True, env=dict(os.environ),
                       check=False)  # fmt: skip
    (ctx.out / "bench_physics.txt").write_text(r.stdout + r.stderr)
    if r.returncode != 0:
        raise RuntimeError(f"bench_physics.py exited {r.returncode}: {r.stderr[-1500:]}")
    b = json.loads(js.read_text())
    us = b["demo_us_per_step"]
    out = [
        _info("demo_us_per_step", "demo scenario in-process, one boat, 1 ms step: CPU per "
              "physics step", us, "µs", ".0f"),
        _info("demo_rtf", "demo scenario in-process: real-time factor of the physics loop",
              1e3 / us, "", ".1f"),
        _info("demo_pybullet_ratio", "demo, the same world stepped by pybullet / compiled",
              b["demo_pybullet_integrator_us_per_step"] / us, "", ".1f"),
    ]  # fmt: skip
    for n, f in sorted(b["fleet"].items(), key=lambda kv: int(kv[0])):
        out.append(_info(f"fleet_{n}_us", f"fleet of {n} Lutra Props in waves: CPU per "
                         "boat-step", f["us_per_boat_step"], "µs", ".2f"))  # fmt: skip
        if f.get("pybullet_us_per_boat_step"):
            out.append(_info(f"fleet_{n}_pybullet_ratio", f"fleet of {n}: pybullet-stepped / "
                             "compiled per boat-step", f["pybullet_us_per_boat_step"]
                             / f["us_per_boat_step"], "", ".1f"))  # fmt: skip
    if "services" in b:
        s = b["services"]
        out.append(_info("services_rtf_ratio", "demo over Zenoh services / in-process: loop "
                         "real-time factor", s["services"]["loop_rtf"] / s["inproc"]["loop_rtf"],
                         "", ".2f"))  # fmt: skip
        if "cpu_s" in s["services"]:
            out.append(_info("services_cpu_ratio", "demo over Zenoh services / in-process: CPU "
                             "of all the command's processes", s["services"]["cpu_s"]
                             / s["inproc"]["cpu_s"], "", ".1f"))  # fmt: skip
        out.append(
            _info(
                "inproc_command_rtf",
                "`wakefield run demo --inproc`: real-time factor of the whole command",
                s["inproc"]["command_rtf"],
                "",
                ".1f",
            )
        )
    for n, v in sorted(b.get("vector", {}).items(), key=lambda kv: int(kv[0])):
        out.append(
            _info(
                f"vector_{n}_ratio",
                f"vector env, N = {n}: one world / SyncVectorEnv env-steps per second",
                v["vector"] / v["sync"],
                "",
                ".1f",
            )
        )
        out.append(
            _info(
                f"vector_{n}_steps",
                f"vector env, N = {n}: env-steps per second (one world)",
                v["vector"],
                "/s",
                ".0f",
            )
        )
    out[0].details = {"bench": b}
    return out
