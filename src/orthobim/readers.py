"""Readers of scans in users' formats: one file, or a dataset folder, to the canonical point table.

:func:`read_scan` reads one file, dispatching on its suffix (case-insensitive, see
:data:`SCAN_SUFFIXES`); :func:`read_scan_dir` reads every scan file of a dataset folder
``data/raw/NAME/``; :func:`ingest` does the same and also returns the report the ``ingest``
stage writes. All three return the point table of :mod:`orthobim.schema`: ``x, y, z`` float64
metres, and ``intensity``, ``red, green, blue``, ``gt_class`` where the file has them.

What every reader does the same way:

* Field names are lower-cased and sanitised (``scalar_Intensity`` -> ``scalar_intensity``,
  ``//X`` -> ``x``). ``intensity``, ``scalar_intensity``, ``intensities`` and ``reflectance``
  become ``intensity`` (float32, the file's own scale); ``red/green/blue``, ``r/g/b`` and
  ``diffuse_red/...`` become ``red, green, blue`` (uint8). Any other numeric field is kept as an
  extra column, except that a field named like a column the pipeline predicts (``class``,
  ``space``, ``space2``, ``storey``) is kept as ``src_<name>``, so that no later stage mistakes
  it for its own output.
* Colours: 8-bit values are kept; 16-bit values keep their high byte (``v >> 8``, right for
  both the ``v * 256`` and ``v * 257`` conventions); float colours in [0, 1] are scaled by 255.
  Wide integer fields that hold nothing above 255 are taken to be 8-bit already (writers of
  LAS and PLY files often store them so).
* Coordinates stay float64 from the file to the table; ``unit_scale`` multiplies them.
  Points with a NaN or infinite coordinate are dropped and their count logged at WARNING.
* ``labels="s3dis"`` maps the S3DIS class ids of a ``class`` (or ``label``, ``classification``,
  and for LAS the point classification) field into ``gt_class`` with :data:`S3DIS_TO_CLASS`;
  the raw ids stay as ``src_class``.
* Every failure is an :class:`~orthobim.errors.OrthobimError` whose one-line message names the
  file, what is wrong and what to do; third-party exceptions are wrapped, never passed on.

The third-party readers are imported inside the function for their format: each is needed
only for its own files, and pye57 and pypcd4 load native libraries and pydantic on import.
"""

from __future__ import annotations

import logging
import math
import os
import re
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from orthobim.errors import EmptyInputError, ParamsError, ScanReadError, SchemaError
from orthobim.schema import COLOUR, XYZ, PointClass, conform

log = logging.getLogger(__name__)

#: Suffixes of the scan files :func:`read_scan` reads (matched case-insensitively).
SCAN_SUFFIXES: tuple[str, ...] = (
    ".ply", ".pcd", ".las", ".laz", ".e57", ".xyz", ".txt", ".csv", ".pts", ".parquet",
)

#: Text formats: whitespace- or comma-separated columns, one point a line.
TEXT_SUFFIXES: tuple[str, ...] = (".xyz", ".txt", ".csv", ".pts")

#: Values of ``labels`` (``params.yaml: datasets.NAME.labels``).
LABEL_SCHEMES: tuple[str, ...] = ("none", "s3dis")

#: The 13 S3DIS classes, indexed by their id.
S3DIS_CLASSES: tuple[str, ...] = (
    "ceiling", "floor", "wall", "beam", "column", "window", "door",
    "table", "chair", "sofa", "bookcase", "board", "clutter",
)

#: S3DIS class id -> the method's class, as the paper annotated them: beams, columns, windows,
#: doors and boards lie in or on the wall planes; furniture is clutter.
S3DIS_TO_CLASS: dict[int, PointClass] = {
    0: PointClass.CEILING,
    1: PointClass.FLOOR,
    2: PointClass.WALL,
    3: PointClass.WALL,
    4: PointClass.WALL,
    5: PointClass.WALL,
    6: PointClass.WALL,
    7: PointClass.CLUTTER,
    8: PointClass.CLUTTER,
    9: PointClass.CLUTTER,
    10: PointClass.CLUTTER,
    11: PointClass.WALL,
    12: PointClass.CLUTTER,
}
_S3DIS_LUT = np.array([int(S3DIS_TO_CLASS[i]) for i in range(len(S3DIS_CLASSES))], dtype=np.int8)

#: Fields read as S3DIS class ids with ``labels="s3dis"``, first match wins.
LABEL_FIELDS: tuple[str, ...] = ("class", "label", "classification", "las_class")

_INTENSITY_FIELDS = ("intensity", "scalar_intensity", "intensities", "reflectance")
_COLOUR_FIELDS = (COLOUR, ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))
# Columns the pipeline itself writes: a source field of that name is renamed src_<name>.
_PREDICTED = ("class", "space", "space2", "storey")
# Files with a scan suffix that are documentation, not scans (README.txt beside the scans).
_NOT_SCANS = ("readme", "license", "licence", "changelog")
# Reading this much takes a few seconds: say so first, as the stage is otherwise silent.
_ANNOUNCE_BYTES = 100 * 2**20
_SNIFF_BYTES = 64 * 2**10


# --------------------------------------------------------------------------------------------
# public API


def read_scan(path: str | os.PathLike, unit_scale: float = 1.0, labels: str = "none") -> pd.DataFrame:
    """Read one scan file into the canonical point table.

    Parameters
    ----------
    path : path-like
        A scan file; its suffix (case-insensitive, one of :data:`SCAN_SUFFIXES`) picks the
        reader. E57 files give all their scans, each moved by its pose into the file's
        coordinate system, with an int16 ``scan`` column (0, 1, ...) saying which scan each
        point came from.
    unit_scale : float
        Multiplies coordinates to give metres: 1.0 for metres, 0.001 for millimetres,
        0.3048 for feet. Finite and above 0.
    labels : {"none", "s3dis"}
        ``"s3dis"`` reads S3DIS class ids into ``gt_class`` (see :data:`S3DIS_TO_CLASS`).

    Returns
    -------
    DataFrame
        One row per point with finite coordinates: ``x, y, z`` float64 metres, then the
        optional canonical columns (``intensity`` float32, ``red, green, blue`` uint8,
        ``gt_class`` int8) and the file's other numeric fields.

    Raises
    ------
    ScanReadError
        If the file is missing, of an unknown format, corrupt or truncated.
    SchemaError
        If it has no x, y, z, holds colours or labels it cannot interpret, or lacks the labels
        asked for.
    EmptyInputError
        If it holds no points, or none with finite coordinates.
    ParamsError
        If ``unit_scale`` or ``labels`` is invalid.
    """
    scale = _check_unit_scale(unit_scale)
    scheme = _check_labels(labels)
    path = Path(path)
    points, _ = _to_metres(_read_file(path, scheme), scale, path.name)
    return conform(points, name=path.name)


def scan_files(directory: str | os.PathLike) -> list[Path]:
    """The scan files of a dataset folder, sorted by name.

    Only files directly in ``directory`` count (no subfolders). Hidden files, files whose
    suffix is not in :data:`SCAN_SUFFIXES` (``reference.json``, ``plan.geojson``, ``view.png``)
    and documentation with a scan suffix (``README.txt``, ``LICENSE.txt``) are ignored.

    Raises
    ------
    ScanReadError
        If the folder does not exist or holds no scan file.
    """
    directory = Path(directory)
    if not directory.is_dir():
        what = "is a file, not a folder" if directory.exists() else "does not exist"
        raise ScanReadError(
            f"{directory} {what}: a dataset's scans go in data/raw/NAME/ "
            "(`orthobim add PATH --name NAME` puts them there)"
        )
    files, ignored = [], []
    for entry in sorted(directory.iterdir(), key=lambda p: p.name):
        if (
            entry.is_file()
            and not entry.name.startswith(".")
            and entry.suffix.lower() in SCAN_SUFFIXES
            and not entry.stem.lower().startswith(_NOT_SCANS)
        ):
            files.append(entry)
        elif not entry.name.startswith("."):
            ignored.append(entry.name)
    if not files:
        found = f"it holds only: {', '.join(ignored)}" if ignored else "it is empty"
        raise ScanReadError(
            f"{directory} holds no scan file ({found}); supported: {', '.join(SCAN_SUFFIXES)}: "
            "put the scan there, e.g. with `orthobim add PATH --name NAME`"
        )
    if ignored:
        log.debug("%s: not scans, ignored: %s", directory, ", ".join(ignored))
    return files


def read_scan_dir(directory: str | os.PathLike, unit_scale: float = 1.0, labels: str = "none") -> pd.DataFrame:
    """Read every scan file of a dataset folder (see :func:`scan_files`) into one point table.

    Files are read in name order and concatenated. With more than one file, an int16 ``scan``
    column numbers the scans across the folder (each file one scan, an E57 file one per scan it
    holds), and columns that not every file has are left out, with a warning naming them.

    Parameters and errors are those of :func:`read_scan`; see :func:`ingest` for the counts.
    """
    points, _ = ingest(directory, unit_scale=unit_scale, labels=labels)
    return points


def ingest(directory: str | os.PathLike, unit_scale: float = 1.0, labels: str = "none") -> tuple[pd.DataFrame, dict]:
    """Read a dataset folder like :func:`read_scan_dir`, and report what was read.

    Parameters
    ----------
    directory : path-like
        The dataset folder, ``data/raw/NAME/``.
    unit_scale : float
        Multiplies coordinates to give metres (0.001 for mm, 0.3048 for ft).
    labels : {"none", "s3dis"}
        ``"s3dis"``: read S3DIS class ids into ``gt_class``.

    Returns
    -------
    points : DataFrame
        The point table, coordinates in metres.
    report : dict
        ``n_points_read`` (rows in the files), ``n_dropped_nonfinite`` (rows dropped for NaN or
        infinite coordinates), ``n_points`` (rows kept), ``files`` (names, in reading order),
        ``points_per_file`` (name -> rows read), ``bbox`` (``{"min": [x, y, z], "max": [x, y, z]}``,
        metres), ``columns``, ``has_ground_truth`` (a ``gt_class`` with at least one labelled
        point), ``unit_scale`` and ``labels``.
    """
    scale = _check_unit_scale(unit_scale)
    scheme = _check_labels(labels)
    directory = Path(directory)
    files = scan_files(directory)
    start = time.perf_counter()
    tables, n_read, n_dropped, per_file = [], 0, 0, {}
    for path in files:
        raw = _read_file(path, scheme)
        table, n_bad = _to_metres(raw, scale, path.name)
        tables.append(table)
        per_file[path.name] = len(raw)
        n_read, n_dropped = n_read + len(raw), n_dropped + n_bad
    points = conform(_combine(tables, list(per_file)), name=directory.name or str(directory))
    xyz = points[list(XYZ)].to_numpy()
    has_truth = "gt_class" in points.columns and bool((points["gt_class"].to_numpy() != PointClass.UNLABELLED).any())
    report = {
        "n_points_read": n_read,
        "n_dropped_nonfinite": n_dropped,
        "n_points": len(points),
        "files": [path.name for path in files],
        "points_per_file": per_file,
        "bbox": {"min": xyz.min(axis=0).tolist(), "max": xyz.max(axis=0).tolist()},
        "columns": [str(c) for c in points.columns],
        "has_ground_truth": has_truth,
        "unit_scale": scale,
        "labels": scheme,
    }
    log.info(
        "%s: %s points from %s in %.1f s (columns: %s)",
        directory.name, f"{len(points):,}", ", ".join(report["files"]), time.perf_counter() - start,
        " ".join(report["columns"]),
    )
    return points, report


def s3dis_to_class(ids: Sequence[int] | np.ndarray, what: str = "labels") -> np.ndarray:
    """Map S3DIS class ids (0..12) to the method's class codes (:class:`~orthobim.schema.PointClass`).

    Parameters
    ----------
    ids : array-like of shape (n,)
        S3DIS class ids, integers or integer-valued floats.
    what : str
        What to call the ids in error messages, e.g. ``"room.ply field class"``.

    Returns
    -------
    ndarray of shape (n,), int8
        0 ceiling, 1 floor, 2 wall, 3 clutter.

    Raises
    ------
    SchemaError
        If an id is not a whole number in 0..12 (the message lists the unknown ids).

    Examples
    --------
    Doors (6) and boards (11) are walls; chairs (8) and clutter (12) are clutter:

    >>> s3dis_to_class([0, 1, 2, 6, 8, 11, 12]).tolist()
    [0, 1, 2, 2, 3, 2, 3]
    """
    values = np.asarray(ids)
    if values.dtype.kind not in "biuf":
        raise SchemaError(f"{what} holds {values.dtype} values, not S3DIS class ids (whole numbers 0..12)")
    if values.dtype.kind == "f":
        bad = ~np.isfinite(values) | (values != np.round(values))
        if bad.any():
            raise SchemaError(
                f"{what} has {int(bad.sum()):,} values that are not whole numbers (e.g. {values[bad][0]}): "
                "S3DIS class ids are 0..12; is this field really S3DIS labels?"
            )
    as_int = values.astype(np.int64)
    unknown = np.unique(as_int[(as_int < 0) | (as_int >= len(S3DIS_CLASSES))])
    if unknown.size:
        shown = ", ".join(str(v) for v in unknown[:10]) + (", ..." if unknown.size > 10 else "")
        raise SchemaError(
            f"{what} holds ids {shown} that are not S3DIS classes (0..12: {', '.join(S3DIS_CLASSES)}): "
            "is this field really S3DIS labels? If not, set labels: none for this dataset"
        )
    return _S3DIS_LUT[as_int]


# --------------------------------------------------------------------------------------------
# parameters


def _check_unit_scale(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParamsError(
            f"unit_scale must be a number, got {value!r} ({type(value).__name__}): write it as a decimal "
            "in params.yaml, e.g. unit_scale: 0.001 (YAML reads 1e-3 as text)"
        )
    scale = float(value)
    if not math.isfinite(scale) or scale <= 0:
        raise ParamsError(
            f"unit_scale must be a finite number above 0, got {value!r}: it multiplies coordinates "
            "to give metres (1.0 for m, 0.001 for mm, 0.3048 for ft)"
        )
    return scale


def _check_labels(value) -> str:
    scheme = "none" if value is None else value
    if not isinstance(scheme, str) or scheme.lower() not in LABEL_SCHEMES:
        raise ParamsError(
            f"labels must be one of {', '.join(LABEL_SCHEMES)}, got {value!r}: "
            "s3dis reads S3DIS class ids from a class/label field, none reads no labels"
        )
    return scheme.lower()


# --------------------------------------------------------------------------------------------
# one file to a table in the file's units


def _read_file(path: Path, labels: str) -> pd.DataFrame:
    """One file to a table with canonical names, in the file's units, non-finite rows kept."""
    if not path.exists():
        raise ScanReadError(f"{path} does not exist: check the path (a dataset's scans live in data/raw/NAME/)")
    if path.is_dir():
        raise ScanReadError(f"{path} is a folder, not a scan file: read a dataset folder with read_scan_dir")
    suffix = path.suffix.lower()
    reader = _READERS.get(suffix)
    if reader is None:
        raise ScanReadError(
            f"{path.name}: unknown scan format {suffix or '(no extension)'}; supported: "
            f"{', '.join(SCAN_SUFFIXES)}: convert the scan to one of them (CloudCompare can), "
            "or fix the extension if it is wrong"
        )
    size = path.stat().st_size
    if size > _ANNOUNCE_BYTES:
        log.info("reading %s (%.0f MB)", path.name, size / 2**20)
    start = time.perf_counter()
    fields, what = reader(path, labels)
    n = len(next(iter(fields.values()))) if fields else 0
    if n == 0:
        raise EmptyInputError(f"{path.name} holds no points: re-export the scan, or remove the file from its folder")
    table = _standardise(fields, path.name, what)
    table = _apply_labels(table, labels, path.name)
    table = table.rename(columns={c: f"src_{c}" for c in _PREDICTED if c in table.columns})
    log.debug("read %s: %s points in %.2f s", path.name, f"{n:,}", time.perf_counter() - start)
    return table


def _standardise(fields: dict[str, np.ndarray], name: str, what: str) -> pd.DataFrame:
    """Sanitise the names, find coordinates, intensity and colours; keep other numeric fields."""
    clean: dict[str, np.ndarray] = {}
    for raw, values in fields.items():
        key = base = _sanitise(raw)
        k = 2
        while key in clean:
            key, k = f"{base}_{k}", k + 1
        clean[key] = values
    missing = [c for c in XYZ if c not in clean]
    if missing:
        raise SchemaError(
            f"{name} has no {', '.join(missing)} (its {what} are: {', '.join(fields) or 'none'}): "
            "a scan needs x, y, z coordinates; rename its coordinate fields to x, y, z"
        )
    for c in XYZ:
        if np.asarray(clean[c]).dtype.kind not in "biuf":
            raise SchemaError(f"{name}: its {c} field holds {np.asarray(clean[c]).dtype} values, not numbers")
    columns: dict[str, np.ndarray] = {c: np.asarray(clean.pop(c), dtype=np.float64) for c in XYZ}
    for key in _INTENSITY_FIELDS:
        if key in clean:
            columns["intensity"] = np.asarray(clean.pop(key), dtype=np.float32)
            break
    for family in _COLOUR_FIELDS:
        if all(key in clean for key in family):
            channels = [clean.pop(key) for key in family]
            columns.update(zip(COLOUR, _colours_to_uint8(channels, name)))
            break
    for key, values in clean.items():
        values = np.asarray(values)
        if values.ndim != 1 or values.dtype.kind not in "biuf":
            log.warning("%s: field %s holds %s values, not numbers: left out", name, key, values.dtype)
            continue
        columns[key] = values
    return pd.DataFrame(columns, copy=False)


def _sanitise(name: str) -> str:
    """A lower-case column name of letters, digits and underscores (``//X`` -> ``x``)."""
    key = re.sub(r"[^0-9a-z]+", "_", str(name).strip().lower()).strip("_") or "field"
    return f"f_{key}" if key[0].isdigit() else key


def _colours_to_uint8(channels: list[np.ndarray], name: str) -> list[np.ndarray]:
    """Three colour channels, of any numeric type, to uint8 (see the module docstring)."""
    arrays = [np.asarray(c) for c in channels]
    if all(a.dtype == np.uint8 for a in arrays):
        return arrays
    values = np.stack([a.astype(np.float64) for a in arrays])
    finite = np.isfinite(values)
    if not finite.all():
        n_bad = int((~finite.all(axis=0)).sum())
        raise SchemaError(
            f"{name}: {n_bad:,} points have no valid colour (NaN or missing): rows may be ragged "
            "or the file truncated; re-export it"
        )
    low, high = float(values.min()), float(values.max())
    if low < 0:
        raise SchemaError(f"{name}: colour values go down to {low}: colours must be 0..255 or 0..65535")
    if any(a.dtype.kind == "f" for a in arrays) and high <= 1.0:
        values = np.rint(values * 255.0)
    elif high <= 255:
        values = np.rint(values)
    elif high <= 65535:
        # keep the high byte: right for both 16-bit conventions, v * 256 and v * 257
        values = np.floor(values / 256.0)
    else:
        raise SchemaError(
            f"{name}: colour values go up to {high:g}, beyond 16 bits: colours must be 0..255 or 0..65535"
        )
    return [v.astype(np.uint8) for v in values]


def _apply_labels(table: pd.DataFrame, labels: str, name: str) -> pd.DataFrame:
    if labels == "none":
        return table
    field = next((c for c in LABEL_FIELDS if c in table.columns), None)
    if field is None:
        raise SchemaError(
            f"labels is s3dis but {name} has no class, label or classification field "
            f"(it has: {', '.join(map(str, table.columns))}): set labels: none for this dataset "
            "in params.yaml, or use the labelled export of the scan"
        )
    if "gt_class" in table.columns:
        log.warning("%s: gt_class replaced by the S3DIS classes of field %s", name, field)
    gt_class = s3dis_to_class(table[field].to_numpy(), f"{name} field {field}")
    table = table.drop(columns=["gt_class"], errors="ignore")
    at = sum(c in table.columns for c in (*XYZ, "intensity", *COLOUR))
    table.insert(at, "gt_class", gt_class)
    return table


def _to_metres(raw: pd.DataFrame, scale: float, name: str) -> tuple[pd.DataFrame, int]:
    """Scale one file's table to metres and drop its rows with non-finite coordinates."""
    table = raw.copy() if scale != 1.0 else raw
    if scale != 1.0:
        for c in XYZ:
            table[c] = table[c].to_numpy() * scale
    xyz = table[list(XYZ)].to_numpy()
    finite = np.isfinite(xyz).all(axis=1)
    n_bad = int(len(finite) - finite.sum())
    if n_bad == len(table):
        raise EmptyInputError(
            f"all {n_bad:,} points of {name} have NaN or infinite coordinates: "
            "the export is broken; re-export the scan"
        )
    if n_bad:
        log.warning("%s: dropped %s of %s points with NaN or infinite coordinates", name, f"{n_bad:,}", f"{len(table):,}")
        table = table[finite]
    return table, n_bad


def _combine(tables: list[pd.DataFrame], names: list[str]) -> pd.DataFrame:
    """Concatenate the tables of several files, numbering their scans in a ``scan`` column."""
    if len(tables) == 1:
        return tables[0]
    common = [c for c in tables[0].columns if c != "scan" and all(c in t.columns for t in tables[1:])]
    left_out = sorted({c for t in tables for c in t.columns} - set(common) - {"scan"})
    if left_out:
        log.warning(
            "columns %s are not in every scan file (%s), so they are left out",
            ", ".join(left_out), ", ".join(names),
        )
    parts, next_scan = [], 0
    for table in tables:
        part = table[common].copy()
        if "scan" in table.columns:
            scan = table["scan"].to_numpy().astype(np.int64) + next_scan
        else:
            scan = np.full(len(table), next_scan, dtype=np.int64)
        next_scan = int(scan.max()) + 1
        if next_scan > np.iinfo(np.int16).max:
            raise SchemaError(f"{', '.join(names)} hold more than {np.iinfo(np.int16).max} scans: merge some of them")
        part["scan"] = scan.astype(np.int16)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _reason(exc: BaseException) -> str:
    """The first line of an exception's message, prefixed by its type (libE57's run to 20 lines)."""
    text = str(exc).strip()
    first = text.splitlines()[0].strip() if text else ""
    if len(first) > 160:
        first = first[:157] + "..."
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


def _unreadable(path: Path, kind: str, exc: BaseException) -> ScanReadError:
    return ScanReadError(
        f"{path.name} is not a readable {kind} file ({_reason(exc)}): it may be truncated or corrupt; "
        "re-export or re-copy it, and check that its extension matches its format"
    )


def _truncated(path: Path, declared: int, found: int) -> ScanReadError:
    return ScanReadError(
        f"{path.name} is truncated: its header declares {declared:,} points but it holds {found:,}; "
        "re-export or re-copy it"
    )


# --------------------------------------------------------------------------------------------
# PLY

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


def _read_ply(path: Path, labels: str) -> tuple[dict[str, np.ndarray], str]:
    layout = _ply_ascii_layout(path)
    if layout is not None:
        return _read_ply_ascii(path, *layout), "vertex properties"
    import plyfile

    try:
        # copy-on-write memory map: 100 times faster than mmap=False for binary files
        ply = plyfile.PlyData.read(str(path), mmap="c")
    except (plyfile.PlyParseError, ValueError, OSError) as exc:  # UnicodeDecodeError is a ValueError
        raise _unreadable(path, "PLY", exc) from exc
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
    return fields, "vertex properties"


def _ply_ascii_layout(path: Path) -> tuple[int, int, list[tuple[str, np.dtype]]] | None:
    """Header lines, vertex count and properties of an ASCII PLY whose first element is a vertex
    list of scalars; None for any other PLY, which plyfile then reads (and diagnoses).

    plyfile parses ASCII rows in Python, about 7 s per million points; these files are read
    with the pandas C parser instead.
    """
    lines: list[bytes] = []
    with open(path, "rb") as f:
        while len(lines) < 1000:
            line = f.readline(4096)
            if not line:
                return None
            lines.append(line)
            if len(lines) == 1 and line.strip() != b"ply":
                return None
            if line.strip() == b"end_header":
                break
        else:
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
    props = []
    for w in words[starts[0] + 1 : stop]:
        if not w or w[0] in ("comment", "obj_info"):
            continue
        if w[0] != "property" or len(w) != 3 or w[1] not in _PLY_TYPES:
            return None  # a list property or an unknown type
        props.append((w[2], np.dtype(_PLY_TYPES[w[1]])))
    if not props or len({name for name, _ in props}) != len(props):
        return None
    return len(lines), count, props


def _read_ply_ascii(path: Path, skip: int, count: int, props: list[tuple[str, np.dtype]]) -> dict[str, np.ndarray]:
    if count == 0:
        return {name: np.empty(0, dtype) for name, dtype in props}
    try:
        frame = pd.read_csv(
            path, sep=r"\s+", header=None, names=[f"c{i}" for i in range(len(props))],
            skiprows=skip, nrows=count, dtype=np.float64, engine="c", index_col=False,
        )
    except (ValueError, pd.errors.ParserError) as exc:
        raise _unreadable(path, "PLY", exc) from exc
    if len(frame) < count:
        raise _truncated(path, count, len(frame))
    fields = {}
    for (name, dtype), column in zip(props, frame.columns):
        values = frame[column].to_numpy()
        # floats stay float64: the text holds the decimal value, float32 would round it
        if dtype.kind in "iu":
            info = np.iinfo(dtype)
            if np.isfinite(values).all() and (values == np.round(values)).all() and values.min() >= info.min and values.max() <= info.max:
                values = values.astype(dtype)
        fields[name] = values
    return fields


# --------------------------------------------------------------------------------------------
# PCD

# pypcd4 names the padding fields written as "_" with this prefix and random letters
_PCD_PADDING = "#$%&~~"


def _read_pcd(path: Path, labels: str) -> tuple[dict[str, np.ndarray], str]:
    from pypcd4 import PointCloud

    try:
        cloud = PointCloud.from_path(path)
    except (ValueError, RuntimeError, KeyError, struct.error, OSError, EOFError) as exc:
        # ValueError covers pydantic's header errors, numpy's short buffers and UnicodeDecodeError
        raise _unreadable(path, "PCD", exc) from exc
    data = cloud.pc_data
    if len(data) != cloud.points:
        raise _truncated(path, cloud.points, len(data))
    fields = {}
    for name in data.dtype.names:
        if name.startswith(_PCD_PADDING):
            continue
        values = np.asarray(data[name])
        if name.lower() in ("rgb", "rgba") and values.dtype.itemsize == 4:
            # PCL packs 8-bit colours into the bits of one float32 (or uint32): 0x00RRGGBB
            packed = np.ascontiguousarray(values).view(np.uint32)
            fields["red"] = ((packed >> 16) & 0xFF).astype(np.uint8)
            fields["green"] = ((packed >> 8) & 0xFF).astype(np.uint8)
            fields["blue"] = (packed & 0xFF).astype(np.uint8)
            continue
        fields[name] = np.array(values, dtype=values.dtype.newbyteorder("="))
    return fields, "fields"


# --------------------------------------------------------------------------------------------
# LAS / LAZ


def _read_las(path: Path, labels: str) -> tuple[dict[str, np.ndarray], str]:
    import laspy

    try:
        with laspy.open(path) as reader:
            declared = int(reader.header.point_count)
            las = reader.read()
    # lazrs raises LazrsError, a RuntimeError; a short LAS buffer gives numpy's ValueError
    except (laspy.errors.LaspyException, ValueError, RuntimeError, OSError, EOFError) as exc:
        raise _unreadable(path, "LAS/LAZ", exc) from exc
    if len(las.points) != declared:
        raise _truncated(path, declared, len(las.points))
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
    return fields, "dimensions"


# --------------------------------------------------------------------------------------------
# E57

_E57_CARTESIAN = ("cartesianX", "cartesianY", "cartesianZ")
_E57_SPHERICAL = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
_E57_COLOURS = ("colorRed", "colorGreen", "colorBlue")


def _read_e57(path: Path, labels: str) -> tuple[dict[str, np.ndarray], str]:
    import pye57
    from pye57 import libe57

    try:
        with pye57.E57(str(path)) as e57:
            scans = [_read_e57_scan(e57, index, path) for index in range(e57.scan_count)]
    except (libe57.E57Exception, ValueError, RuntimeError, OSError) as exc:
        raise _unreadable(path, "E57", exc) from exc
    if not scans:
        raise EmptyInputError(f"{path.name} holds no scans (its data3D list is empty): export the point clouds into it")
    keys = [k for k in scans[0] if all(k in s for s in scans[1:])]
    left_out = sorted({k for s in scans for k in s} - set(keys))
    if left_out:
        log.warning("%s: %s not in every scan, left out", path.name, ", ".join(left_out))
    fields = {k: np.concatenate([s[k] for s in scans]) for k in keys}
    fields["scan"] = np.concatenate([np.full(len(s["x"]), i, dtype=np.int16) for i, s in enumerate(scans)])
    return fields, "point fields"


def _read_e57_scan(e57, index: int, path: Path) -> dict[str, np.ndarray]:
    """One scan of an E57 file, in the file's coordinate system.

    Read with our own buffers rather than ``E57.read_scan``, which reads colours into uint8 and
    fails on 16-bit colours. Points flagged invalid are given NaN coordinates, so that they are
    dropped and counted like other non-finite points.
    """
    from pye57 import libe57

    header = e57.get_header(index)
    available = set(header.point_fields)
    if set(_E57_CARTESIAN) <= available:
        coords, invalid = _E57_CARTESIAN, "cartesianInvalidState"
    elif set(_E57_SPHERICAL) <= available:
        coords, invalid = _E57_SPHERICAL, "sphericalInvalidState"
    else:
        raise ScanReadError(
            f"{path.name}: scan {index} has neither cartesian nor spherical coordinates "
            f"(its point fields are: {', '.join(header.point_fields)})"
        )
    wanted = [(c, np.float64) for c in coords]
    if "intensity" in available:
        wanted.append(("intensity", np.float32))
        if "isIntensityInvalid" in available:
            wanted.append(("isIntensityInvalid", np.int8))
    has_colour = set(_E57_COLOURS) <= available
    if has_colour:
        wanted += [(c, np.float64) for c in _E57_COLOURS]
    if invalid in available:
        wanted.append((invalid, np.int8))
    n = header.point_count
    arrays = {name: np.zeros(n, dtype=dtype) for name, dtype in wanted}
    if n:  # libE57 refuses buffers of capacity 0
        buffers = libe57.VectorSourceDestBuffer()
        for name, array in arrays.items():
            buffers.append(libe57.SourceDestBuffer(e57.image_file, name, array, n, True, True))
        reader = header.points.reader(buffers)
        try:
            got = reader.read()
        finally:
            reader.close()
        if got != n:
            raise _truncated(path, n, got)

    if coords is _E57_SPHERICAL:
        r, azimuth, elevation = (arrays[c] for c in coords)
        xyz = np.column_stack([
            r * np.cos(elevation) * np.cos(azimuth),
            r * np.cos(elevation) * np.sin(azimuth),
            r * np.sin(elevation),
        ])
    else:
        xyz = np.column_stack([arrays[c] for c in coords])
    if invalid in arrays:
        xyz[arrays[invalid] != 0] = np.nan
    rotation, translation = _e57_pose(header.node, path, index)
    # identity poses are skipped so that coordinates keep their exact bits
    if not np.array_equal(rotation, np.eye(3)):
        xyz = xyz @ rotation.T
    if translation.any():
        xyz = xyz + translation
    fields = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if "intensity" in arrays:
        intensity = arrays["intensity"]
        if "isIntensityInvalid" in arrays:
            intensity[arrays["isIntensityInvalid"] != 0] = np.nan
        fields["intensity"] = intensity
    if has_colour:
        prototype = libe57.StructureNode(header.points.prototype())
        top = max(_e57_maximum(prototype[c]) for c in _E57_COLOURS)
        channels = [arrays[c] for c in _E57_COLOURS]
        if math.isfinite(top) and 0 < top < 2**32 and top != 255:
            # the prototype declares the colour range (0..65535, 0..4095, 0..1): scale it to 0..255
            channels = [np.clip(np.rint(c * (255.0 / top)), 0, 255).astype(np.uint8) for c in channels]
        fields.update(zip(COLOUR, _colours_to_uint8(channels, path.name)))
    return fields


def _e57_maximum(node) -> float:
    from pye57 import libe57

    if isinstance(node, libe57.ScaledIntegerNode):
        return float(node.scaledMaximum())
    if isinstance(node, (libe57.IntegerNode, libe57.FloatNode)):
        return float(node.maximum())
    return math.nan


def _e57_pose(node, path: Path, index: int) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrix (3, 3) and translation (3,), metres, of a scan's pose; identity if absent."""
    rotation, translation = np.eye(3), np.zeros(3)
    if not node.isDefined("pose"):
        return rotation, translation
    pose = node["pose"]
    if pose.isDefined("translation"):
        translation = np.array([pose["translation"][k].value() for k in "xyz"], dtype=np.float64)
    if pose.isDefined("rotation"):
        q = np.array([pose["rotation"][k].value() for k in "wxyz"], dtype=np.float64)
        norm = float(np.linalg.norm(q))
        if not math.isfinite(norm) or norm == 0:
            raise ScanReadError(f"{path.name}: scan {index} has an invalid pose rotation {q.tolist()}: fix its pose")
        if not np.array_equal(q, [1.0, 0.0, 0.0, 0.0]):
            w, x, y, z = q / norm
            rotation = np.array([
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ])
    return rotation, translation


# --------------------------------------------------------------------------------------------
# text: XYZ, TXT, CSV, PTS


@dataclass(frozen=True)
class _TextLayout:
    sep: str | None  # None: runs of whitespace
    skip: int  # physical lines before the first point
    names: tuple[str, ...]
    declared: int | None  # the point count of a PTS first line


def _read_text(path: Path, labels: str) -> tuple[dict[str, np.ndarray], str]:
    layout = _sniff_text(path, labels)
    if not layout.names:
        return {}, "columns"
    columns = [f"c{i}" for i in range(len(layout.names))]
    try:
        frame = pd.read_csv(
            path, sep=layout.sep or r"\s+", header=None, names=columns, skiprows=layout.skip,
            dtype=np.float64, engine="c", index_col=False, encoding="utf-8-sig",
        )
    except UnicodeDecodeError as exc:
        raise ScanReadError(f"{path.name} is not a UTF-8 text file ({_reason(exc)}): is its extension right?") from exc
    except pd.errors.ParserError as exc:
        raise ScanReadError(
            f"{path.name} has rows of different lengths ({_reason(exc)}): every row needs the "
            f"{len(columns)} columns of the first ({' '.join(layout.names)}); fix or re-export the file"
        ) from exc
    except ValueError as exc:
        where = _first_non_numeric(path, layout)
        raise ScanReadError(
            f"{path.name} line {where[0]} is not numeric ({where[1]!r}): a text scan holds only numbers, "
            "after at most one header line of column names; fix or re-export the file"
            if where
            else f"{path.name} is not a readable text scan ({_reason(exc)}): fix or re-export the file"
        ) from exc
    if layout.declared is not None:
        frame = _drop_pts_counts(frame, layout.declared, path)
    fields = {name: frame[c].to_numpy() for name, c in zip(layout.names, columns)}
    return fields, "columns"


def _sniff_text(path: Path, labels: str) -> _TextLayout:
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
        return _TextLayout(None, 0, (), None)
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
        return _TextLayout(sep, index, _default_names(len(tokens), labels, path.name), declared)
    # a header line of names; CloudCompare writes "//X Y Z R G B"
    names = _unique([n for n in (t.lstrip("/#").strip() for t in tokens) if n])
    if len(filled) > 1:
        n_data = len(_split(filled[1][1], sep))
        if n_data != len(names):
            raise SchemaError(
                f"{path.name}: its header names {len(names)} columns ({' '.join(names)}) but its rows have "
                f"{n_data}: fix the header line"
            )
    else:
        return _TextLayout(sep, index + 1, (), declared)  # a header and no points
    return _TextLayout(sep, index + 1, tuple(names), declared)


def _default_names(n: int, labels: str, name: str) -> tuple[str, ...]:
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
        raise _truncated(path, expected, len(frame))
    return frame


def _first_non_numeric(path: Path, layout: _TextLayout) -> tuple[int, str] | None:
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
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return out


# --------------------------------------------------------------------------------------------
# Parquet


def _read_parquet(path: Path, labels: str) -> tuple[dict[str, np.ndarray], str]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        frame = pq.read_table(path).to_pandas()
    except (pa.ArrowException, OSError) as exc:
        raise _unreadable(path, "Parquet", exc) from exc
    return {str(c): frame[c].to_numpy() for c in frame.columns}, "columns"


_READERS = {
    ".ply": _read_ply,
    ".pcd": _read_pcd,
    ".las": _read_las,
    ".laz": _read_las,
    ".e57": _read_e57,
    ".parquet": _read_parquet,
    **{suffix: _read_text for suffix in TEXT_SUFFIXES},
}
