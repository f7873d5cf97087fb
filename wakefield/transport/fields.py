"""A field behind Zenoh queryables, and the client proxy that implements the same contract.

Request (``<prefix>/fields/<kind>/sample``): an array message (``wakefield.codec``) with array
``points`` (N, 3) float64 and meta ``{"t": float}``.  Reply: an array message with the field's
sample arrays and meta ``{"t", "kind", "n"}``; or an error reply (JSON ``{"error": str}``, with
``"retry": true`` when the service is busy and the same request may succeed later).
``<prefix>/fields/<kind>/physics`` takes the same request: it is the physics' own lane, served
before any other work (the access-control file lets only the physics query it).
``<prefix>/fields/<kind>/info`` answers the field's ``FieldInfo`` as JSON.

Bounds (``docs/protocol.md``): at most ``MAX_QUERY_POINTS`` points per query, a request of at
most ``MAX_REQUEST_BYTES``; a reply that would pass the codec's ``MAX_MESSAGE_BYTES`` is refused
before the rest of it is computed.  Other clients' queries run in chunks of ``CHUNK_POINTS``
between which the physics lane goes first, and at most ``MAX_PUBLIC_PENDING`` of them wait or
run at once (more are refused as busy), so no query of another client keeps the physics waiting
longer than one chunk.  Other clients' work runs on the server's own thread, never on Zenoh's;
a physics query is answered at once when the field is free, else by the physics' own worker.
"""

from __future__ import annotations

import ctypes
import logging
import math
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import zenoh

from wakefield.codec import (
    MAX_MESSAGE_BYTES,
    decode_arrays,
    decode_json,
    encode_arrays,
    encode_json,
)
from wakefield.errors import ProtocolError, ServiceError
from wakefield.fields.base import Field, FieldInfo, check_points
from wakefield.keys import Keys

log = logging.getLogger(__name__)

MAX_QUERY_POINTS = 65_536  # points per sample query (a waves reply of 65 536 points is 5.2 MB)
CHUNK_POINTS = 4_096  # other clients' queries are computed this many points at a time
MAX_REQUEST_BYTES = 2 * 1024 * 1024  # a sample request: 65 536 x 24 B of points + header
MAX_GRID_REQUEST_BYTES = 64 * 1024  # a grid request (JSON)
MAX_PUBLIC_PENDING = 4  # other clients' sample/grid queries waiting or running at once
MAX_PHYSICS_PENDING = 16  # queries waiting on the physics lane (one per physics shard is usual)
MAX_ERROR_CHARS = 300  # error replies are cut to this length (they never echo a whole input)
_REPLY_HEADROOM = 64 * 1024  # the reply's header and padding


def short(text: Any, limit: int = MAX_ERROR_CHARS) -> str:
    """``text`` on one line, cut to ``limit`` characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _error(exc: BaseException, *, retry: bool = False) -> bytes:
    body: dict[str, Any] = {"error": short(f"{type(exc).__name__}: {exc}")}
    if retry:
        body["retry"] = True
    return encode_json(body)


# -- memory: give large buffers back to the system -------------------------------------------
_M_MMAP_THRESHOLD = -3


def _libc() -> Any:
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL("libc.so.6")
    except OSError:  # pragma: no cover - not glibc
        return None


def limit_heap_growth(threshold: int = 1 << 20) -> None:
    """glibc: allocate buffers of ``threshold`` bytes or more with mmap, so that freeing them
    returns the memory (by default the threshold grows with the largest block ever freed, and a
    few large queries would keep hundreds of MB in the heap)."""
    libc = _libc()
    if libc is not None:
        libc.mallopt(_M_MMAP_THRESHOLD, int(threshold))


def release_memory() -> None:
    """glibc: return free heap memory to the system (after a large query)."""
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)


class _Gate:
    """The field's lock, with a priority lane: a waiting physics query goes before any other."""

    def __init__(self) -> None:
        self._cv = threading.Condition()
        self._busy = False
        self._urgent = 0  # physics queries waiting for the field

    @contextmanager
    def hold(self, urgent: bool) -> Iterator[None]:
        with self._cv:
            if urgent:
                self._urgent += 1
                try:
                    self._cv.wait_for(lambda: not self._busy)
                finally:
                    self._urgent -= 1
            else:
                self._cv.wait_for(lambda: not self._busy and not self._urgent)
            self._busy = True
        try:
            yield
        finally:
            self.release()

    def try_acquire(self) -> bool:
        """Take the field if it is free now (then ``release`` it); never waits."""
        with self._cv:
            if self._busy:
                return False
            self._busy = True
            return True

    def release(self) -> None:
        with self._cv:
            self._busy = False
            self._cv.notify_all()


class ChunkedField:
    """A view of a field whose ``sample`` runs in chunks behind the gate (for grid snapshots
    that sample through the field's contract); anything else is the field's own."""

    def __init__(self, server: FieldServer) -> None:
        self._server = server
        self.kind = server.kind

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        return self._server._compute(np.asarray(points, dtype=np.float64), t, urgent=False)

    def info(self) -> FieldInfo:
        return self._server.field.info()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._server.field, name)


class FieldServer:
    """Serves one field on its sample, physics, info (and grid) queryables until closed."""

    def __init__(
        self,
        session: zenoh.Session,
        field: Field,
        *,
        keys: Keys,
        max_points: int = MAX_QUERY_POINTS,
        grid: Any | None = None,
        grid_factory: Callable[[ChunkedField], Any] | None = None,
        chunk_points: int = CHUNK_POINTS,
        max_pending: int = MAX_PUBLIC_PENDING,
    ) -> None:
        self.field = field
        self.kind = field.kind
        self.max_points = int(min(max_points, MAX_QUERY_POINTS))
        self.chunk_points = int(chunk_points)
        self.max_pending = int(max_pending)
        self.queries = 0
        self.errors = 0
        self.busy = 0  # queries refused because too many were pending
        self._gate = _Gate()  # fields need not be thread-safe: one computation at a time
        self._count = threading.Lock()
        self._pending = {"physics": 0, "public": 0}
        self._max_pending = {"physics": MAX_PHYSICS_PENDING, "public": int(max_pending)}
        self._info_bytes = encode_json({"v": 1, **field.info().to_dict()})
        # optional callable(meta: dict) -> dict of arrays, for viewers.  ``grid`` runs holding
        # the field as a whole; ``grid_factory(view)`` makes one from this server's chunked
        # view, whose samples give way to the physics lane between chunks.
        if grid is not None and grid_factory is not None:
            raise ValueError("give grid or grid_factory, not both")
        self._grid_gated = grid is not None
        self._grid = (
            grid if grid is not None else (grid_factory(self.chunked) if grid_factory else None)
        )
        self._lanes: dict[str, queue.Queue] = {"physics": queue.Queue(), "public": queue.Queue()}
        self._closed = False
        self._threads = [
            threading.Thread(
                target=self._work, args=(lane,), name=f"{self.kind}-{lane}", daemon=True
            )
            for lane in self._lanes
        ]
        for th in self._threads:
            th.start()
        self._decls = [
            # complete=True: a replica of a stateless field answers a query on its own, so
            # replicas behind one key share the load instead of all answering every query
            session.declare_queryable(
                keys.field_sample(self.kind), self._on_sample(urgent=False), complete=True
            ),
            session.declare_queryable(
                keys.field_physics(self.kind), self._on_sample(urgent=True), complete=True
            ),
            session.declare_queryable(keys.field_info(self.kind), self._on_info, complete=True),
        ]
        if self._grid is not None:
            self._decls.append(
                session.declare_queryable(keys.field_grid(self.kind), self._on_grid, complete=True)
            )

    @property
    def chunked(self) -> ChunkedField:
        """This server's field, sampled in chunks that give way to the physics lane."""
        return ChunkedField(self)

    # -- Zenoh callbacks: check, then hand over to a worker ----------------------------------
    def _refuse(self, query: zenoh.Query, exc: BaseException, *, retry: bool = False) -> None:
        with self._count:
            self.errors += 1
        log.debug("%s query refused: %s", self.kind, short(exc))
        try:
            query.reply_err(_error(exc, retry=retry))
        except Exception:  # pragma: no cover - the querier may be gone
            pass
        finally:
            query.drop()

    def _admit(self, query: zenoh.Query, lane: str) -> bool:
        """Room for one more query on ``lane``?  Refuses it as busy otherwise."""
        cap = self._max_pending[lane]
        with self._count:
            full = self._pending[lane] >= cap
            if full:
                self.busy += 1
            else:
                self._pending[lane] += 1
        if full:
            self._refuse(query, ServiceError(f"busy: {cap} queries in progress on the {lane} lane"),
                         retry=True)  # fmt: skip
        return not full

    def _on_sample(self, *, urgent: bool) -> Callable[[zenoh.Query], None]:
        lane = "physics" if urgent else "public"

        def handler(query: zenoh.Query) -> None:
            with self._count:
                self.queries += 1
            try:
                pl = query.payload
                size = len(pl) if pl is not None else 0
                if size > MAX_REQUEST_BYTES:
                    raise ProtocolError(
                        f"request of {size} bytes > {MAX_REQUEST_BYTES} (at most "
                        f"{self.max_points} points per query)"
                    )
                meta, arrays = decode_arrays(pl.to_bytes() if pl is not None else b"")
                if "points" not in arrays:
                    raise ProtocolError("request has no 'points' array")
                t = float(meta.get("t", 0.0))
                if not math.isfinite(t):
                    raise ProtocolError("meta.t must be a finite number")
                pts = check_points(arrays["points"], max_points=self.max_points)
            except Exception as exc:  # a service never dies on a bad query
                self._refuse(query, exc)
                return
            if urgent and self._gate.try_acquire():
                # the field is free: answer here, without a hand-over to the worker (the
                # physics' queries are small; a busy field sends them to the physics worker)
                try:
                    self._reply_sample(query, self.field.sample(pts, t), pts, t)
                except Exception as exc:
                    self._refuse(query, exc)
                    return
                finally:
                    self._gate.release()
                query.drop()
                return
            if not self._admit(query, lane):
                return
            self._lanes[lane].put(("sample", query, pts, t))

        return handler

    def _encode_sample(self, out: dict, pts: np.ndarray, t: float) -> bytes:
        return encode_arrays(out, {"t": t, "kind": self.kind, "n": int(pts.shape[0])})

    def _reply_sample(self, query: zenoh.Query, out: dict, pts: np.ndarray, t: float) -> None:
        query.reply(query.key_expr, self._encode_sample(out, pts, t))

    def _on_info(self, query: zenoh.Query) -> None:
        try:
            query.reply(query.key_expr, self._info_bytes)
        except Exception:  # pragma: no cover
            pass
        finally:
            query.drop()

    def _on_grid(self, query: zenoh.Query) -> None:
        try:
            pl = query.payload
            size = len(pl) if pl is not None else 0
            if size > MAX_GRID_REQUEST_BYTES:
                raise ProtocolError(f"grid request of {size} bytes > {MAX_GRID_REQUEST_BYTES}")
            meta = decode_json(pl.to_bytes()) if size else {}
            if not isinstance(meta, dict):
                raise ProtocolError("grid request must be a JSON object")
        except Exception as exc:
            self._refuse(query, exc)
            return
        if self._admit(query, "public"):
            self._lanes["public"].put(("grid", query, meta, None))

    # -- workers -----------------------------------------------------------------------------
    def _work(self, lane: str) -> None:
        q = self._lanes[lane]
        while True:
            item = q.get()
            if item is None:
                return
            what, query, a, b = item
            big = False
            try:
                if what == "sample":
                    big = a.shape[0] > self.chunk_points
                    out = self._compute(a, b, urgent=lane == "physics")
                    reply = self._encode_sample(out, a, b)
                else:
                    big = True
                    if self._grid_gated:
                        with self._gate.hold(False):
                            arrays = self._grid(a)
                    else:
                        arrays = self._grid(a)
                    reply = encode_arrays(arrays, {"kind": self.kind})
                del a
                query.reply(query.key_expr, reply)
                del reply
            except Exception as exc:
                self._refuse(query, exc)
                query = None
            finally:
                if query is not None:
                    query.drop()
                with self._count:
                    self._pending[lane] -= 1
                if big:
                    release_memory()

    def _compute(self, pts: np.ndarray, t: float, *, urgent: bool) -> dict[str, np.ndarray]:
        n = pts.shape[0]
        if urgent or n <= self.chunk_points:
            # the physics' own queries in one call: the same arrays as an in-process field
            with self._gate.hold(urgent):
                return self.field.sample(pts, t)
        parts: list[dict[str, np.ndarray]] = []
        for i in range(0, n, self.chunk_points):
            with self._gate.hold(False):
                s = self.field.sample(pts[i : i + self.chunk_points], t)
            if i == 0:
                per_point = sum(np.asarray(v).nbytes for v in s.values()) / min(
                    n, self.chunk_points
                )
                size = per_point * n + _REPLY_HEADROOM
                if size > MAX_MESSAGE_BYTES:
                    fit = int((MAX_MESSAGE_BYTES - _REPLY_HEADROOM) // max(per_point, 1.0))
                    raise ProtocolError(
                        f"the reply for {n} points would be {size / 2**20:.0f} MiB > "
                        f"{MAX_MESSAGE_BYTES >> 20} MiB; ask for at most {fit} points"
                    )
            parts.append(s)
        return {k: np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}

    def close(self) -> None:
        for d in self._decls:
            try:
                d.undeclare()
            except Exception:  # pragma: no cover
                pass
        self._decls = []
        if not self._closed:
            self._closed = True
            for q in self._lanes.values():
                q.put(None)


def serve_field(session: zenoh.Session, field: Field, *, keys: Keys, **kw: Any) -> FieldServer:
    return FieldServer(session, field, keys=keys, **kw)


class _UnansweredError(ServiceError):
    """No reply (service gone, restarting or hung) or a busy reply: worth asking again."""


def _reply_error(reply: zenoh.Reply) -> tuple[str, bool]:
    try:
        err = reply.err.payload.to_bytes()
        d = decode_json(err)
        return short(d.get("error", err)), bool(d.get("retry", False))
    except Exception:
        return "unreadable error reply", False


def _reply_payload(replies: list[zenoh.Reply], key: str, timeout: float) -> bytes:
    """The payload of the first reply; ``_UnansweredError`` when there is none or the service
    says it is busy (worth asking again), ``ServiceError`` for any other error reply."""
    if not replies:
        raise _UnansweredError(f"no reply on {key} within {timeout} s (is the service up?)")
    rep = replies[0]
    if rep.ok is None:
        text, retry = _reply_error(rep)
        if retry:
            raise _UnansweredError(f"{key}: {text}")
        raise ServiceError(f"{key}: {text}")
    return rep.ok.payload.to_bytes()


class RemoteField:
    """The client side: a ``Field`` whose values come from a queryable.

    ``lane="physics"`` asks on the physics' own lane (``.../fields/<kind>/physics``).  With
    ``retry_for`` > 0 a query that gets no reply within ``timeout`` (the service died, is being
    restarted or hangs) or a busy reply is asked again until it is answered or ``retry_for``
    seconds have passed; ``on_event`` hears ``field_unavailable`` at the first failure and
    ``field_recovered`` once answered again.  A field is a pure function of (points, t), so the
    answer after a retry is the one the first query would have had.  ``should_stop`` ends the
    retries early (the process is stopping).
    """

    def __init__(
        self,
        session: zenoh.Session,
        kind: str,
        *,
        keys: Keys,
        timeout: float = 10.0,
        lane: str = "sample",
        retry_for: float = 0.0,
        on_event: Callable[[dict[str, Any]], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        if lane not in ("sample", "physics"):
            raise ValueError(f"lane must be 'sample' or 'physics', got {lane!r}")
        self.kind = kind
        self._session = session
        self._keys = keys
        self._timeout = timeout
        self._lane = lane
        self._retry_for = float(retry_for)
        self._on_event = on_event
        self._should_stop = should_stop
        self._info: FieldInfo | None = None
        self._querier: Any = None
        self.retries = 0

    def _get(self, key: str, payload: bytes, timeout: float | None = None) -> bytes:
        timeout = self._timeout if timeout is None else timeout
        replies = list(self._session.get(key, payload=payload, timeout=timeout))
        return _reply_payload(replies, key, timeout)

    def _ask(
        self, key: str, payload: bytes, t: float, failed: _UnansweredError | None = None
    ) -> bytes:
        """Ask until answered (under ``retry_for``).  ``failed``: the first attempt was
        already made (an asynchronous query) and went unanswered."""
        if self._retry_for <= 0 and failed is None:
            return self._get(key, payload)
        t0 = time.monotonic()
        attempt = 0
        while True:
            try:
                if failed is not None:
                    exc, failed = failed, None
                    raise exc
                data = self._get(key, payload)
            except _UnansweredError as exc:
                attempt += 1
                self.retries += 1
                waited = time.monotonic() - t0
                if attempt == 1 and self._on_event is not None:
                    self._on_event(
                        {"type": "field_unavailable", "kind": self.kind, "t": t,
                         "error": short(exc)}
                    )  # fmt: skip
                stopping = self._should_stop is not None and self._should_stop()
                if waited > self._retry_for or stopping:
                    raise ServiceError(
                        f"{self.kind} field: no answer after {attempt} attempts in "
                        f"{waited:.1f} s: {short(exc)}"
                    ) from None
                time.sleep(min(0.05 * 2 ** min(attempt, 4), 0.5))
                continue
            if attempt and self._on_event is not None:
                self._on_event(
                    {"type": "field_recovered", "kind": self.kind, "t": t, "attempts": attempt + 1,
                     "waited_s": round(time.monotonic() - t0, 3)}
                )  # fmt: skip
            return data

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        return self.sample_async(points, t)()

    def _sample_key(self) -> str:
        if self._lane == "physics":
            return self._keys.field_physics(self.kind)
        return self._keys.field_sample(self.kind)

    def _decode_sample(self, data: bytes, n: int) -> dict[str, np.ndarray]:
        meta, arrays = decode_arrays(data)
        if meta.get("kind") != self.kind or int(meta.get("n", -1)) != n:
            raise ServiceError(
                f"reply for {short(meta.get('kind'), 40)!r} with {short(meta.get('n'), 20)} "
                "points does not match the query"
            )
        return arrays

    def sample_async(self, points: np.ndarray, t: float):
        """Send the query now; the returned callable waits for the reply and decodes it.  The
        physics sends its queries for every field kind before waiting for any, so one field
        step costs one round trip, not one per kind.  A query left unanswered (service
        restarting or hung) is asked again, synchronously, under ``retry_for``."""
        pts = check_points(points, max_points=MAX_QUERY_POINTS)
        key = self._sample_key()
        payload = encode_arrays({"points": pts}, {"t": float(t)})
        if self._querier is None:  # declared once: a repeated query needs no new route
            self._querier = self._session.declare_querier(key, timeout=self._timeout)
        handler = self._querier.get(payload=payload)

        def result() -> dict[str, np.ndarray]:
            try:
                data = _reply_payload(list(handler), key, self._timeout)
            except _UnansweredError as exc:
                if self._retry_for <= 0:
                    raise
                data = self._ask(key, payload, float(t), failed=exc)  # counts, reports
            return self._decode_sample(data, pts.shape[0])

        return result

    def wait_ready(self, timeout: float = 10.0) -> FieldInfo:
        """Poll ``info`` until the queryable answers (a new declaration takes a moment to
        reach this session), or raise ``ServiceError`` (at once when ``should_stop``)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                return self.info()
            except ServiceError:
                stopping = self._should_stop is not None and self._should_stop()
                if stopping or time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def info(self) -> FieldInfo:
        if self._info is None:
            d = decode_json(self._get(self._keys.field_info(self.kind), b""))
            d.pop("v", None)
            self._info = FieldInfo.from_dict(d)
        return self._info

    def grid(self, **meta: Any) -> dict[str, np.ndarray]:
        return decode_arrays(self._get(self._keys.field_grid(self.kind), encode_json(meta)))[1]
