"""3D space parsing (the paper's section 3.3.2, Algorithm 1) and the room adjacency graph.

Per storey: ceiling points closer than ``ceiling_wall_distance`` to a wall point are removed,
which cuts the ceiling into one patch per room along the walls; DBSCAN groups the remaining
ceiling points in XY; clusters of at most ``min_points`` points are dropped; every point of the
storey then takes the space of its nearest clustered ceiling point in XY. Wall points also
record the second-nearest space, since a wall between two rooms belongs to both.

Two knowledge-based repairs keep the result a set of rooms rather than of ceiling patches:
a ceiling split by a hole in the scan (no wall under the gap) is merged back, and a space left
with too few points is folded into its neighbour.

Algorithm 1 needs the ceiling. Scans often lack it, wholly or in part (mobile scanners,
exports cropped to a band of the walls), so each storey first measures how much of its
scanned area the ceiling covers (:func:`ceiling_cover`). A storey the ceiling covers is
parsed as above. Elsewhere the free space between the walls is cut at its doorways into one
core per room (:func:`free_space_seeds`); cores with no ceiling cluster in them are rooms the
ceiling missed and become seeds of their own (:func:`combine_seeds`), or every core is a seed
where there is no ceiling to speak of; labels then spread within the walls as before.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial

import networkx as nx
import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from orthobim.cluster import dbscan
from orthobim.errors import EmptyInputError
from orthobim.parallel import Parallel, map_parts
from orthobim.schema import PointClass
from orthobim.settings import Settings, group, integer, number

log = logging.getLogger("orthobim.parse_spaces")


@dataclass(frozen=True)
class ParseSpaces(Settings):
    """Settings of the ``parse_spaces`` stage (params group ``parse_spaces``).

    Parameters
    ----------
    ceiling_wall_distance : float, metres
        Ceiling points closer than this to a wall point are removed before clustering
        (Table 14 (6): 0.35 m).
    dbscan_eps : float, metres
        DBSCAN neighbourhood radius in XY (Table 14 (7): 0.35 m).
    dbscan_min_samples : int, points
        DBSCAN core-point neighbour count.
    min_points : int, points
        Clusters of at most this many ceiling points are dropped.
    hole_gap : float, metres
        Ceiling patches this close with no wall between them are one space.
    wall_min_verticality : float, in [0, 1]
        Only wall points this vertical (``1 - |nz|``) cut the ceiling (0: all, as Algorithm 1).
    label_cell : float, metres
        Labels spread from the ceiling patches on this grid, never across a wall (0: nearest
        patch, as Algorithm 1).
    barrier_min_points : int, points
        A cell holding this many wall points is a wall.
    barrier_close : float, metres
        Gaps up to this wide in a wall's dotted line (far from the scanner) are closed.
    nearest_radius : float, metres
        Points this close (XY) to a ceiling patch take its space directly.
    wall_min_neighbours : int, points
        A wall point cuts the ceiling only amid this many wall points (stray returns do not;
        1: all).
    face_probe : float, metres
        A wall point takes the space its face fronts, looked up this far along its normal
        (0: nearest patch).
    face_depth : float, metres
        And only a space this deep in front of the face counts (rooms are; the ground outside
        a door is not).
    cover_cell : float, metres
        The ceiling's cover of a storey's scanned area is measured on this grid.
    full_cover : float, in [0, 1]
        A storey whose ceiling covers this fraction of it takes its spaces from the ceiling
        alone (Algorithm 1); below, also from the free space between walls (needs label_cell).
    min_cover : float, in [0, 1]
        Below this cover the ceiling is ignored and the free space alone gives the spaces.
    free_close : float, metres
        Gaps up to this wide in the scanned free space (a far floor's rings) are closed.
    door_radius : float, metres
        The free space is cut at passages narrower than twice this (doorways) into room cores.
    min_seed_area : float, m²
        Free-space cores smaller than this are not rooms.
    partition_gap : float, metres
        A glass partition, of which a scanner sees the mullions, is a run of posts from a wall
        to a wall, each at most this far from the next (:func:`glazed_partitions`; 0: none).
        Its panes are laid on the ``label_cell`` grid, so it needs ``label_cell``.
    post_size : float, metres
        A post is a piece of wall no larger than this in plan, with no wall this near across
        its line,
    post_height : float, in [0, 1]
        reaching over this fraction of the storey's wall height (a mullion; furniture called
        wall does not).
    adjacency_distance : float, metres
        Spaces whose points come this close are adjacent (Table 14 (8): 1 m).
    parallel : Parallel
        Where the storeys are parsed (params group ``parallel``, :mod:`orthobim.parallel`): in
        the process or on a Dask cluster, with the same result.
    """

    GROUP = "parse_spaces"

    ceiling_wall_distance: float = number(low=0, unit="m")
    dbscan_eps: float = number(low=0, low_open=True, unit="m")
    dbscan_min_samples: int = integer(low=1, unit="points")
    min_points: int = integer(low=0, unit="points")
    hole_gap: float = number(low=0, unit="m")
    wall_min_verticality: float = number(low=0, high=1)
    label_cell: float = number(low=0, unit="m")
    barrier_min_points: int = integer(low=1, unit="points")
    barrier_close: float = number(low=0, unit="m")
    nearest_radius: float = number(low=0, unit="m")
    wall_min_neighbours: int = integer(low=1, unit="points")
    face_probe: float = number(low=0, unit="m")
    face_depth: float = number(low=0, unit="m")
    cover_cell: float = number(low=0, low_open=True, unit="m")
    full_cover: float = number(low=0, high=1)
    min_cover: float = number(low=0, high=1)
    free_close: float = number(low=0, unit="m")
    door_radius: float = number(low=0, low_open=True, unit="m")
    min_seed_area: float = number(low=0, unit="m2")
    partition_gap: float = number(low=0, unit="m")
    post_size: float = number(low=0, low_open=True, unit="m")
    post_height: float = number(low=0, high=1)
    adjacency_distance: float = number(low=0, low_open=True, unit="m")
    parallel: Parallel = group(Parallel, param="parallel")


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
    reps = dbscan(ceiling_xy[kept], eps=eps, min_samples=min_samples)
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
    members = [ceiling_xy[labels == c] for c in range(n)]
    trees = [cKDTree(m) for m in members]
    # clusters whose bounding boxes lie more than gap apart have no points within gap: on a
    # floor of many rooms most pairs are such, and their queries were most of the work
    low = np.array([m.min(axis=0) if len(m) else (np.inf, np.inf) for m in members])  # an empty one is near none
    high = np.array([m.max(axis=0) if len(m) else (-np.inf, -np.inf) for m in members])
    pairs = []
    for a in range(n):
        pts_a = members[a]
        box_gap = np.maximum(0.0, np.maximum(low - high[a], low[a] - high))
        near = np.hypot(box_gap[:, 0], box_gap[:, 1]) <= gap
        for b in range(a + 1, n):
            if not near[b]:
                continue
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
                pairs.append((a, b))
    # clusters linked by chains of such pairs are one space, numbered in the order of their
    # lowest (largest: see cluster_ceiling) cluster
    a, b = np.array(pairs, dtype=np.int64).reshape(-1, 2).T
    _, new = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)), directed=False)
    return np.where(labels >= 0, new[np.maximum(labels, 0)], -1)


#: Neighbours asked of the one tree of every space's seeds: enough to see past ties.
_TIES = 4


def nearest_spaces(xy: np.ndarray, ceiling_xy: np.ndarray, labels: np.ndarray, n_spaces: int, *,
                   second_for: np.ndarray | None = None, second_within: float = np.inf):
    """For every point, the nearest and second-nearest space by XY distance to their ceilings.

    Ties go to the lower space label. The nearest comes from one k-d tree of every space's
    points (the nearest point's space); the second, for the points ``second_for`` names, from
    each space's own tree, asked only of the points its bounding box lies within
    ``second_within`` of: a floor of 144 rooms asked every room's tree of every point before.

    Parameters
    ----------
    xy : ndarray of shape (n, 2)
    ceiling_xy, labels : ndarray of shape (m, 2) and (m,)
        The spaces' points and their labels (``0..n_spaces-1``; others are not a space).
    n_spaces : int
    second_for : ndarray of bool, shape (n,), optional
        The points whose second space is wanted (default: all); the others get -1 and inf.
    second_within : float, metres
        A second space farther than this is not looked for: -1 and inf.

    Returns
    -------
    first, second : ndarray of int, shape (n,)
        Space labels; ``second`` is -1 where there is only one space (or none near enough).
    d_first, d_second : ndarray of float, shape (n,), metres
    """
    xy = np.asarray(xy, dtype=np.float64)
    n = len(xy)
    first, second = np.zeros(n, dtype=np.intp), np.full(n, -1, dtype=np.intp)
    d_first, d_second = np.full(n, np.inf), np.full(n, np.inf)
    ours = (labels >= 0) & (labels < n_spaces)
    if n == 0 or not ours.any():
        return first, second, d_first, d_second
    points, point_labels = ceiling_xy[ours], np.asarray(labels)[ours].astype(np.intp)
    k = min(_TIES, len(points))
    d, i = cKDTree(points).query(xy, k=k, workers=-1)
    d, i = d.reshape(n, k), i.reshape(n, k)
    near = point_labels[i]
    # the lowest label among the neighbours as near as the nearest
    tied = d == d[:, :1]
    first = np.where(tied, near, np.iinfo(np.intp).max).min(axis=1)
    d_first = d[:, 0].copy()
    unsure = tied[:, -1] & (k < len(points))  # every neighbour asked ties: more may, beyond them
    members = [points[point_labels == c] for c in range(n_spaces)]
    if unsure.any():
        rows = np.flatnonzero(unsure)
        best = np.full(len(rows), np.inf)
        for c, m in enumerate(members):
            if len(m):
                dc = cKDTree(m).query(xy[rows], k=1, workers=-1)[0]
                better = dc < best
                first[rows[better]], best[better] = c, dc[better]
    wanted = np.arange(n) if second_for is None else np.flatnonzero(second_for)
    bound = np.nextafter(second_within, np.inf) if np.isfinite(second_within) else np.inf
    by_x = wanted[np.argsort(xy[wanted, 0], kind="stable")]
    xs = xy[by_x, 0]
    for c, m in enumerate(members):
        if not len(m):
            continue
        low, high = m.min(axis=0), m.max(axis=0)
        # the points in the strip of x the box reaches, then those its box lies within reach of
        strip = by_x[np.searchsorted(xs, low[0] - second_within, "left"):np.searchsorted(xs, high[0] + second_within, "right")]
        gap = np.maximum(0.0, np.maximum(low - xy[strip], xy[strip] - high))
        rows = strip[(first[strip] != c) & (np.hypot(gap[:, 0], gap[:, 1]) <= second_within)]
        if not len(rows):
            continue
        dc = cKDTree(m).query(xy[rows], k=1, distance_upper_bound=bound, workers=-1)[0]
        # spaces come in label order: a tie keeps the label already held
        better = (dc <= second_within) & ((dc < d_second[rows]) | (second[rows] < 0))
        second[rows[better]], d_second[rows[better]] = c, dc[better]
    return first, second, d_first, d_second


def wall_cells(
    barrier_xy: np.ndarray, index, shape, cell: float, barrier_min_points: int, barrier_close: float
) -> np.ndarray:
    """The wall cells of a grid in XY: those holding ``barrier_min_points`` wall points or more.

    ``index(xy)`` maps points (metres) to integer cells of a grid of ``shape`` cells of
    ``cell`` metres; gaps up to ``barrier_close`` metres in a wall's dotted line are closed.

    Returns
    -------
    ndarray of bool, shape ``shape``
    """
    from scipy import ndimage

    blocked = np.zeros(shape, dtype=np.int64)
    if len(barrier_xy):
        b = index(barrier_xy)
        np.add.at(blocked, (b[:, 0], b[:, 1]), 1)
    wall = blocked >= barrier_min_points
    if barrier_close > 0:
        k = 2 * int(round(barrier_close / (2 * cell))) + 1
        wall = ndimage.binary_closing(np.pad(wall, k), np.ones((k, k), dtype=bool))[k:-k, k:-k]
    return wall


def _z_range(ij: np.ndarray, z: np.ndarray, shape: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest ``z`` in each cell ``ij`` of a grid of ``shape`` (inf, -inf where none)."""
    low, high = np.full(shape, np.inf), np.full(shape, -np.inf)
    np.minimum.at(low, (ij[:, 0], ij[:, 1]), z)
    np.maximum.at(high, (ij[:, 0], ij[:, 1]), z)
    return low, high


def glass_posts(
    local_xy: np.ndarray, z: np.ndarray, *, cell: float, min_points: int, post_size: float, post_height: float,
    clutter_local: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The posts of :func:`glazed_partitions` on a grid of ``cell`` metres from the origin.

    ``local_xy`` are wall points in the Manhattan frame (non-negative), ``z`` their heights. A
    cell holding ``min_points`` points is occupied; its 8-connected groups larger than
    ``post_size`` in plan are walls. A post is a smaller group whose points reach over
    ``post_height`` of the storey's wall height (furniture called wall does not), with no wall
    within ``post_size`` across its line on either side (a door's jamb has the wall's other face
    beside it), and the cells of walls and tall pieces beside it across its line, gaps of two
    cells bridged, spanning no more than ``post_size``: a mullion seen from both sides is two
    posts side by side, a wall's face seen in short pieces runs on (a chair called wall beside a
    mullion is neither).

    Furniture stands against a partition's glass. A large group whose cells reaching the top
    (over ``post_height`` of the wall height) form only groups of a post's size is low furniture
    called wall touching posts: those groups are its posts' candidates, the rest is passed over.
    And where ``clutter_local`` (x, y, z of the clutter points, in the same frame) stands against
    a post from lower than its lowest point, reaching up to within the reach the rule forgives,
    the post is taken down behind it to its foot: a bookcase hides a mullion's foot.

    Returns
    -------
    posts : ndarray of bool, shape (2, nx, ny)
        The posts' cells of lines along x (``posts[0]``) and along y (``posts[1]``).
    occupied, walls : ndarray of bool, shape (nx, ny)
    """
    from scipy import ndimage

    ij = np.floor(local_xy / cell).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 1)
    count = np.zeros(shape, dtype=np.int64)
    np.add.at(count, (ij[:, 0], ij[:, 1]), 1)
    z_low, z_high = _z_range(ij, z, shape)
    occupied = count >= min_points
    bottom, top = np.quantile(z, [0.02, 0.98])
    need = post_height * (top - bottom)
    eight = np.ones((3, 3), dtype=bool)
    parts, n_parts = ndimage.label(occupied, structure=eight)

    def extent(labels: np.ndarray) -> np.ndarray:
        return np.array([max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start)
                         for sl in ndimage.find_objects(labels)], dtype=np.int64)

    size = extent(parts)

    # low furniture called wall touching posts: a large piece whose cells reaching the top
    # form only pieces of a post's size gives those pieces as its own
    high_cells = occupied & (z_high >= bottom + need)
    high_parts, n_high = ndimage.label(high_cells, structure=eight)
    if n_high:
        high_ids = np.arange(1, n_high + 1)
        owner = ndimage.maximum(parts, high_parts, high_ids).astype(np.int64)
        has_high, has_large_high = np.zeros(n_parts + 1, dtype=bool), np.zeros(n_parts + 1, dtype=bool)
        has_high[owner] = True
        has_large_high[owner[extent(high_parts) * cell > post_size]] = True
        split = (np.r_[0, size] * cell > post_size) & has_high & ~has_large_high
        split_cells = split[parts]
        if split_cells.any():
            sub, _ = ndimage.label(split_cells & high_cells, structure=eight)
            pieces = np.where(split_cells, 0, parts)
            pieces[sub > 0] = sub[sub > 0] + n_parts
            kept = np.unique(pieces[pieces > 0])
            lut = np.zeros(pieces.max() + 1, dtype=np.int64)
            lut[kept] = np.arange(1, len(kept) + 1)
            parts, n_parts = lut[pieces], len(kept)
            size = extent(parts)
    ids = np.arange(1, n_parts + 1)
    slices = ndimage.find_objects(parts)
    foot = ndimage.minimum(z_low, parts, ids) if n_parts else np.empty(0)
    crown = ndimage.maximum(z_high, parts, ids) if n_parts else np.empty(0)
    large = size * cell > post_size
    if clutter_local is not None and len(clutter_local) and n_parts:
        # what stands against a post from lower down hides its foot
        c_ij = np.floor(clutter_local[:, :2] / cell).astype(np.int64)
        inside = ((c_ij >= 0) & (c_ij < np.array(shape))).all(axis=1)
        c_low, c_high = _z_range(c_ij[inside], clutter_local[inside, 2], shape)
        for c in np.flatnonzero(~large & (crown >= bottom + need) & (crown - foot < need)):
            si, sj = slices[c]
            si, sj = slice(max(si.start - 1, 0), si.stop + 1), slice(max(sj.start - 1, 0), sj.stop + 1)
            beside = ndimage.binary_dilation(parts[si, sj] == c + 1, structure=eight)
            against = beside & (c_low[si, sj] < foot[c]) & (c_high[si, sj] >= foot[c] - (top - bottom - need))
            if against.any():
                foot[c] = min(foot[c], c_low[si, sj][against].min())
    high = crown - foot >= need
    tall = np.flatnonzero(~large & high)
    walls = np.r_[False, large][parts]
    # what stands beside a post across its line: walls and tall pieces, not a chair called wall
    standing = np.r_[False, large | high][parts]
    clear = int(np.ceil(post_size / cell))
    integral = np.pad(walls.cumsum(axis=0).cumsum(axis=1), ((1, 0), (1, 0)))

    def walls_in(i0, i1, j0, j1):
        i0, i1 = np.clip([i0, i1], 0, shape[0])
        j0, j1 = np.clip([j0, j1], 0, shape[1])
        return integral[i1, j1] - integral[i0, j1] - integral[i1, j0] + integral[i0, j0]

    def within_depth(across: np.ndarray, start: int, stop: int) -> bool:
        # the occupied cells beside the post across its line, gaps of up to two cells bridged,
        # span no more than a wall's depth: a mullion's two faces do, a wall's face seen in pieces
        # (the pieces of a line crossing the partition's) runs on
        while True:
            before = np.flatnonzero(across[max(start - 3, 0): start])
            after = np.flatnonzero(across[stop: stop + 3])
            if len(before) == 0 and len(after) == 0:
                return True
            if len(before):
                start = max(start - 3, 0) + int(before[0])
            if len(after):
                stop += int(after[-1]) + 1
            if (stop - start) * cell > post_size:
                return False

    posts = np.zeros((2,) + shape, dtype=bool)  # posts of lines along local x, along local y
    for c in tall:
        si, sj = slices[c]
        own = parts[si, sj] == c + 1
        if walls_in(si.start - 1, si.stop + 1, sj.start - clear, sj.stop + clear) == walls_in(
                si.start - 1, si.stop + 1, sj.start, sj.stop) and within_depth(
                standing[si].any(axis=0), sj.start, sj.stop):
            posts[0, si, sj] |= own
        if walls_in(si.start - clear, si.stop + clear, sj.start - 1, sj.stop + 1) == walls_in(
                si.start, si.stop, sj.start - 1, sj.stop + 1) and within_depth(
                standing[:, sj].any(axis=1), si.start, si.stop):
            posts[1, si, sj] |= own
    return posts, occupied, walls


def glazed_partitions(
    wall_xyz: np.ndarray, angle: float, *, cell: float, min_points: int, max_gap: float, post_size: float,
    post_height: float, clutter_xyz: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Points along the panes of glass partitions, where the scan shows only their frames.

    A scanner sees through glass: of a glazed partition it sees the mullions, posts of the
    wall's full height standing every metre or so on one line from wall to wall, and between
    them the rooms on both sides are one free space. On each line of a grid of ``cell`` metres
    in the Manhattan frame (the walls turned by ``-angle`` radians onto x and y), the wall cells
    (``min_points`` or more points) form pieces: walls and posts (:func:`glass_posts`), and lower
    pieces between them (a rail, a chair) that are passed over. A run of posts from a wall to a
    wall, each at most ``max_gap`` metres from the next and one gap wider than ``post_size``, is a
    partition: its gaps are the panes (a wall seen in a mobile scanner's strips has only narrow gaps).
    A corridor's mouth between the collinear walls of the rooms across it has no post, nor has
    a doorway (its lintel closes it anyway); a pipe or a floor lamp standing in a room has no
    wall within ``max_gap`` on both sides and no row of posts to one. ``clutter_xyz``, the
    storey's clutter points, tells where furniture against the glass hides a mullion's foot.

    Returns
    -------
    points : ndarray of shape (m, 2), metres
        Points filling the panes' cells (16 a cell, in the scan's frame), to be taken as wall.
    normals : ndarray of shape (m, 2)
        Each point's pane's normal in plan (unit, in the scan's frame).
    """
    from orthobim.frame import rotate_xy

    if len(wall_xyz) == 0 or max_gap <= 0:
        return np.empty((0, 2)), np.empty((0, 2))
    local = rotate_xy(wall_xyz[:, :2], -angle)
    lo = local.min(axis=0)
    clutter_local = None
    if clutter_xyz is not None and len(clutter_xyz):
        clutter_local = np.column_stack([rotate_xy(clutter_xyz[:, :2], -angle) - lo, clutter_xyz[:, 2]])
    posts, occupied, walls = glass_posts(local - lo, wall_xyz[:, 2], cell=cell, min_points=min_points,
                                         post_size=post_size, post_height=post_height, clutter_local=clutter_local)
    shape = occupied.shape
    panes = np.zeros(shape, dtype=bool)
    across_x = np.zeros(shape, dtype=bool)  # a pane of a line along y, facing x
    for occ, post, wall, fill in ((occupied.T, posts[0].T, walls.T, panes.T), (occupied, posts[1], walls, across_x)):
        # rows of the transposed grid are lines along local x, then rows of the grid along local y
        for r in np.flatnonzero(post.any(axis=1)):
            cols = np.flatnonzero(occ[r])
            cut = np.flatnonzero(np.diff(cols) > 1)
            first = np.r_[0, cut + 1]
            starts, ends = cols[first], cols[np.r_[cut, len(cols) - 1]]
            # the tall pieces, walls and posts (a post may have furniture touching it on the
            # line); lower ones between (a rail, a chair) are passed over
            is_wall = np.add.reduceat(wall[r, cols], first) > 0
            tall = is_wall | (np.add.reduceat(post[r, cols], first) > 0)
            is_wall, starts, ends = is_wall[tall], starts[tall], ends[tall]
            gap = np.r_[0, starts[1:] - ends[:-1] - 1] * cell  # before each piece
            near = np.r_[False, gap[1:] <= max_gap]
            opened = None  # the wall a run of posts started from
            for k in range(len(starts)):
                if not near[k]:
                    opened = k if is_wall[k] else None
                elif is_wall[k]:
                    if opened is not None and k - opened >= 2:
                        # a post standing off both walls of the run (one by a wall is that wall's
                        # end, or something against it), and a pane wider than a post: a wall
                        # seen in a mobile scanner's strips has only narrower gaps
                        inner = ((starts[opened + 1: k] - ends[opened] - 1) * cell > post_size) & (
                            (starts[k] - ends[opened + 1: k] - 1) * cell > post_size)
                        if inner.any() and gap[opened + 1: k + 1].max() > post_size:
                            fill[r, ends[opened] + 1: starts[k]] = True
                    opened = k
    ii, jj = np.nonzero(panes | across_x)
    if len(ii) == 0:
        return np.empty((0, 2)), np.empty((0, 2))
    sub = (np.arange(4) + 0.5) / 4
    du, dv = (g.ravel() for g in np.meshgrid(sub, sub, indexing="ij"))
    points = np.column_stack([
        lo[0] + (ii[:, None] + du[None, :]).ravel() * cell, lo[1] + (jj[:, None] + dv[None, :]).ravel() * cell,
    ])
    facing_x = np.repeat(across_x[ii, jj], len(du))
    normals = np.column_stack([facing_x, ~facing_x]).astype(float)
    return rotate_xy(points, angle), rotate_xy(normals, angle)


def spread_within_walls(
    seeds_xy: np.ndarray,
    seed_labels: np.ndarray,
    barrier_xy: np.ndarray,
    cell: float,
    barrier_min_points: int,
    barrier_close: float = 0.0,
    domain_xy: np.ndarray | None = None,
    domain_reach: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Carry each space's label from its ceiling patch to the whole room, without crossing walls.

    Algorithm 1 labels every point by its nearest clustered ceiling point in XY. Where a
    room's ceiling patch does not reach its far end (the ceiling is seen at grazing incidence
    there, and thins out), the nearest patch can be the neighbour's, on the other side of a
    wall. So labels are spread instead over a grid of ``cell`` in XY, from the patches' cells
    to every cell that can be reached without passing a wall cell (one holding at least
    ``barrier_min_points`` wall points; a door's lintel closes its doorway in plan): each cell
    takes the label of the patch nearest along such a path. Far from the scanner a wall's
    points thin out into a dotted line in plan; gaps up to ``barrier_close`` metres in the
    walls are closed first, so labels do not leak through them. Where ``domain_xy`` is given
    (the storey's floor, ceiling and furniture points), labels spread only over cells within
    ``domain_reach`` of one of them: the scanned inside of the building, and not, through an
    entrance door, the unscanned ground around it.

    Returns
    -------
    cells_xy : ndarray of shape (m, 2)
        Centres of the cells that received a label.
    cell_labels : ndarray of shape (m,)
    label_at : callable
        ``label_at(xy)`` gives the label of the cell each point lies in, -1 for none.
    """
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    everything = np.vstack([seeds_xy, barrier_xy]) if len(barrier_xy) else seeds_xy
    lo = everything.min(axis=0) - cell
    shape = np.floor((everything.max(axis=0) + cell - lo) / cell).astype(np.int64) + 1
    index = lambda xy: np.floor((xy - lo) / cell).astype(np.int64)  # noqa: E731
    wall = wall_cells(barrier_xy, index, shape, cell, barrier_min_points, barrier_close)
    free = ~wall
    if domain_xy is not None and len(domain_xy):
        inside = np.zeros(shape, dtype=bool)
        d = index(domain_xy)
        ok = (d >= 0).all(axis=1) & (d[:, 0] < shape[0]) & (d[:, 1] < shape[1])
        inside[d[ok, 0], d[ok, 1]] = True
        k = int(round(domain_reach / cell))
        if k > 0:
            inside = ndimage.binary_dilation(inside, np.ones((2 * k + 1, 2 * k + 1), dtype=bool))
        free &= inside
    s = index(seeds_xy)
    seed_flat = np.unique(s[:, 0] * shape[1] + s[:, 1])
    free.flat[seed_flat] = True  # a patch's own cells are never walls
    ids = np.full(shape, -1, dtype=np.int64)
    ids[free] = np.arange(int(free.sum()))
    edges = []
    for di, dj in ((1, 0), (0, 1)):
        a = ids[: shape[0] - di, : shape[1] - dj]
        b = ids[di:, dj:]
        ok = (a >= 0) & (b >= 0)
        edges.append(np.column_stack([a[ok], b[ok]]))
    e = np.vstack(edges)
    n = int(free.sum())
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    # label of each seed cell: the most common label of its ceiling points
    flat = s[:, 0] * shape[1] + s[:, 1]
    order = np.lexsort((seed_labels, flat))
    flat_sorted, lab_sorted = flat[order], seed_labels[order]
    starts = np.flatnonzero(np.r_[True, flat_sorted[1:] != flat_sorted[:-1]])
    cell_label = {}
    for k, start in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else len(flat_sorted)
        cell_label[int(flat_sorted[start])] = int(np.bincount(lab_sorted[start:stop]).argmax())
    sources = np.array([ids.flat[f] for f in cell_label], dtype=np.int64)
    source_label = np.array(list(cell_label.values()), dtype=np.int64)
    _, _, nearest = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
    reached = nearest >= 0
    where = np.flatnonzero(free.ravel())[reached]
    label_of_source = dict(zip(sources.tolist(), source_label.tolist()))
    labels = np.array([label_of_source[int(x)] for x in nearest[reached]], dtype=np.int64)
    ii, jj = np.unravel_index(where, shape)
    centres = np.column_stack([lo[0] + (ii + 0.5) * cell, lo[1] + (jj + 0.5) * cell])
    grid = np.full(int(np.prod(shape)), -1, dtype=np.int64)
    grid[where] = labels

    def label_at(xy):
        k = index(xy)
        inside = (k[:, 0] >= 0) & (k[:, 1] >= 0) & (k[:, 0] < shape[0]) & (k[:, 1] < shape[1])
        out = np.full(len(xy), -1, dtype=np.int64)
        out[inside] = grid[k[inside, 0] * shape[1] + k[inside, 1]]
        return out

    return centres, labels, label_at


def ceiling_cover(nonwall_xy: np.ndarray, ceiling_xy: np.ndarray, cell: float) -> float:
    """The fraction of a storey's scanned area that its ceiling points cover, in [0, 1].

    The scanned area is the XY occupancy of the storey's non-wall points (floor, ceiling,
    furniture) on a grid of ``cell`` metres; the ceiling covers the cells holding a ceiling
    point. A cropped export or a mobile scan without the ceiling gives 0; a scan with the
    ceiling of every room close to 1 (far from the scanner the ceiling thins out, and a
    coarse ``cell`` keeps its rings from counting as gaps).

    >>> xy = np.array([[0.1, 0.1], [1.1, 0.1], [2.1, 0.1], [3.1, 0.1]])
    >>> ceiling_cover(xy, xy[:1], 1.0)
    0.25
    """
    if len(nonwall_xy) == 0:
        return 0.0
    if len(ceiling_xy) == 0:
        return 0.0
    # one integer per cell (np.unique of rows sorts them as records, several times slower)
    cells = np.floor(np.vstack([nonwall_xy, ceiling_xy]) / cell).astype(np.int64)
    cells -= cells.min(axis=0)
    flat = cells[:, 0] * (int(cells[:, 1].max()) + 1) + cells[:, 1]
    occupied = np.unique(flat[: len(nonwall_xy)])
    ceiled = np.unique(flat[len(nonwall_xy):])
    n_both = len(np.intersect1d(occupied, ceiled, assume_unique=True))
    return float(n_both) / float(len(occupied))


def free_space_seeds(
    nonwall_xy: np.ndarray,
    barrier_xy: np.ndarray,
    cell: float,
    barrier_min_points: int,
    barrier_close: float,
    free_close: float,
    door_radius: float,
    min_seed_area: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rooms as the cores of the free space between walls, for a storey with no ceiling to cluster.

    The free space is what was scanned inside (the XY occupancy of the floor, furniture and
    any ceiling points on a grid of ``cell`` metres, gaps up to ``free_close`` closed), and
    where the floor was cropped away the area the walls enclose, and what the scan missed wholly
    inside the free space (the blind cone under a tripod station), less the wall cells (as in
    :func:`spread_within_walls`). Rooms meet at doorways, passages narrower than a room: cells
    farther than ``door_radius`` from any non-free cell (a Euclidean distance transform, so
    more than half a door's width) form one connected core per room, and a passage no wider
    than ``2 * door_radius`` joins none. Cores smaller than ``min_seed_area`` square metres
    (the thick middle of a wall, a niche) are dropped.

    Returns
    -------
    seeds_xy : ndarray of shape (m, 2), metres
        Centres of the cores' cells.
    seed_labels : ndarray of int, shape (m,)
        The core of each cell, ``0..k-1`` by decreasing area (ties by position).
    free_xy : ndarray of shape (f, 2), metres
        Centres of every free cell: where labels may spread.
    """
    from scipy import ndimage

    everything = np.vstack([nonwall_xy, barrier_xy]) if len(barrier_xy) else nonwall_xy
    if len(everything) == 0:
        return np.empty((0, 2)), np.empty(0, dtype=np.int64), np.empty((0, 2))
    # a margin of empty cells, so that the distance transform sees the scan's edge as an edge
    margin = int(np.ceil(max(door_radius, free_close) / cell)) + 2
    lo = everything.min(axis=0) - margin * cell
    shape = tuple(np.floor((everything.max(axis=0) - lo) / cell).astype(np.int64) + margin + 1)
    index = lambda xy: np.floor((xy - lo) / cell).astype(np.int64)  # noqa: E731
    wall = wall_cells(barrier_xy, index, shape, cell, barrier_min_points, barrier_close)
    occupied = np.zeros(shape, dtype=bool)
    if len(nonwall_xy):
        k = index(nonwall_xy)
        occupied[k[:, 0], k[:, 1]] = True
    if free_close > 0:
        k = 2 * int(round(free_close / (2 * cell))) + 1
        occupied = ndimage.binary_closing(occupied, np.ones((k, k), dtype=bool))
    enclosed = ndimage.binary_fill_holes(wall) & ~wall
    free = (occupied | enclosed) & ~wall
    # ground the scan missed amid free space is free as well: the blind cone under each tripod
    # station, a desk's shadow (their holes would cut a room's core in two); what touches a
    # wall or the scan's edge stays out
    free = ndimage.binary_fill_holes(free) & ~wall
    depth = ndimage.distance_transform_edt(free) * cell
    cores, n = ndimage.label(depth > door_radius)
    ii, jj = np.nonzero(free)
    free_xy = np.column_stack([lo[0] + (ii + 0.5) * cell, lo[1] + (jj + 0.5) * cell])
    if n == 0:
        return np.empty((0, 2)), np.empty(0, dtype=np.int64), free_xy
    flat = cores.ravel()
    area = np.bincount(flat, minlength=n + 1)[1:] * cell * cell
    first = np.full(n + 1, flat.size, dtype=np.int64)
    np.minimum.at(first, flat, np.arange(flat.size))
    big = np.flatnonzero(area >= min_seed_area) + 1
    order = sorted(big, key=lambda c: (-area[c - 1], first[c]))
    remap = np.full(n + 1, -1, dtype=np.int64)
    remap[np.array(order, dtype=np.int64)] = np.arange(len(order))
    labels = remap[cores]
    ii, jj = np.nonzero(labels >= 0)
    seeds_xy = np.column_stack([lo[0] + (ii + 0.5) * cell, lo[1] + (jj + 0.5) * cell])
    return seeds_xy, labels[ii, jj], free_xy


def combine_seeds(
    ceiling_xy: np.ndarray, ceiling_labels: np.ndarray, free_xy: np.ndarray, free_labels: np.ndarray, cell: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Ceiling clusters as seeds, and a free-space core as a seed of its own where no ceiling is.

    A free-space core (see :func:`free_space_seeds`) with a clustered ceiling point within
    ``cell`` metres of one of its cells' centres is a room the ceiling already names; a core holding
    none is a room whose ceiling was not scanned (cropped, or out of the scanner's reach), and
    takes the next label after the ceiling's.

    Returns
    -------
    seeds_xy, seed_labels : ndarray of shape (m, 2) and (m,)
        The ceiling points, then the cells of the cores with no ceiling.
    n_free : int
        How many cores became seeds.
    """
    n_ceiling = int(ceiling_labels.max()) + 1 if len(ceiling_labels) else 0
    if len(free_labels) == 0:
        return ceiling_xy, ceiling_labels, 0
    if len(ceiling_xy):
        hit = np.isfinite(cKDTree(ceiling_xy).query(free_xy, k=1, distance_upper_bound=cell, workers=-1)[0])
    else:
        hit = np.zeros(len(free_xy), dtype=bool)
    ceiled = np.unique(free_labels[hit])
    own = np.setdiff1d(np.unique(free_labels), ceiled)  # ascending: they keep their order by size
    remap = np.full(int(free_labels.max()) + 1, -1, dtype=np.int64)
    remap[own] = n_ceiling + np.arange(len(own))
    new = remap[free_labels]
    take = new >= 0
    return np.vstack([ceiling_xy, free_xy[take]]), np.concatenate([ceiling_labels, new[take]]), len(own)


def parse_storey(
    points: pd.DataFrame, *, settings: ParseSpaces,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
    """Algorithm 1 on one storey's points (columns x, y, z, class, and nz if known), or, where
    the ceiling covers less than ``full_cover`` of the storey, the free space between its walls.

    ``settings`` as for :func:`parse_spaces` (``adjacency_distance``: how far a wall point's
    second space is looked for).

    Returns
    -------
    space, space2 : ndarray of int, shape (n,)
        Local space labels ``0..k-1`` (``space2`` -1 except for wall points between spaces).
    d_second : ndarray of float, shape (n,)
        XY distance of a wall point to its second space's seeds (ceiling or free-space core),
        metres; inf beyond ``adjacency_distance`` and for every other point.
    framed : ndarray of bool, shape (n,)
        Points on the line of a glass partition's panes (:func:`glazed_partitions`): its frame,
        mullions and rails, which are wall whatever they were called.
    report : dict
        ``ceiling_cover`` (see :func:`ceiling_cover`), ``space_source`` (``"ceiling"``: Algorithm
        1; ``"ceiling+floor"``: ceiling clusters and free-space cores where no ceiling is;
        ``"floor"``: free-space cores alone; ``"storey"``: neither found a room, and the storey is
        one space), ``n_ceiling_seeds``, ``n_floor_seeds``, ``glazed_area`` (m² of panes in
        plan) and ``frame_points`` (how many points ``framed`` took as wall).
    """
    p = settings
    ceiling_wall_distance, dbscan_eps, dbscan_min_samples = p.ceiling_wall_distance, p.dbscan_eps, p.dbscan_min_samples
    min_points, hole_gap, wall_min_verticality = p.min_points, p.hole_gap, p.wall_min_verticality
    label_cell, barrier_min_points, barrier_close = p.label_cell, p.barrier_min_points, p.barrier_close
    nearest_radius, wall_min_neighbours = p.nearest_radius, p.wall_min_neighbours
    face_probe, face_depth = p.face_probe, p.face_depth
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
    if wall_min_neighbours > 1 and cutting.any():
        # nor do stray ones: a few returns through a seam in the ceiling, or mixed pixels
        # called wall, would cut a corridor in two; a wall is a surface of many points
        index = np.flatnonzero(cutting)
        tree = cKDTree(xyz[index])
        count = tree.query_ball_point(xyz[index], r=ceiling_wall_distance / 3.0, return_length=True, workers=-1)
        cutting[index[count < wall_min_neighbours]] = False
    # glass partitions: where mullions stand in a row, the panes between them are wall too
    panes = pane_normals = np.empty((0, 2))
    pane_cell = label_cell  # the panes are laid on the grid the labels spread on
    if p.partition_gap > 0 and pane_cell > 0 and {"nx", "ny"} <= set(points.columns) and cutting.any():
        from orthobim.frame import dominant_rotation

        angle = dominant_rotation(points.loc[cutting, ["nx", "ny"]].to_numpy())
        panes, pane_normals = glazed_partitions(
            xyz[cutting], angle, cell=pane_cell, min_points=barrier_min_points,
            max_gap=p.partition_gap, post_size=p.post_size, post_height=p.post_height,
            clutter_xyz=xyz[cls == PointClass.CLUTTER],
        )
    barrier = np.vstack([xyz[cutting, :2], panes])
    # and what lies on a pane's line is its frame: the mullions, and the rails along the floor
    # and the ceiling, which the classifier called floor and ceiling; wall, and no room's ground.
    # What it called clutter there stands against the glass (a cabinet, a bookcase's back) and
    # stays clutter
    framed = np.zeros(len(xyz), dtype=bool)
    normals_xy = points[["nx", "ny"]].to_numpy() if {"nx", "ny"} <= set(points.columns) else None
    if len(panes):
        d_pane, at_pane = cKDTree(panes).query(xyz[:, :2], distance_upper_bound=pane_cell / 4)
        framed = np.isfinite(d_pane) & (cls != PointClass.CLUTTER)
        is_wall, is_ceiling = is_wall | framed, is_ceiling & ~framed
        # each side of the frame faces its own room, as a wall's faces do (a mullion's points
        # lie mostly on its sides, which face along the partition)
        normals_xy = normals_xy.copy()
        normals_xy[framed] = pane_normals[at_pane[framed]]
    ceiling = xyz[is_ceiling]
    keep = ceiling_away_from_walls(ceiling, xyz[cutting], ceiling_wall_distance)
    if len(panes):
        keep &= ceiling_away_from_walls(ceiling[:, :2], panes, ceiling_wall_distance)
    core = ceiling[keep, :2]
    labels = cluster_ceiling(core, dbscan_eps, dbscan_min_samples, min_points)
    labels = merge_split_ceilings(core, labels, barrier, hole_gap, ceiling_wall_distance / 2)
    clustered = labels >= 0
    core, labels = core[clustered], labels[clustered]
    n_ceiling = int(labels.max()) + 1 if len(labels) else 0
    # how much of the storey the ceiling saw decides where its rooms come from: a full ceiling
    # names them (Algorithm 1); where it is partial or missing (a cropped export, a mobile
    # scan) the free space between the walls names the rooms it does not
    cover = ceiling_cover(xyz[~is_wall, :2], ceiling[:, :2], p.cover_cell)
    if label_cell <= 0 or (n_ceiling > 0 and cover >= p.full_cover):
        source = "ceiling"
    elif n_ceiling == 0 or cover < p.min_cover:
        source = "floor"
        core, labels = core[:0], labels[:0]
    else:
        source = "ceiling+floor"
    domain = xyz[~is_wall, :2] if face_probe > 0 else None
    n_free = 0
    if source != "ceiling":
        free_seeds, free_labels, free_cells = free_space_seeds(
            xyz[~is_wall, :2], barrier, label_cell, barrier_min_points, barrier_close,
            p.free_close, p.door_radius, p.min_seed_area,
        )
        core, labels, n_free = combine_seeds(core, labels, free_seeds, free_labels, label_cell)
    # where the free space found no room the ceiling does not name, the seeds are Algorithm 1's
    # and so is everything after
    free_rooms = n_free > 0
    if free_rooms:
        domain = free_cells
    report = {
        "ceiling_cover": cover, "space_source": source,
        "n_ceiling_seeds": n_ceiling if source != "floor" else 0,
        "n_floor_seeds": int(n_free),
        # the glass partitions' panes found, their area in plan (m²; 0: none)
        "glazed_area": round(len(panes) / 16 * pane_cell ** 2, 3),
        "frame_points": int(framed.sum()),  # ... and the points of their frames, taken as wall
    }
    n_spaces = int(labels.max()) + 1 if len(labels) else 0
    if n_spaces == 0:
        if source == "ceiling":
            raise EmptyInputError(
                f"no ceiling patch of more than {min_points} points is left after removing ceiling points "
                f"within {ceiling_wall_distance} m of walls: does the scan have a ceiling, and is the unit metres?"
            )
        # nothing tells rooms apart (a scan of a room's furniture and a few pieces of its walls):
        # the storey is one space, which a one-room scan is, rather than no model at all
        log.warning(
            "no ceiling patch of more than %d points and no free space between the walls wider than %.2f m "
            "and of %.2f m² or more: the storey is taken as one space", min_points, 2 * p.door_radius, p.min_seed_area,
        )
        report["space_source"] = "storey"
        n = len(points)
        return np.zeros(n, dtype=np.int64), np.full(n, -1, dtype=np.int64), np.full(n, np.inf), framed, report
    # a second space matters only to a wall point, and only as near as a shared wall's is
    second_for, second_within = is_wall, p.adjacency_distance
    first, second, d_first, d_second = nearest_spaces(xyz[:, :2], core, labels, n_spaces,
                                                      second_for=second_for, second_within=second_within)
    if label_cell > 0:
        cells, cell_labels, label_at = spread_within_walls(
            core, labels, barrier, label_cell, barrier_min_points, barrier_close,
            # the faces' probes must not find the ground outside: labels stay near scanned points
            # (or, with no ceiling, in the free space between the walls)
            domain_xy=domain, domain_reach=face_probe,
        )
        if free_rooms:
            # a free-space core stops door_radius short of its walls, farther than a ceiling
            # patch: by their seeds the walls of a room without ceiling would go to the rooms
            # behind them; the spread labels reach every room's faces alike
            first, second, d_first, d_second = nearest_spaces(xyz[:, :2], cells, cell_labels, n_spaces,
                                                              second_for=second_for, second_within=second_within)
        first = first.copy()
        # a floor, ceiling or furniture point takes the space spread to its cell (or the
        # nearest spread cell); a wall point lies between two rooms: near a ceiling patch it
        # takes the nearest patch's, beyond (the far end of a room whose ceiling thinned out)
        # the nearest spread cell's
        own = label_at(xyz[:, :2])
        inside = (own >= 0) & ~is_wall
        first[inside] = own[inside]
        rest = ~inside & (~is_wall | (d_first > nearest_radius))
        if rest.any():
            first[rest] = nearest_spaces(xyz[rest, :2], cells, cell_labels, n_spaces,
                                         second_for=np.zeros(int(rest.sum()), dtype=bool))[0]
        if face_probe > 0 and normals_xy is not None:
            walls = np.flatnonzero(is_wall)
            own, other, d_other = wall_face_sides(
                xyz[walls, :2], normals_xy[walls], label_at, label_cell, face_probe, face_depth
            )
            decided = own >= 0
            w = walls[decided]
            old_first = first[w]
            first[w] = own[decided]
            # the other side's space when the probe saw one, else the one the face no longer takes
            swapped = np.where(old_first != own[decided], old_first, second[w])
            second = second.copy()
            d_second = d_second.copy()
            seen = other[decided] >= 0
            second[w] = np.where(seen, other[decided], swapped)
            d_swapped = np.where(old_first != own[decided], d_first[w], d_second[w])
            d_second[w] = np.where(seen, d_other[decided], d_swapped)
    second = np.where(second == first, -1, second)
    space2 = np.where(is_wall, second, -1)
    return first, space2, d_second, framed, report


def wall_face_sides(
    xy: np.ndarray, normals_xy: np.ndarray, label_at, step: float, reach: float, depth: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The space on each side of wall points, looked up along their normals.

    A wall point lies on one face of a wall; the room that face bounds is the one in front of
    it, whichever room's ceiling patch is nearer. (Far from the scanner a room's ceiling patch
    thins out, and the wall closing that end of the room is nearer the patch of the room
    behind it.) From each point, the grid of spread labels is probed along the normal, both
    ways, every ``step`` up to ``reach`` metres; the first labelled cell on each side is that
    side's space, if the cell ``depth`` metres further on has it too: a room is deeper than
    the strip of ground an entrance door lets the labels onto outside the building. Inside a
    wall the cells are walls themselves or were never reached.

    Returns
    -------
    own : ndarray of int, shape (n,)
        The space of the nearer side (ties, and points with no usable normal, -1).
    other : ndarray of int, shape (n,)
        The other side's space where it was seen and differs, else -1.
    d_other : ndarray of float, shape (n,)
        How far along the normal the other side's space was found, metres (inf if not).
    """
    n = len(xy)
    length = np.linalg.norm(normals_xy, axis=1)
    usable = length > 0.5  # a vertical surface; a wall point with a tilted normal says little
    unit = np.where(usable[:, None], normals_xy / np.maximum(length, 1e-12)[:, None], 0.0)
    hit = np.full((2, n), -1, dtype=np.int64)
    dist = np.full((2, n), np.inf)
    for k in range(1, int(np.floor(reach / step + 1e-9)) + 1):
        for side, sign in enumerate((1.0, -1.0)):
            todo = usable & (hit[side] < 0)
            if not todo.any():
                continue
            found = label_at(xy[todo] + sign * k * step * unit[todo])
            beyond = label_at(xy[todo] + sign * (k * step + depth) * unit[todo])
            found = np.where(beyond == found, found, -1)
            idx = np.flatnonzero(todo)[found >= 0]
            hit[side, idx] = found[found >= 0]
            dist[side, idx] = k * step
    front_wins = (hit[0] >= 0) & (dist[0] < dist[1])
    back_wins = (hit[1] >= 0) & (dist[1] < dist[0])
    same = (hit[0] >= 0) & (hit[0] == hit[1])
    own = np.where(front_wins, hit[0], np.where(back_wins, hit[1], np.where(same, hit[0], -1)))
    other_side = np.where(front_wins, 1, 0)
    other = hit[other_side, np.arange(n)]
    d_other = dist[other_side, np.arange(n)]
    differs = (own >= 0) & (other >= 0) & (other != own)
    return own, np.where(differs, other, -1), np.where(differs, d_other, np.inf)


def parse_spaces(points: pd.DataFrame, *, settings: ParseSpaces) -> tuple[pd.DataFrame, nx.Graph]:
    """Label every point with its space and build the room adjacency graph.

    Parameters
    ----------
    points : DataFrame
        Columns x, y, z (metres), ``class`` (predicted codes) and ``storey``.
    settings : ParseSpaces
        The stage's settings, :class:`ParseSpaces`; what each does here:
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
        label_cell, barrier_min_points, barrier_close
            See :func:`spread_within_walls`; ``label_cell`` 0 labels by the nearest ceiling point,
            as Algorithm 1 does.
        nearest_radius : float
            Points within this of a ceiling patch (XY, metres) take the nearest patch's space, as
            in Algorithm 1; points farther take the space spread to them within the walls.
        wall_min_neighbours : int
            A wall point cuts the ceiling only with at least this many wall points within a third
            of ``ceiling_wall_distance`` (itself included); 1 lets every one cut, as Algorithm 1.
        face_probe : float
            A wall point with a normal (columns ``nx``, ``ny``) takes the space in front of its
            face, found along the normal within this distance (metres; see
            :func:`wall_face_sides`), and the space behind as its second; 0 keeps the nearest
            patch's, as Algorithm 1. Needs ``label_cell``.
        face_depth : float
            ... and only a space at least this deep (metres) in front of the face counts.
        cover_cell : float
            Grid (metres) on which :func:`ceiling_cover` measures how much of a storey its
            ceiling covers.
        full_cover : float
            A storey whose ceiling covers at least this fraction is parsed from its ceiling alone,
            as Algorithm 1; below, rooms the ceiling does not name come from the free space
            (:func:`free_space_seeds`, :func:`combine_seeds`). Needs ``label_cell``.
        min_cover : float
            Below this cover the ceiling is not used at all: a few patches of it would split a
            room the free space sees whole.
        free_close, door_radius, min_seed_area
            See :func:`free_space_seeds`; the free space is cut on the ``label_cell`` grid.

    Returns
    -------
    points : DataFrame
        The input with ``space`` (globally unique ids, storey by storey) and ``space2`` (the
        second space of a wall point between two spaces, else -1); ``frame`` is true on a glass
        partition's frame (``framed`` of :func:`parse_storey`), which has ``class`` wall.
    graph : networkx.Graph
        Nodes are space ids with storey, n_points, area (m²), floor and ceiling (z, metres;
        None where the space has no such points); edges join adjacent spaces with their
        distance and the number of wall points between. ``graph.graph["storeys"]`` holds, per
        storey id (a string), the report of :func:`parse_storey` and ``n_spaces``.
    """
    adjacency_distance = settings.adjacency_distance
    for column in ("class", "storey"):
        if column not in points:
            raise EmptyInputError(f"space parsing needs a '{column}' column: run classify_points first")
    out = points.copy()
    out["space"] = np.int32(-1)
    out["space2"] = np.int32(-1)
    out["frame"] = False
    graph = nx.Graph(storeys={})
    next_id = 0
    storeys = sorted(int(s) for s in np.unique(out["storey"]) if s >= 0)
    if not storeys:
        raise EmptyInputError("no point has a storey: run separate_levels first")
    indices = {storey: np.flatnonzero(out["storey"].to_numpy() == storey) for storey in storeys}
    for storey, index in indices.items():
        if settings.label_cell <= 0 and not (out["class"].to_numpy()[index] == PointClass.CEILING).any():
            raise EmptyInputError(
                f"storey {storey} has no ceiling points, so its rooms cannot be told apart by Algorithm 1 "
                "(label_cell 0): set label_cell > 0 to parse its free space instead"
            )
    # the storeys are independent: parsed here or on a Dask cluster (settings.parallel), alike
    parsed = map_parts(
        partial(parse_storey, settings=settings), [out.iloc[index] for index in indices.values()],
        settings=settings.parallel, n_points=len(out), what="storeys",
    )
    for (storey, index), (local, local2, d_second, framed, report) in zip(indices.items(), parsed):
        graph.graph["storeys"][str(storey)] = {**report, "n_spaces": int(local.max()) + 1}
        ids = next_id + local
        ids2 = np.where(local2 >= 0, next_id + local2, -1)
        # a wall point's second space counts only if that space's ceiling is near (a shared wall)
        ids2 = np.where(d_second <= adjacency_distance, ids2, -1)
        out.iloc[index, out.columns.get_loc("space")] = ids.astype(np.int32)
        out.iloc[index, out.columns.get_loc("space2")] = ids2.astype(np.int32)
        if framed.any():  # a glass partition's frame
            out.iloc[index[framed], out.columns.get_loc("class")] = PointClass.WALL
            out.iloc[index[framed], out.columns.get_loc("frame")] = True
        n_local = int(local.max()) + 1
        _add_storey_to_graph(graph, out.iloc[index], storey, range(next_id, next_id + n_local), adjacency_distance)
        log.info(
            "storey %d: %d spaces from %d points (ceiling cover %.2f: %s, %d ceiling and %d free-space seeds)",
            storey, n_local, len(index), report["ceiling_cover"], report["space_source"],
            report["n_ceiling_seeds"], report["n_floor_seeds"],
        )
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
    # each space's points in their order, from one sort (not a mask of every point per space)
    order = np.argsort(space, kind="stable")
    starts = np.searchsorted(space[order], list(ids), "left")
    ends = np.searchsorted(space[order], list(ids), "right")
    trees = {}
    for s, start, end in zip(ids, starts, ends):
        mine = order[start:end]
        mine_cls = cls[mine]
        floor_z = xyz[mine[mine_cls == PointClass.FLOOR], 2]
        ceiling_z = xyz[mine[mine_cls == PointClass.CEILING], 2]
        graph.add_node(
            int(s),
            storey=int(storey),
            n_points=len(mine),
            area=round(_occupied_area(xyz[mine[mine_cls != PointClass.WALL], :2], distance / 4), 3),
            floor=float(np.median(floor_z)) if len(floor_z) else None,
            ceiling=float(np.median(ceiling_z)) if len(ceiling_z) else None,
        )
        kept, _ = thin_xy(xyz[mine, :2], distance / 10) if len(mine) else (np.empty(0, int), None)
        trees[s] = cKDTree(xyz[mine][kept, :2]) if len(mine) else None
    # wall points between two spaces, counted once per pair of spaces
    between = (space2 >= 0) & (space2 != space)
    pair_keys, pair_counts = np.unique(
        np.stack([np.minimum(space, space2)[between], np.maximum(space, space2)[between]], axis=1), axis=0,
        return_counts=True,
    ) if between.any() else (np.empty((0, 2), dtype=np.int64), np.empty(0, dtype=np.int64))
    counts = {(int(a), int(b)): int(n) for (a, b), n in zip(pair_keys, pair_counts)}
    ids = list(ids)
    boxes = {s: (t.mins, t.maxes) for s, t in trees.items() if t is not None}
    for i, a in enumerate(ids):
        for b in ids[i + 1 :]:
            if trees[a] is None or trees[b] is None:
                continue
            # spaces whose boxes lie farther apart than distance have no points that close
            gap = np.maximum(0.0, np.maximum(boxes[b][0] - boxes[a][1], boxes[a][0] - boxes[b][1]))
            if np.hypot(gap[0], gap[1]) > distance:
                continue
            d, _ = trees[b].query(trees[a].data, k=1, distance_upper_bound=distance)
            if not np.isfinite(d).any():
                continue
            graph.add_edge(int(a), int(b), distance=round(float(d[np.isfinite(d)].min()), 3),
                           wall_points=counts.get((min(int(a), int(b)), max(int(a), int(b))), 0))


def graph_to_json(graph: nx.Graph) -> dict:
    """The adjacency graph in networkx's node-link form (``nx.node_link_graph(data, edges="edges")``)."""
    return nx.node_link_data(graph, edges="edges")


def graph_from_json(data: Mapping) -> nx.Graph:
    """Read back :func:`graph_to_json`'s output."""
    return nx.node_link_graph(dict(data), edges="edges")
