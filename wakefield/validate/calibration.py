"""Calibration checks: the BlueBoat field trials of the shared data (docs/validation.md).

The check runs the command that docs/validation.md gives (``wakefield calibrate`` with the same
fitting, design and validation runs) as a child process and reads its ``report.json``: the
validation errors of the boat file and of the calibrated boat at each horizon, on runs never
used in the fit or in the design of the catalog.  About two minutes, so
``--full`` only; without the data it is reported as skipped ("no data").
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

from wakefield.validate.core import REPO, Context, Result, check

FIT = (224, 232, 222, 228, 234, 216, 218, 226)  # looked at while the catalog was designed
VALIDATE = (220, 221)  # played no part in it (docs/validation.md, "protocol")
CHANNELS = (
    ("pos", "position", "m"),
    ("u", "surge", "m/s"),
    ("r", "yaw rate", "rad/s"),
    ("yaw", "heading", "rad"),
)
GOAL_10S = {"pos": 1.0, "r": 0.06}  # the 10-s goal of the calibration work (issue tracker)


@check("calibration", cost=120.0, full_only=True, needs_data=True)
def blueboat(ctx: Context) -> list[Result]:
    """BlueBoat: validation RMSE of the boat file and of the calibrated boat on runs 220 and
    221, windows of 3 s and 10 s re-initialised from the measured state and open loop (the
    command of docs/validation.md: fit on the eight design runs)."""
    d = ctx.data("boats", "blueboat")
    name = lambda n: f"fixed_{n:08d}"  # noqa: E731
    logs = [str(ctx.data("boats", "blueboat", f"{name(n)}.csv")) for n in FIT]
    val = [str(ctx.data("boats", "blueboat", f"{name(n)}.csv")) for n in VALIDATE]
    out = ctx.out / "blueboat"
    cmd = [sys.executable, "-m", "wakefield", "calibrate", "--boat", str(REPO / "boats" /
           "blueboat.yaml"), "--mapping", str(REPO / "mappings" / "blueboat.yaml"), "--log",
           *logs, "--validate", *val, "--design", *(name(n) for n in FIT), "--out", str(out),
           "--quiet"]  # fmt: skip
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env=dict(os.environ),
                       check=False)  # fmt: skip
    if r.returncode != 0:
        raise RuntimeError(f"wakefield calibrate exited {r.returncode}: {r.stderr[-2000:]}")
    rep = json.loads((out / "report.json").read_text())
    added = [e["name"] for e in rep.get("effects_added", [])]
    res = []
    for horizon, rows in rep.get("horizons", {}).items():
        hid = horizon.replace(" ", "").replace("openloop", "open")
        for c, label, unit in CHANNELS:
            for model in ("declared", "final"):
                if c not in rows.get(model, {}):
                    continue
                v = rows[model][c]["rmse"]
                goal = GOAL_10S.get(c) if (horizon == "10 s" and model == "final") else None
                res.append(Result(
                    f"calibration.blueboat_{hid}_{model}_{c}",
                    f"BlueBoat runs 220/221, {horizon} windows: {label} RMSE, "
                    f"{'boat file' if model == 'declared' else 'calibrated'}"
                    + (f" (goal <= {goal})" if goal is not None else ""),
                    v, unit, tol=goal, tol_kind="le" if goal is not None else "info",
                    fmt=".3f", full_only=True, ref_text=f"data {d.name}",
                ))  # fmt: skip
    res.append(Result("calibration.blueboat_effects", "BlueBoat: effects added by the "
                      "calibration", len(added), "", tol_kind="info", fmt=".0f", full_only=True,
                      note=", ".join(added), details={"effects": added}))  # fmt: skip
    return res
