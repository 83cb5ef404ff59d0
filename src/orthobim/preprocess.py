"""Preprocessing (section 3.2): grid subsampling and connected-component noise removal.

Both steps work on integer cell keys computed relative to the table's minimum, so that
georeferenced coordinates (offsets of 10^5..10^6 m) lose nothing: the floating-point
subtraction happens once, in float64, before anything is binned.

The functions take and return point tables (:mod:`orthobim.schema`); every column of a kept
row (ground truth, colour, intensity) travels with it.
"""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import pandas as pd

from orthobim.errors import EmptyInputError, ParamsError, SchemaError
from orthobim.pipeline import positive_length
from orthobim.schema import XYZ
from orthobim.settings import Settings, integer, number

log = logging.getLogger("orthobim.preprocess")

# Integer cell keys are combined into one int64; keep two bits of head room for the
# neighbour offsets added to them.
_MAX_KEY = 2**61

# The 9 "forward" offsets of the 18-neighbourhood (6 faces, 12 edges) of a voxel; the other 9
# are their negatives, and an undirected graph needs only one of each pair.
_FORWARD_18 = np.array(
    [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1)],
    dtype=np.int64,
)
_ALL_27 = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], dtype=np.int64)


@dataclass(frozen=True)
class Subsample(Settings):
    """Settings of the ``subsample`` stage (params group ``subsample``).

    Parameters
    ----------
    cell : float, metres
        Edge of the subsampling grid's cubic cells (Table 14 (1); the paper uses 0.05 m).
    """

    GROUP = "subsample"

    cell: float = number(low=0, low_open=True, unit="m")


@dataclass(frozen=True)
class RemoveNoise(Settings):
    """Settings of the ``remove_noise`` stage (params group ``remove_noise``).

    Parameters
    ----------
    distance : float, metres
        Linking distance of the connected components (Table 14 (2); the paper uses 0.25 m).
    min_points : int, points
        Components at least this large are kept besides the largest (a second wing reached
        through a gap wider than ``distance``).
    min_fraction : float, in [0, 1]
        And so are components at least this fraction of the largest: a room scanned without
        its floor and ceiling falls apart into its walls and furniture, each far smaller than
        ``min_points`` but comparable in size (1: the largest alone, as the paper).
    """

    GROUP = "remove_noise"

    distance: float = number(low=0, low_open=True, unit="m")
    min_points: int = integer(low=1, unit="points")
    min_fraction: float = number(low=0, high=1)


def _columns(points: pd.DataFrame, what: str) -> list[np.ndarray]:
    """The x, y, z columns of a point table as float64 arrays (no copy when already float64),
    checked to be present and finite."""
    missing = [c for c in XYZ if c not in points.columns]
    if missing:
        raise SchemaError(f"{what}: the point table has no column {', '.join(missing)}")
    columns = [points[c].to_numpy(dtype=np.float64) for c in XYZ]
    bad = ~(np.isfinite(columns[0]) & np.isfinite(columns[1]) & np.isfinite(columns[2]))
    if bad.any():
        raise SchemaError(
            f"{what}: {int(bad.sum())} of {len(bad)} points have NaN or infinite coordinates; "
            "drop them when reading the scan"
        )
    return columns


def _cell_indices(columns: list[np.ndarray], cell: float, pad: int = 0) -> tuple[list[np.ndarray], list[int]]:
    """Per-axis integer cell indices ``floor((c - min) / cell) + pad`` and the grid's dimensions.

    Coordinates relative to the minimum are non-negative, so ``astype`` (which truncates)
    floors them; the three axes are binned in two threads because each is a pass over memory.
    """

    def one(c: np.ndarray) -> tuple[np.ndarray, int]:
        k = ((c - c.min()) / cell).astype(np.int64)
        if pad:
            k += pad
        return k, int(k.max()) + 1 + pad

    with ThreadPoolExecutor(max_workers=2) as pool:
        out = list(pool.map(one, columns))
    return [k for k, _ in out], [d for _, d in out]


def _combined_key(idx: list[np.ndarray], dims: list[int], what: str, cell: float) -> np.ndarray:
    """One int64 key per point, x-major, so that sorting by it sorts by (x, y, z) cell."""
    if float(dims[0]) * float(dims[1]) * float(dims[2]) >= _MAX_KEY:
        extent = [(d - 1) * cell for d in dims]
        raise ParamsError(
            f"{what}: the cloud spans {extent[0]:.0f} x {extent[1]:.0f} x {extent[2]:.0f} m, too large for "
            f"a grid of {cell} m; is the unit metres (see datasets.*.unit_scale), or are there far outliers?"
        )
    key = idx[0] * (dims[1] * dims[2])
    key += idx[1] * dims[2]
    key += idx[2]
    return key


def _group_starts(sorted_key: np.ndarray) -> np.ndarray:
    """Index of the first element of every run of equal values in a sorted array."""
    if len(sorted_key) == 0:
        return np.zeros(0, dtype=np.int64)
    change = np.empty(len(sorted_key), dtype=bool)
    change[0] = True
    np.not_equal(sorted_key[1:], sorted_key[:-1], out=change[1:])
    return np.flatnonzero(change)


def _sort_by_cell(columns: list[np.ndarray], cell: float, what: str = "subsample") -> tuple[np.ndarray, np.ndarray]:
    """A stable permutation sorting points by grid cell (x-major), and where each cell starts.

    Points of one cell end up contiguous and in their input order, which is what makes the
    choice among tied points deterministic.
    """
    idx, dims = _cell_indices(columns, cell)
    key = _combined_key(idx, dims, what, cell)
    del idx
    order = np.argsort(key, kind="stable")
    return order, _group_starts(key[order])


def cell_order(xyz: np.ndarray, cell: float) -> np.ndarray:
    """A permutation that sorts points by grid cell (x-major, then y, then z).

    Neighbour searches (open3d's KD-tree, scipy's cKDTree) run two to three times faster on
    points in this order than in scan order, because a point's neighbours then sit close to it
    in memory.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
    cell : float, metres
        Edge of the sorting grid; about the search radius works well.

    Returns
    -------
    order : ndarray of shape (n,), int64
        Stable: points of one cell keep their input order.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    if len(xyz) == 0:
        return np.zeros(0, dtype=np.int64)
    columns = [np.ascontiguousarray(xyz[:, a]) for a in range(3)]
    order, _ = _sort_by_cell(columns, positive_length(cell, "cell"), what="spatial sort")
    return order


def subsample(points: pd.DataFrame, *, settings: Subsample) -> pd.DataFrame:
    """Grid subsampling: keep one real point per occupied cubic cell of edge ``cell``.

    The kept point is the measured point nearest the barycentre of the cell's points (where a
    voxel filter would put its averaged point), so coordinates stay real measurements and all
    other columns (ground truth, colour, intensity) are those of a real return. Ties (distances
    within ``(cell / 1000)^2`` of the smallest) go to the point that comes first in the input,
    so the result is deterministic and does not depend on a georeferencing offset.

    Parameters
    ----------
    points : DataFrame with float64 columns x, y, z (metres) and any others
        The scan; coordinates may carry georeferencing offsets (the grid starts at the table's
        minimum, in float64).
    settings : Subsample
        ``cell``, the edge length of the grid, metres (params ``subsample.cell``).

    Returns
    -------
    DataFrame
        At most one row per occupied cell, every input column kept with its dtype, index
        ``0..m-1``. Rows are sorted by cell (x, then y, then z), which keeps spatial neighbours
        close in memory for the neighbour searches of later steps.

    Raises
    ------
    EmptyInputError
        If ``points`` has no rows.
    ParamsError
        If the cloud is too large for the grid.

    Examples
    --------
    Two points in one 5 cm cell and one in another give two points:

    >>> import pandas as pd
    >>> t = pd.DataFrame({"x": [0.0, 0.01, 0.2], "y": [0.0, 0.0, 0.0], "z": [0.0, 0.0, 0.0]})
    >>> len(subsample(t, settings=Subsample(cell=0.05)))
    2
    """
    cell = settings.cell
    if len(points) == 0:
        raise EmptyInputError("subsample: the scan has no points; check the reader's output")
    columns = _columns(points, "subsample")
    order, starts = _sort_by_cell(columns, cell)
    n = len(order)
    counts = np.diff(np.append(starts, n))
    if len(starts) == n:  # every point alone in its cell: nothing to choose
        keep = order
    else:
        group = np.repeat(np.arange(len(starts), dtype=np.int64), counts)
        d2 = np.zeros(n, dtype=np.float64)
        for column in columns:
            # relative to the minimum so that squares of 10^6 m offsets do not swamp centimetres
            c = column[order]
            c -= c.min()
            mean = np.add.reduceat(c, starts) / counts
            c -= mean[group]
            d2 += c * c
        nearest = np.minimum.reduceat(d2, starts)
        # Distances within a micrometre-scale tolerance of the nearest count as ties: two
        # points in a cell are always equidistant from their midpoint, and the rounding of
        # coordinates at 10^6 m would otherwise decide which one is kept.
        tie = (1e-3 * cell) ** 2
        hits = np.flatnonzero(d2 <= nearest[group] + tie)
        # the sort is stable, so the first hit of each cell is the earliest input row among ties
        first = hits[_group_starts(group[hits])]
        keep = order[first]
    log.debug("subsample: %d points -> %d cells of %.3f m", n, len(keep), cell)
    return points.take(keep).reset_index(drop=True)


def connected_components(xyz: np.ndarray, distance: float) -> np.ndarray:
    """Exact single-linkage connected components: points closer than ``distance`` are linked.

    Two points belong to one component when a chain of points joins them with every step at
    most ``distance`` long (Euclidean, 3D). This is DBSCAN with ``min_points=1``, computed
    without holding every neighbour list in memory:

    1. points are binned into voxels of edge ``distance / 3``; any two points in the same or
       in face- or edge-adjacent voxels are at most ``distance`` apart, so those voxels are
       linked without looking at the points (a sparse graph over voxels, solved by
       ``scipy.sparse.csgraph.connected_components``);
    2. the remaining links can only join points of different components that lie in the same
       or adjacent cells of a coarse grid of edge ``distance``; an exact radius search
       (``open3d.core.nns.NearestNeighborSearch.fixed_radius_search``) from the points of
       every component but the largest, among the points of such mixed cells, finds them all.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
        Coordinates; any offset.
    distance : float, metres
        The linking distance.

    Returns
    -------
    labels : ndarray of shape (n,), int64
        Component of every point, ``0..k-1``, numbered by decreasing size (ties by the first
        point of the component), so ``labels == 0`` is the largest component.

    Examples
    --------
    >>> import numpy as np
    >>> xyz = np.array([[0.0, 0, 0], [0.2, 0, 0], [0.4, 0, 0], [5.0, 0, 0]])
    >>> connected_components(xyz, 0.25).tolist()
    [0, 0, 0, 1]
    """
    # imported here: subsampling and the features, which import this module too, never need it
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as _csgraph_components

    distance = positive_length(distance, "distance")
    xyz = np.asarray(xyz, dtype=np.float64)
    n = len(xyz)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    columns = [np.ascontiguousarray(xyz[:, a]) for a in range(3)]

    # Step 1: fine voxels. The 1e-6 margin keeps 3 * fine strictly below distance whatever the
    # rounding of the binning, so the links of this step are always true links.
    fine = distance / 3.0 * (1.0 - 1e-6)
    idx, dims = _cell_indices(columns, fine, pad=1)
    key = _combined_key(idx, dims, "connected components", fine)
    del idx
    voxel_keys, voxel_of = np.unique(key, return_inverse=True)
    del key
    n_vox = len(voxel_keys)
    strides = np.array([dims[1] * dims[2], dims[2], 1], dtype=np.int64)
    rows, cols = [], []
    for offset in _FORWARD_18 @ strides:
        target = voxel_keys + offset
        pos = np.searchsorted(voxel_keys, target)
        pos[pos == n_vox] = n_vox - 1
        hit = np.flatnonzero(voxel_keys[pos] == target)
        rows.append(hit)
        cols.append(pos[hit])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n_vox, n_vox))
    _, voxel_comp = _csgraph_components(graph, directed=False)
    comp = voxel_comp[voxel_of].astype(np.int64)
    del voxel_of, voxel_comp, graph, rows, cols
    n_comp = int(comp.max()) + 1

    # Step 2: exact links between different components.
    if n_comp > 1:
        extra = _cross_component_links(xyz, columns, comp, n_comp, distance)
        if len(extra):
            graph = coo_matrix(
                (np.ones(len(extra), dtype=np.int8), (extra[:, 0], extra[:, 1])), shape=(n_comp, n_comp)
            )
            _, merged = _csgraph_components(graph, directed=False)
            comp = merged[comp].astype(np.int64)
    return _relabel_by_size(comp)


def _cross_component_links(
    xyz: np.ndarray, columns: list[np.ndarray], comp: np.ndarray, n_comp: int, distance: float
) -> np.ndarray:
    """Pairs ``(a, b)`` of step-1 components that have two points within ``distance``."""
    import open3d as o3d  # imported here: open3d takes a second to load and most callers of
    # this module (subsampling) never need it

    # Two points within `distance` lie in the same or adjacent coarse cells (edge >= distance),
    # so only cells whose 3x3x3 block holds two components can hold a cross link.
    coarse = distance * (1.0 + 1e-6)
    idx, dims = _cell_indices(columns, coarse, pad=1)
    key = _combined_key(idx, dims, "connected components", coarse)
    del idx
    order = np.argsort(key, kind="stable")
    starts = _group_starts(key[order])
    cell_keys = key[order][starts]
    comp_sorted = comp[order]
    cmin = np.minimum.reduceat(comp_sorted, starts)
    cmax = np.maximum.reduceat(comp_sorted, starts)
    block_min, block_max = cmin.copy(), cmax.copy()
    strides = np.array([dims[1] * dims[2], dims[2], 1], dtype=np.int64)
    n_cells = len(cell_keys)
    for offset in _ALL_27 @ strides:
        if offset == 0:
            continue
        target = cell_keys + offset
        pos = np.searchsorted(cell_keys, target)
        pos[pos == n_cells] = n_cells - 1
        hit = cell_keys[pos] == target
        np.minimum(block_min, np.where(hit, cmin[pos], block_min), out=block_min)
        np.maximum(block_max, np.where(hit, cmax[pos], block_max), out=block_max)
    mixed_cell = block_min != block_max
    counts = np.diff(np.append(starts, len(order)))
    in_mixed = np.repeat(mixed_cell, counts)
    candidates = order[in_mixed]
    if len(candidates) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    sizes = np.bincount(comp, minlength=n_comp)
    largest = int(np.argmax(sizes))
    # Links inside the largest component change nothing; every other link has an end outside
    # it, so searching from those ends finds every link.
    queries = candidates[comp[candidates] != largest]
    if len(queries) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    local = xyz[candidates] - xyz[candidates].mean(axis=0)
    where = np.full(len(xyz), -1, dtype=np.int64)
    where[candidates] = np.arange(len(candidates))
    dataset = o3d.core.Tensor(local)
    nns = o3d.core.nns.NearestNeighborSearch(dataset, o3d.core.Dtype.Int64)
    nns.fixed_radius_index(distance)
    # Chunks sized so that a chunk's neighbour lists stay near a few million entries.
    per_point = max(1.0, len(candidates) / max(1, int(mixed_cell.sum())) * 4.2)
    chunk = int(np.clip(4e6 / per_point, 1_000, 200_000))
    cand_comp = comp[candidates]
    links = []
    for s in range(0, len(queries), chunk):
        q = where[queries[s : s + chunk]]
        found, _, splits = nns.fixed_radius_search(dataset[q], distance, sort=False)
        found = found.numpy()
        a = np.repeat(cand_comp[q], np.diff(splits.numpy()))
        b = cand_comp[found]
        cross = a != b
        if cross.any():
            pair = np.unique(np.minimum(a[cross], b[cross]) * n_comp + np.maximum(a[cross], b[cross]))
            links.append(pair)
    if not links:
        return np.zeros((0, 2), dtype=np.int64)
    pair = np.unique(np.concatenate(links))
    return np.column_stack([pair // n_comp, pair % n_comp])


def _relabel_by_size(labels: np.ndarray) -> np.ndarray:
    """Renumber labels ``0..k-1`` by decreasing size, ties by first occurrence."""
    uniq, first, inverse, counts = np.unique(labels, return_index=True, return_inverse=True, return_counts=True)
    rank = np.lexsort((first, -counts))
    new = np.empty(len(uniq), dtype=np.int64)
    new[rank] = np.arange(len(uniq))
    return new[inverse]


def remove_noise(points: pd.DataFrame, *, settings: RemoveNoise) -> tuple[pd.DataFrame, dict]:
    """Connected-component noise removal (the paper's CCS): keep the building, drop small blobs.

    Points are linked when closer than ``distance`` (single linkage, see
    :func:`connected_components`). The largest component is always kept (it is the
    building); any other component is kept only if it has at least ``min_points`` points (a
    second wing reached through a gap wider than ``distance``). Everything else, isolated
    outliers, mixed-pixel returns and far-away trees or cars seen through windows, is dropped.

    Parameters
    ----------
    points : DataFrame with float64 columns x, y, z (metres) and any others
        A (usually subsampled) scan.
    settings : RemoveNoise
        ``distance``, the linking distance (metres); ``min_points`` and ``min_fraction``, the
        size (points, or share of the largest) from which a component other than the largest is
        kept.

    Returns
    -------
    kept : DataFrame
        The kept rows in their input order, all columns, index ``0..m-1``.
    report : dict
        ``n_in``, ``n_out``, ``n_dropped``, ``n_components``, ``kept_sizes`` (sizes of the
        kept components, largest first), ``n_dropped_components``, ``largest_dropped`` (size
        of the biggest dropped component, 0 if none), ``distance`` and ``min_points``.

    Raises
    ------
    EmptyInputError
        If ``points`` is empty.
    """
    distance, min_points, min_fraction = settings.distance, settings.min_points, settings.min_fraction
    if len(points) == 0:
        raise EmptyInputError(
            "remove_noise: the point table has no points; check the subsample stage's input scan"
        )
    labels = connected_components(np.column_stack(_columns(points, "remove_noise")), distance)
    sizes = np.bincount(labels)
    keep_comp = (sizes >= min_points) | (sizes >= min_fraction * sizes[0])
    keep_comp[0] = True  # the largest (labels are ordered by size)
    keep = keep_comp[labels]
    kept = points.loc[keep].reset_index(drop=True)
    dropped_sizes = sizes[~keep_comp]
    report = {
        "n_in": int(len(points)),
        "n_out": int(len(kept)),
        "n_dropped": int(len(points) - len(kept)),
        "n_components": int(len(sizes)),
        "kept_sizes": [int(s) for s in sizes[keep_comp]],
        "n_dropped_components": int(len(dropped_sizes)),
        "largest_dropped": int(dropped_sizes.max()) if len(dropped_sizes) else 0,
        "distance": distance,
        "min_points": min_points,
        "min_fraction": min_fraction,
    }
    return kept, report
