"""Whether the compiled kernels are in numba's cache already, without importing them.

``wakefield.sim.world.warm_up`` compiles every kernel (the first time on a machine) or loads it
from numba's cache (about a second).  After it succeeds it leaves a marker beside the cache that
names what the cache was built from: the Python and numba versions, the processor and the size
and time of every source file of the package.  ``wakefield run`` skips the warm-up when the
marker matches (the run's processes then load the cache themselves, in parallel); any edit,
upgrade, another processor or a deleted cache folder makes it warm up again.  A marker that
cannot be written (a read-only install) only costs the warm-up.
"""

from __future__ import annotations

import hashlib
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
MARKER = "wakefield-kernels.warm"


def marker_path() -> Path:
    """Where the marker lives: numba's cache folder when ``NUMBA_CACHE_DIR`` is set, else the
    ``__pycache__`` folder in which numba caches the physics kernels."""
    cache_dir = os.environ.get("NUMBA_CACHE_DIR")
    base = Path(cache_dir) if cache_dir else PACKAGE / "sim" / "__pycache__"
    return base / MARKER


def _cpu() -> str:
    """The processor model (numba's cache is for one CPU: a copied cache is compiled again)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


def sources_stamp() -> str:
    """A digest of the Python and numba versions, the processor and every package source's size
    and mtime."""
    try:
        numba_version = metadata.version("numba")
    except metadata.PackageNotFoundError:  # pragma: no cover - numba is a dependency
        numba_version = "none"
    h = hashlib.sha256(f"{sys.version}\n{numba_version}\n{_cpu()}\n".encode())
    for path in sorted(PACKAGE.rglob("*.py")):
        st = path.stat()
        h.update(f"{path.relative_to(PACKAGE)} {st.st_size} {st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def kernels_cached() -> bool:
    """Whether a warm-up has run since the sources, Python or numba last changed."""
    try:
        return marker_path().read_text().strip() == sources_stamp()
    except OSError:
        return False


def mark_cached() -> None:
    """Record that the kernels are in the cache (after a successful warm-up)."""
    path = marker_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(sources_stamp() + "\n")
        tmp.replace(path)  # atomic: two runs starting together never read half a marker
    except OSError:
        pass
