"""PLY (binary or ASCII): the scalar properties of the ``vertex`` element.

Binary files, and any PLY the fast path below does not take, are read by plyfile. ASCII
files whose first element is a vertex list of scalars are read with the pandas C parser:
plyfile parses ASCII rows in Python, about 7 s per million points. The header of those is
read here because plyfile's header parser is private; any header this reading does not
understand falls through to plyfile, which then reads (and diagnoses) the file.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from orthobim.errors import SchemaError
from orthobim.readers.failures import truncated, unreadable

log = logging.getLogger(__name__)

SUFFIXES: tuple[str, ...] = (".ply",)
#: What PLY calls the fields, for messages.
FIELD_KIND = "vertex properties"

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
# A header longer than this is not one the fast path reads (plyfile then does).
_MAX_HEADER_LINES = 1000
_MAX_HEADER_LINE_BYTES = 4096

# (header lines, vertex count, [(property name, dtype), ...])
_AsciiLayout = tuple[int, int, list[tuple[str, np.dtype]]]


def read(path: Path, labels: str) -> dict[str, np.ndarray]:
    """The vertex properties of a PLY file, native-endian; list properties are left out."""
    layout = _ascii_layout(path)
    if layout is not None:
        return _read_ascii(path, *layout)
    return _read_with_plyfile(path)


def _read_with_plyfile(path: Path) -> dict[str, np.ndarray]:
    import plyfile

    try:
        # copy-on-write memory map: 100 times faster than mmap=False for binary files
        ply = plyfile.PlyData.read(str(path), mmap="c")
    except (plyfile.PlyParseError, ValueError, OSError) as exc:  # UnicodeDecodeError is a ValueError
        raise unreadable(path, "PLY", exc) from exc
    elements = [element.name for element in ply.elements]
    if "vertex" not in elements:
        raise SchemaError(
            f"{path.name} has no vertex element (it has: {', '.join(elements) or 'none'}): "
            "a point cloud PLY keeps its points in 'element vertex'"
        )
    vertex = ply["vertex"]
    fields = {}
    for prop in vertex.properties:
        if isinstance(prop, plyfile.PlyListProperty):
            log.debug("%s: list property %s left out", path.name, prop.name)
            continue
        column = vertex.data[prop.name]
        # a plain, native-endian copy: no view of the memory map outlives this function
        fields[prop.name] = np.array(column, dtype=column.dtype.newbyteorder("="))
    if not fields:
        raise SchemaError(f"{path.name}: its vertex element has no scalar properties, so no x, y, z")
    return fields


def _header_lines(path: Path) -> list[bytes] | None:
    """The header lines of a PLY file, ``ply`` to ``end_header``; None if it is not one."""
    lines: list[bytes] = []
    with open(path, "rb") as f:
        while len(lines) < _MAX_HEADER_LINES:
            line = f.readline(_MAX_HEADER_LINE_BYTES)
            if not line:
                return None
            lines.append(line)
            if len(lines) == 1 and line.strip() != b"ply":
                return None
            if line.strip() == b"end_header":
                return lines
    return None


def _ascii_layout(path: Path) -> _AsciiLayout | None:
    """Header lines, vertex count and properties of an ASCII PLY whose first element is a vertex
    list of scalars; None for any other PLY, which plyfile then reads."""
    lines = _header_lines(path)
    if lines is None:
        return None
    try:
        words = [line.decode("ascii").split() for line in lines]
    except UnicodeDecodeError:
        return None
    if len(words) < 4 or words[1][:2] != ["format", "ascii"]:
        return None
    starts = [i for i, w in enumerate(words) if w and w[0] == "element"]
    if not starts or len(words[starts[0]]) != 3 or words[starts[0]][1] != "vertex":
        return None
    try:
        count = int(words[starts[0]][2])
    except ValueError:
        return None
    stop = starts[1] if len(starts) > 1 else len(words) - 1
    props = _scalar_properties(words[starts[0] + 1 : stop])
    return None if props is None else (len(lines), count, props)


def _scalar_properties(words: list[list[str]]) -> list[tuple[str, np.dtype]] | None:
    """Name and dtype of each property line of an element; None if one is a list or unknown."""
    props = []
    for w in words:
        if not w or w[0] in ("comment", "obj_info"):
            continue
        if w[0] != "property" or len(w) != 3 or w[1] not in _PLY_TYPES:
            return None  # a list property or an unknown type
        props.append((w[2], np.dtype(_PLY_TYPES[w[1]])))
    if not props or len({name for name, _ in props}) != len(props):
        return None
    return props


def _read_ascii(path: Path, skip: int, count: int, props: list[tuple[str, np.dtype]]) -> dict[str, np.ndarray]:
    if count == 0:
        return {name: np.empty(0, dtype) for name, dtype in props}
    try:
        frame = pd.read_csv(
            path, sep=r"\s+", header=None, names=[f"c{i}" for i in range(len(props))],
            skiprows=skip, nrows=count, dtype=np.float64, engine="c", index_col=False,
        )
    except (ValueError, pd.errors.ParserError) as exc:
        raise unreadable(path, "PLY", exc) from exc
    if len(frame) < count:
        raise truncated(path, count, len(frame))
    fields = {}
    for (name, dtype), column in zip(props, frame.columns):
        values = frame[column].to_numpy()
        # floats stay float64: the text holds the decimal value, float32 would round it
        if dtype.kind in "iu" and _fits(values, dtype):
            values = values.astype(dtype)
        fields[name] = values
    return fields


def _fits(values: np.ndarray, dtype: np.dtype) -> bool:
    """Whether float values are whole numbers within the range of integer ``dtype``."""
    info = np.iinfo(dtype)
    return bool(
        np.isfinite(values).all() and (values == np.round(values)).all()
        and values.min() >= info.min and values.max() <= info.max
    )
