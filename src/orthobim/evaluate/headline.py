"""The headline of one dataset's run: the handful of numbers a user compares between runs.

``dvc exp show`` and ``dvc metrics diff`` list every number of every file declared as a metric;
the stages' own files (every space's objective, every storey's class counts) would give
hundreds of columns. So those are plain outputs, and each dataset has one small metrics file,
``metrics/NAME/headline.json``, built here from them: what went in, what came out and, where
ground truth exists, how good it is.

Every key is always there, so runs line up column by column; a score that cannot be had (no
ground truth, a scan scored as structure against clutter only) is ``None`` (``null``).

Times are not here: the same inputs must give the same bytes (a fresh clone's ``dvc repro``
must leave ``git status`` and ``dvc.lock`` clean), and a duration never repeats. The stages log
their durations beside the pipeline instead (:func:`orthobim.pipeline.run_stage`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

#: the mean errors of the matched walls, metres, in the order of the paper's Tables 10 and 11
WALL_ERRORS = ("displacement", "length", "thickness", "height")


def buffer_key(buffer: float) -> str:
    """The headline key of one wall matching buffer (metres), in centimetres.

    No dot in a key: ``dvc exp show`` joins nested keys with dots.

    >>> buffer_key(0.05), buffer_key(0.1), buffer_key(0.2), buffer_key(0.025)
    ('wall_matching_5cm', 'wall_matching_10cm', 'wall_matching_20cm', 'wall_matching_2_5cm')
    """
    return f"wall_matching_{round(100 * float(buffer), 3):g}cm".replace(".", "_")


def headline(
    *,
    ingest: Mapping[str, Any],
    storeys: Mapping[str, Any],
    classification: Mapping[str, Any],
    spaces: Mapping[str, Any],
    model: Mapping[str, Any],
    buffers: Sequence[float],
) -> dict[str, Any]:
    """The headline of one dataset from its stages' metrics.

    The dataset's name is not a key: the file's path (``metrics/NAME/``) says it, and a
    column of it would be one more in ``dvc exp show``.

    Parameters
    ----------
    ingest, storeys, classification, spaces, model : mapping
        The contents of ``metrics/NAME/ingest.json``, ``data/NAME/storeys.json`` and the
        evaluation's ``classification.json``, ``spaces.json`` and ``model.json``.
    buffers : sequence of float, metres
        The wall matching buffers (``evaluate.buffers``): one ``wall_matching_XXcm`` key each,
        ``None`` where the model was not scored.

    Returns
    -------
    dict
        ``points_in`` (points read from the scan), ``storeys``, ``spaces``,
        ``walls`` (of the fitted model); ``spaces_reference``, ``rooms_found`` (share of the
        reference rooms found, ``evaluate.room_iou``), ``overall_accuracy``, ``clutter_f1``,
        ``rand_index``, one ``wall_matching_XXcm`` per buffer, and the mean ``displacement``,
        ``length``, ``thickness`` and ``height`` errors (metres) of the walls matched within the
        widest buffer. Whether the classifier was trained on this dataset is in
        ``classification.json`` (``trained_on``), not here: it is not a score.
    """
    out: dict[str, Any] = {
        "points_in": int(ingest["n_points"]),
        "storeys": len(storeys["storeys"]),
        "spaces": int(spaces["n_spaces"]),
        "walls": int(model["n_walls"]),
    }
    out["overall_accuracy"] = classification.get("overall_accuracy")  # four classes scored only
    out["clutter_f1"] = _clutter_f1(classification)
    out["rand_index"] = spaces.get("rand_index")
    out["spaces_reference"] = spaces.get("n_spaces_truth", model.get("spaces", {}).get("n_spaces_reference"))
    out["rooms_found"] = model.get("spaces", {}).get("rooms_found")
    out.update(wall_headline(model, buffers))
    return out


def wall_headline(model: Mapping[str, Any], buffers: Sequence[float]) -> dict[str, Any]:
    """The wall scores of a headline: one ``wall_matching_XXcm`` per buffer, and the mean
    ``displacement``, ``length``, ``thickness`` and ``height`` errors (metres) of the walls
    matched within the widest; ``None`` where the model was not scored. From a ``model.json``
    of the evaluation, ours or the [32] baseline's.

    >>> row = {"buffer": 0.1, "matching": 0.9, "displacement": 0.02, "length": 0.03, "thickness": 0.01, "height": 0.0}
    >>> wall_headline({"walls": [row]}, [0.1])
    {'wall_matching_10cm': 0.9, 'displacement': 0.02, 'length': 0.03, 'thickness': 0.01, 'height': 0.0}
    """
    out: dict[str, Any] = {}
    rows = {buffer_key(row["buffer"]): row for row in model.get("walls", [])}
    for buffer in buffers:
        row = rows.get(buffer_key(buffer))
        out[buffer_key(buffer)] = None if row is None else row["matching"]
    widest = rows.get(buffer_key(max(buffers))) if buffers else None
    for key in WALL_ERRORS:
        out[key] = None if widest is None else widest.get(key)
    return out


def _clutter_f1(classification: Mapping[str, Any]) -> float | None:
    """Clutter F1 of the four classes, else of structure against clutter, else None."""
    for scores in (classification, classification.get("structure_vs_clutter") or {}):
        clutter = (scores.get("per_class") or {}).get("clutter")
        if clutter is not None:
            return clutter.get("f1")
    return None
