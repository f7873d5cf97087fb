"""Guidance laws on a kinematic boat (first-order yaw rate and speed responses)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wakefield.config.scenario import ControllerConfig
from wakefield.control import WaypointGuidance, make_controller, wrap_pi
from wakefield.state import BoatState


class KinematicBoat:
    """Nomoto-like first-order yaw (Fossen 2021 Eq. 7.20, T r' + r = K delta) and surge.

    ``current`` is a constant world-frame water velocity added to the ground velocity.
    """

    def __init__(self, x=0.0, y=0.0, yaw=0.0, u=0.0, current=(0.0, 0.0)) -> None:
        self.x, self.y, self.yaw, self.u, self.r = x, y, yaw, u, 0.0
        self.K, self.T = 0.8, 0.5  # rad/s per unit steering, s
        self.u_max, self.Tu = 2.0, 2.0  # m/s at full throttle, s
        self.current = np.asarray(current, dtype=float)

    def state(self, t: float) -> BoatState:
        vw = np.array([self.u * math.cos(self.yaw), self.u * math.sin(self.yaw)]) + self.current
        return BoatState(
            boat="b",
            t=t,
            position=np.array([self.x, self.y, 0.0]),
            quaternion=np.array([0, 0, math.sin(self.yaw / 2), math.cos(self.yaw / 2)]),
            rpy=np.array([0.0, 0.0, self.yaw]),
            nu=np.array([self.u, 0, 0, 0, 0, self.r]),
            velocity_world=np.array([vw[0], vw[1], 0.0]),
        )

    def step(self, throttle: float, steering: float, dt: float) -> None:
        self.r += dt * (self.K * steering - self.r) / self.T
        self.u += dt * (self.u_max * throttle - self.u) / self.Tu
        self.yaw = wrap_pi(self.yaw + self.r * dt)
        vw = np.array([self.u * math.cos(self.yaw), self.u * math.sin(self.yaw)]) + self.current
        self.x += vw[0] * dt
        self.y += vw[1] * dt


def run(ctrl: WaypointGuidance, boat: KinematicBoat, T: float, dt: float = 0.05):
    t, log = 0.0, []
    events = []
    while t < T:
        s = boat.state(t)
        thr, st = ctrl.update(s, t)
        assert -1.0 <= thr <= 1.0 and -1.0 <= st <= 1.0
        events += ctrl.reached_events()
        log.append((t, boat.x, boat.y, s.sog, ctrl.info["cross_track_error"], thr))
        boat.step(thr, st, dt)
        t += dt
    return np.array(log), events


def test_make_controller_types():
    assert make_controller(ControllerConfig(type="none")) is None
    assert make_controller(ControllerConfig(type="constant", actuators={"a": 1500})) is None
    assert isinstance(make_controller(ControllerConfig(type="los", waypoints=[(1, 1)])), object)
    with pytest.raises(ValueError, match="unknown controller gains"):
        WaypointGuidance(ControllerConfig(type="los", waypoints=[(1, 1)], gains={"kpp": 1}))


def test_steering_sign_turns_to_port():
    # Waypoint due north of a boat heading east: it must turn counter-clockwise (steering > 0).
    for law in ("orientation", "los"):
        c = make_controller(ControllerConfig(type=law, waypoints=[(0.0, 50.0)]))
        _, st = c.update(KinematicBoat(yaw=0.0).state(0.0), 0.0)
        assert st > 0.5, law


def test_los_cross_track_decays_like_lookahead_law():
    # Straight leg along +x from (0, 0); boat starts 10 m to port (y_e = +10).  With perfect
    # course tracking the LOS law gives y_e' = -U y_e / sqrt(Delta^2 + y_e^2) (Fossen 2021
    # Eq. 12.80), so within a few Delta/U the error is gone.  The heading loop lag adds an
    # overshoot; 0.3 m (3 % of the initial offset) after 60 s bounds it with margin.
    cfg = ControllerConfig(
        type="los", waypoints=[(0.0, 0.0), (400.0, 0.0)], speed=1.5, acceptance_radius=2.0
    )
    c = make_controller(cfg)
    boat = KinematicBoat(x=0.0, y=10.0, yaw=0.0, u=1.5)
    c.reset(start_index=1)  # the leg runs from waypoint 0 to waypoint 1
    log, _ = run(c, boat, 60.0)
    assert abs(log[0, 4] - 10.0) < 1e-9  # initial cross-track error is the offset
    assert abs(log[-1, 4]) < 0.3
    # Speed loop: mean SOG over the last 20 s within 3 % of the 1.5 m/s set point (PI removes
    # the steady-state error; residual from turning transients is well under that).
    last = log[log[:, 0] > 40.0]
    assert abs(last[:, 3].mean() - 1.5) < 0.045


def test_los_square_mission_reaches_all_waypoints_in_current():
    wps = [(40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0)]
    cfg = ControllerConfig(type="los", waypoints=wps, speed=1.5, acceptance_radius=2.0)
    c = make_controller(cfg)
    boat = KinematicBoat(current=(0.0, 0.3))  # cross current: 20 % of the cruise speed
    log, events = run(c, boat, 200.0)
    assert [e["index"] for e in events] == [0, 1, 2, 3]
    assert c.info["done"] and c.info["target"] is None
    # Done -> HOLD: throttle 0 from the last event on.
    t_done = events[-1]["t"]
    assert np.all(log[log[:, 0] > t_done + 0.01, 5] == 0.0)
    # Reached the last waypoint within the acceptance radius.
    i = int(np.searchsorted(log[:, 0], t_done))
    assert math.hypot(log[i, 1] - 0.0, log[i, 2] - 0.0) <= 2.0 + 1.5 * 0.05 + 1e-6


def test_orientation_reaches_waypoints_and_loops():
    wps = [(30.0, 0.0), (30.0, 30.0)]
    cfg = ControllerConfig(
        type="orientation", waypoints=wps, throttle=0.6, acceptance_radius=2.0, loop=True
    )
    c = make_controller(cfg)
    log, events = run(c, KinematicBoat(), 150.0)
    idx = [e["index"] for e in events]
    assert idx[:4] == [0, 1, 0, 1]  # loop: starts over after the last waypoint
    assert not c.info["done"]
    # Fixed throttle (the seed's law): every command equals the configured 0.6.
    assert np.all(log[:, 5] == 0.6)


def _straight_leg_in_current(gains: dict, T: float = 150.0) -> np.ndarray:
    cfg = ControllerConfig(
        type="los", waypoints=[(0.0, 0.0), (2000.0, 0.0)], speed=1.5, gains=gains
    )
    c = make_controller(cfg)
    c.reset(start_index=1)
    log, _ = run(c, KinematicBoat(x=0.0, y=0.0, u=1.5, current=(0.0, 0.3)), T)
    return log[log[:, 0] > T - 30.0]


def test_los_steady_offset_in_cross_current_and_its_cures():
    # Heading-feedback LOS in a cross current Vc settles where the crab angle equals the LOS
    # angle: atan(y_e / Delta) = asin(Vc / U_w), with the along-path SOG = U_w cos(...), so
    # y_e = Delta * Vc / SOG = 8 * 0.3 / 1.5 = 1.6 m (to port, against the current).
    # 3 % covers the speed-loop residual over the averaging window.
    late = _straight_leg_in_current({})
    assert late[:, 4].mean() == pytest.approx(8.0 * 0.3 / 1.5, rel=0.03)
    # Integral LOS (Fossen 2021 Eq. 12.95) removes it; so does closing the loop on the course.
    # 0.1 m is 6 % of the uncorrected offset: the integrator's residual decay after 120 s.
    assert abs(_straight_leg_in_current({"ki_los": 0.05})[:, 4].mean()) < 0.1
    assert abs(_straight_leg_in_current({"course_feedback": 1.0})[:, 4].mean()) < 0.1
