"""The waves field: spectra, discretisation, linear kinematics, determinism and config errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.signal import welch

from wakefield.errors import ConfigError
from wakefield.fields.base import SAMPLE_KEYS
from wakefield.fields.registry import BuildContext, build_field
from wakefield.fields.waves import build, height_grid, spectrum_of, wavenumber
from wakefield.fields.waves.components import Components
from wakefield.fields.waves.config import JonswapSpec, WindSeaSpec
from wakefield.fields.waves.spectra import (
    cos2s_log_density,
    fetch_limited,
    pierson_moskowitz_from_wind,
)

G = 9.81
CTX = BuildContext(base_dir=Path("."), seed=7, source_file="sea.yaml", key_prefix="fields.waves")
SEA = {"type": "jonswap", "hs": 2.0, "tp": 8.0, "gamma": 3.3, "direction_deg": 30.0}


def ctx(seed: int = 7) -> BuildContext:
    return BuildContext(
        base_dir=Path("."), seed=seed, source_file="sea.yaml", key_prefix="fields.waves"
    )


# ---------------------------------------------------------------- a long record at one point
FS = 2.0  # Hz: Nyquist 6.3 rad/s, above the discretised band (omega_hi ~ 3.1 rad/s)
RECORD = 4 * 3600.0  # s: 1 800 peak periods


@pytest.fixture(scope="module")
def record():
    """Elevation and orbital velocity (1 m down) over 4 h at one point of the JONSWAP sea."""
    field = build([SEA], ctx(0))
    ts = np.arange(0.0, RECORD, 1.0 / FS)
    p = np.array([[12.0, -5.0, -1.0]])
    eta = np.empty(ts.size)
    vel = np.empty((ts.size, 3))
    for i, t in enumerate(ts):
        s = field.sample(p, t)
        eta[i] = s["elevation"][0]
        vel[i] = s["velocity"][0]
    return field, eta, vel


def test_significant_wave_height_of_a_long_record(record):
    field, eta, _ = record
    # The table holds all but 0.5 % of the variance (the omega^-5 tail above the band), so its
    # Hs is 0.25 % low; allow 0.5 %.
    assert field.info().extra["hs"] == pytest.approx(2.0, rel=5e-3)
    # Sampling variability of Hs over a 4 h record is ~1 % (standard deviation 1.2 % and worst
    # 1.8 % over seeds 0-5: `wakefield validate --only waves.jonswap_records`); the requirement
    # is 3 %.
    assert 4.0 * eta.std() == pytest.approx(2.0, rel=0.03)
    # Mean level: each component averages to at most 2 a / (omega T) over the record; summed
    # over the table that is below 3e-3 m.
    bound = np.sum(2 * field.components.amplitude / (field.components.omega * RECORD))
    assert bound < 3e-3
    assert abs(eta.mean()) < bound


def test_welch_spectrum_follows_jonswap_around_the_peak(record):
    _, eta, _ = record
    f, p = welch(eta, fs=FS, nperseg=256)  # 112 half-overlapping Hann segments
    w, s_meas = 2 * np.pi * f, p / (2 * np.pi)  # one-sided S(f) -> S(omega)
    target = spectrum_of(JonswapSpec(**SEA))
    wp = target.omega_p
    band = (w >= 0.85 * wp) & (w <= 1.2 * wp)  # 6 Welch bins around the peak
    assert band.sum() == 6
    ratio = s_meas[band] / target(w[band])
    # Each Welch bin: ~112 segments -> ~10 % standard error; max of 6 bins within 35 %.
    assert np.max(np.abs(ratio - 1.0)) < 0.35
    # Energy in the band: ~4 % standard error -> within 10 % (worst of seeds 0-5: 4.6 %).
    e = np.trapezoid(s_meas[band], w[band]) / np.trapezoid(target(w[band]), w[band])
    assert e == pytest.approx(1.0, abs=0.10)
    # The measured peak is at the target peak frequency to within one Welch bin.
    dw = 2 * np.pi * FS / 256
    assert abs(w[np.argmax(s_meas)] - wp) <= dw


def test_mean_direction_of_the_sampled_sea(record):
    _, eta, vel = record
    # For each component u_h is in phase with eta along its direction, so the covariances of eta
    # with (u, v) point along the energy-weighted mean direction.
    cu, cv = np.mean(eta * vel[:, 0]), np.mean(eta * vel[:, 1])
    direction = math.degrees(math.atan2(cv, cu))
    # 256 directions stratified over cos-2s (s = 10, spread ~24 deg): sampling error of the mean
    # ~1 deg (1.0 deg worst of seeds 0-5); allow 3 deg.
    assert direction == pytest.approx(30.0, abs=3.0)


def test_long_crested_sea_travels_exactly_along_its_direction():
    field = build([{**SEA, "spreading": None, "direction_deg": -120.0}], CTX)
    theta = field.components.theta
    assert np.allclose(np.degrees(theta), -120.0, atol=1e-12)
    s = field.sample(np.array([[3.0, 4.0, -0.5]]), 17.0)
    u, v = s["velocity"][0, :2]
    # every component's horizontal velocity is along -120 deg, so is the sum (single-precision
    # sums of u and v: 1e-7 relative each, 1e-5 deg on the direction)
    assert math.degrees(math.atan2(v, u)) % 180 == pytest.approx(60.0, abs=1e-4)


def test_spreading_function_is_normalised_with_the_right_first_moment():
    th = np.linspace(-math.pi, math.pi, 20001)
    for s in (1.0, 10.0, 75.0):
        d = np.exp(cos2s_log_density(th, s))
        assert np.trapezoid(d, th) == pytest.approx(1.0, rel=1e-6)
        # Longuet-Higgins et al. (1963): first circular moment s / (s + 1)
        assert np.trapezoid(d * np.cos(th), th) == pytest.approx(s / (s + 1), rel=1e-6)


# ---------------------------------------------------------------- dispersion
@pytest.mark.parametrize("depth", [0.5, 2.0, 10.0, 100.0, math.inf])
def test_dispersion_relation_is_exact(depth):
    omega = np.array([0.05, 0.2, 0.6, 1.0, 2.5, 6.0, 15.0])
    k = wavenumber(omega, depth, G)
    for wi, ki in zip(omega, k, strict=True):
        if math.isinf(depth):
            ref = wi**2 / G
        else:
            ref = brentq(
                lambda kk, wi=wi: G * kk * math.tanh(kk * depth) - wi**2,
                1e-12,
                1e4,
                xtol=1e-15,
                rtol=1e-14,
            )
        assert ki == pytest.approx(ref, rel=1e-12)
    # and the residual of omega^2 = g k tanh(k h) is at rounding level
    th = np.ones_like(k) if math.isinf(depth) else np.tanh(k * depth)
    np.testing.assert_allclose(G * k * th, omega**2, rtol=1e-13)


def test_finite_depth_spec_uses_the_finite_depth_wavenumber():
    field = build([{"type": "regular", "amplitude": 0.2, "period": 5.0, "depth": 3.0}], CTX)
    k = field.components.k[0]
    # shallow-ish: kh ~ 0.8, far from the deep-water value (2 pi / 5)^2 / g = 0.161
    assert G * k * math.tanh(3.0 * k) == pytest.approx((2 * math.pi / 5.0) ** 2, rel=1e-13)
    assert field.info().extra["parts"][0]["wavelength"] == pytest.approx(2 * math.pi / k)


# ---------------------------------------------------------------- kinematics
def test_slope_and_rate_agree_with_central_differences():
    field = build([SEA, {"type": "swell", "hs": 0.8, "tp": 13.0, "direction_deg": 80.0}], CTX)
    rng = np.random.default_rng(3)
    p = np.column_stack([rng.uniform(-200, 200, (50, 2)), np.zeros(50)])
    t, h, dt = 33.3, 0.02, 0.01

    def eta(q, tt):
        return field.sample(q, tt)["elevation"]

    s = field.sample(p, t)
    dx = (eta(p + [h, 0, 0], t) - eta(p - [h, 0, 0], t)) / (2 * h)
    dy = (eta(p + [0, h, 0], t) - eta(p - [0, h, 0], t)) / (2 * h)
    de = (eta(p, t + dt) - eta(p, t - dt)) / (2 * dt)
    # Central-difference error ~ (k h)^2 / 6 * |slope| < 1e-5 relative (k < 1 rad/m); the
    # single-precision phase adds ~1e-6 m / (2 h) = 5e-5 absolute.  Slopes are ~0.1, rates ~1.
    np.testing.assert_allclose(s["slope"][:, 0], dx, atol=2e-4)
    np.testing.assert_allclose(s["slope"][:, 1], dy, atol=2e-4)
    np.testing.assert_allclose(s["elevation_rate"], de, atol=2e-4)
    assert np.std(s["slope"]) > 0.01 and np.std(s["elevation_rate"]) > 0.1  # not trivially zero


def test_orbital_velocity_decays_as_exp_kz_in_deep_water():
    a, period = 0.5, 6.0
    field = build([{"type": "regular", "amplitude": a, "period": period}], CTX)
    omega = 2 * math.pi / period
    k = omega**2 / G
    # At k x = pi/2 and t = 0, psi = pi/2: eta = 0 there, so z' = z.
    x = math.pi / 2 / k
    z = np.array([-0.5, -1.0, -2.0, -5.0, -10.0, -20.0])
    p = np.column_stack([np.full(z.size, x), np.zeros(z.size), z])
    s = field.sample(p, 0.0)
    assert np.max(np.abs(s["elevation"])) < 1e-6
    # w = a omega exp(k z) sin psi with sin psi = 1 (float32 phase: 1e-6 relative)
    np.testing.assert_allclose(s["velocity"][:, 2], a * omega * np.exp(k * z), rtol=1e-5)
    np.testing.assert_allclose(s["velocity"][:, 0], 0.0, atol=1e-6)
    # d u/dt = a omega^2 exp(kz) sin psi
    np.testing.assert_allclose(s["acceleration"][:, 0], a * omega**2 * np.exp(k * z), rtol=1e-5)
    # Anywhere under the surface, deep-water orbits are circles: |u| = a omega exp(k (z - eta))
    # (Wheeler stretching); above the surface everything is zero.
    rng = np.random.default_rng(1)
    q = np.column_stack([rng.uniform(0, 100, 200), rng.uniform(0, 100, 200), -rng.random(200) * 5])
    s = field.sample(q, 4.2)
    speed = np.hypot(s["velocity"][:, 0], s["velocity"][:, 2])
    wet = q[:, 2] <= s["elevation"]  # points in a trough can be above the surface
    assert wet.sum() > 150
    ref = a * omega * np.exp(k * (q[:, 2] - s["elevation"]))
    np.testing.assert_allclose(speed[wet], ref[wet], rtol=1e-5)
    assert np.all(speed[~wet] == 0.0)
    above = q.copy()
    above[:, 2] = s["elevation"] + 0.01
    s2 = field.sample(above, 4.2)
    assert np.all(s2["velocity"] == 0.0) and np.all(s2["acceleration"] == 0.0)


def test_finite_depth_vertical_velocity_profile():
    a, period, h = 0.2, 5.0, 4.0
    field = build([{"type": "regular", "amplitude": a, "period": period, "depth": h}], CTX)
    omega = 2 * math.pi / period
    k = field.components.k[0]
    x = math.pi / 2 / k  # eta = 0, sin psi = 1
    z = np.array([-0.5, -2.0, -3.5, -4.0])
    s = field.sample(np.column_stack([np.full(4, x), np.zeros(4), z]), 0.0)
    # Airy theory: w = a omega sinh(k (z + h)) / sinh(k h) sin psi (DNV-RP-C205 Sec. 3.2)
    ref = a * omega * np.sinh(k * (z + h)) / np.sinh(k * h)
    np.testing.assert_allclose(s["velocity"][:, 2], ref, rtol=1e-5, atol=1e-7)
    assert abs(s["velocity"][-1, 2]) < 1e-7  # no flow through the sea bed


def test_sample_returns_every_key_with_the_contract_shapes():
    field = build_field("waves", [SEA], CTX)
    for n in (0, 1, 5000):  # 5000 points: several internal chunks
        s = field.sample(np.zeros((n, 3)), 1.0)
        assert set(SAMPLE_KEYS["waves"]) <= set(s)
        for key, shape in SAMPLE_KEYS["waves"].items():
            assert s[key].shape == (n, *shape)
    with pytest.raises(ValueError, match="NaN"):
        field.sample(np.array([[0.0, np.nan, 0.0]]), 0.0)


def test_chunked_and_single_point_samples_agree():
    field = build([SEA], CTX)
    rng = np.random.default_rng(5)
    p = np.column_stack([rng.uniform(-30, 30, (300, 2)), -rng.random(300)])
    batch = field.sample(p, 9.0)
    for i in (0, 123, 299):
        one = field.sample(p[i : i + 1], 9.0)
        for key in batch:
            # the phase is reduced about the batch centroid: float32 rounding differs (~1e-6)
            np.testing.assert_allclose(one[key][0], batch[key][i], atol=2e-5)


def test_the_sea_does_not_repeat():
    field = build([SEA], CTX)
    c = field.components
    assert np.unique(c.omega).size == c.size  # every component has its own frequency
    # Time autocorrelation of eta at a point, exactly: R(tau) = sum a^2/2 cos(omega tau) / m0.
    tau = np.arange(60.0, 3 * 3600.0, 0.5)  # 0.5 s: a quarter of the shortest period

    def max_corr(omega: np.ndarray) -> float:
        w = c.amplitude**2 / 2
        r = [
            np.cos(np.multiply.outer(tau[i : i + 2048], omega)) @ w
            for i in range(0, tau.size, 2048)
        ]
        return float(np.max(np.abs(np.concatenate(r))) / w.sum())

    # No lag from 1 min to 3 h brings the surface back: |R| stays at the level of a random sum
    # of 256 terms (0.26-0.34 over 4 seeds while choosing the bound).
    assert max_corr(c.omega) < 0.5
    # whereas equally spaced frequencies over the same band repeat after 2 pi / d omega (~3 min)
    equal = np.linspace(c.omega.min(), c.omega.max(), c.size)
    assert max_corr(equal) > 0.99
    # and the sampled series agrees: eta(t) and eta(t + lag) are uncorrelated
    p = np.array([[0.0, 0.0, 0.0]])
    ts = np.arange(0.0, 600.0, 0.5)
    e0 = np.array([field.sample(p, t)["elevation"][0] for t in ts])
    for lag in (1800.0, 10800.0):
        e1 = np.array([field.sample(p, t + lag)["elevation"][0] for t in ts])
        assert abs(np.corrcoef(e0, e1)[0, 1]) < 0.5


# ---------------------------------------------------------------- determinism
def test_same_seed_same_sea_other_seed_other_sea():
    p = np.random.default_rng(0).uniform(-50, 50, (100, 3)) * [1, 1, 0]
    a = build([SEA], ctx(11)).sample(p, 5.0)
    b = build([SEA], ctx(11)).sample(p, 5.0)
    c = build([SEA], ctx(12)).sample(p, 5.0)
    d = build([{**SEA, "seed": 1}], ctx(11)).sample(p, 5.0)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    # other seeds: independent seas, the rms difference is ~ sqrt(2) std(eta) = 0.7 m
    for other in (c, d):
        assert np.sqrt(np.mean((a["elevation"] - other["elevation"]) ** 2)) > 0.3


def test_info_reports_spectrum_hs_tp_direction_components_seed():
    field = build([SEA, {"type": "regular", "height": 0.5, "period": 4.0}], CTX)
    info = field.info()
    assert info.kind == "waves" and info.seed == 7
    ex = info.extra
    assert ex["spectra"] == ["jonswap", "regular"]
    assert ex["n_components"] == 64 * 4 + 1
    # the whole component table travels (as JSON for a remote client): rebuilding the sea from
    # it gives the same surface to rounding
    table = json.loads(json.dumps(ex["components"]))
    c = Components(
        amplitude=np.array(table["amplitude_m"]),
        omega=np.array(table["omega_rad_s"]),
        k=np.array(table["k_rad_m"]),
        theta=np.array(table["theta_rad"]),
        phase=np.array(table["phase_rad"]),
    )
    assert c.size == 257
    p = np.array([[3.0, -40.0, 0.0], [120.0, 7.0, 0.0]])
    x, y = p[:, 0:1], p[:, 1:2]
    eta = np.cos(c.k * (x * np.cos(c.theta) + y * np.sin(c.theta)) - c.omega * 5.0 + c.phase)
    # single-precision cos (2e-7) summed over the components: 3e-7 sum |a| bounds the error
    bound = 3e-7 * np.abs(c.amplitude).sum()
    np.testing.assert_allclose(field.sample(p, 5.0)["elevation"], eta @ c.amplitude, atol=bound)
    assert ex["tp"] == 8.0 and ex["direction_deg"] == 30.0
    # Hs of the sum: 4 sqrt(m0_jonswap + a^2 / 2)
    assert ex["hs"] == pytest.approx(4 * math.sqrt(field.components.m0))


# ---------------------------------------------------------------- wind seas
def test_fetch_limited_and_fully_developed_wind_seas():
    u, fetch = 10.0, 100e3
    hs, tp, developed = fetch_limited(u, fetch, G)
    x = G * fetch / u**2
    # JONSWAP growth laws (Hasselmann et al. 1973): g Hs / U^2 = 1.6e-3 X^0.5, fp U/g = 3.5 X^-0.33
    assert not developed
    assert hs == pytest.approx(1.6e-3 * math.sqrt(x) * u**2 / G, rel=1e-12)  # 1.615 m
    assert hs == pytest.approx(1.615, abs=1e-3)
    assert 1.0 / tp == pytest.approx(3.5 * x**-0.33 * G / u, rel=1e-12)
    # Pierson-Moskowitz: Hs = 0.21 U19.5^2/g, omega_p = 0.877 g / U19.5, U19.5 = 1.026 U10
    hs_pm, tp_pm = pierson_moskowitz_from_wind(u, G)
    assert hs_pm == pytest.approx(0.21 * (1.026 * u) ** 2 / G, rel=1e-12)  # 2.25 m
    assert 2 * math.pi / tp_pm == pytest.approx(0.877 * G / (1.026 * u), rel=1e-12)
    # an ocean-size fetch is fully developed: the PM sea
    assert fetch_limited(u, 5e6, G) == (hs_pm, tp_pm, True)
    s = spectrum_of(WindSeaSpec(type="wind_sea", wind_speed=u, fetch=fetch))
    assert s.hs == pytest.approx(hs, rel=1e-6) and s.tp == pytest.approx(tp, rel=1e-12)
    pm = build([{"type": "pierson_moskowitz", "wind_speed": u}], CTX)
    assert pm.info().extra["parts"][0]["hs_target"] == pytest.approx(hs_pm, rel=1e-6)


# ---------------------------------------------------------------- grid
def test_height_grid_matches_point_samples():
    field = build([SEA], CTX)
    g = height_grid(field, 10.0, -20.0, 40.0, 9, 3.0)
    assert g["x"].shape == (9,) and g["elevation"].shape == (9, 9)
    assert g["x"][0] == -10.0 and g["y"][-1] == 0.0
    xx, yy = np.meshgrid(g["x"], g["y"])
    pts = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(81)])
    ref = field.sample(pts, 3.0)["elevation"].reshape(9, 9)
    np.testing.assert_allclose(g["elevation"], ref, atol=1e-5)  # float32 phase in sample()
    np.testing.assert_allclose(field.elevation(pts[:, 0], pts[:, 1], 3.0), ref.ravel(), atol=1e-5)
    # Gerstner look: for one deep-water wave the surface displacement circle has radius a
    reg = build([{"type": "regular", "amplitude": 0.3, "period": 5.0}], CTX)
    d = height_grid(reg, 0.0, 0.0, 50.0, 64, 1.0, displacement=True)
    np.testing.assert_allclose(np.hypot(d["dx"], d["elevation"]), 0.3, rtol=1e-9)
    with pytest.raises(ValueError, match="n must be"):
        height_grid(field, 0.0, 0.0, 10.0, 100000, 0.0)
    # any rectangle: 7 x 3 points over 60 x 12 m
    r = height_grid(field, 5.0, 1.0, 60.0, 7, 3.0, ny=3, size_y=12.0)
    assert r["elevation"].shape == (3, 7) and r["y"][0] == -5.0 and r["x"][-1] == 35.0
    xx, yy = np.meshgrid(r["x"], r["y"])
    pts = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(21)])
    np.testing.assert_allclose(
        r["elevation"], field.sample(pts, 3.0)["elevation"].reshape(3, 7), atol=1e-5
    )  # single-precision cos in sample(), as above


def test_compiled_sums_match_numpy_to_rounding():
    """The kernels' polynomial cos/sin/exp against numpy's direct superposition (Airy sums of
    docs/waves.md), finite depth, points above and below the surface.  The polynomials are
    single precision (cos, sin within 2e-7; the depth factors double in finite depth), so each
    sum is within 3e-7 of the sum of its weights' magnitudes."""
    h = 12.0
    field = build([{**SEA, "depth": h}], ctx(3))
    c = field.components
    rng = np.random.default_rng(11)
    p = np.column_stack([rng.uniform(-3e3, 3e3, (400, 2)), rng.uniform(-h, 1.0, 400)])
    t = 1234.5
    s = field.sample(p, t)
    kx, ky = c.k * np.cos(c.theta), c.k * np.sin(c.theta)
    psi = np.outer(p[:, 0], kx) + np.outer(p[:, 1], ky) - c.omega * t + c.phase
    cos, sin = np.cos(psi), np.sin(psi)
    eta = cos @ c.amplitude

    def tol(w):
        return 3e-7 * np.abs(w).sum()

    np.testing.assert_allclose(s["elevation"], eta, atol=tol(c.amplitude))
    np.testing.assert_allclose(
        s["slope"][:, 0], -sin @ (c.amplitude * kx), atol=tol(c.amplitude * kx)
    )
    aw_ = c.amplitude * c.omega
    np.testing.assert_allclose(s["elevation_rate"], sin @ aw_, atol=tol(aw_))
    zs = np.clip(h * (p[:, 2] - eta) / (h + eta), -h, 0.0)[:, None]
    fc = np.cosh(c.k * (zs + h)) / np.sinh(c.k * h)
    fs = np.sinh(c.k * (zs + h)) / np.sinh(c.k * h)
    aw = c.amplitude * c.omega
    wet = p[:, 2] <= eta
    u = np.where(wet, (fc * cos) @ (aw * np.cos(c.theta)), 0.0)
    w = np.where(wet, (fs * sin) @ aw, 0.0)
    az = np.where(wet, -(fs * cos) @ (aw * c.omega), 0.0)
    assert 50 < wet.sum() < 400
    # the stretched depth uses the computed eta: its error moves Fc, Fs by k * 3e-7 sum |a|
    eps = tol(aw) * (1 + c.k.max() * np.abs(c.amplitude).sum())
    np.testing.assert_allclose(s["velocity"][:, 0], u, atol=eps)
    np.testing.assert_allclose(s["velocity"][:, 2], w, atol=eps)
    np.testing.assert_allclose(s["acceleration"][:, 2], az, atol=eps * c.omega.max())


# ---------------------------------------------------------------- config errors
@pytest.mark.parametrize(
    ("specs", "key", "words"),
    [
        ([SEA, {"type": "tsunami"}], "fields.waves[1].type", "one of"),
        ([{**SEA, "hs": -1.0}], "fields.waves[0].hs", "greater than 0"),
        ([{**SEA, "colour": "blue"}], "fields.waves[0].colour", "unknown key"),
        ([{"type": "regular", "period": 5.0}], "fields.waves[0]", "exactly one of"),
        ([{"type": "pierson_moskowitz", "hs": 1.0}], "fields.waves[0]", "either both"),
        ([SEA, {**SEA, "depth": 5.0}], "fields.waves[1].depth", "same depth"),
        ([{**SEA, "omega_range": [2.0, 1.0]}], "fields.waves[0]", "omega_range"),
        (["jonswap"], "fields.waves[0]", "mapping"),
    ],
)
def test_bad_specs_name_file_and_key(specs, key, words):
    with pytest.raises(ConfigError) as err:
        build(specs, CTX)
    assert err.value.file == "sea.yaml"
    assert err.value.key == key
    assert words in err.value.expected


@pytest.mark.parametrize(
    "spec",
    [
        {"type": "pierson_moskowitz", "hs": 1.0, "tp": 5.0},
        {"type": "swell", "hs": 0.7, "tp": 14.0},
        {"type": "wind_sea", "wind_speed": 8.0, "fetch": 20e3},
        {"type": "jonswap", "hs": 3.0, "tp": 10.0, "gamma": 7.0, "n_frequencies": 16},
    ],
)
def test_every_spectrum_type_keeps_its_variance(spec):
    part = build([spec], CTX).info().extra["parts"][0]
    # the band leaves out 0.51 % of the variance: Hs of the table 0.26 % low (allow 0.5 %)
    assert part["hs"] == pytest.approx(part["hs_target"] * math.sqrt(1 - 5.1e-3), rel=1e-3)


def test_a_bad_spec_in_a_scenario_file_names_that_file(tmp_path):
    from wakefield.config.scenario import load_scenario
    from wakefield.fields.registry import scenario_field

    path = tmp_path / "bad.yaml"
    path.write_text(
        "name: bad\nfields:\n  waves:\n    - {type: jonswap, hs: 1.0, tp: 6.0}\n"
        "    - {type: jonswap, hs: 1.0, tp: -6.0}\n"
    )
    loaded = load_scenario(path)
    with pytest.raises(ConfigError) as err:
        scenario_field(loaded, "waves")
    assert err.value.file == str(path.resolve()) and err.value.key == "fields.waves[1].tp"
