"""Level separation of multi-storey scans (section 3.2, Figs. 6-7).

The paper's method, step by step:

1. normals and verticality (``1 - |n_z|``) of every point in a sphere of ``radius``;
2. horizontal candidates: points with verticality below ``max_verticality``;
3. connected components of the candidates (linking distance ``segment_distance``); the
   components of at least ``min_segment_points`` points are the major horizontal segments
   (floors and ceilings; desks and shelves are far smaller), each summarised by its median z.
   Two candidates are linked only if they are also within ``segment_step`` in height (an
   ellipsoid, ``segment_distance`` across and ``segment_step`` high): with a plain sphere, a
   handful of mixed-pixel returns in a 0.3 m slab gap chains a ceiling to the floor above
   into one "segment" half-way between them; on a real surface neighbours 5 cm apart differ
   in height by the scanner's noise, far below the 5 cm default;
4. each segment is a floor or a ceiling depending on which way its normals point once they
   are oriented toward a viewpoint inside the building. The paper puts viewpoints midway
   between consecutive segments; which of the two midpoints, above or below a segment, is
   inside a room is decided here from the scan itself: a room has walls (and furniture)
   standing on its floor and hanging from its ceiling, while a slab has nothing inside it.
   So the non-horizontal points within ``segment_distance`` of a segment (further than half
   that from it in height, which leaves out the segment's own noisy edge) vote: more of them
   above means the room is above, the normals point up, and the segment is a floor. A
   segment with no such points (a lone plane) falls back to the paper's single-room rule,
   the viewpoint at the centre of the scan: below the centre it is a floor;
5. storeys are consecutive runs of floors followed by ceilings along z (a storey may have
   several floor segments, e.g. a raised area, and several ceiling segments, e.g. rooms of
   different heights); each storey's floor and ceiling elevations are those of its dominant
   (largest) floor and ceiling segments, so a small raised area does not move them. A run
   that reaches less than ``min_storey_height`` above its floor (its highest ceiling, or its
   highest point where it has none) is no storey a person stands in: its segments join the
   storey below as ceilings. The votes of step 4 can call a ceiling a floor where a taller
   room's walls rise beside a lower ceiling and few walls below it were seen (a cropped or
   mobile scan); the storey it would open is then a few centimetres high;
6. every point gets the storey whose z range (lowest floor segment to highest ceiling
   segment) holds it; points between storeys (in a slab, or above a ceiling in a plenum)
   go to the nearer of the two.

A storey without a detected ceiling (an open roof, a partial scan) gets the highest z of its
points as ceiling; one without a floor the lowest; both cases are logged as warnings and
listed in the report.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from orthobim.errors import EmptyInputError, SchemaError
from orthobim.features import local_geometry
from orthobim.preprocess import connected_components
from orthobim.schema import XYZ
from orthobim.settings import Settings, integer, number

log = logging.getLogger("orthobim.levels")


@dataclass(frozen=True)
class SeparateLevels(Settings):
    """Settings of the ``separate_levels`` stage (params group ``separate_levels``).

    Parameters
    ----------
    radius : float, metres
        Neighbourhood for normals and verticality (Table 14 (3); 0.25 m).
    max_verticality : float, in (0, 1]
        Horizontal candidates have ``1 - |n_z|`` below this (0.1 accepts normals within about
        26 degrees of vertical).
    segment_distance : float, metres
        Linking distance of the candidates' connected components (0.25 m in the paper).
    segment_step : float, metres
        Largest height step between two linked candidates (keeps a slab's two faces apart);
        at most ``segment_distance``.
    min_segment_points : int, points
        Smallest major horizontal segment (the paper: 5,000 points).
    min_storey_height : float, metres
        Lowest storey, floor to highest ceiling: a run of segments less high above its floor
        joins the storey below.
    """

    GROUP = "separate_levels"

    radius: float = number(low=0, low_open=True, unit="m")
    max_verticality: float = number(low=0, high=1, low_open=True)
    segment_distance: float = number(low=0, low_open=True, unit="m")
    segment_step: float = number(low=0, low_open=True, unit="m")
    min_segment_points: int = integer(low=1, unit="points")
    min_storey_height: float = number(low=0, unit="m")

    def validate(self, fail):
        if self.segment_step > self.segment_distance:
            raise fail("segment_step", f"must not exceed {self.GROUP}.segment_distance ({self.segment_distance} m)")



def separate_levels(points: pd.DataFrame, *, settings: SeparateLevels) -> tuple[pd.DataFrame, dict]:
    """Split a scan into storeys from its large horizontal segments.

    Parameters
    ----------
    points : DataFrame with float64 columns x, y, z (metres)
        A noise-free scan (after :func:`orthobim.preprocess.remove_noise`); any offset.
    settings : SeparateLevels
        ``radius`` (normals and verticality, metres), ``max_verticality`` (horizontal
        candidates have ``1 - |n_z|`` below it), ``segment_distance`` and ``segment_step``
        (linking distance across and in height, metres), ``min_segment_points`` (smallest
        major segment); see :class:`SeparateLevels`.

    Returns
    -------
    points : DataFrame
        A copy of the input with an int16 ``storey`` column, ``0`` for the lowest storey.
    report : dict
        ``storeys``: list of dicts, lowest first, each with ``id``, ``floor`` and ``ceiling``
        (elevations, metres, in the table's frame), ``viewpoint`` (``[x, y, z]``, metres: the
        storey's mean x, y at mid-height, toward which normals are oriented later),
        ``n_points``, ``bottom`` and ``top`` (z of its lowest floor and highest ceiling
        segment, metres, null where missing), ``floor_segments`` and ``ceiling_segments``
        (segment ids). ``segments``: every major horizontal segment with ``id``, ``kind``
        (``"floor"`` or ``"ceiling"``), ``z`` (median, metres), ``z_low`` / ``z_high`` (1st
        and 99th percentiles), ``n_points``, ``above`` / ``below`` (the wall-point votes),
        ``decided_by`` (``"walls"``, ``"centre"`` or ``"storey_height"``) and ``storey``. ``warnings``: list of
        str. Also ``n_points`` and ``n_candidates``.

    Raises
    ------
    EmptyInputError
        If ``points`` is empty.
    """
    radius, max_verticality = settings.radius, settings.max_verticality
    segment_distance, segment_step = settings.segment_distance, settings.segment_step
    min_segment_points = settings.min_segment_points
    if len(points) == 0:
        raise EmptyInputError("separate_levels: the point table has no points; check the remove_noise stage")
    missing = [c for c in XYZ if c not in points.columns]
    if missing:
        raise SchemaError(f"separate_levels: the point table has no column {', '.join(missing)}")

    xyz = np.column_stack([points[c].to_numpy(dtype=np.float64) for c in XYZ])
    if not np.isfinite(xyz).all():
        raise SchemaError("separate_levels: some points have NaN or infinite coordinates")
    centre = xyz.mean(axis=0)
    rel = xyz - centre
    z = rel[:, 2]

    geometry = local_geometry(rel, radius)
    verticality = 1.0 - np.abs(geometry.normals[:, 2])
    horizontal = geometry.valid & (verticality < max_verticality)
    structure = geometry.valid & ~horizontal  # walls, furniture sides: the votes
    candidates = np.flatnonzero(horizontal)
    log.info("separate_levels: %d of %d points are horizontal candidates", len(candidates), len(points))

    segments, seg_of = _major_segments(rel, candidates, segment_distance, segment_step, min_segment_points)
    z_centre = 0.5 * (z.min() + z.max())
    _classify(segments, seg_of, rel, candidates, np.flatnonzero(structure), segment_distance, z_centre)

    warnings: list[str] = []
    groups = _merge_low_storeys(_group_storeys(segments), z, settings.min_storey_height, warnings)
    storey, table = _assign(groups, segments, rel, centre, warnings)

    out = points.copy()
    out["storey"] = storey.astype(np.int16)
    for w in warnings:
        log.warning("separate_levels: %s", w)
    report = {
        "n_points": int(len(points)),
        "n_candidates": int(len(candidates)),
        "storeys": table,
        "segments": [
            {
                "id": s["id"],
                "kind": s["kind"],
                "z": s["z"] + centre[2],
                "z_low": s["z_low"] + centre[2],
                "z_high": s["z_high"] + centre[2],
                "n_points": s["n_points"],
                "above": s["above"],
                "below": s["below"],
                "decided_by": s["decided_by"],
                "storey": s["storey"],
            }
            for s in segments
        ],
        "warnings": warnings,
    }
    return out, report


def _major_segments(rel, candidates, segment_distance, segment_step, min_points) -> tuple[list[dict], np.ndarray]:
    """Connected components of the candidates with at least ``min_points`` points, lowest first.

    Returns the segments and, for every candidate, the index of its segment or -1.
    """
    seg_of = np.full(len(candidates), -1, dtype=np.int64)
    if len(candidates) == 0:
        return [], seg_of
    # Stretching z by distance / step turns the ellipsoid into a sphere of radius distance.
    stretched = rel[candidates] * np.array([1.0, 1.0, segment_distance / segment_step])
    labels = connected_components(stretched, segment_distance)
    del stretched
    sizes = np.bincount(labels)
    big = np.flatnonzero(sizes >= min_points)
    by_label = np.argsort(labels, kind="stable")
    first = np.concatenate([[0], np.cumsum(sizes)])
    segments = []
    for label in big:
        members = by_label[first[label] : first[label + 1]]
        zs = rel[candidates[members], 2]
        low, median, high = np.percentile(zs, [1, 50, 99])
        segments.append({"label": int(label), "members": members, "z": float(median),
                         "z_low": float(low), "z_high": float(high), "n_points": int(len(members))})
    segments.sort(key=lambda s: s["z"])
    for i, s in enumerate(segments):
        s["id"] = i
        seg_of[s["members"]] = i
    return segments, seg_of


def _classify(segments, seg_of, rel, candidates, structure, segment_distance, z_centre) -> None:
    """Label every segment floor or ceiling from the non-horizontal points next to it."""
    if not segments:
        return
    in_segment = candidates[seg_of >= 0]
    tree = cKDTree(rel[in_segment])
    # Only points whose height is near some segment can vote.
    z = rel[structure, 2]
    near = np.zeros(len(structure), dtype=bool)
    for s in segments:
        near |= (z >= s["z_low"] - segment_distance) & (z <= s["z_high"] + segment_distance)
    voters = structure[near]
    above = np.zeros(len(segments), dtype=np.int64)
    below = np.zeros(len(segments), dtype=np.int64)
    if len(voters):
        dist, nearest = tree.query(rel[voters], k=1, distance_upper_bound=segment_distance, workers=2)
        found = np.isfinite(dist)
        seg = seg_of[seg_of >= 0][nearest[found]]
        dz = rel[voters[found], 2] - rel[in_segment[nearest[found]], 2]
        # a point level with the segment is its own rough edge, not a wall standing on it
        margin = 0.5 * segment_distance
        above = np.bincount(seg[dz > margin], minlength=len(segments))
        below = np.bincount(seg[dz < -margin], minlength=len(segments))
    for i, s in enumerate(segments):
        s["above"], s["below"] = int(above[i]), int(below[i])
        if above[i] != below[i]:
            s["kind"] = "floor" if above[i] > below[i] else "ceiling"
            s["decided_by"] = "walls"
        else:
            s["kind"] = "floor" if s["z"] < z_centre else "ceiling"
            s["decided_by"] = "centre"


def _group_storeys(segments) -> list[dict]:
    """Runs of floors followed by ceilings along z; a floor after a ceiling opens a storey."""
    groups: list[dict] = []
    for s in segments:  # lowest first
        if s["kind"] == "floor" and (not groups or groups[-1]["ceilings"]):
            groups.append({"floors": [], "ceilings": []})
        elif not groups:
            groups.append({"floors": [], "ceilings": []})
        groups[-1]["floors" if s["kind"] == "floor" else "ceilings"].append(s)
    if not groups:
        groups.append({"floors": [], "ceilings": []})
    return groups


def _merge_low_storeys(groups: list[dict], z: np.ndarray, min_height: float, warnings: list[str]) -> list[dict]:
    """Join each run less than ``min_height`` high above its floor to the run below, as ceilings."""
    merged: list[dict] = []
    for i, g in enumerate(groups):
        if merged and g["floors"]:
            floor = max(g["floors"], key=lambda s: s["n_points"])["z"]
            upper = min(s["z"] for s in groups[i + 1]["floors"]) if i + 1 < len(groups) else np.inf
            reach = max(s["z"] for s in g["ceilings"]) if g["ceilings"] else float(z[(z >= floor) & (z < upper)].max())
            if reach - floor < min_height:
                for s in g["floors"]:
                    s["kind"], s["decided_by"] = "ceiling", "storey_height"
                merged[-1]["ceilings"].extend(sorted(g["floors"] + g["ceilings"], key=lambda s: s["z"]))
                warnings.append(
                    f"a storey reaching {reach - floor:.2f} m above its floor is lower than "
                    f"separate_levels.min_storey_height ({min_height} m): its segments are taken as ceilings "
                    "of the storey below"
                )
                continue
        merged.append(g)
    return merged


def _assign(groups, segments, rel, centre, warnings) -> tuple[np.ndarray, list[dict]]:
    """Storey of every point, and the storey table in the table's frame."""
    z = rel[:, 2]
    # A storey after the first always has a floor and one before the last always has a
    # ceiling (that is how the runs are cut), so every boundary below is finite.
    boundaries = [
        0.5 * (max(s["z"] for s in lower["ceilings"]) + min(s["z"] for s in upper["floors"]))
        for lower, upper in zip(groups[:-1], groups[1:])
    ]
    storey = np.searchsorted(np.asarray(boundaries), z, side="right")
    for i, g in enumerate(groups):
        for s in g["floors"] + g["ceilings"]:
            s["storey"] = i
    table = []
    for i, g in enumerate(groups):
        mine = storey == i
        n = int(mine.sum())
        zs = z[mine]
        if g["floors"]:
            floor = max(g["floors"], key=lambda s: s["n_points"])["z"]
        else:
            floor = float(zs.min()) if n else float(z.min())
            warnings.append(
                f"storey {i}: no floor segment of at least the minimum size was found; using the lowest "
                f"point, z = {floor + centre[2]:.3f} m (lower separate_levels.min_segment_points if the floor "
                "was scanned)"
            )
        if g["ceilings"]:
            ceiling = max(g["ceilings"], key=lambda s: s["n_points"])["z"]
        else:
            ceiling = float(zs.max()) if n else float(z.max())
            warnings.append(
                f"storey {i}: no ceiling segment of at least the minimum size was found; using the highest "
                f"point, z = {ceiling + centre[2]:.3f} m (lower separate_levels.min_segment_points if the "
                "ceiling was scanned)"
            )
        xy = rel[mine, :2].mean(axis=0) if n else np.zeros(2)
        viewpoint = [float(xy[0] + centre[0]), float(xy[1] + centre[1]), float(0.5 * (floor + ceiling) + centre[2])]
        table.append(
            {
                "id": i,
                "floor": float(floor + centre[2]),
                "ceiling": float(ceiling + centre[2]),
                "viewpoint": viewpoint,
                "n_points": n,
                "bottom": float(min(s["z"] for s in g["floors"]) + centre[2]) if g["floors"] else None,
                "top": float(max(s["z"] for s in g["ceilings"]) + centre[2]) if g["ceilings"] else None,
                "floor_segments": [s["id"] for s in g["floors"]],
                "ceiling_segments": [s["id"] for s in g["ceilings"]],
            }
        )
    return storey, table
