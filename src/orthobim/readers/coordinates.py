"""Coordinates to metres: the unit scale, and points without finite coordinates.

``unit_scale`` multiplies the file's coordinates to give metres. Points with a NaN or infinite
coordinate are dropped and counted: scanners and their exports mark points without a return
so (E57's invalid state, PCL's organised clouds, depth cameras' out-of-range points).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from orthobim.errors import EmptyInputError, ParamsError
from orthobim.schema import XYZ

log = logging.getLogger(__name__)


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
    """Scale one file's table to metres and drop its rows with non-finite coordinates.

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
    """
    table = raw.copy() if scale != 1.0 else raw
    if scale != 1.0:
        for c in XYZ:
            table[c] = table[c].to_numpy() * scale
    finite = np.isfinite(table[list(XYZ)].to_numpy()).all(axis=1)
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
