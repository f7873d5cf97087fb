"""A run's output folder: ``trajectory.csv``, ``events.jsonl``, ``summary.json``, ``config.json``.

Rows are written whole: each flush is one ``write`` of complete lines, and a write that fails
half-way (a full disk) is cut back to the last whole line, so a run that fails or is killed
leaves files a CSV reader can take as they are.  The files are flushed every 50 rows or every
second, and synced to disk when closed.  ``summary.json`` is written at the end, also after an
error (``"status": "failed"``), atomically (a reader sees the old one or the new one, never half
of one); when the physics process itself is gone, ``summary_from_outputs`` rebuilds it from
the files.

Statuses: ``ok`` (ran to the end), ``modified`` (ran to the end, but a client reset the world or
spawned a boat: the trajectory is not the scenario's alone), ``stopped`` (Ctrl-C, SIGTERM),
``killed`` (the process that ran it died), ``failed`` (an error, named in ``error``).

``trajectory.csv`` has an ``episode`` column: 0 from the start, one more after each ``reset``
(whose time starts again at 0).
"""

from __future__ import annotations

import csv
import errno
import fcntl
import io
import json
import math
import os
import platform
import shutil
import time
from collections.abc import Iterable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from wakefield import __version__
from wakefield.config.scenario import LoadedScenario
from wakefield.errors import WakefieldError
from wakefield.state import BoatState

TRAJECTORY_COLUMNS = [
    "t", "boat", "x", "y", "z", "roll", "pitch", "yaw",
    "u", "v", "w", "p", "q", "r", "sog", "episode",
]  # fmt: skip
STATUSES = ("ok", "modified", "stopped", "killed", "failed")
# what a run writes into its folder (``--overwrite`` removes these and nothing else)
RUN_FILES = (
    "trajectory.csv", "events.jsonl", "summary.json", "config.json", "scenario.yaml",
    "map.png", "speed_heading.png", "recording.rrd", "rerun_stats.json", "logs", ".lock",
)  # fmt: skip
# what the recorder itself writes (a physics started by ``wakefield run`` shares the folder with
# the hub's logs and the gateways' files, and checks only for these)
RECORDER_FILES = ("trajectory.csv", "events.jsonl", "summary.json", "config.json", "scenario.yaml")
FLUSH_ROWS = 50
FLUSH_SECONDS = 1.0
_DISK_FULL = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT}


class OutputError(WakefieldError):
    """An output folder or file that cannot be used (names it and what was wrong)."""


def _why(exc: OSError) -> str:
    if exc.errno in _DISK_FULL:
        return f"disk full ({exc.strerror})"
    return exc.strerror or str(exc)


class LineFile:
    """Appends whole lines: buffered, flushed by one ``os.write`` per batch, cut back to the
    last whole line if a write fails, synced on close."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._buf: list[str] = []
        self._size = 0  # bytes of whole lines on disk
        self.lines = 0
        self.failed: OutputError | None = None

    def add(self, line: str) -> None:
        if self.failed is not None:
            raise self.failed
        self._buf.append(line)

    def flush(self) -> None:
        if not self._buf or self._fd < 0:
            return
        if self.failed is not None:
            raise self.failed
        lines = self._buf
        self._buf = []
        try:
            self._write("".join(lines).encode())
            self.lines += len(lines)
            return
        except OSError:
            pass
        # the batch did not fit: keep every whole line that does, one at a time
        for line in lines:
            try:
                self._write(line.encode())
            except OSError as exc:
                self.failed = OutputError(
                    f"{self.path}: {_why(exc)} after {self.lines} lines; the file ends with "
                    "the last whole line"
                )
                raise self.failed from None
            self.lines += 1

    def _write(self, data: bytes) -> None:
        """All of ``data`` or, on a failure, nothing (the file cut back to its whole lines)."""
        view = memoryview(data)
        done = 0
        try:
            while done < len(data):
                done += os.write(self._fd, view[done:])
        except OSError:
            try:
                os.ftruncate(self._fd, self._size)
                os.lseek(self._fd, self._size, os.SEEK_SET)
            except OSError:
                pass
            raise
        self._size += len(data)

    def close(self) -> None:
        if self._fd < 0:
            return
        try:
            if self.failed is None:
                self.flush()
            os.fsync(self._fd)
        except OSError:
            pass  # the failure is already recorded; the file holds whole lines
        finally:
            os.close(self._fd)
            self._fd = -1


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to ``path`` through a temporary file and a rename, synced."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w") as fh:
            fh.write(json.dumps(obj, indent=2, default=str))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise OutputError(f"{path}: cannot write ({_why(exc)})") from None


# -- output folders ------------------------------------------------------------------------
def unique_run_dir(name: str, base: Path = Path("runs")) -> Path:
    """A new folder ``base/<UTC time>-<name>``, made here (``-2``, ``-3`` ... when a run of the
    same second has it already), so two runs never share one."""
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    base.mkdir(parents=True, exist_ok=True)
    for i in range(1, 1000):
        p = base / (f"{stamp}-{name}" if i == 1 else f"{stamp}-{name}-{i}")
        try:
            p.mkdir()
            return p
        except FileExistsError:
            continue
    raise OutputError(f"{base}: no free run folder name for {stamp}-{name}")


def prepare_out_dir(out: Path, *, overwrite: bool = False, allow: Iterable[str] = ()) -> None:
    """Make ``out`` ready for a new run: it must be empty (apart from ``allow``), or, with
    ``overwrite``, hold only what a previous run wrote (which is then removed)."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        present = sorted(p.name for p in out.iterdir() if p.name not in set(allow))
    except OSError as exc:
        raise OutputError(f"{out}: cannot use as output folder ({_why(exc)})") from None
    if not present:
        return
    if not overwrite:
        raise OutputError(
            f"{out}: the folder is not empty ({', '.join(present[:5])[:200]}); choose another "
            "--out or add --overwrite to replace a previous run"
        )
    foreign = [n for n in present if n not in RUN_FILES and not n.startswith(".")]
    if foreign:
        raise OutputError(
            f"{out}: --overwrite replaces a previous run, but the folder holds other files "
            f"({', '.join(foreign[:5])[:200]}); choose another --out"
        )
    for n in present:
        p = out / n
        try:
            shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
        except OSError as exc:
            raise OutputError(f"{p}: cannot remove ({_why(exc)})") from None


def prepare_recorder_dir(out: Path, *, overwrite: bool = False) -> None:
    """Make ``out`` ready for a recorder: no outputs of a previous recording in it (with
    ``overwrite`` they are removed); other files (logs, a recording of a viewer) stay."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot use as output folder ({_why(exc)})") from None
    old = [n for n in RECORDER_FILES if (out / n).exists()]
    if old and not overwrite:
        raise OutputError(
            f"{out}: holds the outputs of a previous run ({', '.join(old)}); choose another "
            "--out or add --overwrite to replace them"
        )
    for n in old:
        try:
            (out / n).unlink()
        except OSError as exc:
            raise OutputError(f"{out / n}: cannot remove ({_why(exc)})") from None


class OutLock:
    """An exclusive lock on an output folder for the duration of a run (``.lock``)."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / ".lock"
        self._fh = self.path.open("a+")
        try:
            fcntl.flock(self._fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.seek(0)
            who = self._fh.read(32).strip()
            self._fh.close()
            raise OutputError(
                f"{out}: another run writes into this folder (pid {who or '?'})"
            ) from None
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(str(os.getpid()))
        self._fh.flush()

    def release(self) -> None:
        if not self._fh.closed:
            try:
                self.path.unlink()
            except OSError:
                pass
            self._fh.close()


def boat_actuator_names(loaded: LoadedScenario) -> set[str]:
    """The actuator columns of a run: every actuator of every boat file the scenario declares
    (a boat spawned later is of one of these types)."""
    from wakefield.config.boat import load_boat
    from wakefield.models.boat import BoatModel

    ph = loaded.scenario.physics
    names: set[str] = set()
    for f in dict.fromkeys(b.boat for b in loaded.scenario.boats):
        model = BoatModel(
            load_boat(loaded.resolve(f)), g=ph.g, rho_water=ph.rho_water, rho_air=ph.rho_air
        )
        names.update(model.actuators_in_force())
    return names


class BoatStats:
    """Distance and speeds of one boat, accumulated from its output rows."""

    def __init__(self) -> None:
        self.distance = 0.0
        self.n = 0
        self.speed_sum = 0.0
        self.max_speed = 0.0
        self.last_xy: np.ndarray | None = None
        self.collisions = 0
        self.final: list[float] | None = None

    def add_values(self, x: float, y: float, yaw: float, sog: float) -> None:
        xy = np.array([x, y], dtype=float)
        if self.last_xy is not None:
            self.distance += float(np.hypot(*(xy - self.last_xy)))
        self.last_xy = xy
        self.n += 1
        self.speed_sum += sog
        self.max_speed = max(self.max_speed, sog)
        self.final = [float(x), float(y), float(yaw)]

    def add(self, s: BoatState) -> None:
        self.add_values(s.position[0], s.position[1], s.rpy[2], s.sog)

    def new_episode(self) -> None:
        self.last_xy = None  # the jump back to the start is no distance travelled

    def to_dict(self) -> dict[str, Any]:
        return {
            "distance_m": self.distance,
            "mean_speed_mps": self.speed_sum / self.n if self.n else 0.0,
            "max_speed_mps": self.max_speed,
            "collisions": self.collisions,
            "final_x_y_yaw": self.final,
        }


def _summary(
    loaded: LoadedScenario,
    *,
    status: str,
    error: str | None,
    mode: str,
    t_last: float,
    wall: float,
    events: int,
    episodes: int,
    stats: dict[str, BoatStats],
    extra: dict[str, Any],
) -> dict[str, Any]:
    if status not in STATUSES:
        raise ValueError(f"status {status!r} is not one of {STATUSES}")
    sc = loaded.scenario
    return {
        "status": status,
        "error": error,
        "scenario": sc.name,
        "scenario_file": str(loaded.path),
        "seed": sc.seed,
        "config_hash": loaded.config_hash(),
        "mode": mode,
        "duration_s": t_last,
        "requested_duration_s": sc.duration,
        "wall_time_s": wall,
        "real_time_factor": t_last / wall if wall > 0 else math.inf,
        "events": events,
        "episodes": episodes,
        "boats": {k: v.to_dict() for k, v in stats.items()},
        **extra,
    }


class RunRecorder:
    """Writes one run's outputs into ``out_dir`` as the simulation goes."""

    def __init__(
        self,
        out_dir: Path,
        loaded: LoadedScenario,
        *,
        actuator_names: Iterable[str],
        mode: str,
        extra_config: dict[str, Any] | None = None,
    ) -> None:
        self.out_dir = Path(out_dir)
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{self.out_dir}: cannot create ({_why(exc)})") from None
        self.loaded = loaded
        self.mode = mode
        self.act_cols = sorted(set(actuator_names))
        self.stats: dict[str, BoatStats] = {b.id: BoatStats() for b in loaded.scenario.boats}
        self.events = 0
        self.episode = 0
        self.events_by_type: dict[str, int] = {}
        self.nonfinite: dict[str, dict[str, Any]] = {}  # field -> points, samples, first
        self.t_last = 0.0
        self.wall0 = time.perf_counter()
        self._write_config(extra_config or {})
        try:
            self._traj = LineFile(self.out_dir / "trajectory.csv")
            self._events = LineFile(self.out_dir / "events.jsonl")
        except OSError as exc:
            raise OutputError(f"{self.out_dir}: cannot write ({_why(exc)})") from None
        self._traj.add(self._csv_line(TRAJECTORY_COLUMNS + [f"act_{a}" for a in self.act_cols]))
        self._rows_since_flush = 0
        self._last_flush = time.monotonic()
        self.closed = False

    @staticmethod
    def _csv_line(row: list[Any]) -> str:
        buf = io.StringIO()
        csv.writer(buf).writerow(row)  # RFC 4180 rows, \r\n as before
        return buf.getvalue()

    def _write_config(self, extra: dict[str, Any]) -> None:
        sc = self.loaded.scenario
        try:
            shutil.copyfile(self.loaded.path, self.out_dir / "scenario.yaml")
        except OSError:
            pass
        cfg = {
            "scenario_file": str(self.loaded.path),
            "config_hash": self.loaded.config_hash(),
            "seed": sc.seed,
            "scenario": sc.model_dump(mode="json"),
            "wakefield_version": __version__,
            "python": platform.python_version(),
            "mode": self.mode,
            **extra,
        }
        write_json_atomic(self.out_dir / "config.json", cfg)

    def add_boat(self, boat_id: str) -> None:
        """A boat spawned during the run."""
        self.stats.setdefault(boat_id, BoatStats())

    def new_episode(self) -> None:
        """After a reset: time starts again at 0, rows carry the next episode number."""
        self.episode += 1
        for st in self.stats.values():
            st.new_episode()

    def write_state(self, s: BoatState) -> None:
        row = [f"{s.t:.6f}", s.boat, *(f"{x:.6f}" for x in s.position)]
        row += [f"{x:.6f}" for x in s.rpy]
        row += [f"{x:.6f}" for x in s.nu]
        row.append(f"{s.sog:.6f}")
        row.append(str(self.episode))
        row += [f"{s.actuators[a]:.6f}" if a in s.actuators else "" for a in self.act_cols]
        self._traj.add(self._csv_line(row))
        self.stats.setdefault(s.boat, BoatStats()).add(s)
        self.t_last = max(self.t_last, s.t)
        self._rows_since_flush += 1
        if (
            self._rows_since_flush >= FLUSH_ROWS
            or time.monotonic() - self._last_flush > FLUSH_SECONDS
        ):
            self.flush()

    def write_event(self, ev: dict[str, Any]) -> None:
        self._events.add(json.dumps(ev, default=float) + "\n")
        self.events += 1
        kind = str(ev.get("type", "unknown"))
        self.events_by_type[kind] = self.events_by_type.get(kind, 0) + 1
        if kind == "field_nonfinite":  # NaN/inf in a field sample, held as calm by the world
            nf = self.nonfinite.setdefault(str(ev.get("field")), {
                "points": 0, "samples": 0, "keys": [], "first_t": ev.get("t"),
                "first_row": ev.get("first_row")})  # fmt: skip
            nf["points"] += int(ev.get("points", 0))
            nf["samples"] += 1
            if ev.get("key") not in nf["keys"]:
                nf["keys"].append(ev.get("key"))
        if kind == "collision" and ev.get("boat") in self.stats:
            self.stats[ev["boat"]].collisions += 1
        self._events.flush()

    def flush(self) -> None:
        self._rows_since_flush = 0
        self._last_flush = time.monotonic()
        self._traj.flush()
        self._events.flush()

    def close(self, *, status: str = "ok", error: str | None = None, **extra: Any) -> dict:
        """Write ``summary.json`` (always) and close the files.  Returns the summary.

        A failure to write the rows (a full disk) turns the status into ``failed`` with that
        error; ``OutputError`` is raised only when ``summary.json`` itself cannot be written.
        """
        if self.closed:
            return {}
        self.closed = True
        for f in (self._traj, self._events):
            try:
                f.flush()
            except OutputError:
                pass
            f.close()
            if f.failed is not None and status != "failed":
                status, error = "failed", str(f.failed)
        summary = _summary(
            self.loaded, status=status, error=error, mode=self.mode, t_last=self.t_last,
            wall=time.perf_counter() - self.wall0, events=self.events, episodes=self.episode + 1,
            stats=self.stats,
            extra={"events_by_type": self.events_by_type, "nonfinite_samples": self.nonfinite,
                   **extra},
        )  # fmt: skip
        write_json_atomic(self.out_dir / "summary.json", summary)
        return summary


def read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and whole rows of ``trajectory.csv`` (a row of the wrong width is left out)."""
    try:
        with Path(path).open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError:
        return [], []
    if not rows:
        return [], []
    header = rows[0]
    return header, [r for r in rows[1:] if len(r) == len(header)]


def summary_from_outputs(
    out: Path,
    loaded: LoadedScenario,
    *,
    status: str,
    error: str | None,
    mode: str,
    wall: float,
    **extra: Any,
) -> dict[str, Any]:
    """The summary of a run whose physics is gone, rebuilt from ``trajectory.csv`` and
    ``events.jsonl`` as they are on disk (whole rows only)."""
    header, rows = read_rows(Path(out) / "trajectory.csv")
    stats: dict[str, BoatStats] = {b.id: BoatStats() for b in loaded.scenario.boats}
    t_last, episodes = 0.0, 1
    if header:
        ix = {c: header.index(c) for c in ("t", "boat", "x", "y", "yaw", "sog") if c in header}
        ep = header.index("episode") if "episode" in header else None
        last_ep: dict[str, str] = {}
        for r in rows:
            try:
                b = r[ix["boat"]]
                st = stats.setdefault(b, BoatStats())
                if ep is not None and last_ep.get(b, r[ep]) != r[ep]:
                    st.new_episode()
                if ep is not None:
                    last_ep[b] = r[ep]
                    episodes = max(episodes, int(r[ep]) + 1)
                st.add_values(*(float(r[ix[c]]) for c in ("x", "y", "yaw", "sog")))
                t_last = max(t_last, float(r[ix["t"]]))
            except (KeyError, ValueError):
                continue
    events = 0
    try:
        for line in (Path(out) / "events.jsonl").read_text(errors="replace").splitlines():
            try:
                ev = json.loads(line)
            except ValueError:
                continue
            events += 1
            if isinstance(ev, dict) and ev.get("type") == "collision" and ev.get("boat") in stats:
                stats[ev["boat"]].collisions += 1
    except OSError:
        pass
    return _summary(
        loaded, status=status, error=error, mode=mode, t_last=t_last, wall=wall, events=events,
        episodes=episodes, stats=stats, extra={"summary_by": "hub", **extra},
    )  # fmt: skip
