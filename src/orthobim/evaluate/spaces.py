"""Space parsing scores (section 4.3, Table 7): space counts and the Rand Index."""

from __future__ import annotations

import numpy as np
from sklearn.metrics import adjusted_rand_score, rand_score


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
