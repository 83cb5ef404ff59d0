"""The building as one labelled triangle mesh, for ray casting.

Every triangle carries its ground truth: class (:class:`orthobim.schema.PointClass`), storey
and a reflectivity for the intensity model. A slab's faces are labelled one by one: its top
is the floor of the storey above it, its underside the ceiling of the storey below. An
opening's reveals (the jambs, a window's sill, the head) are the faces of the wall pieces
around it, so they are walls and span the wall's full depth; glass is not modelled, so rays
through a window or an entrance door leave the building, and a glass partition is only its
frame (:func:`glass_frame`). Columns are boxes labelled as walls (vertical structure).

Vertices are float32 (what the ray caster takes) in the building's local frame, where
coordinates stay below a hundred metres and float32 holds them to a few micrometres; normals
and everything derived from hits are float64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from orthobim.frame import rotate_xy
from orthobim.schema import PointClass
from orthobim.synth.clutter import Furniture
from orthobim.synth.layout import Layout, Wall

#: How far a ceiling board reaches into the walls around it (metres), so no ray slips
#: through the seam between board and wall into the plenum.
CEILING_TUCK = 0.02
#: A glass partition's frame: rails along the bottom and top of each glazed piece, and
#: mullions at its ends and about every GLASS_MULLION_SPACING metres, the wall's full depth
#: (metres). The panes return nothing: a scanner sees through glass.
GLASS_RAIL, GLASS_MULLION, GLASS_MULLION_SPACING = 0.06, 0.05, 1.2

# Reflectivity ranges (0..1) drawn per storey for structure and per item for furniture.
WALL_REFLECTIVITY = (0.55, 0.8)
CEILING_REFLECTIVITY = (0.7, 0.9)
FLOOR_REFLECTIVITY = (0.25, 0.55)
CLUTTER_REFLECTIVITY = (0.1, 0.9)

# A box's corners: bottom ring 0-3 then top ring 4-7, each counter-clockwise seen from above;
# faces as quads with outward normals.
_BOTTOM, _TOP = (0, 3, 2, 1), (4, 5, 6, 7)
_SIDES = ((0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))


@dataclass(frozen=True)
class TriangleMesh:
    """A labelled triangle soup.

    Attributes
    ----------
    vertices : ndarray of shape (n, 3), float32, metres (local frame)
    triangles : ndarray of shape (m, 3), uint32
    normals : ndarray of shape (m, 3), float64, unit (orientation not meaningful)
    cls : ndarray of shape (m,), int8, PointClass codes
    storey : ndarray of shape (m,), int16
    reflectivity : ndarray of shape (m,), float32, 0..1
    """

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    cls: np.ndarray
    storey: np.ndarray
    reflectivity: np.ndarray


class MeshBuilder:
    """Collects triangles with their labels; :meth:`build` makes the arrays."""

    def __init__(self):
        self._tri: list[np.ndarray] = []  # each (k, 3, 3) float64
        self._cls: list[np.ndarray] = []
        self._storey: list[np.ndarray] = []
        self._refl: list[np.ndarray] = []

    def _add(self, triangles: np.ndarray, cls: int, storey: int, refl: float) -> None:
        k = len(triangles)
        self._tri.append(np.asarray(triangles, dtype=np.float64).reshape(k, 3, 3))
        self._cls.append(np.full(k, cls, dtype=np.int8))
        self._storey.append(np.full(k, storey, dtype=np.int16))
        self._refl.append(np.full(k, refl, dtype=np.float32))

    def add_box(self, corners: np.ndarray, label, top=None, bottom=None) -> None:
        """Add a box from its 8 corners, shape (8, 3); ``label`` = (class, storey, reflectivity).

        ``top`` and ``bottom`` optionally label those faces differently (a slab's two sides).
        """
        for face, lab in ((_BOTTOM, bottom or label), (_TOP, top or label)) + tuple((s, label) for s in _SIDES):
            a, b, c, d = (corners[i] for i in face)
            self._add(np.array([[a, b, c], [a, c, d]]), *lab)

    def add_polygon(self, polygon: Polygon, z: float, label) -> None:
        """Add a horizontal polygon at height ``z`` (metres), triangulated without T-junctions."""
        parts = shapely.get_parts(shapely.constrained_delaunay_triangles(polygon))
        xy = shapely.get_coordinates(parts).reshape(len(parts), 4, 2)[:, :3]
        tris = np.concatenate([xy, np.full(xy.shape[:2] + (1,), z)], axis=2)
        self._add(tris, *label)

    def build(self) -> TriangleMesh:
        tri = np.concatenate(self._tri)
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        # shared corners are not merged: a soup is enough for ray casting and keeps labels per face
        return TriangleMesh(
            vertices=tri.reshape(-1, 3).astype(np.float32),
            triangles=np.arange(3 * len(tri), dtype=np.uint32).reshape(-1, 3),
            normals=normals,
            cls=np.concatenate(self._cls),
            storey=np.concatenate(self._storey),
            reflectivity=np.concatenate(self._refl),
        )


def box_corners(x0: float, y0: float, x1: float, y1: float, z0: float, z1: float) -> np.ndarray:
    """Corners of an axis-aligned box, shape (8, 3)."""
    ring = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return np.concatenate([np.c_[ring, np.full(4, z0)], np.c_[ring, np.full(4, z1)]])


def oriented_corners(centre, half, yaw: float, z0: float, z1: float) -> np.ndarray:
    """Corners of a box turned by ``yaw`` (radians) about its vertical axis, shape (8, 3)."""
    hx, hy = half
    ring = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    ring = rotate_xy(ring, yaw) + np.asarray(centre)
    return np.concatenate([np.c_[ring, np.full(4, z0)], np.c_[ring, np.full(4, z1)]])


def wall_pieces(wall: Wall, openings) -> list[tuple[float, float, float, float]]:
    """The solid parts of a wall around its openings, as (u0, u1, z0, z1) in the wall's frame.

    ``u`` runs along the centre-line from the start (metres, negative on the corner
    extension), ``z`` is above the wall's base.
    """
    u_start, u_end = -wall.extension[0], wall.length + wall.extension[1]
    holes = sorted((o.offset - o.width / 2, o.offset + o.width / 2, o.sill, o.sill + o.height) for o in openings)
    pieces, u = [], u_start
    for h0, h1, s0, s1 in holes:
        if h0 > u:
            pieces.append((u, h0, 0.0, wall.height))
        if s0 > 0:
            pieces.append((h0, h1, 0.0, s0))  # under a window
        if s1 < wall.height:
            pieces.append((h0, h1, s1, wall.height))  # the lintel
        u = max(u, h1)
    if u < u_end:
        pieces.append((u, u_end, 0.0, wall.height))
    return pieces


def glass_frame(pieces) -> list[tuple[float, float, float, float]]:
    """The frame of a glass partition's solid pieces, as (u0, u1, z0, z1) like :func:`wall_pieces`.

    >>> glass_frame([(0.0, 2.4, 0.0, 2.7)])[:3]
    [(0.0, 2.4, 0.0, 0.06), (0.0, 2.4, 2.64, 2.7), (0.0, 0.05, 0.06, 2.64)]
    """
    out = []
    for u0, u1, z0, z1 in pieces:
        rail = min(GLASS_RAIL, (z1 - z0) / 2)
        out += [(u0, u1, z0, z0 + rail), (u0, u1, round(z1 - rail, 6), z1)]
        if z1 - z0 <= 2 * rail + 1e-9:
            continue
        count = max(1, int(round((u1 - u0) / GLASS_MULLION_SPACING)))
        width = min(GLASS_MULLION, (u1 - u0) / 2)
        for k in range(count + 1):
            c = u0 + (u1 - u0) * k / count
            a = min(max(c - width / 2, u0), u1 - width)
            out.append((round(a, 6), round(a + width, 6), round(z0 + rail, 6), round(z1 - rail, 6)))
    return out


def build_mesh(plan: Layout, furniture: list[Furniture], rng: np.random.Generator) -> TriangleMesh:
    """The whole building (slabs, ceiling boards, walls, furniture) as one labelled mesh.

    Parameters
    ----------
    plan : Layout
        Local frame.
    furniture : list of Furniture
    rng : numpy.random.Generator
        Draws the reflectivities.
    """
    mb = MeshBuilder()
    refl = {}
    for s in plan.storeys:
        refl[s.index] = {
            "wall": rng.uniform(*WALL_REFLECTIVITY),
            "ceiling": rng.uniform(*CEILING_REFLECTIVITY),
            "floor": rng.uniform(*FLOOR_REFLECTIVITY),
        }
    top_storey = plan.storeys[-1].index
    x0, y0, x1, y1 = plan.outline().bounds
    for slab in plan.slabs:
        k = slab.storey
        if slab.space is None:  # a structural slab: a storey's floor, or the roof
            if slab.kind == "floor":
                floor = (int(PointClass.FLOOR), k, refl[k]["floor"])
                below = max(k - 1, 0)  # the ground floor's underside is never seen
                under = (int(PointClass.CEILING), below, refl[below]["ceiling"])
                mb.add_box(box_corners(x0, y0, x1, y1, slab.bottom, slab.top), floor, top=floor, bottom=under)
            else:
                roof = (int(PointClass.CEILING), top_storey, refl[top_storey]["ceiling"])
                mb.add_box(box_corners(x0, y0, x1, y1, slab.bottom, slab.top), roof)
        else:  # a suspended ceiling: only its underside can be seen
            board = slab.polygon.buffer(CEILING_TUCK, join_style="mitre")
            mb.add_polygon(board, slab.bottom, (int(PointClass.CEILING), k, refl[k]["ceiling"]))
    by_wall: dict[str, list] = {}
    for o in plan.openings:
        by_wall.setdefault(o.wall, []).append(o)
    for w in plan.walls:
        label = (int(PointClass.WALL), w.storey, refl[w.storey]["wall"])
        d, n = w.direction, w.left
        pieces = wall_pieces(w, by_wall.get(w.id, []))
        for u0, u1, z0, z1 in glass_frame(pieces) if w.glass else pieces:
            ends = np.array([np.asarray(w.start) + u * d + sn * 0.5 * w.thickness * n for u in (u0, u1) for sn in (-1, 1)])
            (bx0, by0), (bx1, by1) = ends.min(axis=0), ends.max(axis=0)
            mb.add_box(box_corners(bx0, by0, bx1, by1, w.base + z0, w.base + z1), label)
    for c in plan.columns:  # structure, like a wall
        (cx, cy), (sx, sy) = c.centre, c.size
        mb.add_box(box_corners(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2, c.base, c.base + c.height),
                   (int(PointClass.WALL), c.storey, refl[c.storey]["wall"]))
    for item in furniture:
        label = (int(PointClass.CLUTTER), item.storey, rng.uniform(*CLUTTER_REFLECTIVITY))
        for piece in item.pieces:
            mb.add_box(oriented_corners(piece.centre, piece.half, piece.yaw, piece.z0, piece.z1), label)
    return mb.build()
