"""Wind load on the part of the hull above the water (Fossen 2021, section 10.1).

Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., eqs.
(10.11)-(10.16), with the relative wind (in Fossen's body axes, x forward, y starboard, z down)::

    u_rw = u - u_w,  v_rw = v - v_w,  V_rw = sqrt(u_rw^2 + v_rw^2),  gamma_rw = -atan2(v_rw, u_rw)
    X = q C_X(gamma) A_F,  Y = q C_Y(gamma) A_L,  K = q C_K(gamma) A_L H_m,
    N = q C_N(gamma) A_L L_oa,  q = 1/2 rho_air V_rw^2

gamma_rw = 0 is a head wind, +90 deg a wind from port.  The coefficients are Blendermann's (1994)
parametrisation (W. Blendermann, Parameter identification of wind loads on ships, J. Wind Eng.
Ind. Aerodyn. 51, 339-351; Fossen 2021 Table 10.1; MSS toolbox ``blendermann94.m``)::

    den = 1 - delta/2 (1 - CD_l/CD_t) sin^2(2 gamma),   CD_l = CD_lAF A_F / A_L
    C_X = -CD_lAF cos(gamma) / den,    C_Y = CD_t sin(gamma) / den
    C_K = kappa (s_H / H_m) C_Y,       C_N = (s_L/L_oa - 0.18 (|gamma| - pi/2)) C_Y

(|gamma| in C_N keeps port and starboard winds mirror images; H_m = A_L / L_oa.)  The result is
returned in Wakefield's body frame FLU (x forward, y port, z up) about the body origin.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator

from wakefield.config.loader import Strict
from wakefield.models.compiled import CompiledCache

# Blendermann (1994) via Fossen (2021) Table 10.1 / MSS blendermann94.m:
# [CD_t, CD_lAF(0) (bow wind), CD_lAF(pi) (stern wind), delta, kappa]
BLENDERMANN_1994: dict[str, tuple[float, float, float, float, float]] = {
    "car_carrier": (0.95, 0.55, 0.60, 0.80, 1.2),
    "cargo_vessel_loaded": (0.85, 0.65, 0.55, 0.40, 1.7),
    "cargo_vessel_container_on_deck": (0.85, 0.55, 0.50, 0.40, 1.4),
    "container_ship_loaded": (0.90, 0.55, 0.55, 0.40, 1.4),
    "destroyer": (0.85, 0.60, 0.65, 0.65, 1.1),
    "diving_support_vessel": (0.90, 0.60, 0.80, 0.55, 1.7),
    "drilling_vessel": (1.00, 0.85, 0.925, 0.10, 1.7),
    "ferry": (0.90, 0.45, 0.50, 0.80, 1.1),
    "fishing_vessel": (0.95, 0.70, 0.70, 0.40, 1.1),
    "lng_tanker": (0.70, 0.60, 0.65, 0.50, 1.1),
    "offshore_supply_vessel": (0.90, 0.55, 0.80, 0.55, 1.2),
    "passenger_liner": (0.90, 0.40, 0.40, 0.80, 1.2),
    "research_vessel": (0.85, 0.55, 0.65, 0.60, 1.4),
    "speed_boat": (0.90, 0.55, 0.60, 0.60, 1.1),
    "tanker_loaded": (0.70, 0.90, 0.55, 0.40, 3.1),
    "tanker_in_ballast": (0.70, 0.75, 0.55, 0.40, 2.2),
    "tender": (0.85, 0.55, 0.55, 0.65, 1.1),
}
# The vessel type of the table closest to a small open boat such as the Lutra hull: the
# "speed boat" row (low superstructure, open deck).
BLENDERMANN_1994["small_boat"] = BLENDERMANN_1994["speed_boat"]


class BlendermannCoefficients(Strict):
    """Blendermann's five parameters for a vessel not in the table."""

    CD_t: float = Field(gt=0)
    CD_lAF_bow: float = Field(gt=0)
    CD_lAF_stern: float = Field(gt=0)
    delta: float = Field(ge=0, le=1)
    kappa: float = Field(ge=0)


class WindageConfig(Strict):
    """Windage of a hull (boat file key ``windage``)."""

    A_F: float = Field(gt=0, description="frontal projected area above water at design draft, m^2")
    A_L: float = Field(gt=0, description="lateral projected area above water at design draft, m^2")
    L_oa: float = Field(gt=0, description="length overall, m")
    s_H: float = Field(0.0, ge=0, description="height of the centroid of A_L above water, m")
    s_L: float = Field(0.0, description="centroid of A_L forward of the reference point, m")
    # Body-frame point the coefficients refer to: the midship section at the design waterline.
    ref_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # A named Blendermann row, explicit Blendermann parameters, or a table
    # [[gamma_deg, C_X, C_Y, C_K, C_N], ...] over 0..180 deg in Fossen's convention (mirrored).
    coefficients: str | BlendermannCoefficients | tuple[tuple[float, ...], ...] = (
        "blendermann_small_boat"
    )

    @field_validator("coefficients", mode="before")
    @classmethod
    def _coefficients(cls, v: Any) -> Any:
        if isinstance(v, str):
            if not v.startswith("blendermann_") or v[12:] not in BLENDERMANN_1994:
                names = ", ".join(f"blendermann_{k}" for k in BLENDERMANN_1994)
                raise ValueError(f"unknown coefficient set {v!r}; expected one of: {names}")
            return v
        if isinstance(v, dict):
            try:
                return BlendermannCoefficients.model_validate(v)
            except ValidationError as exc:
                e = exc.errors()[0]
                where = ".".join(str(x) for x in e["loc"])
                raise ValueError(f"Blendermann parameters: {where}: {e['msg']}") from None
        if isinstance(v, list | tuple):
            try:
                rows = tuple(tuple(float(x) for x in row) for row in v)
            except (TypeError, ValueError):
                raise ValueError("a table of rows [gamma_deg, C_X, C_Y, C_K, C_N]") from None
            if any(len(r) != 5 for r in rows):
                raise ValueError("every table row must be [gamma_deg, C_X, C_Y, C_K, C_N]")
            g = [row[0] for row in rows]
            if len(rows) < 2 or any(b <= a for a, b in zip(g, g[1:], strict=False)):
                raise ValueError("table gamma_deg must have >= 2 strictly increasing rows")
            if g[0] != 0.0 or g[-1] != 180.0:
                raise ValueError("table gamma_deg must run from 0 to 180")
            return rows
        return v


class _Compiled:
    __slots__ = ("cfg", "params", "tab", "ref")

    def __init__(self, cfg: WindageConfig) -> None:
        self.cfg = cfg
        c = cfg.coefficients
        self.tab = None
        self.params = None
        if isinstance(c, str):
            self.params = BLENDERMANN_1994[c.removeprefix("blendermann_")]
        elif isinstance(c, BlendermannCoefficients):
            self.params = (c.CD_t, c.CD_lAF_bow, c.CD_lAF_stern, c.delta, c.kappa)
        else:
            t = np.array(c, dtype=float)
            self.tab = (np.radians(t[:, 0]), t[:, 1], t[:, 2], t[:, 3], t[:, 4])
        self.ref = np.array(cfg.ref_point, dtype=float)


_compiled: CompiledCache[_Compiled] = CompiledCache(_Compiled)


def wind_coefficients(
    cfg: WindageConfig, gamma: float, A_F: float | None = None, A_L: float | None = None,
    s_H: float | None = None,
) -> tuple[float, float, float, float]:  # fmt: skip
    """(C_X, C_Y, C_K, C_N) at relative wind angle ``gamma`` (rad, Fossen's convention: 0 head
    wind, +pi/2 wind from port), for the areas given (default: the design areas)."""
    comp = _compiled(cfg)
    A_F = cfg.A_F if A_F is None else A_F
    A_L = cfg.A_L if A_L is None else A_L
    s_H = cfg.s_H if s_H is None else s_H
    g = math.remainder(gamma, 2.0 * math.pi)
    if comp.tab is not None:
        ga, cx, cy, ck, cn = comp.tab
        sgn = -1.0 if g < 0 else 1.0
        a = abs(g)
        return (
            float(np.interp(a, ga, cx)),
            sgn * float(np.interp(a, ga, cy)),
            sgn * float(np.interp(a, ga, ck)),
            sgn * float(np.interp(a, ga, cn)),
        )
    CD_t, cd_bow, cd_stern, delta, kappa = comp.params
    CD_lAF = cd_bow if abs(g) <= 0.5 * math.pi else cd_stern
    CD_l = CD_lAF * A_F / A_L
    s2 = math.sin(2.0 * g)
    den = 1.0 - 0.5 * delta * (1.0 - CD_l / CD_t) * s2 * s2
    CX = -CD_lAF * math.cos(g) / den
    CY = CD_t * math.sin(g) / den
    H_m = A_L / cfg.L_oa
    CK = kappa * (s_H / H_m) * CY
    CN = (cfg.s_L / cfg.L_oa - 0.18 * (abs(g) - 0.5 * math.pi)) * CY
    return CX, CY, CK, CN


def wind_load(
    cfg: WindageConfig, v_rel_air_body: np.ndarray, freeboard_ratio: float, rho_air: float
) -> np.ndarray:
    """Wind wrench (6,) [X, Y, Z, K, M, N] on the hull, body frame FLU, about the body origin.

    ``v_rel_air_body``: air velocity relative to the boat (wind minus boat velocity), body frame
    (m/s; only the horizontal part counts).  ``freeboard_ratio``: the part of the design
    freeboard above water now (1 = design draft); it scales A_F, A_L and the centroid height s_H
    (a flat-sided hull: the projected areas grow with the freeboard).  ``rho_air`` in kg/m^3.
    """
    comp = _compiled(cfg)
    ax, ay = float(v_rel_air_body[0]), float(v_rel_air_body[1])
    V2 = ax * ax + ay * ay
    out = np.zeros(6)
    fr = max(0.0, float(freeboard_ratio))
    if V2 < 1e-18 or fr <= 0.0:
        return out
    A_F, A_L, s_H = cfg.A_F * fr, cfg.A_L * fr, cfg.s_H * fr
    # Fossen's relative velocity of the boat through the air, axes x forward, y starboard:
    # u_rw = -ax, v_rw = +ay (FLU port -> starboard flips the sign of y once more).
    gamma = -math.atan2(ay, -ax)  # eq. (10.10)
    CX, CY, CK, CN = wind_coefficients(cfg, gamma, A_F, A_L, s_H)
    q = 0.5 * rho_air * V2
    X = q * CX * A_F  # eq. (10.11)
    Y_frd = q * CY * A_L
    K = q * CK * A_L * (A_L / cfg.L_oa)
    N_frd = q * CN * A_L * cfg.L_oa
    # Back to FLU: y and z flip, so Y and N (and M) change sign; K about x keeps its sign.
    F = (X, -Y_frd, 0.0)
    r = comp.ref
    out[0], out[1] = F[0], F[1]
    out[3] = K + r[1] * F[2] - r[2] * F[1]
    out[4] = r[2] * F[0] - r[0] * F[2]
    out[5] = -N_frd + r[0] * F[1] - r[1] * F[0]
    return out


def steady_drift_speed(
    cfg: WindageConfig,
    wind_speed: float,
    d_quadratic: float,
    direction: Literal["surge", "sway"] = "surge",
    d_linear: float = 0.0,
    rho_air: float = 1.225,
    freeboard_ratio: float = 1.0,
) -> float:
    """Steady speed (m/s) of a boat with no thrust pushed by a steady wind, in closed form.

    ``surge``: wind from dead astern; ``sway``: wind from abeam.  The drift speed ``U`` balances
    the wind load on the relative wind ``W - U`` against the water drag along that axis::

        k (W - U)^2 = d_linear U + d_quadratic U^2,   k = 1/2 rho_air |C(gamma)| A

    (C = C_X(pi) with A_F for surge, C_Y(pi/2) with A_L for sway), the root in [0, W).
    """
    W = float(wind_speed)
    if W <= 0:
        return 0.0
    # the load of a unit relative wind along the axis, as wind_load computes it
    v = (1.0, 0.0, 0.0) if direction == "surge" else (0.0, 1.0, 0.0)
    f = wind_load(cfg, np.array(v), freeboard_ratio, rho_air)
    k = abs(float(f[0] if direction == "surge" else f[1]))
    a = k - d_quadratic
    b = -(2.0 * k * W + d_linear)
    c = k * W * W
    if abs(a) < 1e-12:
        return -c / b
    disc = math.sqrt(b * b - 4.0 * a * c)
    roots = [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)]
    return float(min(r for r in roots if -1e-12 <= r <= W + 1e-12))
