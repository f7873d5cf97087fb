"""Test support for the MAVLink gateway tests: a small kinematic physics (tests only).

The fake obeys the physics' command contract (``{"v":1,"throttle","steering"}``, steering > 0 to
port) and publishes ``BoatState``; with ``zenoh_session`` it also serves ``sim/pause|resume|
step|status`` like the physics service.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable

import numpy as np

from wakefield.state import BoatState


class KinematicBoat:
    """First-order yaw-rate (Nomoto, Fossen 2021 Eq. 7.20) and surge responses, no sideslip."""

    def __init__(self, boat_id: str, x=0.0, y=0.0, yaw=0.0, current=(0.0, 0.0)) -> None:
        self.id = boat_id
        self.current = current  # water velocity (east, north), m/s: the boat drifts with it
        self.battery: dict | None = None  # published as the state's battery when set
        self.x, self.y, self.yaw = x, y, yaw
        self.u = self.r = 0.0
        self.K, self.T = 0.8, 0.5  # rad/s per unit steering, s
        self.u_max, self.Tu = 2.0, 2.0  # m/s at full throttle, s
        self.throttle = self.steering = 0.0
        self.mode = ""
        self.actuators: dict[str, float] = {}
        self.prev_v = np.zeros(3)

    def step(self, dt: float) -> None:
        self.r += dt * (self.K * self.steering - self.r) / self.T
        self.u += dt * (self.u_max * self.throttle - self.u) / self.Tu
        self.yaw = (self.yaw + self.r * dt + math.pi) % (2 * math.pi) - math.pi
        self.x += (self.u * math.cos(self.yaw) + self.current[0]) * dt
        self.y += (self.u * math.sin(self.yaw) + self.current[1]) * dt

    def state(self, t: float) -> BoatState:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return BoatState(
            boat=self.id,
            t=t,
            position=np.array([self.x, self.y, 0.0]),
            quaternion=np.array([0.0, 0.0, math.sin(self.yaw / 2), math.cos(self.yaw / 2)]),
            rpy=np.array([0.0, 0.0, self.yaw]),
            nu=np.array([self.u, 0, 0, 0, 0, self.r]),
            velocity_world=np.array(
                [self.u * c + self.current[0], self.u * s + self.current[1], 0]
            ),
            actuators={"throttle": self.throttle, "steering": self.steering, **self.actuators},
            mode=self.mode,
            **({"battery": dict(self.battery)} if self.battery else {}),
        )

    def command(self, cmd: dict) -> None:
        self.commands = getattr(self, "commands", 0) + 1
        self.last_cmd = dict(cmd)
        if "throttle" in cmd:
            self.throttle = float(np.clip(cmd["throttle"], -1, 1))
            self.steering = float(np.clip(cmd.get("steering", 0.0), -1, 1))
        for k, v in cmd.get("actuators", {}).items():
            self.actuators[k] = float(v)
            # a differential pair "left"/"right" in PWM (1500 = stop, +-500 = full)
            if "left" in self.actuators and "right" in self.actuators:
                lt = (self.actuators["left"] - 1500) / 500
                rt = (self.actuators["right"] - 1500) / 500
                self.throttle = float(np.clip((lt + rt) / 2, -1, 1))
                self.steering = float(np.clip((rt - lt) / 2, -1, 1))
        self.mode = str(cmd.get("mode", self.mode))


class FakePhysics:
    """Steps boats at ``dt`` of simulation time, ``speedup`` times faster than wall clock."""

    def __init__(
        self,
        boats: list[KinematicBoat],
        on_state: Callable[[BoatState], None],
        *,
        dt: float = 0.05,
        speedup: float = 4.0,
    ) -> None:
        self.boats = {b.id: b for b in boats}
        self.on_state = on_state
        self.dt, self.speedup = dt, speedup
        self.t = 0.0
        self.steps = 0
        self.paused = False
        self.lock = threading.Lock()
        self.run_lock = threading.Lock()  # held by a free-running step: a pause waits for it
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def command(self, boat: str, cmd: dict) -> None:
        with self.lock:
            if boat in self.boats:
                self.boats[boat].command(cmd)

    def advance(self, n: int = 1) -> float:
        for _ in range(n):
            with self.lock:
                for b in self.boats.values():
                    b.step(self.dt)
                self.t += self.dt
                self.steps += 1
                states = [b.state(self.t) for b in self.boats.values()]
            for s in states:
                self.on_state(s)
        return self.t

    def _run(self) -> None:
        while not self._stop.is_set():
            with self.run_lock:
                if not self.paused:
                    self.advance(1)
            time.sleep(self.dt / self.speedup)

    def start(self) -> FakePhysics:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)

    def wait_until(self, t_sim: float, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while self.t < t_sim and time.monotonic() < end:
            time.sleep(0.01)


class ZenohFakePhysics:
    """``FakePhysics`` on Zenoh: states out, commands in, ``sim/*`` control queryables."""

    def __init__(self, session, keys, boats: list[KinematicBoat], **kw) -> None:
        self.session, self.keys = session, keys
        self.pubs = {b.id: session.declare_publisher(keys.boat_state(b.id)) for b in boats}
        self.fake = FakePhysics(boats, self._publish, **kw)
        self.subs = [
            session.declare_subscriber(keys.boat_cmd(b.id), self._cmd_handler(b.id)) for b in boats
        ]
        self.qs = [
            session.declare_queryable(keys.control(op), self._control(op))
            for op in ("status", "pause", "resume", "step")
        ]
        self.commands = 0

    def _publish(self, s: BoatState) -> None:
        self.pubs[s.boat].put(json.dumps(s.to_dict()))

    def _cmd_handler(self, boat: str):
        def h(sample) -> None:
            self.commands += 1
            self.fake.command(boat, json.loads(sample.payload.to_bytes()))

        return h

    def _control(self, op: str):
        def h(query) -> None:
            f = self.fake
            if op == "pause":
                with f.run_lock:  # like the physics: paused between two steps, none after
                    f.paused = True
            elif op == "resume":
                f.paused = False
            elif op == "step":
                req = json.loads(query.payload.to_bytes()) if query.payload else {}
                f.advance(int(req.get("steps", 1)))
            query.reply(query.key_expr, json.dumps({"t": f.t, "step": f.steps, "paused": f.paused}))

        return h

    def start(self) -> ZenohFakePhysics:
        self.fake.start()
        return self

    def stop(self) -> None:
        self.fake.stop()
        for x in self.subs + self.qs:
            x.undeclare()
        for p in self.pubs.values():
            p.undeclare()
