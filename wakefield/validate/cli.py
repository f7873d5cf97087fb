"""``wakefield validate [--quick|--full] [--out DIR] [--only CHECK ...] [--group G ...]``.

Runs the registered checks, writes ``validation.json`` and ``validation.md`` (and the checks'
PNGs, one folder per check) into ``--out``, prints the table and exits 1 when a check fails or
errors (a skip is not a failure; its reason is printed).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

DEFAULT_OUT = Path("runs") / "validate"


def add_arguments(p: argparse.ArgumentParser) -> None:
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="the cheap versions (default; CI)")
    mode.add_argument("--full", action="store_true", help="also the long versions")
    p.add_argument("--out", help=f"output folder (default {DEFAULT_OUT}-<mode>)")
    p.add_argument("--only", nargs="+", metavar="CHECK", help="checks by name (group.name)")
    p.add_argument("--group", nargs="+", metavar="GROUP", help="checks of these groups")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="processes (default: 2 or the cores there are)")  # fmt: skip
    p.add_argument("--list", action="store_true", help="list the checks and exit")
    p.add_argument("--no-progress", action="store_true")


def main(ns: argparse.Namespace) -> int:
    from wakefield.validate import core

    try:
        checks = core.select(ns.only, ns.group)
    except ValueError as exc:
        print(f"wakefield validate: {exc}", file=sys.stderr)
        return 2
    if ns.list:
        for c in checks:
            flag = " (full only)" if c.full_only else ""
            data = " (needs WAKEFIELD_DATA)" if c.needs_data else ""
            print(f"{c.name:40s} {c.doc}{flag}{data}")
        return 0
    full = bool(ns.full)
    out = Path(ns.out) if ns.out else Path(f"{DEFAULT_OUT}-{'full' if full else 'quick'}")
    env = os.environ.get("WAKEFIELD_DATA")
    data_dir = Path(env) if env and Path(env).is_dir() else None
    if env and data_dir is None:
        print(f"wakefield validate: WAKEFIELD_DATA={env} is not a directory", file=sys.stderr)
    doc = core.run(checks, full=full, out=out, jobs=max(1, ns.jobs),
                   progress=not ns.no_progress, data_dir=data_dir)  # fmt: skip
    bad = 0
    for r in doc["results"]:
        res = core.result_from_dict(r)
        if res.status in ("fail", "error"):
            bad += 1
        mark = {"pass": "ok  ", "info": "info", "skip": "skip"}.get(res.status, "FAIL")
        extra = f"  [{res.reason.splitlines()[0]}]" if res.reason else ""
        print(f"{mark} {res.id:44s} {res.display():>16s}  {res.display_tolerance()}{extra}")
    counts = ", ".join(f"{k} {v}" for k, v in sorted(doc["counts"].items()))
    print(f"\n{counts}; {doc['wall_s']:.0f} s; wrote {out / 'validation.json'} and "
          f"{out / 'validation.md'}")  # fmt: skip
    return 1 if bad else 0


def _cli(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wakefield validate", description=__doc__)
    add_arguments(ap)
    return main(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(_cli())
