"""The registry of checks, the result of one measured number, and the run that writes them.

A *check* is a small function registered with :func:`check` under a group (``physics``,
``waves``, ``wind``, ``water``, ``experiments``, ``calibration``, ``interop``, ``benchmarks``).
It computes its numbers at run time and returns them as :class:`Result` objects, each with the
reference it is compared with, the tolerance and the test that asserts it too.  ``--quick``
results are computed the same way in ``--full`` (so a full run file holds every quick number);
``--full`` adds the long versions under their own ids.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

GROUPS = (
    "physics",
    "waves",
    "wind",
    "water",
    "experiments",
    "calibration",
    "interop",
    "benchmarks",
)
REPO = Path(__file__).resolve().parents[2]
TOL_KINDS = ("rel", "abs", "le", "ge", "info")


class Skip(Exception):  # noqa: N818 - a control-flow signal, not an error
    """Raised by a check that cannot run here (``"no data"``, a missing tool, ``"full only"``)."""


@dataclass
class Result:
    """One number of a check, compared with its reference.

    ``tol_kind``: ``rel`` |value - reference| <= tol |reference|; ``abs`` |value - reference| <=
    tol; ``le`` value <= tol (an upper bound, e.g. a maximum error); ``ge`` value >= tol;
    ``info`` measured and reported, not judged (benchmark figures).  ``scale`` and ``fmt`` give
    the displayed value (``scale`` 100 for per cent).  ``repro``: how far another machine's run
    may differ from this one's (value units) where a long run amplifies round-off; 0 means
    "to the displayed digits".
    """

    id: str
    title: str
    value: float | None
    unit: str = ""
    reference: float | None = None
    ref_text: str = ""
    tol: float | None = None
    tol_kind: str = "abs"
    fmt: str = ".4g"
    scale: float = 1.0
    test: str = ""
    note: str = ""
    repro: float = 0.0
    machine_dependent: bool = False
    full_only: bool = False
    status: str = ""
    reason: str = ""
    check: str = ""
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.tol_kind not in TOL_KINDS:
            raise ValueError(f"{self.id}: tol_kind {self.tol_kind!r} not in {TOL_KINDS}")
        if self.value is not None:
            self.value = float(self.value)

    def judge(self) -> str:
        """``pass``, ``fail`` or ``info``: the value against the reference and tolerance."""
        v = self.value
        if self.tol_kind == "info":
            return "info" if v is not None and math.isfinite(v) else "fail"
        if v is None or not math.isfinite(v) or self.tol is None:
            return "fail"
        if self.tol_kind == "le":
            ok = v <= self.tol
        elif self.tol_kind == "ge":
            ok = v >= self.tol
        else:
            if self.reference is None:
                return "fail"
            err = abs(v - self.reference)
            ok = err <= (self.tol * abs(self.reference) if self.tol_kind == "rel" else self.tol)
        return "pass" if ok else "fail"

    def display(self) -> str:
        """The value as the tables print it (number, then unit)."""
        if self.value is None:
            return "n/a"
        return _num(self.value * self.scale, self.fmt) + _unit(self.unit)

    def reference_number(self) -> str:
        """The reference as a number with its unit ('' when there is none, or it is a 0 that
        the text explains)."""
        if self.reference is None or (self.reference == 0 and self.ref_text):
            return ""
        return _num(self.reference * self.scale, self.fmt.replace("+", "")) + _unit(self.unit)

    def display_reference(self) -> str:
        ref = self.reference_number()
        if ref and self.ref_text:
            return f"{ref} ({self.ref_text})"
        return ref or self.ref_text

    def display_tolerance(self) -> str:
        if self.tol_kind == "info" or self.tol is None:
            return "reported"
        t = self.tol
        if self.tol_kind == "rel":
            return f"±{_short(100 * t)} %"
        s = _short(t * self.scale) + _unit(self.unit)
        return {"abs": f"±{s}", "le": f"≤ {s}", "ge": f"≥ {s}"}[self.tol_kind]

    def unit_step(self) -> float:
        """Half a unit of the last displayed digit, in value units (0 when not decimal)."""
        spec = self.fmt.lstrip("+")
        if spec.endswith("f") and spec[:-1].lstrip(".").isdigit():
            return 0.5 * 10.0 ** (-int(spec[:-1].lstrip("."))) / self.scale
        if spec.endswith(("e", "g")) and self.value:
            digits = int(spec[:-1].lstrip(".") or 6)
            exp = math.floor(math.log10(abs(self.value * self.scale)))
            keep = digits if spec.endswith("e") else digits - 1
            return 0.5 * 10.0 ** (exp - keep) / self.scale
        return 0.0

    def command(self) -> str:
        mode = " --full" if self.full_only else " --quick"
        return f"wakefield validate{mode} --only {self.check}"


def _num(x: float, fmt: str) -> str:
    s = format(x, fmt)
    return s.replace("e-0", "e-").replace("e+0", "e").replace("e+", "e")


def _short(x: float) -> str:
    return f"{x:.3g}".replace("e-0", "e-")


def _unit(u: str) -> str:
    if not u:
        return ""
    return u if u == "°" else f" {u}"


@dataclass
class Context:
    """What a check gets: the mode, its output folder (for PNGs) and the shared data."""

    full: bool
    out: Path
    data_dir: Path | None

    def data(self, *parts: str) -> Path:
        """A path under ``WAKEFIELD_DATA``; raises ``Skip("no data")`` when it is absent."""
        if self.data_dir is None:
            raise Skip("no data (WAKEFIELD_DATA is not set)")
        p = self.data_dir.joinpath(*parts)
        if not p.exists():
            raise Skip(f"no data ({p} is missing)")
        return p

    def png(self, name: str) -> Path:
        self.out.mkdir(parents=True, exist_ok=True)
        return self.out / name


@dataclass(frozen=True)
class Check:
    name: str  # "group.name"
    group: str
    func: Callable[[Context], list[Result]]
    doc: str
    cost: float  # rough CPU seconds of the quick version (scheduling: longest first)
    full_only: bool = False
    needs_data: bool = False
    exclusive: bool = False  # runs alone after the others (timings; its own processes)


CHECKS: dict[str, Check] = {}


def check(
    group: str,
    *,
    cost: float = 1.0,
    full_only: bool = False,
    needs_data: bool = False,
    exclusive: bool = False,
) -> Callable[[Callable[[Context], list[Result]]], Callable[[Context], list[Result]]]:
    """Register ``func`` as the check ``group.<func name>``."""
    if group not in GROUPS:
        raise ValueError(f"unknown group {group!r}; expected one of {GROUPS}")

    def deco(func: Callable[[Context], list[Result]]) -> Callable[[Context], list[Result]]:
        name = f"{group}.{func.__name__}"
        if name in CHECKS:
            raise ValueError(f"check {name} registered twice")
        doc = " ".join((func.__doc__ or "").strip().split("\n\n")[0].split())
        CHECKS[name] = Check(name, group, func, doc, cost, full_only, needs_data, exclusive)
        return func

    return deco


def load_all() -> dict[str, Check]:
    """Import every group's module (they register their checks) and return the registry."""
    import importlib

    for g in GROUPS:
        importlib.import_module(f"wakefield.validate.{g}")
    return CHECKS


def select(only: Sequence[str] | None = None, groups: Sequence[str] | None = None) -> list[Check]:
    """Checks by exact name or group (``--only``, ``--group``); every check when both are empty."""
    reg = load_all()
    chosen = list(reg.values())
    if groups:
        bad = sorted(set(groups) - set(GROUPS))
        if bad:
            raise ValueError(f"unknown group(s) {bad}; expected some of {list(GROUPS)}")
        chosen = [c for c in chosen if c.group in groups]
    if only:
        names = set()
        for o in only:
            hits = [c.name for c in reg.values() if c.name == o or c.name.startswith(o + ".")]
            if not hits:
                close = [n for n in reg if o.split(".")[-1] in n]
                raise ValueError(f"no check {o!r}; close: {close or sorted(reg)[:8]}")
            names.update(hits)
        chosen = [c for c in chosen if c.name in names]
    return chosen


def run_check(name: str, full: bool, out: str, data_dir: str | None) -> dict[str, Any]:
    """Run one check (in this process or a worker); its results as dicts, never raising."""
    from wakefield.threads import limit_blas_threads

    limit_blas_threads(1)
    chk = load_all()[name]
    ctx = Context(full=full, out=Path(out) / name, data_dir=Path(data_dir) if data_dir else None)
    c0, w0 = time.process_time(), time.perf_counter()
    results: list[Result]
    if chk.full_only and not full:
        results = [_placeholder(chk, "skip", "full only (run with --full)")]
    else:
        try:
            results = list(chk.func(ctx))
            if not results:
                results = [_placeholder(chk, "error", "the check returned no result")]
            for r in results:
                r.check = name
                r.full_only = r.full_only or chk.full_only
                if not r.status:
                    r.status = r.judge()
        except Skip as exc:
            results = [_placeholder(chk, "skip", str(exc))]
        except Exception as exc:  # a broken check is reported, the others go on
            tb = traceback.format_exc(limit=6)
            results = [_placeholder(chk, "error", f"{type(exc).__name__}: {exc}\n{tb}")]
    return {
        "check": name,
        "group": chk.group,
        "doc": chk.doc,
        "cpu_s": time.process_time() - c0,
        "wall_s": time.perf_counter() - w0,
        "results": [asdict(r) for r in results],
    }


def _placeholder(chk: Check, status: str, reason: str) -> Result:
    return Result(
        id=chk.name, title=chk.doc, value=None, status=status, reason=reason, check=chk.name,
        tol_kind="info", full_only=chk.full_only,
    )  # fmt: skip


def run(
    checks: Sequence[Check],
    *,
    full: bool,
    out: Path,
    jobs: int = 1,
    progress: bool = True,
    data_dir: Path | None = None,
) -> dict[str, Any]:
    """Run ``checks`` (``jobs`` processes), write ``validation.json`` and ``validation.md`` into
    ``out`` and return the run document."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    started = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    # longest first, so the workers end together; exclusive checks (benchmarks, the league with
    # its own processes) run one by one after the others, on an otherwise idle machine
    order = sorted(checks, key=lambda c: -c.cost)
    dd = str(data_dir) if data_dir else None
    shared = [(c.name, full, str(out), dd) for c in order if not (c.exclusive and full)]
    alone = [(c.name, full, str(out), dd) for c in order if c.exclusive and full]
    done: dict[str, dict] = {}
    bar = tqdm(total=len(order), desc="validate", unit="check", disable=not progress)
    if jobs <= 1 or len(shared) <= 1:
        alone = shared + alone
    else:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            futs = {ex.submit(run_check, *a): a[0] for a in shared}
            for f in as_completed(futs):
                done[futs[f]] = f.result()
                bar.set_postfix_str(futs[f], refresh=False)
                bar.update(1)
    for a in alone:
        bar.set_postfix_str(a[0], refresh=False)
        done[a[0]] = run_check(*a)
        bar.update(1)
    bar.close()
    by_name = [done[c.name] for c in sorted(checks, key=lambda c: (GROUPS.index(c.group), c.name))]
    results = [r for d in by_name for r in d["results"]]
    counts: dict[str, int] = {}
    for r in results:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    doc = {
        "mode": "full" if full else "quick",
        "started": started,
        "wall_s": time.perf_counter() - t0,
        "jobs": jobs,
        "machine": machine(),
        "git": _git_head(),
        "data_dir": str(data_dir) if data_dir else None,
        "counts": counts,
        "checks": [{k: v for k, v in d.items() if k != "results"} for d in by_name],
        "results": results,
    }
    (out / "validation.json").write_text(json.dumps(doc, indent=1, default=_jsonable) + "\n")
    (out / "validation.md").write_text(markdown(doc))
    return doc


def _jsonable(x: Any) -> Any:
    try:
        import numpy as np

        if isinstance(x, np.generic):
            return x.item()
        if isinstance(x, np.ndarray):
            return x.tolist()
    except ImportError:  # pragma: no cover
        pass
    return str(x)


def machine() -> dict[str, Any]:
    """The machine a run was made on (benchmark figures are only valid there)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "system": f"{platform.system()} {platform.release()}",
        "load_average_1min": load,
    }


def _git_head() -> str | None:
    import subprocess

    try:
        r = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "--short=12", "HEAD"],
            capture_output=True, text=True, timeout=10, check=False,
        )  # fmt: skip
    except OSError:
        return None
    return r.stdout.strip() or None


def result_from_dict(d: dict[str, Any]) -> Result:
    return Result(**d)


def load_run(path: Path) -> dict[str, Any]:
    """A run document (``validation.json``) with its results as :class:`Result` by id."""
    doc = json.loads(Path(path).read_text())
    doc["by_id"] = {r["id"]: result_from_dict(r) for r in doc["results"]}
    return doc


STATUS_MARK = {"pass": "pass", "fail": "**FAIL**", "info": "reported", "skip": "skipped",
               "error": "**ERROR**"}  # fmt: skip


def markdown(doc: dict[str, Any]) -> str:
    """``validation.md``: one table per group, then the reasons of skips and errors."""
    m = doc["machine"]
    lines = [
        f"# Validation ({doc['mode']})",
        "",
        f"Run {doc['started']} at commit {doc.get('git') or '?'}; {doc['wall_s']:.0f} s wall "
        f"with {doc['jobs']} process(es) on {m['cores']} cores ({m['cpu']}, load "
        f"{m['load_average_1min']}); data: {doc['data_dir'] or 'none (WAKEFIELD_DATA unset)'}.",
        "",
        "Counts: " + ", ".join(f"{k} {v}" for k, v in sorted(doc["counts"].items())),
        "",
    ]
    results = [result_from_dict(r) for r in doc["results"]]
    notes = []
    for g in GROUPS:
        rs = [r for r in results if r.check.split(".")[0] == g]
        if not rs:
            continue
        lines += [f"## {g}", "", "| id | check | value | reference | tolerance | result | "
                  "reproduce |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in rs:
            status = STATUS_MARK.get(r.status, r.status)
            if r.status in ("skip", "error"):
                status += f": {r.reason.splitlines()[0]}" if r.reason else ""
                if r.status == "error":
                    notes.append(f"- `{r.id}`:\n\n```\n{r.reason}\n```")
            test = f"; test `{r.test}`" if r.test else ""
            lines.append(
                f"| `{r.id}` | {r.title} | {r.display()} | {r.display_reference()} | "
                f"{r.display_tolerance()} | {status} | `{r.command()}`{test} |"
            )
            if r.note:
                notes.append(f"- `{r.id}`: {r.note}")
        lines.append("")
    if notes:
        lines += ["## Notes", "", *notes, ""]
    return "\n".join(lines)
