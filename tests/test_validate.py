"""The validation framework itself: tolerances, the registry and its run files, skips that say
why, failures that fail, and the region rewriter of README and docs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wakefield.validate import core, readme
from wakefield.validate.core import Context, Result, Skip


def _r(**kw) -> Result:
    base = {"id": "g.x", "title": "x", "value": 1.0}
    return Result(**{**base, **kw})


@pytest.mark.parametrize(
    ("kw", "status"),
    [
        ({"value": 1.019, "reference": 1.0, "tol": 0.02, "tol_kind": "rel"}, "pass"),
        ({"value": 1.021, "reference": 1.0, "tol": 0.02, "tol_kind": "rel"}, "fail"),
        ({"value": -0.004, "reference": 0.0, "tol": 0.005, "tol_kind": "abs"}, "pass"),
        ({"value": 0.006, "reference": 0.0, "tol": 0.005, "tol_kind": "abs"}, "fail"),
        ({"value": 0.009, "tol": 0.01, "tol_kind": "le"}, "pass"),
        ({"value": 0.011, "tol": 0.01, "tol_kind": "le"}, "fail"),
        ({"value": 0.99, "tol": 0.98, "tol_kind": "ge"}, "pass"),
        ({"value": 0.97, "tol": 0.98, "tol_kind": "ge"}, "fail"),
        ({"value": 3.0, "tol_kind": "info"}, "info"),
        ({"value": float("nan"), "tol": 1.0, "tol_kind": "le"}, "fail"),
        ({"value": None, "tol_kind": "info"}, "fail"),
        ({"value": 1.0, "tol": 0.1, "tol_kind": "rel"}, "fail"),  # no reference to compare
    ],
)
def test_judge(kw: dict, status: str) -> None:
    assert _r(**kw).judge() == status


def test_display_and_precision() -> None:
    r = _r(value=-0.000204, unit="%", fmt="+.3f", scale=100.0, tol=1e-3, tol_kind="abs")
    assert r.display() == "-0.020 %"
    assert r.display_tolerance() == "±0.1 %"
    assert r.unit_step() == pytest.approx(0.5e-3 / 100)  # half of the last digit shown
    e = _r(value=3.5e-7, unit="ft/s", fmt=".1e", tol=9.5e-7, tol_kind="le")
    assert e.display() == "3.5e-7 ft/s" and e.display_tolerance() == "≤ 9.5e-7 ft/s"
    assert e.unit_step() == pytest.approx(0.05e-7)
    assert _r(value=0.671, unit="m/s", fmt=".3f", tol=0.02, tol_kind="rel").display_tolerance() \
        == "±2 %"  # fmt: skip
    with pytest.raises(ValueError, match="tol_kind"):
        _r(tol_kind="roughly")


@pytest.fixture
def fake_checks():
    """Three checks registered for the test (a pass, a failure, a skip without data, a crash),
    removed afterwards."""
    added = []

    def reg(name, func, **kw):
        core.check("physics", **kw)(func)
        added.append(f"physics.{func.__name__}")

    def fk_pass(ctx: Context) -> list[Result]:
        """A closed form that holds."""
        ctx.png("p.png").write_bytes(b"png")
        return [_r(id="physics.fk_pass", value=2.0, reference=2.0, tol=1e-9, tol_kind="abs")]

    def fk_fail(ctx: Context) -> list[Result]:
        """A number outside its tolerance."""
        return [_r(id="physics.fk_fail", value=1.5, reference=1.0, tol=0.1, tol_kind="rel")]

    def fk_data(ctx: Context) -> list[Result]:
        """Needs the shared data."""
        ctx.data("hecras", "nothing-here.hdf")
        return [_r(id="physics.fk_data")]

    def fk_crash(ctx: Context) -> list[Result]:
        """Raises."""
        raise RuntimeError("boom")

    for f in (fk_pass, fk_fail, fk_data, fk_crash):
        reg(f.__name__, f)
    yield added
    for n in added:
        core.CHECKS.pop(n, None)


def test_run_writes_json_and_md_and_reports_every_outcome(tmp_path: Path, fake_checks) -> None:
    chosen = core.select(fake_checks)
    assert sorted(c.name for c in chosen) == sorted(fake_checks)
    doc = core.run(chosen, full=False, out=tmp_path, jobs=1, progress=False, data_dir=None)
    by = {r["id"]: r for r in json.loads((tmp_path / "validation.json").read_text())["results"]}
    assert by["physics.fk_pass"]["status"] == "pass"
    assert by["physics.fk_fail"]["status"] == "fail"
    assert by["physics.fk_data"]["status"] == "skip"
    assert by["physics.fk_data"]["reason"].startswith("no data")
    assert (
        by["physics.fk_crash"]["status"] == "error" and "boom" in by["physics.fk_crash"]["reason"]
    )
    assert doc["counts"] == {"pass": 1, "fail": 1, "skip": 1, "error": 1}
    assert (tmp_path / "physics.fk_pass" / "p.png").is_file()  # a check's PNGs in its folder
    md = (tmp_path / "validation.md").read_text()
    assert "**FAIL**" in md and "skipped: no data" in md and "**ERROR**" in md
    assert "`wakefield validate --quick --only physics.fk_fail`" in md  # how to reproduce


def test_cli_exit_codes(tmp_path: Path, fake_checks, capsys) -> None:
    from wakefield.validate import cli

    assert cli._cli(["--only", "physics.fk_pass", "--out", str(tmp_path / "a"), "--jobs", "1",
                     "--no-progress"]) == 0  # fmt: skip
    assert cli._cli(["--only", "physics.fk_fail", "--out", str(tmp_path / "b"), "--jobs", "1",
                     "--no-progress"]) == 1  # fmt: skip
    assert cli._cli(["--only", "no.such_check"]) == 2
    assert "no check 'no.such_check'" in capsys.readouterr().err


def test_context_data_skips_with_the_reason(tmp_path: Path) -> None:
    with pytest.raises(Skip, match="WAKEFIELD_DATA is not set"):
        Context(full=False, out=tmp_path, data_dir=None).data("hecras")
    with pytest.raises(Skip, match="missing"):
        Context(full=False, out=tmp_path, data_dir=tmp_path).data("hecras", "x.hdf")


def test_every_group_module_registers_and_names_are_unique() -> None:
    reg = core.load_all()
    assert {c.group for c in reg.values()} == set(core.GROUPS)
    for c in reg.values():
        assert c.doc, f"{c.name} has no docstring"


def _run_doc(results: list[Result]) -> dict:
    return {
        "by_id": {r.id: r for r in results},
        "mode": "full",
        "started": "2025-01-01T00:00:00Z",
        "machine": {"cpu": "cpu", "cores": 2, "load_average_1min": 1.0},
        "git": "abc",
    }


def test_regions_are_rewritten_from_the_run_and_fail_on_unknowns() -> None:
    res = [Result("waves.peak_energy_seed0", "t", -0.022, "%", fmt="+.1f", scale=100.0,
                  check="waves.j"),
           Result("waves.peak_energy_worst6", "t", 0.046, "%", fmt=".1f", scale=100.0,
                  check="waves.j")]  # fmt: skip
    text = "before (<!-- validate:waves-peak -->stale 9.9 %<!-- /validate:waves-peak -->) after"
    new = readme.rewrite(text, _run_doc(res))
    assert new == ("before (<!-- validate:waves-peak -->seed 0 -2.2 %, worst of seeds 0-5 4.6 %"
                   "<!-- /validate:waves-peak -->) after")  # fmt: skip
    assert readme.rewrite(new, _run_doc(res)) == new  # idempotent
    block = "<!-- validate:waves-peak -->\nold\n<!-- /validate:waves-peak -->"
    assert readme.rewrite(block, _run_doc(res)).count("\n") == 2  # a block stays a block
    with pytest.raises(readme.RegionError, match="unknown region"):
        readme.rewrite("<!-- validate:nope -->x<!-- /validate:nope -->", _run_doc(res))
    with pytest.raises(readme.RegionError, match="no result 'waves.peak_energy_worst6'"):
        readme.rewrite(text, _run_doc(res[:1]))


def test_every_region_id_is_produced_by_a_registered_check() -> None:
    import inspect

    reg = core.load_all()
    src = "".join(inspect.getsource(c.func) for c in reg.values())
    for name, spec in readme.REGIONS.items():
        for rid in spec.ids():
            stem = rid.split(".", 1)[1]
            parts = [p for p in stem.split("_") if p]
            # ids are built in the checks' source (literally or from a boat / controller name)
            assert any(p in src for p in parts), (name, rid)
