"""Sensor models: noise statistics, biases, rates, seeding, IMU kinematics, laser geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wakefield.config.loader import validate
from wakefield.config.scenario import GeoOrigin
from wakefield.errors import ConfigError
from wakefield.geo import geodetic_to_enu
from wakefield.models.sensors import (
    Gnss,
    GnssConfig,
    Imu,
    ImuConfig,
    Laser,
    LaserConfig,
    SensorsConfig,
    sensor_rng,
)

ORIGIN = GeoOrigin(lat_deg=-30.0826, lon_deg=-51.0566, alt_m=10.0)
LEVEL = np.array([0.0, 0.0, 0.0, 1.0])
N = 20_000
# The sample standard deviation of N normal draws has a relative standard error 1 / sqrt(2 N)
# = 0.5 %; the 3 % tolerances below are six of those, and the mean checks use 5 sigma / sqrt(N).
STD_TOL = 0.03


def quat_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()  # x, y, z, w


def gnss_samples(cfg: GnssConfig, seed: int = 0, n: int = N) -> np.ndarray:
    g = Gnss(cfg, ORIGIN, sensor_rng(seed, 0, "gnss", cfg.seed))
    p_true = np.array([30.0, -20.0, 0.0])
    fixes = [g.measure(k / cfg.rate_hz, p_true, np.array([1.0, 0.5, 0.0])) for k in range(n)]
    geo = np.array([[m["lat_deg"], m["lon_deg"], m["alt_m"]] for m in fixes])
    e, nn, u = geodetic_to_enu(geo[:, 0], geo[:, 1], geo[:, 2], ORIGIN)  # one vectorised call
    vel = np.array([m["vel_ned"] for m in fixes])
    out = np.column_stack([e, nn, u, vel])
    return out - [*p_true, 0.5, 1.0, 0.0]  # errors; vel_ned = (north, east, down)


def test_gnss_noise_and_bias() -> None:
    # 10 000 fixes: the std's relative standard error is 0.7 %, so the 3 % tolerance is over
    # four of those.
    cfg = GnssConfig(horizontal_std=0.3, vertical_std=0.8, velocity_std=0.05, bias=(1.0, -2.0, 0))
    n = 10_000
    err = gnss_samples(cfg, n=n)
    std = err.std(axis=0)
    assert std[0] == pytest.approx(0.3, rel=STD_TOL) and std[1] == pytest.approx(0.3, rel=STD_TOL)
    assert std[2] == pytest.approx(0.8, rel=STD_TOL)
    np.testing.assert_allclose(std[3:], 0.05, rtol=STD_TOL)
    mean = err.mean(axis=0)
    np.testing.assert_allclose(mean[:3], [1.0, -2.0, 0.0], atol=5 * 0.8 / math.sqrt(n))
    np.testing.assert_allclose(mean[3:], 0.0, atol=5 * 0.05 / math.sqrt(n))


def test_gnss_noiseless_fix_and_random_walk() -> None:
    cfg = GnssConfig(horizontal_std=0, vertical_std=0, velocity_std=0)
    err = gnss_samples(cfg, n=10)
    np.testing.assert_allclose(err, 0.0, atol=1e-6)  # exact conversion: < 1 um
    # random walk: after T seconds the spread per axis is sigma_rw sqrt(T)
    cfg = GnssConfig(horizontal_std=0, vertical_std=0, velocity_std=0, random_walk=0.1, rate_hz=0.1)
    ends = []
    for seed in range(400):
        err = gnss_samples(cfg, seed=seed, n=11)  # 100 s
        ends.append(err[-1, :2])
    # 800 draws: relative standard error of the std 2.5 %; allow 4 of those
    assert np.std(ends) == pytest.approx(0.1 * math.sqrt(100.0), rel=0.10)


def test_gnss_latency_and_lever_arm() -> None:
    cfg = GnssConfig(horizontal_std=0, vertical_std=0, velocity_std=0, latency=0.4, rate_hz=5)
    g = Gnss(cfg, ORIGIN, sensor_rng(0, 0, "gnss"))
    got = []
    for k in range(10):
        t = k * 0.2
        got.append(g.measure(t, np.array([t, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])))
    assert got[0] is None and got[1] is None  # nothing older than 0.4 s yet
    assert got[2]["t"] == pytest.approx(0.0) and got[9]["t"] == pytest.approx(1.4)
    assert got[9]["fix"] == 3  # a 3-D fix
    e, _, _ = geodetic_to_enu(got[9]["lat_deg"], got[9]["lon_deg"], got[9]["alt_m"], ORIGIN)
    assert float(e) == pytest.approx(1.4, abs=1e-6)  # the position of 0.4 s earlier
    # antenna 0.5 m forward on a boat heading north (yaw 90 deg) spinning at 1 rad/s
    cfg = GnssConfig(horizontal_std=0, vertical_std=0, velocity_std=0, position=(0.5, 0, 0))
    g = Gnss(cfg, ORIGIN, sensor_rng(0, 0, "gnss"))
    m = g.measure(0.0, np.zeros(3), np.zeros(3), quat_rpy(0, 0, math.pi / 2), np.array([0, 0, 1.0]))
    e, n, _ = geodetic_to_enu(m["lat_deg"], m["lon_deg"], m["alt_m"], ORIGIN)
    assert (float(e), float(n)) == pytest.approx((0.0, 0.5), abs=1e-6)
    # omega x r = 0.5 m/s to the boat's port = west: vel_ned = (0, -0.5, 0)
    np.testing.assert_allclose(m["vel_ned"], [0.0, -0.5, 0.0], atol=1e-12)


def test_same_seed_same_series_and_independent_streams() -> None:
    cfg = GnssConfig()
    a = gnss_samples(cfg, seed=7, n=50)
    b = gnss_samples(cfg, seed=7, n=50)
    c = gnss_samples(cfg, seed=8, n=50)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # the same scenario seed gives different streams to different sensors and boats
    x = sensor_rng(7, 0, "gnss").normal(size=5)
    assert not np.allclose(x, sensor_rng(7, 0, "imu").normal(size=5))
    assert not np.allclose(x, sensor_rng(7, 1, "gnss").normal(size=5))
    assert not np.allclose(x, sensor_rng(7, 0, "gnss", 1).normal(size=5))


@pytest.mark.parametrize("rate", [5.0, 10.0, 100.0])
def test_rates(rate: float) -> None:
    # stepping at 1 kHz for 10 s, a sensor at `rate` is due exactly rate * 10 times, evenly
    g = Imu(ImuConfig(rate_hz=rate), sensor_rng(0, 0, "imu"))
    times = [k * 1e-3 for k in range(10_000) if g.due(k * 1e-3)]
    assert len(times) == round(rate * 10)
    np.testing.assert_allclose(np.diff(times), 1.0 / rate, atol=1e-9)


def test_imu_at_rest_reads_plus_g_with_noise_std_from_density() -> None:
    cfg = ImuConfig(
        rate_hz=100,
        accel_noise_density=2e-3,
        gyro_noise_density=1.7e-4,
        accel_bias=(0.05, -0.02, 0.0),
        gyro_bias=(0.0, 0.0, 0.01),
    )
    imu = Imu(cfg, sensor_rng(0, 0, "imu"), g=9.81)
    acc, gyr = [], []
    for k in range(N):
        m = imu.measure(k / 100.0, np.zeros(3), LEVEL, np.zeros(3))
        acc.append(m["accel"])
        gyr.append(m["gyro"])
    acc, gyr = np.array(acc), np.array(gyr)
    # per-sample std = density * sqrt(rate): 0.02 m/s^2 and 1.7e-3 rad/s
    np.testing.assert_allclose(acc.std(axis=0), 2e-3 * 10, rtol=STD_TOL)
    np.testing.assert_allclose(gyr.std(axis=0), 1.7e-4 * 10, rtol=STD_TOL)
    # specific force at rest, level: +g up, plus the bias
    np.testing.assert_allclose(acc.mean(axis=0), [0.05, -0.02, 9.81], atol=5 * 0.02 / math.sqrt(N))
    np.testing.assert_allclose(gyr.mean(axis=0), [0, 0, 0.01], atol=5 * 1.7e-3 / math.sqrt(N))


def test_imu_kinematics() -> None:
    cfg = ImuConfig(
        accel_noise_density=0,
        gyro_noise_density=0,
        magnetometer=True,
        mag_noise_std=0,
        mag_field=(0.0, 2e-5, -4e-5),
    )
    imu = Imu(cfg, sensor_rng(0, 0, "imu"), g=9.81)
    # roll +90 deg (FLU: starboard side down, port up): the body y axis points up
    m = imu.measure(0.0, np.zeros(3), quat_rpy(math.pi / 2, 0, 0), np.zeros(3))
    np.testing.assert_allclose(m["accel"], [0.0, 9.81, 0.0], atol=1e-12)
    # pitched bow-down by 30 deg (pitch +30 deg about y_port): x axis tilts down, reads -g sin
    m = imu.measure(0.0, np.zeros(3), quat_rpy(0, math.radians(30), 0), np.zeros(3))
    np.testing.assert_allclose(
        m["accel"], [-9.81 * 0.5, 0, 9.81 * math.cos(math.radians(30))], atol=1e-12
    )
    # accelerating east at 2 m/s^2 while heading east: surge specific force +2
    m = imu.measure(0.0, np.array([2.0, 0, 0]), LEVEL, np.zeros(3))
    np.testing.assert_allclose(m["accel"], [2.0, 0, 9.81], atol=1e-12)
    # heading north (yaw 90): the magnetometer's x axis sees the north component
    m = imu.measure(0.0, np.zeros(3), quat_rpy(0, 0, math.pi / 2), np.array([0, 0, 0.3]))
    np.testing.assert_allclose(m["mag"], [2e-5, 0.0, -4e-5], atol=1e-18)
    np.testing.assert_allclose(m["gyro"], [0, 0, 0.3], atol=1e-15)


def test_imu_lever_arm() -> None:
    # 1 m ahead of the origin, turning at 2 rad/s: centripetal -omega^2 r = -4 m/s^2 along x;
    # angular acceleration 0.5 rad/s^2 about z: tangential +0.5 m/s^2 along y
    cfg = ImuConfig(accel_noise_density=0, gyro_noise_density=0, position=(1.0, 0.0, 0.0))
    imu = Imu(cfg, sensor_rng(0, 0, "imu"), g=9.81)
    m = imu.measure(0.0, np.zeros(3), LEVEL, np.array([0, 0, 2.0]), np.array([0, 0, 0.5]))
    np.testing.assert_allclose(m["accel"], [-4.0, 0.5, 9.81], atol=1e-12)


def test_imu_bias_random_walk() -> None:
    cfg = ImuConfig(
        accel_noise_density=0, gyro_noise_density=0, gyro_bias_random_walk=0.01, rate_hz=10
    )
    finals = []
    for seed in range(300):
        imu = Imu(cfg, sensor_rng(seed, 0, "imu"))
        for k in range(101):  # 10 s
            m = imu.measure(k / 10.0, np.zeros(3), LEVEL, np.zeros(3))
        finals.extend(m["gyro"])
    # 900 draws: std error 2.4 %; allow about 4 of those
    assert np.std(finals) == pytest.approx(0.01 * math.sqrt(10.0), rel=0.10)


def wall_ray_fn(x_wall: float):
    """Hit fraction of rays against the plane x = x_wall (world)."""

    def fn(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        d = ends[:, 0] - starts[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = (x_wall - starts[:, 0]) / d
        return np.where((f >= 0) & (f <= 1), f, 1.0)

    return fn


def circle_ray_fn(cx: float, cy: float, r: float):
    """Hit fraction of rays against a vertical cylinder (a bridge pillar)."""

    def fn(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        d = (ends - starts)[:, :2]
        o = starts[:, :2] - (cx, cy)
        a = (d * d).sum(1)
        b = 2 * (o * d).sum(1)
        c = (o * o).sum(1) - r * r
        disc = b * b - 4 * a * c
        f = np.full(len(a), 1.0)
        ok = disc >= 0
        t = (-b[ok] - np.sqrt(disc[ok])) / (2 * a[ok])
        f[ok] = np.where((t >= 0) & (t <= 1), t, 1.0)
        return f

    return fn


def test_laser_against_a_wall() -> None:
    cfg = LaserConfig(n_rays=181, fov_deg=180, range_max=30, noise_std=0, position=(0, 0, 0))
    las = Laser(cfg, sensor_rng(0, 0, "laser"))
    m = las.measure(0.0, np.zeros(3), LEVEL, wall_ray_fn(5.0))
    ang = m["angle_min"] + m["angle_increment"] * np.arange(181)
    assert m["angle_min"] == pytest.approx(-math.pi / 2)
    assert m["angle_increment"] == pytest.approx(math.pi / 180)
    r = np.array([np.nan if x is None else x for x in m["ranges"]])
    # analytic: 5 / cos(theta) where that is within 30 m (|theta| < acos(1/6) = 80.4 deg)
    inside = np.abs(ang) < math.acos(5 / 30) - 1e-9
    np.testing.assert_allclose(r[inside], 5 / np.cos(ang[inside]), rtol=1e-12)
    assert np.all(np.isnan(r[~inside]))  # no return: JSON null
    assert inside.sum() == 161


def test_laser_mount_pose_noise_and_pillar() -> None:
    # boat at (1, 2) heading north, laser 0.5 m forward turned 90 deg to port (looking west);
    # pillar of radius 1 m at (-4, 2.5)
    cfg = LaserConfig(n_rays=1, position=(0.5, 0, 0.2), yaw_deg=90, noise_std=0.0)
    las = Laser(cfg, sensor_rng(0, 0, "laser"))
    q = quat_rpy(0, 0, math.pi / 2)
    m = las.measure(0.0, np.array([1.0, 2.0, 0.0]), q, circle_ray_fn(-4.0, 2.5, 1.0))
    # laser at (1, 2.5); ray west; pillar surface at x = -3: range 4 m
    assert m["ranges"][0] == pytest.approx(4.0, abs=1e-12)
    # with noise: std as configured, mean unbiased
    cfg = LaserConfig(n_rays=360, fov_deg=360, noise_std=0.02, position=(0, 0, 0), range_max=10)
    las = Laser(cfg, sensor_rng(0, 0, "laser"))
    r = []
    for _ in range(50):
        m = las.measure(0.0, np.zeros(3), LEVEL, inside_circle)
        r.extend(m["ranges"])
    r = np.array(r)
    # 18 000 draws: std error 0.5 %
    assert r.std() == pytest.approx(0.02, rel=STD_TOL)
    assert r.mean() == pytest.approx(3.0, abs=5 * 0.02 / math.sqrt(len(r)))
    assert m["angle_increment"] == pytest.approx(2 * math.pi / 360)  # no repeated ray at 360 deg


def inside_circle(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Rays from the centre of a circular basin of radius 3 m: every ray hits at 3 m."""
    return 3.0 / np.linalg.norm(ends - starts, axis=1)


def test_laser_range_limits() -> None:
    cfg = LaserConfig(n_rays=3, fov_deg=90, range_min=0.5, range_max=10, noise_std=0)
    las = Laser(cfg, sensor_rng(0, 0, "laser"))
    m = las.measure(0.0, np.zeros(3), LEVEL, lambda s, e: np.array([0.02, 0.5, 1.0]))
    assert m["ranges"] == [None, pytest.approx(5.0), None]  # 0.2 m < range_min; no hit


def test_sensor_config_errors_name_the_key() -> None:
    with pytest.raises(ConfigError) as e:
        validate(SensorsConfig, {"gnss": {"rate_hz": -1}}, file="boats/a.yaml", key="sensors")
    assert e.value.key == "sensors.gnss.rate_hz"
    with pytest.raises(ConfigError) as e:
        validate(SensorsConfig, {"imu": {"noise": 1}}, file="boats/a.yaml", key="sensors")
    assert e.value.key == "sensors.imu.noise" and "unknown key" in e.value.expected
    s = validate(SensorsConfig, {"laser": {"n_rays": 90}}, file="boats/a.yaml", key="sensors")
    assert s.gnss is None and s.laser.n_rays == 90
