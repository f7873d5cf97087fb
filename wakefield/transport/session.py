"""Open Zenoh sessions from a config file, environment variables or arguments.

Precedence: explicit arguments, then ``WAKEFIELD_ZENOH_CONFIG`` (a json5 file),
``WAKEFIELD_ZENOH_CONNECT`` / ``WAKEFIELD_ZENOH_LISTEN`` (comma-separated endpoints) and
``WAKEFIELD_ZENOH_MODE``.  With none of these, a peer that scouts by multicast (Zenoh's default).
``wakefield run`` sets ``WAKEFIELD_ZENOH_CONNECT`` to its own loopback listener, so its children
find each other without a router or multicast.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence

import zenoh


def _split(v: str | None) -> list[str]:
    return [e.strip() for e in v.split(",") if e.strip()] if v else []


def zenoh_config(
    *,
    config_file: str | None = None,
    mode: str | None = None,
    connect: Sequence[str] | None = None,
    listen: Sequence[str] | None = None,
    multicast: bool | None = None,
) -> zenoh.Config:
    """Build a ``zenoh.Config`` from arguments and the environment."""
    config_file = config_file or os.environ.get("WAKEFIELD_ZENOH_CONFIG") or None
    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    mode = mode or os.environ.get("WAKEFIELD_ZENOH_MODE")
    connect = (
        list(connect) if connect is not None else _split(os.environ.get("WAKEFIELD_ZENOH_CONNECT"))
    )
    listen = (
        list(listen) if listen is not None else _split(os.environ.get("WAKEFIELD_ZENOH_LISTEN"))
    )
    if mode:
        conf.insert_json5("mode", json.dumps(mode))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    if multicast is None and (connect or listen) and not config_file:
        multicast = False  # explicit endpoints: stay on them
    if multicast is not None:
        conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast)))
    return conf


def open_session(conf: zenoh.Config | None = None) -> zenoh.Session:
    """Open a session (use it as a context manager so that it is always closed)."""
    return zenoh.open(conf if conf is not None else zenoh_config())
