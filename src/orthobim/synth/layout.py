"""Manhattan-world building layouts: storeys, spaces, walls, openings (doors, windows) and slabs.

Everything here is in the building's local frame: the building's centre-line rectangle is
``[0, W] x [0, D]`` (metres), the ground floor's top is ``z = 0``, and nothing is rotated or
offset yet (:mod:`orthobim.synth.reference` does that at the very end, in float64).

A storey is drawn in three steps, each from the one random generator passed down:

1. a corridor that runs the building's length (sometimes bending into an L at one end) and
   bands of rooms beside it, split recursively along the axes; some neighbouring rooms are
   merged into L-shaped rooms;
2. walls on every boundary between two spaces (or a space and the outside), read off a grid
   of the spaces' rectangle edges, so each wall separates exactly two spaces;
3. door openings along a breadth-first tree from the corridor, so every room is reachable.

Once every storey is drawn, the exterior walls get their openings: entrance doors in the
ground floor corridor's exterior walls, then windows, evenly spaced, in every room's exterior
walls (and some of the corridors'). They come last so that they draw from the generator after
the whole floor plan, and a seed's plan does not depend on the window params. An opening is a
hole through the wall's full depth; its reveals (jambs, sill, head) are the only surfaces an
indoor scan sees that show how thick an exterior wall is.

A space's interior is its centre-line polygon minus the wall solids (shapely), so interiors
and walls tile the building exactly; every polygon is axis-aligned (rectilinear).
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from orthobim.errors import ParamsError
from orthobim.synth.params import WINDOW_LINTEL, BuildingParams, LayoutParams

log = logging.getLogger("orthobim.synth")

#: Room splits and the corridor snap to this module (metres), as a drawn plan would.
GRID = 0.05
#: Wall thicknesses and ceiling heights are drawn to the centimetre.
FINE = 0.01
#: Chance that a split cuts across the longer side of a rectangle (rooms open onto the corridor).
SPLIT_ACROSS_PROBABILITY = 0.8
#: A cut this close to an existing partition line (in units of min_room_width) moves onto it.
ALIGN = 0.5
#: Clear distance between a door and the face of a wall meeting the door's wall (metres).
DOOR_MARGIN = 0.10
#: Thickness of a suspended ceiling board, at most the plenum (metres).
CEILING_BOARD = 0.02
#: Fresh partitions drawn for a storey before giving up on connecting every room by doors.
MAX_ATTEMPTS = 50
#: Clear distance between a window and the face of a wall meeting its wall, and between two
#: openings in one exterior wall (metres).
OPENING_GAP = 0.30

#: Columns keep this far from the wall faces around them and from each other (metres): clear
#: of doors' swings and windows, with room to walk round them.
COLUMN_CLEARANCE = 1.0
#: Walls shorter than this (metres) are not made glass partitions.
GLASS_MIN_LENGTH = 1.5
#: Positions tried for each column before it is left out.
COLUMN_ATTEMPTS = 50

EXTERIOR = -1

Rect = tuple[float, float, float, float]  # (x0, y0, x1, y1), metres


@dataclass(frozen=True)
class Storey:
    """One storey: floor top at ``elevation``; ``height`` is floor top to the next floor top."""

    index: int
    elevation: float
    height: float
    ceiling_height: float  # the highest ceiling above the floor, metres


@dataclass(frozen=True)
class Space:
    """A room or corridor: a union of axis-aligned centre-line rectangles."""

    id: int
    storey: int
    kind: str  # "room" or "corridor"
    rects: tuple[Rect, ...]
    ceiling_height: float  # above the storey's floor top, metres
    centreline: Polygon
    interior: Polygon  # centre-line polygon minus the wall solids, counter-clockwise


@dataclass(frozen=True)
class Wall:
    """A straight wall on a centre-line from ``start`` to ``end``; space ``a`` is on its left.

    ``extension`` is how far the solid runs past ``start`` and ``end`` (metres): at an L corner
    one of the two walls runs on by half the other's thickness to close the corner.
    """

    id: str
    storey: int
    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float
    height: float
    base: float
    spaces: tuple[int, int]  # (a, b); b = -1 for the outside
    face_heights: tuple[float, float]  # ceiling heights on the a side and the b side, metres
    extension: tuple[float, float] = (0.0, 0.0)
    glass: bool = False  # a glass partition: only its frame returns points

    @property
    def exterior(self) -> bool:
        return self.spaces[1] == EXTERIOR

    @property
    def length(self) -> float:
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from start to end, shape (2,)."""
        d = np.subtract(self.end, self.start, dtype=float)
        return d / np.linalg.norm(d)

    @property
    def left(self) -> np.ndarray:
        """Unit normal towards space ``a``, shape (2,)."""
        dx, dy = self.direction
        return np.array([-dy, dx])

    def footprint(self) -> Polygon:
        """The wall solid in plan, including its corner extension (an axis-aligned rectangle)."""
        p0 = np.asarray(self.start) - self.extension[0] * self.direction
        p1 = np.asarray(self.end) + self.extension[1] * self.direction
        h = 0.5 * self.thickness * self.left
        corners = [p0 - h, p1 - h, p1 + h, p0 + h]
        xs = [c[0] for c in corners]
        ys = [c[1] for c in corners]
        return box(min(xs), min(ys), max(xs), max(ys))


@dataclass(frozen=True)
class Opening:
    """A hole through a wall's full depth: a ``"door"`` (``sill == 0``) or a ``"window"``.

    ``centre`` lies on the wall's centre-line, ``offset`` (metres) from the wall's start;
    ``sill`` and ``height`` are above the wall's base (metres). Interior doors connect two
    spaces; doors in an exterior wall are entrances.
    """

    wall: str
    storey: int
    kind: str  # "door" or "window"
    centre: tuple[float, float]
    offset: float
    width: float
    height: float
    sill: float


@dataclass(frozen=True)
class Slab:
    """A horizontal slab: a storey's floor, a space's suspended ceiling, or the roof (space None)."""

    storey: int
    kind: str  # "floor" or "ceiling"
    space: int | None
    polygon: Polygon
    top: float
    bottom: float


@dataclass(frozen=True)
class Column:
    """A free-standing box column in ``space``, from its storey's floor to the space's ceiling.

    ``centre`` and ``size`` (along x, along y) in metres; ``base`` is the floor top and
    ``height`` the space's ceiling height above it.
    """

    id: str
    storey: int
    space: int
    centre: tuple[float, float]
    size: tuple[float, float]
    base: float
    height: float

    def footprint(self) -> Polygon:
        (cx, cy), (sx, sy) = self.centre, self.size
        return box(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)


@dataclass
class Layout:
    """A whole building in its local frame."""

    size: tuple[float, float]
    exterior_thickness: float
    storeys: list[Storey] = field(default_factory=list)
    spaces: list[Space] = field(default_factory=list)
    walls: list[Wall] = field(default_factory=list)
    openings: list[Opening] = field(default_factory=list)
    slabs: list[Slab] = field(default_factory=list)
    columns: list[Column] = field(default_factory=list)

    def space(self, space_id: int) -> Space:
        return self._by_id[space_id]

    def __post_init__(self):
        self._by_id: dict[int, Space] = {}

    def index(self) -> None:
        """Refresh the id lookup after the lists are filled."""
        self._by_id = {s.id: s for s in self.spaces}

    def outline(self) -> Polygon:
        """The building's outer outline (outer faces of the exterior walls)."""
        w, d = self.size
        h = 0.5 * self.exterior_thickness
        return box(-h, -h, w + h, d + h)


# --------------------------------------------------------------------------------------------
# drawing numbers


def _snap(value: float, low: float, high: float, step: float) -> float:
    """``value`` rounded to a multiple of ``step`` inside ``[low, high]`` where one exists."""
    snapped = round(value / step) * step
    if snapped < low - 1e-9:
        snapped = np.ceil(low / step - 1e-9) * step
    if snapped > high + 1e-9:
        snapped = np.floor(high / step + 1e-9) * step
    if not low - 1e-9 <= snapped <= high + 1e-9:  # the range is narrower than one step
        snapped = min(max(value, low), high)
    return round(float(snapped), 6)


def _draw(rng: np.random.Generator, bounds: tuple[float, float], step: float) -> float:
    low, high = bounds
    return _snap(rng.uniform(low, high), low, high, step)


# --------------------------------------------------------------------------------------------
# step 1: the partition of a storey into a corridor and rooms


def _split(rect: Rect, n: int, min_width: float, rng: np.random.Generator, lines: dict[int, list[float]]) -> list[Rect]:
    """Split ``rect`` recursively into about ``n`` rectangles at least ``min_width`` wide.

    ``lines`` holds the coordinates of the storey's partition lines so far, per axis (0: x,
    1: y); a cut that would land within ``ALIGN * min_width`` of one is moved onto it where
    that leaves both sides wide enough. Walls then line up across the corridor and between
    neighbouring rooms, instead of jogging by a few decimetres, and the new cut is recorded.
    """
    x0, y0, x1, y1 = rect
    sizes = (x1 - x0, y1 - y0)
    axes = [a for a in (0, 1) if sizes[a] >= 2 * min_width - 1e-9]
    if n <= 1 or not axes:
        return [rect]
    if len(axes) == 2:
        longer = int(sizes[1] > sizes[0])
        axis = longer if rng.random() < SPLIT_ACROSS_PROBABILITY else 1 - longer
    else:
        axis = axes[0]
    n1 = n // 2 if n % 2 == 0 else n // 2 + int(rng.integers(0, 2))
    lo, hi = (x0, x1) if axis == 0 else (y0, y1)
    # cut near the share of rooms each side gets, jittered so rooms differ in size
    share = n1 / n + rng.uniform(-0.12, 0.12)
    low, high = lo + min_width, hi - min_width
    cut = _snap(lo + share * (hi - lo), low, high, GRID)
    near = [c for c in lines[axis] if abs(c - cut) < ALIGN * min_width and low - 1e-9 <= c <= high + 1e-9]
    if near:
        cut = min(near, key=lambda c: abs(c - cut))
    lines[axis].append(cut)
    if axis == 0:
        first, second = (x0, y0, cut, y1), (cut, y0, x1, y1)
    else:
        first, second = (x0, y0, x1, cut), (x0, cut, x1, y1)
    return _split(first, n1, min_width, rng, lines) + _split(second, n - n1, min_width, rng, lines)


def _allocate(regions: list[Rect], n_rooms: int, min_width: float) -> list[int]:
    """Rooms per region, proportional to area (largest remainder), at least one each."""
    areas = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in regions])
    capacity = np.array(
        [max(1, int((r[2] - r[0]) // min_width) * int((r[3] - r[1]) // min_width)) for r in regions]
    )
    quota = max(n_rooms, len(regions)) * areas / areas.sum()
    counts = np.maximum(1, np.floor(quota).astype(int))
    order = np.argsort(-(quota - np.floor(quota)), kind="stable")
    for i in order:
        if counts.sum() >= n_rooms:
            break
        counts[i] += 1
    return [int(c) for c in np.minimum(counts, capacity)]


def _shared_length(a: Rect, b: Rect) -> float:
    """Length of the boundary two touching rectangles share (0 if they only meet at a corner)."""
    if abs(a[2] - b[0]) < 1e-9 or abs(b[2] - a[0]) < 1e-9:
        return max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    if abs(a[3] - b[1]) < 1e-9 or abs(b[3] - a[1]) < 1e-9:
        return max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    return 0.0


def _draw_partition(length: float, depth: float, n_rooms: int, p: LayoutParams, rng: np.random.Generator):
    """A corridor and rooms filling ``[0, length] x [0, depth]``, the corridor along the length.

    Returns
    -------
    corridor : list of Rect
        One rectangle, or two for an L-shaped corridor.
    rooms : list of list of Rect
        Each room as one rectangle, or two for an L-shaped room.
    """
    mr = p.min_room_width
    cw = _draw(rng, p.corridor_width, GRID)
    if depth >= 2 * mr + cw:  # rooms on both sides of the corridor
        lo, hi = max(mr, 0.3 * depth), min(depth - mr - cw, 0.7 * depth - cw)
        if lo > hi:
            lo, hi = mr, depth - mr - cw
        v0 = _draw(rng, (lo, hi), GRID)
    elif depth >= mr + cw:  # a single-loaded corridor along one exterior wall (mirrored below)
        v0 = 0.0
    else:
        raise ParamsError(
            f"a building {depth:g} m deep has no room for a corridor of {cw:g} m and rooms of "
            f"{mr:g} m (synthesize.layout.min_room_width): make the building's size larger"
        )
    v1 = round(v0 + cw, 6)
    corridor = [(0.0, v0, length, v1)]
    regions = []
    if v0 > 0:
        regions.append((0.0, 0.0, length, v0))
    upper_depth = depth - v1
    can_bend = upper_depth >= mr and length >= 2 * mr + cw
    if can_bend and rng.random() < p.corridor_bend_probability:
        # an L: the corridor turns across the upper band, at the end or before an end block
        if rng.random() < 0.5 or length < 3 * mr + cw:
            leg = round(length - cw, 6)
            corridor = [(0.0, v0, length, v1), (leg, v1, length, depth)]
            regions.append((0.0, v1, leg, depth))
        else:
            end = _draw(rng, (mr, max(mr, min(0.35 * length, length - 2 * mr - cw))), GRID)
            leg = round(length - end - cw, 6)
            corridor = [(0.0, v0, round(leg + cw, 6), v1), (leg, v1, round(leg + cw, 6), depth)]
            regions.append((0.0, v1, leg, depth))
            regions.append((round(leg + cw, 6), v0, length, depth))
    elif upper_depth > 0:
        regions.append((0.0, v1, length, depth))
    counts = _allocate(regions, n_rooms, mr)
    lines = {0: sorted({v for r in regions + corridor for v in (r[0], r[2])}),
             1: sorted({v for r in regions + corridor for v in (r[1], r[3])})}
    rooms = [[r] for region, n in zip(regions, counts) for r in _split(region, n, mr, rng, lines)]
    rooms = _merge_l_shapes(rooms, p, rng)
    rooms = _top_up(rooms, n_rooms, mr, rng, lines)
    # mirror so that bends and single-loaded corridors occur at either end and side
    flip_u, flip_v = rng.random() < 0.5, rng.random() < 0.5

    def mirror(r: Rect) -> Rect:
        x0, y0, x1, y1 = r
        if flip_u:
            x0, x1 = round(length - x1, 6), round(length - x0, 6)
        if flip_v:
            y0, y1 = round(depth - y1, 6), round(depth - y0, 6)
        return (x0, y0, x1, y1)

    return [mirror(r) for r in corridor], [[mirror(r) for r in room] for room in rooms]


def _forms_l(a: Rect, b: Rect) -> bool:
    """Whether two touching rectangles make an L: flush at exactly one end of their contact."""
    for axis in (0, 1):
        lo, hi = axis, axis + 2  # contact across this axis: a's far side on b's near side
        other_lo, other_hi = 1 - axis, 3 - axis
        if abs(a[hi] - b[lo]) < 1e-9 or abs(b[hi] - a[lo]) < 1e-9:
            flush = (abs(a[other_lo] - b[other_lo]) < 1e-9) + (abs(a[other_hi] - b[other_hi]) < 1e-9)
            return flush == 1
    return False


def _merge_l_shapes(rooms: list[list[Rect]], p: LayoutParams, rng: np.random.Generator) -> list[list[Rect]]:
    """Merge some pairs of neighbouring rectangular rooms whose union is an L.

    Each candidate pair (sharing at least ``min_room_width`` of boundary, flush at one end) is
    merged with probability ``l_shape_probability``, in a random order, each room at most once.
    """
    candidates = [
        (i, j)
        for i in range(len(rooms))
        for j in range(i + 1, len(rooms))
        if _shared_length(rooms[i][0], rooms[j][0]) >= p.min_room_width - 1e-9 and _forms_l(rooms[i][0], rooms[j][0])
    ]
    merged: set[int] = set()
    out: dict[int, list[Rect]] = {i: list(r) for i, r in enumerate(rooms)}
    for k in rng.permutation(len(candidates)) if candidates else []:
        i, j = candidates[int(k)]
        if i in merged or j in merged or rng.random() >= p.l_shape_probability:
            continue
        out[i] = out[i] + out.pop(j)
        merged.update((i, j))
    return [out[i] for i in sorted(out)]


def _top_up(rooms: list[list[Rect]], n_rooms: int, min_width: float, rng: np.random.Generator,
            lines: dict[int, list[float]]) -> list[list[Rect]]:
    """Split the largest rectangular rooms in two until there are ``n_rooms`` again.

    Each merge into an L costs a room; splitting others afterwards keeps the count near the
    target without redrawing, which would favour partitions with fewer L-shaped rooms.
    """
    rooms = list(rooms)
    while len(rooms) < n_rooms:
        area = lambda r: (r[2] - r[0]) * (r[3] - r[1])  # noqa: E731
        splittable = [i for i, room in enumerate(rooms) if len(room) == 1
                      and max(room[0][2] - room[0][0], room[0][3] - room[0][1]) >= 2 * min_width - 1e-9]
        if not splittable:
            break
        i = max(splittable, key=lambda k: area(rooms[k][0]))
        halves = _split(rooms[i][0], 2, min_width, rng, lines)
        rooms[i:i + 1] = [[h] for h in halves]
    return rooms


# --------------------------------------------------------------------------------------------
# step 2: walls on the boundaries between spaces


def _label_grid(spaces: list[tuple[int, tuple[Rect, ...]]]):
    """The spaces' rectangle edges as grid lines and the space id of every grid cell."""
    xs = np.unique(np.round([v for _, rects in spaces for r in rects for v in (r[0], r[2])], 6))
    ys = np.unique(np.round([v for _, rects in spaces for r in rects for v in (r[1], r[3])], 6))
    cx, cy = 0.5 * (xs[:-1] + xs[1:]), 0.5 * (ys[:-1] + ys[1:])
    labels = np.full((len(cx), len(cy)), EXTERIOR, dtype=int)
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    for sid, rects in spaces:
        for x0, y0, x1, y1 in rects:
            labels[(gx > x0) & (gx < x1) & (gy > y0) & (gy < y1)] = sid
    return xs, ys, labels


def _boundary_segments(xs, ys, labels):
    """Maximal boundary segments with one pair of spaces along each.

    Yields ``(axis, coord, lo, hi, neg, pos)``: a line ``x = coord`` (axis 0) or ``y = coord``
    (axis 1) from ``lo`` to ``hi``, with space ``neg`` on its low side and ``pos`` on its high.
    """
    padded = np.pad(labels, 1, constant_values=EXTERIOR)
    for axis, lines, along in ((0, xs, ys), (1, ys, xs)):
        for k, coord in enumerate(lines):
            if axis == 0:
                neg, pos = padded[k, 1:-1], padded[k + 1, 1:-1]
            else:
                neg, pos = padded[1:-1, k], padded[1:-1, k + 1]
            j = 0
            while j < len(neg):
                if neg[j] == pos[j]:
                    j += 1
                    continue
                start = j
                while j + 1 < len(neg) and neg[j + 1] == neg[start] and pos[j + 1] == pos[start]:
                    j += 1
                yield axis, float(coord), float(along[start]), float(along[j + 1]), int(neg[start]), int(pos[start])
                j += 1


def _make_walls(storey: int, base: float, spaces: list[Space], p: LayoutParams, exterior_thickness: float,
                rng: np.random.Generator) -> list[Wall]:
    xs, ys, labels = _label_grid([(s.id, s.rects) for s in spaces])
    ceiling = {s.id: s.ceiling_height for s in spaces}
    walls = []
    for axis, coord, lo, hi, neg, pos in _boundary_segments(xs, ys, labels):
        # space a is the inside one for an exterior wall, else the one on the low side
        a, b, a_low = (neg, pos, True) if neg != EXTERIOR else (pos, neg, False)
        if axis == 0:  # x = coord; a on -x means walking +y keeps a on the left
            start, end = ((coord, lo), (coord, hi)) if a_low else ((coord, hi), (coord, lo))
        else:  # y = coord; a on -y means walking -x keeps a on the left
            start, end = ((hi, coord), (lo, coord)) if a_low else ((lo, coord), (hi, coord))
        if b == EXTERIOR:
            thickness = exterior_thickness
            height = ceiling[a]
            faces = (ceiling[a], height)
        else:
            thickness = _draw(rng, p.interior_wall_thickness, FINE)
            height = max(ceiling[a], ceiling[b])
            faces = (ceiling[a], ceiling[b])
        walls.append(
            Wall(id=f"S{storey}W{len(walls):03d}", storey=storey, start=start, end=end, thickness=thickness,
                 height=height, base=base, spaces=(a, b), face_heights=faces)
        )
    return _close_corners(walls)


def _node(xy) -> tuple[float, float]:
    return (round(float(xy[0]), 6), round(float(xy[1]), 6))


def _incidence(walls: list[Wall]) -> dict[tuple[float, float], list[tuple[int, int]]]:
    """For every wall end point: the walls meeting there, as (wall index, 0 start | 1 end)."""
    nodes: dict[tuple[float, float], list[tuple[int, int]]] = {}
    for i, w in enumerate(walls):
        nodes.setdefault(_node(w.start), []).append((i, 0))
        nodes.setdefault(_node(w.end), []).append((i, 1))
    return nodes


def _close_corners(walls: list[Wall]) -> list[Wall]:
    """Run the horizontal wall of every L corner on by half the vertical one's thickness.

    At T and cross junctions a through-going wall already covers the junction; at an L nothing
    would cover the square between the two walls' outer faces, so one wall closes it.
    Extending only one of the two keeps the solids from overlapping in visible faces.
    """
    ext = [list(w.extension) for w in walls]
    for ends in _incidence(walls).values():
        if len(ends) != 2:
            continue
        (i, ei), (j, ej) = ends
        hi, hj = abs(walls[i].direction[1]) < 0.5, abs(walls[j].direction[1]) < 0.5
        if hi == hj:  # collinear: nothing to close
            continue
        horizontal, vertical, end = (i, j, ei) if hi else (j, i, ej)
        ext[horizontal][end] = 0.5 * walls[vertical].thickness
    return [replace(w, extension=(round(e[0], 6), round(e[1], 6))) for w, e in zip(walls, ext)]


# --------------------------------------------------------------------------------------------
# step 3: doors


def _place_doors(storey: int, spaces: list[Space], walls: list[Wall], p: LayoutParams,
                 rng: np.random.Generator) -> list[Opening] | None:
    """Doors along a breadth-first tree from the corridor; None if some room stays unreachable."""
    nodes = _incidence(walls)
    doorable: dict[frozenset, list[tuple[Wall, float, float]]] = {}
    for i, w in enumerate(walls):
        if w.exterior:
            continue
        margins = []
        for end, xy in ((0, w.start), (1, w.end)):
            others = [walls[j].thickness for j, _ in nodes[_node(xy)] if j != i]
            margins.append(0.5 * max(others, default=0.0) + DOOR_MARGIN)
        if w.length - margins[0] - margins[1] >= p.door_width:
            doorable.setdefault(frozenset(w.spaces), []).append((w, margins[0], margins[1]))
    corridor = next(s.id for s in spaces if s.kind == "corridor")
    reached, queue, doors = {corridor}, deque([corridor]), []
    ids = sorted(s.id for s in spaces)
    while queue:
        here = queue.popleft()
        for there in ids:
            options = doorable.get(frozenset((here, there)))
            if there in reached or not options:
                continue
            wall, m0, m1 = options[int(rng.integers(len(options)))]
            half = 0.5 * p.door_width
            offset = _snap(rng.uniform(m0 + half, wall.length - m1 - half), m0 + half, wall.length - m1 - half, FINE)
            centre = np.asarray(wall.start) + offset * wall.direction
            doors.append(
                Opening(wall=wall.id, storey=storey, kind="door",
                        centre=(round(float(centre[0]), 6), round(float(centre[1]), 6)),
                        offset=offset, width=p.door_width, height=p.door_height, sill=0.0)
            )
            reached.add(there)
            queue.append(there)
    return doors if len(reached) == len(spaces) else None


# --------------------------------------------------------------------------------------------
# step 4: openings in the exterior walls


def _face_margins(i: int, walls: list[Wall], nodes, clear: float) -> tuple[float, float]:
    """How far an opening's edge must keep from wall ``i``'s start and end (metres).

    ``clear`` from the face of the thickest wall meeting each end across it; a collinear wall
    carrying on past the end has no face there.
    """
    w = walls[i]
    margins = []
    for xy in (w.start, w.end):
        across = [walls[j].thickness for j, _ in nodes[_node(xy)]
                  if j != i and abs(float(walls[j].direction @ w.direction)) < 0.5]
        margins.append(0.5 * max(across, default=0.0) + clear)
    return margins[0], margins[1]


def _free_spans(lo: float, hi: float, taken: list[tuple[float, float]], gap: float) -> list[tuple[float, float]]:
    """The parts of ``[lo, hi]`` at least ``gap`` clear of every interval in ``taken``.

    >>> _free_spans(0.0, 10.0, [(4.0, 5.0)], 0.5)
    [(0.0, 3.5), (5.5, 10.0)]
    """
    spans, u = [], lo
    for a, b in sorted(taken):
        if a - gap > u + 1e-9:
            spans.append((u, round(a - gap, 6)))
        u = max(u, round(b + gap, 6))
    if hi > u + 1e-9:
        spans.append((u, hi))
    return spans


def _opening(w: Wall, kind: str, offset: float, width: float, height: float, sill: float) -> Opening:
    centre = np.asarray(w.start) + offset * w.direction
    return Opening(wall=w.id, storey=w.storey, kind=kind,
                   centre=(round(float(centre[0]), 6), round(float(centre[1]), 6)),
                   offset=offset, width=width, height=height, sill=sill)


def _taken(openings: list[Opening], wall_id: str) -> list[tuple[float, float]]:
    return [(o.offset - o.width / 2, o.offset + o.width / 2) for o in openings if o.wall == wall_id]


def _place_entrances(plan: Layout, p: LayoutParams, rng: np.random.Generator) -> list[Opening]:
    """``entrance_doors`` doors in the exterior walls of the ground floor's corridor.

    Each goes into a wall that has none yet while one is left, at a random position at least
    :data:`DOOR_MARGIN` from the faces of the walls meeting it and :data:`OPENING_GAP` from
    another entrance.
    """
    if p.entrance_doors == 0:
        return []
    walls = [w for w in plan.walls if w.storey == 0]
    nodes = _incidence(walls)
    corridor = next(s.id for s in plan.spaces if s.storey == 0 and s.kind == "corridor")
    candidates = [(w, *_face_margins(i, walls, nodes, DOOR_MARGIN)) for i, w in enumerate(walls)
                  if w.exterior and w.spaces[0] == corridor]
    width, half = p.door_width, 0.5 * p.door_width
    doors: list[Opening] = []
    for k in range(p.entrance_doors):
        options = []
        for w, m0, m1 in candidates:
            free = _free_spans(m0, w.length - m1, _taken(doors, w.id), OPENING_GAP)
            spans = [(a + half, b - half) for a, b in free if b - a >= width - 1e-9]
            if spans:
                options.append((w, spans))
        fresh = [o for o in options if not _taken(doors, o[0].id)]
        options = fresh or options
        if not options:
            if k == 0:
                raise ParamsError(
                    f"the ground floor corridor has no exterior wall wide enough for an entrance door of "
                    f"{p.door_width:g} m: widen synthesize.layout.corridor_width or lower door_width"
                )
            log.info("only %d of %d entrance doors fit the corridor's exterior walls", k, p.entrance_doors)
            break
        w, spans = options[int(rng.integers(len(options)))]
        # uniform over the free centre positions of that wall
        lengths = np.array([b - a for a, b in spans])
        t = rng.uniform(0.0, lengths.sum())
        j = min(int(np.searchsorted(np.cumsum(lengths), t)), len(spans) - 1)
        a, b = spans[j]
        offset = _snap(a + t - (lengths[:j].sum()), a, b, FINE)
        doors.append(_opening(w, "door", offset, p.door_width, p.door_height, 0.0))
    return doors


def _largest_remainder(quota: np.ndarray, n: int) -> np.ndarray:
    """Whole numbers summing to ``n``, each the floor or the ceiling of its ``quota``.

    >>> _largest_remainder(np.array([1.5, 0.3, 0.2]), 2).tolist()
    [2, 0, 0]
    """
    counts = np.floor(quota + 1e-9).astype(int)
    order = np.argsort(-(quota - counts), kind="stable")
    counts[order[: n - counts.sum()]] += 1
    return counts


def _facade(lo: float, hi: float, n: int, width: float) -> list[float]:
    """Centres of up to ``n`` windows ``width`` wide spread evenly over ``[lo, hi]`` (metres).

    One window in the middle of each of ``n`` equal slots of whole centimetres, each slot at
    least a window and :data:`OPENING_GAP` wide; fewer windows if not that many fit.

    >>> _facade(0.0, 4.0, 2, 1.0)
    [1.0, 3.0]
    >>> _facade(0.0, 2.0, 2, 1.0)
    [1.0]
    """
    free = hi - lo
    while n > 1 and np.floor(free / n / FINE + 1e-9) * FINE < width + OPENING_GAP - 1e-9:
        n -= 1
    if n == 0 or free < width - 1e-9:
        return []
    slot = round(float(np.floor(free / n / FINE + 1e-9) * FINE), 6) if n > 1 else 0.0
    group = (n - 1) * slot + width
    first = _snap(lo + 0.5 * (free - group) + 0.5 * width, lo + 0.5 * width, hi - group + 0.5 * width, FINE)
    return [round(first + k * slot, 6) for k in range(n)]


def _place_windows(plan: Layout, storey: int, taken: list[Opening], p: LayoutParams,
                   rng: np.random.Generator) -> list[Opening]:
    """Windows in the exterior walls of ``storey``, evenly spaced like a facade's.

    Each exterior wall draws one window size (``window_width``, ``window_height``,
    ``window_sill``) and a count of about ``windows_per_metre`` per metre of wall (rounded at
    random, so the mean is exact); a room's wall gets at least one unless the rate is 0. They
    go into the stretches of the wall that are :data:`OPENING_GAP` clear of the faces of the
    walls meeting it and of the openings in ``taken`` (in shares by length), one window centred
    in each of as many equal slots, :data:`OPENING_GAP` apart at least, as many as fit (see
    :func:`_facade`). A head that would come within
    :data:`~orthobim.synth.params.WINDOW_LINTEL` of the ceiling is lowered.
    """
    walls = [w for w in plan.walls if w.storey == storey]
    nodes = _incidence(walls)
    windows = []
    for i, w in enumerate(walls):
        if not w.exterior:
            continue
        # the same draws for every exterior wall, whether or not a window fits in it
        width = _draw(rng, p.window_width, FINE)
        height = _draw(rng, p.window_height, FINE)
        sill = _draw(rng, p.window_sill, FINE)
        fraction = rng.random()
        height = round(min(height, w.height - WINDOW_LINTEL - sill), 6)
        m0, m1 = _face_margins(i, walls, nodes, OPENING_GAP)
        spans = _free_spans(m0, w.length - m1, _taken(taken, w.id), OPENING_GAP)
        if not spans or height <= 0:
            continue
        n = int(np.floor(p.windows_per_metre * w.length + fraction))
        if plan.space(w.spaces[0]).kind == "room" and p.windows_per_metre > 0:
            n = max(n, 1)
        # share the windows among the free stretches (one, unless an entrance splits the wall)
        lengths = np.array([hi - lo for lo, hi in spans])
        counts = _largest_remainder(n * lengths / lengths.sum(), n)
        for (lo, hi), m in zip(spans, counts):
            for offset in _facade(lo, hi, int(m), width):
                windows.append(_opening(w, "window", offset, width, height, sill))
    return windows


# --------------------------------------------------------------------------------------------
# the building


def _rect_polygon(rects) -> Polygon:
    return shapely.union_all([box(*r) for r in rects])


def _clean(geometry) -> Polygon:
    """A rectilinear polygon without collinear vertices, counter-clockwise."""
    if geometry.geom_type == "MultiPolygon":
        parts = sorted(geometry.geoms, key=lambda g: -g.area)
        log.warning("a space's interior falls into %d parts; keeping the largest", len(parts))
        geometry = parts[0]
    return shapely.orient_polygons(shapely.simplify(geometry, 0.0))


def _open_plan(spaces: list[Space], walls: list[Wall], doors: list[Opening], share: float, first_id: int,
               rng: np.random.Generator):
    """Leave out about ``share`` of a storey's room-to-room walls; the rooms either side become one.

    The pairs of rooms sharing a wall are taken in a random order and ``round(share * pairs)``
    of them merged (a merge that would enclose another space is skipped). A merged space keeps
    the highest of its rooms' ceilings; the walls left between two of its parts go, with their
    doors; collinear walls that now separate the same two spaces with the same thickness
    become one; space ids are made consecutive again and corners closed afresh.
    """
    kind = {s.id: s.kind for s in spaces}
    pairs = sorted({tuple(sorted(w.spaces)) for w in walls
                    if not w.exterior and kind[w.spaces[0]] == "room" and kind[w.spaces[1]] == "room"})
    target = int(round(share * len(pairs)))
    parent = {s.id: s.id for s in spaces}

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    rects = {s.id: list(s.rects) for s in spaces}
    merged = 0
    for k in rng.permutation(len(pairs)) if pairs else []:
        if merged >= target:
            break
        a, b = (root(i) for i in pairs[int(k)])
        if a == b:
            continue
        union = _rect_polygon(rects[a] + rects[b])
        if union.geom_type != "Polygon" or len(union.interiors):
            continue
        keep, gone = min(a, b), max(a, b)
        parent[gone] = keep
        rects[keep] += rects.pop(gone)
        merged += 1
    groups: dict[int, list[Space]] = {}
    for s in spaces:
        groups.setdefault(root(s.id), []).append(s)
    renumber = {old: first_id + k for k, old in enumerate(sorted(groups))}
    new_spaces = []
    for old, members in sorted(groups.items()):
        head = members[0]
        if len(members) == 1:
            new_spaces.append(replace(head, id=renumber[old]))
            continue
        rs = tuple(r for m in members for r in m.rects)
        new_spaces.append(replace(head, id=renumber[old], rects=rs, ceiling_height=max(m.ceiling_height for m in members),
                                  centreline=_clean(_rect_polygon(rs))))
    ceiling = {s.id: s.ceiling_height for s in new_spaces}
    sid = {s.id: renumber[root(s.id)] for s in spaces}
    kept = []
    for w in walls:
        a = sid[w.spaces[0]]
        b = EXTERIOR if w.exterior else sid[w.spaces[1]]
        if a == b:
            continue
        faces = (ceiling[a], ceiling[a]) if b == EXTERIOR else (ceiling[a], ceiling[b])
        kept.append(replace(w, spaces=(a, b), face_heights=faces, height=max(faces), extension=(0.0, 0.0)))
    kept_ids = {w.id for w in kept}
    doors = [d for d in doors if d.wall in kept_ids]
    kept, doors = _join_collinear(kept, doors)
    log.info("open plan: %d of %d room-to-room walls' pairs merged, %d spaces left", merged, len(pairs), len(new_spaces))
    return new_spaces, _close_corners(kept), doors


def _join_collinear(walls: list[Wall], doors: list[Opening]):
    """Join walls meeting end to start, alone at their node, in line, with the same spaces and
    thickness; the doors in a joined wall are measured from its new start."""
    walls = list(walls)
    while True:
        nodes = _incidence(walls)
        pair = None
        for ends in nodes.values():
            if len(ends) != 2:
                continue
            (i, ei), (j, ej) = ends
            if {ei, ej} != {0, 1}:
                continue
            first, second = (i, j) if ei == 1 else (j, i)
            u, v = walls[first], walls[second]
            if (u.spaces == v.spaces and u.thickness == v.thickness and u.face_heights == v.face_heights
                    and float(u.direction @ v.direction) > 1 - 1e-9):
                pair = first, second
                break
        if pair is None:
            return walls, doors
        first, second = pair
        u, v = walls[first], walls[second]
        joined = replace(u, end=v.end)
        moved = []
        for d in doors:
            if d.wall in (u.id, v.id):
                offset = round(float((np.asarray(d.centre) - np.asarray(joined.start)) @ joined.direction), 6)
                d = replace(d, wall=joined.id, offset=offset)
            moved.append(d)
        doors = moved
        walls = [joined if k == first else w for k, w in enumerate(walls) if k != second]


def _place_columns(plan: Layout, storey: Storey, n: int, p: LayoutParams, rng: np.random.Generator) -> list[Column]:
    """``n`` square columns (side drawn from ``column_size``) in the rooms of ``storey``.

    Each goes into a room drawn with probability by floor area, at a uniform position
    :data:`COLUMN_CLEARANCE` clear of the room's wall faces and of the other columns; one
    that finds no place in :data:`COLUMN_ATTEMPTS` tries is left out.
    """
    rooms = [s for s in plan.spaces if s.storey == storey.index and s.kind == "room"]
    if not rooms or n == 0:
        return []
    areas = np.array([s.interior.area for s in rooms])
    columns: list[Column] = []
    for k in range(n):
        side = _draw(rng, p.column_size, FINE)
        for _ in range(COLUMN_ATTEMPTS):
            room = rooms[int(rng.choice(len(rooms), p=areas / areas.sum()))]
            free = room.interior.buffer(-(COLUMN_CLEARANCE + side / 2), join_style="mitre")
            if free.is_empty:
                continue
            x0, y0, x1, y1 = free.bounds
            x, y = _snap(rng.uniform(x0, x1), x0, x1, FINE), _snap(rng.uniform(y0, y1), y0, y1, FINE)
            if not free.covers(shapely.Point(x, y)):
                continue
            if any(max(abs(x - c.centre[0]) - (side + c.size[0]) / 2, abs(y - c.centre[1]) - (side + c.size[1]) / 2)
                   < COLUMN_CLEARANCE for c in columns):
                continue
            columns.append(Column(id=f"S{storey.index}C{len(columns):02d}", storey=storey.index, space=room.id,
                                  centre=(x, y), size=(side, side), base=storey.elevation,
                                  height=room.ceiling_height))
            break
    if len(columns) < n:
        log.info("storey %d: only %d of %d columns found room", storey.index, len(columns), n)
    return columns


def _pick_glass(plan: Layout, storey: int, n: int, rng: np.random.Generator) -> set[str]:
    """Ids of ``n`` interior walls of ``storey`` (at least :data:`GLASS_MIN_LENGTH` long) made glass."""
    candidates = [w.id for w in plan.walls if w.storey == storey and not w.exterior and w.length >= GLASS_MIN_LENGTH]
    if not candidates or n == 0:
        return set()
    picked = rng.choice(len(candidates), size=min(n, len(candidates)), replace=False)
    return {candidates[int(i)] for i in picked}


def _draw_storey(index: int, elevation: float, building: BuildingParams, p: LayoutParams, first_id: int,
                 exterior_thickness: float, rng: np.random.Generator):
    width, depth = building.size
    along_x = width >= depth
    length, across = (width, depth) if along_x else (depth, width)
    for _ in range(MAX_ATTEMPTS):
        corridor, rooms = _draw_partition(length, across, building.rooms, p, rng)
        if not along_x:  # the corridor was drawn along u; swap into x, y
            corridor = [(r[1], r[0], r[3], r[2]) for r in corridor]
            rooms = [[(r[1], r[0], r[3], r[2]) for r in room] for room in rooms]
        raw = [("corridor", tuple(corridor))] + [("room", tuple(room)) for room in rooms]
        spaces = [
            Space(id=first_id + k, storey=index, kind=kind, rects=rects,
                  ceiling_height=_draw(rng, p.ceiling_height, FINE), centreline=_clean(_rect_polygon(rects)),
                  interior=Polygon())
            for k, (kind, rects) in enumerate(raw)
        ]
        walls = _make_walls(index, elevation, spaces, p, exterior_thickness, rng)
        doors = _place_doors(index, spaces, walls, p, rng)
        if doors is not None:
            break
    else:
        raise ParamsError(
            f"could not connect every room of storey {index} by doors in {MAX_ATTEMPTS} layouts: "
            "lower synthesize.layout.door_width or raise min_room_width"
        )
    if p.open_plan > 0:
        spaces, walls, doors = _open_plan(spaces, walls, doors, p.open_plan, first_id, rng)
    solids = shapely.union_all([w.footprint() for w in walls])
    spaces = [replace(s, interior=_clean(s.centreline.difference(solids))) for s in spaces]
    return spaces, walls, doors


def make_layout(building: BuildingParams, p: LayoutParams, rng: np.random.Generator) -> Layout:
    """Draw a whole building: every storey's spaces, walls, doors, windows and slabs.

    Parameters
    ----------
    building : BuildingParams
        Size ``(W, D)`` in metres, number of storeys and rooms per storey (a target).
    p : LayoutParams
        The ``synthesize.layout`` group.
    rng : numpy.random.Generator
        The building's one generator; this consumes it in a fixed order.

    Returns
    -------
    Layout
        In the local frame; space ids are unique across storeys, corridors first per storey.
    """
    exterior = _draw(rng, p.exterior_wall_thickness, FINE)
    plan = Layout(size=tuple(building.size), exterior_thickness=exterior)
    elevation = 0.0
    board = min(CEILING_BOARD, p.plenum)
    for k in range(building.storeys):
        spaces, walls, doors = _draw_storey(k, elevation, building, p, len(plan.spaces), exterior, rng)
        top = max(s.ceiling_height for s in spaces)
        height = round(top + p.plenum + p.slab_thickness, 6)
        plan.storeys.append(Storey(index=k, elevation=elevation, height=height, ceiling_height=top))
        plan.spaces += spaces
        plan.walls += walls
        plan.openings += doors
        plan.slabs.append(Slab(storey=k, kind="floor", space=None, polygon=plan.outline(), top=elevation,
                               bottom=round(elevation - p.slab_thickness, 6)))
        for s in spaces:
            z = round(elevation + s.ceiling_height, 6)
            plan.slabs.append(Slab(storey=k, kind="ceiling", space=s.id, polygon=s.interior, top=round(z + board, 6),
                                   bottom=z))
        log.info("storey %d: %d spaces (%d L-shaped), %d walls, %d doors, height %.2f m", k, len(spaces),
                 sum(len(s.rects) > 1 for s in spaces), len(walls), len(doors), height)
        elevation = round(elevation + height, 6)
    plan.index()
    exterior_openings = _place_entrances(plan, p, rng)
    for storey in plan.storeys:
        windows = _place_windows(plan, storey.index, exterior_openings, p, rng)
        log.info("storey %d: %d windows, %d entrance doors", storey.index, len(windows),
                 sum(o.storey == storey.index for o in exterior_openings))
        exterior_openings += windows
    # grouped by storey, each storey's interior doors first
    plan.openings = sorted(plan.openings + exterior_openings, key=lambda o: o.storey)
    # columns and glass come after everything else, so they leave the plan as it was
    if p.columns:
        for storey in plan.storeys:
            plan.columns += _place_columns(plan, storey, p.columns, p, rng)
    if p.glass_walls:
        glass = set().union(*(_pick_glass(plan, s.index, p.glass_walls, rng) for s in plan.storeys))
        plan.walls = [replace(w, glass=True) if w.id in glass else w for w in plan.walls]
        log.info("glass partitions: %s", ", ".join(sorted(glass)))
    last = plan.storeys[-1]
    roof = round(last.elevation + last.height - p.slab_thickness, 6)
    plan.slabs.append(Slab(storey=last.index, kind="ceiling", space=None, polygon=plan.outline(),
                           top=round(roof + p.slab_thickness, 6), bottom=roof))
    plan.index()
    return plan


# --------------------------------------------------------------------------------------------
# which space a point is in


class SpaceLocator:
    """Look up the space whose interior holds a plan position, storey by storey.

    The interiors are rectilinear, so the grid of their vertex coordinates splits the plan
    into cells that are each wholly inside one interior or outside all; a point's cell is two
    binary searches away. This is exact (up to points lying on a cell edge) and takes about
    a second per ten million points.
    """

    def __init__(self, spaces: list[Space]):
        self._grids = {}
        self._polygons = {}
        for storey in sorted({s.storey for s in spaces}):
            own = [s for s in spaces if s.storey == storey]
            coords = np.concatenate([np.asarray(s.interior.exterior.coords) for s in own])
            xs, ys = np.unique(coords[:, 0]), np.unique(coords[:, 1])
            cx, cy = np.meshgrid(0.5 * (xs[:-1] + xs[1:]), 0.5 * (ys[:-1] + ys[1:]), indexing="ij")
            labels = np.full(cx.shape, EXTERIOR, dtype=np.int32)
            for s in own:
                labels[shapely.contains_xy(s.interior, cx, cy)] = s.id
            self._grids[storey] = (xs, ys, labels)
            self._polygons[storey] = (np.array([s.id for s in own], dtype=np.int32),
                                      shapely.STRtree([s.interior for s in own]))

    def locate(self, xy: np.ndarray, storey: int) -> np.ndarray:
        """Space id of each position, -1 where no interior of ``storey`` holds it.

        Parameters
        ----------
        xy : ndarray of shape (n, 2), metres, local frame
        storey : int

        Returns
        -------
        ndarray of shape (n,), int32
        """
        out = np.full(len(xy), EXTERIOR, dtype=np.int32)
        if storey not in self._grids or len(xy) == 0:
            return out
        xs, ys, labels = self._grids[storey]
        i = np.searchsorted(xs, xy[:, 0], side="right") - 1
        j = np.searchsorted(ys, xy[:, 1], side="right") - 1
        ok = (i >= 0) & (i < len(xs) - 1) & (j >= 0) & (j < len(ys) - 1)
        out[ok] = labels[i[ok], j[ok]]
        return out

    def nearest(self, xy: np.ndarray, storey: int, max_distance: float) -> np.ndarray:
        """Space id of the interior of ``storey`` nearest each position, -1 beyond ``max_distance`` (m)."""
        out = np.full(len(xy), EXTERIOR, dtype=np.int32)
        if storey not in self._polygons or len(xy) == 0:
            return out
        ids, tree = self._polygons[storey]
        point, poly = tree.query_nearest(shapely.points(xy), max_distance=max_distance, all_matches=True)
        # of equally near interiors, the first space (the tree returns them in no set order)
        order = np.lexsort((poly, point))
        point, poly = point[order], poly[order]
        first = np.r_[True, point[1:] != point[:-1]]
        out[point[first]] = ids[poly[first]]
        return out
