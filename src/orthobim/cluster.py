"""Density clustering: DBSCAN as scikit-learn computes it, without importing scikit-learn.

The space parser and the baseline cluster points with DBSCAN. Importing scikit-learn for it
takes a second (it loads most of scipy.stats), longer than the clustering of a small scan, and
every dataset pays it in every run. :func:`dbscan` gives the labels
``sklearn.cluster.DBSCAN(eps, min_samples).fit_predict(points)`` gives, from a scipy k-d tree:

- a point is a core point when at least ``min_samples`` points, itself included, lie within
  ``eps`` of it (Euclidean, ``<=``, on squared distances, as scikit-learn's k-d tree compares);
- clusters are the connected components of the core points (two within ``eps`` are joined),
  numbered in the order of their first point, as scikit-learn's loop over the points finds them;
- a point that is not core takes the lowest-numbered cluster with a core point within ``eps``
  (the first to reach it), else ``-1`` (noise).

Below 12 points scikit-learn measures distances another way (brute force, through dot
products, where rounding can differ at exactly ``eps``), so there it is asked itself.
"""

from __future__ import annotations

import numpy as np

#: scikit-learn's DBSCAN uses a k-d tree from this many points on (its NearestNeighbors of 5
#: neighbours goes brute force while 5 >= n // 2).
KD_TREE_FROM = 12


def dbscan(points, eps: float, min_samples: int) -> np.ndarray:
    """DBSCAN labels of ``points``: ``0..k-1`` by cluster, ``-1`` for noise.

    Parameters
    ----------
    points : array of shape (n, d), metres
        The points (float64; any dimension).
    eps : float, metres
        The neighbourhood radius.
    min_samples : int
        Points within ``eps`` (itself included) that make a point a core point.

    Returns
    -------
    labels : ndarray of shape (n,), intp
        As ``sklearn.cluster.DBSCAN(eps=eps, min_samples=min_samples).fit_predict(points)``.

    Examples
    --------
    >>> dbscan([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [5.0, 5.0]], eps=0.15, min_samples=2).tolist()
    [0, 0, 0, -1]
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2:
        raise ValueError(f"points must be of shape (n, d), got {points.shape}")
    n = len(points)
    if n < KD_TREE_FROM:
        from sklearn.cluster import DBSCAN

        return DBSCAN(eps=eps, min_samples=min_samples).fit_predict(points) if n else np.empty(0, dtype=np.intp)

    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(float(eps), output_type="ndarray")  # i < j, distance <= eps
    a, b = pairs[:, 0], pairs[:, 1]
    counts = 1 + np.bincount(a, minlength=n) + np.bincount(b, minlength=n)
    core = counts >= min_samples
    labels = np.full(n, -1, dtype=np.intp)
    core_index = np.flatnonzero(core)
    if not len(core_index):
        return labels

    # clusters: components of the core points, numbered by their lowest point index
    position = np.full(n, -1, dtype=np.intp)
    position[core_index] = np.arange(len(core_index))
    both = core[a] & core[b]
    m = len(core_index)
    graph = coo_matrix((np.ones(int(both.sum()), dtype=np.int8), (position[a[both]], position[b[both]])), shape=(m, m))
    n_comp, comp = connected_components(graph, directed=False)
    first = np.full(n_comp, n, dtype=np.intp)
    np.minimum.at(first, comp, core_index)
    rank = np.empty(n_comp, dtype=np.intp)
    rank[np.argsort(first, kind="stable")] = np.arange(n_comp)
    labels[core_index] = rank[comp]

    # border points: the lowest-numbered cluster with a core point within eps
    one = core[a] != core[b]
    border = np.where(core[a[one]], b[one], a[one])
    nearby = labels[np.where(core[a[one]], a[one], b[one])]
    best = np.full(n, n, dtype=np.intp)
    np.minimum.at(best, border, nearby)
    reached = ~core & (best < n)
    labels[reached] = best[reached]
    return labels
