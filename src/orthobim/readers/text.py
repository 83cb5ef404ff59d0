"""Text scans (XYZ, TXT, CSV, PTS): whitespace- or comma-separated columns, one point a line.

The first lines are sniffed here for what no parser infers: the delimiter, an optional header
line of names (CloudCompare writes ``//X Y Z R G B``), the point-count line of a PTS file, and
the meaning of unnamed columns, which depends on their number (:func:`default_names`). The
rows themselves are parsed by pandas' C parser, as float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from orthobim.errors import ScanReadError, SchemaError
from orthobim.readers.failures import reason, truncated
from orthobim.schema import COLOUR, XYZ

SUFFIXES: tuple[str, ...] = (".xyz", ".txt", ".csv", ".pts")
#: What text files call the fields, for messages.
FIELD_KIND = "columns"

_SNIFF_BYTES = 64 * 2**10


@dataclass(frozen=True)
class _Layout:
    sep: str | None  # None: runs of whitespace
    skip: int  # physical lines before the first point
    names: tuple[str, ...]
    declared: int | None  # the point count of a PTS first line


def read(path: Path, labels: str) -> dict[str, np.ndarray]:
    """The columns of a text scan, float64, under their header's names or :func:`default_names`."""
    layout = _sniff(path, labels)
    if not layout.names:
        return {}
    columns = [f"c{i}" for i in range(len(layout.names))]
    frame = _parse(path, layout, columns)
    if layout.declared is not None:
        frame = _drop_pts_counts(frame, layout.declared, path)
    return {name: frame[c].to_numpy() for name, c in zip(layout.names, columns)}


def _parse(path: Path, layout: _Layout, columns: list[str]) -> pd.DataFrame:
    try:
        return pd.read_csv(
            path, sep=layout.sep or r"\s+", header=None, names=columns, skiprows=layout.skip,
            dtype=np.float64, engine="c", index_col=False, encoding="utf-8-sig",
        )
    except UnicodeDecodeError as exc:
        raise ScanReadError(f"{path.name} is not a UTF-8 text file ({reason(exc)}): is its extension right?") from exc
    except pd.errors.ParserError as exc:
        raise ScanReadError(
            f"{path.name} has rows of different lengths ({reason(exc)}): every row needs the "
            f"{len(columns)} columns of the first ({' '.join(layout.names)}); fix or re-export the file"
        ) from exc
    except ValueError as exc:
        where = _first_non_numeric(path, layout)
        raise ScanReadError(
            f"{path.name} line {where[0]} is not numeric ({where[1]!r}): a text scan holds only numbers, "
            "after at most one header line of column names; fix or re-export the file"
            if where
            else f"{path.name} is not a readable text scan ({reason(exc)}): fix or re-export the file"
        ) from exc


def _sniff(path: Path, labels: str) -> _Layout:
    """Delimiter, header and column names of a text scan, from its first lines."""
    with open(path, "rb") as f:
        head = f.read(_SNIFF_BYTES)
    if b"\0" in head:
        raise ScanReadError(f"{path.name} is not a text file (it holds binary data): is its extension right?")
    lines = head.decode("utf-8", errors="replace").lstrip("\ufeff").split("\n")
    if len(head) == _SNIFF_BYTES:
        lines = lines[:-1]  # probably cut short
    filled = [(i, line.strip()) for i, line in enumerate(lines) if line.strip()]
    if not filled:
        return _Layout(None, 0, (), None)
    declared = None
    words = filled[0][1].split()
    if len(words) == 1 and words[0].isdigit() and len(filled) > 1:
        # PTS: a first line holding the number of points
        declared = int(words[0])
        filled = filled[1:]
    index, first = filled[0]
    sep = "," if "," in first else None
    tokens = _split(first, sep)
    if all(_is_number(t) for t in tokens):
        return _Layout(sep, index, default_names(len(tokens), labels, path.name), declared)
    # a header line of names; CloudCompare writes "//X Y Z R G B"
    names = _unique([n for n in (t.lstrip("/#").strip() for t in tokens) if n])
    if len(filled) == 1:
        return _Layout(sep, index + 1, (), declared)  # a header and no points
    n_data = len(_split(filled[1][1], sep))
    if n_data != len(names):
        raise SchemaError(
            f"{path.name}: its header names {len(names)} columns ({' '.join(names)}) but its rows have "
            f"{n_data}: fix the header line"
        )
    return _Layout(sep, index + 1, tuple(names), declared)


def default_names(n: int, labels: str, name: str) -> tuple[str, ...]:
    """The names of ``n`` columns without a header line.

    >>> default_names(7, "none", "a.txt"), default_names(7, "s3dis", "a.txt")[-1]
    (('x', 'y', 'z', 'intensity', 'red', 'green', 'blue'), 'class')

    Raises
    ------
    SchemaError
        For a number of columns other than 3, 4, 6 or 7.
    """
    if n == 3:
        return XYZ
    if n == 4:
        return (*XYZ, "intensity")
    if n == 6:
        return (*XYZ, *COLOUR)
    if n == 7:
        return (*XYZ, *COLOUR, "class") if labels == "s3dis" else (*XYZ, "intensity", *COLOUR)
    raise SchemaError(
        f"{name} has {n} columns and no header line, so their meaning is unknown: without a header "
        "3 columns are x y z, 4 x y z intensity, 6 x y z r g b, 7 x y z intensity r g b "
        "(or x y z r g b label with labels: s3dis); add a first line naming the columns, "
        "e.g. 'x y z red green blue class'"
    )


def _drop_pts_counts(frame: pd.DataFrame, declared: int, path: Path) -> pd.DataFrame:
    """Remove the point-count lines of a PTS file of several scans, and check the counts."""
    values = frame.to_numpy()
    counts = np.zeros(len(frame), dtype=bool)
    if values.shape[1] > 1:
        first = values[:, 0]
        counts = np.isnan(values[:, 1:]).all(axis=1) & (first >= 0) & (first == np.round(first))
    expected = declared + int(values[counts, 0].sum())
    frame = frame[~counts]
    if len(frame) != expected:
        raise truncated(path, expected, len(frame))
    return frame


def _first_non_numeric(path: Path, layout: _Layout) -> tuple[int, str] | None:
    """Line number (1-based) and text of the first non-numeric row; only run after a failure."""
    with open(path, encoding="utf-8-sig", errors="replace") as f:
        for number, line in enumerate(f, start=1):
            if number > layout.skip and not all(_is_number(t) for t in _split(line, layout.sep)):
                return number, line.strip()[:80]
    return None


def _split(line: str, sep: str | None) -> list[str]:
    return [t.strip() for t in line.split(sep)] if sep else line.split()


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _unique(names: list[str]) -> list[str]:
    """The names, numbered ``_2, _3`` where one repeats."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return out
