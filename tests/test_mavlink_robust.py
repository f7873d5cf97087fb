"""Robustness and safety of the gateway: garbage on the wire, MAVLink 2 signing."""

from __future__ import annotations

import random
import socket
import struct
import time

from gateways.mavlink import (
    mavlink,
    mavutil,  # MAVLink 2 selected before mavutil loads
)
from gateways.mavlink.gateway import Gateway
from gateways.mavlink.vehicle import VehicleConfig

try:
    from test_mavlink_helpers import FakePhysics, KinematicBoat
except ImportError:  # tests/ as a package
    from tests.test_mavlink_helpers import FakePhysics, KinematicBoat


M = mavlink


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def frame_v2(msgid: int, payload: bytes, sysid: int = 255, seq: int = 0) -> bytes:
    """A MAVLink 2 frame with a correct CRC around an arbitrary payload (fuzzing valid framing)."""
    hdr = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq & 0xFF, sysid, 190, msgid & 0xFFFF, msgid >> 16
    )
    crc = M.x25crc(hdr[1:] + payload)
    crc.accumulate(bytes([M.mavlink_map[msgid].crc_extra]))
    return hdr + payload + struct.pack("<H", crc.crc)


class Rig:
    def __init__(self, **cfg) -> None:
        self.port = free_udp_port()
        self.gcs = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{self.port}", source_system=255, source_component=190
        )
        vc = VehicleConfig("b1", sysid=1, gcs_port=self.port, **cfg)
        self.gw = Gateway([vc], publish=lambda b, c: self.fake.command(b, c))
        self.fake = FakePhysics([KinematicBoat("b1")], self.gw.on_state, speedup=5.0)
        self.veh = self.gw.vehicles["b1"]
        self.gw.start()
        self.fake.start()

    def wait(self, typ: str, cond=lambda m: True, timeout: float = 3.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.gcs.recv_match(type=typ, blocking=True, timeout=0.1)
            if m is not None and cond(m):
                return m
        return None

    def arm(self, timeout: float = 2.0):
        self.gcs.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = self.wait("COMMAND_ACK", lambda m: m.command == 400, timeout)
        return None if ack is None else ack.result

    def close(self) -> None:
        self.fake.stop()
        self.gw.stop()
        self.gcs.close()


def test_ten_thousand_bad_datagrams_do_not_stop_the_gateway():
    rig = Rig(failsafe_timeout=0.0)
    try:
        assert rig.wait("HEARTBEAT") is not None
        rng = random.Random(7)
        good = frame_v2(M.MAVLINK_MSG_ID_HEARTBEAT, bytes(9))
        ids = [i for i in M.mavlink_map if i < 1 << 16]
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent = 0
        for i in range(10_000):
            kind = i % 4
            if kind == 0:  # random bytes
                d = rng.randbytes(rng.randint(0, 300))
            elif kind == 1:  # truncated valid frames
                d = good[: rng.randint(0, len(good) - 1)]
            elif kind == 2:  # valid framing and CRC, random payload of any message type
                mid = rng.choice(ids)
                n = rng.randint(1, max(1, M.mavlink_map[mid].unpacker.size))
                d = frame_v2(mid, rng.randbytes(n), seq=i)
            else:  # frames with a broken CRC, or several glued with garbage
                d = bytearray(frame_v2(rng.choice(ids), rng.randbytes(rng.randint(1, 40))))
                d[-1] ^= 0x5A
                d = bytes(d) + rng.randbytes(rng.randint(0, 20)) + good
            out.sendto(d, ("127.0.0.1", rig.veh.port))
            sent += 1
            if i % 200 == 199:
                time.sleep(0.005)  # let the loop drain its socket (loopback drops on overflow)
        out.close()
        assert sent == 10_000
        assert rig.gw._thread.is_alive()
        time.sleep(0.3)
        # Still alive: heartbeats keep coming and commands are answered.
        rig.gcs.recv_match(blocking=False)
        assert rig.wait("HEARTBEAT", timeout=3.0) is not None
        assert rig.arm() == M.MAV_RESULT_ACCEPTED
        st = rig.veh.stats
        assert st["bad"] > 2000  # most of the junk was seen and dropped
    finally:
        rig.close()


def test_signing_rejects_unsigned_commands():
    key = bytes(range(32))
    rig = Rig(signing_key=key)
    try:
        hb = rig.wait("HEARTBEAT")
        # The vehicle signs what it sends (incompat flag MAVLINK_IFLAG_SIGNED).
        assert hb is not None and hb.get_header().incompat_flags & M.MAVLINK_IFLAG_SIGNED
        # Unsigned arm: dropped, no ACK, still disarmed.
        assert rig.arm(timeout=1.0) is None
        assert not rig.veh.ap.armed and rig.veh.mav.signing.reject_count >= 1
        # Wrong key: also dropped.
        rig.gcs.setup_signing(bytes(32), sign_outgoing=True)
        assert rig.arm(timeout=1.0) is None and not rig.veh.ap.armed
        # Right key: accepted.
        rig.gcs.setup_signing(key, sign_outgoing=True)
        assert rig.arm() == M.MAV_RESULT_ACCEPTED and rig.veh.ap.armed
    finally:
        rig.close()
