"""The canonical point table: column names, types and class codes.

Every point stage reads and writes a Parquet table with fixed lower-case columns. Coordinates
are float64 metres: georeferenced scans carry offsets of 10^5..10^6 m, where float32 would
lose centimetres. Only ``x, y, z`` are required; the rest are present when known.

Ground-truth columns (``gt_*``) come from the source (a simulator, a labelled scan); predicted
columns (``class``, ``space``, ``storey``) are written by the pipeline. ``-1`` means unknown
in every integer label column.
"""

from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np

from orthobim.errors import SchemaError

if TYPE_CHECKING:  # pandas and pyarrow are imported where a table is checked or written: a
    # stage that reads and writes JSON only (export_ifc, evaluate_baseline) never loads them
    import pandas as pd
    import pyarrow as pa


class PointClass(IntEnum):
    """Semantic class codes used in ``gt_class`` and ``class``."""

    UNLABELLED = -1
    CEILING = 0
    FLOOR = 1
    WALL = 2
    CLUTTER = 3
    OUTLIER = 4  # ground truth only: the classifier never predicts it
    STRUCTURE = 5  # ground truth only: ceiling, floor or wall, not known which (instance labels)


#: The four classes the method classifies, in code order.
CLASSES: tuple[str, ...] = ("ceiling", "floor", "wall", "clutter")

#: Names of every class code, including ground-truth-only ones.
CLASS_NAMES: dict[int, str] = {int(c): c.name.lower() for c in PointClass}

#: Type of every known column, named as numpy and pyarrow both name it (``pyarrow.float64()``
#: in the Parquet file, ``numpy.float64`` in the table). Unknown extra columns are allowed and kept.
COLUMNS: dict[str, str] = {
    "x": "float64",
    "y": "float64",
    "z": "float64",
    "intensity": "float32",
    "red": "uint8",
    "green": "uint8",
    "blue": "uint8",
    "gt_class": "int8",
    "gt_space": "int32",
    "gt_storey": "int16",
    "class": "int8",
    "space": "int32",
    "space2": "int32",
    "storey": "int16",
    # normals and per-point features (section 3.3.1), float32: they are unitless in [-1, 1]
    "nx": "float32",
    "ny": "float32",
    "nz": "float32",
    "planarity": "float32",
    "verticality": "float32",
    "normal_z": "float32",
    "normal_change_rate": "float32",
}

XYZ: tuple[str, str, str] = ("x", "y", "z")
GROUND_TRUTH: tuple[str, ...] = ("gt_class", "gt_space", "gt_storey")
COLOUR: tuple[str, str, str] = ("red", "green", "blue")


def numpy_dtype(column: str) -> np.dtype:
    """The numpy dtype of a known column, e.g. ``float64`` for ``x``."""
    return np.dtype(COLUMNS[column])


def conform(df: pd.DataFrame, name: str = "point table", required=XYZ) -> pd.DataFrame:
    """Check the required columns and cast known columns to their canonical types.

    Parameters
    ----------
    df : DataFrame
        A point table, one row per point.
    name : str
        What to call the table in error messages (usually its file name).
    required : sequence of str
        Columns that must be present.

    Returns
    -------
    DataFrame
        The same rows with known columns cast (a copy only where a cast was needed) and the
        index reset to ``0..n-1``.

    Raises
    ------
    SchemaError
        If a required column is missing, or a known column cannot be cast losslessly.
    """
    import pandas as pd

    missing = [c for c in required if c not in df.columns]
    if missing:
        raise SchemaError(
            f"{name} has no column {', '.join(missing)} (has: {', '.join(map(str, df.columns)) or 'none'}); "
            "a point table needs at least x, y, z"
        )
    out = df.reset_index(drop=True)
    for column in out.columns:
        if column not in COLUMNS:
            continue
        target = numpy_dtype(column)
        values = out[column]
        if values.dtype == target:
            continue
        if not (pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values)):
            raise SchemaError(f"{name}: column {column} holds {values.dtype}, expected numbers ({target})")
        if target.kind in "iu":
            as_float = values.to_numpy(dtype=np.float64)
            info = np.iinfo(target)
            bad = ~np.isfinite(as_float) | (as_float != np.round(as_float)) | (as_float < info.min) | (as_float > info.max)
            if bad.any():
                raise SchemaError(
                    f"{name}: column {column} has {int(bad.sum())} values that are not integers in "
                    f"[{info.min}, {info.max}]"
                )
        out[column] = values.to_numpy().astype(target)
    return out


def arrow_schema(df: pd.DataFrame) -> pa.Schema:
    """The Arrow schema for writing ``df``: canonical types for known columns, inferred for others."""
    import pandas as pd
    import pyarrow as pa

    fields = []
    for column in df.columns:
        if column in COLUMNS:
            fields.append(pa.field(column, getattr(pa, COLUMNS[column])(), nullable=False))
        elif pd.api.types.is_string_dtype(df[column]) or df[column].dtype == object:
            fields.append(pa.field(column, pa.string()))
        else:
            fields.append(pa.field(column, pa.from_numpy_dtype(df[column].to_numpy().dtype)))
    return pa.schema(fields)
