"""The binary array codec and JSON control messages: round trips and every malformed input."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from wakefield.codec import (
    MAX_MESSAGE_BYTES,
    decode_arrays,
    decode_json,
    encode_arrays,
    encode_json,
)
from wakefield.errors import ProtocolError


def test_round_trip_preserves_values_dtypes_and_shapes():
    rng = np.random.default_rng(1)
    arrays = {
        "points": rng.normal(size=(17, 3)),
        "depth": rng.normal(size=17).astype(np.float32),
        "inside": rng.random(17) > 0.5,
        "index": np.arange(5, dtype=np.int32),
        "scalar": np.float64(3.5),
        "empty": np.zeros((0, 3)),
    }
    meta, out = decode_arrays(encode_arrays(arrays, {"t": 1.25, "kind": "water"}))
    assert meta == {"t": 1.25, "kind": "water"}
    assert set(out) == set(arrays)
    for k, v in arrays.items():
        v = np.asarray(v)
        assert out[k].shape == v.shape
        assert out[k].dtype.kind == v.dtype.kind
        np.testing.assert_array_equal(out[k], v)


def test_big_endian_input_travels_little_endian():
    a = np.arange(4, dtype=">f8")
    _, out = decode_arrays(encode_arrays({"a": a}))
    assert out["a"].dtype == np.dtype("<f8")
    np.testing.assert_array_equal(out["a"], [0, 1, 2, 3])


def test_unsupported_dtype_is_refused():
    with pytest.raises(ProtocolError, match="dtype"):
        encode_arrays({"c": np.zeros(3, dtype=complex)})


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda b: b[:5], "too short"),
        (lambda b: b"XXXX" + b[4:], "magic"),
        (lambda b: b[:4] + b"\x09" + b[5:], "version"),
        (lambda b: b[:8] + struct.pack("<I", 10**6) + b[12:], "header length"),
        (lambda b: b[:-8], "do not fit|trailing"),
        (lambda b: b + b"\0" * 8, "trailing"),
        (lambda b: b[:12] + b"{" * (len(b) - 12), "header"),
    ],
)
def test_malformed_messages_raise_protocol_error(mutate, match):
    good = encode_arrays({"points": np.zeros((4, 3))}, {"t": 0.0})
    with pytest.raises(ProtocolError, match=match):
        decode_arrays(mutate(good))


def test_forged_shape_cannot_read_past_the_buffer():
    good = bytearray(encode_arrays({"points": np.zeros((4, 3))}))
    forged = bytes(good).replace(b'"shape":[4,3]', b'"shape":[400000000,3]')
    assert forged != bytes(good)
    with pytest.raises(ProtocolError):
        decode_arrays(forged)


def test_oversized_message_is_refused_before_parsing():
    with pytest.raises(ProtocolError, match="too large"):
        decode_arrays(b"\0" * 1024, max_bytes=512)
    assert MAX_MESSAGE_BYTES >= 3 * 8 * 1_000_000  # a million points must fit


def test_random_bytes_never_raise_anything_but_protocol_error():
    rng = np.random.default_rng(7)
    good = encode_arrays({"points": np.ones((3, 3))}, {"t": 2.0})
    for _ in range(2000):
        n = int(rng.integers(0, len(good) + 16))
        buf = bytearray(good[:n]) if rng.random() < 0.5 else bytearray(rng.bytes(n))
        if buf and rng.random() < 0.5:
            buf[int(rng.integers(0, len(buf)))] ^= 0xFF
        try:
            decode_arrays(bytes(buf))
        except ProtocolError:
            pass


def test_json_control_messages():
    assert decode_json(encode_json({"steps": 3})) == {"steps": 3}
    assert decode_json(b"") == {}
    with pytest.raises(ProtocolError):
        decode_json(b"{not json")
    with pytest.raises(ProtocolError):
        decode_json(b"\xff\xfe")
    with pytest.raises(ProtocolError, match="too large"):
        decode_json(b"[" * 100, max_bytes=10)
