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

from conftest import PARAMS_FILE
from orthobim.errors import ParamsError
from orthobim.io import dumps_json, read_json, read_points, write_points
from orthobim.schema import PointClass, numpy_dtype
from orthobim.synth import Synthesize, reference_geojson, synthesize
from orthobim.synth.layout import make_layout
from orthobim.synth.params import BuildingParams, LayoutParams
from orthobim.synth.reference import build_reference

PROJECT = yaml.safe_load(PARAMS_FILE.read_text(encoding="utf-8"))["synthesize"]
LAYOUT = dict(PROJECT["layout"])  # the pipeline's
SCANNER = {**PROJECT["scanner"], "angular_step": 2.0}  # coarser rays than the pipeline's: a scan in seconds
TINY = {"seed": 7, "storeys": 1, "rooms": 3, "size": [10.0, 7.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
TWO_STOREYS = {"seed": 11, "storeys": 2, "rooms": 3, "size": [11.0, 8.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


def _synth(building, layout=LAYOUT, scanner=SCANNER):
    """synthesize() with these groups as its settings (checked as the stage checks params.yaml's)."""
    params = {"synthesize": {"layout": layout, "scanner": scanner, "buildings": {"test": building}}}
    return synthesize(settings=Synthesize.from_dict(params, name="test"))


#: Distance within which a return lies on its surface: six standard deviations of range noise.
TOL = 6 * SCANNER["range_noise"] + 1e-4


@pytest.fixture(scope="module")
def tiny():
    return _synth(TINY, LAYOUT, SCANNER)


@pytest.fixture(scope="module")
def two():
    return _synth(TWO_STOREYS, LAYOUT, SCANNER)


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
    again = _synth(TINY, LAYOUT, SCANNER)
    pd.testing.assert_frame_equal(tiny.points, again.points, check_exact=True)
    assert tiny.reference == again.reference
    write_points(tmp_path / "a.parquet", tiny.points)
    write_points(tmp_path / "b.parquet", again.points)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    assert dumps_json(tiny.reference) == dumps_json(again.reference)


def test_same_scan_whatever_the_last_bits_of_embrees_distances(tiny, monkeypatch):
    # Embree's float32 distances differ in their last bits between instruction sets; a scan
    # that kept them moved a point across a subsampling cell on another machine.
    from orthobim.synth import scanner

    cast = scanner._cast
    rng = np.random.default_rng(3)

    def jittered(scene, origin, directions):
        t, prim = cast(scene, origin, directions)
        step = rng.choice(np.array([-1, 1], dtype=np.int32), len(t))
        return np.where(np.isfinite(t), (t.view(np.int32) + step).view(np.float32), t), prim

    monkeypatch.setattr(scanner, "_cast", jittered)
    again = _synth(TINY, LAYOUT, SCANNER)
    surface = tiny.points["gt_class"] != PointClass.OUTLIER  # mixed pixels are scaled from the distance
    pd.testing.assert_frame_equal(tiny.points[surface], again.points[surface], check_exact=True)


def test_different_seed_differs(tiny):
    other = _synth({**TINY, "seed": 8}, LAYOUT, SCANNER)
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
    """Which points lie on the surface of wall ``w``'s solid (faces, ends, jambs, sills, heads).

    Returns three masks: on any surface, on one of the two long faces, and on an opening's
    reveals (jambs, sill, head) but not on a long face.
    """
    u, v, h = _wall_coords(points, w)
    _, d, _, length = _wall_frame(w)
    t = w["thickness"]
    # the solid may run on past the centre-line's ends to close an L corner (footprint)
    fp = np.asarray(w["footprint"]) - np.asarray(w["start"])
    u0, u1 = (fp @ d).min(), (fp @ d).max()
    inside = (u > u0 - TOL) & (u < u1 + TOL) & (np.abs(v) < t / 2 + TOL) & (h > -TOL) & (h < w["height"] + TOL)
    surface = (np.abs(np.abs(v) - t / 2) < TOL) | (np.abs(u - u0) < TOL) | (np.abs(u - u1) < TOL)
    reveal = np.zeros(len(u), dtype=bool)
    for o in openings:
        c = (np.asarray(o["centre"]) - np.asarray(w["start"])) @ d
        jamb = ((np.abs(np.abs(u - c) - o["width"] / 2) < TOL) & (h > o["sill"] - TOL)
                & (h < o["sill"] + o["height"] + TOL))
        across = np.abs(u - c) < o["width"] / 2 + TOL
        head = across & (np.abs(h - o["sill"] - o["height"]) < TOL)
        sill = across & (np.abs(h - o["sill"]) < TOL) & (o["sill"] > 0)
        surface |= jamb | head | sill
        reveal |= jamb | head | sill
    face = np.abs(np.abs(v) - t / 2) < TOL
    return inside & surface, inside & face, inside & reveal & ~face


@pytest.mark.parametrize("scene_name", ["tiny", "two"])
def test_wall_points_lie_on_wall_faces(scene_name, request):
    scene = request.getfixturevalue(scene_name)
    pts = _scan_points(scene)
    wall = pts[pts["gt_class"] == PointClass.WALL]
    on_surface = np.zeros(len(wall), dtype=bool)
    on_face = np.zeros(len(wall), dtype=bool)
    on_reveal = np.zeros(len(wall), dtype=bool)
    for w in scene.reference["walls"]:
        mine = wall["gt_storey"].to_numpy() == w["storey"]
        openings = [o for o in scene.reference["openings"] if o["wall"] == w["id"]]
        surf, face, reveal = _on_wall_surface(wall, w, openings)
        on_surface |= surf & mine
        on_face |= face & mine
        on_reveal |= reveal & mine
    assert on_surface.all(), f"{(~on_surface).sum()} wall points off every wall"
    # almost all of them at thickness / 2 from a centre-line (the long faces) or on the reveals
    # of doors and windows; the rest on wall ends
    assert (on_face | on_reveal).mean() > 0.97
    assert 0.005 < on_reveal.mean() < 0.1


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
# openings in the exterior walls: windows, entrance doors, and their reveals

#: A finer angular grid than the other scenes', so that reveals a few decimetres deep get
#: points right to their outer edge.
FINE_SCANNER = {**SCANNER, "angular_step": 1.0}


@pytest.fixture(scope="module")
def fine():
    return _synth(TINY, LAYOUT, FINE_SCANNER)


def _offset(o, w):
    """An opening's centre as a distance along its wall from the wall's start (metres)."""
    start, d, _, _ = _wall_frame(w)
    return float((np.asarray(o["centre"]) - start) @ d)


def _reveal_points(points, w, o):
    """Wall points in the hole of opening ``o`` through wall ``w``.

    Returns ``u`` (along the wall from the opening's centre), ``h`` (above the wall's base) and
    ``depth`` (from the face on the wall's left, which for an exterior wall is the inside one),
    metres; the inner face's own points at the hole's edge have depth 0.
    """
    pts = points[(points["gt_class"] == PointClass.WALL) & (points["gt_storey"] == w["storey"])]
    u, v, h = _wall_coords(pts, w)
    u = u - _offset(o, w)
    t = w["thickness"]
    hole = ((np.abs(u) < o["width"] / 2 + TOL) & (h > o["sill"] - TOL) & (h < o["sill"] + o["height"] + TOL)
            & (np.abs(v) < t / 2 + TOL))
    return u[hole], h[hole], t / 2 - v[hole]


def test_window_reveals_show_the_exterior_walls_thickness(fine):
    """The deepest reveal point of a wall with windows lies at the wall's outer face."""
    pts = _scan_points(fine)
    checked = 0
    for w in (w for w in fine.reference["walls"] if w["exterior"]):
        openings = [o for o in fine.reference["openings"] if o["wall"] == w["id"]]
        if not openings:
            continue
        depth = np.concatenate([_reveal_points(pts, w, o)[2] for o in openings])
        # nothing beyond either face: a reveal is no deeper than the wall
        assert depth.size == 0 or (depth.min() > -TOL and depth.max() < w["thickness"] + TOL)
        if len(depth) >= 200:
            assert depth.max() == pytest.approx(w["thickness"], abs=0.02), w["id"]
            checked += 1
    assert checked >= 5
    assert any(o["kind"] == "window" for o in fine.reference["openings"])


def test_reveal_points_sit_on_the_reference_openings(fine):
    """Jamb points lie at the reference opening's centre +- width / 2, sill points at its sill."""
    pts = _scan_points(fine)
    walls = {w["id"]: w for w in fine.reference["walls"]}
    checked = 0
    for o in fine.reference["openings"]:
        w = walls[o["wall"]]
        if not w["exterior"]:
            continue
        u, h, depth = _reveal_points(pts, w, o)
        within = (depth > 0.02) & (depth < w["thickness"] - 0.02)
        jamb = within & (h > o["sill"] + 0.02) & (h < o["sill"] + o["height"] - 0.02)
        left, right = jamb & (u < 0), jamb & (u > 0)
        if left.sum() < 5 or right.sum() < 5:
            continue
        # every jamb point on a jamb, and the two jambs centred on the reference's centre
        assert np.abs(np.abs(u[jamb]) - o["width"] / 2).max() < TOL
        assert abs(0.5 * (u[left].mean() + u[right].mean())) < 0.01
        assert u[right].mean() - u[left].mean() == pytest.approx(o["width"], abs=0.01)
        low = within & (h < o["sill"] + 0.02) & (np.abs(u) < o["width"] / 2 - 0.02)
        if o["kind"] == "window":
            assert low.sum() > 0 and np.abs(h[low] - o["sill"]).max() < TOL
        checked += 1
    assert checked >= 8


@pytest.mark.parametrize("scene_name", ["tiny", "two", "fine", "mobile", "open_plan", "columns"])
def test_no_point_lies_inside_a_solid_wall(scene_name, request):
    scene = request.getfixturevalue(scene_name)
    pts = _scan_points(scene)
    inside = np.zeros(len(pts), dtype=bool)
    for w in scene.reference["walls"]:
        u, v, h = _wall_coords(pts, w)
        _, d, _, _ = _wall_frame(w)
        fp = np.asarray(w["footprint"]) - np.asarray(w["start"])
        u0, u1 = (fp @ d).min(), (fp @ d).max()
        solid = ((u > u0 + TOL) & (u < u1 - TOL) & (np.abs(v) < w["thickness"] / 2 - TOL)
                 & (h > TOL) & (h < w["height"] - TOL))
        for o in (o for o in scene.reference["openings"] if o["wall"] == w["id"]):
            c = _offset(o, w)
            solid &= ~((np.abs(u - c) < o["width"] / 2 + TOL) & (h > o["sill"] - TOL)
                       & (h < o["sill"] + o["height"] + TOL))
        inside |= solid
    assert not inside.any(), f"{inside.sum()} points inside wall solids"
    # and rays through windows and entrance doors find nothing outside the building
    half = scene.reference["building"]["exterior_thickness"] / 2
    w_, d_ = scene.reference["building"]["size"]
    assert pts["x"].between(-half - TOL, w_ + half + TOL).all()
    assert pts["y"].between(-half - TOL, d_ + half + TOL).all()


def test_entrance_doors_on_the_ground_floors_corridor(fine):
    ref = fine.reference
    walls = {w["id"]: w for w in ref["walls"]}
    corridor = next(s["id"] for s in ref["spaces"] if s["storey"] == 0 and s["kind"] == "corridor")
    entrances = [o for o in ref["openings"] if o["kind"] == "door" and walls[o["wall"]]["exterior"]]
    assert len(entrances) == LAYOUT["entrance_doors"]
    pts = _scan_points(fine)
    floor = pts[pts["gt_class"] == PointClass.FLOOR]
    for o in entrances:
        w = walls[o["wall"]]
        assert (o["storey"], w["spaces"][0], o["sill"]) == (0, corridor, 0.0)
        assert (o["width"], o["height"]) == (LAYOUT["door_width"], LAYOUT["door_height"])
        # the doorway's floor is scanned, the jambs right through the wall, and nothing is outside
        u, v, h = _wall_coords(floor, w)
        in_doorway = (np.abs(u - _offset(o, w)) < o["width"] / 2) & (np.abs(v) < w["thickness"] / 2)
        assert in_doorway.sum() > 20
        assert (floor["gt_space"].to_numpy()[in_doorway] == corridor).all()
        assert _reveal_points(pts, w, o)[2].max() > w["thickness"] - 0.05


# --------------------------------------------------------------------------------------------
# the final transform


def test_rotated_offset_scene_is_the_plain_one_transformed(tiny):
    rotation, offset = 30.0, (690000.0, 5335000.0, 100.0)
    moved = _synth({**TINY, "rotation": rotation, "offset": list(offset)}, LAYOUT, SCANNER)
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
    assert len(moved.reference["openings"]) == len(tiny.reference["openings"])
    for op, om in zip(tiny.reference["openings"], moved.reference["openings"]):
        np.testing.assert_allclose(om["centre"], tf(op["centre"])[0], rtol=0, atol=1e-6)
        assert {k: v for k, v in om.items() if k != "centre"} == {k: v for k, v in op.items() if k != "centre"}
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
def test_layout_invariants(building, layout=LAYOUT):
    w, d = building["size"]
    rect = box(0, 0, w, d)
    lo_i, hi_i = LAYOUT["interior_wall_thickness"]
    lo_e, hi_e = LAYOUT["exterior_wall_thickness"]
    for seed, ref in _layouts(range(12), building, layout):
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
            # every room is reachable from the corridor through doors; exterior walls have
            # windows, and entrance doors on the ground floor's corridor
            wall_spaces = {x["id"]: x["spaces"] for x in walls}
            graph = {s["id"]: set() for s in spaces}
            for o in (o for o in ref["openings"] if o["storey"] == k):
                a, b = wall_spaces[o["wall"]]
                if b == -1:
                    entrance = k == 0 and a == spaces[0]["id"] and spaces[0]["kind"] == "corridor"
                    assert o["kind"] == "window" or entrance
                    continue
                assert o["kind"] == "door", "windows only in exterior walls"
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


DEMO = {"seed": 1, "storeys": 2, "rooms": 10, "size": [28.0, 16.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize("building", [DEMO, BIG, DEEP], ids=["demo", "big", "deeper-than-wide"])
def test_exterior_openings_invariants(building):
    lo_w, hi_w = LAYOUT["window_width"]
    lo_s, hi_s = LAYOUT["window_sill"]
    windowed_rooms = outside_rooms = 0
    window_count = exterior_length = 0.0
    for seed, ref in _layouts(range(8), building):
        walls = {x["id"]: x for x in ref["walls"]}
        spaces = {s["id"]: s for s in ref["spaces"]}
        for o in ref["openings"]:
            w = walls[o["wall"]]
            _, d, _, length = _wall_frame(w)
            c = _offset(o, w)
            # on the centre-line, inside the wall, below the ceiling
            start = np.asarray(w["start"])
            assert np.hypot(*(np.asarray(o["centre"]) - start - c * d)) < 1e-9
            assert 0 < c - o["width"] / 2 and c + o["width"] / 2 < length
            if o["kind"] == "window":
                assert w["exterior"] and lo_w <= o["width"] <= hi_w and lo_s <= o["sill"] <= hi_s
                assert LAYOUT["window_height"][0] - 1e-9 <= o["height"] <= LAYOUT["window_height"][1]
                assert o["sill"] + o["height"] <= w["height"] - 0.2 + 1e-9
            else:
                assert o["kind"] == "door" and o["sill"] == 0.0
            if not w["exterior"]:
                continue
            # clear of the faces of the walls meeting it across, and of the other openings in its wall
            clear = 0.3 if o["kind"] == "window" else 0.1
            hole = shapely.LineString([start + (c - o["width"] / 2 - clear + 1e-6) * d,
                                       start + (c + o["width"] / 2 + clear - 1e-6) * d]).buffer(
                w["thickness"] / 2 - 1e-6, cap_style="flat")
            for x in ref["walls"]:
                across = abs(np.dot(_wall_frame(x)[1], d)) < 0.5
                if x["storey"] == w["storey"] and across:
                    assert not hole.intersects(Polygon(x["footprint"])), (seed, o, x["id"])
            for other in ref["openings"]:
                if other is not o and other["wall"] == o["wall"]:
                    assert abs(_offset(other, w) - c) - (o["width"] + other["width"]) / 2 >= 0.3 - 1e-6
        # entrance doors: as many as asked for, all on the ground floor's corridor
        entrances = [o for o in ref["openings"] if o["kind"] == "door" and walls[o["wall"]]["exterior"]]
        assert len(entrances) == LAYOUT["entrance_doors"]
        assert {(o["storey"], spaces[walls[o["wall"]]["spaces"][0]]["kind"]) for o in entrances} == {(0, "corridor")}
        # nearly every room on the outside has a window, and the rate is about windows_per_metre
        for s in (s for s in ref["spaces"] if s["kind"] == "room"):
            mine = [x["id"] for x in ref["walls"] if x["exterior"] and x["spaces"][0] == s["id"]]
            if mine:
                outside_rooms += 1
                windowed_rooms += any(o["wall"] in mine and o["kind"] == "window" for o in ref["openings"])
        window_count += sum(o["kind"] == "window" for o in ref["openings"])
        exterior_length += sum(_wall_frame(x)[3] for x in ref["walls"] if x["exterior"])
    assert windowed_rooms >= 0.95 * outside_rooms
    assert 0.8 * LAYOUT["windows_per_metre"] < window_count / exterior_length < 1.6 * LAYOUT["windows_per_metre"]


def test_no_windows_or_entrances_when_asked_for_none():
    layout = {**LAYOUT, "windows_per_metre": 0.0, "entrance_doors": 0}
    for _, ref in _layouts(range(4), DEMO, layout):
        exterior = {x["id"] for x in ref["walls"] if x["exterior"]}
        assert ref["openings"] and not [o for o in ref["openings"] if o["wall"] in exterior]


def test_openings_leave_the_floor_plan_as_it_was():
    """Windows are drawn after the whole plan, so their params do not move a single wall."""
    few = {**LAYOUT, "windows_per_metre": 0.0, "entrance_doors": 0}
    for (_, a), (_, b) in zip(_layouts(range(3), DEMO), _layouts(range(3), DEMO, few)):
        assert a["walls"] == b["walls"] and a["spaces"] == b["spaces"]


# --------------------------------------------------------------------------------------------
# params, GeoJSON, and the stage


def test_missing_or_bad_params_say_which():
    with pytest.raises(ParamsError, match="synthesize.layout.door_width"):
        _synth(TINY, {k: v for k, v in LAYOUT.items() if k != "door_width"}, SCANNER)
    with pytest.raises(ParamsError, match="angular_step"):
        _synth(TINY, LAYOUT, {**SCANNER, "angular_step": -1})
    with pytest.raises(ParamsError, match="too|no room"):
        _synth({**TINY, "size": [10.0, 3.0]}, LAYOUT, SCANNER)
    with pytest.raises(ParamsError, match="synthesize.layout.window_sill"):
        _synth(TINY, {**LAYOUT, "window_sill": [0.8, 1.5]}, SCANNER)
    with pytest.raises(ParamsError, match="synthesize.layout.entrance_doors"):
        _synth(TINY, {**LAYOUT, "entrance_doors": -1}, SCANNER)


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
    expected = _synth(TINY, LAYOUT, SCANNER)
    pd.testing.assert_frame_equal(points, expected.points, check_exact=True)
    assert read_json(out / "reference.json") == json.loads(dumps_json(expected.reference))
    assert (tmp_path / "tiny.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp folders left
    assert stage.run_stage(stage.main, ["--name", "nope", "--out", str(out), "--preview", str(tmp_path / "x.png")]) == 2


# --------------------------------------------------------------------------------------------
# conditions a benchmark varies per building (synthesize.buildings.NAME.layout / .scanner)


def _with(building, layout=None, scanner=None):
    """A building entry that overrides some shared keys for itself, as params.yaml would."""
    entry = dict(building)
    if layout:
        entry["layout"] = layout
    if scanner:
        entry["scanner"] = scanner
    return entry


def _settings(entry):
    params = {"synthesize": {"layout": LAYOUT, "scanner": SCANNER, "buildings": {"test": entry, "base": TINY}}}
    return Synthesize.from_dict(params, name="test"), Synthesize.from_dict(params, name="base")


def test_a_buildings_overrides_hold_for_it_alone():
    own, base = _settings(_with(TINY, layout={"windows_per_metre": 0.0}, scanner={"range_noise": 0.012}))
    assert (own.layout.windows_per_metre, own.scanner.range_noise) == (0.0, 0.012)
    assert (base.layout.windows_per_metre, base.scanner.range_noise) == (LAYOUT["windows_per_metre"],
                                                                       SCANNER["range_noise"])
    # everything else as shared, and the building's own keys as given
    assert own.scanner.angular_step == base.scanner.angular_step and own.layout.door_width == base.layout.door_width
    assert own.building == base.building
    plan = make_layout(own.building, own.layout, np.random.default_rng(TINY["seed"]))
    exterior = {w.id for w in plan.walls if w.exterior}
    assert not [o for o in plan.openings if o.kind == "window"] and [o for o in plan.openings if o.wall in exterior]


@pytest.mark.parametrize("entry, message", [
    (_with(TINY, scanner={"range_nose": 0.01}),
     "synthesize.buildings.test.scanner.range_nose = 0.01: unknown key: did you mean range_noise?"),
    (_with(TINY, scanner={"range_noise": -0.01}), "synthesize.buildings.test.scanner.range_noise = -0.01: must be"),
    (_with(TINY, scanner={"trajectory": "drone"}), "synthesize.buildings.test.scanner.trajectory = 'drone': must be one"),
    (_with(TINY, layout={"door_height": 3.5}), "synthesize.buildings.test.layout.door_height = 3.5: must be below"),
    ({**TINY, "scaner": {}}, "synthesize.buildings.test.scaner = {...}: unknown key: did you mean scanner?"),
    ({**TINY, "layout": 0.3}, "synthesize.buildings.test.layout = 0.3: must be a group of some synthesize.layout keys"),
])
def test_a_bad_override_is_named_in_one_line(entry, message):
    with pytest.raises(ParamsError) as exc:
        _settings(entry)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def _surface_rows(scene):
    """Returns of walls, floors and clutter (not ceilings, not outliers), in scan order."""
    pts = scene.points
    return pts[pts["gt_class"].isin([PointClass.WALL, PointClass.FLOOR, PointClass.CLUTTER])].reset_index(drop=True)


def test_no_ceiling_drops_every_ceiling_return_and_nothing_else(tiny):
    bare = _synth(_with(TINY, scanner={"ceiling": "none"}))
    assert not (bare.points["gt_class"] == PointClass.CEILING).any()
    assert (tiny.points["gt_class"] == PointClass.CEILING).sum() > 10_000
    # the same scan less the ceiling's returns (and its rays' mixed pixels)
    pd.testing.assert_frame_equal(_surface_rows(bare), _surface_rows(tiny), check_exact=True)
    assert bare.reference == tiny.reference  # the building is the same; only the export differs


def test_partial_ceiling_and_floor_crop_a_share_of_the_spaces(tiny):
    part = _synth(_with(TINY, scanner={"ceiling": "partial", "floor": "partial", "crop_fraction": 0.5}))
    spaces = [s["id"] for s in tiny.reference["spaces"]]
    for cls in (PointClass.CEILING, PointClass.FLOOR):
        before = tiny.points[tiny.points["gt_class"] == cls]
        after = part.points[part.points["gt_class"] == cls]
        kept = set(after["gt_space"])
        assert set(before["gt_space"]) == set(spaces)
        assert len(kept) == len(spaces) - round(0.5 * len(spaces))
        # the spaces kept keep every one of their returns
        pd.testing.assert_frame_equal(after.reset_index(drop=True),
                                      before[before["gt_space"].isin(kept)].reset_index(drop=True), check_exact=True)


def test_a_height_crop_cuts_every_storey_at_its_own_height(two):
    top = 2.3  # below every ceiling (ceiling_height starts at 2.6 m)
    cut = _synth(_with(TWO_STOREYS, scanner={"crop_top": top}))
    pts = _scan_points(cut)
    elevation = {s["id"]: s["elevation"] for s in cut.reference["storeys"]}
    above = pts["z"].to_numpy() - pts["gt_storey"].map(elevation).to_numpy()
    walls = pts["gt_class"] == PointClass.WALL
    assert not (pts["gt_class"] == PointClass.CEILING).any()
    assert above.max() <= top + 1e-9
    # walls are still seen up to the cut on both storeys
    for k in (0, 1):
        assert above[walls & (pts["gt_storey"] == k)].max() > top - 0.1
    assert len(cut.points) < 0.75 * len(two.points)


def test_noise_and_density_follow_the_scanners_settings(tiny, fine):
    noisy = _synth(_with(TINY, scanner={"range_noise": 0.015}))

    def floor_spread(scene):
        pts = _scan_points(scene)
        return float(pts.loc[pts["gt_class"] == PointClass.FLOOR, "z"].std())

    # along the ray, so the floor's spread scales with the range noise (the same rays, other draws)
    assert 3.0 < floor_spread(noisy) / floor_spread(tiny) < 4.5
    # half the angular step: about four times the points
    assert 3.3 < len(fine.points) / len(tiny.points) < 4.7


MOBILE = {"trajectory": "mobile", "mobile_line_step": 2.0, "mobile_spacing": 0.05}


@pytest.fixture(scope="module")
def mobile():
    return _synth(_with(TINY, scanner=MOBILE))


def test_a_mobile_scan_runs_along_a_path_through_every_space(mobile):
    from orthobim.synth.scanner import PATH_WALL_CLEARANCE

    pos = np.asarray(mobile.reference["stations"])
    assert len(pos) > 200
    step = np.hypot(*np.diff(pos[:, :2], axis=0).T)
    spacing = MOBILE["mobile_spacing"]
    assert np.median(step) == pytest.approx(spacing, abs=2e-3)
    assert step.max() < spacing + 2e-3 and (step > 0.9 * spacing).mean() > 0.9  # shorter only at turns
    assert np.allclose(pos[:, 2], SCANNER["mobile_height"], atol=1e-3)
    # it enters every room, and stays clear of the walls except through doorways
    rooms = {s["id"]: Polygon(s["polygon"]) for s in mobile.reference["spaces"]}
    visited = {sid for sid, p in rooms.items() if shapely.contains_xy(p, pos[:, 0], pos[:, 1]).sum() > 10}
    assert visited == set(rooms)
    walls = shapely.union_all([Polygon(w["footprint"]) for w in mobile.reference["walls"]])
    doors = shapely.union_all([shapely.Point(o["centre"]).buffer(o["width"] / 2 + PATH_WALL_CLEARANCE)
                               for o in mobile.reference["openings"] if o["kind"] == "door"])
    away = ~shapely.contains_xy(doors, pos[:, 0], pos[:, 1])
    gaps = shapely.distance(walls, shapely.points(pos[away, :2]))
    assert gaps.min() > PATH_WALL_CLEARANCE - PATH_GRID_TOL


#: How far a mobile path's grid routing may cut a corner of its clearance (metres).
PATH_GRID_TOL = 0.06


def test_a_mobile_scan_is_the_same_every_time(mobile):
    again = _synth(_with(TINY, scanner=MOBILE))
    pd.testing.assert_frame_equal(mobile.points, again.points, check_exact=True)
    assert mobile.reference == again.reference


def test_a_mobile_scans_density_is_even_along_its_path(mobile, tiny):
    from scipy.spatial import cKDTree

    pos = np.asarray(mobile.reference["stations"])[::5, :2]

    def floor_counts(scene):
        floor = scene.points[scene.points["gt_class"] == PointClass.FLOOR]
        tree = cKDTree(floor[["x", "y"]].to_numpy())
        return np.array([len(near) for near in tree.query_ball_point(pos, 0.5)])

    walked, tripod = floor_counts(mobile), floor_counts(tiny)
    cv = lambda c: c.std() / c.mean()  # noqa: E731
    # a tripod's floor is dense at its stations and thin between; a walked one about even
    assert cv(walked) < 0.35 and cv(walked) < 0.7 * cv(tripod)
    assert np.percentile(walked, 5) > 0.4 * np.median(walked)
    assert not _scan_points(mobile)[["x", "y"]].isna().any().any()


OPEN = {"seed": 7, "storeys": 1, "rooms": 5, "size": [14.0, 9.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


@pytest.fixture(scope="module")
def open_plan():
    return _synth(_with(OPEN, layout={"open_plan": 1.0}))


def test_open_plan_leaves_out_the_walls_between_rooms(open_plan):
    plain = _synth(OPEN)
    kinds = lambda ref: {s["id"]: s["kind"] for s in ref["spaces"]}  # noqa: E731

    def room_pairs(ref):
        kind = kinds(ref)
        return [w for w in ref["walls"] if not w["exterior"] and {kind[a] for a in w["spaces"]} == {"room"}]

    assert room_pairs(plain.reference) and not room_pairs(open_plan.reference)
    assert len(open_plan.reference["spaces"]) < len(plain.reference["spaces"])
    ids = [s["id"] for s in open_plan.reference["spaces"]]
    assert ids == list(range(len(ids)))  # consecutive again
    # walls that now run on in line with the same spaces are one wall, and every opening is
    # still on its wall
    walls = {w["id"]: w for w in open_plan.reference["walls"]}
    for u in walls.values():
        for v in walls.values():
            joined = np.allclose(u["end"], v["start"]) and u["spaces"] == v["spaces"]
            in_line = np.dot(_wall_frame(u)[1], _wall_frame(v)[1]) > 1 - 1e-9
            assert not (joined and in_line and u["thickness"] == v["thickness"]), (u["id"], v["id"])
    for o in open_plan.reference["openings"]:
        w = walls[o["wall"]]
        start, d, n, length = _wall_frame(w)
        rel = np.asarray(o["centre"]) - start
        assert abs(rel @ n) < 1e-9 and o["width"] / 2 < rel @ d < length - o["width"] / 2
    # the open space's points carry it: its floor is scanned and labelled as one space
    floor = open_plan.points[open_plan.points["gt_class"] == PointClass.FLOOR]
    assert set(floor["gt_space"]) == set(ids)


OPEN_LAYOUT = {**LAYOUT, "open_plan": 0.6}


@pytest.mark.parametrize("layout", [OPEN_LAYOUT], ids=["open-plan"])
def test_open_plan_layouts_keep_the_invariants(layout):
    test_layout_invariants(BIG, layout)


@pytest.mark.parametrize("scene_name", ["open_plan", "columns"])
def test_wall_points_lie_on_walls_or_columns(scene_name, request):
    scene = request.getfixturevalue(scene_name)
    pts = _scan_points(scene)
    wall = pts[pts["gt_class"] == PointClass.WALL]
    on = np.zeros(len(wall), dtype=bool)
    for w in scene.reference["walls"]:
        mine = wall["gt_storey"].to_numpy() == w["storey"]
        openings = [o for o in scene.reference["openings"] if o["wall"] == w["id"]]
        on |= _on_wall_surface(wall, w, openings)[0] & mine
    for c in scene.reference.get("columns", []):
        on |= _on_column(wall, c)
    assert on.all(), f"{(~on).sum()} wall points off every wall and column"


def _on_column(points, c):
    """Points on the faces of column ``c`` (in a scene without rotation)."""
    (cx, cy), (sx, sy) = c["centre"], c["size"]
    dx, dy = np.abs(points["x"].to_numpy() - cx), np.abs(points["y"].to_numpy() - cy)
    z = points["z"].to_numpy() - c["base"]
    inside = (dx < sx / 2 + TOL) & (dy < sy / 2 + TOL) & (z > -TOL) & (z < c["height"] + TOL)
    return inside & ((np.abs(dx - sx / 2) < TOL) | (np.abs(dy - sy / 2) < TOL))


COLUMNS = {"seed": 7, "storeys": 1, "rooms": 3, "size": [12.0, 9.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


@pytest.fixture(scope="module")
def columns():
    return _synth(_with(COLUMNS, layout={"columns": 2}))


def test_columns_are_scanned_as_structure_and_listed_apart_from_walls(columns):
    ref = columns.reference
    assert len(ref["columns"]) == 2 and "columns" not in _synth(COLUMNS).reference
    wall_ids = {w["id"] for w in ref["walls"]}
    pts = _scan_points(columns)
    rooms = {s["id"]: Polygon(s["polygon"]) for s in ref["spaces"] if s["kind"] == "room"}
    stations = np.asarray(ref["stations"])
    for c in ref["columns"]:
        assert c["id"] not in wall_ids
        foot = Polygon(c["footprint"])
        assert rooms[c["space"]].contains(foot)
        assert c["height"] == pytest.approx(next(s["ceiling"] - s["floor"] for s in ref["spaces"]
                                                  if s["id"] == c["space"]))
        z = pts["z"].to_numpy() - c["base"]
        on = _on_column(pts, c) & (z > TOL) & (z < c["height"] - TOL)  # its faces, not the floor or ceiling at them
        assert on.sum() > 100
        assert (pts.loc[on, "gt_class"] == PointClass.WALL).all()
        assert (pts.loc[on, "gt_space"] == c["space"]).all()
        # nothing inside it, and the tripod stood clear of it
        (cx, cy), (sx, sy) = c["centre"], c["size"]
        inner = ((np.abs(pts["x"] - cx) < sx / 2 - TOL) & (np.abs(pts["y"] - cy) < sy / 2 - TOL)
                 & (pts["z"] > c["base"] + TOL) & (pts["z"] < c["base"] + c["height"] - TOL))
        assert not inner.any()
        assert shapely.distance(foot, shapely.points(stations[:, :2])).min() >= 0.5 - 1e-9


def _face_density(scene, w):
    """Returns per square metre of wall ``w``'s two long faces."""
    pts = _scan_points(scene)
    mine = pts[(pts["gt_class"] == PointClass.WALL) & (pts["gt_storey"] == w["storey"])]
    openings = [o for o in scene.reference["openings"] if o["wall"] == w["id"]]
    return _on_wall_surface(mine, w, openings)[1].sum() / (2 * _wall_frame(w)[3] * w["height"])


def test_a_glass_partition_returns_few_points_but_stays_a_wall():
    scene, plain = _synth(_with(COLUMNS, layout={"glass_walls": 1})), _synth(COLUMNS)
    glass = [w for w in scene.reference["walls"] if w.get("glass")]
    assert len(glass) == 1 and not glass[0]["exterior"]
    # the same wall, where it is opaque (the plan is the same: glass is drawn after it)
    same = next(w for w in plain.reference["walls"] if w["id"] == glass[0]["id"])
    assert {k: v for k, v in glass[0].items() if k != "glass"} == same
    opaque = _face_density(plain, same)
    assert opaque > 30
    assert 0 < _face_density(scene, glass[0]) < 0.25 * opaque  # its frame, not its panes


def test_wall_side_furniture_stands_flush_against_the_walls():
    from orthobim.synth.clutter import place_clutter
    from orthobim.synth.scanner import place_stations

    def flush(layout):
        own, _ = _settings(_with(OPEN, layout=layout))
        rng = np.random.default_rng(OPEN["seed"])
        plan = make_layout(own.building, own.layout, rng)
        items = place_clutter(plan, place_stations(plan, own.scanner, rng), own.layout, rng)
        rings = {s.id: s.interior.exterior for s in plan.spaces}
        return [i for i in items if i.footprint.distance(rings[i.space]) < 0.011]

    plain, lined = flush({}), flush({"wall_clutter_per_m": 0.5})
    extra = len(lined) - len(plain)
    assert extra > 10 and extra > len(plain)
    assert {i.kind for i in lined} >= {"cabinet", "bookshelf"}


THREE = {"seed": 5, "storeys": 3, "rooms": 3, "size": [10.0, 7.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}


def _interior_walls(ref, storey):
    return {tuple(np.round(w["start"] + w["end"], 2)) for w in ref["walls"] if w["storey"] == storey and not w["exterior"]}


def test_three_storeys_each_with_its_own_floor_and_layout():
    scene = _synth(THREE)
    ref = scene.reference
    pts = _scan_points(scene)
    floor = pts[pts["gt_class"] == PointClass.FLOOR]
    elevations = [s["elevation"] for s in ref["storeys"]]
    assert len(elevations) == 3 and np.all(np.diff(elevations) > 2.5)
    levels = np.unique(np.round(floor["z"].to_numpy() / 0.1))  # 10 cm bins: noise stays in one or two
    found = [e for e in elevations if np.any(np.abs(levels * 0.1 - e) < 0.1)]
    assert found == elevations and set(floor["gt_storey"]) == {0, 1, 2}
    # each storey is drawn afresh: no two have the same interior walls
    walls = [_interior_walls(ref, k) for k in range(3)]
    assert walls[0] != walls[1] and walls[1] != walls[2] and walls[0] != walls[2]
    ceiling = pts[pts["gt_class"] == PointClass.CEILING]
    assert set(ceiling["gt_storey"]) == {0, 1, 2}


def test_two_storeys_differ_in_layout():
    differ = sum(_interior_walls(ref, 0) != _interior_walls(ref, 1) for _, ref in _layouts(range(6)))
    assert differ == 6
