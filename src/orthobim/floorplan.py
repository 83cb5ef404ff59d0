"""The parametric floor plan (the paper's section 3.4.1, eqs. 9-10, Fig. 15).

Each space's footprint is placed by Nelder-Mead over its centre (Xc, Yc) so that it holds as
many of the space's points as possible (objective 9). The point count is a step function of
the centre, so it is smoothed: each point counts ``expit(d / softness)`` where ``d`` is its
signed distance to the footprint's boundary (positive inside). Then the facing parallel edges
of adjacent spaces (objective 10) are replaced by their middle line, where that does not
worsen objective 9, and edges with no partner become exterior walls, half a provisional
thickness outside the face. Coordinates of edges that lie on one line are snapped together,
so the plan is a set of axis lines; every wall is a piece of one line between two others:

- a *line* is an axis (0: along x, at constant y; 1: along y, at constant x) and a coordinate;
- a *wall* lies on a line between two perpendicular lines, with the space on its negative
  side and the space on its positive side (-1 for outside);
- a *junction* is where walls meet.

Moving a line moves every wall on it and stretches the walls ending on it, which is what
keeps the plan's walls joined, parallel and perpendicular through the model fit.
All of this happens in the local Manhattan frame (:mod:`orthobim.frame`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.optimize import minimize
from scipy.special import expit
from shapely.affinity import translate
from shapely.geometry import Polygon

from orthobim.footprints import polygon_from_edge_coords, rectilinear_edges
from orthobim.model import Footprint, Plan
from orthobim.settings import Settings, integer, number

log = logging.getLogger("orthobim.place_floorplan")


@dataclass(frozen=True)
class PlaceFloorplan(Settings):
    """Settings of the ``place_floorplan`` stage (params group ``place_floorplan``).

    Parameters
    ----------
    seed : int
        The project's seed (params ``seed``): draws the points objective 9 counts.
    xtol, ftol : float
        Nelder-Mead's tolerances on the position (metres) and the objective (Table 8: 0.0001).
    max_iter : int, iterations
        Nelder-Mead's iteration cap (Table 8: 50).
    softness : float, metres
        Soft margin of objective 9, so Nelder-Mead sees a slope.
    sample_points : int, points
        Points per space counted by objective 9.
    max_wall_gap : float, metres
        Facing edges at most this far apart are one wall's two faces.
    min_overlap : float, metres
        And overlap by at least this.
    snap_tolerance : float, metres
        Edges closer than this lie on one line.
    exterior_thickness : float, metres
        Provisional thickness of walls seen from one side, until fit_model measures them.
    """

    GROUP = "place_floorplan"

    seed: int = integer(low=0, param="seed")
    xtol: float = number(low=0, low_open=True, unit="m")
    ftol: float = number(low=0, low_open=True)
    max_iter: int = integer(low=1, unit="iterations")
    softness: float = number(low=0, low_open=True, unit="m")
    sample_points: int = integer(low=1, unit="points")
    max_wall_gap: float = number(low=0, unit="m")
    min_overlap: float = number(low=0, unit="m")
    snap_tolerance: float = number(low=0, unit="m")
    exterior_thickness: float = number(low=0, low_open=True, unit="m")


# --- objective 9: placing each footprint -------------------------------------------------


def signed_distance(polygon: Polygon, xy: np.ndarray) -> np.ndarray:
    """Distance of each point to the polygon's boundary, positive inside, metres."""
    d = shapely.distance(polygon.exterior, shapely.points(xy))
    return np.where(shapely.contains_xy(polygon, xy[:, 0], xy[:, 1]), d, -d)


def outside_fraction(polygon: Polygon, xy: np.ndarray, softness: float) -> float:
    """Objective 9 for one space, normalised: the (smoothed) fraction of its points outside."""
    if softness <= 0:
        return float(1.0 - shapely.contains_xy(polygon, xy[:, 0], xy[:, 1]).mean())
    return float(1.0 - expit(signed_distance(polygon, xy) / softness).mean())


def place_footprint(
    polygon: Polygon,
    xy: np.ndarray,
    xtol: float,
    ftol: float,
    max_iter: int,
    softness: float,
    step: float,
    pinned: tuple[bool, bool] = (False, False),
) -> tuple[Polygon, dict]:
    """Nelder-Mead over the footprint's centre, starting at the centroid of the space's points.

    Parameters
    ----------
    polygon : Polygon
        The space's footprint (local frame).
    xy : ndarray of shape (n, 2)
        The space's points (a sample is enough).
    xtol, ftol, max_iter
        Nelder-Mead's tolerances on the centre (metres) and on objective 9, and its iteration cap.
    softness : float
        Width of the soft margin, metres.
    step : float
        Size of the initial simplex, metres: large enough that the search sees past the
        footprint's own grid cell.
    pinned : (bool, bool)
        Whether x and y are fixed (an edge lies on a wall face: see
        :func:`orthobim.footprints.pinned_axes`); the search moves the centre along the others.
        The paper's grid footprints have no faces and move both ways.

    Returns
    -------
    Polygon, dict
        The placed footprint and a report (start, end, shift, iterations, objective before/after).

    The smoothing is for the search only. Each face's points count about half at the edge,
    so the smoothed optimum leans toward the room's more densely scanned side; objective 9
    itself (the share of points inside) decides whether the move is made, and a tie keeps the
    footprint where it was found.
    """
    centre0 = np.asarray(polygon.centroid.coords[0])
    free = np.flatnonzero(~np.asarray(pinned, dtype=bool))
    start = np.where(np.asarray(pinned, dtype=bool), centre0, xy.mean(axis=0))

    def at(values):
        centre = centre0.copy()
        centre[free] = values
        return centre

    def objective(centre):
        return outside_fraction(translate(polygon, *(centre - centre0)), xy, softness)

    def inside(centre):
        return 1.0 - outside_fraction(translate(polygon, *(centre - centre0)), xy, 0.0)

    best, iterations, converged = centre0, 0, True
    if len(free):
        simplex = np.vstack([start[free], start[free] + step * np.eye(len(free))])
        res = minimize(
            lambda v: objective(at(v)),
            start[free],
            method="Nelder-Mead",
            options={"xatol": xtol, "fatol": ftol, "maxiter": max_iter, "initial_simplex": simplex},
        )
        iterations, converged = int(res.nit), bool(res.success)
        if res.fun <= objective(centre0) and inside(at(res.x)) > inside(centre0):
            best = at(res.x)
    placed = translate(polygon, *(best - centre0))
    return placed, {
        "start": start.tolist(),
        "centre": best.tolist(),
        "shift": (best - centre0).tolist(),
        "pinned": [bool(v) for v in pinned],
        "iterations": iterations,
        "converged": converged,
        "objective_start": objective(start),
        "objective": objective(best),
    }


# --- objective 10: shared walls as middle lines ------------------------------------------


def facing_pairs(
    footprints: dict[int, Polygon], adjacent: list[tuple[int, int]], max_gap: float, min_overlap: float,
    same_line: float = 0.0,
) -> list[dict]:
    """Facing parallel edges of adjacent spaces: the two faces of a shared wall.

    Edges within ``same_line`` of each other (touching, or overlapping by less) are a shared
    wall too, whose thickness the footprints did not see: both rooms' edges went onto one of
    its faces (a face shadowed from one room, its points given to that room). The fit measures
    where its two faces are.

    Returns
    -------
    list of dict
        ``a``, ``b`` (spaces, ``a`` on the edge's negative side), ``axis``, ``centre`` (the
        middle line), ``gap`` (the wall's thickness as seen), ``lo``, ``hi`` (the overlap),
        ``edge_a``, ``edge_b`` (edge indices in each footprint).
    """
    edges = {s: rectilinear_edges(p) for s, p in footprints.items()}
    pairs = []
    for s, t in adjacent:
        if s not in edges or t not in edges:
            continue
        for i, e in enumerate(edges[s]):
            for j, f in enumerate(edges[t]):
                if e["axis"] != f["axis"] or e["side"] != -f["side"]:
                    continue
                gap = (f["coord"] - e["coord"]) * e["side"]  # > 0 when f lies in front of e
                lo, hi = max(e["lo"], f["lo"]), min(e["hi"], f["hi"])
                if (0.0 < gap <= max_gap or abs(gap) <= same_line) and hi - lo >= min_overlap:
                    a, b = (s, t) if e["side"] > 0 else (t, s)
                    pairs.append({
                        "a": a, "b": b, "axis": e["axis"], "centre": 0.5 * (e["coord"] + f["coord"]),
                        "gap": max(gap, 0.0), "lo": lo, "hi": hi,
                        "edge": {s: i, t: j},
                    })
    return pairs


def centreline_polygons(
    footprints: dict[int, Polygon],
    pairs: list[dict],
    exterior_offset: float,
    points_xy: dict[int, np.ndarray],
) -> tuple[dict[int, Polygon], dict[int, dict]]:
    """Move every edge to its wall's centre-line: the middle line where shared, else outward.

    An edge facing several partners moves to the overlap-weighted mean of their middle lines;
    an edge's unshared length counts at ``exterior_offset`` outside the face. A move that
    would lose points of the space (objective 9 worse) is not made. Where the moves together
    break the polygon or lose points (the sides of a notch narrower than twice the offset
    cross when both move out), they are made one at a time, smallest first, each kept if the
    polygon stays whole and loses no points: a corridor's long sides still reach the walls it
    shares, whatever a notch in it does. The report says how many edges moved of how many.
    """
    out, report = {}, {}
    for s, poly in footprints.items():
        edges = rectilinear_edges(poly)
        coords = []
        for i, e in enumerate(edges):
            length = e["hi"] - e["lo"]
            shared = [(p["hi"] - p["lo"], p["centre"]) for p in pairs if p["edge"].get(s) == i]
            covered = min(sum(w for w, _ in shared), length)
            weights = [w for w, _ in shared] + [length - covered]
            values = [c for _, c in shared] + [e["coord"] + e["side"] * exterior_offset]
            coords.append(float(np.average(values, weights=weights)) if sum(weights) > 0 else e["coord"])
        xy = points_xy.get(s)

        def outside(polygon):
            if polygon is None:
                return np.inf
            return outside_fraction(polygon, xy, 0.0) if xy is not None else 0.0

        before = outside(poly)
        moved = polygon_from_edge_coords(edges, coords)
        after = outside(moved)
        n_moved = sum(c != e["coord"] for c, e in zip(coords, edges))
        if after > before + 1e-9:
            current = [e["coord"] for e in edges]
            for i in sorted(range(len(edges)), key=lambda k: abs(coords[k] - edges[k]["coord"])):
                attempt = current[:i] + [coords[i]] + current[i + 1:]
                if outside(polygon_from_edge_coords(edges, attempt)) <= before + 1e-9:
                    current = attempt
            n_moved = sum(c != e["coord"] for c, e in zip(current, edges))
            moved = polygon_from_edge_coords(edges, current) if n_moved else None
            after = outside(moved)
        out[s] = moved if moved is not None else poly
        report[s] = {"moved": moved is not None, "edges_moved": int(n_moved if moved is not None else 0),
                     "edges": len(edges), "outside_before": before,
                     "outside_after": after if np.isfinite(after) else None}
    return out, report


# --- the plan as lines, walls and junctions ----------------------------------------------


def _cluster_1d(values: np.ndarray, weights: np.ndarray, tol: float) -> np.ndarray:
    """Weighted mean of each run of sorted values closer than ``tol``; returns each value's cluster value."""
    order = np.argsort(values, kind="stable")
    out = np.empty_like(values)
    start = 0
    sorted_v = values[order]
    for k in range(1, len(values) + 1):
        if k == len(values) or sorted_v[k] - sorted_v[k - 1] > tol:
            idx = order[start:k]
            out[idx] = np.average(values[idx], weights=np.maximum(weights[idx], 1e-9))
            start = k
    return out


def snap_polygons(polygons: dict[int, Polygon], tol: float) -> dict[int, Polygon]:
    """Snap edge coordinates within ``tol`` of each other to one line, per axis."""
    items = [(s, i, e) for s, p in polygons.items() for i, e in enumerate(rectilinear_edges(p))]
    if not items:
        return dict(polygons)
    new = {}
    for axis in (0, 1):
        sel = [(s, i, e) for s, i, e in items if e["axis"] == axis]
        if not sel:
            continue
        values = np.array([e["coord"] for _, _, e in sel])
        weights = np.array([e["hi"] - e["lo"] for _, _, e in sel])
        for (s, i, _), v in zip(sel, _cluster_1d(values, weights, tol)):
            new[(s, i)] = float(v)
    out = {}
    for s, p in polygons.items():
        edges = rectilinear_edges(p)
        moved = polygon_from_edge_coords(edges, [new[(s, i)] for i in range(len(edges))])
        out[s] = moved if moved is not None else p
    return out


def build_plan(storey: int, polygons: dict[int, Polygon], pairs: list[dict], exterior_thickness: float, tol: float) -> Plan:
    """Lines, walls and junctions of a storey from its snapped centre-line polygons.

    Every maximal run of a line with the same space on each side becomes one wall. The
    thickness of a shared wall is the mean gap of the facing edges it came from.
    """
    plan = Plan(storey=storey, polygons=dict(polygons))
    pieces = []  # (axis, coord, lo, hi, space, side)
    for s, p in polygons.items():
        for e in rectilinear_edges(p):
            pieces.append((e["axis"], e["coord"], e["lo"], e["hi"], s, e["side"]))
    line_index: dict[tuple[int, float], int] = {}

    def line_of(axis, coord):
        key = (axis, round(coord, 6))
        if key not in line_index:
            line_index[key] = len(plan.lines)
            plan.lines.append({"id": f"s{storey}-{'yx'[axis]}{len(plan.lines)}", "axis": axis, "coord": float(coord)})
        return line_index[key]

    by_line: dict[tuple[int, float], list] = {}
    for piece in pieces:
        by_line.setdefault((piece[0], round(piece[1], 6)), []).append(piece)
    perpendicular = {axis: sorted({round(pc[1], 6) for pc in pieces if pc[0] != axis}) for axis in (0, 1)}
    for (axis, coord), items in sorted(by_line.items()):
        cuts = sorted({round(v, 6) for it in items for v in (it[2], it[3])})
        runs = []
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            mid = 0.5 * (lo + hi)
            neg = next((it[4] for it in items if it[5] > 0 and it[2] <= mid <= it[3]), -1)
            pos = next((it[4] for it in items if it[5] < 0 and it[2] <= mid <= it[3]), -1)
            if neg == -1 and pos == -1:
                continue
            if runs and runs[-1][1] == lo and runs[-1][2:] == [neg, pos]:
                runs[-1][1] = hi
            else:
                runs.append([lo, hi, neg, pos])
        for lo, hi, neg, pos in runs:
            gaps = [p["gap"] for p in pairs if {p["a"], p["b"]} == {neg, pos} and p["axis"] == axis]
            exterior = neg == -1 or pos == -1
            plan.walls.append({
                "id": f"s{storey}-w{len(plan.walls)}",
                "line": line_of(axis, coord),
                "start_line": line_of(1 - axis, _nearest(perpendicular[axis], lo)),
                "end_line": line_of(1 - axis, _nearest(perpendicular[axis], hi)),
                "spaces": [int(neg), int(pos)],
                "exterior": exterior,
                "thickness": float(np.mean(gaps)) if gaps else float(exterior_thickness),
            })
    return plan


def _nearest(values: list[float], v: float) -> float:
    if not values:
        return v
    i = int(np.argmin(np.abs(np.asarray(values) - v)))
    return float(values[i])


def place_floorplan(
    local_xy: np.ndarray,
    cls: np.ndarray,
    space: np.ndarray,
    footprints: dict[int, Footprint],
    adjacent: list[tuple[int, int]],
    rng: np.random.Generator,
    *,
    settings: PlaceFloorplan,
) -> tuple[list[Plan], dict]:
    """The parametric floor plan of every storey.

    Parameters
    ----------
    local_xy : ndarray of shape (n, 2)
        All points in the Manhattan frame.
    cls, space : ndarray of shape (n,)
        Their predicted class and space.
    footprints : dict of int to :class:`orthobim.model.Footprint`
        From :func:`orthobim.footprints.extract_footprints` (local polygons).
    adjacent : list of (int, int)
        Edges of the room adjacency graph.
    rng : numpy Generator
        Draws the sample of each space's points that objective 9 counts.
    settings : PlaceFloorplan
        The stage's settings: Nelder-Mead's ``xtol``, ``ftol``, ``max_iter`` (Table 8); the
        soft margin of objective 9, ``softness`` (metres, also Nelder-Mead's initial step);
        ``sample_points`` (at most this many points per space enter objective 9);
        ``max_wall_gap`` and ``min_overlap`` (facing edges at most this far apart, overlapping
        by at least this, are the two faces of one wall, metres); ``snap_tolerance`` (edge
        coordinates closer than this lie on one line, metres); ``exterior_thickness``
        (provisional thickness of walls seen from one side, metres). Its ``seed`` is the
        stage's, for ``rng``.

    Returns
    -------
    plans, report
    """
    from orthobim.schema import PointClass

    p = settings
    xtol, ftol, max_iter, softness, sample_points = p.xtol, p.ftol, p.max_iter, p.softness, p.sample_points
    max_wall_gap, min_overlap = p.max_wall_gap, p.min_overlap
    snap_tolerance, exterior_thickness = p.snap_tolerance, p.exterior_thickness
    storeys = sorted({f.storey for f in footprints.values()})
    plans, report = [], {"spaces": {}, "storeys": {}}
    ceiling = cls == PointClass.CEILING
    for st in storeys:
        placed, samples = {}, {}
        for s, f in sorted(footprints.items()):
            if f.storey != st:
                continue
            mine = np.flatnonzero((space == s) & ceiling)
            if len(mine) < 3:
                mine = np.flatnonzero(space == s)
            if len(mine) > sample_points:
                mine = np.sort(rng.choice(mine, sample_points, replace=False))
            samples[s] = local_xy[mine]
            placed[s], rep = place_footprint(f.polygon, samples[s], xtol, ftol, max_iter, softness, step=softness,
                                             pinned=f.pinned)
            report["spaces"][int(s)] = rep
        ids = set(placed)
        pairs = facing_pairs(placed, [(a, b) for a, b in adjacent if a in ids and b in ids], max_wall_gap, min_overlap,
                             same_line=snap_tolerance)
        centred, moves = centreline_polygons(placed, pairs, exterior_thickness / 2.0, samples)
        for s, m in moves.items():
            report["spaces"][int(s)]["middle_lines"] = m
        snapped = snap_polygons(centred, snap_tolerance)
        plan = build_plan(st, snapped, pairs, exterior_thickness, snap_tolerance)
        report["storeys"][int(st)] = {
            "spaces": len(placed),
            "shared_edges": len(pairs),
            "lines": len(plan.lines),
            "walls": len(plan.walls),
            "exterior_walls": sum(w["exterior"] for w in plan.walls),
        }
        log.info("storey %d: %d spaces, %d shared edges, %d walls on %d lines", st, len(placed), len(pairs), len(plan.walls), len(plan.lines))
        plans.append(plan)
    return plans, report
