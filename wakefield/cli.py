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

MAX_ERROR_LINE = 300  # characters of one error line (an error never echoes a whole input)
MAX_ERROR_LINES = 20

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
    "public",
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
    if getattr(ns, "public", False):
        out["public"] = True
    return out


def _check_listen(ns: argparse.Namespace) -> None:
    """``serve`` listens on loopback unless ``--public`` says otherwise."""
    import os

    from wakefield.transport.session import check_loopback_listen, split_endpoints

    if getattr(ns, "public", False):
        return
    if getattr(ns, "listen", None):
        check_loopback_listen(ns.listen, where="--listen")
    elif os.environ.get("WAKEFIELD_ZENOH_LISTEN"):
        check_loopback_listen(
            split_endpoints(os.environ["WAKEFIELD_ZENOH_LISTEN"]), where="WAKEFIELD_ZENOH_LISTEN"
        )


def _add_zenoh_flags(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("zenoh")
    g.add_argument("--zenoh-config", metavar="FILE", help="Zenoh json5 config file")
    g.add_argument("--connect", action="append", metavar="ENDPOINT", help="e.g. tcp/127.0.0.1:7447")
    g.add_argument("--listen", action="append", metavar="ENDPOINT")
    g.add_argument("--zenoh-mode", dest="zenoh_mode", choices=["peer", "client", "router"])
    g.add_argument(
        "--public",
        action="store_true",
        help="listen beyond loopback (all interfaces, or --listen's) and scout by multicast; "
        "without it a service listens on 127.0.0.1 only",
    )


def _cmd_run(ns: argparse.Namespace) -> int:
    from wakefield.run import RunOptions, run_scenario
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)  # the in-process physics and the children (wakefield/threads.py)
    _warm_up_kernels()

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
        overwrite=ns.overwrite,
        hang_timeout=ns.hang_timeout,
    )
    return run_scenario(opts)


def _warm_up_kernels() -> None:
    """Compile the physics kernels before any process needs them, saying so if it takes long
    (the first run on a machine: numba compiles once, then every process loads its cache).
    Skipped when the cache holds them already (``wakefield/kernel_cache.py``): each process
    then loads what it uses, and the children start at once."""
    import threading

    from wakefield.kernel_cache import kernels_cached, mark_cached

    if kernels_cached():
        return
    from wakefield.sim.world import warm_up

    done = threading.Event()

    def notice() -> None:
        if not done.wait(3.0):
            print("wakefield: compiling the physics kernels (once per machine, about 30 s)",
                  file=sys.stderr, flush=True)  # fmt: skip

    threading.Thread(target=notice, daemon=True).start()
    try:
        warm_up()
        mark_cached()
    finally:
        done.set()


def _cmd_serve(ns: argparse.Namespace) -> int:
    from wakefield.config.scenario import load_scenario
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)  # small arrays: one BLAS thread is fastest (wakefield/threads.py)

    _check_listen(ns)
    module = importlib.import_module(SERVICES[ns.service])
    loaded = load_scenario(ns.scenario).with_overrides(seed=ns.seed)
    kwargs = {k: v for k, v in vars(ns).items() if k not in _GENERIC and v is not None}
    return int(module.main(loaded, zenoh_args=_zenoh_args(ns), **kwargs) or 0)


def _cmd_fields(ns: argparse.Namespace) -> int:
    from wakefield.fields import tools

    if ns.fields_cmd == "inspect":
        d = tools.describe_path(
            Path(ns.path), results_file=ns.results, bad_data=ns.bad_data, max_speed=ns.max_speed
        )
        print(tools.format_description(d))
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
    p.add_argument("--out", help="output folder (default: a new runs/<timestamp>-<scenario>)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace a previous run's outputs in --out"
    )
    p.add_argument(
        "--hang-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="a service silent this long counts as hung (field services are restarted)",
    )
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

    class fmt(argparse.HelpFormatter):  # noqa: N801 - shows "(default: X)" where there is one
        def _get_help_string(self, action: argparse.Action) -> str:
            h = action.help or ""
            d = action.default
            if not (d is None or d is False or d is argparse.SUPPRESS) and "%(default)" not in h:
                h += " (default: %(default)s)"
            return h

    fp = fsub.add_parser(
        "inspect",
        help="what a HEC-RAS, NetCDF (ROMS, CF grid), OpenFOAM, CSV or VTU file holds",
        description="Areas/grid, times, bounds, the plausibility guards and the largest speed "
        "the field serves (docs/fields.md).",
        formatter_class=fmt,
    )
    fp.add_argument("path", help="file, OpenFOAM case folder, or quoted glob of a time series")
    fp.add_argument("--results", help="HEC-RAS results file, when apart from the geometry")
    fp.add_argument(
        "--bad-data",
        choices=["error", "mask"],
        default="error",
        help="absurd data (NaN, too fast, negative depth, time backwards): refuse, or mask "
        "and count it",
    )
    fp.add_argument(
        "--max-speed",
        type=float,
        default=None,
        metavar="M_S",
        help="plausibility bound, m/s (default: 20 for currents, 80 for wind; docs/water.md)",
    )
    fp = fsub.add_parser("plot", help="PNG map of a field file", formatter_class=fmt)
    fp.add_argument("path")
    fp.add_argument("--out", required=True, help="PNG file to write")
    fp.add_argument(
        "--time", type=float, help="time in the file's own seconds (default: the fastest output)"
    )
    fp.add_argument("--z", type=float, help="height of the slice, m (wind: mid-height)")
    fp.add_argument("--area", help="HEC-RAS 2D flow area (default: all)")
    fp.add_argument("--results", help="HEC-RAS results file, when apart from the geometry")
    fp = fsub.add_parser(
        "sample", help="time series of a scenario's field at one point (CSV)", formatter_class=fmt
    )
    fp.add_argument("scenario")
    fp.add_argument("--field", required=True, choices=["water", "wind", "waves"])
    fp.add_argument("--point", required=True, help="X,Y[,Z] in world metres")
    fp.add_argument("--duration", type=float, default=60.0, help="seconds of simulation time")
    fp.add_argument("--dt", type=float, default=0.1, help="seconds between samples")
    fp.add_argument("--t0", type=float, default=0.0, help="first sample time, s")
    fp.add_argument("--out", required=True, help="CSV file to write")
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


def error_text(exc: BaseException | str) -> str:
    """An error for the terminal: each line cut to ``MAX_ERROR_LINE`` characters, at most
    ``MAX_ERROR_LINES`` lines (a service's log tail); a bad value is never echoed whole."""
    lines = str(exc).splitlines() or [""]
    out = []
    for line in lines[:MAX_ERROR_LINES]:
        out.append(line if len(line) <= MAX_ERROR_LINE else line[: MAX_ERROR_LINE - 3] + "...")
    if len(lines) > MAX_ERROR_LINES:
        out.append(f"... ({len(lines) - MAX_ERROR_LINES} more lines)")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser(argv)
    ns = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)  # services install their own stop handlers
    logging.basicConfig(
        level=logging.WARNING - 10 * min(ns.verbose, 2),
        format="%(asctime)s %(name)s %(levelname)s: %(message)s",
    )
    from wakefield.transport.session import ZenohSettingsError

    try:
        return int(ns.func(ns) or 0)
    except (WakefieldError, ZenohSettingsError) as exc:  # bad input: the file, key and value
        print(f"wakefield: error: {error_text(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wakefield: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except Exception as exc:  # a bug, or the system (Zenoh, a full disk): one line, no trace
        if ns.verbose:
            raise
        print(f"wakefield: error: {type(exc).__name__}: {error_text(exc).splitlines()[0]} "
              "(-v shows the traceback)", file=sys.stderr)  # fmt: skip
        return 1
