"""Regular waves: long waves carry the boat with the surface, short waves barely move it, and
the pitch follows the slope of long head waves.  The waves are computed analytically here (linear
deep-water Airy waves) and handed to the world the way the simulation loop does it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wakefield.config.boat import load_boat
from wakefield.config.scenario import PhysicsConfig, StartPose
from wakefield.models.rigid_body import quat_to_matrix
from wakefield.models.sensors import SensorsConfig
from wakefield.sim import World

BOATS = Path(__file__).resolve().parents[1] / "boats"
RHO, G = 1000.0, 9.81


def airy(points: np.ndarray, t: float, a: float, lam: float, heading_deg: float) -> dict:
    """Linear deep-water wave eta = a cos(k d.x - w t), w^2 = g k (DNV-RP-C205 §3.2)."""
    k = 2 * math.pi / lam
    w = math.sqrt(G * k)
    d = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
    ph = k * (points[:, :2] @ d) - w * t
    c, s = np.cos(ph), np.sin(ph)
    decay = np.exp(k * np.minimum(points[:, 2], 0.0))
    vel = np.zeros((len(points), 3))
    acc = np.zeros((len(points), 3))
    vel[:, :2] = (a * w * decay * c)[:, None] * d
    vel[:, 2] = a * w * decay * s
    acc[:, :2] = (a * w * w * decay * s)[:, None] * d
    acc[:, 2] = -a * w * w * decay * c
    return {
        "elevation": a * c,
        "elevation_rate": a * w * s,
        "slope": (-a * k * s)[:, None] * d,
        "velocity": vel,
        "acceleration": acc,
    }


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return quat_to_matrix(q) @ v


def run_waves(boat, a, lam, heading_deg, dt, every, periods=6):
    """Heave of the CG, pitch and the wave slope under the CG over the last 3 wave periods."""
    T = 2 * math.pi / math.sqrt(G * 2 * math.pi / lam)
    n = round(periods * T / dt / every)
    with World(PhysicsConfig(dt=dt)) as w:
        w.add_boat("b", boat, StartPose())
        m = w.model("b")
        z0 = m.equilibrium[0]
        rec = []
        for _ in range(n):
            pts = w.field_points()
            w.set_fields({"waves": airy(pts["waves"], w.t, a, lam, heading_deg)}, w.t)
            w.step(every)
            s = w.boat_state("b")
            cg = s.position + quat_rotate(s.quaternion, m.r_g)
            wave = airy(cg[None, :], s.t, a, lam, heading_deg)
            rec.append((s.t, cg[2] - z0, s.rpy[1], wave["slope"][0, 0]))
    r = np.array(rec)
    return m, T, r[r[:, 0] > r[-1, 0] - 3 * T]


def _report(r, a, lam, m):
    print(
        f"lambda {lam}: heave ratio {0.5 * np.ptp(r[:, 1]) / a:.4f}, "
        f"model {_heave_rao(m, lam):.4f}, "
        f"pitch/(ak) {0.5 * np.ptp(r[:, 2]) / (a * 2 * math.pi / lam):.4f}"
    )


def _boat(**hull):
    b = load_boat(BOATS / "differential.yaml")
    b = b.model_copy(update={"sensors": SensorsConfig()})
    if hull:
        b = b.model_copy(update={"hull": b.hull.model_copy(update=hull)})
    return b


def _heave_rao(m, lam: float) -> float:
    """Quasi-linear heave amplitude ratio of the declared model: the waterplane average of the
    wave, |sum A_i exp(i k x_i)| / sum A_i, through the 1-DOF heave dynamics
    k33 / |k33 - (m + A33) w^2 + i D33 w|."""
    k = 2 * math.pi / lam
    w = math.sqrt(G * k)
    A = m.elements.area[: m.n_hull_elements]
    x = m.elements.centers[: m.n_hull_elements, 0]
    avg = abs(np.sum(A * np.exp(1j * k * x))) / A.sum()
    k33 = RHO * G * A.sum()
    M = m.mass + m.hydro.M_A[2, 2]
    return avg * k33 / abs(k33 - M * w * w + 1j * m.hydro.D_l[2, 2] * w)


def test_long_head_waves_carry_the_boat() -> None:
    a, lam = 0.05, 20.0  # wavelength 19x the hull length
    m, T, r = run_waves(_boat(), a, lam, heading_deg=180.0, dt=0.002, every=5)
    _report(r, a, lam, m)
    heave = 0.5 * (r[:, 1].max() - r[:, 1].min())
    ratio = heave / a
    expected = _heave_rao(m, lam)  # 1.010 for the Lutra Prop
    # near 1 (issue); 0.1 % of the declared model's quasi-linear ratio (surge in the waves
    # shifts the encounter slightly; the extrapolation between the 100 Hz samples errs by
    # 0.02 %; measured 3e-6)
    assert ratio == pytest.approx(expected, rel=1e-3)
    assert ratio == pytest.approx(1.0, abs=0.05)
    # pitch follows the slope: bow up (negative pitch, FLU) where the surface rises ahead
    k = 2 * math.pi / lam
    pitch_amp = 0.5 * (r[:, 2].max() - r[:, 2].min())
    # long-wave limit: the hull lies on the surface, theta = a k; the quasi-static restoring
    # correction and the pitch dynamics at this encounter frequency are of order 3 %, so 3 %
    # (measured 1.008)
    assert pitch_amp / (a * k) == pytest.approx(1.0, rel=0.03)
    corr = np.corrcoef(r[:, 2], -r[:, 3])[0, 1]
    assert corr > 0.98  # in phase with -d eta/dx under the CG


def test_short_waves_barely_move_the_boat() -> None:
    a, lam = 0.005, 0.2  # wavelength 1/5 of the hull length
    boat = _boat(nx=48)  # 9 elements per wavelength: the waterplane average is resolved
    m, T, r = run_waves(boat, a, lam, heading_deg=180.0, dt=0.001, every=5, periods=10)
    _report(r, a, lam, m)
    ratio = 0.5 * (r[:, 1].max() - r[:, 1].min()) / a
    assert ratio < 0.1  # barely moves
    # the model's own waterplane average through the heave dynamics, 0.035 (abs: small
    # numbers; measured 0.038, the rest is the pitch-heave coupling)
    assert ratio == pytest.approx(_heave_rao(m, lam), abs=0.01)


def test_wave_field_at_the_default_field_rate() -> None:
    """The same long head wave from the project's wave field (``type: regular``), sampled at the
    default 20 Hz and extrapolated in between by the engine, as the simulation loop does."""
    from wakefield.fields import waves
    from wakefield.fields.registry import BuildContext

    a, lam = 0.05, 20.0
    period = 2 * math.pi / math.sqrt(G * 2 * math.pi / lam)  # deep water, 3.58 s
    spec = {"type": "regular", "amplitude": a, "period": period, "direction_deg": 180.0}
    field = waves.build([spec], BuildContext(base_dir=Path("."), seed=0))
    cfg = PhysicsConfig(dt=0.002)
    every = cfg.steps_per(cfg.field_rate_hz)  # 25 steps = 50 ms
    with World(cfg) as w:
        w.add_boat("b", _boat(), StartPose())
        m = w.model("b")
        z = []
        for _ in range(round(6 * period / (every * cfg.dt))):
            pts = w.field_points()
            w.set_fields({"waves": field.sample(pts["waves"], w.t)}, w.t)
            w.step(every)
            s = w.boat_state("b")
            z.append((s.t, (s.position + quat_rotate(s.quaternion, m.r_g))[2]))
    z = np.array(z)
    z = z[z[:, 0] > z[-1, 0] - 3 * period, 1]
    ratio = 0.5 * np.ptp(z) / a
    # as the analytic-wave test; the 50 ms extrapolation adds (w dt)^2 / 2 = 0.4 % at most
    # (measured +0.11 %)
    assert ratio == pytest.approx(_heave_rao(m, lam), rel=0.005)
