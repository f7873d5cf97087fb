#!/usr/bin/env python3
"""Start the services of the compose files as local processes, the way compose would.

No Docker needed: each Wakefield service's ``command`` runs as ``python -m wakefield ...`` with the
``environment`` compose would give it; paths in the container are mapped to the host folders
mounted there (``volumes``) or copied there by the Dockerfile (``IMAGE_PATHS``); the
``eclipse/zenoh`` router is replaced by ``deploy/zenoh_router.py`` with the same config file on a
loopback port; services start in ``depends_on`` order, and a dependency with
``condition: service_healthy`` must pass its own ``healthcheck`` command first.  The tests use it
to run the compose topology; people can use it to try a compose file on a laptop::

    python deploy/compose_local.py -f deploy/docker-compose.yml up water wind waves physics
    python deploy/compose_local.py -f deploy/docker-compose.yml config    # resolved commands

Only what these files use of the compose format is understood: ``${VAR}``, ``${VAR:-default}``,
``${VAR-default}`` and ``$$`` interpolation, YAML merge keys, the merge of several ``-f`` files
(mappings merged, ``volumes``/``ports``/``secrets`` added, other lists replaced), ``depends_on``,
``healthcheck.test``, ``deploy.replicas`` and file ``secrets`` (``/run/secrets/<name>`` of a
service is the secret's host file).

Nothing is written into the repository: the logs go to a new temporary folder unless ``--logs``
names one, and the physics' outputs (``WAKEFIELD_RUNS_DIR``, which compose itself defaults to
``deploy/runs``) go to that temporary folder's ``runs/`` unless the variable is set.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import yaml

DEPLOY = Path(__file__).resolve().parent
REPO = DEPLOY.parent
ROUTER_IMAGE = "eclipse/zenoh"

# Paths that deploy/Dockerfile copies into the image, and where they come from in the repository.
IMAGE_PATHS: dict[str, Path] = {
    "/opt/wakefield/healthcheck.py": DEPLOY / "healthcheck.py",
    "/opt/wakefield/zenoh_router.py": DEPLOY / "zenoh_router.py",
    "/etc/wakefield/zenoh": DEPLOY / "zenoh",
    "/wakefield/scenarios": REPO / "scenarios",
    "/wakefield/boats": REPO / "boats",
    "/wakefield/sites": REPO / "sites",
}

_VAR = re.compile(r"\$(?:(\$)|\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?[-?])([^}]*))?\}|([A-Za-z_]\w*))")


class ComposeError(Exception):
    """A compose file this launcher cannot use (names the file or service and the key)."""


def interpolate(value: Any, env: Mapping[str, str], where: str = "") -> Any:
    """Compose variable interpolation, recursively through mappings and lists."""
    if isinstance(value, str):

        def sub(m: re.Match) -> str:
            if m.group(1):
                return "$"
            name = m.group(2) or m.group(5)
            op, arg = m.group(3), m.group(4)
            val = env.get(name)
            if op in (":-", ":?") and not val:
                val = None
            if val is None:
                if op and op.endswith("?"):
                    raise ComposeError(f"{where}: variable {name} is required: {arg}")
                return arg if op else ""
            return val

        return _VAR.sub(sub, value)
    if isinstance(value, Mapping):
        return {
            k: interpolate(v, env, f"{where}.{k}" if where else str(k)) for k, v in value.items()
        }
    if isinstance(value, list):
        return [interpolate(v, env, f"{where}[{i}]") for i, v in enumerate(value)]
    return value


def _env_dict(env: Any, where: str) -> dict[str, str]:
    if env is None:
        return {}
    if isinstance(env, Mapping):
        return {str(k): "" if v is None else str(v) for k, v in env.items()}
    if isinstance(env, list):
        out = {}
        for item in env:
            k, _, v = str(item).partition("=")
            out[k] = v
        return out
    raise ComposeError(f"{where}.environment: expected a mapping or a list of KEY=VALUE")


def _merge(base: Any, over: Any, key: str = "") -> Any:
    """Merge an override file's value into the base (compose's rules, as far as used here)."""
    if key == "environment":  # a mapping or a KEY=VALUE list on either side
        return {**_env_dict(base, key), **_env_dict(over, key)}
    if isinstance(base, Mapping) and isinstance(over, Mapping):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v, k) if k in base else v
        return out
    if isinstance(base, list) and isinstance(over, list) and key in ("volumes", "ports", "secrets"):
        return base + [v for v in over if v not in base]
    return over


def load_compose(files: Sequence[Path], env: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The merged, interpolated compose model of ``files`` (later files override earlier)."""
    env = dict(os.environ if env is None else env)
    merged: dict[str, Any] = {}
    for f in files:
        try:
            data = yaml.safe_load(Path(f).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ComposeError(f"{f}: cannot read: {exc}") from exc
        if not isinstance(data, Mapping) or not isinstance(data.get("services"), Mapping):
            raise ComposeError(f"{f}: expected a mapping with a 'services' mapping")
        data = {k: v for k, v in data.items() if not str(k).startswith("x-")}
        merged = _merge(merged, interpolate(data, env, str(f)))
    return merged


@dataclass
class LocalService:
    """One compose service as a local process."""

    name: str
    argv: list[str]
    env: dict[str, str]
    depends_on: dict[str, str] = field(default_factory=dict)  # name -> condition
    healthcheck: list[str] | None = None
    replicas: int = 1
    router: bool = False


def _secret_mounts(
    svc: Mapping[str, Any], secrets: Mapping[str, Any], base_dir: Path, where: str
) -> list[tuple[str, Path]]:
    """``/run/secrets/<target>`` -> the host file of each secret the service is given."""
    out = []
    for i, item in enumerate(svc.get("secrets") or []):
        source = item.get("source") if isinstance(item, Mapping) else str(item)
        target = (item.get("target") if isinstance(item, Mapping) else None) or source
        spec = secrets.get(source) if isinstance(secrets, Mapping) else None
        if not isinstance(spec, Mapping) or "file" not in spec:
            raise ComposeError(f"{where}.secrets[{i}]: no top-level file secret {source!r}")
        host = Path(str(spec["file"])).expanduser()
        out.append((f"/run/secrets/{target}", host if host.is_absolute() else base_dir / host))
    return out


# Keys of a router config that name files (mapped like any container path).
ROUTER_FILE_KEYS = (
    "transport/auth/usrpwd/dictionary_file",
    "transport/link/tls/listen_certificate",
    "transport/link/tls/listen_private_key",
    "transport/link/tls/root_ca_certificate",
)


def _router_file_overrides(cfg: str, paths: PathMap) -> list[str]:
    """``--set KEY="host path"`` for each file the router config names in the container."""
    import zenoh

    try:
        conf = zenoh.Config.from_file(cfg)
    except Exception as exc:
        raise ComposeError(f"{cfg}: not a Zenoh config: {exc}") from None
    out = []
    for key in ROUTER_FILE_KEYS:
        value = json.loads(conf.get_json(key))
        if isinstance(value, str) and paths(value) != value:
            out += ["--set", f"{key}={json.dumps(paths(value))}"]
    return out


class PathMap:
    """Container path -> host path, from ``volumes`` (bind mounts), ``secrets`` and
    ``IMAGE_PATHS``."""

    def __init__(
        self,
        volumes: Sequence[Any],
        base_dir: Path,
        where: str,
        secrets: Sequence[tuple[str, Path]] = (),
    ) -> None:
        self.pairs: list[tuple[str, Path]] = list(secrets)
        for i, vol in enumerate(volumes or []):
            if isinstance(vol, Mapping):
                src, dst = vol.get("source"), vol.get("target")
            else:
                parts = str(vol).split(":")
                if len(parts) < 2:
                    continue  # anonymous volume: nothing to map
                src, dst = parts[0], parts[1]
            if not src or not dst:
                raise ComposeError(f"{where}.volumes[{i}]: expected HOST:CONTAINER[:MODE]")
            host = Path(src).expanduser()
            self.pairs.append((dst.rstrip("/"), host if host.is_absolute() else base_dir / host))
        # a mount hides what the image has at that path; then the longest container path first
        self.pairs += [(k, v) for k, v in IMAGE_PATHS.items()]
        self.pairs.sort(key=lambda p: -len(p[0]))  # stable: mounts before image paths

    def __call__(self, value: str) -> str:
        for dst, host in self.pairs:
            if value == dst or value.startswith(dst + "/"):
                return str(host) + value[len(dst) :]
        return value

    def words(self, value: str) -> str:
        """Map container paths appearing after '=' or ',' too (environment values)."""
        return ",".join(self(p) for p in value.split(","))


def _healthcheck(hc: Any, where: str) -> list[str] | None:
    if not hc or hc.get("disable"):
        return None
    test = hc.get("test")
    if isinstance(test, str):
        return ["sh", "-c", test]
    if not isinstance(test, list) or not test:
        raise ComposeError(f"{where}.healthcheck.test: expected a list")
    if test[0] == "NONE":
        return None
    if test[0] == "CMD":
        return [str(a) for a in test[1:]]
    if test[0] == "CMD-SHELL":
        return ["sh", "-c", " ".join(map(str, test[1:]))]
    raise ComposeError(f"{where}.healthcheck.test: must start with CMD or CMD-SHELL")


def _depends(dep: Any) -> dict[str, str]:
    if isinstance(dep, list):
        return {str(d): "service_started" for d in dep}
    if isinstance(dep, Mapping):
        return {str(k): str((v or {}).get("condition", "service_started")) for k, v in dep.items()}
    return {}


def plan(
    compose: Mapping[str, Any],
    *,
    base_dir: Path = DEPLOY,
    router_endpoint: str = "tcp/127.0.0.1:7447",
    python: str = sys.executable,
    base_env: Mapping[str, str] | None = None,
) -> dict[str, LocalService]:
    """Local processes for every service of the merged compose model."""
    out: dict[str, LocalService] = {}
    for name, svc in compose["services"].items():
        where = f"services.{name}"
        svc = svc or {}
        mounts = _secret_mounts(svc, compose.get("secrets") or {}, base_dir, where)
        paths = PathMap(svc.get("volumes", []), base_dir, where, mounts)
        env = dict(os.environ if base_env is None else base_env)
        env.update({k: paths.words(v) for k, v in _env_dict(svc.get("environment"), where).items()})
        command = svc.get("command") or []
        if isinstance(command, str):
            command = shlex.split(command)
        command = [str(c) for c in command]
        image = str(svc.get("image", ""))
        is_router = image.split(":")[0] == ROUTER_IMAGE
        if is_router:
            if "-c" not in command:
                raise ComposeError(f"{where}.command: the router needs '-c CONFIG'")
            cfg = paths(command[command.index("-c") + 1])
            listen = router_endpoint
            if "tls" in Path(cfg).name and listen.startswith("tcp/"):
                listen = "tls/" + listen[len("tcp/") :]
            argv = [python, str(DEPLOY / "zenoh_router.py"), "-c", cfg, "--listen", listen]
            argv += _router_file_overrides(cfg, paths)  # its logins, certificate and key
        else:
            argv = [python, "-m", "wakefield", *[paths(c) for c in command]]
        hc = _healthcheck(svc.get("healthcheck"), where)
        if hc is not None and hc[0] == "python":
            hc = [python, *[paths(a) for a in hc[1:]]]
        replicas = int(((svc.get("deploy") or {}).get("replicas")) or 1)
        out[name] = LocalService(
            name=name,
            argv=argv,
            env=env,
            depends_on=_depends(svc.get("depends_on")),
            healthcheck=None if is_router else hc,
            replicas=replicas,
            router=is_router,
        )
    return out


def start_order(services: Mapping[str, LocalService], wanted: Sequence[str]) -> list[str]:
    """``wanted`` and their dependencies, dependencies first (compose's order)."""
    order: list[str] = []
    visiting: set[str] = set()

    def visit(n: str) -> None:
        if n in order:
            return
        if n not in services:
            raise ComposeError(f"service {n!r} is not in the compose files")
        if n in visiting:
            raise ComposeError(f"depends_on cycle through {n!r}")
        visiting.add(n)
        for d in services[n].depends_on:
            visit(d)
        visiting.discard(n)
        order.append(n)

    for n in wanted:
        visit(n)
    return order


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Proc:
    name: str
    service: str
    popen: subprocess.Popen
    log: Path
    _fh: TextIO

    def tail(self, n: int = 20) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""


class LocalStack:
    """Processes started from a compose plan; stops them all (in reverse order) on exit."""

    def __init__(self, services: Mapping[str, LocalService], log_dir: Path) -> None:
        self.services = services
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: list[Proc] = []

    def __enter__(self) -> LocalStack:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def spawn(self, name: str, replica: int = 0) -> Proc:
        svc = self.services[name]
        tag = name if svc.replicas == 1 else f"{name}-{replica + 1}"
        log = self.log_dir / f"{tag}.log"
        fh = log.open("w")
        popen = subprocess.Popen(
            svc.argv, env=svc.env, stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
        proc = Proc(tag, name, popen, log, fh)
        self.procs.append(proc)
        return proc

    def wait_router(self, proc: Proc, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if proc.popen.poll() is not None:
                raise ComposeError(f"router exited with {proc.popen.returncode}:\n{proc.tail()}")
            if "zenoh router ready" in proc.log.read_text(errors="replace"):
                return
            time.sleep(0.05)
        raise ComposeError(f"router not ready after {timeout} s:\n{proc.tail()}")

    def healthy(self, name: str) -> bool:
        svc = self.services[name]
        if svc.healthcheck is None:
            return True
        try:
            r = subprocess.run(svc.healthcheck, env=svc.env, capture_output=True, timeout=30)
        except subprocess.TimeoutExpired:
            return False  # compose counts a check past its timeout as failed
        return r.returncode == 0

    def wait_healthy(self, name: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while True:
            for p in self.procs:
                if p.service == name and p.popen.poll() not in (None, 0):
                    raise ComposeError(
                        f"{p.name} exited with {p.popen.returncode} (log {p.log}):\n{p.tail()}"
                    )
            if self.healthy(name):
                return
            if time.monotonic() > deadline:
                raise ComposeError(f"{name} not healthy after {timeout} s")
            time.sleep(1.0)  # each check is a process: do not crowd the starting services

    def up(self, wanted: Sequence[str], timeout: float = 60.0) -> dict[str, list[Proc]]:
        """Start ``wanted`` and what they depend on; returns the processes of each service."""
        started: dict[str, list[Proc]] = {}
        for name in start_order(self.services, wanted):
            svc = self.services[name]
            for dep, cond in svc.depends_on.items():
                if cond == "service_healthy" and not self.services[dep].router:
                    self.wait_healthy(dep, timeout)
            started[name] = [self.spawn(name, r) for r in range(svc.replicas)]
            if svc.router:
                self.wait_router(started[name][0], timeout)
        return started

    def stop(self, timeout: float = 10.0) -> None:
        for p in reversed(self.procs):
            if p.popen.poll() is None:
                p.popen.send_signal(signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait(timeout)
            p._fh.close()
        self.procs = []


def default_env(
    endpoint: str, environ: Mapping[str, str], logs: Path | None = None, *, create: bool = True
) -> dict[str, str]:
    """The interpolation environment of a local run: the router's endpoint (also as a TLS
    endpoint), and folders outside the repository for logs and outputs unless given (made
    when ``create``; ``config`` only prints them)."""
    env = {"WAKEFIELD_ROUTER": endpoint, **environ}
    host_port = endpoint.split("/", 1)[1].replace("127.0.0.1", "localhost")
    env.setdefault("WAKEFIELD_ROUTER_TLS", f"tls/{host_port}")  # the test CA's router names
    if logs is None or not environ.get("WAKEFIELD_RUNS_DIR"):
        tmp = (
            Path(tempfile.mkdtemp(prefix="wakefield-compose-"))
            if create
            else Path(tempfile.gettempdir(), "wakefield-compose-XXXX")
        )
        env.setdefault("WAKEFIELD_RUNS_DIR", str(tmp / "runs"))
        logs = logs or tmp / "logs"
    if create:
        Path(env["WAKEFIELD_RUNS_DIR"]).mkdir(parents=True, exist_ok=True)
    env["WAKEFIELD_COMPOSE_LOGS"] = str(logs)
    return env


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="compose_local", description=__doc__.split("\n\n")[0])
    ap.add_argument("-f", "--file", action="append", type=Path, help="compose file(s)")
    ap.add_argument("--port", type=int, help="router port on 127.0.0.1 (default: a free one)")
    ap.add_argument("--logs", type=Path, help="log folder (default: a new temporary folder)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("config", help="print the resolved local commands")
    up = sub.add_parser("up", help="start services (and their dependencies) until Ctrl-C")
    up.add_argument("services", nargs="*", help="default: all but the router")
    ns = ap.parse_args(argv)
    files = ns.file or [DEPLOY / "docker-compose.yml"]
    endpoint = f"tcp/127.0.0.1:{ns.port or free_port()}"
    env = default_env(endpoint, os.environ, ns.logs, create=ns.cmd == "up")
    logs = Path(env["WAKEFIELD_COMPOSE_LOGS"])
    try:
        services = plan(load_compose(files, env), base_dir=files[0].resolve().parent,
                        router_endpoint=endpoint, base_env=env)  # fmt: skip
        if ns.cmd == "config":
            for s in services.values():
                deps = ", ".join(f"{k} ({v})" for k, v in s.depends_on.items())
                print(
                    f"{s.name} x{s.replicas}: {shlex.join(s.argv)}"
                    + (f"  after {deps}" * bool(deps))
                )
            return 0
        wanted = ns.services or [n for n, s in services.items() if not s.router]
        stop = {"flag": False}
        signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
        print(f"compose_local: logs in {logs}, outputs in {env['WAKEFIELD_RUNS_DIR']}")
        with LocalStack(services, logs) as stack:
            stack.up(wanted)
            print(f"up: {', '.join(p.name for p in stack.procs)}; router {endpoint}; Ctrl-C stops")
            while not stop["flag"] and any(p.popen.poll() is None for p in stack.procs):
                time.sleep(0.5)
    except ComposeError as exc:
        print(f"compose_local: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
