"""IFC export: a hand-built two-room model written, read back with ifcopenshell, and validated.

The model: room 1 is [0, 4] x [0, 5], corridor 2 is [4, 7] x [0, 5] (wall centre-lines), one
storey with its floor at z = 0, seven walls (six exterior 0.30 m thick, one shared, 0.15 m, with
a 0.9 x 2.1 m door in it), a 1.2 x 1.3 m window at 0.9 m in room 1's west wall, a floor slab
(0.30 m) and a ceiling per space. Every expected number below follows from those figures.
"""

from __future__ import annotations

import copy
import doctest
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import orthobim.ifc
from conftest import settings
from orthobim.errors import EmptyInputError, ModelError, ScanReadError
from orthobim.ifc import ExportIfc, check_ids, stable_guid, validate_ifc, write_ifc

ifcopenshell = pytest.importorskip("ifcopenshell")
import ifcopenshell.util.element  # noqa: E402
import ifcopenshell.util.geolocation  # noqa: E402
import ifcopenshell.util.placement  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATASET = "test"
IDS = ROOT / "ids" / "orthobim_model.ids"
SETTINGS = settings(ExportIfc)  # the pipeline's, from params.yaml


def _wall(wid, start, end, spaces, thickness=0.3, height=3.1, exterior=True, **extra):
    return {"id": wid, "storey": 0, "start": list(start), "end": list(end), "thickness": thickness,
            "height": height, "base": 0.0, "spaces": spaces, "exterior": exterior, **extra}


def _rect(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


@pytest.fixture
def two_room_model():
    """Room 1 and corridor 2 side by side, sharing wall w0-6 at x = 4 (with a door)."""
    return {
        "name": "two rooms",
        "crs": None,
        "storeys": [{"id": 0, "elevation": 0.0, "height": 3.4}],
        "walls": [
            _wall("w0-0", (0, 0), (4, 0), [1, -1], face_heights=[2.8, 3.1], residual=0.004, n_points=1234,
                  thickness_source="reveals"),
            _wall("w0-1", (4, 0), (7, 0), [2, -1], thickness_source="assumed"),
            _wall("w0-2", (7, 0), (7, 5), [2, -1]),
            _wall("w0-3", (7, 5), (4, 5), [2, -1]),
            _wall("w0-4", (4, 5), (0, 5), [1, -1]),
            _wall("w0-5", (0, 5), (0, 0), [1, -1]),
            _wall("w0-6", (4, 0), (4, 5), [1, 2], thickness=0.15, height=2.8, exterior=False,
                  face_heights=[2.8, 2.75], residual=0.003, n_points=800),
        ],
        "spaces": [
            {"id": 1, "storey": 0, "kind": "room", "polygon": _rect(0, 0, 4, 5), "floor": 0.0, "ceiling": 2.8, "area": 20.0},
            {"id": 2, "storey": 0, "kind": "corridor", "polygon": _rect(4, 0, 7, 5), "floor": 0.0, "ceiling": 2.75, "area": 15.0,
             "ceiling_source": "walls"},
        ],
        "slabs": [
            {"id": "s0-1-floor", "storey": 0, "kind": "floor", "space": 1, "polygon": _rect(0, 0, 4, 5), "top": 0.0, "bottom": -0.3},
            {"id": "s0-2-floor", "storey": 0, "kind": "floor", "space": 2, "polygon": _rect(4, 0, 7, 5), "top": 0.0, "bottom": -0.3},
            {"id": "s0-1-ceiling", "storey": 0, "kind": "ceiling", "space": 1, "polygon": _rect(0, 0, 4, 5), "top": 3.1, "bottom": 2.8},
            {"id": "s0-2-ceiling", "storey": 0, "kind": "ceiling", "space": 2, "polygon": _rect(4, 0, 7, 5), "top": 3.1, "bottom": 2.75},
        ],
        "openings": [{"wall": "w0-6", "centre": [4.0, 2.5], "width": 0.9, "height": 2.1, "sill": 0.0},
                     {"wall": "w0-5", "centre": [0.0, 2.5], "width": 1.2, "height": 1.3, "sill": 0.9}],
    }


def _transformed(model, angle_deg, offset):
    """The model rotated by ``angle_deg`` about (0, 0), then shifted by ``offset`` (x, y, z)."""
    out = copy.deepcopy(model)
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    dx, dy, dz = offset

    def xy(p):
        return [c * p[0] - s * p[1] + dx, s * p[0] + c * p[1] + dy]

    for st in out["storeys"]:
        st["elevation"] += dz
    for w in out["walls"]:
        w["start"], w["end"], w["base"] = xy(w["start"]), xy(w["end"]), w["base"] + dz
    for sp in out["spaces"]:
        sp["polygon"] = [xy(p) for p in sp["polygon"]]
        sp["floor"] += dz
        sp["ceiling"] += dz
    for sl in out["slabs"]:
        sl["polygon"] = [xy(p) for p in sl["polygon"]]
        sl["top"] += dz
        sl["bottom"] += dz
    for o in out["openings"]:
        o["centre"] = xy(o["centre"])
    return out


def _by_name(f, ifc_class):
    return {e.Name: e for e in f.by_type(ifc_class)}


def _world_axis(f, wall):
    """A wall's centre-line start and end in scan coordinates: placement, then IfcMapConversion.

    Reads the file as any georeferencing-aware reader would, without orthobim's own code.
    """
    placement = ifcopenshell.util.placement.get_local_placement(wall.ObjectPlacement)
    axis = next(r for r in wall.Representation.Representations if r.RepresentationIdentifier == "Axis")
    points = np.asarray(axis.Items[0].Points.CoordList, dtype=float)
    local = (placement @ np.c_[points, np.zeros(len(points)), np.ones(len(points))].T).T[:, :3]
    conv = f.by_type("IfcMapConversion")[0]
    a, b = conv.XAxisAbscissa if conv.XAxisAbscissa is not None else 1.0, conv.XAxisOrdinate or 0.0
    norm = math.hypot(a, b)
    a, b = a / norm, b / norm
    scale = conv.Scale if conv.Scale is not None else 1.0
    east = conv.Eastings + scale * (a * local[:, 0] - b * local[:, 1])
    north = conv.Northings + scale * (b * local[:, 0] + a * local[:, 1])
    height = conv.OrthogonalHeight + local[:, 2]
    return np.c_[east, north, height]


@pytest.fixture
def written(tmp_path, two_room_model):
    path = tmp_path / "model.ifc"
    counts = write_ifc(two_room_model, path, DATASET, settings=SETTINGS)
    return path, ifcopenshell.open(str(path)), counts


def test_file_is_valid_ifc4_with_express_rules(written):
    path, f, _ = written
    assert f.schema == "IFC4"
    assert validate_ifc(path) == []


def test_validate_ifc_reports_a_broken_file(written, tmp_path):
    path, f, _ = written
    f.by_type("IfcWall")[0].GlobalId = "not a guid"  # wrong length and characters
    broken = tmp_path / "broken.ifc"
    f.write(str(broken))
    problems = validate_ifc(broken, express_rules=False)  # a schema error: no need for the slow rules
    assert problems and any("GlobalId" in p or "guid" in p.lower() for p in problems)


def test_counts_of_every_kind(written):
    _, f, counts = written
    assert counts == {"storeys": 1, "walls": 7, "openings": 2, "doors": 1, "windows": 1, "slabs": 2, "coverings": 2,
                      "spaces": 2, "boundaries": 15}
    assert len(f.by_type("IfcProject")) == len(f.by_type("IfcSite")) == len(f.by_type("IfcBuilding")) == 1
    assert len(f.by_type("IfcWall")) == 7
    # the predefined type is the wall type's (IFC4: not repeated on a typed occurrence)
    predefined = ifcopenshell.util.element.get_predefined_type
    assert {predefined(e) for e in f.by_type("IfcWall")} == {"STANDARD"}
    assert {e.PredefinedType for e in f.by_type("IfcWall")} == {None}
    assert [predefined(e) for e in f.by_type("IfcSlab")] == ["FLOOR", "FLOOR"]
    assert [e.PredefinedType for e in f.by_type("IfcCovering")] == ["CEILING", "CEILING"]
    assert len(f.by_type("IfcSpace")) == 2
    assert len(f.by_type("IfcBuildingStorey")) == 1
    # 6 exterior wall sides + 2 sides of the shared wall + 2 floors + 2 ceilings, and the door's
    # two (one per room) and the window's one
    assert len(f.by_type("IfcRelSpaceBoundary")) == 15
    assert {e.is_a() for e in f.by_type("IfcRelSpaceBoundary")} == {"IfcRelSpaceBoundary1stLevel"}
    assert len(f.by_type("IfcRelVoidsElement")) == len(f.by_type("IfcRelFillsElement")) == 2
    assert len(f.by_type("IfcOwnerHistory")) == 0


def test_units_are_metres_and_radians(written):
    _, f, _ = written
    units = {u.UnitType: (u.Prefix, u.Name) for u in f.by_type("IfcProject")[0].UnitsInContext.Units}
    assert units["LENGTHUNIT"] == (None, "METRE")
    assert units["PLANEANGLEUNIT"] == (None, "RADIAN")
    assert units["AREAUNIT"] == (None, "SQUARE_METRE")


def test_spatial_structure_is_aggregated_and_contained(written):
    _, f, _ = written
    project, site, building = f.by_type("IfcProject")[0], f.by_type("IfcSite")[0], f.by_type("IfcBuilding")[0]
    storey = f.by_type("IfcBuildingStorey")[0]
    assert ifcopenshell.util.element.get_aggregate(site) == project
    assert ifcopenshell.util.element.get_aggregate(building) == site
    assert ifcopenshell.util.element.get_aggregate(storey) == building
    for space in f.by_type("IfcSpace"):
        assert ifcopenshell.util.element.get_aggregate(space) == storey
    for element in f.by_type("IfcWall") + f.by_type("IfcSlab") + f.by_type("IfcCovering"):
        assert ifcopenshell.util.element.get_container(element) == storey
    spaces = _by_name(f, "IfcSpace")
    assert (spaces["1"].LongName, spaces["2"].LongName) == ("Room 1", "Corridor 2")
    assert storey.Elevation == 0.0


@pytest.mark.parametrize("wid", ["w0-0", "w0-2", "w0-6"])
def test_wall_body_is_a_length_by_thickness_by_height_box_on_its_axis(written, two_room_model, wid):
    _, f, _ = written
    spec = next(w for w in two_room_model["walls"] if w["id"] == wid)
    length = math.dist(spec["start"], spec["end"])
    wall = _by_name(f, "IfcWall")[wid]
    reps = {r.RepresentationIdentifier: r for r in wall.Representation.Representations}
    body = reps["Body"]
    assert body.RepresentationType == "SweptSolid"
    solid = body.Items[0]
    assert solid.is_a("IfcExtrudedAreaSolid")
    profile = solid.SweptArea
    assert profile.is_a("IfcRectangleProfileDef")
    assert profile.XDim == pytest.approx(length, abs=1e-9)
    assert profile.YDim == pytest.approx(spec["thickness"], abs=1e-9)
    assert solid.Depth == pytest.approx(spec["height"], abs=1e-9)
    assert tuple(solid.ExtrudedDirection.DirectionRatios) == (0.0, 0.0, 1.0)
    # centred on the centre-line, which runs from the placement's origin along its x axis
    assert profile.Position.Location.Coordinates == pytest.approx((length / 2, 0.0))
    assert np.asarray(reps["Axis"].Items[0].Points.CoordList) == pytest.approx(np.array([[0, 0], [length, 0]]))
    world = _world_axis(f, wall)
    assert world[:, :2] == pytest.approx(np.array([spec["start"], spec["end"]]), abs=1e-9)


def test_opening_voids_the_shared_wall_at_the_door(written):
    _, f, _ = written
    opening = f.by_type("IfcOpeningElement")[0]
    assert opening.VoidsElements[0].RelatingBuildingElement.Name == "w0-6"
    matrix = ifcopenshell.util.placement.get_local_placement(opening.ObjectPlacement)
    assert matrix[:3, 3] == pytest.approx((4.0, 2.5, 0.0))
    profile = opening.Representation.Representations[0].Items[0].SweptArea
    assert (profile.XDim, profile.YDim) == pytest.approx((0.9, 0.15 + 2 * SETTINGS.opening_overcut))


def test_the_opening_overcut_is_the_params_value(tmp_path, two_room_model):
    path = tmp_path / "flush.ifc"
    write_ifc(two_room_model, path, DATASET, settings=settings(ExportIfc, opening_overcut=0.0))
    opening = ifcopenshell.open(str(path)).by_type("IfcOpeningElement")[0]
    profile = opening.Representation.Representations[0].Items[0].SweptArea
    assert (profile.XDim, profile.YDim) == pytest.approx((0.9, 0.15))  # flush with the 0.15 m wall's faces


def test_shared_wall_bounds_both_spaces(written):
    _, f, _ = written
    walls = _by_name(f, "IfcWall")
    shared = walls["w0-6"].ProvidesBoundaries
    assert sorted(b.RelatingSpace.Name for b in shared) == ["1", "2"]
    assert {b.InternalOrExternalBoundary for b in shared} == {"INTERNAL"}
    assert {b.PhysicalOrVirtualBoundary for b in shared} == {"PHYSICAL"}
    for wid in ("w0-0", "w0-5"):
        (boundary,) = walls[wid].ProvidesBoundaries
        assert (boundary.RelatingSpace.Name, boundary.InternalOrExternalBoundary) == ("1", "EXTERNAL")
    bounded = {s.Name: sorted(b.RelatedBuildingElement.Name for b in s.BoundedBy) for s in f.by_type("IfcSpace")}
    assert bounded["1"] == ["s0-1-ceiling", "s0-1-floor", "w0-0", "w0-4", "w0-5", "w0-5/window 0", "w0-6", "w0-6/door 0"]
    assert bounded["2"] == ["s0-2-ceiling", "s0-2-floor", "w0-1", "w0-2", "w0-3", "w0-6", "w0-6/door 0"]


def test_boundary_geometry_is_the_wall_face_each_space_sees(written):
    """Room 1 sees the shared wall's west face (x = 4 - 0.075), corridor 2 its east face."""
    _, f, _ = written
    faces = {}
    for b in _by_name(f, "IfcWall")["w0-6"].ProvidesBoundaries:
        surface = b.ConnectionGeometry.SurfaceOnRelatingElement
        matrix = ifcopenshell.util.placement.get_local_placement(b.RelatingSpace.ObjectPlacement)
        matrix = matrix @ ifcopenshell.util.placement.get_axis2placement(surface.BasisSurface.Position)
        pts = np.asarray([p.Coordinates for p in surface.OuterBoundary.Points], dtype=float)
        world = (matrix @ np.c_[pts, np.zeros(len(pts)), np.ones(len(pts))].T).T[:, :3]
        faces[b.RelatingSpace.Name] = (world.min(axis=0), world.max(axis=0), matrix[:3, 2])
    lo, hi, normal = faces["1"]
    assert lo == pytest.approx((3.925, 0.15, 0.0)) and hi == pytest.approx((3.925, 4.85, 2.8))
    assert normal == pytest.approx((1.0, 0.0, 0.0))  # away from room 1, into the wall
    lo, hi, normal = faces["2"]
    assert lo == pytest.approx((4.075, 0.15, 0.0)) and hi == pytest.approx((4.075, 4.85, 2.75))
    assert normal == pytest.approx((-1.0, 0.0, 0.0))


def _boundary_world(b):
    """A boundary's outline in the file's coordinates (min corner, max corner) and its plane's normal."""
    surface = b.ConnectionGeometry.SurfaceOnRelatingElement
    matrix = ifcopenshell.util.placement.get_local_placement(b.RelatingSpace.ObjectPlacement)
    matrix = matrix @ ifcopenshell.util.placement.get_axis2placement(surface.BasisSurface.Position)
    pts = np.asarray([p.Coordinates for p in surface.OuterBoundary.Points], dtype=float)
    world = (matrix @ np.c_[pts, np.zeros(len(pts)), np.ones(len(pts))].T).T[:, :3]
    return world.min(axis=0), world.max(axis=0), matrix[:3, 2]


def _world_box(element):
    """The corners (min, max) of an element's body as ifcopenshell's geometry engine builds it."""
    import ifcopenshell.geom

    geom = ifcopenshell.geom.settings()
    geom.set("use-world-coords", True)
    verts = np.asarray(ifcopenshell.geom.create_shape(geom, element).geometry.verts).reshape(-1, 3)
    return verts.min(axis=0), verts.max(axis=0)


def test_openings_are_filled_by_a_door_and_a_window(written):
    _, f, _ = written
    (door,), (window,) = f.by_type("IfcDoor"), f.by_type("IfcWindow")
    assert (door.PredefinedType, window.PredefinedType) == ("DOOR", "WINDOW")
    assert (door.OverallWidth, door.OverallHeight) == pytest.approx((0.9, 2.1))
    assert (window.OverallWidth, window.OverallHeight) == pytest.approx((1.2, 1.3))
    assert door.GlobalId == stable_guid(DATASET, "door", "w0-6/0")
    assert window.GlobalId == stable_guid(DATASET, "window", "w0-5/0")
    storey = f.by_type("IfcBuildingStorey")[0]
    for element, wall in ((door, "w0-6"), (window, "w0-5")):
        (fills,) = element.FillsVoids
        opening = fills.RelatingOpeningElement
        assert opening.VoidsElements[0].RelatingBuildingElement.Name == wall
        assert opening.HasFillings[0].RelatedBuildingElement == element
        assert element.ObjectPlacement.PlacementRelTo == opening.ObjectPlacement  # IFC4: placed in what it fills
        assert ifcopenshell.util.element.get_container(element) == storey
    # at the opening's lower left, x along the wall: the door in w0-6 ((4, 0) to (4, 5)) centred 2.5 m along
    matrix = ifcopenshell.util.placement.get_local_placement(door.ObjectPlacement)
    assert matrix[:3, 3] == pytest.approx((4.0, 2.05, 0.0))
    assert matrix[:3, 0] == pytest.approx((0.0, 1.0, 0.0))
    # the window in w0-5 ((0, 5) to (0, 0)), centred 2.5 m along, its sill at 0.9 m
    matrix = ifcopenshell.util.placement.get_local_placement(window.ObjectPlacement)
    assert matrix[:3, 3] == pytest.approx((0.0, 3.1, 0.9))
    assert matrix[:3, 0] == pytest.approx((0.0, -1.0, 0.0))
    # a thin box in the middle of the wall, filling the opening
    depth = SETTINGS.filling_depth
    lo, hi = _world_box(door)
    assert lo == pytest.approx((4.0 - depth / 2, 2.05, 0.0), abs=1e-6)
    assert hi == pytest.approx((4.0 + depth / 2, 2.95, 2.1), abs=1e-6)
    lo, hi = _world_box(window)
    assert lo == pytest.approx((-depth / 2, 1.9, 0.9), abs=1e-6)
    assert hi == pytest.approx((depth / 2, 3.1, 2.2), abs=1e-6)
    door_psets, window_psets = (ifcopenshell.util.element.get_psets(e) for e in (door, window))
    assert door_psets["Pset_DoorCommon"]["IsExternal"] is False  # between room 1 and corridor 2
    assert window_psets["Pset_WindowCommon"]["IsExternal"] is True
    assert door_psets["Qto_DoorBaseQuantities"]["Area"] == pytest.approx(0.9 * 2.1)
    assert window_psets["Qto_WindowBaseQuantities"]["Width"] == pytest.approx(1.2)


def test_the_filling_depth_is_the_params_value(tmp_path, two_room_model):
    path = tmp_path / "deep.ifc"
    write_ifc(two_room_model, path, DATASET, settings=settings(ExportIfc, filling_depth=0.08))
    door = ifcopenshell.open(str(path)).by_type("IfcDoor")[0]
    profile = door.Representation.Representations[0].Items[0].SweptArea
    assert (profile.XDim, profile.YDim) == pytest.approx((0.9, 0.08))


def test_a_door_bounds_both_rooms_it_joins_inside_its_walls_boundaries(written):
    _, f, _ = written
    door, window = f.by_type("IfcDoor")[0], f.by_type("IfcWindow")[0]
    bounds = {b.RelatingSpace.Name: b for b in door.ProvidesBoundaries}
    assert sorted(bounds) == ["1", "2"]  # the two spaces of wall w0-6
    for name, b in bounds.items():
        assert (b.PhysicalOrVirtualBoundary, b.InternalOrExternalBoundary) == ("PHYSICAL", "INTERNAL")
        # an inner boundary of the wall's boundary of the same room (IFC4: the two overlap)
        assert b.ParentBoundary.RelatedBuildingElement.Name == "w0-6"
        assert b.ParentBoundary.RelatingSpace == b.RelatingSpace
        assert b in b.ParentBoundary.InnerBoundaries
    lo, hi, normal = _boundary_world(bounds["1"])  # on the wall's west face, as room 1 sees it
    assert lo == pytest.approx((3.925, 2.05, 0.0)) and hi == pytest.approx((3.925, 2.95, 2.1))
    assert normal == pytest.approx((1.0, 0.0, 0.0))
    lo, hi, normal = _boundary_world(bounds["2"])
    assert lo == pytest.approx((4.075, 2.05, 0.0)) and hi == pytest.approx((4.075, 2.95, 2.1))
    assert normal == pytest.approx((-1.0, 0.0, 0.0))
    (b,) = window.ProvidesBoundaries  # an exterior wall: room 1 and the outside
    assert (b.RelatingSpace.Name, b.InternalOrExternalBoundary, b.ParentBoundary.RelatedBuildingElement.Name) == (
        "1", "EXTERNAL", "w0-5")
    lo, hi, normal = _boundary_world(b)  # the west wall's inner face, x = 0.15
    assert lo == pytest.approx((0.15, 1.9, 0.9)) and hi == pytest.approx((0.15, 3.1, 2.2))
    assert normal == pytest.approx((-1.0, 0.0, 0.0))


def test_walls_and_slabs_are_layered_by_type(written, two_room_model):
    _, f, _ = written
    walls = _by_name(f, "IfcWall")
    project = f.by_type("IfcProject")[0]
    usages = {}
    for spec in two_room_model["walls"]:
        wall, thickness = walls[spec["id"]], spec["thickness"]
        usage = ifcopenshell.util.element.get_material(wall)  # the occurrence's own: its usage
        assert usage.is_a("IfcMaterialLayerSetUsage")
        assert (usage.LayerSetDirection, usage.DirectionSense) == ("AXIS2", "POSITIVE")
        # the layers start half a thickness right of the axis and grow leftwards (+y) ...
        assert usage.OffsetFromReferenceLine == pytest.approx(-thickness / 2)
        layers = usage.ForLayerSet.MaterialLayers
        assert [layer.LayerThickness for layer in layers] == pytest.approx([thickness])
        assert layers[0].Material.Name == orthobim.ifc.UNKNOWN_MATERIAL
        # ... so they cover the Body's rectangle exactly, centred on the axis
        profile = next(r for r in wall.Representation.Representations if r.RepresentationIdentifier == "Body").Items[0].SweptArea
        assert (usage.OffsetFromReferenceLine, usage.OffsetFromReferenceLine + layers[0].LayerThickness) == pytest.approx(
            (profile.Position.Location.Coordinates[1] - profile.YDim / 2, profile.Position.Location.Coordinates[1] + profile.YDim / 2))
        wall_type = ifcopenshell.util.element.get_type(wall)
        assert wall_type.is_a("IfcWallType") and wall_type.PredefinedType == "STANDARD"
        assert ifcopenshell.util.element.get_material(wall_type) == usage.ForLayerSet
        assert wall_type.Name == usage.ForLayerSet.LayerSetName == {0.3: "Wall 300 mm", 0.15: "Wall 150 mm"}[thickness]
        assert wall_type.HasContext[0].RelatingContext == project  # declared, as IFC4 wants of a type
        usages[spec["id"]] = usage
    assert len(set(usages.values())) == 7  # a usage is occurrence data: one per wall ...
    assert len({u.ForLayerSet for u in usages.values()}) == 2  # ... on the one layer set of its thickness
    assert sorted(t.Name for t in f.by_type("IfcWallType")) == ["Wall 150 mm", "Wall 300 mm"]
    assert len(ifcopenshell.util.element.get_types(ifcopenshell.util.element.get_type(walls["w0-0"]))) == 6
    for slab in f.by_type("IfcSlab"):
        usage = ifcopenshell.util.element.get_material(slab)
        assert (usage.LayerSetDirection, usage.DirectionSense, usage.OffsetFromReferenceLine) == ("AXIS3", "POSITIVE", 0.0)
        assert [layer.LayerThickness for layer in usage.ForLayerSet.MaterialLayers] == pytest.approx([0.3])
        slab_type = ifcopenshell.util.element.get_type(slab)
        assert (slab_type.is_a(), slab_type.PredefinedType, slab_type.Name) == ("IfcSlabType", "FLOOR", "Floor 300 mm")
    assert f.by_type("IfcCovering")[0].HasAssociations == ()  # a ceiling finish: no layers claimed


@pytest.mark.parametrize("step, names", [
    (0.01, {"Wall 150 mm": 3, "Wall 300 mm": 1}),
    (0.0, {"Wall 148.4 mm": 1, "Wall 149.7 mm": 1, "Wall 150.2 mm": 1, "Wall 296.1 mm": 1}),
])
def test_walls_are_typed_and_written_at_their_thickness_rounded_to_the_type_step(tmp_path, step, names):
    """Fitted thicknesses differ by tenths of a millimetre; a modeller edits walls by a few types. Each wall is
    written at its type's thickness (the Body, the layer set, the quantities) and keeps its fitted one in
    Orthobim_Fit; a step of 0 keeps the fitted thickness, one type per thickness."""
    fitted = [0.1484, 0.1497, 0.1502, 0.2961]
    walls = [{"id": f"w{k}", "storey": 0, "start": [0.0, 3.0 * k], "end": [4.0, 3.0 * k], "thickness": t,
              "height": 3.0, "base": 0.0, "spaces": [-1, -1]} for k, t in enumerate(fitted)]
    model = {"storeys": [{"id": 0, "floor": 0.0, "ceiling": 3.0}], "walls": walls}
    path = tmp_path / "model.ifc"
    write_ifc(model, path, "typed", settings=settings(ExportIfc, type_step=step))
    f = ifcopenshell.open(str(path))
    types = {t.Name: len(ifcopenshell.util.element.get_types(t)) for t in f.by_type("IfcWallType")}
    assert types == names
    for wall in f.by_type("IfcWall"):
        t = fitted[int(wall.Name[1:])]
        typed = round(t, 2) if step else t
        usage = ifcopenshell.util.element.get_material(wall)
        assert [layer.LayerThickness for layer in usage.ForLayerSet.MaterialLayers] == pytest.approx([typed])
        profile = next(r for r in wall.Representation.Representations if r.RepresentationIdentifier == "Body").Items[0].SweptArea
        assert profile.YDim == pytest.approx(typed)
        assert usage.OffsetFromReferenceLine == pytest.approx(-typed / 2)
        props = ifcopenshell.util.element.get_psets(wall)
        assert props["Qto_WallBaseQuantities"]["Width"] == pytest.approx(typed)
        assert props["Orthobim_Fit"]["Thickness"] == pytest.approx(t)
    assert validate_ifc(path) == []


def test_the_model_meets_its_ids(written):
    path, _, _ = written
    report = check_ids(path, IDS)
    assert (report["passed"], report["failed"]) == (True, 0)
    assert {s["name"]: (s["passed"], s["applicable"], s["failed"]) for s in report["specifications"]} == {
        "Walls are on a storey": (True, 7, 0),
        "Walls are layered": (True, 7, 0),
        "Walls say whether they are external": (True, 7, 0),
        "Walls have base quantities": (True, 7, 0),
        "Spaces have a name": (True, 2, 0),
        "Spaces have a net floor area": (True, 2, 0),
        "Slabs are on a storey and layered": (True, 2, 0),
        "Openings void a wall": (True, 2, 0),
        "Doors and windows fill an opening in a wall": (True, 2, 0),
        orthobim.ifc.FILLED_OPENINGS: (True, 2, 0),
    }
    assert check_ids(path, IDS) == report  # no times, no paths: the same file, the same report


def _drop_wall_pset(f):
    import ifcopenshell.api.pset

    wall = _by_name(f, "IfcWall")["w0-3"]
    pset = f.by_id(ifcopenshell.util.element.get_psets(wall)["Pset_WallCommon"]["id"])
    ifcopenshell.api.pset.remove_pset(f, product=wall, pset=pset)


def _plain_material(f):
    """w0-3 made of the bare material, not a layer set (its own material hides its type's)."""
    import ifcopenshell.api.material

    material = next(m for m in f.by_type("IfcMaterial") if m.Name == orthobim.ifc.UNKNOWN_MATERIAL)
    ifcopenshell.api.material.assign_material(f, products=[_by_name(f, "IfcWall")["w0-3"]], material=material)


def _remove_door(f):
    import ifcopenshell.api.root

    ifcopenshell.api.root.remove_product(f, product=f.by_type("IfcDoor")[0])


@pytest.mark.parametrize("damage, spec, elements", [
    (_drop_wall_pset, "Walls say whether they are external", ["IfcWall w0-3"]),
    (_plain_material, "Walls are layered", ["IfcWall w0-3"]),
    (_remove_door, orthobim.ifc.FILLED_OPENINGS, ["IfcOpeningElement w0-6/opening 0"]),
], ids=["no-IsExternal", "no-layer-set", "unfilled-opening"])
def test_the_ids_check_fails_a_model_that_breaks_one_promise(tmp_path, written, damage, spec, elements):
    _, f, _ = written
    damage(f)
    path = tmp_path / "broken.ifc"
    f.write(str(path))
    report = check_ids(path, IDS)
    assert (report["passed"], report["failed"]) == (False, 1)
    failing = [s for s in report["specifications"] if not s["passed"]]
    assert [(s["name"], s["failed"]) for s in failing] == [(spec, 1)]
    assert [e for r in failing[0]["requirements"] for e in r["elements"]] == elements
    assert spec in orthobim.ifc.ids_failures(report) and elements[0] in orthobim.ifc.ids_failures(report)


def test_a_missing_or_broken_ids_file_is_refused(tmp_path, written):
    path, _, _ = written
    with pytest.raises(ScanReadError, match="does not exist"):
        check_ids(path, tmp_path / "none.ids")
    bad = tmp_path / "bad.ids"
    bad.write_text('<ids:ids xmlns:ids="http://standards.buildingsmart.org/IDS"><ids:info/></ids:ids>')
    with pytest.raises(ScanReadError, match="bad.ids is not a valid IDS 1.0 file"):
        check_ids(path, bad)


def test_psets_hold_the_fitted_values(written, two_room_model):
    _, f, _ = written
    walls = _by_name(f, "IfcWall")
    psets = ifcopenshell.util.element.get_psets(walls["w0-0"])
    fit = psets["Orthobim_Fit"]
    assert fit["Length"] == pytest.approx(4.0)
    assert (fit["Thickness"], fit["Height"], fit["Base"]) == pytest.approx((0.3, 3.1, 0.0))
    assert (fit["FaceHeightA"], fit["FaceHeightB"]) == pytest.approx((2.8, 3.1))
    assert fit["Residual"] == pytest.approx(0.004)
    assert fit["SupportPoints"] == 1234
    assert psets["Pset_WallCommon"]["IsExternal"] is True
    assert "LoadBearing" not in psets["Pset_WallCommon"]  # unknown from a scan: not guessed
    assert psets["Qto_WallBaseQuantities"]["Length"] == pytest.approx(4.0)
    shared = ifcopenshell.util.element.get_psets(walls["w0-6"])
    assert shared["Pset_WallCommon"]["IsExternal"] is False
    assert shared["Orthobim_Fit"]["Thickness"] == pytest.approx(0.15)
    # a wall without residual and n_points simply has no such properties
    assert "Residual" not in ifcopenshell.util.element.get_psets(walls["w0-1"])["Orthobim_Fit"]
    # how each thickness was found: measured at the window reveals, assumed, or not recorded
    provenance = {name: ifcopenshell.util.element.get_psets(walls[name]).get("Orthobim_Provenance")
                  for name in ("w0-0", "w0-1", "w0-2")}
    assert provenance["w0-0"] == {"ThicknessSource": "reveals", "ThicknessMeasured": True, "id": provenance["w0-0"]["id"]}
    assert provenance["w0-1"]["ThicknessSource"] == "assumed" and provenance["w0-1"]["ThicknessMeasured"] is False
    assert provenance["w0-2"] is None

    corridor = ifcopenshell.util.element.get_psets(_by_name(f, "IfcSpace")["2"])
    assert corridor["Qto_SpaceBaseQuantities"]["NetFloorArea"] == pytest.approx(15.0)
    assert corridor["Qto_SpaceBaseQuantities"]["Height"] == pytest.approx(2.75)
    assert corridor["Orthobim_Space"]["Kind"] == "corridor"
    assert (corridor["Orthobim_Space"]["Floor"], corridor["Orthobim_Space"]["Ceiling"]) == pytest.approx((0.0, 2.75))
    # its ceiling was not seen: the height is its walls' top, and the file says so
    assert (corridor["Orthobim_Space"]["CeilingSource"], corridor["Orthobim_Space"]["CeilingMeasured"]) == ("walls", False)
    assert "CeilingSource" not in ifcopenshell.util.element.get_psets(_by_name(f, "IfcSpace")["1"])["Orthobim_Space"]
    storey = ifcopenshell.util.element.get_psets(f.by_type("IfcBuildingStorey")[0])
    assert storey["Orthobim_Storey"]["Elevation"] == 0.0
    assert storey["Qto_BuildingStoreyBaseQuantities"]["GrossHeight"] == pytest.approx(3.4)


def test_globalids_are_stable_unique_and_derived_from_ids(tmp_path, two_room_model, written):
    _, first, _ = written
    path = tmp_path / "again.ifc"
    write_ifc(two_room_model, path, DATASET, settings=SETTINGS)
    second = ifcopenshell.open(str(path))
    ids_first = sorted(e.GlobalId for e in first.by_type("IfcRoot"))
    assert ids_first == sorted(e.GlobalId for e in second.by_type("IfcRoot"))
    assert len(set(ids_first)) == len(ids_first)
    assert _by_name(first, "IfcWall")["w0-6"].GlobalId == stable_guid(DATASET, "wall", "w0-6")
    assert ifcopenshell.guid.expand(stable_guid(DATASET, "wall", "w0-6"))  # a well-formed IFC GUID
    other = tmp_path / "other.ifc"
    write_ifc(two_room_model, other, "another-dataset", settings=SETTINGS)
    assert not set(ids_first) & {e.GlobalId for e in ifcopenshell.open(str(other)).by_type("IfcRoot")}


@pytest.mark.slow
def test_same_model_gives_the_same_bytes_even_in_another_process(tmp_path, two_room_model):
    from orthobim.io import write_json

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    write_ifc(two_room_model, tmp_path / "a" / "model.ifc", DATASET, settings=SETTINGS)
    write_ifc(two_room_model, tmp_path / "b" / "model.ifc", DATASET, settings=SETTINGS)
    first = (tmp_path / "a" / "model.ifc").read_bytes()
    assert first == (tmp_path / "b" / "model.ifc").read_bytes()
    # ifcopenshell.api builds some lists from sets; another process (another hash seed) must agree
    write_json(tmp_path / "model.json", two_room_model)
    code = ("import sys; from orthobim.io import read_json; from orthobim.ifc import ExportIfc, write_ifc; "
            "write_ifc(read_json(sys.argv[1]), sys.argv[2], sys.argv[3], settings=ExportIfc.from_params())")
    (tmp_path / "c").mkdir()
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "model.json"), str(tmp_path / "c" / "model.ifc"), DATASET],
                   check=True, env=env, cwd=ROOT)
    assert (tmp_path / "c" / "model.ifc").read_bytes() == first
    assert b"1970-01-01T00:00:00" in first


@pytest.mark.parametrize("align", [False, True], ids=["no-frame", "model-frame"])
def test_rotated_georeferenced_walls_come_back_to_the_scan_coordinates(tmp_path, two_room_model, align):
    """The IFC file is placed in the frame model.json carries (fit_model's), not one of its own."""
    model = _transformed(two_room_model, 30.0, (690000.0, 5335000.0, 500.0))
    model["crs"] = "EPSG:25832"
    if align:  # as fit_model writes it: the Manhattan rotation and a whole-metre origin
        model["frame"] = {"rotation": math.radians(30.0), "rotation_deg": 30.0, "origin": [690000.0, 5335000.0, 499.0]}
    path = tmp_path / "geo.ifc"
    write_ifc(model, path, DATASET, settings=SETTINGS)
    f = ifcopenshell.open(str(path))
    if align:  # EXPRESS rules take seconds; the rotated map conversion is checked once
        assert validate_ifc(path) == []
    assert f.by_type("IfcProjectedCRS")[0].Name == "EPSG:25832"
    conv = f.by_type("IfcMapConversion")[0]
    if align:  # the frame's origin in plan; heights from the ground floor, as BIM tools expect
        assert (conv.Eastings, conv.Northings, conv.OrthogonalHeight) == (690000.0, 5335000.0, 500.0)
    else:  # the plan's minimum corner (-2.5 m east after the 30 degree turn) to the nearest metre
        assert (conv.Eastings, conv.Northings, conv.OrthogonalHeight) == (689998.0, 5335000.0, 500.0)
    if align:
        assert (conv.XAxisAbscissa, conv.XAxisOrdinate) == pytest.approx((math.sqrt(3) / 2, 0.5))
    else:
        assert (conv.XAxisAbscissa, conv.XAxisOrdinate) == (1.0, 0.0)
    # no placement or geometry carries the large numbers
    assert max(abs(c) for p in f.by_type("IfcCartesianPoint") for c in p.Coordinates) < 100.0
    walls = _by_name(f, "IfcWall")
    for spec in model["walls"]:
        wall = walls[spec["id"]]
        expected = np.array([[*spec["start"], spec["base"]], [*spec["end"], spec["base"]]])
        assert np.abs(_world_axis(f, wall) - expected).max() < 1e-3
        # and ifcopenshell's own georeferencing reader agrees on the placement
        world = ifcopenshell.util.geolocation.auto_local2global(
            f, ifcopenshell.util.placement.get_local_placement(wall.ObjectPlacement))
        assert np.abs(world[:3, 3] - expected[0]).max() < 1e-3
        if align:  # 30 degrees taken out: every wall runs along a local axis
            x_dir = ifcopenshell.util.placement.get_local_placement(wall.ObjectPlacement)[:2, 0]
            assert np.abs(x_dir).max() == pytest.approx(1.0, abs=1e-9)
    storey = f.by_type("IfcBuildingStorey")[0]
    assert storey.Elevation + f.by_type("IfcBuilding")[0].ElevationOfRefHeight == pytest.approx(500.0)


def test_given_origin_is_used(tmp_path, two_room_model):
    path = tmp_path / "o.ifc"
    write_ifc(two_room_model, path, DATASET, settings=SETTINGS, origin=(-10.0, -20.0, -1.0))
    f = ifcopenshell.open(str(path))
    conv = f.by_type("IfcMapConversion")[0]
    assert (conv.Eastings, conv.Northings, conv.OrthogonalHeight) == (-10.0, -20.0, -1.0)
    wall = _by_name(f, "IfcWall")["w0-2"]
    assert _world_axis(f, wall) == pytest.approx(np.array([[7, 0, 0], [7, 5, 0]]))
    assert f.by_type("IfcProjectedCRS")[0].Name == orthobim.ifc.PLACEHOLDER_CRS


def test_model_without_walls_fails_clearly_and_writes_nothing(tmp_path, two_room_model):
    model = dict(two_room_model, walls=[], openings=[])  # (an opening in a missing wall is refused on reading)
    path = tmp_path / "empty.ifc"
    with pytest.raises(EmptyInputError, match="no walls"):
        write_ifc(model, path, DATASET, settings=SETTINGS)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: m["walls"][0].update(spaces=[9, -1]), "bounds space 9"),
        (lambda m: m["walls"][0].update(thickness=0.0), "thickness"),
        (lambda m: m["walls"][0].update(end=m["walls"][0]["start"]), "start == end"),
        (lambda m: m["walls"][1].update(id="w0-0"), "two walls have id"),
        (lambda m: m["walls"][0].update(storey=5), "storey 5"),
        (lambda m: m["slabs"][0].update(top=-0.3), "not above bottom"),
        (lambda m: m["spaces"][0].update(polygon=[[0, 0], [4, 5], [4, 0], [0, 5]]), "invalid polygon"),
        (lambda m: m["openings"][0].update(centre=[2.0, 2.5]), "off wall"),
        (lambda m: m["walls"][0].pop("height"), "has no 'height'"),
    ],
    ids=["unknown-space", "zero-thickness", "zero-length", "duplicate-id", "unknown-storey",
         "flat-slab", "bow-tie", "opening-off-wall", "missing-key"],
)
def test_broken_models_are_refused_with_the_reason(tmp_path, two_room_model, change, message):
    change(two_room_model)
    path = tmp_path / "x.ifc"
    with pytest.raises(ModelError, match=message):
        write_ifc(two_room_model, path, DATASET, settings=SETTINGS)
    assert not path.exists()


def test_two_storeys_get_their_elevations(tmp_path, two_room_model):
    upper = _transformed(two_room_model, 0.0, (0.0, 0.0, 3.4))
    model = copy.deepcopy(two_room_model)
    model["storeys"].append({"id": 1, "elevation": 3.4, "height": 3.2})
    for kind in ("walls", "spaces", "slabs"):
        for item in upper[kind]:
            item["storey"] = 1
            item["id"] = f"{item['id']}-up" if isinstance(item["id"], str) else item["id"] + 10
            if kind == "walls":
                item["spaces"] = [s + 10 if s >= 0 else s for s in item["spaces"]]
            if kind == "slabs":
                item["space"] += 10
            model[kind].append(item)
    path = tmp_path / "two.ifc"
    counts = write_ifc(model, path, DATASET, settings=SETTINGS)
    # the openings are the lower storey's only: its door bounds both rooms, its window one
    assert (counts["storeys"], counts["walls"], counts["spaces"], counts["boundaries"]) == (2, 14, 4, 24 + 3)
    f = ifcopenshell.open(str(path))
    storeys = _by_name(f, "IfcBuildingStorey")
    assert {name: s.Elevation for name, s in storeys.items()} == pytest.approx({"Storey 0": 0.0, "Storey 1": 3.4})
    upper_storey = storeys["Storey 1"]
    assert ifcopenshell.util.placement.get_local_placement(upper_storey.ObjectPlacement)[2, 3] == pytest.approx(3.4)
    wall = _by_name(f, "IfcWall")["w0-6-up"]
    assert ifcopenshell.util.element.get_container(wall) == upper_storey
    assert _world_axis(f, wall)[:, 2] == pytest.approx([3.4, 3.4])
    assert sorted(b.RelatingSpace.Name for b in wall.ProvidesBoundaries) == ["11", "12"]
    # the same structure as the one-storey file, whose EXPRESS rules are checked above
    assert validate_ifc(path, express_rules=False) == []


@pytest.mark.slow
def test_stage_writes_the_file_and_refuses_no_walls(tmp_path, two_room_model):
    from orthobim.io import write_json

    write_json(tmp_path / "model.json", two_room_model)
    run = [sys.executable, str(ROOT / "stages" / "export_ifc.py")]
    picture = tmp_path / "out" / "m.png"
    done = subprocess.run(run + [str(tmp_path / "model.json"), str(tmp_path / "out" / "m.ifc"), "--name", DATASET,
                                 "--picture", str(picture)], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "7 walls" in done.stderr and "valid IFC4" in done.stderr
    assert (tmp_path / "out" / "m.ifc").is_file()
    # the picture is drawn from the file: every element the IFC holds triangulated, the ceilings left out
    assert f"{picture}: Storey 0 at +0.00 m: 7 walls, 1 door, 1 window, 2 slabs" in done.stderr
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    write_json(tmp_path / "empty.json", dict(two_room_model, walls=[], openings=[]))
    done = subprocess.run(run + [str(tmp_path / "empty.json"), str(tmp_path / "out" / "e.ifc"), "--name", DATASET],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "no walls" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out" / "e.ifc").exists()


@pytest.mark.slow
def test_stage_checks_the_ids_writes_its_report_and_fails_as_params_say(tmp_path, two_room_model):
    import json

    import yaml

    from orthobim.io import write_json

    write_json(tmp_path / "model.json", two_room_model)
    run = [sys.executable, str(ROOT / "stages" / "export_ifc.py"), str(tmp_path / "model.json"), str(tmp_path / "m.ifc"),
           "--name", DATASET, "--ids-report", str(tmp_path / "ids.json")]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(run + ["--ids", str(IDS)], capture_output=True, text=True, cwd=ROOT, env=env)
    assert done.returncode == 0, done.stderr
    assert "meets all 10 specifications" in done.stderr
    report = json.loads((tmp_path / "ids.json").read_text())
    assert report["passed"] is True and len(report["specifications"]) == 10

    # an IDS that asks for what a scan cannot tell, LoadBearing: every wall breaks it
    asks_more = IDS.read_text().replace(
        "<ids:baseName><ids:simpleValue>IsExternal</ids:simpleValue></ids:baseName>\n        </ids:property>",
        "<ids:baseName><ids:simpleValue>IsExternal</ids:simpleValue></ids:baseName>\n        </ids:property>\n"
        "        <ids:property><ids:propertySet><ids:simpleValue>Pset_WallCommon</ids:simpleValue></ids:propertySet>"
        "<ids:baseName><ids:simpleValue>LoadBearing</ids:simpleValue></ids:baseName></ids:property>")
    assert asks_more != IDS.read_text()
    (tmp_path / "more.ids").write_text(asks_more)
    done = subprocess.run(run + ["--ids", str(tmp_path / "more.ids")], capture_output=True, text=True, cwd=ROOT, env=env)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    error = done.stderr.splitlines()[-1]  # after the stage's log lines, one line says why
    assert error.startswith("export_ifc: error: ") and "error" not in done.stderr.replace(error, "")
    assert "breaks 1 of 10 specifications" in error and "ids.json" in error
    assert "'Walls say whether they are external' (7 of 7: IfcWall w0-0, IfcWall w0-1, IfcWall w0-2, ...)" in error
    report = json.loads((tmp_path / "ids.json").read_text())  # written before the stage stops: it says why
    failing = [s for s in report["specifications"] if not s["passed"]]
    assert [(s["name"], s["failed"]) for s in failing] == [("Walls say whether they are external", 7)]

    # on_ids_failure: warn logs it and goes on (params.yaml is read from where the stage runs)
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["export_ifc"]["on_ids_failure"] = "warn"
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    done = subprocess.run(run + ["--ids", str(tmp_path / "more.ids")], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr
    assert "breaks 1 of 10 specifications" in done.stderr and "error" not in done.stderr


def test_docstring_examples():
    assert doctest.testmod(orthobim.ifc).failed == 0


def test_storeys_as_separate_levels_writes_them(tmp_path, two_room_model):
    """fit_model passes separate_levels' storey table on: ``floor`` and ``ceiling``, no height."""
    two_room_model["storeys"] = [{"id": 0, "floor": 0.0, "ceiling": 2.8, "n_points": 5000}]
    path = tmp_path / "m.ifc"
    write_ifc(two_room_model, path, DATASET, settings=SETTINGS)
    f = ifcopenshell.open(str(path))
    storey = f.by_type("IfcBuildingStorey")[0]
    assert storey.Elevation == 0.0
    # the top storey's height reaches its highest element: the ceilings' tops at 3.1 m
    height = ifcopenshell.util.element.get_psets(storey)["Qto_BuildingStoreyBaseQuantities"]["GrossHeight"]
    assert height == pytest.approx(3.1)


def test_slabs_without_ids_a_roof_and_storey_wide_floors(tmp_path, two_room_model):
    """The simulator's shape: slabs without ids, one floor under the storey, a roof over it."""
    model = two_room_model
    model["slabs"] = [
        {"storey": 0, "kind": "floor", "space": None, "polygon": _rect(-0.15, -0.15, 7.15, 5.15), "top": 0.0, "bottom": -0.3},
        {"storey": 0, "kind": "ceiling", "space": 1, "polygon": _rect(0.15, 0.15, 3.925, 4.85), "top": 2.82, "bottom": 2.8},
        {"storey": 0, "kind": "ceiling", "space": None, "polygon": _rect(-0.15, -0.15, 7.15, 5.15), "top": 3.4, "bottom": 3.1},
    ]
    path = tmp_path / "m.ifc"
    counts = write_ifc(model, path, DATASET, settings=SETTINGS)
    assert (counts["slabs"], counts["coverings"]) == (2, 1)
    f = ifcopenshell.open(str(path))
    slabs = _by_name(f, "IfcSlab")
    predefined = {name: ifcopenshell.util.element.get_predefined_type(s) for name, s in slabs.items()}
    assert predefined == {"s0-all-floor": "FLOOR", "s0-all-ceiling": "ROOF"}
    assert {name: ifcopenshell.util.element.get_type(s).Name for name, s in slabs.items()} == {
        "s0-all-floor": "Floor 300 mm", "s0-all-ceiling": "Roof 300 mm"}
    assert slabs["s0-all-floor"].GlobalId == stable_guid(DATASET, "slab", "s0-all-floor")
    bounded = {s.Name: sorted(b.RelatedBuildingElement.Name for b in s.BoundedBy
                        if b.RelatedBuildingElement.is_a("IfcSlab") or b.RelatedBuildingElement.is_a("IfcCovering"))
               for s in f.by_type("IfcSpace")}
    # room 1 has its own ceiling under the roof; corridor 2 sees the roof directly
    assert bounded == {"1": ["s0-1-ceiling", "s0-all-floor"], "2": ["s0-all-ceiling", "s0-all-floor"]}
    assert validate_ifc(path, express_rules=False) == []


def test_the_simulators_reference_model_exports(tmp_path):
    """A small rotated, georeferenced reference building from the scanner simulator."""
    yaml = pytest.importorskip("yaml")
    layout = pytest.importorskip("orthobim.synth.layout")
    synth_params = pytest.importorskip("orthobim.synth.params")
    reference = pytest.importorskip("orthobim.synth.reference")
    group = yaml.safe_load((ROOT / "params.yaml").read_text())["synthesize"]
    building = synth_params.BuildingParams.from_mapping(
        {"seed": 7, "storeys": 1, "rooms": 4, "size": [12.0, 8.0], "rotation": 20.0,
         "offset": [690000.0, 5335000.0, 500.0]})
    plan = layout.make_layout(building, synth_params.LayoutParams.from_mapping(group["layout"]),
                              np.random.default_rng(building.seed))
    model = reference.build_reference(plan, [], building)
    model["name"] = "sim"
    path = tmp_path / "sim.ifc"
    counts = write_ifc(model, path, DATASET, settings=SETTINGS, rotation=math.radians(model["transform"]["rotation"]))
    assert counts["walls"] == len(model["walls"]) and counts["spaces"] == len(model["spaces"])
    assert validate_ifc(path, express_rules=False) == []
    f = ifcopenshell.open(str(path))
    walls = _by_name(f, "IfcWall")
    for spec in model["walls"]:
        expected = np.array([[*spec["start"], spec["base"]], [*spec["end"], spec["base"]]])
        assert np.abs(_world_axis(f, walls[spec["id"]]) - expected).max() < 1e-3
    for space in f.by_type("IfcSpace"):  # every room is closed below and above
        kinds = {b.RelatedBuildingElement.is_a() for b in space.BoundedBy}
        assert {"IfcWall", "IfcSlab", "IfcCovering"} <= kinds
    assert all(b.ConnectionGeometry is not None for b in f.by_type("IfcRelSpaceBoundary"))


def test_export_uses_the_frame_in_model_json(tmp_path, two_room_model):
    """model.json's frame, 30 degrees at (690000, 5335000), is the file's map conversion; no estimate of its own."""
    from orthobim.io import write_json
    from orthobim.model import read_model

    model = _transformed(two_room_model, 30.0, (690000.0, 5335000.0, 500.0))
    # a frame that no wall direction would suggest: what is written must be read, not re-estimated
    model["frame"] = {"rotation": math.radians(30.0), "rotation_deg": 30.0, "origin": [690000.0, 5335000.0, 480.0]}
    write_json(tmp_path / "model.json", model)
    path = tmp_path / "geo.ifc"
    write_ifc(read_model(tmp_path / "model.json"), path, DATASET, settings=SETTINGS)
    conv = ifcopenshell.open(str(path)).by_type("IfcMapConversion")[0]
    assert (conv.Eastings, conv.Northings, conv.OrthogonalHeight) == (690000.0, 5335000.0, 500.0)
    assert (conv.XAxisAbscissa, conv.XAxisOrdinate) == (math.cos(math.radians(30.0)), math.sin(math.radians(30.0)))
    model["frame"]["rotation"] = math.radians(31.0)
    write_json(tmp_path / "model.json", model)
    write_ifc(read_model(tmp_path / "model.json"), path, DATASET, settings=SETTINGS)
    conv = ifcopenshell.open(str(path)).by_type("IfcMapConversion")[0]
    assert conv.XAxisOrdinate == math.sin(math.radians(31.0))


def test_an_opening_beyond_its_wall_is_refused(tmp_path, two_room_model):
    two_room_model["openings"] = [{"wall": "w0-6", "kind": "door", "position": 5.5, "width": 0.9, "sill": 0.0, "head": 2.1}]
    with pytest.raises(ModelError, match="opening #0 lies 5.50 m along wall 'w0-6', which is 5.00 m long"):
        write_ifc(two_room_model, tmp_path / "x.ifc", DATASET, settings=SETTINGS)
