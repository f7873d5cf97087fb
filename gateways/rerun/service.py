"""`wakefield serve rerun`: subscribe to a world's Zenoh topics and log them to Rerun.

Modes: ``save`` writes ``<out_dir>/recording.rrd`` (the default), ``serve`` hosts a gRPC server
that viewers connect to (bound to ``bind``, 127.0.0.1 unless told otherwise), ``connect`` streams
to a viewer that is already open (``url``, default ``rerun+http://127.0.0.1:9876/proxy``).

Boat states are logged at ``rate_hz`` per boat (decimated), events all, laser scans at
``rate_hz``; water and wind are sampled on a grid around the boats every ``field_period`` s of
simulation time and the wave surface every ``wave_period`` s.  Zenoh callbacks only decode and
enqueue; one thread does all the logging.  Usage analytics of the Rerun SDK are off unless
``RERUN_TELEMETRY_ENABLED`` is set otherwise in the environment.
"""

from __future__ import annotations

import argparse
import atexit
import json
import logging
import math
import os
import queue
import socket
import subprocess
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol
from urllib.parse import urlparse

import numpy as np
import zenoh

from gateways.rerun.decimate import Decimator
from gateways.rerun.shapes import BoatShape, load_boat_shape
from wakefield.codec import decode_json
from wakefield.config.scenario import LoadedScenario
from wakefield.errors import ServiceError, WakefieldError
from wakefield.keys import Keys
from wakefield.transport import RemoteField, open_session, zenoh_config

if TYPE_CHECKING:  # the SDK is imported once the gateway is subscribed (start-up off the
    import rerun as rr  # critical path of `wakefield run`, which waits for the token)

    from gateways.rerun.viewer import WorldLogger

log = logging.getLogger("wakefield.rerun")

MODES = ("save", "serve", "connect")
RECORDING_NAME = "recording.rrd"
STATS_NAME = "rerun_stats.json"  # next to the recording: what the gateway cost
DEFAULT_PORT = 9876
APPLICATION_ID = "wakefield"


class _Stop(Protocol):
    def is_set(self) -> bool: ...

    def wait(self, timeout: float | None = None) -> bool: ...


def boat_shapes(loaded: LoadedScenario) -> dict[str, BoatShape]:
    """Shape of every boat of the scenario, from its boat file (a default box if unreadable)."""
    return {b.id: load_boat_shape(loaded.resolve(b.boat)) for b in loaded.scenario.boats}


def open_recording(
    loaded: LoadedScenario,
    *,
    mode: str = "save",
    out_dir: Path | None = None,
    url: str | None = None,
    bind: str = "127.0.0.1",
    port: int | None = None,
    web_port: int | None = None,
) -> tuple[rr.RecordingStream, str]:
    """A recording stream with its sink attached; returns it and where it goes (path or URI)."""
    if mode not in MODES:
        raise ValueError(f"rerun mode {mode!r}: expected one of {MODES}")
    os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")  # before the SDK starts
    import rerun as rr

    from gateways.rerun.blueprint import default_blueprint

    rid = f"{loaded.scenario.name}-{loaded.scenario.seed}-{int(time.time())}"
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=rid)
    bp = default_blueprint(loaded)
    if mode == "save":
        path = Path(out_dir or Path.cwd()) / RECORDING_NAME
        path.parent.mkdir(parents=True, exist_ok=True)
        rec.save(path, default_blueprint=bp)
        return rec, str(path)
    if mode == "serve" and web_port is None:
        # GrpcServerSink takes the bind address (rr.serve_grpc always binds every interface)
        sink = rr.GrpcServerSink(bind, DEFAULT_PORT if port is None else int(port))
        rec.set_sinks(sink, default_blueprint=bp)
        return rec, sink.uri
    if mode == "serve":
        # rr.serve_web_viewer has no bind address either; the Rerun CLI has one: it hosts the
        # gRPC proxy and the web viewer on `bind`, and the gateway streams to it
        grpc_port = DEFAULT_PORT if port is None else int(port)
        target = start_web_viewer(bind, grpc_port, int(web_port))
        rec.connect_grpc(target, default_blueprint=bp)
        return rec, f"http://{bind}:{int(web_port)}/?url={target}"
    target = url or f"rerun+http://127.0.0.1:{DEFAULT_PORT if port is None else int(port)}/proxy"
    check_viewer(target)
    rec.connect_grpc(target, default_blueprint=bp)
    return rec, target


def check_viewer(url: str, timeout: float = 2.0) -> None:
    """Raise ``ServiceError`` unless something listens at the viewer ``url`` (connect mode)."""
    u = urlparse(url)
    if not u.scheme.startswith("rerun") or not u.hostname:
        raise ServiceError(f"viewer URL {url!r}: expected rerun+http://HOST:PORT/proxy")
    port = u.port or (443 if u.scheme.endswith("https") else DEFAULT_PORT)
    try:
        with socket.create_connection((u.hostname, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ServiceError(
            f"no Rerun viewer at {url} ({exc.strerror or exc}); start one with `rerun` "
            "or use --rerun save"
        ) from exc


_WEB_VIEWERS: list[subprocess.Popen] = []  # started by this process, stopped at its exit


def rerun_cli_path() -> str:
    """The ``rerun`` viewer binary shipped in the rerun-sdk wheel (``rerun_cli/rerun``).

    Started directly, not through ``python -m rerun``: that wrapper runs the binary as its own
    child, which would outlive a terminated wrapper.
    """
    if os.environ.get("RERUN_CLI_PATH"):
        return os.environ["RERUN_CLI_PATH"]
    import rerun_cli

    path = Path(rerun_cli.__file__).with_name("rerun")
    if not path.is_file():
        raise ServiceError(f"the Rerun viewer binary is missing ({path}); reinstall rerun-sdk")
    return str(path)


def start_web_viewer(bind: str, grpc_port: int, web_port: int, timeout: float = 30.0) -> str:
    """Start ``rerun --serve-web`` bound to ``bind``; return the gRPC URL to stream to."""
    argv = [rerun_cli_path(), "--serve-web", "--bind", bind, "--port", str(grpc_port),
            "--web-viewer-port", str(web_port)]  # fmt: skip
    env = dict(os.environ)
    env.setdefault("RERUN_TELEMETRY_ENABLED", "false")
    proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    if not _WEB_VIEWERS:
        atexit.register(stop_web_viewers)  # also when the gateway dies of an exception
    _WEB_VIEWERS.append(proc)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise ServiceError(f"the Rerun web viewer exited with code {proc.returncode}")
        try:
            with socket.create_connection((bind, grpc_port), timeout=0.5):
                return f"rerun+http://{bind}:{grpc_port}/proxy"
        except OSError:
            time.sleep(0.1)
    stop_web_viewers()
    raise ServiceError(f"the Rerun web viewer did not listen on {bind}:{grpc_port} in {timeout} s")


def stop_web_viewers() -> None:
    """Stop the web-viewer processes this process started (by their own handles)."""
    while _WEB_VIEWERS:
        proc = _WEB_VIEWERS.pop()
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)


def check_port_free(host: str, port: int) -> None:
    """Raise ``ServiceError`` if ``host:port`` cannot be bound (serve mode, before going live)."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            sock.bind((host, port))
    except OSError as exc:
        raise ServiceError(
            f"cannot serve the Rerun gRPC server on {host}:{port} ({exc.strerror or exc}); "
            "choose another --port"
        ) from exc


def _grid_around(
    centre_xy: np.ndarray, half: float, n: int, z: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xs = np.linspace(centre_xy[0] - half, centre_xy[0] + half, n)
    ys = np.linspace(centre_xy[1] - half, centre_xy[1] + half, n)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    return xs, ys, np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])


class Gateway:
    """Zenoh subscriptions feeding a ``WorldLogger`` through a queue (one logging thread)."""

    FIELD_Z = {"water": -0.1, "wind": 2.0}  # m: current just below the surface, wind at 2 m

    def __init__(
        self,
        session: zenoh.Session,
        loaded: LoadedScenario,
        *,
        shapes: dict[str, BoatShape],
        decimator: Decimator,
        field_period: float = 2.0,
        wave_period: float = 1.0,
        field_half_size: float = 15.0,
        field_n: int = 11,
        wave_n: int = 21,
        min_wall_between_queries: float = 0.5,
        flush_interval: float = 0.5,
    ) -> None:
        self.session = session
        self.loaded = loaded
        self.logger: WorldLogger | None = None  # attached once the recording is open
        self.decimator = decimator
        self.keys = Keys(loaded.scenario.world)
        # queue.Queue, not SimpleQueue: CPython 3.11's SimpleQueue.get(timeout) waits forever when
        # a signal handler runs past the deadline (the stop signal would then never be seen)
        self.q: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.field_period = field_period
        self.wave_period = wave_period
        self.field_half_size = field_half_size
        self.field_n = field_n
        self.wave_n = wave_n
        self.min_wall = min_wall_between_queries
        kinds = [k for k in ("water", "wind", "waves") if loaded.scenario.fields.get(k)]
        self.fields = {k: RemoteField(session, k, keys=self.keys, timeout=1.0) for k in kinds}
        self._field_next = dict.fromkeys(kinds, 0.0)
        self._field_failures = dict.fromkeys(kinds, 0)
        self._last_query_wall = -math.inf
        self._laser_next: dict[tuple[str, str], float] = {}
        self.log_seconds = 0.0  # wall time spent logging (for the benchmark)
        self.flush_interval = flush_interval
        self._last_flush = time.monotonic()
        self.messages = 0
        self.bad_messages = 0
        self.decimated = 0  # states not due, dropped in the callback
        self._subs = [
            session.declare_subscriber(self.keys.all_states, self._on_state),
            session.declare_subscriber(self.keys.all_events, self._on_event),
        ]
        # only laser scans are drawn: subscribe to the scanners the boat files name (IMUs at
        # 100 Hz would cost decoding for nothing); all sensors of a boat whose file is unknown
        for b in loaded.scenario.boats:
            shape = shapes.get(b.id)
            names = list(shape.lasers) if shape is not None and shape.validated else ["*"]
            for name in names:
                key = f"{self.keys.prefix}/boats/{b.id}/sensors/{name}"
                self._subs.append(session.declare_subscriber(key, self._on_sensor))

    # ---- Zenoh callbacks (other threads): decode, pre-decimate, enqueue ----------------------
    def _decode(self, sample: zenoh.Sample) -> Any | None:
        self.messages += 1
        try:
            d = decode_json(sample.payload.to_bytes())
        except WakefieldError as exc:
            self.bad_messages += 1
            log.debug("dropped %s: %s", sample.key_expr, exc)
            return None
        if not isinstance(d, dict):
            self.bad_messages += 1
            return None
        return d

    def _on_state(self, sample: zenoh.Sample) -> None:
        d = self._decode(sample)
        if d is None:
            return
        try:
            if self.decimator.due(str(d["boat"]), float(d["t"])):
                self.q.put(("state", d))
            else:
                self.decimated += 1
        except (KeyError, TypeError, ValueError):
            self.bad_messages += 1

    def _on_event(self, sample: zenoh.Sample) -> None:
        d = self._decode(sample)
        if d is not None:
            boat = str(sample.key_expr).split("/")[-2]
            self.q.put(("event", (boat, d)))

    def _on_sensor(self, sample: zenoh.Sample) -> None:
        d = self._decode(sample)
        if d is None or "ranges" not in d:
            return  # only laser scans are drawn; GNSS and IMU are in the boat's state already
        parts = str(sample.key_expr).split("/")
        key = (parts[-3], parts[-1])
        try:
            t = float(d.get("t", 0.0))
        except (TypeError, ValueError):
            self.bad_messages += 1
            return
        if t >= self._laser_next.get(key, -math.inf) - 1e-9:
            self._laser_next[key] = t + 1.0 / self.decimator.rate_hz
            self.q.put(("laser", (key[0], key[1], d)))

    # ---- the logging thread ------------------------------------------------------------------
    def pump(self, timeout: float = 0.05) -> int:
        """Log everything queued (waiting up to ``timeout`` s for the first item)."""
        if self.logger is None:  # not attached yet: messages wait in the queue
            time.sleep(timeout)
            return 0
        n = 0
        try:
            item = self.q.get(timeout=timeout) if timeout > 0 else self.q.get_nowait()
        except queue.Empty:
            self.flush()
            return 0
        t0 = time.perf_counter()
        while True:
            kind, payload = item
            try:
                if kind == "state":
                    self.logger.on_state(payload)
                elif kind == "event":
                    self.logger.on_event(*payload)
                else:
                    self.logger.on_laser(*payload)
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                self.bad_messages += 1
                log.debug("could not log a %s message: %s", kind, exc)
            n += 1
            try:
                item = self.q.get_nowait()
            except queue.Empty:
                break
        self.log_seconds += time.perf_counter() - t0
        self.flush()
        return n

    def flush(self, force: bool = False) -> None:
        """Send buffered rows at least every ``flush_interval`` s of wall time (live viewers)."""
        now = time.monotonic()
        if self.logger is None:
            return
        if force or now - self._last_flush >= self.flush_interval:
            t0 = time.perf_counter()
            self.logger.flush()
            self.log_seconds += time.perf_counter() - t0
            self._last_flush = now

    def query_fields(self) -> int:
        """Sample the fields around the boats when due; returns the number of fields logged."""
        if self.logger is None:
            return 0
        t = self.logger.last_t
        pos = self.logger.boat_positions()
        if pos.shape[0] == 0 or time.monotonic() - self._last_query_wall < self.min_wall:
            return 0
        centre = pos[:, :2].mean(axis=0)
        spread = float(np.max(np.ptp(pos[:, :2], axis=0))) if pos.shape[0] > 1 else 0.0
        done = 0
        for kind, field in self.fields.items():
            if t < self._field_next[kind] - 1e-9 or self._field_failures[kind] >= 3:
                continue
            period = self.wave_period if kind == "waves" else self.field_period
            self._field_next[kind] = t + period
            self._last_query_wall = time.monotonic()
            try:
                if kind == "waves":
                    half = 8.0 + spread / 2
                    xs, ys, pts = _grid_around(centre, half, self.wave_n, 0.0)
                    s = field.sample(pts, t)
                    t0 = time.perf_counter()
                    self.logger.log_wave_surface(t, xs, ys, s["elevation"])
                else:
                    half = self.field_half_size + spread / 2
                    _, _, pts = _grid_around(centre, half, self.field_n, self.FIELD_Z[kind])
                    s = field.sample(pts, t)
                    inside = np.asarray(s.get("inside", np.ones(len(pts), bool)), dtype=bool)
                    t0 = time.perf_counter()
                    scale = 2.0 * half / self.field_n / 1.0  # 1 m/s spans one grid cell
                    self.logger.log_vector_field(
                        kind, t, pts[inside], s["velocity"][inside], scale=scale
                    )
                self.log_seconds += time.perf_counter() - t0
                self._field_failures[kind] = 0
                done += 1
            except (WakefieldError, KeyError, ValueError) as exc:
                self._field_failures[kind] += 1
                level = logging.WARNING if self._field_failures[kind] >= 3 else logging.DEBUG
                log.log(level, "no %s field for the viewer: %s", kind, exc)
        return done

    def close(self) -> None:
        for s in self._subs:
            try:
                s.undeclare()
            except Exception:  # pragma: no cover - session already closing
                pass
        self._subs = []


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of ``wakefield serve rerun`` (keyword arguments of :func:`main`)."""
    g = parser.add_argument_group("rerun")
    g.add_argument("--mode", choices=MODES, help="save an .rrd (default), serve, or connect")
    g.add_argument(
        "--out",
        dest="out_dir",
        type=Path,
        help="folder of recording.rrd (save) and rerun_stats.json (every mode)",
    )
    g.add_argument("--url", help="viewer to connect to (connect), rerun+http://HOST:PORT/proxy")
    g.add_argument("--bind", help="address the gRPC server listens on (serve; 127.0.0.1)")
    g.add_argument("--port", type=int, help=f"gRPC port (serve; default {DEFAULT_PORT})")
    g.add_argument("--web-port", type=int, help="also host the web viewer on --bind (serve)")
    g.add_argument("--rate-hz", dest="rate_hz", type=float, help="boat states logged per s")


def main(
    loaded: LoadedScenario,
    *,
    zenoh_args: dict[str, Any] | None = None,
    mode: str = "save",
    out_dir: Path | None = None,
    url: str | None = None,
    bind: str = "127.0.0.1",
    port: int | None = None,
    web_port: int | None = None,
    rate_hz: float = 10.0,
    stop: _Stop | None = None,
    seed: int | None = None,
) -> int:
    """Log the world until SIGINT/SIGTERM (or ``stop``), then flush the recording.  Returns 0.

    ``seed`` is accepted for symmetry with the other services (the CLI has already applied it).
    """
    if seed is not None and seed != loaded.scenario.seed:
        loaded = loaded.with_overrides(seed=seed)
    if stop is None:
        from services.common import StopFlag

        stop = StopFlag()
    if mode not in MODES:
        raise ValueError(f"rerun mode {mode!r}: expected one of {MODES}")
    if mode == "connect":
        check_viewer(
            url or f"rerun+http://127.0.0.1:{DEFAULT_PORT if port is None else port}/proxy"
        )
    elif mode == "serve":
        check_port_free(bind, DEFAULT_PORT if port is None else int(port))
        if web_port is not None:
            check_port_free(bind, int(web_port))
    shapes = boat_shapes(loaded)
    decimator = Decimator(rate_hz)
    keys = Keys(loaded.scenario.world)
    wall0 = time.perf_counter()
    cpu0 = 0.0
    with open_session(zenoh_config(**(zenoh_args or {}))) as session:
        # a file needs no low latency: send in big batches; a live viewer gets rows every 0.5 s
        gw = Gateway(session, loaded, shapes=shapes, decimator=decimator,
                     flush_interval=5.0 if mode == "save" else 0.5)  # fmt: skip
        # subscribed: ready.  Messages queue while the SDK loads and the recording opens.
        token = session.liveliness().declare_token(keys.alive("rerun"))
        try:
            from gateways.rerun.viewer import WorldLogger

            rec, where = open_recording(
                loaded, mode=mode, out_dir=out_dir, url=url, bind=bind, port=port,
                web_port=web_port,
            )  # fmt: skip
            logger = WorldLogger(rec, loaded, rate_hz=rate_hz, shapes=shapes, decimator=decimator)
            logger.log_static()
            gw.logger = logger
            cpu0 = time.process_time()  # start-up (imports, static scene) ends here
            log.info("rerun gateway ready (%s): %s", mode, where)
            while not stop.is_set():
                gw.pump(timeout=0.05)
                gw.query_fields()
        finally:
            token.undeclare()
            gw.close()
            gw.pump(timeout=0)  # what arrived before the subscriptions closed
            gw.flush(force=True)
    # a file flushes quickly; a viewer that went away must not hold up the end of a run
    rec.flush(timeout_sec=10.0 if mode == "save" else 3.0)
    rec.disconnect()
    stop_web_viewers()
    wall = time.perf_counter() - wall0
    stats = {
        "mode": mode,
        "target": where,
        "messages": gw.messages,
        "refused": gw.bad_messages,
        "states_logged": logger.logged_states,
        "states_decimated": logger.dropped_states + gw.decimated,
        "log_s": gw.log_seconds,
        "wall_s": wall,
        "cpu_s": time.process_time() - cpu0,  # after start-up (imports not counted)
        "cpu_total_s": time.process_time(),
    }
    # next to the recording, or in the run folder when the recording is elsewhere
    stats_dir = Path(where).parent if mode == "save" else (Path(out_dir) if out_dir else None)
    if stats_dir is not None:
        try:
            (stats_dir / STATS_NAME).write_text(json.dumps(stats, indent=2))
        except OSError as exc:  # the recording is what matters
            log.warning("could not write %s: %s", STATS_NAME, exc)
    log.info(
        "rerun gateway: %d messages, %d states logged (%d decimated away), %d refused;"
        " %.3f s logging in %.1f s wall (%s)",
        gw.messages,
        logger.logged_states,
        logger.dropped_states + gw.decimated,
        gw.bad_messages,
        gw.log_seconds,
        wall,
        where,
    )
    return 0
