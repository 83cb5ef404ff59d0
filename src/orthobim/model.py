"""The building model's file forms: plans and models to and from JSON and GeoJSON.

Geometry is built in the local Manhattan frame (:class:`orthobim.frame.Frame`) and written in
the scan's own coordinates, so a plan or model opens in QGIS or a BIM tool where the scan is.
A plan's GeoJSON also carries, as a foreign member ``orthobim``, its parametric form in the
local frame (lines, walls referring to lines, centre-line polygons), which the next stage reads
back exactly.

GeoJSON properties of features, by ``kind``:

- ``space``: ``space``, ``storey``, ``floor``, ``ceiling`` (z, metres), ``area`` (m²);
- ``wall``: ``wall``, ``storey``, ``spaces`` [negative side, positive side; -1 outside],
  ``exterior``, ``thickness``, ``height``, ``base`` (metres);
- ``junction``: ``storey``, ``walls``, ``degree``.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from orthobim.floorplan import Plan
from orthobim.frame import Frame


def _ring_world(frame: Frame, ring) -> list[list[float]]:
    pts = frame.to_world(np.asarray(ring, dtype=np.float64)[:, :2])
    out = [list(map(float, p)) for p in pts]
    return out + [out[0]] if out and out[0] != out[-1] else out


def plan_to_dict(plan: Plan) -> dict:
    """A plan's parametric form (local frame) as JSON-able data."""
    return {
        "storey": plan.storey,
        "lines": plan.lines,
        "walls": plan.walls,
        "polygons": {str(s): [list(map(float, c)) for c in p.exterior.coords[:-1]] for s, p in plan.polygons.items()},
    }


def plan_from_dict(data: dict) -> Plan:
    return Plan(
        storey=int(data["storey"]),
        lines=[dict(x) for x in data["lines"]],
        walls=[dict(w) for w in data["walls"]],
        polygons={int(s): Polygon(r) for s, r in data["polygons"].items()},
    )


def plans_to_geojson(plans: list[Plan], frame: Frame, spaces_info: dict[int, dict]) -> dict:
    """The parametric floor plan as GeoJSON in world coordinates, with its local form attached."""
    features = []
    for plan in plans:
        for s, poly in sorted(plan.polygons.items()):
            info = spaces_info.get(s, {})
            features.append({
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [_ring_world(frame, poly.exterior.coords[:-1])]},
                "properties": {"kind": "space", "space": int(s), "storey": plan.storey, "area": float(poly.area),
                               "floor": info.get("floor"), "ceiling": info.get("ceiling")},
            })
        for w in plan.walls:
            a, b = plan.wall_segment(w)
            ends = frame.to_world(np.vstack([a, b]))
            features.append({
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [list(map(float, p)) for p in ends]},
                "properties": {"kind": "wall", "wall": w["id"], "storey": plan.storey, "spaces": w["spaces"],
                               "exterior": w["exterior"], "thickness": w["thickness"]},
            })
        for j in plan.junctions():
            xy = frame.to_world(np.asarray([j["xy"]]))[0]
            features.append({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [float(xy[0]), float(xy[1])]},
                "properties": {"kind": "junction", "storey": plan.storey, "walls": j["walls"], "degree": j["degree"]},
            })
    return {
        "type": "FeatureCollection",
        "features": features,
        "orthobim": {"frame": frame.to_dict(), "plans": [plan_to_dict(p) for p in plans]},
    }


def plans_from_geojson(data: dict) -> tuple[Frame, list[Plan]]:
    """Read back :func:`plans_to_geojson`'s parametric form."""
    meta = data["orthobim"]
    return Frame.from_dict(meta["frame"]), [plan_from_dict(p) for p in meta["plans"]]


def model_to_world(walls, spaces, slabs, frame: Frame) -> tuple[list, list, list]:
    """Local-frame walls, spaces and slabs (from :func:`orthobim.fitting.assemble_storey`) in world coordinates."""
    z0 = frame.origin[2]
    out_walls = []
    for w in walls:
        ends = frame.to_world(np.asarray([w["start"], w["end"]]))
        out_walls.append({**w, "start": ends[0].tolist(), "end": ends[1].tolist(), "base": w["base"] + z0})
    out_spaces = []
    for s in spaces:
        out_spaces.append({
            **s,
            "polygon": _ring_world(frame, s["polygon"])[:-1],
            "centreline_polygon": _ring_world(frame, s["centreline_polygon"])[:-1],
            "floor": s["floor"] + z0,
            "ceiling": s["ceiling"] + z0,
        })
    out_slabs = []
    for sl in slabs:
        out_slabs.append({
            **sl,
            "polygon": _ring_world(frame, sl["polygon"])[:-1],
            "top": None if sl["top"] is None else sl["top"] + z0,
            "bottom": None if sl["bottom"] is None else sl["bottom"] + z0,
        })
    return out_walls, out_spaces, out_slabs


def model_to_geojson(model: dict) -> dict:
    """A model's walls (centre-lines) and spaces (interior polygons) as GeoJSON features."""
    features = []
    for s in model["spaces"]:
        ring = [list(p) for p in s["polygon"]] + [list(s["polygon"][0])]
        features.append({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {"kind": "space", "space": s["id"], "storey": s["storey"], "floor": s["floor"],
                           "ceiling": s["ceiling"], "area": s.get("area")},
        })
    for w in model["walls"]:
        features.append({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [list(w["start"]), list(w["end"])]},
            "properties": {"kind": "wall", "wall": w["id"], "storey": w["storey"], "spaces": w["spaces"],
                           "exterior": w["exterior"], "thickness": w["thickness"], "height": w["height"],
                           "base": w["base"]},
        })
    return {"type": "FeatureCollection", "features": features}


def footprints_to_geojson(footprints: dict[int, dict], frame: Frame) -> dict:
    """Space footprints as GeoJSON (world), with their local form attached for the next stage."""
    features = [
        {
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [_ring_world(frame, f["polygon"].exterior.coords[:-1])]},
            "properties": {"kind": "space", "space": int(s), "storey": f["storey"], "area": float(f["polygon"].area),
                           "n_points": f["n_points"]},
        }
        for s, f in sorted(footprints.items())
    ]
    local = {
        str(s): {"storey": f["storey"], "n_points": f["n_points"], "pinned": [bool(v) for v in f.get("pinned", (False, False))],
                 "polygon": [list(map(float, c)) for c in f["polygon"].exterior.coords[:-1]]}
        for s, f in sorted(footprints.items())
    }
    return {"type": "FeatureCollection", "features": features, "orthobim": {"frame": frame.to_dict(), "footprints": local}}


def footprints_from_geojson(data: dict) -> tuple[Frame, dict[int, dict]]:
    meta = data["orthobim"]
    return Frame.from_dict(meta["frame"]), {
        int(s): {"storey": f["storey"], "n_points": f["n_points"], "pinned": list(f.get("pinned", (False, False))),
                 "polygon": Polygon(f["polygon"])}
        for s, f in meta["footprints"].items()
    }
