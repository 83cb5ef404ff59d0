"""Space parsing scores: the Rand Index and its adjusted form, counted without scikit-learn."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import adjusted_rand_score as sk_adjusted_rand_score
from sklearn.metrics import rand_score as sk_rand_score

from orthobim.evaluate.spaces import adjusted_rand_score, pair_confusion, rand_score, space_metrics


def test_pair_confusion_counts_ordered_pairs_by_hand():
    # truth {0,1}{2,3}, prediction {0,1}{2}{3}: of the 12 ordered pairs, 2 together in both,
    # 2 together in the truth only (2-3 both ways), 8 apart in both
    assert pair_confusion([0, 0, 1, 1], [5, 5, 7, 9]).tolist() == [[8, 0], [2, 2]]
    assert rand_score([0, 0, 1, 1], [5, 5, 7, 9]) == 10 / 12
    # (tp tn - fn fp) * 2 / ((tp + fn)(fn + tn) + (tp + fp)(fp + tn)) = 2 * 16 / (4 * 10 + 2 * 8)
    assert adjusted_rand_score([0, 0, 1, 1], [5, 5, 7, 9]) == 32 / 56


def test_the_limit_cases_are_perfect_agreement():
    assert rand_score([3], [4]) == 1.0 and adjusted_rand_score([3], [4]) == 1.0
    assert rand_score([0, 0, 0], [1, 1, 1]) == 1.0 and adjusted_rand_score([0, 0, 0], [1, 1, 1]) == 1.0
    assert rand_score([0, 1, 2], [0, 1, 2]) == 1.0
    assert adjusted_rand_score([0, 0, 1, 1], [0, 1, 0, 1]) == -0.5


def test_labellings_of_different_lengths_are_refused():
    with pytest.raises(ValueError, match="same length"):
        rand_score([0, 1, 2], [0, 1])


@pytest.mark.parametrize("n, k", [(2, 1), (50, 3), (2000, 12), (300_000, 40)])
def test_the_same_floats_as_scikit_learn(n, k):
    """The metrics files keep the bytes they had when scikit-learn computed them."""
    rng = np.random.default_rng(n + k)
    truth = rng.integers(-1, k, n)
    for pred in (rng.integers(0, k + 3, n) * 7 - 3, truth, np.where(rng.random(n) < 0.1, 99, truth), np.zeros(n, int)):
        assert rand_score(truth, pred) == sk_rand_score(truth, pred)
        assert adjusted_rand_score(truth, pred) == sk_adjusted_rand_score(truth, pred)
        assert adjusted_rand_score(pred, truth) == sk_adjusted_rand_score(pred, truth)


def test_space_metrics_scores_only_points_with_a_true_space():
    out = space_metrics([0, 0, 1, 1, -1], [5, 5, 7, 9, 7], gt_storey=[0, 0, 0, 0, 0], storey=[0, 0, 0, 0, 0])
    assert out["n_scored"] == 4 and out["n_spaces"] == 3 and out["n_spaces_truth"] == 2
    assert out["rand_index"] == 10 / 12 and out["adjusted_rand_index"] == 32 / 56
    assert out["storeys"]["0"]["rand_index"] == 10 / 12
