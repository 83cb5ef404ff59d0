"""Space parsing where the ceiling is partly or wholly missing: cropped exports, mobile scans."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import rand_score

from conftest import sample_room, wall_points as _wall, settings
from orthobim.errors import EmptyInputError
from orthobim.schema import PointClass
from orthobim.spaces import ParseSpaces, ceiling_cover, free_space_seeds, parse_spaces


def _labelled(df):
    df = df.copy()
    df["class"] = df["gt_class"]
    df["storey"] = np.int16(0)
    wall = (df["gt_class"] == PointClass.WALL).to_numpy()
    df["nz"] = np.where(wall, 0.0, 1.0).astype(np.float32)
    return df


def three_rooms(rng, height=2.8, lintels=True):
    """Rooms 0 [0,4]x[0,3] and 1 [4.2,8]x[0,3] side by side, corridor 2 [0,8]x[3.2,5] along both.

    0.2 m walls. Room 0 opens to room 1 by a door at y 1-1.9 (lintel from 2.1 m up), and each
    room to the corridor by a 0.9 m door at x 1-1.9 and 5-5.9, with a lintel or (``lintels``
    False) as an opening up to the ceiling, where only a doorway's width tells rooms apart.
    """
    h = height
    parts = [sample_room(rng, 0, 0, 4, 3, h, 0, walls=False), sample_room(rng, 4.2, 0, 8, 3, h, 1, walls=False),
             sample_room(rng, 0, 3.2, 8, 5, h, 2, walls=False)]
    # outer walls of each space
    parts += [_wall(rng, 0, 0, 4, 0, 0, h, 0), _wall(rng, 0, 0, 0, 3, 0, h, 0),
              _wall(rng, 4.2, 0, 8, 0, 0, h, 1), _wall(rng, 8, 0, 8, 3, 0, h, 1),
              _wall(rng, 0, 5, 8, 5, 0, h, 2), _wall(rng, 0, 3.2, 0, 5, 0, h, 2), _wall(rng, 8, 3.2, 8, 5, 0, h, 2)]
    # the wall between rooms 0 and 1, both faces, with a door and its lintel
    for x, s in ((4.0, 0), (4.2, 1)):
        parts += [_wall(rng, x, 0, x, 1, 0, h, s), _wall(rng, x, 1.9, x, 3, 0, h, s), _wall(rng, x, 1, x, 1.9, 2.1, h, s)]
    # the walls along the corridor, both faces, with a full-height opening into each room
    for y, s0, s1 in ((3.0, 0, 1), (3.2, 2, 2)):
        parts += [_wall(rng, 0, y, 1, y, 0, h, s0), _wall(rng, 1.9, y, 4, y, 0, h, s0),
                  _wall(rng, 4.2, y, 5, y, 0, h, s1), _wall(rng, 5.9, y, 8, y, 0, h, s1)]
        if lintels:
            parts += [_wall(rng, 1, y, 1.9, y, 2.1, h, s0), _wall(rng, 5, y, 5.9, y, 2.1, h, s1)]
    return _labelled(pd.concat(parts, ignore_index=True))


def _without_ceiling(pts, spaces=None):
    ceiling = pts["gt_class"] == PointClass.CEILING
    if spaces is not None:
        ceiling &= pts["gt_space"].isin(spaces)
    return pts[~ceiling].reset_index(drop=True)


def _score(out):
    scored = out["gt_space"] >= 0
    return rand_score(out.loc[scored, "gt_space"], out.loc[scored, "space"])


def _parse(pts, **overrides):
    return parse_spaces(pts, settings=settings(ParseSpaces, min_points=100, **overrides))


@pytest.fixture(scope="module")
def rooms():
    """The three rooms with lintels, and with the corridor doors open to the ceiling."""
    return {"lintels": three_rooms(np.random.default_rng(1)),
            "open": three_rooms(np.random.default_rng(1), lintels=False)}


def test_ceiling_cover_is_the_share_of_the_scanned_area_under_the_ceiling(rooms):
    pts = rooms["lintels"]

    def cover(q):
        return ceiling_cover(q.loc[q["gt_class"] != PointClass.WALL, ["x", "y"]].to_numpy(),
                             q.loc[q["gt_class"] == PointClass.CEILING, ["x", "y"]].to_numpy(), 0.25)

    assert cover(pts) == pytest.approx(1.0, abs=0.01)
    assert cover(_without_ceiling(pts)) == 0.0
    # room 1 is 3.8 x 3 m of the 4 x 3 + 3.8 x 3 + 8 x 1.8 m scanned
    assert cover(_without_ceiling(pts, [1])) == pytest.approx(1 - 11.4 / 37.8, abs=0.02)


@pytest.mark.parametrize("gap, n_rooms", [(0.9, 2), (1.6, 1)])
def test_free_space_is_cut_at_a_doorway_but_not_at_a_wide_opening(gap, n_rooms):
    """Floor [0,6.2]x[0,3] with a 0.2 m wall at x 3-3.2 that leaves a gap of ``gap`` m at y 1."""
    g = np.mgrid[0:6.2:0.05, 0:3:0.05].reshape(2, -1).T + 0.025
    floor = g[(g[:, 0] < 3) | (g[:, 0] > 3.2)]
    w = np.mgrid[3:3.2:0.05, 0:3:0.02].reshape(2, -1).T
    wall = w[(w[:, 1] < 1) | (w[:, 1] > 1 + gap)]
    p = settings(ParseSpaces)
    seeds, labels, free = free_space_seeds(floor, wall, p.label_cell, p.barrier_min_points, p.barrier_close,
                                           p.free_close, p.door_radius, p.min_seed_area)
    assert len(np.unique(labels)) == n_rooms
    assert len(free) * p.label_cell**2 == pytest.approx(6.0 * 3.0, rel=0.05)  # the floor, less the wall
    if n_rooms == 2:  # one core on each side of the wall
        left = [bool((seeds[labels == k, 0] < 3).all()) for k in (0, 1)]
        right = [bool((seeds[labels == k, 0] > 3.2).all()) for k in (0, 1)]
        assert sorted(zip(left, right)) == [(False, True), (True, False)]


def test_a_tripods_blind_cone_does_not_cut_a_room_in_two():
    """Floor [0,6]x[0,2.4] in 0.2 m walls, open at x = 6, unseen within 0.87 m of the station at
    (3, 1.2) (a 1.5 m tripod's cone below -60 degrees): 0.33 m of floor either side, narrower
    than a door."""
    g = np.mgrid[0:6:0.05, 0:2.4:0.05].reshape(2, -1).T + 0.025
    floor = g[np.hypot(g[:, 0] - 3.0, g[:, 1] - 1.2) > 0.87]
    w = np.vstack([np.mgrid[-0.2:6:0.05, -0.2:0:0.05].reshape(2, -1).T,
                   np.mgrid[-0.2:6:0.05, 2.4:2.6:0.05].reshape(2, -1).T,
                   np.mgrid[-0.2:0:0.05, 0:2.4:0.05].reshape(2, -1).T])
    p = settings(ParseSpaces)
    seeds, labels, free = free_space_seeds(floor, w, p.label_cell, p.barrier_min_points, p.barrier_close,
                                           p.free_close, p.door_radius, p.min_seed_area)
    assert len(np.unique(labels)) == 1
    assert len(free) * p.label_cell**2 == pytest.approx(6.0 * 2.4, rel=0.03)  # the cone's ground included
    # a station by the wall leaves its cone open to the wall: ground no scan saw stays out
    by_wall = g[np.hypot(g[:, 0] - 3.0, g[:, 1] - 0.5) > 0.87]
    _, _, free = free_space_seeds(by_wall, w, p.label_cell, p.barrier_min_points, p.barrier_close,
                                  p.free_close, p.door_radius, p.min_seed_area)
    assert len(free) * p.label_cell**2 < 6.0 * 2.4 - 1.0


@pytest.mark.parametrize("kind", ["lintels", "open"])
def test_a_storey_without_ceiling_takes_its_rooms_from_the_free_space(rooms, kind):
    out, graph = _parse(_without_ceiling(rooms[kind]))
    report = graph.graph["storeys"]["0"]
    assert report["space_source"] == "floor" and report["ceiling_cover"] == 0.0
    assert (report["n_ceiling_seeds"], report["n_floor_seeds"], report["n_spaces"]) == (0, 3, 3)
    assert graph.number_of_nodes() == 3
    assert _score(out) > 0.99
    assert sorted(graph.edges) == [(0, 1), (0, 2), (1, 2)]  # every room shares a wall with the others
    assert all(graph.nodes[n]["ceiling"] is None for n in graph.nodes)


@pytest.mark.parametrize("cropped", [0, 1])
def test_a_room_whose_ceiling_was_cropped_is_a_room_of_its_own(rooms, cropped):
    pts = rooms["lintels"]
    out, graph = _parse(_without_ceiling(pts, [cropped]))
    report = graph.graph["storeys"]["0"]
    assert report["space_source"] == "ceiling+floor"
    assert (report["n_ceiling_seeds"], report["n_floor_seeds"]) == (2, 1)
    assert graph.number_of_nodes() == 3
    assert _score(out) > 0.99
    mine = out["gt_space"] == cropped
    assert out.loc[mine, "space"].nunique() == 1 and out.loc[mine, "space"].iloc[0] == 2  # after the ceiling's


def _office(rng):
    """One 6.4 x 3.8 x 3.4 m office with a cabinet and a desk, as a mobile scanner sees it."""
    room = sample_room(rng, 0, 0, 6.4, 3.8, 3.4, 0)
    furniture = []
    for x0, y0, x1, y1, z1 in ((0.2, 0.2, 1.2, 0.8, 2.0), (2.5, 1.5, 4.1, 2.3, 0.75)):
        box = sample_room(rng, x0, y0, x1, y1, z1, 0, floor=False)
        furniture.append(box.assign(gt_class=np.int8(PointClass.CLUTTER)))
    return _labelled(pd.concat([room, *furniture], ignore_index=True))


def test_a_room_with_floor_and_ceiling_cropped_away_is_one_space(rng):
    """Only z in [1.5, 2.6] kept, as in the NavVis office scan: walls and the cabinet's top."""
    pts = _office(rng)
    band = pts[pts["z"].between(1.5, 2.6)].reset_index(drop=True)
    out, graph = _parse(band)
    report = graph.graph["storeys"]["0"]
    assert report["space_source"] == "floor" and report["n_spaces"] == 1
    assert (out["space"] == 0).all()


def test_a_full_ceiling_is_parsed_by_algorithm_1_alone(rooms):
    """The free space's knobs change nothing where the ceiling covers the storey."""
    pts = rooms["lintels"]
    out, graph = _parse(pts)
    report = graph.graph["storeys"]["0"]
    assert report["space_source"] == "ceiling" and report["ceiling_cover"] > 0.99
    assert (report["n_ceiling_seeds"], report["n_floor_seeds"]) == (3, 0)
    assert _score(out) > 0.99
    other, _ = _parse(pts, door_radius=2.0, min_seed_area=0.0, free_close=0.0, min_cover=0.0)
    assert out["space"].equals(other["space"]) and out["space2"].equals(other["space2"])


def test_a_storey_where_nothing_tells_rooms_apart_is_one_space(rng):
    """Two parallel walls 0.8 m apart: no ceiling, and no free space wider than a doorway."""
    pts = _labelled(pd.concat([_wall(rng, 0, 0, 5, 0, 0, 2.8, 0), _wall(rng, 0, 0.8, 5, 0.8, 0, 2.8, 0)], ignore_index=True))
    out, graph = _parse(pts)
    report = graph.graph["storeys"]["0"]
    assert report["space_source"] == "storey" and report["n_floor_seeds"] == 0
    assert (out["space"] == 0).all() and (out["space2"] == -1).all()
    assert graph.number_of_nodes() == 1


def test_algorithm_1_alone_still_needs_the_ceiling(rooms):
    with pytest.raises(EmptyInputError, match="no ceiling"):
        _parse(_without_ceiling(rooms["lintels"]), label_cell=0.0)


def test_a_storey_without_ceiling_gives_a_valid_model_and_ifc(rooms, tmp_path):
    """parse_spaces to IFC on the rooms with no ceiling: walls as high as the walls' top."""
    from orthobim.fitting import FitModel, fit_model
    from orthobim.floorplan import PlaceFloorplan, place_floorplan
    from orthobim.footprints import ExtractFootprints, extract_footprints
    from orthobim.frame import Frame
    from orthobim.ifc import ExportIfc, validate_ifc, write_ifc
    from orthobim.model import assemble_model

    out, graph = _parse(_without_ceiling(rooms["lintels"]))
    xyz, cls = out[["x", "y", "z"]].to_numpy(), out["class"].to_numpy()
    space, storey = out["space"].to_numpy(), out["storey"].to_numpy()
    fps = extract_footprints(xyz[:, :2], xyz[:, 2], cls, space, storey, settings=settings(ExtractFootprints))
    plans, _ = place_floorplan(xyz[:, :2], cls, space, fps, list(graph.edges), np.random.default_rng(0),
                               settings=settings(PlaceFloorplan))
    storeys = [{"id": 0, "floor": 0.0, "ceiling": 3.5}]  # a storey ceiling the walls do not reach
    walls, spaces, slabs, report = fit_model(plans, xyz, cls, space, storey, storeys, 0.0, settings=settings(FitModel))
    assert len(spaces) == 3 and len(walls) >= 7
    assert all(s["ceiling"] == pytest.approx(2.8, abs=0.01) for s in spaces)
    assert all(w["height"] == pytest.approx(2.8, abs=0.01) for w in walls)
    model = assemble_model("noceiling", Frame(0.0, (0.0, 0.0, 0.0)), storeys, walls, spaces, slabs, report)
    counts = write_ifc(model, tmp_path / "model.ifc", "noceiling", settings=settings(ExportIfc))
    assert counts["spaces"] == 3 and counts["walls"] == len(walls)
    assert validate_ifc(tmp_path / "model.ifc", express_rules=False) == []


def test_a_room_seen_only_by_its_walls_has_its_footprint(rng):
    """extract_footprints of a space with wall points only: the ring of its walls, filled."""
    from orthobim.footprints import ExtractFootprints, extract_footprints

    band = _office(rng)
    band = band[band["z"].between(1.5, 2.6) & (band["gt_class"] == PointClass.WALL)]
    xyz = band[["x", "y", "z"]].to_numpy()
    n = len(band)
    fps = extract_footprints(xyz[:, :2], xyz[:, 2], band["class"].to_numpy(), np.zeros(n, int), np.zeros(n, int),
                             settings=settings(ExtractFootprints))
    assert fps[0].polygon.area == pytest.approx(6.4 * 3.8, rel=0.05)
