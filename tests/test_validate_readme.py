"""README's and the docs' generated numbers against a fresh ``wakefield validate --quick``.

One quick run (about a minute on 2 cores) in a child process, as a user would type it; then:

* every quick check passes (a skip must say why: "full only", or "no data" without
  ``WAKEFIELD_DATA``);
* every generated region of README.md and docs/*.md is exactly what the stored run file
  (docs/validate/validation.json, a ``--full`` run) gives, so no number there is typed by hand;
* every quick number those regions quote is reproduced by the fresh run to the digits shown
  (or the ``repro`` a result states).  Full-only numbers (the GNC league, the calibration) and
  the machine-dependent benchmark figures are checked to come from the stored run file only;
  the league's stored runs are spot-checked by ``experiments.gnc_spot`` in the quick run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from wakefield.validate import core, readme

REPO = Path(__file__).resolve().parents[1]
HAVE_DATA = bool(os.environ.get("WAKEFIELD_DATA"))


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("validate-quick")
    r = subprocess.run(
        [sys.executable, "-m", "wakefield", "validate", "--quick", "--out", str(out),
         "--jobs", "2", "--no-progress"],
        cwd=REPO, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    doc = json.loads((out / "validation.json").read_text())
    doc["returncode"] = r.returncode
    doc["stdout"] = r.stdout
    doc["by_id"] = {d["id"]: core.result_from_dict(d) for d in doc["results"]}
    assert (out / "validation.md").is_file()
    return doc


@pytest.fixture(scope="module")
def stored() -> dict:
    assert readme.RUN_FILE.is_file(), "docs/validate/validation.json (a --full run) is missing"
    run = core.load_run(readme.RUN_FILE)
    assert run["mode"] == "full" and run["machine"]["cores"] and run["started"]
    return run


def test_quick_validation_passes(quick: dict) -> None:
    bad = [f"{r.id}: {r.status} {r.reason.splitlines()[0] if r.reason else r.display()}"
           for r in quick["by_id"].values() if r.status in ("fail", "error")]  # fmt: skip
    assert not bad, "\n".join(bad) + "\n" + quick["stdout"][-3000:]
    assert quick["returncode"] == 0, quick["stdout"][-3000:]
    for r in quick["by_id"].values():
        if r.status == "skip":
            ok = r.reason.startswith("full only") or (
                not HAVE_DATA and r.reason.startswith("no data")
            )
            assert ok, f"{r.id} skipped: {r.reason}"
    assert quick["by_id"]["experiments.gnc_spot"].status == "pass"  # the stored league reproduces


def _files_with_regions() -> list[Path]:
    out = []
    for f in readme.FILES:
        p = REPO / f
        if p.is_file() and readme.regions_in(p.read_text()):
            out.append(p)
    return out


def test_regions_are_generated_from_the_stored_run(stored: dict) -> None:
    files = _files_with_regions()
    assert REPO / "README.md" in files
    stale = [str(p.relative_to(REPO)) for p in files if readme.rewrite(p.read_text(), stored)
             != p.read_text()]  # fmt: skip
    assert not stale, f"{stale}: run `python -m wakefield.validate.readme` (or --store a new run)"


def _quoted_ids() -> dict[str, list[str]]:
    """Region name -> the result ids it prints, for every region in README and docs."""
    names = {n for p in _files_with_regions() for n, _ in readme.regions_in(p.read_text())}
    return {n: readme.REGIONS[n].ids() for n in sorted(names)}


@pytest.mark.parametrize("needs_data", [False, True], ids=["no-data", "shared-data"])
def test_quick_run_reproduces_every_quoted_number(quick, stored, needs_data) -> None:
    if needs_data and not HAVE_DATA:
        pytest.skip("WAKEFIELD_DATA is not set: the numbers from the shared data are not checked")
    reg = core.load_all()
    checked, wrong = 0, []
    for region, ids in _quoted_ids().items():
        for rid in ids:
            s = stored["by_id"][rid]
            if s.full_only or s.machine_dependent:
                continue  # from the stored run file (the region check above)
            if reg[s.check].needs_data != needs_data:
                continue
            q = quick["by_id"].get(rid)
            assert q is not None and q.value is not None, f"{region}: the quick run lacks {rid}"
            allowed = max(s.unit_step(), s.repro) * (1 + 1e-9) + 1e-15
            if abs(q.value - s.value) > allowed:
                wrong.append(f"{region}: {rid} quotes {s.display()}, the quick run gives "
                             f"{q.display()} ({q.value!r})")  # fmt: skip
            checked += 1
    assert not wrong, "\n".join(wrong)
    assert checked >= (1 if needs_data else 40)
