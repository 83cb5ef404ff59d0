"""The scanner simulator: determinism, exact ground truth, the final transform, layout invariants.

Scenes are tiny (one or two storeys of three rooms) and scanned on a coarse angular grid, so
the whole file runs in seconds; the values asserted are exact geometric facts of the
simulated building (a floor point lies on its storey's floor, a wall face carries the space
it faces), not snapshots.
"""

from __future__ import annotations

import importlib.util
import json
from collections import deque
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import shapely
import yaml
from shapely.geometry import Polygon, box

from orthobim.errors import ParamsError
from orthobim.io import dumps_json, read_json, read_points, write_points
from orthobim.schema import PointClass, numpy_dtype
from orthobim.synth import reference_geojson, synthesize
from orthobim.synth.layout import make_layout
from orthobim.synth.params import BuildingParams, LayoutParams
from orthobim.synth.reference import build_reference

LAYOUT = {
    "interior_wall_thickness": [0.10, 0.30],
    "exterior_wall_thickness": [0.25, 0.45],
    "ceiling_height": [2.6, 3.2],
    "slab_thickness": 0.30,
    "plenum": 0.15,
    "corridor_width": [1.6, 2.4],
    "min_room_width": 2.5,
    "l_shape_probability": 0.3,
    "corridor_bend_probability": 0.35,
    "door_width": 0.9,
    "door_height": 2.1,
    "clutter_per_m2": 0.12,
}
SCANNER = {
    "angular_step": 2.0,
    "min_elevation": -60.0,
    "station_height": 1.5,
    "station_height_jitter": 0.1,
    "area_per_station": 30.0,
    "max_range": 30.0,
    "range_noise": 0.004,
    "grazing_cutoff": 0.12,
    "outlier_fraction": 0.002,
    "blobs": 3,
    "blob_points": 400,
    "blob_distance": [25.0, 80.0],
}
TINY = {"seed": 7, "storeys": 1, "rooms": 3, "size": [10.0, 7.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
TWO_STOREYS = {"seed": 11, "storeys": 2, "rooms": 3, "size": [11.0, 8.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}

#: Distance within which a return lies on its surface: six standard deviations of range noise.
TOL = 6 * SCANNER["range_noise"] + 1e-4


@pytest.fixture(scope="module")
def tiny():
    return synthesize(TINY, LAYOUT, SCANNER)


@pytest.fixture(scope="module")
def two():
    return synthesize(TWO_STOREYS, LAYOUT, SCANNER)


def _scan_points(scene):
    """Returns of surfaces only (no mixed pixels, no blobs)."""
    return scene.points[scene.points["gt_class"] != PointClass.OUTLIER]


def _wall_frame(w):
    start, end = np.asarray(w["start"]), np.asarray(w["end"])
    d = (end - start) / np.linalg.norm(end - start)
    return start, d, np.array([-d[1], d[0]]), float(np.linalg.norm(end - start))


def _wall_coords(points, w):
    """Along (u), left of (v) and above the base of (h) wall ``w``, metres."""
    start, d, n, _ = _wall_frame(w)
    xy = points[["x", "y"]].to_numpy() - start
    return xy @ d, xy @ n, points["z"].to_numpy() - w["base"]


def _space_polygons(reference, storey=None):
    return {s["id"]: Polygon(s["polygon"]) for s in reference["spaces"] if storey is None or s["storey"] == storey}


# --------------------------------------------------------------------------------------------
# determinism


def test_same_seed_same_bytes(tiny, tmp_path):
    again = synthesize(TINY, LAYOUT, SCANNER)
    pd.testing.assert_frame_equal(tiny.points, again.points, check_exact=True)
    assert tiny.reference == again.reference
    write_points(tmp_path / "a.parquet", tiny.points)
    write_points(tmp_path / "b.parquet", again.points)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    assert dumps_json(tiny.reference) == dumps_json(again.reference)


def test_different_seed_differs(tiny):
    other = synthesize({**TINY, "seed": 8}, LAYOUT, SCANNER)
    assert len(other.points) != len(tiny.points) or not np.array_equal(other.points["x"], tiny.points["x"])
    assert [w["start"] for w in other.reference["walls"]] != [w["start"] for w in tiny.reference["walls"]]


def test_columns_have_schema_types(tiny):
    assert list(tiny.points.columns) == ["x", "y", "z", "intensity", "gt_class", "gt_space", "gt_storey"]
    for column in tiny.points.columns:
        assert tiny.points[column].dtype == numpy_dtype(column), column
    intensity = tiny.points["intensity"]
    assert intensity.between(0, 1).all() and intensity.std() > 0.05
    # a few hundred thousand returns from four stations at 2 degrees would be wrong
    assert 20_000 < len(tiny.points) < 200_000


# --------------------------------------------------------------------------------------------
# ground truth: every return lies on the element its label names


def test_floor_points_lie_on_their_storeys_floor(two):
    pts = _scan_points(two)
    floor = pts[pts["gt_class"] == PointClass.FLOOR]
    elevation = {s["id"]: s["elevation"] for s in two.reference["storeys"]}
    assert set(floor["gt_storey"]) == {0, 1}
    dz = floor["z"].to_numpy() - floor["gt_storey"].map(elevation).to_numpy()
    assert np.abs(dz).max() < TOL
    assert elevation[1] == pytest.approx(two.reference["storeys"][0]["height"])


def test_ceiling_points_lie_on_their_spaces_ceiling(two):
    pts = _scan_points(two)
    ceiling = pts[pts["gt_class"] == PointClass.CEILING]
    z = {s["id"]: s["ceiling"] for s in two.reference["spaces"]}
    assert (ceiling["gt_space"] >= 0).all()
    dz = ceiling["z"].to_numpy() - ceiling["gt_space"].map(z).to_numpy()
    assert np.abs(dz).max() < TOL
    # the ceilings really differ between spaces, so this tells them apart
    assert len({round(v, 3) for v in z.values()}) > 1


def _on_wall_surface(points, w, openings):
    """Which points lie on the surface of wall ``w``'s solid (faces, ends, jambs, lintels)."""
    u, v, h = _wall_coords(points, w)
    _, d, _, length = _wall_frame(w)
    t = w["thickness"]
    # the solid may run on past the centre-line's ends to close an L corner (footprint)
    fp = np.asarray(w["footprint"]) - np.asarray(w["start"])
    u0, u1 = (fp @ d).min(), (fp @ d).max()
    inside = (u > u0 - TOL) & (u < u1 + TOL) & (np.abs(v) < t / 2 + TOL) & (h > -TOL) & (h < w["height"] + TOL)
    surface = (np.abs(np.abs(v) - t / 2) < TOL) | (np.abs(u - u0) < TOL) | (np.abs(u - u1) < TOL)
    for o in openings:
        c = (np.asarray(o["centre"]) - np.asarray(w["start"])) @ d
        jamb = (np.abs(np.abs(u - c) - o["width"] / 2) < TOL) & (h < o["sill"] + o["height"] + TOL)
        lintel = (np.abs(u - c) < o["width"] / 2 + TOL) & (np.abs(h - o["sill"] - o["height"]) < TOL)
        surface |= jamb | lintel
    return inside & surface, inside & (np.abs(np.abs(v) - t / 2) < TOL)


@pytest.mark.parametrize("scene_name", ["tiny", "two"])
def test_wall_points_lie_on_wall_faces(scene_name, request):
    scene = request.getfixturevalue(scene_name)
    pts = _scan_points(scene)
    wall = pts[pts["gt_class"] == PointClass.WALL]
    on_surface = np.zeros(len(wall), dtype=bool)
    on_face = np.zeros(len(wall), dtype=bool)
    for w in scene.reference["walls"]:
        mine = wall["gt_storey"].to_numpy() == w["storey"]
        openings = [o for o in scene.reference["openings"] if o["wall"] == w["id"]]
        surf, face = _on_wall_surface(wall, w, openings)
        on_surface |= surf & mine
        on_face |= face & mine
    assert on_surface.all(), f"{(~on_surface).sum()} wall points off every wall"
    # almost all of them at thickness / 2 from a centre-line: the long faces
    assert on_face.mean() > 0.97


def test_clutter_points_are_inside_rooms(two):
    pts = _scan_points(two)
    clutter = pts[pts["gt_class"] == PointClass.CLUTTER]
    assert len(clutter) > 100
    rooms = {s["id"]: s for s in two.reference["spaces"] if s["kind"] == "room"}
    assert set(clutter["gt_space"]) <= set(rooms)
    for sid, part in clutter.groupby("gt_space"):
        room = Polygon(rooms[sid]["polygon"]).buffer(TOL, join_style="mitre")
        assert shapely.contains_xy(room, part["x"].to_numpy(), part["y"].to_numpy()).all()
        assert (part["z"] > rooms[sid]["floor"] - TOL).all() and (part["z"] < rooms[sid]["ceiling"]).all()


def test_outliers_are_labelled_outlier(tiny):
    pts = tiny.points
    out = pts[pts["gt_class"] == PointClass.OUTLIER]
    assert (out["gt_space"] == -1).all() and (out["gt_storey"] == -1).all()
    assert (pts.loc[pts["gt_space"] == -1, "gt_class"] == PointClass.OUTLIER).all()
    # everything well outside the building is an outlier, and the blobs are there
    w, d = TINY["size"]
    far = ~pts["x"].between(-2, w + 2) | ~pts["y"].between(-2, d + 2)
    assert (pts.loc[far, "gt_class"] == PointClass.OUTLIER).all()
    assert far.sum() >= SCANNER["blobs"] * SCANNER["blob_points"] * 0.99
    # mixed pixels: about outlier_fraction of the scanner's returns
    n_scan = len(pts) - SCANNER["blobs"] * SCANNER["blob_points"]
    n_mixed = len(out) - SCANNER["blobs"] * SCANNER["blob_points"]
    expected = SCANNER["outlier_fraction"] * n_scan
    assert abs(n_mixed - expected) < 5 * np.sqrt(expected)


# --------------------------------------------------------------------------------------------
# ground truth: spaces


def test_floor_points_carry_the_space_that_contains_them(two):
    pts = _scan_points(two)
    floor = pts[pts["gt_class"] == PointClass.FLOOR]
    x, y = floor["x"].to_numpy(), floor["y"].to_numpy()
    expected = np.full(len(floor), -1)
    for s in two.reference["spaces"]:
        on = (floor["gt_storey"].to_numpy() == s["storey"]) & shapely.contains_xy(Polygon(s["polygon"]), x, y)
        expected[on] = s["id"]
    contained = expected >= 0
    assert contained.mean() > 0.97  # the rest lie in doorways
    assert np.array_equal(floor["gt_space"].to_numpy()[contained], expected[contained])
    assert (floor["gt_space"] >= 0).all()  # doorway floors take the nearest space


def test_every_space_gets_points(two):
    counts = two.points["gt_space"].value_counts()
    for s in two.reference["spaces"]:
        assert counts.get(s["id"], 0) > 1000, s["id"]


def test_a_shared_walls_two_faces_carry_its_two_spaces(two):
    pts = _scan_points(two)
    wall = pts[pts["gt_class"] == PointClass.WALL]
    checked = 0
    for w in two.reference["walls"]:
        if w["exterior"]:
            continue
        mine = wall[wall["gt_storey"] == w["storey"]]
        u, v, h = _wall_coords(mine, w)
        _, _, _, length = _wall_frame(w)
        along = (u > 0.35) & (u < length - 0.35)  # clear of the walls meeting its ends
        for o in (o for o in two.reference["openings"] if o["wall"] == w["id"]):
            c = (np.asarray(o["centre"]) - np.asarray(w["start"])) @ _wall_frame(w)[1]
            along &= np.abs(u - c) > o["width"] / 2 + 0.05
        left = along & (np.abs(v - w["thickness"] / 2) < TOL)
        right = along & (np.abs(v + w["thickness"] / 2) < TOL)
        a, b = w["spaces"]
        assert (mine["gt_space"].to_numpy()[left] == a).all()
        assert (mine["gt_space"].to_numpy()[right] == b).all()
        checked += int(left.sum() > 50 and right.sum() > 50)
    assert checked >= 3


# --------------------------------------------------------------------------------------------
# the final transform


def test_rotated_offset_scene_is_the_plain_one_transformed(tiny):
    rotation, offset = 30.0, (690000.0, 5335000.0, 100.0)
    moved = synthesize({**TINY, "rotation": rotation, "offset": list(offset)}, LAYOUT, SCANNER)
    c, s = np.cos(np.radians(rotation)), np.sin(np.radians(rotation))

    def tf(xy):
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return np.c_[c * xy[:, 0] - s * xy[:, 1] + offset[0], s * xy[:, 0] + c * xy[:, 1] + offset[1]]

    plain, got = tiny.points, moved.points
    assert len(plain) == len(got)
    np.testing.assert_allclose(got[["x", "y"]].to_numpy(), tf(plain[["x", "y"]].to_numpy()), rtol=0, atol=1e-6)
    np.testing.assert_allclose(got["z"].to_numpy(), plain["z"].to_numpy() + offset[2], rtol=0, atol=1e-6)
    for column in ("intensity", "gt_class", "gt_space", "gt_storey"):
        assert np.array_equal(got[column].to_numpy(), plain[column].to_numpy()), column
    assert got["x"].min() > 689_000  # the offset is really there, at full precision
    for wp, wm in zip(tiny.reference["walls"], moved.reference["walls"]):
        np.testing.assert_allclose(wm["start"], tf(wp["start"])[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(wm["end"], tf(wp["end"])[0], rtol=0, atol=1e-6)
        assert wm["base"] == pytest.approx(wp["base"] + offset[2], abs=1e-9)
        assert (wm["thickness"], wm["spaces"]) == (wp["thickness"], wp["spaces"])
    for sp, sm in zip(tiny.reference["spaces"], moved.reference["spaces"]):
        np.testing.assert_allclose(sm["polygon"], tf(sp["polygon"]), rtol=0, atol=1e-6)
        assert sm["area"] == pytest.approx(sp["area"])
    np.testing.assert_allclose(np.asarray(moved.reference["stations"])[:, :2],
                               tf(np.asarray(tiny.reference["stations"])[:, :2]), rtol=0, atol=1e-6)
    assert moved.reference["transform"] == {"rotation": rotation, "offset": list(offset)}


# --------------------------------------------------------------------------------------------
# layout invariants, over many seeds (layouts only: no scanning)


def _layouts(seeds, building=TWO_STOREYS, layout=LAYOUT):
    lp = LayoutParams.from_mapping(layout)
    for seed in seeds:
        bp = BuildingParams.from_mapping({**building, "seed": seed})
        plan = make_layout(bp, lp, np.random.default_rng(seed))
        yield seed, build_reference(plan, [], bp)


BIG = {"seed": 0, "storeys": 1, "rooms": 9, "size": [26.0, 15.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
DEEP = {"seed": 0, "storeys": 1, "rooms": 6, "size": [12.0, 21.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize("building", [TWO_STOREYS, BIG, DEEP], ids=["small", "big", "deeper-than-wide"])
def test_layout_invariants(building):
    w, d = building["size"]
    rect = box(0, 0, w, d)
    lo_i, hi_i = LAYOUT["interior_wall_thickness"]
    lo_e, hi_e = LAYOUT["exterior_wall_thickness"]
    for seed, ref in _layouts(range(12), building):
        for storey in ref["storeys"]:
            k = storey["id"]
            spaces = [s for s in ref["spaces"] if s["storey"] == k]
            walls = [x for x in ref["walls"] if x["storey"] == k]
            interiors = [Polygon(s["polygon"]) for s in spaces]
            centrelines = [Polygon(s["centreline_polygon"]) for s in spaces]
            solids = shapely.union_all([Polygon(x["footprint"]) for x in walls])
            # centre-line polygons partition the building; interiors never overlap walls or each other
            assert sum(p.area for p in centrelines) == pytest.approx(w * d)
            assert shapely.union_all(centrelines).symmetric_difference(rect).area < 1e-9
            for i in range(len(spaces)):
                assert interiors[i].intersection(solids).area < 1e-9
                for j in range(i + 1, len(spaces)):
                    assert centrelines[i].intersection(centrelines[j]).area < 1e-9
            # interiors and walls tile the building
            assert rect.difference(shapely.union_all(interiors + [solids])).area < 1e-9
            assert sum(s["area"] for s in spaces) + solids.intersection(rect).area == pytest.approx(w * d)
            # each wall separates the two spaces it names: a on its left, b on its right
            by_id = {s["id"]: p for s, p in zip(spaces, interiors)}
            for x in walls:
                start, dvec, n, length = _wall_frame(x)
                mid = start + 0.5 * length * dvec
                a, b = x["spaces"]
                assert a != b and a in by_id
                off = x["thickness"] / 2 + 0.05
                assert by_id[a].contains(shapely.Point(*(mid + off * n)))
                if b == -1:
                    assert not rect.contains(shapely.Point(*(mid - off * n)))
                else:
                    assert by_id[b].contains(shapely.Point(*(mid - off * n)))
            # thicknesses within their ranges, one exterior thickness per building
            thick_i = [x["thickness"] for x in walls if not x["exterior"]]
            thick_e = {x["thickness"] for x in ref["walls"] if x["exterior"]}
            assert all(lo_i <= t <= hi_i for t in thick_i)
            assert len(thick_e) == 1 and lo_e <= thick_e.pop() <= hi_e
            # every room is reachable from the corridor through doors
            wall_spaces = {x["id"]: x["spaces"] for x in walls}
            graph = {s["id"]: set() for s in spaces}
            for o in (o for o in ref["openings"] if o["storey"] == k):
                a, b = wall_spaces[o["wall"]]
                assert b != -1, "doors only in interior walls"
                graph[a].add(b)
                graph[b].add(a)
            corridor = [s["id"] for s in spaces if s["kind"] == "corridor"]
            assert len(corridor) == 1
            seen, queue = {corridor[0]}, deque(corridor)
            while queue:
                for nb in graph[queue.popleft()] - seen:
                    seen.add(nb)
                    queue.append(nb)
            assert seen == set(graph), f"seed {seed}: rooms {set(graph) - seen} unreachable"
            # the storey's height follows from its highest ceiling
            top = max(s["ceiling"] for s in spaces) - storey["elevation"]
            assert storey["height"] == pytest.approx(top + LAYOUT["plenum"] + LAYOUT["slab_thickness"])
            assert all(x["height"] == pytest.approx(max(x["face_heights"])) for x in walls)
        ids = [s["id"] for s in ref["spaces"]]
        assert len(ids) == len(set(ids))


def test_l_shaped_rooms_and_corridors_occur():
    l_rooms = l_corridors = 0
    for _, ref in _layouts(range(10), BIG):
        for s in ref["spaces"]:
            corners = len(s["centreline_polygon"])
            assert corners in (4, 6)  # rectangles and Ls only
            l_rooms += s["kind"] == "room" and corners == 6
            l_corridors += s["kind"] == "corridor" and corners == 6
    assert l_rooms > 0 and l_corridors > 0


def test_l_shape_probability_zero_gives_rectangular_rooms():
    for _, ref in _layouts(range(5), BIG, {**LAYOUT, "l_shape_probability": 0.0}):
        assert all(len(s["centreline_polygon"]) == 4 for s in ref["spaces"] if s["kind"] == "room")


# --------------------------------------------------------------------------------------------
# params, GeoJSON, and the stage


def test_missing_or_bad_params_say_which():
    with pytest.raises(ParamsError, match="synthesize.layout.door_width"):
        synthesize(TINY, {k: v for k, v in LAYOUT.items() if k != "door_width"}, SCANNER)
    with pytest.raises(ParamsError, match="angular_step"):
        synthesize(TINY, LAYOUT, {**SCANNER, "angular_step": -1})
    with pytest.raises(ParamsError, match="too|no room"):
        synthesize({**TINY, "size": [10.0, 3.0]}, LAYOUT, SCANNER)


def test_reference_geojson(tiny):
    gj = reference_geojson(tiny.reference)
    assert gj["type"] == "FeatureCollection"
    walls = [f for f in gj["features"] if f["properties"]["feature"] == "wall"]
    spaces = [f for f in gj["features"] if f["properties"]["feature"] == "space"]
    assert len(walls) == len(tiny.reference["walls"]) and len(spaces) == len(tiny.reference["spaces"])
    for f in walls:
        assert f["geometry"]["type"] == "LineString" and len(f["geometry"]["coordinates"]) == 2
        assert {"id", "storey", "thickness", "height", "spaces", "exterior"} <= set(f["properties"])
    for f, s in zip(spaces, tiny.reference["spaces"]):
        ring = f["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1]
        assert shapely.geometry.shape(f["geometry"]).area == pytest.approx(s["area"])
    json.dumps(gj)  # plain JSON types only


def _load_stage():
    path = Path(__file__).resolve().parents[1] / "stages" / "synthesize.py"
    spec = importlib.util.spec_from_file_location("stage_synthesize", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stage_writes_its_folder_afresh(tmp_path, monkeypatch):
    params = {"synthesize": {"layout": LAYOUT, "scanner": SCANNER, "buildings": {"tiny": TINY}}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "raw" / "tiny"
    out.mkdir(parents=True)
    (out / "stale.ply").write_text("left over from an older run")
    stage = _load_stage()
    stage.main(["--name", "tiny", "--out", str(out), "--preview", str(tmp_path / "tiny.png")])
    assert sorted(p.name for p in out.iterdir()) == ["reference.geojson", "reference.json", "scan.parquet"]
    points = read_points(out / "scan.parquet", required=("x", "y", "z", "gt_class"))
    expected = synthesize(TINY, LAYOUT, SCANNER)
    pd.testing.assert_frame_equal(points, expected.points, check_exact=True)
    assert read_json(out / "reference.json") == json.loads(dumps_json(expected.reference))
    assert (tmp_path / "tiny.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp folders left
    assert stage.run_stage(stage.main, ["--name", "nope", "--out", str(out), "--preview", str(tmp_path / "x.png")]) == 2
