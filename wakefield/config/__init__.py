"""Configuration as data: YAML files validated into frozen, typed objects (pydantic)."""

from wakefield.config.loader import Strict, load_model, load_yaml, validate

__all__ = ["Strict", "load_model", "load_yaml", "validate"]
