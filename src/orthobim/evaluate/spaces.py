"""Space parsing scores (section 4.3, Table 7): space counts and the Rand Index."""

from __future__ import annotations

import numpy as np


def pair_confusion(labels_true, labels_pred) -> np.ndarray:
    """The 2 x 2 pair confusion matrix of two labellings, as int64.

    ``C[0, 0]`` counts the ordered pairs of distinct points both keep apart, ``C[1, 1]`` those
    both put together, ``C[0, 1]`` those only the prediction puts together, ``C[1, 0]`` those
    only the truth does. It is scikit-learn's ``pair_confusion_matrix`` computed the same way
    (the same int64 sums), so the indices below are the same floats; done here because the
    whole of scikit-learn takes a second to import, far longer than the sums.

    >>> pair_confusion([0, 0, 1], [0, 0, 0]).tolist()
    [[0, 4], [0, 2]]
    """
    labels_true, labels_pred = np.asarray(labels_true), np.asarray(labels_pred)
    if labels_true.ndim != 1 or labels_true.shape != labels_pred.shape:
        raise ValueError(f"labellings of shapes {labels_true.shape} and {labels_pred.shape}: want two of the same length")
    n = np.int64(len(labels_true))
    _, true_idx = np.unique(labels_true, return_inverse=True)
    pred_idx = np.unique(labels_pred, return_inverse=True)[1].astype(np.int64)
    n_pred = int(pred_idx.max()) + 1 if n else 0
    cell_counts = np.unique(true_idx.astype(np.int64) * n_pred + pred_idx, return_counts=True)[1].astype(np.int64)
    n_c = np.bincount(true_idx).astype(np.int64)  # points per true label
    n_k = np.bincount(pred_idx).astype(np.int64)  # points per predicted label
    sum_squares = (cell_counts**2).sum()
    out = np.empty((2, 2), dtype=np.int64)
    out[1, 1] = sum_squares - n
    out[0, 1] = (n_k**2).sum() - sum_squares  # sum over cells of count * its predicted label's size
    out[1, 0] = (n_c**2).sum() - sum_squares
    out[0, 0] = n**2 - out[0, 1] - out[1, 0] - sum_squares
    return out


def rand_score(labels_true, labels_pred) -> float:
    """The Rand Index: the share of pairs of points the two labellings agree on (1.0 for fewer
    than two points, as scikit-learn's ``rand_score``).

    >>> rand_score([0, 0, 1, 1], [0, 0, 1, 2])
    0.8333333333333334
    """
    contingency = pair_confusion(labels_true, labels_pred)
    numerator = contingency.diagonal().sum()
    denominator = contingency.sum()
    if numerator == denominator or denominator == 0:
        return 1.0
    return float(numerator / denominator)


def adjusted_rand_score(labels_true, labels_pred) -> float:
    """The Rand Index adjusted for chance (Hubert and Arabie), as scikit-learn's
    ``adjusted_rand_score``: 1.0 for the same partition, about 0 for a random one.

    >>> adjusted_rand_score([0, 0, 1, 1], [0, 1, 0, 1])
    -0.5
    """
    (tn, fp), (fn, tp) = pair_confusion(labels_true, labels_pred)
    tn, fp, fn, tp = int(tn), int(fp), int(fn), int(tp)  # Python integers: no overflow
    if fn == 0 and fp == 0:
        return 1.0
    return 2.0 * (tp * tn - fn * fp) / ((tp + fn) * (fn + tn) + (tp + fp) * (fp + tn))


def space_metrics(gt_space, space, gt_storey=None, storey=None) -> dict:
    """Compare predicted spaces with true ones over the points that have a true space.

    Parameters
    ----------
    gt_space, space : array of int, shape (n,)
        True and predicted space ids; ``-1`` is no space (outliers, or unassigned points).
    gt_storey, storey : array of int, shape (n,), optional
        True and predicted storeys, for a per-storey breakdown.

    Returns
    -------
    dict
        ``n_spaces`` (predicted spaces among the scored points' predictions, all points
        considered), ``n_spaces_truth``, ``rand_index`` and ``adjusted_rand_index`` over the
        points with a true space, ``n_scored``, and ``storeys`` when storeys are given.

    The Rand Index counts pairs of points that both methods put together or both keep apart;
    it is the paper's measure. The adjusted index corrects it for chance, and is the stricter
    of the two: the Rand Index of many small spaces is high even for a poor partition.

    >>> space_metrics([0, 0, 1, 1, -1], [5, 5, 7, 7, 7])["rand_index"]
    1.0
    """
    gt_space = np.asarray(gt_space)
    space = np.asarray(space)
    scored = gt_space >= 0
    out = {
        "n_spaces": int(len(np.unique(space[space >= 0]))),
        "n_spaces_truth": int(len(np.unique(gt_space[scored]))),
        "n_scored": int(scored.sum()),
        "n_unassigned": int((scored & (space < 0)).sum()),
        "rand_index": float(rand_score(gt_space[scored], space[scored])) if scored.any() else None,
        "adjusted_rand_index": float(adjusted_rand_score(gt_space[scored], space[scored])) if scored.any() else None,
    }
    if gt_storey is not None and storey is not None:
        gt_storey, storey = np.asarray(gt_storey), np.asarray(storey)
        per = {}
        for st in np.unique(gt_storey[scored & (gt_storey >= 0)]):
            sel = scored & (gt_storey == st)
            per[str(int(st))] = {
                "n_spaces": int(len(np.unique(space[sel & (space >= 0)]))),
                "n_spaces_truth": int(len(np.unique(gt_space[sel]))),
                "rand_index": float(rand_score(gt_space[sel], space[sel])),
                "storey_accuracy": float((storey[sel] == st).mean()) if len(storey) else None,
            }
        out["storeys"] = per
    return out
