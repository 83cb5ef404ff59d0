"""Which reader reads a file (by its suffix), and one file to a table of canonical columns.

Each format module (:mod:`~orthobim.readers.ply`, ``pcd``, ``las``, ``e57``, ``text``,
``parquet``) holds ``SUFFIXES``, ``FIELD_KIND`` (what the format calls its fields) and
``read(path, labels)``, which returns the file's fields under their own names. The
third-party libraries are imported inside ``read``: each is needed only for its own files,
and pye57 and pypcd4 load native libraries and pydantic on import.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from types import ModuleType

import pandas as pd

from orthobim.errors import EmptyInputError, ScanReadError
from orthobim.readers import e57, las, parquet, pcd, ply, text
from orthobim.readers.fields import rename_predicted, standardise
from orthobim.readers.labels import apply_labels

log = logging.getLogger(__name__)

_FORMATS: tuple[ModuleType, ...] = (ply, pcd, las, e57, text, parquet)
_BY_SUFFIX: dict[str, ModuleType] = {suffix: module for module in _FORMATS for suffix in module.SUFFIXES}

#: Suffixes of the scan files :func:`~orthobim.readers.read_scan` reads (matched case-insensitively).
SCAN_SUFFIXES: tuple[str, ...] = tuple(_BY_SUFFIX)

#: Text formats: whitespace- or comma-separated columns, one point a line.
TEXT_SUFFIXES: tuple[str, ...] = text.SUFFIXES

# Reading this much takes a few seconds: say so first, as the stage is otherwise silent.
_ANNOUNCE_BYTES = 100 * 2**20


def read_file(path: Path, labels: str) -> pd.DataFrame:
    """One file to a table with canonical names, in the file's units, non-finite rows kept.

    Parameters
    ----------
    path : Path
        A scan file.
    labels : {"none", "s3dis", "navvis"}
        A checked label scheme (:func:`~orthobim.readers.labels.check_labels`).

    Raises
    ------
    ScanReadError
        If the file is missing, a folder, of an unknown format, or unreadable.
    EmptyInputError
        If it holds no points.
    SchemaError
        If it has no x, y, z or labels it cannot interpret.
    """
    reader = _reader(path)
    size = path.stat().st_size
    if size > _ANNOUNCE_BYTES:
        log.info("reading %s (%.0f MB)", path.name, size / 2**20)
    start = time.perf_counter()
    fields = reader.read(path, labels)
    n = len(next(iter(fields.values()))) if fields else 0
    if n == 0:
        raise EmptyInputError(f"{path.name} holds no points: re-export the scan, or remove the file from its folder")
    table = standardise(fields, path.name, reader.FIELD_KIND)
    table = rename_predicted(apply_labels(table, labels, path.name))
    log.debug("read %s: %s points in %.2f s", path.name, f"{n:,}", time.perf_counter() - start)
    return table


def _reader(path: Path) -> ModuleType:
    """The format module that reads ``path``, after checking that it is a file."""
    if not path.exists():
        raise ScanReadError(f"{path} does not exist: check the path (a dataset's scans live in data/raw/NAME/)")
    if path.is_dir():
        raise ScanReadError(f"{path} is a folder, not a scan file: read a dataset folder with read_scan_dir")
    suffix = path.suffix.lower()
    reader = _BY_SUFFIX.get(suffix)
    if reader is None:
        raise ScanReadError(
            f"{path.name}: unknown scan format {suffix or '(no extension)'}; supported: "
            f"{', '.join(SCAN_SUFFIXES)}: convert the scan to one of them (CloudCompare can), "
            "or fix the extension if it is wrong"
        )
    return reader
