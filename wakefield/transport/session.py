"""Open Zenoh sessions from a config file, environment variables or arguments.

Precedence: explicit arguments, then ``WAKEFIELD_ZENOH_CONFIG`` (a json5 file),
``WAKEFIELD_ZENOH_CONNECT`` / ``WAKEFIELD_ZENOH_LISTEN`` (comma-separated endpoints) and
``WAKEFIELD_ZENOH_MODE``.  With none of these, a peer that listens on a free loopback port and
does not scout: it reaches nothing and nothing reaches it from the network.  ``public=True``
keeps Zenoh's own defaults instead (listen on every interface, multicast scouting), which is what
``wakefield serve --public`` asks for.  ``wakefield run`` sets ``WAKEFIELD_ZENOH_CONNECT`` to its
own loopback listener, so its children find each other without a router or multicast.

Logins come from the environment, never from a file baked into an image:
``WAKEFIELD_ZENOH_USER`` with ``WAKEFIELD_ZENOH_PASSWORD`` or ``WAKEFIELD_ZENOH_PASSWORD_FILE``
(a file mounted for this service alone, e.g. a compose secret in ``/run/secrets``);
``WAKEFIELD_ZENOH_DICTIONARY_FILE`` is the ``user:password`` file a listening process checks
logins against (``wakefield run`` makes one per run, so that only its own children join).
``WAKEFIELD_ZENOH_TLS_CA`` names the certificate authority that signs the router's certificate
(for ``tls/`` endpoints).
"""

from __future__ import annotations

import ipaddress
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import zenoh

LOOPBACK_LISTEN = "tcp/127.0.0.1:0"
MAX_SECRET_BYTES = 4096


class ZenohSettingsError(ValueError):
    """Zenoh settings that are unsafe or unreadable (names the variable or flag)."""


def split_endpoints(v: str | None) -> list[str]:
    return [e.strip() for e in v.split(",") if e.strip()] if v else []


def endpoint_host(endpoint: str) -> str:
    """The host part of ``proto/host:port[#options]`` (brackets of IPv6 removed)."""
    rest = endpoint.split("/", 1)[1] if "/" in endpoint else endpoint
    rest = rest.split("#", 1)[0].split("?", 1)[0]
    host = rest.rsplit(":", 1)[0] if ":" in rest else rest
    return host.strip("[]")


def is_loopback(endpoint: str) -> bool:
    """True for an endpoint on the loopback interface (127.0.0.0/8, ::1, localhost)."""
    host = endpoint_host(endpoint)
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name, or a wildcard such as [::] or 0.0.0.0: not loopback


def check_loopback_listen(endpoints: Sequence[str], *, where: str) -> None:
    """Refuse listen endpoints off the loopback interface (``--public`` allows them)."""
    wide = [e for e in endpoints if not is_loopback(e)]
    if wide:
        raise ZenohSettingsError(
            f"{where}: {', '.join(wide)[:200]} listens beyond this host's loopback; "
            "add --public to listen on the network"
        )


def read_secret(path: str, *, what: str) -> str:
    """A password from a file mounted for this service (first line, at most 4 KiB)."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            data = fh.read(MAX_SECRET_BYTES + 1)
    except OSError as exc:
        raise ZenohSettingsError(f"{what}={path}: cannot read ({exc.strerror})") from None
    if len(data) > MAX_SECRET_BYTES:
        raise ZenohSettingsError(f"{what}={path}: longer than {MAX_SECRET_BYTES} bytes")
    try:
        text = data.decode("utf-8").splitlines()[0].strip() if data.strip() else ""
    except UnicodeDecodeError:
        raise ZenohSettingsError(f"{what}={path}: not UTF-8 text") from None
    if not text:
        raise ZenohSettingsError(f"{what}={path}: the file is empty")
    return text


def _apply_login(conf: zenoh.Config, env: Mapping[str, str]) -> None:
    dictionary = env.get("WAKEFIELD_ZENOH_DICTIONARY_FILE")
    if dictionary:
        conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(dictionary))
    user = env.get("WAKEFIELD_ZENOH_USER")
    password = env.get("WAKEFIELD_ZENOH_PASSWORD")
    pw_file = env.get("WAKEFIELD_ZENOH_PASSWORD_FILE")
    if not (user or password or pw_file):
        return
    if not user:
        raise ZenohSettingsError(
            "WAKEFIELD_ZENOH_PASSWORD(_FILE) is set without WAKEFIELD_ZENOH_USER"
        )
    if pw_file:
        password = read_secret(pw_file, what="WAKEFIELD_ZENOH_PASSWORD_FILE")
    if not password:
        raise ZenohSettingsError(
            "WAKEFIELD_ZENOH_USER is set without WAKEFIELD_ZENOH_PASSWORD(_FILE)"
        )
    conf.insert_json5("transport/auth/usrpwd/user", json.dumps(user))
    conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))


def zenoh_config(
    *,
    config_file: str | None = None,
    mode: str | None = None,
    connect: Sequence[str] | None = None,
    listen: Sequence[str] | None = None,
    multicast: bool | None = None,
    public: bool = False,
    env: Mapping[str, str] | None = None,
) -> zenoh.Config:
    """Build a ``zenoh.Config`` from arguments and the environment (see the module docstring)."""
    env = os.environ if env is None else env
    config_file = config_file or env.get("WAKEFIELD_ZENOH_CONFIG") or None
    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    mode = mode or env.get("WAKEFIELD_ZENOH_MODE")
    if connect is None:
        connect = split_endpoints(env.get("WAKEFIELD_ZENOH_CONNECT"))
    if listen is None:
        listen = split_endpoints(env.get("WAKEFIELD_ZENOH_LISTEN"))
    connect, listen = list(connect), list(listen)
    if mode:
        conf.insert_json5("mode", json.dumps(mode))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    elif not config_file and not public and mode in (None, "peer"):
        # nothing said where to listen: this host's loopback only, never every interface
        conf.insert_json5("listen/endpoints", json.dumps([LOOPBACK_LISTEN]))
    if multicast is None and not config_file and not public:
        multicast = False  # scouting by multicast reaches the whole network segment
    if multicast is not None:
        conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast)))
    if mode == "peer":
        # of two peers that hear of each other, only one opens the link: two crossing
        # handshakes, each with a login, can both fail
        conf.insert_json5(
            "scouting/gossip/autoconnect_strategy",
            json.dumps({"peer": {"to_router": "always", "to_peer": "greater-zid"}}),
        )
    _apply_login(conf, env)
    ca = env.get("WAKEFIELD_ZENOH_TLS_CA")
    if ca:
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(ca))
    return conf


def open_session(conf: zenoh.Config | None = None) -> zenoh.Session:
    """Open a session (use it as a context manager so that it is always closed)."""
    return zenoh.open(conf if conf is not None else zenoh_config())
