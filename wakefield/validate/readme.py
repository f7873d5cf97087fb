"""Rewrite the generated regions of README.md and docs/*.md from a validation run file.

    python -m wakefield.validate.readme [--run docs/validate/validation.json] [--check]

A region is the text between ``<!-- validate:NAME -->`` and ``<!-- /validate:NAME -->``; NAME
is one of :data:`REGIONS`.  Every number in a region is a result of the run file, printed as
``validation.md`` prints it.  ``--check`` rewrites nothing and exits 1 when a region differs
from what the run file gives.  tests/test_validate_readme.py checks that the quick numbers of
every region are reproduced by a fresh ``wakefield validate --quick``.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wakefield.validate.core import REPO, Result, load_run

RUN_FILE = REPO / "docs" / "validate" / "validation.json"
FILES = ("README.md", "docs/physics.md", "docs/experiments.md", "docs/gnc_league.md",
         "docs/waves.md", "docs/validate.md")  # fmt: skip
MARK = re.compile(r"<!-- validate:([a-z0-9-]+) -->(.*?)<!-- /validate:\1 -->", re.S)


class RegionError(ValueError):
    """A region names an unknown generator or a result the run file does not hold."""


@dataclass(frozen=True)
class Row:
    """One table row: ``label``, the results ``ids`` shown in its value cell (joined by
    `` / ``), an optional reference and bound text (default: the results' own)."""

    label: str
    ids: tuple[str, ...]
    reference: str | None = None
    bound: str | None = None


@dataclass(frozen=True)
class Table:
    """A table of rows, with the column heads and which columns to show."""

    rows: tuple[Row, ...]
    heads: tuple[str, ...] = ("check", "simulated", "reference", "tolerance", "reproduce")
    with_test: bool = False

    def ids(self) -> list[str]:
        return [i for r in self.rows for i in r.ids]


@dataclass(frozen=True)
class Text:
    """A paragraph made by ``render(run) -> str``; ``uses`` lists the result ids it prints."""

    render: Callable[[dict[str, Any]], str]
    uses: tuple[str, ...] = field(default_factory=tuple)

    def ids(self) -> list[str]:
        return list(self.uses)


def _get(run: dict[str, Any], rid: str) -> Result:
    r = run["by_id"].get(rid)
    if r is None:
        raise RegionError(f"the run file has no result {rid!r}")
    if r.value is None:
        raise RegionError(f"result {rid!r} has no value ({r.status}: {r.reason})")
    return r


def _checks(rs: Sequence[Result]) -> str:
    names = list(dict.fromkeys(r.check for r in rs))
    mode = " --full" if any(r.full_only for r in rs) else ""
    return f"`wakefield validate{mode} --only {' '.join(names)}`"


def render_table(t: Table, run: dict[str, Any]) -> str:
    lines = ["| " + " | ".join(t.heads) + " |", "|" + "---|" * len(t.heads)]
    for row in t.rows:
        rs = [_get(run, i) for i in row.ids]
        for r in rs:
            if re.search(r"\d", r.unit):
                raise RegionError(f"{r.id}: units with digits cannot be read back ({r.unit!r})")
        vals = " / ".join(r.display() for r in rs)
        nums = [r.reference_number() for r in rs]
        texts = " / ".join(dict.fromkeys(r.ref_text for r in rs if r.ref_text))
        ref = " / ".join(n for n in nums if n)
        ref = f"{ref} ({texts})" if ref and texts else (ref or texts)
        ref = row.reference or ref
        bound = row.bound or " / ".join(
            dict.fromkeys(r.display_tolerance() for r in rs if r.tol_kind != "info")
        )
        cells = [row.label, vals, ref, bound or "reported", _checks(rs)]
        if t.with_test:
            tests = dict.fromkeys(r.test.split("::")[-1] for r in rs if r.test)
            cells.append(", ".join(f"`{x}`" for x in tests))
        cells = [c.replace("|", "\\|") for c in cells]  # |x| in a label is not a cell border
        lines.append("| " + " | ".join(cells[: len(t.heads)]) + " |")
    return "\n".join(lines)


def _d(run: dict[str, Any], rid: str) -> str:
    return _get(run, rid).display()


# ------------------------------------------------------------------------------ regions
REPRODUCES = Table((
    Row("Lutra Airboat / Lutra Prop terminal speed at full PWM (seed Sec. 4.3): the solver "
        "reproduces the seed's model, whose drag coefficients were chosen to give these speeds",
        ("physics.terminal_speed_airboat", "physics.terminal_speed_differential"),
        reference="0.67 / 1.41 m/s measured"),
    Row("same runs against the declared model's √(T/d)",
        ("physics.terminal_speed_airboat_model", "physics.terminal_speed_differential_model"),
        reference="closed form"),
    Row("box hull heave / roll natural period, error", ("physics.box_heave_period",
        "physics.box_roll_period"), reference="damped analytic periods"),
    Row("heave in 20 m waves / amplitude; pitch / wave slope", ("physics.heave_long_waves",
        "physics.pitch_long_waves"), reference="model's quasi-linear 1.010; 1 (long waves)"),
    Row("drift in a 0.5 m/s current; in a steady 5 m/s wind: worst deviation",
        ("physics.drift_current", "physics.drift_wind"), reference="closed forms (Riccati; "
        "drag balance)"),
    Row("pillar impact at 3 m/s: events; impulse vs m·Δv; bow inside the pillar",
        ("physics.pillar_events", "physics.pillar_impulse", "physics.pillar_penetration"),
        reference="one event; rigid-body momentum; no tunnelling"),
    Row("JONSWAP sea, Hs = 4 std(η) of a 4 h record, error: seed 0; mean of seeds 0-5 "
        "(tolerance 3 standard errors); spread over the seeds, the sampling error of one record",
        ("waves.hs_seed0", "waves.hs_mean6", "waves.hs_spread6"),
        reference="target Hs 2 m; the table's Hs (−0.26 %)"),
    Row("Kaimal gusts with the generator's rescale undone: record variance / σ²; mean variance "
        "of 10-min windows over 32 seeds / σ² (tolerance: 3 standard errors)",
        ("wind.gust_record_variance", "wind.gust_window_variance")),
    Row("HEC-RAS face-velocity reconstruction (Bald Eagle Creek) vs HEC-RAS's own cell values",
        ("water.hecras_reference_points",), reference="the results file (needs the shared "
        "data)"),
    Row("sailboat no-go half-angle (3 m/s wind, courses 0/15/45/90°, 30 s)",
        ("experiments.sail_no_go",), reference="about 30° (seed Fig. 10)"),
    Row("upstream, along the bank vs mid-river (seed Fig. 9): mean speed over ground",
        ("experiments.upstream_differential_bank_sog", "experiments.upstream_differential_mid_sog"),
        reference="1.41 m/s − the local current; bank faster"),
    Row("straight line, cross-track RMS: none / current / wind / both (seed Fig. 11); both − "
        "the worse alone", ("experiments.disturbances_differential_none_rms",
        "experiments.disturbances_differential_current_rms",
        "experiments.disturbances_differential_wind_rms",
        "experiments.disturbances_differential_both_rms",
        "experiments.disturbances_differential_both_worst"), reference="both worst"),
))  # fmt: skip

PHYSICS = Table(
    (
        Row("displaced mass / mass − 1 at rest, every boat file", ("physics.displacement",)),
        Row("drift at rest over 60 s", ("physics.rest_drift",)),
        Row("box heave period vs 2π√((m+A33)/(ρgA_wp)) / √(1−ζ²)", ("physics.box_heave_period",)),
        Row("box roll period vs 2π√((I44+A44)/(ρgV GM_T)) / √(1−ζ²)", ("physics.box_roll_period",)),
        Row(
            "free-decay peak ratio, heave / roll, vs exp(−2πζ/√(1−ζ²))",
            ("physics.box_heave_decay", "physics.box_roll_decay"),
        ),
        Row(
            "A33 = 20 m: period / T_n − 1 at 1 ms / 10 ms vs the scheme's own −(ω dt)²/24",
            ("physics.large_added_mass_dt1ms", "physics.large_added_mass_dt10ms"),
        ),
        Row("heave in 20 m head waves / amplitude", ("physics.heave_long_waves",)),
        Row(
            "the same from the wave field at the default 20 Hz field rate",
            ("physics.heave_field_rate",),
        ),
        Row("heave in 0.2 m waves / amplitude (48 elements)", ("physics.heave_short_waves",)),
        Row(
            "pitch / wave slope in 20 m head waves; correlation with −slope",
            ("physics.pitch_long_waves", "physics.pitch_phase_long_waves"),
        ),
        Row("drift in a 0.5 m/s current: max |u − Riccati| / U", ("physics.drift_current",)),
        Row(
            "drift in a 5 m/s wind (astern, abeam) vs k (W−U)² = b U + d U²",
            ("physics.drift_wind",),
        ),
        Row(
            "field trial, terminal speed (the seed's model; airboat / differential)",
            ("physics.terminal_speed_airboat", "physics.terminal_speed_differential"),
            reference="0.67 / 1.41 m/s, the speeds the drag coefficients were chosen for",
        ),
        Row(
            "terminal speed / √(T/d) − 1",
            ("physics.terminal_speed_airboat_model", "physics.terminal_speed_differential_model"),
        ),
        Row(
            "speed curve, max |u − U tanh(t√(Td)/(m+A11))| / U",
            ("physics.speed_curve_airboat", "physics.speed_curve_differential"),
        ),
        Row(
            "thrust falling with advance speed: steady speed / closed-form root − 1",
            ("physics.advance_speed",),
        ),
        Row(
            "differential, opposite equal thrust: yaw rate vs N_r r + N_rr r² = N",
            ("physics.spin_rate",),
        ),
        Row(
            "rudder boat: starboard / port turn rate − 1; moment balance",
            ("physics.rudder_symmetry", "physics.rudder_balance"),
        ),
        Row(
            "pillar at 3 m/s: events; impulse vs m·Δv; approach speed; bow inside",
            (
                "physics.pillar_events",
                "physics.pillar_impulse",
                "physics.pillar_speed",
                "physics.pillar_penetration",
            ),
            reference="one contact episode; rigid-body momentum change; coasting closed form "
            "u0 / (1 + d·gap / M); no tunnelling",
        ),
        Row(
            "pressed on a quay wall at full thrust: contact force", ("physics.quay_contact_force",)
        ),
    ),
    heads=("check", "result", "reference", "bound", "reproduce", "test"),
    with_test=True,
)
# fmt: skip


def _league(run: dict[str, Any]) -> str:
    rows = ["| place | controller | mean rank | success rate | runs |", "|---:|---|---:|---:|---:|"]
    ctrl = sorted({i.split("_")[1] for i in run["by_id"] if i.startswith("experiments.league_")
                   and i.endswith("_place")},
                  key=lambda c: _get(run, f"experiments.league_{c}_place").value)  # fmt: skip
    if not ctrl:
        raise RegionError("the run file has no GNC league (run --full)")
    for c in ctrl:
        rows.append(
            f"| {_d(run, f'experiments.league_{c}_place')} | {c} | "
            f"{_d(run, f'experiments.league_{c}_rank')} | "
            f"{_d(run, f'experiments.league_{c}_success')} | "
            f"{_d(run, f'experiments.league_{c}_runs')} |"
        )
    return "\n".join(rows)


def _league_full(run: dict[str, Any]) -> str:
    md = _get(run, "experiments.league_runs").details.get("league_md")
    if not md:
        raise RegionError("experiments.league_runs has no league table")
    return md.strip()


def _stamp(run: dict[str, Any]) -> str:
    m = run["machine"]
    load = m["load_average_1min"]
    return (
        f"{run['started'][:10]}, {m['cpu']}, {m['cores']} cores, load {load:.1f} at the start, "
        f"commit {run.get('git') or '?'}"
    )


def _speed(run: dict[str, Any]) -> str:
    g = lambda i: _d(run, f"benchmarks.{i}")  # noqa: E731
    return (
        f"Figures of `wakefield validate --full` ({_stamp(run)}; "
        "`benchmarks/bench_physics.py`, CPU time, machine shared): the demo scenario in-process "
        f"(one boat, current, wind, waves, sensors, 1 ms step) costs {g('demo_us_per_step')} "
        f"per physics step, a real-time factor of {g('demo_rtf')} for the physics loop, "
        f"{g('demo_pybullet_ratio')} times faster than the same world stepped by pybullet; a "
        f"fleet of Lutra Props in waves costs {g('fleet_1_us')} per boat-step alone, "
        f"{g('fleet_10_us')} with 10 boats, {g('fleet_100_us')} with 100 and "
        f"{g('fleet_1000_us')} with 1 000 in one world; `make_vec` with 64 episodes in one "
        f"world steps {g('vector_64_ratio')} times as many environments per second as "
        f"SyncVectorEnv; over Zenoh services the demo's loop runs at "
        f"{g('services_rtf_ratio')} of its in-process real-time factor, its processes (the "
        f"physics, three field services, linked directly, and the hub, on 2 cores) "
        f"using {g('services_cpu_ratio')} times the CPU of the in-process command."
    )


SPEED_IDS = ("benchmarks.demo_us_per_step", "benchmarks.demo_rtf", "benchmarks.demo_pybullet_ratio",
             "benchmarks.fleet_1_us", "benchmarks.fleet_10_us", "benchmarks.fleet_100_us",
             "benchmarks.fleet_1000_us", "benchmarks.vector_64_ratio",
             "benchmarks.services_rtf_ratio", "benchmarks.services_cpu_ratio")  # fmt: skip


def _boats_table(kind: str) -> Callable[[dict[str, Any]], str]:
    boats = ("differential", "rudder", "airboat")

    def render(run: dict[str, Any]) -> str:
        if kind == "upstream":
            rows = ["| boat | bank: time | bank: mean SOG | mid: time | mid: mean SOG | bank "
                    "faster |", "|---|---:|---:|---:|---:|---|"]  # fmt: skip
            for b in boats:
                bank = _get(run, f"experiments.upstream_{b}_bank_sog")
                mid = _get(run, f"experiments.upstream_{b}_mid_sog")
                faster = _get(run, f"experiments.upstream_{b}_bank_faster").value

                def tm(r: Result) -> str:
                    d = r.details
                    return f"{d['time_s']:.0f} s" if d.get("reached") else "not reached"

                rows.append(f"| {b} | {tm(bank)} | {bank.display()} | {tm(mid)} | "
                            f"{mid.display()} | {'yes' if faster else 'no'} |")  # fmt: skip
            return "\n".join(rows)
        rows = ["| boat | none RMS / max | current | wind | both | both − worse alone |",
                "|---|---:|---:|---:|---:|---:|"]  # fmt: skip
        for b in boats:
            cells = []
            for case in ("none", "current", "wind", "both"):
                rms = _d(run, f"experiments.disturbances_{b}_{case}_rms")
                cells.append(f"{rms} / {_d(run, f'experiments.disturbances_{b}_{case}_max')}")
            m = _get(run, f"experiments.disturbances_{b}_both_worst").display()
            rows.append(f"| {b} | " + " | ".join(cells) + f" | {m} |")
        return "\n".join(rows)

    return render


def _boat_ids(kind: str) -> tuple[str, ...]:
    boats = ("differential", "rudder", "airboat")
    if kind == "upstream":
        keys = ("bank_sog", "mid_sog", "bank_faster")
    else:
        keys = tuple(f"{c}_{k}" for c in ("none", "current", "wind", "both")
                     for k in ("rms", "max")) + ("both_worst",)  # fmt: skip
    return tuple(f"experiments.{kind}_{b}_{k}" for b in boats for k in keys)


def _polar(run: dict[str, Any]) -> str:
    r = _get(run, "experiments.sail_no_go_full")
    pol = r.details["polar"]
    ang = list(pol["angles_deg"]) if "angles_deg" in pol else None
    rows = ["| true wind | best speed | at 45° | 90° | 135° | 180° | head to wind (0°) |",
            "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for i, W in enumerate(pol["wind_speeds"]):
        sog = pol["sog"][i]
        a = ang or pol["angles_commanded_deg"]
        at = {round(float(x)): s for x, s in zip(a, sog, strict=True)}
        rows.append(f"| {W:g} m/s | {max(sog):.2f} m/s | {at[45]:.2f} | {at[90]:.2f} | "
                    f"{at[135]:.2f} | {at[180]:.2f} | {at[0]:.2f} |")  # fmt: skip
    rows += ["", f"No-go half-angle over all these runs: {r.display()} (`wakefield validate "
             "--full --only experiments.sail_polar`)."]  # fmt: skip
    return "\n".join(rows)


def _field_trial(run: dict[str, Any]) -> str:
    rows = ["| boat | terminal speed | seed measured | error | time to 90 % |",
            "|---|---:|---:|---:|---:|"]  # fmt: skip
    for b, meas in (("airboat", 0.67), ("differential", 1.41), ("rudder", None)):
        r = _get(run, f"experiments.field_trial_{b}")
        err = f"{100 * (r.value / meas - 1):+.2f} %" if meas else ""
        t90 = _d(run, "experiments.field_trial_t90" if b == "differential"
                 else f"experiments.field_trial_{b}_t90")  # fmt: skip
        rows.append(f"| {b} | {r.display()} | {f'{meas} m/s' if meas else '(not measured)'} | "
                    f"{err} | {t90} |")  # fmt: skip
    return "\n".join(rows)


def _waves_hs(run: dict[str, Any]) -> str:
    return (f"{_d(run, 'waves.hs_seed0')} for seed 0 of the test; over seeds 0-5 mean "
            f"{_d(run, 'waves.hs_mean6')}, spread {_d(run, 'waves.hs_spread6')} (the sampling "
            f"error of one record), worst {_d(run, 'waves.hs_worst6')}; over seeds 0-23 worst "
            f"{_d(run, 'waves.hs_worst24')}, which is why 3 % is the bound of one record and the "
            f"mean is checked against 3 standard errors; "
            f"`wakefield validate --only waves.jonswap_records`")  # fmt: skip


def _physics_cost(run: dict[str, Any]) -> str:
    rows = ["| boats in one world | CPU µs per boat-step | real-time factor at 1 ms | "
            "stepped by pybullet / compiled |", "|---:|---:|---:|---:|"]  # fmt: skip
    for n in (1, 10, 100, 1000):
        us = _get(run, f"benchmarks.fleet_{n}_us")
        pb = run["by_id"].get(f"benchmarks.fleet_{n}_pybullet_ratio")
        rows.append(f"| {n} | {us.display()} | {1e3 / (us.value * n):.1f} | "
                    f"{pb.display() if pb and pb.value else 'not run'} |")  # fmt: skip
    rows += ["", f"Machine and date: {_stamp(run)} (`wakefield validate --full --only "
             "benchmarks.physics`)."]  # fmt: skip
    return "\n".join(rows)


def _river(run: dict[str, Any]) -> str:
    def one(bt: str) -> str:
        g = lambda k: _d(run, f"experiments.river_crossing_{bt}_{k}")  # noqa: E731
        return (
            f"{bt} {g('distance')} in {g('time')}, mean {g('mean_speed')}, peak {g('peak_speed')}"
        )

    return f"{one('differential')}; {one('sailboat')} (`wakefield validate --full --only " \
        "experiments.river_crossing`)"  # fmt: skip


def _bridge(run: dict[str, Any]) -> str:
    ev = _get(run, "experiments.bridge_collisions_full")
    evs = ev.details.get("events", [])
    what = ", ".join(f"{e['obstacle'].replace('pillar_', '')} pillar, {e['normal_speed']:.2f} m/s"
                     for e in evs)  # fmt: skip
    return (f"{_d(run, 'experiments.bridge_photo_points_full')} / 8 | {ev.display()}"
            f"{f' ({what})' if what else ''} | {_d(run, 'experiments.bridge_waypoints_full')} / 8 "
            f"| {_d(run, 'experiments.bridge_time_full')}")  # fmt: skip


def _interop(run: dict[str, Any]) -> str:
    from wakefield.validate.interop import SUITES

    rows = ["| test file | what the other side is | passed | failed | skipped |",
            "|---|---|---:|---:|---:|"]  # fmt: skip
    for key, (path, what) in SUITES.items():
        r = _get(run, f"interop.{key}")
        d = r.details
        rows.append(f"| `{path}` | {what} | {d['passed']} | {d['failed']} | {d['skipped']} |")
    return "\n".join(rows)


def _time_full(run: dict[str, Any]) -> str:
    return f"{run['wall_s'] / 60:.0f} min ({run['started'][:10]}, {run['jobs']} processes)"


REGIONS: dict[str, Table | Text] = {
    "physics-cost": Text(_physics_cost, tuple(f"benchmarks.fleet_{n}_us" for n in
                                              (1, 10, 100, 1000))),
    "ts-airboat": Text(lambda r: _d(r, "physics.terminal_speed_airboat"),
                       ("physics.terminal_speed_airboat",)),
    "ts-differential": Text(lambda r: _d(r, "physics.terminal_speed_differential"),
                            ("physics.terminal_speed_differential",)),
    "exp-river-crossing": Text(_river, tuple(
        f"experiments.river_crossing_{b}_{k}" for b in ("differential", "sailboat")
        for k in ("distance", "time", "mean_speed", "peak_speed"))),
    "exp-bridge": Text(_bridge, ("experiments.bridge_photo_points_full",
                                 "experiments.bridge_collisions_full",
                                 "experiments.bridge_waypoints_full",
                                 "experiments.bridge_time_full")),
    "time-full": Text(_time_full, ()),
    "interop": Text(_interop, ()),
    "reproduces": REPRODUCES,
    "physics-checks": PHYSICS,
    "league": Text(_league, tuple(f"experiments.league_{c}_{k}" for c in ("los", "orientation")
                                  for k in ("place", "rank", "success", "runs"))),
    "league-full": Text(_league_full, ("experiments.league_runs",)),
    "speed": Text(_speed, SPEED_IDS),
    "exp-field-trial": Text(_field_trial, ("experiments.field_trial_airboat",
                                           "experiments.field_trial_differential",
                                           "experiments.field_trial_rudder",
                                           "experiments.field_trial_t90",
                                           "experiments.field_trial_airboat_t90",
                                           "experiments.field_trial_rudder_t90")),
    "exp-upstream": Text(_boats_table("upstream"), _boat_ids("upstream")),
    "exp-disturbances": Text(_boats_table("disturbances"), _boat_ids("disturbances")),
    "exp-sail-polar": Text(_polar, ("experiments.sail_no_go_full",)),
    "waves-hs": Text(_waves_hs, ("waves.hs_seed0", "waves.hs_mean6", "waves.hs_spread6",
                                 "waves.hs_worst6", "waves.hs_worst24")),
    "waves-peak": Text(
        lambda r: f"seed 0 {_d(r, 'waves.peak_energy_seed0')}, worst of seeds 0-5 "
        f"{_d(r, 'waves.peak_energy_worst6')}",
        ("waves.peak_energy_seed0", "waves.peak_energy_worst6"),
    ),
    "waves-dir": Text(
        lambda r: f"{_d(r, 'waves.direction_worst6')} worst of seeds 0-5",
        ("waves.direction_worst6",),
    ),
}  # fmt: skip


def render(name: str, run: dict[str, Any]) -> str:
    spec = REGIONS.get(name)
    if spec is None:
        raise RegionError(f"unknown region {name!r}; known: {sorted(REGIONS)}")
    return render_table(spec, run) if isinstance(spec, Table) else spec.render(run)


def _wrap(name: str, body: str, block: bool) -> str:
    """A region keeps its form: a block (markers on their own lines) or inline text."""
    sep = "\n" if block else ""
    return f"<!-- validate:{name} -->{sep}{body}{sep}<!-- /validate:{name} -->"


def regions_in(text: str) -> list[tuple[str, str]]:
    """(name, body) of every region in ``text``, body without the surrounding newlines."""
    return [(m.group(1), m.group(2).strip("\n")) for m in MARK.finditer(text)]


def rewrite(text: str, run: dict[str, Any]) -> str:
    def one(m: re.Match) -> str:
        return _wrap(m.group(1), render(m.group(1), run), m.group(2).startswith("\n"))

    return MARK.sub(one, text)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m wakefield.validate.readme",
                                 description=__doc__.splitlines()[0])  # fmt: skip
    ap.add_argument("--run", default=str(RUN_FILE), help="validation.json of a --full run")
    ap.add_argument("--check", action="store_true", help="only report differences")
    ap.add_argument("--store", metavar="RUN_DIR",
                    help="first copy RUN_DIR/validation.json and .md (a --full run) to "
                    "docs/validate/")  # fmt: skip
    ap.add_argument("files", nargs="*", help=f"files to rewrite (default: {', '.join(FILES)})")
    ns = ap.parse_args(argv)
    if ns.store:
        import shutil

        RUN_FILE.parent.mkdir(parents=True, exist_ok=True)
        for name in ("validation.json", "validation.md"):
            shutil.copyfile(Path(ns.store) / name, RUN_FILE.parent / name)
        ns.run = str(RUN_FILE)
    run = load_run(Path(ns.run))
    if run.get("mode") != "full":
        print(f"{ns.run}: not a --full run (mode {run.get('mode')!r})", file=sys.stderr)
        return 2
    stale = 0
    for f in ns.files or FILES:
        p = REPO / f if not Path(f).is_absolute() else Path(f)
        if not p.is_file():
            continue
        old = p.read_text()
        try:
            new = rewrite(old, run)
        except RegionError as exc:
            print(f"{p}: {exc}", file=sys.stderr)
            return 2
        if new != old:
            stale += 1
            if ns.check:
                print(f"{p}: generated regions differ from {ns.run}")
            else:
                p.write_text(new)
                print(f"rewrote {p}")
    return 1 if ns.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
