"""Reading scans: one file, every scan file of a dataset folder, and the report of what was read."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from orthobim.errors import ScanReadError, SchemaError
from orthobim.readers.coordinates import check_same_place, check_unit_scale, to_metres
from orthobim.readers.formats import SCAN_SUFFIXES, read_file
from orthobim.readers.labels import check_labels
from orthobim.schema import XYZ, PointClass, conform

log = logging.getLogger(__name__)

# Files with a scan suffix that are documentation, not scans (README.txt beside the scans).
_NOT_SCANS = ("readme", "license", "licence", "changelog")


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
    labels : {"none", "s3dis", "navvis"}
        ``"s3dis"`` reads S3DIS class ids into ``gt_class`` (see :data:`S3DIS_TO_CLASS`);
        ``"navvis"`` object instances (0 structure, above 0 clutter; see :func:`navvis_to_class`).

    Returns
    -------
    DataFrame
        One row per point with finite coordinates: ``x, y, z`` float64 metres, then the
        optional canonical columns (``intensity`` float32, ``red, green, blue`` uint8,
        ``gt_class`` int8) and the file's other numeric fields.

    Raises
    ------
    ScanReadError
        If the file is missing, of an unknown format, corrupt or truncated, or holds
        coordinates no building scan has (see :data:`MAX_COORDINATE`, :data:`MAX_EXTENT`).
    SchemaError
        If it has no x, y, z, holds colours or labels it cannot interpret, or lacks the labels
        asked for.
    EmptyInputError
        If it holds no points, or none with finite coordinates.
    ParamsError
        If ``unit_scale`` or ``labels`` is invalid.
    """
    scale = check_unit_scale(unit_scale)
    scheme = check_labels(labels)
    path = Path(path)
    points, _ = to_metres(read_file(path, scheme), scale, path.name)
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
        if entry.is_file() and not entry.name.startswith(".") and _is_scan(entry):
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


def _is_scan(path: Path) -> bool:
    return path.suffix.lower() in SCAN_SUFFIXES and not path.stem.lower().startswith(_NOT_SCANS)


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
    labels : {"none", "s3dis", "navvis"}
        ``"s3dis"``: read S3DIS class ids into ``gt_class``; ``"navvis"``: structure or clutter.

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

    Raises
    ------
    ScanReadError
        As :func:`read_scan`, and if the files lie farther apart than one building
        (:data:`MAX_EXTENT`): they are in different coordinate systems or units.
    """
    scale = check_unit_scale(unit_scale)
    scheme = check_labels(labels)
    directory = Path(directory)
    where = directory.name or str(directory)
    files = scan_files(directory)
    start = time.perf_counter()
    tables, n_read, n_dropped, per_file = [], 0, 0, {}
    for path in files:
        raw = read_file(path, scheme)
        table, n_bad = to_metres(raw, scale, path.name)
        tables.append(table)
        per_file[path.name] = len(raw)
        n_read, n_dropped = n_read + len(raw), n_dropped + n_bad
    if len(tables) > 1:
        check_same_place(tables, list(per_file), where)
    points = conform(_combine(tables, list(per_file)), name=where)
    report = _report(points, per_file, n_dropped, scale, scheme)
    log.info(
        "%s: %s points from %s in %.1f s (columns: %s)",
        directory.name, f"{len(points):,}", ", ".join(report["files"]), time.perf_counter() - start,
        " ".join(report["columns"]),
    )
    return points, report


def _report(points: pd.DataFrame, per_file: dict[str, int], n_dropped: int, scale: float, scheme: str) -> dict:
    """The ingest report (see :func:`ingest`)."""
    xyz = points[list(XYZ)].to_numpy()
    has_truth = "gt_class" in points.columns and bool((points["gt_class"].to_numpy() != PointClass.UNLABELLED).any())
    return {
        "n_points_read": sum(per_file.values()),
        "n_dropped_nonfinite": n_dropped,
        "n_points": len(points),
        "files": list(per_file),
        "points_per_file": per_file,
        "bbox": {"min": xyz.min(axis=0).tolist(), "max": xyz.max(axis=0).tolist()},
        "columns": [str(c) for c in points.columns],
        "has_ground_truth": has_truth,
        "unit_scale": scale,
        "labels": scheme,
    }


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
