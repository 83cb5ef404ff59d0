"""LAS and LAZ (ASPRS), read by laspy (LAZ through its lazrs backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orthobim.readers.failures import truncated, unreadable
from orthobim.schema import COLOUR

SUFFIXES: tuple[str, ...] = (".las", ".laz")
#: What LAS calls the fields, for messages.
FIELD_KIND = "dimensions"


def read(path: Path, labels: str) -> dict[str, np.ndarray]:
    """Scaled coordinates (float64), intensity, colours where the point format has them, the
    ASPRS classification as ``las_class``, and the one-dimensional extra bytes."""
    import laspy

    try:
        with laspy.open(path) as reader:
            declared = int(reader.header.point_count)
            las = reader.read()
    # lazrs raises LazrsError, a RuntimeError; a short LAS buffer gives numpy's ValueError
    except (laspy.errors.LaspyException, ValueError, RuntimeError, OSError, EOFError) as exc:
        raise unreadable(path, "LAS/LAZ", exc) from exc
    if len(las.points) != declared:
        raise truncated(path, declared, len(las.points))
    dims = set(las.point_format.dimension_names)
    fields = {
        "x": np.asarray(las.x, dtype=np.float64),  # scaled: X * scale + offset
        "y": np.asarray(las.y, dtype=np.float64),
        "z": np.asarray(las.z, dtype=np.float64),
        "intensity": np.asarray(las.intensity),
    }
    if set(COLOUR) <= dims:
        for c in COLOUR:
            fields[c] = np.asarray(las[c])
    # ASPRS codes, not the method's classes: a column of their own
    fields["las_class"] = np.asarray(las.classification).astype(np.uint8)
    for name in las.point_format.extra_dimension_names:
        values = np.asarray(las[name])
        if values.ndim == 1:
            fields[name] = values
    return fields
