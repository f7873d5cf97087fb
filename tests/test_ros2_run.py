"""``wakefield run SCENARIO --ros2`` on a Zenoh router, seen and driven by an independent ROS 2
client (zenoh-ros2-sdk, which implements rmw_zenoh's format on its own).

One run.  The client subscribes to odom, fix, imu, scan, clock and tf_static and lists the
graph; a raw Zenoh session checks key expressions, attachments and liveliness tokens and sends
malformed samples; the client then drives the boat with full thrust and with cmd_vel.  A
Wakefield peer joined through the gateway's own listener records the physics' states and
readings, so every ROS field is compared with what Wakefield published.  No ROS 2 install.
"""

from __future__ import annotations

import json
import math
import re
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh
from zenoh_ros2_sdk import ROS2Publisher, ROS2Subscriber, ZenohSession
from zenoh_ros2_sdk.attachment import Attachment as SdkAttachment
from zenoh_ros2_sdk.discovery import get_topic_info, get_topic_names_and_types
from zenoh_ros2_sdk.qos import QosDurability, QosProfile

from gateways.ros2.convert import stamp_ns
from tests.test_ros2_helpers import sdk_registry
from wakefield.config.boat import load_boat
from wakefield.run import free_port
from wakefield.transport import open_session, zenoh_config

REPO = Path(__file__).resolve().parents[1]
BOAT = REPO / "boats" / "differential.yaml"
WORLD = f"ros2run{int(time.time() * 1000) % 100000}"
ODOM_HASH = "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"  # rosidl
FLOAT64 = "std_msgs::msg::dds_::Float64_"
FLOAT64_HASH = "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
# Lutra Prop at PWM 1700 on both propellers: quadratic surge drag, U = sqrt(T / X_uu) =
# sqrt(22.54 N / 11.33 N s^2/m^2) = 1.4105 m/s (seed Table 2/3; measured 1.41 m/s).
U_TERMINAL = math.sqrt(22.54 / 11.33)
REALTIME = 3.0


class Log:
    """Thread-safe lists of what the callbacks saw."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.data: dict[str, list] = {}

    def add(self, name: str, item) -> None:
        with self.lock:
            self.data.setdefault(name, []).append(item)

    def get(self, name: str) -> list:
        with self.lock:
            return list(self.data.get(name, []))

    def cb(self, name: str):
        return lambda item: self.add(name, item)


def wait_for(cond, timeout: float, what: str, proc: subprocess.Popen | None = None) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"wakefield run exited ({proc.returncode}) waiting for {what}")
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def ns_of(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def since(msgs: list, ns0: int) -> list:
    """The messages stamped at or after ``ns0`` (once the Wakefield peer was listening too)."""
    return [m for m in msgs if ns_of(m.header.stamp) >= ns0]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """Start router + run, do everything the client does, stop the run; return what was seen."""
    tmp = tmp_path_factory.mktemp("ros2run")
    scen = tmp / "scenario.yaml"
    scen.write_text(
        f"name: ros2-run\nworld: {WORLD}\nduration: 300.0\n"
        "physics: {dt: 0.002, field_rate_hz: 20, publish_rate_hz: 20}\n"
        # a pillar 8 m to port of the track, in the laser's view, never in the way
        "obstacles:\n  - {name: pillar, type: cylinder, position: [20, 8, 0], radius: 0.5}\n"
        f"boats:\n  - id: lutra\n    boat: {BOAT}\n"
        "    controller: {type: constant, actuators: {left: 1500, right: 1500}}\n"
    )
    r_port = free_port()
    router_ep = f"tcp/127.0.0.1:{r_port}"
    router = subprocess.Popen(
        [sys.executable, str(REPO / "deploy" / "zenoh_router.py"), "--listen", router_ep],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    lines = [router.stdout.readline()]
    while lines[-1] and "ready" not in lines[-1] and len(lines) < 20:  # warnings may come first
        lines.append(router.stdout.readline())
    assert "ready" in lines[-1], f"the Zenoh router did not start: {''.join(lines)[-800:]}"
    out = tmp / "out"
    ros2_args = f"--ros-connect {router_ep}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "wakefield", "run", str(scen), "--ros2", "--ros2-args", ros2_args,
         "--realtime", str(REALTIME), "--out", str(out), "--no-plots", "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO,
        # SIGINT stops it, as from a terminal, whatever started this test (a background job
        # inherits SIGINT ignored, and the run would not stop)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    seen: dict = {"out": out}
    ros, wk = Log(), Log()
    sdk_objs: list = []
    raw = peer = None
    try:
        sdk_registry()  # message definitions from the ROS .msg files, never GitHub
        for topic, typ in [
            ("/clock", "rosgraph_msgs/msg/Clock"), ("/lutra/odom", "nav_msgs/msg/Odometry"),
            ("/tf", "tf2_msgs/msg/TFMessage"),
            ("/lutra/sensors/gps/fix", "sensor_msgs/msg/NavSatFix"),
            ("/lutra/sensors/gps/fix_velocity", "geometry_msgs/msg/Vector3Stamped"),
            ("/lutra/sensors/imu/data", "sensor_msgs/msg/Imu"),
            ("/lutra/sensors/laser/scan", "sensor_msgs/msg/LaserScan"),
        ]:  # fmt: skip
            sdk_objs.append(ROS2Subscriber(topic, typ, ros.cb(topic), router_port=r_port))
        wait_for(lambda: len(ros.get("/clock")) >= 3, 90, "/clock on the ROS side", proc)

        # the Wakefield side, as a client of the run's hub with the run's own login
        client_conf = out / "logs" / "zenoh-client.json5"
        wait_for(client_conf.exists, 30, "the run's client config", proc)
        peer = open_session(zenoh_config(config_file=str(client_conf)))
        pre = f"wakefield/{WORLD}"

        def record(sample) -> None:  # states, clock and readings under the last key chunk
            wk.add(str(sample.key_expr).rsplit("/", 1)[1], json.loads(sample.payload.to_bytes()))

        subs = [
            peer.declare_subscriber(f"{pre}/boats/lutra/state", record),
            peer.declare_subscriber(f"{pre}/clock", record),
            peer.declare_subscriber(f"{pre}/boats/lutra/sensors/*", record),
        ]
        wait_for(lambda: len(wk.get("state")) >= 5, 30, "states on the Wakefield side", proc)

        # late joiner on /tf_static: gets the cached message (transient local)
        sdk_objs.append(ROS2Subscriber(
            "/tf_static", "tf2_msgs/msg/TFMessage", ros.cb("/tf_static"), router_port=r_port,
            qos=QosProfile(durability=QosDurability.TRANSIENT_LOCAL, history_depth=1),
        ))  # fmt: skip

        # a raw Zenoh session on the router: samples, tokens, and the malformed inputs
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([router_ep]))
        raw = zenoh.open(conf)
        raw_odom = raw.declare_subscriber("0/lutra/odom/*/*", ros.cb("raw_odom"))
        time.sleep(1.0)
        raw_odom.undeclare()
        replies = raw.liveliness().get("@ros2_lv/0/**", timeout=2)
        seen["tokens"] = [str(r.ok.key_expr) for r in replies if r.ok]
        seen["topics"] = dict(get_topic_names_and_types(router_port=r_port, timeout=1.0))
        seen["odom_info"] = get_topic_info(
            "/lutra/odom", router_port=r_port, timeout=1.0, verbose=True
        )

        # fuzz: each of these would be full thrust if it were accepted
        thrust_key = f"0/lutra/thrusters/left/thrust/{FLOAT64}/{FLOAT64_HASH}"
        one = b"\x00\x01\x00\x00" + struct.pack("<d", 1.0)  # a valid Float64 1.0
        att = SdkAttachment(1, time.time_ns(), bytes(range(16))).to_bytes()
        raw.put(thrust_key, b"\x00\x01\x00\x00\x00\x00", attachment=att)  # malformed CDR
        raw.put(thrust_key.replace(FLOAT64_HASH, "RIHS01_" + "ab" * 32), one, attachment=att)
        raw.put(thrust_key, one)  # no attachment
        raw.put(thrust_key, one, attachment=att[:9])  # truncated attachment
        left, right = (
            ROS2Publisher(f"/lutra/thrusters/{side}/thrust", "std_msgs/msg/Float64",
                          router_port=r_port)
            for side in ("left", "right")
        )  # fmt: skip
        twist = ROS2Publisher("/lutra/cmd_vel", "geometry_msgs/msg/Twist", router_port=r_port)
        sdk_objs += [left, right, twist]
        time.sleep(0.5)  # publishers matched
        left.publish(data=math.nan)
        t_fuzz = wk.get("state")[-1]["t"]
        wait_for(lambda: wk.get("state")[-1]["t"] > t_fuzz + 2.0, 20, "2 s after the fuzz", proc)
        seen["u_after_fuzz"] = max(abs(s["nu"][0]) for s in wk.get("state") if s["t"] > t_fuzz)

        # full thrust for 8 s of simulated time (about 9 time constants of the surge response)
        t0 = wk.get("state")[-1]["t"]
        sent = {"thrust": 0, "cmd_vel": 0}
        while wk.get("state")[-1]["t"] < t0 + 8.0 or sent["thrust"] < 50:
            left.publish(data=1.0)
            right.publish(data=1.0)
            sent["thrust"] += 1
            time.sleep(0.05)
            assert proc.poll() is None
        seen["odom_full_thrust"] = ros.get("/lutra/odom")[-1]
        # cmd_vel: turn to port on the spot (throttle 0, steering +0.5) for 4 s
        t1 = wk.get("state")[-1]["t"]
        v3 = ZenohSession.get_instance().store.types["geometry_msgs/msg/Vector3"]
        # at least 20 messages whatever the pace of the run (a loaded machine runs it slower or
        # faster than real time)
        while wk.get("state")[-1]["t"] < t1 + 4.0 or sent["cmd_vel"] < 20:
            twist.publish(linear=v3(x=0.0, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=0.5))
            sent["cmd_vel"] += 1
            time.sleep(0.05)
        seen["sent"] = sent
        seen["odom_turn"] = ros.get("/lutra/odom")[-1]
        time.sleep(1.6)  # > the gateway's 1 s command timeout: it sends neutral
        reply = list(peer.get(f"{pre}/ros2/stats", timeout=3))
        seen["stats"] = json.loads(reply[0].ok.payload.to_bytes())
        for s in subs:
            s.undeclare()
    finally:
        for o in sdk_objs:
            o.close()
        if ZenohSession._instance is not None:
            ZenohSession._instance.close()
        for s in (raw, peer):
            if s is not None:
                s.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)  # the run stops its children (the gateway prints stats)
        try:
            seen["run_output"] = proc.communicate(timeout=30)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
            tail = proc.communicate()[0][-3000:]
            logs = {p.name: p.read_text()[-1500:] for p in (out / "logs").glob("*.log")}
            raise AssertionError(
                f"the run did not stop within 30 s of SIGINT:\n{tail}\n{logs}"
            ) from None
        finally:
            if proc.poll() is None:
                proc.kill()
            router.terminate()
            router.wait(10)
    seen["ros"], seen["wk"] = ros, wk
    return seen


def pairable(msgs: list, table: dict, at_least: int) -> list:
    """The messages whose stamp the test's own subscriber also saw (a sample published
    drop-on-congestion may reach the gateway and not the test): nearly all of them, and enough."""
    got = [m for m in msgs if ns_of(m.header.stamp) in table]
    assert len(got) >= at_least and len(got) >= 0.9 * len(msgs), (len(got), len(msgs))
    return got


def test_every_field_is_the_published_wakefield_value(run):
    ros, wk = run["ros"], run["wk"]
    states = {stamp_ns(s["t"]): s for s in wk.get("state")}
    first = min(states)
    odoms = since(ros.get("/lutra/odom"), first)
    # states are published drop-on-congestion (the next supersedes them): every odom the test
    # can pair with a state it saw must match it exactly
    for o in pairable(odoms, states, 100):
        s = states[ns_of(o.header.stamp)]  # exact simulation time: the same integer nanoseconds
        assert (o.header.frame_id, o.child_frame_id) == ("lutra/odom", "lutra/base_link")
        p, q = o.pose.pose.position, o.pose.pose.orientation
        assert [p.x, p.y, p.z] == pytest.approx(s["position"], abs=1e-9)
        assert [q.x, q.y, q.z, q.w] == pytest.approx(s["quaternion"], abs=1e-12)
        tw = o.twist.twist
        got = [tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z]
        assert got == pytest.approx(s["nu"], abs=1e-12)
    tfs = [m.transforms for m in ros.get("/tf")]
    tfs = [t for (t,) in tfs if ns_of(t.header.stamp) >= first]
    tfs = pairable(tfs, states, 100)
    for t in tfs:
        s = states[ns_of(t.header.stamp)]
        assert (t.header.frame_id, t.child_frame_id) == ("lutra/odom", "lutra/base_link")
        v, q = t.transform.translation, t.transform.rotation
        assert [v.x, v.y, v.z] == pytest.approx(s["position"], abs=1e-9)
        assert [q.x, q.y, q.z, q.w] == pytest.approx(s["quaternion"], abs=1e-12)
    clocks = {stamp_ns(c["t"]) for c in wk.get("clock")}
    # within the span the test's own clock subscriber was listening (it is undeclared before
    # the ROS subscribers close, which may still hear a tick or two after it)
    ros_clock = [ns_of(c.clock) for c in ros.get("/clock")
                 if min(clocks) <= ns_of(c.clock) <= max(clocks)]  # fmt: skip
    assert len(ros_clock) >= 100 and set(ros_clock) <= clocks
    cfg = load_boat(BOAT).sensors
    fixes = {stamp_ns(r["t"]): r for r in wk.get(cfg.gnss.name)}
    ros_fix = pairable(since(ros.get("/lutra/sensors/gps/fix"), min(fixes)), fixes, 10)
    for f in ros_fix:
        r = fixes[ns_of(f.header.stamp)]
        assert (f.latitude, f.longitude, f.altitude) == (r["lat_deg"], r["lon_deg"], r["alt_m"])
        assert f.header.frame_id == "lutra/gps_link" and f.status.status == 0  # STATUS_FIX
        h2, v2 = cfg.gnss.horizontal_std**2, cfg.gnss.vertical_std**2
        assert list(f.position_covariance) == [h2, 0, 0, 0, h2, 0, 0, 0, v2]
    vels = pairable(since(ros.get("/lutra/sensors/gps/fix_velocity"), min(fixes)), fixes, 10)
    for v in vels:
        n, e, d = fixes[ns_of(v.header.stamp)]["vel_ned"]
        assert (v.vector.x, v.vector.y, v.vector.z) == (e, n, -d)  # NED -> ENU
    imus = {stamp_ns(r["t"]): r for r in wk.get(cfg.imu.name)}
    ros_imu = pairable(since(ros.get("/lutra/sensors/imu/data"), min(imus)), imus, 200)
    cov_a = cfg.imu.accel_noise_density**2 * cfg.imu.rate_hz
    for m in ros_imu:
        r = imus[ns_of(m.header.stamp)]
        a, w = m.linear_acceleration, m.angular_velocity
        assert [a.x, a.y, a.z] == r["accel"] and [w.x, w.y, w.z] == r["gyro"]
        assert m.orientation_covariance[0] == -1.0  # no orientation in the reading
        assert m.linear_acceleration_covariance[0] == pytest.approx(cov_a, rel=1e-12)
    scans = {stamp_ns(r["t"]): r for r in wk.get(cfg.laser.name)}
    ros_scan = pairable(since(ros.get("/lutra/sensors/laser/scan"), min(scans)), scans, 10)
    hits = 0
    for m in ros_scan:
        r = scans[ns_of(m.header.stamp)]
        assert len(m.ranges) == cfg.laser.n_rays
        for got, want in zip(m.ranges, r["ranges"], strict=True):
            if want is None:  # no return: +inf (REP 117)
                assert got == math.inf
            else:  # float32 on the wire: 6e-8 relative
                assert got == pytest.approx(want, rel=1e-6)
                hits += 1
    assert hits >= len(ros_scan)  # the pillar is seen (several rays per scan)


def test_tf_static_reaches_a_late_joiner(run):
    (msg,) = run["ros"].get("/tf_static")
    tf = {(t.header.frame_id, t.child_frame_id): t.transform.translation for t in msg.transforms}
    cfg = load_boat(BOAT).sensors
    base = "lutra/base_link"
    assert set(tf) == {
        ("map", "lutra/odom"), (base, "lutra/gps_link"), (base, "lutra/imu_link"),
        (base, "lutra/laser_link"),
    }  # fmt: skip
    for child, c in (("imu_link", cfg.imu), ("laser_link", cfg.laser)):
        v = tf[("lutra/base_link", f"lutra/{child}")]
        assert (v.x, v.y, v.z) == tuple(c.position)


def test_wire_format_on_the_router(run):
    samples = run["ros"].get("raw_odom")
    assert len(samples) >= 10
    atts = [SdkAttachment.from_bytes(s.attachment.to_bytes()) for s in samples]
    for s, a in zip(samples, atts, strict=True):
        assert str(s.key_expr) == f"0/lutra/odom/nav_msgs::msg::dds_::Odometry_/{ODOM_HASH}"
        assert s.payload.to_bytes()[:4] == b"\x00\x01\x00\x00"  # CDR little endian
        assert len(s.attachment.to_bytes()) == 33 and len(a.gid) == 16
        assert abs(a.timestamp_ns - time.time_ns()) < 600e9  # ns since the UNIX epoch
    seqs = [a.sequence_id for a in atts]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # one publisher, no gap
    assert len({a.gid for a in atts}) == 1
    tokens = run["tokens"]
    node = [t for t in tokens if re.fullmatch(r"@ros2_lv/0/[0-9a-f]+/0/0/NN/%/%/wakefield", t)]
    assert len(node) == 1, tokens
    zid = node[0].split("/")[2]
    ent = rf"@ros2_lv/0/{zid}/0/\d+"  # domain, session, node 0, entity id
    odom_mp = rf"{ent}/MP/%/%/wakefield/%lutra%odom/nav_msgs::msg::dds_::Odometry_/{ODOM_HASH}/"
    thrust_ms = rf"{ent}/MS/%/%/wakefield/%lutra%thrusters%left%thrust/{FLOAT64}/{FLOAT64_HASH}/"
    static_mp = rf"{ent}/MP/%/%/wakefield/%tf_static/tf2_msgs::msg::dds_::TFMessage_/RIHS01_\w+/"
    qos10, qos_static = "::,10:,:,:,,", ":1:,1:,:,:,,"
    for pattern in (odom_mp + qos10, thrust_ms + qos10, static_mp + qos_static):
        assert sum(bool(re.fullmatch(pattern, t)) for t in tokens) == 1, pattern
    # the independent client's graph view (what `ros2 topic list` / `topic info -v` show)
    topics = run["topics"]
    for name, typ in [
        ("/clock", "rosgraph_msgs/msg/Clock"), ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"), ("/lutra/odom", "nav_msgs/msg/Odometry"),
        ("/lutra/sensors/gps/fix", "sensor_msgs/msg/NavSatFix"),
        ("/lutra/sensors/gps/fix_velocity", "geometry_msgs/msg/Vector3Stamped"),
        ("/lutra/sensors/imu/data", "sensor_msgs/msg/Imu"),
        ("/lutra/sensors/laser/scan", "sensor_msgs/msg/LaserScan"),
        ("/lutra/thrusters/left/thrust", "std_msgs/msg/Float64"),
        ("/lutra/thrusters/right/thrust", "std_msgs/msg/Float64"),
        ("/lutra/cmd_vel", "geometry_msgs/msg/Twist"),
    ]:  # fmt: skip
        assert typ in topics.get(name, []), (name, topics.get(name))
    info = run["odom_info"]
    (pub,) = [p for p in info.publishers if p.node_name == "wakefield"]
    assert pub.type_hash == ODOM_HASH and QosProfile.decode(pub.qos).history_depth == 10


def test_commands_drive_the_boat_and_bad_ones_are_counted(run):
    assert run["u_after_fuzz"] < 0.02  # none of the malformed "full thrust" samples moved it
    u = run["odom_full_thrust"].twist.twist.linear.x
    # the analytic terminal speed of quadratic drag; the hull's small trim and heave in the
    # 6-DOF model keep the simulated value within 1 % of it (1.409 m/s, README)
    assert u == pytest.approx(U_TERMINAL, rel=0.01)
    r = run["odom_turn"].twist.twist.angular.z
    assert r > 0.1  # cmd_vel angular.z > 0 turns the boat to port (counter-clockwise), REP 103
    st = run["stats"]
    assert st["rejected_by_topic"]["/lutra/thrusters/left/thrust"] == {
        "bad_cdr": 1, "wrong_type": 1, "no_attachment": 1, "bad_attachment": 1, "not_finite": 1,
    }  # fmt: skip
    # reliable transport on loopback: every command the client sent arrived and was passed on
    # ("received" counts the accepted ones; the NaN sample is among the rejected)
    assert st["received"]["/lutra/thrusters/left/thrust"] >= run["sent"]["thrust"] >= 50
    assert st["received"]["/lutra/cmd_vel"] >= run["sent"]["cmd_vel"] >= 20
    assert st["received"]["timeout"] >= 1  # commands stopped: neutral was sent
    assert st["published"]["/lutra/odom"] >= 100 and st["bad_wakefield_messages"] == 0
    log = (run["out"] / "logs" / "ros2.log").read_text()
    assert "ros2: ROS 2 node /wakefield" in log
    final = json.loads(log.split("ros2: stats ", 1)[1].splitlines()[0])  # printed on stop
    assert final["rejected"]["not_finite"] == 1
