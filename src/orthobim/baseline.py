"""The paper's comparison method (section 5.1, Table 12): walls as boxes fitted to RANSAC planes, after [32].

Wu et al. [32] separate wall instances with RANSAC planes and DBSCAN and fit a box to the points
of each; the paper runs it on its own classifier's wall points and scores it like its own model
(Table 12). Here, per storey, on the classified wall points:

1. **Planes** (:func:`detect_planes`). open3d's ``segment_plane`` finds the plane with the most
   inliers, which are taken out, and again, until a plane has fewer than ``min_inliers`` points
   (or ``max_planes`` were found). Each search runs on a seeded random sample of at most
   ``ransac_sample`` of the remaining points and its plane then takes every remaining point
   within ``distance_threshold``: a search over a whole storey (300,000 points) costs ten
   seconds, and a hundred planes are found per storey.
2. **Manhattan snap**. A plane is a wall face if it is vertical (``|n_z| <= max_normal_z``) and
   its normal lies within ``snap_angle_deg`` of one of the building's two axes (the frame of
   :func:`orthobim.frame.manhattan_frame`, from the wall points' normals, as extract_footprints
   finds it); it is then turned onto that axis, at the median of its inliers' coordinate across.
   Other planes (a table top called wall, a slanted cut through furniture) are dropped.
3. **Instances** (:func:`face_instances`). A plane holds every face on its line (a corridor
   wall and the room walls in line with it) and a strip of every wall crossing it, whose points
   are left out by their own normals (``normal_angle_deg``; the strip would stretch a face
   past its end). DBSCAN (:func:`orthobim.cluster.dbscan`: scikit-learn's labels) on the others' position along the plane and height
   splits them into faces; clusters of fewer than ``min_instance_points`` points or shorter
   than ``min_length`` are dropped.
4. **Pairing** (:func:`pair_faces`). Each face is linked to the nearest parallel face between
   ``min_pair_distance`` and ``max_pair_distance`` across that overlaps it along the wall by
   ``min_overlap`` of the shorter; the linked faces are one wall, whose two sides are split at
   the largest gap across: its thickness is the distance between the sides' (point-weighted)
   coordinates, its centre-line midway. A face linked to none is a wall of
   ``default_thickness``, its box on the side away from the room its points' normals face.
5. **Box**. The wall's box is its faces' extent along the wall and in height: corner,
   length, thickness, height and the frame's rotation, written as a model wall
   (:class:`orthobim.model.Wall`, centre-line ``start`` to ``end``), so the evaluation of
   :mod:`orthobim.evaluate.model` scores it as it scores fit_model's.

The walls carry no spaces, are neither exterior nor interior (``exterior`` null: the method does
not know), and say how their thickness was found: ``shared`` (both faces seen) or ``params``.

Determinism: open3d's RANSAC draws from its global generator, which is seeded
(``open3d.utility.random.seed``) before every search with a number drawn from the one
``numpy.random.default_rng(seed)``. Seeded so, open3d's search gives the same plane on every run
and with any number of threads (its PR #6580, in 0.19; the project pins 0.20): the demo's
baseline_model.json came out byte-identical with OMP_NUM_THREADS=1 and with two threads, and
tests/test_baseline.py checks two runs in one process.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from orthobim.cluster import dbscan
from orthobim.errors import EmptyInputError
from orthobim.frame import manhattan_frame, rotate_xy
from orthobim.model import BuildingModel, model_to_world
from orthobim.schema import PointClass
from orthobim.settings import Settings, integer, number

log = logging.getLogger("orthobim.baseline")


@dataclass(frozen=True)
class Baseline(Settings):
    """Settings of the ``baseline`` stage (params group ``baseline``).

    Parameters
    ----------
    seed : int
        The project's seed (``seed``): every RANSAC search's open3d seed is drawn from it.
    distance_threshold : float, metres
        A point within this of a RANSAC plane is its inlier.
    ransac_n : int, points
        Points per RANSAC hypothesis (3 define a plane).
    iterations : int, iterations
        RANSAC hypotheses tried per plane.
    ransac_sample : int, points
        Each plane is searched for on a random sample of at most this many of the remaining points.
    min_inliers : int, points
        The search stops at the first plane with fewer inliers (among all remaining points).
    max_planes : int, planes
        And after this many planes per storey.
    max_normal_z : float
        A plane is vertical, a wall face, if its unit normal's ``|n_z|`` is at most this.
    snap_angle_deg : float, degrees
        And if its normal is within this of one of the building's two axes; it is snapped onto it.
    normal_angle_deg : float, degrees
        A plane's inlier whose own normal is farther than this from the plane's lies on another
        surface crossing it (a perpendicular wall), and is left out of its faces.
    dbscan_eps : float, metres
        DBSCAN's neighbourhood along the plane (position along it, height) separating its faces.
    dbscan_min_samples : int, points
        DBSCAN's core-point neighbour count.
    min_instance_points : int, points
        A face has at least this many points.
    min_length : float, metres
        And is at least this long.
    min_pair_distance : float, metres
        Parallel faces closer than this across are not a wall's two sides (the thinnest wall).
    max_pair_distance : float, metres
        Nor are faces farther apart than this (the thickest wall).
    min_overlap : float, fraction in (0, 1]
        Two faces pair if they overlap along the wall by this fraction of the shorter one.
    default_thickness : float, metres
        Thickness of a wall seen on one face only.
    """

    GROUP = "baseline"

    seed: int = integer(low=0, param="seed")
    distance_threshold: float = number(low=0, low_open=True, unit="m")
    ransac_n: int = integer(low=3, unit="points")
    iterations: int = integer(low=1, unit="iterations")
    ransac_sample: int = integer(low=3, unit="points")
    min_inliers: int = integer(low=3, unit="points")
    max_planes: int = integer(low=1, unit="planes")
    max_normal_z: float = number(low=0, high=1)
    snap_angle_deg: float = number(low=0, low_open=True, high=45, unit="deg")
    normal_angle_deg: float = number(low=0, low_open=True, high=90, unit="deg")
    dbscan_eps: float = number(low=0, low_open=True, unit="m")
    dbscan_min_samples: int = integer(low=1, unit="points")
    min_instance_points: int = integer(low=1, unit="points")
    min_length: float = number(low=0, unit="m")
    min_pair_distance: float = number(low=0, unit="m")
    max_pair_distance: float = number(low=0, low_open=True, unit="m")
    min_overlap: float = number(low=0, low_open=True, high=1)
    default_thickness: float = number(low=0, low_open=True, unit="m")

    def validate(self, fail):
        if self.ransac_n > min(self.min_inliers, self.ransac_sample):
            raise fail("ransac_n", f"must be at most min_inliers ({self.min_inliers}) and ransac_sample ({self.ransac_sample})")
        if self.min_pair_distance >= self.max_pair_distance:
            raise fail("min_pair_distance", f"must be below max_pair_distance ({self.max_pair_distance} m)")


# --------------------------------------------------------------------------------------------
# Planes
# --------------------------------------------------------------------------------------------


def detect_planes(xyz: np.ndarray, *, settings: Baseline, rng: np.random.Generator) -> tuple[list[dict], int]:
    """Planes taken out of ``xyz`` one by one with open3d's RANSAC, largest first.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
        Wall points of one storey, local frame (small coordinates).
    settings : Baseline
    rng : numpy Generator
        Draws each search's sample and open3d seed.

    Returns
    -------
    planes : list of dict
        ``normal`` (unit, shape (3,)), ``offset`` (``normal @ p + offset = 0`` on the plane) and
        ``inliers`` (indices into ``xyz``, each point in one plane at most).
    n_left : int
        Points in no plane.
    """
    import open3d as o3d  # imported here: open3d takes a second to load

    xyz = np.asarray(xyz, dtype=np.float64)
    remaining = np.arange(len(xyz))
    planes = []
    while len(planes) < settings.max_planes and len(remaining) >= settings.min_inliers:
        if len(remaining) > settings.ransac_sample:
            sample = np.sort(rng.choice(remaining, settings.ransac_sample, replace=False))
        else:
            sample = remaining
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz[sample]))
        o3d.utility.random.seed(int(rng.integers(2**31 - 1)))
        model, _ = cloud.segment_plane(settings.distance_threshold, settings.ransac_n, settings.iterations)
        model = np.asarray(model, dtype=np.float64)
        norm = float(np.linalg.norm(model[:3]))
        if not norm > 0:
            break
        normal, offset = model[:3] / norm, float(model[3]) / norm
        near = np.abs(xyz[remaining] @ normal + offset) <= settings.distance_threshold
        if near.sum() < settings.min_inliers:
            break
        planes.append({"normal": normal, "offset": offset, "inliers": remaining[near]})
        remaining = remaining[~near]
    return planes, int(len(remaining))


def snap_plane(normal: np.ndarray, max_normal_z: float, snap_angle_deg: float) -> int | None:
    """The plan axis a plane's wall runs along (0: along x, 1: along y), or None if it is not a Manhattan wall face.

    ``normal`` is a unit normal in the local Manhattan frame (a wall along x has its normal
    along y); the plane is vertical if ``|n_z| <= max_normal_z``, and snapped onto the axis its
    normal is within ``snap_angle_deg`` (degrees) of.

    >>> snap_plane(np.array([0.05, -0.998, 0.03]), 0.1, 10.0), snap_plane(np.array([0.7, 0.7, 0.14]), 0.1, 10.0)
    (0, None)
    >>> snap_plane(np.array([0.64, 0.77, 0.0]), 0.1, 10.0) is None  # 50 degrees off x: not a Manhattan face
    True
    """
    if abs(normal[2]) > max_normal_z:
        return None
    angle = math.degrees(math.atan2(abs(normal[1]), abs(normal[0])))  # 0: normal along x, 90: along y
    if angle <= snap_angle_deg:
        return 1
    if angle >= 90.0 - snap_angle_deg:
        return 0
    return None


# --------------------------------------------------------------------------------------------
# Faces
# --------------------------------------------------------------------------------------------


def face_instances(xyz: np.ndarray, normals: np.ndarray, axis: int, *, settings: Baseline) -> list[dict]:
    """The faces on one snapped plane: its inliers split by DBSCAN along the plane.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
        The plane's inliers, local frame.
    normals : ndarray of shape (n, 3)
        Their unit normals, local frame, oriented toward the scanner (the sign is used only to
        tell the room side of a face seen alone); a point whose normal is farther than
        ``normal_angle_deg`` from the plane's is left out.
    axis : {0, 1}
        The wall's direction: 0 along x (the face is y = const), 1 along y.

    Returns
    -------
    list of dict
        Per face: ``axis``, ``coord`` (median coordinate across, metres), ``s0``, ``s1`` (extent
        along, metres), ``z0``, ``z1`` (extent in height), ``n_points``, ``residual`` (RMS
        distance of its points to the face), ``facing`` (+1 or -1: the side across the face its
        points' normals point to on average, 0 if they cancel).
    """
    own = np.abs(normals[:, 1 - axis]) >= math.cos(math.radians(settings.normal_angle_deg))
    xyz, normals = xyz[own], normals[own]
    if len(xyz) == 0:
        return []
    along, across = xyz[:, axis], xyz[:, 1 - axis]
    labels = dbscan(np.column_stack([along, xyz[:, 2]]), eps=settings.dbscan_eps, min_samples=settings.dbscan_min_samples)
    faces = []
    for label in np.unique(labels[labels >= 0]):
        sel = labels == label
        if sel.sum() < settings.min_instance_points:
            continue
        s0, s1 = float(along[sel].min()), float(along[sel].max())
        if s1 - s0 < settings.min_length:
            continue
        coord = float(np.median(across[sel]))
        facing = float(np.sum(normals[sel, 1 - axis]))
        faces.append({
            "axis": axis, "coord": coord, "s0": s0, "s1": s1,
            "z0": float(xyz[sel, 2].min()), "z1": float(xyz[sel, 2].max()),
            "n_points": int(sel.sum()), "residual": float(np.sqrt(np.mean((across[sel] - coord) ** 2))),
            "facing": int(np.sign(facing)),
        })
    return faces


def pair_faces(faces: list[dict], min_distance: float, max_distance: float, min_overlap: float) -> list[list[int]]:
    """Groups of faces that are one wall: each face linked to its nearest overlapping parallel face.

    Parameters
    ----------
    faces : list of dict
        ``axis``, ``coord`` (across, metres), ``s0``, ``s1`` (extent along, metres), as
        :func:`face_instances` makes them.
    min_distance, max_distance : float, metres
        A partner lies this far across at least and at most.
    min_overlap : float, fraction
        And overlaps the face along the wall by this fraction of the shorter of the two.

    Returns
    -------
    list of list of int
        Indices into ``faces``, one list per wall, in order of their first face; a face
        linked to none is a wall of its own.

    >>> f = [dict(axis=0, coord=0.0, s0=0.0, s1=4.0), dict(axis=0, coord=0.2, s0=0.1, s1=3.9),
    ...      dict(axis=0, coord=3.0, s0=0.0, s1=4.0), dict(axis=1, coord=0.1, s0=0.0, s1=4.0),
    ...      dict(axis=0, coord=0.21, s0=5.0, s1=9.0)]
    >>> pair_faces(f, 0.05, 0.6, 0.5)  # the last face is in line with the second, not beside the first
    [[0, 1], [2], [3], [4]]
    """
    n = len(faces)
    rows, cols = [], []
    for i, f in enumerate(faces):
        best = None
        for j, g in enumerate(faces):
            if j == i or g["axis"] != f["axis"]:
                continue
            gap = abs(g["coord"] - f["coord"])
            if not min_distance <= gap <= max_distance:
                continue
            overlap = min(f["s1"], g["s1"]) - max(f["s0"], g["s0"])
            shorter = min(f["s1"] - f["s0"], g["s1"] - g["s0"])
            if overlap <= 0 or overlap < min_overlap * shorter:
                continue
            key = (gap, -overlap, j)
            if best is None or key < best[0]:
                best = (key, j)
        if best is not None:
            rows.append(i)
            cols.append(best[1])
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    groups: dict[int, list[int]] = {}
    for i, label in enumerate(labels):
        groups.setdefault(int(label), []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def wall_box(faces: list[dict], *, settings: Baseline) -> dict:
    """One wall's Manhattan box from its faces (local frame): centre-line, thickness, height, base.

    Two sides (split at the largest gap across): thickness the distance between their
    point-weighted coordinates, centre-line midway. One side: ``default_thickness``, the box
    behind the face as its points' normals face the room (on the positive side if they
    cancel). The box spans the faces' extent along the wall and in height.
    """
    axis = faces[0]["axis"]
    order = sorted(faces, key=lambda f: f["coord"])
    coords = np.array([f["coord"] for f in order])
    weights = np.array([f["n_points"] for f in order], dtype=np.float64)
    gaps = np.diff(coords)
    if len(order) > 1 and gaps.max() >= settings.min_pair_distance:
        cut = int(np.argmax(gaps)) + 1
        near = float(np.average(coords[:cut], weights=weights[:cut]))
        far = float(np.average(coords[cut:], weights=weights[cut:]))
        thickness, centre, source = far - near, 0.5 * (near + far), "shared"
    else:
        face = float(np.average(coords, weights=weights))
        facing = sum(f["facing"] * f["n_points"] for f in order)
        behind = -1.0 if facing > 0 else 1.0
        thickness, source = settings.default_thickness, "params"
        centre = face + behind * thickness / 2
    s0, s1 = min(f["s0"] for f in faces), max(f["s1"] for f in faces)
    z0, z1 = min(f["z0"] for f in faces), max(f["z1"] for f in faces)
    n_points = int(weights.sum())
    residual = float(np.sqrt(np.sum(weights * np.array([f["residual"] for f in order]) ** 2) / weights.sum()))
    if axis == 0:
        start, end = [s0, centre], [s1, centre]
    else:
        start, end = [centre, s0], [centre, s1]
    return {
        "spaces": [], "exterior": None, "thickness": float(thickness), "thickness_source": source,
        "start": start, "end": end, "length": s1 - s0, "height": z1 - z0, "base": z0,
        "face_heights": None, "n_points": n_points, "residual": residual,
        "n_faces": len(faces), "axis": axis,
    }


# --------------------------------------------------------------------------------------------
# A storey, the building
# --------------------------------------------------------------------------------------------


def storey_walls(xyz: np.ndarray, normals: np.ndarray, storey, *, settings: Baseline,
                 rng: np.random.Generator) -> tuple[list[dict], dict]:
    """One storey's walls (local frame) from its wall points; and what was found on the way.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3), metres
        The storey's wall points, local Manhattan frame.
    normals : ndarray of shape (n, 3)
        Their unit normals, local frame.
    storey : int
        The storey's id, for the walls' ids.

    Returns
    -------
    walls : list of dict
        Model walls, local frame, sorted by direction, position across and along; ids
        ``b{storey}-{k}``.
    report : dict
        Counts: ``wall_points``, ``planes`` (found), ``wall_planes`` (vertical and Manhattan),
        ``points_in_no_plane``, ``faces``, ``walls``, ``walls_shared``, ``walls_one_face``.
    """
    planes, n_left = detect_planes(xyz, settings=settings, rng=rng)
    faces = []
    n_wall_planes = 0
    for plane in planes:
        axis = snap_plane(plane["normal"], settings.max_normal_z, settings.snap_angle_deg)
        if axis is None:
            continue
        n_wall_planes += 1
        idx = plane["inliers"]
        faces += face_instances(xyz[idx], normals[idx], axis, settings=settings)
    groups = pair_faces(faces, settings.min_pair_distance, settings.max_pair_distance, settings.min_overlap)
    walls = [wall_box([faces[i] for i in group], settings=settings) for group in groups]
    # by direction, then across, then along: ids that read like a plan, whatever order RANSAC found them in
    walls.sort(key=lambda w: (w["axis"], w["start"][1 - w["axis"]], w["start"][w["axis"]]))
    for k, w in enumerate(walls):
        del w["axis"]
        w["id"] = f"b{storey}-{k}"
        w["storey"] = storey
    report = {
        "wall_points": int(len(xyz)), "planes": len(planes), "wall_planes": n_wall_planes,
        "points_in_no_plane": n_left, "faces": len(faces), "walls": len(walls),
        "walls_shared": sum(w["thickness_source"] == "shared" for w in walls),
        "walls_one_face": sum(w["thickness_source"] == "params" for w in walls),
    }
    log.info("storey %s: %d wall points, %d planes (%d wall faces' planes), %d faces, %d walls (%d with both faces)",
             storey, report["wall_points"], report["planes"], n_wall_planes, len(faces), len(walls),
             report["walls_shared"])
    return walls, report


def baseline_model(points: pd.DataFrame, storeys: list[dict], name: str, *, settings: Baseline) -> BuildingModel:
    """The baseline's building model of a classified scan: every storey's walls as boxes.

    Parameters
    ----------
    points : DataFrame
        The classified point table: ``x``, ``y``, ``z`` (metres), ``nx``, ``ny``, ``nz``,
        ``class``, ``storey``; only wall points (class 2) on a storey of ``storeys`` are used.
    storeys : list of dict
        separate_levels' storey table (``id``, ``floor``, ``ceiling``; world z).
    name : str
        The dataset's name.

    Returns
    -------
    BuildingModel
        World coordinates; walls only (no spaces, slabs or openings), the frame they were
        fitted in, and per storey the counts of :func:`storey_walls` as ``fit``.

    Raises
    ------
    EmptyInputError
        If the scan has no wall points on any storey.
    """
    cls = points["class"].to_numpy()
    storey = points["storey"].to_numpy()
    ids = [int(s["id"]) for s in storeys]
    walls_mask = (cls == PointClass.WALL) & np.isin(storey, ids)
    if not walls_mask.any():
        raise EmptyInputError(f"{name}: no wall points on any of the storeys {ids}: is the scan classified (classify_points)?")
    xyz = points[["x", "y", "z"]].to_numpy(dtype=np.float64)
    normals = points[["nx", "ny", "nz"]].to_numpy(dtype=np.float64)
    frame = manhattan_frame(xyz, normals[walls_mask, :2])
    log.info("%s: building axes at %.2f degrees", name, np.rad2deg(frame.rotation))
    local = frame.to_local(xyz)
    local_normals = rotate_xy(normals, -frame.rotation)
    rng = np.random.default_rng(settings.seed)
    walls, report = [], {"storeys": {}}
    for sid in ids:
        sel = walls_mask & (storey == sid)
        if sel.sum() < settings.min_inliers:
            log.warning("%s: storey %d has %d wall points, fewer than min_inliers: no walls", name, sid, sel.sum())
            report["storeys"][sid] = {"wall_points": int(sel.sum()), "walls": 0}
            continue
        w, r = storey_walls(local[sel], local_normals[sel], sid, settings=settings, rng=rng)
        walls += w
        report["storeys"][sid] = r
    report["walls"] = len(walls)
    world_walls, _, _ = model_to_world(walls, [], [], frame)
    data = {"name": name, "frame": frame.to_dict(), "storeys": storeys, "walls": world_walls, "spaces": [],
            "slabs": [], "fit": {"method": "baseline [32]: RANSAC planes, DBSCAN faces, Manhattan boxes", **report}}
    return BuildingModel.from_dict(data, source="baseline")


__all__ = ["Baseline", "baseline_model", "detect_planes", "face_instances", "pair_faces", "snap_plane",
           "storey_walls", "wall_box"]
