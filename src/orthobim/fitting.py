"""Fitting the highly parameterised model to the points (the paper's section 3.4.2, Table 2).

The plan (:mod:`orthobim.floorplan`) fixes the topology: every wall lies on an axis line
between two perpendicular lines. The fit estimates, in the local Manhattan frame,

- each line's coordinate (so every wall on it moves together and the walls ending on it
  stretch: walls stay joined, parallel and perpendicular by construction);
- each wall's thickness, from its two faces where both are seen (a shared wall), or the
  model's exterior thickness where only one is (an exterior wall seen from inside);
- each space's floor and ceiling elevation, hence each wall's height, base and the heights of
  its two faces (a wall between rooms of different ceiling heights has two).

Two methods give the line coordinates and thicknesses. ``least_squares`` (the default) takes
each face at the median of its points' perpendicular coordinates, which is the robust
minimiser of the points-to-face distance and has a closed form per line. ``nelder_mead`` (the
paper's) minimises the summed robust points-to-model distance of each line's faces with
Nelder-Mead over the line's coordinate and its walls' thicknesses, started from the plan.
Either way the work is one pass over the lines, so fitting time grows linearly with walls.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import minimize

from orthobim.model import Plan
from orthobim.schema import PointClass
from orthobim.settings import Settings, choice, flag, integer, number

log = logging.getLogger("orthobim.fit_model")

METHODS = ("least_squares", "nelder_mead")


@dataclass(frozen=True)
class FitModel(Settings):
    """Settings of the ``fit_model`` stage (params group ``fit_model``).

    Parameters
    ----------
    method : {"least_squares", "nelder_mead"}
        How each wall line is fitted to its faces' points (the paper's: nelder_mead).
    xtol, ftol : float
        Nelder-Mead's tolerances on the position (metres) and the objective (Table 8: 0.0001).
    max_iter : int, iterations
        Nelder-Mead's iteration cap (Table 8: 50).
    exterior_thickness : float or None, metres
        Thickness of exterior walls; null: measured at openings' reveals, else the smallest
        shared wall (the paper).
    max_thickness : float, metres
        The thickest wall looked for in reveals.
    min_reveal_points : int, points
        Reveal points needed to measure an exterior wall.
    exterior_per_wall : bool
        false: every exterior wall takes the median of those measured at reveals.
    reveal_cluster : int, points
        The outer face is the deepest reveal point with this many others within ``noise``
        before it.
    noise : float, metres
        The scan's range noise: reveals lie beyond it; the paper's Nelder-Mead loss is
        quadratic within it.
    face_window : float, metres
        A face's own returns lie within this of it (its position is their median).
    search : float, metres
        Half-width of the band searched for a wall's face points.
    end_margin : float, metres
        Wall ends left out of the face fit (the perpendicular walls are there).
    min_face_points : int, points
        A face needs this many points to count as seen.
    slab_thickness : float, metres
        Thickness given to slabs, which are seen from one side only.
    min_wall_length : float, metres
        Shorter walls are slivers between two lines the fit merged.
    min_thickness : float, metres
        A thinner fitted wall is two faces that are one; the plan's thickness is kept.
    """

    GROUP = "fit_model"

    method: str = choice(*METHODS)
    xtol: float = number(low=0, low_open=True, unit="m")
    ftol: float = number(low=0, low_open=True)
    max_iter: int = integer(low=1, unit="iterations")
    exterior_thickness: float | None = number(low=0, low_open=True, unit="m", nullable=True)
    max_thickness: float = number(low=0, low_open=True, unit="m")
    min_reveal_points: int = integer(low=1, unit="points")
    exterior_per_wall: bool = flag()
    reveal_cluster: int = integer(low=1, unit="points")
    noise: float = number(low=0, low_open=True, unit="m")
    face_window: float = number(low=0, low_open=True, unit="m")
    search: float = number(low=0, low_open=True, unit="m")
    end_margin: float = number(low=0, unit="m")
    min_face_points: int = integer(low=1, unit="points")
    slab_thickness: float = number(low=0, low_open=True, unit="m")
    min_wall_length: float = number(low=0, unit="m")
    min_thickness: float = number(low=0, unit="m")


def _huber(r: np.ndarray, delta: float) -> np.ndarray:
    a = np.abs(r)
    return np.where(a <= delta, 0.5 * r * r, delta * (a - 0.5 * delta))


def face_points(
    plan: Plan, wall: dict, u: np.ndarray, s: np.ndarray, space: np.ndarray, search: float, end_margin: float
) -> dict[int, np.ndarray]:
    """Perpendicular coordinates of the wall points on each face of ``wall``.

    Parameters
    ----------
    u, s : ndarray of shape (n,)
        The wall points' coordinate across the wall's line and along it (local frame).
    space : ndarray of shape (n,)
        The space each wall point faces.
    search : float
        Half-width of the band around the plan's line searched for points, metres.
    end_margin : float
        Length kept clear at each end, where the perpendicular walls' faces are.

    Returns
    -------
    dict
        Side (-1 negative, +1 positive) to the ``u`` values of that face's points.
    """
    line = plan.lines[wall["line"]]
    lo, hi = sorted((plan.lines[wall["start_line"]]["coord"], plan.lines[wall["end_line"]]["coord"]))
    band = (np.abs(u - line["coord"]) <= search) & (s >= lo + end_margin) & (s <= hi - end_margin)
    faces = {}
    for side, sp in zip((-1, 1), wall["spaces"]):
        if sp >= 0:
            faces[side] = u[band & (space == sp)]
    return faces


def face_position(u: np.ndarray, *, window: float, rounds: int = 2) -> float:
    """Where a face is: the median of its points, re-taken within ``window`` of itself.

    A plain median is pulled outward by the few points beyond a face (window reveals, a
    bookshelf's back) and inward by clutter against it; trimming to the points near the first
    estimate leaves only the face's own returns.
    """
    f = float(np.median(u))
    for _ in range(rounds):
        near = u[np.abs(u - f) <= window]
        if len(near) == 0:
            break
        f = float(np.median(near))
    return f


def reveal_depths(u: np.ndarray, face: float, outward: int, max_thickness: float, *, noise: float) -> np.ndarray:
    """How deep into an exterior wall each point beyond its inner face lies, metres.

    Seen from inside, a wall shows one face; but the jambs, sill and head of a window or an
    outside door span its whole depth. The points beyond the inner face (by more than
    ``noise``) and within ``max_thickness`` of it are those reveals.
    """
    depth = (u - face) * outward
    return depth[(depth > noise) & (depth <= max_thickness)]


def outer_face(depths: np.ndarray, min_points: int, cluster: int, *, window: float) -> float | None:
    """The outer face behind the reveals: the deepest depth with ``cluster`` others within ``window`` before it.

    A jamb is seen more and more obliquely towards the outer face, so its points thin out
    there and a high quantile of their depths falls short of it (by 2-4 cm on the
    benchmark's buildings); the deepest point that still has neighbours does not, while a
    stray mixed pixel beyond has none. None with fewer than ``min_points`` depths.
    """
    if len(depths) < max(min_points, cluster + 1):
        return None
    r = np.sort(depths)
    dense = np.flatnonzero(r[cluster:] - r[:-cluster] <= window)
    return float(r[dense[-1] + cluster]) if len(dense) else None


def fit_line(
    faces_by_wall: list[dict[int, np.ndarray]],
    coord0: float,
    thickness0: list[float],
    exterior_thickness: list[float],
    method: str,
    xtol: float,
    ftol: float,
    max_iter: int,
    min_face_points: int,
    *,
    min_thickness: float,
    face_window: float,
    noise: float,
) -> tuple[float, list[float], list[dict]]:
    """The coordinate of one line and the thickness of each of its walls.

    Parameters
    ----------
    faces_by_wall : list of dict
        Per wall on the line, side (-1, +1) to the perpendicular coordinates of its face points.
    coord0 : float
        The line's coordinate in the plan.
    thickness0 : list of float
        The walls' thickness in the plan (kept for a wall with no face seen).
    exterior_thickness : list of float
        Per wall, the thickness to give it if only one of its faces is seen.
    min_thickness : float
        A fitted thickness below this is no wall's: the plan's (or the exterior one) is kept.
    face_window : float
        A face's own returns lie within this of it, metres (see :func:`face_position`).
    noise : float
        The scan's range noise, metres: Nelder-Mead's robust loss is quadratic within it.

    Returns
    -------
    coord : float
    thickness : list of float
    report : list of dict
        Per wall: face positions, support counts, RMS residual.
    """
    faces_by_wall = [{k: v for k, v in f.items() if len(v) >= min_face_points} for f in faces_by_wall]
    medians = [{k: face_position(v, window=face_window) for k, v in faces.items()} for faces in faces_by_wall]
    centres, weights = [], []
    for faces, med in zip(faces_by_wall, medians):
        if -1 in med and 1 in med and med[1] > med[-1]:
            centres.append(0.5 * (med[-1] + med[1]))
            weights.append(len(faces[-1]) + len(faces[1]))
    if centres:
        coord = float(np.average(centres, weights=weights))
    else:
        one_sided = [
            (m[k] - k * t_ext / 2.0, len(f[k]))
            for m, f, t_ext in zip(medians, faces_by_wall, exterior_thickness)
            for k in m
        ]
        coord = float(np.average([c for c, _ in one_sided], weights=[w for _, w in one_sided])) if one_sided else coord0
    thickness = []
    for med, t0, t_ext in zip(medians, thickness0, exterior_thickness):
        if -1 in med and 1 in med and med[1] > med[-1]:
            thickness.append(med[1] - med[-1])
        elif med:
            _, f = next(iter(med.items()))
            thickness.append(2.0 * abs(coord - f) if centres else t_ext)
        else:
            thickness.append(t0)

    if method == "nelder_mead":
        coord, thickness = _nelder_mead_line(faces_by_wall, coord, thickness, xtol, ftol, max_iter, noise)
    elif method != "least_squares":
        raise ValueError(f"fit method must be one of {METHODS}, not {method!r}")
    # two faces that are really one (both sides' points on the same face), or a one-sided wall
    # whose line sits on its face, give no real thickness: keep the plan's, or the exterior one
    thickness = [
        t if t >= min_thickness else max(t0 if t0 >= min_thickness else t_ext, min_thickness)
        for t, t0, t_ext in zip(thickness, thickness0, exterior_thickness)
    ]

    report = []
    for faces, t in zip(faces_by_wall, thickness):
        res = [v - (coord + k * t / 2.0) for k, v in faces.items()]
        r = np.concatenate(res) if res else np.empty(0)
        r = r[np.abs(r) <= face_window]  # the face's own returns, as face_position counts them
        report.append({
            "faces": {int(k): face_position(v, window=face_window) for k, v in faces.items()},
            "n_points": int(len(r)),
            "residual": float(np.sqrt(np.mean(r * r))) if len(r) else None,
        })
    return coord, thickness, report


def _nelder_mead_line(faces_by_wall, coord, thickness, xtol, ftol, max_iter, delta):
    """Nelder-Mead over (line coordinate, thickness of each two-faced wall)."""
    free = [i for i, f in enumerate(faces_by_wall) if -1 in f and 1 in f]
    if not any(faces_by_wall):
        return coord, thickness
    n_total = sum(len(v) for f in faces_by_wall for v in f.values())
    # the robust loss is quadratic within the range noise ``delta``, linear beyond

    def objective(x):
        c = x[0]
        t = list(thickness)
        for j, i in enumerate(free):
            t[i] = abs(x[1 + j])
        total = 0.0
        for f, ti in zip(faces_by_wall, t):
            for k, v in f.items():
                total += _huber(v - (c + k * ti / 2.0), delta).sum()
        return total / n_total

    x0 = np.array([coord] + [thickness[i] for i in free])
    res = minimize(objective, x0, method="Nelder-Mead", options={"xatol": xtol, "fatol": ftol * 1e-4, "maxiter": max_iter * len(x0)})
    t = list(thickness)
    for j, i in enumerate(free):
        t[i] = float(abs(res.x[1 + j]))
    return float(res.x[0]), t


def space_elevations(points: pd.DataFrame) -> dict[int, dict]:
    """Each space's floor and ceiling elevation: the median z of its floor and ceiling points.

    A space with no ceiling points (a scan without the ceiling, a cropped export) takes the top
    of its own walls as its ceiling (``ceiling_source`` "walls"), as separate_levels takes a
    storey's highest point; with no wall points either, None (the storey's ceiling).
    """
    labelled = points[(points["space"] >= 0) & points["class"].isin((PointClass.FLOOR, PointClass.CEILING))]
    stats = labelled.groupby(["space", "class"])["z"].agg(["median", "size"])
    walls = points[(points["space"] >= 0) & (points["class"] == PointClass.WALL)]
    wall_top = walls.groupby("space")["z"].max()
    out = {}
    for s in np.unique(points["space"].to_numpy()):
        if s < 0:
            continue
        floor = stats.loc[(s, PointClass.FLOOR)] if (s, PointClass.FLOOR) in stats.index else None
        ceiling = stats.loc[(s, PointClass.CEILING)] if (s, PointClass.CEILING) in stats.index else None
        top = float(wall_top.loc[s]) if ceiling is None and s in wall_top.index else None
        out[int(s)] = {
            "floor": float(floor["median"]) if floor is not None else None,
            "ceiling": float(ceiling["median"]) if ceiling is not None else top,
            "ceiling_source": "ceiling" if ceiling is not None else ("walls" if top is not None else None),
            "n_floor": int(floor["size"]) if floor is not None else 0,
            "n_ceiling": int(ceiling["size"]) if ceiling is not None else 0,
        }
    return out


def _model_exterior_thickness(given: float | None, pooled: float | None, shared: list[float]) -> float | None:
    """The thickness of walls seen from one side: given, else the outer face of all exterior
    walls' reveals together, else the smallest fitted shared wall (the paper's rule); None if
    there is none of these."""
    if given is not None:
        return given
    if pooled is not None:
        return pooled
    return min(shared) if shared else None


def fit_plan(plan: Plan, local_xy: np.ndarray, points: pd.DataFrame, *, settings: FitModel) -> dict:
    """Fit one storey's plan to its points; returns the fitted lines and walls (local frame).

    Parameters
    ----------
    plan : Plan
        The storey's floor plan.
    local_xy : ndarray of shape (n, 2)
        The storey's points in the local frame.
    points : DataFrame
        The same points with z, ``class`` and ``space``.
    settings : FitModel
        The stage's settings, :class:`FitModel`; what some of them do here:
        exterior_thickness : float or None
            Thickness of walls seen from one side. None measures it: from the reveals of the
            wall's openings (all exterior walls' reveals together, or each wall's own with
            ``exterior_per_wall``), else the smallest fitted shared-wall thickness, as the paper does.
        max_thickness : float
            The thickest wall looked for in reveals, metres.
        min_reveal_points : int
            Reveal points needed to measure a wall's thickness from them.
        exterior_per_wall : bool
            Give each exterior wall with enough reveals its own measured thickness; by default
            every exterior wall takes the one measured from all reveals together, which is
            steadier (a wall whose windows were seen obliquely shows little of their depth) and
            keeps collinear pieces of one outer wall on one centre-line.
        reveal_cluster : int
            See :func:`outer_face` (``cluster``).
        face_window, noise : float
            See :func:`fit_line`; a point is a reveal's beyond ``noise`` of the face, and the outer
            face's points cluster within ``noise`` (:func:`outer_face`'s ``window``).

    Returns
    -------
    dict
        ``lines`` (with fitted ``coord``), ``walls`` (with ``thickness``, ``thickness_source``,
        ``n_points``, ``residual``, ``faces``), ``exterior_thickness`` (the model-wide value)
        and ``exterior_source``.
    """
    p = settings
    exterior_thickness, method, xtol, ftol, max_iter = p.exterior_thickness, p.method, p.xtol, p.ftol, p.max_iter
    search, end_margin, min_face_points = p.search, p.end_margin, p.min_face_points
    max_thickness, min_reveal_points, min_thickness = p.max_thickness, p.min_reveal_points, p.min_thickness
    exterior_per_wall, reveal_cluster, face_window, noise = p.exterior_per_wall, p.reveal_cluster, p.face_window, p.noise
    is_wall = points["class"].to_numpy() == PointClass.WALL
    wall_xy = local_xy[is_wall]
    wall_space = points["space"].to_numpy()[is_wall]
    by_line: dict[int, list[int]] = {}
    for i, w in enumerate(plan.walls):
        by_line.setdefault(w["line"], []).append(i)

    # the wall points sorted across each axis once, so that each line looks at its own band
    # only: the fit stays linear in the number of walls
    across = {axis: np.argsort(wall_xy[:, 1 - axis], kind="stable") for axis in (0, 1)}
    across_u = {axis: wall_xy[order, 1 - axis] for axis, order in across.items()}
    faces = {}
    for line_index, walls in by_line.items():
        axis = plan.lines[line_index]["axis"]
        order, u_sorted = across[axis], across_u[axis]
        coord = plan.lines[line_index]["coord"]
        lo, hi = np.searchsorted(u_sorted, [coord - search, coord + search], side="left")
        band = order[lo:hi]
        u, s = wall_xy[band, 1 - axis], wall_xy[band, axis]
        for i in walls:
            faces[i] = face_points(plan, plan.walls[i], u, s, wall_space[band], search, end_margin)

    # exterior walls with openings: their reveals tell their thickness
    measured, depths = {}, []
    for i, f in faces.items():
        seen = {k: v for k, v in f.items() if len(v) >= min_face_points}
        if len(seen) == 1:
            (side, u_face), = seen.items()
            d = reveal_depths(u_face, face_position(u_face, window=face_window), -side, max_thickness, noise=noise)
            t = outer_face(d, min_reveal_points, reveal_cluster, window=noise)
            if t is not None:
                measured[i] = t
                depths.append(d)
    # every reveal ends at the outer face: together they show it best
    pooled = outer_face(np.concatenate(depths), min_reveal_points, reveal_cluster, window=noise) if depths else None

    # shared lines first: their thicknesses give the paper's exterior thickness if nothing else does
    shared_t: list[float] = []
    fitted: dict[int, tuple[float, list[float], list[dict]]] = {}
    order = sorted(by_line, key=lambda k: all(plan.walls[i]["exterior"] for i in by_line[k]))
    source = "params" if exterior_thickness is not None else ("reveals" if measured else "smallest_shared")
    for line_index in order:
        walls = by_line[line_index]
        default = _model_exterior_thickness(exterior_thickness, pooled, shared_t)
        if default is None:  # no shared wall fitted yet: the plan's own estimate
            default = float(np.median([plan.walls[i]["thickness"] for i in walls]))
        per_wall = [measured.get(i, default) if (exterior_per_wall and exterior_thickness is None) else default
                    for i in walls]
        coord, thickness, report = fit_line(
            [faces[i] for i in walls],
            plan.lines[line_index]["coord"],
            [plan.walls[i]["thickness"] for i in walls],
            per_wall,
            method,
            xtol,
            ftol,
            max_iter,
            min_face_points,
            min_thickness=min_thickness,
            face_window=face_window,
            noise=noise,
        )
        fitted[line_index] = (coord, thickness, report)
        shared_t += [t for t, r in zip(thickness, report) if len(r["faces"]) == 2]

    t_exterior = _model_exterior_thickness(exterior_thickness, pooled, shared_t)
    lines = [dict(line) for line in plan.lines]
    walls = [dict(w) for w in plan.walls]
    for line_index, (coord, thickness, report) in fitted.items():
        lines[line_index]["coord"] = coord
        for i, t, r in zip(by_line[line_index], thickness, report):
            if len(r["faces"]) == 2:
                how = "faces"
            elif len(r["faces"]) == 1:
                how = "reveals" if (i in measured and exterior_thickness is None and exterior_per_wall) else source
            else:
                how = "plan"
            walls[i].update(thickness=float(t), thickness_source=how, n_points=r["n_points"], residual=r["residual"],
                            faces=r["faces"])
    return {"lines": lines, "walls": walls, "exterior_thickness": t_exterior, "exterior_source": source,
            "n_reveal_walls": len(measured)}


def _wall_box(a: np.ndarray, b: np.ndarray, thickness: float):
    from shapely.geometry import LineString

    return LineString([a, b]).buffer(thickness / 2.0, cap_style="flat")


def assemble_storey(
    plan: Plan, fit: dict, elevations: dict[int, dict], storey_floor: float, storey_ceiling: float, min_wall_length: float
):
    """The storey's walls, spaces and slabs in the local frame, from its fitted lines.

    A wall shorter than ``min_wall_length`` is left out: two lines of the plan that the fit
    put in one place leave such a sliver between them.

    Returns
    -------
    walls, spaces, slabs : lists of dict
        Local-frame geometry (see :func:`orthobim.model.model_to_world` for the world form).
    """
    import shapely
    from shapely.geometry import Polygon

    fitted = Plan(storey=plan.storey, lines=fit["lines"], walls=fit["walls"], polygons=plan.polygons)
    walls, boxes = [], []
    for w in fitted.walls:
        a, b = fitted.wall_segment(w)
        if np.linalg.norm(b - a) < min_wall_length:
            continue
        sides = [elevations.get(s, {}) if s >= 0 else {} for s in w["spaces"]]
        floors = [e["floor"] for e in sides if e.get("floor") is not None]
        ceilings = [e["ceiling"] for e in sides if e.get("ceiling") is not None]
        base = min(floors) if floors else storey_floor
        top = max(ceilings) if ceilings else storey_ceiling
        face_heights = [
            (e["ceiling"] - base) if e.get("ceiling") is not None else None for e in sides
        ]
        walls.append({
            **{k: w[k] for k in ("id", "spaces", "exterior", "thickness")},
            "thickness_source": w.get("thickness_source", "plan"),
            "storey": plan.storey,
            "start": a.tolist(),
            "end": b.tolist(),
            "length": float(np.linalg.norm(b - a)),
            "height": float(top - base),
            "base": float(base),
            "face_heights": face_heights,
            "n_points": w.get("n_points", 0),
            "residual": w.get("residual"),
            "line": fit["lines"][w["line"]]["id"],
            "start_line": fit["lines"][w["start_line"]]["id"],
            "end_line": fit["lines"][w["end_line"]]["id"],
        })
        boxes.append(_wall_box(a, b, w["thickness"]))
    # the centre-line polygons follow their fitted lines: rebuild them from the moved coordinates
    moved = _move_polygons(plan, fit)
    wall_union = shapely.union_all(boxes) if boxes else Polygon()
    spaces, slabs = [], []
    for s, centre_poly in sorted(moved.items()):
        interior = centre_poly.difference(wall_union)
        if interior.geom_type != "Polygon":
            interior = max(getattr(interior, "geoms", [interior]), key=lambda g: g.area) if not interior.is_empty else centre_poly
        e = elevations.get(s, {})
        floor = e.get("floor") if e.get("floor") is not None else storey_floor
        ceiling = e.get("ceiling") if e.get("ceiling") is not None else storey_ceiling
        ring = [list(map(float, c)) for c in interior.exterior.coords[:-1]]
        spaces.append({
            "id": int(s), "storey": plan.storey, "polygon": ring,
            "centreline_polygon": [list(map(float, c)) for c in centre_poly.exterior.coords[:-1]],
            "floor": float(floor), "ceiling": float(ceiling), "area": float(interior.area),
        })
        slabs.append({"id": f"s{plan.storey}-{s}-floor", "storey": plan.storey, "kind": "floor", "space": int(s),
                      "polygon": ring, "top": float(floor), "bottom": None})
        slabs.append({"id": f"s{plan.storey}-{s}-ceiling", "storey": plan.storey, "kind": "ceiling", "space": int(s),
                      "polygon": ring, "top": None, "bottom": float(ceiling)})
    return walls, spaces, slabs


def _move_polygons(plan: Plan, fit: dict) -> dict:
    """Each centre-line polygon with its edges moved onto their lines' fitted coordinates."""
    from orthobim.footprints import polygon_from_edge_coords
    from orthobim.footprints import rectilinear_edges

    old = {(line["axis"], round(line["coord"], 6)): i for i, line in enumerate(plan.lines)}
    out = {}
    for s, poly in plan.polygons.items():
        edges = rectilinear_edges(poly)
        coords = []
        for e in edges:
            i = old.get((e["axis"], round(e["coord"], 6)))
            coords.append(fit["lines"][i]["coord"] if i is not None else e["coord"])
        moved = polygon_from_edge_coords(edges, coords)
        out[s] = moved if moved is not None else poly
    return out


def fit_model(
    plans: list[Plan],
    local_xyz: np.ndarray,
    cls: np.ndarray,
    space: np.ndarray,
    storey: np.ndarray,
    storeys: list[dict],
    z0: float,
    *,
    settings: FitModel,
) -> tuple[list, list, list, dict]:
    """Fit every storey's plan; returns local walls, spaces, slabs and a report.

    ``storeys`` is the storey table of separate_levels (world z); ``z0`` is the local frame's
    origin height, subtracted so that everything here is local. ``settings`` is the stage's
    :class:`FitModel`.
    """
    walls, spaces, slabs, report = [], [], [], {"storeys": {}}
    table = {int(s["id"]): s for s in storeys}
    for plan in plans:
        sel = storey == plan.storey
        pts = pd.DataFrame({"z": local_xyz[sel, 2], "class": cls[sel], "space": space[sel]})
        fit = fit_plan(plan, local_xyz[sel, :2], pts, settings=settings)
        elevations = space_elevations(pts)
        info = table.get(plan.storey, {})
        floor = float(info.get("floor", np.nanmedian(local_xyz[sel, 2]) + z0)) - z0
        ceiling = float(info.get("ceiling", np.nanmax(local_xyz[sel, 2]) + z0)) - z0
        w, s, sl = assemble_storey(plan, fit, elevations, floor, ceiling, settings.min_wall_length)
        for slab in sl:
            if slab["kind"] == "floor":
                slab["bottom"] = slab["top"] - settings.slab_thickness
            else:
                slab["top"] = slab["bottom"] + settings.slab_thickness
        walls += w
        spaces += s
        slabs += sl
        report["storeys"][int(plan.storey)] = {
            "walls": len(w),
            "exterior_thickness": fit["exterior_thickness"],
            "exterior_source": fit["exterior_source"],
            "walls_with_reveals": fit["n_reveal_walls"],
            "mean_residual": float(np.nanmean([x["residual"] for x in w if x.get("residual") is not None])) if w else None,
            "unsupported_walls": sum(1 for x in w if not x.get("n_points")),
        }
        log.info("storey %d: %d walls fitted (%s)", plan.storey, len(w), settings.method)
    return walls, spaces, slabs, report
