"""orthobim.cluster.dbscan: scikit-learn's DBSCAN labels, from a scipy k-d tree."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.cluster import DBSCAN

from orthobim.cluster import KD_TREE_FROM, dbscan


def _line(xs, y=0.0):
    return [[float(x), y] for x in xs]


def test_a_border_point_between_two_clusters_takes_the_first_numbered():
    # cluster 0 from x = 0 (its first point), cluster 1 from x = 10; the point at 5 is within
    # eps of a core point of each but core itself only with 3 neighbours of min_samples 4
    left = _line(np.arange(0, 4.5, 0.5))  # 0 .. 4, cores
    right = _line(np.arange(6, 10.5, 0.5))  # 6 .. 10
    points = np.array(right[::-1] + [[5.0, 0.0]] + left)  # the right cluster's points come first
    labels = dbscan(points, eps=1.0, min_samples=4)
    assert labels[len(right)] == 0  # the border point: cluster 0 is the right one, found first
    assert set(labels[: len(right)]) == {0} and set(labels[len(right) + 1:]) == {1}
    assert np.array_equal(labels, DBSCAN(eps=1.0, min_samples=4).fit_predict(points))


def test_distance_exactly_eps_joins_and_noise_is_minus_one():
    points = np.array(_line([0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75]) + [[9.0, 9.0]])
    labels = dbscan(points, eps=0.25, min_samples=3)  # 0.25 apart exactly (binary fractions)
    assert labels.tolist() == [0] * 12 + [-1]
    assert dbscan(points, eps=0.2499, min_samples=2).tolist() == [-1] * 13


def test_duplicates_count_as_neighbours_and_every_point_alone_is_noise():
    points = np.zeros((15, 2))
    assert dbscan(points, eps=0.1, min_samples=15).tolist() == [0] * 15
    assert dbscan(points, eps=0.1, min_samples=16).tolist() == [-1] * 15
    spread = np.arange(20.0)[:, None] * [1.0, 0.0]
    assert dbscan(spread, eps=0.5, min_samples=2).tolist() == [-1] * 20
    assert dbscan(spread, eps=0.5, min_samples=1).tolist() == list(range(20))


def test_few_points_and_none():
    assert dbscan(np.empty((0, 2)), eps=1.0, min_samples=2).tolist() == []
    few = np.array(_line(range(KD_TREE_FROM - 1)))
    assert dbscan(few, eps=1.0, min_samples=3).tolist() == [0] * (KD_TREE_FROM - 1)
    with pytest.raises(ValueError, match="shape"):
        dbscan(np.zeros(5), eps=1.0, min_samples=2)


@pytest.mark.parametrize("seed", range(6))
def test_the_same_labels_as_scikit_learn(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        n, dim = int(rng.integers(0, 2500)), int(rng.integers(1, 4))
        points = rng.random((n, dim)) * rng.choice([0.5, 3.0, 20.0])
        if rng.random() < 0.4:  # on a grid: many pairs at exactly a grid step, and duplicates
            points = np.round(points * 10) / 10
        eps, min_samples = float(rng.choice([0.05, 0.1, 0.2, 0.35])), int(rng.integers(1, 15))
        expected = DBSCAN(eps=eps, min_samples=min_samples).fit_predict(points)
        assert np.array_equal(dbscan(points, eps=eps, min_samples=min_samples), expected)
