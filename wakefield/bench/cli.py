"""``wakefield bench-gnc``: run controllers on benchmark tasks and write a league table.

    python -m wakefield.bench.cli --controller orientation los --task waypoints path_following \
        --level calm moderate harsh --seeds 10 --jobs 2 --out runs/gnc
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from wakefield.bench.levels import LEVELS_FILE, load_levels
from wakefield.bench.runner import (
    DT,
    RunSpec,
    league_markdown,
    read_csv,
    run_batch,
    score_run_dir,
    write_scenario,
)
from wakefield.bench.tasks import TASKS
from wakefield.errors import WakefieldError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``wakefield bench-gnc``."""
    parser.add_argument(
        "--controller",
        nargs="+",
        default=[],
        help="orientation, los, or package.module:Class (several to compare)",
    )
    parser.add_argument("--task", nargs="+", default=["all"], help=f"{', '.join(TASKS)} or all")
    parser.add_argument(
        "--level", nargs="+", default=["all"], help="calm, moderate, harsh (levels file) or all"
    )
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0 .. N-1 per cell")
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes")
    parser.add_argument("--out", type=Path, default=None, help="output folder")
    parser.add_argument("--boat", default="differential", help="boat type or boat file")
    parser.add_argument("--dt", type=float, default=DT, help="physics step, s (<= 0.02)")
    parser.add_argument("--levels-file", type=Path, default=LEVELS_FILE)
    parser.add_argument(
        "--merge",
        type=Path,
        nargs="*",
        default=[],
        help="results.csv of earlier batches to add to the league table",
    )
    parser.add_argument(
        "--write-scenario", type=Path, default=None,
        help="external controllers: write the scenario of --task/--level/--seed to this YAML",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="with --write-scenario / --score")
    parser.add_argument(
        "--score", type=Path, default=None,
        help="external controllers: metrics of a 'wakefield run' folder for --task/--seed",
    )  # fmt: skip
    parser.add_argument("--no-progress", action="store_true")  # fmt: skip


def main(ns: argparse.Namespace) -> int:
    """Run the batch; 0 when every run ran (whether or not it succeeded), 2 on bad input."""
    try:
        if ns.write_scenario is not None or ns.score is not None:
            return _external(ns)
        if not ns.controller or ns.out is None:
            raise ValueError("--controller and --out are required to run a batch")
        tasks = list(TASKS) if ns.task == ["all"] else ns.task
        levels = list(load_levels(ns.levels_file)) if ns.level == ["all"] else ns.level
        if ns.seeds < 1 or ns.jobs < 1:
            raise ValueError("--seeds and --jobs must be at least 1")
        rows = run_batch(ns.controller, tasks, levels, ns.seeds, ns.out, jobs=ns.jobs,
                         boat=ns.boat, dt=ns.dt, levels_file=ns.levels_file,
                         progress=not ns.no_progress)  # fmt: skip
        if ns.merge:
            allrows = [r for p in ns.merge for r in read_csv(p)] + rows
            (ns.out / "league.md").write_text(league_markdown(allrows))
    except (WakefieldError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print((ns.out / "league.md").read_text())
    failed = [r for r in rows if r.get("error")]
    for r in failed[:5]:
        print(f"run failed: {r['controller']} {r['task']} {r['level']} seed {r['seed']}: "
              f"{r['error']}", file=sys.stderr)  # fmt: skip
    return 1 if failed else 0


def _external(ns: argparse.Namespace) -> int:
    """``--write-scenario`` / ``--score``: one task for a controller outside this process."""
    if len(ns.task) != 1 or ns.task == ["all"]:
        raise ValueError("give exactly one --task with --write-scenario / --score")
    if ns.write_scenario is not None:
        level = ns.level[0] if ns.level != ["all"] else "calm"
        spec = RunSpec("external", ns.task[0], level, ns.seed, ns.boat, ns.dt, str(ns.levels_file))
        print(f"wrote {write_scenario(spec, ns.write_scenario)}")
    if ns.score is not None:
        m = score_run_dir(ns.task[0], ns.seed, ns.score)
        print(json.dumps(m, indent=2))
    return 0


def _cli(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wakefield bench-gnc", description=__doc__.split("\n")[0])
    add_arguments(ap)
    return main(ap.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(_cli())
