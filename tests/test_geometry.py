"""Geometry provision on hand-built rooms: frame, footprints, floor plan, fitted walls."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.affinity import translate
from shapely.geometry import Polygon, box

from conftest import sample_room, settings
from orthobim.fitting import FitModel, fit_model
from orthobim.floorplan import PlaceFloorplan, facing_pairs, place_floorplan
from orthobim.footprints import ExtractFootprints, extract_footprints, grid_footprint, rectilinear_edges
from orthobim.frame import Frame, dominant_rotation, manhattan_frame
from orthobim.model import plans_from_geojson, plans_to_geojson
from orthobim.schema import PointClass

#: extract_footprints' face_bin and face_step from params.yaml, for the helpers that take them.
FACES = dict(bin_size=settings(ExtractFootprints).face_bin, cover_step=settings(ExtractFootprints).face_step)
ROOMS = {0: (0.0, 0.0, 3.9, 3.0, 2.8), 1: (4.1, 0.0, 8.0, 3.0, 3.0), 2: (0.0, 3.2, 8.0, 5.0, 2.8)}


def _scene(seed=1):
    """Two rooms with a 0.2 m wall between them and a corridor beyond a 0.2 m wall."""
    rng = np.random.default_rng(seed)
    df = pd.concat([sample_room(rng, x0, y0, x1, y1, h, s) for s, (x0, y0, x1, y1, h) in ROOMS.items()], ignore_index=True)
    df["class"], df["space"], df["storey"] = df["gt_class"], df["gt_space"], np.int16(0)
    return df


def _build(df, frame, method="least_squares", seed=0, **fit):
    xyz = frame.to_local(df[["x", "y", "z"]].to_numpy())
    cls, space, storey = df["class"].to_numpy(), df["space"].to_numpy(), df["storey"].to_numpy()
    fps = extract_footprints(xyz[:, :2], xyz[:, 2], cls, space, storey, settings=settings(ExtractFootprints))
    plans, _ = place_floorplan(xyz[:, :2], cls, space, fps, [(0, 1), (0, 2), (1, 2)], np.random.default_rng(seed),
                               settings=settings(PlaceFloorplan))
    walls, spaces, slabs, report = fit_model(plans, xyz, cls, space, storey, [{"id": 0, "floor": 0.0, "ceiling": 3.0}],
                                             frame.origin[2], settings=settings(FitModel, method=method, **fit))
    return plans, walls, spaces, slabs, report


def _by_spaces(walls):
    return {tuple(w["spaces"]): w for w in walls}


def test_dominant_rotation_ignores_clutter_orientations():
    rng = np.random.default_rng(0)
    a = np.deg2rad(-17.0)
    walls = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])[rng.integers(0, 2, 5000)]
    walls = walls * rng.choice([-1, 1], (5000, 1)) + rng.normal(0, 0.02, (5000, 2))
    clutter = rng.normal(size=(2000, 2))
    assert np.rad2deg(dominant_rotation(np.vstack([walls, clutter]))) == pytest.approx(-17.0, abs=0.1)


def test_frame_round_trip_keeps_georeferenced_coordinates():
    frame = Frame(rotation=np.deg2rad(30.0), origin=(690000.0, 5335000.0, 500.0))
    xyz = np.array([[690012.345678, 5335098.765432, 503.25]])
    assert np.abs(frame.to_world(frame.to_local(xyz)) - xyz).max() < 1e-9


def test_grid_footprint_keeps_an_l_shape():
    l_xy = np.vstack([np.mgrid[0:6:0.05, 0:3:0.05].reshape(2, -1).T, np.mgrid[0:3:0.05, 3:6:0.05].reshape(2, -1).T])
    poly = grid_footprint(l_xy, 0.25)
    assert len(rectilinear_edges(poly)) == 6
    assert poly.area == pytest.approx(5.95 * 3 + 3 * 2.95, rel=0.01)


def test_facing_edges_of_adjacent_rooms_are_paired_with_the_wall_between():
    df = _scene()
    xy = df[["x", "y"]].to_numpy()
    fps = extract_footprints(xy, df["z"].to_numpy(), df["class"].to_numpy(), df["space"].to_numpy(), df["storey"].to_numpy(),
                             settings=settings(ExtractFootprints))
    pairs = facing_pairs({s: f.polygon for s, f in fps.items()}, [(0, 1)], max_gap=0.6, min_overlap=0.3)
    assert len(pairs) == 1
    assert pairs[0]["centre"] == pytest.approx(4.0, abs=0.02) and pairs[0]["gap"] == pytest.approx(0.2, abs=0.03)


@pytest.mark.parametrize("method", ["least_squares", "nelder_mead"])
def test_fitted_walls_match_the_scene(method):
    plans, walls, spaces, slabs, report = _build(_scene(), Frame(0.0, (0.0, 0.0, 0.0)), method=method)
    assert len(walls) == 10
    w = _by_spaces(walls)
    shared = w[(0, 1)]
    assert shared["start"][0] == pytest.approx(4.0, abs=0.005) and shared["thickness"] == pytest.approx(0.2, abs=0.005)
    assert shared["height"] == pytest.approx(3.0, abs=0.005)
    assert shared["face_heights"] == pytest.approx([2.8, 3.0], abs=0.005)
    corridor = w[(1, 2)]
    assert corridor["start"][1] == pytest.approx(3.1, abs=0.005)
    # no openings, no façade: the exterior walls take the assumed thickness outward of their faces
    assumed = settings(FitModel).assumed_exterior_thickness
    assert report["thickness_sources"] == {"assumed": 7, "shared": 3}
    top = [x for x in walls if x["spaces"] == [2, -1] and abs(x["start"][1] - x["end"][1]) < 1e-9]
    assert len(top) == 1 and top[0]["start"][1] == pytest.approx(5.0 + assumed / 2, abs=0.005)
    assert top[0]["thickness"] == assumed and top[0]["thickness_source"] == "assumed"
    assert top[0]["length"] == pytest.approx(8.0 + assumed, abs=0.01)
    assert len(spaces) == 3 and {s["kind"] for s in slabs} == {"floor", "ceiling"}


def test_with_no_assumption_exterior_walls_take_the_smallest_shared_wall_as_the_paper_does():
    _, walls, _, _, report = _build(_scene(), Frame(0.0, (0.0, 0.0, 0.0)), assumed_exterior_thickness=None)
    top = [x for x in walls if x["spaces"] == [2, -1] and abs(x["start"][1] - x["end"][1]) < 1e-9][0]
    assert top["thickness"] == pytest.approx(0.2, abs=0.005) and top["thickness_source"] == "smallest_shared"
    assert top["start"][1] == pytest.approx(5.1, abs=0.005) and top["length"] == pytest.approx(8.2, abs=0.01)
    assert report["thickness_sources"] == {"shared": 3, "smallest_shared": 7}


def test_the_model_follows_a_rotated_georeferenced_scan():
    df = _scene()
    plain = _build(df, Frame(0.0, (0.0, 0.0, 0.0)))[1]
    turn = np.deg2rad(30.0)
    moved = df.copy()
    c, s = np.cos(turn), np.sin(turn)
    moved["x"] = c * df["x"] - s * df["y"] + 690000.0
    moved["y"] = s * df["x"] + c * df["y"] + 5335000.0
    xyz = moved[["x", "y", "z"]].to_numpy()
    normals = np.array([[c, s], [-s, c]])[np.arange(len(df)) % 2]
    frame = manhattan_frame(xyz, normals)
    assert np.rad2deg(frame.rotation) == pytest.approx(30.0, abs=0.01)
    from orthobim.model import model_to_world

    rotated, _, _ = model_to_world(_build(moved, frame)[1], [], [], frame)
    for a, b in zip(sorted(plain, key=lambda w: tuple(w["spaces"])), sorted(rotated, key=lambda w: tuple(w["spaces"]))):
        expect = np.array([[c * x - s * y + 690000.0, s * x + c * y + 5335000.0] for x, y in (a["start"], a["end"])])
        got = np.array([b["start"], b["end"]])
        assert np.abs(np.sort(expect, axis=0) - np.sort(got, axis=0)).max() < 0.005
        assert b["thickness"] == pytest.approx(a["thickness"], abs=0.002)


def test_plan_round_trips_through_geojson():
    df = _scene()
    frame = Frame(np.deg2rad(10.0), (100.0, 200.0, 0.0))
    plans = _build(df, Frame(0.0, (0.0, 0.0, 0.0)))[0]
    back_frame, back = plans_from_geojson(plans_to_geojson(plans, frame, {}))
    assert back_frame == frame
    assert back[0].walls == plans[0].walls and back[0].lines == plans[0].lines


def test_exterior_thickness_is_measured_at_a_window_reveal():
    from orthobim.schema import PointClass

    df = _scene()
    rng = np.random.default_rng(7)
    # a 1.2 m window in room 0's outer wall (face y = 0): its jambs and sill span the 0.35 m wall
    n = 3000
    depth = rng.uniform(0.0, 0.35, n)
    jamb_x = np.where(rng.random(n) < 0.5, 1.0, 2.2)
    z = rng.uniform(0.9, 2.1, n)
    sill = rng.random(n) < 0.3
    x = np.where(sill, rng.uniform(1.0, 2.2, n), jamb_x)
    z = np.where(sill, 0.9, z)
    window = pd.DataFrame({"x": x, "y": -depth, "z": z, "gt_class": np.int8(PointClass.WALL), "gt_space": np.int32(0)})
    window["class"], window["space"], window["storey"] = window["gt_class"], window["gt_space"], np.int16(0)
    plans, walls, spaces, slabs, report = _build(pd.concat([df, window], ignore_index=True), Frame(0.0, (0.0, 0.0, 0.0)))
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["thickness_source"] == "reveals" and outer["thickness"] == pytest.approx(0.35, abs=0.01)
    assert outer["start"][1] == pytest.approx(-0.175, abs=0.01)
    # room 1's piece of the same straight outer wall shares its line, so its reveals
    beside = [w for w in walls if w["spaces"] == [-1, 1] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert beside["thickness_source"] == "reveals" and beside["start"][1] == pytest.approx(-0.175, abs=0.01)
    # walls without openings take the median of the measured ones
    top = [w for w in walls if w["spaces"] == [2, -1] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert top["thickness"] == pytest.approx(0.35, abs=0.01) and top["start"][1] == pytest.approx(5.175, abs=0.01)
    assert top["thickness_source"] == "building_median"
    assert report["thickness_sources"] == {"building_median": 5, "reveals": 2, "shared": 3}
    assert report["storeys"][0]["walls_with_reveals"] == 2
    # a thickness given in params is taken by every wall seen from one side, whatever its evidence
    forced = _build(pd.concat([df, window], ignore_index=True), Frame(0.0, (0.0, 0.0, 0.0)), exterior_thickness=0.25)
    assert forced[4]["thickness_sources"] == {"params": 7, "shared": 3}


def test_a_doorway_does_not_push_the_footprint_out():
    """Floor and jamb points in a 0.9 m doorway reach 0.12 m beyond the room's face."""
    rng = np.random.default_rng(2)
    room = np.mgrid[0:4:0.05, 0:3:0.05].reshape(2, -1).T
    door = np.column_stack([rng.uniform(1.5, 2.4, 400), rng.uniform(3.0, 3.12, 400)])
    poly = grid_footprint(np.vstack([room, door]), 0.25, min_cell_points=3, close_gap=0.25, min_width=1.2)
    assert poly.bounds == pytest.approx((0.0, 0.0, 3.95, 2.95), abs=1e-9)
    assert len(rectilinear_edges(poly)) == 4


def test_a_corridor_narrowed_by_tripods_blind_cones_keeps_its_length():
    """A 12 x 1.8 m corridor's floor, unseen within 0.87 m of stations at x = 3 and 9 on its axis:
    0.03 m of floor either side, which an opening to min_width cut, leaving the middle third."""
    g = np.mgrid[0:12:0.05, 0:1.8:0.05].reshape(2, -1).T + 0.025
    seen = (np.hypot(g[:, 0] - 3, g[:, 1] - 0.9) > 0.87) & (np.hypot(g[:, 0] - 9, g[:, 1] - 0.9) > 0.87)
    walls = np.vstack([np.column_stack([np.arange(0, 12, 0.02), np.full(600, y)]) for y in (0.0, 1.8)])
    poly = grid_footprint(np.vstack([g[seen], walls]), 0.25, min_cell_points=3, close_gap=0.25, min_width=1.2)
    assert poly.bounds == pytest.approx((0.0, 0.0, 12.0, 1.8), abs=0.06)


def test_a_window_bulge_with_its_wall_above_cropped_away_joins_the_face_beside_it():
    """A cropped scan: the 2 m window at x 1-3 in the wall at y = 0 shows no face above its
    sill, the wall either side does; the footprint bulged 0.4 m into the reveal there."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(11)
    walls = np.vstack([_wall_line(rng, 0, 0, 1, 0, 500), _wall_line(rng, 3, 0, 3.6, 0, 300),
                       _wall_line(rng, 0, 5, 3.6, 5), _wall_line(rng, 0, 0, 0, 5), _wall_line(rng, 3.6, 0, 3.6, 5)])
    bulge = Polygon([(0.1, 0.15), (1.0, 0.15), (1.0, -0.4), (3.0, -0.4), (3.0, 0.15), (3.5, 0.15), (3.5, 4.9), (0.1, 4.9)])
    poly, _ = snap_edges_to_faces(bulge, walls, max_in=0.6, max_out=2.5, min_cover=0.3, step_depth=0.6,
                                  step_length=1.2, **FACES)
    assert poly.bounds == pytest.approx((0.0, 0.0, 3.6, 5.0), abs=0.005)
    assert len(rectilinear_edges(poly)) == 4


def test_a_wall_whose_two_faces_coincide_keeps_the_plans_thickness():
    from orthobim.fitting import fit_line

    rng = np.random.default_rng(0)
    face = rng.normal(2.0, 0.003, 500)  # both rooms' points on one face: no thickness seen
    coord, thickness, _ = fit_line([{-1: face, 1: face + 0.0005}], 2.1, [0.2], [0.3], "least_squares",
                                   1e-4, 1e-4, 50, min_face_points=30, min_thickness=0.05, face_window=0.05, noise=0.02)
    assert thickness == [0.2]


def _wall_line(rng, x0, y0, x1, y1, n=2000):
    t = rng.uniform(0, 1, n)
    return np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)]) + rng.normal(0, 0.003, (n, 2))


def test_an_edge_short_of_a_far_end_wall_moves_out_onto_it():
    """The ceiling thinned out 1.5 m before the room's end wall at x = 11.5; the walls were seen."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(3)
    walls = np.vstack([_wall_line(rng, 0, 0, 11.5, 0), _wall_line(rng, 0, 3, 11.5, 3),
                       _wall_line(rng, 0, 0, 0, 3), _wall_line(rng, 11.5, 0, 11.5, 3)])
    poly, moved = snap_edges_to_faces(box(0.05, 0.1, 10.0, 2.9), walls, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.bounds == pytest.approx((0.0, 0.0, 11.5, 3.0), abs=0.005)
    assert max(moved) == pytest.approx(1.5, abs=0.005)
    # reaching no farther than max_out, it stays where it was
    poly, _ = snap_edges_to_faces(box(0.05, 0.1, 10.0, 2.9), walls, max_in=0.6, max_out=1.0, min_cover=0.3, **FACES)
    assert poly.bounds[2] == pytest.approx(10.0)


def test_a_reveal_counts_whatever_room_and_class_its_outer_points_were_given():
    """As the demo's north wall: the outer half of a 0.35 m window's jambs lies beyond the wall's
    cells, where the next room's label had spread, and its head was called ceiling."""
    from orthobim.schema import PointClass

    rng = np.random.default_rng(7)
    n = 3000
    depth = rng.uniform(0.0, 0.35, n)
    head = rng.random(n) < 0.3
    x = np.where(head, rng.uniform(1.0, 2.2, n), np.where(rng.random(n) < 0.5, 1.0, 2.2))
    z = np.where(head, 2.1, rng.uniform(0.9, 2.1, n))
    outer_half = depth > 0.17
    window = pd.DataFrame({"x": x, "y": -depth, "z": z, "gt_class": np.int8(PointClass.WALL), "gt_space": np.int32(0)})
    window["class"] = np.where(head, np.int8(PointClass.CEILING), np.int8(PointClass.WALL)).astype(np.int8)
    window["space"] = np.where(outer_half, 1, 0).astype(np.int32)
    window["storey"] = np.int16(0)
    scene = pd.concat([_scene(), window], ignore_index=True)
    _, walls, _, _, _ = _build(scene, Frame(0.0, (0.0, 0.0, 0.0)))
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["thickness_source"] == "reveals" and outer["thickness"] == pytest.approx(0.35, abs=0.01)
    # the jambs' own room's wall points alone end halfway: a wall half as thick
    _, walls, _, _, _ = _build(scene[~((scene["space"] == 1) & (scene["y"] < -0.05))], Frame(0.0, (0.0, 0.0, 0.0)))
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["thickness"] == pytest.approx(0.17, abs=0.02)


def test_a_window_reveal_beyond_the_face_pulls_the_edge_back_in():
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(4)
    walls = np.vstack([_wall_line(rng, 0, 0, 4, 0), _wall_line(rng, 0, 3, 4, 3), _wall_line(rng, 0, 0, 0, 3),
                       _wall_line(rng, 4, 0, 4, 3)])
    jambs = np.vstack([_wall_line(rng, 1.5, 3.0, 1.5, 3.25, 300), _wall_line(rng, 2.7, 3.0, 2.7, 3.25, 300)])
    bulge = shapely.union_all([box(0, 0, 4, 3), box(1.5, 3.0, 2.75, 3.25)])
    poly, _ = snap_edges_to_faces(bulge, np.vstack([walls, jambs]), max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.bounds == pytest.approx((0.0, 0.0, 4.0, 3.0), abs=0.005)
    assert len(rectilinear_edges(poly)) == 4
    # a window up to the ceiling leaves no face behind the bulge: the step is taken out
    no_head = np.vstack([walls, jambs])
    no_head = no_head[~((no_head[:, 1] > 2.95) & (no_head[:, 1] < 3.05) & (no_head[:, 0] > 1.5) & (no_head[:, 0] < 2.7))]
    kept, _ = snap_edges_to_faces(bulge, no_head, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    flat, _ = snap_edges_to_faces(bulge, no_head, max_in=0.6, max_out=2.5, min_cover=0.3, step_depth=0.6, step_length=1.2, **FACES)
    assert len(rectilinear_edges(kept)) == 8
    assert flat.bounds == pytest.approx((0.0, 0.0, 4.0, 3.0), abs=0.005)
    assert len(rectilinear_edges(flat)) == 4


def test_a_wall_seen_through_a_door_is_not_a_face():
    """The corridor's far wall (y = 4) seen through a 0.9 m door covers too little of the edge."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(5)
    through_door = _wall_line(rng, 1.5, 4.0, 2.4, 4.0, 500)
    walls = np.vstack([_wall_line(rng, 0, 0, 6, 0), _wall_line(rng, 0, 0, 0, 3), _wall_line(rng, 6, 0, 6, 3), through_door])
    poly, _ = snap_edges_to_faces(box(0, 0, 6, 3), walls, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.bounds[3] == pytest.approx(3.0)
    # with the room's own wall there (the door in it), an edge short of it moves onto it, not beyond
    own = np.vstack([_wall_line(rng, 0, 3, 1.5, 3, 700), _wall_line(rng, 2.4, 3, 6, 3, 1700)])
    poly, _ = snap_edges_to_faces(box(0, 0, 6, 2.4), np.vstack([walls, own]), max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.bounds[3] == pytest.approx(3.0, abs=0.005)


def test_ceiling_rings_called_wall_do_not_stop_a_footprint_short():
    """Far from the scanner a ring of ceiling points (x = 9.2) was called wall; its normal is vertical.

    Beyond x = 9.3 neither ceiling nor floor was seen, and desks hid the side walls up to x = 10.2:
    the walls do not close the far end's outline, and the grid's footprint stops at 9.3.
    """
    rng = np.random.default_rng(6)
    room = sample_room(rng, 0, 0, 11.5, 3, 2.8, 0)
    room = room[~(room["gt_class"].isin([PointClass.CEILING, PointClass.FLOOR]) & (room["x"] > 9.3))]
    room = room[~((room["x"] > 9.3) & (room["x"] < 10.2) & (room["gt_class"] == PointClass.WALL))]
    ring = pd.DataFrame({"x": rng.normal(9.2, 0.01, 600), "y": rng.uniform(0, 3, 600), "z": 2.8,
                         "gt_class": np.int8(PointClass.WALL), "gt_space": np.int32(0)})
    df = pd.concat([room, ring], ignore_index=True)
    cls, space, storey = df["gt_class"].to_numpy(), df["gt_space"].to_numpy(), np.zeros(len(df), np.int16)
    nz = np.where(np.arange(len(df)) >= len(room), 1.0, np.where(cls == PointClass.WALL, 0.0, 1.0))
    args = (df[["x", "y"]].to_numpy(), df["z"].to_numpy(), cls, space, storey)
    fooled = extract_footprints(*args, settings=settings(ExtractFootprints))[0].polygon  # no normals: all count
    vertical = extract_footprints(*args, settings=settings(ExtractFootprints, face_verticality=0.5), nz=nz)[0].polygon
    assert fooled.bounds[2] == pytest.approx(9.2, abs=0.02)
    assert vertical.bounds[2] == pytest.approx(11.5, abs=0.01)


def test_a_one_sided_wall_too_thin_to_be_one_keeps_its_seen_face_with_the_plans_thickness():
    """An exterior thickness below min_thickness gives way to the plan's: the interior face stays
    where the points put it, and the centre-line moves out by half the thickness it ends with
    (it was placed for the thin one, and the face landed 0.13 m inside the room)."""
    from orthobim.fitting import fit_line

    rng = np.random.default_rng(3)
    face = rng.normal(1.0, 0.005, 800)  # the room is on the + side: its face at u = 1.0
    coord, thickness, report = fit_line([{1: face}], 0.9, [0.3], [0.04], "least_squares", 1e-4, 1e-4, 50,
                                        min_face_points=30, min_thickness=0.05, face_window=0.05, noise=0.02)
    assert thickness == [0.3] and report[0]["how"] == "plan"
    assert coord + thickness[0] / 2 == pytest.approx(1.0, abs=0.002)
    # a thickness it can take is taken, the face kept likewise
    coord, thickness, report = fit_line([{1: face}], 0.9, [0.3], [0.25], "least_squares", 1e-4, 1e-4, 50,
                                        min_face_points=30, min_thickness=0.05, face_window=0.05, noise=0.02)
    assert thickness == [0.25] and report[0]["how"] == "exterior"
    assert coord + 0.125 == pytest.approx(1.0, abs=0.002)


def test_range_noise_beyond_a_face_is_no_outer_face():
    """A noisy scan's returns beyond an exterior wall's face (12 mm range noise) cluster a few
    centimetres out, like a thin wall's reveals: no outer wall is that thin, so it takes the assumption."""
    df = _scene()
    rng = np.random.default_rng(11)
    n = 4000  # room 0's outer wall (face y = 0), its returns' tail beyond the face
    tail = pd.DataFrame({"x": rng.uniform(0.5, 3.4, n), "y": -np.abs(rng.normal(0.0, 0.012, n)) - 0.035,
                         "z": rng.uniform(0.1, 2.7, n), "gt_class": np.int8(PointClass.WALL), "gt_space": np.int32(0)})
    tail["class"], tail["space"], tail["storey"] = tail["gt_class"], tail["gt_space"], np.int16(0)
    scene = pd.concat([df, tail], ignore_index=True)
    _, walls, _, _, report = _build(scene, Frame(0.0, (0.0, 0.0, 0.0)))
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assumed = settings(FitModel).assumed_exterior_thickness
    assert outer["thickness_source"] == "assumed" and outer["thickness"] == pytest.approx(assumed)
    assert report["storeys"][0]["walls_with_thin_evidence"] >= 1
    # the rule off, the tail was taken for the wall's outside: under 5 cm, the building's median for
    # every exterior wall, each then too thin to be a wall (min_thickness) and left at the plan's
    _, walls, _, _, report = _build(scene, Frame(0.0, (0.0, 0.0, 0.0)), min_exterior_thickness=0.0)
    assert report["storeys"][0]["walls_with_thin_evidence"] == 0 and "assumed" not in report["thickness_sources"]


def test_the_outer_face_is_where_the_reveals_end_not_a_quantile_of_them():
    """A jamb 0.35 m deep, seen ever more obliquely toward the outer face, and two stray returns beyond."""
    from orthobim.fitting import outer_face

    rng = np.random.default_rng(7)
    depths = np.concatenate([rng.uniform(0.02, 0.175, 1400), rng.uniform(0.02, 0.35, 600), [0.47, 0.52]])
    assert np.quantile(depths, 0.98) < 0.335
    assert outer_face(depths, min_points=40, cluster=10, window=0.02, span=0.08) == pytest.approx(0.35, abs=0.005)
    assert outer_face(depths[:30], min_points=40, cluster=10, window=0.02, span=0.08) is None


def test_range_noise_does_not_push_the_outer_face_out():
    """A 0.35 m reveal scanned with 1 cm range noise: its deepest dense points lie 2-3 cm beyond the face."""
    from orthobim.fitting import outer_face

    rng = np.random.default_rng(8)
    depths = rng.uniform(0.0, 0.35, 4000) + rng.normal(0.0, 0.01, 4000)
    r = np.sort(depths[depths > 0.02])
    deepest_dense = r[np.flatnonzero(r[10:] - r[:-10] <= 0.02)[-1] + 10]
    assert deepest_dense > 0.365  # the former estimate
    assert outer_face(depths[depths > 0.02], min_points=40, cluster=10, window=0.02, span=0.08) == pytest.approx(0.35, abs=0.004)


def test_a_corner_cell_the_grid_missed_leaves_no_step():
    """The room's corner lost a cell: a 0.15 x 0.3 step whose short edges see no face of their own."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(8)
    walls = np.vstack([_wall_line(rng, 0, 0, 6, 0), _wall_line(rng, 0, 4, 6, 4), _wall_line(rng, 0, 0, 0, 4),
                       _wall_line(rng, 6, 0, 6, 4)])
    stepped = Polygon([(0.15, 0), (6, 0), (6, 4), (0, 4), (0, 0.3), (0.15, 0.3)])
    walls = walls[~((walls[:, 0] < 0.2) & (walls[:, 1] < 0.35))]  # the corner itself unseen
    kept, _ = snap_edges_to_faces(stepped, walls, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    flat, _ = snap_edges_to_faces(stepped, walls, max_in=0.6, max_out=2.5, min_cover=0.3, step_depth=0.6, step_length=1.2, **FACES)
    assert len(rectilinear_edges(kept)) == 6
    assert len(rectilinear_edges(flat)) == 4
    assert flat.bounds == pytest.approx((0.0, 0.0, 6.0, 4.0), abs=0.005)


def test_a_staircase_of_missed_cells_along_a_thinly_scanned_wall_is_taken_out():
    """The bottom wall is seen for x > 1.5 only; the grid missed cells in three steps before it.

    The middle step already lies on the face's line but is shorter than its neighbour up the
    stairs: taken two edges at a time, the steps moved back and forth and one stayed.
    """
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(9)
    walls = np.vstack([_wall_line(rng, 1.5, 0, 6, 0), _wall_line(rng, 0, 4, 6, 4), _wall_line(rng, 0, 0, 0, 4),
                       _wall_line(rng, 6, 0, 6, 4)])
    stairs = Polygon([(0, 0.5), (0.5, 0.5), (0.5, 0.25), (1.25, 0.25), (1.25, 0.0), (1.5, 0.0), (1.5, -0.2),
                      (6, -0.2), (6, 4), (0, 4)])
    flat, _ = snap_edges_to_faces(stairs, walls, max_in=0.6, max_out=2.5, min_cover=0.3, step_depth=0.6, step_length=1.2, **FACES)
    assert len(rectilinear_edges(flat)) == 4
    assert flat.bounds == pytest.approx((0.0, 0.0, 6.0, 4.0), abs=0.005)


def test_nelder_mead_keeps_a_footprint_that_holds_all_its_points():
    """A room's ceiling seen five times as densely along one wall: the smoothed objective leans there."""
    from orthobim.floorplan import place_footprint

    rng = np.random.default_rng(10)
    uniform = rng.uniform((0, 0), (5, 3), (3000, 2))
    xy = np.vstack([uniform, rng.uniform((0, 0), (5, 0.1), (3000, 2))])
    room = box(0, 0, 5, 3)
    options = dict(xtol=1e-4, ftol=1e-4, max_iter=50, softness=0.05, step=0.05)
    placed, report = place_footprint(room, xy, **options)
    assert report["shift"] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert placed.equals(room)
    # a footprint found off its points is moved onto them
    _, report = place_footprint(translate(room, 0.2, 0.1), uniform, **options)
    assert report["shift"] == pytest.approx([-0.2, -0.1], abs=0.03)
    # but not along an axis fixed by a wall face the footprint lies on
    _, report = place_footprint(translate(room, 0.2, 0.1), uniform, **options, pinned=(True, False))
    assert report["shift"][0] == 0.0
    assert report["shift"][1] == pytest.approx(-0.1, abs=0.03)
    _, report = place_footprint(translate(room, 0.2, 0.1), uniform, **options, pinned=(True, True))
    assert report["shift"] == [0.0, 0.0] and report["iterations"] == 0


def test_a_footprint_on_its_wall_faces_is_pinned_both_ways():
    from orthobim.footprints import pinned_axes

    rng = np.random.default_rng(11)
    walls = np.vstack([_wall_line(rng, 0, 0, 6, 0), _wall_line(rng, 0, 0, 0, 4)])
    assert pinned_axes(box(0, 0, 6, 4), walls, 0.3, **FACES) == [True, True]
    assert pinned_axes(box(0, 0.2, 6, 4), walls, 0.3, **FACES) == [True, False]  # 0.2 m off the y = 0 face
    assert pinned_axes(box(0, 0, 6, 4), walls[:5], 0.3, **FACES) == [False, False]


def test_a_vertex_in_the_middle_of_a_side_does_not_stop_the_edges_moving():
    """The grid left a vertex halfway along the left side; the walls are 0.1 m outside the footprint."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(12)
    walls = np.vstack([_wall_line(rng, 0, 0, 6, 0), _wall_line(rng, 0, 4, 6, 4), _wall_line(rng, 0, 0, 0, 4),
                       _wall_line(rng, 6, 0, 6, 4)])
    split = Polygon([(0.1, 0.1), (5.9, 0.1), (5.9, 3.9), (0.1, 3.9), (0.1, 2.0)])
    assert len(rectilinear_edges(split)) == 4
    poly, _ = snap_edges_to_faces(split, walls, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.bounds == pytest.approx((0.0, 0.0, 6.0, 4.0), abs=0.005)


def test_behind_a_face_seen_all_along_the_edge_a_second_face_bounds_nothing():
    """The room's face y = 3 is seen all along; half of the wall's far face (y = 3.15) came labelled with it."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(13)
    walls = np.vstack([_wall_line(rng, 0, 0, 6, 0), _wall_line(rng, 0, 3, 6, 3), _wall_line(rng, 0, 0, 0, 3),
                       _wall_line(rng, 6, 0, 6, 3), _wall_line(rng, 2, 3.15, 5, 3.15, 1000)])
    poly, _ = snap_edges_to_faces(box(0, 0, 6, 3.2), walls, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.bounds[3] == pytest.approx(3.0, abs=0.005)


def test_a_short_edge_does_not_jump_to_a_stray_point_beyond_it():
    """A 0.5 m edge of a notch leaves one 0.1 m step between its ends: a few points 0.5 m off are no face."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(14)
    walls = np.vstack([_wall_line(rng, 0, 0, 6, 0), _wall_line(rng, 0, 4, 6, 4), _wall_line(rng, 0, 0, 0, 1.5),
                       _wall_line(rng, 0, 2.25, 0, 4), _wall_line(rng, 6, 0, 6, 4), _wall_line(rng, 0.5, 1.5, 0.5, 2.25),
                       _wall_line(rng, 0.22, 1.0, 0.28, 1.0, 20)])
    notched = Polygon([(0, 0), (6, 0), (6, 4), (0, 4), (0, 2.25), (0.5, 2.25), (0.5, 1.5), (0, 1.5)])
    poly, _ = snap_edges_to_faces(notched, walls, max_in=0.6, max_out=2.5, min_cover=0.3, **FACES)
    assert poly.difference(box(0, 0, 6, 4)).area == pytest.approx(0.0, abs=0.005)
    assert box(0, 0, 6, 4).difference(poly).area == pytest.approx(0.5 * 0.75, abs=0.01)


def test_a_long_shallow_notch_beside_a_doorway_bump_is_kept_where_walls_bound_it():
    """The footprint bulges 0.2 m into a doorway; the rest of that side, on its wall, is a 0.2 m deep notch."""
    from orthobim.footprints import fill_unsupported_notches

    rng = np.random.default_rng(16)
    bump = shapely.union_all([box(0, 0, 6, 3), box(2.5, 3.0, 3.5, 3.2)])
    walls = np.vstack([_wall_line(rng, 0, 3, 2.5, 3), _wall_line(rng, 3.5, 3, 6, 3), _wall_line(rng, 0, 0, 6, 0)])
    kept, n = fill_unsupported_notches(bump, walls, band=0.19, min_support=0.5, min_depth=0.25)
    assert n == 0 and kept.area == pytest.approx(bump.area)
    # a corner cell the grid missed is filled all the same
    corner = box(0, 0, 6, 3).difference(box(5.8, 2.8, 6, 3))
    filled, n = fill_unsupported_notches(corner, walls, band=0.19, min_support=0.5, min_depth=0.25)
    assert n == 1 and filled.area == pytest.approx(18.0)


def _outside(x, y, z):
    """Wall points that no room's ceiling claims (space -1), as beyond an exterior wall."""
    return pd.DataFrame({"x": x, "y": y, "z": z, "gt_class": np.int8(PointClass.WALL), "gt_space": np.int32(-1),
                         "class": np.int8(PointClass.WALL), "space": np.int32(-1), "storey": np.int16(0)})


def test_an_outer_face_seen_through_another_opening_locates_its_wall():
    """Room 0's outer wall (face y = 0) is 0.36 m thick: its outer face seen over 2 x 1.5 m from outside."""
    rng = np.random.default_rng(9)
    n = 1500
    facade = _outside(rng.uniform(1.0, 3.0, n), -0.36 + rng.normal(0, 0.004, n), rng.uniform(0.5, 2.0, n))
    _, walls, _, _, report = _build(pd.concat([_scene(), facade], ignore_index=True), Frame(0.0, (0.0, 0.0, 0.0)))
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["thickness_source"] == "facade" and outer["thickness"] == pytest.approx(0.36, abs=0.01)
    assert outer["start"][1] == pytest.approx(-0.18, abs=0.01)
    assert report["storeys"][0]["walls_with_facade"] == 2  # room 1's piece of the same outer wall too
    # a window's jambs and sill, spread in depth, outside any room: no plane, so no façade
    jamb = rng.random(n) < 0.7
    depth = rng.uniform(0.0, 0.36, n)
    reveal = _outside(np.where(jamb, np.where(rng.random(n) < 0.5, 1.0, 2.2), rng.uniform(1.0, 2.2, n)), -depth,
                      np.where(jamb, rng.uniform(0.9, 2.1, n), 0.9))
    _, walls, _, _, _ = _build(pd.concat([_scene(), reveal], ignore_index=True), Frame(0.0, (0.0, 0.0, 0.0)))
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["thickness_source"] == "assumed"


def test_a_cropped_ceiling_is_not_made_of_floor_points_called_ceiling():
    import pandas as pd

    from orthobim.fitting import space_elevations
    from orthobim.schema import PointClass

    rng = np.random.default_rng(3)
    floor = np.c_[rng.normal(0.0, 0.003, 2000), np.full(2000, PointClass.FLOOR)]
    # the room's ceiling was cropped away; 40 floor points were called ceiling, and its walls reach 2.7 m
    wrong = np.c_[rng.normal(0.0, 0.003, 40), np.full(40, PointClass.CEILING)]
    walls = np.c_[rng.uniform(0.05, 2.7, 3000), np.full(3000, PointClass.WALL)]
    rows = np.r_[floor, wrong, walls]
    points = pd.DataFrame({"z": rows[:, 0], "class": rows[:, 1].astype(np.int8), "space": np.zeros(len(rows), int)})
    # what the fit did before it knew the storey, and before it checked the ceiling against the walls
    naive = space_elevations(points, ceiling_below_walls=5.0, bin_size=0.02)[0]
    assert naive["ceiling"] == pytest.approx(0.0, abs=0.01)
    assert space_elevations(points, ceiling_below_walls=0.1, bin_size=0.02)[0]["ceiling"] == pytest.approx(2.7, abs=0.01)
    room = space_elevations(points, mid=1.4, ceiling_below_walls=0.1, bin_size=0.02)[0]
    assert room["ceiling_source"] == "walls"
    assert room["ceiling"] == pytest.approx(2.7, abs=0.01)
    assert room["floor"] == pytest.approx(0.0, abs=0.01)


def test_cabinet_tops_called_ceiling_below_the_walls_top_are_no_ceiling():
    """A room scanned without its ceiling: walls seen up to 3.1 m, and the tops of two cabinets
    (1.9 m) and a window's head (2.3 m) called ceiling, as in the robustness matrix's scans."""
    import pandas as pd

    from orthobim.fitting import space_elevations
    from orthobim.schema import PointClass

    rng = np.random.default_rng(12)
    z = np.r_[rng.normal(0.0, 0.003, 2000), rng.normal(1.9, 0.003, 60), rng.normal(2.3, 0.003, 20),
              rng.uniform(0.0, 3.1, 3000)]
    cls = np.r_[np.full(2000, PointClass.FLOOR), np.full(80, PointClass.CEILING), np.full(3000, PointClass.WALL)]
    points = pd.DataFrame({"z": z, "class": cls.astype(np.int8), "space": np.zeros(len(z), int)})
    taken = space_elevations(points, mid=1.5, ceiling_below_walls=1.5, bin_size=0.02)[0]  # anything goes
    assert taken["ceiling"] == pytest.approx(1.9, abs=0.01) and taken["ceiling_source"] == "ceiling"
    room = space_elevations(points, mid=1.5, ceiling_below_walls=0.1, bin_size=0.02)[0]
    assert room["ceiling_source"] == "walls" and room["n_ceiling"] == 0
    assert room["ceiling"] == pytest.approx(3.1, abs=0.01)
    # a ceiling that was scanned lies at the walls' top, and stays
    seen = pd.concat([points, pd.DataFrame({"z": rng.normal(3.1, 0.003, 3000), "class": np.int8(PointClass.CEILING),
                                            "space": 0})], ignore_index=True)
    room = space_elevations(seen, mid=1.5, ceiling_below_walls=0.1, bin_size=0.02)[0]
    assert room["ceiling_source"] == "ceiling" and room["ceiling"] == pytest.approx(3.1, abs=0.005)


def test_a_ceiling_of_cut_wall_edges_alone_is_no_ceiling_seen():
    """A 4 x 3 m room scanned cut at 2.3 m: the classifier called the cut edges of its walls
    ceiling (a strip along each wall at the top), on the walls' own cells. That is no ceiling
    seen: the walls' top is the ceiling, and the model says so (the labelling then
    takes what stops 0.1 m under it for furniture). A ceiling seen over the room is one."""
    import pandas as pd

    from orthobim.fitting import space_elevations
    from orthobim.schema import PointClass

    rng = np.random.default_rng(14)
    floor = np.c_[rng.uniform(0, 4, 4000), rng.uniform(0, 3, 4000), rng.normal(0.0, 0.003, 4000)]
    t = rng.uniform(0, 14, 3000)  # along the walls' faces, just inside the room
    edge = np.clip(np.c_[np.where(t < 4, t, np.where(t < 7, 4.0, np.where(t < 11, 11 - t, 0.0))),
                         np.where(t < 4, 0.0, np.where(t < 7, t - 4, np.where(t < 11, 3.0, 14 - t)))], 0.01, [3.99, 2.99])
    walls = np.c_[edge, rng.uniform(0.0, 2.3, 3000)]
    cut = np.c_[edge[:400], rng.normal(2.29, 0.003, 400)]  # the cut edges: on the faces, at the top
    xyz = np.r_[floor, walls, cut]
    cls = np.r_[np.full(4000, PointClass.FLOOR), np.full(3000, PointClass.WALL), np.full(400, PointClass.CEILING)]
    points = pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "class": cls.astype(np.int8), "space": 0})
    kw = dict(mid=1.2, ceiling_below_walls=0.1, bin_size=0.02, cover_cell=0.25)
    assert space_elevations(points, **kw, min_cover=0.0)[0]["ceiling_source"] == "ceiling"  # the check off
    room = space_elevations(points, **kw, min_cover=0.2)[0]
    assert room["ceiling_source"] == "walls" and room["ceiling"] == pytest.approx(2.3, abs=0.02)
    # the NavVis room: a slice 1.5-3.44 m, its walls called wall thinning out above 2.5 m, and 8
    # points of its ceiling at 3.42 m beside them: above the walls' top, so the ceiling's
    rim = points[points["class"] != PointClass.CEILING].copy()
    rim = pd.concat([rim, pd.DataFrame({"x": edge[:8, 0], "y": edge[:8, 1], "z": rng.normal(3.42, 0.003, 8),
                                        "class": np.int8(PointClass.CEILING), "space": 0})], ignore_index=True)
    room = space_elevations(rim, **kw, min_cover=0.2)[0]
    assert room["ceiling_source"] == "ceiling" and room["ceiling"] == pytest.approx(3.42, abs=0.01)
    ceiling = pd.DataFrame({"x": rng.uniform(0, 4, 3000), "y": rng.uniform(0, 3, 3000), "z": rng.normal(2.3, 0.003, 3000),
                            "class": np.int8(PointClass.CEILING), "space": 0})
    room = space_elevations(pd.concat([points, ceiling], ignore_index=True), **kw, min_cover=0.2)[0]
    assert room["ceiling_source"] == "ceiling" and room["ceiling"] == pytest.approx(2.3, abs=0.01)


def test_a_higher_neighbours_wall_points_do_not_raise_a_rooms_walls_top():
    """A corridor under a 2.5 m ceiling (40 points of it seen) beside offices at 3.0 m: 15 % of
    the wall points given the corridor are the offices' faces, up to 3.0 m, with a dense line
    where their ceiling meets them. The corridor's walls stop at 2.5 m, and so its ceiling stays."""
    import pandas as pd

    from orthobim.fitting import space_elevations
    from orthobim.schema import PointClass

    rng = np.random.default_rng(13)
    z = np.r_[rng.normal(0.0, 0.003, 2000), rng.normal(2.5, 0.003, 40), rng.uniform(0.0, 2.5, 3000),
              rng.uniform(0.0, 3.0, 540), rng.normal(3.0, 0.003, 30)]
    cls = np.r_[np.full(2000, PointClass.FLOOR), np.full(40, PointClass.CEILING), np.full(3570, PointClass.WALL)]
    points = pd.DataFrame({"z": z, "class": cls.astype(np.int8), "space": np.zeros(len(z), int)})
    room = space_elevations(points, mid=1.25, ceiling_below_walls=0.1, bin_size=0.02)[0]
    assert room["ceiling_source"] == "ceiling" and room["ceiling"] == pytest.approx(2.5, abs=0.005)


def _l_space_without_notch_walls(rng, corner):
    """An L-shaped space, 8 x 6 m less the ``corner`` x ``corner`` m square at its top right, that
    nobody scanned: floor and ceiling points over the L, walls only on the four sides of the
    bounding box that the L reaches, none around the notch (as where a hall opens onto a yard)."""
    x, y = np.mgrid[0:8:0.05, 0:6:0.05].reshape(2, -1)
    inside = ~((x > 8 - corner) & (y > 6 - corner))
    x = x[inside] + rng.uniform(0, 0.05, inside.sum())
    y = y[inside] + rng.uniform(0, 0.05, inside.sum())
    n = len(x)
    parts = [np.column_stack([x, y, np.zeros(n)]), np.column_stack([x, y, np.full(n, 3.0)])]
    cls = [np.full(n, PointClass.FLOOR), np.full(n, PointClass.CEILING)]
    z = np.repeat(np.arange(0, 3, 0.05), 160)
    along = np.tile(np.arange(0, 8, 0.05), 60)[: len(z)]
    for wall in (np.column_stack([along, np.zeros_like(z), z]), np.column_stack([np.zeros_like(z), along * 0.75, z])):
        parts.append(wall)
        cls.append(np.full(len(wall), PointClass.WALL))
    xyz = np.vstack(parts)
    return xyz, np.concatenate(cls).astype(np.int8)


def test_a_footprint_never_claims_ground_nobody_scanned():
    """The notch has no points and no walls: filling it as an unsupported notch claimed 9 m^2 of
    ground the scan never saw; cut off, the footprint is the L the points show."""
    xyz, cls = _l_space_without_notch_walls(np.random.default_rng(21), corner=3.0)
    zeros = np.zeros(len(xyz), dtype=np.int32)
    fp = extract_footprints(xyz[:, :2], xyz[:, 2], cls, zeros, zeros, settings=settings(ExtractFootprints))[0].polygon
    l_shape = box(0, 0, 8, 6).difference(box(5, 3, 8, 6))
    # was 9 m^2, the whole bounding box; now at most the strip of cells the points reach into
    assert fp.difference(l_shape).area < 0.25 * 6 + 0.1
    assert l_shape.difference(fp).area < 0.5
    assert len(rectilinear_edges(fp)) == 6
    # the paper's footprint (no notch filling, no face snapping) is the L too: the cut only takes back
    paper = extract_footprints(xyz[:, :2], xyz[:, 2], cls, zeros, zeros,
                               settings=settings(ExtractFootprints, notch_support=0, max_clip=0, max_extend=0))[0].polygon
    assert paper.symmetric_difference(fp).area < 0.5


def test_an_unscanned_corner_narrower_than_a_room_stays_the_room():
    """A 1 m corner nobody saw (behind a cabinet, say) cannot hold a room: filled as before."""
    xyz, cls = _l_space_without_notch_walls(np.random.default_rng(22), corner=1.0)
    zeros = np.zeros(len(xyz), dtype=np.int32)
    fp = extract_footprints(xyz[:, :2], xyz[:, 2], cls, zeros, zeros, settings=settings(ExtractFootprints))[0].polygon
    assert fp.area == pytest.approx(48.0, abs=0.5) and len(rectilinear_edges(fp)) == 4


def test_unscanned_cells_are_those_reached_from_outside_through_empty_cells():
    from orthobim.footprints import unscanned_cells

    ring = np.array([[x, y] for x in np.arange(0.1, 3, 0.25) for y in np.arange(0.1, 3, 0.25)
                     if min(x, y) < 0.25 or max(x, y) > 2.75])  # a 3 m square's edge: its inside enclosed
    assert len(unscanned_cells(ring, np.zeros(2), 0.25)) == 14 * 14 - 12 * 12
    open_ring = ring[~((ring[:, 0] > 1.0) & (ring[:, 0] < 2.0) & (ring[:, 1] < 0.25))]  # a 1 m gap in one side
    centres = unscanned_cells(open_ring, np.zeros(2), 0.25)
    assert len(centres) == 14 * 14 - (12 * 12 - 10 * 10) + 4  # the inside is reached through the gap
    assert [1.375, 1.375] in centres.tolist()
    # a gap up to close_gap wide is closed: 0.75 m is, with close_gap 0.75
    narrow = ring[~((ring[:, 0] > 1.0) & (ring[:, 0] < 1.6) & (ring[:, 1] < 0.25))]
    assert [1.375, 1.375] not in unscanned_cells(narrow, np.zeros(2), 0.25, close_gap=0.75).tolist()


def test_a_space_nowhere_a_room_wide_gets_no_footprint_and_the_others_keep_theirs(caplog):
    """A 0.6 m strip between two walls (a space the parser cut off) is no room: no footprint,
    a warning; before, it stopped the stage with 'fill no grid cell'."""
    rng = np.random.default_rng(23)
    room = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 2.8, space=0)
    strip = sample_room(rng, 0.0, 3.2, 4.0, 3.8, 2.8, space=1)
    df = pd.concat([room, strip], ignore_index=True)
    xyz = df[["x", "y", "z"]].to_numpy()
    zeros = np.zeros(len(df), dtype=np.int16)
    with caplog.at_level("WARNING", logger="orthobim.footprints"):
        fps = extract_footprints(xyz[:, :2], xyz[:, 2], df["gt_class"].to_numpy(), df["gt_space"].to_numpy(), zeros,
                                 settings=settings(ExtractFootprints))
    assert list(fps) == [0] and fps[0].polygon.area == pytest.approx(12.0, abs=0.3)
    assert "space 1: a space's" in caplog.text and "nowhere 1.2 m wide" in caplog.text


def test_a_lone_room_seen_as_pieces_of_its_walls_is_the_box_they_span(caplog):
    """As the NavVis room: a mobile scan cropped to 1.5-3.4 m, no floor or ceiling, furniture hiding
    most of each wall, so only 1 m pieces at the corners are seen. Alone on its storey, the room is
    the 6 x 4 m box its walls' pieces span; beside another space, such a space stays no room."""
    rng = np.random.default_rng(31)

    def piece(x0, y0, x1, y1, n=400):
        t = rng.random(n)
        return np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), rng.uniform(1.5, 3.4, n)])

    corners = np.vstack([piece(0, 0, 1, 0), piece(0, 0, 0, 1), piece(5, 0, 6, 0), piece(6, 0, 6, 1),
                         piece(0, 4, 1, 4), piece(0, 3, 0, 4), piece(5, 4, 6, 4), piece(6, 3, 6, 4)])
    cls = np.full(len(corners), PointClass.WALL, dtype=np.int8)
    space, storey = np.zeros(len(corners), dtype=np.int32), np.zeros(len(corners), dtype=np.int16)
    with caplog.at_level("WARNING", logger="orthobim.footprints"):
        fps = extract_footprints(corners[:, :2], corners[:, 2], cls, space, storey, settings=settings(ExtractFootprints))
    assert list(fps) == [0] and fps[0].polygon.bounds == pytest.approx((0.0, 0.0, 6.0, 4.0), abs=0.02)
    assert "its storey's only space" in caplog.text
    # the same pieces beside a scanned room: a space among others is cut off by the parser, no room
    rng = np.random.default_rng(32)
    room = sample_room(rng, 8.0, 0.0, 12.0, 3.0, 2.8, space=1)
    xy = np.vstack([corners[:, :2], room[["x", "y"]].to_numpy()])
    z = np.concatenate([corners[:, 2], room["z"].to_numpy()])
    fps = extract_footprints(xy, z, np.concatenate([cls, room["gt_class"].to_numpy()]),
                             np.concatenate([space, room["gt_space"].to_numpy()]), np.zeros(len(xy), dtype=np.int16),
                             settings=settings(ExtractFootprints))
    assert list(fps) == [1]


def test_glass_in_a_window_recess_behind_the_face_is_not_the_face():
    """Room 0's outer wall (face y = 0) with two windows whose glass lies 0.13 m behind the face,
    seen densely (a real S3DIS room's): the glass outnumbers the face, but only the face reaches
    the floor, so the wall's interior face stays at y = 0."""
    df = _scene()
    rng = np.random.default_rng(8)
    windows = [(0.7, 1.9), (2.3, 3.4)]
    in_window = np.zeros(len(df), dtype=bool)
    for x0, x1 in windows:
        in_window |= (np.abs(df["y"]) < 1e-9) & (df["x"] > x0) & (df["x"] < x1) & (df["z"] > 0.8) & (df["z"] < 2.6)
    glass = []
    for x0, x1 in windows:
        n = 4000  # 0.025 m spacing: denser than the 0.05 m face
        glass.append(pd.DataFrame({"x": rng.uniform(x0, x1, n), "y": np.full(n, -0.13), "z": rng.uniform(0.8, 2.6, n)}))
    glass = pd.concat(glass, ignore_index=True)
    glass["gt_class"], glass["gt_space"] = np.int8(PointClass.WALL), np.int32(0)
    glass["class"], glass["space"], glass["storey"] = glass["gt_class"], glass["gt_space"], np.int16(0)
    scan = pd.concat([df[~in_window], glass], ignore_index=True)
    walls = _build(scan, Frame(0.0, (0.0, 0.0, 0.0)))[1]
    outer = [w for w in walls if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["start"][1] + outer["thickness"] / 2 == pytest.approx(0.0, abs=0.01)
    # with a reach every point has, the first estimate stands: pulled 9 cm back into the glass
    old = _build(scan, Frame(0.0, (0.0, 0.0, 0.0)), face_reach=10.0)[1]
    outer = [w for w in old if w["spaces"] == [-1, 0] and abs(w["start"][1] - w["end"][1]) < 1e-9][0]
    assert outer["start"][1] + outer["thickness"] / 2 < -0.05


def test_a_notch_narrower_than_the_offset_does_not_keep_a_corridor_off_its_shared_wall():
    """A corridor's footprint with a notch 0.2 m wide in its outer side: moved out by the
    exterior offset, the notch's sides cross, and the corridor kept its footprint whole; its
    side shared with the room beside it stayed on its face and the wall was drawn twice."""
    from orthobim.floorplan import centreline_polygons

    room = box(0.0, 0.0, 8.0, 3.0)
    corridor = box(0.0, 3.2, 8.0, 5.0).difference(box(5.0, 4.4, 5.2, 5.1))
    footprints = {0: room, 1: corridor}
    pairs = facing_pairs(footprints, [(0, 1)], max_gap=0.6, min_overlap=0.3)
    assert [round(p["centre"], 3) for p in pairs] == [3.1]
    rng = np.random.default_rng(0)
    xy = {s: np.array([q for q in rng.uniform((0.0, 0.0), (8.0, 5.0), (4000, 2)) if p.contains(shapely.Point(q))])
          for s, p in footprints.items()}
    out, report = centreline_polygons(footprints, pairs, 0.15, xy)
    assert out[1].bounds[1] == pytest.approx(3.1)  # on the middle line, as the room's side
    assert out[0].bounds[3] == pytest.approx(3.1)
    assert report[1]["moved"] and report[1]["edges_moved"] < report[1]["edges"] == 8
    assert out[1].is_valid and out[1].contains(shapely.Point(5.1, 4.3))  # the notch is kept, its sides as they were
    assert report[1]["outside_after"] <= report[1]["outside_before"]


def test_two_rooms_whose_edges_went_onto_one_face_still_share_the_wall():
    """Both rooms' footprints end on one face of the wall between them (the other face was
    shadowed from its room and its points given to the room beside): touching, or overlapping
    by less than snap_tolerance, they are a shared wall, not two exterior ones."""
    left, right = box(0.0, 0.0, 4.0, 3.0), box(3.9995, 0.0, 8.0, 3.0)
    pairs = facing_pairs({0: left, 1: right}, [(0, 1)], max_gap=0.6, min_overlap=0.3, same_line=0.05)
    assert len(pairs) == 1 and pairs[0]["gap"] == 0.0 and pairs[0]["centre"] == pytest.approx(3.99975)
    assert facing_pairs({0: left, 1: right}, [(0, 1)], max_gap=0.6, min_overlap=0.3) == []  # as before
    # edges farther into each other than a line's tolerance are two rooms overlapping, no wall
    deep = box(3.9, 0.0, 8.0, 3.0)
    assert facing_pairs({0: left, 1: deep}, [(0, 1)], max_gap=0.6, min_overlap=0.3, same_line=0.05) == []


def test_a_doorway_bulge_at_a_corridors_end_moves_in_onto_the_end_wall_with_its_short_neighbour():
    """A corridor's grid footprint (a fresh matrix building's, rounded) whose east end runs out
    through its entrance door: a 1.25 m edge 0.34 m beyond the end wall's face between a 0.25 m
    and a 0.73 m edge 0.25 m beyond it. The 0.25 m edge is too short to find the face; left
    there while its neighbours and the long side below move onto their faces, it made the
    moves cross: the end stayed out, and the end wall was fitted 0.32 m outside the building."""
    from orthobim.footprints import snap_edges_to_faces

    rng = np.random.default_rng(6)
    walls = np.vstack([_wall_line(rng, 4.0, 3.24, 23.66, 3.24, 8000), _wall_line(rng, 4.0, 5.0, 23.66, 5.0, 8000),
                       _wall_line(rng, 4.0, 3.24, 4.0, 5.0), _wall_line(rng, 23.66, 3.24, 23.66, 5.0)])
    grid = Polygon([(8.656, 3.252), (3.906, 3.252), (3.906, 3.502), (3.656, 3.502), (3.656, 4.752), (3.906, 4.752),
                    (3.906, 5.002), (10.656, 5.002), (10.656, 5.232), (11.906, 5.232), (11.906, 5.002),
                    (12.406, 5.002), (12.406, 5.232), (23.906, 5.232), (23.906, 4.502), (23.998, 4.502),
                    (23.998, 3.252), (23.906, 3.252), (23.906, 3.002), (8.656, 3.002)])
    poly, _ = snap_edges_to_faces(grid, walls, max_in=0.6, max_out=2.5, min_cover=0.3, step_depth=0.6,
                                  step_length=1.2, **FACES)
    assert poly.bounds[2] == pytest.approx(23.66, abs=0.005)
    assert poly.bounds == pytest.approx((4.0, 3.24, 23.66, 5.0), abs=0.01)


def test_each_space_says_where_its_ceiling_came_from():
    """Room 1's ceiling cropped away: its ceiling is its walls' top, and the model says so (the
    labelling reads it); the others' are their ceiling points'."""
    df = _scene()
    df = df[~((df["space"] == 1) & (df["class"] == PointClass.CEILING))].reset_index(drop=True)
    _, _, spaces, _, report = _build(df, Frame(0.0, (0.0, 0.0, 0.0)))
    source = {s["id"]: s["ceiling_source"] for s in spaces}
    assert source == {0: "ceiling", 1: "walls", 2: "ceiling"}
    assert report["storeys"][0]["ceiling_sources"] == {"ceiling": 2, "walls": 1}
    assert {s["id"]: s["ceiling"] for s in spaces}[1] == pytest.approx(3.0, abs=0.05)
