"""Classification scores (section 4.3, Tables 1, 4 and 5): per-point precision, recall, F1
and overall accuracy of the four classes, and whether a table has ground truth to score.

Ground truth that tells only clutter from the rest (object-instance labels, where the
background is ``STRUCTURE``: ceiling, floor or wall, not known which) is scored by
:func:`structure_clutter_metrics`, structure against clutter, and by nothing that would need
to know a wall from a ceiling.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from orthobim.errors import SchemaError
from orthobim.schema import CLASSES, PointClass

# ---------------------------------------------------------------------------------------------
# Ground truth
# ---------------------------------------------------------------------------------------------

#: The class codes that are scored: the four the classifier predicts, ``0..3``.
SCORED_CODES: tuple[int, ...] = tuple(range(len(CLASSES)))

#: The two sides of the structure-against-clutter score.
STRUCTURE_CLUTTER: tuple[str, str] = ("structure", "clutter")


def has_ground_truth(points: pd.DataFrame) -> bool:
    """Whether ``points`` has a ``gt_class`` column with at least one point of the four classes
    or of ``STRUCTURE``.

    A table whose ``gt_class`` is all ``UNLABELLED`` (or ``OUTLIER``) has nothing to score: a
    reader that fills the column with -1 for an unlabelled scan gives such a table.

    >>> has_ground_truth(pd.DataFrame({"gt_class": [-1, 4]}))
    False
    >>> has_ground_truth(pd.DataFrame({"gt_class": [-1, 5]}))
    True
    """
    if "gt_class" not in points.columns:
        return False
    gt = points["gt_class"].to_numpy()
    return bool(np.isin(gt, (*SCORED_CODES, int(PointClass.STRUCTURE))).any())


def knows_classes(points: pd.DataFrame) -> bool:
    """Whether the ground truth names the four classes, so that they can be scored one by one.

    Not so where any point is ``STRUCTURE`` (instance labels know clutter from the rest, not a
    wall from a ceiling): scoring the four classes there would score the clutter points alone.

    >>> knows_classes(pd.DataFrame({"gt_class": [0, 2, 3]})), knows_classes(pd.DataFrame({"gt_class": [3, 5]}))
    (True, False)
    """
    return has_ground_truth(points) and not bool((points["gt_class"].to_numpy() == int(PointClass.STRUCTURE)).any())


# ---------------------------------------------------------------------------------------------
# Classification
# ---------------------------------------------------------------------------------------------


def _ratio(numerator: int, denominator: int) -> float | None:
    return float(numerator) / float(denominator) if denominator > 0 else None


def classification_metrics(gt_class, pred_class) -> dict:
    """Per-point classification scores of the four classes, as in the paper's Tables 1, 4, 5.

    Only points whose ground truth is one of the four classes are scored. Points labelled
    ``OUTLIER`` (mixed pixels, far-away returns) or ``UNLABELLED`` are never counted as right
    or wrong, but they are not dropped silently either: ``n_ignored`` counts them, and for the
    outliers ``outliers_predicted_as`` says which class the classifier gave them (the classifier
    cannot predict "outlier"; noise removal is meant to have removed them).

    Parameters
    ----------
    gt_class : array-like of int, shape (n,)
        Ground-truth codes (:class:`orthobim.schema.PointClass`): 0..3 are scored, 4 is an
        outlier, -1 unlabelled; any other code is ignored as well.
    pred_class : array-like of int, shape (n,)
        Predicted codes, each in 0..3.

    Returns
    -------
    dict
        ``n_points``; ``n_scored``; ``n_ignored`` (ground truth outside the four classes, of
        which ``n_outliers``, ``n_unlabelled`` and ``n_structure``, see
        :func:`structure_clutter_metrics`); ``outliers_predicted_as`` (class name to
        count); ``overall_accuracy`` (correct / scored); ``macro_f1`` (mean F1 over the classes
        whose F1 is defined); ``per_class`` (class name to ``precision``, ``recall``, ``f1``,
        ``support``); ``confusion`` (``classes``, ``matrix`` of counts with rows the true class
        and columns the predicted one).

        A score whose denominator is zero is ``None``: precision of a class never predicted,
        recall of a class absent from the ground truth, F1 of a class neither present nor
        predicted, accuracy of nothing scored. F1 is computed as ``2 TP / (2 TP + FP + FN)``,
        which equals the harmonic mean of precision and recall (Eq. 8) where both are defined
        and is 0 where one is undefined and the other is 0.

    Raises
    ------
    ValueError
        If the two arrays differ in length.
    SchemaError
        If a predicted code is outside 0..3.

    Examples
    --------
    >>> m = classification_metrics([0, 0, 2, 4, -1], [0, 2, 2, 1, 3])
    >>> m["n_scored"], m["n_outliers"], m["overall_accuracy"]
    (3, 1, 0.6666666666666666)
    >>> m["per_class"]["wall"]["precision"], m["per_class"]["floor"]["f1"]
    (0.5, None)
    """
    gt = np.asarray(gt_class).astype(np.int64, copy=False).ravel()
    pred = np.asarray(pred_class).astype(np.int64, copy=False).ravel()
    if gt.shape != pred.shape:
        raise ValueError(f"gt_class has {gt.size} values but pred_class {pred.size}: pass one of each per point")
    k = len(CLASSES)
    bad = (pred < 0) | (pred >= k)
    if bad.any():
        raise SchemaError(
            f"pred_class holds {int(bad.sum())} values outside the class codes 0..{k - 1} "
            f"(e.g. {int(pred[bad][0])}): every point must be classified (run classify_points)"
        )

    scored = (gt >= 0) & (gt < k)
    outlier = gt == int(PointClass.OUTLIER)
    # One bincount over (true, predicted) pairs: linear in n, fine for tens of millions of points.
    confusion = np.bincount(gt[scored] * k + pred[scored], minlength=k * k).reshape(k, k)
    predicted_for_outliers = np.bincount(pred[outlier], minlength=k)

    tp = np.diag(confusion)
    support = confusion.sum(axis=1)
    predicted = confusion.sum(axis=0)
    per_class = {}
    f1_defined = []
    for c, name in enumerate(CLASSES):
        fp = int(predicted[c] - tp[c])
        fn = int(support[c] - tp[c])
        f1 = _ratio(2 * int(tp[c]), 2 * int(tp[c]) + fp + fn)
        per_class[name] = {
            "precision": _ratio(int(tp[c]), int(predicted[c])),
            "recall": _ratio(int(tp[c]), int(support[c])),
            "f1": f1,
            "support": int(support[c]),
        }
        if f1 is not None:
            f1_defined.append(f1)

    n_scored = int(scored.sum())
    return {
        "n_points": int(gt.size),
        "n_scored": n_scored,
        "n_ignored": int(gt.size - n_scored),
        "n_outliers": int(outlier.sum()),
        "n_unlabelled": int((gt == int(PointClass.UNLABELLED)).sum()),
        "n_structure": int((gt == int(PointClass.STRUCTURE)).sum()),
        "outliers_predicted_as": {name: int(predicted_for_outliers[c]) for c, name in enumerate(CLASSES)},
        "overall_accuracy": _ratio(int(tp.sum()), n_scored),
        "macro_f1": float(np.mean(f1_defined)) if f1_defined else None,
        "per_class": per_class,
        "confusion": {
            "rows": "true",
            "columns": "predicted",
            "classes": list(CLASSES),
            "matrix": confusion.tolist(),
        },
    }


def structure_clutter_metrics(gt_class, pred_class) -> dict:
    """Structure against clutter: what ground truth that knows only clutter can score.

    The truth is clutter where ``gt_class`` is ``CLUTTER`` and structure where it is
    ``CEILING``, ``FLOOR``, ``WALL`` or ``STRUCTURE``; a prediction is clutter or one of the
    other three. Other codes (outliers, unlabelled) are not scored. A structure point called a
    wall where it is a ceiling counts as right here: this score cannot see that.

    Parameters
    ----------
    gt_class, pred_class : array-like of int, shape (n,)
        As for :func:`classification_metrics`; ``gt_class`` may hold ``STRUCTURE`` (5).

    Returns
    -------
    dict
        ``n_scored``; ``accuracy`` (points whose side is right / scored); ``per_class``
        (``structure`` and ``clutter`` to ``precision``, ``recall``, ``f1``, ``support``);
        ``confusion`` (``classes`` structure, clutter; ``matrix`` of counts, rows true).
        A score whose denominator is zero is ``None``.

    >>> m = structure_clutter_metrics([5, 5, 5, 3, 3, 0, 4], [2, 0, 3, 3, 2, 0, 3])
    >>> m["n_scored"], round(m["accuracy"], 3), m["per_class"]["clutter"]["precision"], m["per_class"]["clutter"]["recall"]
    (6, 0.667, 0.5, 0.5)
    """
    gt = np.asarray(gt_class).astype(np.int64, copy=False).ravel()
    pred = np.asarray(pred_class).astype(np.int64, copy=False).ravel()
    if gt.shape != pred.shape:
        raise ValueError(f"gt_class has {gt.size} values but pred_class {pred.size}: pass one of each per point")
    scored = np.isin(gt, (*SCORED_CODES, int(PointClass.STRUCTURE)))
    truth = (gt[scored] == int(PointClass.CLUTTER)).astype(np.int64)
    guess = (pred[scored] == int(PointClass.CLUTTER)).astype(np.int64)
    confusion = np.bincount(truth * 2 + guess, minlength=4).reshape(2, 2)
    per_class = {}
    for c, name in enumerate(STRUCTURE_CLUTTER):
        tp = int(confusion[c, c])
        fp, fn = int(confusion[:, c].sum()) - tp, int(confusion[c].sum()) - tp
        per_class[name] = {
            "precision": _ratio(tp, tp + fp),
            "recall": _ratio(tp, tp + fn),
            "f1": _ratio(2 * tp, 2 * tp + fp + fn),
            "support": int(confusion[c].sum()),
        }
    n_scored = int(scored.sum())
    return {
        "n_scored": n_scored,
        "accuracy": _ratio(int(np.trace(confusion)), n_scored),
        "per_class": per_class,
        "confusion": {"rows": "true", "columns": "predicted", "classes": list(STRUCTURE_CLUTTER),
                      "matrix": confusion.tolist()},
    }
