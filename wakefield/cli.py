"""The ``wakefield`` command line: run scenarios, serve one service, inspect fields, plot runs.

Every subcommand is a thin shell around library code; see ``wakefield --help``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from wakefield.errors import WakefieldError

SERVICES = {
    "water": "services.water.service",
    "wind": "services.wind.service",
    "waves": "services.waves.service",
    "physics": "services.physics.service",
    "mavlink": "gateways.mavlink.service",
    "rerun": "gateways.rerun.service",
    "ros2": "gateways.ros2.service",
}


# argparse destinations every ``serve`` subcommand has; the rest go to the service's ``main``.
_GENERIC = {
    "cmd",
    "seed",
    "service",
    "scenario",
    "func",
    "verbose",
    "zenoh_config",
    "connect",
    "listen",
    "zenoh_mode",
}


# Subcommands whose flags and work live in their own packages (imported only when chosen).
TOOLS = {
    "calibrate": (
        "wakefield.calibration.cli",
        "fit a boat to measured trials (docs/calibration.md)",
    ),
    "experiment": ("wakefield.experiments.cli", "reproduce a seed-paper experiment"),
    "bench-gnc": ("wakefield.bench.cli", "rank controllers on tasks and disturbance levels"),
    "validate": (
        "wakefield.validate.cli",
        "recompute every number of the README and docs (docs/validate.md)",
    ),
}


def _cmd_tool(ns: argparse.Namespace) -> int:
    return int(importlib.import_module(TOOLS[ns.cmd][0]).main(ns) or 0)


def _zenoh_args(ns: argparse.Namespace) -> dict:
    out: dict = {}
    if getattr(ns, "zenoh_config", None):
        out["config_file"] = ns.zenoh_config
    if getattr(ns, "connect", None):
        out["connect"] = ns.connect
    if getattr(ns, "listen", None):
        out["listen"] = ns.listen
    if getattr(ns, "zenoh_mode", None):
        out["mode"] = ns.zenoh_mode
    return out


def _add_zenoh_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("zenoh")
    g.add_argument("--zenoh-config", metavar="FILE", help="Zenoh json5 config file")
    g.add_argument("--connect", action="append", metavar="ENDPOINT", help="e.g. tcp/127.0.0.1:7447")
    g.add_argument("--listen", action="append", metavar="ENDPOINT")
    g.add_argument("--zenoh-mode", dest="zenoh_mode", choices=["peer", "client", "router"])


def _cmd_run(ns: argparse.Namespace) -> int:
    from wakefield.run import RunOptions, run_scenario
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)  # the in-process physics and the children (wakefield/threads.py)

    opts = RunOptions(
        scenario=Path(ns.scenario),
        duration=ns.duration,
        seed=ns.seed,
        out=Path(ns.out) if ns.out else None,
        inproc=ns.inproc,
        rerun=ns.rerun,
        mavlink=ns.mavlink or bool(ns.mavlink_args),
        mavlink_args=ns.mavlink_args or "",
        ros2=ns.ros2 or bool(ns.ros2_args),
        ros2_args=ns.ros2_args or "",
        realtime=ns.realtime,
        progress=not ns.no_progress,
        plots=not ns.no_plots,
    )
    return run_scenario(opts)


def _cmd_serve(ns: argparse.Namespace) -> int:
    from wakefield.config.scenario import load_scenario
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)  # small arrays: one BLAS thread is fastest (wakefield/threads.py)

    module = importlib.import_module(SERVICES[ns.service])
    loaded = load_scenario(ns.scenario).with_overrides(seed=ns.seed)
    kwargs = {k: v for k, v in vars(ns).items() if k not in _GENERIC and v is not None}
    return int(module.main(loaded, zenoh_args=_zenoh_args(ns), **kwargs) or 0)


def _cmd_fields(ns: argparse.Namespace) -> int:
    from wakefield.fields import tools

    if ns.fields_cmd == "inspect":
        extra = {"results_file": ns.results} if ns.results else {}
        print(tools.format_description(tools.describe_path(Path(ns.path), **extra)))
        return 0
    if ns.fields_cmd == "plot":
        out = tools.plot_path(
            Path(ns.path), Path(ns.out), time_s=ns.time, z=ns.z, area=ns.area, results=ns.results
        )
        print(f"wrote {out}")
        return 0
    if ns.fields_cmd == "sample":
        out = tools.sample_to_csv(
            Path(ns.scenario),
            kind=ns.field,
            point=tools.parse_point(ns.point),
            duration=ns.duration,
            dt=ns.dt,
            out=Path(ns.out),
            t0=ns.t0,
        )
        print(f"wrote {out}")
        return 0
    raise AssertionError(ns.fields_cmd)


def _cmd_plot(ns: argparse.Namespace) -> int:
    from wakefield.report.plots import make_report

    for p in make_report(Path(ns.run_dir)):
        print(f"wrote {p}")
    return 0


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="wakefield", description=__doc__)
    ap.add_argument("-v", "--verbose", action="count", default=0)
    sub = ap.add_subparsers(dest="cmd", required=True)

    p = sub.add_parser("run", help="run a scenario (all services on localhost, or --inproc)")
    p.add_argument("scenario")
    p.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--out", help="output folder (default runs/<timestamp>-<scenario>)")
    p.add_argument("--inproc", action="store_true", help="one process, no Zenoh")
    p.add_argument("--rerun", choices=["save", "serve", "connect"], help="stream to Rerun")
    p.add_argument("--mavlink", action="store_true", help="start the MAVLink gateway")
    p.add_argument(
        "--mavlink-args",
        metavar="FLAGS",
        help='flags for the gateway, e.g. "--base-port 14560 --px4" (see serve mavlink -h)',
    )
    p.add_argument("--ros2", action="store_true", help="start the ROS 2 gateway (docs/ros2.md)")
    p.add_argument(
        "--ros2-args",
        metavar="FLAGS",
        help='flags for the ROS 2 gateway, e.g. "--ros-connect tcp/10.0.0.2:7447" (serve ros2 -h)',
    )
    p.add_argument(
        "--realtime",
        nargs="?",
        type=float,
        const=1.0,
        default=None,
        metavar="FACTOR",
        help="pace to the wall clock (optionally FACTOR times faster)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG report")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("serve", help="run one service as its own process")
    ssub = p.add_subparsers(dest="service", required=True)
    args = list(sys.argv[1:] if argv is None else argv)
    chosen = args[args.index("serve") + 1] if "serve" in args[:-1] else None
    for name, modname in SERVICES.items():
        sp = ssub.add_parser(name, help=f"the {name} service")
        sp.add_argument("scenario")
        sp.add_argument("--seed", type=int, help="override the scenario's seed")
        _add_zenoh_flags(sp)
        sp.set_defaults(func=_cmd_serve)
        if name != chosen:
            continue  # import only the service that runs: the others pull in heavy libraries
        mod = importlib.import_module(modname)
        if hasattr(mod, "add_arguments"):
            mod.add_arguments(sp)  # service flags: keyword arguments of its main()

    p = sub.add_parser("fields", help="inspect, plot and sample fields")
    fsub = p.add_subparsers(dest="fields_cmd", required=True)
    fp = fsub.add_parser("inspect", help="what a HEC-RAS, OpenFOAM, CSV or VTU file holds")
    fp.add_argument("path")
    fp.add_argument("--results", help="HEC-RAS results file, when apart from the geometry")
    fp = fsub.add_parser("plot", help="PNG map of a field file")
    fp.add_argument("path")
    fp.add_argument("--out", required=True)
    fp.add_argument("--time", type=float, help="time in the file's own seconds")
    fp.add_argument("--z", type=float, help="height of the slice (wind)")
    fp.add_argument("--area", help="HEC-RAS 2D flow area (default: all)")
    fp.add_argument("--results", help="HEC-RAS results file, when apart from the geometry")
    fp = fsub.add_parser("sample", help="time series of a scenario's field at one point (CSV)")
    fp.add_argument("scenario")
    fp.add_argument("--field", required=True, choices=["water", "wind", "waves"])
    fp.add_argument("--point", required=True, help="X,Y[,Z] in world metres")
    fp.add_argument("--duration", type=float, default=60.0)
    fp.add_argument("--dt", type=float, default=0.1)
    fp.add_argument("--t0", type=float, default=0.0)
    fp.add_argument("--out", required=True)
    p.set_defaults(func=_cmd_fields)

    for name, (modname, help_text) in TOOLS.items():
        tp = sub.add_parser(name, help=help_text)
        tp.set_defaults(func=_cmd_tool)
        if args[:1] == [name]:
            importlib.import_module(modname).add_arguments(tp)

    p = sub.add_parser("plot", help="(re)draw the report PNGs of a run folder")
    p.add_argument("run_dir")
    p.set_defaults(func=_cmd_plot)
    return ap


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM (kill, docker stop): the same clean stop as Ctrl-C


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser(argv)
    ns = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)  # services install their own stop handlers
    logging.basicConfig(
        level=logging.WARNING - 10 * min(ns.verbose, 2),
        format="%(asctime)s %(name)s %(levelname)s: %(message)s",
    )
    try:
        return int(ns.func(ns) or 0)
    except WakefieldError as exc:
        print(f"wakefield: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wakefield: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
