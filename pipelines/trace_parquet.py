"""Writing a solver trace (``res.columns``: name -> 1-D array, SI units as the names say) to
Parquet with pyarrow directly: pandas (0.3 s to import) is not needed to write a table of arrays.

The file reads back with ``pandas.read_parquet`` / ``pyarrow.parquet.read_table`` to the same
columns, in the same order, with the same dtypes as ``pandas.DataFrame(columns).to_parquet(path,
index=False)`` wrote (snappy compression, pyarrow's default, as before)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


def _arrow_array(pa: Any, a: np.ndarray) -> Any:
    """``a`` as a pyarrow Array; numbers and booleans from their buffers, because
    ``pyarrow.array`` imports pandas (0.3 s) to check whether ``a`` is a pandas object."""
    if a.dtype.kind in "fiu" and a.dtype.isnative:
        a = np.ascontiguousarray(a)
        return pa.Array.from_buffers(pa.from_numpy_dtype(a.dtype), len(a), [None, pa.py_buffer(a)])
    if a.dtype.kind == "b":
        bits = np.packbits(np.ascontiguousarray(a), bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), len(a), [None, pa.py_buffer(bits)])
    return pa.array(a)  # anything else (strings, datetimes): pyarrow's own conversion


def write_trace(columns: Mapping[str, np.ndarray], path: Path) -> Path:
    """Write ``columns`` to ``path`` (atomically: a temporary file, then rename); all columns
    must be 1-D and of one length, else ``ValueError`` naming the column."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    n = None
    for name, values in columns.items():
        a = np.asarray(values)
        if a.ndim != 1:
            raise ValueError(f"trace column {name!r}: expected a 1-D array, got shape {a.shape}")
        if n is None:
            n = len(a)
        elif len(a) != n:
            raise ValueError(f"trace column {name!r}: {len(a)} values, expected {n} (the first column's)")
        arrays[name] = _arrow_array(pa, a)
    table = pa.Table.from_arrays(list(arrays.values()), names=list(arrays))
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path
