"""The building model module: its files round-trip, and a bad file is refused naming the field."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box

from orthobim.errors import ModelError
from orthobim.frame import Frame, rotate_xy
from orthobim.io import write_json
from orthobim.model import (
    BuildingModel,
    Footprint,
    Opening,
    Plan,
    model_from_geojson,
    read_floorplan,
    read_footprints,
    read_model,
    write_floorplan,
    write_footprints,
    write_model,
    write_model_geojson,
)

GEO = Frame(rotation=math.radians(30.0), origin=(690000.0, 5335000.0, 499.0))


def _xy(frame, x, y):
    return frame.to_world(np.array([x, y], dtype=np.float64)).tolist()


def _model_dict(frame=GEO) -> dict:
    """Two rooms (4 x 5 m and 3 x 5 m) side by side, built in ``frame`` as fit_model writes them."""
    def wall(wid, a, b, spaces, thickness=0.3):
        return {"id": wid, "spaces": spaces, "exterior": -1 in spaces, "thickness": thickness,
                "thickness_source": "faces", "storey": 0, "start": _xy(frame, *a), "end": _xy(frame, *b),
                "length": float(np.hypot(*np.subtract(b, a))), "height": 3.1, "base": 500.0,
                "face_heights": [2.8, None], "n_points": 120, "residual": None, "line": "s0-y0",
                "start_line": "s0-x1", "end_line": "s0-x2"}

    def ring(x0, y0, x1, y1):
        return [_xy(frame, x, y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]

    return {
        "name": "two rooms",
        "frame": frame.to_dict(),
        "storeys": [{"id": 0, "floor": 500.0, "ceiling": 503.0, "viewpoint": [1.0, 2.0, 3.0], "n_points": 10}],
        "walls": [wall("s0-w0", (0, 0), (4, 0), [1, -1]), wall("s0-w1", (4, 0), (7, 0), [2, -1]),
                  wall("s0-w2", (4, 0), (4, 5), [1, 2], thickness=0.15)],
        "spaces": [
            {"id": 1, "storey": 0, "polygon": ring(0.15, 0.15, 3.925, 4.85), "centreline_polygon": ring(0, 0, 4, 5),
             "floor": 500.0, "ceiling": 502.8, "area": 17.6},
            {"id": 2, "storey": 0, "polygon": ring(4.075, 0.15, 6.85, 4.85), "centreline_polygon": ring(4, 0, 7, 5),
             "floor": 500.0, "ceiling": 502.75, "area": 13.0},
        ],
        "slabs": [{"id": "s0-1-floor", "storey": 0, "kind": "floor", "space": 1, "polygon": ring(0.15, 0.15, 3.925, 4.85),
                   "top": 500.0, "bottom": 499.7}],
        "openings": [],
        "fit": {"storeys": {"0": {"walls": 3}}},
    }


# --- round trips through files -------------------------------------------------------------------


def test_model_json_round_trips_exactly(tmp_path):
    data = _model_dict()
    model = BuildingModel.from_dict(data)
    path = tmp_path / "model.json"
    write_model(path, model)
    assert json.loads(path.read_text()) == data  # the file is the JSON form, key for key
    back = read_model(path)
    assert back == model and back.frame == GEO and back.openings == ()
    write_model(tmp_path / "again.json", back)
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()


def test_model_geojson_round_trips(tmp_path):
    model = BuildingModel.from_dict(_model_dict())
    write_model_geojson(tmp_path / "model.geojson", model)
    rows = model_from_geojson(json.loads((tmp_path / "model.geojson").read_text()))
    assert [(w["wall"], w["start"], w["end"], w["thickness"]) for w in rows["walls"]] == [
        (w.id, w.start, w.end, w.thickness) for w in model.walls]
    assert [(s["space"], tuple(map(tuple, s["polygon"])), s["area"]) for s in rows["spaces"]] == [
        (s.id, s.polygon, s.area) for s in model.spaces]


def test_footprints_round_trip(tmp_path):
    footprints = {3: Footprint(storey=0, polygon=box(0.0, 0.0, 4.0, 5.0), n_points=1200, pinned=(True, False)),
                  7: Footprint(storey=1, polygon=Polygon([(0, 0), (6, 0), (6, 3), (3, 3), (3, 6), (0, 6)]), n_points=99)}
    path = tmp_path / "footprints.geojson"
    write_footprints(path, footprints, GEO)
    frame, back = read_footprints(path)
    assert frame == GEO and set(back) == {3, 7}
    for s, f in footprints.items():
        assert (back[s].storey, back[s].n_points, back[s].pinned) == (f.storey, f.n_points, f.pinned)
        assert back[s].polygon.equals_exact(f.polygon, 0.0)
    # the features are in the scan's coordinates, where QGIS shows the scan
    corner = json.loads(path.read_text())["features"][0]["geometry"]["coordinates"][0][0]
    assert corner == pytest.approx(GEO.to_world(np.array([4.0, 0.0])).tolist())


def test_floorplan_round_trips(tmp_path):
    plan = Plan(
        storey=0,
        lines=[{"id": "s0-y0", "axis": 0, "coord": 0.0}, {"id": "s0-x1", "axis": 1, "coord": 0.0},
               {"id": "s0-x2", "axis": 1, "coord": 4.0}],
        walls=[{"id": "s0-w0", "line": 0, "start_line": 1, "end_line": 2, "spaces": [1, -1], "exterior": True,
                "thickness": 0.3}],
        polygons={1: box(0.0, 0.0, 4.0, 5.0)},
    )
    path = tmp_path / "floorplan.geojson"
    write_floorplan(path, [plan], GEO, {1: {"floor": 500.0, "ceiling": 502.8}})
    frame, (back,) = read_floorplan(path)
    assert frame == GEO
    assert (back.storey, back.lines, back.walls) == (plan.storey, plan.lines, plan.walls)
    assert back.polygons[1].equals_exact(plan.polygons[1], 0.0)


def test_the_simulators_openings_read_as_position_sill_head():
    data = _model_dict(Frame(0.0, (0.0, 0.0, 0.0)))
    data["openings"] = [{"wall": "s0-w2", "storey": 0, "kind": "door", "centre": [4.0, 2.5], "width": 0.9,
                         "height": 2.1, "sill": 0.0}]
    (opening,) = BuildingModel.from_dict(data).openings
    assert opening == Opening(wall="s0-w2", kind="door", position=2.5, width=0.9, sill=0.0, head=2.1)
    assert opening.extra == {"storey": 0}


# --- bad files ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda m: m["walls"][1].pop("thickness"), "wall 's0-w1' has no 'thickness'"),
        (lambda m: m["walls"][0].update(start=[1.0, 2.0, 3.0]), "wall 's0-w0' has start=[1.0, 2.0, 3.0]"),
        (lambda m: m["walls"][0].update(height="3.1"), "wall 's0-w0' has height='3.1'"),
        (lambda m: m["walls"][0].update(spaces=[1, "x"]), "wall 's0-w0' has spaces="),
        (lambda m: m["spaces"][0].pop("polygon"), "space 1 has no 'polygon'"),
        (lambda m: m["spaces"][1].update(polygon=[1, 2, 3]), "space 2 has polygon of shape (3,)"),
        (lambda m: m["storeys"][0].pop("floor"), "storey 0 has no 'floor'"),
        (lambda m: m["slabs"][0].update(kind="roof"), "slab 's0-1-floor' has kind='roof'"),
        (lambda m: m["frame"].update(rotation="30"), "frame.rotation is '30'"),
        (lambda m: m["frame"].pop("origin"), "frame has no 'origin'"),
        (lambda m: m.update(walls={"s0-w0": {}}), "has walls of type dict"),
        (lambda m: m["walls"].append(dict(m["walls"][0])), "two walls have id 's0-w0'"),
        (lambda m: m["openings"].append({"wall": "nope", "kind": "door", "position": 1.0, "width": 0.9,
                                         "sill": 0.0, "head": 2.1}), "opening #0 is in wall 'nope'"),
    ],
    ids=["missing-key", "wrong-shape", "wrong-type", "bad-space-id", "missing-polygon", "flat-polygon",
         "missing-elevation", "unknown-kind", "frame-type", "frame-key", "walls-not-a-list", "duplicate-id",
         "unknown-wall"],
)
def test_a_bad_model_file_names_the_file_and_the_field(tmp_path, change, field):
    data = _model_dict()
    change(data)
    path = tmp_path / "model.json"
    write_json(path, data)
    with pytest.raises(ModelError) as info:
        read_model(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and field in message and "\n" not in message


@pytest.mark.parametrize(
    "writer, change, field",
    [
        ("footprints", lambda d: d["orthobim"]["footprints"]["3"].pop("storey"), "footprint '3' has no 'storey'"),
        ("footprints", lambda d: d.pop("orthobim"), "the file has no 'orthobim'"),
        ("floorplan", lambda d: d["orthobim"]["plans"][0]["walls"][0].update(line=9), "has line=9"),
        ("floorplan", lambda d: d["orthobim"]["plans"][0]["lines"][0].update(axis=2), "has axis=2"),
    ],
)
def test_a_bad_plan_file_names_the_file_and_the_field(tmp_path, writer, change, field):
    path = tmp_path / f"{writer}.geojson"
    if writer == "footprints":
        write_footprints(path, {3: Footprint(storey=0, polygon=box(0, 0, 4, 5), n_points=10)}, GEO)
    else:
        plan = Plan(0, [{"id": "a", "axis": 0, "coord": 0.0}, {"id": "b", "axis": 1, "coord": 0.0},
                        {"id": "c", "axis": 1, "coord": 4.0}],
                    [{"id": "w", "line": 0, "start_line": 1, "end_line": 2, "spaces": [1, -1], "exterior": True,
                      "thickness": 0.3}], {1: box(0, 0, 4, 5)})
        write_floorplan(path, [plan], GEO, {})
    data = json.loads(path.read_text())
    change(data)
    write_json(path, data)
    with pytest.raises(ModelError, match=f"^{path}: .*") as info:
        (read_footprints if writer == "footprints" else read_floorplan)(path)
    assert field in str(info.value)


# --- the one rotation and the frame -------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(
    rotation=st.floats(-math.pi, math.pi),
    east=st.floats(100_000.0, 900_000.0),
    north=st.floats(4_000_000.0, 6_000_000.0),
    dx=st.floats(-500.0, 500.0),
    dy=st.floats(-500.0, 500.0),
    z=st.floats(-100.0, 3000.0),
)
def test_to_world_undoes_to_local_at_georeferenced_coordinates(rotation, east, north, dx, dy, z):
    frame = Frame(rotation=rotation, origin=(math.floor(east), math.floor(north), math.floor(z)))
    p = np.array([[east + dx, north + dy, z]])
    assert np.abs(frame.to_world(frame.to_local(p)) - p).max() <= 1e-9
    assert np.abs(frame.to_world(frame.to_local(p[:, :2])) - p[:, :2]).max() <= 1e-9


@settings(max_examples=100, deadline=None)
@given(angle=st.floats(-2 * math.pi, 2 * math.pi), xy=st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=2))
def test_rotate_xy_is_the_elementwise_formula_bit_for_bit(angle, xy):
    """c*x - s*y, s*x + c*y, never a (BLAS) matrix product: the outputs must not change in the last bit."""
    x, y = xy
    c, s = math.cos(angle), math.sin(angle)
    assert rotate_xy([[x, y]], angle).tolist() == [[c * x - s * y, s * x + c * y]]
    frame = Frame(angle, (0.0, 0.0, 0.0))
    assert frame.to_local(np.array([[x, y]])).tolist() == [[c * x + s * y, -s * x + c * y]]


def test_a_single_point_and_a_third_column():
    frame = Frame(math.pi / 2, (10.0, 20.0, 5.0))
    assert frame.to_world(np.array([1.0, 0.0, 2.0])) == pytest.approx([10.0, 21.0, 7.0])
    assert frame.to_local(np.array([10.0, 21.0])) == pytest.approx([1.0, 0.0])
