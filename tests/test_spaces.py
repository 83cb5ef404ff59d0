"""Space parsing (Algorithm 1) and the adjacency graph on hand-built rooms."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import rand_score

from conftest import sample_room, wall_points as _wall, settings
from orthobim.errors import EmptyInputError
from orthobim.schema import PointClass
from orthobim.spaces import ParseSpaces, graph_from_json, graph_to_json, parse_spaces

#: Where these tests depart from params.yaml: smaller rooms keep ceiling patches of 100 points,
#: and the rest is Algorithm 1 as the paper writes it (every wall point cuts, labels from the
#: nearest patch), which the tests below switch off one refinement at a time.
ALGORITHM_1 = dict(
    min_points=100, wall_min_verticality=0.0, label_cell=0.0, barrier_min_points=1, barrier_close=0.0,
    nearest_radius=1.0, wall_min_neighbours=1, face_probe=0.0, face_depth=0.0,
)


def algorithm_1(**overrides):
    """The pipeline's parse_spaces settings, as Algorithm 1 but for ``overrides``."""
    return settings(ParseSpaces, **{**ALGORITHM_1, **overrides})


def _labelled(df):
    df = df.copy()
    df["class"] = df["gt_class"]
    df["storey"] = np.int16(0)
    return df


def _l_room(rng, space=0):
    """An L: [0,6]x[0,3] plus [0,3]x[3,6], walls only on the outline."""
    a = sample_room(rng, 0, 0, 6, 3, 2.8, space, walls=False)
    b = sample_room(rng, 0, 3, 3, 6, 2.8, space, walls=False)
    walls = []
    outline = [(0, 0, 6, 0), (6, 0, 6, 3), (3, 3, 6, 3), (3, 3, 3, 6), (0, 6, 3, 6), (0, 0, 0, 6)]
    for x0, y0, x1, y1 in outline:
        n = int(np.hypot(x1 - x0, y1 - y0) / 0.05)
        t = rng.uniform(0, 1, n * 56)
        z = rng.uniform(0, 2.8, n * 56)
        walls.append(pd.DataFrame({"x": x0 + t * (x1 - x0), "y": y0 + t * (y1 - y0), "z": z, "gt_class": int(PointClass.WALL), "gt_space": space}))
    return pd.concat([a, b, *walls], ignore_index=True)


def test_two_rooms_with_a_shared_wall_give_two_spaces_and_one_edge(two_rooms):
    out, graph = parse_spaces(_labelled(two_rooms), settings=algorithm_1())
    assert sorted(graph.nodes) == [0, 1]
    assert list(graph.edges) == [(0, 1)]
    assert rand_score(out["gt_space"], out["space"]) > 0.99
    edge = graph.edges[0, 1]
    assert 0.15 < edge["distance"] < 0.5
    assert edge["wall_points"] > 1000
    # each wall face keeps its room and records the other as its second space
    face_a = (out["gt_class"] == PointClass.WALL) & np.isclose(out["x"], 3.9)
    assert (out.loc[face_a, "space2"] >= 0).mean() > 0.9


def test_an_l_shaped_room_is_one_space(rng):
    out, graph = parse_spaces(_labelled(_l_room(rng)), settings=algorithm_1())
    assert graph.number_of_nodes() == 1
    assert (out["space"] == 0).all()


def test_a_hole_across_the_ceiling_does_not_split_the_room(rng):
    room = sample_room(rng, 0, 0, 8, 3, 2.8, 0)
    hole = (room["gt_class"] == PointClass.CEILING) & room["x"].between(3.5, 4.3)
    out, graph = parse_spaces(_labelled(room[~hole]), settings=algorithm_1())
    assert graph.number_of_nodes() == 1


def test_node_attributes_and_json_round_trip(two_rooms):
    _, graph = parse_spaces(_labelled(two_rooms), settings=algorithm_1())
    node = graph.nodes[1]
    assert node["storey"] == 0
    assert node["ceiling"] == pytest.approx(3.0, abs=0.01)
    assert node["floor"] == pytest.approx(0.0, abs=0.01)
    assert node["area"] == pytest.approx(3.9 * 3.0, rel=0.1)
    back = graph_from_json(graph_to_json(graph))
    assert sorted(back.edges) == sorted(graph.edges)
    assert back.nodes[1]["ceiling"] == node["ceiling"]


def test_a_scan_without_ceiling_fails_clearly(rng):
    room = sample_room(rng, 0, 0, 4, 3, 2.8, 0, ceiling=False)
    with pytest.raises(EmptyInputError, match="no ceiling"):
        parse_spaces(_labelled(room), settings=algorithm_1())


def test_spaces_are_numbered_across_storeys(two_rooms):
    upper = two_rooms.copy()
    upper["z"] += 3.5
    both = pd.concat([_labelled(two_rooms), _labelled(upper).assign(storey=np.int16(1))], ignore_index=True)
    out, graph = parse_spaces(both, settings=algorithm_1())
    assert sorted(graph.nodes) == [0, 1, 2, 3]
    assert {graph.nodes[n]["storey"] for n in (2, 3)} == {1}
    assert not graph.has_edge(0, 2)


def test_a_room_with_an_open_door_is_not_merged_into_the_corridor(rng):
    """Room [0,4]x[0,3] and corridor [0,8]x[3.2,5] share a 0.2 m wall with a 0.9 m door at x 1-1.9."""
    room = sample_room(rng, 0, 0, 4, 3.0, 2.8, 0, walls=False)
    corridor = sample_room(rng, 0, 3.2, 8, 5, 2.8, 1, walls=False)
    parts = [room, corridor]
    for y, s in ((3.0, 0), (3.2, 1)):
        parts += [_wall(rng, 0, y, 1.0, y, 0, 2.8, s), _wall(rng, 1.9, y, 4 if s == 0 else 8, y, 0, 2.8, s),
                  _wall(rng, 1.0, y, 1.9, y, 2.1, 2.8, s)]  # the lintel above the door
    parts += [_wall(rng, 0, 0, 4, 0, 0, 2.8, 0), _wall(rng, 0, 0, 0, 3, 0, 2.8, 0), _wall(rng, 4, 0, 4, 3, 0, 2.8, 0),
              _wall(rng, 0, 5, 8, 5, 0, 2.8, 1), _wall(rng, 0, 3.2, 0, 5, 0, 2.8, 1), _wall(rng, 8, 3.2, 8, 5, 0, 2.8, 1)]
    out, graph = parse_spaces(_labelled(pd.concat(parts, ignore_index=True)), settings=algorithm_1())
    assert graph.number_of_nodes() == 2 and graph.has_edge(0, 1)
    assert rand_score(out["gt_space"], out["space"]) > 0.99


def test_a_bending_corridor_stays_one_space(rng):
    """An L-shaped corridor: [0,10]x[0,2] and [8,10]x[2,9], walls on its outline only."""
    a = sample_room(rng, 0, 0, 10, 2, 2.8, 0, walls=False)
    b = sample_room(rng, 8, 2, 10, 9, 2.8, 0, walls=False)
    outline = [(0, 0, 10, 0), (10, 0, 10, 9), (8, 9, 10, 9), (8, 2, 8, 9), (0, 2, 8, 2), (0, 0, 0, 2)]
    walls = [_wall(rng, *seg, 0, 2.8, 0) for seg in outline]
    out, graph = parse_spaces(_labelled(pd.concat([a, b, *walls], ignore_index=True)), settings=algorithm_1())
    assert graph.number_of_nodes() == 1


def test_ceiling_points_called_wall_do_not_break_the_ceiling(rng):
    """A line of ceiling points across the room that the classifier called wall."""
    room = _labelled(sample_room(rng, 0, 0, 8, 3, 2.8, 0))
    room["nz"] = np.where(room["gt_class"] == PointClass.WALL, 0.0, -1.0).astype(np.float32)
    across = (room["gt_class"] == PointClass.CEILING) & room["x"].between(3.9, 4.1)
    room.loc[across, "class"] = np.int8(PointClass.WALL)
    _, split = parse_spaces(room, settings=algorithm_1())
    _, kept = parse_spaces(room, settings=algorithm_1(wall_min_verticality=0.5))
    assert split.number_of_nodes() == 2
    assert kept.number_of_nodes() == 1


def test_a_room_whose_ceiling_thins_out_keeps_its_far_end(rng):
    """Room 1's ceiling was only seen near the scanner (x < 5); its far end lies beside room 0."""
    a = sample_room(rng, 0, 0, 12, 3, 2.8, 0)
    b = sample_room(rng, 0, 3.2, 12, 6, 2.8, 1)
    b = b[~((b["gt_class"] == PointClass.CEILING) & (b["x"] > 5))]
    pts = _labelled(pd.concat([a, b], ignore_index=True))
    pts["nz"] = np.where(pts["gt_class"] == PointClass.WALL, 0.0, 1.0).astype(np.float32)
    far_end = (pts["gt_space"] == 1) & (pts["x"] > 9) & (pts["gt_class"] == PointClass.FLOOR)
    nearest, _ = parse_spaces(pts, settings=algorithm_1(wall_min_verticality=0.5))
    spread, _ = parse_spaces(pts, settings=algorithm_1(wall_min_verticality=0.5, label_cell=0.1, barrier_min_points=2,
                                                         barrier_close=0.4, nearest_radius=1.0))
    assert (nearest.loc[far_end, "space"] == nearest.loc[pts["gt_space"] == 1, "space"].mode()[0]).mean() < 0.5
    assert (spread.loc[far_end, "space"] == spread.loc[pts["gt_space"] == 1, "space"].mode()[0]).mean() > 0.99


def _with_normals(df, rooms):
    """Normals of a sample_room scene: walls face along x or y, floors and ceilings along z."""
    df = df.copy()
    nx = np.zeros(len(df), np.float32)
    ny = np.zeros(len(df), np.float32)
    wall = (df["gt_class"] == PointClass.WALL).to_numpy()
    for s, (x0, y0, x1, y1) in rooms.items():
        mine = wall & (df["gt_space"] == s).to_numpy()
        on_x = mine & (np.isclose(df["x"], x0) | np.isclose(df["x"], x1))
        nx[on_x] = 1.0
        ny[mine & ~on_x] = 1.0
    df["nx"], df["ny"] = nx, ny
    df["nz"] = np.where(wall, 0.0, 1.0).astype(np.float32)
    return df


def test_the_face_of_a_wall_belongs_to_the_room_in_front_of_it(rng):
    """Room 1's ceiling was seen only at x < 5: beyond, room 0's ceiling is nearer to room 1's faces."""
    a = sample_room(rng, 0, 0, 12, 3, 2.8, 0)
    b = sample_room(rng, 0, 3.2, 12, 6, 2.8, 1)
    b = b[~((b["gt_class"] == PointClass.CEILING) & (b["x"] > 5))]
    pts = _with_normals(_labelled(pd.concat([a, b], ignore_index=True)), {0: (0, 0, 12, 3), 1: (0, 3.2, 12, 6)})
    spread = dict(wall_min_verticality=0.5, label_cell=0.1, barrier_min_points=2, barrier_close=0.4, nearest_radius=1.0)
    face = ((pts["gt_space"] == 1) & (pts["gt_class"] == PointClass.WALL) & (pts["x"] > 6)
            & (np.isclose(pts["y"], 3.2) | np.isclose(pts["x"], 12))).to_numpy().copy()
    face &= np.hypot(pts["x"] - 12, pts["y"] - 3.2).to_numpy() > 0.15  # in the corner both walls are in the way
    nearest, _ = parse_spaces(pts, settings=algorithm_1(**spread))
    fronted, graph = parse_spaces(pts, settings=algorithm_1(**spread, face_probe=0.4, face_depth=1.0))
    room1 = fronted.loc[pts["gt_space"] == 1, "space"].mode()[0]
    assert (nearest.loc[face, "space"] == room1).mean() < 0.5
    assert (fronted.loc[face, "space"] == room1).mean() > 0.98
    shared = face & np.isclose(pts["y"].to_numpy(), 3.2)
    assert (fronted.loc[shared, "space2"] == 1 - room1).mean() > 0.98  # and the room behind is its second
    assert graph.has_edge(0, 1)


def test_split_ceilings_merge_in_chains_and_keep_the_largest_patchs_number():
    """Five strips 1 m wide with 0.3 m gaps; a wall under the gap between 1 and 2 only.

    0-4 and 4-3 are open (a chain: 0, 4 and 3 are one room), 1 and 2 are cut apart by the wall
    but 2-3 is open. Rooms take the number of their lowest (largest) cluster, in that order.
    """
    from orthobim.spaces import merge_split_ceilings

    g = np.mgrid[0:1:0.05, 0:4:0.05].reshape(2, -1).T
    order = [0, 4, 3, 2, 1]  # left to right
    xy = np.vstack([g + [1.3 * k, 0.0] for k in range(5)])
    labels = np.repeat(order, len(g))
    wall = np.column_stack([np.full(50, 5.15), np.linspace(0, 4, 50)])  # between strips 3 and 4 (labels 2 and 1)
    merged = merge_split_ceilings(xy, labels, wall, gap=0.5, wall_width=0.1)
    # components {0, 4, 3, 2} and {1}: numbered by their lowest cluster
    assert [int(merged[labels == c][0]) for c in range(5)] == [0, 1, 0, 0, 0]
    assert merge_split_ceilings(xy, np.where(labels == 1, -1, labels), wall, 0.5, 0.1).max() == 0


def test_nearest_spaces_are_the_two_closest_ceilings_ties_to_the_lower_label():
    from orthobim.spaces import nearest_spaces

    rng = np.random.default_rng(11)
    # points and ceilings on a 0.5 m lattice, so that many distances tie exactly
    xy = rng.integers(0, 30, (400, 2)) * 0.5
    ceiling = rng.integers(0, 30, (300, 2)) * 0.5
    labels = rng.integers(0, 6, 300)
    first, second, d_first, d_second = nearest_spaces(xy, ceiling, labels, 6)
    dist = np.linalg.norm(xy[:, None, :] - ceiling[None, :, :], axis=2)
    per_space = np.stack([dist[:, labels == c].min(axis=1) for c in range(6)], axis=1)
    order = np.argsort(per_space, axis=1, kind="stable")  # equal distances: the lower label first
    assert np.array_equal(first, order[:, 0]) and np.array_equal(second, order[:, 1])
    assert np.allclose(d_first, per_space[np.arange(400), order[:, 0]], rtol=0, atol=1e-12)
    assert np.allclose(d_second, per_space[np.arange(400), order[:, 1]], rtol=0, atol=1e-12)
    ties = np.isclose(per_space[np.arange(400), order[:, 0]], per_space[np.arange(400), order[:, 1]])
    assert ties.sum() > 10  # the lattice did make ties, and they went to the lower label
    # a second space looked for only for some points, and only within a distance: the same
    # where it is that near, none where it is not
    walls = rng.random(400) < 0.4
    near = nearest_spaces(xy, ceiling, labels, 6, second_for=walls, second_within=1.0)
    d2 = per_space[np.arange(400), order[:, 1]]
    keep = walls & (d2 <= 1.0)
    assert np.array_equal(near[0], first) and np.array_equal(near[2], d_first)
    assert np.array_equal(near[1], np.where(keep, second, -1)) and np.array_equal(near[3], np.where(keep, d_second, np.inf))
    assert 0 < keep.sum() < walls.sum()  # some within the metre, some beyond
    one = nearest_spaces(xy, ceiling, np.zeros(300, dtype=int), 1)
    assert (one[0] == 0).all() and (one[1] == -1).all() and np.isinf(one[3]).all()


def test_ceiling_cover_counts_the_scanned_cells_with_a_ceiling_point():
    from orthobim.spaces import ceiling_cover

    scanned = np.array([[x + 0.5, y + 0.5] for x in range(4) for y in range(-2, 3)])  # 20 cells of 1 m
    ceiling = np.array([[0.2, -1.7], [0.9, -1.1], [3.5, 2.5], [9.5, 9.5]])  # 2 scanned cells, one beyond
    assert ceiling_cover(scanned, ceiling, 1.0) == 2 / 20
    assert ceiling_cover(scanned, ceiling[:0], 1.0) == 0.0 and ceiling_cover(scanned[:0], ceiling, 1.0) == 0.0
