"""Scenario files: every validation error names the file, the key path and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest

from wakefield.config.scenario import load_scenario
from wakefield.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "scen.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, key, words",
    [
        ("name: x\nduration: -5\n", "duration", "greater than 0"),
        ("name: x\nphysics: {dt: fast}\n", "physics.dt", "valid number"),
        ("name: x\nphysics: {dt: 0.001, field_rate_hz: 33}\n", "physics", "whole number"),
        ("name: x\nboats: [{id: a, boat: b.yaml, start: {xx: 1}}]\n", "boats[0].start.xx",
         "unknown key"),
        ("name: x\nboats: [{id: 'a b', boat: b.yaml}]\n", "boats[0].id", "must match"),
        ("name: x\nboats: [{id: a, boat: b.yaml}, {id: a, boat: c.yaml}]\n", "", "unique"),
        ("name: x\nobstacles: [{name: p, type: cylinder}]\n", "obstacles[0]", "radius"),
        ("name: x\nfields: {current: []}\n", "fields.current", ""),
        ("duration: 5\n", "name", "required"),
    ],
)  # fmt: skip
def test_errors_name_file_key_and_expectation(tmp_path, text, key, words):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    err = ei.value
    assert err.file == str(p)
    assert err.key == key or (key == "" and err.key in ("", "<top>"))
    assert words in str(err)
    assert str(p) in str(err)


def test_yaml_syntax_error_names_line(tmp_path):
    p = _write(tmp_path, "name: x\nboats: [\n  - id: a\n")
    with pytest.raises(ConfigError, match=r"line \d+"):
        load_scenario(p)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="readable YAML"):
        load_scenario(tmp_path / "nope.yaml")


def test_every_shipped_scenario_validates():
    files = sorted((REPO / "scenarios").glob("*.yaml"))
    assert files, "no scenarios shipped"
    for f in files:
        loaded = load_scenario(f)
        assert loaded.scenario.name
        for b in loaded.scenario.boats:
            assert loaded.resolve(b.boat).is_file(), f"{f}: boat file {b.boat} missing"


def test_overrides_and_config_hash(tmp_path):
    p = _write(tmp_path, "name: x\nseed: 1\n")
    a = load_scenario(p)
    b = a.with_overrides(seed=2, duration=3.0)
    assert b.scenario.seed == 2 and b.scenario.duration == 3.0
    assert a.config_hash() != b.config_hash()
    assert a.config_hash() == load_scenario(p).config_hash()
    with pytest.raises(ConfigError, match="duration"):
        a.with_overrides(duration=-1)
