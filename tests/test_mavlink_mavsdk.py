"""MAVSDK (native binding, ``mavsdk`` 4.x) drives a boat of the real physics service through
the gateway over Zenoh (physics in a child process, as ``wakefield run`` starts it).

Connect, read position and attitude against the simulated state, arm, upload a four-waypoint
mission (ArduPilot layout: item 0 = home, as MAVSDK's own ArduPilot mission example does with
MissionRaw), start it, watch progress reach the last item, and check the final position.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

mavsdk = pytest.importorskip(
    "mavsdk", reason="needs the native MAVSDK binding (pip install mavsdk)"
)
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402
from mavsdk.plugins.telemetry import Telemetry  # noqa: E402

import gateways.mavlink  # noqa: E402, F401
from gateways.mavlink.geo import GeoFrame  # noqa: E402
from gateways.mavlink.service import GatewayService, options_from_kwargs  # noqa: E402
from wakefield.config.scenario import load_scenario  # noqa: E402
from wakefield.keys import Keys  # noqa: E402
from wakefield.transport import open_session, zenoh_config  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
ORIGIN = (59.9, 10.7, 0.0)
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_CMD_NAV_WAYPOINT = 6, 16


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_scenario(tmp_path, world: str) -> str:
    p = tmp_path / "scenario.yaml"
    p.write_text(
        textwrap.dedent(
            f"""
            name: mavsdk-test
            world: {world}
            origin: {{lat_deg: {ORIGIN[0]}, lon_deg: {ORIGIN[1]}, alt_m: {ORIGIN[2]}}}
            physics: {{dt: 0.002, field_rate_hz: 20, publish_rate_hz: 20}}
            boats:
              - id: usv1
                boat: {REPO / "boats" / "differential.yaml"}
                start: {{x: 3.0, y: -2.0, yaw_deg: 20.0}}
                controller: {{type: los, speed: 1.0, acceptance_radius: 2.0}}
            """
        )
    )
    return str(p)


def wait_alive(session, key: str, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if list(session.liveliness().get(key, timeout=1.0)):
            return True
        time.sleep(0.2)
    return False


def test_mavsdk_mission_on_real_physics(tmp_path):
    port = free_udp_port()
    world = f"mavsdk{port}"
    scen = write_scenario(tmp_path, world)
    loaded = load_scenario(scen)
    keys = Keys(world)
    geo = GeoFrame(*ORIGIN)
    hub = f"tcp/127.0.0.1:{free_tcp_port()}"
    states: list = []
    with open_session(zenoh_config(listen=[hub])) as session:
        env = {k: v for k, v in os.environ.items() if not k.startswith("WAKEFIELD_ZENOH")}
        physics = subprocess.Popen(
            [sys.executable, "-m", "wakefield", "serve", "physics", scen, "--connect", hub,
             "--listen", "tcp/127.0.0.1:0", "--realtime", "4"],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        )  # fmt: skip
        sub = session.declare_subscriber(
            keys.boat_state("usv1"), lambda smp: states.append(smp.payload.to_bytes())
        )
        svc = GatewayService(session, loaded, options_from_kwargs(base_port=port)).start()
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            assert wait_alive(session, keys.alive("physics"), 30.0), "physics did not start"
            sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = sdk.first_autopilot(15.0)
            assert system is not None, "MAVSDK found no autopilot"
            tel, act, mis = Telemetry(system), Action(system), MissionRaw(system)
            time.sleep(1.5)
            # Position and attitude match the simulated state (boat at rest in calm water):
            # 1e-7 deg on the wire (~1 cm) plus the drift between the two reads (< 1 cm);
            # MAVSDK's yaw is the compass heading, 90 deg - ENU yaw.
            pos, att = tel.position(), tel.attitude_euler()
            st = json.loads(states[-1])
            lat, lon, _ = geo.to_geodetic(*st["position"][:2])
            assert pos.latitude_deg == pytest.approx(lat, abs=3e-7)
            assert pos.longitude_deg == pytest.approx(lon, abs=3e-7)
            assert st["position"][:2] == pytest.approx([3.0, -2.0], abs=0.05)  # start pose
            assert att.yaw_deg == pytest.approx(90 - math.degrees(st["rpy"][2]), abs=0.1)
            assert att.roll_deg == pytest.approx(math.degrees(st["rpy"][0]), abs=0.1)
            # Home + four waypoints of a 10 m square, local (x east, y north).
            pts = [(3.0, -2.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0), (0.0, 0.0)]
            items = []
            for i, (x, y) in enumerate(pts):
                la, lo, _ = geo.to_geodetic(x, y)
                items.append(
                    MissionItem(
                        seq=i,
                        frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                        command=MAV_CMD_NAV_WAYPOINT,
                        current=int(i == 0),
                        autocontinue=1,
                        param1=0.0,
                        param2=2.0,
                        param3=0.0,
                        param4=float("nan"),
                        x=int(round(la * 1e7)),
                        y=int(round(lo * 1e7)),
                        z=0.0,
                        mission_type=0,
                    )  # fmt: skip
                )
            mis.upload_mission(items)
            assert len(mis.download_mission()) == 5  # the round trip keeps every item
            act.arm()
            mis.start_mission()
            seen: list[int] = []
            veh = svc.gateway.vehicles["usv1"]
            end = time.monotonic() + 60.0
            while time.monotonic() < end:
                prog = mis.mission_progress()
                if not seen or seen[-1] != prog.current:
                    seen.append(prog.current)
                if veh.ap.mode == "HOLD" and prog.current == 5:
                    break
                time.sleep(0.1)
            # Progress walks through the four waypoints (seq 1..4) and ends "finished"
            # (current == total, MAVSDK's convention after the last MISSION_ITEM_REACHED).
            assert prog.total == 5
            assert [c for c in seen if c >= 1] == [1, 2, 3, 4, 5]
            assert veh.ap.mode == "HOLD"  # mission end: HOLD
            # The last waypoint was reached inside its 2 m acceptance radius (+ one 50 ms
            # state period at <= 1.41 m/s, the boat's top speed); then the boat coasts from
            # the slowed approach (<= 0.4 m/s within the 8 m slow-down radius) against its
            # quadratic drag: x = m/d ln(1 + d u0 t / m), m/d = 1.1 m, so < 0.6 m in 10 s.
            seq, _, x, y = veh.reached_log[-1]
            assert seq == 4 and math.hypot(x, y) <= 2.0 + 0.08
            time.sleep(1.0)
            st = json.loads(states[-1])
            assert math.hypot(*st["position"][:2]) < 2.0 + 0.08 + 0.6
        finally:
            sdk.destroy()
            sub.undeclare()
            svc.stop()
            physics.send_signal(signal.SIGTERM)
            try:
                out, _ = physics.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                physics.kill()
                out, _ = physics.communicate()
