#!/usr/bin/env python3
"""Health check of one Wakefield service: is its Zenoh liveliness token there?

Every service declares ``wakefield/<world>/alive/<service>`` once it is ready (``Keys.alive``).
This script opens a Zenoh session with the same configuration as the service (the same
``WAKEFIELD_ZENOH_*`` environment, so the same router and the same login), asks for that token
and exits 0 if it exists, 1 if not, 2 on a usage or connection error.  The compose files use it
as each service's ``healthcheck``::

    python /opt/wakefield/healthcheck.py water --scenario /wakefield/scenarios/demo.yaml

The world comes from ``--world``, else ``WAKEFIELD_WORLD``, else the scenario file
(``--scenario`` or ``WAKEFIELD_SCENARIO``), else ``default``.  ``--auto`` (the image's own
``HEALTHCHECK``) reads the service from the container's command line (``wakefield serve <name>
SCENARIO [--shard I/N]``, PID 1 or its child under ``init``) and the scenario from it too.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path


def world_of(world: str | None, scenario: str | None) -> str:
    """The world name from the arguments, the environment or the scenario file."""
    world = world or os.environ.get("WAKEFIELD_WORLD")
    if world:
        return world
    scenario = scenario or os.environ.get("WAKEFIELD_SCENARIO")
    if scenario:
        from wakefield.config.scenario import load_scenario

        return load_scenario(scenario).scenario.world
    return "default"


def service_of(argv: Sequence[str]) -> tuple[str, str | None] | None:
    """(service, scenario) of a ``wakefield serve`` command line, or None for another command.

    A physics shard ``--shard I/N`` with N > 1 declares ``physics-I``."""
    argv = list(argv)
    if "serve" not in argv[:-1]:
        return None
    i = argv.index("serve")
    name = argv[i + 1]
    scenario = argv[i + 2] if len(argv) > i + 2 and not argv[i + 2].startswith("-") else None
    if name == "physics" and "--shard" in argv[:-1]:
        shard = argv[argv.index("--shard") + 1]
        try:
            k, n = (int(x) for x in shard.split("/"))
        except ValueError:
            return name, scenario
        if n > 1:
            name = f"physics-{k}"
    return name, scenario


def container_service(proc: str = "/proc") -> tuple[str, str | None] | None:
    """The service this container runs: from PID 1's command line, or (under ``init``) from
    the command line of PID 1's first child that runs ``wakefield serve``."""
    pids = ["1"]
    try:
        children = (Path(proc) / "1" / "task" / "1" / "children").read_text().split()
    except OSError:
        children = []
    for pid in pids + children:
        try:
            raw = (Path(proc) / pid / "cmdline").read_bytes()
        except OSError:
            continue
        found = service_of([a.decode(errors="replace") for a in raw.split(b"\0") if a])
        if found is not None:
            return found
    return None


def check(service: str, world: str, timeout: float) -> bool:
    """True if the service's liveliness token is declared on the Zenoh network."""
    from wakefield.keys import Keys
    from wakefield.transport import open_session, zenoh_config

    key = Keys(world).alive(service)
    conf = zenoh_config()
    # a refused login or a missing router must fail the check, not retry past its deadline
    conf.insert_json5("connect/timeout_ms", str(int(1000 * max(timeout, 1.0) + 2000)))
    with open_session(conf) as session:
        return bool(list(session.liveliness().get(key, timeout=timeout)))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="healthcheck", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "service", nargs="?", help="water, wind, waves, physics, physics-1, mavlink, rerun ..."
    )
    ap.add_argument(
        "--auto", action="store_true", help="the service of this container's command line"
    )
    ap.add_argument("--world", help="world name (default: from the scenario)")
    ap.add_argument("--scenario", help="scenario file to read the world from")
    ap.add_argument("--timeout", type=float, default=2.0, help="s to wait for the token")
    ns = ap.parse_args(argv)
    if ns.auto and not ns.service:
        found = container_service()
        if found is None:
            print("healthcheck: this container runs no `wakefield serve`: nothing to check")
            return 0
        ns.service, ns.scenario = found[0], ns.scenario or found[1]
    if not ns.service:
        ap.error("name the service, or --auto")
    try:
        world = world_of(ns.world, ns.scenario)
        ok = check(ns.service, world, ns.timeout)
    except Exception as exc:  # unreachable router, bad file: unhealthy, with the reason
        print(f"healthcheck: {ns.service}: error: {exc}", file=sys.stderr)
        return 2
    if not ok:
        print(f"healthcheck: {ns.service}: no liveliness token in world {world!r}", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
