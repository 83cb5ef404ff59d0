"""Room footprints from bounding-box grids (the paper's section 3.4.1, Fig. 14).

In the Manhattan frame each space's points are boxed; a grid of ``grid_size`` cells is laid
on the box and the cells holding no points are subtracted, so an L-shaped or notched room
keeps its shape while a rectangular room keeps the exact extent of its points. The result is
a rectilinear polygon per space, in local coordinates. Whatever moves a footprint beyond its
cells afterwards (unsupported notches filled, edges moved onto wall faces) never claims
ground the scan did not see (:func:`unscanned_cells`, :func:`clip_to_scanned`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import Polygon, box

from orthobim.errors import EmptyInputError
from orthobim.model import Footprint
from orthobim.settings import Settings, integer, number

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExtractFootprints(Settings):
    """Settings of the ``extract_footprints`` stage (params group ``extract_footprints``).

    Parameters
    ----------
    grid_size : float, metres
        Cell of the bounding-box grid (Table 14 (9): 0.25, 0.5 or 1).
    min_cell_points : int, points
        A grid cell with fewer points is empty.
    close_gap : float, metres
        Gaps between occupied cells up to this wide are closed (a far scan's rings).
    min_width : float, metres
        Narrower parts of a footprint are cut off (doorways; rooms are wider).
    notch_support : float, fraction in [0, 1]
        A notch is kept only if walls bound this much of it (0: keep all, as the paper).
    max_clip : float, metres
        A footprint's edge moves in onto its wall's face from up to this far out (window and
        door reveals).
    max_extend : float, metres
        Or out onto it from up to this far in (a long room's far end, where the ceiling thins out).
    face_cover : float, fraction in [0, 1]
        A face covers at least this fraction of the edge (one seen through a door does not).
    wall_band : float, metres
        Only wall points this close to the ceiling mark faces and bound notches (furniture and
        doors stop lower).
    face_verticality : float, in [0, 1]
        And only those on a vertical surface (``1 - |nz|``): far ceiling rings called wall are
        not faces.
    face_bin : float, metres
        Resolution of a face across its edge.
    face_step : float, metres
        And along it: its cover is counted in steps of this.
    """

    GROUP = "extract_footprints"

    grid_size: float = number(low=0, low_open=True, unit="m")
    min_cell_points: int = integer(low=1, unit="points")
    close_gap: float = number(low=0, unit="m")
    min_width: float = number(low=0, unit="m")
    notch_support: float = number(low=0, high=1)
    max_clip: float = number(low=0, unit="m")
    max_extend: float = number(low=0, unit="m")
    face_cover: float = number(low=0, high=1)
    wall_band: float = number(low=0, unit="m")
    face_verticality: float = number(low=0, high=1)
    face_bin: float = number(low=0, low_open=True, unit="m")
    face_step: float = number(low=0, low_open=True, unit="m")


class NarrowSpaceError(EmptyInputError):
    """A space narrower than ``min_width`` everywhere: a strip between walls, no room."""


def _odd_cells(length: float, grid_size: float) -> int:
    """The odd number of cells closest to ``length`` metres (at least 1)."""
    return 2 * int(round(length / (2.0 * grid_size))) + 1


def grid_footprint(
    xy: np.ndarray, grid_size: float, min_cell_points: int = 1, close_gap: float = 0.0, min_width: float = 0.0,
    fill_first: bool = False,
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
        A grid too coarse for the element (wider than twice ``min_width``) skips it. The
        room is what the opening keeps of the cells with their holes filled, where it overlaps
        what the opening keeps of the cells alone: the blind cone under a tripod station
        leaves a corridor two strips narrower than this beside it, which the opening alone
        takes away, cutting the corridor in pieces; filled, the corridor is whole. (Filled
        alone, the furniture of a room seen only by its walls, a few holes among its parts
        filled, would be a room of its own.)
    fill_first : bool
        Fill the holes before the opening, not after: for a space seen only by its walls (a
        scan cropped to a band below the ceiling), whose cells are a thin ring the opening
        would take away whole.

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
    filled_cells = bool(occupied.any())
    if k_close > 1 or k_open > 1:
        pad = max(k_close, k_open)  # operations near the border must not be clipped by the array's edge
        padded = np.pad(occupied, pad)
        if k_close > 1:
            padded = ndimage.binary_closing(padded, np.ones((k_close, k_close), dtype=bool))
        if fill_first:
            padded = ndimage.binary_fill_holes(padded)
        if k_open > 1:
            square = np.ones((k_open, k_open), dtype=bool)
            kept = ndimage.binary_opening(padded, square)
            # filled first, the cells' holes are filled already: what the opening keeps is the room
            if not fill_first:
                padded = _touching(ndimage.binary_opening(ndimage.binary_fill_holes(padded), square), kept)
            else:
                padded = kept
        occupied = padded[pad:-pad, pad:-pad]
    occupied = ndimage.binary_fill_holes(occupied)
    labels, n = ndimage.label(occupied)
    if n == 0 and filled_cells:
        raise NarrowSpaceError(f"a space's {len(xy)} points are nowhere {min_width} m wide (min_width): no room")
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


def _touching(grown: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """The connected parts of ``grown`` that overlap ``kept`` (4-connected), as one mask.

    >>> grown = np.array([[1, 1, 0, 1]], bool)
    >>> _touching(grown, np.array([[0, 1, 0, 0]], bool)).astype(int).tolist()
    [[1, 1, 0, 0]]
    """
    parts, _ = ndimage.label(grown)
    overlapping = np.unique(parts[kept & grown])
    return np.isin(parts, overlapping[overlapping > 0])


def _close(occupied: np.ndarray, close_gap: float, grid_size: float) -> np.ndarray:
    """``occupied`` closed over gaps up to about ``close_gap`` wide (metres), as :func:`grid_footprint` does."""
    k = _odd_cells(close_gap, grid_size) if close_gap > 0 else 1
    if k <= 1:
        return occupied
    padded = ndimage.binary_closing(np.pad(occupied, k), np.ones((k, k), dtype=bool))
    return padded[k:-k, k:-k]


def unscanned_cells(xy: np.ndarray, origin: np.ndarray, grid_size: float, close_gap: float = 0.0) -> np.ndarray:
    """The cells of a space's grid that its scan never saw: the cells reached from outside the
    space through cells holding none of its points (after closing gaps up to ``close_gap`` wide).

    An empty cell enclosed by the space's points is inside the room (under a desk, a patch the
    scanner did not see) and is not returned; an empty cell reached from outside through
    empty cells only is ground no footprint may claim.

    Parameters
    ----------
    xy : ndarray of shape (n, 2), metres
        All the space's points (clutter too: a desk is evidence of the room around it), in
        the Manhattan frame.
    origin : ndarray of shape (2,), metres
        A corner of the grid, so that its cells are those of the footprint's grid.
    grid_size, close_gap : float, metres
        As for :func:`grid_footprint`.

    Returns
    -------
    ndarray of shape (m, 2), metres
        The centres of those cells within the box of ``xy`` and one cell around it.

    >>> import numpy as np
    >>> ring = np.array([[x, y] for x in np.arange(0.1, 3, 0.25) for y in np.arange(0.1, 3, 0.25)
    ...                  if min(x, y) < 0.25 or max(x, y) > 2.75])  # a 3 m square's edge only
    >>> len(unscanned_cells(ring, np.zeros(2), 0.25))  # inside enclosed: the ring of 14 x 14 around it only
    52
    """
    xy = np.asarray(xy, dtype=np.float64)
    idx = np.floor((xy - origin) / grid_size).astype(np.int64)
    base = idx.min(axis=0) - 1  # a ring of empty cells around the space: its outside
    idx -= base
    occupied = np.zeros(tuple(idx.max(axis=0) + 2), dtype=bool)
    occupied[idx[:, 0], idx[:, 1]] = True
    k = _odd_cells(close_gap, grid_size) if close_gap > 0 else 1
    if k > 1:
        occupied = ndimage.binary_closing(np.pad(occupied, k), np.ones((k, k), dtype=bool))[k:-k, k:-k]
    ii, jj = np.nonzero(~ndimage.binary_fill_holes(occupied))
    return origin + (np.column_stack([ii, jj]) + base + 0.5) * grid_size


def clip_to_scanned(polygon: Polygon, unscanned: np.ndarray, grid_size: float, min_width: float) -> Polygon:
    """``polygon`` without the unscanned ground (cells centred at ``unscanned``, see
    :func:`unscanned_cells`) it claims.

    Filling a notch or moving an edge out onto a wall's face may reach into ground the scan
    never saw. A cell is claimed if the polygon covers its centre (an edge moved a few
    centimetres into a cell, onto a face, claims nothing). Of the claimed cells, the parts
    at least ``min_width`` wide either way are cut off: ground that could hold a room, or a
    street. Narrower ones are left to the room: a corner hidden behind a cabinet, a strip
    along a wall seen from the next room only. The largest piece stays, without holes. A
    polygon that claims no such part is returned as it is.
    """
    if len(unscanned) == 0:
        return polygon
    claimed = unscanned[shapely.contains_xy(polygon, unscanned[:, 0], unscanned[:, 1])]
    if len(claimed) == 0:
        return polygon
    h = 0.5 * grid_size
    cells = shapely.union_all(shapely.box(claimed[:, 0] - h, claimed[:, 1] - h, claimed[:, 0] + h, claimed[:, 1] + h))
    # an opening by a min_width square: what remains could hold one
    r = 0.5 * min_width * (1.0 - 1e-9)
    wide = cells.buffer(-r, join_style="mitre").buffer(r, join_style="mitre") if min_width > 0 else cells
    if wide.is_empty or wide.area <= 0:
        return polygon
    cut = polygon.difference(wide)
    pieces = [g for g in getattr(cut, "geoms", [cut]) if g.geom_type == "Polygon" and g.area > 0]
    if not pieces:
        return polygon
    return Polygon(shapely.simplify(max(pieces, key=lambda g: g.area), 1e-9).exterior)


def fill_unsupported_notches(
    polygon: Polygon, wall_xy: np.ndarray, band: float, min_support: float, step: float = 0.1, min_depth: float = 0.0
) -> tuple[Polygon, int]:
    """Fill the notches of a footprint that no wall bounds: unscanned corners, not room shape.

    The grid removes cells that hold no points; where a corner was hidden (furniture in the
    way, the ceiling seen at grazing incidence far from the scanner) that cuts a false notch.
    A real notch, as of an L-shaped room, is bounded by walls, which the scan sees. So each
    notch (a piece of the bounding box outside the polygon) is kept only if wall points lie
    within ``band`` of at least ``min_support`` of its inner boundary, sampled every ``step``,
    and if it is larger than ``min_depth`` one way or the other: a notch of one grid cell in a
    corner is a cell the grid missed there, and the walls beside it support it all the same.
    A long shallow one is kept when walls bound it: beside a room's bump into a doorway, the
    rest of the side is such a notch, and filling it moved the whole side out to the bump.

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
        x0, y0, x1, y1 = notch.bounds
        if max(x1 - x0, y1 - y0) <= min_depth:
            out = out.union(notch)
            filled += 1
            continue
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


def snap_edges_to_faces(
    polygon: Polygon,
    wall_xy: np.ndarray,
    max_in: float,
    max_out: float,
    min_cover: float,
    *,
    bin_size: float,
    cover_step: float,
    step_depth: float = 0.0,
    step_length: float = 0.0,
) -> tuple[Polygon, list[float]]:
    """Move each edge of a footprint onto the wall face that bounds the room there.

    A footprint built from a room's points misses its walls both ways. Windows and doors let
    the scan into the walls: their jambs, sills and floors lie up to a wall's depth beyond the
    room's face, so the edge bulges out there. Far from the scanner the ceiling and floor are
    seen at grazing incidence and their rings part wider than a grid cell, so the edge stops
    short of the end wall, by a metre or more in a long room. The wall itself is seen all the
    way. So for every edge the room's wall points ``wall_xy`` (best the upper part of the
    walls: furniture stops lower, and so do doors) along the edge are binned across it; a
    *face* is a bin whose points, with its neighbours', cover at least ``min_cover`` of the
    edge's length (in steps of ``cover_step``). The edge moves onto the best covered face on
    the room's side of it (the nearest of equals), up to ``max_in`` inside, else onto the
    nearest one beyond it, up to ``max_out`` outside. A face seen through a doorway covers the
    door's width only.
    Where the moves together break the polygon, a short edge (under ``step_length``) that found
    no face first moves with the edge beyond its step that did, on the same side, where that
    edge lay and lands less than ``step_depth`` from it: a doorway's bulge before one straight
    face, which the moves crossed.
    Then a step between two edges on one side, less than ``step_depth`` deep, is taken out
    where the shorter of them is shorter than ``step_length`` or found no face: it moves onto
    the longer one's line, or, where only one of them found a face, onto that one's. A short
    edge is too short to find a face of its own (the walls at its ends run across it) and to be
    a room's side: a corner cell the grid missed; an edge with no face behind it is the bulge
    of an opening, a window up to the ceiling (or above a scan's cropped top), say.

    Returns
    -------
    Polygon, list of float
        The footprint and how far each of its original edges moved outward onto its face,
        metres (negative inward; 0 where no face was found or the move would break the
        polygon); steps taken out afterwards are not counted.
    """
    edges = rectilinear_edges(polygon)
    moved = [0.0] * len(edges)
    if len(wall_xy) < 10 or (max_in <= 0 and max_out <= 0) or not edges:
        return polygon, moved
    coords = [e["coord"] for e in edges]
    found = [False] * len(edges)
    for i, e in enumerate(edges):
        face = _face_of_edge(e, wall_xy, max_in, max_out, min_cover, bin_size, cover_step)
        if face is not None:
            coords[i], found[i] = face, True
    coords = _merge_steps(edges, coords, 3.0 * bin_size)
    out = polygon_from_edge_coords(edges, coords)
    if out is None and step_depth > 0:
        # a short edge that found no face, left where it was, may be what the moves cross: the
        # grid's step (a doorway's bulge) before one straight face. It follows the edge beyond
        # its step that found that face, on the same side, both before and after within
        # step_depth of it
        n = len(edges)
        for i, e in enumerate(edges):
            if found[i] or e["hi"] - e["lo"] >= step_length:
                continue
            beside = [j for j in ((i - 2) % n, (i + 2) % n)
                      if found[j] and edges[j]["axis"] == e["axis"] and edges[j]["side"] == e["side"]
                      and abs(edges[j]["coord"] - e["coord"]) < step_depth and abs(coords[j] - e["coord"]) < step_depth]
            if beside:
                coords[i] = coords[max(beside, key=lambda k: edges[k]["hi"] - edges[k]["lo"])]
        coords = _merge_steps(edges, coords, 3.0 * bin_size)
        out = polygon_from_edge_coords(edges, coords)
    if out is None:  # the moves together break the polygon: make them one at a time, smallest first
        current = [e["coord"] for e in edges]
        for i in sorted(range(len(edges)), key=lambda k: abs(coords[k] - edges[k]["coord"])):
            attempt = current[:i] + [coords[i]] + current[i + 1:]
            if polygon_from_edge_coords(edges, attempt) is not None:
                current = attempt
        coords = current
        out = polygon_from_edge_coords(edges, coords) or polygon
    faces = [dict(e, coord=c) for e, c, f in zip(edges, coords, found) if f]
    out = _flatten_steps(out, faces, step_depth, step_length)
    return out, [(c - e["coord"]) * e["side"] for c, e in zip(coords, edges)]


def _merge_steps(edges: list[dict], coords: list[float], tol: float) -> list[float]:
    """Parallel edges facing the same way that now lie within ``tol`` of each other are one face.

    Each group of such edges takes their length-weighted mean, so the steps between them
    vanish instead of leaving walls a few millimetres long (or, between two pieces of one
    side either side of a notch, a sliver along the wall).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(edges)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)
             if edges[i]["axis"] == edges[j]["axis"] and edges[i]["side"] == edges[j]["side"]
             and abs(coords[i] - coords[j]) <= tol]
    out = list(coords)
    if not pairs:
        return out
    a, b = np.array(pairs).T
    _, group = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)), directed=False)
    length = np.array([e["hi"] - e["lo"] for e in edges])
    values = np.asarray(coords)
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        if len(members) > 1:
            mean = float(np.average(values[members], weights=length[members]))
            for i in members:
                out[i] = mean
    return out


def _flatten_steps(polygon: Polygon, faces: list[dict], depth: float, length: float) -> Polygon:
    """Take out the steps less than ``depth`` deep whose shorter edge is shorter than ``length``
    or lies on none of ``faces`` (edges that found their wall's face): it moves onto the longer
    one's line. Where only one of the two lies on a face, the other moves onto it, however long:
    a window's bulge whose wall above was cropped away shows no face, the wall beside it does.

    One step at a time, the shallowest first, and the edges are read again from the polygon
    after each: a staircase of cells the grid missed along a thinly scanned wall becomes, step
    by step, one edge too long to count as short that still has no face behind it.
    """
    if depth <= 0:
        return polygon
    for _ in range(len(polygon.exterior.coords)):
        edges = rectilinear_edges(polygon)
        n = len(edges)
        if n <= 4:
            break
        size = [e["hi"] - e["lo"] for e in edges]
        found = [any(_same_line(e, f) for f in faces) for e in edges]
        steps = []
        for i in range(n):
            j = (i + 2) % n
            e, f = edges[i], edges[j]
            gap = abs(e["coord"] - f["coord"])
            if e["axis"] != f["axis"] or e["side"] != f["side"] or not 0 < gap < depth:
                continue
            if found[i] != found[j]:  # the edge with no face behind it joins the one with, however long
                short, long_ = (j, i) if found[i] else (i, j)
            else:
                short, long_ = (j, i) if size[i] >= size[j] else (i, j)
                if size[short] >= length and found[short]:
                    continue
            steps.append((gap, size[short], short, long_))
        for _, _, short, long_ in sorted(steps):
            coords = [e["coord"] for e in edges]
            coords[short] = coords[long_]
            flat = polygon_from_edge_coords(edges, coords)
            if flat is not None:
                polygon = flat
                break
        else:
            break
    return polygon


def _same_line(edge: dict, face: dict) -> bool:
    """Whether ``edge`` lies on ``face``'s line, facing the same way, and overlaps it."""
    return _collinear(edge, face, tol=1e-6) and edge["lo"] < face["hi"] and face["lo"] < edge["hi"]


def _face_of_edge(edge, wall_xy, max_in, max_out, min_cover, bin_size, cover_step) -> float | None:
    """The coordinate of the face that ``edge`` should lie on, or None."""
    axis, side = edge["axis"], edge["side"]
    along, across = wall_xy[:, axis], wall_xy[:, 1 - axis]
    u = (across - edge["coord"]) * side  # > 0 beyond the edge, outside the room
    # the walls at the edge's ends run across it: their points would look like a face to a
    # short edge, so the ends are left out; an edge that leaves less than three steps keeps its
    # place (in one step, a single stray point covers all there is to cover)
    lo, hi = edge["lo"] + 2 * cover_step, edge["hi"] - 2 * cover_step
    if hi - lo < 3 * cover_step - 1e-9:
        return None
    near = (along >= lo) & (along <= hi) & (u >= -max_in - bin_size) & (u <= max_out + bin_size)
    if near.sum() < 3:
        return None
    u, along = u[near], along[near]
    n_u = int(np.ceil((max_in + max_out) / bin_size)) + 3
    iu = np.clip(np.floor((u + max_in + bin_size) / bin_size).astype(np.int64), 0, n_u - 1)
    n_a = max(int(np.ceil((hi - lo) / cover_step)), 1)
    ia = np.clip(((along - lo) / cover_step).astype(np.int64), 0, n_a - 1)
    seen = np.zeros((n_u, n_a), dtype=bool)
    seen[iu, ia] = True
    seen = seen | np.roll(seen, 1, axis=0) | np.roll(seen, -1, axis=0)  # a face straddling two bins
    cover = seen.mean(axis=1)
    centres = (np.arange(n_u) + 0.5) * bin_size - max_in - bin_size
    faces = (cover >= min_cover) & (centres >= -max_in) & (centres <= max_out)
    if not faces.any():
        return None
    # the best-covered bin of each run of face bins
    runs = np.split(np.flatnonzero(faces), np.flatnonzero(np.diff(np.flatnonzero(faces)) > 1) + 1)
    peaks = np.array([r[np.argmax(cover[r])] for r in runs])
    # inside, the best covered face, the nearest of equals: behind a face seen along the whole
    # edge, a second one (the wall's far face, its points given this room) bounds nothing here
    inside = peaks[centres[peaks] <= 0]
    if len(inside):
        peak = max(inside, key=lambda k: (cover[k], centres[k]))
    else:
        peak = peaks[np.argmin(centres[peaks])]
    at = np.abs(u - centres[peak]) <= 2 * bin_size
    return float(edge["coord"] + side * np.median(u[at]))


def pinned_axes(polygon: Polygon, wall_xy: np.ndarray, min_cover: float, *, bin_size: float,
                cover_step: float) -> list[bool]:
    """Whether the footprint's place along x and along y is fixed by a wall face it lies on.

    An edge on a face (one within two ``bin_size`` of it covering ``min_cover`` of the edge,
    as :func:`snap_edges_to_faces` finds them) was measured; moving the footprint across it
    would move it off the wall. ``[x, y]``: an edge at constant x fixes x.
    """
    pinned = [False, False]
    if len(wall_xy) < 10:
        return pinned
    for e in rectilinear_edges(polygon):
        if not pinned[1 - e["axis"]] and _face_of_edge(e, wall_xy, 2 * bin_size, 2 * bin_size, min_cover, bin_size, cover_step) is not None:
            pinned[1 - e["axis"]] = True
    return pinned


def polygon_from_edge_coords(edges: list[dict], coords: list[float]) -> Polygon | None:
    """A rectilinear polygon rebuilt after moving its edges to new coordinates.

    Edges that shrink to nothing are dropped; None if the result is not one valid polygon
    with the same turning (an edge moved past its neighbours).
    """
    n = len(edges)
    vertices = []
    for k in range(n):
        e, f = edges[k], edges[(k + 1) % n]
        if e["axis"] == f["axis"]:
            return None
        x = coords[k] if e["axis"] == 1 else coords[(k + 1) % n]
        y = coords[k] if e["axis"] == 0 else coords[(k + 1) % n]
        vertices.append((x, y))
    ring = shapely.geometry.LinearRing(vertices)
    # the edges come counter-clockwise (rectilinear_edges); one moved past its neighbours
    # turns the ring round, or through itself
    if not ring.is_valid or not ring.is_ccw:
        return None
    poly = Polygon(shapely.simplify(Polygon(ring), 1e-9).exterior)
    return poly if poly.is_valid and poly.area > 0 else None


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
    # a vertex in the middle of a straight side (shapely's simplify keeps some) splits it in
    # two edges on one line: one edge, or no edge could move without breaking the ring
    merged: list[dict] = []
    for e in edges:
        if merged and _collinear(merged[-1], e):
            merged[-1] = dict(merged[-1], lo=min(merged[-1]["lo"], e["lo"]), hi=max(merged[-1]["hi"], e["hi"]))
        else:
            merged.append(e)
    if len(merged) > 1 and _collinear(merged[-1], merged[0]):
        last = merged.pop()
        merged[0] = dict(merged[0], lo=min(last["lo"], merged[0]["lo"]), hi=max(last["hi"], merged[0]["hi"]))
    return merged


def _collinear(e: dict, f: dict, tol: float = 1e-9) -> bool:
    """Whether two edges lie on one line and face the same way."""
    return e["axis"] == f["axis"] and e["side"] == f["side"] and abs(e["coord"] - f["coord"]) < tol


def extract_footprints(
    local_xy: np.ndarray,
    z: np.ndarray,
    cls: np.ndarray,
    space: np.ndarray,
    storey: np.ndarray,
    *,
    settings: ExtractFootprints,
    nz: np.ndarray | None = None,
    frame: np.ndarray | None = None,
) -> dict[int, Footprint]:
    """The footprint of every space, from its ceiling, floor and wall points.

    Parameters
    ----------
    local_xy : ndarray of shape (n, 2)
        Points in the Manhattan frame, metres.
    z : ndarray of shape (n,)
        Their heights, metres.
    cls, space, storey : ndarray of shape (n,)
        Predicted class, space and storey of each point.
    settings : ExtractFootprints
        The stage's settings, :class:`ExtractFootprints`; what each does here:
        grid_size, min_cell_points, close_gap, min_width
            See :func:`grid_footprint`.
        notch_support : float
            See :func:`fill_unsupported_notches` (``min_support``); 0 keeps every notch, as the paper.
        max_clip, max_extend, face_cover : float
            See :func:`snap_edges_to_faces` (``max_in``, ``max_out``, ``min_cover``); 0 and 0
            snap nothing, as the paper.
        wall_band : float
            Only wall points within this of the space's ceiling (metres) mark its faces and bound
            a notch: a wall runs up to the ceiling, a cabinet called a wall, or a door, does not.
        face_verticality
            And only those whose normal's ``1 - |nz|`` is at least this: far from the scanner, the
            ceiling's rings seen at grazing incidence are sometimes called wall, and a ring
            across a narrow room looks like a face in plan.
        face_bin : float
            Resolution of a face across its edge, metres (see :func:`snap_edges_to_faces`).
        face_step : float
            And along it: a face's cover is counted in steps of this, metres (``cover_step``).
    nz : ndarray of shape (n,), optional
        The points' normals' z, for ``face_verticality``; without it every wall point counts.
    frame : ndarray of bool, shape (n,), optional
        Points of a glass partition's frame (``frame`` of :func:`orthobim.spaces.parse_spaces`):
        inside the wall, as a wall's core is, they bound no room and mark no face, but an edge
        along them is pinned as one on a face is.

    Returns
    -------
    dict of int to :class:`orthobim.model.Footprint`
        Space id to its footprint (local polygon); ``pinned`` says whether the footprint's x
        and y are fixed by a wall face it lies on (:func:`pinned_axes`), so that
        :func:`orthobim.floorplan.place_footprint` leaves them.

    Clutter is left out (a desk says little about where a room ends). The walls matter: far
    from the scanner the ceiling is seen at grazing incidence and its returns thin out, while
    the walls there still close the room's outline, so the hole left inside is filled.
    """
    from orthobim.schema import PointClass

    p = settings
    grid_size, min_cell_points, close_gap, min_width = p.grid_size, p.min_cell_points, p.close_gap, p.min_width
    notch_support, max_clip, max_extend, face_cover = p.notch_support, p.max_clip, p.max_extend, p.face_cover
    wall_band, face_verticality, face_bin, face_step = p.wall_band, p.face_verticality, p.face_bin, p.face_step
    structural = np.isin(cls, (PointClass.CEILING, PointClass.FLOOR, PointClass.WALL))
    if frame is not None:
        structural &= ~frame
    is_wall = (cls == PointClass.WALL) & structural
    out = {}
    for s in np.unique(space[space >= 0]):
        mine = (space == s) & structural
        if mine.sum() < 3:
            continue
        # no floor or ceiling (a scan cropped to a band of the walls): the walls' ring, its
        # doorways (narrower than a room) closed, is the outline of the room
        ring = not (mine & ~is_wall).any()
        gap = max(close_gap, min_width) if ring else close_gap
        pieces = False
        try:
            polygon = grid_footprint(local_xy[mine], grid_size, min_cell_points, gap, min_width, fill_first=ring)
        except NarrowSpaceError as exc:
            own_walls = (space == s) & is_wall
            alone = not ((storey == storey[mine][0]) & (space >= 0) & (space != s)).any()
            extent = shapely.box(*local_xy[own_walls].min(axis=0), *local_xy[own_walls].max(axis=0)) if own_walls.any() else None
            x0, y0, x1, y1 = extent.bounds if extent is not None else (0.0, 0.0, 0.0, 0.0)
            if not alone or min(x1 - x0, y1 - y0) < min_width:
                # a strip the parser cut off between walls: no footprint, no room
                log.warning("space %d: %s; it gets no footprint", int(s), exc)
                continue
            # the one space of its storey, without floor or ceiling to show its ground, and its
            # walls seen in pieces that close no ring (a mobile scan cropped to a band, furniture
            # hiding most of each wall): the room is what its walls' pieces span
            log.warning("space %d: %s; it is its storey's only space, so its footprint is the %.1f x %.1f m box its "
                        "walls' pieces span", int(s), exc, x1 - x0, y1 - y0)
            polygon, pieces = extent, True
        own_walls = (space == s) & is_wall
        ceiling_z = z[(space == s) & (cls == PointClass.CEILING)]
        high = own_walls & (z >= (np.median(ceiling_z) if len(ceiling_z) else z[mine].max()) - wall_band)
        if nz is not None and face_verticality > 0:
            high &= (1.0 - np.abs(nz)) >= face_verticality
        polygon, _ = snap_edges_to_faces(polygon, local_xy[high], max_clip, max_extend, face_cover,
                                         bin_size=face_bin, cover_step=face_step, step_depth=max_clip,
                                         step_length=min_width)
        polygon, _ = fill_unsupported_notches(polygon, local_xy[high], 0.75 * grid_size, notch_support,
                                             min_depth=grid_size)
        # neither a filled notch nor an edge moved out onto a face may claim ground never scanned
        # (its gaps closed as the footprint's were)
        unseen = unscanned_cells(local_xy[space == s], local_xy[mine].min(axis=0), grid_size, gap)
        # (a room known from its walls' pieces alone has no scanned ground to keep to)
        clipped = polygon if pieces else clip_to_scanned(polygon, unseen, grid_size, min_width)
        if clipped is not polygon:  # the cut follows the scan's rim cell by cell: its steps are no walls
            clipped = _flatten_steps(clipped, [], max_clip, min_width)
        polygon = clipped
        # a glass partition's frame fixes the room's place as a face does, though it is none
        on = high | ((space == s) & frame) if frame is not None else high
        pinned = (pinned_axes(polygon, local_xy[on], face_cover, bin_size=face_bin, cover_step=face_step)
                  if max_clip > 0 or max_extend > 0 else [False, False])
        st = np.bincount(storey[mine].astype(np.int64) - storey[mine].min()).argmax() + storey[mine].min()
        out[int(s)] = Footprint(storey=int(st), polygon=polygon, n_points=int(mine.sum()),
                                pinned=(bool(pinned[0]), bool(pinned[1])))
    return out
