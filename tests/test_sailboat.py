"""The sailboat in the physics engine: in irons, close-hauled, the downwind run, the polar.

One polar run (``sail_polar``: 3 wind speeds x 6 true wind angles, 30 s each from rest, all boats
in one world) feeds every test here.  Angles are measured from the bow (the heading is held by
the rudder); the sail is trimmed by the boat's mixer for the most drive.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig
from wakefield.experiments.polar import sail_polar
from wakefield.models.foils import foil_force
from wakefield.models.windload import wind_load

BOAT = Path(__file__).resolve().parents[1] / "boats" / "sailboat.yaml"
WINDS = (2.0, 3.0, 4.0)
ANGLES = (0.0, 20.0, 45.0, 90.0, 135.0, 180.0)


@pytest.fixture(scope="module")
def polar(tmp_path_factory):
    out = tmp_path_factory.mktemp("polar")
    # dt 0.01 s: the heave and roll periods of this boat are ~0.8 s, 80 steps a period; the
    # results agree with dt 0.005 s to 1 mm/s.  20 s runs, speeds averaged over the last 10 s
    # (the slowest run settles with a time constant of ~5 s).
    # From rest head to wind (a moving start would only coast); at 0.4 m/s elsewhere, so the
    # rudder can hold the heading from the start.
    u0 = [0.0 if a == 0.0 else 0.4 for a in ANGLES]
    res = sail_polar(BOAT, WINDS, ANGLES, 20.0, out, start_speed=u0, dt=0.01, hold="heading")
    return res, out


def col(res, angle: float) -> np.ndarray:
    j = res["angles_deg"].index(angle)
    return np.array([row[j] for row in res["speed"]])


def drag_balance_speed(W: float, sail_angle: float, flow_from: int) -> float:
    """Steady speed where the wind's drag on the sail (at ``sail_angle``) and on the hull balances
    the water drag of hull, keel and rudder, for a wind from astern (``flow_from`` = +1: the boat
    runs) or from ahead (-1: blown backwards):  k (W - U)^2 = d U^2."""
    boat = load_boat(BOAT)
    ph = PhysicsConfig()
    k = 0.0
    d = boat.hydrodynamics.quadratic_damping[0]
    for f in boat.foils:
        if f.fluid_name == "air":  # unit relative wind along x
            k += abs(
                float(foil_force(f, np.array([flow_from, 0.0, 0.0]), sail_angle, ph.rho_air)[0])
            )
        else:  # unit flow along x on a foil at zero angle: C_D0 q A either way
            d += abs(float(foil_force(f, np.array([-1.0, 0.0, 0.0]), 0.0, ph.rho_water)[0]))
    k += abs(float(wind_load(boat.windage, np.array([flow_from, 0.0, 0.0]), 1.0, ph.rho_air)[0]))
    return W * math.sqrt(k) / (math.sqrt(k) + math.sqrt(d))


def test_head_to_wind_no_forward_progress(polar) -> None:
    res, _ = polar
    # Bow into the wind: a symmetric sail can only luff (no drive at zero apparent wind angle), so
    # the wind's drag on sail and hull pushes the boat backwards - from rest, and never faster
    # than the steady drift where that drag balances the water drag (0.11, 0.16, 0.21 m/s; the
    # drift takes ~20 s to build up, so the 10-20 s average is well below it).
    s = col(res, 0.0)
    assert np.all(s < 0.0)
    for i, W in enumerate(res["wind_speeds"]):
        assert -s[i] < drag_balance_speed(W, 0.0, -1)


def test_no_track_closer_than_30_deg_to_the_wind(polar) -> None:
    res, _ = polar
    # With the bow 20 deg off the true wind the boat does move, but it makes leeway: the keel
    # needs an angle of attack to carry the sail's side force, so the track it makes good is
    # further off the wind than its bow.  The no-go zone of a sailboat (seed section 5.3: no
    # progress within +-30 deg of the wind) is about that track.
    j = res["angles_deg"].index(20.0)
    for i, W in enumerate(res["wind_speeds"]):
        made_good = res["twa_made_good_deg"][i][j]
        assert made_good >= 30.0, f"wind {W} m/s: track {made_good:.1f} deg off the wind"


def test_best_speed_is_on_a_reach(polar) -> None:
    res, _ = polar
    for b in res["best"]:
        assert b["angle_deg"] in (90.0, 135.0), b  # a beam or broad reach, not the run
        # and clearly faster than dead downwind: > 10 % (the run is drag-limited, see below)
        assert b["speed"] > 1.1 * col(res, 180.0)[res["wind_speeds"].index(b["wind_speed"])]
    # more wind, more speed, on every point of sail where the boat moves forward
    for a in (45.0, 90.0, 135.0, 180.0):
        s = col(res, a)
        assert np.all(np.diff(s) > 0.0), (a, s)


def test_downwind_speed_matches_the_drag_balance(polar) -> None:
    # Dead downwind the best trim puts the sail square to the wind: the drive is the sail's drag
    # at 90 deg plus the hull's windage from astern, both on the relative wind W - U, against the
    # water drag: the hull's quadratic surge drag and the profile drag of keel and rudder.
    #   k (W - U)^2 = d U^2   ->   U = W sqrt(k) / (sqrt(k) + sqrt(d))
    res, _ = polar
    for i, W in enumerate(res["wind_speeds"]):
        U = drag_balance_speed(W, math.pi / 2, +1)  # 0.48, 0.71, 0.95 m/s
        # 2 %: the boat starts at 0.4 m/s, near U, and the 10-20 s average is two time constants
        # (m + A11) / (2 (k + d) U) = 5 s (slowest wind) or more after the start; the freeboard
        # (and so the windage) changes little with the small trim of the run
        assert col(res, 180.0)[i] == pytest.approx(U, rel=0.02)


def test_polar_files(polar) -> None:
    res, out = polar
    data = json.loads((out / "polar.json").read_text())
    np.testing.assert_allclose(data["speed"], res["speed"], rtol=1e-12)
    assert data["wind_speeds"] == list(WINDS) and data["angles_deg"] == list(ANGLES)
    png = (out / "polar.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_polar_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="one per angle"):
        sail_polar(BOAT, [3.0], [0.0, 90.0], 1.0, None, start_speed=[0.0, 0.1, 0.2])
    with pytest.raises(ValueError, match="hold"):
        sail_polar(BOAT, [3.0], [90.0], 1.0, None, hold="bow")
