"""Calibration checks: the BlueBoat field trials of the shared data (docs/validation.md).

The check runs the command that docs/validation.md gives (``wakefield calibrate`` with the same
training and validation runs) as a child process and reads its ``report.json``: the validation
errors before and after the calibration, on runs never used in the fit.  About two minutes, so
``--full`` only; without the data it is reported as skipped ("no data").
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

from wakefield.validate.core import REPO, Context, Result, check

TRAIN = (224, 232, 222, 228)
VALIDATE = (234, 216, 218, 226)
CHANNELS = (
    ("u", "surge", "m/s"),
    ("r", "yaw rate", "rad/s"),
    ("yaw", "heading", "rad"),
    ("pos", "position", "m"),
    ("v", "sway", "m/s"),
    ("sog", "speed over ground", "m/s"),
)
# fmt: skip


@check("calibration", cost=120.0, full_only=True, needs_data=True)
def blueboat(ctx: Context) -> list[Result]:
    """BlueBoat: validation RMSE before and after `wakefield calibrate` (fit on 4 runs,
    validated on 4 others)."""
    d = ctx.data("boats", "blueboat")
    logs = [str(ctx.data("boats", "blueboat", f"fixed_{n:08d}.csv")) for n in TRAIN]
    val = [str(ctx.data("boats", "blueboat", f"fixed_{n:08d}.csv")) for n in VALIDATE]
    out = ctx.out / "blueboat"
    cmd = [sys.executable, "-m", "wakefield", "calibrate", "--boat", str(REPO / "boats" /
           "blueboat.yaml"), "--mapping", str(REPO / "mappings" / "blueboat.yaml"), "--log",
           *logs, "--validate", *val, "--out", str(out), "--quiet"]  # fmt: skip
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env=dict(os.environ),
                       check=False)  # fmt: skip
    if r.returncode != 0:
        raise RuntimeError(f"wakefield calibrate exited {r.returncode}: {r.stderr[-2000:]}")
    rep = json.loads((out / "report.json").read_text())
    before, after = rep["before"]["validate"], rep["after"]["validate"]
    added = [e["name"] for e in rep.get("effects_added", [])]
    res = []
    for c, label, unit in CHANNELS:
        if c not in before or c not in after:
            continue
        b, a = before[c]["rmse"], after[c]["rmse"]
        res += [
            Result(f"calibration.blueboat_{c}_before", f"BlueBoat validation runs: {label} RMSE, "
                   "boat file as built", b, unit, tol_kind="info", fmt=".2f", full_only=True,
                   ref_text=f"data {d.name}"),
            Result(f"calibration.blueboat_{c}_after", f"BlueBoat validation runs: {label} RMSE, "
                   "calibrated / as built (must fall)", a / b, "", tol=1.0, tol_kind="le",
                   fmt=".2f", full_only=True, details={"rmse_after": a},
                   test="tests/test_calibration_blueboat.py"),
            Result(f"calibration.blueboat_{c}_after_rmse", f"BlueBoat validation runs: {label} "
                   "RMSE, calibrated", a, unit, tol_kind="info", fmt=".2f", full_only=True),
        ]  # fmt: skip
    res.append(Result("calibration.blueboat_effects", "BlueBoat: effects added by the "
                      "calibration", len(added), "", tol_kind="info", fmt=".0f", full_only=True,
                      note=", ".join(added), details={"effects": added}))  # fmt: skip
    return res
