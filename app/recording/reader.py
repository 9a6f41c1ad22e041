"""Reading recordings back: an .rrd's temporal rows, static rows and blueprints, and series."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from wbmc.app.recording.entities import SIM_TIMELINE


def add_columns(cols: dict[str, list], batch: object) -> None:
    """Append a temporal chunk's record batch to ``cols`` (``{column: values}``; durations as
    exact integer nanoseconds, Rerun's control columns left out)."""
    import pyarrow as pa

    for field in batch.schema:  # type: ignore[attr-defined]
        if field.name.startswith("rerun.controls"):
            continue
        column = batch.column(field.name)  # type: ignore[attr-defined]
        if pa.types.is_duration(field.type):
            column = column.cast(pa.int64())
        cols.setdefault(field.name, []).extend(column.to_pylist())


def sort_by_time(temporal: dict[str, dict[str, list]]) -> None:
    """Every entity's rows in sim-time order (stable), in place."""
    for cols in temporal.values():
        order = np.argsort(cols[SIM_TIMELINE], kind="stable")
        for name in cols:
            cols[name] = [cols[name][i] for i in order]


def read_rrd(path: str | os.PathLike[str]) -> tuple[dict[str, dict[str, list]], set[str], list]:
    """Temporal rows per entity (``{path: {column: values}}``, sorted by sim_time), the static
    entity paths, and the file's blueprint stores."""
    from rerun.chunk import RrdReader

    path = Path(path)

    reader = RrdReader(path)
    temporal: dict[str, dict[str, list]] = {}
    static: set[str] = set()
    for chunk in reader.stream().to_chunks():
        if chunk.is_static:
            static.add(chunk.entity_path)
            continue
        add_columns(temporal.setdefault(chunk.entity_path, {}), chunk.to_record_batch())
    sort_by_time(temporal)
    return temporal, static, reader.blueprints()


def read_static(path: str | os.PathLike[str]) -> dict[str, dict[str, list]]:
    """The static rows of an .rrd per entity (``{path: {column: values}}``): series names,
    colours, styles."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list]] = {}
    for chunk in RrdReader(Path(path)).stream().to_chunks():
        if not chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        cols = out.setdefault(chunk.entity_path, {})
        for field in batch.schema:
            cols[field.name] = batch.column(field.name).to_pylist()
    return out


def scalar_series(
    temporal: dict[str, dict[str, list]], path: str, instance: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time [s], values) of one series from :func:`read_rrd`'s temporal rows: instance
    ``instance`` of entity ``path`` (e.g. a joint's index in ``/tau/<group>`` or ``/q``)."""
    cols = temporal[path]
    t = np.array(cols[SIM_TIMELINE], dtype=np.int64) / 1e9
    return t, np.array([v[instance] for v in cols["Scalars:scalars"]], dtype=float)


def scalar_rows(temporal: dict[str, dict[str, list]], path: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time [s] (m,), values (m, instances)) of a multi-instance scalar entity."""
    cols = temporal[path]
    t = np.array(cols[SIM_TIMELINE], dtype=np.int64) / 1e9
    return t, np.array(cols["Scalars:scalars"], dtype=float)
