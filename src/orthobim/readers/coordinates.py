"""Coordinates to metres, and the check that they are coordinates a building scan can have.

``unit_scale`` multiplies the file's coordinates to give metres. Points with a NaN or infinite
coordinate are dropped and counted: scanners and their exports mark points without a return
so (E57's invalid state, PCL's organised clouds, depth cameras' out-of-range points). Finite
coordinates no building scan has are refused, with the likely cause: a scan in millimetres
read as metres, or a corrupt file (see :data:`MAX_COORDINATE` and :data:`MAX_EXTENT`).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from orthobim.errors import EmptyInputError, ParamsError, ScanReadError
from orthobim.schema import XYZ

log = logging.getLogger(__name__)

MAX_COORDINATE: float = 1e8
"""Largest absolute coordinate, metres after ``unit_scale``, that a scan may have.

Georeferenced scans legitimately sit far from the origin: UTM northings reach 10^7 m (the
southern hemisphere's false northing), geocentric (ECEF) coordinates 6.4 x 10^6 m, Web
Mercator 2.0 x 10^7 m, and the largest, UTM eastings written with their zone number in front
(ETRS89 / UTM 32N "zE-N", as German cadastres do) up to 6.1 x 10^7 m. 10^8 m is above all of
them and beyond any place on Earth. A georeferenced scan in millimetres read as metres lies
beyond it wherever it is: UTM eastings are at least 166,000 m (1.66 x 10^8 mm), and a point
on Earth has a geocentric coordinate of at least 3.7 x 10^6 m (3.7 x 10^9 mm).
"""

MAX_EXTENT: float = 1e5
"""Largest extent, metres along any axis, of the points of one scan or one dataset.

The longest-range terrestrial scanners reach about 6 km, so even stray returns on both
sides of the scanner span 12 km, and the largest buildings are 1-2 km long: 100 km is far
above any building scan. It is below the smallest UTM easting (166 km), so a dataset mixing
a georeferenced scan with a scan in local coordinates is refused, and it refuses a scan of
a building longer than 100 m in millimetres read as metres.
"""

# unit_scale that reads millimetres as metres, suggested where the file's unit looks like mm
_MM = 0.001


def check_unit_scale(value) -> float:
    """``unit_scale`` as a float.

    Raises
    ------
    ParamsError
        If it is not a number (YAML reads ``1e-3`` as text), or not finite and above 0.
    """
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


def to_metres(raw: pd.DataFrame, scale: float, name: str) -> tuple[pd.DataFrame, int]:
    """Scale one file's table to metres, drop its rows with non-finite coordinates, check the rest.

    Parameters
    ----------
    raw : DataFrame
        One file's table, ``x, y, z`` float64 in the file's units.
    scale : float
        A checked ``unit_scale`` (:func:`check_unit_scale`).
    name : str
        The file's name, for messages.

    Returns
    -------
    table : DataFrame
        The rows with finite coordinates, ``x, y, z`` in metres (``raw`` itself if nothing changed).
    n_dropped : int
        Rows dropped for a NaN or infinite coordinate.

    Raises
    ------
    EmptyInputError
        If every row has a non-finite coordinate.
    ScanReadError
        If a coordinate is beyond :data:`MAX_COORDINATE` or the points span more than
        :data:`MAX_EXTENT` (see :func:`check_plausible`).
    """
    # finite in the file: a finite value that scaling overflows is refused below, not dropped
    finite = np.isfinite(raw[list(XYZ)].to_numpy()).all(axis=1)
    n_bad = int(len(finite) - finite.sum())
    if n_bad == len(raw):
        raise EmptyInputError(
            f"all {n_bad:,} points of {name} have NaN or infinite coordinates: "
            "the export is broken; re-export the scan"
        )
    table = raw.copy() if scale != 1.0 else raw
    if scale != 1.0:
        with np.errstate(over="ignore"):  # a value scaled past float64 is refused as infinite
            for c in XYZ:
                table[c] = table[c].to_numpy() * scale
    if n_bad:
        log.warning("%s: dropped %s of %s points with NaN or infinite coordinates", name, f"{n_bad:,}", f"{len(table):,}")
        table = table[finite]
    check_plausible(table[list(XYZ)].to_numpy(), name, scale)
    return table, n_bad


def check_plausible(xyz: np.ndarray, name: str, scale: float = 1.0) -> None:
    """Refuse coordinates no building scan has.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
        The points of one file (or dataset); n >= 1, none NaN.
    name : str
        The file's name, for messages.
    scale : float
        The ``unit_scale`` they were read with, to suggest a better one.

    Raises
    ------
    ScanReadError
        If a coordinate is beyond :data:`MAX_COORDINATE` (infinite ones included), or the
        points span more than :data:`MAX_EXTENT` along an axis. The message names the axis,
        the value, how many points are affected and the likely cause.

    Examples
    --------
    >>> check_plausible(np.array([[690000.0, 5335000.0, 10.0]]), "geo.xyz")
    >>> check_plausible(np.array([[6.9e8, 5.335e9, 1e4]]), "geo_mm.xyz")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    orthobim.errors.ScanReadError: geo_mm.xyz: y reaches 5.335e+09 m, beyond 1e+08 m (...
    """
    lo, hi = _bounds(xyz)
    far = np.maximum(np.abs(lo), np.abs(hi))
    axis = int(np.argmax(far))
    if far[axis] > MAX_COORDINATE:
        value = hi[axis] if abs(hi[axis]) >= abs(lo[axis]) else lo[axis]
        n_far = int((np.abs(xyz[:, axis]) > MAX_COORDINATE).sum())
        in_mm = scale == 1.0 and 2 * n_far > len(xyz) and far.max() * _MM <= MAX_COORDINATE
        raise ScanReadError(
            f"{name}: {XYZ[axis]} reaches {value:.4g} m, beyond {MAX_COORDINATE:.0e} m (farther than any "
            f"place on Earth) at {n_far:,} of {len(xyz):,} points{_at_scale(scale)}: {_cause(in_mm, scale)}"
        )
    extent = hi - lo
    axis = int(np.argmax(extent))
    if extent[axis] > MAX_EXTENT:
        # the central 98% of the points spread that far: a unit; fewer: stray points, a corrupt file
        values = xyz[:, axis]
        core = np.percentile(values, 99, method="lower") - np.percentile(values, 1, method="higher")
        in_mm = scale == 1.0 and core > MAX_EXTENT
        raise ScanReadError(
            f"{name} spans {extent[axis] / 1000:,.0f} km in {XYZ[axis]} (from {lo[axis]:.4g} to {hi[axis]:.4g} m), "
            f"more than any building scan ({MAX_EXTENT / 1000:.0f} km){_at_scale(scale)}: {_cause(in_mm, scale)}"
        )


def _bounds(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum and maximum (3,) of the points, column by column: for a C-ordered (n, 3) array
    that is several times faster than ``min(axis=0)``."""
    columns = [xyz[:, i] for i in range(xyz.shape[1])]
    return np.array([c.min() for c in columns]), np.array([c.max() for c in columns])


def _at_scale(scale: float) -> str:
    return "" if scale == 1.0 else f" (read with unit_scale {scale:g})"


def _cause(in_mm: bool, scale: float) -> str:
    if in_mm:
        return (
            f"is the scan in millimetres? then read it with unit_scale {_MM} "
            f"(--unit-scale {_MM}, or unit_scale in params.yaml)"
        )
    if scale != 1.0:
        return f"check that unit_scale {scale:g} is the scan's unit, or the file is corrupt: re-export it"
    return "the file is corrupt or holds stray points far off: re-export it, or crop them away"


def check_same_place(tables: list[pd.DataFrame], names: list[str], where: str) -> None:
    """Refuse the files of one dataset that lie too far apart to be scans of one building.

    Each file has passed :func:`check_plausible`; together they must span at most
    :data:`MAX_EXTENT` too. Files that do not are in different coordinate systems or units
    (one georeferenced, one local; one in metres, one in millimetres).

    Raises
    ------
    ScanReadError
        Naming the axis and the two files farthest apart along it.
    """
    bounds = [_bounds(t[list(XYZ)].to_numpy()) for t in tables]
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])  # (n_files, 3)
    extent = hi.max(axis=0) - lo.min(axis=0)
    axis = int(np.argmax(extent))
    if extent[axis] <= MAX_EXTENT:
        return
    low, high = int(np.argmin(lo[:, axis])), int(np.argmax(hi[:, axis]))
    raise ScanReadError(
        f"the scans of {where} span {extent[axis] / 1000:,.0f} km in {XYZ[axis]} ({names[low]} from "
        f"{lo[low, axis]:.4g} m, {names[high]} to {hi[high, axis]:.4g} m), more than any building "
        f"({MAX_EXTENT / 1000:.0f} km): they are in different coordinate systems or units; re-export "
        "them in one, or make each its own dataset"
    )
