"""The fitted building model as IFC4: a semantic, parametric LOD 200 model (paper section 3.4).

:func:`write_ifc` turns the building model written by ``fit_model`` (a
:class:`orthobim.model.BuildingModel`: storeys, walls, spaces, slabs, openings and the frame it was
fitted in; see :func:`check_model`) into an IFC4 file built with ``ifcopenshell.api``;
:func:`validate_ifc` checks a file against the schema, EXPRESS rules included, and
:func:`check_ids` against the project's IDS (``ids/orthobim_model.ids``: what every model
promises), with ifctester.

What is written, and why
------------------------
* **Spatial structure.** One IfcProject (metres, square and cubic metres, radians), one IfcSite,
  one IfcBuilding, one IfcBuildingStorey per storey, aggregated in that order. A storey's
  ``Elevation`` is its floor-top z relative to the building's 0.00 (see georeferencing below);
  the scan-frame value is kept in the ``Orthobim_Storey`` pset.
* **Walls** are IfcWall, of predefined type STANDARD (IFC4's "extruded vertically with a constant
  thickness along the wall path", exactly the paper's wall box). Each has an ``Axis``
  representation (its centre-line from (0, 0) to (length, 0) in the wall's own frame) and a
  ``Body``: an IfcRectangleProfileDef of length x thickness centred on the axis, extruded by the
  wall's height (SweptSolid). The wall's placement is its start point at its base, x along the
  wall. Openings become IfcOpeningElement voids (IfcRelVoidsElement), boxes thicker than the
  wall by ``opening_overcut`` on each side, so that every viewer's boolean cuts clean through.
* **Layers and types.** Every wall is an occurrence of an IfcWallType (STANDARD) named after its
  thickness, "Wall 150 mm", declared in the project and holding an IfcMaterialLayerSet of the
  same name: one IfcMaterialLayer of that thickness, of the one material "Unknown" (a scan
  measures thicknesses, not materials). The type's thickness is the fitted one rounded to
  ``type_step`` (1 cm), and the wall is written at it (its Body, its boundaries, its openings'
  boxes), so that a floor's walls fall into the few types a modeller edits them by, not one
  type per fitted tenth of a millimetre (the demo building's 70 walls had 48); the fitted
  thickness stays in the wall's ``Orthobim_Fit`` set. ``type_step: 0`` writes each wall at its
  fitted thickness, walls of equal thickness to the micrometre sharing a type.
  Each wall has its own IfcMaterialLayerSetUsage (occurrence data in IFC4): LayerSetDirection
  AXIS2, DirectionSense POSITIVE, OffsetFromReferenceLine = -thickness/2, so the layers run from
  -t/2 to +t/2 across the axis, exactly the Body's rectangle: the axis is the centre-line, as
  Bonsai's "centre" reference line has it. Floor slabs and the roof likewise, as IfcSlabType
  FLOOR or ROOF ("Floor 250 mm"), with AXIS3, POSITIVE, offset 0 (the layers rise from the
  slab's extrusion base). The predefined type is the type's (ifcopenshell leaves it off a typed
  occurrence, as IFC4 asks). Ceilings (coverings) get no layers: their thickness is not seen.
* **Doors and windows.** Every opening is filled (IfcRelFillsElement) by an IfcDoor (DOOR) or
  IfcWindow (WINDOW), by the opening's ``kind`` (the model calls an opening whose sill is at the
  wall's base a door), with OverallWidth and OverallHeight, contained in the wall's storey,
  placed relative to the opening (its origin at the opening's lower left, x along the wall), its
  Body a box of the opening's width and height and ``filling_depth`` thick in the middle of the
  wall; Pset_DoorCommon / Pset_WindowCommon.IsExternal (the wall's) and Qto_DoorBaseQuantities /
  Qto_WindowBaseQuantities (Width, Height, Area). Its GlobalId comes from its wall and its
  number along the wall, as its opening's does.
* **Floors** are IfcSlab FLOOR. **Ceilings** are IfcCovering CEILING, linked to the space they
  close by IfcRelCoversSpaces. A scanner sees only the underside of what is above a room, and
  ``fit_model`` gives one ceiling per space at the room's own ceiling height, below a plenum;
  that is a ceiling finish of the space (what Revit maps to Ceilings and FM room books count as
  ceiling area), not a second structural slab. Writing it as IfcSlab would double the floor slab
  of the storey above in every quantity take-off. A ceiling that belongs to no space is a slab
  over the whole storey: on the top storey the roof (IfcSlab ROOF, as the simulator's reference
  model has it), elsewhere a storey-wide IfcCovering CEILING.
* **Spaces** are IfcSpace (PredefinedType SPACE), their footprint extruded from floor to ceiling,
  aggregated to their storey; ``Name`` is the space id (the room number) and ``LongName`` reads
  "Room 3" or "Corridor 5".
* **Space boundaries.** One IfcRelSpaceBoundary1stLevel (Name "1stLevel", PHYSICAL) per side of
  a wall that faces a space: EXTERNAL when the other side is outside (space id -1), INTERNAL
  otherwise; one per door or window and each space its wall bounds (a door joins the two rooms
  of an interior wall; a window in an exterior wall bounds its room), with the wall's boundary
  of that space as ParentBoundary and overlapping it, as IFC4 has inner boundaries; and one per
  floor slab and ceiling and the space it names (NOTDEFINED: what lies beyond a
  floor or ceiling is not scanned). A storey-wide slab bounds every space of its storey it
  overlaps; a roof only those with no ceiling of their own. IFC4 makes ``ConnectionGeometry`` optional; it is written anyway, as
  an IfcCurveBoundedPlane in the space's coordinates (the wall face on the space's side, clipped
  to the space; the door's or window's rectangle on that face; the floor or ceiling face),
  normal pointing away from the space, because energy and FM tools use the surfaces and not
  only the logical link.
* **Property sets.** Pset_WallCommon.IsExternal (LoadBearing is unknown from a scan, so it is
  left out rather than guessed); ``Orthobim_Fit`` per wall with the fitted Length, Thickness,
  Height, Base, FaceHeightA/B, Residual and SupportPoints; ``Orthobim_Provenance`` per wall
  whose model records it, with ThicknessSource (how the fit found the thickness: ``shared``,
  ``reveals``, ``facade``, ``building_median``, ``assumed``, ...; see
  :data:`orthobim.model.THICKNESS_SOURCES`) and ThicknessMeasured (whether the wall's own points
  showed it, or it was assumed or taken from other walls); ``Orthobim_Space`` (with
  CeilingSource and CeilingMeasured: the ceiling's own points, or the top of the space's walls
  where no ceiling was seen) and ``Orthobim_Storey`` with scan-frame heights; and the standard
  base quantities (Qto_WallBaseQuantities, Qto_SpaceBaseQuantities, Qto_SlabBaseQuantities,
  Qto_CoveringBaseQuantities, Qto_BuildingStoreyBaseQuantities) that take-off tools read.

Georeferencing
--------------
Scans may be georeferenced (x ~ 690000, y ~ 5335000, z ~ 500 m). Many viewers convert placements
to 32-bit floats, which keep only about half a metre at 5 * 10^6 m, so no placement carries the
large numbers. Instead the file has a *local engineering frame*:

* origin east and north: those of the model's frame (:class:`orthobim.frame.Frame`, which
  ``fit_model`` writes into model.json: a whole metre near the scan's minimum); for a model
  without a frame, the minimum corner of its plan, each rounded to the nearest whole metre (so a
  model already near (0, 0) keeps the identity, and the offsets are readable);
* origin height: the lowest storey's floor-top z, rounded to the millimetre, because BIM tools
  expect the ground floor at 0.00;
* the rotation of the model's frame (radians, counter-clockwise from grid east to the local x
  axis): the Manhattan rotation ``fit_model`` built the model in, so walls are axis-aligned
  in the file;

or an ``origin`` and ``rotation`` given by the caller. Every element is placed in this frame, and the frame is
recorded as IfcMapConversion (Eastings, Northings, OrthogonalHeight, XAxisAbscissa = cos,
XAxisOrdinate = sin, Scale 1) from the 3D Model context to an IfcProjectedCRS named by
``model["crs"]`` (e.g. "EPSG:25832"), or, when the scan's CRS is unknown, by the placeholder
:data:`PLACEHOLDER_CRS`, which is deliberately not an EPSG code. IfcSite.RefElevation and
IfcBuilding.ElevationOfRefHeight are the origin height. A reader that applies the map conversion
gets the scan's coordinates back:

    E = Eastings + cos(r) x - sin(r) y,  N = Northings + sin(r) x + cos(r) y,  H = OrthogonalHeight + z


True north is not written: the scan knows grid north only.

Heights in the model are absolute z in the scan frame (storey elevation, wall base, space floor
and ceiling, slab top and bottom); a wall's height and face heights and an opening's height and
sill are measured up from the element's base, as in the simulator's reference model. Storeys may
come as separate_levels writes them (``floor`` for the elevation, no ``height``), see
:func:`storey_table`; slabs without ids get ids from storey, space and kind, see :func:`slab_ids`.

The IDS
-------
``ids/orthobim_model.ids`` (IDS 1.0) states what every model promises: every IfcWall contained in
a storey, with a layer set named "Wall ... mm", Pset_WallCommon.IsExternal and
Qto_WallBaseQuantities; every IfcSpace a Name and Qto_SpaceBaseQuantities.NetFloorArea; every
IfcSlab on a storey and layered; every IfcOpeningElement in a wall; every IfcDoor and IfcWindow
filling an opening of a wall, on a storey, with its overall width and height. IDS 1.0 cannot
say "every opening is filled" (its partOf facet points from a filling to its opening), so
:func:`check_ids` checks that one itself (:data:`FILLED_OPENINGS`). ``export_ifc`` writes the
summary to ``metrics/NAME/ids.json`` and stops when a model breaks a promise
(``export_ifc.on_ids_failure``).

Determinism
-----------
Every GlobalId is ``ifcopenshell.guid.compress(uuid5(NAMESPACE, f"{dataset}/{kind}/{id}").hex)``
(:func:`stable_guid`), relationships and property sets keyed by what they relate; the header
time stamp is fixed (:data:`FIXED_TIMESTAMP`) and no IfcOwnerHistory is written (optional in
IFC4, and it holds wall-clock times). ``ifcopenshell.api`` builds some lists from Python sets,
so those are put back in creation order before writing. The same model and dataset name give the
same bytes, so ``dvc repro`` on an unchanged tree changes nothing.
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from orthobim import __version__
from orthobim.errors import EmptyInputError, ModelError, ScanReadError
from orthobim.frame import Frame
from orthobim.io import atomic_path
from orthobim.model import BuildingModel, Opening, Slab, Space, Wall, as_model
from orthobim.ifc_render import IfcPicture
from orthobim.settings import Settings, choice, group, number


@dataclass(frozen=True)
class ExportIfc(Settings):
    """Settings of the ``export_ifc`` stage (params group ``export_ifc``).

    Parameters
    ----------
    filling_depth : float, metres
        Thickness of the box that stands for a door's or window's leaf (its Body), centred in
        the wall: the scan gives an opening's width and height, not what fills it.
    opening_overcut : float, metres
        How far an opening's box (IfcOpeningElement) reaches beyond each face of its wall, so
        that a viewer's boolean cut goes clean through it; 0 cuts flush with the faces, which
        some kernels leave as a skin.
    type_step : float, metres
        A wall is typed by its fitted thickness rounded to this, and written at that thickness
        (see the module docstring); 0 keeps each wall's fitted thickness.
    on_ids_failure : {"fail", "warn"}
        What the stage does when the IFC file breaks a specification of the project's IDS
        (``ids/orthobim_model.ids``, see :func:`check_ids`): fail (the default: a model that
        breaks its promises is not handed on), or log a warning and go on.
    picture : IfcPicture
        How the stage draws the written file (``export_ifc.picture``, see
        :mod:`orthobim.ifc_render`): camera angles, panel size, resolution.
    """

    GROUP = "export_ifc"

    filling_depth: float = number(low=0, low_open=True, unit="m")
    opening_overcut: float = number(low=0, unit="m")
    type_step: float = number(low=0, unit="m")
    on_ids_failure: str = choice("fail", "warn")
    picture: IfcPicture = group(IfcPicture, param="export_ifc.picture")


#: Namespace of every GlobalId this module writes: ``uuid5(NAMESPACE_URL, "orthobim:ifc")``, fixed
#: for good, since changing it changes every GlobalId of every model ever exported.
NAMESPACE = uuid.UUID("0fec7c25-dd52-543f-a4b4-fec6b9f444fa")

#: The header time stamp of every file: a fixed instant, so that the same model gives the same bytes.
FIXED_TIMESTAMP = "1970-01-01T00:00:00"

#: IfcProjectedCRS.Name when the model has no ``crs``: not an EPSG code, so no reader mistakes the
#: local scan frame for a real map projection.
PLACEHOLDER_CRS = "orthobim:unknown-scan-crs"

#: IfcMaterial.Name of the one material every layer is made of: a scan measures thicknesses, not
#: materials. Layer sets are named after their element and thickness ("Wall 150 mm"), never so.
UNKNOWN_MATERIAL = "Unknown"

_MIN_LENGTH = 1e-3  # metres: shorter walls and thinner elements are fitting failures, not walls


# ---------------------------------------------------------------------------------------------
# Identifiers and the local frame
# ---------------------------------------------------------------------------------------------


def stable_guid(dataset: str, kind: str, key: Any) -> str:
    """The IFC GlobalId of element ``key`` of ``kind`` in ``dataset``: a compressed UUID5.

    Examples
    --------
    >>> stable_guid("demo", "wall", "w0-3") == stable_guid("demo", "wall", "w0-3")
    True
    >>> len(stable_guid("demo", "wall", "w0-3"))
    22
    """
    import ifcopenshell.guid

    return ifcopenshell.guid.compress(uuid.uuid5(NAMESPACE, f"{dataset}/{kind}/{key}").hex)


def _plan_points(model: BuildingModel) -> np.ndarray:
    parts = [[w.start, w.end] for w in model.walls] + [x.polygon for x in model.spaces + model.slabs]
    return np.concatenate([np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in parts])


def local_frame(
    model: BuildingModel, origin: Sequence[float] | None = None, rotation: float | None = None
) -> Frame:
    """The local frame :func:`write_ifc` uses for ``model`` (see the module docstring).

    Parameters
    ----------
    model : BuildingModel
        A building model that passed :func:`check_model`.
    origin : sequence of 3 floats, optional
        Local origin (east, north, height) in scan coordinates, metres. Default: the model's
        frame's origin in plan (else the plan's minimum corner rounded to the nearest metre),
        at the lowest storey's floor (to the mm).
    rotation : float, optional
        Angle of the local x axis from the scan's x axis, counter-clockwise, radians. Default:
        the model's frame's (the Manhattan rotation the model was fitted in), else 0.

    Returns
    -------
    Frame
        ``origin`` is (Eastings, Northings, OrthogonalHeight) of the map conversion.

    Examples
    --------
    >>> from orthobim.model import BuildingModel
    >>> m = BuildingModel.from_dict({"storeys": [{"id": 0, "elevation": 500.2374, "height": 3.0}],
    ...     "walls": [{"id": "a", "storey": 0, "start": [690000.4, 5335000.6], "end": [690010.0, 5335000.6],
    ...                "thickness": 0.2, "height": 3.0}]})
    >>> local_frame(m)
    Frame(rotation=0.0, origin=(690000.0, 5335001.0, 500.237))
    """
    frame = model.frame
    if rotation is None:
        rotation = frame.rotation if frame is not None else 0.0
    if not math.isfinite(rotation):
        raise ModelError(f"rotation must be a finite angle in radians, not {rotation}")
    if origin is not None:
        values = [float(v) for v in origin]
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise ModelError(f"origin must be three finite numbers (east, north, height in metres), not {origin!r}")
        return Frame(float(rotation), (values[0], values[1], values[2]))
    height = storey_table(model)[0]["elevation"]
    if frame is not None:
        east, north = frame.origin[0], frame.origin[1]
    else:
        low = _plan_points(model).min(axis=0)
        east, north = float(round(low[0])), float(round(low[1]))
    # +0.0 turns a rounded -0.0 into 0.0, which would otherwise be written as "-0." in the file
    return Frame(float(rotation), (east + 0.0, north + 0.0, round(height, 3) + 0.0))


# ---------------------------------------------------------------------------------------------
# Checking the model: what IFC needs beyond what reading it checks
# ---------------------------------------------------------------------------------------------


def _positive(value: float | None, key: str, where: str) -> float:
    if value is None:
        raise ModelError(f"{where} has {key}=null: the building model must give it (rerun fit_model)")
    if value < _MIN_LENGTH:
        raise ModelError(f"{where} has {key}={value} m, below {_MIN_LENGTH} m: is the unit metres?")
    return value


def _polygon(ring, where: str):
    import shapely.geometry
    import shapely.validation

    if len(ring) < 3:
        raise ModelError(f"{where} has no valid polygon (need at least 3 [x, y] points in metres)")
    poly = shapely.geometry.Polygon(ring)
    if not poly.is_valid or poly.area < _MIN_LENGTH**2:
        reason = shapely.validation.explain_validity(poly) if not poly.is_valid else "zero area"
        raise ModelError(f"{where} has an invalid polygon ({reason}); fix the footprint it came from")
    return poly


def storey_table(model: BuildingModel) -> list[dict]:
    """The model's storeys as ``{id, elevation, height}``, lowest first.

    A missing ``height`` (floor to floor, metres) is the distance to the next storey's
    elevation, and for the top storey the distance up to the highest wall, slab or ceiling on it.

    Examples
    --------
    >>> from orthobim.model import BuildingModel
    >>> storey_table(BuildingModel.from_dict({"storeys": [{"id": 1, "floor": 3.5}, {"id": 0, "floor": 0.0, "ceiling": 3.0}],
    ...               "walls": [{"id": "a", "storey": 1, "start": [0, 0], "end": [1, 0], "thickness": 0.2,
    ...                          "base": 3.5, "height": 3.0}]}))
    [{'id': 0, 'elevation': 0.0, 'height': 3.5}, {'id': 1, 'elevation': 3.5, 'height': 3.0}]
    """
    rows = sorted(({"id": s.id, "elevation": s.elevation, "_row": s} for s in model.storeys), key=lambda r: r["elevation"])
    for k, r in enumerate(rows):
        s = r.pop("_row")
        if s.height is not None:
            r["height"] = _positive(s.height, "height", f"storey {r['id']}")
        elif k + 1 < len(rows):
            r["height"] = rows[k + 1]["elevation"] - r["elevation"]
        else:
            tops = [s.ceiling] if s.ceiling is not None else []
            tops += [w.base + w.height for w in model.walls if w.storey == r["id"] and w.base is not None]
            tops += [x.top for x in model.slabs if x.storey == r["id"]]
            tops += [x.ceiling for x in model.spaces if x.storey == r["id"]]
            r["height"] = max(tops, default=r["elevation"]) - r["elevation"]
        if not r["height"] >= _MIN_LENGTH:
            raise ModelError(f"storey {r['id']} has no height (nothing stands on it, or storeys share an elevation)")
    return rows


def slab_ids(model: BuildingModel) -> list:
    """Every slab's id: its own, or ``s{storey}-{space or 'all'}-{kind}`` (numbered if repeated).

    The simulator's reference model has slabs without ids; this keeps their GlobalIds stable.
    """
    ids, seen = [], {}
    for s in model.slabs:
        if s.id is not None:
            ids.append(s.id)
            continue
        base = f"s{s.storey}-{'all' if s.space is None else s.space}-{s.kind}"
        seen[base] = seen.get(base, 0) + 1
        ids.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return ids


def check_model(model: BuildingModel | Mapping, name: str = "model") -> BuildingModel:
    """Refuse a building model that cannot become a valid IFC file, saying what is wrong.

    Reading the model (:class:`orthobim.model.BuildingModel`) checks its keys, types and
    shapes; this checks what IFC needs beyond that: walls and storeys to export, references
    that resolve (:meth:`~orthobim.model.BuildingModel.check_references`), sizes of at least
    a millimetre, valid polygons, ceilings above floors and slabs with a thickness.

    Parameters
    ----------
    model : BuildingModel or mapping
        The model, or its JSON form (read and checked first).
    name : str
        What to call it in messages (its file).

    Returns
    -------
    BuildingModel

    Raises
    ------
    EmptyInputError
        If the model has no walls (or no storeys).
    ModelError
        If an element lacks a key, holds a non-finite or non-positive size, names a storey,
        space or wall the model does not have, or has an invalid polygon.
    """
    model = as_model(model, name)
    if not model.walls:
        raise EmptyInputError(
            f"{name} has no walls: fit_model found none, so there is no building to export; "
            "check that wall points survived classification and space parsing"
        )
    if not model.storeys:
        raise EmptyInputError(f"{name} has walls but no storeys: rerun separate_levels and fit_model")
    model.check_references(name)
    for space in model.spaces:
        where = f"space {space.id}"
        _polygon(space.polygon, where)
        if space.ceiling - space.floor < _MIN_LENGTH:
            raise ModelError(f"{where} has its ceiling ({space.ceiling}) not above its floor ({space.floor})")
    for wall in model.walls:
        where = f"wall {wall.id}"
        if np.hypot(wall.end[0] - wall.start[0], wall.end[1] - wall.start[1]) < _MIN_LENGTH:
            raise ModelError(f"{where} has start == end: a wall needs a length; drop it in fit_model")
        _positive(wall.thickness, "thickness", where)
        _positive(wall.height, "height", where)
        if wall.base is None:
            raise ModelError(f"{where} has no 'base': the building model is incomplete; rerun fit_model")
    for sid, slab in zip(slab_ids(model), model.slabs):
        where = f"slab {sid}"
        _polygon(slab.polygon, where)
        if slab.top - slab.bottom < _MIN_LENGTH:
            raise ModelError(f"{where} has top ({slab.top}) not above bottom ({slab.bottom}): give it a thickness")
    ids = slab_ids(model)
    if len(set(ids)) != len(ids):
        raise ModelError(f"two slabs have id {next(i for i in ids if ids.count(i) > 1)!r}: ids must be unique (they name the IFC GlobalIds)")
    storey_table(model)  # elevations and heights
    walls = {w.id: w for w in model.walls}
    for k, opening in enumerate(model.openings):
        where = f"opening #{k}"
        _positive(opening.width, "width", where)
        _positive(opening.height, "height", where)
        wall = walls[opening.wall]
        length = float(np.hypot(wall.end[0] - wall.start[0], wall.end[1] - wall.start[1]))
        if not 0.0 <= opening.position <= length:
            raise ModelError(f"{where} lies {opening.position:.2f} m along wall {opening.wall!r}, which is {length:.2f} m "
                             "long: is it assigned to the right wall?")
    return model


# ---------------------------------------------------------------------------------------------
# Building the file
# ---------------------------------------------------------------------------------------------


def _typed(f, measure: str, value: float):
    return f.create_entity(measure, float(value))


def _add_pset(f, element, name: str, values: Mapping[str, Any]) -> None:
    """A property set; values that are None are left out rather than written as unknown."""
    import ifcopenshell.api.pset

    values = {k: v for k, v in values.items() if v is not None}
    if not values:
        return
    pset = ifcopenshell.api.pset.add_pset(f, product=element, name=name)
    ifcopenshell.api.pset.edit_pset(f, pset=pset, properties=values)


def _add_qto(f, element, name: str, values: Mapping[str, float]) -> None:
    import ifcopenshell.api.pset

    qto = ifcopenshell.api.pset.add_qto(f, product=element, name=name)
    ifcopenshell.api.pset.edit_qto(f, qto=qto, properties={k: float(v) for k, v in values.items()})


def _matrix(origin, x_axis) -> np.ndarray:
    """A 4x4 placement: ``origin`` (3,), local x along the horizontal ``x_axis`` (2,), z up."""
    m = np.eye(4)
    c, s = float(x_axis[0]), float(x_axis[1])
    m[:3, 0] = (c, s, 0.0)
    m[:3, 1] = (-s, c, 0.0)
    m[:3, 3] = origin
    return m


def _ring(poly) -> list[tuple[float, float]]:
    """The exterior of ``poly`` counter-clockwise and explicitly closed, as IFC profiles want."""
    import shapely.geometry.polygon

    coords = list(shapely.geometry.polygon.orient(poly, sign=1.0).exterior.coords)
    return [(float(x), float(y)) for x, y in coords]


def _prism_representation(f, body, poly, depth: float):
    import ifcopenshell.api.geometry

    return ifcopenshell.api.geometry.add_slab_representation(f, context=body, depth=depth, polyline=_ring(poly))


def _wall_footprint(start, end, thickness):
    """The wall's plan rectangle (shapely), centre-line from ``start`` to ``end``."""
    import shapely.geometry

    d = (end - start) / np.linalg.norm(end - start)
    n = np.array([-d[1], d[0]]) * thickness / 2
    return shapely.geometry.Polygon([start + n, end + n, end - n, start - n])


def _other_walls(tree, footprints, index, storeys):
    """The union of the footprints of walls on wall ``index``'s storey that touch it, or None."""
    import shapely

    near = [int(i) for i in tree.query(footprints[index], predicate="intersects")
            if int(i) != index and storeys[int(i)] == storeys[index]]
    return shapely.union_all([footprints[i] for i in sorted(near)]) if near else None


def _wall_face(start, end, thickness, space_poly, side_hint, others):
    """The wall face a space sees, as (p0, p1, outward normal) in plan, or None.

    ``side_hint`` (+1 left, -1 right, 0 unknown) decides the side when the geometry cannot, as
    for a stub wall with the same space on both sides. ``others`` is the union of the other
    walls' footprints on the storey: where they cover the face, it bounds no space.
    """
    import shapely.geometry

    d = (end - start) / np.linalg.norm(end - start)
    left = np.array([-d[1], d[0]])
    if side_hint == 0:
        mid = (start + end) / 2
        probe = thickness / 2 + 0.05
        dl = space_poly.distance(shapely.geometry.Point(mid + probe * left))
        dr = space_poly.distance(shapely.geometry.Point(mid - probe * left))
        side = 1.0 if dl <= dr else -1.0
    else:
        side = float(side_hint)
    offset = side * thickness / 2 * left
    face = shapely.geometry.LineString([start + offset, end + offset])
    # Polygons may run to the centre-line (shared walls are replaced by their middle line), so
    # the face is clipped to the space grown by half a thickness, with square corners.
    clipped = face.intersection(space_poly.buffer(thickness / 2 + 0.02, join_style="mitre"))
    if others is not None:
        clipped = clipped.difference(others)
    pieces = [g for g in getattr(clipped, "geoms", [clipped]) if g.geom_type == "LineString" and not g.is_empty]
    if not pieces:
        return None
    longest = max(pieces, key=lambda g: g.length)  # a face split by a wall end: its main part
    if longest.length < _MIN_LENGTH:
        return None
    u = (np.asarray(longest.coords, dtype=np.float64) - start) @ d
    p0, p1 = start + offset + u.min() * d, start + offset + u.max() * d
    return p0, p1, -side * left


def _local_polygon(poly_map, frame: Frame):
    import shapely.geometry

    return shapely.geometry.Polygon(frame.to_local(np.asarray(poly_map.exterior.coords)))


def _box_representation(f, body, length: float, width: float, height: float, centre_x: float):
    """A SweptSolid box: a length x width rectangle centred at (centre_x, 0), extruded up by height."""
    import ifcopenshell.api.geometry

    profile = f.create_entity(
        "IfcRectangleProfileDef",
        ProfileType="AREA",
        Position=f.createIfcAxis2Placement2D(f.createIfcCartesianPoint((float(centre_x), 0.0))),
        XDim=float(length),
        YDim=float(width),
    )
    return ifcopenshell.api.geometry.add_profile_representation(
        f, context=body, profile=profile, depth=float(height), cardinal_point=None
    )


def _optional(f, measure: str, value):
    return None if value is None else _typed(f, measure, value)


@dataclass(frozen=True)
class _Face:
    """A wall face as a space sees it, in the space's frame: from ``p0`` (2,) along ``along`` (2,)
    for ``width`` metres, ``normal`` (2,) away from the space, from ``z0`` to ``z1`` above its floor."""

    p0: np.ndarray
    along: np.ndarray
    normal: np.ndarray
    width: float
    z0: float
    z1: float


class _Writer:
    """Builds one IFC file from one checked model; only :func:`build_ifc` makes and uses it.

    Each ``add_*`` method writes one family of elements; they run in the order of
    :func:`build_ifc`, since walls need storeys and spaces, and openings need walls.
    """

    def __init__(self, f, model: BuildingModel, dataset: str, frame: Frame, settings: ExportIfc):
        import ifcopenshell.api
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.boundary
        import ifcopenshell.api.context
        import ifcopenshell.api.feature
        import ifcopenshell.api.geometry
        import ifcopenshell.api.georeference
        import ifcopenshell.api.material
        import ifcopenshell.api.project
        import ifcopenshell.api.root
        import ifcopenshell.api.spatial
        import ifcopenshell.api.type
        import ifcopenshell.api.unit

        self.f, self.model, self.dataset, self.frame, self.settings = f, model, dataset, frame, settings
        self.height = frame.origin[2]  # the building's 0.00 in scan z
        self.api = ifcopenshell.api
        self.keyed: set[int] = set()  # step ids of entities whose GlobalId is already stable
        self.storeys: dict[Any, Any] = {}
        self.spaces: dict[Any, tuple] = {}  # id -> (IfcSpace, local polygon, model row)
        self.walls: dict[Any, tuple] = {}  # id -> (IfcWall, local start, direction, length, row)
        # (wall id, side) -> (its IfcRelSpaceBoundary1stLevel, face or None): where fillings bound the space
        self.faces: dict[tuple, tuple] = {}
        # layered element types by (class, predefined type, thickness in mm): (name, thickness, occurrences)
        self.types: dict[tuple, tuple] = {}
        # spaces with a ceiling of their own: a roof over them does not bound them directly
        self.ceiled = {x.space for x in model.slabs if x.kind == "ceiling" and x.space is not None}

    # -- helpers ---------------------------------------------------------------------------

    def guid(self, element, kind: str, key) -> None:
        element.GlobalId = stable_guid(self.dataset, kind, key)
        self.keyed.add(element.id())

    def create(self, ifc_class: str, kind: str, key, name=None, predefined_type=None):
        element = self.api.root.create_entity(self.f, ifc_class=ifc_class, name=name, predefined_type=predefined_type)
        self.guid(element, kind, key)
        return element

    def place(self, element, origin=(0.0, 0.0, 0.0), x_axis=(1.0, 0.0)) -> None:
        """Place ``element`` at local ``origin`` (3,), x along ``x_axis`` (2,), relative to its parent."""
        self.api.geometry.edit_object_placement(self.f, product=element, matrix=_matrix(origin, x_axis))

    def represent(self, element, representation) -> None:
        self.api.geometry.assign_representation(self.f, product=element, representation=representation)

    def boundary(self, space, element, key: str, internal_or_external: str, parent=None):
        rel = self.create("IfcRelSpaceBoundary1stLevel", "boundary", key, name="1stLevel")
        rel.ParentBoundary = parent
        rel.RelatingSpace = space
        rel.RelatedBuildingElement = element
        rel.PhysicalOrVirtualBoundary = "PHYSICAL"
        rel.InternalOrExternalBoundary = internal_or_external
        return rel

    def thickness(self, w: Wall) -> float:
        """The thickness ``w`` is written at: its fitted one rounded to ``type_step`` (at least one step), metres."""
        step = self.settings.type_step
        if step <= 0:
            return float(w.thickness)
        return round(max(math.floor(w.thickness / step + 0.5), 1) * step, 9)

    # -- the file, in build order ----------------------------------------------------------

    def add_project(self) -> None:
        f, api, frame, model = self.f, self.api, self.frame, self.model
        title = str(model.name or self.dataset)
        project = self.project = self.create("IfcProject", "project", "", name=title)
        units = [api.unit.add_si_unit(f, unit_type=t) for t in ("LENGTHUNIT", "AREAUNIT", "VOLUMEUNIT", "PLANEANGLEUNIT")]
        api.unit.assign_unit(f, units=units)
        model3d = api.context.add_context(f, context_type="Model")
        self.body = api.context.add_context(
            f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=model3d)
        plan = api.context.add_context(f, context_type="Plan")
        self.axis = api.context.add_context(
            f, context_type="Plan", context_identifier="Axis", target_view="GRAPH_VIEW", parent=plan)

        # add_georeferencing ties the map conversion to the 3D Model context made above
        name = str(model.crs or PLACEHOLDER_CRS)
        api.georeference.add_georeferencing(f, name=name)
        crs = {"Name": name, "MapUnit": units[0]}
        if not model.crs:
            crs["Description"] = "The scan's own frame; its CRS was not given (set the model's crs, e.g. EPSG:25832)"
        api.georeference.edit_georeferencing(f, projected_crs=crs, coordinate_operation={
            "Eastings": frame.origin[0], "Northings": frame.origin[1], "OrthogonalHeight": frame.origin[2],
            "XAxisAbscissa": math.cos(frame.rotation), "XAxisOrdinate": math.sin(frame.rotation), "Scale": 1.0,
        })

        # A scan measures a wall's faces, not what it is made of: one material stands for all.
        self.material = api.material.add_material(
            f, name=UNKNOWN_MATERIAL, description="Not known from the scan: the layer's thickness is fitted, its material is not")

        site = self.create("IfcSite", "site", "", name="Site")
        site.RefElevation = frame.origin[2]
        self.building = self.create("IfcBuilding", "building", "", name=title)
        self.building.ElevationOfRefHeight = frame.origin[2]
        api.aggregate.assign_object(f, products=[site], relating_object=project)
        api.aggregate.assign_object(f, products=[self.building], relating_object=site)
        self.place(site)
        self.place(self.building)

    def add_storey(self, s: Mapping) -> None:
        f = self.f
        storey = self.create("IfcBuildingStorey", "storey", s["id"], name=f"Storey {s['id']}")
        elevation = float(s["elevation"]) - self.height
        storey.Elevation = elevation
        self.api.aggregate.assign_object(f, products=[storey], relating_object=self.building)
        self.place(storey, (0.0, 0.0, elevation))
        _add_qto(f, storey, "Qto_BuildingStoreyBaseQuantities", {"GrossHeight": float(s["height"])})
        _add_pset(f, storey, "Orthobim_Storey", {
            "Elevation": _typed(f, "IfcLengthMeasure", s["elevation"]),
            "Height": _typed(f, "IfcPositiveLengthMeasure", s["height"]),
        })
        self.storeys[s["id"]] = storey

    def add_space(self, sp: Space) -> None:
        f = self.f
        kind = str(sp.kind or "room")
        space = self.create("IfcSpace", "space", sp.id, name=str(sp.id), predefined_type="SPACE")
        space.LongName = f"{kind.capitalize()} {sp.id}"
        self.api.aggregate.assign_object(f, products=[space], relating_object=self.storeys[sp.storey])
        poly = _local_polygon(_polygon(sp.polygon, f"space {sp.id}"), self.frame)
        floor, ceiling = sp.floor, sp.ceiling
        self.place(space, (0.0, 0.0, floor - self.height))
        self.represent(space, _prism_representation(f, self.body, poly, ceiling - floor))
        area = sp.area if sp.area is not None else poly.area
        _add_qto(f, space, "Qto_SpaceBaseQuantities", {
            "NetFloorArea": area, "GrossPerimeter": poly.length, "Height": ceiling - floor,
            "GrossVolume": poly.area * (ceiling - floor),
        })
        _add_pset(f, space, "Pset_SpaceCommon", {"IsExternal": False})
        source = sp.extra.get("ceiling_source")
        _add_pset(f, space, "Orthobim_Space", {
            "Kind": kind, "Area": _typed(f, "IfcAreaMeasure", area),
            "Floor": _typed(f, "IfcLengthMeasure", floor), "Ceiling": _typed(f, "IfcLengthMeasure", ceiling),
            # where the ceiling's height came from: its own points, or (not measured) its walls' top
            **({"CeilingSource": str(source), "CeilingMeasured": source == "ceiling"} if source else {}),
        })
        self.spaces[sp.id] = (space, poly, sp)

    def add_walls(self) -> None:
        import shapely

        rows = self.model.walls
        ends = [self.frame.to_local(np.asarray([w.start, w.end], dtype=np.float64)) for w in rows]
        footprints = [_wall_footprint(a, b, self.thickness(w)) for (a, b), w in zip(ends, rows)]
        tree = shapely.STRtree(footprints)
        storeys = [w.storey for w in rows]
        for index, (w, (start, end)) in enumerate(zip(rows, ends)):
            wall = self.add_wall(w, start, end)
            others = _other_walls(tree, footprints, index, storeys)
            sides = (list(w.spaces) + [-1, -1])[:2]
            for side, sid in enumerate(sides):
                if sid != -1:
                    self.add_wall_boundary(wall, w, start, end, side, sides, others)

    def add_wall(self, w: Wall, start, end):
        f = self.f
        length = float(np.linalg.norm(end - start))
        direction = (end - start) / length
        thickness, height, base = self.thickness(w), w.height, w.base
        wall = self.create("IfcWall", "wall", w.id, name=str(w.id), predefined_type="STANDARD")
        wall.Tag = str(w.id)
        self.layered(wall, "IfcWallType", "STANDARD", "Wall", thickness)
        self.api.spatial.assign_container(f, products=[wall], relating_structure=self.storeys[w.storey])
        self.place(wall, (start[0], start[1], base - self.height), direction)
        self.represent(wall, self.api.geometry.add_axis_representation(
            f, context=self.axis, axis=[(0.0, 0.0), (length, 0.0)]))
        self.represent(wall, _box_representation(f, self.body, length, thickness, height, centre_x=length / 2))

        exterior = bool(w.exterior) or -1 in w.spaces[:2]
        faces = list(w.face_heights or []) + [None, None]
        _add_pset(f, wall, "Pset_WallCommon", {"IsExternal": exterior})
        _add_qto(f, wall, "Qto_WallBaseQuantities", {
            "Length": length, "Width": thickness, "Height": height,
            "GrossSideArea": length * height, "GrossVolume": length * thickness * height,
        })
        _add_pset(f, wall, "Orthobim_Fit", {
            "Length": _typed(f, "IfcPositiveLengthMeasure", length),
            "Thickness": _typed(f, "IfcPositiveLengthMeasure", w.thickness),  # as fitted, not as typed
            "Height": _typed(f, "IfcPositiveLengthMeasure", height),
            "Base": _typed(f, "IfcLengthMeasure", base),
            "FaceHeightA": _optional(f, "IfcLengthMeasure", faces[0]),
            "FaceHeightB": _optional(f, "IfcLengthMeasure", faces[1]),
            "Residual": _optional(f, "IfcLengthMeasure", w.residual),
            "SupportPoints": w.n_points,
        })
        # a reader must be able to tell a measured thickness from an assumed one; the custom
        # set is named like the others (the Pset_ prefix is buildingSMART's own)
        _add_pset(f, wall, "Orthobim_Provenance", {
            "ThicknessSource": w.thickness_source, "ThicknessMeasured": w.thickness_measured,
        })
        self.walls[w.id] = (wall, start, direction, length, w)
        return wall

    def add_wall_boundary(self, wall, w: Wall, start, end, side: int, sides: list, others) -> None:
        """The boundary between ``wall`` and the space on its ``side`` (0 or 1 of ``w.spaces``)."""
        sid, other = sides[side], sides[1 - side]
        space, poly, row = self.spaces[sid]
        rel = self.boundary(space, wall, f"{sid}/wall/{w.id}/{side}", "EXTERNAL" if other == -1 else "INTERNAL")
        self.faces[(w.id, side)] = (rel, None)
        hint = (1 if side == 0 else -1) if other == sid else 0
        found = _wall_face(start, end, self.thickness(w), poly, hint, others)
        floor = row.floor
        z0 = max(0.0, w.base - floor)  # in the space's frame: 0 at its floor
        z1 = min(row.ceiling - floor, w.base + w.height - floor)
        if found is None or z1 - z0 < _MIN_LENGTH:
            return  # a logical boundary only; IFC4 allows it
        p0, p1, normal = found
        along = np.array([-normal[1], normal[0]])  # z x normal, so the plane's y axis is up
        if (p1 - p0) @ along < 0:
            p0, p1 = p1, p0
        width = float(np.linalg.norm(p1 - p0))
        self.faces[(w.id, side)] = (rel, _Face(p0, along, normal, width, z0, z1))
        self.face_geometry(rel, self.faces[(w.id, side)][1], (0.0, width), (z0, z1))

    def face_geometry(self, rel, face: "_Face", span, heights) -> None:
        """A rectangle on a wall face as ``rel``'s geometry: ``span`` (from, to) metres along the face
        from its start, ``heights`` (from, to) above the space's floor; the plane at the face's start."""
        (a, b), (lo, hi) = span, (heights[0] - face.z0, heights[1] - face.z0)
        self.api.boundary.assign_connection_geometry(
            self.f, rel_space_boundary=rel,
            outer_boundary=[(a, lo), (b, lo), (b, hi), (a, hi)],
            location=(float(face.p0[0]), float(face.p0[1]), face.z0),
            axis=(float(face.normal[0]), float(face.normal[1]), 0.0),
            ref_direction=(float(face.along[0]), float(face.along[1]), 0.0),
        )

    def add_openings(self) -> None:
        by_wall: dict[Any, list] = {}
        for o in self.model.openings:
            by_wall.setdefault(o.wall, []).append(o)
        for wall_id, items in by_wall.items():
            wall, start, direction, length, w = self.walls[wall_id]
            thickness = self.thickness(w)
            # numbered along the wall, so an opening's GlobalId survives edits to other walls
            for k, o in enumerate(sorted(items, key=lambda o: o.position)):
                u = o.position
                opening = self.create("IfcOpeningElement", "opening", f"{wall_id}/{k}",
                                      name=f"{wall_id}/opening {k}", predefined_type="OPENING")
                self.api.feature.add_feature(self.f, feature=opening, element=wall)  # placed relative to the wall
                at = start + u * direction
                self.place(opening, (at[0], at[1], w.base + o.sill - self.height), direction)
                self.represent(opening, _box_representation(
                    self.f, self.body, o.width, thickness + 2 * self.settings.opening_overcut, o.height, 0.0))
                self.add_filling(opening, o, f"{wall_id}/{k}", w, start, direction)

    def add_filling(self, opening, o: Opening, key: str, w: Wall, start, direction) -> None:
        """The IfcDoor or IfcWindow that fills ``opening``, and the spaces it bounds.

        A thin box (``filling_depth``) in the middle of the wall, placed relative to the opening
        as IFC4 asks of a filling: its origin at the opening's lower left seen from the wall's
        left side (x along the wall, y into that side, where a door would open), contained in the
        wall's storey.
        """
        f, door = self.f, o.kind == "door"
        ifc_class, kind = ("IfcDoor", "door") if door else ("IfcWindow", "window")
        element = self.create(ifc_class, kind, key, name=f"{w.id}/{kind} {key.rsplit('/', 1)[1]}",
                              predefined_type="DOOR" if door else "WINDOW")
        element.OverallWidth, element.OverallHeight = float(o.width), float(o.height)
        self.api.feature.add_filling(f, opening=opening, element=element)
        self.api.spatial.assign_container(f, products=[element], relating_structure=self.storeys[w.storey])
        corner = start + (o.position - o.width / 2) * direction
        self.place(element, (corner[0], corner[1], w.base + o.sill - self.height), direction)  # relative to the opening
        self.represent(element, _box_representation(
            f, self.body, o.width, self.settings.filling_depth, o.height, centre_x=o.width / 2))
        exterior = bool(w.exterior) or -1 in w.spaces[:2]
        _add_pset(f, element, "Pset_DoorCommon" if door else "Pset_WindowCommon", {"IsExternal": exterior})
        _add_qto(f, element, "Qto_DoorBaseQuantities" if door else "Qto_WindowBaseQuantities", {
            "Width": o.width, "Height": o.height, "Area": o.width * o.height,
        })
        # A 1st-level boundary of each space the wall bounds, inside (and overlapping, as IFC4
        # has it) the wall's own boundary of that space: a door joins the two rooms of its wall.
        sides = (list(w.spaces) + [-1, -1])[:2]
        for side, sid in enumerate(sides):
            if sid == -1 or (w.id, side) not in self.faces:
                continue
            parent, face = self.faces[(w.id, side)]
            rel = self.boundary(parent.RelatingSpace, element, f"{sid}/{kind}/{key}/{side}",
                                parent.InternalOrExternalBoundary, parent=parent)
            if face is None:
                continue
            floor = self.spaces[sid][2].floor
            ends = [(start + (o.position + h * o.width / 2) * direction - face.p0) @ face.along for h in (-1, 1)]
            span = (max(0.0, float(min(ends))), min(face.width, float(max(ends))))
            heights = (max(face.z0, w.base + o.sill - floor), min(face.z1, w.base + o.head - floor))
            if span[1] - span[0] >= _MIN_LENGTH and heights[1] - heights[0] >= _MIN_LENGTH:
                self.face_geometry(rel, face, span, heights)

    def add_slab(self, sid, s: Slab, top_storey) -> None:
        """A floor slab (IfcSlab FLOOR), a space's ceiling (IfcCovering CEILING), or the roof.

        A ceiling that belongs to no space is the slab over a whole storey: on the top storey
        that is the roof (IfcSlab ROOF, as the simulator writes it), elsewhere a storey-wide
        IfcCovering CEILING.
        """
        f = self.f
        kind, space_id = s.kind, s.space
        if kind == "floor":
            element = self.create("IfcSlab", "slab", sid, name=str(sid), predefined_type="FLOOR")
            self.layered(element, "IfcSlabType", "FLOOR", "Floor", s.top - s.bottom)
        elif space_id is None and s.storey == top_storey:
            element = self.create("IfcSlab", "slab", sid, name=str(sid), predefined_type="ROOF")
            self.layered(element, "IfcSlabType", "ROOF", "Roof", s.top - s.bottom)
        else:
            element = self.create("IfcCovering", "covering", sid, name=str(sid), predefined_type="CEILING")
        self.api.spatial.assign_container(f, products=[element], relating_structure=self.storeys[s.storey])
        poly = _local_polygon(_polygon(s.polygon, f"slab {sid}"), self.frame)
        top, bottom = s.top, s.bottom
        self.place(element, (0.0, 0.0, bottom - self.height))
        self.represent(element, _prism_representation(f, self.body, poly, top - bottom))
        if element.is_a("IfcSlab"):
            _add_qto(f, element, "Qto_SlabBaseQuantities", {
                "Width": top - bottom, "GrossArea": poly.area, "Perimeter": poly.length,
                "GrossVolume": poly.area * (top - bottom),
            })
        else:
            _add_qto(f, element, "Qto_CoveringBaseQuantities", {"Width": top - bottom, "GrossArea": poly.area})
        _add_pset(f, element, "Orthobim_Slab", {
            "Top": _typed(f, "IfcLengthMeasure", top), "Bottom": _typed(f, "IfcLengthMeasure", bottom),
        })
        if space_id is not None:
            space = self.spaces[space_id][0]
            if element.is_a("IfcCovering"):
                covers = self.create("IfcRelCoversSpaces", "covers", f"{space_id}/{sid}")
                covers.RelatingSpace = space
                covers.RelatedCoverings = [element]
            bounded = [space_id]
        else:
            # A storey-wide slab bounds every space of its storey it lies under or over, unless
            # (for a ceiling or roof) the space has a ceiling of its own in between.
            bounded = [
                key for key, (_, space_poly, row) in self.spaces.items()
                if row.storey == s.storey and (kind == "floor" or key not in self.ceiled)
                and space_poly.intersection(poly).area >= _MIN_LENGTH**2
            ]
        for key in bounded:
            self.add_slab_boundary(element, sid, kind, poly, top if kind == "floor" else bottom, key)

    def add_slab_boundary(self, element, sid, kind: str, poly, z_face: float, space_id) -> None:
        """The boundary between a floor (or ceiling) and the space above (or below) it."""
        space, space_poly, row = self.spaces[space_id]
        rel = self.boundary(space, element, f"{space_id}/{kind}/{sid}", "NOTDEFINED")
        face = space_poly.intersection(poly)
        if face.is_empty:
            return
        face = max(getattr(face, "geoms", [face]), key=lambda g: g.area)
        if face.geom_type != "Polygon" or face.area < _MIN_LENGTH**2:
            return
        is_floor = kind == "floor"
        # Normal away from the space (down under a floor, up above a ceiling) with the plane's
        # x along local x: its y axis is then local -y for a floor and +y for a ceiling.
        flip = -1.0 if is_floor else 1.0
        self.api.boundary.assign_connection_geometry(
            self.f, rel_space_boundary=rel,
            outer_boundary=[(x, flip * y) for x, y in _ring(face)[:-1]],
            location=(0.0, 0.0, z_face - row.floor), axis=(0.0, 0.0, flip), ref_direction=(1.0, 0.0, 0.0),
        )

    def layered(self, element, type_class: str, predefined: str, label: str, thickness: float) -> None:
        """Note ``element`` as an occurrence of the layered type of its class and thickness (metres).

        Elements of equal thickness (to the micrometre: walls are rounded to ``type_step`` before)
        share one type, e.g. IfcWallType "Wall 150 mm", whose IfcMaterialLayerSet of that name
        has one layer of that thickness: what BIM tools expect of a layered wall or slab.
        :meth:`assign_types` makes them.
        """
        mm = f"{thickness * 1000.0:.3f}".rstrip("0").rstrip(".")
        entry = self.types.setdefault((type_class, predefined, mm), (f"{label} {mm} mm", thickness, []))
        entry[2].append(element)

    def assign_types(self) -> None:
        """Each layered type, its layer set, and each occurrence's IfcMaterialLayerSetUsage.

        A wall's layers run across it (AXIS2, POSITIVE: from -y to +y of its placement) and start
        half a thickness to its right (OffsetFromReferenceLine = -t/2), so the wall's axis, its
        Axis representation and its fitted centre-line, is the layer set's centre, as the Body's
        rectangle is. A slab's run up from its extrusion base (AXIS3, offset 0). The usage is
        occurrence data (IFC4: it belongs to one element), so each element gets its own.
        """
        f, api = self.f, self.api
        for (type_class, predefined, _), (name, thickness, elements) in self.types.items():
            element_type = self.create(type_class, "type", f"{type_class}/{name}", name=name, predefined_type=predefined)
            api.project.assign_declaration(f, definitions=[element_type], relating_context=self.project)
            layer_set = api.material.add_material_set(f, name=name, set_type="IfcMaterialLayerSet")
            layer = api.material.add_layer(f, layer_set=layer_set, material=self.material)
            api.material.edit_layer(f, layer=layer, attributes={"LayerThickness": float(thickness)})
            api.material.assign_material(f, products=[element_type], type="IfcMaterialLayerSet", material=layer_set)
            # the usages are made here, one per element, rather than one shared by assign_type
            api.type.assign_type(f, related_objects=elements, relating_type=element_type, should_map_representations=False)
            for element in elements:
                rel = api.material.assign_material(f, products=[element], type="IfcMaterialLayerSetUsage", material=layer_set)
                usage = rel.RelatingMaterial
                if usage.LayerSetDirection == "AXIS2":
                    usage.OffsetFromReferenceLine = -float(thickness) / 2

    def stabilise(self) -> None:
        """Key every GlobalId the API drew at random, and undo the API's set-ordered lists."""
        f = self.f
        for rel in f.by_type("IfcRelationship"):
            for attr in ("RelatedObjects", "RelatedElements", "RelatedCoverings", "RelatedDefinitions"):
                if getattr(rel, attr, None):
                    setattr(rel, attr, sorted(getattr(rel, attr), key=lambda e: e.id()))
        for ua in f.by_type("IfcUnitAssignment"):
            ua.Units = sorted(ua.Units, key=lambda e: e.id())

        def key_of(e) -> tuple[str, str]:
            if e.is_a("IfcRelAggregates"):
                return "aggregates", e.RelatingObject.GlobalId
            if e.is_a("IfcRelContainedInSpatialStructure"):
                return "contains", e.RelatingStructure.GlobalId
            if e.is_a("IfcRelVoidsElement"):
                return "voids", e.RelatedOpeningElement.GlobalId
            if e.is_a("IfcRelFillsElement"):
                return "fills", e.RelatedBuildingElement.GlobalId
            if e.is_a("IfcRelDefinesByType"):
                return "types", e.RelatingType.GlobalId
            if e.is_a("IfcRelAssociatesMaterial"):  # one per element or type
                return "material", e.RelatedObjects[0].GlobalId
            if e.is_a("IfcRelDeclares"):
                return "declares", e.RelatingContext.GlobalId
            if e.is_a("IfcRelDefinesByProperties"):
                return "defines", f"{e.RelatingPropertyDefinition.Name}/{e.RelatedObjects[0].GlobalId}"
            if e.is_a("IfcPropertySetDefinition"):
                return "pset", f"{e.Name}/{e.DefinesOccurrence[0].RelatedObjects[0].GlobalId}"
            return e.is_a(), f"#{e.id()}"  # not expected; deterministic all the same

        # relationships first: their keys use the GlobalIds of what they relate
        pending = [e for e in f.by_type("IfcRoot") if e.id() not in self.keyed]
        pending.sort(key=lambda e: (e.is_a("IfcPropertySetDefinition"), e.id()))
        for e in pending:
            self.guid(e, *key_of(e))
        guids = [e.GlobalId for e in f.by_type("IfcRoot")]
        if len(set(guids)) != len(guids):
            raise ModelError("two IFC objects got the same GlobalId: element ids must be unique per kind")


def build_ifc(
    model: BuildingModel | Mapping,
    dataset: str,
    *,
    settings: ExportIfc,
    origin: Sequence[float] | None = None,
    rotation: float | None = None,
    file_name: str = "model.ifc",
    timestamp: str = FIXED_TIMESTAMP,
):
    """Build the IFC4 file of a building model in memory (see the module docstring).

    Parameters
    ----------
    model : BuildingModel or mapping
        The building model (or its JSON form); checked first (see :func:`check_model`).
    dataset : str
        Dataset name; with each element's id it determines the element's GlobalId.
    settings : ExportIfc
        The stage's settings (``ExportIfc.from_params()``): the fillings' depth.
    origin, rotation
        The local frame, see :func:`local_frame`.
    file_name : str
        Written to the header's FILE_NAME.
    timestamp : str
        The header's time stamp, ISO 8601.

    Returns
    -------
    ifcopenshell.file
    """
    import ifcopenshell.api.project

    model = check_model(model)
    if not dataset or not isinstance(dataset, str):
        raise ModelError("a dataset name is needed: it seeds every GlobalId (pass --name NAME)")
    frame = local_frame(model, origin, rotation)
    f = ifcopenshell.api.project.create_file(version="IFC4")
    f.header.file_name.name = file_name
    f.header.file_name.time_stamp = timestamp
    f.header.file_name.originating_system = f"orthobim {__version__}"
    f.header.file_name.authorization = ""

    writer = _Writer(f, model, dataset, frame, settings)
    writer.add_project()
    storeys = storey_table(model)
    for storey in storeys:
        writer.add_storey(storey)
    for space in model.spaces:
        writer.add_space(space)
    writer.add_walls()
    writer.add_openings()
    for sid, slab in zip(slab_ids(model), model.slabs):
        writer.add_slab(sid, slab, top_storey=storeys[-1]["id"])
    writer.assign_types()
    writer.stabilise()
    return f


# ---------------------------------------------------------------------------------------------
# Writing and validating
# ---------------------------------------------------------------------------------------------


def write_ifc(
    model: BuildingModel | Mapping,
    path: str | os.PathLike,
    dataset: str,
    *,
    settings: ExportIfc,
    origin: Sequence[float] | None = None,
    rotation: float | None = None,
    timestamp: str = FIXED_TIMESTAMP,
) -> dict[str, int]:
    """Write a building model as an IFC4 file, atomically (temporary file, then rename).

    Parameters
    ----------
    model : BuildingModel or mapping
        The building model written by ``fit_model`` (:func:`orthobim.model.read_model`), or its
        JSON form; see :func:`check_model`.
    path : path-like
        The ``.ifc`` file to write; nothing is written if the model is refused.
    dataset : str
        Dataset name; seeds every GlobalId, so keep it stable between runs.
    settings : ExportIfc
        The stage's settings (``ExportIfc.from_params()``; tests override values with
        ``from_params(filling_depth=...)``).
    origin : sequence of 3 floats, optional
        Local origin (east, north, height) in scan coordinates, metres; default: the model's
        frame, see :func:`local_frame`.
    rotation : float, optional
        Local x axis from the scan's x axis, counter-clockwise, radians; default: the model's
        frame's rotation (0 for a model without a frame).
    timestamp : str
        Header time stamp, ISO 8601; fixed by default so the same model gives the same bytes.

    Returns
    -------
    dict of str to int
        How many storeys, walls, openings, doors, windows, slabs, coverings, spaces and boundaries
        were written.

    Raises
    ------
    EmptyInputError, ModelError
        See :func:`check_model`.
    """
    f = build_ifc(model, dataset, settings=settings, origin=origin, rotation=rotation, file_name=Path(path).name,
                  timestamp=timestamp)
    with atomic_path(path) as tmp:
        f.write(str(tmp), format=".ifc")
    return count_elements(f)


def count_elements(f) -> dict[str, int]:
    """How many storeys, walls, openings, doors, windows, slabs, coverings, spaces and space boundaries ``f`` holds."""
    classes = {
        "storeys": "IfcBuildingStorey", "walls": "IfcWall", "openings": "IfcOpeningElement",
        "doors": "IfcDoor", "windows": "IfcWindow",
        "slabs": "IfcSlab", "coverings": "IfcCovering", "spaces": "IfcSpace", "boundaries": "IfcRelSpaceBoundary",
    }
    return {key: len(f.by_type(cls)) for key, cls in classes.items()}


def validate_ifc(path: str | os.PathLike, express_rules: bool = True) -> list[str]:
    """Validate an IFC file against its schema, EXPRESS WHERE rules and functions included.

    Parameters
    ----------
    path : path-like
        The IFC file.
    express_rules : bool
        Also run the schema's WHERE rules and global rules. They take a few seconds even for a
        small file (ifcopenshell compiles the whole rule set on every call); without them only
        types, cardinalities and inverses are checked, in milliseconds.

    Returns
    -------
    list of str
        One message per problem; empty for a valid file.
    """
    import ifcopenshell.validate

    path = Path(path)
    if not path.is_file():
        raise ScanReadError(f"{path} does not exist: run export_ifc first")
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(str(path), logger, express_rules=express_rules)
    return [str(s["message"]) for s in logger.statements if s.get("level") in ("error", "critical", "warning")]


# ---------------------------------------------------------------------------------------------
# What every model promises: the project's IDS
# ---------------------------------------------------------------------------------------------

#: At most this many failing elements are named per requirement in :func:`check_ids`'s report.
_NAMED_FAILURES = 10

#: The check :func:`check_ids` adds to the IDS's own: IDS 1.0 cannot ask that an opening be filled.
FILLED_OPENINGS = "Openings are filled by a door or window"


def _label(element) -> str:
    """How a report names an element: its class and Name (else GlobalId), e.g. ``IfcWall w0-3``."""
    return f"{element.is_a()} {getattr(element, 'Name', None) or element.GlobalId}"


def _named(elements) -> list[str]:
    return sorted(_label(e) for e in elements)[:_NAMED_FAILURES]


def check_ids(ifc_path: str | os.PathLike, ids_path: str | os.PathLike) -> dict:
    """Check an IFC file against an IDS 1.0 file with ifctester; a summary of every specification.

    Besides the IDS's own specifications, one that IDS 1.0 cannot state is checked here: every
    IfcOpeningElement is filled by an IfcDoor or IfcWindow (:data:`FILLED_OPENINGS`; IDS's
    partOf facet points from a filling to its opening, never back).

    Parameters
    ----------
    ifc_path : path-like
        The IFC file (as :func:`write_ifc` wrote it).
    ids_path : path-like
        The IDS file, e.g. the project's ``ids/orthobim_model.ids``; validated against the IDS
        1.0 XML schema first.

    Returns
    -------
    dict
        ``ids`` (the IDS's title), ``passed`` (every specification met), ``failed`` (how many
        were not) and ``specifications``: one dict per specification, in the IDS's order, with
        ``name``, ``passed``, ``applicable`` (elements it applies to), ``failed`` (of those, how
        many miss a requirement) and ``requirements``: each with its ``requirement`` (in words),
        ``failed`` (a count) and ``elements`` (the first :data:`_NAMED_FAILURES` failing ones,
        sorted, e.g. ``"IfcWall w0-3"``). No times or file paths: the same file gives the same
        report.

    Raises
    ------
    ScanReadError
        If either file is missing, or the IDS is not valid IDS 1.0.
    """
    import ifcopenshell
    import ifctester.ids

    ifc_path, ids_path = Path(ifc_path), Path(ids_path)
    for path, what in ((ifc_path, "run export_ifc first"), (ids_path, "the project keeps it in ids/")):
        if not path.is_file():
            raise ScanReadError(f"{path} does not exist: {what}")
    try:
        ids = ifctester.ids.open(str(ids_path), validate=True)
    except Exception as exc:  # ifctester raises several kinds (XML, schema, parse) for one fault: a bad file
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScanReadError(f"{ids_path} is not a valid IDS 1.0 file ({first}); check it against the IDS 1.0 schema") from exc
    f = ifcopenshell.open(str(ifc_path))
    ids.validate(f)
    specifications = []
    for spec in ids.specifications:
        specifications.append({
            "name": spec.name,
            "passed": bool(spec.status),
            "applicable": len(spec.applicable_entities),
            "failed": len(spec.failed_entities),
            "requirements": [
                {"requirement": facet.to_string("requirement", spec, facet), "failed": len(facet.failures),
                 "elements": _named(failure["element"] for failure in facet.failures)}
                for facet in spec.requirements
            ],
        })
    openings = f.by_type("IfcOpeningElement")
    unfilled = [o for o in openings if not any(
        rel.RelatedBuildingElement.is_a("IfcDoor") or rel.RelatedBuildingElement.is_a("IfcWindow") for rel in o.HasFillings)]
    specifications.append({
        "name": FILLED_OPENINGS,
        "passed": not unfilled,
        "applicable": len(openings),
        "failed": len(unfilled),
        "requirements": [{"requirement": "An IfcDoor or IfcWindow must fill the opening (IfcRelFillsElement); "
                                         "checked by orthobim, as IDS 1.0 cannot state it",
                          "failed": len(unfilled), "elements": _named(unfilled)}],
    })
    failed = sum(not s["passed"] for s in specifications)
    return {"ids": str(ids.info.get("title") or ids_path.name), "passed": failed == 0, "failed": failed,
            "specifications": specifications}


def ids_failures(report: Mapping) -> str:
    """One line saying which specifications of a :func:`check_ids` report failed, and on what.

    Examples
    --------
    >>> ids_failures({"specifications": [
    ...     {"name": "Walls are layered", "passed": True, "applicable": 7, "failed": 0, "requirements": []},
    ...     {"name": "Walls say whether they are external", "passed": False, "applicable": 7, "failed": 1,
    ...      "requirements": [{"requirement": "...", "failed": 1, "elements": ["IfcWall w0-3"]}]}]})
    "'Walls say whether they are external' (1 of 7: IfcWall w0-3)"
    """
    parts = []
    for spec in report["specifications"]:
        if spec["passed"]:
            continue
        names = sorted({n for r in spec["requirements"] for n in r["elements"]})
        shown = ", ".join(names[:3]) + (", ..." if spec["failed"] > 3 else "")
        what = f"{spec['failed']} of {spec['applicable']}: {shown}" if spec["failed"] else "nothing it applies to"
        parts.append(f"'{spec['name']}' ({what})")
    return "; ".join(parts)
