"""``field-trial`` (seed Sec. 4.3, Fig. 7): speed against time from rest at full PWM.

Every boat starts at rest on still water and gets throttle 1, steering 0 through its mixer
(airboat: fan at 2000 us; differential: both propellers at 1700 us; rudder boat: its propeller at
1700 us).  The terminal speed is the mean surge speed over the last ``tail`` seconds.  The seed's
measured maximum speeds (Table 2 / Sec. 4.3: airboat 0.67 m/s, Lutra Prop 1.41 m/s) are given for
comparison.  For a quadratic surge drag the model's closed form is
u(t) = U tanh(t sqrt(T d) / (m + A11)), U = sqrt(T / d) (Fossen 2021 Sec. 6.4, surge only); the
sailboat has no motor and is left out.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.experiments.common import SCENARIOS, pyplot, run_trace, scenario_with, write_results

NAME = "field-trial"
SCENARIO = SCENARIOS / "exp_field_trial.yaml"
DEFAULT_BOATS = ("airboat", "differential", "rudder")
MEASURED = {"airboat": 0.67, "differential": 1.41}  # m/s, seed Sec. 4.3 / Table 2


def run(
    out: Path,
    *,
    boats: Sequence[str] | None = None,
    scenario: str | Path | None = None,
    seed: int | None = None,
    duration: float | None = None,
    tail: float = 2.0,
) -> dict[str, Any]:
    """Run the trial for each boat type; write ``field_trial.png`` and ``results.json``."""
    boats = list(boats or DEFAULT_BOATS)
    if "sailboat" in boats:
        raise ValueError("field-trial: the sailboat has no motor; choose motor boats")
    entries = [
        {"id": b, "boat": b, "start": {"x": 0.0, "y": 20.0 * i, "yaw_deg": 0.0}}
        for i, b in enumerate(boats)
    ]
    loaded = scenario_with(scenario or SCENARIO, boats=entries, seed=seed, duration=duration)
    traces = run_trace(
        loaded, policy=lambda t, st, sim: {b: {"throttle": 1.0, "steering": 0.0} for b in st}
    )
    res: dict[str, Any] = {}
    for b, tr in traces.items():
        a = tr.arrays()
        late = a["t"] >= a["t"][-1] - tail
        u_term = float(np.mean(a["u"][late]))
        meas = MEASURED.get(b)
        # time to 90 % of the terminal speed
        i90 = int(np.argmax(a["u"] >= 0.9 * u_term))
        res[b] = {
            "terminal_speed_mps": u_term,
            "measured_max_speed_mps": meas,
            "relative_error": (u_term - meas) / meas if meas else None,
            "time_to_90pct_s": float(a["t"][i90]),
            "lateral_drift_m": float(abs(a["y"][-1] - a["y"][0])),
        }
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (b, tr) in enumerate(traces.items()):
        a = tr.arrays()
        c = f"C{i}"
        ax.plot(a["t"], a["u"], color=c, label=f"{b} (simulated)")
        if b in MEASURED:
            ax.axhline(MEASURED[b], color=c, ls="--", lw=1, label=f"{b}: seed max {MEASURED[b]}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("surge speed (m/s)")
    ax.set_title("Field trial: from rest at full PWM (seed Sec. 4.3)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "field_trial.png", dpi=110)
    plt.close(fig)
    write_results(out, NAME, loaded, res, boats=boats, figure="field_trial.png")
    return res
