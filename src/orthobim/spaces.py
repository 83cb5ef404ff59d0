"""3D space parsing (the paper's section 3.3.2, Algorithm 1) and the room adjacency graph.

Per storey: ceiling points closer than ``ceiling_wall_distance`` to a wall point are removed,
which cuts the ceiling into one patch per room along the walls; DBSCAN groups the remaining
ceiling points in XY; clusters of at most ``min_points`` points are dropped; every point of the
storey then takes the space of its nearest clustered ceiling point in XY. Wall points also
record the second-nearest space, since a wall between two rooms belongs to both.

Two knowledge-based repairs keep the result a set of rooms rather than of ceiling patches:
a ceiling split by a hole in the scan (no wall under the gap) is merged back, and a space left
with too few points is folded into its neighbour.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import networkx as nx
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree
from sklearn.cluster import DBSCAN

from orthobim.errors import EmptyInputError
from orthobim.schema import PointClass

log = logging.getLogger("orthobim.parse_spaces")


def ceiling_away_from_walls(ceiling_xyz: np.ndarray, wall_xyz: np.ndarray, distance: float) -> np.ndarray:
    """Mask of ceiling points at least ``distance`` (metres, 3D) from every wall point.

    Parameters
    ----------
    ceiling_xyz, wall_xyz : ndarray of shape (n, 3) and (m, 3), metres
    distance : float

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    if len(wall_xyz) == 0:
        return np.ones(len(ceiling_xyz), dtype=bool)
    d, _ = cKDTree(wall_xyz).query(ceiling_xyz, k=1, distance_upper_bound=distance, workers=-1)
    return ~np.isfinite(d)


def thin_xy(xy: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """One representative per occupied ``cell`` in XY; returns (kept indices, cell of every point).

    DBSCAN's memory grows with the number of neighbours within eps; clustering one point per
    cell of eps/3 gives the same clusters as the full cloud at a fraction of the cost.
    """
    keys = np.floor((xy - xy.min(axis=0)) / cell).astype(np.int64)
    flat = keys[:, 0] * (int(keys[:, 1].max()) + 1) + keys[:, 1]
    _, first, inverse = np.unique(flat, return_index=True, return_inverse=True)
    return first, inverse


def cluster_ceiling(ceiling_xy: np.ndarray, eps: float, min_samples: int, min_points: int) -> np.ndarray:
    """DBSCAN of ceiling points in XY; labels ``0..k-1`` by decreasing size, ``-1`` for noise.

    Clusters of at most ``min_points`` points (counted on the full cloud) become noise, as in
    Algorithm 1.
    """
    if len(ceiling_xy) == 0:
        return np.empty(0, dtype=np.int64)
    kept, inverse = thin_xy(ceiling_xy, eps / 3.0)
    reps = DBSCAN(eps=eps, min_samples=min_samples).fit_predict(ceiling_xy[kept])
    labels = reps[inverse]
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    big = ids[counts > min_points]
    # stable ids: by decreasing size, ties by the cluster's lowest point index
    order = sorted(big, key=lambda c: (-counts[np.searchsorted(ids, c)], int(np.argmax(labels == c))))
    remap = np.full(int(labels.max()) + 2 if len(labels) else 1, -1, dtype=np.int64)
    for new, old in enumerate(order):
        remap[old] = new
    return np.where(labels >= 0, remap[labels], -1)


def merge_split_ceilings(
    ceiling_xy: np.ndarray, labels: np.ndarray, wall_xy: np.ndarray, gap: float, wall_width: float
) -> np.ndarray:
    """Merge ceiling clusters that face each other across a gap with no wall under it.

    A hole in the scanned ceiling (a lamp, a skylight, an occluded patch) can cut one room's
    ceiling in two; a wall between two rooms leaves wall points in the gap. Two clusters whose
    closest points are less than ``gap`` apart are merged when no wall point lies within
    ``wall_width`` of the segment joining those points.
    """
    n = int(labels.max()) + 1 if len(labels) and labels.max() >= 0 else 0
    if n < 2:
        return labels
    wall_tree = cKDTree(wall_xy) if len(wall_xy) else None
    trees = [cKDTree(ceiling_xy[labels == c]) for c in range(n)]
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a in range(n):
        pts_a = ceiling_xy[labels == a]
        for b in range(a + 1, n):
            d, j = trees[b].query(pts_a, k=1, distance_upper_bound=gap)
            if not np.isfinite(d).any():
                continue
            i = int(np.argmin(d))
            p, q = pts_a[i], trees[b].data[j[i]]
            samples = p + np.linspace(0.0, 1.0, max(int(np.ceil(d[i] / (wall_width / 2))), 2))[:, None] * (q - p)
            blocked = wall_tree is not None and np.isfinite(
                wall_tree.query(samples, k=1, distance_upper_bound=wall_width)[0]
            ).any()
            if not blocked:
                parent[find(b)] = find(a)
    roots = np.array([find(i) for i in range(n)])
    _, new = np.unique(roots, return_inverse=True)
    return np.where(labels >= 0, new[np.maximum(labels, 0)], -1)


def nearest_spaces(xy: np.ndarray, ceiling_xy: np.ndarray, labels: np.ndarray, n_spaces: int):
    """For every point, the nearest and second-nearest space by XY distance to their ceilings.

    Returns
    -------
    first, second : ndarray of int, shape (n,)
        Space labels; ``second`` is -1 where there is only one space.
    d_first, d_second : ndarray of float, shape (n,), metres
    """
    dist = np.full((len(xy), max(n_spaces, 1)), np.inf)
    for c in range(n_spaces):
        dist[:, c] = cKDTree(ceiling_xy[labels == c]).query(xy, k=1, workers=-1)[0]
    order = np.argsort(dist, axis=1, kind="stable")
    first = order[:, 0]
    d_first = dist[np.arange(len(xy)), first]
    if n_spaces > 1:
        second = order[:, 1]
        d_second = dist[np.arange(len(xy)), second]
    else:
        second = np.full(len(xy), -1)
        d_second = np.full(len(xy), np.inf)
    return first, second, d_first, d_second


def parse_storey(
    points: pd.DataFrame,
    ceiling_wall_distance: float,
    dbscan_eps: float,
    dbscan_min_samples: int,
    min_points: int,
    hole_gap: float,
    wall_min_verticality: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 1 on one storey's points (columns x, y, z, class, and nz if known).

    Returns
    -------
    space, space2 : ndarray of int, shape (n,)
        Local space labels ``0..k-1`` (``space2`` -1 except for wall points between spaces).
    d_second : ndarray of float, shape (n,)
        XY distance of each point to its second space's ceiling, metres.
    """
    cls = points["class"].to_numpy()
    xyz = points[["x", "y", "z"]].to_numpy()
    is_ceiling = cls == PointClass.CEILING
    is_wall = cls == PointClass.WALL
    # only wall points on a vertical surface cut the ceiling: a few ceiling points the
    # classifier called wall (near a corner, where the sphere takes in both) would each punch
    # a 0.35 m hole into it, and enough of them break a room's ceiling apart
    if "nz" in points and wall_min_verticality > 0:
        cutting = is_wall & ((1.0 - np.abs(points["nz"].to_numpy())) >= wall_min_verticality)
    else:
        cutting = is_wall
    ceiling = xyz[is_ceiling]
    keep = ceiling_away_from_walls(ceiling, xyz[cutting], ceiling_wall_distance)
    core = ceiling[keep, :2]
    labels = cluster_ceiling(core, dbscan_eps, dbscan_min_samples, min_points)
    labels = merge_split_ceilings(core, labels, xyz[cutting, :2], hole_gap, ceiling_wall_distance / 2)
    clustered = labels >= 0
    core, labels = core[clustered], labels[clustered]
    n_spaces = int(labels.max()) + 1 if len(labels) else 0
    if n_spaces == 0:
        raise EmptyInputError(
            f"no ceiling patch of more than {min_points} points is left after removing ceiling points "
            f"within {ceiling_wall_distance} m of walls: does the scan have a ceiling, and is the unit metres?"
        )
    first, second, _, d_second = nearest_spaces(xyz[:, :2], core, labels, n_spaces)
    space2 = np.where(is_wall, second, -1)
    return first, space2, d_second


def parse_spaces(
    points: pd.DataFrame,
    ceiling_wall_distance: float,
    dbscan_eps: float,
    dbscan_min_samples: int,
    min_points: int,
    hole_gap: float,
    adjacency_distance: float,
    wall_min_verticality: float = 0.0,
) -> tuple[pd.DataFrame, nx.Graph]:
    """Label every point with its space and build the room adjacency graph.

    Parameters
    ----------
    points : DataFrame
        Columns x, y, z (metres), ``class`` (predicted codes) and ``storey``.
    ceiling_wall_distance : float
        Ceiling points closer than this to a wall point are removed before clustering (0.35 m).
    dbscan_eps : float
        DBSCAN neighbourhood radius in XY (0.35 m).
    dbscan_min_samples : int
        DBSCAN core-point neighbour count.
    min_points : int
        Clusters of at most this many ceiling points are dropped.
    hole_gap : float
        Ceiling clusters closer than this with no wall between them are one space.
    adjacency_distance : float
        Spaces whose points come within this distance are adjacent (1 m).
    wall_min_verticality : float
        Only wall points at least this vertical (``1 - |nz|``) cut the ceiling; 0 takes all,
        as Algorithm 1 does.

    Returns
    -------
    points : DataFrame
        The input with ``space`` (globally unique ids, storey by storey) and ``space2`` (the
        second space of a wall point between two spaces, else -1).
    graph : networkx.Graph
        Nodes are space ids with storey, n_points, area (m²), floor and ceiling (z, metres);
        edges join adjacent spaces with their distance and the number of wall points between.
    """
    for column in ("class", "storey"):
        if column not in points:
            raise EmptyInputError(f"space parsing needs a '{column}' column: run classify_points first")
    out = points.copy()
    out["space"] = np.int32(-1)
    out["space2"] = np.int32(-1)
    graph = nx.Graph()
    next_id = 0
    storeys = sorted(int(s) for s in np.unique(out["storey"]) if s >= 0)
    if not storeys:
        raise EmptyInputError("no point has a storey: run separate_levels first")
    for storey in storeys:
        index = np.flatnonzero(out["storey"].to_numpy() == storey)
        part = out.iloc[index]
        if not (part["class"].to_numpy() == PointClass.CEILING).any():
            raise EmptyInputError(
                f"storey {storey} has no ceiling points, so its rooms cannot be told apart: "
                "space parsing needs the ceiling in the scan"
            )
        local, local2, d_second = parse_storey(
            part, ceiling_wall_distance, dbscan_eps, dbscan_min_samples, min_points, hole_gap, wall_min_verticality
        )
        ids = next_id + local
        ids2 = np.where(local2 >= 0, next_id + local2, -1)
        # a wall point's second space counts only if that space's ceiling is near (a shared wall)
        ids2 = np.where(d_second <= adjacency_distance, ids2, -1)
        out.iloc[index, out.columns.get_loc("space")] = ids.astype(np.int32)
        out.iloc[index, out.columns.get_loc("space2")] = ids2.astype(np.int32)
        n_local = int(local.max()) + 1
        _add_storey_to_graph(graph, out.iloc[index], storey, range(next_id, next_id + n_local), adjacency_distance)
        log.info("storey %d: %d spaces from %d points", storey, n_local, len(index))
        next_id += n_local
    return out, graph


def _occupied_area(xy: np.ndarray, cell: float) -> float:
    if len(xy) == 0:
        return 0.0
    keys = np.unique(np.floor(xy / cell).astype(np.int64), axis=0)
    return float(len(keys)) * cell * cell


def _add_storey_to_graph(graph: nx.Graph, part: pd.DataFrame, storey: int, ids, distance: float) -> None:
    xyz = part[["x", "y", "z"]].to_numpy()
    space = part["space"].to_numpy()
    space2 = part["space2"].to_numpy()
    cls = part["class"].to_numpy()
    trees = {}
    for s in ids:
        mine = space == s
        floor_z = xyz[mine & (cls == PointClass.FLOOR), 2]
        ceiling_z = xyz[mine & (cls == PointClass.CEILING), 2]
        graph.add_node(
            int(s),
            storey=int(storey),
            n_points=int(mine.sum()),
            area=round(_occupied_area(xyz[mine & (cls != PointClass.WALL), :2], distance / 4), 3),
            floor=float(np.median(floor_z)) if len(floor_z) else None,
            ceiling=float(np.median(ceiling_z)) if len(ceiling_z) else None,
        )
        kept, _ = thin_xy(xyz[mine, :2], distance / 10) if mine.any() else (np.empty(0, int), None)
        trees[s] = cKDTree(xyz[mine][kept, :2]) if mine.any() else None
    ids = list(ids)
    for i, a in enumerate(ids):
        for b in ids[i + 1 :]:
            if trees[a] is None or trees[b] is None:
                continue
            d, _ = trees[b].query(trees[a].data, k=1, distance_upper_bound=distance)
            if not np.isfinite(d).any():
                continue
            between = int((((space == a) & (space2 == b)) | ((space == b) & (space2 == a))).sum())
            graph.add_edge(int(a), int(b), distance=round(float(d[np.isfinite(d)].min()), 3), wall_points=between)


def graph_to_json(graph: nx.Graph) -> dict:
    """The adjacency graph in networkx's node-link form (``nx.node_link_graph(data, edges="edges")``)."""
    return nx.node_link_data(graph, edges="edges")


def graph_from_json(data: Mapping) -> nx.Graph:
    """Read back :func:`graph_to_json`'s output."""
    return nx.node_link_graph(dict(data), edges="edges")
