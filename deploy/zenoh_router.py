#!/usr/bin/env python3
"""A Zenoh router in one small process, for hosts without ``zenohd`` or Docker.

It opens a Zenoh session in router mode from a json5 file (``deploy/zenoh/router.json5``,
``router-to-router.json5`` or ``acl.json5``) and routes until SIGINT/SIGTERM.  The compose files
run the official ``eclipse/zenoh`` image with the same files; this script is the same router as a
Python process (the tests use it, and so can a laptop)::

    python deploy/zenoh_router.py -c deploy/zenoh/router.json5 --listen tcp/127.0.0.1:7447
    python deploy/zenoh_router.py -c deploy/zenoh/acl.json5 \\
        --set transport/auth/usrpwd/dictionary_file='"deploy/zenoh/secure/credentials.txt"'

``--listen``/``--connect`` replace the file's endpoints (also ``WAKEFIELD_ZENOH_LISTEN`` /
``WAKEFIELD_ZENOH_CONNECT``); ``--set KEY=JSON5`` sets any other key.  Once the router is up it
prints ``zenoh router ready: <listen endpoints>`` on stdout.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Sequence

import zenoh

from wakefield.transport import zenoh_config


def build_config(
    config_file: str | None,
    *,
    listen: Sequence[str] | None = None,
    connect: Sequence[str] | None = None,
    overrides: Sequence[str] = (),
) -> zenoh.Config:
    """The router's config: the file, then endpoints, then ``KEY=JSON5`` overrides."""
    conf = zenoh_config(config_file=config_file, mode="router", listen=listen, connect=connect)
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects KEY=JSON5, got {item!r}")
        try:
            conf.insert_json5(key.strip("/"), value)
        except Exception as exc:
            raise ValueError(f"--set {key}: {exc}") from exc
    if not config_file and not listen:
        conf.insert_json5("listen/endpoints", json.dumps(["tcp/[::]:7447"]))
    return conf


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="zenoh_router", description=__doc__.split("\n\n")[0])
    ap.add_argument("-c", "--config", metavar="FILE", help="Zenoh json5 config file")
    ap.add_argument("--listen", action="append", metavar="ENDPOINT", help="e.g. tcp/[::]:7447")
    ap.add_argument("--connect", action="append", metavar="ENDPOINT", help="another router")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=JSON5", dest="overrides")
    ns = ap.parse_args(argv)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        conf = build_config(ns.config, listen=ns.listen, connect=ns.connect, overrides=ns.overrides)
        session = zenoh.open(conf)
    except Exception as exc:  # a bad file or a busy port: say which, no traceback
        print(f"zenoh_router: error: {ns.config or '<defaults>'}: {exc}", file=sys.stderr)
        return 2
    with session:
        endpoints = json.loads(conf.get_json("listen/endpoints"))
        print(f"zenoh router ready: {', '.join(map(str, endpoints))}", flush=True)
        stop.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
