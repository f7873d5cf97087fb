"""``wakefield run``: the main job.  One scenario, all services on localhost, outputs in a folder.

By default every service the scenario needs runs as its own OS process (on loopback, no router
to start, no Docker): one per field kind the scenario uses, the physics, and the gateways asked
for.  This process is the hub they connect to as Zenoh peers (its session is a router, which tells
each peer of the others, so that a field query goes straight from the physics to the field
service; docs/deploy.md).  It starts them (the physics beside the field services, which it
waits for itself; with a gateway, once every service has declared its liveliness token, so that
the gateway hears the first state), shows a progress bar from the physics' status, and stops
every child on exit, on error and on Ctrl-C.  ``--inproc`` runs the same loop in this process
without Zenoh.

The hub also supervises the run (``docs/deploy.md``, "Fault tolerance"): a field service that
dies or stops answering is killed and started again (a field is a pure function of points and
time, so the physics' retried query gets the answer it would have had, and the trajectory does
not change); a physics that dies or hangs ends the run, and the hub writes ``summary.json`` from
the rows on disk.  Output folders are never shared: the default one is new, an ``--out`` that
holds files is refused unless ``--overwrite`` replaces a previous run there.
"""

from __future__ import annotations

import ctypes
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from wakefield.codec import decode_json
from wakefield.config.scenario import LoadedScenario, load_scenario
from wakefield.errors import ServiceError, WakefieldError
from wakefield.fields.base import FIELD_KINDS
from wakefield.keys import Keys
from wakefield.outputs import (
    OutLock,
    OutputError,
    prepare_out_dir,
    summary_from_outputs,
    unique_run_dir,
    write_json_atomic,
)


@dataclass
class RunOptions:
    scenario: Path
    duration: float | None = None
    seed: int | None = None
    out: Path | None = None
    inproc: bool = False
    rerun: str | None = None
    mavlink: bool = False
    mavlink_args: str = ""  # extra flags for ``wakefield serve mavlink`` (one string)
    ros2: bool = False
    ros2_args: str = ""  # extra flags for ``wakefield serve ros2`` (one string)
    realtime: float | None = None
    progress: bool = True
    plots: bool = True
    ready_timeout: float = 60.0
    overwrite: bool = False  # replace a previous run's outputs in ``out``
    hang_timeout: float = 10.0  # s without an answer before a service counts as hung
    max_restarts: int = 5  # restarts of one field service before the run fails


def default_out_dir(name: str) -> Path:
    """A new folder ``runs/<UTC time>-<name>`` (made here: two runs never share one)."""
    return unique_run_dir(name)


def progress_bar(total: float, name: str, enabled: bool) -> tqdm:
    """Simulated seconds done, refreshed at most twice a second."""
    return tqdm(
        total=total, unit="sim-s", desc=name, disable=not enabled, leave=False, mininterval=0.5,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim-s "
        "[{elapsed}<{remaining}]",
    )  # fmt: skip


def run_inproc(loaded: LoadedScenario, out: Path, *, progress: bool = True) -> dict:
    """Run the scenario in this process; returns the summary."""
    from wakefield.outputs import RunRecorder, boat_actuator_names
    from wakefield.sim.simulation import Simulation, local_fields

    sc = loaded.scenario
    fields = local_fields(loaded)
    sim = Simulation(loaded, fields)
    rec = RunRecorder(out, loaded, actuator_names=boat_actuator_names(loaded), mode="inproc")
    bar = progress_bar(sc.duration, sc.name, progress)
    status, error = "ok", None

    def on_output(t, states):
        for s in states.values():
            rec.write_state(s)

    def on_events(evs):
        for ev in evs:
            rec.write_event(ev)

    try:
        while sim.t < sc.duration - 1e-9:
            sim.advance(sim.n_field, on_output=on_output, on_events=on_events)
            sim.pop_sensor_readings()
            bar.update(round(sim.t - bar.n, 6))
        on_output(sim.t, sim.states())
    except KeyboardInterrupt:
        status, error = "stopped", "interrupted"
        raise
    except Exception as exc:
        status, error = "failed", _short(exc if isinstance(exc, WakefieldError | ValueError)
                                         else f"{type(exc).__name__}: {exc}")  # fmt: skip
        raise
    finally:
        bar.close()
        try:
            on_events(sim.pop_events())  # the last steps' events (collisions, NaN samples)
            summary = rec.close(
                status=status,
                error=error,
                field_queries=sim.field_queries,
                field_query_time_s=sim.field_time,
                field_info={k: f.info().to_dict() for k, f in fields.items()},
            )
        finally:
            sim.close()
    return summary


def _short(text: object, limit: int = 500) -> str:
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


# -- child processes ---------------------------------------------------------------------------
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    """Linux: the child gets SIGHUP if this process dies, so no orphans even on SIGKILL (SIGHUP,
    not SIGTERM: a child tells its parent's death from a stop it was asked for)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGHUP)
    except OSError:
        pass
    os.setpgrp()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Child:
    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_dir: Path) -> None:
        self.name = name
        self.argv = argv
        self.env = env
        self.log_path = log_dir / f"{name}.log"
        self._log = self.log_path.open("w")
        self.proc = subprocess.Popen(
            argv,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
        )
        self.pids = [self.proc.pid]

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def tail(self, n: int = 15) -> str:
        try:
            lines = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(lines[-n:])

    def kill(self) -> None:
        """SIGKILL (works on a stopped process too) and reap."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def restart(self, reason: str) -> None:
        """Kill what is left of the process and start it again with the same command.  Call
        from the main thread: the child's parent-death signal follows the starting thread."""
        self.kill()
        self._log.write(f"\n--- wakefield run: restarting {self.name}: {reason} ---\n")
        self._log.flush()
        self.proc = subprocess.Popen(
            self.argv,
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
        )
        self.pids.append(self.proc.pid)

    def terminate(self) -> None:
        """SIGTERM, without waiting (``stop`` waits)."""
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass

    def stop(self, timeout: float = 5.0) -> None:
        """SIGTERM, then SIGKILL after ``timeout`` s; closes the log."""
        if self.proc.poll() is None:
            self.terminate()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
        self._log.close()


_LOGIN_VARS = (
    "WAKEFIELD_ZENOH_CONFIG", "WAKEFIELD_ZENOH_MODE", "WAKEFIELD_ZENOH_USER",
    "WAKEFIELD_ZENOH_PASSWORD", "WAKEFIELD_ZENOH_PASSWORD_FILE", "WAKEFIELD_ZENOH_TLS_CA",
    "WAKEFIELD_ZENOH_DICTIONARY_FILE",
)  # fmt: skip


def child_env(hub: str, login: dict[str, str] | None = None) -> dict[str, str]:
    """The children's environment: the hub's endpoint, and the run's own login (``login``)."""
    env = dict(os.environ)
    for k in _LOGIN_VARS:
        env.pop(k, None)
    env["WAKEFIELD_ZENOH_CONNECT"] = hub
    # peers: each opens a direct link to the others it hears of from the hub (gossip), so a
    # field query goes straight from the physics to the field service, not through the hub
    env["WAKEFIELD_ZENOH_MODE"] = "peer"
    env["WAKEFIELD_ZENOH_LISTEN"] = "tcp/127.0.0.1:0"
    env.update(login or {})
    env.setdefault("RERUN_TELEMETRY_ENABLED", "false")
    env["PYTHONUNBUFFERED"] = "1"
    return env


CLIENT_CONFIG = "zenoh-client.json5"  # in <out>/logs while the run runs


class RunLogin:
    """A login of this run alone: every process of the run, and no other, joins its Zenoh
    network (user ``run`` with a random password, checked against a file only this user can
    read; the children get it in their environment)."""

    def __init__(self) -> None:
        import secrets
        import tempfile

        self.dir = Path(tempfile.mkdtemp(prefix="wakefield-run-"))  # mode 0700
        self.password = secrets.token_urlsafe(24)
        self.dictionary = self.dir / "logins.txt"
        fd = os.open(self.dictionary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as fh:
            fh.write(f"run:{self.password}\n")

    @property
    def env(self) -> dict[str, str]:
        return {
            "WAKEFIELD_ZENOH_USER": "run",
            "WAKEFIELD_ZENOH_PASSWORD": self.password,
            "WAKEFIELD_ZENOH_DICTIONARY_FILE": str(self.dictionary),
        }

    def write_client_config(self, path: Path, hub: str) -> None:
        """A Zenoh config (json5) that joins this run, readable by this user alone: for a
        controller or a viewer of one's own (``zenoh_config(config_file=...)``)."""
        conf = {
            "mode": "client",
            "connect": {"endpoints": [hub]},
            "scouting": {"multicast": {"enabled": False}},
            "transport": {"auth": {"usrpwd": {"user": "run", "password": self.password,
                                              "dictionary_file": str(self.dictionary)}}},
        }  # fmt: skip
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as fh:
            fh.write("// joins one `wakefield run` while it runs (removed at its end)\n")
            fh.write(json.dumps(conf, indent=2) + "\n")
        self.client_config = path

    def close(self) -> None:
        import shutil

        shutil.rmtree(self.dir, ignore_errors=True)
        path = getattr(self, "client_config", None)
        if path is not None:
            Path(path).unlink(missing_ok=True)


class Prober:
    """Asks each supervised service, in a thread of its own, whether it answers (field
    services: ``info``; the physics: ``sim/status``), and keeps when each last did and what."""

    def __init__(self, session, keys: Keys, period: float = 0.5, timeout: float = 1.0) -> None:
        self.session = session
        self.keys = keys
        self.period = period
        self.timeout = timeout
        self.targets: dict[str, str] = {}  # service -> key it answers on
        self.last_ok: dict[str, float] = {}  # service -> monotonic time of its last answer
        self.last_reply: dict[str, bytes] = {}  # service -> its last answer
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="wakefield-prober", daemon=True)
        self._thread.start()

    def watch(self, name: str, key: str) -> None:
        with self._lock:
            self.targets[name] = key
            self.last_ok.pop(name, None)  # hung only once it has answered (after a start)
            self.last_reply.pop(name, None)

    def reply(self, name: str) -> bytes | None:
        """The service's last answer (None before its first)."""
        with self._lock:
            return self.last_reply.get(name)

    def silent_for(self, name: str) -> float:
        """Seconds since the service last answered (0 if it never has since its start)."""
        with self._lock:
            t = self.last_ok.get(name)
        return 0.0 if t is None else time.monotonic() - t

    def _loop(self) -> None:
        while not self._stop.wait(self.period):
            with self._lock:
                targets = dict(self.targets)
            for name, key in targets.items():
                try:
                    oks = [r.ok for r in self.session.get(key, timeout=self.timeout)
                           if r.ok is not None]  # fmt: skip
                except Exception:
                    oks = []
                if oks:
                    with self._lock:
                        if self.targets.get(name) == key:
                            self.last_ok[name] = time.monotonic()
                            self.last_reply[name] = oks[0].payload.to_bytes()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


@dataclass
class Supervision:
    """What the hub saw of a run: restarts of field services, and how the physics ended."""

    restarts: list[dict] = field(default_factory=list)
    physics_code: int | None = None
    physics_hung: bool = False
    clock_t: float = 0.0


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def run_services(loaded: LoadedScenario, out: Path, opts: RunOptions) -> dict:
    """Run the scenario with every service in its own process; returns the summary (written
    also when the run fails or is interrupted)."""
    login = RunLogin()
    sup = Supervision()
    children: list[Child] = []
    t_wall = time.perf_counter()
    status, error = "failed", None
    try:
        _start_and_supervise(loaded, out, opts, login, sup, children)
        status = "ok"
    except KeyboardInterrupt:
        status, error = "stopped", "interrupted"
        raise
    except WakefieldError as exc:
        error = str(exc)
        raise
    finally:
        login.close()
        summary = _finish_summary(loaded, out, children, sup, status, error, t_wall)
    return summary


def _start_and_supervise(
    loaded: LoadedScenario,
    out: Path,
    opts: RunOptions,
    login: RunLogin,
    sup: Supervision,
    children: list[Child],
) -> None:
    from wakefield.transport import open_session, zenoh_config

    sc = loaded.scenario
    keys = Keys(sc.world)
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    hub = f"tcp/127.0.0.1:{free_port()}"
    env = child_env(hub, login.env)
    base = [sys.executable, "-m", "wakefield", "serve"]
    scen = str(loaded.path)
    seed = ["--seed", str(sc.seed)]
    bar = None
    with open_session(zenoh_config(mode="router", listen=[hub], env=login.env)) as session:
        login.write_client_config(log_dir / CLIENT_CONFIG, hub)
        prober = Prober(session, keys)
        try:
            services = [k for k in FIELD_KINDS if sc.fields.get(k)]
            for kind in services:
                children.append(Child(kind, [*base, kind, scen, *seed], env, log_dir))
            if opts.rerun:
                children.append(
                    Child(
                        "rerun",
                        [*base, "rerun", scen, *seed, "--mode", opts.rerun, "--out", str(out)],
                        env,
                        log_dir,
                    )  # fmt: skip
                )
                services.append("rerun")
            if opts.mavlink:
                extra = shlex.split(opts.mavlink_args)
                children.append(
                    Child("mavlink", [*base, "mavlink", scen, *seed, *extra], env, log_dir)
                )
                services.append("mavlink")
            if opts.ros2:
                extra = shlex.split(opts.ros2_args)
                children.append(Child("ros2", [*base, "ros2", scen, *seed, *extra], env, log_dir))
                services.append("ros2")
            physics_argv = [*base, "physics", scen, *seed, "--out", str(out)]
            physics_argv += ["--duration", str(sc.duration)]
            physics_argv += ["--wait-timeout", str(opts.ready_timeout)]
            paced = opts.mavlink or opts.ros2  # outside clients run on the wall clock
            realtime = opts.realtime if opts.realtime else (1.0 if paced else None)
            if realtime:
                physics_argv += ["--realtime", str(realtime)]
            physics = None
            if not (opts.rerun or opts.mavlink or opts.ros2):
                # fields only: the physics starts beside them (it waits for their tokens
                # itself), so the two start-ups overlap; a gateway must hear the first state,
                # so with one the physics starts once every service is ready
                physics = Child("physics", physics_argv, env, log_dir)
                children.append(physics)
            _wait_ready(session, keys, services, children, opts.ready_timeout)
            if opts.mavlink:  # the gateway's ports, from its log, on the console
                for c in children:
                    if c.name == "mavlink":
                        for line in c.tail(200).splitlines():
                            if line.startswith("mavlink: "):
                                print(line, flush=True)

            bar = progress_bar(sc.duration, sc.name, opts.progress)
            if physics is None:
                physics = Child("physics", physics_argv, env, log_dir)
                children.append(physics)
            _supervise(session, keys, children, physics, prober, bar, sup, opts, sc.duration)
        finally:
            prober.close()
            if bar is not None:
                bar.close()
            for c in reversed(children):
                c.terminate()  # all at once: they stop in parallel
            for c in reversed(children):
                c.stop()


def _status_t(reply: bytes | None, default: float) -> float:
    """The simulated time in a ``sim/status`` answer (``default`` without one)."""
    try:
        return float(decode_json(reply)["t"]) if reply is not None else default
    except Exception:  # an answer all the same: the physics is alive
        return default


def _supervise(session, keys, children, physics, prober, bar, sup, opts, duration) -> None:
    """Follow the run until the physics exits: restart dead or hung field services, end a
    hung physics, keep the progress bar (from the physics' status, twice a second: the hub does
    not take the clock the physics publishes at every field step)."""
    fields = [c for c in children if c.name in FIELD_KINDS]
    for c in fields:
        prober.watch(c.name, keys.field_info(c.name))
    prober.watch("physics", keys.control("status"))
    while True:
        sup.clock_t = _status_t(prober.reply("physics"), sup.clock_t)
        code = physics.poll()
        for c in children:
            if c is physics:
                continue
            why = None
            if c.poll() is not None:
                why = f"exited with code {c.poll()}"
            elif c in fields and prober.silent_for(c.name) > opts.hang_timeout:
                why = f"no answer for {prober.silent_for(c.name):.1f} s (hung)"
            if why is None:
                continue
            if c not in fields:  # a gateway: not a pure function, the run cannot go on
                raise ServiceError(
                    f"service '{c.name}' {why} during the run (log {c.log_path}):\n{c.tail()}"
                )
            if len([r for r in sup.restarts if r["service"] == c.name]) >= opts.max_restarts:
                raise ServiceError(
                    f"service '{c.name}' {why} after {opts.max_restarts} restarts "
                    f"(log {c.log_path}):\n{c.tail()}"
                )
            sup.restarts.append(
                {"service": c.name, "reason": why, "t": sup.clock_t,
                 "wall_s": round(time.monotonic(), 3), "old_pid": c.pid}
            )  # fmt: skip
            print(f"wakefield: {c.name} {why}: restarting it", file=sys.stderr, flush=True)
            c.restart(why)
            prober.watch(c.name, keys.field_info(c.name))
        if code is None and prober.silent_for("physics") > opts.hang_timeout:
            sup.physics_hung = True
            physics.kill()
            code = physics.poll()
        bar.update(round(min(sup.clock_t, duration) - bar.n, 6))
        if code is not None:
            sup.physics_code = code
            return
        time.sleep(0.05)


def _finish_summary(loaded, out, children, sup, status, error, t_wall) -> dict:
    """``summary.json`` with what the hub holds: the physics' own when it wrote one, else one
    rebuilt from the rows on disk; the processes and restarts added."""
    summary_path = out / "summary.json"
    try:
        summary = json.loads(summary_path.read_text())
    except (OSError, ValueError):
        summary = None
    code = sup.physics_code
    if code not in (None, 0) or summary is None:
        if sup.physics_hung:
            why = "physics stopped answering and was killed (hung)"
        elif code is not None and code < 0:
            why = f"physics was killed by {_signal_name(code)}"
        elif code is not None:
            why = f"physics exited with code {code}"
        else:
            why = error or "the run did not start"
        if summary is None:  # the physics left nothing: rebuild from the rows on disk
            summary = summary_from_outputs(
                out, loaded, status="failed" if status != "stopped" else "stopped",
                error=_short(why if code is not None else (error or why)), mode="services",
                wall=time.perf_counter() - t_wall,
            )  # fmt: skip
        elif summary.get("status") == "ok":
            summary["status"], summary["error"] = "failed", why
    if sup.restarts:
        summary["restarts"] = sup.restarts
    summary["processes"] = {c.name: c.pid for c in children}
    if any(len(c.pids) > 1 for c in children):
        summary["process_history"] = {c.name: c.pids for c in children if len(c.pids) > 1}
    summary["orchestrator_wall_time_s"] = time.perf_counter() - t_wall
    try:
        write_json_atomic(summary_path, summary)
    except OutputError as exc:
        print(f"wakefield: error: {exc}", file=sys.stderr)
    return summary


def _alive(session, key: str) -> bool:
    return bool(list(session.liveliness().get(key, timeout=0.3)))


def _wait_ready(session, keys: Keys, names: list[str], children: list[Child], timeout: float):
    deadline = time.monotonic() + timeout
    pending = list(names)
    while pending:
        for c in children:
            if c.poll() is not None:
                raise ServiceError(
                    f"service '{c.name}' exited with code {c.poll()} before it was ready "
                    f"(log {c.log_path}):\n{c.tail()}"
                )
        pending = [n for n in pending if not _alive(session, keys.alive(n))]
        if pending and time.monotonic() > deadline:
            raise ServiceError(f"services not ready after {timeout:.0f} s: {pending}")
        if pending:
            time.sleep(0.05)


def print_summary(summary: dict, out: Path) -> None:
    print(f"scenario {summary['scenario']} ({summary['mode']}), seed {summary['seed']}, "
          f"config {summary['config_hash']}")  # fmt: skip
    print(f"  simulated {summary['duration_s']:.1f} s in {summary['wall_time_s']:.1f} s wall "
          f"(real-time factor {summary['real_time_factor']:.1f})")  # fmt: skip
    for boat, b in summary["boats"].items():
        print(f"  {boat}: distance {b['distance_m']:.1f} m, mean speed "
              f"{b['mean_speed_mps']:.2f} m/s, max {b['max_speed_mps']:.2f} m/s, "
              f"collisions {b['collisions']}")  # fmt: skip
    print(f"  outputs in {out}")


def claim_out_dir(loaded: LoadedScenario, opts: RunOptions) -> tuple[Path, OutLock]:
    """The run's output folder, locked for this run: a new default one, or ``--out`` when it
    is empty (or, with ``--overwrite``, holds only a previous run, which is removed)."""
    if opts.out is None:
        out = default_out_dir(loaded.scenario.name)
        return out, OutLock(out)
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    lock = OutLock(out)  # first: a run writing there now is not a previous run to remove
    try:
        prepare_out_dir(out, overwrite=opts.overwrite, allow=(".lock",))
    except BaseException:
        lock.release()
        raise
    return out, lock


def run_scenario(opts: RunOptions) -> int:
    loaded = load_scenario(opts.scenario).with_overrides(seed=opts.seed, duration=opts.duration)
    if opts.inproc and (opts.rerun or opts.mavlink or opts.ros2):
        raise ServiceError("--rerun, --mavlink and --ros2 need the services; drop --inproc")
    out, lock = claim_out_dir(loaded, opts)
    try:
        summary = _run(loaded, out, opts)
    finally:
        lock.release()
    if opts.plots:
        try:
            from wakefield.report.plots import make_report

            make_report(out)
        except Exception as exc:  # plots are a convenience: never lose a run to them
            print(f"wakefield: warning: report plots not written: {exc}", file=sys.stderr)
    print_summary(summary, out)
    if summary.get("status") not in ("ok", "modified"):
        print(f"wakefield: error: run {summary.get('status')}: {_short(summary.get('error'), 300)}",
              file=sys.stderr)  # fmt: skip
    return 0 if summary.get("status") in ("ok", "modified") else 3


def _run(loaded: LoadedScenario, out: Path, opts: RunOptions) -> dict:
    if opts.inproc:
        return run_inproc(loaded, out, progress=opts.progress)
    return run_services(loaded, out, opts)
