"""Per-config compiled constants, cached by the config object's identity.

The force models are called every physics step with the same (immutable once loaded) config
objects; turning a config into the handful of floats a step needs is done once per object.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

T = TypeVar("T")


class CompiledCache(Generic[T]):
    """``cache(cfg)`` -> ``build(cfg)``, built once per config object (keyed by ``id`` and
    checked by identity, so a new object that reuses a freed id is rebuilt)."""

    def __init__(self, build: Callable[[Any], T], limit: int = 4096) -> None:
        self._build, self._limit = build, limit
        self._items: dict[int, tuple[Any, T]] = {}

    def __call__(self, cfg: Any) -> T:
        hit = self._items.get(id(cfg))
        if hit is not None and hit[0] is cfg:
            return hit[1]
        if len(self._items) > self._limit:
            self._items.clear()
        out = self._build(cfg)
        self._items[id(cfg)] = (cfg, out)
        return out
