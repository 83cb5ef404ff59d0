"""Room footprints from bounding-box grids (the paper's section 3.4.1, Fig. 14).

In the Manhattan frame each space's points are boxed; a grid of ``grid_size`` cells is laid
on the box and the cells holding no points are subtracted, so an L-shaped or notched room
keeps its shape while a rectangular room keeps the exact extent of its points. The result is
a rectilinear polygon per space, in local coordinates.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import Polygon, box

from orthobim.errors import EmptyInputError


def _odd_cells(length: float, grid_size: float) -> int:
    """The odd number of cells closest to ``length`` metres (at least 1)."""
    return 2 * int(round(length / (2.0 * grid_size))) + 1


def grid_footprint(
    xy: np.ndarray, grid_size: float, min_cell_points: int = 1, close_gap: float = 0.0, min_width: float = 0.0
) -> Polygon:
    """The bounding box of ``xy`` minus its empty grid cells.

    Parameters
    ----------
    xy : ndarray of shape (n, 2), metres
        A space's points in the Manhattan frame.
    grid_size : float
        Cell size (0.25, 0.5 or 1 m in the paper).
    min_cell_points : int
        A cell with fewer points than this counts as empty.
    close_gap : float
        Gaps up to about this wide (metres) between occupied cells are closed first: the
        rings of a far scan on the ceiling leave such gaps.
    min_width : float
        Then parts of the footprint narrower than this (metres) are cut off by a
        morphological opening: the floor and jambs of a doorway, 0.9 m wide and half a wall
        deep, would otherwise push the room's edge into the wall. Rooms and corridors are
        wider, and an opening keeps a rectilinear shape wider than its element unchanged.
        A grid too coarse for the element (wider than twice ``min_width``) skips it.

    Returns
    -------
    shapely Polygon
        Rectilinear, without holes (a room has none: an unscanned patch inside it is still
        the room), the largest 4-connected group of occupied cells, clipped to the box of the
        points in those cells.

    >>> import numpy as np
    >>> g = np.mgrid[0:4:0.05, 0:2:0.05].reshape(2, -1).T
    >>> round(grid_footprint(g, 0.5).area, 2)
    7.7
    """
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 3:
        raise EmptyInputError(f"a space with {len(xy)} points has no footprint: is min_points of parse_spaces too low?")
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    shape = np.maximum(np.ceil((hi - lo) / grid_size).astype(int), 1)
    cell = np.minimum(((xy - lo) / grid_size).astype(int), shape - 1)
    counts = np.zeros(shape, dtype=np.int64)
    np.add.at(counts, (cell[:, 0], cell[:, 1]), 1)
    occupied = counts >= min_cell_points
    k_close = _odd_cells(close_gap, grid_size) if close_gap > 0 else 1
    k_open = _odd_cells(min_width, grid_size) if min_width > 0 else 1
    if k_open * grid_size > 2.0 * min_width:
        k_open = 1
    if k_close > 1 or k_open > 1:
        pad = max(k_close, k_open)  # operations near the border must not be clipped by the array's edge
        padded = np.pad(occupied, pad)
        if k_close > 1:
            padded = ndimage.binary_closing(padded, np.ones((k_close, k_close), dtype=bool))
        if k_open > 1:
            padded = ndimage.binary_opening(padded, np.ones((k_open, k_open), dtype=bool))
        occupied = padded[pad:-pad, pad:-pad]
    occupied = ndimage.binary_fill_holes(occupied)
    labels, n = ndimage.label(occupied)
    if n == 0:
        raise EmptyInputError(f"a space's {len(xy)} points fill no grid cell of {grid_size} m: lower min_cell_points")
    if n > 1:
        sizes = ndimage.sum(occupied, labels, index=np.arange(1, n + 1))
        occupied = labels == (1 + int(np.argmax(sizes)))
    # the box of the points in the kept cells: a protrusion cut off above no longer widens it
    kept = occupied[cell[:, 0], cell[:, 1]]
    klo, khi = xy[kept].min(axis=0), xy[kept].max(axis=0)
    ii, jj = np.nonzero(occupied)
    cells = shapely.box(lo[0] + ii * grid_size, lo[1] + jj * grid_size, lo[0] + (ii + 1) * grid_size, lo[1] + (jj + 1) * grid_size)
    shape_poly = shapely.union_all(cells).intersection(box(klo[0], klo[1], khi[0], khi[1]))
    if shape_poly.geom_type != "Polygon":  # cells touching only at a corner
        shape_poly = max(shape_poly.geoms, key=lambda g: g.area)
    return Polygon(shapely.simplify(shape_poly, 1e-9).exterior)


def fill_unsupported_notches(
    polygon: Polygon, wall_xy: np.ndarray, band: float, min_support: float, step: float = 0.1
) -> tuple[Polygon, int]:
    """Fill the notches of a footprint that no wall bounds: unscanned corners, not room shape.

    The grid removes cells that hold no points; where a corner was hidden (furniture in the
    way, the ceiling seen at grazing incidence far from the scanner) that cuts a false notch.
    A real notch, as of an L-shaped room, is bounded by walls, which the scan sees. So each
    notch (a piece of the bounding box outside the polygon) is kept only if wall points lie
    within ``band`` of at least ``min_support`` of its inner boundary, sampled every ``step``.

    Returns
    -------
    Polygon, int
        The footprint with unsupported notches filled, and how many were filled.
    """
    if len(wall_xy) == 0 or min_support <= 0:
        return polygon, 0
    from scipy.spatial import cKDTree

    bbox = box(*polygon.bounds)
    notches = bbox.difference(polygon)
    pieces = [g for g in getattr(notches, "geoms", [notches]) if not g.is_empty and g.area > 0]
    if not pieces:
        return polygon, 0
    tree = cKDTree(wall_xy)
    outline = bbox.exterior.buffer(1e-6)
    filled = 0
    out = polygon
    for notch in pieces:
        inner = notch.exterior.difference(outline)  # the notch's edges inside the box
        if inner.is_empty or inner.length <= 0:
            continue
        n = max(int(np.ceil(inner.length / step)), 1)
        samples = np.array([inner.interpolate((k + 0.5) / n, normalized=True).coords[0] for k in range(n)])
        support = np.isfinite(tree.query(samples, k=1, distance_upper_bound=band)[0]).mean()
        if support < min_support:
            out = out.union(notch)
            filled += 1
    if filled:
        out = Polygon(shapely.simplify(out, 1e-9).exterior) if out.geom_type == "Polygon" else polygon
    return out, filled


def clip_to_wall_faces(
    polygon: Polygon, wall_xy: np.ndarray, max_depth: float, min_fraction: float, bin_size: float = 0.02
) -> tuple[Polygon, list[float]]:
    """Move each side of a footprint's box onto the wall face that bounds it.

    Windows and doors let the scan into the walls: their jambs, sills and floors lie up to a
    wall's depth outside the room's face, and a footprint built from all the room's points
    bulges out there, however wide the opening. Far from the scanner, the other way round,
    the ceiling and floor thin out before the wall. Along each axis the room's wall points
    pile up at its faces; on each side of the box, the outermost pile (at least
    ``min_fraction`` of the largest, in bins of ``bin_size``) within ``max_depth`` of the
    box's edge is that side's face, and the side is moved onto it, in or out.

    Returns
    -------
    Polygon, list of float
        The footprint and how far each side moved inward (xmin, ymin, xmax, ymax), metres;
        negative where it moved out.
    """
    if len(wall_xy) < 10 or max_depth <= 0:
        return polygon, [0.0, 0.0, 0.0, 0.0]
    bounds = list(polygon.bounds)
    moved = [0.0, 0.0, 0.0, 0.0]
    for axis in (0, 1):
        lo, hi = bounds[axis], bounds[axis + 2]
        edges = np.arange(lo - max_depth - bin_size, hi + max_depth + 2 * bin_size, bin_size)
        counts, _ = np.histogram(wall_xy[:, axis], bins=edges)
        counts = counts + np.roll(counts, 1) + np.roll(counts, -1)  # a face straddling two bins
        if counts.max() == 0:
            continue
        centres = 0.5 * (edges[:-1] + edges[1:])[counts >= min_fraction * counts.max()]
        # the face nearest the edge from inside wins over reveals beyond it
        low = centres[np.abs(centres - lo) <= max_depth]
        high = centres[np.abs(centres - hi) <= max_depth]
        if len(low):
            inside = low[low >= lo]
            face = _face_near(wall_xy[:, axis], inside.min() if len(inside) else low.max(), bin_size)
            moved[axis], bounds[axis] = face - lo, face
        if len(high):
            inside = high[high <= hi]
            face = _face_near(wall_xy[:, axis], inside.max() if len(inside) else high.min(), bin_size)
            moved[axis + 2], bounds[axis + 2] = hi - face, face
    if not any(abs(m) > 1e-9 for m in moved) or bounds[0] >= bounds[2] or bounds[1] >= bounds[3]:
        return polygon, [0.0, 0.0, 0.0, 0.0]
    # sides moving out take the polygon's cells on that side with them; then clip the rest
    grown = _extend_sides(polygon, bounds) if any(m < 0 for m in moved) else polygon
    clipped = grown.intersection(box(*bounds))
    if clipped.geom_type != "Polygon" or clipped.is_empty:
        return polygon, [0.0, 0.0, 0.0, 0.0]
    return Polygon(shapely.simplify(clipped, 1e-9).exterior), moved


def _extend_sides(polygon: Polygon, bounds: list[float], touch: float = 1e-6) -> Polygon:
    """Stretch the polygon out to ``bounds`` on each side that moved out, where it touches that side."""
    x0, y0, x1, y1 = polygon.bounds
    pieces = [polygon]
    for outward, along_y, side in ((bounds[0] < x0, True, x0), (bounds[2] > x1, True, x1),
                                   (bounds[1] < y0, False, y0), (bounds[3] > y1, False, y1)):
        if not outward:
            continue
        edge = box(side - touch, y0, side + touch, y1) if along_y else box(x0, side - touch, x1, side + touch)
        contact = polygon.intersection(edge)
        if contact.is_empty:
            continue
        c0, c1 = (contact.bounds[1], contact.bounds[3]) if along_y else (contact.bounds[0], contact.bounds[2])
        target = bounds[0] if side == x0 and along_y else bounds[2] if along_y else bounds[1] if side == y0 else bounds[3]
        lo_, hi_ = sorted((side, target))
        pieces.append(box(lo_, c0, hi_, c1) if along_y else box(c0, lo_, c1, hi_))
    merged = shapely.union_all(pieces)
    return merged if merged.geom_type == "Polygon" else polygon


def _face_near(values: np.ndarray, centre: float, bin_size: float) -> float:
    """The median of the values within three bins of ``centre``: the face, not the bin."""
    near = values[np.abs(values - centre) <= 3 * bin_size]
    return float(np.median(near)) if len(near) else float(centre)


def rectilinear_edges(polygon: Polygon) -> list[dict]:
    """The edges of a rectilinear polygon with their axis, coordinate, extent and outward side.

    Returns
    -------
    list of dict
        ``axis`` 0 for an edge along x (constant y) and 1 for one along y (constant x);
        ``coord`` the constant coordinate; ``lo``, ``hi`` its extent along the axis;
        ``side`` +1 if the polygon's interior is on the negative side of the edge (the edge
        faces +coordinate), -1 otherwise.
    """
    ring = shapely.geometry.polygon.orient(polygon, sign=1.0).exterior.coords  # counter-clockwise
    edges = []
    for (x0, y0), (x1, y1) in zip(ring[:-1], ring[1:]):
        if abs(y1 - y0) < 1e-9 and abs(x1 - x0) > 1e-9:  # along x; CCW: moving +x means interior above
            edges.append({"axis": 0, "coord": y0, "lo": min(x0, x1), "hi": max(x0, x1), "side": -1 if x1 > x0 else 1})
        elif abs(x1 - x0) < 1e-9 and abs(y1 - y0) > 1e-9:  # along y; CCW: moving +y means interior left
            edges.append({"axis": 1, "coord": x0, "lo": min(y0, y1), "hi": max(y0, y1), "side": 1 if y1 > y0 else -1})
    return edges


def extract_footprints(
    local_xy: np.ndarray,
    z: np.ndarray,
    cls: np.ndarray,
    space: np.ndarray,
    storey: np.ndarray,
    grid_size: float,
    min_cell_points: int,
    close_gap: float,
    min_width: float,
    notch_support: float,
    max_clip: float,
    face_fraction: float,
    notch_wall_band: float,
) -> dict[int, dict]:
    """The footprint of every space, from its ceiling, floor and wall points.

    Parameters
    ----------
    local_xy : ndarray of shape (n, 2)
        Points in the Manhattan frame, metres.
    z : ndarray of shape (n,)
        Their heights, metres.
    cls, space, storey : ndarray of shape (n,)
        Predicted class, space and storey of each point.
    grid_size, min_cell_points, close_gap, min_width
        See :func:`grid_footprint`.
    notch_support : float
        See :func:`fill_unsupported_notches` (``min_support``); 0 keeps every notch, as the paper.
    max_clip, face_fraction : float
        See :func:`clip_to_wall_faces` (``max_depth``, ``min_fraction``); 0 clips nothing.
    notch_wall_band : float
        Only wall points within this of the space's ceiling (metres) bound a notch: a wall
        runs up to the ceiling, a cabinet called a wall does not.

    Returns
    -------
    dict
        Space id to ``{"storey", "polygon" (local), "n_points"}``.

    Clutter is left out (a desk says little about where a room ends). The walls matter: far
    from the scanner the ceiling is seen at grazing incidence and its returns thin out, while
    the walls there still close the room's outline, so the hole left inside is filled.
    """
    from orthobim.schema import PointClass

    structural = np.isin(cls, (PointClass.CEILING, PointClass.FLOOR, PointClass.WALL))
    is_wall = cls == PointClass.WALL
    out = {}
    for s in np.unique(space[space >= 0]):
        mine = (space == s) & structural
        if mine.sum() < 3:
            continue
        polygon = grid_footprint(local_xy[mine], grid_size, min_cell_points, close_gap, min_width)
        own_walls = (space == s) & is_wall
        walls_xy = local_xy[own_walls]
        polygon, clipped = clip_to_wall_faces(polygon, walls_xy, max_clip, face_fraction)
        ceiling_z = z[(space == s) & (cls == PointClass.CEILING)]
        high = own_walls & (z >= (np.median(ceiling_z) if len(ceiling_z) else z[mine].max()) - notch_wall_band)
        polygon, filled = fill_unsupported_notches(polygon, local_xy[high], 0.75 * grid_size, notch_support)
        st = np.bincount(storey[mine].astype(np.int64) - storey[mine].min()).argmax() + storey[mine].min()
        out[int(s)] = {
            "storey": int(st),
            "polygon": polygon,
            "n_points": int(mine.sum()),
            "filled_notches": filled,
            "clipped": clipped,
        }
    return out
