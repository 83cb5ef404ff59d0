"""Geometric features on clouds whose answers are known: planes, a line, a box room."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from orthobim.errors import EmptyInputError, ParamsError, SchemaError
from conftest import settings
from orthobim.features import KNOWN_FEATURES, ComputeFeatures, compute_features, orient_normals

DEFAULT = ["planarity", "verticality", "normal_z", "normal_change_rate"]


def only(features, **overrides):
    """The pipeline's compute_features settings, computing just ``features``."""
    return settings(ComputeFeatures, features=features, extra_features=[], **overrides)


def _grid(n0, n1, step=0.05):
    u, v = np.meshgrid(np.arange(n0) * step, np.arange(n1) * step, indexing="ij")
    return u.ravel(), v.ravel()


def table(xyz, **extra):
    return pd.DataFrame({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], **extra})


def floor_and_ceiling(offset=(0.0, 0.0, 0.0)):
    u, v = _grid(40, 40)
    rng = np.random.default_rng(3)
    floor = np.c_[u, v, np.zeros(len(u))]
    ceiling = np.c_[u, v, np.full(len(u), 3.0)]
    xyz = np.r_[floor, ceiling] + rng.normal(0, 0.002, (2 * len(u), 3)) + np.asarray(offset)
    return xyz, len(u)


def test_horizontal_plane_is_planar_and_not_vertical():
    xyz, n = floor_and_ceiling()
    out = compute_features(table(xyz[:n]), settings=only(DEFAULT), viewpoints=[1.0, 1.0, 1.5])
    assert out["planarity"].median() > 0.9
    assert out["verticality"].max() < 0.02
    assert out["normal_change_rate"].median() < 0.01
    assert out["normal_z"].min() > 0.98


def test_vertical_plane_has_verticality_one():
    u, v = _grid(40, 40)
    wall = np.c_[np.zeros(len(u)), u, v]
    out = compute_features(table(wall), settings=only(DEFAULT), viewpoints=[1.0, 1.0, 1.0])
    assert out["verticality"].min() > 0.99
    assert np.abs(out["normal_z"]).max() < 0.01
    assert out["planarity"].median() > 0.9
    # oriented toward the viewpoint at x = +1
    assert out["nx"].min() > 0.99


def test_floor_points_up_and_ceiling_down_toward_a_viewpoint_between():
    xyz, n = floor_and_ceiling()
    out = compute_features(table(xyz), settings=only(DEFAULT), viewpoints=[1.0, 1.0, 1.5])
    assert out["normal_z"][:n].min() > 0.98
    assert out["normal_z"][n:].max() < -0.98
    assert np.array_equal(out["normal_z"].to_numpy(), out["nz"].to_numpy())


def test_far_floor_points_still_point_up():
    # 30 m from the viewpoint, a floor normal tilted by noise must not flip
    u, v = _grid(600, 20)
    rng = np.random.default_rng(0)
    floor = np.c_[u, v, rng.normal(0, 0.01, len(u))]
    out = compute_features(table(floor), settings=only(["normal_z"]), viewpoints=[0.0, 0.5, 1.5])
    assert out["normal_z"].min() > 0


def test_orientation_follows_each_points_storey_viewpoint():
    # Two floors: with per-storey viewpoints both point up; with one viewpoint between them
    # the upper floor would point down.
    u, v = _grid(30, 30)
    xyz = np.r_[np.c_[u, v, np.zeros(len(u))], np.c_[u, v, np.full(len(u), 3.3)]]
    storey = np.r_[np.zeros(len(u)), np.ones(len(u))].astype(np.int16)
    points = table(xyz, storey=storey)
    storeys = [
        {"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [0.7, 0.7, 1.5]},
        {"id": 1, "floor": 3.3, "ceiling": 6.3, "viewpoint": [0.7, 0.7, 4.8]},
    ]
    out = compute_features(points, settings=only(["normal_z", "height_above_floor", "relative_height"]), storeys=storeys)
    assert out["normal_z"].min() > 0.98
    assert np.abs(out["height_above_floor"]).max() < 1e-5
    assert np.abs(out["relative_height"]).max() < 1e-5
    single = compute_features(points, settings=only(["normal_z"]), viewpoints=[0.7, 0.7, 1.5])
    assert single["normal_z"][storey == 1].max() < -0.98


def test_huge_offsets_give_the_same_features():
    offset = (690000.0, 5_300_000.0, 500.0)
    near, _ = floor_and_ceiling()
    far, _ = floor_and_ceiling(offset)
    a = compute_features(table(near), settings=only(DEFAULT), viewpoints=[1.0, 1.0, 1.5])
    b = compute_features(table(far), settings=only(DEFAULT), viewpoints=np.add([1.0, 1.0, 1.5], offset))
    for column in DEFAULT:
        assert np.allclose(a[column], b[column], atol=1e-4), column


def test_a_line_has_low_planarity_and_high_linearity():
    line = np.c_[np.arange(100) * 0.02, np.zeros(100), np.zeros(100)]
    line += np.random.default_rng(1).normal(0, 0.001, line.shape)
    out = compute_features(table(line), settings=only(["planarity", "linearity", "sphericity"]))
    assert out["planarity"].max() < 0.1
    assert out["linearity"].min() > 0.9


def test_isotropic_blob_has_high_change_rate():
    blob = np.random.default_rng(2).uniform(-0.5, 0.5, (3000, 3))
    out = compute_features(table(blob), settings=only(["normal_change_rate", "sphericity", "omnivariance", "eigenentropy"]))
    assert out["normal_change_rate"].median() > 0.2
    assert out["sphericity"].median() > 0.5
    assert out["omnivariance"].median() > 0.25
    assert out["eigenentropy"].median() > 1.0


def test_isolated_points_get_defined_values():
    xyz = np.array([[0.0, 0, 0], [10.0, 0, 0], [10.01, 0, 0], [20.0, 0, 0]])
    out = compute_features(table(xyz), settings=only(list(KNOWN_FEATURES)[:9]))
    assert not out.isna().any().any()
    assert (out[["nx", "ny", "nz"]].to_numpy() == 0).all()
    assert (out["verticality"] == 1).all() and (out["normal_z"] == 0).all()
    assert (out["planarity"] == 0).all() and (out["sphericity"] == 1).all()
    assert out["normal_change_rate"].to_numpy() == pytest.approx(1 / 3)
    assert out["neighbour_count"].tolist() == [1, 2, 2, 1]


def test_neighbour_count_on_a_grid():
    u, v = _grid(21, 21, step=0.1)
    xyz = np.c_[u, v, np.zeros(len(u))]
    out = compute_features(table(xyz), settings=settings(ComputeFeatures, radius=0.1001, features=["neighbour_count"]))
    centre = (np.abs(xyz[:, 0] - 1.0) < 1e-9) & (np.abs(xyz[:, 1] - 1.0) < 1e-9)
    assert out["neighbour_count"][centre].item() == 5
    assert out["neighbour_count"].dtype == np.int32


def test_columns_are_float32_and_others_kept():
    xyz, _ = floor_and_ceiling()
    points = table(xyz, gt_class=np.ones(len(xyz), dtype=np.int8))
    out = compute_features(points, settings=only(DEFAULT))
    for column in ["nx", "ny", "nz", *DEFAULT]:
        assert out[column].dtype == np.float32
    assert (out["gt_class"] == 1).all()
    assert list(out.columns[: len(points.columns)]) == list(points.columns)
    assert "nx" not in points.columns  # the input is not modified


def test_unknown_feature_lists_the_known_ones():
    xyz, _ = floor_and_ceiling()
    with pytest.raises(ParamsError, match="known: planarity"):
        compute_features(table(xyz), settings=only(["planarity", "curvature"]))


def test_storey_features_need_the_storey_table():
    xyz, _ = floor_and_ceiling()
    with pytest.raises(ParamsError, match="storey table"):
        compute_features(table(xyz), settings=only(["height_above_floor"]))


def test_per_storey_viewpoints_need_the_storey_column():
    xyz, _ = floor_and_ceiling()
    with pytest.raises(SchemaError, match="storey column"):
        compute_features(table(xyz), settings=only(DEFAULT), viewpoints={0: [0, 0, 1], 1: [0, 0, 4]})


def test_empty_table_is_refused():
    with pytest.raises(EmptyInputError):
        compute_features(table(np.zeros((0, 3))), settings=only(DEFAULT))


def test_orient_normals_keeps_zero_normals_zero():
    normals = np.array([[0.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    xyz = np.array([[0.0, 0, 0], [0, 0, 5.0], [2.0, 0, 1.0]])
    out = orient_normals(normals, xyz, np.array([0.0, 0.0, 1.0]))
    assert out.tolist() == [[0, 0, 0], [0, 0, -1], [-1, 0, 0]]


def test_column_features_tell_furniture_from_the_wall_behind_it():
    """A 1.8 m bookshelf 0.4 m in front of a wall: its face stops well below the ceiling."""
    rng = np.random.default_rng(4)
    from conftest import sample_room

    room = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 3.0, space=0)
    u, v = np.meshgrid(np.arange(1.0, 2.0, 0.03), np.arange(0.0, 1.8, 0.03))
    shelf = pd.DataFrame({"x": u.ravel(), "y": np.full(u.size, 2.6), "z": v.ravel(), "gt_class": 3, "gt_space": 0})
    pts = pd.concat([room, shelf], ignore_index=True)
    pts["storey"] = np.int16(0)
    storeys = [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [2.0, 1.5, 1.5]}]
    out = compute_features(pts, settings=only(["column_top", "column_bottom"]), storeys=storeys)
    wall = (out["gt_class"] == 2) & (out["y"] == 3.0) & out["z"].between(0.5, 2.5) & out["x"].between(1.2, 1.8)
    face = (out["gt_class"] == 3) & out["z"].between(0.5, 1.5) & out["x"].between(1.2, 1.8)
    # the wall reaches the ceiling, less the corner where its normals tilt
    assert out.loc[wall, "column_top"].median() > 0.9
    assert out.loc[face, "column_top"].median() == pytest.approx(1.8 / 3.0, abs=0.03)
    assert out.loc[face, "column_bottom"].median() == pytest.approx(0.0, abs=0.03)
    with pytest.raises(ParamsError, match="column_cell"):
        compute_features(pts, settings=only(["column_top"], column_cell=0.0), storeys=storeys)


def test_column_features_do_not_depend_on_the_rooms_ceiling_height():
    """A room with a 2.4 m ceiling beside one of 3.0 m: its walls still reach the top of their column."""
    rng = np.random.default_rng(5)
    from conftest import sample_room

    high = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 3.0, space=0)
    low = sample_room(rng, 5.0, 0.0, 9.0, 3.0, 2.4, space=1)
    pts = pd.concat([high, low], ignore_index=True)
    pts["storey"] = np.int16(0)
    storeys = [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [4.5, 1.5, 1.5]}]
    out = compute_features(pts, settings=only(["column_top"]), storeys=storeys)
    wall = (out["gt_class"] == 2) & out["z"].between(0.5, 1.9) & (out["y"] == 0.0)
    assert out.loc[wall & (out["gt_space"] == 1), "column_top"].median() > 0.9
    assert out.loc[wall & (out["gt_space"] == 0), "column_top"].median() > 0.9


def _two_rooms_with_a_shared_wall(rng):
    """A 3.0 m room at x 0..4 and a 2.4 m room at x 4.2..8 behind a 0.2 m wall, one storey."""
    from conftest import sample_room

    high = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 3.0, space=0)
    low = sample_room(rng, 4.2, 0.0, 8.0, 3.0, 2.4, space=1)
    pts = pd.concat([high, low], ignore_index=True)
    pts["storey"] = np.int16(0)
    return pts, [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [4.1, 1.5, 1.5]}]


def test_a_wall_beside_a_higher_room_reaches_its_own_ceiling():
    """The lower room's face of the shared wall runs to its ceiling: column_top 1, not 2.4 / 3.0."""
    pts, storeys = _two_rooms_with_a_shared_wall(np.random.default_rng(8))
    face = (pts["gt_class"] == 2) & (pts["x"] == 4.2) & pts["z"].between(0.5, 1.9) & pts["y"].between(0.5, 2.5)
    out = compute_features(pts, settings=only(["column_top", "column_bottom"]), storeys=storeys)
    # the face's vertical points stop about 0.22 m short of the ceiling, where the sphere takes
    # in the ceiling and the normals tilt: (2.4 - 0.22) / 2.4
    top = out.loc[face, "column_top"].median()
    assert top == pytest.approx(0.91, abs=0.01)
    # and as short of the floor
    assert out.loc[face, "column_bottom"].median() == pytest.approx(1.0 - top, abs=0.01)
    # the ceiling looked for one cell around takes in the next room's, 0.6 m higher: (2.4 - 0.22) / 3.0
    old = compute_features(pts, settings=only(["column_top"], column_floor_span_cells=1, column_ceiling_span_cells=1), storeys=storeys)
    assert old.loc[face, "column_top"].median() == pytest.approx(top * 2.4 / 3.0, abs=0.005)


def test_a_table_top_over_an_unseen_floor_keeps_its_height():
    """A 1.6 x 1.0 m desk top at 0.75 m with no floor seen under it: its column's floor is found
    0.5 m around, so column_bottom is 0.75 / 3.0 in the middle of the desk, not 0."""
    rng = np.random.default_rng(9)
    from conftest import sample_room

    room = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 3.0, space=0)
    under = room["x"].between(1.0, 2.6) & room["y"].between(1.0, 2.0) & (room["gt_class"] == 1)
    u, v = np.meshgrid(np.arange(1.0, 2.6, 0.04), np.arange(1.0, 2.0, 0.04))
    top = pd.DataFrame({"x": u.ravel(), "y": v.ravel(), "z": 0.75, "gt_class": 3, "gt_space": 0})
    pts = pd.concat([room[~under], top], ignore_index=True)
    pts["storey"] = np.int16(0)
    storeys = [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [0.5, 0.5, 1.5]}]
    middle = (pts["gt_class"] == 3) & pts["x"].between(1.6, 2.0) & pts["y"].between(1.3, 1.7)
    out = compute_features(pts, settings=only(["column_top", "column_bottom"]), storeys=storeys)
    # no vertical surface in the column: both features are the point's own height
    assert out.loc[middle, "column_bottom"].median() == pytest.approx(0.25, abs=0.01)
    assert out.loc[middle, "column_top"].median() == pytest.approx(0.25, abs=0.01)
    near = compute_features(pts, settings=only(["column_bottom"], column_floor_span_cells=1), storeys=storeys)
    assert near.loc[middle, "column_bottom"].median() == pytest.approx(0.0, abs=0.01)


@pytest.mark.parametrize("key, value", [("column_floor_span_cells", -1), ("column_ceiling_span_cells", 0.5)])
def test_column_spans_must_be_whole_numbers(key, value):
    pts, storeys = _two_rooms_with_a_shared_wall(np.random.default_rng(3))
    with pytest.raises(ParamsError, match=key):
        compute_features(pts, settings=only(["column_top"], **{key: value}), storeys=storeys)


def _surface(u0, u1, v0, v1, make_xyz, cls, step=0.04):
    u, v = np.meshgrid(np.arange(u0 + step / 2, u1, step), np.arange(v0 + step / 2, v1, step))
    x, y, z = make_xyz(u.ravel(), v.ravel())
    return pd.DataFrame({"x": x, "y": y, "z": z, "gt_class": cls, "gt_space": 0})


def test_column_cover_is_lower_in_a_window_than_over_a_desk():
    """A 3 m room with a 1 m wide window (sill 0.9 m, head 2.4 m) in a 0.3 m wall, and a desk
    top at 0.75 m: the sill and the desk are both level surfaces under no vertical one, but the
    sill's column is covered by the window head, 2.4 / 3.0 of the way up, the desk's by the ceiling."""
    rng = np.random.default_rng(4)
    from conftest import sample_room

    room = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 3.0, space=0)
    # the wall at y = 3 gets a hole from x 1.5 to 2.5, z 0.9 to 2.4
    hole = (room["y"] == 3.0) & room["x"].between(1.5, 2.5) & room["z"].between(0.9, 2.4)
    level = lambda z: (lambda u, v: (u, v, np.full_like(u, z)))  # noqa: E731
    parts = [
        room[~hole],
        _surface(1.5, 2.5, 3.0, 3.3, level(0.9), 2),  # sill
        _surface(1.5, 2.5, 3.0, 3.3, level(2.4), 2),  # head
        _surface(3.0, 3.3, 0.9, 2.4, lambda u, v: (np.full_like(u, 1.5), u, v), 2),  # jambs
        _surface(3.0, 3.3, 0.9, 2.4, lambda u, v: (np.full_like(u, 2.5), u, v), 2),
        _surface(0.5, 1.7, 0.8, 1.6, level(0.75), 3),  # desk top
    ]
    pts = pd.concat(parts, ignore_index=True)
    pts["storey"] = np.int16(0)
    storeys = [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [2.0, 1.5, 1.5]}]
    out = compute_features(pts, settings=only(["column_top", "column_cover"]), storeys=storeys)
    # inside the reveal: the cells at the face (y 3.0 to 3.125) hold the wall above the head
    sill = (out["z"] == 0.9) & out["x"].between(1.8, 2.2) & out["y"].between(3.15, 3.24)
    desk = (out["z"] == 0.75) & out["x"].between(0.9, 1.3) & out["y"].between(1.0, 1.4)
    assert out.loc[sill, "column_cover"].median() == pytest.approx(2.4 / 3.0, abs=0.01)
    assert out.loc[desk, "column_cover"].median() == pytest.approx(1.0, abs=0.001)
    # both are level surfaces with nothing vertical in their column: column_top is their own
    # height, in the sill's column measured up to the window head
    assert out.loc[sill, "column_top"].median() == pytest.approx(0.9 / 2.4, abs=0.01)
    assert out.loc[desk, "column_top"].median() == pytest.approx(0.75 / 3.0, abs=0.01)


def _window_and_cabinet_scene(rng, angle_deg, offset):
    """A 6 x 3 x 3 m room; a window (x 2-3.5, z 1-2.8) in the wall y = 3; a 1 m cabinet before it
    (front y = 2.5, x 4.2-5.2) whose side x = 4.2 runs back to the wall. Turned and moved."""
    from conftest import sample_room

    room = sample_room(rng, 0.0, 0.0, 6.0, 3.0, 3.0, space=0)
    hole = (room["y"] == 3.0) & room["x"].between(2.0, 3.5) & room["z"].between(1.0, 2.8)
    room = room[~hole]
    u, v = np.meshgrid(np.arange(4.2, 5.2, 0.03), np.arange(0.0, 1.0, 0.03))
    front = pd.DataFrame({"x": u.ravel(), "y": 2.5, "z": v.ravel(), "gt_class": 3, "gt_space": 0})
    u, v = np.meshgrid(np.arange(2.5, 2.99, 0.03), np.arange(0.0, 1.0, 0.03))
    side = pd.DataFrame({"x": 4.2, "y": u.ravel(), "z": v.ravel(), "gt_class": 3, "gt_space": 0})
    pts = pd.concat([room, front, side], ignore_index=True)
    a = np.deg2rad(angle_deg)
    x, y = pts["x"].to_numpy(), pts["y"].to_numpy()
    pts["lx"], pts["ly"] = x, y
    pts["x"] = offset[0] + x * np.cos(a) - y * np.sin(a)
    pts["y"] = offset[1] + x * np.sin(a) + y * np.cos(a)
    pts["storey"] = np.int16(0)
    c = (offset[0] + 3 * np.cos(a) - 1.5 * np.sin(a), offset[1] + 3 * np.sin(a) + 1.5 * np.cos(a))
    return pts, [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [c[0], c[1], 1.5]}]


@pytest.mark.parametrize("angle, offset", [(0.0, (0.0, 0.0)), (25.0, (512000.0, 5405000.0))])
def test_plane_top_tells_the_wall_under_a_window_from_a_cabinet(angle, offset):
    pts, storeys = _window_and_cabinet_scene(np.random.default_rng(5), angle, offset)
    out = compute_features(pts, settings=only(["column_top", "plane_top"]), storeys=storeys)
    under_sill = (out["gt_class"] == 2) & (out["ly"] == 3.0) & out["lx"].between(2.4, 3.1) & out["z"].between(0.3, 0.7)
    front = (out["gt_class"] == 3) & (out["ly"] == 2.5) & out["lx"].between(4.5, 4.9) & out["z"].between(0.3, 0.7)
    side = (out["gt_class"] == 3) & (out["lx"] == 4.2) & out["ly"].between(2.6, 2.8) & out["z"].between(0.3, 0.7)
    # in its own column the wall under the sill looks like the cabinet's front ...
    assert out.loc[under_sill, "column_top"].median() == pytest.approx(1.0 / 3.0, abs=0.03)
    assert out.loc[front, "column_top"].median() == pytest.approx(1.0 / 3.0, abs=0.03)
    # ... but in line with it, beside the window, the same face runs up to the ceiling
    assert out.loc[under_sill, "plane_top"].median() > 0.9
    assert out.loc[front, "plane_top"].median() == pytest.approx(1.0 / 3.0, abs=0.03)
    assert out.loc[side, "plane_top"].median() == pytest.approx(1.0 / 3.0, abs=0.03)
    # a point off vertical surfaces takes its column_top
    top = (out["gt_class"] == 0) & out["lx"].between(1.0, 1.5)
    assert np.allclose(out.loc[top, "plane_top"], out.loc[top, "column_top"])
    with pytest.raises(ParamsError, match="plane_reach"):
        compute_features(pts, settings=only(["plane_top"], plane_reach=-1.0), storeys=storeys)


def test_without_a_ceiling_furniture_still_stops_short_of_the_walls():
    """The bookshelf scene scanned without its ceiling (a cropped export): the walls' tops stand in
    for the ceiling, so the shelf's face reaches 1.8 / 3.0 of its column, the floor 0, and the
    floor's column counts as covered, as under a ceiling."""
    rng = np.random.default_rng(4)
    from conftest import sample_room

    room = sample_room(rng, 0.0, 0.0, 4.0, 3.0, 3.0, space=0)
    room = room[room["gt_class"] != 0].copy()  # no ceiling
    floor_rows = room["gt_class"] == 1
    room.loc[floor_rows, "z"] = rng.normal(0.0, 0.003, int(floor_rows.sum()))  # a scanner's range noise
    u, v = np.meshgrid(np.arange(1.0, 2.0, 0.03), np.arange(0.0, 1.8, 0.03))
    shelf = pd.DataFrame({"x": u.ravel(), "y": np.full(u.size, 2.6), "z": v.ravel(), "gt_class": 3, "gt_space": 0})
    pts = pd.concat([room, shelf], ignore_index=True)
    pts["storey"] = np.int16(0)
    storeys = [{"id": 0, "floor": 0.0, "ceiling": 3.0, "viewpoint": [2.0, 1.5, 1.5]}]
    names = ["column_top", "column_cover"]
    out = compute_features(pts, settings=only(names), storeys=storeys)
    wall = (out["gt_class"] == 2) & (out["y"] == 3.0) & out["z"].between(0.5, 2.5) & out["x"].between(1.2, 1.8)
    face = (out["gt_class"] == 3) & out["z"].between(0.5, 1.5) & out["x"].between(1.2, 1.8)
    floor = (out["gt_class"] == 1) & out["x"].between(0.5, 3.5) & out["y"].between(0.5, 2.0)
    assert out.loc[wall, "column_top"].median() > 0.9
    assert out.loc[face, "column_top"].median() == pytest.approx(1.8 / 3.0, abs=0.05)
    assert out.loc[floor, "column_top"].abs().max() < 0.02
    assert (out.loc[floor, "column_cover"] == 1.0).all()
    # measured against their own tops, as first written, the shelf reaches its ceiling like a
    # wall, and the floor's height is the noise of its points over a millimetre
    old = compute_features(pts, settings=only(names, column_open_span_cells=0), storeys=storeys)
    assert old.loc[face, "column_top"].median() > 0.9
    assert old.loc[floor, "column_top"].abs().max() > 0.5
    assert old.loc[floor, "column_cover"].median() < 0.9  # its noise against the noise around
