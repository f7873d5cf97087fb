"""``wakefield experiment NAME --out DIR [--boats ...]``: run one of the seed's experiments.

python -m wakefield.experiments.cli field-trial --out runs/field-trial
python -m wakefield.experiments.cli upstream --out runs/upstream --boats differential
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from wakefield.errors import WakefieldError
from wakefield.experiments import EXPERIMENTS, get


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``wakefield experiment``."""
    parser.add_argument("name", choices=list(EXPERIMENTS), help="experiment to run")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--boats", nargs="+", default=None,
        help="boat types (boats/<name>.yaml) or boat files; default: every type it suits",
    )  # fmt: skip
    parser.add_argument("--scenario", type=Path, default=None, help="scenario file to start from")
    parser.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    parser.add_argument("--duration", type=float, default=None, help="cap of each run, s")


def main(ns: argparse.Namespace) -> int:
    """Run the experiment of ``ns``; print its numbers; 0 on success, 2 on a config error."""
    mod = get(ns.name)
    kw = {"boats": ns.boats, "seed": ns.seed, "duration": ns.duration}
    if ns.scenario is not None:
        if ns.name == "sail-polar":
            print("sail-polar takes no scenario (it runs in a uniform wind)", file=sys.stderr)
            return 2
        kw["scenario"] = ns.scenario
    try:
        res = mod.run(ns.out, **kw)
    except (WakefieldError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(_summary(res), indent=2, default=str))
    print(f"wrote {ns.out / 'results.json'} and the figure in {ns.out}")
    return 0


def _summary(res: dict) -> dict:
    """The results without the long per-sample lists (the full ones are in results.json)."""
    out = {}
    for k, v in res.items():
        if k == "polar" or (isinstance(v, list) and len(v) > 3):
            continue
        out[k] = _summary(v) if isinstance(v, dict) else v
    return out


def _cli(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wakefield experiment", description=__doc__.split("\n")[0])
    add_arguments(ap)
    return main(ap.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(_cli())
