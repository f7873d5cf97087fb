"""Ocean-model currents from NetCDF: ROMS history files and CF-convention regular grids.

Both are read with xarray (``h5netcdf`` for NetCDF-4/HDF5 files, scipy for classic NetCDF-3)
into :class:`OceanData`: nodes on a structured horizontal grid placed in the world frame, a
column of levels per node, and per output time the horizontal current (world frame) at every
level and the water depth at every node.  :class:`OceanField` serves it with the same compiled
kernel and wet/dry rule as the HEC-RAS field (``wakefield.fields.mesh``; ``docs/water.md``).

ROMS (``read_roms``), after ROMS's own documentation (myroms.org wiki: "Vertical S-coordinate",
"Grid Generation"):

* ``u`` (time, s_rho, eta_u, xi_u) and ``v`` (time, s_rho, eta_v, xi_v) sit on the faces of the
  Arakawa C-grid; at a rho point the velocity is the mean of its two neighbours on water
  (``mask_u``/``mask_v`` = 1), the one neighbour at the grid's edge;
* the components are along the grid's xi/eta axes, turned by ``angle`` (rad, xi axis
  counter-clockwise from east): ``u_east = u cos a - v sin a``, ``v_north = u sin a + v cos a``;
* level heights ``z_rho`` from ``zeta``, ``h``, ``s_rho``, ``Cs_r``, ``hc`` and ``Vtransform``:
  1: ``z0 = hc s + (h - hc) C``, ``z = z0 + zeta (1 + z0 / h)``;
  2: ``z0 = (hc s + h C) / (hc + h)``, ``z = zeta + (zeta + h) z0``;
  without ``Cs_r`` the stretching ``C(s)`` is computed from ``Vstretching`` (1, 2 or 4; 1 when the
  file does not say), ``theta_s`` and ``theta_b``;
* land is ``mask_rho`` = 0 (and ``wetdry_mask_rho`` = 0 where the model dries cells); water depth
  ``h + zeta``; grid variables missing from the history files come from ``grid_file``;
* several files are joined along ``ocean_time`` (each file's own time units).

CF grids (``read_cf_grid``, CF conventions 1.x): the current is the pair of variables with
standard names ``eastward_sea_water_velocity`` / ``northward_sea_water_velocity`` (or given by
name), on (time, [depth,] lat, lon) with ``latitude``/``longitude`` coordinates, or on projected
``projection_x_coordinate``/``projection_y_coordinate`` metres; the vertical coordinate by its
``standard_name`` (``depth``) or ``axis: Z`` with ``positive: down|up``.  NaN (missing values)
mark land and levels under the sea bed; a node's water depth is taken as its deepest valid level
(a lower bound, the products do not carry the bathymetry), or as unknown (``inf``) for a
surface-only product.

Placement: latitude/longitude go to the world frame with the scenario's geodetic origin through
``wakefield.geo.geodetic_to_enu`` (WGS84, exact), and each node's east/north velocity is turned
into the world axes through ECEF (``pymap3d``), so meridian convergence is accounted for.
Projected x/y (metres) are placed like HEC-RAS coordinates: ``origin_projected`` and
``rotation_deg``.
"""

from __future__ import annotations

import glob
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from wakefield.config.scenario import GeoOrigin
from wakefield.errors import DataError
from wakefield.fields.base import FieldInfo, check_points
from wakefield.fields.guards import DEPTH_TOLERANCE, MAX_CURRENT_SPEED, GuardReport, flag
from wakefield.fields.mesh import SimplexLocator, layered_sample, node_records
from wakefield.fields.output_times import OutputTimes

# m, deeper than any sea: node depth of a surface-only product (served as inf)
UNKNOWN_DEPTH = 1e6
VELOCITY_NAMES = ("eastward_sea_water_velocity", "northward_sea_water_velocity")


# ---------------------------------------------------------------------------------------------
# opening files


def _utc(t: float) -> datetime:
    return datetime.fromtimestamp(float(t), tz=UTC).replace(tzinfo=None)


def expand(files: str | Path | Sequence[str | Path]) -> list[Path]:
    """A file, a glob or a list of files (a glob in name order)."""
    if isinstance(files, str | Path):
        s = str(files)
        if any(c in s for c in "*?["):
            out = [Path(p) for p in sorted(glob.glob(s))]
            if not out:
                raise DataError(s, "", "at least one NetCDF file matching the pattern")
            return out
        return [Path(s)]
    return [Path(f) for f in files]


def open_netcdf(path: Path, *, decode_times: bool = True) -> Any:
    """An ``xarray.Dataset`` of a NetCDF-4/HDF5 (h5netcdf) or classic NetCDF-3 (scipy) file."""
    import xarray as xr

    if not path.is_file():
        raise DataError(str(path), "<file>", "an existing NetCDF file (file not found)")
    with open(path, "rb") as fh:
        magic = fh.read(8)
    if magic.startswith(b"CDF"):
        engine = "scipy"
    elif magic.startswith(b"\x89HDF"):
        engine = "h5netcdf"
    else:
        raise DataError(
            str(path), "<file>", f"a NetCDF file (NetCDF-3 'CDF' or NetCDF-4/HDF5), got {magic!r}"
        )
    try:
        return xr.open_dataset(path, engine=engine, decode_times=decode_times, mask_and_scale=True)
    except Exception as exc:  # xarray, h5netcdf and scipy raise many types on damaged files
        raise DataError(
            str(path), "<file>", f"a readable NetCDF file ({type(exc).__name__}: {exc})"
        ) from None


def _var(ds: Any, name: str, file: str, expected: str) -> np.ndarray:
    if name not in ds.variables:
        raise DataError(file, name, f"variable missing; expected {expected}")
    try:
        return np.asarray(ds[name].values)
    except Exception as exc:  # truncated data behind a readable header
        raise DataError(file, name, f"readable data ({expected}); {exc}") from None


def _seconds(times: np.ndarray, file: str, name: str) -> np.ndarray:
    """Decoded CF times (datetime64) as float seconds since 1970 (to the nanosecond)."""
    t = np.asarray(times)
    if np.issubdtype(t.dtype, np.datetime64):
        return t.astype("datetime64[ns]").astype(np.int64) / 1e9
    try:  # cftime objects (non-standard calendars)
        return np.array([x.timestamp() if hasattr(x, "timestamp") else float(x) for x in t])
    except Exception:
        raise DataError(
            file, name, "times with CF units such as 'hours since 2013-12-17'"
        ) from None


# ---------------------------------------------------------------------------------------------
# the data both readers return


@dataclass
class OceanData:
    """Currents on a structured grid of nodes, world frame, SI."""

    source: str
    format: str  # "roms" | "cf_grid"
    files: list[str]
    xy: np.ndarray  # (n, 2) world node positions, m
    lonlat: np.ndarray | None  # (n, 2) degrees, when the file has them
    shape: tuple[int, int]  # (ny, nx) of the node grid; node index = j * nx + i
    times: np.ndarray  # (nt,) seconds since the first output
    start: datetime | None
    velocity: np.ndarray  # (nt, nl, n, 2) world frame (east, north of the world), m/s
    zlev: np.ndarray  # (nt or 1, nl, n) level heights, ascending, m (z up, 0 = still water)
    lev_lo: np.ndarray  # (n,) first valid level of each node's column
    depth: np.ndarray  # (nt, n) water depth, m (UNKNOWN_DEPTH: not known)
    water: np.ndarray  # (nt, n) bool: a water node at that output (not land, not masked)
    guards: GuardReport
    extra: dict[str, Any] = field(default_factory=dict)

    def sha256(self) -> str:
        """SHA-256 over the SHA-256 of every file read, in order."""
        import hashlib

        from wakefield.fields.water.hecras import file_sha256

        h = hashlib.sha256()
        for f in self.files:
            h.update(file_sha256(f).encode())
        return h.hexdigest()


def _world_velocity(
    lat: np.ndarray, lon: np.ndarray, ue: np.ndarray, vn: np.ndarray, origin: GeoOrigin
) -> tuple[np.ndarray, np.ndarray]:
    """East/north components at each node (lat, lon (n,); ue, vn (..., n)) as world x/y: the
    local east and north unit vectors expressed in the ENU axes of ``origin`` (via ECEF)."""
    import pymap3d

    axes = []
    for e, n in ((1.0, 0.0), (0.0, 1.0)):
        X, Y, Z = pymap3d.enu2uvw(e, n, 0.0, lat, lon, deg=True)
        ex, ey, _ = pymap3d.uvw2enu(X, Y, Z, origin.lat_deg, origin.lon_deg, deg=True)
        axes.append((np.asarray(ex), np.asarray(ey)))
    (exx, exy), (eyx, eyy) = axes
    return ue * exx + vn * eyx, ue * exy + vn * eyy


def _place(
    *,
    lon: np.ndarray | None,
    lat: np.ndarray | None,
    x: np.ndarray | None,
    y: np.ndarray | None,
    coordinates: str,
    origin: GeoOrigin | None,
    origin_projected: tuple[float, float] | None,
    rotation_deg: float,
    file: str,
) -> tuple[np.ndarray, str, Any]:
    """World node positions (n, 2), the coordinates used, and a function turning east/north
    (or x/y) components (..., n) into world ones."""
    from wakefield.geo import geodetic_to_enu

    use = coordinates
    if use == "auto":
        use = "lonlat" if lon is not None and lat is not None else "xy"
    if use == "lonlat":
        if lon is None or lat is None:
            raise DataError(file, "lon/lat", "longitude and latitude coordinates ('lonlat')")
        if not (np.all(np.abs(lat) <= 90) and np.all(np.abs(lon) <= 360)):
            raise DataError(file, "lat/lon", "latitudes within +-90 and longitudes within +-360")
        o = origin if origin is not None else GeoOrigin()
        e, n, _ = geodetic_to_enu(lat, lon, 0.0, o)
        xy = np.column_stack([np.ravel(e), np.ravel(n)])

        def turn(ue: np.ndarray, vn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return _world_velocity(np.ravel(lat), np.ravel(lon), ue, vn, o)

        return xy, use, turn
    if x is None or y is None:
        raise DataError(file, "x/y", "projected x and y coordinates in metres ('xy')")
    pts = np.column_stack([np.ravel(x), np.ravel(y)]).astype(np.float64)
    o = (
        0.5 * (pts.min(axis=0) + pts.max(axis=0))
        if origin_projected is None
        else np.asarray(origin_projected, dtype=np.float64)
    )
    th = math.radians(rotation_deg)
    R = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
    xy = (pts - o) @ R.T

    def turn_xy(ue: np.ndarray, vn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return R[0, 0] * ue + R[0, 1] * vn, R[1, 0] * ue + R[1, 1] * vn

    return xy, use, turn_xy


def _keep_increasing(
    t: np.ndarray, files: list[str], bad_data: str, report: GuardReport, where: str
) -> np.ndarray:
    keep = [0]
    for k in range(1, t.size):
        if t[k] > t[keep[-1]]:
            keep.append(k)
            continue
        if bad_data != "mask":
            raise DataError(
                files[k],
                where,
                f"strictly increasing output times across the files; output {k} "
                f"({_utc(t[k]).isoformat()}) is not after output "
                f"{keep[-1]} ({_utc(t[keep[-1]]).isoformat()}) "
                "(time going backwards; 'bad_data: mask' drops such outputs)",
            )
        report.add("time not increasing", 1, [{"file": files[k], "output": k}])
    return np.asarray(keep, dtype=np.int64)


def _guard(
    data_file: str,
    files_of: list[str],
    vname: str,
    speed: np.ndarray,
    depth: np.ndarray,
    water: np.ndarray,
    times: np.ndarray,
    shape: tuple[int, int],
    report: GuardReport,
    max_speed: float,
    nan_where: str,
) -> np.ndarray:
    """Guards over (nt, nl, n) speeds and (nt, n) depths at water nodes; returns the (nt, n)
    mask of node outputs to mask (all levels of a node go together)."""
    ny, nx = shape

    def locate(i: tuple[int, ...]) -> dict[str, Any]:
        k, node = i[0], i[-1]
        d = {
            "file": files_of[k],
            "output": int(k),
            "time_s": float(times[k]),
            "j": node // nx,
            "i": node % nx,
        }
        if len(i) == 3:
            d["level"] = int(i[1])
        return d

    def file_of(mask: np.ndarray) -> str:  # the file of the first offending output
        idx = np.argwhere(mask)
        return files_of[int(idx[0][0])] if idx.size and files_of else data_file

    bad = np.zeros(depth.shape, dtype=bool)
    nan_v = ~np.isfinite(speed) & water[:, None, :]
    flag(
        nan_v,
        reason="NaN velocity at a water node",
        report=report,
        file=file_of(nan_v),
        where=nan_where,
        expected="finite velocities at water nodes (mask = 1) and their neighbours",
        values=speed,
        locate=locate,
    )
    bad |= nan_v.any(axis=1)
    neg = water & ~bad & (depth < -DEPTH_TOLERANCE)
    flag(
        neg,
        reason="negative depth",
        report=report,
        file=file_of(neg),
        where="h + zeta",
        expected="water depths h + zeta >= 0 at water nodes",
        values=depth,
        locate=locate,
    )
    bad |= neg
    fast = water[:, None, :] & ~bad[:, None, :] & (np.nan_to_num(speed) > max_speed)
    flag(
        fast,
        reason=f"speed above {max_speed:g} m/s",
        report=report,
        file=file_of(fast),
        where=vname,
        expected=f"current speeds below {max_speed:g} m/s ('max_speed')",
        values=speed,
        locate=locate,
    )
    bad |= fast.any(axis=1)
    return bad


# ---------------------------------------------------------------------------------------------
# ROMS


def stretching(s: np.ndarray, vstretching: int, theta_s: float, theta_b: float) -> np.ndarray:
    """ROMS vertical stretching C(s) (myroms.org wiki, "Vertical S-coordinate")."""
    s = np.asarray(s, dtype=np.float64)
    if vstretching == 1:  # Song and Haidvogel (1994)
        if theta_s <= 0:
            return s.copy()
        cff1 = 1.0 / math.sinh(theta_s)
        cff2 = 0.5 / math.tanh(0.5 * theta_s)
        return (1.0 - theta_b) * cff1 * np.sinh(theta_s * s) + theta_b * (
            cff2 * np.tanh(theta_s * (s + 0.5)) - 0.5
        )
    if vstretching == 2:  # Shchepetkin (2005)
        alfa, beta = 1.0, 1.0
        if theta_s > 0:
            csur = (1.0 - np.cosh(theta_s * s)) / (math.cosh(theta_s) - 1.0)
        else:
            csur = -(s**2)
        if theta_b > 0:
            cbot = -1.0 + np.sinh(theta_b * (s + 1.0)) / math.sinh(theta_b)
            cweight = (s + 1.0) ** alfa * (1.0 + (alfa / beta) * (1.0 - (s + 1.0) ** beta))
            return cweight * csur + (1.0 - cweight) * cbot
        return csur
    if vstretching == 4:  # Shchepetkin (2010)
        c = (1.0 - np.cosh(theta_s * s)) / (math.cosh(theta_s) - 1.0) if theta_s > 0 else -(s**2)
        if theta_b > 0:
            c = (np.exp(theta_b * c) - 1.0) / (1.0 - math.exp(-theta_b))
        return c
    raise ValueError(f"Vstretching {vstretching} is not supported (1, 2 or 4)")


def z_levels(
    vtransform: int, s: np.ndarray, C: np.ndarray, hc: float, h: np.ndarray, zeta: np.ndarray
) -> np.ndarray:
    """ROMS level heights (nt, ns, n) from s (ns,), C (ns,), h (n,), zeta (nt, n)."""
    s_ = s[None, :, None]
    C_ = C[None, :, None]
    h_ = h[None, None, :]
    z_ = zeta[:, None, :]
    if vtransform == 1:
        z0 = hc * s_ + (h_ - hc) * C_
        return z0 + z_ * (1.0 + z0 / h_)
    if vtransform == 2:
        z0 = (hc * s_ + h_ * C_) / (hc + h_)
        return z_ + (z_ + h_) * z0
    raise ValueError(f"Vtransform {vtransform} is not supported (1 or 2)")


def _to_rho(a: np.ndarray, mask: np.ndarray, axis: int) -> np.ndarray:
    """Values on u (axis -1) or v (axis -2) points averaged onto rho points: the mean of the
    (one or two) neighbours on water (``mask`` of ``a``'s shape); the grid's edge rows take
    their one neighbour; a rho point with no water neighbour gets 0."""
    a = np.moveaxis(a, axis, -1)
    m = np.moveaxis(np.broadcast_to(mask, np.moveaxis(a, -1, axis).shape), axis, -1) > 0
    shape = a.shape[:-1] + (a.shape[-1] + 1,)
    num = np.zeros(shape)
    den = np.zeros(shape)
    am = np.where(m, a, 0.0)
    num[..., :-1] += am
    num[..., 1:] += am
    den[..., :-1] += m
    den[..., 1:] += m
    out = num / np.where(den > 0, den, 1.0)
    return np.moveaxis(out, -1, axis)


def read_roms(
    files: str | Path | Sequence[str | Path],
    *,
    grid_file: str | Path | None = None,
    origin: GeoOrigin | None = None,
    coordinates: str = "auto",
    origin_projected: tuple[float, float] | None = None,
    rotation_deg: float = 0.0,
    max_speed: float = MAX_CURRENT_SPEED,
    bad_data: str = "error",
) -> OceanData:
    """Read ROMS history files (see the module docstring); ``origin`` is the scenario's."""
    paths = expand(files)
    report = GuardReport(mode=bad_data, max_speed_m_s=float(max_speed))
    dss = [open_netcdf(p) for p in paths]
    try:
        grid = open_netcdf(Path(grid_file)) if grid_file is not None else None
        try:
            return _read_roms(
                paths,
                dss,
                grid,
                grid_file,
                origin,
                coordinates,
                origin_projected,
                rotation_deg,
                max_speed,
                bad_data,
                report,
            )
        finally:
            if grid is not None:
                grid.close()
    finally:
        for d in dss:
            d.close()


def _read_roms(
    paths,
    dss,
    grid,
    grid_file,
    origin,
    coordinates,
    origin_projected,
    rotation_deg,
    max_speed,
    bad_data,
    report,
) -> OceanData:
    f0 = str(paths[0])

    def gvar(name: str, expected: str, required: bool = True) -> np.ndarray | None:
        for ds, f in ((dss[0], f0), (grid, str(grid_file))):
            if ds is not None and name in ds.variables:
                return _var(ds, name, f, expected)
        if required:
            hint = "" if grid is not None else " (give the grid file as 'grid_file')"
            raise DataError(f0, name, f"variable missing; expected {expected}{hint}")
        return None

    h = np.asarray(gvar("h", "bathymetry h (eta_rho, xi_rho), m"), dtype=np.float64)
    ny, nx = h.shape
    mask_rho = gvar("mask_rho", "land mask at rho points", required=False)
    mask_rho = np.ones_like(h) if mask_rho is None else np.nan_to_num(mask_rho)
    mask_u = gvar("mask_u", "land mask at u points", required=False)
    mask_u = mask_rho[:, :-1] * mask_rho[:, 1:] if mask_u is None else np.nan_to_num(mask_u)
    mask_v = gvar("mask_v", "land mask at v points", required=False)
    mask_v = mask_rho[:-1, :] * mask_rho[1:, :] if mask_v is None else np.nan_to_num(mask_v)
    angle = gvar("angle", "grid angle at rho points (rad)", required=False)
    angle = np.zeros_like(h) if angle is None else np.asarray(angle, dtype=np.float64)
    lon = gvar("lon_rho", "longitude of rho points", required=False)
    lat = gvar("lat_rho", "latitude of rho points", required=False)
    x = gvar("x_rho", "x of rho points (m)", required=False)
    y = gvar("y_rho", "y of rho points (m)", required=False)
    s_rho = np.asarray(gvar("s_rho", "s-coordinate of the levels (s_rho)"), dtype=np.float64)
    vtr = int(np.asarray(gvar("Vtransform", "Vtransform (1 or 2)")).item())
    hc = float(np.asarray(gvar("hc", "critical depth hc (m)")).item())
    cs = gvar("Cs_r", "stretching curves at rho levels", required=False)
    if cs is None:
        vst = gvar("Vstretching", "", required=False)
        vst = 1 if vst is None else int(np.asarray(vst).item())
        ts = float(np.asarray(gvar("theta_s", "theta_s")).item())
        tb = float(np.asarray(gvar("theta_b", "theta_b")).item())
        try:
            cs = stretching(s_rho, vst, ts, tb)
        except ValueError as exc:
            raise DataError(f0, "Vstretching", str(exc)) from None
        cs_from = f"Vstretching {vst}"
    else:
        cs = np.asarray(cs, dtype=np.float64)
        cs_from = "Cs_r"
    if vtr not in (1, 2):
        raise DataError(f0, "Vtransform", f"1 or 2, got {vtr}")
    # per file: times, u, v, zeta (and the model's own wet/dry mask where it writes one)
    t_all, u_all, v_all, z_all, wd_all, file_of = [], [], [], [], [], []
    for p, ds in zip(paths, dss, strict=True):
        f = str(p)
        if "ocean_time" not in ds.variables:
            raise DataError(f, "ocean_time", "output times 'ocean_time' with CF units")
        t_all.append(_seconds(ds["ocean_time"].values, f, "ocean_time"))
        nt = t_all[-1].size
        u = np.asarray(_var(ds, "u", f, "u (ocean_time, s_rho, eta_u, xi_u)"), np.float64)
        v = np.asarray(_var(ds, "v", f, "v (ocean_time, s_rho, eta_v, xi_v)"), np.float64)
        ns = s_rho.size
        if u.shape != (nt, ns, ny, nx - 1):
            raise DataError(f, "u", f"shape ({nt}, {ns}, {ny}, {nx - 1}); got {u.shape}")
        if v.shape != (nt, ns, ny - 1, nx):
            raise DataError(f, "v", f"shape ({nt}, {ns}, {ny - 1}, {nx}); got {v.shape}")
        zeta = ds["zeta"].values if "zeta" in ds.variables else np.zeros((nt, ny, nx))
        u_all.append(u)
        v_all.append(v)
        z_all.append(np.asarray(zeta, dtype=np.float64))
        wd = ds["wetdry_mask_rho"].values if "wetdry_mask_rho" in ds.variables else None
        wd_all.append(np.ones((nt, ny, nx)) if wd is None else np.nan_to_num(wd))
        file_of += [f] * nt
    t_abs = np.concatenate(t_all)
    keep = _keep_increasing(t_abs, file_of, bad_data, report, "ocean_time")
    u = np.concatenate(u_all)[keep]
    v = np.concatenate(v_all)[keep]
    zeta = np.concatenate(z_all)[keep]
    wetdry = np.concatenate(wd_all)[keep]
    t_abs = t_abs[keep]
    nt, ns = u.shape[0], s_rho.size
    # C-grid -> rho points (masks: land faces do not count), then xi/eta -> east/north
    u_r = _to_rho(u, mask_u, axis=-1)
    v_r = _to_rho(v, mask_v, axis=-2)
    # a NaN on a water face poisons the rho points on either side ("NaN neighbours")
    nan_u = _to_rho(np.isnan(u).astype(float), mask_u, axis=-1) > 0
    nan_v = _to_rho(np.isnan(v).astype(float), mask_v, axis=-2) > 0
    ca, sa = np.cos(angle), np.sin(angle)
    ue = u_r * ca - v_r * sa
    vn = u_r * sa + v_r * ca
    ue[nan_u | nan_v] = np.nan
    vn[nan_u | nan_v] = np.nan
    n = ny * nx
    water = (mask_rho.reshape(1, n) > 0) & (wetdry.reshape(nt, n) > 0)
    depth = h.reshape(1, n) + zeta.reshape(nt, n)
    speed = np.hypot(ue, vn).reshape(nt, ns, n)
    times = t_abs - t_abs[0]
    bad = _guard(
        str(paths[0]) if len(paths) == 1 else f"{paths[0]} (+{len(paths) - 1} files)",
        [file_of[k] for k in keep],
        "u, v",
        speed,
        depth,
        water,
        times,
        (ny, nx),
        report,
        max_speed,
        "u, v (at the rho point or a neighbouring u/v point)",
    )
    water &= ~bad
    xy, used, turn = _place(
        lon=lon,
        lat=lat,
        x=x,
        y=y,
        coordinates=coordinates,
        origin=origin,
        origin_projected=origin_projected,
        rotation_deg=rotation_deg,
        file=f0,
    )
    wx, wy = turn(ue.reshape(nt, ns, n), vn.reshape(nt, ns, n))
    vel = np.stack([wx, wy], axis=-1)
    vel = np.where(water[:, None, :, None], np.nan_to_num(vel), 0.0)
    zl = z_levels(vtr, s_rho, cs, hc, h.reshape(n), np.nan_to_num(zeta.reshape(nt, n)))
    order = np.argsort(s_rho)  # ascending z
    return OceanData(
        source=str(paths[0]) if len(paths) == 1 else str(paths[0].parent / "*"),
        format="roms",
        files=[str(p) for p in paths] + ([str(grid_file)] if grid_file is not None else []),
        xy=xy,
        lonlat=np.column_stack([np.ravel(lon), np.ravel(lat)]) if lon is not None else None,
        shape=(ny, nx),
        times=times,
        start=_utc(t_abs[0]),
        velocity=np.ascontiguousarray(vel[:, order]),
        zlev=np.ascontiguousarray(zl[:, order]),
        lev_lo=np.zeros(n, dtype=np.int64),
        depth=np.where(water, np.maximum(np.nan_to_num(depth), 0.0), 0.0),
        water=water,
        guards=report,
        extra={
            "coordinates": used,
            "levels": int(ns),
            "Vtransform": vtr,
            "stretching_from": cs_from,
            "hc": hc,
            "land_nodes": int((mask_rho == 0).sum()),
        },
    )


# ---------------------------------------------------------------------------------------------
# CF regular grids


def _find_velocity(ds: Any, names: tuple[str | None, str | None], file: str) -> tuple[str, str]:
    out = []
    for want, std in zip(names, VELOCITY_NAMES, strict=True):
        if want is not None:
            if want not in ds.variables:
                raise DataError(file, want, f"the variable named in the spec ({std})")
            out.append(want)
            continue
        hits = [k for k, v in ds.variables.items() if v.attrs.get("standard_name") == std]
        if not hits:
            hits = [
                k
                for k, v in ds.variables.items()
                if str(v.attrs.get("standard_name", "")).endswith(std)
            ]
        if not hits:
            raise DataError(
                file,
                f"standard_name={std}",
                f"a variable with standard_name '{std}' (or name it with 'u'/'v' in the spec)",
            )
        out.append(hits[0])
    return out[0], out[1]


def _axis_kind(ds: Any, dim: str) -> str:
    """'time', 'z', 'lat', 'lon', 'x', 'y' or '' for a dimension (its coordinate's attributes)."""
    if dim not in ds.variables:
        return ""
    a = ds[dim].attrs
    std = str(a.get("standard_name", "")).lower()
    units = str(a.get("units", "")).lower()
    axis = str(a.get("axis", "")).upper()
    if std == "time" or axis == "T" or np.issubdtype(ds[dim].dtype, np.datetime64):
        return "time"
    if std in ("depth", "height", "altitude") or axis == "Z" or "positive" in a:
        return "z"
    if std == "latitude" or units in ("degrees_north", "degree_north", "degrees_n"):
        return "lat"
    if std == "longitude" or units in ("degrees_east", "degree_east", "degrees_e"):
        return "lon"
    if std == "projection_x_coordinate" or axis == "X":
        return "x"
    if std == "projection_y_coordinate" or axis == "Y":
        return "y"
    return ""


def read_cf_grid(
    files: str | Path | Sequence[str | Path],
    *,
    u: str | None = None,
    v: str | None = None,
    origin: GeoOrigin | None = None,
    coordinates: str = "auto",
    origin_projected: tuple[float, float] | None = None,
    rotation_deg: float = 0.0,
    max_speed: float = MAX_CURRENT_SPEED,
    bad_data: str = "error",
) -> OceanData:
    """Read a CF-convention regular grid of currents (see the module docstring)."""
    paths = expand(files)
    report = GuardReport(mode=bad_data, max_speed_m_s=float(max_speed))
    dss = [open_netcdf(p) for p in paths]
    try:
        return _read_cf(
            paths,
            dss,
            (u, v),
            origin,
            coordinates,
            origin_projected,
            rotation_deg,
            max_speed,
            bad_data,
            report,
        )
    finally:
        for d in dss:
            d.close()


def _read_cf(
    paths,
    dss,
    names,
    origin,
    coordinates,
    origin_projected,
    rotation_deg,
    max_speed,
    bad_data,
    report,
) -> OceanData:
    f0 = str(paths[0])
    un, vn_ = _find_velocity(dss[0], names, f0)
    dims = dss[0][un].dims
    kinds = {d: _axis_kind(dss[0], d) for d in dims}
    by = {k: d for d, k in kinds.items() if k}
    horiz = ("lat", "lon") if "lat" in by and "lon" in by else ("y", "x")
    if horiz[0] not in by or horiz[1] not in by or "time" not in by:
        raise DataError(
            f0,
            un,
            f"dimensions (time, [depth,] lat, lon) or (time, [depth,] y, x) identified by their "
            f"coordinates' standard_name/units/axis; got {dims} read as {kinds}",
        )
    zdim = by.get("z")
    order = [by["time"]] + ([zdim] if zdim else []) + [by[horiz[0]], by[horiz[1]]]
    if sorted(order) != sorted(dims):
        raise DataError(f0, un, f"no other dimensions than time, depth and the grid's; got {dims}")
    t_all, u_all, v_all, file_of = [], [], [], []
    for p, ds in zip(paths, dss, strict=True):
        f = str(p)
        uu = ds[un].transpose(*order).values.astype(np.float64)
        vv = ds[vn_].transpose(*order).values.astype(np.float64)
        if uu.shape != vv.shape:
            raise DataError(f, vn_, f"the shape of {un} {uu.shape}; got {vv.shape}")
        if zdim is None:
            uu, vv = uu[:, None], vv[:, None]
        t_all.append(_seconds(ds[by["time"]].values, f, by["time"]))
        u_all.append(uu)
        v_all.append(vv)
        file_of += [f] * uu.shape[0]
    t_abs = np.concatenate(t_all)
    keep = _keep_increasing(t_abs, file_of, bad_data, report, by["time"])
    U = np.concatenate(u_all)[keep]
    V = np.concatenate(v_all)[keep]
    t_abs = t_abs[keep]
    ds = dss[0]
    ya = np.asarray(ds[by[horiz[0]]].values, dtype=np.float64)
    xa = np.asarray(ds[by[horiz[1]]].values, dtype=np.float64)
    nt, nl, ny, nx = U.shape
    n = ny * nx
    if zdim is not None:
        za = np.asarray(ds[zdim].values, dtype=np.float64)
        za_attrs = ds[zdim].attrs
        positive = str(za_attrs.get("positive", "down" if kinds[zdim] == "z" else "up")).lower()
        std = str(za_attrs.get("standard_name", "")).lower()
        z = -za if (positive == "down" or std == "depth") else za
    else:
        z = np.zeros(1)
    lev = np.argsort(z)  # ascending z: deepest first
    z = z[lev]
    U, V = U[:, lev], V[:, lev]
    Uf, Vf = U.reshape(nt, nl, n), V.reshape(nt, nl, n)
    valid = np.isfinite(Uf) & np.isfinite(Vf)  # (nt, nl, n)
    water = valid.any(axis=1)
    # a column's valid levels must reach up to the surface level without a hole
    top = nl - 1
    first = np.where(valid, np.arange(nl)[None, :, None], nl).min(axis=1)  # (nt, n)
    holes = water & (valid.sum(axis=1) != (top - first + 1))
    holes |= water & ~valid[:, top, :]
    where_hole = f"{un}, {vn_}"

    def locate(i: tuple[int, ...]) -> dict[str, Any]:
        k, node = i
        return {"output": int(k), "j": node // nx, "i": node % nx}

    flag(
        holes,
        reason="NaN between valid levels (or one component only)",
        report=report,
        file=f0,
        where=where_hole,
        expected="each water column valid from the surface down to its deepest level, u and v "
        "together (NaN marks land and the levels under the sea bed)",
        values=np.zeros(holes.shape),
        locate=locate,
    )
    water &= ~holes
    if zdim is not None:
        deepest = np.where(water, -z[np.minimum(first, top)], 0.0)  # m below the surface
        depth = np.maximum(deepest, 0.0)
    else:
        depth = np.where(water, UNKNOWN_DEPTH, 0.0)
    speed = np.hypot(Uf, Vf)
    times = t_abs - t_abs[0]
    # a CF grid has no negative depths to check: the guards see the depths of valid levels
    bad = _guard(
        f0,
        [file_of[k] for k in keep],
        f"{un}, {vn_}",
        np.where(valid, speed, 0.0),
        np.maximum(depth, 0.0),
        water,
        times,
        (ny, nx),
        report,
        max_speed,
        where_hole,
    )
    water &= ~bad
    depth = np.where(water, depth, 0.0)  # masked node outputs are dry
    if horiz == ("lat", "lon"):
        LON, LAT = np.meshgrid(xa, ya)
        lon, lat, x, y = LON, LAT, None, None
    else:
        X, Y = np.meshgrid(xa, ya)
        lon = lat = None
        x, y = X, Y
    xy, used, turn = _place(
        lon=lon,
        lat=lat,
        x=x,
        y=y,
        coordinates=coordinates,
        origin=origin,
        origin_projected=origin_projected,
        rotation_deg=rotation_deg,
        file=f0,
    )
    wx, wy = turn(np.nan_to_num(Uf), np.nan_to_num(Vf))
    vel = np.stack([wx, wy], axis=-1)
    vel = np.where((water[:, None, :] & valid)[..., None], vel, 0.0)
    # below a column's deepest valid level that level's value holds: fill the levels down
    for k in range(nl - 2, -1, -1):
        miss = ~valid[:, k, :] & water
        vel[:, k][miss] = vel[:, k + 1][miss]
    zl = np.broadcast_to(z[None, :, None], (1, nl, n)).copy()
    return OceanData(
        source=f0 if len(paths) == 1 else str(paths[0].parent / "*"),
        format="cf_grid",
        files=[str(p) for p in paths],
        xy=xy,
        lonlat=np.column_stack([np.ravel(lon), np.ravel(lat)]) if lon is not None else None,
        shape=(ny, nx),
        times=times,
        start=_utc(t_abs[0]),
        velocity=np.ascontiguousarray(vel),
        zlev=zl,
        lev_lo=np.zeros(n, dtype=np.int64),
        depth=depth,
        water=water,
        guards=report,
        extra={
            "coordinates": used,
            "variables": [un, vn_],
            "levels_z_m": z.tolist(),
            "land_nodes": int((~water.any(axis=0)).sum()),
        },
    )


# ---------------------------------------------------------------------------------------------
# the field


class OceanField(OutputTimes):
    """Water currents from an :class:`OceanData` (ROMS or CF grid), world frame.

    Space: linear on the two triangles of every grid cell (the cell's four nodes), vertically
    linear between the levels of each corner's column at the point's z (held above the top
    level and below the deepest valid one); time: linear between outputs of plan time
    ``time_offset_s + speedup * t`` (clamped, or wrapped with ``loop``).  Wet/dry as HEC-RAS
    (``docs/water.md``): land, dried and masked node outputs carry zero velocity and depth; a
    point is wet where the interpolated depth exceeds ``dry_depth``.
    """

    kind = "water"

    def __init__(
        self,
        data: OceanData,
        *,
        time_offset_s: float = 0.0,
        speedup: float = 1.0,
        loop: bool = False,
        dry_depth: float = 0.01,
    ) -> None:
        self.data = data
        self.time_offset_s = float(time_offset_s)
        self.speedup = float(speedup)
        self.loop = bool(loop)
        self.dry_depth = float(dry_depth)
        self.times = np.asarray(data.times, dtype=np.float64)
        ny, nx = data.shape
        j, i = np.mgrid[0 : ny - 1, 0 : nx - 1]
        a = (j * nx + i).ravel()
        b, c, d = a + 1, a + nx + 1, a + nx
        tris = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
        self._locator = SimplexLocator(data.xy[tris])
        self._tri_nodes = np.ascontiguousarray(tris[self._locator.perm], dtype=np.int64)
        # node-major record for the kernel (node, output, depth / - / u, v per level)
        self._rec = node_records(np.transpose(data.velocity, (2, 0, 1, 3)), data.depth.T)
        self._zlev = np.ascontiguousarray(np.transpose(data.zlev, (2, 0, 1)))
        self._lev_lo = np.ascontiguousarray(data.lev_lo, dtype=np.int64)
        self.sample(np.zeros((1, 3)), 0.0)  # compile (or load) the kernel while building

    def sample(self, points: np.ndarray, t: float) -> dict[str, np.ndarray]:
        pts = check_points(points)
        n = pts.shape[0]
        vel = np.empty((n, 3))
        depth = np.empty(n)
        inside = np.empty(n, dtype=bool)
        found = np.empty(n, dtype=bool)
        k0, k1, w = self.bracket(t)
        L = self._locator
        layered_sample(
            pts,
            *L.arrays(),
            self._tri_nodes,
            k0,
            k1,
            w,
            self._rec,
            self._zlev,
            self._lev_lo,
            True,
            self.dry_depth,
            False,
            vel,
            depth,
            inside,
            found,
            np.empty(0),
        )
        depth[depth > 0.1 * UNKNOWN_DEPTH] = np.inf
        return {"velocity": vel, "depth": depth, "inside": inside}

    def served_max_speed(self) -> dict[str, Any]:
        """The largest speed served (interpolation never exceeds the node values) and where."""
        sp = np.hypot(self.data.velocity[..., 0], self.data.velocity[..., 1])  # (nt, nl, n)
        if sp.size == 0:
            return {"max_speed_m_s": 0.0, "at": None}
        k, lev, node = np.unravel_index(int(np.argmax(sp)), sp.shape)
        nx = self.data.shape[1]
        at: dict[str, Any] = {
            "time_s": float(self.times[k]),
            "level_z_m": float(self.data.zlev[min(k, self.data.zlev.shape[0] - 1), lev, node]),
            "j": int(node // nx),
            "i": int(node % nx),
            "xy_world_m": self.data.xy[node].tolist(),
        }
        if self.data.lonlat is not None:
            at["lon_lat_deg"] = self.data.lonlat[node].tolist()
        return {"max_speed_m_s": float(sp[k, lev, node]), "at": at}

    def max_speed(self) -> float:
        return float(self.served_max_speed()["max_speed_m_s"])

    def info(self) -> FieldInfo:
        d = self.data
        lo, hi = d.xy.min(axis=0), d.xy.max(axis=0)
        finite = d.depth[d.depth < 0.1 * UNKNOWN_DEPTH]
        zmin = -float(finite.max()) if finite.size else 0.0
        trange = None
        if not self.loop:
            trange = [
                float((self.times[0] - self.time_offset_s) / self.speedup),
                float((self.times[-1] - self.time_offset_s) / self.speedup),
            ]
        extra = {
            "type": d.format,
            "files": d.files,
            "grid_shape": list(d.shape),
            "output_times": int(self.times.size),
            "plan_start": d.start.isoformat() if d.start else None,
            "plan_time_range_s": [float(self.times[0]), float(self.times[-1])],
            "time_offset_s": self.time_offset_s,
            "speedup": self.speedup,
            "loop": self.loop,
            "dry_depth_m": self.dry_depth,
            **self.served_max_speed(),
            "guards": d.guards.to_dict(),
            "interpolation": "linear on two triangles per grid cell, linear between levels at "
            "the point's z, linear in time",
            **d.extra,
        }
        if d.lonlat is not None:
            extra["lon_lat_bounds_deg"] = [
                d.lonlat.min(axis=0).tolist(),
                d.lonlat.max(axis=0).tolist(),
            ]
        return FieldInfo(
            kind="water",
            description=f"{d.format} currents {d.source} ({d.shape[0]} x {d.shape[1]} nodes, "
            f"{d.velocity.shape[1]} levels, {self.times.size} outputs)",
            bounds=[[float(lo[0]), float(lo[1]), zmin], [float(hi[0]), float(hi[1]), 0.0]],
            time_range=trange,
            units={"velocity": "m/s", "depth": "m"},
            source=d.source,
            source_sha256=d.sha256(),
            extra=extra,
        )


def is_roms(path: Path) -> bool:
    """True for a ROMS file (u on the staggered xi_u axis), False for anything else."""
    ds = open_netcdf(path, decode_times=False)
    try:
        return "u" in ds.variables and "xi_u" in ds["u"].dims
    finally:
        ds.close()


def describe_file(
    path: str | Path,
    *,
    max_speed: float = MAX_CURRENT_SPEED,
    bad_data: str = "error",
    dry_depth: float = 0.01,
) -> dict[str, Any]:
    """What a ROMS or CF NetCDF file holds, for ``wakefield fields inspect``: grid, levels,
    times, bounds, the guards and the largest speed served (world frame centred on the data
    for lon/lat files: there is no scenario origin here)."""
    p = Path(path)
    first = expand(p)[0]
    roms = is_roms(first)
    origin = None
    ds = open_netcdf(first, decode_times=False)
    try:
        for lo_name, la_name in (("lon_rho", "lat_rho"), ("lon", "lat"), ("longitude", "latitude")):
            if lo_name in ds.variables and la_name in ds.variables:
                lo_ = np.asarray(ds[lo_name].values, dtype=np.float64)
                la_ = np.asarray(ds[la_name].values, dtype=np.float64)
                origin = GeoOrigin(
                    lat_deg=float(np.nanmean(la_)), lon_deg=float(np.nanmean(lo_)), alt_m=0.0
                )
                break
    finally:
        ds.close()
    reader = read_roms if roms else read_cf_grid
    data = reader(p, origin=origin, max_speed=max_speed, bad_data=bad_data)
    f = OceanField(data, dry_depth=dry_depth)
    info = f.info()
    return {
        "file": str(p),
        "format": data.format,
        "files": data.files,
        "sha256": info.source_sha256,
        "grid_shape": list(data.shape),
        "levels": int(data.velocity.shape[1]),
        "output_times": int(data.times.size),
        "start": data.start.isoformat() if data.start else None,
        "duration_s": float(data.times[-1] - data.times[0]),
        "world_origin": origin.model_dump() if origin is not None else None,
        "bounds_world_m": info.bounds,
        "dry_depth_m": dry_depth,
        **f.served_max_speed(),
        "max_speed_note": "the largest speed served: water, unmasked nodes only",
        "guards": data.guards.to_dict(),
        **{k: v for k, v in info.extra.items() if k in ("lon_lat_bounds_deg",)},
        **data.extra,
    }


def plot_file(
    path: str | Path, out_png: str | Path, *, time_s: float | None = None, z: float | None = None
) -> Path:
    """A PNG map of current speed with arrows at height ``z`` (m, default just under the
    surface) and time ``time_s`` (s after the first output, default the first), world metres
    around the data's centre."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = describe_file(path)
    first = expand(Path(path))[0]
    reader = read_roms if is_roms(first) else read_cf_grid
    o = d["world_origin"]
    data = reader(Path(path), origin=GeoOrigin(**o) if o else None)
    f = OceanField(data)
    t = 0.0 if time_s is None else float(time_s)
    zz = -0.5 if z is None else float(z)
    (x0, y0, _), (x1, y1, _) = f.info().bounds
    nx = 120
    ny = int(np.clip(round(nx * (y1 - y0) / max(x1 - x0, 1e-9)), 20, 240))
    X, Y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
    s = f.sample(np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, zz)]), t)
    v = s["velocity"].reshape(ny, nx, 3)
    sp = np.where(s["inside"].reshape(ny, nx), np.hypot(v[..., 0], v[..., 1]), np.nan)
    fig, ax = plt.subplots(figsize=(9, 9 * ny / nx + 1.0))
    im = ax.pcolormesh(X / 1e3, Y / 1e3, sp, shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label="current speed (m/s)")
    st = max(nx // 25, 1)
    ax.quiver(
        X[::st, ::st] / 1e3, Y[::st, ::st] / 1e3, v[::st, ::st, 0], v[::st, ::st, 1], color="w"
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x east (km)")
    ax.set_ylabel("y north (km)")
    ax.set_title(f"{Path(str(path)).name}: t = {t:g} s, z = {zz:g} m ({data.format})")
    out = Path(out_png)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return out
