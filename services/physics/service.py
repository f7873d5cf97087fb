"""``wakefield serve physics``: the clock master.  Runs the simulation loop over Zenoh.

It takes field values from the field services (one batched query per field per field step, on
the physics' own lane), publishes boat states, sensors, events and the clock, takes actuator
commands, and answers the control queryables (status, pause, resume, step, reset, spawn).  With
``out`` it writes the run's outputs and exits after ``duration``; without, it runs until stopped.

What clients may send is bounded (``docs/protocol.md``): commands of at most ``MAX_COMMAND_BYTES``
with a short ``mode``, control requests of at most ``MAX_CONTROL_BYTES``, ``spawn`` of a boat
*name* the scenario declares (never a path: the service reads no file a client names), at most
``MAX_BOATS`` boats; anything else is refused with a one-line error and counted.  A field query
that goes unanswered (a field service died, hangs or restarts) is asked again for up to
``field_retry`` seconds, with an event; the answer is the same, so is the trajectory.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import queue
import re
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import zenoh
from pydantic import Field as PydField
from pydantic import ValidationError, field_validator

from services.common import StopFlag
from wakefield.codec import decode_json, encode_json
from wakefield.config.loader import Strict
from wakefield.config.scenario import BoatEntry, ControllerConfig, LoadedScenario, StartPose
from wakefield.errors import ServiceError, WakefieldError
from wakefield.fields.base import FIELD_KINDS, CalmField, Field
from wakefield.keys import CONTROL_OPS, Keys, check_name
from wakefield.outputs import OutputError, RunRecorder, boat_actuator_names, prepare_recorder_dir
from wakefield.sim.simulation import Simulation
from wakefield.state import BoatState
from wakefield.transport import RemoteField, open_session, zenoh_config
from wakefield.transport.fields import short

log = logging.getLogger("wakefield.physics")
_BLOCK = zenoh.CongestionControl.BLOCK

MAX_COMMAND_BYTES = 4096  # one actuator command (JSON)
MAX_COMMAND_ACTUATORS = 32  # names in one command
MAX_CONTROL_BYTES = 16 * 1024  # one control request (JSON)
MAX_PENDING_CONTROL = 32  # control requests waiting for the loop; more are refused as busy
MAX_BOATS = 64  # boats in one physics process, spawned ones included
MAX_STEPS = 100_000  # field steps in one ``step`` request
MAX_SPAWN_DISTANCE = 1e5  # m from the world origin
_MODE = re.compile(r"^[A-Za-z0-9_.:-]{1,32}$")
_LOG_EVERY = 1000  # refused commands: one log line per this many


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", help="write trajectory.csv/summary.json here and stop at the end")
    p.add_argument(
        "--overwrite", action="store_true", help="replace the outputs of a previous run in --out"
    )
    p.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    p.add_argument("--shard", help="I/N: own the boats whose index %% N == I (0 is clock master)")
    p.add_argument("--realtime", type=float, help="pace to the wall clock at this speed-up")
    p.add_argument("--paused", action="store_true", help="start paused (lockstep via sim/step)")
    p.add_argument("--wait-timeout", type=float, default=30.0, help="s to wait for fields")
    p.add_argument("--field-timeout", type=float, default=5.0, help="s to wait for one field reply")
    p.add_argument(
        "--field-retry",
        type=float,
        default=120.0,
        help="s to keep asking an unanswered field query (a service restarting) before failing",
    )


def parse_shard(text: str | None) -> tuple[int, int]:
    if not text:
        return 0, 1
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise ValueError(f"--shard must be I/N, got {short(text, 40)!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"--shard {text}: need 0 <= I < N")
    return i, n


def wait_for_tokens(
    session: zenoh.Session, keys: list[str], timeout: float, stop: StopFlag | None = None
) -> bool:
    """Block until a liveliness token exists on each key (True), the ``stop`` flag is set
    (False: a stop asked during start-up is not kept waiting), or raise ``ServiceError``."""
    deadline = time.monotonic() + timeout
    missing = list(keys)
    while missing:
        missing = [k for k in missing if not list(session.liveliness().get(k, timeout=0.5))]
        if not missing:
            return True
        if stop is not None and stop.is_set():
            return False
        if time.monotonic() > deadline:
            raise ServiceError(f"services not ready after {timeout} s: {missing}")
        time.sleep(0.05)
    return True


def _listened(pub: zenoh.Publisher) -> bool:
    """Whether some subscriber matches the publisher (Zenoh keeps this up to date); True when
    it cannot tell."""
    try:
        return bool(pub.matching_status.matching)
    except Exception:  # pragma: no cover - a closing session
        return True


class SpawnRequest(Strict):
    """A ``sim/spawn`` request: a new boat of a type the scenario declares.

    ``boat`` is a *name*: the stem of one of the scenario's boat files (``differential`` for
    ``../boats/differential.yaml``) or that file exactly as the scenario writes it.  No other
    file is ever opened, so a client cannot make the physics read anything.
    """

    id: str = PydField(max_length=64)
    boat: str = PydField(max_length=256)
    start: StartPose = StartPose()
    controller: ControllerConfig = ControllerConfig()

    @field_validator("id")
    @classmethod
    def _id(cls, v: str) -> str:
        return check_name(v, "boat id")


def declared_boats(loaded: LoadedScenario) -> dict[str, str]:
    """Spawnable boat names -> the boat file as the scenario writes it."""
    files = list(dict.fromkeys(b.boat for b in loaded.scenario.boats))
    names: dict[str, str] = {f: f for f in files}
    stems: dict[str, list[str]] = {}
    for f in files:
        stems.setdefault(Path(f).stem, []).append(f)
    for stem, fs in stems.items():
        if len(fs) == 1:  # an ambiguous stem is only reachable by its full spelling
            names.setdefault(stem, fs[0])
    return names


def _footprint(boat: Any) -> float:
    """Radius (m) of the circle around a boat's origin that holds its hull."""
    h = boat.hull
    return math.hypot(max(abs(h.x_center - 0.5 * h.length), abs(h.x_center + 0.5 * h.length)),
                      0.5 * h.beam)  # fmt: skip


class PhysicsService:
    """The loop of one physics process, with its Zenoh declarations."""

    def __init__(
        self,
        session: zenoh.Session,
        loaded: LoadedScenario,
        *,
        shard: tuple[int, int] = (0, 1),
        paused: bool = False,
        realtime: float | None = None,
        field_timeout: float = 5.0,
        field_retry: float = 120.0,
        stop: StopFlag | None = None,
    ) -> None:
        self.session = session
        self.loaded = loaded
        sc = loaded.scenario
        self.keys = Keys(sc.world)
        self.shard = shard
        self.master = shard[0] == 0
        self.realtime = realtime if realtime is not None else sc.physics.realtime_factor
        self.paused = paused
        self.stop = stop
        self.duration = sc.duration
        self.requests: queue.Queue = queue.Queue(maxsize=MAX_PENDING_CONTROL)
        self.commands: dict[str, dict] = {}  # boat -> latest command (bounded by the boats)
        self._cmd_lock = threading.Lock()
        self.rejected = 0  # commands, clock ticks and requests refused
        self._rejected_lock = threading.Lock()
        self.fields: dict[str, Field] = {
            kind: RemoteField(
                session, kind, keys=self.keys, lane="physics", timeout=field_timeout,
                retry_for=field_retry, on_event=self._field_event,
                should_stop=lambda: self.stop is not None and self.stop.is_set(),
            )
            if sc.fields.get(kind)
            else CalmField(kind)
            for kind in FIELD_KINDS
        }  # fmt: skip
        self.spawnable = declared_boats(loaded)
        mine = [b for i, b in enumerate(sc.boats) if i % shard[1] == shard[0]]
        self.sim = Simulation(loaded, self.fields, boats=mine)
        self.pubs: dict[str, zenoh.Publisher] = {}
        self.sensor_pubs: dict[tuple[str, str], zenoh.Publisher] = {}
        self.event_pubs: dict[str, zenoh.Publisher] = {}
        for b in mine:
            self._declare_boat(b.id)
        # the clock and the events must not be dropped under congestion (followers and
        # recorders depend on every one); states may be (the next one supersedes them)
        self.clock_pub = (
            session.declare_publisher(self.keys.clock, congestion_control=_BLOCK)
            if self.master
            else None
        )
        self.master_t = 0.0
        self.master_seen = threading.Event()
        self.decls: list[Any] = [session.declare_subscriber(self.keys.all_cmds, self._on_cmd)]
        if not self.master:
            self.decls.append(session.declare_subscriber(self.keys.clock, self._on_clock))
            # if the master goes away (it finished, or died), stop waiting for its clock
            self.decls.append(
                session.liveliness().declare_subscriber(
                    self.keys.alive("physics-0"), self._on_master_token
                )
            )
        suffix = "" if shard[1] == 1 else f"/{shard[0]}"
        for op in CONTROL_OPS:
            self.decls.append(
                session.declare_queryable(self.keys.control(op) + suffix, self._on_control(op))
            )
        self.recorder: RunRecorder | None = None
        self.control_counts: dict[str, int] = {}
        self.field_events: list[dict] = []  # raised on the loop thread, flushed by it
        self.loop_wall = time.monotonic()  # when the loop last made progress

    def _declare_boat(self, boat_id: str) -> None:
        self.pubs[boat_id] = self.session.declare_publisher(self.keys.boat_state(boat_id))
        self.event_pubs[boat_id] = self.session.declare_publisher(
            self.keys.boat_events(boat_id), congestion_control=_BLOCK
        )

    # -- Zenoh callbacks (zenoh threads): check, then enqueue --------------------------------
    def _refuse_cmd(self, where: Any, why: Any) -> None:
        # counted from the Zenoh callback threads and the loop's thread alike: under a lock
        with self._rejected_lock:
            self.rejected += 1
            n = self.rejected
        if n % _LOG_EVERY == 1:  # a flood of junk must not fill the log
            log.warning("command on %s refused (%d so far): %s", where, n, short(why))

    def _on_cmd(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        boat = key.split("/")[-2]
        try:
            if boat not in self.sim.boat_files:
                return  # another shard's boat, or none at all
            size = len(sample.payload)
            if size > MAX_COMMAND_BYTES:
                raise ValueError(f"command of {size} bytes > {MAX_COMMAND_BYTES}")
            msg = decode_json(sample.payload.to_bytes())
            if not isinstance(msg, dict) or msg.get("v", 1) != 1:
                raise ValueError("command must be a JSON object with v = 1")
            mode = msg.get("mode", "external")
            if not isinstance(mode, str) or not _MODE.match(mode):
                raise ValueError("mode must be 1-32 characters of [A-Za-z0-9_.:-]")
            self._check_command(boat, msg)
            with self._cmd_lock:
                self.commands[boat] = msg  # the latest command of a boat is the one that counts
        except Exception as exc:
            self._refuse_cmd(short(key, 100), exc)

    def _check_command(self, boat: str, msg: dict) -> None:
        """The checks of ``Simulation.command``, made when the command arrives, so that each
        refused command is counted even when a later one of the same boat supersedes it."""
        if "actuators" in msg:
            acts = msg["actuators"]
            if not isinstance(acts, Mapping):
                raise ValueError("'actuators' must be an object of name: value")
            if len(acts) > MAX_COMMAND_ACTUATORS:
                raise ValueError(f"more than {MAX_COMMAND_ACTUATORS} actuators in one command")
            valid = set(self.sim.world.model(boat).actuator_names)
            bad = sorted(set(acts) - valid)
            if bad:
                raise ValueError(f"unknown actuator(s) {short(bad, 80)}; valid: {sorted(valid)}")
            values = list(acts.values())
        elif "throttle" in msg or "steering" in msg:
            values = [msg.get("throttle", 0.0), msg.get("steering", 0.0)]
        else:
            raise ValueError("a command needs 'actuators' or 'throttle'/'steering'")
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"command values must be finite numbers, got {short(v, 40)!r}")

    def _on_master_token(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            log.warning("clock master gone: running to the end on this shard's own clock")
            self.master_t = float("inf")
            self.master_seen.set()

    def _on_clock(self, sample: zenoh.Sample) -> None:
        try:
            self.master_t = max(self.master_t, float(decode_json(sample.payload.to_bytes())["t"]))
            self.master_seen.set()
        except Exception as exc:
            self._refuse_cmd(short(sample.key_expr, 100), exc)

    def _on_control(self, op: str):
        def handler(query: zenoh.Query) -> None:
            try:
                size = len(query.payload) if query.payload is not None else 0
                if size > MAX_CONTROL_BYTES:
                    raise ValueError(f"control request of {size} bytes > {MAX_CONTROL_BYTES}")
                req = decode_json(query.payload.to_bytes()) if size else {}
                if not isinstance(req, dict):
                    raise ValueError("control request must be a JSON object")
                if op == "status":  # answered here: also while the loop waits for a field
                    query.reply(query.key_expr, encode_json(self._status()))
                    return
                self.requests.put_nowait((op, req, query))  # answered by the loop thread
            except queue.Full:
                query.reply_err(
                    encode_json({"error": f"busy: {MAX_PENDING_CONTROL} requests pending",
                                 "retry": True})
                )  # fmt: skip
            except Exception as exc:
                query.reply_err(encode_json({"error": short(f"{type(exc).__name__}: {exc}")}))

        return handler

    # -- loop thread -------------------------------------------------------------------------
    def _status(self) -> dict[str, Any]:
        return {
            "t": self.sim.t,
            "step": self.sim.k,
            "paused": self.paused,
            "boats": self.sim.boat_ids,
            "shard": list(self.shard),
            "duration": self.loaded.scenario.duration,
            "runs_until": self.duration if math.isfinite(self.duration) else None,
            "episode": self.recorder.episode if self.recorder is not None else 0,
            "loop_idle_s": round(time.monotonic() - self.loop_wall, 3),
        }

    def _field_event(self, ev: dict) -> None:
        """A field query went unanswered or recovered (called on the loop thread)."""
        log.warning("%s field: %s %s", ev.get("kind"), ev.get("type"), ev.get("error", ""))
        self._events([{**ev, "t": self.sim.t}])

    def _control_event(self, op: str, **extra: Any) -> None:
        self.control_counts[op] = self.control_counts.get(op, 0) + 1
        ev = {"t": self.sim.t, "type": "control", "op": op, **extra}
        if self.recorder is not None:
            self.recorder.write_event(ev)

    def _steps_left(self) -> int:
        """Field steps until the end of the run (its duration; none without ``--out``)."""
        if not math.isfinite(self.duration):
            return MAX_STEPS
        dt_field = self.sim.n_field * self.sim.cfg.dt
        return max(0, math.ceil((self.duration - self.sim.t) / dt_field - 1e-9))

    def _spawn(self, req: dict) -> None:
        try:
            sp = SpawnRequest.model_validate(req)
        except ValidationError as exc:
            e = exc.errors()[0]
            where = ".".join(str(x) for x in e["loc"]) or "<request>"
            raise ValueError(f"spawn: {where}: {e['msg']}") from None
        if len(self.sim.boat_ids) >= MAX_BOATS:
            raise ValueError(f"spawn: this physics holds {MAX_BOATS} boats already")
        if sp.id in self.sim.boat_files:
            raise ValueError(f"spawn: boat {sp.id!r} exists already")
        file = self.spawnable.get(sp.boat)
        if file is None:
            raise ValueError(
                f"spawn: boat must name one of the scenario's boats {sorted(self.spawnable)}, "
                f"got {short(sp.boat, 60)!r}"
            )
        from wakefield.config.boat import load_boat
        from wakefield.models.boat import BoatModel

        cfg = load_boat(self.loaded.resolve(file))  # a file the scenario declares
        phys = self.sim.cfg
        if max(abs(sp.start.x), abs(sp.start.y)) > MAX_SPAWN_DISTANCE:
            raise ValueError(f"spawn: start x, y must be within {MAX_SPAWN_DISTANCE:g} m")
        if abs(sp.start.u) >= phys.limits.max_speed:
            raise ValueError(f"spawn: start.u must be below {phys.limits.max_speed} m/s")
        names = BoatModel(cfg, g=phys.g, rho_water=phys.rho_water, rho_air=phys.rho_air)
        bad = sorted(set(sp.controller.actuators) - set(names.actuator_names))
        if bad:
            raise ValueError(
                f"spawn: controller.actuators {bad} are not actuators of {sp.boat!r} "
                f"(valid: {sorted(names.actuator_names)})"
            )
        # a boat dropped onto another (or an obstacle) would be thrown off at any speed
        r_new = _footprint(cfg)
        for bid, s in self.sim.states().items():
            r = _footprint(self.sim.boat_files[bid])
            if math.hypot(s.position[0] - sp.start.x, s.position[1] - sp.start.y) < r + r_new:
                raise ValueError(f"spawn: the new boat would overlap boat {bid!r}")
        for ob in self.loaded.scenario.obstacles:
            r = ob.radius if ob.type == "cylinder" else 0.5 * math.hypot(*ob.size[:2])
            if math.hypot(ob.position[0] - sp.start.x, ob.position[1] - sp.start.y) < r + r_new:
                raise ValueError(f"spawn: the new boat would overlap obstacle {ob.name!r}")
        entry = BoatEntry(id=sp.id, boat=file, start=sp.start, controller=sp.controller)
        self.sim.spawn(entry)
        self._declare_boat(entry.id)
        if self.recorder is not None:
            self.recorder.add_boat(entry.id)
        self._control_event("spawn", boat=entry.id, boat_type=sp.boat)

    def _handle_requests(self, block: bool) -> None:
        while True:
            try:
                op, req, query = (
                    self.requests.get(timeout=0.05) if block else (self.requests.get_nowait())
                )
            except queue.Empty:
                return
            try:
                if op == "pause":
                    self.paused = True
                    self._control_event("pause")
                elif op == "resume":
                    self.paused = False
                    self._control_event("resume")
                elif op == "step":
                    n = req.get("steps", 1)
                    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_STEPS:
                        raise ValueError(f"steps must be a whole number in 1..{MAX_STEPS}")
                    left = self._steps_left()
                    if left == 0:
                        raise ValueError(f"the run is at its end (t = {self.duration:g} s)")
                    n = min(n, left)  # never past the scenario's duration
                    for _ in range(n):
                        self._advance_one()
                    self._control_event("step", steps=n)
                    # lockstep: the state after the step, so an autopilot never lags a step
                    self._publish(self.sim.t, self.sim.states())
                elif op == "spawn":
                    self._spawn(req)
                elif op == "reset":
                    self._control_event("reset")
                    self.sim.reset()
                    if self.recorder is not None:
                        self.recorder.new_episode()
                query.reply(query.key_expr, encode_json(self._status()))
            except Exception as exc:
                query.reply_err(encode_json({"error": short(f"{type(exc).__name__}: {exc}")}))
            finally:
                del query
            block = False

    def _drain_commands(self) -> None:
        with self._cmd_lock:
            pending, self.commands = self.commands, {}
        for boat, msg in pending.items():
            try:
                self.sim.command(boat, msg)
            except Exception as exc:
                self._refuse_cmd(boat, exc)

    def _publish(self, t: float, states: dict[str, BoatState]) -> None:
        for boat_id, s in states.items():
            pub = self.pubs[boat_id]
            if _listened(pub):  # nobody subscribed: no message to encode, send or route
                pub.put(encode_json(s.to_dict()))

    def _output(self, t: float, states: dict[str, BoatState]) -> None:
        if self.recorder is not None:
            for s in states.values():
                self.recorder.write_state(s)

    def _events(self, evs: list[dict]) -> None:
        for ev in evs:
            if self.recorder is not None:
                self.recorder.write_event(ev)
            pub = self.event_pubs.get(ev.get("boat", ""))
            if pub is not None:
                pub.put(encode_json(ev))

    def _sensors(self) -> None:
        for boat, name, reading in self.sim.pop_sensor_readings():
            pub = self.sensor_pubs.get((boat, name))
            if pub is None:
                pub = self.session.declare_publisher(self.keys.boat_sensor(boat, name))
                self.sensor_pubs[(boat, name)] = pub
            if _listened(pub):
                pub.put(encode_json(reading))

    def _advance_one(self) -> None:
        self._drain_commands()
        self.sim.advance(
            self.sim.n_field,
            on_output=self._output,
            on_publish=self._publish,
            on_events=self._events,
        )
        self.loop_wall = time.monotonic()
        self._sensors()
        if self.clock_pub is not None and _listened(self.clock_pub):
            self.clock_pub.put(
                encode_json({"t": self.sim.t, "step": self.sim.k, "paused": self.paused})
            )

    def run(self, duration: float, stop: StopFlag, progress=None) -> None:
        self.duration = duration
        wall0 = time.monotonic()
        t_start = self.sim.t
        while self.sim.t < duration - 1e-9 and not stop.is_set():
            self.loop_wall = time.monotonic()
            self._handle_requests(block=self.paused)
            if self.paused:
                continue
            if not self.master:
                # follow the master's clock: never run ahead of it
                if self.sim.t + self.sim.n_field * self.sim.cfg.dt > self.master_t + 1e-9:
                    self.master_seen.clear()
                    self.master_seen.wait(0.05)
                    continue
            self._advance_one()
            if progress is not None:
                progress(self.sim.t)
            if self.realtime:
                lag = (self.sim.t - t_start) / self.realtime - (time.monotonic() - wall0)
                if lag > 0:
                    time.sleep(lag)
        # the final sample at t = duration
        if not stop.is_set():
            final = self.sim.states()
            self._output(self.sim.t, final)
            self._publish(self.sim.t, final)

    def field_info(self) -> dict[str, Any]:
        """The fields' info as fetched at the start (never a query: a service may be gone)."""
        out = {}
        for k, f in self.fields.items():
            info = getattr(f, "_info", None) if isinstance(f, RemoteField) else f.info()
            if info is not None:
                out[k] = info.to_dict()
        return out

    def close(self) -> None:
        for d in self.decls:
            try:
                d.undeclare()
            except Exception:
                pass
        self.sim.close()


def main(
    loaded: LoadedScenario,
    *,
    zenoh_args: dict[str, Any] | None = None,
    out: str | None = None,
    overwrite: bool = False,
    duration: float | None = None,
    shard: str | None = None,
    realtime: float | None = None,
    paused: bool = False,
    wait_timeout: float = 30.0,
    field_timeout: float = 5.0,
    field_retry: float = 120.0,
) -> int:
    stop = StopFlag()
    parent = os.getppid()
    loaded = loaded.with_overrides(duration=duration)
    sc = loaded.scenario
    shard_ix = parse_shard(shard)
    keys = Keys(sc.world)
    if out:
        prepare_recorder_dir(Path(out), overwrite=overwrite)
    with open_session(zenoh_config(**(zenoh_args or {}))) as session:
        needed = [keys.alive(k) for k in FIELD_KINDS if sc.fields.get(k)]
        if not wait_for_tokens(session, needed, wait_timeout, stop):
            log.info("stopped while waiting for the field services")
            return 0
        svc = PhysicsService(
            session, loaded, shard=shard_ix, paused=paused, realtime=realtime,
            field_timeout=field_timeout, field_retry=field_retry, stop=stop,
        )  # fmt: skip
        for f in svc.fields.values():
            if isinstance(f, RemoteField):
                try:
                    f.wait_ready(wait_timeout)  # the info now: the summary never asks a dead one
                except ServiceError:
                    if stop.is_set():
                        return 0
                    raise
        if out:
            mode = (
                "services" if shard_ix[1] == 1 else f"services-shard-{shard_ix[0]}-of-{shard_ix[1]}"
            )
            acts = boat_actuator_names(loaded)
            svc.recorder = RunRecorder(Path(out), loaded, actuator_names=acts, mode=mode)
        name = "physics" if shard_ix[1] == 1 else f"physics-{shard_ix[0]}"
        token = session.liveliness().declare_token(keys.alive(name))
        status, error = "ok", None
        try:
            svc.run(sc.duration if out else float("inf"), stop)
        except (WakefieldError, ValueError) as exc:
            status, error = "failed", short(exc, 500)
        except Exception as exc:  # a bug: the run fails, the outputs stay complete
            log.exception("physics failed at t=%.3f s", svc.sim.t)
            status, error = "failed", short(f"{type(exc).__name__}: {exc}", 500)
        finally:
            if stop.is_set():
                if stop.parent_died or os.getppid() != parent:
                    status, error = (
                        "killed",
                        f"the process that started the physics (pid {parent}) died",
                    )
                elif out:
                    status, error = "stopped", "stopped by signal before the end"
            elif status == "ok" and (
                svc.control_counts.get("reset") or svc.control_counts.get("spawn")
            ):
                status = "modified"
            if status == "failed":
                log.error("physics failed at t=%.3f s: %s", svc.sim.t, error)
            if svc.recorder is not None:
                try:
                    summary = svc.recorder.close(
                        status=status,
                        error=error,
                        field_queries=svc.sim.field_queries,
                        field_query_time_s=svc.sim.field_time,
                        commands_rejected=svc.rejected,
                        field_retries={k: f.retries for k, f in svc.fields.items()
                                       if isinstance(f, RemoteField)},
                        control=svc.control_counts,
                        field_info=svc.field_info(),
                    )  # fmt: skip
                    status, error = summary.get("status", status), summary.get("error", error)
                except OutputError as exc:
                    status, error = "failed", str(exc)
            token.undeclare()
            svc.close()
    if status == "failed":
        print(f"wakefield physics: error: {error}", flush=True)
        return 3
    return 0
