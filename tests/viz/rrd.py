"""Reading a rerun recording (.rrd) back: rows per entity, the scalars of an entity, the blueprints' views."""

from __future__ import annotations

import collections
import warnings
from pathlib import Path

import numpy as np


def _reader(path: Path):
    from rerun.experimental import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a file still being streamed to has no footer yet
        return RrdReader(str(path))


def rows(path: Path, static: bool = False) -> dict[str, int]:
    """Rows per entity path: the temporal ones, or with `static` the static ones."""
    out: collections.Counter[str] = collections.Counter()
    for chunk in _reader(path).stream():
        if chunk.is_static == static:
            out[chunk.entity_path] += chunk.num_rows
    return dict(out)


def column(path: Path, entity: str, component: str, index: str = "tick") -> tuple[np.ndarray, list]:
    """(index values, component values) of one entity's temporal rows, sorted by the index."""
    idx, values = [], []
    for chunk in _reader(path).stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if component not in names or index not in names:
            continue
        idx += batch.column(names.index(index)).to_pylist()
        values += batch.column(names.index(component)).to_pylist()
    order = np.argsort(np.asarray(idx, dtype=np.int64), kind="stable")
    return np.asarray(idx, dtype=np.int64)[order], [values[i] for i in order]


def view_names_and_contents(path: Path) -> list[dict[str, list[str]]]:
    """Per blueprint in the file: view display name -> its contents query."""
    reader = _reader(path)
    out = []
    for store in reader.blueprints():
        names, contents = {}, {}
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            cols = batch.schema.names
            view = chunk.entity_path.removesuffix("/ViewContents")
            if "ViewBlueprint:display_name" in cols:
                names[view] = batch.column(cols.index("ViewBlueprint:display_name")).to_pylist()[-1]
            if "ViewContents:query" in cols:
                contents[view] = batch.column(cols.index("ViewContents:query")).to_pylist()[-1]
        out.append({(n[0] if isinstance(n, list) else n): contents.get(v, []) for v, n in names.items() if n})
    return out


def series_names(path: Path, entity: str) -> list[str]:
    """The static series names (`SeriesLines:names`) of an entity."""
    for chunk in _reader(path).stream():
        if chunk.entity_path == entity and chunk.is_static:
            batch = chunk.to_record_batch()
            if "SeriesLines:names" in batch.schema.names:
                return list(batch.column(batch.schema.names.index("SeriesLines:names")).to_pylist()[-1])
    return []


def series(path: Path, entity: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(ticks, series name -> values) of a multi-series scalar entity."""
    ticks, values = column(path, entity, "Scalars:scalars")
    arr = np.asarray(values, dtype=np.float64).reshape(len(ticks), -1)
    return ticks, {name: arr[:, i] for i, name in enumerate(series_names(path, entity))}
