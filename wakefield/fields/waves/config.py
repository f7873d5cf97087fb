"""Wave field specs (``fields.waves[i]`` in a scenario), one model per ``type``.

Directions (``direction_deg``) are the direction the waves travel *towards*, in degrees
counter-clockwise from east (x).  ``depth`` is the water depth in metres (omit it for deep
water).  See ``docs/waves.md``.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from wakefield.config.loader import Strict


class _Common(Strict):
    depth: float | None = Field(None, gt=0, description="water depth, m; None = deep water")


class RegularSpec(_Common):
    """A monochromatic Airy wave: ``eta = a cos(k.x - omega t + phase)``."""

    type: Literal["regular"]
    amplitude: float | None = Field(None, gt=0, description="m")
    height: float | None = Field(None, gt=0, description="crest to trough, m (= 2 amplitude)")
    period: float = Field(gt=0, description="s")
    direction_deg: float = 0.0
    phase: float = Field(0.0, description="rad")

    @model_validator(mode="after")
    def _one_size(self) -> RegularSpec:
        if (self.amplitude is None) == (self.height is None):
            raise ValueError("give exactly one of 'amplitude' or 'height'")
        return self

    @property
    def a(self) -> float:
        return self.amplitude if self.amplitude is not None else 0.5 * float(self.height)


class _Irregular(_Common):
    direction_deg: float = 0.0
    spreading: float | None = Field(
        10.0, ge=0, le=1000, description="cos-2s exponent s; null = long-crested"
    )
    n_frequencies: int = Field(64, ge=1, le=4096)
    n_directions: int = Field(4, ge=1, le=256)
    seed: int = Field(0, description="added to the scenario seed for this component's phases")
    omega_range: tuple[float, float] | None = Field(
        None, description="[lo, hi] rad/s; default: the band holding 99.5 % of the variance"
    )

    @model_validator(mode="after")
    def _range(self):
        if self.omega_range is not None and not 0 < self.omega_range[0] < self.omega_range[1]:
            raise ValueError("omega_range must be [lo, hi] with 0 < lo < hi (rad/s)")
        if self.n_frequencies * (self.n_directions if self.spreading is not None else 1) > 65536:
            raise ValueError("n_frequencies * n_directions must be at most 65536")
        return self


class JonswapSpec(_Irregular):
    type: Literal["jonswap"]
    hs: float = Field(gt=0, description="significant wave height, m")
    tp: float = Field(gt=0, description="peak period, s")
    gamma: float = Field(3.3, ge=1, le=20, description="peak enhancement factor")


class PiersonMoskowitzSpec(_Irregular):
    """Fully developed sea: from ``hs`` and ``tp``, or from the 10 m ``wind_speed``."""

    type: Literal["pierson_moskowitz"]
    hs: float | None = Field(None, gt=0)
    tp: float | None = Field(None, gt=0)
    wind_speed: float | None = Field(None, gt=0, description="U10, m/s")

    @model_validator(mode="after")
    def _either(self) -> PiersonMoskowitzSpec:
        by_sea = self.hs is not None and self.tp is not None
        if by_sea == (self.wind_speed is not None) or (self.hs is None) != (self.tp is None):
            raise ValueError("give either both 'hs' and 'tp', or 'wind_speed'")
        return self


class WindSeaSpec(_Irregular):
    """Fetch-limited JONSWAP sea from the 10 m wind speed and the fetch."""

    type: Literal["wind_sea"]
    wind_speed: float = Field(gt=0, description="U10, m/s")
    fetch: float = Field(gt=0, description="m")
    gamma: float = Field(3.3, ge=1, le=20)


class SwellSpec(_Irregular):
    """A narrow-banded, narrow-spread JONSWAP component."""

    type: Literal["swell"]
    hs: float = Field(gt=0)
    tp: float = Field(gt=0)
    gamma: float = Field(6.0, ge=1, le=20)
    spreading: float | None = Field(75.0, ge=0, le=1000)
    n_frequencies: int = Field(32, ge=1, le=4096)


SPEC_TYPES: dict[str, type[_Common]] = {
    "regular": RegularSpec,
    "jonswap": JonswapSpec,
    "pierson_moskowitz": PiersonMoskowitzSpec,
    "wind_sea": WindSeaSpec,
    "swell": SwellSpec,
}
