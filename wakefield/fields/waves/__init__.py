"""The waves field: directional sea spectra and linear wave kinematics (see ``docs/waves.md``).

``build(specs, ctx)`` turns the scenario's ``fields.waves`` list into one :class:`WaveField`.
All specs go into a single component table (rather than a ``SumField``) so that Wheeler
stretching uses the total surface elevation; they must therefore share one ``depth``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from wakefield.errors import ConfigError
from wakefield.fields.registry import BuildContext, validate_spec
from wakefield.fields.waves.components import Components, discretise, regular
from wakefield.fields.waves.config import (
    SPEC_TYPES,
    JonswapSpec,
    PiersonMoskowitzSpec,
    RegularSpec,
    SwellSpec,
    WindSeaSpec,
)
from wakefield.fields.waves.field import WaveField
from wakefield.fields.waves.grid import height_grid, make_grid
from wakefield.fields.waves.spectra import (
    G_DEFAULT,
    JonswapSpectrum,
    fetch_limited,
    pierson_moskowitz_from_wind,
    wavenumber,
)

__all__ = ["WaveField", "build", "build_spec", "height_grid", "make_grid", "wavenumber"]


def _rng(ctx_seed: int, spec_seed: int, index: int) -> np.random.Generator:
    """The generator of spec ``index``: a function of the run seed, the spec seed and the index."""
    entropy = [int(ctx_seed) % 2**64, int(spec_seed) % 2**64, int(index)]
    return np.random.default_rng(np.random.SeedSequence(entropy))


def spectrum_of(spec: Any, g: float = G_DEFAULT) -> JonswapSpectrum:
    """The frequency spectrum of an irregular-sea spec."""
    if isinstance(spec, JonswapSpec):
        return JonswapSpectrum.from_hs_tp(spec.hs, spec.tp, spec.gamma, "jonswap")
    if isinstance(spec, SwellSpec):
        return JonswapSpectrum.from_hs_tp(spec.hs, spec.tp, spec.gamma, "swell")
    if isinstance(spec, PiersonMoskowitzSpec):
        if spec.wind_speed is not None:
            hs, tp = pierson_moskowitz_from_wind(spec.wind_speed, g)
        else:
            hs, tp = float(spec.hs), float(spec.tp)
        return JonswapSpectrum.from_hs_tp(hs, tp, 1.0, "pierson_moskowitz")
    if isinstance(spec, WindSeaSpec):
        hs, tp, developed = fetch_limited(spec.wind_speed, spec.fetch, g)
        # fully developed: the Pierson-Moskowitz shape (gamma = 1)
        return JonswapSpectrum.from_hs_tp(hs, tp, 1.0 if developed else spec.gamma, "wind_sea")
    raise TypeError(f"no spectrum for {type(spec).__name__}")


def build_spec(
    spec: Any, *, seed: int, index: int, g: float = G_DEFAULT
) -> tuple[Components, dict[str, Any]]:
    """Components of one validated spec, and its summary for ``info()``."""
    depth = math.inf if spec.depth is None else float(spec.depth)
    direction = math.radians(spec.direction_deg)
    if isinstance(spec, RegularSpec):
        comps = regular(spec.a, spec.period, direction, spec.phase, depth, g)
        summary = {
            "type": "regular",
            "amplitude": spec.a,
            "period": spec.period,
            "direction_deg": spec.direction_deg,
            "hs": 4.0 * math.sqrt(comps.m0),
            "tp": spec.period,
            "wavelength": float(2.0 * math.pi / comps.k[0]),
        }
        return comps, summary
    spectrum = spectrum_of(spec, g)
    comps = discretise(
        spectrum,
        spectrum.omega_p,
        direction=direction,
        spreading=spec.spreading,
        n_frequencies=spec.n_frequencies,
        n_directions=spec.n_directions,
        depth=depth,
        g=g,
        rng=_rng(seed, spec.seed, index),
        band=spec.omega_range,
    )
    summary = {
        "type": spec.type,
        "hs_target": spectrum.hs,
        "hs": 4.0 * math.sqrt(comps.m0),
        "tp": spectrum.tp,
        "gamma": spectrum.gamma,
        "direction_deg": spec.direction_deg,
        "spreading": spec.spreading,
        "n_components": comps.size,
        "seed": spec.seed,
    }
    return comps, summary


def build(specs: Sequence[Mapping[str, Any]], ctx: BuildContext) -> WaveField:
    """The waves field of a scenario's ``fields.waves`` list (kind ``"waves"``)."""
    parts: list[Components] = []
    summaries: list[dict[str, Any]] = []
    depth: float | None = None
    for i, raw in enumerate(specs):
        kind, spec, key = validate_spec(raw, SPEC_TYPES, ctx, i)
        d = math.inf if spec.depth is None else float(spec.depth)
        if depth is None:
            depth = d
        elif d != depth:
            raise ConfigError(
                ctx.source_file,
                f"{key}.depth",
                f"the same depth in every waves spec (got {d}, the first one has {depth})",
            )
        comps, summary = build_spec(spec, seed=ctx.seed, index=i)
        parts.append(comps)
        summaries.append(summary)
    if not parts:
        raise ConfigError(ctx.source_file, ctx.key_prefix, "at least one waves spec")
    table = Components.concat(parts)
    hs = 4.0 * math.sqrt(table.m0)
    desc = " + ".join(s["type"] for s in summaries) + f": Hs {hs:.2f} m, {table.size} components"
    return WaveField(table, depth=float(depth), seed=ctx.seed, description=desc, parts=summaries)
