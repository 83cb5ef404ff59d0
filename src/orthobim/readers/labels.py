"""Ground-truth labels in scan files, mapped to the method's classes.

With ``labels="s3dis"`` the S3DIS class ids of a ``class`` field (or ``label``,
``classification``, and for LAS the point classification) become ``gt_class``; the raw ids
stay beside it as ``src_class``.

With ``labels="navvis"`` the field holds object instances, as in the NavVis/TUM office
scans: 0 is the unlabelled background (walls and the rest of the structure) and every id
above 0 an object, i.e. clutter. Such labels tell clutter from structure and nothing more, so
label 0 becomes :attr:`~orthobim.schema.PointClass.STRUCTURE` ("ceiling, floor or wall, not
known which"), which the classification is scored on as structure against clutter only.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import pandas as pd

from orthobim.errors import ParamsError, SchemaError
from orthobim.schema import COLOUR, XYZ, PointClass

log = logging.getLogger(__name__)

#: Values of ``labels`` (``params.yaml: datasets.NAME.labels``).
LABEL_SCHEMES: tuple[str, ...] = ("none", "s3dis", "navvis")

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

#: Fields read as class ids (``labels="s3dis"``) or instance ids (``labels="navvis"``), first match wins.
LABEL_FIELDS: tuple[str, ...] = ("class", "label", "classification", "las_class")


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


def navvis_to_class(ids: Sequence[int] | np.ndarray, what: str = "labels") -> np.ndarray:
    """Map object-instance ids (0 background, 1.. objects) to structure or clutter.

    Parameters
    ----------
    ids : array-like of shape (n,)
        Instance ids, whole numbers >= 0 (integers or integer-valued floats).
    what : str
        What to call the ids in error messages, e.g. ``"room.pcd field label"``.

    Returns
    -------
    ndarray of shape (n,), int8
        :attr:`~orthobim.schema.PointClass.STRUCTURE` (5) for 0, ``CLUTTER`` (3) for the rest.

    Raises
    ------
    SchemaError
        If an id is negative or not a whole number.

    >>> navvis_to_class([0, 1, 14, 0]).tolist()
    [5, 3, 3, 5]
    """
    values = np.asarray(ids)
    if values.dtype.kind not in "biuf":
        raise SchemaError(f"{what} holds {values.dtype} values, not instance ids (whole numbers >= 0)")
    bad = values < 0
    if values.dtype.kind == "f":
        bad = bad | ~np.isfinite(values) | (values != np.round(values))
    if bad.any():
        raise SchemaError(
            f"{what} has {int(bad.sum()):,} values that are not whole numbers >= 0 (e.g. {values[bad][0]}): "
            "navvis labels are object instances, 0 for the background; is this field really such labels?"
        )
    return np.where(values == 0, int(PointClass.STRUCTURE), int(PointClass.CLUTTER)).astype(np.int8)


#: Label scheme -> the function mapping its field's ids to ``gt_class`` codes.
_TO_CLASS = {"s3dis": s3dis_to_class, "navvis": navvis_to_class}


def check_labels(value) -> str:
    """The label scheme, lower-cased; None means ``"none"``.

    Raises
    ------
    ParamsError
        If ``value`` is not one of :data:`LABEL_SCHEMES`.
    """
    scheme = "none" if value is None else value
    if not isinstance(scheme, str) or scheme.lower() not in LABEL_SCHEMES:
        raise ParamsError(
            f"labels must be one of {', '.join(LABEL_SCHEMES)}, got {value!r}: "
            "s3dis reads S3DIS class ids from a class/label field, navvis object instances "
            "(0 structure, above 0 clutter), none reads no labels"
        )
    return scheme.lower()


def apply_labels(table: pd.DataFrame, labels: str, name: str) -> pd.DataFrame:
    """Add ``gt_class`` from the file's label field, after the canonical columns.

    ``labels`` is a checked scheme (:func:`check_labels`); with ``"none"`` the table is
    returned as it is. A ``gt_class`` the file already has is replaced, with a warning.
    """
    if labels == "none":
        return table
    field = next((c for c in LABEL_FIELDS if c in table.columns), None)
    if field is None:
        raise SchemaError(
            f"labels is {labels} but {name} has no class, label or classification field "
            f"(it has: {', '.join(map(str, table.columns))}): set labels: none for this dataset "
            "in params.yaml, or use the labelled export of the scan"
        )
    if "gt_class" in table.columns:
        log.warning("%s: gt_class replaced by the %s labels of field %s", name, labels, field)
    gt_class = _TO_CLASS[labels](table[field].to_numpy(), f"{name} field {field}")
    table = table.drop(columns=["gt_class"], errors="ignore")
    at = sum(c in table.columns for c in (*XYZ, "intensity", *COLOUR))
    table.insert(at, "gt_class", gt_class)
    return table
