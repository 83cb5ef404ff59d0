"""Every point's final class, from the model fitted to the points (the top-down half of the method).

The classifier looks at a point's 0.25 m neighbourhood, and near furniture that is not enough:
a strip of wall between two desks, the wall behind a chair's back or around a window's recess
looks like the clutter beside it. Nor does the classifier know an open door's leaf, a vertical
panel standing in the room, from a cupboard's side. The model knows both:

- **On a wall's face.** A point within ``face_band`` of a fitted wall's face, whose normal is
  within ``face_angle`` of the wall's, lies on the wall: wall, whatever the classifier called
  it. Furniture against the wall faces it with its back, which the scanner does not see; its
  sides and tops face elsewhere. Deeper inside the wall's box is not looked at: where a wall
  was fitted too thick, the fronts of the furniture against it are there. Nearer still, within
  ``face_fit`` times the wall's fit residual of its face (the scatter of the wall's own points
  about it), a point facing across it within ``face_lean`` is the wall's too: where furniture
  touches the wall, a point's neighbourhood takes in both, and its normal leans half-way.
- **Standing out of a face.** A point the classifier called wall, in front of a fitted wall's face
  that faces a room, by more than ``proud_fit`` times the wall's fit residual and no more than
  ``free_reach``, is furniture against the wall: a cupboard's side, a shelf's end, a radiator.
  The wall's own points scatter about its face by its residual: a face fitted to them is where
  they are. What stands out of it in a ``column_cell`` column reaching its room's ceiling (as
  below) is the building's: a pilaster, a beam, a window's trim. (A point nearer another
  wall's face, as at a corner, is that wall's.)
- **In an opening.** A point called clutter inside a wall's box, in a door's or window's opening
  found in it (``face_band`` beyond its jambs, sill and head), is the opening's: its reveal, its
  frame, the glass or the closed leaf set in it, which are wall among the four classes (as the
  paper annotated S3DIS). The classifier sees a reveal's narrow strip as clutter; a doorway's
  floor, called floor, stays floor.
- **A door's open leaf.** A leaf turns on a hinge at one of its door's jambs, on the side of
  either face: its points lie on one line through the hinge, no longer than the door is wide,
  and face across that line. A line of such points from one hinge, spanning ``min_leaf_span``
  of the door's width and of its height, opened more than ``leaf_open`` degrees from closed
  and from flat against the wall (either is in the wall's box already), is the leaf: part of
  the door, and a door is wall among the four classes (as the paper annotated S3DIS).
- **Standing free.** A point the classifier called wall, farther than ``free_reach`` from
  every fitted wall and inside one of the model's rooms, where nothing in its ``column_cell``
  column of the plan reaches within ``tall_margin`` of that room's ceiling, is furniture: a
  cupboard's side, a shelf's end, a screen between desks. Outside every room it is a wall the
  model missed (a corridor's end wall with its entrance door), and stays wall. Columns, beams and mullions reach the top and stay wall, as do the
  partition frames ``parse_spaces`` found (``frame``). Where no ceiling is seen, the classifier
  calls much of the furniture wall: this is the model's answer to it. (Each room's own ceiling,
  not one for the storey: rooms differ by half a metre, and in a scan cropped below the ceiling
  the room's top is the crop's, which a tall cabinet stops 0.1-0.5 m short of.)

Pure functions on arrays: :func:`label_points` for a model and its points, :func:`wall_face_points`
and :func:`door_leaf_points` for one element.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import shapely

from orthobim.model import BuildingModel, Opening, Wall, wall_axes
from orthobim.schema import PointClass
from orthobim.settings import Settings, flag, number

log = logging.getLogger("orthobim.label_points")

#: What decided each point's final class (the ``label_source`` column's categories).
SOURCES = ("classifier", "wall_face", "door_leaf", "free_standing", "in_front", "in_opening")


@dataclass(frozen=True)
class LabelPoints(Settings):
    """Settings of the ``label_points`` stage (params group ``label_points``).

    Parameters
    ----------
    face_band : float, metres
        A point this near a fitted wall's face, either side of it, may be the wall's (the fit's
        residual and the scan's noise).
    face_angle : float, degrees
        ... if its normal is within this of the wall's (0: the rule is off).
    face_fit : float
        A point within this many of the wall's fit residuals (RMS) of its face ...
    face_lean : float, degrees
        ... is the wall's if its normal is within this of the wall's (0: the rule is off).
    proud_fit : float
        A point called wall standing out of a wall's face into a room by more than this many of
        the wall's fit residuals (and no more than ``free_reach``) is furniture (0: the rule is off).
    reveals : bool
        Whether a point inside a wall's box in one of its openings is wall.
    leaf_band : float, metres
        A door leaf's points lie within this of its line.
    leaf_angle : float, degrees
        Their normals are within this of the leaf's, and within this of horizontal (a vertical panel).
    min_leaf_span : float, in [0, 1]
        The leaf's points span this fraction of the door's width and of its height (0: the rule is off).
    leaf_open : float, degrees
        A leaf opened less than this, or within this of flat against the wall, is not looked for.
    free_reach : float, metres
        A wall point farther than this from every fitted wall (across it, or beyond its ends), and
        this far inside a room of the model, stands free,
    tall_margin : float, metres
        and is furniture where its column's points stop more than this below its room's
        ceiling,
    cut_margin : float, metres
        or more than this below it where no ceiling was seen and the room's top is its walls'
        (``ceiling_source`` "walls"): a scan cut below the ceiling cuts walls and columns at one
        height, and a cabinet 0.2 m under the cut is no column,
    column_cell : float, metres
        its column being the plan's cell of this size it lies in (0: this rule and the one of
        points out of a face are off).
    """

    GROUP = "label_points"
    face_band: float = number(low=0, unit="m")
    face_angle: float = number(low=0, high=90, unit="deg")
    face_fit: float = number(low=0)
    face_lean: float = number(low=0, high=90, unit="deg")
    proud_fit: float = number(low=0)
    reveals: bool = flag()
    leaf_band: float = number(low=0, low_open=True, unit="m")
    leaf_angle: float = number(low=0, high=90, unit="deg")
    min_leaf_span: float = number(low=0, high=1)
    leaf_open: float = number(low=0, high=90, low_open=True, unit="deg")
    free_reach: float = number(low=0, unit="m")
    tall_margin: float = number(low=0, unit="m")
    cut_margin: float = number(low=0, unit="m")
    column_cell: float = number(low=0, unit="m")


class _Index:
    """The points sorted by x, to take the ones in a box without looking at every point."""

    def __init__(self, xy: np.ndarray):
        self.order = np.argsort(xy[:, 0], kind="stable")
        self.x = xy[self.order, 0]
        self.y = xy[self.order, 1]

    def box(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        lo, hi = np.searchsorted(self.x, x0, side="left"), np.searchsorted(self.x, x1, side="right")
        inside = (self.y[lo:hi] >= y0) & (self.y[lo:hi] <= y1)
        return self.order[lo:hi][inside]


def _corners(points: list[np.ndarray], reach: float) -> tuple[float, float, float, float]:
    xy = np.vstack(points)
    return xy[:, 0].min() - reach, xy[:, 1].min() - reach, xy[:, 0].max() + reach, xy[:, 1].max() + reach


def _reach(cells: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Per point, the greatest ``height`` among the points in its cell (rows of ``cells``, integer keys).

    >>> _reach(np.array([[0, 0], [0, 0], [1, 0]]), np.array([1.0, 2.5, 0.5])).tolist()
    [2.5, 2.5, 0.5]
    """
    if not len(cells):
        return np.empty(0)
    _, column = np.unique(cells, axis=0, return_inverse=True)
    column = column.ravel()
    top = np.full(column.max() + 1, -np.inf)
    np.maximum.at(top, column, height)
    return top[column]


def _ceilings(rooms, xy: np.ndarray, settings: LabelPoints, *, inset: float) -> tuple[np.ndarray, np.ndarray]:
    """Per point of ``xy``, the ceiling of the room it lies in (``inset`` inside its outline; NaN in
    none) and how far below it furniture stops: ``cut_margin`` where the room's top is its walls'
    (no ceiling seen), ``tall_margin`` else."""
    top, margin = np.full(len(xy), np.nan), np.full(len(xy), settings.tall_margin)
    for sp in rooms:
        outline = shapely.Polygon(sp.polygon)
        inside = shapely.contains_xy(outline.buffer(-inset) if inset > 0 else outline, xy[:, 0], xy[:, 1])
        top[inside] = np.fmax(top[inside], sp.ceiling)
        cut = sp.extra.get("ceiling_source") == "walls"
        margin[inside] = settings.cut_margin if cut else settings.tall_margin
    return top, margin


def wall_face_points(wall: Wall, xy: np.ndarray, z: np.ndarray, normals: np.ndarray, *, band: float,
                     angle: float) -> np.ndarray:
    """Which of the points ``xy``, ``z`` (world) with ``normals`` lie on a face of ``wall``: within
    ``band`` of either face (its centre-line +- half its thickness), between its ends and from its
    base to its top, facing across it within ``angle`` degrees. Not deeper inside: where a wall
    was fitted too thick (false reveals, furniture on both sides), the fronts of the furniture
    against it lie inside its box.

    >>> wall = Wall(id="w", storey=0, start=(0.0, 0.0), end=(4.0, 0.0), thickness=0.2, height=3.0, base=0.0)
    >>> xy = np.array([[1.0, 0.12], [1.0, 0.12], [1.0, 0.5], [5.0, 0.1], [1.0, 0.0]])
    >>> n = np.array([[0, 1, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]], dtype=float)
    >>> wall_face_points(wall, xy, np.full(5, 1.0), n, band=0.05, angle=25.0).tolist()
    [True, False, False, False, False]
    """
    start, d, n, length = wall_axes(wall)
    rel = xy - start
    along, off = rel @ d, np.abs(np.abs(rel @ n) - wall.thickness / 2.0)
    h = z - (wall.base if wall.base is not None else 0.0)
    height = wall.reach
    facing = np.abs(normals[:, :2] @ n) >= np.cos(np.radians(angle))
    return (along >= 0) & (along <= length) & (off <= band) & (h >= 0) & (h <= height) & facing


def opening_points(opening: Opening, wall: Wall, xy: np.ndarray, z: np.ndarray, *, band: float) -> np.ndarray:
    """Which of the points ``xy``, ``z`` (world) lie in ``opening`` of ``wall``: inside the wall's box
    (between its faces), within ``band`` of the opening's jambs, sill and head.

    >>> wall = Wall(id="w", storey=0, start=(0.0, 0.0), end=(4.0, 0.0), thickness=0.3, height=3.0, base=0.0)
    >>> window = Opening(wall="w", kind="window", position=2.0, width=1.0, sill=0.9, head=2.1)
    >>> xy = np.array([[1.6, 0.05], [1.6, 0.05], [2.7, 0.05], [2.0, 0.4]])
    >>> opening_points(window, wall, xy, np.array([1.0, 0.5, 1.0, 1.0]), band=0.05).tolist()
    [True, False, False, False]
    """
    start, d, n, _ = wall_axes(wall)
    rel = xy - start
    along, across = rel @ d - opening.position, np.abs(rel @ n)
    h = z - (wall.base if wall.base is not None else 0.0)
    return ((np.abs(along) <= opening.width / 2.0 + band) & (across <= wall.thickness / 2.0)
            & (h >= opening.sill - band) & (h <= opening.head + band))


def door_leaf_points(door: Opening, wall: Wall, xy: np.ndarray, z: np.ndarray, normals: np.ndarray,
                     settings: LabelPoints) -> list[np.ndarray]:
    """The open leaves of ``door`` in ``wall`` among the points ``xy``, ``z`` (world): a mask per leaf found.

    Each of the four hinges (either jamb, on the side of either face) is looked at: the points
    in front of that face, within the door's width of the hinge, on a vertical surface facing
    across the line from the hinge to them. The direction most of them lie in is the leaf's;
    its points within ``leaf_band`` of that line are the leaf if they span ``min_leaf_span`` of
    the door's width and height.
    """
    p = settings
    start, d, n, _ = wall_axes(wall)
    centre = start + d * door.position
    h = z - (wall.base if wall.base is not None else 0.0)
    width, band = door.width, p.leaf_band
    sin = np.sin(np.radians(p.leaf_angle))
    vertical = np.abs(normals[:, 2]) <= sin
    tall = (h >= 0) & (h <= door.head + band)
    bins = np.radians(np.arange(0.0, 181.0, 2.0))
    leaves = []
    for side in (-1, 1):
        for jamb in (-1, 1):
            hinge = centre + d * jamb * width / 2.0 + n * side * wall.thickness / 2.0
            rel = xy - hinge
            r = np.hypot(rel[:, 0], rel[:, 1])
            radial = np.abs(np.einsum("ij,ij->i", normals[:, :2], rel)) / np.maximum(r, 1e-9)
            near = (r >= band) & (r <= width + band) & ((rel @ n) * side > 0) & tall & vertical & (radial <= sin)
            if near.sum() < 3:
                continue
            # the leaf's opening angle: 0 closed (across the doorway), 180 flat against the wall
            closed = -jamb * d
            phi = np.arctan2((rel[near] @ n) * side, rel[near] @ closed)
            count, _ = np.histogram(phi, bins)
            k = int(np.argmax(np.convolve(count, np.ones(3), mode="same")))
            opened = (bins[k] + bins[k + 1]) / 2.0
            if not np.radians(p.leaf_open) <= opened <= np.pi - np.radians(p.leaf_open):
                continue
            v = closed * np.cos(opened) + n * side * np.sin(opened)
            off = np.abs(rel[:, 0] * v[1] - rel[:, 1] * v[0])
            # the leaf: on its line, from the hinge to its free edge, facing across it
            facing = np.abs(normals[:, 0] * v[1] - normals[:, 1] * v[0]) >= np.cos(np.radians(p.leaf_angle))
            leaf = (off <= band) & (rel @ v >= 0) & (rel @ v <= width + band) & tall & vertical & facing
            if leaf.sum() < 3:
                continue
            span_r = np.subtract(*np.quantile(rel[leaf] @ v, [0.95, 0.05]))
            span_h = np.subtract(*np.quantile(h[leaf], [0.95, 0.05]))
            if span_r >= p.min_leaf_span * width and span_h >= p.min_leaf_span * door.head:
                leaves.append(leaf)
    return leaves


def free_standing_points(xyz: np.ndarray, cls: np.ndarray, near_wall: np.ndarray, top: np.ndarray, *,
                         cell: float, margin: float) -> np.ndarray:
    """Which points of one storey the classifier called wall (``cls``) but stand free in a room:
    not ``near_wall``, in a room whose ceiling is ``top`` (z, metres, per point; NaN outside every
    room), in a plan cell of ``cell`` metres whose points (the ceiling's aside) all stop more than
    ``margin`` (metres, one or per point) below it. Wall points outside every room are a wall the
    model missed, not furniture.

    >>> xyz = np.array([[0.1, 0.1, 1.0], [0.1, 0.1, 1.8], [2.1, 0.1, 1.0], [2.1, 0.1, 2.9], [4.1, 0.1, 1.0],
    ...                 [6.1, 0.1, 1.0]])
    >>> cls, top = np.full(6, 2), np.array([3.0, 3.0, 3.0, 3.0, 3.0, np.nan])
    >>> near = np.array([0, 0, 0, 0, 1, 0], bool)
    >>> free_standing_points(xyz, cls, near, top, cell=0.25, margin=0.4).tolist()
    [True, True, False, False, False, False]
    """
    reach = _reach(np.floor(xyz[:, :2] / cell).astype(np.int64), np.where(cls != PointClass.CEILING, xyz[:, 2], -np.inf))
    with np.errstate(invalid="ignore"):
        short = reach < top - margin  # NaN (no room): False
    return (cls == PointClass.WALL) & ~near_wall & short


def glazed_wall(framed: np.ndarray | None, along: np.ndarray, across: np.ndarray, *, length: float,
                thickness: float, band: float, cell: float) -> bool:
    """Whether a fitted wall (``length`` and ``thickness``, metres) is a glass partition: the
    frame points (``framed``, of points at ``along`` / ``across`` its axes, metres) inside its
    box, ``band`` beyond its faces, span at least half its length on a grid of ``cell`` metres.

    >>> along = np.linspace(0.0, 4.0, 81)
    >>> glazed_wall(along < 3.0, along, np.zeros(81), length=4.0, thickness=0.1, band=0.05, cell=0.25)
    True
    >>> glazed_wall(along < 1.0, along, np.zeros(81), length=4.0, thickness=0.1, band=0.05, cell=0.25)
    False
    """
    if framed is None or cell <= 0 or not framed.any():
        return False
    inside = framed & (np.abs(across) <= thickness / 2.0 + band) & (along >= 0) & (along <= length)
    return bool(len(np.unique(np.floor(along[inside] / cell))) * cell >= length / 2.0)


def label_points(model: BuildingModel, xyz: np.ndarray, normals: np.ndarray, cls: np.ndarray, storey: np.ndarray,
                 *, settings: LabelPoints, frame: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """The final class of every point (world ``xyz``, unit ``normals``, the classes ``cls`` so far);
    ``frame`` marks the glass partitions' frames (``parse_spaces``), which stay wall.

    Returns
    -------
    cls : ndarray of int8
        ``cls`` with the points on a wall's face, in its openings and on an open door's leaf made
        wall, and the wall points standing free or out of a wall's face made clutter.
    source : ndarray of int8
        What decided each class: an index into :data:`SOURCES`.
    report : dict
        Per storey: ``walls`` and ``doors`` looked at, ``leaves`` found, ``ceilings`` (each
        room's, z, as the free-standing rule took them), and
        per rule the points it relabelled, by the class it took them from.
    """
    p = settings
    out = np.asarray(cls).astype(np.int8, copy=True)
    source = np.zeros(len(out), dtype=np.int8)
    normals = np.nan_to_num(np.asarray(normals, dtype=np.float64))
    walls: Mapping = {w.id: w for w in model.walls}
    framed = None if frame is None else np.asarray(frame, dtype=bool)
    report: dict = {"storeys": {}}
    for level in sorted({w.storey for w in model.walls}, key=str):
        mine = np.flatnonzero(np.asarray(storey) == level)
        index = _Index(xyz[mine, :2])
        here = {"walls": 0, "doors": 0, "leaves": 0, "ceilings": {}, "wall_face": {}, "door_leaf": {},
                "free_standing": {}, "in_front": {}, "in_opening": {}}
        on_face = np.zeros(len(out), dtype=bool)
        near_wall = np.zeros(len(out), dtype=bool)
        nearest = np.full(len(out), np.inf)  # how far from the nearest face, in the span of its wall
        proud = np.zeros(len(out), dtype=bool)  # ... and standing out of it into a room
        rooms = [sp for sp in model.spaces if sp.storey == level and len(sp.polygon) >= 3 and sp.ceiling is not None]
        rooms_here = shapely.union_all([shapely.Polygon(sp.polygon) for sp in rooms])
        for wall in (w for w in model.walls if w.storey == level):
            here["walls"] += 1
            start, d, n, length = wall_axes(wall)
            take = mine[index.box(*_corners([np.asarray(wall.start), np.asarray(wall.end)],
                                            wall.thickness / 2.0 + max(p.face_band, p.free_reach)))]
            rel = xyz[take, :2] - start
            along, across = rel @ d, rel @ n
            # a glass partition's faces are panes: what lies on them stands against the glass
            # (its frame is wall already)
            faced = not glazed_wall(None if framed is None else framed[take], along, across, length=length,
                                    thickness=wall.thickness, band=p.face_band, cell=p.column_cell)
            if p.face_angle > 0 and faced:
                hit = wall_face_points(wall, xyz[take, :2], xyz[take, 2], normals[take], band=p.face_band,
                                       angle=p.face_angle)
                on_face[take[hit]] = True
            near_wall[take[(along >= -p.free_reach) & (along <= length + p.free_reach)
                           & (np.abs(across) <= wall.thickness / 2.0 + p.free_reach)]] = True
            off, fit = np.abs(across) - wall.thickness / 2.0, wall.residual
            h = xyz[take, 2] - (wall.base if wall.base is not None else 0.0)
            span = (along >= 0) & (along <= length) & (h >= 0) & (h <= wall.reach)
            if fit and p.face_fit > 0 and p.face_lean > 0 and faced:
                leaning = np.abs(normals[take, :2] @ n) >= np.cos(np.radians(p.face_lean))
                on_face[take[span & (np.abs(off) <= p.face_fit * fit) & leaning]] = True
            closer = span & (np.abs(off) < nearest[take])
            nearest[take[closer]] = np.abs(off[closer])
            out_of = np.zeros(len(take), dtype=bool)
            if fit and p.proud_fit > 0 and p.column_cell > 0:
                probe = start + d * length * np.array([0.25, 0.5, 0.75])[:, None]
                for side in (-1, 1):
                    room = shapely.contains_xy(rooms_here, *(probe + side * n * (wall.thickness / 2.0 + p.face_band)).T)
                    if room.any():
                        out_of |= (np.sign(across) == side) & (off > p.proud_fit * fit) & (off <= p.free_reach)
            proud[take[closer]] = out_of[closer]
        free = np.zeros(len(out), dtype=bool)
        if p.column_cell > 0 and rooms and len(mine):
            top, margin = _ceilings(rooms, xyz[mine, :2], p, inset=p.free_reach)
            here["ceilings"] = {str(sp.id): round(float(sp.ceiling), 3) for sp in rooms}
            hit = free_standing_points(xyz[mine], out[mine], near_wall[mine], top,
                                       cell=p.column_cell, margin=margin)
            free[mine[hit]] = True
            if framed is not None:
                free &= ~framed
        in_opening = np.zeros(len(out), dtype=bool)
        if p.reveals:
            for opening in (o for o in model.openings if walls[o.wall].storey == level):
                wall = walls[opening.wall]
                start, d, _, _ = wall_axes(wall)
                centre = start + d * opening.position
                take = mine[index.box(*_corners([centre], opening.width / 2.0 + wall.thickness + p.face_band))]
                in_opening[take[opening_points(opening, wall, xyz[take, :2], xyz[take, 2], band=p.face_band)]] = True
        on_leaf = np.zeros(len(out), dtype=bool)
        if p.min_leaf_span > 0:
            for door in (o for o in model.openings if o.kind == "door" and walls[o.wall].storey == level):
                wall = walls[door.wall]
                here["doors"] += 1
                start, d, _, _ = wall_axes(wall)
                centre = start + d * door.position
                take = mine[index.box(*_corners([centre], door.width * 1.5 + wall.thickness + p.leaf_band))]
                for leaf in door_leaf_points(door, wall, xyz[take, :2], xyz[take, 2], normals[take], p):
                    on_leaf[take[leaf]] = True
                    here["leaves"] += 1
        on_leaf &= ~on_face
        in_opening &= (out == PointClass.CLUTTER) & ~on_face & ~on_leaf  # not a doorway's floor, nor the ceiling
        free &= ~on_face & ~on_leaf & ~in_opening
        if proud.any():
            # what stands in front of a face up to its room's ceiling is the building's: a pilaster,
            # a beam, a window's trim; furniture stops short of it
            ahead = np.flatnonzero(proud & (out != PointClass.CEILING))
            ceiling, margin = _ceilings(rooms, xyz[ahead, :2], p, inset=0.0)
            reach = _reach(np.floor(xyz[ahead, :2] / p.column_cell).astype(np.int64), xyz[ahead, 2])
            with np.errstate(invalid="ignore"):
                proud[ahead[~(reach < ceiling - margin)]] = False
        proud &= (out == PointClass.WALL) & ~on_face & ~on_leaf & ~free & ~in_opening
        if framed is not None:
            proud &= ~framed
        for rule, mask, to, code in (("wall_face", on_face, PointClass.WALL, 1),
                                     ("door_leaf", on_leaf, PointClass.WALL, 2),
                                     ("in_opening", in_opening, PointClass.WALL, 5),
                                     ("free_standing", free, PointClass.CLUTTER, 3),
                                     ("in_front", proud, PointClass.CLUTTER, 4)):
            changed = mask & (out != to)
            was, count = np.unique(out[changed], return_counts=True)
            here[rule] = {PointClass(int(c)).name.lower(): int(k) for c, k in zip(was, count)}
            out[changed] = to
            source[changed] = code
        log.info("storey %s: %d points on %d walls' faces, %d in their openings and %d on %d door leaves (of %d "
                 "doors) made wall, %d standing free of them and %d out of their faces clutter", level,
                 sum(here["wall_face"].values()), here["walls"], sum(here["in_opening"].values()),
                 sum(here["door_leaf"].values()), here["leaves"], here["doors"],
                 sum(here["free_standing"].values()), sum(here["in_front"].values()))
        report["storeys"][str(level)] = here
    report["relabelled"] = int((source > 0).sum())
    return out, source, report
