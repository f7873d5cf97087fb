"""Read a Wakefield ``.rrd`` back with Rerun's own recording API (for tests and tools).

``rerun.chunk.RrdReader`` loads the file; each chunk holds rows of one entity as an Arrow record
batch with one column per timeline and component.  (``ChunkStore.reader`` offers the same as a
DataFusion dataframe but needs the optional ``datafusion`` package; this module does not.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import rerun.chunk as rrc

from gateways.rerun.viewer import TIMELINE


def load_store(path: str | Path) -> rrc.ChunkStore:
    """The first recording of the file, fully loaded."""
    return rrc.RrdReader(Path(path)).stream().collect()


def entity_paths(path: str | Path) -> set[str]:
    """Every entity path that has data in the recording (``/world/boats/alpha`` ...)."""
    store = load_store(path)  # also reads a viewer's `--save` stream (no footer)
    out: set[str] = set()
    for col in store.schema():
        ep = getattr(col, "entity_path", None)
        if ep and not str(ep).startswith("/__"):
            out.add(str(ep))
    return out


def read_columns(
    path: str | Path, entity: str, component: str, *, static: bool = False
) -> dict[str, Any]:
    """Rows of one component: ``{"t": sim-time seconds (N,), "value": list of N row values}``.

    ``component`` is Rerun's column name, e.g. ``Transform3D:translation``.  Only rows where the
    component was logged are returned (no latest-at filling), sorted by time; ``static=True``
    reads the static rows instead (``t`` is then all zeros).
    """
    times: list[int] = []
    values: list[Any] = []
    found = False
    for chunk in load_store(path).stream():
        if chunk.entity_path != entity or chunk.is_static != static:
            continue
        rb = chunk.to_record_batch()
        names = rb.schema.names
        if component not in names:
            continue
        found = True
        col = rb.column(names.index(component)).to_pylist()
        if static:
            ts = [0] * len(col)
        else:
            if TIMELINE not in names:
                continue
            ts = rb.column(names.index(TIMELINE)).cast("int64").to_pylist()
        for t, v in zip(ts, col, strict=True):
            if v is not None and t is not None:
                times.append(int(t))
                values.append(v)
    if not found:
        raise KeyError(f"{path}: no {'static ' if static else ''}{component!r} on {entity!r}")
    order = np.argsort(np.asarray(times, dtype=np.int64), kind="stable")
    return {
        "t": np.asarray(times, dtype=np.float64)[order] / 1e9,
        "value": [values[i] for i in order],
    }
