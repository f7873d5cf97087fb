"""Sensor models: GNSS receiver, IMU (accelerometer, gyroscope, magnetometer), 2-D laser scanner.

Each sensor is configured in the boat file (``sensors:``), draws its noise from its own
``numpy.random.Generator`` (same seed, same series) and returns the JSON-ready dict published on
``wakefield/<world>/boats/<id>/sensors/<name>``.  Frames: world ENU, body FLU.  SI units: m, m/s,
m/s^2, rad, rad/s, tesla.

Rates: ``due(t)`` is True once per sample period (the engine calls it every step and measures when
it says so); the first sample is at t = 0.
"""

from __future__ import annotations

import math
import zlib
from collections import deque
from collections.abc import Callable

import numpy as np
from pydantic import Field

from wakefield.config.loader import Strict
from wakefield.config.scenario import GeoOrigin
from wakefield.geo import enu_to_geodetic, enu_to_ned

Vec3 = tuple[float, float, float]


class GnssConfig(Strict):
    """GNSS receiver.  Position noise is white plus an optional random walk (m/sqrt(s))."""

    name: str = "gnss"
    rate_hz: float = Field(5.0, gt=0, le=1000)
    horizontal_std: float = Field(0.5, ge=0, description="white noise per horizontal axis, m")
    vertical_std: float = Field(1.0, ge=0, description="white noise, m")
    velocity_std: float = Field(0.05, ge=0, description="white noise per axis, m/s")
    bias: Vec3 = (0.0, 0.0, 0.0)  # constant position offset, ENU, m
    random_walk: float = Field(0.0, ge=0, description="position random walk, m/sqrt(s)")
    latency: float = Field(0.0, ge=0, le=5, description="delay of the published fix, s")
    position: Vec3 = (0.0, 0.0, 0.0)  # antenna, body frame, m
    seed: int = 0  # added to the scenario seed


class ImuConfig(Strict):
    """IMU.  Noise densities are continuous white noise (per sqrt(Hz)): the per-sample standard
    deviation is density * sqrt(rate_hz).  Bias instability as a random walk (per sqrt(s))."""

    name: str = "imu"
    rate_hz: float = Field(100.0, gt=0, le=1000)
    accel_noise_density: float = Field(2.0e-3, ge=0, description="m/s^2/sqrt(Hz)")
    gyro_noise_density: float = Field(1.7e-4, ge=0, description="rad/s/sqrt(Hz)")
    accel_bias: Vec3 = (0.0, 0.0, 0.0)  # m/s^2, body
    gyro_bias: Vec3 = (0.0, 0.0, 0.0)  # rad/s, body
    accel_bias_random_walk: float = Field(0.0, ge=0, description="m/s^2/sqrt(s)")
    gyro_bias_random_walk: float = Field(0.0, ge=0, description="rad/s/sqrt(s)")
    magnetometer: bool = False
    # Earth's field in the world frame ENU, T (default: a mid-latitude northern field).
    mag_field: Vec3 = (0.0, 2.0e-5, -4.3e-5)
    mag_noise_std: float = Field(2.0e-7, ge=0, description="T per axis")
    position: Vec3 = (0.0, 0.0, 0.0)  # body frame, m (lever arm to the body origin)
    seed: int = 0


class LaserConfig(Strict):
    """Planar laser range finder: ``n_rays`` rays over ``fov_deg`` in the sensor's x-y plane,
    centred on its forward axis (the sensor is mounted at ``position`` turned by ``yaw_deg``)."""

    name: str = "laser"
    rate_hz: float = Field(10.0, gt=0, le=1000)
    n_rays: int = Field(181, ge=1, le=4096)
    fov_deg: float = Field(180.0, gt=0, le=360)
    range_min: float = Field(0.1, ge=0)
    range_max: float = Field(30.0, gt=0)
    noise_std: float = Field(0.01, ge=0, description="range noise, m")
    position: Vec3 = (0.0, 0.0, 0.2)  # body frame, m
    yaw_deg: float = 0.0
    seed: int = 0


class SensorsConfig(Strict):
    """The ``sensors:`` block of a boat file; every sensor is optional."""

    gnss: GnssConfig | None = None
    imu: ImuConfig | None = None
    laser: LaserConfig | None = None


class _Rate:
    """Sampling clock: due(t) is True at t = 0, 1/rate, 2/rate, ... (first step at or after)."""

    def __init__(self, rate_hz: float) -> None:
        self.period = 1.0 / rate_hz
        self.k = 0

    @property
    def next_due(self) -> float:
        """The time of the next sample, s."""
        return self.k * self.period

    def _k_after(self, t: float) -> int:
        """The index of the sample that follows one taken at ``t`` (missed ones are skipped)."""
        return int(math.floor((t + 1e-9) / self.period)) + 1

    def due_after(self, t: float) -> float:
        """The time of the sample that follows one taken at ``t``, s."""
        return self._k_after(t) * self.period

    def due(self, t: float) -> bool:
        if t + 1e-9 >= self.k * self.period:
            # skip missed samples if the caller steps slower than the rate
            self.k = self._k_after(t)
            return True
        return False


def _rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix body -> world from a unit quaternion [x, y, z, w] (normalised here)."""
    x, y, z, w = (float(c) for c in q)
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    xx, yy, zz = x * x * s, y * y * s, z * z * s
    xy, xz, yz = x * y * s, x * z * s, y * z * s
    wx, wy, wz = w * x * s, w * y * s, w * z * s
    return np.array(
        (
            (1.0 - yy - zz, xy - wz, xz + wy),
            (xy + wz, 1.0 - xx - zz, yz - wx),
            (xz - wy, yz + wx, 1.0 - xx - yy),
        )
    )


def _rot_rows(q) -> tuple[float, ...]:
    """The rotation matrix of ``_rot`` as nine floats, row by row."""
    x, y, z, w = (float(c) for c in q)
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    xx, yy, zz = x * x * s, y * y * s, z * z * s
    xy, xz, yz = x * y * s, x * z * s, y * z * s
    wx, wy, wz = w * x * s, w * y * s, w * z * s
    return (
        1.0 - yy - zz, xy - wz, xz + wy,
        xy + wz, 1.0 - xx - zz, yz - wx,
        xz - wy, yz + wx, 1.0 - xx - yy,
    )  # fmt: skip


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


class Gnss:
    """GNSS receiver on the local tangent plane around ``origin``."""

    def __init__(self, cfg: GnssConfig, origin: GeoOrigin, rng: np.random.Generator) -> None:
        self.cfg, self.origin, self.rng = cfg, origin, rng
        self._rate = _Rate(cfg.rate_hz)
        self._walk = np.zeros(3)
        self._t_last: float | None = None
        self._queue: deque[dict] = deque()

    def due(self, t: float) -> bool:
        return self._rate.due(t)

    @property
    def next_due(self) -> float:
        """The time of the next sample, s (the engine steps up to it, not past)."""
        return self._rate.next_due

    def measure(
        self,
        t: float,
        position_world: np.ndarray,
        velocity_world: np.ndarray,
        quaternion: np.ndarray | None = None,
        omega_body: np.ndarray | None = None,
    ) -> dict | None:
        """A fix ``{t, lat_deg, lon_deg, alt_m, vel_ned[3], fix}`` from the true state of the
        body origin (world ENU, m and m/s).  With ``latency`` > 0 the fix returned is the one
        measured ``latency`` seconds ago (None until there is one); its ``t`` is the time it was
        measured.  ``quaternion`` and ``omega_body`` move the point to the antenna lever arm."""
        c = self.cfg
        p = np.asarray(position_world, dtype=float)
        v = np.asarray(velocity_world, dtype=float)
        if quaternion is not None and any(c.position):
            R = _rot(quaternion)
            arm = np.asarray(c.position)
            p = p + R @ arm
            if omega_body is not None:
                v = v + R @ _cross(omega_body, arm)
        if c.random_walk > 0 and self._t_last is not None:
            dt = max(0.0, t - self._t_last)
            self._walk += self.rng.normal(0.0, c.random_walk * math.sqrt(dt), 3)
        self._t_last = t
        noise = self.rng.normal(0.0, 1.0, 3) * (c.horizontal_std, c.horizontal_std, c.vertical_std)
        pm = p + np.asarray(c.bias) + self._walk + noise
        vm = v + self.rng.normal(0.0, c.velocity_std, 3)
        lat, lon, alt = enu_to_geodetic(pm[0], pm[1], pm[2], self.origin)
        reading = {
            "t": float(t),
            "lat_deg": float(lat),
            "lon_deg": float(lon),
            "alt_m": float(alt),
            "vel_ned": [float(x) for x in enu_to_ned(vm)],
            "fix": 3,  # 3-D fix (MAVLink GPS_FIX_TYPE_3D_FIX)
        }
        if c.latency <= 0:
            return reading
        self._queue.append(reading)
        out = None
        while self._queue and self._queue[0]["t"] <= t - c.latency + 1e-9:
            out = self._queue.popleft()
        return out


class Imu:
    """Strapdown IMU at ``cfg.position`` on the body."""

    def __init__(self, cfg: ImuConfig, rng: np.random.Generator, g: float = 9.81) -> None:
        self.cfg, self.rng, self.g = cfg, rng, g
        self._rate = _Rate(cfg.rate_hz)
        self.accel_bias = np.array(cfg.accel_bias, dtype=float)
        self.gyro_bias = np.array(cfg.gyro_bias, dtype=float)
        self._accel_std = cfg.accel_noise_density * math.sqrt(cfg.rate_hz)
        self._gyro_std = cfg.gyro_noise_density * math.sqrt(cfg.rate_hz)
        self._g_world = np.array((0.0, 0.0, -g))
        self._t_last: float | None = None
        self._arm = np.asarray(cfg.position, dtype=float) if any(cfg.position) else None
        self._walks = cfg.accel_bias_random_walk > 0 or cfg.gyro_bias_random_walk > 0
        self._mag = np.asarray(cfg.mag_field, dtype=float)

    def due(self, t: float) -> bool:
        return self._rate.due(t)

    @property
    def next_due(self) -> float:
        """The time of the next sample, s (the engine steps up to it, not past)."""
        return self._rate.next_due

    def due_after(self, t: float) -> float:
        """The time of the sample that follows one taken at ``t``, s."""
        return self._rate.due_after(t)

    def measure(
        self,
        t: float,
        accel_world: np.ndarray,
        quaternion: np.ndarray,
        omega_body: np.ndarray,
        alpha_body: np.ndarray | None = None,
    ) -> dict:
        """``{t, accel[3], gyro[3], mag[3]?}``.

        ``accel_world``: acceleration of the body origin (world, m/s^2); ``quaternion``: body ->
        world [x, y, z, w]; ``omega_body``, ``alpha_body``: angular rate and acceleration (body,
        rad/s, rad/s^2).  The accelerometer measures the specific force f = R^T (a - g) at its
        own position (a = a_O + R (alpha x r + omega x (omega x r))): at rest and level it reads
        (0, 0, +g).
        """
        c = self.cfg
        # plain floats: a sample costs a few microseconds, not a dozen small numpy arrays
        R = _rot_rows(quaternion)
        w0, w1, w2 = (float(x) for x in omega_body)
        a0, a1, a2 = (float(x) for x in accel_world)
        if self._arm is not None:
            r0, r1, r2 = (float(x) for x in self._arm)
            c0, c1, c2 = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0  # w x r
            b0, b1, b2 = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0  # w x (w x r)
            if alpha_body is not None:
                l0, l1, l2 = (float(x) for x in alpha_body)
                b0, b1, b2 = b0 + l1 * r2 - l2 * r1, b1 + l2 * r0 - l0 * r2, b2 + l0 * r1 - l1 * r0
            a0 += R[0] * b0 + R[1] * b1 + R[2] * b2
            a1 += R[3] * b0 + R[4] * b1 + R[5] * b2
            a2 += R[6] * b0 + R[7] * b1 + R[8] * b2
        if self._t_last is not None and self._walks:
            dt = max(0.0, t - self._t_last)
            sq = math.sqrt(dt)
            if c.accel_bias_random_walk > 0:
                self.accel_bias += self.rng.normal(0, c.accel_bias_random_walk * sq, 3)
            if c.gyro_bias_random_walk > 0:
                self.gyro_bias += self.rng.normal(0, c.gyro_bias_random_walk * sq, 3)
        self._t_last = t
        # one draw per sample for all axes: accel (3), gyro (3), magnetometer (3)
        n = self.rng.standard_normal(9 if c.magnetometer else 6).tolist()
        g0, g1, g2 = a0, a1, a2 + self.g  # a - g, g = (0, 0, -g)
        ab, gb, sa, sg = (
            self.accel_bias.tolist(),
            self.gyro_bias.tolist(),
            self._accel_std,
            (self._gyro_std),
        )
        accel = [
            R[0] * g0 + R[3] * g1 + R[6] * g2 + ab[0] + sa * n[0],  # R^T (a - g)
            R[1] * g0 + R[4] * g1 + R[7] * g2 + ab[1] + sa * n[1],
            R[2] * g0 + R[5] * g1 + R[8] * g2 + ab[2] + sa * n[2],
        ]
        gyro = [w0 + gb[0] + sg * n[3], w1 + gb[1] + sg * n[4], w2 + gb[2] + sg * n[5]]
        out = {"t": float(t), "accel": accel, "gyro": gyro}
        if c.magnetometer:
            m0, m1, m2 = self._mag.tolist()
            s = c.mag_noise_std
            out["mag"] = [
                R[0] * m0 + R[3] * m1 + R[6] * m2 + s * n[6],
                R[1] * m0 + R[4] * m1 + R[7] * m2 + s * n[7],
                R[2] * m0 + R[5] * m1 + R[8] * m2 + s * n[8],
            ]
        return out


RayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


class Laser:
    """2-D laser scanner; the engine supplies ``ray_fn`` (pybullet ``rayTestBatch``)."""

    def __init__(self, cfg: LaserConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self._rate = _Rate(cfg.rate_hz)
        fov = math.radians(cfg.fov_deg)
        n = cfg.n_rays
        if n == 1:
            self.angle_min, self.angle_increment = 0.0, 0.0
        elif cfg.fov_deg >= 360.0:  # full circle: do not repeat the first ray at the end
            self.angle_min, self.angle_increment = -math.pi, 2 * math.pi / n
        else:
            self.angle_min, self.angle_increment = -0.5 * fov, fov / (n - 1)
        ang = self.angle_min + self.angle_increment * np.arange(n) + math.radians(cfg.yaw_deg)
        # ray directions in the body frame (unit, horizontal in the sensor plane)
        self._dirs_body = np.stack((np.cos(ang), np.sin(ang), np.zeros(n)), axis=1)
        self._pos_body = np.asarray(cfg.position, dtype=float)

    def due(self, t: float) -> bool:
        return self._rate.due(t)

    @property
    def next_due(self) -> float:
        """The time of the next sample, s (the engine steps up to it, not past)."""
        return self._rate.next_due

    def rays(
        self, position_world: np.ndarray, quaternion: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ray starts and ends (K, 3), world frame, for the body pose given."""
        R = _rot(quaternion)
        start = np.asarray(position_world, dtype=float) + R @ self._pos_body
        starts = np.empty_like(self._dirs_body)
        starts[:] = start
        return starts, starts + self.cfg.range_max * (self._dirs_body @ R.T)

    def measure(
        self, t: float, position_world: np.ndarray, quaternion: np.ndarray, ray_fn: RayFn
    ) -> dict:
        """``{t, angle_min, angle_increment, range_min, range_max, ranges[]}``; ``ranges[i]`` is
        None (JSON null) where ray i returns nothing within [range_min, range_max]."""
        c = self.cfg
        starts, ends = self.rays(position_world, quaternion)
        frac = np.asarray(ray_fn(starts, ends), dtype=float).reshape(-1)
        r = frac * c.range_max
        hit = frac < 1.0
        r = np.where(hit, r + self.rng.normal(0.0, c.noise_std, r.shape) if c.noise_std else r, 0)
        ok = hit & (r >= c.range_min) & (r <= c.range_max)
        ranges = np.where(ok, r, np.nan).tolist()
        return {
            "t": float(t),
            "angle_min": self.angle_min,
            "angle_increment": self.angle_increment,
            "range_min": c.range_min,
            "range_max": c.range_max,
            "ranges": [x if x == x else None for x in ranges],  # NaN: no return
        }


def sensor_rng(
    scenario_seed: int, boat_index: int, sensor_name: str, sensor_seed: int = 0
) -> np.random.Generator:
    """The generator of one sensor: an independent stream per (scenario seed, boat, sensor name,
    the sensor's ``seed`` offset); the same arguments give the same series."""
    key = zlib.crc32(sensor_name.encode())
    return np.random.default_rng([int(scenario_seed), int(boat_index), key, int(sensor_seed)])
