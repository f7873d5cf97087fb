"""Disturbance levels (calm, moderate, harsh): named sets of current, wind and wave parameters.

The levels are data (``levels.yaml`` next to this file, or a file of the same layout given with
``--levels``); ``Level.field_specs(seed)`` draws one seed's directions and returns scenario
``fields`` specs: a uniform current plus seeded turbulence, a log-profile wind plus Kaimal gusts
(DNV-RP-C205 Sec. 2.3), a JONSWAP wind sea (DNV-RP-C205 Sec. 3.5.5).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from wakefield.config.loader import Strict, load_yaml, validate
from wakefield.errors import ConfigError

LEVELS_FILE = Path(__file__).with_name("levels.yaml")


class CurrentLevel(Strict):
    speed: float = Field(0.0, ge=0, description="uniform current, m/s")
    direction_deg: float = Field(0.0, description="flow toward, CCW from east")
    direction_jitter_deg: float = Field(0.0, ge=0, le=180)
    turbulence_std: float = Field(0.0, ge=0, description="m/s per horizontal component")
    length_scale: float = Field(10.0, gt=0, description="m")
    time_scale: float = Field(30.0, gt=0, description="s")


class WindLevel(Strict):
    speed: float = Field(0.0, ge=0, description="mean at 10 m, m/s")
    direction_from_deg: float = Field(0.0, description="compass bearing it blows from")
    direction_jitter_deg: float = Field(0.0, ge=0, le=180)
    turbulence_intensity: float = Field(0.0, ge=0, le=1)
    z0: float = Field(2e-4, gt=0, description="roughness length, m")


class WavesLevel(Strict):
    hs: float = Field(0.0, ge=0, description="significant wave height, m")
    tp: float = Field(2.0, gt=0, description="peak period, s")
    direction_deg: float = Field(0.0, description="propagation toward, CCW from east")
    direction_jitter_deg: float = Field(0.0, ge=0, le=180)
    n_frequencies: int = Field(24, ge=1, le=256)


class Level(Strict):
    name: str
    description: str = ""
    current: CurrentLevel = CurrentLevel()
    wind: WindLevel = WindLevel()
    waves: WavesLevel = WavesLevel()

    def field_specs(self, seed: int) -> dict[str, list[dict[str, Any]]]:
        """The scenario ``fields`` of this level for ``seed`` (directions drawn per seed)."""
        rng = np.random.default_rng([int(seed), 0xBE7C4])

        def jitter(a: float, j: float) -> float:
            return float(a + rng.uniform(-j, j)) if j > 0 else float(a)

        out: dict[str, list[dict[str, Any]]] = {}
        c = self.current
        cd = jitter(c.direction_deg, c.direction_jitter_deg)
        water: list[dict[str, Any]] = []
        if c.speed > 0:
            th = math.radians(cd)
            vel = [c.speed * math.cos(th), c.speed * math.sin(th)]
            water.append({"type": "uniform", "velocity": vel})
        if c.turbulence_std > 0:
            water.append({"type": "turbulence", "std": c.turbulence_std,
                          "length_scale": c.length_scale, "time_scale": c.time_scale,
                          "seed": int(seed)})  # fmt: skip
        if water:
            out["water"] = water
        w = self.wind
        wd = jitter(w.direction_from_deg, w.direction_jitter_deg) % 360.0
        if w.speed > 0:
            out["wind"] = [{"type": "profile", "speed": w.speed, "direction_from_deg": wd,
                            "law": "log", "z0": w.z0}]  # fmt: skip
            if w.turbulence_intensity > 0:
                out["wind"].append({"type": "gusts", "mean_speed": w.speed,
                                    "direction_from_deg": wd,
                                    "turbulence_intensity": w.turbulence_intensity,
                                    "seed": int(seed)})  # fmt: skip
        v = self.waves
        if v.hs > 0:
            out["waves"] = [{"type": "jonswap", "hs": v.hs, "tp": v.tp,
                             "direction_deg": jitter(v.direction_deg, v.direction_jitter_deg),
                             "n_frequencies": v.n_frequencies, "n_directions": 1,
                             "seed": int(seed)}]  # fmt: skip
        return out


def load_levels(path: str | Path = LEVELS_FILE) -> dict[str, Level]:
    """Every level of a levels file, by name (``ConfigError`` naming the file and key)."""
    raw = load_yaml(path)
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(str(path), "", "a mapping of level name -> {current, wind, waves}")
    return {
        str(name): validate(Level, {"name": str(name), **(spec or {})}, file=path, key=str(name))
        for name, spec in raw.items()
    }


def get_level(name: str, path: str | Path = LEVELS_FILE) -> Level:
    levels = load_levels(path)
    if name not in levels:
        raise ConfigError(str(path), name, f"a known level ({', '.join(levels)})")
    return levels[name]
