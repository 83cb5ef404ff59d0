"""Evaluation of a reconstructed building model against a reference model (the paper's section 4.4).

Both models are :class:`orthobim.model.BuildingModel` s, or their JSON form, which
:mod:`orthobim.model` reads and checks (coordinates in metres, float64, possibly georeferenced
and rotated by any angle about z); only these fields are used::

    {"storeys": [{"id": 0, "elevation": 0.0, "height": 3.4}],
     "walls": [{"id": "w0-3", "storey": 0, "start": [x, y], "end": [x, y],   # centre-line
                "thickness": 0.2, "height": 3.0, "base": 0.0,
                "spaces": [1, 2], "exterior": False, "face_heights": [2.8, 3.0]}],
     "spaces": [{"id": 1, "storey": 0, "polygon": [[x, y], ...], "floor": 0.0, "ceiling": 2.8}]}

Walls are compared in three steps.

1. **Normalise** (:func:`merge_collinear_walls`). A model may split one straight wall at every
   wall that meets it (the simulator splits exterior walls at each interior junction) or not at
   all (a fitted wall). Per storey, segments that are parallel, on the same centre-line and
   touching or overlapping along it (and, if asked, of similar thickness) become one maximal
   wall, so the score does not depend on where either model happens to cut its walls.
2. **Match** (:func:`wall_pairs`). For a buffer ``b`` every reference wall gets the rectangle
   around its centre-line grown by ``b`` on every side (length + 2b by 2b). A result wall of the
   same storey is a candidate when both of its end points lie in that rectangle and it is
   parallel within ``match_angle_deg`` (and, if asked, covers ``min_coverage`` of the
   reference length). A result wall matches at most one reference wall; the pairs are chosen
   by a minimum-cost assignment on the mean end-point distance.
3. **Score** (:func:`evaluate_model`). The matching score is eq. (11): matched reference walls
   over reference walls. For matched pairs the mean end-point displacement and the mean
   absolute differences of length, thickness and height are reported, as in Tables 9-12.

Rooms are compared by footprint: for each reference space the best result space of its storey
by intersection over union (IoU), and the IoU of the union of all footprints per storey.
"""

from __future__ import annotations

import copy
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from orthobim.errors import ParamsError
from orthobim.frame import rotate_xy
from orthobim.model import BuildingModel, as_model, read_model

log = logging.getLogger("orthobim.evaluate")

# Rounding allowance of the rectangle test (metres): a result end point exactly on the edge of
# the buffer counts as inside, whatever the rotation and georeferencing did to the last bits.
_EDGE_EPS = 1e-9

ASSIGNMENTS = ("hungarian", "greedy")



# --------------------------------------------------------------------------------------------
# Transform
# --------------------------------------------------------------------------------------------


def transform_model(model: Mapping, rotation_deg: float, offset: Sequence[float] = (0.0, 0.0)) -> dict:
    """A copy of ``model`` rotated about the z axis through the origin, then translated.

    Parameters
    ----------
    model : dict
        A building model (see the module docstring). It is not modified.
    rotation_deg : float
        Counter-clockwise rotation seen from above, degrees.
    offset : sequence of 2 or 3 floats, metres
        Added after the rotation. A third value shifts every absolute height (storey
        ``elevation``, wall ``base``, space ``floor`` and ``ceiling``); wall and storey
        ``height`` are extents and do not change.

    Returns
    -------
    dict
        The transformed copy; coordinates are float64 lists.

    Examples
    --------
    >>> m = {"walls": [{"start": [1.0, 0.0], "end": [2.0, 0.0]}], "spaces": []}
    >>> w = transform_model(m, 90.0, (10.0, 0.0))["walls"][0]
    >>> [round(v, 12) for v in w["start"] + w["end"]]
    [10.0, 1.0, 10.0, 2.0]
    """
    off = np.asarray(offset, dtype=np.float64).ravel()
    if off.size not in (2, 3) or not np.isfinite(off).all():
        raise ValueError(f"offset must be 2 or 3 finite numbers (dx, dy[, dz]) in metres, got {offset!r}")
    if not math.isfinite(float(rotation_deg)):
        raise ValueError(f"rotation_deg must be a finite angle in degrees, got {rotation_deg!r}")
    theta = math.radians(float(rotation_deg))
    dz = float(off[2]) if off.size == 3 else 0.0

    def move(points) -> list:
        return (rotate_xy(points, theta) + off[:2]).tolist()

    out = copy.deepcopy(dict(model))
    for wall in out.get("walls", []) or []:
        wall["start"] = move(wall["start"])
        wall["end"] = move(wall["end"])
        if dz and wall.get("base") is not None:
            wall["base"] = float(wall["base"]) + dz
    for space in out.get("spaces", []) or []:
        space["polygon"] = move(space["polygon"])
        for key in ("floor", "ceiling"):
            if dz and space.get(key) is not None:
                space[key] = float(space[key]) + dz
    if dz:
        for storey in out.get("storeys", []) or []:
            if storey.get("elevation") is not None:
                storey["elevation"] = float(storey["elevation"]) + dz
    return out


# --------------------------------------------------------------------------------------------
# Reading and normalising walls
# --------------------------------------------------------------------------------------------


def _read_walls(model: BuildingModel) -> list[dict]:
    """The model's walls in the internal form: float64 end points (the model checked them on reading)."""
    return [
        {
            "id": w.id,
            "storey": w.storey,
            "start": np.asarray(w.start, dtype=np.float64),
            "end": np.asarray(w.end, dtype=np.float64),
            "thickness": w.thickness,
            "height": w.height,
            "base": w.base,
            "spaces": list(w.spaces),
            "exterior": w.exterior,
        }
        for w in model.walls
    ]


def _storey_order(*models: BuildingModel) -> list:
    """Storey ids in order of first appearance: the storeys lists, then walls, then spaces."""
    seen: dict = {}
    for model in models:
        for storey in model.storeys:
            seen.setdefault(storey.id, None)
    for model in models:
        for item in model.walls + model.spaces:
            seen.setdefault(item.storey, None)
    return list(seen)


def _box_pairs(start_a, end_a, start_b, end_b, pad: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) whose axis-aligned boxes overlap, box i grown by ``pad`` metres.

    A cheap superset of the pairs the exact tests can accept, so that those run on a few
    pairs per wall instead of on every pair (a storey of a large building has thousands of
    wall pieces).
    """
    if not len(start_a) or not len(start_b):
        return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    lo_a, hi_a = np.minimum(start_a, end_a) - pad, np.maximum(start_a, end_a) + pad
    lo_b, hi_b = np.minimum(start_b, end_b), np.maximum(start_b, end_b)
    tree = shapely.STRtree(shapely.box(lo_b[:, 0], lo_b[:, 1], hi_b[:, 0], hi_b[:, 1]))
    i, j = tree.query(shapely.box(lo_a[:, 0], lo_a[:, 1], hi_a[:, 0], hi_a[:, 1]))
    return i.astype(np.intp), j.astype(np.intp)


def _in_frame(points: np.ndarray, origin: np.ndarray, unit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates along and across (left positive) the axes ``unit`` through ``origin``, row-wise."""
    rel = points - origin
    along = rel[:, 0] * unit[:, 0] + rel[:, 1] * unit[:, 1]
    across = rel[:, 1] * unit[:, 0] - rel[:, 0] * unit[:, 1]
    return along, across


def _sine(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """|sin| of the angle between unit vectors, row-wise: 0 for parallel and anti-parallel."""
    return np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


def _merge_pairs(
    start: np.ndarray,
    end: np.ndarray,
    thickness: np.ndarray,
    *,
    merge_angle_deg: float,
    merge_offset_fraction: float,
    merge_gap: float,
    merge_thickness: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of walls that may be pieces of one straight wall."""
    i, j = _box_pairs(start, end, start, end, merge_gap + _EDGE_EPS)
    keep = i < j
    i, j = i[keep], j[keep]
    vec = end - start
    length = np.hypot(vec[:, 0], vec[:, 1])
    unit = vec / length[:, None]
    parallel = _sine(unit[i], unit[j]) <= math.sin(math.radians(merge_angle_deg))

    def view(a, b):  # b's end points in a's frame: worst offset, gap between the intervals
        a0, c0 = _in_frame(start[b], start[a], unit[a])
        a1, c1 = _in_frame(end[b], start[a], unit[a])
        offset = np.maximum(np.abs(c0), np.abs(c1))
        gap = np.maximum(np.minimum(a0, a1) - length[a], -np.maximum(a0, a1))  # < 0: overlap
        return offset, gap

    offset_ij, gap_ij = view(i, j)
    offset_ji, gap_ji = view(j, i)
    # both views must agree, so the relation is symmetric
    same_line = np.maximum(offset_ij, offset_ji) <= merge_offset_fraction * np.minimum(thickness[i], thickness[j])
    touching = np.maximum(gap_ij, gap_ji) <= merge_gap
    similar = True if merge_thickness is None else np.abs(thickness[i] - thickness[j]) <= merge_thickness
    keep = parallel & same_line & touching & similar
    return i[keep], j[keep]


def _merge_group(walls: list[dict]) -> dict:
    """One maximal wall from collinear pieces: union extent, length-weighted attributes."""
    if len(walls) == 1:
        only = walls[0]
        return {**only, "merged_from": [only["id"]]}
    start = np.array([w["start"] for w in walls])
    end = np.array([w["end"] for w in walls])
    vec = end - start
    length = np.hypot(vec[:, 0], vec[:, 1])
    unit = vec / length[:, None]
    longest = int(np.argmax(length))
    sign = np.where(unit @ unit[longest] >= 0.0, 1.0, -1.0)  # align anti-parallel pieces
    direction = (length * sign) @ unit
    direction /= np.hypot(*direction)
    anchor = start[longest]  # differences from a member keep georeferenced sums exact
    centre = anchor + (length @ ((start + end) / 2.0 - anchor)) / length.sum()
    along = np.concatenate([(start - centre) @ direction, (end - centre) @ direction])
    order = np.argsort(((start + end) / 2.0 - centre) @ direction, kind="stable")
    weight = length / length.sum()
    bases = [w["base"] for w in walls]
    spaces: list = []
    for w in walls:
        spaces.extend(s for s in w["spaces"] if s not in spaces)
    exterior = [w["exterior"] for w in walls if w["exterior"] is not None]
    ids = [walls[k]["id"] for k in order]
    return {
        "id": "+".join(str(i) for i in ids),
        "storey": walls[0]["storey"],
        "start": centre + along.min() * direction,
        "end": centre + along.max() * direction,
        "thickness": float(weight @ [w["thickness"] for w in walls]),
        "height": float(weight @ [w["height"] for w in walls]),
        "base": None if any(b is None for b in bases) else float(weight @ bases),
        "spaces": spaces,
        "exterior": any(exterior) if exterior else None,
        "merged_from": ids,
    }


def _normalise(
    walls: list[dict],
    *,
    merge_angle_deg: float,
    merge_offset_fraction: float,
    merge_gap: float,
    merge_thickness: float | None,
    min_length: float,
) -> tuple[list[dict], int]:
    """Merged walls (internal form, ndarray end points) and the number of too-short walls dropped."""
    # a zero-length wall has no direction; it is dropped even when min_length is 0
    long_enough = [w for w in walls if (n := np.hypot(*(w["end"] - w["start"]))) > 0 and n >= min_length]
    n_short = len(walls) - len(long_enough)
    by_storey: dict = {}
    for w in long_enough:
        by_storey.setdefault(w["storey"], []).append(w)
    merged = []
    for group in by_storey.values():
        start = np.array([w["start"] for w in group])
        end = np.array([w["end"] for w in group])
        thickness = np.array([w["thickness"] for w in group])
        i, j = _merge_pairs(
            start,
            end,
            thickness,
            merge_angle_deg=merge_angle_deg,
            merge_offset_fraction=merge_offset_fraction,
            merge_gap=merge_gap,
            merge_thickness=merge_thickness,
        )
        # single linkage: a wall cut in three pieces is one component even though its two end
        # pieces do not touch each other
        graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(len(group), len(group)))
        _, label = connected_components(graph, directed=False)
        order = np.argsort(label, kind="stable")
        for members in np.split(order, np.cumsum(np.bincount(label))[:-1]):
            merged.append(_merge_group([group[k] for k in members]))
    return merged, n_short


def _public_wall(wall: dict) -> dict:
    return {**wall, "start": wall["start"].tolist(), "end": wall["end"].tolist()}


def merge_collinear_walls(
    walls: Sequence[Mapping],
    *,
    merge_angle_deg: float,
    merge_offset_fraction: float,
    merge_gap: float,
    merge_thickness: float | None = None,
    min_length: float = 1e-3,
) -> tuple[list[dict], int]:
    """Merge wall pieces that lie on one straight centre-line into maximal walls, per storey.

    Two walls of the same storey are pieces of one wall when these tests hold:

    - parallel: their directions differ by at most ``merge_angle_deg`` (either sense);
    - on one line: every end point of each is within ``merge_offset_fraction`` times the
      smaller thickness of the other's centre-line;
    - touching: along the axis they overlap or leave a gap of at most ``merge_gap``;
    - similar (only if ``merge_thickness`` is given): their thicknesses differ by at most
      ``merge_thickness``.

    Pieces linked by chains of such pairs form one wall (single linkage). It spans the union
    of the pieces along the length-weighted mean direction through the length-weighted mean
    of their midpoints, runs in the sense of the longest piece, and takes the length-weighted
    mean thickness, height and base. A wall that merges with nothing is returned unchanged.

    Parameters
    ----------
    walls : sequence of dict
        Walls in the model format (``storey``, ``start``, ``end``, ``thickness``, ``height``).
    merge_angle_deg : float, degrees
        One degree: the fitting stage snaps walls to the Manhattan axes, so pieces of one wall
        are parallel to rounding; two walls that meet at an angle are never that close.
    merge_offset_fraction : float
        A quarter of the thinner wall: pieces of one wall share a centre-line, while two
        parallel walls side by side are at least half their thicknesses apart.
    merge_gap : float, metres
        Two centimetres: junction splits touch exactly, fitted walls may leave a rounding
        gap; a door or a corridor leaves far more. It stays below the smallest buffer, so a
        merge never bridges a gap the matching would see.
    merge_thickness : float or None, metres
        None (the default): thickness is not compared. The simulator draws every interior
        wall segment's thickness anew (uniform in 0.10..0.30 m), and a fit estimates each
        piece's thickness with an error of a centimetre or more, so any threshold splits
        the two models differently wherever two collinear pieces differ by about that
        threshold; the evaluation then reports fragments and misses that are not there.
        Merging on geometry alone is the same in both models, since both put the pieces of
        one line on one centre-line; the thickness error then compares length-weighted
        means. With 1 cm of thickness noise on an otherwise exact result, 0.05 gave a
        matching of 0.98 (down to 0.85) and a length error of 0.10 m on the simulator's
        buildings; None gave 1.0 and 0.
    min_length : float, metres
        Walls shorter than this (zero-length walls) are dropped and counted.

    Returns
    -------
    walls : list of dict
        The maximal walls: ``id`` (the pieces' ids joined by ``+``, in order along the
        axis), ``storey``, ``start``, ``end``, ``thickness``, ``height``, ``base``,
        ``spaces`` (union), ``exterior`` (any), ``merged_from`` (list of piece ids).
    n_short : int
        How many walls were shorter than ``min_length`` and left out.

    Examples
    --------
    >>> pieces = [{"id": "a", "storey": 0, "start": [0, 0], "end": [4, 0], "thickness": 0.3, "height": 3.0},
    ...           {"id": "b", "storey": 0, "start": [8, 0], "end": [4, 0], "thickness": 0.3, "height": 3.0}]
    >>> (wall,), n_short = merge_collinear_walls(pieces, merge_angle_deg=1.0, merge_offset_fraction=0.25, merge_gap=0.02)
    >>> wall["id"], wall["start"], wall["end"], n_short
    ('a+b', [0.0, 0.0], [8.0, 0.0], 0)
    """
    _check_merge_tolerances(merge_angle_deg, merge_offset_fraction, merge_gap, merge_thickness, min_length)
    merged, n_short = _normalise(
        _read_walls(as_model({"walls": list(walls)}, "walls")),
        merge_angle_deg=merge_angle_deg,
        merge_offset_fraction=merge_offset_fraction,
        merge_gap=merge_gap,
        merge_thickness=merge_thickness,
        min_length=min_length,
    )
    return [_public_wall(w) for w in merged], n_short


def _check_merge_tolerances(angle, offset_fraction, gap, thickness, min_length) -> None:
    if not 0.0 <= angle < 90.0:
        raise ParamsError(f"merge_angle_deg must be in [0, 90) degrees, got {angle}")
    for name, value in (
        ("merge_offset_fraction", offset_fraction),
        ("merge_gap", gap),
        ("merge_thickness", 0.0 if thickness is None else thickness),
        ("min_length", min_length),
    ):
        if not (math.isfinite(value) and value >= 0.0):
            raise ParamsError(f"{name} must be a finite value >= 0, got {value}")


# --------------------------------------------------------------------------------------------
# Matching walls
# --------------------------------------------------------------------------------------------


def _check_match_tolerances(buffers, match_angle_deg, min_coverage, assignment) -> tuple[float, ...]:
    try:
        values = np.atleast_1d(np.asarray(buffers, dtype=np.float64))
    except (TypeError, ValueError):
        values = np.empty(0)
    if values.ndim != 1 or values.size == 0 or not (np.isfinite(values).all() and (values > 0).all()):
        raise ParamsError(
            f"buffers must be a list of positive lengths in metres, got {buffers!r}: "
            "set evaluate.buffers in params.yaml, e.g. [0.05, 0.10, 0.20]"
        )
    if not 0.0 <= match_angle_deg < 90.0:
        raise ParamsError(f"match_angle_deg must be in [0, 90) degrees, got {match_angle_deg}")
    if not 0.0 <= min_coverage <= 1.0:
        raise ParamsError(f"min_coverage must be a fraction of the reference length in [0, 1], got {min_coverage}")
    if assignment not in ASSIGNMENTS:
        raise ParamsError(f"assignment must be one of {ASSIGNMENTS}, got {assignment!r}")
    return tuple(float(b) for b in values)


def _arrays(walls: list[dict]) -> dict:
    start = np.array([w["start"] for w in walls], dtype=np.float64).reshape(-1, 2)
    end = np.array([w["end"] for w in walls], dtype=np.float64).reshape(-1, 2)
    vec = end - start
    length = np.hypot(vec[:, 0], vec[:, 1])
    return {
        "start": start,
        "end": end,
        "length": length,
        "unit": vec / np.where(length > 0, length, 1.0)[:, None],
        "thickness": np.array([w["thickness"] for w in walls], dtype=np.float64),
        "height": np.array([w["height"] for w in walls], dtype=np.float64),
    }


def _candidates(ref: dict, res: dict, buffer: float, match_angle_deg: float, min_coverage: float):
    """The feasible (reference, result) pairs of one storey, with their distance.

    Returns
    -------
    i, j : ndarray of int, shape (k,)
        Reference and result indices of the pairs where both result end points lie in the
        reference wall's buffer rectangle, the two are parallel, and the result covers at
        least ``min_coverage`` of the reference length.
    cost : ndarray of shape (k,), metres
        Mean end-point distance, the end points paired so that the sum is smallest.
    swapped : ndarray of bool, shape (k,)
        True where the result's end is paired with the reference's start.
    """
    # the rectangle lies inside the reference's box grown by b * sqrt(2)
    i, j = _box_pairs(ref["start"], ref["end"], res["start"], res["end"], buffer * math.sqrt(2.0) + _EDGE_EPS)
    s_r, e_r, u_r, l_r = ref["start"][i], ref["end"][i], ref["unit"][i], ref["length"][i]
    s_w, e_w = res["start"][j], res["end"][j]
    a0, c0 = _in_frame(s_w, s_r, u_r)
    a1, c1 = _in_frame(e_w, s_r, u_r)
    inside = np.ones(len(i), dtype=bool)
    for along, across in ((a0, c0), (a1, c1)):
        inside &= (along >= -buffer - _EDGE_EPS) & (along <= l_r + buffer + _EDGE_EPS)
        inside &= np.abs(across) <= buffer + _EDGE_EPS
    # the rectangle alone lets a short wall lie across a short reference wall at 20 cm
    parallel = _sine(u_r, res["unit"][j]) <= math.sin(math.radians(match_angle_deg))
    covered = np.clip(np.maximum(a0, a1), 0.0, l_r) - np.clip(np.minimum(a0, a1), 0.0, l_r)
    feasible = inside & parallel & (covered >= min_coverage * l_r - _EDGE_EPS)

    def dist(a, b):
        return np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])

    same = (dist(s_r, s_w) + dist(e_r, e_w)) / 2.0
    cross = (dist(s_r, e_w) + dist(e_r, s_w)) / 2.0
    k = np.flatnonzero(feasible)
    return i[k], j[k], np.minimum(same, cross)[k], (cross < same)[k]


def _assign(i: np.ndarray, j: np.ndarray, cost: np.ndarray, assignment: str) -> np.ndarray:
    """Indices into the candidate pairs (i, j, cost) chosen so that each wall is used at most once."""
    if not len(i):
        return np.empty(0, dtype=np.intp)
    if assignment == "greedy":
        order = np.lexsort((j, i, cost))  # by distance; ties by index, so the result is stable
        used_i, used_j, chosen = set(), set(), []
        for k in order:
            if i[k] not in used_i and j[k] not in used_j:
                used_i.add(i[k])
                used_j.add(j[k])
                chosen.append(k)
        return np.sort(np.array(chosen, dtype=np.intp))
    # The assignment splits into independent problems, one per connected group of candidate
    # pairs; each is small, since a wall has candidates only in its own neighbourhood.
    rows, row_of = np.unique(i, return_inverse=True)
    cols, col_of = np.unique(j, return_inverse=True)
    n = len(rows) + len(cols)
    graph = coo_matrix((np.ones(len(i)), (row_of, len(rows) + col_of)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    pair_label = label[row_of]
    chosen = []
    order = np.argsort(pair_label, kind="stable")
    for ks in np.split(order, np.cumsum(np.bincount(pair_label))[:-1]):
        if len(ks) == 1:
            chosen.append(ks[0])
            continue
        r_ids, r = np.unique(row_of[ks], return_inverse=True)
        c_ids, c = np.unique(col_of[ks], return_inverse=True)
        # An infeasible pair costs more than all feasible pairs together, so the optimum first
        # maximises the number of matched walls, then minimises their total distance.
        penalty = 1.0 + 2.0 * float(cost[ks].sum())
        matrix = np.full((len(r_ids), len(c_ids)), penalty)
        pair = np.full((len(r_ids), len(c_ids)), -1, dtype=np.intp)
        matrix[r, c] = cost[ks]
        pair[r, c] = ks
        rr, cc = linear_sum_assignment(matrix)
        chosen.extend(k for k in pair[rr, cc] if k >= 0)
    return np.sort(np.array(chosen, dtype=np.intp))


def _row(buffer, storey, ref_wall=None, res_wall=None, *, swapped=False, cost=None) -> dict:
    """One line of the pair table; either wall may be None."""
    row = {
        "buffer": buffer,
        "storey": storey,
        "reference": None if ref_wall is None else ref_wall["id"],
        "result": None if res_wall is None else res_wall["id"],
        "matched": ref_wall is not None and res_wall is not None,
        "reference_start": None if ref_wall is None else ref_wall["start"].tolist(),
        "reference_end": None if ref_wall is None else ref_wall["end"].tolist(),
        "result_start": None,
        "result_end": None,
        "displacement": None,
        "d_length": None,
        "d_thickness": None,
        "d_height": None,
    }
    if res_wall is not None:
        a, b = (res_wall["end"], res_wall["start"]) if swapped else (res_wall["start"], res_wall["end"])
        row["result_start"], row["result_end"] = a.tolist(), b.tolist()
    if row["matched"]:
        row.update(
            displacement=float(cost),
            d_length=float(np.hypot(*(res_wall["end"] - res_wall["start"])) - np.hypot(*(ref_wall["end"] - ref_wall["start"]))),
            d_thickness=res_wall["thickness"] - ref_wall["thickness"],
            d_height=res_wall["height"] - ref_wall["height"],
        )
    return row


def _match(ref_walls, res_walls, storeys, buffer, match_angle_deg, min_coverage, assignment) -> list[dict]:
    """The pair table for one buffer (see :func:`wall_pairs`)."""
    rows = []
    for storey in storeys:
        ref = [w for w in ref_walls if w["storey"] == storey]
        res = [w for w in res_walls if w["storey"] == storey]
        partner: dict[int, tuple[int, bool, float]] = {}
        if ref and res:
            i, j, cost, swapped = _candidates(_arrays(ref), _arrays(res), buffer, match_angle_deg, min_coverage)
            for k in _assign(i, j, cost, assignment):
                partner[int(i[k])] = (int(j[k]), bool(swapped[k]), float(cost[k]))
        for a, r in enumerate(ref):
            if a in partner:
                b, swapped_ab, cost_ab = partner[a]
                rows.append(_row(buffer, storey, r, res[b], swapped=swapped_ab, cost=cost_ab))
            else:
                rows.append(_row(buffer, storey, r))
        taken = {b for b, _, _ in partner.values()}
        rows.extend(_row(buffer, storey, None, w) for b, w in enumerate(res) if b not in taken)
    return rows


def _summary(rows: list[dict], buffer: float) -> dict:
    """Eq. (11) and the mean errors of the matched pairs in ``rows``; None where undefined."""
    n_reference = sum(r["reference"] is not None for r in rows)
    n_result = sum(r["result"] is not None for r in rows)
    matched = [r for r in rows if r["matched"]]

    def mean_abs(key):
        return float(np.mean([abs(r[key]) for r in matched])) if matched else None

    return {
        "buffer": buffer,
        "matching": len(matched) / n_reference if n_reference else None,
        "n_reference": n_reference,
        "n_result": n_result,
        "n_matched": len(matched),
        "displacement": mean_abs("displacement"),
        "length": mean_abs("d_length"),
        "thickness": mean_abs("d_thickness"),
        "height": mean_abs("d_height"),
    }


def _prepare(reference: BuildingModel, result: BuildingModel, tolerances: dict):
    merge = {k: tolerances[k] for k in ("merge_angle_deg", "merge_offset_fraction", "merge_gap", "merge_thickness", "min_length")}
    _check_merge_tolerances(*merge.values())
    raw_ref = _read_walls(reference)
    raw_res = _read_walls(result)
    ref, short_ref = _normalise(raw_ref, **merge)
    res, short_res = _normalise(raw_res, **merge)
    for name, n in (("reference", short_ref), ("result", short_res)):
        if n:
            log.warning("%d %s walls shorter than %g m ignored", n, name, merge["min_length"])
    normalisation = {
        "reference": {"n_walls": len(raw_ref), "n_merged": len(ref), "n_zero_length": short_ref},
        "result": {"n_walls": len(raw_res), "n_merged": len(res), "n_zero_length": short_res},
    }
    return ref, res, normalisation


def wall_pairs(
    reference: BuildingModel | Mapping,
    result: BuildingModel | Mapping,
    buffer: float = 0.10,
    *,
    match_angle_deg: float = 5.0,
    min_coverage: float = 0.0,
    assignment: str = "hungarian",
    merge_angle_deg: float = 1.0,
    merge_offset_fraction: float = 0.25,
    merge_gap: float = 0.02,
    merge_thickness: float | None = None,
    min_length: float = 1e-3,
) -> list[dict]:
    """The raw table of wall matches for one buffer, one row per wall (for pictures).

    Both models are normalised with :func:`merge_collinear_walls` and matched as described in
    :func:`evaluate_model`.

    Parameters
    ----------
    reference, result : dict
        Building models (see the module docstring).
    buffer : float, metres
        Half-width of the matching rectangle.
    match_angle_deg, min_coverage, assignment, merge_angle_deg, merge_offset_fraction, \
merge_gap, merge_thickness, min_length
        As in :func:`evaluate_model`.

    Returns
    -------
    list of dict
        One row per normalised reference wall (matched or not), then one per unmatched result
        wall, storey by storey, with keys ``buffer``, ``storey``, ``reference`` and ``result``
        (merged ids, None when absent), ``matched``, ``reference_start``, ``reference_end``,
        ``result_start`` and ``result_end`` ([x, y] in metres; a matched result's end points
        are listed in the order paired with the reference's), ``displacement`` (mean end-point
        distance, metres) and the signed differences result minus reference ``d_length``,
        ``d_thickness``, ``d_height`` (metres; None for unmatched rows).
    """
    tolerances = dict(
        merge_angle_deg=merge_angle_deg,
        merge_offset_fraction=merge_offset_fraction,
        merge_gap=merge_gap,
        merge_thickness=merge_thickness,
        min_length=min_length,
    )
    (buffer,) = _check_match_tolerances([buffer], match_angle_deg, min_coverage, assignment)
    reference, result = as_model(reference, "reference"), as_model(result, "result")
    ref, res, _ = _prepare(reference, result, tolerances)
    return _match(ref, res, _storey_order(reference, result), buffer, match_angle_deg, min_coverage, assignment)


# --------------------------------------------------------------------------------------------
# Spaces
# --------------------------------------------------------------------------------------------


def _polygon(ring: np.ndarray, origin: np.ndarray):
    """A valid polygonal geometry of ``ring`` (shifted to ``origin``), or None if it has no area."""
    if len(ring) < 3:
        return None
    # Shapely's overlays and areas on georeferenced coordinates (~10^6 m) lose digits in
    # products of coordinates; a common local origin keeps IoU exact under translation.
    geom = shapely.Polygon(ring - origin)
    if not geom.is_valid:
        geom = shapely.make_valid(geom, method="structure", keep_collapsed=False)
    return geom if geom.area > 0 else None


def _read_spaces(model: BuildingModel) -> list[dict]:
    return [{"id": s.id, "storey": s.storey, "ring": np.asarray(s.polygon, dtype=np.float64)} for s in model.spaces]


def _space_geometries(reference: BuildingModel, result: BuildingModel):
    ref = _read_spaces(reference)
    res = _read_spaces(result)
    rings = [s["ring"] for s in ref if len(s["ring"])] or [s["ring"] for s in res if len(s["ring"])]
    origin = np.vstack(rings).min(axis=0) if rings else np.zeros(2)
    for s in ref + res:
        s["geometry"] = _polygon(s["ring"], origin)
    return ref, res


def _iou_table(ref: list[dict], res: list[dict]) -> list[dict]:
    """Best IoU of every reference space with an area against the result spaces of its storey."""
    candidates: dict = {}
    for j, space in enumerate(res):
        if space["geometry"] is not None:
            candidates.setdefault(space["storey"], []).append(j)
    best: dict[int, tuple[float, int]] = {}
    by_storey: dict = {}
    for i, space in enumerate(ref):
        if space["geometry"] is not None:
            by_storey.setdefault(space["storey"], []).append(i)
    for storey, ref_ids in by_storey.items():
        res_ids = candidates.get(storey)
        if not res_ids:
            continue
        ref_geoms = np.array([ref[i]["geometry"] for i in ref_ids], dtype=object)
        res_geoms = np.array([res[j]["geometry"] for j in res_ids], dtype=object)
        qi, qj = shapely.STRtree(res_geoms).query(ref_geoms, predicate="intersects")
        inter = shapely.area(shapely.intersection(ref_geoms[qi], res_geoms[qj]))
        # |A u B| = |A| + |B| - |A n B| spares a second overlay per pair
        union = shapely.area(ref_geoms[qi]) + shapely.area(res_geoms[qj]) - inter
        iou = inter / union
        for a, b, value in zip(qi.tolist(), qj.tolist(), iou.tolist()):
            i, j = ref_ids[a], res_ids[b]
            if value > 0 and (i not in best or (value, -j) > (best[i][0], -best[i][1])):
                best[i] = (value, j)  # ties go to the first result space
    rows = []
    for i, space in enumerate(ref):
        if space["geometry"] is None:
            continue
        value, j = best.get(i, (0.0, None))
        rows.append({"storey": space["storey"], "reference": space["id"], "result": None if j is None else res[j]["id"], "iou": float(value)})
    return rows


def space_ious(reference: BuildingModel | Mapping, result: BuildingModel | Mapping) -> list[dict]:
    """For every reference space, the result space of its storey with the highest footprint IoU.

    Parameters
    ----------
    reference, result : dict
        Building models (see the module docstring); only ``spaces`` is read.

    Returns
    -------
    list of dict
        One row per reference space with an area: ``storey``, ``reference`` (its id),
        ``result`` (the best result space's id, None if none overlaps) and ``iou`` (in [0, 1]).
        Several reference spaces may name the same result space: an under-segmented result
        is penalised through the IoU, not through exclusivity.
    """
    ref, res = _space_geometries(as_model(reference, "reference"), as_model(result, "result"))
    return _iou_table(ref, res)


def _space_metrics(reference: BuildingModel, result: BuildingModel, storeys: list, room_iou: float) -> dict:
    ref, res = _space_geometries(reference, result)
    table = _iou_table(ref, res)
    per_storey = []
    total_inter = total_union = 0.0
    for storey in storeys:
        ref_s = [s for s in ref if s["storey"] == storey]
        res_s = [s for s in res if s["storey"] == storey]
        if not ref_s and not res_s:
            continue
        a = shapely.union_all([s["geometry"] for s in ref_s if s["geometry"] is not None])
        b = shapely.union_all([s["geometry"] for s in res_s if s["geometry"] is not None])
        inter = shapely.intersection(a, b).area
        union = a.area + b.area - inter
        total_inter += inter
        total_union += union
        ious = [row["iou"] for row in table if row["storey"] == storey]
        per_storey.append(
            {
                "storey": storey,
                "n_spaces": len(res_s),
                "n_spaces_reference": len(ref_s),
                "mean_iou": float(np.mean(ious)) if ious else None,
                "footprint_iou": inter / union if union > 0 else None,
            }
        )
    ious = [row["iou"] for row in table]
    return {
        "n_spaces": len(res),
        "n_spaces_reference": len(ref),
        "mean_iou": float(np.mean(ious)) if ious else None,
        # the rooms a person would call found: one result space covers most of each
        "rooms_found": float(np.mean([v >= room_iou for v in ious])) if ious else None,
        "footprint_iou": total_inter / total_union if total_union > 0 else None,
        "n_degenerate_reference": sum(s["geometry"] is None for s in ref),
        "n_degenerate_result": sum(s["geometry"] is None for s in res),
        "storeys": per_storey,
    }


# --------------------------------------------------------------------------------------------
# Exterior walls' interior faces
# --------------------------------------------------------------------------------------------


def _inward(wall: dict, rooms, reach: float) -> float | None:
    """+1 or -1: the side of the wall's left normal its rooms lie on; None if neither or both are rooms.

    The side is the one whose strip of width ``reach`` just beyond the wall's face overlaps the
    rooms more: a reference room's polygon ends at the face (a probe at one point could fall
    between two rooms, where an interior wall meets this one).
    """
    start, end = wall["start"], wall["end"]
    length = float(np.hypot(*(end - start)))
    if rooms is None or length == 0:
        return None
    normal = np.array([-(end - start)[1], (end - start)[0]]) / length
    overlap = []
    for sign in (1.0, -1.0):
        near, far = normal * sign * wall["thickness"] / 2, normal * sign * (wall["thickness"] / 2 + reach)
        strip = shapely.Polygon([start + near, end + near, end + far, start + far])
        overlap.append(shapely.intersection(strip, rooms).area)
    if max(overlap) <= 0 or min(overlap) >= 0.5 * max(overlap):
        return None
    return 1.0 if overlap[0] > overlap[1] else -1.0


def exterior_wall_pairs(walls: list[Mapping], reference_walls: list[Mapping], *, min_length: float = 0.5,
                        min_overlap: float = 0.3, max_face_error: float = 0.3) -> list[dict]:
    """Each fitted exterior wall beside the exterior reference wall whose interior face is nearest its own.

    A diagnostic of one wall at a time (which thickness each wall took, and where its faces
    ended up), where :func:`exterior_faces` scores the building. Walls are dicts with
    ``start``, ``end`` (xy), ``thickness``, ``exterior``, and a reference wall's ``spaces``
    (its room side: the first is the left side's); a pair shares its storey where both say,
    runs parallel, overlaps by ``min_overlap`` metres along and has faces within
    ``max_face_error``. Fitted walls shorter than ``min_length`` are left out.

    Returns
    -------
    list of dict
        ``wall``, ``reference``, and along the reference's normal towards its room (metres):
        ``face`` and ``face_reference`` (the interior faces), ``centre`` and
        ``centre_reference`` (the centre-lines).

    >>> ref = {"start": [0, 0], "end": [4, 0], "thickness": 0.3, "exterior": True, "spaces": [0, -1]}
    >>> fit = {"start": [0.5, 0.02], "end": [3.5, 0.02], "thickness": 0.26, "exterior": True}
    >>> pair, = exterior_wall_pairs([fit], [ref])
    >>> round(pair["face"] - pair["face_reference"], 3), round(pair["centre"] - pair["centre_reference"], 3)
    (0.0, 0.02)
    """
    out = []
    for w in (w for w in walls if w["exterior"]):
        a, b = np.asarray(w["start"], dtype=np.float64), np.asarray(w["end"], dtype=np.float64)
        if np.hypot(*(b - a)) < min_length:
            continue
        d = (b - a) / np.linalg.norm(b - a)
        best = None
        for r in reference_walls:
            if not r["exterior"] or ("storey" in r and "storey" in w and r["storey"] != w["storey"]):
                continue
            ra, rb = np.asarray(r["start"], dtype=np.float64), np.asarray(r["end"], dtype=np.float64)
            rd = (rb - ra) / np.linalg.norm(rb - ra)
            lo, hi = sorted((ra @ rd, rb @ rd))
            if abs(abs(rd @ d) - 1) > 1e-3 or min(hi, max(a @ rd, b @ rd)) - max(lo, min(a @ rd, b @ rd)) < min_overlap:
                continue
            inward = np.array([-rd[1], rd[0]]) * (1 if r["spaces"][0] >= 0 else -1)
            pair = {"wall": w, "reference": r, "face": float(a @ inward + w["thickness"] / 2),
                    "face_reference": float(ra @ inward + r["thickness"] / 2),
                    "centre": float(a @ inward), "centre_reference": float(ra @ inward)}
            error = abs(pair["face"] - pair["face_reference"])
            if error <= max_face_error and (best is None or error < abs(best["face"] - best["face_reference"])):
                best = pair
        if best is not None:
            out.append(best)
    return out


def exterior_faces(rows: list[dict], ref_walls: list[dict], res_walls: list[dict], reference: BuildingModel,
                   tolerance: float) -> dict:
    """How far the interior face of each exterior reference wall is from its match's.

    An exterior wall is seen from inside only: its interior face is what the scan shows, its
    thickness (and so its centre-line) is measured only where openings show the outer face.
    This scores the face alone. ``rows`` are the pair table of the widest buffer; a reference
    wall whose room side cannot be told (no room polygon beside it) is left out, an unmatched
    one counts as missed.

    Returns
    -------
    dict
        ``n_reference`` (exterior walls scored), ``n_matched``, ``mean_error`` (metres, matched
        pairs), ``within`` (fraction of ``n_reference`` whose face is within ``tolerance``) and
        ``tolerance``.
    """
    ref_by_id = {w["id"]: w for w in ref_walls}
    res_by_id = {w["id"]: w for w in res_walls}
    rooms = {}
    for space in reference.spaces:
        if len(space.polygon) >= 3:
            rooms.setdefault(space.storey, []).append(shapely.Polygon(np.asarray(space.polygon, dtype=np.float64)))
    rooms = {k: shapely.union_all(v) for k, v in rooms.items()}
    errors, n_reference = [], 0
    for row in rows:
        ref = ref_by_id.get(row["reference"])
        if ref is None or not ref["exterior"]:
            continue
        side = _inward(ref, rooms.get(ref["storey"]), tolerance)
        if side is None:
            continue
        n_reference += 1
        if not row["matched"]:
            continue
        res = res_by_id[row["result"]]
        direction = ref["end"] - ref["start"]
        normal = np.array([-direction[1], direction[0]]) / np.hypot(*direction)
        # the interior face of each: the centre-line moved half the thickness toward the room
        face_ref = float(ref["start"] @ normal) + side * ref["thickness"] / 2
        mid = (np.asarray(row["result_start"]) + np.asarray(row["result_end"])) / 2
        face_res = float(mid @ normal) + side * res["thickness"] / 2
        errors.append(abs(face_res - face_ref))
    return {
        "n_reference": n_reference,
        "n_matched": len(errors),
        "mean_error": float(np.mean(errors)) if errors else None,
        "within": sum(e <= tolerance for e in errors) / n_reference if n_reference else None,
        "tolerance": tolerance,
    }


# --------------------------------------------------------------------------------------------
# The evaluation
# --------------------------------------------------------------------------------------------


def evaluate_model(
    reference: BuildingModel | Mapping,
    result: BuildingModel | Mapping,
    *,
    settings,
    assignment: str = "hungarian",
    merge_thickness: float | None = None,
    min_length: float = 1e-3,
) -> dict:
    """Compare a reconstructed building model with its reference, as in Tables 9-12.

    Walls of both models are first merged into maximal straight walls
    (:func:`merge_collinear_walls`). Then, per buffer ``b`` and per storey (storeys are
    paired by id):

    - a result wall is a candidate for a reference wall when **both its end points** lie in
      the closed rectangle around the reference centre-line grown by ``b`` on every side
      (along the axis from ``-b`` to ``length + b``, across it within ``+-b``), and the two are
      parallel within ``match_angle_deg``;
    - the distance of a pair is the mean of the two end-point distances, with the end points
      paired so that their sum is smallest (the two models may run a wall either way);
      it is also the pair's displacement error;
    - each result wall matches at most one reference wall. ``"hungarian"`` solves the
      assignment with :func:`scipy.optimize.linear_sum_assignment`: the most matches, and
      among those the smallest total distance, independent of input order. ``"greedy"`` takes
      pairs by increasing distance, the paper's "closest wall" read literally.

    Parameters
    ----------
    reference : dict
        The reference model (from the scanner simulator).
    result : dict
        The reconstructed model (from the fitting stage).
    settings : orthobim.evaluate.settings.Evaluate
        The stage's settings (``buffers``, ``match_angle_deg``, ``min_coverage``, ``merge_*``):
        buffers : sequence of float, metres
            Half-widths of the matching rectangles; the paper's 5, 10 and 20 cm by default.
        match_angle_deg : float, degrees
            Five degrees. Inside a buffer a long wall cannot turn much anyway; this excludes a
            short wall that lies across a short reference wall, and still accepts a result whose
            Manhattan frame is off by a degree or two.
        min_coverage : float
            Fraction of the reference wall's length that the result wall's projection on it must
            cover. The default 0 is the rule above alone, under which a fragment (a result wall
            much shorter than its reference, left over where the fit or the merge broke a wall)
            still matches, and shows up in the length and displacement errors instead of in the
            matching score. 0.5 turns such fragments into misses.
    assignment : {"hungarian", "greedy"}
        How the one-to-one pairs are chosen (above).
    merge_thickness, min_length
        Normalisation tolerances beside ``settings``' ``merge_*``, see
        :func:`merge_collinear_walls`; ``min_length`` (metres) also decides which walls count
        as zero-length and are ignored.

    Returns
    -------
    dict
        ``walls``: one dict per buffer with ``buffer`` (m), ``matching`` (eq. 11, matched over
        reference walls; None if the reference has no walls), ``n_reference``, ``n_result``,
        ``n_matched`` (counts of normalised walls; result walls on storeys absent from the
        reference count in ``n_result``), the mean errors of matched pairs ``displacement``,
        ``length``, ``thickness``, ``height`` (metres, absolute; None when nothing matched),
        ``storeys``, the same per storey, and ``interior`` and ``exterior``, the same for the
        reference's interior and exterior walls (without ``n_result``).
        ``exterior_faces``: the interior faces of exterior walls, see :func:`exterior_faces`.
        ``spaces``: ``n_spaces``, ``n_spaces_reference``, ``mean_iou`` (mean over reference
        spaces of the best IoU with a result space of the same storey, 0 where none
        overlaps), ``rooms_found`` (fraction of reference spaces with a best IoU of at least
        ``room_iou``), ``footprint_iou`` (area of the intersection of the union of footprints over
        the area of their union, summed over storeys), ``n_degenerate_*`` (spaces without
        area, left out of the IoU) and ``storeys``.
        ``normalisation``: per model the raw and merged wall counts and ``n_zero_length``.
        ``storeys``: ids only in the reference, only in the result.
        ``tolerances``: the values used, so a metrics file says how it was made.

    Raises
    ------
    ModelError
        If a wall or space lacks a key or holds a malformed value.
    ParamsError
        If a buffer or tolerance is out of range.
    """
    match_angle_deg, min_coverage = settings.match_angle_deg, settings.min_coverage
    merge_angle_deg, merge_offset_fraction, merge_gap = (
        settings.merge_angle_deg, settings.merge_offset_fraction, settings.merge_gap
    )
    buffers = _check_match_tolerances(settings.buffers, match_angle_deg, min_coverage, assignment)
    tolerances = dict(
        match_angle_deg=match_angle_deg,
        min_coverage=min_coverage,
        assignment=assignment,
        merge_angle_deg=merge_angle_deg,
        merge_offset_fraction=merge_offset_fraction,
        merge_gap=merge_gap,
        merge_thickness=merge_thickness,
        min_length=min_length,
    )
    reference, result = as_model(reference, "reference"), as_model(result, "result")
    ref, res, normalisation = _prepare(reference, result, tolerances)
    storeys = _storey_order(reference, result)
    ref_storeys = set(_storey_order(reference))
    res_storeys = set(_storey_order(result))
    only_ref = [s for s in storeys if s in ref_storeys and s not in res_storeys]
    only_res = [s for s in storeys if s in res_storeys and s not in ref_storeys]
    if only_ref or only_res:
        log.warning("storeys only in the reference: %s; only in the result: %s", only_ref, only_res)

    per_buffer = []
    for b in buffers:
        rows = _match(ref, res, storeys, b, match_angle_deg, min_coverage, assignment)
        if b == max(buffers):
            faces = exterior_faces(rows, ref, res, reference, settings.face_tolerance)
        summary = _summary(rows, b)
        summary["storeys"] = [
            {"storey": s, **{k: v for k, v in _summary([r for r in rows if r["storey"] == s], b).items() if k != "buffer"}}
            for s in storeys
            if any(r["storey"] == s for r in rows)
        ]
        # a scan shows an interior wall from both sides, an exterior one from inside only
        exterior = {w["id"]: bool(w["exterior"]) for w in ref}
        for kind, flag in (("interior", False), ("exterior", True)):
            part = [r for r in rows if r["reference"] is not None and exterior[r["reference"]] == flag]
            summary[kind] = {k: v for k, v in _summary(part, b).items() if k not in ("buffer", "n_result")}
        per_buffer.append(summary)
        log.info(
            "buffer %.2f m: %d of %d reference walls matched (%d result walls)",
            b,
            summary["n_matched"],
            summary["n_reference"],
            summary["n_result"],
        )
    return {
        "walls": per_buffer,
        "spaces": _space_metrics(reference, result, storeys, settings.room_iou),
        "exterior_faces": faces,
        "normalisation": normalisation,
        "storeys": {"only_in_reference": only_ref, "only_in_result": only_res},
        "tolerances": tolerances,
    }


def model_scores(model: BuildingModel, reference_file: str | Path | None, *, name: str, settings) -> dict:
    """A model's metrics file: its counts and, where the dataset has a reference, :func:`evaluate_model`'s scores.

    What the evaluate stage writes as metrics/NAME/model.json for the fitted model, and the
    evaluate_baseline stage as metrics/NAME/baseline.json for the baseline's: one function, so
    both are scored alike.

    Parameters
    ----------
    model : BuildingModel
        The model to score.
    reference_file : path-like or None
        The dataset's reference model (the simulator's ``reference.json``); a scan without
        one (None, or no such file) gets its counts only.
    name : str
        The dataset's name.
    settings : orthobim.evaluate.settings.Evaluate
        The matching tolerances (see :func:`evaluate_model`).

    Returns
    -------
    dict
        ``dataset``, ``n_walls``, ``n_spaces``, ``has_reference`` and, with a reference,
        every key of :func:`evaluate_model`'s result.
    """
    result = {"dataset": name, "n_walls": len(model.walls), "n_spaces": len(model.spaces)}
    result["has_reference"] = bool(reference_file is not None and Path(reference_file).is_file())
    if result["has_reference"]:
        scores = evaluate_model(read_model(reference_file), model, settings=settings)
        result.update(scores)
        for row in scores["walls"]:
            log.info(
                "%s: %2.0f cm buffer: matching %.3f (%d of %d), displacement %s, length %s, thickness %s, height %s",
                name, 100 * row["buffer"], row["matching"], row["n_matched"], row["n_reference"],
                *(_cm(row[k]) for k in ("displacement", "length", "thickness", "height")),
            )
    return result


def _cm(value) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} cm"
