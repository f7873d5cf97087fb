"""The seed paper's experiments (``wakefield experiment NAME``) and the GNC league.

Each check runs the experiment module itself (``wakefield.experiments.<name>.run``, the code of
``wakefield experiment``) into the check's folder, so its PNG and ``results.json`` are part of
the validation output.  The quick versions are those of tests/test_experiments.py (the
differential boat on the analytic scenarios); ``--full`` adds the other boats and the long
versions the docs quote.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.validate.core import REPO, Context, Result, check

T_EXP = "tests/test_experiments.py"
FULL_RUN = REPO / "docs" / "validate" / "validation.json"


def _run(ctx: Context, name: str, sub: str = "", **kw) -> dict[str, Any]:
    from wakefield.experiments import get

    out = ctx.out / (sub or name)
    get(name).run(out, **kw)
    return json.loads((out / "results.json").read_text())


def _scenario(name: str) -> Path:
    from wakefield.experiments.common import SCENARIOS

    return SCENARIOS / name


@check("experiments", cost=4.0)
def field_trial(ctx: Context) -> list[Result]:
    """field-trial (seed Sec. 4.3): terminal speeds from rest at full PWM and the time to 90 %."""
    from wakefield.config.boat import load_boat
    from wakefield.config.scenario import PhysicsConfig, StartPose
    from wakefield.experiments.common import boat_file
    from wakefield.sim import World

    boats = ["airboat", "differential", "rudder"]
    doc = _run(ctx, "field-trial", boats=boats)
    r = doc["results"]
    b = load_boat(boat_file("differential"))
    with World(PhysicsConfig(dt=0.005)) as w:
        w.add_boat("b", b, StartPose())
        m = w.model("b")
        M = m.mass + m.hydro.M_A[0, 0]
        d = m.hydro.d_q[0]
    # the tables are the horizontal pull (table_is_horizontal): 2 x 11.27 N at PWM 1700
    T = sum(float(np.interp(1700, [p for p, _ in t.table], [f for _, f in t.table]))
            for t in b.thrusters)  # fmt: skip
    t90 = math.atanh(0.9) * M / math.sqrt(T * d)
    out = []
    for bt, meas in (("airboat", 0.67), ("differential", 1.41)):
        out.append(Result(
            f"experiments.field_trial_{bt}", f"field-trial, {bt}: terminal speed (mean of the "
            "last 2 s of 25 s)", r[bt]["terminal_speed_mps"], "m/s", reference=meas,
            ref_text="seed's measured maximum; the drag coefficient was chosen to give it",
            tol=0.02, tol_kind="rel", fmt=".3f", test=f"{T_EXP}::test_field_trial_terminal_"
            "speeds", note="reproduction of the seed's model, not a test against the boat",
        ))  # fmt: skip
    out += [
        Result("experiments.field_trial_rudder", "field-trial, rudder boat: terminal speed",
               r["rudder"]["terminal_speed_mps"], "m/s", tol_kind="info", fmt=".3f",
               ref_text="not measured in the seed"),
        Result("experiments.field_trial_t90", "field-trial, differential: time to 90 % of the "
               "terminal speed", r["differential"]["time_to_90pct_s"], "s", reference=t90,
               ref_text="atanh(0.9)(m+A11)/√(T X_uu)", tol=0.1, tol_kind="abs", fmt=".2f",
               test=f"{T_EXP}::test_field_trial_terminal_speeds",
               note="0.1 s: two of the 0.05 s output samples and the 0.3 % air drag"),
        Result("experiments.field_trial_airboat_t90", "field-trial, airboat: time to 90 % of "
               "the terminal speed", r["airboat"]["time_to_90pct_s"], "s", tol_kind="info",
               fmt=".2f"),
        Result("experiments.field_trial_rudder_t90", "field-trial, rudder boat: time to 90 % of "
               "the terminal speed", r["rudder"]["time_to_90pct_s"], "s", tol_kind="info",
               fmt=".2f"),
        Result("experiments.field_trial_drift", "field-trial, differential: lateral drift over "
               "25 s", r["differential"]["lateral_drift_m"], "m", tol=1e-3, tol_kind="le",
               fmt=".1e", ref_text="symmetric thrust", test=f"{T_EXP}::test_field_trial_"
               "terminal_speeds"),
    ]  # fmt: skip
    return out


@check("experiments", cost=10.0)
def upstream(ctx: Context) -> list[Result]:
    """upstream (seed Sec. 5.2): along the bank vs mid-river against a 0.6 m/s river."""
    boats = ["differential", "rudder", "airboat"] if ctx.full else ["differential"]
    doc = _run(ctx, "upstream", boats=boats, scenario=_scenario("exp_upstream.yaml"))
    out = []
    for bt in boats:
        r = doc["results"][bt]
        bank, mid = r["bank"], r["mid"]
        full = bt != "differential"
        out += [
            Result(f"experiments.upstream_{bt}_bank_sog", f"upstream, {bt}: mean speed over "
                   "ground along the bank", bank["mean_speed_mps"], "m/s",
                   reference=1.41 - 0.216 if bt == "differential" else None,
                   ref_text="1.41 m/s − the 0.216 m/s bank current" if not full else "",
                   tol=0.05 if not full else None, tol_kind="rel" if not full else "info",
                   fmt=".2f", full_only=full, test=f"{T_EXP}::test_upstream_bank_is_faster",
                   details={"time_s": bank["time_s"], "reached": bank["reached"]}),
            Result(f"experiments.upstream_{bt}_mid_sog", f"upstream, {bt}: mean speed over "
                   "ground mid-river", mid["mean_speed_mps"], "m/s",
                   reference=1.41 - 0.6 if not full else None,
                   ref_text="1.41 m/s − the 0.6 m/s mid-river current" if not full else "",
                   tol=0.05 if not full else None, tol_kind="rel" if not full else "info",
                   fmt=".2f", full_only=full, test=f"{T_EXP}::test_upstream_bank_is_faster",
                   details={"time_s": mid["time_s"], "reached": mid["reached"]}),
            Result(f"experiments.upstream_{bt}_bank_faster", f"upstream, {bt}: the bank run is "
                   "faster and sooner (1 = yes)", float(r["bank_faster"]), "", tol=1.0,
                   tol_kind="ge", fmt=".0f", full_only=full, ref_text="river practice",
                   test=f"{T_EXP}::test_upstream_bank_is_faster"),
        ]  # fmt: skip
    return out


@check("experiments", cost=20.0)
def disturbances(ctx: Context) -> list[Result]:
    """disturbances (seed Sec. 5.4): cross-track RMS of one straight line with no disturbance,
    the current, the wind and both."""
    boats = ["differential", "rudder", "airboat"] if ctx.full else ["differential"]
    doc = _run(ctx, "disturbances", boats=boats)
    out = []
    for bt in boats:
        r = doc["results"][bt]
        full = bt != "differential"
        out.append(Result(
            f"experiments.disturbances_{bt}_none", f"disturbances, {bt}: cross-track max with no "
            "disturbance", r["none"]["xte_max_m"], "m", tol=0.01, tol_kind="le", fmt=".2f",
            full_only=full, ref_text="stays on the line", test=f"{T_EXP}::test_disturbances_"
            "both_worse_than_each"))  # fmt: skip
        for case in ("none", "current", "wind", "both"):
            for k, what in (("rms", "RMS"), ("max", "maximum")):
                out.append(Result(
                    f"experiments.disturbances_{bt}_{case}_{k}", f"disturbances, {bt}: "
                    f"cross-track {what}, {case}", r[case][f"xte_{k}_m"], "m", tol_kind="info",
                    fmt=".2f", full_only=full))  # fmt: skip
        margin = min(r["both"][k] - max(r["current"][k], r["wind"][k])
                     for k in ("xte_rms_m", "xte_max_m"))  # fmt: skip
        out.append(Result(
            f"experiments.disturbances_{bt}_both_worst", f"disturbances, {bt}: both − the worse "
            "of current and wind alone (RMS and max, smaller)", margin, "m", tol=0.0,
            tol_kind="ge", fmt=".2f", full_only=full, ref_text="seed Fig. 11: both worst",
            test=f"{T_EXP}::test_disturbances_both_worse_than_each"))  # fmt: skip
    return out


@check("experiments", cost=5.0)
def sail_polar(ctx: Context) -> list[Result]:
    """sail-polar (seed Sec. 5.3): the sailboat's no-go zone."""
    doc = _run(ctx, "sail-polar", "sail-polar-quick", wind_speeds=[3.0],
               angles_deg=[0, 15, 45, 90], duration=30.0)  # fmt: skip
    r = doc["results"]["sailboat"]
    made = r["polar"]["twa_made_good_deg"][0]
    sog = r["polar"]["sog"][0]
    out = [
        Result("experiments.sail_no_go", "sail-polar, 3 m/s wind, courses 0/15/45/90°, 30 s: "
               "no-go half-angle", r["no_go_half_angle_deg"], "°", reference=30.0,
               ref_text="about 30° (seed Fig. 10)", tol=3.0, tol_kind="abs", fmt=".1f",
               test=f"{T_EXP}::test_sail_polar_no_go_zone",
               note="±3°: the foil model's drive fades smoothly at the zone's edge and the "
               "course hold settles within a few degrees"),
        Result("experiments.sail_beam_reach", "sail-polar, 3 m/s: angle made good when "
               "commanded 90°", made[3], "°", reference=90.0, ref_text="course held", tol=3.0,
               tol_kind="abs", fmt=".1f", test=f"{T_EXP}::test_sail_polar_no_go_zone"),
        Result("experiments.sail_head_to_wind", "sail-polar, 3 m/s: speed head to wind",
               sog[0], "m/s", tol=0.1, tol_kind="le", fmt=".2f", ref_text="no drive",
               test=f"{T_EXP}::test_sail_polar_no_go_zone"),
    ]  # fmt: skip
    if ctx.full:
        doc = _run(ctx, "sail-polar", "sail-polar-full")
        r = doc["results"]["sailboat"]
        pol = r["polar"]
        out.append(Result(
            "experiments.sail_no_go_full", "sail-polar, 2-5 m/s, 11 courses, 60 s: no-go "
            "half-angle", r["no_go_half_angle_deg"], "°", reference=30.0,
            ref_text="about 30° (seed Fig. 10)", tol=3.0, tol_kind="abs", fmt=".1f",
            full_only=True, details={"polar": pol}))  # fmt: skip
        for i, W in enumerate(pol["wind_speeds"]):
            out.append(Result(
                f"experiments.sail_best_{W:g}ms", f"sail-polar, true wind {W:g} m/s: best speed "
                "over ground", max(pol["sog"][i]), "m/s", tol_kind="info", fmt=".2f",
                full_only=True))  # fmt: skip
    return out


@check("experiments", cost=7.0)
def river_crossing(ctx: Context) -> list[Result]:
    """river-crossing (seed Sec. 5.1): the peak speed in the analytic canal is Galilean."""
    boats = ["differential", "sailboat"] if ctx.full else ["differential"]
    doc = _run(ctx, "river-crossing", boats=boats, scenario=_scenario("exp_river_crossing.yaml"))
    r = doc["results"]["differential"]
    lo = 1.41 + 1.2
    extra = []
    for bt in boats:
        rb = doc["results"][bt]
        full = bt != "differential"
        for k, what, unit, fmt in (
            ("distance_m", "distance", "m", ".0f"),
            ("time_s", "time to the target", "s", ".0f"),
            ("mean_speed_mps", "mean speed over ground", "m/s", ".2f"),
            ("peak_speed_mps", "peak speed over ground", "m/s", ".2f"),
        ):
            extra.append(Result(f"experiments.river_crossing_{bt}_{k.rsplit('_', 1)[0]}",
                                f"river-crossing, analytic canal, {bt}: {what}", rb[k], unit,
                                tol_kind="info", fmt=fmt, full_only=full))  # fmt: skip
    return extra + [
        Result("experiments.river_crossing_peak", "river-crossing, analytic canal, "
               "differential: peak speed over ground", r["peak_speed_mps"], "m/s",
               reference=0.5 * (lo + 1.1 * lo), ref_text="1.41 + 1.2 m/s, up to 10 % more",
               tol=0.5 * 0.1 * lo, tol_kind="abs", fmt=".2f",
               test=f"{T_EXP}::test_river_crossing_speeds",
               details={k: r[k] for k in ("distance_m", "time_s", "mean_speed_mps", "reached")},
               note="from the speed through the water plus the canal current, up to 10 % more "
               "from the following wind and the turbulence"),
    ]  # fmt: skip


@check("experiments", cost=6.0)
def bridge_inspection(ctx: Context) -> list[Result]:
    """bridge-inspection (seed Sec. 5.5): collisions lie on the pillars' surfaces."""
    pillars = {"pillar_north": (0.0, 5.0), "pillar_south": (0.0, -5.0)}
    out = []
    for full in (False, True) if ctx.full else (False,):
        doc = _run(ctx, "bridge-inspection", "bridge-full" if full else "bridge-40s",
                   boats=["differential"], duration=None if full else 40.0,
                   scenario=_scenario("exp_bridge_inspection.yaml"))  # fmt: skip
        r = doc["results"]["differential"]
        dev = [abs(math.hypot(e["position"][0] - pillars[e["obstacle"]][0],
                              e["position"][1] - pillars[e["obstacle"]][1]) - 1.0)
               for e in r["collision_events"]]  # fmt: skip
        tag, sfx = ("whole mission", "_full") if full else ("first 40 s", "")
        out += [
            Result(f"experiments.bridge_contact_on_pillar{sfx}", f"bridge-inspection ({tag}): "
                   "contact points' distance from the pillar surface, worst",
                   max(dev) if dev else 0.0, "m", tol=0.05, tol_kind="le", fmt=".3f",
                   ref_text="radius 1 m", test=f"{T_EXP}::test_bridge_inspection_collisions_on_"
                   "the_pillars", full_only=full, details={"collisions": r["collisions"]}),
            Result(f"experiments.bridge_photo_points{sfx}", f"bridge-inspection ({tag}): photo "
                   "points reached of 8", r["photo_points_reached"], "", tol_kind="info",
                   fmt=".0f", full_only=full),
        ]  # fmt: skip
        if full:
            out += [
                Result("experiments.bridge_collisions_full", "bridge-inspection (whole "
                       "mission): collisions", r["collisions"], "", tol_kind="info", fmt=".0f",
                       full_only=True, details={"events": r["collision_events"]}),
                Result("experiments.bridge_waypoints_full", "bridge-inspection (whole "
                       "mission): waypoints passed in order", r["waypoints_passed_in_order"],
                       "", tol_kind="info", fmt=".0f", full_only=True),
                Result("experiments.bridge_time_full", "bridge-inspection (whole mission): "
                       "time", r["time_s"], "s", tol_kind="info", fmt=".0f", full_only=True),
            ]  # fmt: skip
    return out


# ------------------------------------------------------------------------------ GNC league
LEAGUE = {"controllers": ["orientation", "los"],
          "tasks": ["waypoints", "path_following", "station_keeping", "bridge_inspection"],
          "levels": ["calm", "moderate", "harsh"], "seeds": 10}  # fmt: skip
SPOT = {"controller": "los", "task": "station_keeping", "level": "moderate", "seeds": [3]}


@check("experiments", cost=300.0, full_only=True, exclusive=True)
def gnc_league(ctx: Context) -> list[Result]:
    """GNC league: orientation vs LOS, 4 tasks x 3 levels x 10 seeds (240 runs)."""
    from wakefield.bench.runner import league, run_batch

    rows = run_batch(LEAGUE["controllers"], LEAGUE["tasks"], LEAGUE["levels"], LEAGUE["seeds"],
                     ctx.out / "gnc", jobs=2, progress=False)  # fmt: skip
    _, table = league(rows)
    keep = [{k: v for k, v in r.items() if k != "trace"} for r in rows]
    out = [
        Result("experiments.league_runs", "GNC league: runs (orientation, los; 4 tasks, 3 "
               "levels, 10 seeds)", len(rows), "", tol_kind="info", fmt=".0f", full_only=True,
               details={"rows": keep, "league_md": (ctx.out / "gnc" / "league.md").read_text(),
                        "failed": sum(1 for r in rows if r.get("error"))}),
    ]  # fmt: skip
    for place, p in enumerate(table, start=1):
        c = p["controller"]
        out += [
            Result(f"experiments.league_{c}_place", f"GNC league: place of {c}", place, "",
                   tol_kind="info", fmt=".0f", full_only=True),
            Result(f"experiments.league_{c}_rank", f"GNC league: mean rank of {c}",
                   p["mean_rank"], "", tol_kind="info", fmt=".2f", full_only=True),
            Result(f"experiments.league_{c}_success", f"GNC league: success rate of {c}",
                   p["success_rate"], "%", tol_kind="info", fmt=".0f", scale=100.0,
                   full_only=True),
            Result(f"experiments.league_{c}_runs", f"GNC league: runs of {c}", p["runs"], "",
                   tol_kind="info", fmt=".0f", full_only=True),
        ]  # fmt: skip
    return out


@check("experiments", cost=4.0)
def gnc_spot(ctx: Context) -> list[Result]:
    """GNC league spot check: rerun one of the stored full run's 240 runs and compare."""
    from wakefield.bench.runner import RunSpec, run_cell
    from wakefield.validate.core import Skip

    if ctx.full:
        raise Skip("quick only: --full reruns the whole league")
    if not FULL_RUN.is_file():
        raise Skip(f"no full run file ({FULL_RUN.relative_to(REPO)})")
    stored = json.loads(FULL_RUN.read_text())
    rows = next((r["details"].get("rows") for r in stored["results"]
                 if r["id"] == "experiments.league_runs"), None)  # fmt: skip
    if not rows:
        raise Skip(f"{FULL_RUN.relative_to(REPO)} holds no GNC league runs")
    specs = [RunSpec(SPOT["controller"], SPOT["task"], SPOT["level"], s) for s in SPOT["seeds"]]
    worst = 0.0
    for n in run_cell(specs):
        old = next(r for r in rows if (r["controller"], r["task"], r["level"], int(r["seed"]))
                   == (n["controller"], n["task"], n["level"], int(n["seed"])))  # fmt: skip
        for k in ("time_s", "path_length_m", "xte_rms_m", "final_position_error_m", "energy_J"):
            a, b = float(n[k]), float(old[k])
            worst = max(worst, abs(a - b) / max(abs(b), 1e-9))
        if bool(n["success"]) != bool(old["success"]):
            worst = max(worst, 1.0)
    return [
        Result("experiments.gnc_spot", f"GNC league: run ({SPOT['controller']}, "
               f"{SPOT['task']}, {SPOT['level']}, seed {SPOT['seeds'][0]}) rerun vs the stored "
               "full run, worst relative difference of its metrics", worst, "", tol=1e-6,
               tol_kind="le", fmt=".1e", ref_text="docs/validate/validation.json",
               note="the episodes of one cell are independent: a cell of one seed gives the "
               "numbers of the same seed in the cell of ten"),
    ]  # fmt: skip
