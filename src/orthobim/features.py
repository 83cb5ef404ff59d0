"""Per-point geometric features from the covariance of a spherical neighbourhood (section 3.3.1).

For every point the covariance matrix of its neighbours within ``radius`` (eq. 1, divided by
the number of neighbours) is decomposed into eigenvalues ``l1 >= l2 >= l3 >= 0`` and
eigenvectors; the eigenvector of ``l3`` is the surface normal. Everything here is computed
in coordinates relative to the table's centroid: at 10^6 m a float32 (and the squares of a
float64) would lose the centimetres that a 0.25 m neighbourhood is made of.

The neighbour search and covariances are open3d's
(``open3d.geometry.PointCloud.estimate_covariances`` with ``KDTreeSearchParamRadius``, a
true sphere, multithreaded in C++); the eigen-decomposition is numpy's batched
``numpy.linalg.eigh`` on ``(n, 3, 3)`` stacks, in two threads.

Features (names as in ``params.yaml`` ``compute_features.features``):

``planarity``
    ``(l2 - l3) / l1`` (eq. 4): 1 inside a plane (a disc of neighbours), lower at a plane's
    edge (a half disc gives about 0.3), 0 on a line or an isotropic blob.
``verticality``
    ``1 - |n_z|``: 0 on horizontal surfaces (floors, ceilings), 1 on vertical ones (walls).
    The paper writes eq. 3 as ``1 - n_z`` with oriented normals; with the absolute value the
    feature does not depend on the orientation, so floors and ceilings both score 0.
``normal_z``
    ``n_z`` of the normal oriented toward the viewpoint of the point's storey: +1 on a floor,
    -1 on a ceiling, about 0 on walls.
``normal_change_rate``
    Surface variation ``l3 / (l1 + l2 + l3)`` (Pauly et al.; CloudCompare's "normal change
    rate"): 0 on a plane, 1/3 for an isotropic neighbourhood, high on clutter and edges.
``linearity``
    ``(l1 - l2) / l1``: 1 on a line (edges, pipes, chair legs).
``sphericity``
    ``l3 / l1``: 1 for an isotropic neighbourhood, 0 on a plane or line.
``omnivariance``
    ``(e1 e2 e3)^(1/3)`` with the normalised eigenvalues ``e_i = l_i / (l1 + l2 + l3)``:
    0 on a plane, 1/3 for an isotropic neighbourhood.
``eigenentropy``
    ``-sum(e_i ln e_i)`` (``0 ln 0 = 0``): 0 on a line, ln 2 on an ideal plane, ln 3 (1.0986)
    for an isotropic neighbourhood.
``neighbour_count``
    Number of points within ``radius``, the point itself included (int32): local density.
``height_above_floor``
    ``z`` minus the floor elevation of the point's storey, metres (needs ``storeys``).
``relative_height``
    ``(z - floor) / (ceiling - floor)`` of the point's storey: 0 at the floor, 1 at the
    ceiling, outside [0, 1] in the slabs (needs ``storeys``).

Points with fewer than 3 neighbours (or whose neighbours all coincide) have no defined
normal or shape. They get the values of a structureless point: normal ``(0, 0, 0)``, so
``verticality`` 1 and ``normal_z`` 0; ``planarity``, ``linearity`` 0; ``sphericity`` 1;
``normal_change_rate`` and ``omnivariance`` 1/3; ``eigenentropy`` ln 3. No NaN is ever written.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import pandas as pd

from orthobim.errors import EmptyInputError, ParamsError, SchemaError
from orthobim.frame import dominant_rotation, rotate_xy
from orthobim.pipeline import positive_length
from orthobim.preprocess import cell_order
from orthobim.schema import XYZ
from orthobim.settings import Settings, integer, names, number

log = logging.getLogger("orthobim.features")

#: Every feature :func:`compute_features` can add, with a one-line description.
KNOWN_FEATURES: dict[str, str] = {
    "planarity": "(l2 - l3) / l1, eq. 4",
    "verticality": "1 - |n_z|, eq. 3 without the sign",
    "normal_z": "n_z of the normal oriented toward the storey viewpoint",
    "normal_change_rate": "surface variation l3 / (l1 + l2 + l3)",
    "linearity": "(l1 - l2) / l1",
    "sphericity": "l3 / l1",
    "omnivariance": "cube root of the product of the normalised eigenvalues",
    "eigenentropy": "-sum(e_i ln e_i) of the normalised eigenvalues",
    "neighbour_count": "points within the radius, the point included",
    "height_above_floor": "z minus the storey's floor elevation, metres",
    "relative_height": "(z - floor) / (ceiling - floor) of the point's storey",
    "column_top": "height of the highest vertical-surface point in the point's XY column, 0 floor, 1 ceiling",
    "column_bottom": "height of the lowest vertical-surface point in the point's XY column, 0 floor, 1 ceiling",
    "column_cover": "height of the highest point of the point's XY column, 0 floor, 1 the highest point around",
    "plane_top": "height of the highest vertical-surface point in line with the point's own surface, 0 floor, 1 ceiling",
}

#: Features that need the storey table (floor and ceiling elevations).
STOREY_FEATURES = ("height_above_floor", "relative_height")

#: Features that need the verticality of every point (they look at vertical surfaces only).
COLUMN_FEATURES = ("column_top", "column_bottom", "column_cover", "plane_top")

# Points per eigen-decomposition batch: large enough to amortise numpy's per-call overhead,
# small enough that the batch's temporaries stay at a few tens of megabytes.
_BATCH = 131_072


@dataclass(frozen=True)
class ComputeFeatures(Settings):
    """Settings of the ``compute_features`` stage (params group ``compute_features``).

    Parameters
    ----------
    radius : float, metres
        Radius of the spherical neighbourhood (Table 14 (4); the paper uses 0.25 m).
    features : tuple of str
        The paper's features, from :data:`KNOWN_FEATURES` (planarity, verticality, normal_z,
        normal_change_rate).
    extra_features : tuple of str
        Ours on top, from :data:`KNOWN_FEATURES` (``()`` reproduces the paper): the column
        features ``column_top``, ``column_bottom``, ``column_cover``, ``plane_top``.
    column_cell : float, metres
        XY cell of the column features.
    column_min_verticality : float, in [0, 1]
        A point is on a vertical surface for the column features above this verticality.
    column_floor_span_cells : int, cells
        A column's floor is its lowest point within this many cells on each side (a table
        hides the floor right under it).
    column_ceiling_span_cells : int, cells
        A column's ceiling is its highest point within this many cells on each side (0: its
        own cell; across a thin wall the next room's ceiling may be higher).
    column_cover_span_cells : int, cells
        ``column_cover`` compares the column's top with the highest point within this many cells.
    column_open_span_cells : int, cells
        A column whose highest point faces up (a floor or a table top with nothing seen above
        it: the ceiling cropped away, or a gap between its rings) takes as its ceiling the
        highest ceiling or wall top within this many cells on each side, and a ``column_cover``
        of 1 (0: its own top, as first written). Faces up: ``n_z`` above
        ``column_min_verticality``, as a vertical point's ``1 - |n_z|`` is.
    plane_reach : float, metres
        ``plane_top`` looks this far each way along the point's own vertical surface.
    """

    GROUP = "compute_features"

    radius: float = number(low=0, low_open=True, unit="m")
    features: tuple = names(choices=KNOWN_FEATURES)
    extra_features: tuple = names(choices=KNOWN_FEATURES)
    column_cell: float = number(low=0, low_open=True, unit="m")
    column_min_verticality: float = number(low=0, high=1)
    column_floor_span_cells: int = integer(low=0, unit="cells")
    column_ceiling_span_cells: int = integer(low=0, unit="cells")
    column_cover_span_cells: int = integer(low=0, unit="cells")
    column_open_span_cells: int = integer(low=0, unit="cells")
    plane_reach: float = number(low=0, unit="m")

    @property
    def feature_names(self) -> list[str]:
        """``features`` then ``extra_features``: the feature columns, in order."""
        return list(self.features) + list(self.extra_features)


@dataclass(frozen=True)
class LocalGeometry:
    """Eigen-analysis of every point's spherical neighbourhood.

    Attributes
    ----------
    eigenvalues : ndarray of shape (n, 3), m^2
        ``l1 >= l2 >= l3 >= 0``, the variances along the principal axes.
    normals : ndarray of shape (n, 3)
        Unit eigenvector of ``l3``, sign arbitrary; ``(0, 0, 0)`` where not ``valid``.
    valid : ndarray of shape (n,), bool
        False for points with fewer than 3 neighbours or coincident neighbours.
    order : ndarray of shape (n,), int64
        The spatial order used for the search (reused by other neighbour queries).
    """

    eigenvalues: np.ndarray
    normals: np.ndarray
    valid: np.ndarray
    order: np.ndarray


def local_geometry(xyz: np.ndarray, radius: float) -> LocalGeometry:
    """Eigenvalues and normals of the covariance of each point's neighbours within ``radius``.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
        Coordinates, best already relative to their centroid (this function subtracts the
        centroid again, which costs nothing and protects callers that forget).
    radius : float, metres
        Radius of the spherical neighbourhood (a true sphere, not k nearest neighbours).

    Returns
    -------
    LocalGeometry
    """
    import open3d as o3d  # imported here: loading open3d takes a second

    radius = positive_length(radius, "radius")
    xyz = np.asarray(xyz, dtype=np.float64)
    n = len(xyz)
    rel = xyz - xyz.mean(axis=0)
    order = cell_order(rel, radius)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rel[order]))
    cloud.estimate_covariances(o3d.geometry.KDTreeSearchParamRadius(radius))
    cov = np.asarray(cloud.covariances)  # a view on open3d's buffer: keep `cloud` alive

    eigenvalues = np.empty((n, 3), dtype=np.float64)
    normals = np.empty((n, 3), dtype=np.float64)
    valid = np.empty(n, dtype=bool)
    tiny = np.finfo(np.float64).eps * radius * radius

    def batch(start: int) -> None:
        stop = min(n, start + _BATCH)
        c = cov[start:stop]
        # open3d writes the identity for points with fewer than 3 neighbours; a real
        # covariance inside a sphere of radius r has variances below r^2, so an exact
        # identity is never a real neighbourhood at the radii used here.
        ident = (
            (c[:, 0, 0] == 1.0) & (c[:, 1, 1] == 1.0) & (c[:, 2, 2] == 1.0)
            & (c[:, 0, 1] == 0.0) & (c[:, 0, 2] == 0.0) & (c[:, 1, 2] == 0.0)
        )
        w, v = np.linalg.eigh(c)  # ascending eigenvalues
        w = np.clip(w[:, ::-1], 0.0, None)
        ok = ~ident & (w[:, 0] > tiny)
        rows = order[start:stop]
        eigenvalues[rows] = w
        normals[rows] = np.where(ok[:, None], v[:, :, 0], 0.0)
        valid[rows] = ok

    # numpy's linalg releases the GIL, so two threads use both cores.
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(batch, range(0, n, _BATCH)))
    del cov, cloud
    return LocalGeometry(eigenvalues=eigenvalues, normals=normals, valid=valid, order=order)


def orient_normals(normals: np.ndarray, xyz: np.ndarray, viewpoints: np.ndarray) -> np.ndarray:
    """Flip normals to face their viewpoint.

    A normal within 45 degrees of vertical (``|n_z| > |n_xy|``) is oriented by height alone:
    up if its viewpoint is above the point, down if below. Other normals (walls) are oriented
    toward the viewpoint itself. The height rule is what the viewpoint is for, telling floors
    from ceilings, and it does not depend on how far the point is from the viewpoint: with the
    full direction, a floor point 20 m from the viewpoint whose normal is tilted by 0.1 by
    noise would flip.

    Parameters
    ----------
    normals : ndarray of shape (n, 3)
        Unit normals, any sign; zero rows stay zero.
    xyz : ndarray of shape (n, 3), metres
        The points, in the same frame as ``viewpoints``.
    viewpoints : ndarray of shape (n, 3) or (3,), metres
        The viewpoint of every point, or one for all.

    Returns
    -------
    ndarray of shape (n, 3)
        The oriented normals (a new array).

    Examples
    --------
    A floor normal pointing down is flipped up toward a viewpoint above it:

    >>> import numpy as np
    >>> orient_normals(np.array([[0.0, 0.0, -1.0]]), np.zeros((1, 3)), np.array([5.0, 0.0, 1.5]))[0, 2]
    np.float64(1.0)
    """
    normals = np.asarray(normals, dtype=np.float64)
    to_view = np.asarray(viewpoints, dtype=np.float64) - np.asarray(xyz, dtype=np.float64)
    to_view = np.broadcast_to(to_view, normals.shape)
    full = np.einsum("ij,ij->i", normals, to_view)
    vertical = normals[:, 2] * to_view[:, 2]
    horizontal_surface = normals[:, 2] ** 2 > 0.5
    # on a horizontal surface exactly at the viewpoint's height the height says nothing
    score = np.where(horizontal_surface & (vertical != 0.0), vertical, full)
    return np.where((score < 0.0)[:, None], -normals, normals)


def compute_features(
    points: pd.DataFrame,
    *,
    settings: ComputeFeatures,
    viewpoints=None,
    storeys: Sequence[Mapping] | None = None,
) -> pd.DataFrame:
    """Add normals and geometric features (section 3.3.1) to a point table.

    Parameters
    ----------
    points : DataFrame with float64 columns x, y, z (metres)
        The scan; needs a ``storey`` column when there are several viewpoints or when a
        storey feature is asked for with several storeys.
    settings : ComputeFeatures
        ``radius`` of the spherical neighbourhood (metres), the feature names (``features``
        then ``extra_features``, from :data:`KNOWN_FEATURES`; see the module docstring for
        definitions; duplicates are ignored) in column order, and the column features'
        ``column_cell``, ``column_min_verticality``, ``column_*_span_cells`` and ``plane_reach``
        (see :class:`ComputeFeatures`).
    viewpoints : array-like of shape (3,), or mapping of int to array-like of shape (3,), optional
        Where normals are oriented toward, metres, in the table's frame: one point for all,
        or one per storey id (matched to the ``storey`` column). Defaults to the viewpoints
        of ``storeys`` when given, else to the table's centroid (the paper's single-room case).
    storeys : sequence of dict, optional
        The storey table from :func:`orthobim.levels.separate_levels`: dicts with ``id``,
        ``floor``, ``ceiling`` (metres) and ``viewpoint`` (``[x, y, z]``, metres). Needed by
        ``height_above_floor``, ``relative_height`` and the column features.

    The column features look up, in the point's XY cell of its storey, how high and how low
    the vertical surfaces there reach, as a fraction of the column's height (its floor to its
    ceiling). A wall runs from floor to ceiling; a desk, a chair or a bookshelf stops well
    below the ceiling. It is the context that a 0.25 m sphere cannot see, and what tells
    furniture against a wall from the wall behind it. A point with no vertical surface in its
    cell takes its own height.

    The floor and the ceiling are looked for differently. Floors are level across a storey,
    so the floor is sought some way around (a table top or a chair seat hides the floor right
    under it, and a scan seldom sees there). Ceilings are not: beside a thin wall, the
    neighbouring cells are the next room's, whose ceiling may be higher, and a wall face that
    reaches its own room's lower ceiling would seem to stop short of it, like a bookshelf.

    ``column_cover`` is what covers the column: the height of its highest point, 0 at the
    floor, 1 at the highest point within ``column_cover_span_cells``. It is 1 under the open
    ceiling, over furniture as over the floor, and less inside an opening, under a door's or a
    window's head: a window sill or a door's jamb is a wall's, though its surface and its
    column look like a desk's or a cabinet's.

    ``plane_top`` is ``column_top`` taken along the point's own vertical surface: the highest
    point, within ``plane_reach`` each way along it (and one cell either side across it), of
    the vertical surfaces that face the same way, of the building's two axes (the storey's
    dominant wall direction). Under a window the wall's face stops at the sill, like a
    cabinet's front, but beside the window the same face runs up to the ceiling; a cabinet's
    front has no wall in line with it. And the side of a cabinet against a wall, in the wall's
    own column, faces across the wall, not the way the wall does, and reaches no higher than the
    cabinet. A point off vertical surfaces takes its ``column_top``.

    Returns
    -------
    DataFrame
        A copy of ``points`` with float32 columns ``nx, ny, nz`` (the unit normal, oriented
        as for ``normal_z``, zero where undefined) and one column per requested feature
        (float32; ``neighbour_count`` int32). Existing columns of those names are replaced.

    Raises
    ------
    EmptyInputError
        If ``points`` is empty.
    ParamsError
        If a feature name is unknown, ``radius`` is not positive, or storey information that
        a feature or the orientation needs is missing.
    SchemaError
        If x, y, z are missing or not finite, or the ``storey`` column is needed but absent.

    Examples
    --------
    A 3 x 3 m floor on a 5 cm grid, seen from 1.5 m above its middle:

    >>> import numpy as np, pandas as pd
    >>> g = np.mgrid[0:3:0.05, 0:3:0.05].reshape(2, -1).T
    >>> floor = pd.DataFrame({"x": g[:, 0], "y": g[:, 1], "z": np.zeros(len(g))})
    >>> settings = ComputeFeatures.from_params(features=["planarity", "normal_z"], extra_features=[])
    >>> out = compute_features(floor, settings=settings, viewpoints=[1.5, 1.5, 1.5])
    >>> bool(out.planarity.median() > 0.9), float(out.normal_z.min())
    (True, 1.0)
    """
    names = _feature_names(settings.feature_names)
    radius = settings.radius
    if len(points) == 0:
        raise EmptyInputError("compute_features: the point table has no points; check the previous stage")
    xyz = _xyz(points)
    centre = xyz.mean(axis=0)
    rel = xyz - centre
    view = _viewpoints_per_point(points, viewpoints, storeys, centre)
    floors_ceilings = _storey_heights(points, storeys) if any(f in STOREY_FEATURES for f in names) else None

    geometry = local_geometry(rel, radius)
    lam, valid = geometry.eigenvalues, geometry.valid
    normals = orient_normals(geometry.normals, rel, view)
    del view

    out = points.copy()
    for axis, column in enumerate(("nx", "ny", "nz")):
        out[column] = normals[:, axis].astype(np.float32)

    l1, l2, l3 = lam[:, 0], lam[:, 1], lam[:, 2]
    total = l1 + l2 + l3
    safe_l1 = np.where(valid, l1, 1.0)
    safe_total = np.where(valid, total, 1.0)

    def shape(values: np.ndarray, default: float) -> np.ndarray:
        return np.where(valid, values, default).astype(np.float32)

    columns = None
    for name in names:
        if name == "planarity":
            column = shape((l2 - l3) / safe_l1, 0.0)
        elif name == "linearity":
            column = shape((l1 - l2) / safe_l1, 0.0)
        elif name == "sphericity":
            column = shape(l3 / safe_l1, 1.0)
        elif name == "normal_change_rate":
            column = shape(l3 / safe_total, 1.0 / 3.0)
        elif name == "omnivariance":
            e = lam / safe_total[:, None]
            column = shape(np.cbrt(e[:, 0] * e[:, 1] * e[:, 2]), 1.0 / 3.0)
        elif name == "eigenentropy":
            e = lam / safe_total[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                terms = np.where(e > 0.0, -e * np.log(e), 0.0)
            column = shape(terms.sum(axis=1), float(np.log(3.0)))
        elif name == "verticality":
            column = (1.0 - np.abs(normals[:, 2])).astype(np.float32)
        elif name == "normal_z":
            column = normals[:, 2].astype(np.float32)
        elif name == "neighbour_count":
            column = _neighbour_counts(rel, radius, geometry.order)
        elif name == "height_above_floor":
            floor, _ = floors_ceilings
            column = (xyz[:, 2] - floor).astype(np.float32)
        elif name == "relative_height":
            floor, ceiling = floors_ceilings
            column = ((xyz[:, 2] - floor) / (ceiling - floor)).astype(np.float32)
        elif name in COLUMN_FEATURES:
            if columns is None:  # the column features come from one pass
                columns = _columns(points, xyz, normals, settings.column_cell, settings.column_min_verticality,
                                   settings.column_floor_span_cells, settings.column_ceiling_span_cells,
                                   settings.column_cover_span_cells, settings.plane_reach,
                                   settings.column_open_span_cells)
            column = columns[COLUMN_FEATURES.index(name)].astype(np.float32)
        else:  # pragma: no cover - _feature_names already refused it
            raise ParamsError(f"unknown feature {name}")
        out[name] = column
    log.debug("compute_features: %d points, %d without enough neighbours", len(out), int((~valid).sum()))
    return out


def _columns(points, xyz, normals, cell, min_verticality, floor_span, ceiling_span, cover_span, plane_reach,
             open_span=0):
    """Highest and lowest vertical-surface point in each point's XY column, and the column's top.

    Heights are measured from the column's floor (its lowest point within ``floor_span``
    cells on each side, in the point's storey) to its ceiling (its highest point within
    ``ceiling_span`` cells): the floor and the ceiling above that spot, whatever the room's
    own ceiling height. Measuring from the storey's floor and ceiling instead taught the tree
    the training buildings' ceiling heights, and it called a room's lower ceiling a wall.
    The column's own highest point is measured against the highest within ``cover_span``.

    Where nothing was seen above a column's highest point, which faces up (a floor or a desk
    under a cropped ceiling), that point is no ceiling: measured against it, a desk would
    reach its column's ceiling as a wall does, and the floor would have no height at all. Nor
    is the top of a vertical surface where no ceiling was seen within ``open_span`` cells (a
    cabinet's top, in a room scanned without its ceiling). Such an open column takes as its
    ceiling the highest ceiling or top of a vertical surface within ``open_span`` cells (the
    walls reach the ceiling), and a cover of 1, as under an open ceiling.

    Returns four arrays of shape (n,): top, bottom, cover and plane top.
    """
    from scipy import ndimage

    storey = points["storey"].to_numpy().astype(np.int64) if "storey" in points else np.zeros(len(points), np.int64)
    ij = np.floor((xyz[:, :2] - xyz[:, :2].min(axis=0)) / cell).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 1)
    z = xyz[:, 2]
    vertical = (1.0 - np.abs(normals[:, 2])) > min_verticality
    top = np.empty(len(z))
    bottom = np.empty(len(z))
    cover = np.empty(len(z))
    plane = np.empty(len(z))
    for s in np.unique(storey):
        m = storey == s
        i, j, zs, vs = ij[m, 0], ij[m, 1], z[m], vertical[m]
        high = np.full(shape, -np.inf)
        low = np.full(shape, np.inf)
        np.maximum.at(high, (i, j), zs)
        np.minimum.at(low, (i, j), zs)
        own_top = high[i, j]
        around = ndimage.maximum_filter(high, size=2 * cover_span + 1, mode="constant", cval=-np.inf)[i, j]
        is_open = np.zeros(shape, dtype=bool)
        if open_span > 0:
            # the normal of each column's highest point: facing down, it is a ceiling; facing
            # up (a floor, a desk), nothing was seen above it
            flat = i * shape[1] + j
            order = np.lexsort((zs, flat))
            last = order[np.r_[flat[order][1:] != flat[order][:-1], True]]
            top_nz = np.zeros(shape)
            top_nz.flat[flat[last]] = normals[m][last, 2]
            up, down = top_nz > min_verticality, top_nz < -min_verticality
            size = 2 * open_span + 1
            # a column topped by a vertical surface is a wall's or furniture's: under a ceiling
            # its own top is the ceiling, but with no ceiling anywhere near, a cabinet's top
            # would be taken for one
            ceiled_near = ndimage.maximum_filter(down, size=size, mode="constant", cval=False)
            is_open = np.isfinite(high) & (up | ~ceiled_near)
            reach = ndimage.maximum_filter(np.where(up, -np.inf, high), size=size, mode="constant", cval=-np.inf)
            high = np.where(is_open & np.isfinite(reach), np.maximum(high, reach), high)
        if ceiling_span > 0:
            high = ndimage.maximum_filter(high, size=2 * ceiling_span + 1, mode="constant", cval=-np.inf)
        if floor_span > 0:
            low = ndimage.minimum_filter(low, size=2 * floor_span + 1, mode="constant", cval=np.inf)
        base = low[i, j]
        height = np.maximum(high[i, j] - base, 1e-3)
        v_high = np.full(shape, -np.inf)
        v_low = np.full(shape, np.inf)
        np.maximum.at(v_high, (i[vs], j[vs]), zs[vs])
        np.minimum.at(v_low, (i[vs], j[vs]), zs[vs])
        t = np.maximum(np.where(np.isfinite(v_high[i, j]), v_high[i, j], zs), zs)
        b = np.minimum(np.where(np.isfinite(v_low[i, j]), v_low[i, j], zs), zs)
        top[m] = (t - base) / height
        bottom[m] = (b - base) / height
        cover[m] = np.where(is_open[i, j], 1.0, (own_top - base) / np.maximum(around - base, 1e-3))
        p = _plane_tops(xyz[m, :2], zs, normals[m], vs, cell, plane_reach)
        plane[m] = np.where(vs, (p - base) / height, top[m])
    return top, bottom, cover, plane


def _plane_tops(xy, z, normals, vertical, cell, reach) -> np.ndarray:
    """For each vertical point, the highest vertical point facing its way in line with it (metres)."""
    from scipy import ndimage

    out = z.copy()
    if not vertical.any():
        return out
    angle = dominant_rotation(normals[vertical, :2])
    uv = rotate_xy(xy[:, :2], -angle)  # into the building's axes
    kk = np.floor((uv - uv.min(axis=0)) / cell).astype(np.int64)
    shape = tuple(kk.max(axis=0) + 1)
    n_uv = rotate_xy(normals[:, :2], -angle)
    n_u, n_v = n_uv[:, 0], n_uv[:, 1]
    along = int(round(reach / cell))
    # a surface facing u lies across u and runs along v, and the other way round
    for faces_u, size in ((True, (3, 2 * along + 1)), (False, (2 * along + 1, 3))):
        sel = vertical & ((np.abs(n_u) >= np.abs(n_v)) == faces_u)
        if not sel.any():
            continue
        high = np.full(shape, -np.inf)
        np.maximum.at(high, (kk[sel, 0], kk[sel, 1]), z[sel])
        high = ndimage.maximum_filter(high, size=size, mode="constant", cval=-np.inf)
        out[sel] = np.maximum(high[kk[sel, 0], kk[sel, 1]], z[sel])
    return out


def _feature_names(features: Sequence[str]) -> list[str]:
    if isinstance(features, str):
        features = [features]
    names: list[str] = []
    for name in features:
        if name not in KNOWN_FEATURES:
            raise ParamsError(
                f"unknown feature {name!r} in compute_features.features; known: {', '.join(KNOWN_FEATURES)}"
            )
        if name not in names:
            names.append(name)
    return names


def _xyz(points: pd.DataFrame) -> np.ndarray:
    missing = [c for c in XYZ if c not in points.columns]
    if missing:
        raise SchemaError(f"compute_features: the point table has no column {', '.join(missing)}")
    xyz = np.column_stack([points[c].to_numpy(dtype=np.float64) for c in XYZ])
    bad = ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        raise SchemaError(f"compute_features: {int(bad.sum())} points have NaN or infinite coordinates")
    return xyz


def _storey_column(points: pd.DataFrame, why: str) -> np.ndarray:
    if "storey" not in points.columns:
        raise SchemaError(f"compute_features: {why} needs the storey column; run separate_levels first")
    return points["storey"].to_numpy().astype(np.int64)


def _viewpoints_per_point(points, viewpoints, storeys, centre: np.ndarray) -> np.ndarray:
    """Viewpoints relative to ``centre``: shape (3,) for one, (n, 3) for one per storey."""
    if viewpoints is None and storeys is not None:
        viewpoints = {int(s["id"]): s["viewpoint"] for s in storeys}
    if viewpoints is None:
        return np.zeros(3)  # the table's centroid
    if isinstance(viewpoints, Mapping):
        if not viewpoints:
            raise ParamsError("compute_features: the viewpoints mapping is empty; pass None to use the centroid")
        ids = np.array(sorted(int(k) for k in viewpoints), dtype=np.int64)
        table = np.array([_point3(viewpoints[k] if k in viewpoints else viewpoints[str(k)]) for k in ids]) - centre
        if len(ids) == 1 and "storey" not in points.columns:
            return table[0]
        storey = _storey_column(points, "one viewpoint per storey")
        pos = _storey_rows(ids, storey, "that have no viewpoint")
        return table[pos]
    return _point3(viewpoints) - centre


def _point3(value) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ParamsError(f"a viewpoint must be three finite coordinates [x, y, z] in metres, got {value!r}")
    return arr


def _storey_heights(points: pd.DataFrame, storeys) -> tuple[np.ndarray, np.ndarray]:
    """Floor and ceiling elevation of every point's storey, metres."""
    if not storeys:
        raise ParamsError(
            f"compute_features: {' and '.join(STOREY_FEATURES)} need the storey table (floor and ceiling "
            "of every storey); pass storeys= from separate_levels, or drop them from compute_features.features"
        )
    ids = np.array([int(s["id"]) for s in storeys], dtype=np.int64)
    floor = np.array([float(s["floor"]) for s in storeys])
    ceiling = np.array([float(s["ceiling"]) for s in storeys])
    if np.any(ceiling <= floor):
        raise ParamsError("compute_features: a storey has its ceiling at or below its floor; rerun separate_levels")
    rank = np.argsort(ids)
    ids, floor, ceiling = ids[rank], floor[rank], ceiling[rank]
    if len(ids) == 1 and "storey" not in points.columns:
        n = len(points)
        return np.full(n, floor[0]), np.full(n, ceiling[0])
    storey = _storey_column(points, "height_above_floor / relative_height")
    pos = _storey_rows(ids, storey, "with no entry in the storey table")
    return floor[pos], ceiling[pos]


def _storey_rows(ids: np.ndarray, storey: np.ndarray, what: str) -> np.ndarray:
    """Each point's row in the sorted storey ``ids``; ParamsError if a point's storey is not there."""
    pos = np.clip(np.searchsorted(ids, storey), 0, len(ids) - 1)
    missing = ids[pos] != storey
    if missing.any():
        raise ParamsError(
            f"compute_features: {int(missing.sum())} points are in storeys "
            f"{sorted(set(storey[missing].tolist()))} {what} (have: {ids.tolist()}); "
            "rerun separate_levels so the points and the storey table agree"
        )
    return pos


def _neighbour_counts(rel: np.ndarray, radius: float, order: np.ndarray) -> np.ndarray:
    from scipy.spatial import cKDTree

    ordered = rel[order]
    counts = cKDTree(ordered).query_ball_point(ordered, radius, return_length=True, workers=2)
    out = np.empty(len(rel), dtype=np.int32)
    out[order] = counts
    return out
