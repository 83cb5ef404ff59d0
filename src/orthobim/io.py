"""Reading and writing the pipeline's own files: point tables, JSON, GeoJSON.

Every writer goes through :func:`atomic_path`: it writes a temporary file beside the target and
renames it into place, so a failed or interrupted stage never leaves a half-written output.
Readers of scans in users' formats live in :mod:`orthobim.readers`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from orthobim.errors import ScanReadError, SchemaError
from orthobim.schema import XYZ, arrow_schema, conform

if TYPE_CHECKING:  # imported by the point-table functions: a stage that writes JSON only never loads them
    import pandas as pd


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    The parent folder is created. On an exception the temporary file is removed and ``path``
    is left as it was.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        tmp_path.chmod(0o666 & ~_umask())  # mkstemp makes it private; outputs are ordinary files
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a fresh empty folder beside ``path``; swap it in for ``path`` only on success.

    Nothing stale survives in ``path`` (it is replaced as a whole), and on an exception the
    old folder is left as it was.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fresh = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    fresh.chmod(0o777 & ~_umask())
    try:
        yield fresh
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
            target.rename(old / target.name)
            fresh.rename(target)
            shutil.rmtree(old)
        else:
            fresh.rename(target)
    except BaseException:
        shutil.rmtree(fresh, ignore_errors=True)
        raise


def write_points(path: str | os.PathLike, points: pd.DataFrame) -> None:
    """Write a point table to Parquet (zstd), known columns in their canonical types."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = conform(points, name=Path(path).name)
    arrow = pa.Table.from_pandas(table, schema=arrow_schema(table), preserve_index=False)
    with atomic_path(path) as tmp:
        pq.write_table(arrow, tmp, compression="zstd")


def read_points(
    path: str | os.PathLike, required: Sequence[str] = XYZ, columns: Sequence[str] | None = None
) -> pd.DataFrame:
    """Read a point table written by :func:`write_points` (or any Parquet with x, y, z).

    Parameters
    ----------
    path : path-like
        The Parquet file.
    required : sequence of str
        Columns that must be present, for example ``("x", "y", "z", "class")``.
    columns : sequence of str, optional
        Read only these columns (they must exist).

    Raises
    ------
    ScanReadError
        If the file is missing or not a readable Parquet file.
    SchemaError
        If a required column is missing or of the wrong type.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise ScanReadError(f"{path} does not exist: run the stage that makes it first (dvc repro)")
    try:
        table = pq.read_table(path, columns=list(columns) if columns is not None else None)
    except (pa.ArrowInvalid, OSError) as exc:
        raise ScanReadError(f"{path} is not a readable Parquet file ({exc}); delete it and rerun its stage") from exc
    except KeyError as exc:  # a requested column that is not there
        raise SchemaError(f"{path.name} has no column {exc}") from exc
    return conform(table.to_pandas(), name=path.name, required=required)


def _json_default(value):
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.bool_):
        return bool(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def dumps_json(data) -> str:
    """Serialise ``data`` (numpy scalars and arrays allowed) as stable, indented JSON."""
    return json.dumps(data, indent=2, sort_keys=False, default=_json_default, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike, data) -> None:
    """Write ``data`` as JSON; NaN and infinity are refused (they are not JSON)."""
    text = dumps_json(data)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


#: Significant digits a metric is written with. Scores and errors are means of many
#: measurements, meaningful to a few digits; their last bits follow the machine (a BLAS kernel or
#: an eigen-solver's instruction set), and written in full they made `dvc metrics diff` report
#: changes nobody made. Six digits keep micrometres of a metre-scale error.
METRIC_DIGITS = 6


def round_floats(data, digits: int = METRIC_DIGITS):
    """``data`` with every float rounded to ``digits`` significant digits (ints, strings kept).

    >>> round_floats({"rand_index": 0.99862511, "n": 3, "errors": [0.013154836492744654, 7.170871340556791e-05]})
    {'rand_index': 0.998625, 'n': 3, 'errors': [0.0131548, 7.17087e-05]}
    """
    if isinstance(data, float):
        return float(f"{data:.{digits}g}") if math.isfinite(data) else data
    if isinstance(data, dict):
        return {k: round_floats(v, digits) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [round_floats(v, digits) for v in data]
    return data


def write_metrics(path: str | os.PathLike, data) -> None:
    """Write a metrics file for ``dvc metrics``: JSON with floats to :data:`METRIC_DIGITS` digits."""
    write_json(path, round_floats(data))


def read_json(path: str | os.PathLike):
    """Read a JSON file, with a clear error when it is missing or malformed."""
    path = Path(path)
    if not path.is_file():
        raise ScanReadError(f"{path} does not exist: run the stage that makes it first (dvc repro)")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ScanReadError(f"{path} is not valid JSON ({exc}); delete it and rerun its stage") from exc


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
