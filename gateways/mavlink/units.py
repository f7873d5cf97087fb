"""SI <-> MAVLink wire units, in one place: 1e7 degrees, mm, cm, cm/s, centidegrees, mV, cA, ms/us.

Everything inside the gateway is SI (m, m/s, rad, V, A, s); every encoder and decoder converts
through these functions, which also clamp to the field's integer range and map non-finite values
to the field's "unknown" value where MAVLink defines one.
"""

from __future__ import annotations

import math

INT16_MAX, UINT16_MAX, INT32_MAX, UINT32_MAX = 32767, 65535, 2**31 - 1, 2**32 - 1
LAT_E7_MAX, LON_E7_MAX = 900_000_000, 1_800_000_000


def finite(*xs: float) -> bool:
    return all(math.isfinite(float(x)) for x in xs)


def _int(x: float, lo: int, hi: int, unknown: int) -> int:
    x = float(x)
    if not math.isfinite(x):
        return unknown
    return int(min(hi, max(lo, round(x))))


def deg_to_e7(deg: float) -> int:
    """Degrees -> int32 1e7 degrees (lat/lon on the wire)."""
    return _int(deg * 1e7, -INT32_MAX, INT32_MAX, 0)


def e7_to_deg(e7: float) -> float:
    return float(e7) / 1e7


def valid_lat_e7(e7: float) -> bool:
    """ArduPilot's ``check_lat``: |lat| <= 90 deg (and a number)."""
    return finite(e7) and abs(float(e7)) <= LAT_E7_MAX


def valid_lon_e7(e7: float) -> bool:
    """ArduPilot's ``check_lng``: |lon| <= 180 deg (and a number)."""
    return finite(e7) and abs(float(e7)) <= LON_E7_MAX


def m_to_mm(m: float) -> int:
    return _int(m * 1000.0, -INT32_MAX, INT32_MAX, 0)


def ms_to_cms(v: float) -> int:
    """m/s -> int16 cm/s."""
    return _int(v * 100.0, -INT16_MAX, INT16_MAX, 0)


def ms_to_cms_u16(v: float) -> int:
    """m/s -> uint16 cm/s (UINT16_MAX: unknown)."""
    return _int(v * 100.0, 0, UINT16_MAX - 1, UINT16_MAX)


def rad_to_cdeg(rad: float) -> int:
    """rad -> centidegrees 0..35999 (a heading)."""
    if not finite(rad):
        return UINT16_MAX
    return int(round(math.degrees(rad) * 100.0)) % 36000


def deg_to_cdeg_heading(deg: float) -> int:
    if not finite(deg):
        return UINT16_MAX
    return int(round(deg * 100.0)) % 36000


def v_to_mv(v: float) -> int:
    """V -> uint16 mV (UINT16_MAX: unknown)."""
    return _int(v * 1000.0, 0, UINT16_MAX - 1, UINT16_MAX)


def a_to_ca(a: float | None) -> int:
    """A -> int16 cA (-1: not measured)."""
    return -1 if a is None else _int(a * 100.0, -INT16_MAX, INT16_MAX, -1)


def mah(x: float | None) -> int:
    """mAh -> int32 (-1: not measured)."""
    return -1 if x is None else _int(x, 0, INT32_MAX, -1)


def percent(x: float | None) -> int:
    """0..100 % -> int8 (-1: unknown)."""
    return -1 if x is None else _int(x, 0, 100, -1)


def s_to_ms32(t: float) -> int:
    """Seconds -> uint32 milliseconds (time_boot_ms), whole milliseconds of the time rounded to
    the microsecond (a step time such as 0.001 k is k ms, not k - 1 from its binary error)."""
    return (s_to_us(t) // 1000) & UINT32_MAX


def s_to_us(t: float) -> int:
    """Seconds -> microseconds, to the nearest microsecond."""
    return int(round(max(0.0, float(t)) * 1e6)) if finite(t) else 0


def s_to_ns(t: float) -> int:
    return int(max(0.0, float(t)) * 1e9) if finite(t) else 0
