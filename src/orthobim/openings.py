"""Doors and windows from the scan: gaps through a fitted wall, bounded by what the points show.

Every fitted wall is looked at in its own plane: ``along`` (metres from its start), ``across``
(metres from its centre-line, + on its left) and ``h`` (metres above its base). Its points
near each face it has towards a room (the side towards the outside is never a face: outside
points seen through a window must not close it) are rasterised on a grid of ``cell`` (dilated
by ``close_radius``, so that the scan's sampling holes close). A cell empty on *every* seen face
is a gap: a shadow of furniture is empty on one face only, a hole through the wall on both.

Each grid column is then read from the floor up: a door's column is empty from the floor to
its head, with the wall (a lintel) above; a window's is empty between a sill and a head, wall
below and above. Neighbouring columns of one kind whose sills and heads agree make one
opening. Its edges come from the evidence inside the wall, points strictly between its faces:
a jamb's points give its side, a head's its top, a sill's its bottom (the median of those
near the grid's estimate), else the face points nearest the gap. An opening needs
``min_evidence`` such points or points seen through it beyond the wall: a one-faced exterior
wall's shadow behind furniture has neither. A door-like gap with a sill's points across it at
a window's height is a window whose wall below was shadowed, unless the floor runs through the
wall under it (a threshold): a gap over a threshold is a door, whatever starts above the floor
in a few of its columns.

Pure functions on arrays: :func:`detect_openings` for a model and its points,
:func:`wall_openings` for one wall, :func:`mark_doors` for the adjacency graph.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import binary_dilation, convolve
from shapely.geometry import Point, Polygon

from orthobim.fitting import wall_face
from orthobim.model import BuildingModel, Opening, Wall, wall_axes
from orthobim.openings_plots import OpeningsPicture
from orthobim.schema import PointClass
from orthobim.settings import Settings, group, integer, names, number

log = logging.getLogger("orthobim.detect_openings")


@dataclass(frozen=True)
class DetectOpenings(Settings):
    """Settings of the ``detect_openings`` stage (params group ``detect_openings``).

    Parameters
    ----------
    classes : tuple of str
        The classes of the points that show a wall's faces and reveals (jambs are walls, a
        head seen from below often ceiling, a sill's edge clutter).
    cell : float, metres
        The occupancy grid's cell, along the wall and in height.
    close_radius : float, metres
        Occupied cells are grown by this, closing the scan's sampling holes (the estimate of
        an edge is corrected by it).
    face_band : float, metres
        A face's points lie within this of the face (its own returns and what stands against it).
    face_search : float, metres
        A face is looked for within this of the wall's fitted face (the fit may be off by some
        centimetres, a wall seen from one side more).
    face_reach : float, metres
        The face is a plane reaching this near the wall's foot and top: glass or blinds in a
        window's recess, behind it, do not reach the floor (:func:`orthobim.fitting.wall_face`).
    noise : float, metres
        The scan's range noise: a reveal point lies more than this inside a face.
    margin : float, metres
        Points this far beyond a one-faced wall's outer face are seen through its openings;
        and a wall's points are looked for this far above its fitted top.
    floor_clear : float, metres
        Points lower than this above the wall's base are the floor's, not the wall's.
    min_face_points : int, points
        A face needs this many points to count as seen.
    min_width, max_width : float, metres
        The narrowest and widest opening looked for.
    min_door_height : float, metres
        A gap from the floor is a door if at least this high.
    min_window_height : float, metres
        A window's gap is at least this high.
    min_sill : float, metres
        A gap starting this far above the floor is a window.
    lintel : float, metres
        The wall above a head is seen over at least this.
    head_tolerance : float, metres
        The columns of one opening agree on its sill and head within this.
    edge_search : float, metres
        Reveal and face points are looked for within this of an edge's grid estimate.
    min_reveal_points : int, points
        An edge is taken from its reveal points if it has this many, else from the faces.
    reveal_spread : float, fraction
        A jamb's points span this share of the opening's height, a head's or sill's of its width.
    min_window_head : float, metres
        A window's head is at least this high (a gap under a desk is none).
    min_evidence : int, edges
        An opening needs this many of its edges (jambs, head, sill) seen inside the wall, or
        points seen through it beyond a one-faced wall counting as one more.
    frame : float, metres
        The wall beside an opening is looked at over this width on each side (up to the wall's
        ends), over the opening's height, outside every opening found in the wall.
    min_frame_cover : float, fraction
        An opening is a gap in a seen wall: at least this share of those cells are seen. A wall
        scanned in streaks is mostly gaps, none of which says where its doors are.
    picture : OpeningsPicture
        How ``openings.png`` is drawn (``detect_openings.picture``, see :mod:`orthobim.openings_plots`).
    """

    GROUP = "detect_openings"

    classes: tuple = names(choices=("ceiling", "floor", "wall", "clutter"))
    cell: float = number(low=0, low_open=True, unit="m")
    close_radius: float = number(low=0, unit="m")
    face_band: float = number(low=0, low_open=True, unit="m")
    face_search: float = number(low=0, low_open=True, unit="m")
    face_reach: float = number(low=0, low_open=True, unit="m")
    noise: float = number(low=0, low_open=True, unit="m")
    margin: float = number(low=0, unit="m")
    floor_clear: float = number(low=0, unit="m")
    min_face_points: int = integer(low=1, unit="points")
    min_width: float = number(low=0, low_open=True, unit="m")
    max_width: float = number(low=0, low_open=True, unit="m")
    min_door_height: float = number(low=0, low_open=True, unit="m")
    min_window_height: float = number(low=0, low_open=True, unit="m")
    min_sill: float = number(low=0, low_open=True, unit="m")
    lintel: float = number(low=0, low_open=True, unit="m")
    head_tolerance: float = number(low=0, low_open=True, unit="m")
    edge_search: float = number(low=0, low_open=True, unit="m")
    min_reveal_points: int = integer(low=1, unit="points")
    reveal_spread: float = number(low=0, high=1, unit="fraction")
    min_window_head: float = number(low=0, unit="m")
    min_evidence: int = integer(low=0, unit="edges")
    frame: float = number(low=0, low_open=True, unit="m")
    min_frame_cover: float = number(low=0, high=1, unit="fraction")
    picture: OpeningsPicture = group(OpeningsPicture, param="detect_openings.picture")

    def validate(self, fail):
        if self.max_width <= self.min_width:
            raise fail("max_width", f"must exceed min_width ({self.min_width} m)")


@dataclass(frozen=True)
class WallPoints:
    """One wall's points in its own plane, and which of its sides face a room.

    Attributes
    ----------
    along, across, h : ndarray of shape (n,), metres
        From the wall's start along it, from its centre-line to its left, above its base.
    length, height, thickness : float, metres
    rooms : (int, int)
        The space on the wall's right (-1 side of ``across``) and left (+1); -1 outside.
    threshold : ndarray of shape (m,), metres, or None
        Along the wall, the floor points inside it (see :func:`threshold_points`).
    """

    along: np.ndarray
    across: np.ndarray
    h: np.ndarray
    length: float
    height: float
    thickness: float
    rooms: tuple[int, int]
    threshold: np.ndarray | None = None


def side_rooms(wall: Wall, spaces: Sequence) -> tuple[int, int]:
    """The space on each side of ``wall`` (right, left), probed a hand's width off its faces; -1 outside.

    The model's space polygons answer, not the order of ``wall.spaces``, whose sides depend
    on how the wall was drawn.
    """
    start, d, n, length = wall_axes(wall)
    polys = [(s.id, Polygon(s.polygon)) for s in spaces if s.storey == wall.storey and len(s.polygon) >= 3]
    out = []
    for k in (-1, 1):
        votes: dict[int, int] = {}
        for f in (0.25, 0.5, 0.75):
            p = Point(*(start + f * length * d + k * (wall.thickness / 2.0 + 0.1) * n))
            hit = next((sid for sid, poly in polys if poly.contains(p)), -1)
            votes[hit] = votes.get(hit, 0) + 1
        out.append(int(max(votes, key=lambda s: (votes[s], s >= 0))))
    return out[0], out[1]


def _in_wall(wall: Wall, xy: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Points ``xy``, ``z`` (world) in the wall's own frame: along, across and above its base; and its length."""
    start, d, n, length = wall_axes(wall)
    rel = xy - start
    return rel @ d, rel @ n, z - (wall.base if wall.base is not None else 0.0), length


def select_wall_points(wall: Wall, xy: np.ndarray, z: np.ndarray, rooms: tuple[int, int], *, margin: float,
                       face_band: float) -> WallPoints:
    """The points of ``xy``, ``z`` (world) within the wall's box grown by ``face_band`` (``margin`` outside and above)."""
    along, across, h, length = _in_wall(wall, xy, z)
    height = wall.reach
    reach = [wall.thickness / 2.0 + (margin if r < 0 else face_band) for r in rooms]
    # above its fitted top too: a wall fitted short (no ceiling seen) still shows its lintels
    sel = ((along >= 0) & (along <= length) & (h >= 0) & (h <= height + margin)
           & (across >= -reach[0]) & (across <= reach[1]))
    if sel.any():
        height = max(height, float(h[sel].max()))
    return WallPoints(along[sel], across[sel], h[sel], length, float(height), wall.thickness, rooms)


def threshold_points(wall: Wall, xy: np.ndarray, z: np.ndarray, *, floor_clear: float, noise: float) -> np.ndarray:
    """Along ``wall`` (metres from its start), its floor points ``xy``, ``z`` (world) lying inside it.

    Under a wall there is no floor to see, except in a doorway: the floor runs through it (a
    threshold). These are the points within ``floor_clear`` of the wall's base, inside its
    faces by more than ``noise``.
    """
    along, across, h, length = _in_wall(wall, xy, z)
    inside = np.abs(across) < wall.thickness / 2.0 - noise
    sel = (along >= 0) & (along <= length) & inside & (np.abs(h) <= floor_clear)
    return along[sel]


def _grid(along: np.ndarray, h: np.ndarray, shape: tuple[int, int], cell: float, h0: float, radius: int) -> np.ndarray:
    """Cells holding a face's points, grown by ``radius`` cells; a point with no other within ``radius`` cells is a stray."""
    i = np.clip((along / cell).astype(int), 0, shape[0] - 1)
    j = (h - h0) / cell
    ok = j >= 0
    count = np.zeros(shape, dtype=np.int32)
    np.add.at(count, (i[ok], np.clip(j[ok].astype(int), 0, shape[1] - 1)), 1)
    if radius <= 0:
        return count > 0
    window = np.ones((2 * radius + 1, 2 * radius + 1), dtype=np.int32)
    near = convolve(count, window, mode="constant")
    return binary_dilation((count > 0) & (near >= 2), structure=window.astype(bool))


def _runs(col: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges [a, b) of the True runs of a boolean column."""
    x = np.concatenate([[False], col, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(x))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist()))


def _columns(empty: np.ndarray, p: DetectOpenings) -> list[tuple[str, float, float] | None]:
    """Each column's gap: ("door", 0, head) or ("window", sill, head) estimates (metres), or None."""
    nh = empty.shape[1]
    r = round(p.close_radius / p.cell) * p.cell
    lintel = max(1, int(np.ceil(p.lintel / p.cell)))
    out = []
    for col in empty:
        found = None
        for a, b in _runs(col):
            if b + lintel > nh:  # nothing seen above: a wall's end, its unscanned top, no lintel
                continue
            lo, hi = p.floor_clear + a * p.cell - r, p.floor_clear + b * p.cell + r
            if a == 0:
                if hi >= p.min_door_height:
                    found = ("door", 0.0, hi)
            elif hi - lo >= p.min_window_height and (found is None or hi - lo > found[2] - found[1]):
                found = ("window", lo, hi)
        out.append(found)
    return out


def _group(columns: list, p: DetectOpenings, one_face: bool,
           seen: np.ndarray) -> list[tuple[str, int, int, float, float]]:
    """Runs of neighbouring columns that agree on their head: (kind, first, last, sill, head).

    Two runs that agree and are parted by no more than a grown cell (``2 * close_radius`` and
    one cell: a stray point in the opening, a strip of face unseen; shorter runs of other heads
    between them are what those make of their columns) are one, unless the face points
    between them (``seen``: the cells holding one, ungrown) stand as a jamb does, over
    ``reveal_spread`` of the opening's height: the hinged edge of a leaf standing open, a
    mullion. Furniture below
    a window shadows the wall under its sill, so a window's columns may reach lower than its
    sill (the sill is their upper quartile, refined from its points later); on a wall seen
    from one side only they may reach the floor, and door-like columns beside window-like
    ones are that window.
    """
    runs, current = [], None
    for i, c in enumerate(columns + [None]):
        if current is not None and c is not None and (one_face or c[0] == current["kind"][0]) \
                and abs(c[2] - np.median(current["head"])) <= p.head_tolerance:
            current["last"] = i
            current["kind"].append(c[0])
            current["sill"].append(c[1])
            current["head"].append(c[2])
            continue
        if current is not None:
            runs.append(current)
        current = None if c is None else {"kind": [c[0]], "first": i, "last": i, "sill": [c[1]], "head": [c[2]]}
    bridge = 2 * round(p.close_radius / p.cell) + 1

    def agree(a: dict, b: dict) -> bool:
        return (abs(np.median(a["head"]) - np.median(b["head"])) <= p.head_tolerance
                and (one_face or set(a["kind"]) == set(b["kind"])))

    merged: list[dict] = []
    for g in runs:
        # the latest run within a bridge that agrees; shorter runs between, of another head, are
        # what a stray point makes of the columns it stands in, and go
        back = len(merged) - 1
        while back >= 0 and g["first"] - merged[back]["last"] - 1 <= bridge and not agree(g, merged[back]):
            back -= 1
        prev = merged[back] if back >= 0 else None
        if prev is not None and g["first"] - prev["last"] - 1 <= bridge and agree(g, prev) \
                and not _jamb_between(seen, prev, g, p):
            del merged[back + 1:]
            for key in ("kind", "sill", "head"):
                prev[key] += g[key]
            prev["last"] = g["last"]
            continue
        merged.append(g)
    out = []
    for g in merged:
        sills = [s for k, s in zip(g["kind"], g["sill"]) if k == "window"]
        kind = "window" if sills else "door"
        out.append((kind, g["first"], g["last"], float(np.quantile(sills, 0.75)) if sills else 0.0,
                    float(np.median(g["head"]))))
    return out


def _jamb_between(seen: np.ndarray, prev: dict, g: dict, p: DetectOpenings) -> bool:
    """Whether the face points in the columns between runs ``prev`` and ``g`` span ``reveal_spread`` of their height."""
    if g["first"] <= prev["last"] + 1:
        return False
    sill = min(min(prev["sill"]), min(g["sill"]))
    head = float(np.median(prev["head"] + g["head"]))
    rows = np.flatnonzero(seen[prev["last"] + 1:g["first"]].any(axis=0))
    h = p.floor_clear + (rows + 0.5) * p.cell
    h = h[(h >= sill) & (h <= head)]
    return len(h) > 0 and float(np.ptp(h)) >= p.reveal_spread * (head - sill)


def wall_openings(wp: WallPoints, p: DetectOpenings) -> list[dict]:
    """The doors and windows of one wall, from its points (see the module docstring).

    Returns
    -------
    list of dict
        ``kind``, ``position`` (centre, metres from the wall's start), ``width``, ``sill``,
        ``head`` (metres above its base), ``evidence`` (reveal points, points seen through,
        whether the floor runs through the wall under it),
        ``edges`` (how each of left, right, sill, head was found: ``reveal``, ``face``,
        ``grid``, ``span`` (a window's side from its sill's and head's extent), ``floor``,
        ``threshold`` (a door's sill where the floor runs through its wall)).
    """
    half = wp.thickness / 2.0
    faces, positions = [], {}
    bands = {k: (k * wp.across >= max(half - p.face_search, 0.0)) & (k * wp.across <= half + p.face_search)
             for k, room in zip((-1, 1), wp.rooms) if room >= 0}
    either = np.logical_or.reduce(list(bands.values())) if bands else np.zeros(len(wp.h), dtype=bool)
    extent = tuple(np.quantile(wp.h[either], [0.01, 0.99])) if either.any() else (0.0, wp.height)
    for k, band in bands.items():
        if band.sum() >= p.min_face_points:
            # not glass or blinds in a window's recess, which may outnumber the face around it
            positions[k] = wall_face(wp.across[band], wp.h[band], window=p.face_band, reach=p.face_reach,
                                     min_points=p.min_face_points, extent=extent)
            # the face's own returns and what stands against it; not the jambs and heads inside the wall
            depth = k * (wp.across - positions[k])
            faces.append((depth >= -p.noise) & (depth <= p.face_band))
    if not faces:
        return []
    # inside the wall: between its seen faces, or from its one seen face to its outer face
    lo = positions.get(-1, -half) + p.noise
    hi = positions.get(1, half) - p.noise
    inside = (wp.across > lo) & (wp.across < hi) & (wp.h >= p.floor_clear)
    outer = [k for k, room in zip((-1, 1), wp.rooms) if room < 0]
    beyond = np.zeros(len(wp.across), dtype=bool)
    for k in outer:
        beyond |= k * wp.across > half + p.noise
    radius = round(p.close_radius / p.cell)
    shape = (max(1, int(np.ceil(wp.length / p.cell))), max(1, int(np.ceil((wp.height - p.floor_clear) / p.cell))))
    empty = np.ones(shape, dtype=bool)
    face_any = np.zeros(len(wp.across), dtype=bool)
    for band in faces:
        empty &= ~_grid(wp.along[band], wp.h[band], shape, p.cell, p.floor_clear, radius)
        face_any |= band
    seen = _grid(wp.along[face_any], wp.h[face_any], shape, p.cell, p.floor_clear, 0)
    r = radius * p.cell
    out = []
    columns = _columns(empty, p)
    for kind, i0, i1, sill, head in _group(columns, p, one_face=len(faces) == 1, seen=seen):
        left, right = i0 * p.cell - r, (i1 + 1) * p.cell + r
        if right - left < p.min_width - 2 * p.cell or right - left > p.max_width + 2 * p.cell:
            continue
        s = p.edge_search
        a, hh, ins = wp.along, wp.h, inside
        how = {}
        body = ins & (hh >= sill + s) & (hh <= head - s)
        for name, est in (("left", left), ("right", right)):
            near = np.abs(a - est) <= s
            # a jamb: inside points at one position along, spread over the opening's height
            value = _plane(a[body & near], hh[body & near], p.reveal_spread * (head - sill - 2 * s), p)
            how[name] = "reveal" if value is not None else "grid"
            if value is None:
                value = est
                side = a[face_any & near & (hh >= sill + s) & (hh <= head - s) & ((a <= est) if name == "left" else (a >= est))]
                if len(side):
                    value, how[name] = (float(side.max()) if name == "left" else float(side.min())), "face"
            left, right = (value, right) if name == "left" else (left, value)
        span = (a >= left + p.cell) & (a <= right - p.cell)
        near = span & (np.abs(hh - head) <= s)
        # a head: inside points at one height, spread over the opening's width
        value = _plane(hh[ins & near], a[ins & near], p.reveal_spread * (right - left), p)
        how["head"] = "reveal" if value is not None else "grid"
        if value is None:
            top = hh[face_any & near & (hh >= head)]
            if len(top):
                value, how["head"] = float(top.min()), "face"
        head = value if value is not None else head
        # the floor running through the wall under the gap: a doorway's threshold
        threshold = _threshold(wp.threshold, left, right, wp.length, p)
        if kind == "window" and threshold and any(c is not None and c[0] == "door" for c in columns[i0:i1 + 1]):
            kind = "door"  # window-like columns in it are a leaf's foot or a grown edge, not a sill
        if kind == "door" and not threshold:
            # a sill's points across the gap: a window whose wall below was shadowed
            mid = ins & span & (hh >= p.min_sill) & (hh <= head - p.min_window_height)
            level = _plane(hh[mid], a[mid], p.reveal_spread * (right - left), p)
            if level is not None:
                kind, sill = "window", level
        if kind == "window":
            near = span & (np.abs(hh - sill) <= s)
            value = _plane(hh[ins & near], a[ins & near], p.reveal_spread * (right - left), p)
            how["sill"] = "reveal" if value is not None else "grid"
            if value is None:
                bottom = hh[face_any & near & (hh <= sill)]
                if len(bottom):
                    value, how["sill"] = float(bottom.max()), "face"
            sill = value if value is not None else sill
        else:
            sill, how["sill"] = 0.0, "threshold" if threshold else "floor"
        if how["sill"] == how["head"] == "reveal":
            left, right = _span_edges(left, right, how, (sill, head), a, hh, ins, p)
        through = int((beyond & (a > left) & (a < right) & (hh > sill) & (hh < head)).sum())
        evidence = {"reveals": sorted(k for k, v in how.items() if v == "reveal"), "through": through,
                    "threshold": bool(threshold)}
        if len(evidence["reveals"]) + (through >= p.min_reveal_points) < p.min_evidence:
            continue
        if right - left < p.min_width or right - left > p.max_width:
            continue
        if kind == "window" and (head - sill < p.min_window_height or head < p.min_window_head):
            continue
        out.append({"kind": kind, "position": 0.5 * (left + right), "width": right - left, "sill": sill,
                    "head": head, "evidence": evidence, "edges": how})
    return _framed(_distinct(out), empty, p)


def _span_edges(left: float, right: float, how: dict, levels: tuple[float, float], along: np.ndarray,
                h: np.ndarray, inside: np.ndarray, p: DetectOpenings) -> tuple[float, float]:
    """A window's sides that only the grid bounded, from its sill's and head's reveals (at ``levels``).

    A sill and a head run from jamb to jamb, so the window reaches as far as their points
    inside the wall (within ``noise`` of their levels) do. A side with neither a jamb's points
    nor the face's beside it (``how`` "grid": a sparse scan's lines, a mobile scanner's, leave
    the grid's growth as its only bound) is put where they end, and ``how`` notes "span". A
    door's head alone does not bound it: a leaf standing open hides part of it.
    """
    s = p.edge_search
    on = inside & (along >= left - s) & (along <= right + s)
    on &= (np.abs(h - levels[0]) <= p.noise) | (np.abs(h - levels[1]) <= p.noise)
    if on.sum() < p.min_reveal_points:
        return left, right
    lo, hi = float(along[on].min()), float(along[on].max())
    if how["left"] == "grid" and lo > left:
        left, how["left"] = lo, "span"
    if how["right"] == "grid" and hi < right:
        right, how["right"] = hi, "span"
    return left, right


def _framed(found: list[dict], empty: np.ndarray, p: DetectOpenings) -> list[dict]:
    """The openings of ``found`` that are gaps in a seen wall (``empty``: the cells no seen face holds).

    Beside each opening, within ``frame`` on both sides (up to the wall's ends) and between its
    sill and head, the wall's cells outside every opening found in it must be seen for at least
    ``min_frame_cover`` of them: a wall scanned in streaks is mostly gaps, and none of them says
    where its doors are. An opening with less such wall beside it than the grid's growth
    (``2 * close_radius`` and a cell) spans its wall and is none.
    """
    n_along, n_h = empty.shape
    w = max(1, round(p.frame / p.cell))
    free = np.ones(n_along, dtype=bool)
    for o in found:
        a, b = o["position"] - o["width"] / 2, o["position"] + o["width"] / 2
        free[max(int(np.floor(a / p.cell)), 0):min(int(np.ceil(b / p.cell)), n_along)] = False
    out = []
    for o in found:
        i0 = int(np.floor((o["position"] - o["width"] / 2) / p.cell))
        i1 = int(np.ceil((o["position"] + o["width"] / 2) / p.cell))
        j0 = max(int(np.floor((o["sill"] - p.floor_clear) / p.cell)), 0)
        j1 = min(max(int(np.ceil((o["head"] - p.floor_clear) / p.cell)), j0 + 1), n_h)
        near = np.zeros(n_along, dtype=bool)
        near[max(i0 - w, 0):max(i0, 0)] = True
        near[min(i1, n_along):min(i1 + w, n_along)] = True
        near &= free
        # more wall beside it than the grid's growth could have made up
        if near.sum() * p.cell >= 2 * p.close_radius + p.cell and 1.0 - float(empty[near, j0:j1].mean()) >= p.min_frame_cover:
            out.append(o)
    return out


def _distinct(found: list[dict]) -> list[dict]:
    """One opening per stretch of wall: runs of columns that refined to overlapping edges are one, the best shown kept."""
    kept: list[dict] = []
    for o in sorted(found, key=lambda o: (-len(o["evidence"]["reveals"]), -o["width"])):
        lo, hi = o["position"] - o["width"] / 2, o["position"] + o["width"] / 2
        if all(min(hi, k["position"] + k["width"] / 2) - max(lo, k["position"] - k["width"] / 2) <= 0 for k in kept):
            kept.append(o)
    return sorted(kept, key=lambda o: o["position"])


def _threshold(along: np.ndarray | None, left: float, right: float, length: float, p: DetectOpenings) -> bool:
    """Whether the floor runs through the wall between ``left`` and ``right`` (``along``: its floor points inside it).

    Cut into ``cell`` lengths, the wall holds such points under the opening in ``reveal_spread``
    more of its cells than along the rest of it: a wall fitted over the floor's edge holds them
    everywhere, and that is no doorway.
    """
    if along is None or len(along) == 0:
        return False
    n = max(1, int(np.ceil(length / p.cell)))
    seen = np.zeros(n, dtype=bool)
    seen[np.clip((along / p.cell).astype(int), 0, n - 1)] = True
    centres = (np.arange(n) + 0.5) * p.cell
    under = (centres > left) & (centres < right)
    if not under.any():
        return False
    rest = float(seen[~under].mean()) if (~under).any() else 0.0
    return float(seen[under].mean()) - rest >= p.reveal_spread


def _plane(values: np.ndarray, spread: np.ndarray, min_spread: float, p: DetectOpenings) -> float | None:
    """Where a reveal's face is: the densest band ``2 * noise`` wide of ``values`` holding
    ``min_reveal_points``, whose points spread over ``min_spread`` in the other direction (a
    jamb over the height, a head or sill over the width); its median, or None.

    >>> p = DetectOpenings.from_params()
    >>> h = np.array([0.9, 0.9, 0.91, 0.9, 1.5])
    >>> _plane(h, np.array([0.0, 0.4, 0.8, 1.2, 0.5]), 0.6, p)
    0.9
    """
    if len(values) < p.min_reveal_points:
        return None
    order = np.argsort(values, kind="stable")
    v, w = values[order], spread[order]
    upto = np.searchsorted(v, v + 2 * p.noise, side="right")
    best = None
    for i in range(len(v)):
        n = upto[i] - i
        if n >= p.min_reveal_points and (best is None or n > best[0]) and np.ptp(w[i:upto[i]]) >= min_spread:
            best = (n, float(np.median(v[i:upto[i]])))
    return None if best is None else best[1]


def evidence_points(cls: np.ndarray, settings: DetectOpenings) -> np.ndarray:
    """Which points (of class codes ``cls``) may show a wall's faces and reveals: those of ``settings.classes``."""
    return np.isin(cls, [int(PointClass[c.upper()]) for c in settings.classes])


def detect_openings(model: BuildingModel, xyz: np.ndarray, cls: np.ndarray, storey: np.ndarray, *,
                    settings: DetectOpenings) -> tuple[BuildingModel, dict]:
    """Every wall's doors and windows, written into the model; and a report.

    Parameters
    ----------
    model : BuildingModel
        The fitted model (world coordinates).
    xyz : ndarray of shape (n, 3), metres
        The classified points (world).
    cls, storey : ndarray of shape (n,)
        Their class codes and storeys.
    settings : DetectOpenings

    Returns
    -------
    model : BuildingModel
        ``model`` with its ``openings``: each with ``id`` (``WALL/k``, numbered along its wall
        as the IFC numbers them), ``spaces`` (the spaces on its two sides, -1 outside) and the
        ``evidence`` it stood on.
    report : dict
        Counts per kind and per storey, and how the edges were found.
    """
    p = settings
    keep = evidence_points(cls, p)
    floor = cls == int(PointClass.FLOOR)
    openings, how_counts = [], {}
    by_storey, floors = {}, {}
    for s in np.unique(storey[keep]):
        sel = keep & (storey == s)
        by_storey[int(s)] = (xyz[sel, :2], xyz[sel, 2])
        on = floor & (storey == s)
        floors[int(s)] = (xyz[on, :2], xyz[on, 2])
    for wall in model.walls:
        if wall.storey not in by_storey or wall_axes(wall)[3] <= 0:
            continue
        xy, z = by_storey[wall.storey]
        rooms = side_rooms(wall, model.spaces)
        wp = select_wall_points(wall, xy, z, rooms, margin=p.margin, face_band=p.face_search + p.face_band)
        wp = replace(wp, threshold=threshold_points(wall, *floors[wall.storey], floor_clear=p.floor_clear,
                                                    noise=p.noise))
        found = sorted(wall_openings(wp, p), key=lambda o: o["position"])
        for k, o in enumerate(found):
            for edge, how in o["edges"].items():
                how_counts[f"{edge}_{how}"] = how_counts.get(f"{edge}_{how}", 0) + 1
            openings.append(Opening(wall=wall.id, kind=o["kind"], position=o["position"], width=o["width"],
                                    sill=o["sill"], head=o["head"],
                                    extra={"id": f"{wall.id}/{k}", "spaces": [rooms[0], rooms[1]],
                                           "evidence": o["evidence"]}))
    storeys = {w.id: w.storey for w in model.walls}
    report = {"n_openings": len(openings),
              "n_doors": sum(o.kind == "door" for o in openings),
              "n_windows": sum(o.kind == "window" for o in openings),
              "storeys": {}, "edges": dict(sorted(how_counts.items()))}
    for o in openings:
        row = report["storeys"].setdefault(str(storeys[o.wall]), {"doors": 0, "windows": 0})
        row["doors" if o.kind == "door" else "windows"] += 1
    log.info("%d doors and %d windows in %d walls", report["n_doors"], report["n_windows"], len(model.walls))
    return replace(model, openings=tuple(openings)), report


def mark_doors(graph: Mapping, openings: Sequence[Opening]) -> dict:
    """The adjacency graph (networkx node-link data) with every door between two spaces on its edge.

    An edge joined by a door gets ``door: true`` and ``doors``, the doors' ids; an edge that
    the graph lacks is added (``source`` and ``target`` the spaces, ``added_by: "door"``).
    Other edges get ``door: false``.
    """
    out = {**graph, "edges": [dict(e) for e in graph.get("edges", [])]}
    index = {frozenset((e["source"], e["target"])): e for e in out["edges"]}
    for e in out["edges"]:
        e["door"], e["doors"] = False, []
    for o in openings:
        a, b = (list(o.extra.get("spaces", [])) + [-1, -1])[:2]
        if o.kind != "door" or a < 0 or b < 0 or a == b:
            continue
        edge = index.get(frozenset((a, b)))
        if edge is None:
            edge = {"source": min(a, b), "target": max(a, b), "added_by": "door", "door": False, "doors": []}
            out["edges"].append(edge)
            index[frozenset((a, b))] = edge
        edge["door"] = True
        edge["doors"].append(o.extra.get("id"))
    return out
