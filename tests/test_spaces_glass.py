"""Glass partitions: a scanner sees only their mullions, and the rooms either side must not merge."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import rand_score

from conftest import sample_room, settings, wall_points
from orthobim.footprints import ExtractFootprints, extract_footprints
from orthobim.frame import rotate_xy
from orthobim.schema import PointClass
from orthobim.spaces import ParseSpaces, glazed_partitions, parse_spaces

HEIGHT = 2.8


def _post(rng, x, y, z1=HEIGHT, space=0, width=0.05, depth=0.1, z0=0.0):
    """The four faces of a mullion, ``width`` along y and ``depth`` across, centred at (x, y), seen from z0 up."""
    x0, x1, y0, y1 = x - depth / 2, x + depth / 2, y - width / 2, y + width / 2
    sides = [(x0, y0, x0, y1), (x1, y0, x1, y1), (x0, y0, x1, y0), (x0, y1, x1, y1)]
    return pd.concat([wall_points(rng, *s, z0, z1, space, spacing=0.02) for s in sides], ignore_index=True)


def _xyz(*parts):
    return pd.concat(parts, ignore_index=True)[["x", "y", "z"]].to_numpy()


def _panes(xyz, angle=0.0, clutter=None):
    s = settings(ParseSpaces)
    return glazed_partitions(xyz, angle, cell=s.label_cell, min_points=s.barrier_min_points,
                             max_gap=s.partition_gap, post_size=s.post_size, post_height=s.post_height,
                             clutter_xyz=clutter)[0]


def _box(rng, x0, y0, x1, y1, z1, spacing=0.03):
    """Clutter points on the sides and top of a cabinet standing on the floor."""
    sides = [wall_points(rng, *s, 0.0, z1, 0, spacing=spacing)
             for s in [(x0, y0, x1, y0), (x0, y1, x1, y1), (x0, y0, x0, y1), (x1, y0, x1, y1)]]
    n = int((x1 - x0) * (y1 - y0) / spacing**2)
    top = pd.DataFrame({"x": rng.uniform(x0, x1, n), "y": rng.uniform(y0, y1, n), "z": z1})
    return _xyz(*sides, top)


def _near(panes, x, y, r=0.1):
    return bool(len(panes)) and bool((np.hypot(panes[:, 0] - x, panes[:, 1] - y) < r).any())


@pytest.fixture
def room_walls(rng):
    """A 6 x 3.6 m room's four walls: the partition runs across it at x = 3."""
    return [wall_points(rng, *w, 0.0, HEIGHT, 0) for w in
            [(0, 0, 6, 0), (0, 3.6, 6, 3.6), (0, 0, 0, 3.6), (6, 0, 6, 3.6)]]


def test_mullions_in_a_row_between_two_walls_are_a_partition_and_its_panes_are_filled(rng, room_walls):
    posts = [_post(rng, 3.0, y) for y in (0.05, 1.2, 2.4, 3.55)]
    panes = _panes(_xyz(*room_walls, *posts))
    for y in (0.6, 1.8, 3.0):  # each pane between two mullions
        assert _near(panes, 3.0, y)
    assert not _near(panes, 1.5, 1.8, r=1.0) and not _near(panes, 4.5, 1.8, r=1.0)  # nothing in the rooms
    assert np.abs(panes[:, 0] - 3.0).max() < 0.15


def test_a_turned_building_finds_its_partition_in_its_own_frame(rng, room_walls):
    posts = [_post(rng, 3.0, y) for y in (0.05, 1.2, 2.4, 3.55)]
    angle = np.deg2rad(17.0)
    xyz = _xyz(*room_walls, *posts)
    turned = np.column_stack([rotate_xy(xyz[:, :2], angle), xyz[:, 2]])
    panes = rotate_xy(_panes(turned, angle), -angle)
    assert all(_near(panes, 3.0, y) for y in (0.6, 1.8, 3.0))
    assert np.abs(panes[:, 0] - 3.0).max() < 0.15


def test_a_thick_partitions_mullions_seen_from_both_sides_are_still_posts(rng, room_walls):
    """Each mullion of a 0.25 m deep frame shows two faces, apart across the line: neither hides the other."""
    faces = [wall_points(rng, x, y - 0.025, x, y + 0.025, 0.0, HEIGHT, 0, spacing=0.02)
             for y in (1.2, 2.4) for x in (2.88, 3.12)]
    panes = _panes(_xyz(*room_walls, *faces))
    assert all(_near(panes, 3.0, y, r=0.15) for y in (0.6, 1.8, 3.0))


def test_a_chair_called_wall_beside_a_mullion_does_not_hide_it(rng, room_walls):
    """A chair's back 0.3 m from the middle mullion, across the partition's line, called wall:
    low, it is no wall's face running on from the mullion, and the run of posts holds."""
    posts = [_post(rng, 3.0, y) for y in (0.05, 1.2, 2.4, 3.55)]
    chair = wall_points(rng, 2.65, 2.35, 2.65, 2.45, 0.4, 0.9, 0, spacing=0.02)
    panes = _panes(_xyz(*room_walls, *posts, chair))
    assert all(_near(panes, 3.0, y) for y in (0.6, 1.8, 3.0))


def test_a_deep_mullion_with_a_low_cabinet_called_wall_against_it_is_still_a_post(rng, room_walls):
    """A 0.3 m deep frame; a cabinet 0.75 m high against the glass, touching the middle
    mullion, called wall: in plan one piece 0.7 m across, larger than a post. Only the mullion
    reaches the top, and it alone is the post."""
    posts = [_post(rng, 3.0, y, depth=0.3) for y in (0.05, 1.2, 2.4, 3.55)]
    cabinet = [wall_points(rng, *w, 0.0, 0.75, 0, spacing=0.02) for w in
               [(2.4, 2.15, 2.84, 2.15), (2.4, 2.65, 2.84, 2.65), (2.4, 2.15, 2.4, 2.65), (2.84, 2.15, 2.84, 2.65)]]
    panes = _panes(_xyz(*room_walls, *posts, *cabinet))
    assert all(_near(panes, 3.0, y, r=0.15) for y in (0.6, 1.8, 3.0))
    assert not _near(panes, 2.6, 2.4, r=0.15)  # the cabinet is no pane


def test_a_mullion_whose_foot_a_bookcase_hides_still_reaches_the_floor(rng, room_walls):
    """A bookcase 2 m high against the glass hides the middle mullion up to 1.9 m: what stands
    against a post from the floor carries it down; a lamp hanging over a desk is not carried."""
    posts = [_post(rng, 3.0, y, z0=z0) for y, z0 in ((0.05, 0.0), (1.2, 0.0), (2.4, 1.9), (3.55, 0.0))]
    bookcase = _box(rng, 2.55, 2.0, 2.95, 2.8, 2.0)
    walls = _xyz(*room_walls, *posts)
    assert not _near(_panes(walls), 3.0, 3.0)  # without what hides it, the mullion is too short
    panes = _panes(walls, clutter=bookcase)
    assert all(_near(panes, 3.0, y) for y in (0.6, 1.8, 3.0))
    lamp = _post(rng, 3.0, 2.4, z0=2.3)
    desk = _box(rng, 2.6, 2.2, 3.4, 2.6, 0.75)
    low = _panes(_xyz(*room_walls, *[_post(rng, 3.0, y) for y in (0.05, 1.2, 3.55)], lamp), clutter=desk)
    assert not _near(low, 3.0, 3.0)


def test_a_pipe_standing_in_a_room_is_no_partition(rng, room_walls):
    """A riser 1.2 m from one wall, a chair between it and the other: no wall within reach on both sides."""
    pipe = _post(rng, 3.0, 2.4)
    chair = wall_points(rng, 2.95, 1.0, 3.05, 1.0, 0.4, 0.9, 0)
    assert len(_panes(_xyz(*room_walls, pipe, chair))) == 0


def test_a_post_in_front_of_a_wall_does_not_run_through_the_room_to_the_next(rng, room_walls):
    """A tall post 0.25 m before one wall with only furniture between it and the wall 3 m across."""
    post = _post(rng, 3.0, 3.35)
    desks = [wall_points(rng, 2.95, y, 3.05, y, 0.5, 0.8, 0) for y in (1.0, 1.4, 2.2)]
    assert len(_panes(_xyz(*room_walls, post, *desks))) == 0


def test_a_corridor_walls_face_seen_in_pieces_is_no_row_of_posts_across_the_corridor(rng):
    """A wall's face seen in short pieces: each is as small and as tall as a mullion, but its
    neighbours across its line run on along the face, farther than a wall is deep."""
    walls = [wall_points(rng, *w, 0.0, HEIGHT, 0) for w in [(0, -0.3, 4, -0.3), (0, 1.5, 4, 1.5)]]
    pieces = [wall_points(rng, x0, 0.0, x1, 0.0, 0.0, HEIGHT, 0) for x0, x1 in
              [(0.0, 0.45), (0.7, 0.85), (1.1, 1.4), (1.65, 1.8), (2.05, 4.0)]]
    panes = _panes(_xyz(*walls, *pieces))
    assert len(panes) == 0


def test_a_wall_seen_in_a_mobile_scanners_strips_is_no_glass(rng, room_walls):
    """Both faces of a wall across the room seen only in strips 5 cm wide every 0.25 m, as a
    mobile scanner's lines leave them: each strip is as small and as tall as a mullion, but no
    gap between them is as wide as a pane."""
    strips = [wall_points(rng, x, y, x, y + 0.05, 0.0, HEIGHT, 0, spacing=0.02)
              for y in np.arange(0.1, 3.5, 0.25) for x in (2.95, 3.05)]
    assert len(_panes(_xyz(*room_walls, *strips))) == 0


def test_short_posts_are_furniture_and_close_nothing(rng, room_walls):
    """Chair backs or shelving called wall stand in rows too, but do not reach the ceiling."""
    posts = [_post(rng, 3.0, y, z1=1.1) for y in (0.05, 1.2, 2.4, 3.55)]
    assert len(_panes(_xyz(*room_walls, *posts))) == 0


def test_a_corridors_mouth_between_walls_lined_up_across_it_stays_open(rng):
    """Two rooms' walls at x = 3 line up across a 1.2 m corridor: no post stands between them."""
    walls = [wall_points(rng, *w, 0.0, HEIGHT, 0) for w in [
        (0, 0, 8, 0), (0, 3.0, 8, 3.0), (0, 4.2, 8, 4.2), (0, 7.2, 8, 7.2),  # rooms' and corridor's walls
        (3.0, 0, 3.0, 3.0), (3.0, 4.2, 3.0, 7.2),  # the walls lined up across the corridor
        (3.1, 0, 3.1, 3.0), (3.1, 4.2, 3.1, 7.2),  # and their other faces
    ]]
    # a lamp called wall hangs in the corridor, on the line
    lamp = wall_points(rng, 3.0, 3.5, 3.1, 3.5, 2.5, HEIGHT, 0)
    assert len(_panes(_xyz(*walls, lamp))) == 0


def test_two_offices_behind_a_glass_partition_are_two_spaces(rng):
    """One ceiling spans both offices: only the mullions tell them apart."""
    room = sample_room(rng, 0, 0, 6, 3.6, HEIGHT, 0)
    east = room["x"].to_numpy() > 3.0
    room["gt_space"] = np.where(east, 1, 0)
    posts = [_post(rng, 3.0, y, space=0) for y in (0.05, 1.2, 2.4, 3.55)]
    # the bottom rail, 6 cm high, the classifier calls floor
    rail = pd.DataFrame({"x": rng.uniform(2.96, 3.04, 400), "y": rng.uniform(0.1, 3.5, 400), "z": 0.06,
                         "gt_class": np.int8(PointClass.FLOOR), "gt_space": np.int32(0)})
    # a cabinet against the glass, its back on the partition's line, the classifier calls clutter
    cabinet = pd.DataFrame(_box(rng, 2.55, 1.5, 2.97, 2.0, 1.0), columns=["x", "y", "z"]).assign(
        gt_class=np.int8(PointClass.CLUTTER), gt_space=np.int32(0))
    pts = pd.concat([room, *posts, rail, cabinet], ignore_index=True)
    pts["class"] = pts["gt_class"]
    pts["storey"] = np.int16(0)
    # normals: walls along y face x, walls along x (and the mullions' short sides) face y
    wall = (pts["gt_class"] == PointClass.WALL).to_numpy()
    on_x = wall & (np.isclose(pts["x"] % 3.0, 0.0, atol=0.06) | np.isclose(pts["x"], 3.05) | np.isclose(pts["x"], 6.0))
    pts["nx"] = np.where(on_x, 1.0, 0.0).astype(np.float32)
    pts["ny"] = np.where(wall & ~on_x, 1.0, 0.0).astype(np.float32)
    pts["nz"] = np.where(wall, 0.0, 1.0).astype(np.float32)
    s = dict(min_points=100)
    seen, graph = parse_spaces(pts, settings=settings(ParseSpaces, **s))
    blind, _ = parse_spaces(pts, settings=settings(ParseSpaces, partition_gap=0.0, **s))
    assert blind["space"].nunique() == 1  # without the mullions' evidence one ceiling, one space
    # the paper's ceiling-only mode (label_cell 0) has no grid to lay panes on: Algorithm 1 as is
    paper, paper_graph = parse_spaces(pts, settings=settings(ParseSpaces, label_cell=0.0, **s))
    assert paper["space"].nunique() == 1 and paper_graph.graph["storeys"]["0"]["glazed_area"] == 0
    assert not paper["frame"].any()
    assert graph.number_of_nodes() == 2 and graph.has_edge(0, 1)
    on_rail = np.isclose(pts["z"], 0.06) & (pts["gt_class"] == PointClass.FLOOR).to_numpy()
    inside = ~wall & ~on_rail
    assert rand_score(pts.loc[inside, "gt_space"], seen.loc[inside, "space"]) > 0.99
    assert graph.graph["storeys"]["0"]["glazed_area"] > 0.2
    # what stands against the glass is no frame: the cabinet's back on the line stays clutter
    is_cabinet = (pts["gt_class"] == PointClass.CLUTTER).to_numpy()
    assert (seen.loc[is_cabinet, "class"] == PointClass.CLUTTER).all() and not seen.loc[is_cabinet, "frame"].any()
    # the rail is the partition's, not the floor's: wall, and no room's footprint
    assert (seen.loc[on_rail, "class"] == PointClass.WALL).mean() > 0.95
    # each half of it faces its own room, as a wall's faces do: the footprints meet at the frame
    west = seen.loc[inside & (pts["x"] < 2.5).to_numpy(), "space"].mode()[0]
    rail_x, rail_space = pts.loc[on_rail, "x"].to_numpy(), seen.loc[on_rail, "space"].to_numpy()
    assert ((rail_space == west) == (rail_x < 3.0)).mean() > 0.9
    # the frame is inside the wall: the two rooms' footprints stop at it, no nearer than touching
    # (the plan's snap tolerance), and the plan pairs them as one shared wall
    fps = extract_footprints(pts[["x", "y"]].to_numpy(), pts["z"].to_numpy(), seen["class"].to_numpy(),
                             seen["space"].to_numpy(), seen["storey"].to_numpy(),
                             settings=settings(ExtractFootprints), frame=seen["frame"].to_numpy())
    east = 1 - west
    assert -0.05 < fps[east].polygon.bounds[0] - fps[west].polygon.bounds[2] < 0.3
    floor = (pts["gt_class"] == PointClass.FLOOR).to_numpy() & ~on_rail
    # the rest of the floor stays floor: at most the two grid cells (0.2 m of 6) the frame lies in
    assert (seen.loc[floor, "class"] == PointClass.FLOOR).mean() > 1.0 - 0.24 / 6


def test_an_office_between_two_glass_partitions_keeps_its_place_between_their_frames(rng):
    """With glass on both sides a room has no face across x: its partitions' frames hold it there."""
    room = sample_room(rng, 0, 0, 9, 3.6, HEIGHT, 0)
    room["gt_space"] = np.digitize(room["x"], [3.0, 6.0])
    posts = [_post(rng, x, y) for x in (3.0, 6.0) for y in (0.05, 1.2, 2.4, 3.55)]
    pts = pd.concat([room, *posts], ignore_index=True)
    pts["class"] = pts["gt_class"]
    pts["storey"] = np.int16(0)
    wall = (pts["gt_class"] == PointClass.WALL).to_numpy()
    on_x = wall & (np.isclose(pts["x"], 0.0, atol=0.06) | np.isclose(pts["x"], 9.0, atol=0.06)
                   | np.isclose(pts["x"] % 3.0, 2.95) | np.isclose(pts["x"] % 3.0, 0.05))
    pts["nx"] = np.where(on_x, 1.0, 0.0).astype(np.float32)
    pts["ny"] = np.where(wall & ~on_x, 1.0, 0.0).astype(np.float32)
    pts["nz"] = np.where(wall, 0.0, 1.0).astype(np.float32)
    seen, graph = parse_spaces(pts, settings=settings(ParseSpaces, min_points=100))
    assert graph.number_of_nodes() == 3
    middle = seen.loc[(~wall & (np.abs(pts["x"] - 4.5) < 1.0)).to_numpy(), "space"].mode()[0]
    fps = extract_footprints(pts[["x", "y"]].to_numpy(), pts["z"].to_numpy(), seen["class"].to_numpy(),
                             seen["space"].to_numpy(), seen["storey"].to_numpy(),
                             settings=settings(ExtractFootprints), nz=pts["nz"].to_numpy(),
                             frame=seen["frame"].to_numpy())
    x0, _, x1, _ = fps[middle].polygon.bounds
    assert abs(x0 - 3.0) < 0.2 and abs(x1 - 6.0) < 0.2
    assert fps[middle].pinned[0]  # placed as measured, not moved across by the optimiser


def test_a_tall_thing_by_a_corridors_wall_is_no_partition_across_it(rng):
    """A corridor 1.5 m wide; something tall stands 0.15 m off its north wall (a pipe, an open
    leaf with a lamp above it). A mullion so near a wall would be the wall's end: no pane runs
    from it across the corridor, though the south wall is within reach."""
    walls = [wall_points(rng, *w, 0.0, HEIGHT, 0) for w in [(0, 0, 6, 0), (0, 1.5, 6, 1.5)]]
    thing = _post(rng, 3.0, 1.3)
    assert len(_panes(_xyz(*walls, thing))) == 0
    # a mullion in the middle, as a partition across it has, is one
    assert _near(_panes(_xyz(*walls, _post(rng, 3.0, 0.75))), 3.0, 0.4)
