"""A file's fields to canonical columns: names, coordinates, intensity, colours, extra fields.

Field names are lower-cased and sanitised (``scalar_Intensity`` -> ``scalar_intensity``,
``//X`` -> ``x``). ``intensity``, ``scalar_intensity``, ``intensities`` and ``reflectance``
become ``intensity`` (float32, the file's own scale); ``red/green/blue``, ``r/g/b`` and
``diffuse_red/...`` become ``red, green, blue`` (uint8, see :func:`colours_to_uint8`). Any
other numeric field is kept as an extra column; one named like a column the pipeline predicts
is renamed by :func:`rename_predicted`.
"""

from __future__ import annotations

import logging
import re

import numpy as np
import pandas as pd

from orthobim.errors import SchemaError
from orthobim.schema import COLOUR, XYZ

log = logging.getLogger(__name__)

_INTENSITY_FIELDS = ("intensity", "scalar_intensity", "intensities", "reflectance")
_COLOUR_FIELDS = (COLOUR, ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))
# Columns the pipeline itself writes: a source field of that name is renamed src_<name>.
_PREDICTED = ("class", "space", "space2", "storey")


def standardise(fields: dict[str, np.ndarray], name: str, what: str) -> pd.DataFrame:
    """Sanitise the names, find coordinates, intensity and colours; keep other numeric fields.

    Parameters
    ----------
    fields : dict of str to ndarray of shape (n,)
        The file's fields under their own names, in the file's units.
    name : str
        The file's name, for messages.
    what : str
        What the format calls its fields (``"vertex properties"``, ``"columns"``), for messages.

    Returns
    -------
    DataFrame
        ``x, y, z`` float64, then ``intensity`` float32 and ``red, green, blue`` uint8 where
        found, then the other numeric fields.
    """
    clean = _sanitised(fields)
    _check_coordinates(clean, fields, name, what)
    columns: dict[str, np.ndarray] = {c: np.asarray(clean.pop(c), dtype=np.float64) for c in XYZ}
    for key in _INTENSITY_FIELDS:
        if key in clean:
            columns["intensity"] = np.asarray(clean.pop(key), dtype=np.float32)
            break
    for family in _COLOUR_FIELDS:
        if all(key in clean for key in family):
            channels = [clean.pop(key) for key in family]
            columns.update(zip(COLOUR, colours_to_uint8(channels, name)))
            break
    for key, values in clean.items():
        values = np.asarray(values)
        if values.ndim != 1 or values.dtype.kind not in "biuf":
            log.warning("%s: field %s holds %s values, not numbers: left out", name, key, values.dtype)
            continue
        columns[key] = values
    return pd.DataFrame(columns, copy=False)


def _sanitised(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The fields under sanitised names, numbered ``_2, _3`` where two names become one."""
    clean: dict[str, np.ndarray] = {}
    for raw, values in fields.items():
        key = base = sanitise(raw)
        k = 2
        while key in clean:
            key, k = f"{base}_{k}", k + 1
        clean[key] = values
    return clean


def _check_coordinates(clean: dict[str, np.ndarray], fields: dict, name: str, what: str) -> None:
    missing = [c for c in XYZ if c not in clean]
    if missing:
        raise SchemaError(
            f"{name} has no {', '.join(missing)} (its {what} are: {', '.join(fields) or 'none'}): "
            "a scan needs x, y, z coordinates; rename its coordinate fields to x, y, z"
        )
    for c in XYZ:
        if np.asarray(clean[c]).dtype.kind not in "biuf":
            raise SchemaError(f"{name}: its {c} field holds {np.asarray(clean[c]).dtype} values, not numbers")


def sanitise(name: str) -> str:
    """A lower-case column name of letters, digits and underscores.

    >>> sanitise("//X"), sanitise("scalar_Intensity"), sanitise("2nd return")
    ('x', 'scalar_intensity', 'f_2nd_return')
    """
    key = re.sub(r"[^0-9a-z]+", "_", str(name).strip().lower()).strip("_") or "field"
    return f"f_{key}" if key[0].isdigit() else key


def colours_to_uint8(channels: list[np.ndarray], name: str) -> list[np.ndarray]:
    """Three colour channels, of any numeric type, to uint8.

    8-bit values are kept; 16-bit values keep their high byte (``v >> 8``, right for both the
    ``v * 256`` and ``v * 257`` conventions); float colours in [0, 1] are scaled by 255. Wide
    integer fields that hold nothing above 255 are taken to be 8-bit already (writers of LAS
    and PLY files often store them so).

    >>> [c.tolist() for c in colours_to_uint8([np.array([65535, 257]), np.array([0, 512]), np.array([256, 0])], "a.ply")]
    [[255, 1], [0, 2], [1, 0]]

    Raises
    ------
    SchemaError
        If a colour is NaN, negative or above 65535.
    """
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


def rename_predicted(table: pd.DataFrame) -> pd.DataFrame:
    """Rename a source field named like a column the pipeline predicts (``class``, ``space``,
    ``space2``, ``storey``) to ``src_<name>``, so that no later stage mistakes it for its own."""
    return table.rename(columns={c: f"src_{c}" for c in _PREDICTED if c in table.columns})
