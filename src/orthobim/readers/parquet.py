"""Parquet point tables (this project's own, or any with x, y, z columns), read by pyarrow."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orthobim.readers.failures import unreadable

SUFFIXES: tuple[str, ...] = (".parquet",)
#: What Parquet calls the fields, for messages.
FIELD_KIND = "columns"


def read(path: Path, labels: str) -> dict[str, np.ndarray]:
    """Every column of the table, as numpy arrays."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        frame = pq.read_table(path).to_pandas()
    except (pa.ArrowException, OSError) as exc:
        raise unreadable(path, "Parquet", exc) from exc
    return {str(c): frame[c].to_numpy() for c in frame.columns}
