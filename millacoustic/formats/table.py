"""Results as CSV, for spreadsheets: one generic writer for compare, infer and the rest.

:func:`flatten` turns a nested result (compare.json, infer's state.json) into one level
of ``a.b.c`` keys, keeping scalars (numbers, strings, booleans, None) and dropping lists
longer than :data:`MAX_LIST` (spectra belong in the HDF5 file); :func:`write_csv` writes
records (dicts) as rows with the union of their keys as columns, atomically.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping

from ..schema import atomic_path

#: lists up to this long are written as columns key.0, key.1, ...
MAX_LIST = 32


def flatten(doc: Mapping, prefix: str = "") -> dict:
    """A nested mapping as ``{"a.b": scalar}`` (short lists as ``a.0``, ``a.1`` ...)."""
    out: dict = {}
    for k, v in doc.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (list, tuple)):
            if len(v) <= MAX_LIST and all(not isinstance(x, (Mapping, list)) for x in v):
                out.update({f"{key}.{i}": x for i, x in enumerate(v)})
        else:
            out[key] = v
    return out


def _cell(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def csv_text(records: Iterable[Mapping]) -> str:
    """The CSV text of ``records``: columns are the union of their keys, in first-seen order."""
    rows = [dict(r) for r in records]
    cols: dict = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(cols))
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def write_csv(path: str | os.PathLike, records: Iterable[Mapping], *, force: bool = False):
    """Write ``records`` (mappings of scalars; see :func:`flatten`) as CSV, atomically."""
    text = csv_text(records)
    with atomic_path(path, force=force, suffix=".csv") as tmp:
        tmp.write_text(text)
    return path


def compare_records(doc: Mapping) -> list[dict]:
    """compare.json as rows: one per input (``a``, ``b``) and one for the pair."""
    rows = []
    for key in ("a", "b"):
        if key in doc:
            rows.append({"input": key, **flatten(doc[key])})
    pair = {
        k: v
        for k, v in doc.items()
        if k not in ("a", "b", "versions", "figures") and not isinstance(v, (Mapping, list))
    }
    rows.append({"input": "pair", **pair})
    return rows
