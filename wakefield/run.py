"""``wakefield run``: the main job.  One scenario, all services on localhost, outputs in a folder.

By default every service the scenario needs runs as its own OS process (Zenoh peers on loopback,
no router, no Docker): one per field kind the scenario uses, the physics, and the gateways asked
for.  This process is the hub the peers connect to; it starts them, waits until each has declared
its liveliness token, shows a progress bar from the clock, and stops every child on exit, on
error and on Ctrl-C.  ``--inproc`` runs the same loop in this process without Zenoh.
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
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from tqdm import tqdm

from wakefield.codec import decode_json
from wakefield.config.scenario import LoadedScenario, load_scenario
from wakefield.errors import ServiceError, WakefieldError
from wakefield.fields.base import FIELD_KINDS
from wakefield.keys import Keys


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


def default_out_dir(name: str) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{stamp}-{name}"


def progress_bar(total: float, name: str, enabled: bool) -> tqdm:
    """Simulated seconds done, refreshed at most twice a second."""
    return tqdm(
        total=total, unit="sim-s", desc=name, disable=not enabled, leave=False, mininterval=0.5,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim-s "
        "[{elapsed}<{remaining}]",
    )  # fmt: skip


def run_inproc(loaded: LoadedScenario, out: Path, *, progress: bool = True) -> dict:
    """Run the scenario in this process; returns the summary."""
    from wakefield.outputs import RunRecorder
    from wakefield.sim.simulation import Simulation, local_fields

    sc = loaded.scenario
    fields = local_fields(loaded)
    sim = Simulation(loaded, fields)
    acts = {a for s in sim.states().values() for a in s.actuators}
    rec = RunRecorder(out, loaded, actuator_names=acts, mode="inproc")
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
    except (WakefieldError, ValueError) as exc:
        status, error = "failed", str(exc)
        raise
    finally:
        bar.close()
        on_events(sim.pop_events())  # the last steps' events (collisions, NaN field samples)
        summary = rec.close(
            status=status,
            error=error,
            field_queries=sim.field_queries,
            field_query_time_s=sim.field_time,
            field_info={k: f.info().to_dict() for k, f in fields.items()},
        )
        sim.close()
    return summary


# -- child processes ---------------------------------------------------------------------------
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    """Linux: the child gets SIGTERM if this process dies, so no orphans even on SIGKILL."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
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

    def stop(self, timeout: float = 5.0) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGTERM)
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
        self._log.close()


def child_env(hub: str) -> dict[str, str]:
    env = dict(os.environ)
    env["WAKEFIELD_ZENOH_CONNECT"] = hub
    env["WAKEFIELD_ZENOH_LISTEN"] = "tcp/127.0.0.1:0"
    env.pop("WAKEFIELD_ZENOH_CONFIG", None)
    env.setdefault("RERUN_TELEMETRY_ENABLED", "false")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def run_services(loaded: LoadedScenario, out: Path, opts: RunOptions) -> dict:
    """Run the scenario with every service in its own process; returns the summary."""
    from wakefield.transport import open_session, zenoh_config

    sc = loaded.scenario
    keys = Keys(sc.world)
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    hub = f"tcp/127.0.0.1:{free_port()}"
    env = child_env(hub)
    base = [sys.executable, "-m", "wakefield", "serve"]
    scen = str(loaded.path)
    seed = ["--seed", str(sc.seed)]
    children: list[Child] = []
    t_wall = time.perf_counter()
    bar = None
    with open_session(zenoh_config(listen=[hub])) as session:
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
            _wait_ready(session, keys, services, children, opts.ready_timeout)
            physics_argv = [*base, "physics", scen, *seed, "--out", str(out)]
            physics_argv += ["--duration", str(sc.duration)]
            paced = opts.mavlink or opts.ros2  # outside clients run on the wall clock
            realtime = opts.realtime if opts.realtime else (1.0 if paced else None)
            if realtime:
                physics_argv += ["--realtime", str(realtime)]
            clock = {"t": 0.0}

            def on_clock(sample):
                try:
                    clock["t"] = float(decode_json(sample.payload.to_bytes())["t"])
                except Exception:
                    pass

            sub = session.declare_subscriber(keys.clock, on_clock)
            physics = Child("physics", physics_argv, env, log_dir)
            children.append(physics)
            bar = progress_bar(sc.duration, sc.name, opts.progress)
            while True:
                code = physics.poll()
                for c in children:
                    if c is not physics and c.poll() is not None:
                        raise ServiceError(
                            f"service '{c.name}' exited with code {c.poll()} during the run "
                            f"(log {c.log_path}):\n{c.tail()}"
                        )
                bar.update(round(min(clock["t"], sc.duration) - bar.n, 6))
                if code is not None:
                    break
                time.sleep(0.05)
            sub.undeclare()
            if code != 0:
                raise ServiceError(
                    f"physics exited with code {code} (log {physics.log_path}):\n{physics.tail()}"
                )
        finally:
            if bar is not None:
                bar.close()
            for c in reversed(children):
                c.stop()
    summary_path = out / "summary.json"
    try:
        summary = json.loads(summary_path.read_text())
    except (OSError, ValueError) as exc:
        raise ServiceError(f"physics left no readable {summary_path}: {exc}") from exc
    summary["processes"] = {c.name: c.pid for c in children}
    summary["orchestrator_wall_time_s"] = time.perf_counter() - t_wall
    summary_path.write_text(json.dumps(summary, indent=2, default=str))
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


def run_scenario(opts: RunOptions) -> int:
    loaded = load_scenario(opts.scenario).with_overrides(seed=opts.seed, duration=opts.duration)
    out = opts.out or default_out_dir(loaded.scenario.name)
    out.mkdir(parents=True, exist_ok=True)
    if opts.inproc:
        if opts.rerun or opts.mavlink or opts.ros2:
            raise ServiceError("--rerun, --mavlink and --ros2 need the services; drop --inproc")
        summary = run_inproc(loaded, out, progress=opts.progress)
    else:
        summary = run_services(loaded, out, opts)
    if opts.plots:
        try:
            from wakefield.report.plots import make_report

            make_report(out)
        except Exception as exc:  # plots are a convenience: never lose a run to them
            print(f"wakefield: warning: report plots not written: {exc}", file=sys.stderr)
    print_summary(summary, out)
    return 0 if summary.get("status") == "ok" else 3
