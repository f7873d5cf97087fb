"""Load YAML into typed objects; every error names the file, the key path and what was expected."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from wakefield.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


class Strict(BaseModel):
    """Base of every config object: unknown keys are errors, objects are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=False)


def load_yaml(path: str | Path) -> Any:
    """Read a YAML file, turning I/O and syntax errors into ``ConfigError``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(p), "", f"a readable YAML file ({exc.strerror or exc})") from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(str(p), where, f"valid YAML ({getattr(exc, 'problem', exc)})") from exc


def _key_path(loc: tuple[Any, ...], prefix: str = "") -> str:
    parts = [prefix] if prefix else []
    for item in loc:
        if isinstance(item, int):
            parts[-1:] = [f"{parts[-1]}[{item}]"] if parts else [f"[{item}]"]
        else:
            parts.append(str(item))
    return ".".join(parts)


def validate(model: type[M], data: Any, *, file: str | Path, key: str = "") -> M:
    """Validate ``data`` into ``model``, raising ``ConfigError`` for the first problem found."""
    if data is None:
        data = {}
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(
            x
            for x in err["loc"]
            if not (isinstance(x, str) and (x.startswith("function-") or x == "[key]"))
        )
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key (check the spelling against the documented schema)"
        elif err["type"] == "missing":
            msg = "required key is missing"
        got = err.get("input")
        if err["type"] not in ("missing", "extra_forbidden") and not isinstance(got, dict | list):
            msg = f"{msg} (got {got!r})"
        more = f" (+{len(exc.errors()) - 1} more problems)" if len(exc.errors()) > 1 else ""
        raise ConfigError(str(file), _key_path(loc, key), msg + more) from None


def load_model(model: type[M], path: str | Path) -> M:
    """Load a YAML file into ``model``."""
    return validate(model, load_yaml(path), file=path)
