"""The ROS 2 gateway's wire format against rmw_zenoh's design document, ROS-generated type hashes
and an independent implementation (zenoh-ros2-sdk); conversions; a fuzzed subscription."""

from __future__ import annotations

import math
import random
import struct
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from zenoh_ros2_sdk.attachment import Attachment as SdkAttachment
from zenoh_ros2_sdk.qos import QosDurability, QosProfile, QosReliability

from gateways.ros2 import convert, rmw
from tests.test_ros2_helpers import ROS_MSGS, sdk_type_hash
from wakefield.config.boat import load_boat
from wakefield.state import BoatState

REPO = Path(__file__).resolve().parents[1]
STORE = rmw.typestore("jazzy")

# rmw_zenoh docs/design.md (the Jazzy-era document), "Topic and Service name mapping"
DESIGN_STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
# rosidl_generator_c's nav_msgs__msg__Odometry__TYPE_HASH (odometry__struct.h, as generated for a
# distro with type hashes, e.g. in micro-ROS/micro_ros_arduino), the value `ros2 topic info -v`
# prints for /odom on Jazzy
ROSIDL_ODOMETRY_HASH = "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"

GATEWAY_TYPES = [
    "rosgraph_msgs/msg/Clock", "tf2_msgs/msg/TFMessage", "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/NavSatFix", "geometry_msgs/msg/Vector3Stamped", "sensor_msgs/msg/Imu",
    "sensor_msgs/msg/LaserScan", "std_msgs/msg/Float64", "geometry_msgs/msg/Twist",
]  # fmt: skip


def test_type_hashes_are_the_ros_ones():
    assert rmw.RosType.of(STORE, "std_msgs/msg/String").hash == DESIGN_STRING_HASH
    assert rmw.RosType.of(STORE, "nav_msgs/msg/Odometry").hash == ROSIDL_ODOMETRY_HASH
    kilted = rmw.typestore("kilted")
    for t in ["std_msgs/msg/String", *GATEWAY_TYPES]:
        h = rmw.RosType.of(STORE, t).hash
        # the same RIHS01 computed by the SDK from the ROS .msg files themselves
        assert h == sdk_type_hash(t), t
        assert h == rmw.RosType.of(kilted, t).hash, t  # these types did not change in Kilted
    assert set(GATEWAY_TYPES) <= set(ROS_MSGS)


def test_key_expressions_and_tokens_reproduce_the_design_document():
    s = rmw.RosType.of(STORE, "std_msgs/msg/String")
    assert s.dds_name == "std_msgs::msg::dds_::String_"
    assert rmw.topic_keyexpr(0, "/chatter", s) == (
        "0/chatter/std_msgs::msg::dds_::String_/" + DESIGN_STRING_HASH
    )
    assert rmw.topic_keyexpr(0, "/robot1/chatter", s) == (
        "0/robot1/chatter/std_msgs::msg::dds_::String_/" + DESIGN_STRING_HASH
    )
    listener = rmw.NodeInfo(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "/", "listener")
    node = rmw.node_token(listener)
    assert node == "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
    assert rmw.endpoint_token(listener, 10, "MS", "/chatter", s, rmw.Qos(depth=10)) == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/"
        f"std_msgs::msg::dds_::String_/{DESIGN_STRING_HASH}/::,10:,:,:,,"
    )
    talker = rmw.NodeInfo(2, "8b20917502ee955ac4476e0266340d5c", 0, "/", "talker")
    assert rmw.endpoint_token(talker, 10, "MP", "/chatter", s, rmw.Qos(depth=7)) == (
        "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/"
        f"std_msgs::msg::dds_::String_/{DESIGN_STRING_HASH}/::,7:,:,:,,"
    )


def test_qos_encoding_decodes_in_the_sdk():
    assert rmw.DEFAULT_QOS.keyexpr() == "::,:,:,:,,"  # rmw_zenoh's defaults: all fields empty
    tl = rmw.Qos(durability=rmw.TRANSIENT_LOCAL, depth=1).keyexpr()
    assert tl == ":1:,1:,:,:,,"
    q = QosProfile.decode(tl)
    assert q.durability == QosDurability.TRANSIENT_LOCAL and q.history_depth == 1
    q = QosProfile.decode(rmw.Qos(reliability=rmw.BEST_EFFORT, depth=5).keyexpr())
    assert q.reliability == QosReliability.BEST_EFFORT and q.history_depth == 5


def test_attachment_layout_against_the_sdk():
    gid = bytes(range(16))
    raw = rmw.Attachment(7, 1_700_000_000_123_456_789, gid).encode()
    # design document: int64 LE sequence number, int64 LE ns timestamp, 1-byte GID length, GID
    assert raw == struct.pack("<qqB", 7, 1_700_000_000_123_456_789, 16) + gid and len(raw) == 33
    sdk = SdkAttachment.from_bytes(raw)
    assert (sdk.sequence_id, sdk.timestamp_ns, sdk.gid) == (7, 1_700_000_000_123_456_789, gid)
    back = rmw.Attachment.decode(SdkAttachment(3, 42, gid).to_bytes())
    assert (back.sequence_number, back.source_timestamp, back.gid) == (3, 42, gid)
    for bad in (raw[:-1], raw + b"\0", raw[:16] + b"\x08" + gid[:8], b""):
        with pytest.raises(ValueError):
            rmw.Attachment.decode(bad)


def test_gid_is_rmw_zenohs_xxh3_of_the_liveliness_token():
    """rmw_zenoh: gid = XXH3-128 (seed 0) of the liveliness key expression, low 64 bits then
    high 64, each little-endian.  XXH3-128 of an empty input is 0x99aa06d3014798d8_6001c324468d497f
    (high, low: xxHash's published test value), so its GID is the low half's bytes reversed,
    then the high half's."""
    assert rmw.entity_gid("") == bytes.fromhex("7f498d4624c30160d8984701d306aa99")
    token = (
        "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/11/MP/%/%/wakefield/%lutra%odom/"
        "nav_msgs::msg::dds_::Odometry_/RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2e"
        "da2766dfec6e0/::,10:,:,:,,"
    )
    gid = rmw.entity_gid(token)
    assert len(gid) == rmw.GID_SIZE == 16 and 128 < len(token) <= 240  # XXH3 mid-size path
    assert gid != rmw.entity_gid(token[:-1])


def test_names():
    assert rmw.check_name("/lutra/thrusters/left/thrust") == "/lutra/thrusters/left/thrust"
    for bad in ("lutra/odom", "/lutra/", "/a__b", "/1boat/odom", "/a-b"):
        with pytest.raises(ValueError):
            rmw.check_name(bad)
    assert rmw.ros_token("boat-1") == "boat_1" and rmw.ros_token("2nd") == "_2nd"


def test_command_mapping():
    diff = convert.thrust_maps(load_boat(REPO / "boats" / "differential.yaml"))["left"]
    # VRX's -1..1 onto the mixer's range: neutral 1500, +1 -> 1700, -1 -> 1300, linear
    assert [diff.pwm(x) for x in (0.0, 1.0, -1.0, 0.5, 3.0)] == [1500, 1700, 1300, 1600, 1700]
    fan = convert.thrust_maps(load_boat(REPO / "boats" / "airboat.yaml"))["fan"]
    assert (fan.pwm(1.0), fan.pwm(-1.0)) == (2000, 1500)  # the airboat's mixer has no reverse
    for x in (math.nan, math.inf):
        with pytest.raises(rmw.Rejected, match="not_finite"):
            diff.pwm(x)
    rud = convert.joint_maps(load_boat(REPO / "boats" / "rudder.yaml"))["rudder"]
    assert rud.angle(1.0) == pytest.approx(math.radians(35))
    tw = STORE.types["geometry_msgs/msg/Twist"]
    v3 = STORE.types["geometry_msgs/msg/Vector3"]
    scale = convert.TwistScale(speed=2.0, yaw_rate=0.5)
    assert scale.mix(tw(linear=v3(1.0, 0, 0), angular=v3(0, 0, -1.0))) == (0.5, -1.0)


def test_odometry_round_trip_and_frames():
    s = BoatState(
        boat="lutra", t=12.345678901, position=np.array([1.25, -3.5, -0.03]),
        quaternion=np.array([0.01, -0.02, 0.3, 0.9535]), rpy=np.zeros(3),
        nu=np.array([1.2, -0.1, 0.01, 0.02, -0.03, 0.4]), velocity_world=np.zeros(3),
    )  # fmt: skip
    m = convert.Messages(STORE)
    fr = convert.Frames("lutra")
    raw = bytes(STORE.serialize_cdr(m.odometry(s, fr), "nav_msgs/msg/Odometry"))
    assert raw[:4] == b"\x00\x01\x00\x00"  # CDR, little endian
    o = STORE.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
    assert o.header.stamp.sec * 10**9 + o.header.stamp.nanosec == 12_345_678_901
    assert (o.header.frame_id, o.child_frame_id) == ("lutra/odom", "lutra/base_link")
    p, q = o.pose.pose.position, o.pose.pose.orientation
    assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == [*s.position, *s.quaternion]
    tw = o.twist.twist
    lin, ang = tw.linear, tw.angular
    assert [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z] == list(s.nu)


class _Recorder:
    """Callbacks like the gateway's: a non-finite value is refused (``convert.finite``)."""

    def __init__(self) -> None:
        self.msgs: list = []
        self.rejected: list = []
        self.cond = threading.Condition()

    def on_msg(self, msg, att) -> None:
        convert.finite(msg.data)
        with self.cond:
            self.msgs.append((msg.data, att.sequence_number))
            self.cond.notify_all()

    def on_reject(self, topic, reason) -> None:
        with self.cond:
            self.rejected.append(reason)
            self.cond.notify_all()

    def wait(self, n: int, timeout: float = 5.0) -> None:
        end = time.monotonic() + timeout
        with self.cond:
            while len(self.msgs) + len(self.rejected) < n and time.monotonic() < end:
                self.cond.wait(0.05)


def _expected(payload: bytes) -> str | None:
    try:
        x = STORE.deserialize_cdr(payload, "std_msgs/msg/Float64").data
    except Exception:
        return "bad_cdr"
    return None if math.isfinite(x) else "not_finite"


def test_fuzzed_subscription_counts_and_survives(zenoh_pair):
    """Random and truncated payloads, wrong type hash, missing or broken attachments, NaN: each
    refused and counted with its reason; the valid samples around them still arrive."""
    server, client = zenoh_pair
    node = rmw.RosNode(server, store=STORE, name="fuzz")
    rec = _Recorder()
    topic = "/lutra/thrusters/left/thrust"
    sub = node.subscription(topic, "std_msgs/msg/Float64", rec.on_msg, on_reject=rec.on_reject)
    f64 = STORE.types["std_msgs/msg/Float64"]
    good = bytes(STORE.serialize_cdr(f64(data=0.25), "std_msgs/msg/Float64"))
    nan = bytes(STORE.serialize_cdr(f64(data=math.nan), "std_msgs/msg/Float64"))
    att = rmw.Attachment(1, time.time_ns(), bytes(16)).encode()
    wrong = sub.key.rsplit("/", 1)[0] + "/RIHS01_" + "0" * 64
    time.sleep(0.3)  # the subscription is known to the client
    rng = random.Random(17)
    cases: list[tuple[str, bytes, bytes | None, str | None]] = [(sub.key, good, att, None)]
    for _ in range(40):  # random bytes, a valid message cut short, or with bytes appended
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        payload = rng.choice([junk, good[: rng.randrange(len(good))], good + junk[:8] + b"xxxx"])
        cases.append((sub.key, payload, att, _expected(payload)))
    cases += [
        (sub.key, b"\x00\x02\x00\x00" + good[4:], att, "bad_cdr"),  # unknown encapsulation
        (wrong, good, att, "wrong_type"),
        (sub.key, good, None, "no_attachment"),
        (sub.key, good, att[:20], "bad_attachment"),
        (sub.key, nan, att, "not_finite"),
        (sub.key, good, att, None),
    ]
    verdicts = []
    for key, payload, a, _ in cases:
        before = (len(rec.msgs), len(rec.rejected))
        client.put(key, payload, attachment=a)
        rec.wait(sum(before) + 1)
        verdicts.append(rec.rejected[-1] if len(rec.rejected) > before[1] else None)
    assert len(rec.msgs) + len(rec.rejected) == len(cases)  # every sample seen exactly once
    assert verdicts == [c[3] for c in cases]
    assert sum(v == "bad_cdr" for v in verdicts) >= 30  # the fuzz did hit the decoder
    assert rec.msgs[0] == (0.25, 1) and rec.msgs[-1] == (0.25, 1)
    node.close()


def test_gateway_options_and_a_missing_router(tmp_path, monkeypatch):
    from gateways.ros2 import service
    from wakefield.config.scenario import load_scenario
    from wakefield.errors import ConfigError, ServiceError
    from wakefield.run import RunOptions, free_port, run_scenario

    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    assert service.options_from_kwargs().domain_id == 7
    assert service.options_from_kwargs(domain_id=3).domain_id == 3
    for bad in ({"domain_id": 300}, {"cmd_vel_speed": 0.0}, {"cmd_timeout": -1.0}):
        with pytest.raises(ConfigError):
            service.options_from_kwargs(**bad)
    monkeypatch.setenv("ROS_DOMAIN_ID", "x")
    with pytest.raises(ConfigError, match="ROS_DOMAIN_ID"):
        service.options_from_kwargs()
    monkeypatch.delenv("ROS_DOMAIN_ID")
    scen = tmp_path / "s.yaml"
    scen.write_text(f"name: s\nboats:\n  - id: b\n    boat: {REPO / 'boats' / 'box_test.yaml'}\n")
    nobody = f"tcp/127.0.0.1:{free_port()}"  # no router there
    with pytest.raises(ServiceError, match="no Zenoh router of the ROS 2 graph"):
        service.main(load_scenario(scen), zenoh_args={"listen": ["tcp/127.0.0.1:0"]},
                     ros_connect=[nobody], stop=threading.Event())  # fmt: skip
    with pytest.raises(ServiceError, match="--ros2 need the services"):
        run_scenario(RunOptions(scenario=scen, inproc=True, ros2=True, out=tmp_path / "o"))


def test_gateway_in_process_joints_cmd_vel_and_timeout(zenoh_pair, tmp_path):
    """The gateway on loopback sessions (no router): topic names per boat type, what each ROS
    command becomes on ``boats/<id>/cmd``, the command timeout and the stats queryable."""
    import json

    from gateways.ros2 import service
    from wakefield.config.scenario import load_scenario

    server, client = zenoh_pair
    boats = REPO / "boats"
    scen = tmp_path / "s.yaml"
    scen.write_text(
        "name: s\nworld: r2inproc\nboats:\n"
        f"  - {{id: air-1, boat: {boats / 'airboat.yaml'}}}\n"
        f"  - {{id: sail, boat: {boats / 'sailboat.yaml'}, start: {{x: 5}}}}\n"
    )
    # the timeout is wall-clock: 3 s, so that a loaded machine's pauses between two commands of
    # this test do not set a boat to neutral before the part that checks the timeout
    opts = service.options_from_kwargs(cmd_timeout=3.0, cmd_vel_speed=2.0)
    gw = service.Gateway(server, server, load_scenario(scen), opts).start()
    cmds: list = []
    sub = client.declare_subscriber(
        "wakefield/r2inproc/boats/*/cmd",
        lambda s: cmds.append((str(s.key_expr).split("/")[-2], json.loads(s.payload.to_bytes()))),
    )
    try:
        subs = {e.topic for e in gw.node.entities if isinstance(e, rmw.RosSubscription)}
        assert subs == {
            "/air_1/thrusters/fan/thrust", "/air_1/thrusters/fan/pos", "/air_1/cmd_vel",
            "/sail/joints/rudder/cmd", "/sail/joints/sail/cmd", "/sail/cmd_vel",
        }  # fmt: skip
        f64 = STORE.types["std_msgs/msg/Float64"]
        tw, v3 = STORE.types["geometry_msgs/msg/Twist"], STORE.types["geometry_msgs/msg/Vector3"]
        seq = iter(range(1, 100))

        def send(topic, type_name, msg):
            rtype = rmw.RosType.of(STORE, type_name)
            raw = bytes(STORE.serialize_cdr(msg, type_name))
            att = rmw.Attachment(next(seq), time.time_ns(), bytes(16)).encode()
            client.put(rmw.topic_keyexpr(0, topic, rtype), raw, attachment=att)
            n = len(cmds)
            end = time.monotonic() + 3
            while len(cmds) == n and time.monotonic() < end:
                time.sleep(0.01)
            return cmds[-1]

        time.sleep(0.3)
        assert send("/air_1/thrusters/fan/pos", "std_msgs/msg/Float64", f64(data=2.0)) == (
            "air-1", {"v": 1, "actuators": {"fan_azimuth": math.radians(45)}, "source": "ros2",
                      "mode": "ros2"},
        )  # clipped to the joint's limit  # fmt: skip
        boat, cmd = send("/air_1/thrusters/fan/thrust", "std_msgs/msg/Float64", f64(data=0.5))
        assert cmd["actuators"] == {"fan_azimuth": math.radians(45), "fan": 1750.0}  # accumulates
        boat, cmd = send("/sail/cmd_vel", "geometry_msgs/msg/Twist",
                         tw(linear=v3(1.0, 0, 0), angular=v3(0, 0, 3.0)))  # fmt: skip
        assert (boat, cmd["throttle"], cmd["steering"]) == ("sail", 0.5, 1.0)
        time.sleep(3.5)  # > cmd_timeout: both boats are set to neutral
        neutral = {b: c for b, c in cmds[-2:]}
        assert neutral["sail"]["throttle"] == 0.0 and neutral["sail"]["steering"] == 0.0
        assert neutral["air-1"]["actuators"]["fan"] == 1500.0
        (reply,) = client.get("wakefield/r2inproc/ros2/stats", timeout=2)
        stats = json.loads(reply.ok.payload.to_bytes())
        assert stats["received"]["timeout"] == 2 and stats["rejected"] == {}
    finally:
        sub.undeclare()
        gw.close()
