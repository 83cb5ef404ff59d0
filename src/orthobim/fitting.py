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
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import minimize

from orthobim.model import Plan
from orthobim.schema import PointClass
from orthobim.settings import Settings, choice, flag, integer, names, number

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
        Forces the thickness of every wall seen from one side (source ``params``); null: the
        evidence chain (see :func:`fit_plan`).
    assumed_exterior_thickness : float or None, metres
        The thickness assumed for a wall seen from one side where no wall of the building shows
        its outer face (source ``assumed``); null: the smallest fitted shared wall, the paper's
        rule (source ``smallest_shared``).
    max_thickness : float, metres
        The thickest wall looked for in reveals and façades.
    min_exterior_thickness : float, metres
        An outer face nearer the interior face than this is not one: the tail of a noisy scan's
        returns beyond the face, or a board's edge. Such evidence is dropped (the fit report
        counts those walls per storey, ``walls_with_thin_evidence``), and the chain goes on.
    min_reveal_points : int, points
        Reveal points needed to measure an exterior wall.
    exterior_per_wall : bool
        true: each exterior wall with evidence of its own (reveals, else a façade) takes it, the
        others the building's median of those; false: every exterior wall takes that median.
    reveal_cluster : int, points
        The outer face is first put at the deepest reveal point with this many others within
        ``noise`` before it.
    reveal_span : float, metres
        Then at the end of the reveal depths in the last ``reveal_span`` before it (twice their
        mean less the span's start), which the range noise does not push outward.
    reveal_classes : tuple of str
        The classes a reveal's points may have: the jambs are walls, but a window's head is a
        horizontal face seen from below, often called ceiling, and a deep sill's edge clutter
        (``[wall]``: wall points only, as first written).
    facade_extent : float, metres
        Façade points (an outer face seen through another opening) locate a wall's outer face
        if they span this much along the wall and in height (10th to 90th percentile).
    noise : float, metres
        The scan's range noise: reveals lie beyond it; the paper's Nelder-Mead loss is
        quadratic within it.
    face_window : float, metres
        A face's own returns lie within this of it (its position is their median).
    face_reach : float, metres
        A wall's face has points within this of the lowest and of the highest of its wall's
        points: where the plane most of them are on does not reach down so far (glass or blinds
        in a window's recess), the face is the densest plane that reaches both (:func:`wall_face`).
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
    ceiling_below_walls : float, metres
        A space's ceiling points whose median lies more than this below the top of its walls
        are no ceiling (cabinet tops and window heads called ceiling, in a scan without one):
        the walls' top is its ceiling (see :func:`space_elevations`).
    cover_cell, min_cover : float
        ``parse_spaces``' own: a space's ceiling points at its walls' top covering less than
        ``min_cover`` of its scanned cells (``cover_cell`` metres square) are no ceiling seen,
        but the cut edges of its walls and a few points beside them: the walls' top is its ceiling.
    """

    GROUP = "fit_model"

    method: str = choice(*METHODS)
    xtol: float = number(low=0, low_open=True, unit="m")
    ftol: float = number(low=0, low_open=True)
    max_iter: int = integer(low=1, unit="iterations")
    exterior_thickness: float | None = number(low=0, low_open=True, unit="m", nullable=True)
    assumed_exterior_thickness: float | None = number(low=0, low_open=True, unit="m", nullable=True)
    max_thickness: float = number(low=0, low_open=True, unit="m")
    min_exterior_thickness: float = number(low=0, unit="m")
    min_reveal_points: int = integer(low=1, unit="points")
    exterior_per_wall: bool = flag()
    reveal_cluster: int = integer(low=1, unit="points")
    reveal_span: float = number(low=0, low_open=True, unit="m")
    reveal_classes: tuple = names(choices=("ceiling", "floor", "wall", "clutter"))
    facade_extent: float = number(low=0, low_open=True, unit="m")
    noise: float = number(low=0, low_open=True, unit="m")
    face_window: float = number(low=0, low_open=True, unit="m")
    face_reach: float = number(low=0, low_open=True, unit="m")
    search: float = number(low=0, low_open=True, unit="m")
    end_margin: float = number(low=0, unit="m")
    min_face_points: int = integer(low=1, unit="points")
    slab_thickness: float = number(low=0, low_open=True, unit="m")
    min_wall_length: float = number(low=0, unit="m")
    min_thickness: float = number(low=0, unit="m")
    ceiling_below_walls: float = number(low=0, low_open=True, unit="m")
    cover_cell: float = number(low=0, low_open=True, unit="m", param="parse_spaces.cover_cell")
    min_cover: float = number(low=0, high=1, param="parse_spaces.min_cover")


def _huber(r: np.ndarray, delta: float) -> np.ndarray:
    a = np.abs(r)
    return np.where(a <= delta, 0.5 * r * r, delta * (a - 0.5 * delta))


def face_points(
    plan: Plan, wall: dict, u: np.ndarray, s: np.ndarray, space: np.ndarray, search: float, end_margin: float, *,
    z: np.ndarray, window: float, reach: float, min_points: int,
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
    z : ndarray of shape (n,)
        The points' heights. A face whose points do not reach down to the wall's foot is the
        plane that reaches its foot and top (:func:`wall_face`), and its points are that
        plane's only (not glass or blinds in a window's recess behind it, nor shelving in front).
    window, reach, min_points
        See :func:`wall_face`.

    Returns
    -------
    dict
        Side (-1 negative, +1 positive) to the ``u`` values of that face's points.
    """
    line = plan.lines[wall["line"]]
    lo, hi = sorted((plan.lines[wall["start_line"]]["coord"], plan.lines[wall["end_line"]]["coord"]))
    band = (np.abs(u - line["coord"]) <= search) & (s >= lo + end_margin) & (s <= hi - end_margin)
    extent = tuple(np.quantile(z[band], [0.01, 0.99])) if band.any() else None
    faces = {}
    for side, sp in zip((-1, 1), wall["spaces"]):
        if sp < 0:
            continue
        on = band & (space == sp)
        faces[side] = u[on]
        if extent is not None and on.sum() >= min_points:
            dominant = face_position(u[on], window=window)
            face = wall_face(u[on], z[on], window=window, reach=reach, min_points=min_points, extent=extent)
            if face != dominant:
                faces[side] = u[on][np.abs(u[on] - face) <= window]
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


def wall_face(u: np.ndarray, h: np.ndarray, *, window: float, reach: float, min_points: int,
              extent: tuple[float, float]) -> float:
    """Where a wall's face is among the points that face one room: a plane from its foot to its top.

    The face is first where most of the points are (:func:`face_position`). But glass or a
    blind in a window's recess is a plane too, behind the face, and where windows fill much
    of a wall it holds more points than the face around them; furniture and shelving in
    front of a face can outnumber it too. A wall's face reaches the wall's foot and its top,
    a window's plane does not reach down to the floor, nor furniture up to the top. So where
    the first estimate has fewer than ``min_points`` points within ``reach`` of the wall's
    lowest point, the face is the plane (a band ``2 * window`` wide) holding the most points
    of those that have ``min_points`` near both ends of the wall (``extent``: its lowest and
    highest points); the first estimate if none has. A face hidden at its foot keeps its place.

    Parameters
    ----------
    u, h : ndarray of shape (n,)
        The points' coordinate across the wall and their height.
    window : float
        A plane's points lie within this of it, metres.
    reach : float
        Metres from the wall's ends in height.
    min_points : int
    extent : (float, float)
        The heights of the wall's foot and top (of all its points).

    >>> h = np.r_[np.linspace(0.8, 2.5, 60), np.linspace(0.0, 3.0, 40)]
    >>> u = np.r_[np.full(60, 0.20), np.full(40, 0.33)]  # glass behind, the face in front
    >>> round(wall_face(u, h, window=0.05, reach=0.3, min_points=3, extent=(0.0, 3.0)), 2)
    0.33
    """
    face = face_position(u, window=window)
    if int(((np.abs(u - face) <= window) & (h <= extent[0] + reach)).sum()) >= min_points:
        return face
    order = np.argsort(u, kind="stable")
    v = u[order]
    low = np.r_[0, np.cumsum(h[order] <= extent[0] + reach)]
    high = np.r_[0, np.cumsum(h[order] >= extent[1] - reach)]
    end = np.searchsorted(v, v + 2.0 * window, side="right")
    start = np.arange(len(v))
    ok = (low[end] - low[start] >= min_points) & (high[end] - high[start] >= min_points)
    if not ok.any():
        return face
    i = int(np.argmax(np.where(ok, end - start, -1)))
    return face_position(v[i:end[i]], window=window)


def reveal_depths(u: np.ndarray, face: float, outward: int, max_thickness: float, *, noise: float) -> np.ndarray:
    """How deep into an exterior wall each point beyond its inner face lies, metres.

    Seen from inside, a wall shows one face; but the jambs, sill and head of a window or an
    outside door span its whole depth. The points beyond the inner face (by more than
    ``noise``) and within ``max_thickness`` of it are those reveals.
    """
    depth = (u - face) * outward
    return depth[(depth > noise) & (depth <= max_thickness)]


def outer_face(depths: np.ndarray, min_points: int, cluster: int, *, window: float, span: float) -> float | None:
    """The outer face behind the reveals: where their depths end, metres from the inner face.

    A jamb is seen more and more obliquely towards the outer face, so its points thin out
    there and a high quantile of their depths falls short of it (by 2-4 cm on the
    benchmark's buildings). The deepest depth with ``cluster`` others within ``window`` before
    it does not, and a stray mixed pixel beyond has none; but it lies in the tail that the
    range noise spreads beyond the face, farther out the noisier the scan and the more points
    there are (+6.5 mm at 4 mm noise, +20 mm at 10 mm on ten simulated buildings). So the end
    is then taken from the depths in the last ``span`` before it: spread evenly over ``[a, t]``, their
    mean is ``(a + t) / 2`` whatever the noise, which blurs both ends alike; hence
    ``t = 2 * mean - a``, iterated with ``a = t - span``. Never beyond the first estimate: a
    plane at the end (a window frame, a façade) would pull the mean out. None with fewer than
    ``min_points`` depths.

    >>> depths = np.linspace(0.0, 0.3, 301)
    >>> round(outer_face(depths, 40, 10, window=0.02, span=0.08), 3)
    0.3
    """
    if len(depths) < max(min_points, cluster + 1):
        return None
    r = np.sort(depths)
    dense = np.flatnonzero(r[cluster:] - r[:-cluster] <= window)
    if not len(dense):
        return None
    first = float(r[dense[-1] + cluster])
    r = r[r <= first + window]  # the noise tail of the face, not the strays beyond it
    t = first
    for _ in range(3):
        top = r[r >= t - span]
        if len(top) < cluster:
            break
        t = min(2.0 * float(top.mean()) - (t - span), first)
    return t


def facade_depth(depths: np.ndarray, along: np.ndarray, z: np.ndarray, *, min_points: int, window: float,
                 extent: float) -> float | None:
    """An outer face seen directly: a plane parallel to the wall among points beyond its inner face.

    From inside, a wall's outer face shows only through an opening of another wall (across
    an L-shaped building's inner corner, through an entrance door). Its points share one depth
    while spreading along the wall and in height; a reveal's (a jamb at one position along the
    wall, a sill or head at one height) spread in depth instead.

    Parameters
    ----------
    depths, along, z : ndarray of shape (n,), metres
        The points' depth beyond the inner face, position along the wall and height.
    min_points : int
        Points the plane needs, within ``window`` of its depth.
    window : float
        Half-width of the plane's band of depths (the range noise).
    extent : float
        The plane spans at least this along the wall and in height (10th to 90th percentile).

    Returns
    -------
    float or None
        The plane's depth (the median of its points), or None where no such plane is seen. A
        plane is the densest band of depths ``2 * window`` wide, holding more points than the
        two bands of that width either side of it together (evenly spread depths hold as many).
    """
    if len(depths) < min_points:
        return None
    order = np.argsort(depths, kind="stable")
    r = depths[order]
    width = 2.0 * window
    n_in = np.searchsorted(r, r + width, side="right") - np.arange(len(r))
    i = int(np.argmax(n_in))
    inside, lo, hi = int(n_in[i]), r[i], r[i] + width
    below = np.searchsorted(r, lo, side="left") - np.searchsorted(r, lo - width, side="left")
    above = np.searchsorted(r, hi + width, side="right") - np.searchsorted(r, hi, side="right")
    if inside < min_points or inside <= below + above:
        return None
    sel = order[i:i + inside]
    spread = lambda v: float(np.quantile(v, 0.9) - np.quantile(v, 0.1))  # noqa: E731
    if spread(along[sel]) < extent or spread(z[sel]) < extent:
        return None
    return float(np.median(depths[sel]))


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
        Per wall: face positions, support counts, RMS residual, and ``how`` its thickness was
        found: ``shared`` (its two faces), ``collinear`` (one face, twice its distance to the
        line that shared walls on it fixed), ``exterior`` (one face, ``exterior_thickness``
        given) or ``plan`` (no face: the plan's).
    """
    faces_by_wall = [{k: v for k, v in f.items() if len(v) >= min_face_points} for f in faces_by_wall]
    medians = [{k: face_position(v, window=face_window) for k, v in faces.items()} for faces in faces_by_wall]
    # an exterior thickness below min_thickness gives way to the plan's before the line is placed,
    # not after: a wall seen from one side keeps its face where it was seen, whatever its thickness
    too_thin = [t_ext < min_thickness for t_ext in exterior_thickness]
    exterior_thickness = [max(t0 if t0 >= min_thickness else t_ext, min_thickness) if thin else t_ext
                          for t_ext, t0, thin in zip(exterior_thickness, thickness0, too_thin)]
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
    thickness, how = [], []
    for med, t0, t_ext, thin in zip(medians, thickness0, exterior_thickness, too_thin):
        if -1 in med and 1 in med and med[1] > med[-1]:
            thickness.append(med[1] - med[-1])
            how.append("shared")
        elif med:
            _, f = next(iter(med.items()))
            thickness.append(2.0 * abs(coord - f) if centres else t_ext)
            how.append("collinear" if centres else "plan" if thin else "exterior")
        else:
            thickness.append(t0)
            how.append("plan")

    if method == "nelder_mead":
        coord, thickness = _nelder_mead_line(faces_by_wall, coord, thickness, xtol, ftol, max_iter, noise)
    elif method != "least_squares":
        raise ValueError(f"fit method must be one of {METHODS}, not {method!r}")
    # two faces that are really one (both sides' points on the same face), or a one-sided wall
    # whose line sits on its face, give no real thickness: keep the plan's, or the exterior one
    how = [h if t >= min_thickness else ("plan" if t0 >= min_thickness else "exterior")
           for h, t, t0 in zip(how, thickness, thickness0)]
    thickness = [
        t if t >= min_thickness else max(t0 if t0 >= min_thickness else t_ext, min_thickness)
        for t, t0, t_ext in zip(thickness, thickness0, exterior_thickness)
    ]

    report = []
    for faces, t, h in zip(faces_by_wall, thickness, how):
        res = [v - (coord + k * t / 2.0) for k, v in faces.items()]
        r = np.concatenate(res) if res else np.empty(0)
        r = r[np.abs(r) <= face_window]  # the face's own returns, as face_position counts them
        report.append({
            "faces": {int(k): face_position(v, window=face_window) for k, v in faces.items()},
            "n_points": int(len(r)),
            "residual": float(np.sqrt(np.mean(r * r))) if len(r) else None,
            "how": h,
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


def walls_top(z: np.ndarray, bin_size: float, min_run: float) -> float:
    """How high a room's own walls reach, from the heights ``z`` of its wall points.

    From their median height up, in slices ``bin_size`` high, a slice is the walls' where it
    holds at least half as many points as the median slice; the top is where the last run of
    such slices at least ``min_run`` high ends. Above it lie stray returns, and the points of a
    higher room's face of a shared wall that were given this room (thinner than its own walls),
    with a dense line where that room's ceiling meets its wall: a run too short to be a wall.

    >>> round(walls_top(np.linspace(0.0, 3.0, 3001), 0.02, 0.1), 3)
    3.0
    >>> z = np.r_[np.linspace(0.0, 3.0, 3001), np.linspace(3.0, 3.5, 60), np.full(20, 3.4)]
    >>> round(walls_top(z, 0.02, 0.1), 2)  # a neighbour's face above, and its ceiling's corner
    3.0
    """
    lo = float(np.median(z))
    n = int(np.ceil((float(np.max(z)) - lo) / bin_size))
    if n < 2:
        return float(np.max(z))
    counts, edges = np.histogram(z, bins=n, range=(lo, lo + n * bin_size))
    full = float(np.median(counts))
    dense = np.r_[False, counts >= 0.5 * full, False]
    starts = np.flatnonzero(~dense[:-1] & dense[1:])
    ends = np.flatnonzero(dense[:-1] & ~dense[1:])
    long = (ends - starts) * bin_size >= min_run - 1e-9
    end = int(ends[long][-1] if long.any() else ends[-1])  # the slice after the run
    # the wall ends inside the slice that holds less than a full one's, as far up as its share
    last = counts[end - 1] / full
    if last < 1.0:
        top = edges[end - 1] + bin_size * last
    else:
        top = edges[end] + (bin_size * counts[end] / full if end < n else 0.0)
    return float(min(top, np.max(z)))


def space_elevations(points: pd.DataFrame, mid: float | None = None, *, ceiling_below_walls: float,
                     bin_size: float, cover_cell: float = 0.0, min_cover: float = 0.0) -> dict[int, dict]:
    """Each space's floor and ceiling elevation: the median z of its floor and ceiling points.

    With ``mid`` (the storey's mid-height), only floor points below it and ceiling points above
    it count: where a room's ceiling was cropped away, a few of its floor points called ceiling
    would otherwise make a ceiling at floor level.

    A space with no ceiling points (a scan without the ceiling, a cropped export) takes the top
    of its own walls (:func:`walls_top`, in slices ``bin_size`` high, a run of them
    ``ceiling_below_walls`` high) as its ceiling (``ceiling_source`` "walls"), as
    separate_levels takes a storey's highest point; with no wall points either, None (the
    storey's ceiling). So does a space whose ceiling points lie more than
    ``ceiling_below_walls`` below its walls' top, for a ceiling lies above its
    walls: those points are the tops of cabinets and the heads of windows the classifier called
    ceiling, in a room whose ceiling was not scanned. And so does a space whose ceiling points
    lie at its walls' top (within ``ceiling_below_walls``) and (with ``x``, ``y`` in ``points``)
    cover less than ``min_cover`` of the cells of ``cover_cell`` metres its other points are
    in, away from its walls' cells: in a scan cut below the ceiling, the cut edges of its walls
    and what the scan caught beside them. A few ceiling points above the walls' top are the
    ceiling's, where the walls were seen thinning out below it.
    """
    labelled = points[(points["space"] >= 0) & points["class"].isin((PointClass.FLOOR, PointClass.CEILING))]
    if mid is not None:
        above = labelled["z"] > mid
        labelled = labelled[(above & (labelled["class"] == PointClass.CEILING)) | (~above & (labelled["class"] == PointClass.FLOOR))]
    stats = labelled.groupby(["space", "class"])["z"].agg(["median", "size"])
    walls = points[(points["space"] >= 0) & (points["class"] == PointClass.WALL)]
    wall_top = walls.groupby("space")["z"].agg(lambda z: walls_top(z.to_numpy(), bin_size, ceiling_below_walls))
    cover = {}
    if min_cover > 0 and {"x", "y"} <= set(points.columns):
        # cells off the walls: a wall's cut edge called ceiling lies on the wall's own cells
        def cells(part):
            return pd.MultiIndex.from_arrays([part["space"].to_numpy(),
                                              np.floor(part["x"].to_numpy() / cover_cell).astype(np.int64),
                                              np.floor(part["y"].to_numpy() / cover_cell).astype(np.int64)]).unique()
        on_walls = cells(walls)
        for name, part in (("all", points[(points["space"] >= 0) & (points["class"] != PointClass.WALL)]),
                           ("ceiling", labelled[labelled["class"] == PointClass.CEILING])):
            off = cells(part).difference(on_walls)
            cover[name] = pd.Series(off.get_level_values(0)).value_counts()
    out = {}
    for s in np.unique(points["space"].to_numpy()):
        if s < 0:
            continue
        floor = stats.loc[(s, PointClass.FLOOR)] if (s, PointClass.FLOOR) in stats.index else None
        ceiling = stats.loc[(s, PointClass.CEILING)] if (s, PointClass.CEILING) in stats.index else None
        top = float(wall_top.loc[s]) if s in wall_top.index else None
        if ceiling is not None and top is not None and ceiling["median"] < top - ceiling_below_walls:
            ceiling = None
        if (ceiling is not None and cover and top is not None and ceiling["median"] <= top + ceiling_below_walls
                and cover["ceiling"].get(s, 0) < min_cover * cover["all"].get(s, 0)):
            ceiling = None
        top = top if ceiling is None else None
        out[int(s)] = {
            "floor": float(floor["median"]) if floor is not None else None,
            "ceiling": float(ceiling["median"]) if ceiling is not None else top,
            "ceiling_source": "ceiling" if ceiling is not None else ("walls" if top is not None else None),
            "n_floor": int(floor["size"]) if floor is not None else 0,
            "n_ceiling": int(ceiling["size"]) if ceiling is not None else 0,
        }
    return out


def prepare_plan(plan: Plan, local_xy: np.ndarray, points: pd.DataFrame, *, settings: FitModel) -> dict:
    """Each wall's face points, and what its points beyond show of the outer face of a wall seen from one side.

    The evidence is gathered per line and side (the pieces of one straight outer wall, one
    per room, share a line and so a centre-line: they get one thickness, and their interior
    faces stay where they were measured): first the reveals of the openings in its pieces
    (:func:`outer_face`), else a façade (:func:`facade_depth`) among the wall points beyond the
    face that are not its room's (its room's are its reveals).

    Returns
    -------
    dict
        ``faces`` (wall index to :func:`face_points`' dict) and ``evidence`` (wall index, for
        the walls seen from one side with evidence, to ``{"thickness", "source", "n_points"}``,
        source ``reveals`` or ``facade``).
    """
    p = settings
    is_wall = points["class"].to_numpy() == PointClass.WALL
    wall_xy = local_xy[is_wall]
    wall_space = points["space"].to_numpy()[is_wall]
    wall_z = points["z"].to_numpy()[is_wall]
    by_line: dict[int, list[int]] = {}
    for i, w in enumerate(plan.walls):
        by_line.setdefault(w["line"], []).append(i)

    # the wall points sorted across each axis once, so that each line looks at its own band
    # only: the fit stays linear in the number of walls
    across = {axis: np.argsort(wall_xy[:, 1 - axis], kind="stable") for axis in (0, 1)}
    across_u = {axis: wall_xy[order, 1 - axis] for axis, order in across.items()}
    # the points a reveal may be made of (jambs, and a window head called ceiling), sorted likewise
    codes = [int(PointClass[c.upper()]) for c in p.reveal_classes]
    revealing = np.isin(points["class"].to_numpy(), codes) & (points["space"].to_numpy() >= 0)
    reveal_xy = local_xy[revealing]
    reveal_across = {axis: np.argsort(reveal_xy[:, 1 - axis], kind="stable") for axis in (0, 1)}
    reveal_u = {axis: reveal_xy[order, 1 - axis] for axis, order in reveal_across.items()}
    faces, groups = {}, {}
    for line_index, walls in by_line.items():
        axis = plan.lines[line_index]["axis"]
        order, u_sorted = across[axis], across_u[axis]
        coord = plan.lines[line_index]["coord"]
        lo, hi = np.searchsorted(u_sorted, [coord - p.search, coord + p.search], side="left")
        band = order[lo:hi]
        u, s, z, space = wall_xy[band, 1 - axis], wall_xy[band, axis], wall_z[band], wall_space[band]
        for i in walls:
            wall = plan.walls[i]
            faces[i] = face_points(plan, wall, u, s, space, p.search, p.end_margin, z=z, window=p.face_window,
                                   reach=p.face_reach, min_points=p.min_face_points)
            seen = {k: v for k, v in faces[i].items() if len(v) >= p.min_face_points}
            if len(seen) != 1:
                continue
            (side, u_face), = seen.items()
            face = face_position(u_face, window=p.face_window)
            room = wall["spaces"][(side + 1) // 2]
            a, b = sorted((plan.lines[wall["start_line"]]["coord"], plan.lines[wall["end_line"]]["coord"]))
            beyond = (space != room) & (s >= a + p.end_margin) & (s <= b - p.end_margin)
            depth = (u[beyond] - face) * -side
            keep = (depth > p.noise) & (depth <= p.max_thickness)
            g = groups.setdefault((line_index, side), {"walls": [], "reveals": [], "depth": [], "along": [], "z": []})
            g["walls"].append(i)
            # a reveal lies inside the wall, whatever room its points were given: the outer half
            # of a jamb lies beyond the wall's cells, where any room's label may have spread (points
            # no room claims are the outside's, a façade's)
            r_lo, r_hi = np.searchsorted(reveal_u[axis], [coord - p.search, coord + p.search], side="left")
            r_band = reveal_across[axis][r_lo:r_hi]
            r_s = reveal_xy[r_band, axis]
            r_along = (r_s >= a + p.end_margin) & (r_s <= b - p.end_margin)
            g["reveals"].append(reveal_depths(reveal_xy[r_band, 1 - axis][r_along], face, -side, p.max_thickness,
                                              noise=p.noise))
            g["depth"].append(depth[keep])
            g["along"].append(s[beyond][keep])
            g["z"].append(z[beyond][keep])

    evidence, thin = {}, 0
    for g in groups.values():
        reveals, depth = np.concatenate(g["reveals"]), np.concatenate(g["depth"])
        # the reveals first, else the façade; each measured only if the one before gave nothing usable
        measures = (
            ("reveals", len(reveals), lambda: outer_face(reveals, p.min_reveal_points, p.reveal_cluster,
                                                         window=p.noise, span=p.reveal_span)),
            ("facade", len(depth), lambda: facade_depth(depth, np.concatenate(g["along"]), np.concatenate(g["z"]),
                                                        min_points=p.min_face_points, window=p.noise,
                                                        extent=p.facade_extent)),
        )
        for source, n_points, measure in measures:
            t = measure()
            if t is None:
                continue
            if t < p.min_exterior_thickness:  # a noisy scan's tail beyond the face, or a board's edge
                thin += len(g["walls"])
                continue
            for i in g["walls"]:
                evidence[i] = {"thickness": t, "source": source, "n_points": int(n_points)}
            break
    return {"faces": faces, "evidence": evidence, "thin_evidence": thin}


def measured_median(prepared: list[dict]) -> float | None:
    """The median thickness of the walls whose own evidence measured it (over every storey given)."""
    values = [e["thickness"] for prep in prepared for e in prep["evidence"].values()]
    return float(np.median(values)) if values else None


def fit_plan(plan: Plan, local_xy: np.ndarray, points: pd.DataFrame, *, settings: FitModel,
             prepared: dict | None = None, building_median: float | None = None) -> dict:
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
            Thickness of walls seen from one side; None: the evidence chain below.
        exterior_per_wall : bool
            Give each wall seen from one side its own evidence where it has some; false: the
            building's median for all of them.
        assumed_exterior_thickness : float or None
            Where no wall of the building has evidence; None: the smallest fitted shared wall.
        max_thickness, min_reveal_points, reveal_cluster, reveal_span, reveal_classes, facade_extent
            See :func:`prepare_plan`, :func:`outer_face` and :func:`facade_depth`.
        face_window, noise : float
            See :func:`fit_line`; a point is a reveal's beyond ``noise`` of the face, and the outer
            face's points cluster within ``noise`` (:func:`outer_face`'s ``window``).
    prepared : dict, optional
        :func:`prepare_plan`'s result for this storey (made here if not given).
    building_median : float, optional
        The median of the measured walls of the whole building (:func:`measured_median`); this
        storey's if not given.

    Returns
    -------
    dict
        ``lines`` (with fitted ``coord``), ``walls`` (with ``thickness``, ``thickness_source``,
        ``n_points``, ``residual``, ``faces``), ``building_median`` and ``n_reveal_walls``,
        ``n_facade_walls``. A wall seen from one side has ``thickness_source`` ``params``
        (``exterior_thickness`` given), ``reveals`` or ``facade`` (its own line's evidence),
        ``building_median``, ``assumed`` or ``smallest_shared`` (the paper's rule), or
        ``collinear`` where a shared wall fixed its line; one seen from both sides ``shared``;
        one not seen ``plan``.
    """
    p = settings
    prepared = prepared if prepared is not None else prepare_plan(plan, local_xy, points, settings=settings)
    faces, evidence = prepared["faces"], prepared["evidence"]
    if building_median is None:
        building_median = measured_median([prepared])
    by_line: dict[int, list[int]] = {}
    for i, w in enumerate(plan.walls):
        by_line.setdefault(w["line"], []).append(i)

    # shared lines first: their thicknesses give the paper's exterior thickness if nothing else does
    shared_t: list[float] = []
    fitted: dict[int, tuple[float, list[float], list[dict]]] = {}
    chosen: dict[int, str] = {}
    order = sorted(by_line, key=lambda k: all(plan.walls[i]["exterior"] for i in by_line[k]))
    for line_index in order:
        walls = by_line[line_index]
        per_wall = []
        for i in walls:
            if p.exterior_thickness is not None:
                t, how = p.exterior_thickness, "params"
            elif p.exterior_per_wall and i in evidence:
                t, how = evidence[i]["thickness"], evidence[i]["source"]
            elif building_median is not None:
                t, how = building_median, "building_median"
            elif p.assumed_exterior_thickness is not None:
                t, how = p.assumed_exterior_thickness, "assumed"
            elif shared_t:
                t, how = min(shared_t), "smallest_shared"
            else:  # no shared wall fitted yet: the plan's own estimate
                t, how = float(plan.walls[i]["thickness"]), "plan"
            per_wall.append(t)
            chosen[i] = how
        coord, thickness, report = fit_line(
            [faces[i] for i in walls],
            plan.lines[line_index]["coord"],
            [plan.walls[i]["thickness"] for i in walls],
            per_wall,
            p.method,
            p.xtol,
            p.ftol,
            p.max_iter,
            p.min_face_points,
            min_thickness=p.min_thickness,
            face_window=p.face_window,
            noise=p.noise,
        )
        fitted[line_index] = (coord, thickness, report)
        shared_t += [t for t, r in zip(thickness, report) if r["how"] == "shared"]

    lines = [dict(line) for line in plan.lines]
    walls = [dict(w) for w in plan.walls]
    for line_index, (coord, thickness, report) in fitted.items():
        lines[line_index]["coord"] = coord
        for i, t, r in zip(by_line[line_index], thickness, report):
            how = chosen[i] if r["how"] == "exterior" else r["how"]
            walls[i].update(thickness=float(t), thickness_source=how, n_points=r["n_points"], residual=r["residual"],
                            faces=r["faces"])
    sources = [e["source"] for e in evidence.values()]
    return {"lines": lines, "walls": walls, "building_median": building_median,
            "n_reveal_walls": sources.count("reveals"), "n_facade_walls": sources.count("facade"),
            "thin_evidence": prepared.get("thin_evidence", 0)}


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
            # where the ceiling came from: its points, the top of the space's walls, or the storey's
            "ceiling_source": e.get("ceiling_source") or "storey",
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
    :class:`FitModel`. The evidence of every storey's exterior walls is gathered first, so that
    a wall without any takes the median of the whole building's measured walls.

    The report has, per storey and in total, ``thickness_sources``: how many walls took their
    thickness from each source (see :func:`fit_plan`).
    """
    walls, spaces, slabs, report = [], [], [], {"storeys": {}}
    table = {int(s["id"]): s for s in storeys}
    selections, prepared = [], []
    for plan in plans:
        sel = storey == plan.storey
        pts = pd.DataFrame({"x": local_xyz[sel, 0], "y": local_xyz[sel, 1], "z": local_xyz[sel, 2],
                            "class": cls[sel], "space": space[sel]})
        selections.append((sel, pts))
        prepared.append(prepare_plan(plan, local_xyz[sel, :2], pts, settings=settings))
    median = measured_median(prepared)
    totals: dict[str, int] = {}
    for plan, (sel, pts), prep in zip(plans, selections, prepared):
        fit = fit_plan(plan, local_xyz[sel, :2], pts, settings=settings, prepared=prep, building_median=median)
        info = table.get(plan.storey, {})
        floor = float(info.get("floor", np.nanmedian(local_xyz[sel, 2]) + z0)) - z0
        ceiling = float(info.get("ceiling", np.nanmax(local_xyz[sel, 2]) + z0)) - z0
        elevations = space_elevations(pts, 0.5 * (floor + ceiling), ceiling_below_walls=settings.ceiling_below_walls,
                                      bin_size=settings.noise, cover_cell=settings.cover_cell,
                                      min_cover=settings.min_cover)
        w, s, sl = assemble_storey(plan, fit, elevations, floor, ceiling, settings.min_wall_length)
        for slab in sl:
            if slab["kind"] == "floor":
                slab["bottom"] = slab["top"] - settings.slab_thickness
            else:
                slab["top"] = slab["bottom"] + settings.slab_thickness
        walls += w
        spaces += s
        slabs += sl
        counts: dict[str, int] = {}
        for x in w:
            counts[x["thickness_source"]] = counts.get(x["thickness_source"], 0) + 1
            totals[x["thickness_source"]] = totals.get(x["thickness_source"], 0) + 1
        report["storeys"][int(plan.storey)] = {
            "walls": len(w),
            "thickness_sources": dict(sorted(counts.items())),
            "walls_with_reveals": fit["n_reveal_walls"],
            "walls_with_facade": fit["n_facade_walls"],
            # walls whose reveals or façade put the outer face nearer than min_exterior_thickness
            "walls_with_thin_evidence": fit["thin_evidence"],
            "mean_residual": float(np.nanmean([x["residual"] for x in w if x.get("residual") is not None])) if w else None,
            "unsupported_walls": sum(1 for x in w if not x.get("n_points")),
            # where each space's ceiling height came from: its points, its walls' top, the storey's
            "ceiling_sources": dict(sorted(Counter(x["ceiling_source"] for x in s).items())),
        }
        log.info("storey %d: %d walls fitted (%s); thickness from %s", plan.storey, len(w), settings.method,
                 ", ".join(f"{k} {n}" for k, n in sorted(counts.items())))
    report["thickness_sources"] = dict(sorted(totals.items()))
    report["exterior_measured_median"] = median
    return walls, spaces, slabs, report
