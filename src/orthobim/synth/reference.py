"""The reference model (ground truth for evaluation), the final transform, and GeoJSON.

The simulator works in the building's local frame and turns everything into the scan's final
frame only here, in float64: a rotation about the z axis by ``rotation`` degrees
(counter-clockwise, about the local origin) and then a shift by ``offset``. Georeferenced
offsets (say 690000, 5335000) are never held in float32, so a rotated and offset scene is
exactly the plain one, transformed.

The reference model is a JSON-able dict in the final frame. Lengths in metres; ``z`` values
(``elevation``, ``floor``, ``ceiling``, ``base``, ``top``, ``bottom``) are absolute heights,
``height``, ``sill`` and ``face_heights`` are relative to their element's base. Polygons are
lists of ``[x, y]`` vertices, counter-clockwise, the first vertex not repeated at the end.

``storeys``
    ``{id, elevation, height, ceiling}``: floor-top height, floor-to-floor height, and the
    height of the storey's highest ceiling.
``spaces``
    ``{id, storey, kind, polygon, centreline_polygon, floor, ceiling, area}``: ``kind`` is
    ``room`` or ``corridor``; ``polygon`` is the interior (free floor between wall faces),
    ``centreline_polygon`` the polygon of the wall centre-lines around it; ``area`` in m²
    of the interior.
``walls``
    ``{id, storey, start, end, thickness, height, base, spaces, exterior, face_heights,
    footprint}``: centre-line ``start`` to ``end`` with space ``spaces[0]`` on its left and
    ``spaces[1]`` on its right (-1 outside); ``face_heights`` are the ceiling heights on the two
    sides; ``footprint`` is the wall solid in plan, which at an L corner runs past the
    centre-line's end by half the other wall's thickness. A glass partition also has
    ``glass: true`` (the key is left out of other walls).
``columns``
    ``{id, storey, space, centre, size, base, height, footprint}``: free-standing box columns
    (``size`` along the local x and y before the rotation), present only when the building has
    any; they are not walls, and a space's ``polygon`` does not cut them out.
``openings``
    ``{wall, storey, kind, centre, width, height, sill}``: every hole through a wall, ``kind``
    ``door`` (sill 0; in an exterior wall, an entrance) or ``window``; ``centre`` is the middle
    of its width on the wall's centre-line. Openings do not split their walls: a wall is one
    element with holes, as in IFC.
``slabs``
    ``{storey, kind, space, polygon, top, bottom}``: ``floor`` slabs (space null) under every
    storey, ``ceiling`` boards of each space, and the roof (``ceiling``, space null).
``stations``
    ``[[x, y, z], ...]``: the scanner positions; for a mobile scan, its positions along the
    path in order, ``mobile_spacing`` apart.
``transform``
    ``{rotation, offset}``: what was applied to go from the local frame to this one.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Polygon

from orthobim.frame import rotate_xy
from orthobim.synth.layout import Layout
from orthobim.synth.params import BuildingParams


def transform_points(xyz: np.ndarray, rotation: float, offset) -> np.ndarray:
    """Rotate about z by ``rotation`` degrees (counter-clockwise), then add ``offset``.

    Parameters
    ----------
    xyz : ndarray of shape (n, 3) or (n, 2), metres
    rotation : float, degrees
    offset : sequence of 3 floats, metres

    Returns
    -------
    ndarray of the same shape, float64

    Examples
    --------
    >>> transform_points(np.array([[1.0, 0.0, 0.0]]), 90.0, (10.0, 0.0, 1.0)).round(12)
    array([[10.,  1.,  1.]])
    """
    out = rotate_xy(xyz, math.radians(rotation))
    out[:, 0] += float(offset[0])
    out[:, 1] += float(offset[1])
    if out.shape[1] == 3:
        out[:, 2] += float(offset[2])
    return out


def _xy(points, rotation, offset) -> list[list[float]]:
    return transform_points(np.asarray(points, dtype=np.float64).reshape(-1, 2), rotation, offset).tolist()


def _ring(polygon: Polygon, rotation, offset) -> list[list[float]]:
    return _xy(np.asarray(polygon.exterior.coords)[:-1], rotation, offset)


def build_reference(plan: Layout, stations, building: BuildingParams) -> dict:
    """The reference model of ``plan`` in the final frame (see the module docstring)."""
    rot, off = building.rotation, building.offset
    dz = float(off[2])
    storeys = {s.index: s for s in plan.storeys}
    ref = {
        "building": {"seed": building.seed, "size": list(plan.size), "storeys": len(plan.storeys),
                     "exterior_thickness": plan.exterior_thickness},
        "transform": {"rotation": float(rot), "offset": [float(v) for v in off]},
        "storeys": [
            {"id": s.index, "elevation": s.elevation + dz, "height": s.height,
             "ceiling": s.elevation + s.ceiling_height + dz}
            for s in plan.storeys
        ],
        "spaces": [
            {"id": s.id, "storey": s.storey, "kind": s.kind, "polygon": _ring(s.interior, rot, off),
             "centreline_polygon": _ring(s.centreline, rot, off), "floor": storeys[s.storey].elevation + dz,
             "ceiling": storeys[s.storey].elevation + s.ceiling_height + dz, "area": round(float(s.interior.area), 6)}
            for s in plan.spaces
        ],
        "walls": [
            {"id": w.id, "storey": w.storey, "start": _xy(w.start, rot, off)[0], "end": _xy(w.end, rot, off)[0],
             "thickness": w.thickness, "height": w.height, "base": w.base + dz, "spaces": list(w.spaces),
             "exterior": w.exterior, "face_heights": list(w.face_heights),
             "footprint": _ring(w.footprint(), rot, off), **({"glass": True} if w.glass else {})}
            for w in plan.walls
        ],
        "openings": [
            {"wall": o.wall, "storey": o.storey, "kind": o.kind, "centre": _xy(o.centre, rot, off)[0],
             "width": o.width, "height": o.height, "sill": o.sill}
            for o in plan.openings
        ],
        "slabs": [
            {"storey": s.storey, "kind": s.kind, "space": s.space, "polygon": _ring(s.polygon, rot, off),
             "top": s.top + dz, "bottom": s.bottom + dz}
            for s in plan.slabs
        ],
        "stations": transform_points(np.array([s.xyz for s in stations], dtype=np.float64).reshape(-1, 3),
                                     rot, off).tolist(),
    }
    if plan.columns:
        ref["columns"] = [
            {"id": c.id, "storey": c.storey, "space": c.space, "centre": _xy(c.centre, rot, off)[0],
             "size": list(c.size), "base": c.base + dz, "height": c.height,
             "footprint": _ring(c.footprint(), rot, off)}
            for c in plan.columns
        ]
    return ref


def reference_geojson(reference: dict) -> dict:
    """The reference's walls (centre-line LineStrings) and spaces (interior Polygons) as GeoJSON.

    Every feature's properties carry ``feature`` (``"wall"`` or ``"space"``) and the
    reference's fields for it, so QGIS or shapely can filter and style by them.

    Parameters
    ----------
    reference : dict
        As returned in :attr:`orthobim.synth.Scene.reference`.

    Returns
    -------
    dict
        A GeoJSON FeatureCollection, coordinates in the reference's (final) frame.
    """
    features = []
    for w in reference["walls"]:
        props = {"feature": "wall", **{k: v for k, v in w.items() if k not in ("start", "end", "footprint")}}
        features.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": [w["start"], w["end"]]},
                         "properties": props})
    for s in reference["spaces"]:
        ring = list(s["polygon"]) + [s["polygon"][0]]
        props = {"feature": "space", **{k: v for k, v in s.items() if k not in ("polygon", "centreline_polygon")}}
        features.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]},
                         "properties": props})
    return {"type": "FeatureCollection", "features": features}
