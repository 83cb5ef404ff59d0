"""Office furniture: desks, chairs, cabinets and bookshelves, placed inside rooms.

Furniture is what makes an indoor scan hard: it occludes walls and floors, casts shadows,
and its points must not be mistaken for structure. Each item is a handful of boxes (a desk's
top and legs, a chair's seat, back and base, a bookshelf's frame, shelves and runs of books)
so that its points have the broken, non-planar look of real clutter.

Items are drawn at ``clutter_per_m2`` per square metre of room interior, kept wholly inside
the room, clear of each other, of the doors' swing zones and of the scanner stations (a
surveyor sets the tripod in a free spot); nothing taller than a window's sill stands right in
front of it (a desk may, a bookshelf may not). Bookshelves and cabinets mostly stand against a
wall, as in real offices; chairs mostly sit at desks. ``wall_clutter_per_m`` adds cabinets
and bookshelves flush against the walls (an archive, a library), per metre of wall face.
Columns are kept clear like stations; a mobile scanner's whole path is.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from orthobim.frame import rotate_xy
from orthobim.synth.layout import Layout, Space, Wall
from orthobim.synth.params import LayoutParams

log = logging.getLogger("orthobim.synth")

KINDS = ("desk", "chair", "cabinet", "bookshelf")
#: How often each kind is drawn (chairs also come with desks, see CHAIR_AT_DESK).
KIND_WEIGHTS = (0.35, 0.2, 0.25, 0.2)
#: Chance that an item of each kind stands with its back to a wall.
AGAINST_WALL = {"desk": 0.5, "chair": 0.0, "cabinet": 0.7, "bookshelf": 0.9}
#: Chance that a desk gets a chair in front of it.
CHAIR_AT_DESK = 0.7
#: Gap between an item's back and the wall behind it (metres): no coincident faces.
WALL_GAP = 0.01
#: Clear space kept between items (metres).
CLEARANCE = 0.05
#: Free radius around a scanner station (metres): the tripod's legs and the surveyor.
STATION_CLEARANCE = 0.6
#: How far a door's keep-out zone reaches into the rooms, and past the door's sides (metres).
DOOR_REACH, DOOR_SIDE = 1.0, 0.3
#: How far the zone in front of a window reaches into the room, and past its jambs (metres).
WINDOW_REACH, WINDOW_SIDE = 0.5, 0.1
#: Headroom kept between the tallest item and the ceiling (metres).
HEADROOM = 0.15
#: Placement attempts per item before it is dropped.
ATTEMPTS = 40


@dataclass(frozen=True)
class Piece:
    """One box of an item: plan centre, half sizes along its own axes, yaw, and z range (metres)."""

    centre: tuple[float, float]
    half: tuple[float, float]
    yaw: float  # radians, counter-clockwise
    z0: float
    z1: float


@dataclass(frozen=True)
class Furniture:
    """A placed item; ``pieces`` in the building's local frame, ``z`` absolute."""

    kind: str
    storey: int
    space: int
    footprint: Polygon
    pieces: tuple[Piece, ...]


# Item designs in the item's own frame: x along its width, y along its depth with the back at
# +y, z up from the floor. Each returns (width, depth, boxes) with boxes (x0, y0, x1, y1, z0, z1).


def _desk(rng: np.random.Generator, headroom: float):
    w, d, h = rng.uniform(1.2, 1.8), rng.uniform(0.6, 0.8), rng.uniform(0.72, 0.76)
    hw, hd, leg, top = w / 2, d / 2, 0.05, 0.03
    boxes = [(-hw, -hd, hw, hd, h - top, h)]
    for sx in (-1, 1):
        for sy in (-1, 1):
            x = sx * (hw - 0.03 - leg / 2)
            y = sy * (hd - 0.03 - leg / 2)
            boxes.append((x - leg / 2, y - leg / 2, x + leg / 2, y + leg / 2, 0.0, h - top))
    if rng.random() < 0.5:  # a modesty panel between the back legs
        boxes.append((-hw + 0.08, hd - 0.06, hw - 0.08, hd - 0.04, 0.3, h - top))
    return w, d, boxes


def _chair(rng: np.random.Generator, headroom: float):
    w = rng.uniform(0.44, 0.52)
    seat, back_top = rng.uniform(0.42, 0.48), rng.uniform(0.85, 1.05)
    hw = w / 2
    boxes = [
        (-hw, -hw, hw, hw, seat - 0.06, seat),  # seat
        (-hw, hw - 0.05, hw, hw, seat + 0.04, back_top),  # back rest
        (-0.03, -0.03, 0.03, 0.03, 0.08, seat - 0.06),  # gas column
        (-0.28, -0.03, 0.28, 0.03, 0.02, 0.08),  # star base, as two crossed bars
        (-0.03, -0.28, 0.03, 0.28, 0.02, 0.08),
    ]
    return 0.56, 0.56, boxes


def _cabinet(rng: np.random.Generator, headroom: float):
    w, d = rng.uniform(0.4, 1.2), rng.uniform(0.4, 0.6)
    h = rng.uniform(1.8, 2.1) if rng.random() < 0.3 else rng.uniform(0.7, 1.3)
    h = min(h, headroom)
    return w, d, [(-w / 2, -d / 2, w / 2, d / 2, 0.0, h)]


def _bookshelf(rng: np.random.Generator, headroom: float):
    w, d = rng.uniform(0.8, 1.2), rng.uniform(0.28, 0.4)
    h = min(rng.uniform(1.8, 2.2), headroom)
    hw, hd, board = w / 2, d / 2, 0.02
    boxes = [
        (-hw, -hd, -hw + board, hd, 0.0, h),  # sides
        (hw - board, -hd, hw, hd, 0.0, h),
        (-hw, hd - 0.01, hw, hd, 0.0, h),  # back panel
        (-hw + board, -hd, hw - board, hd - 0.01, h - board, h),  # top
    ]
    levels = max(2, int(round(h / 0.36)))
    gap = (h - board) / levels
    for k in range(levels):
        z = k * gap
        boxes.append((-hw + board, -hd, hw - board, hd - 0.01, z, z + board))  # shelf board
        x = -hw + board + rng.uniform(0.0, 0.1)
        while x < hw - board - 0.05:  # runs of books, as boxes of random width and height
            run = min(rng.uniform(0.08, 0.4), hw - board - x)
            if rng.random() < 0.75:
                tall = rng.uniform(0.55, 0.9) * (gap - board)
                deep = rng.uniform(0.6, 0.95) * (d - 0.01)
                boxes.append((x, hd - 0.01 - deep, x + run, hd - 0.01, z + board, z + board + tall))
            x += run + rng.uniform(0.0, 0.08)
    return w, d, boxes


DESIGNS = {"desk": _desk, "chair": _chair, "cabinet": _cabinet, "bookshelf": _bookshelf}


def _footprint(centre: np.ndarray, width: float, depth: float, yaw: float) -> Polygon:
    local = np.array([[-width / 2, -depth / 2], [width / 2, -depth / 2], [width / 2, depth / 2], [-width / 2, depth / 2]])
    return Polygon(rotate_xy(local, yaw) + centre)


def _pieces(centre: np.ndarray, yaw: float, boxes, floor: float) -> tuple[Piece, ...]:
    out = []
    for x0, y0, x1, y1, z0, z1 in boxes:
        c = rotate_xy([(x0 + x1) / 2, (y0 + y1) / 2], yaw) + centre
        out.append(Piece(centre=(float(c[0]), float(c[1])), half=((x1 - x0) / 2, (y1 - y0) / 2), yaw=float(yaw),
                         z0=floor + z0, z1=floor + z1))
    return tuple(out)


def door_zones(plan: Layout, storey: int) -> list[Polygon]:
    """Plan areas kept free in front of and behind every door of ``storey``."""
    walls: dict[str, Wall] = {w.id: w for w in plan.walls if w.storey == storey}
    zones = []
    for o in plan.openings:
        if o.storey != storey or o.kind != "door":
            continue
        w = walls[o.wall]
        d, n = w.direction, w.left
        c = np.asarray(o.centre)
        along, across = o.width / 2 + DOOR_SIDE, w.thickness / 2 + DOOR_REACH
        corners = [c + sa * along * d + sb * across * n for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        zones.append(Polygon(corners))
    return zones


def window_zones(plan: Layout, storey: int) -> list[tuple[Polygon, float]]:
    """Plan areas in front of every window of ``storey``, each with its sill above the floor (metres).

    A zone runs from the wall's centre-line :data:`WINDOW_REACH` past its inner face, and
    :data:`WINDOW_SIDE` past the jambs; the inside of an exterior wall is on its left.
    """
    walls: dict[str, Wall] = {w.id: w for w in plan.walls if w.storey == storey}
    zones = []
    for o in plan.openings:
        if o.storey != storey or o.kind != "window":
            continue
        w = walls[o.wall]
        d, n = w.direction, w.left
        c = np.asarray(o.centre)
        along, reach = o.width / 2 + WINDOW_SIDE, w.thickness / 2 + WINDOW_REACH
        corners = [c + sa * along * d + sb * n for sa, sb in ((-1, 0.0), (1, 0.0), (1, reach), (-1, reach))]
        zones.append((Polygon(corners), o.sill))
    return zones


def _wall_spot(interior: Polygon, width: float, depth: float, rng: np.random.Generator):
    """A position and yaw with the item's back to a random stretch of the room's boundary."""
    ring = np.asarray(interior.exterior.coords)  # counter-clockwise: the room is on the left
    edges = ring[1:] - ring[:-1]
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    usable = lengths >= width + 2 * CLEARANCE
    if not usable.any():
        return None
    weights = np.where(usable, lengths, 0.0)
    k = int(rng.choice(len(edges), p=weights / weights.sum()))
    t = edges[k] / lengths[k]
    inward = np.array([-t[1], t[0]])
    s = rng.uniform(width / 2 + CLEARANCE, lengths[k] - width / 2 - CLEARANCE)
    centre = ring[k] + s * t + inward * (depth / 2 + WALL_GAP)
    yaw = float(np.arctan2(inward[0], -inward[1]))  # the item's +y (its back) points at the wall
    return centre, yaw


def _free_spot(interior: Polygon, kind: str, rng: np.random.Generator):
    x0, y0, x1, y1 = interior.bounds
    centre = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
    yaw = rng.uniform(0, 2 * np.pi) if kind == "chair" else float(rng.integers(4)) * np.pi / 2
    return centre, yaw


#: Kinds that ``wall_clutter_per_m`` adds against the walls, and how often each.
WALL_KINDS, WALL_KIND_WEIGHTS = ("cabinet", "bookshelf"), (0.4, 0.6)


def _furnish(space: Space, floor: float, ceiling: float, blocked, below_sill, p: LayoutParams,
             rng: np.random.Generator):
    """Furniture for one room; ``blocked`` plan areas stay free, ``below_sill`` (zone, sill
    height) pairs take only items lower than the sill."""
    target = int(rng.poisson(p.clutter_per_m2 * space.interior.area))
    inside = space.interior.buffer(-0.5 * WALL_GAP, join_style="mitre")
    placed: list[Furniture] = []
    taken = list(blocked)
    headroom = ceiling - HEADROOM

    def try_place(kind, width, depth, boxes, spot):
        centre, yaw = spot
        foot = _footprint(centre, width, depth, yaw)
        if not inside.contains(foot) or any(foot.intersects(t) for t in taken):
            return None
        top = max(b[5] for b in boxes)
        if any(top > sill and foot.intersects(zone) for zone, sill in below_sill):
            return None
        item = Furniture(kind=kind, storey=space.storey, space=space.id, footprint=foot,
                         pieces=_pieces(centre, yaw, boxes, floor))
        placed.append(item)
        taken.append(foot.buffer(CLEARANCE, join_style="mitre"))
        return centre, yaw, depth

    while len(placed) < target:
        kind = KINDS[int(rng.choice(len(KINDS), p=KIND_WEIGHTS))]
        width, depth, boxes = DESIGNS[kind](rng, headroom)
        against = rng.random() < AGAINST_WALL[kind]
        done = None
        for _ in range(ATTEMPTS):
            spot = _wall_spot(space.interior, width, depth, rng) if against else _free_spot(space.interior, kind, rng)
            if spot is not None and (done := try_place(kind, width, depth, boxes, spot)) is not None:
                break
        if done is None:
            target -= 1  # no room left for it: the room is full enough
            continue
        if kind == "desk" and len(placed) < target and rng.random() < CHAIR_AT_DESK:
            centre, yaw, desk_depth = done
            cw, cd, cboxes = _chair(rng, headroom)
            front = rotate_xy([0.0, -1.0], yaw)
            seat = centre + front * (desk_depth / 2 + cd / 2 + 2 * CLEARANCE)
            # the chair's back faces away from the desk, a little askew
            try_place("chair", cw, cd, cboxes, (seat, yaw + np.pi + rng.uniform(-0.4, 0.4)))
    if p.wall_clutter_per_m > 0:
        # drawn after the room's other items, so without it the room is furnished as before
        extra = int(rng.poisson(p.wall_clutter_per_m * space.interior.exterior.length))
        for _ in range(extra):
            kind = WALL_KINDS[int(rng.choice(len(WALL_KINDS), p=WALL_KIND_WEIGHTS))]
            width, depth, boxes = DESIGNS[kind](rng, headroom)
            for _ in range(ATTEMPTS):
                spot = _wall_spot(space.interior, width, depth, rng)
                if spot is not None and try_place(kind, width, depth, boxes, spot) is not None:
                    break
    return placed


def place_clutter(plan: Layout, stations, p: LayoutParams, rng: np.random.Generator,
                  path: bool = False) -> list[Furniture]:
    """Furnish every room of every storey.

    Parameters
    ----------
    plan : Layout
        The building, local frame.
    stations : sequence of Station
        Scanner stations (``xyz``, ``storey``); furniture keeps :data:`STATION_CLEARANCE` from them.
    p : LayoutParams
        Reads ``clutter_per_m2`` and ``wall_clutter_per_m``.
    rng : numpy.random.Generator
    path : bool
        ``stations`` are a mobile scanner's positions in path order: the whole path is kept
        :data:`STATION_CLEARANCE` clear.

    Returns
    -------
    list of Furniture
        In room order; corridors stay empty.
    """
    items: list[Furniture] = []
    for storey in plan.storeys:
        blocked = door_zones(plan, storey.index)
        windows = window_zones(plan, storey.index)
        mine = [s.xyz[:2] for s in stations if s.storey == storey.index]
        if path and len(mine) > 1:
            blocked.append(shapely.LineString(mine).buffer(STATION_CLEARANCE))
        else:
            blocked += [shapely.Point(x, y).buffer(STATION_CLEARANCE) for x, y in mine]
        blocked += [c.footprint().buffer(CLEARANCE, join_style="mitre") for c in plan.columns
                    if c.storey == storey.index]
        for space in plan.spaces:
            if space.storey != storey.index or space.kind != "room":
                continue
            items += _furnish(space, storey.elevation, storey.elevation + space.ceiling_height, blocked, windows,
                              p, rng)
    log.info("clutter: %d items (desk, chair, cabinet, bookshelf: %s)", len(items),
             ", ".join(str(sum(i.kind == k for i in items)) for k in KINDS))
    return items

