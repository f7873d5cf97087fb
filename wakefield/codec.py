"""Binary codec for bulk arrays, and JSON for control messages.

Array message layout (protocol version 1, all little-endian)::

    offset  size  what
    0       4     magic b"WKFA"
    4       1     protocol version (1)
    5       3     reserved, zero
    8       4     header length H (uint32)
    12      H     header: UTF-8 JSON {"meta": {...}, "arrays": [{"name", "dtype", "shape"}, ...]}
    12+H    ...   the arrays' bytes in header order, each padded to a multiple of 8 bytes

Only the dtypes in ``DTYPES`` travel.  Anything that does not decode exactly raises
:class:`wakefield.errors.ProtocolError`; a reader never trusts a size it has not checked.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np

from wakefield.errors import ProtocolError

MAGIC = b"WKFA"
VERSION = 1
_PREFIX = struct.Struct("<4sB3xI")
MAX_MESSAGE_BYTES = 64 * 1024 * 1024  # 64 MiB: a million points of (3,) float64 plus headroom
MAX_HEADER_BYTES = 64 * 1024
MAX_ARRAYS = 64
DTYPES = {"<f8", "<f4", "<i8", "<i4", "<u4", "|u1", "|b1"}
_NP_DTYPES = {s: np.dtype(s) for s in DTYPES}


def _wire_dtype(a: np.ndarray) -> np.dtype:
    dt = a.dtype.newbyteorder("<") if a.dtype.byteorder not in ("|", "<") else a.dtype
    if dt.kind == "b":
        dt = np.dtype("|b1")
    if dt.str not in DTYPES:
        raise ProtocolError(f"dtype {a.dtype} cannot travel; use one of {sorted(DTYPES)}")
    return dt


def encode_arrays(arrays: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> bytes:
    """Encode named arrays and a JSON-able ``meta`` dict into one message."""
    if len(arrays) > MAX_ARRAYS:
        raise ProtocolError(f"too many arrays: {len(arrays)} > {MAX_ARRAYS}")
    descr = []
    blobs = []
    for name, value in arrays.items():
        a = np.asarray(value)
        dt = _wire_dtype(a)
        a = np.asarray(a, dtype=dt, order="C")  # keeps 0-d arrays 0-d
        descr.append({"name": str(name), "dtype": dt.str, "shape": list(a.shape)})
        raw = a.tobytes()
        blobs.append(raw + b"\0" * (-len(raw) % 8))
    header = json.dumps(
        {"meta": dict(meta or {}), "arrays": descr}, allow_nan=False, separators=(",", ":")
    ).encode()
    if len(header) > MAX_HEADER_BYTES:
        raise ProtocolError(f"header too large: {len(header)} bytes")
    msg = _PREFIX.pack(MAGIC, VERSION, len(header)) + header + b"".join(blobs)
    if len(msg) > MAX_MESSAGE_BYTES:
        raise ProtocolError(f"message too large: {len(msg)} > {MAX_MESSAGE_BYTES} bytes")
    return msg


def decode_arrays(
    buf: bytes | bytearray | memoryview, *, max_bytes: int = MAX_MESSAGE_BYTES
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Decode a message made by :func:`encode_arrays` into ``(meta, arrays)``."""
    mv = memoryview(buf)
    n = mv.nbytes
    if n > max_bytes:
        raise ProtocolError(f"message too large: {n} > {max_bytes} bytes")
    if n < _PREFIX.size:
        raise ProtocolError(f"message too short: {n} bytes")
    magic, version, hlen = _PREFIX.unpack_from(mv, 0)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic {bytes(magic)!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise ProtocolError(f"unsupported protocol version {version}, expected {VERSION}")
    if hlen > MAX_HEADER_BYTES or _PREFIX.size + hlen > n:
        raise ProtocolError(f"header length {hlen} does not fit a {n}-byte message")
    try:
        header = json.loads(bytes(mv[_PREFIX.size : _PREFIX.size + hlen]).decode("utf-8"))
        meta = header["meta"]
        descr = header["arrays"]
        if not isinstance(meta, dict) or not isinstance(descr, list):
            raise TypeError("meta must be an object and arrays a list")
    except (ValueError, KeyError, TypeError) as exc:
        raise ProtocolError(f"bad header: {exc}") from exc
    if len(descr) > MAX_ARRAYS:
        raise ProtocolError(f"too many arrays: {len(descr)} > {MAX_ARRAYS}")
    off = _PREFIX.size + hlen
    arrays: dict[str, np.ndarray] = {}
    for d in descr:
        try:
            name, dts, shape = str(d["name"]), str(d["dtype"]), [int(s) for s in d["shape"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ProtocolError(f"bad array description {d!r}") from exc
        if dts not in DTYPES:
            raise ProtocolError(f"array {name!r}: dtype {dts} not allowed")
        if any(s < 0 for s in shape) or len(shape) > 8:
            raise ProtocolError(f"array {name!r}: bad shape {shape}")
        dt = _NP_DTYPES[dts]
        count = math.prod(shape)
        size = count * dt.itemsize
        if size > n or off + size > n:
            raise ProtocolError(f"array {name!r}: {size} bytes do not fit the message")
        arrays[name] = (
            np.frombuffer(mv, dtype=dt, count=count, offset=off).reshape(tuple(shape)).copy()
        )
        off += size + (-size % 8)
    if off != n:
        raise ProtocolError(f"message has {n - off} trailing bytes")
    return meta, arrays


def encode_json(obj: Any) -> bytes:
    """Encode a control message (JSON, UTF-8)."""
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()


def decode_json(buf: bytes | bytearray | memoryview, *, max_bytes: int = 1 << 20) -> Any:
    """Decode a control message, raising ``ProtocolError`` on anything malformed."""
    b = bytes(buf)
    if len(b) > max_bytes:
        raise ProtocolError(f"control message too large: {len(b)} > {max_bytes} bytes")
    try:
        return json.loads(b.decode("utf-8")) if b else {}
    except (UnicodeDecodeError, ValueError) as exc:
        raise ProtocolError(f"malformed JSON control message: {exc}") from exc
