"""The model relabels the points: what lies on a fitted wall's face, and an open door's leaf, is wall."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import settings
from orthobim.labelling import SOURCES, LabelPoints, label_points
from orthobim.model import BuildingModel, Opening, Space, Wall
from orthobim.schema import PointClass

WALL, CLUTTER, CEILING = int(PointClass.WALL), int(PointClass.CLUTTER), int(PointClass.CEILING)


def _panel(rng, origin, direction, normal, length, z0, z1, n=400):
    """``n`` points on a vertical panel from ``origin`` along ``direction``, facing ``normal``."""
    t, z = rng.uniform(0, length, n), rng.uniform(z0, z1, n)
    xy = np.asarray(origin) + t[:, None] * np.asarray(direction, dtype=float)
    normals = np.tile([*normal, 0.0], (n, 1)).astype(float)
    return np.column_stack([xy, z]), normals


def _model(doors=(), room=((0.0, 0.1), (6.0, 0.1), (6.0, 4.0), (0.0, 4.0))):
    """A wall 0.2 m thick along y = 0, x 0..6, 3 m high; the room is on its left (y > 0)."""
    wall = Wall(id="w0", storey=0, start=(0.0, 0.0), end=(6.0, 0.0), thickness=0.2, height=3.0, base=0.0)
    openings = [Opening(wall="w0", kind="door", position=x, width=0.9, sill=0.0, head=2.1) for x in doors]
    spaces = (Space(id=0, storey=0, polygon=room, floor=0.0, ceiling=3.0),) if room else ()
    return BuildingModel(storeys=(), walls=(wall,), spaces=spaces, openings=tuple(openings))


def _label(model, parts, classes, **overrides):
    xyz = np.vstack([p[0] for p in parts])
    normals = np.vstack([p[1] for p in parts])
    cls = np.concatenate([np.full(len(p[0]), c, dtype=np.int8) for p, c in zip(parts, classes)])
    return label_points(model, xyz, normals, cls, np.zeros(len(cls), dtype=np.int16),
                        settings=settings(LabelPoints, **overrides))


def _slices(parts):
    ends = np.cumsum([0] + [len(p[0]) for p in parts])
    return [slice(a, b) for a, b in zip(ends[:-1], ends[1:])]


def test_a_strip_of_wall_between_desks_called_clutter_is_wall_but_furniture_before_it_is_not(rng):
    face = _panel(rng, (0.0, 0.1), (1, 0), (0, 1), 6.0, 1.0, 3.0, n=4000)  # the face above the desks
    strip = _panel(rng, (1.0, 0.11), (1, 0), (0, 1), 1.0, 0.8, 1.0)  # on the face, 1 cm out (the fit's residual)
    cabinet = _panel(rng, (3.0, 0.6), (1, 0), (0, 1), 1.0, 0.0, 1.2)  # its front, 0.5 m before the face
    side = _panel(rng, (3.0, 0.1), (0, 1), (1, 0), 0.5, 0.0, 1.2)  # its side, against the wall but facing along it
    beyond = _panel(rng, (6.3, 0.1), (1, 0), (0, 1), 0.5, 0.5, 1.0)  # past the wall's end
    # a cabinet's front 8 cm behind the face: inside the wall's box, as where a wall was fitted too thick
    board = _panel(rng, (4.0, 0.02), (1, 0), (0, 1), 1.0, 0.0, 2.0)
    parts = [face, strip, cabinet, side, beyond, board]
    cls, source, report = _label(_model(), parts, [WALL] + [CLUTTER] * 5)
    s = _slices(parts)
    assert (cls[s[1]] == WALL).all() and (np.asarray(SOURCES)[source[s[1]]] == "wall_face").all()
    for kept in s[2:]:
        assert (cls[kept] == CLUTTER).all()
    assert report["storeys"]["0"]["wall_face"] == {"clutter": len(strip[0])}
    assert report["relabelled"] == len(strip[0])
    # with the rule off, nothing changes
    off, source, _ = _label(_model(), parts, [WALL] + [CLUTTER] * 5, face_angle=0.0)
    assert (off[s[0]] == WALL).all() and (off[s[1].start:] == CLUTTER).all() and not source.any()


def test_a_ceiling_point_above_the_walls_top_is_not_the_walls(rng):
    above = _panel(rng, (1.0, 0.1), (1, 0), (0, 1), 1.0, 3.05, 3.2)
    cls, _, _ = _label(_model(), [above], [CEILING])
    assert (cls == CEILING).all()


@pytest.mark.parametrize("opened", [60.0, 90.0, 120.0])
def test_an_open_door_leaf_hinged_at_its_jamb_is_the_doors(rng, opened):
    """The door at x 2.55-3.45; its leaf turns on the east jamb, on the room's face (y = 0.1)."""
    a = np.radians(opened)
    direction = (-np.cos(a), np.sin(a))  # closed: along -x across the doorway; 90: into the room
    normal = (direction[1], -direction[0])
    leaf = _panel(rng, (3.45, 0.1), direction, normal, 0.85, 0.02, 2.05)
    cls, source, report = _label(_model(doors=[3.0]), [leaf], [CLUTTER])
    assert (cls == WALL).mean() > 0.95
    assert report["storeys"]["0"]["leaves"] == 1 and (np.asarray(SOURCES)[source[cls == WALL]] == "door_leaf").all()


def test_what_stands_near_a_door_but_is_no_leaf_stays_clutter(rng):
    # a chair's back at the hinge: as wide as a leaf, but a third of its height
    chair = _panel(rng, (3.45, 0.1), (0, 1), (1, 0), 0.85, 0.45, 1.0)
    # a cupboard's side beside the door, 0.45 m from the hinge: no line from a hinge runs along it
    cupboard = _panel(rng, (3.9, 0.1), (0, 1), (1, 0), 0.6, 0.0, 2.0)
    parts = [chair, cupboard]
    cls, _, report = _label(_model(doors=[3.0]), parts, [CLUTTER, CLUTTER])
    assert (cls == CLUTTER).all() and report["storeys"]["0"]["leaves"] == 0
    # and with no door in the wall, a leaf-like panel is no leaf
    leaf = _panel(rng, (3.45, 0.1), (0, 1), (1, 0), 0.85, 0.02, 2.05)
    cls, _, _ = _label(_model(), [leaf], [CLUTTER])
    assert (cls == CLUTTER).all()


def test_wall_points_standing_free_and_short_of_the_walls_top_are_furniture(rng):
    """With no ceiling seen the classifier calls furniture wall: a cupboard's front 1 m into the
    room, 2 m high under walls 3 m high, is clutter; a column reaching the top is not, nor what
    stands against the wall, nor a glass partition's frame."""
    face = _panel(rng, (0.5, 0.1), (1, 0), (0, 1), 5.0, 0.0, 3.0, n=3000)  # the wall's own face, to 3 m
    cupboard = _panel(rng, (1.0, 1.1), (1, 0), (0, 1), 1.0, 0.0, 2.0)
    column = [np.vstack(p) for p in zip(*[_panel(rng, (4.0 + dx, 1.5 + dy), (0, 1), (1, 0), 0.3, 0.0, 3.0)
                                          for dx, dy in ((0, 0), (0.3, 0))])]
    against = _panel(rng, (2.5, 0.2), (1, 0), (0, 1), 1.0, 0.0, 1.5)  # 10 cm before the face
    rail = _panel(rng, (5.0, 1.0), (0, 1), (1, 0), 1.0, 0.0, 0.1)
    parts = [face, cupboard, column, against, rail]
    frame = np.zeros(sum(len(p[0]) for p in parts), dtype=bool)
    s = _slices(parts)
    frame[s[4]] = True
    xyz, normals = np.vstack([p[0] for p in parts]), np.vstack([p[1] for p in parts])
    cls = np.full(len(xyz), WALL, dtype=np.int8)
    out, source, report = label_points(_model(), xyz, normals, cls, np.zeros(len(cls), dtype=np.int16),
                                       settings=settings(LabelPoints), frame=frame)
    assert (out[s[1]] == CLUTTER).all() and (np.asarray(SOURCES)[source[s[1]]] == "free_standing").all()
    for kept in (s[0], s[2], s[3], s[4]):
        assert (out[kept] == WALL).all()
    assert report["storeys"]["0"]["free_standing"] == {"wall": len(cupboard[0])}
    assert report["storeys"]["0"]["ceilings"] == {"0": 3.0}
    # without the frame, the rail would be taken for furniture too
    out, _, _ = label_points(_model(), xyz, normals, cls, np.zeros(len(cls), dtype=np.int16),
                             settings=settings(LabelPoints))
    assert (out[s[4]] == CLUTTER).all()
    # outside every room of the model it is a wall the model missed, not furniture
    out, _, _ = label_points(_model(room=((2.5, 0.1), (6.0, 0.1), (6.0, 4.0), (2.5, 4.0))), xyz, normals, cls,
                             np.zeros(len(cls), dtype=np.int16), settings=settings(LabelPoints), frame=frame)
    assert (out[s[1]] == WALL).all()
    # and with the rule off nothing is
    out, _, _ = label_points(_model(), xyz, normals, cls, np.zeros(len(cls), dtype=np.int16),
                             settings=settings(LabelPoints, column_cell=0.0), frame=frame)
    assert (out == WALL).all()


def test_what_stands_free_is_measured_against_its_own_rooms_ceiling(rng):
    """Two rooms under one storey: ceilings at 2.6 m (x < 3) and 3.2 m (x > 3), as the simulator's
    and real rooms differ. A column reaching the low room's ceiling is a column; a 2.9 m cabinet
    in the high room is furniture, though it reaches above the other room's ceiling."""
    low, high = ((0.0, 0.1), (3.0, 0.1), (3.0, 4.0), (0.0, 4.0)), ((3.0, 0.1), (6.0, 0.1), (6.0, 4.0), (3.0, 4.0))
    wall = Wall(id="w0", storey=0, start=(0.0, 0.0), end=(6.0, 0.0), thickness=0.2, height=3.2, base=0.0)
    model = BuildingModel(storeys=(), walls=(wall,), spaces=(Space(id=0, storey=0, polygon=low, floor=0.0, ceiling=2.6),
                                                             Space(id=1, storey=0, polygon=high, floor=0.0, ceiling=3.2)))
    column = [np.vstack(p) for p in zip(*[_panel(rng, (1.5 + dx, 2.0), (0, 1), (1, 0), 0.3, 0.0, 2.6)
                                          for dx in (0.0, 0.3)])]
    cabinet = _panel(rng, (4.0, 1.5), (1, 0), (0, 1), 1.0, 0.0, 2.9)
    cls, source, report = _label(model, [column, cabinet], [WALL, WALL])
    s = _slices([column, cabinet])
    assert (cls[s[0]] == WALL).all()
    assert (cls[s[1]] == CLUTTER).all() and (np.asarray(SOURCES)[source[s[1]]] == "free_standing").all()
    assert report["storeys"]["0"]["ceilings"] == {"0": 2.6, "1": 3.2}


def test_where_the_rooms_top_is_its_walls_a_cabinet_just_under_it_is_furniture(rng):
    """A scan cut at 2.3 m: the room's top is where its walls stop (``ceiling_source`` "walls"),
    and walls and columns stop there too. A 2.1 m cabinet is 0.2 m under it: furniture, where
    under a ceiling the scan saw it would be within ``tall_margin`` of it and left alone."""
    room = ((0.0, 0.1), (6.0, 0.1), (6.0, 4.0), (0.0, 4.0))
    wall = Wall(id="w0", storey=0, start=(0.0, 0.0), end=(6.0, 0.0), thickness=0.2, height=2.3, base=0.0)
    column = [np.vstack(p) for p in zip(*[_panel(rng, (1.5 + dx, 2.0), (0, 1), (1, 0), 0.3, 0.0, 2.29)
                                          for dx in (0.0, 0.3)])]
    cabinet = _panel(rng, (4.0, 1.5), (1, 0), (0, 1), 1.0, 0.0, 2.1)
    s = _slices([column, cabinet])
    for source, expected in (("walls", CLUTTER), ("ceiling", WALL)):
        space = Space(id=0, storey=0, polygon=room, floor=0.0, ceiling=2.3, extra={"ceiling_source": source})
        cls, _, _ = _label(BuildingModel(storeys=(), walls=(wall,), spaces=(space,)), [column, cabinet], [WALL, WALL])
        assert (cls[s[0]] == WALL).all() and (cls[s[1]] == expected).all(), source


def _fitted(residual):
    """A wall along y = 0 fitted to points 5 mm about its faces, a second along x = 6 (a corner), the room north."""
    south = Wall(id="w0", storey=0, start=(0.0, 0.0), end=(6.0, 0.0), thickness=0.2, height=3.0, base=0.0,
                 residual=residual)
    east = Wall(id="w1", storey=0, start=(6.1, -0.1), end=(6.1, 4.0), thickness=0.2, height=3.0, base=0.0,
                residual=residual)
    room = Space(id=0, storey=0, polygon=((0.0, 0.1), (6.0, 0.1), (6.0, 4.0), (0.0, 4.0)), floor=0.0, ceiling=3.0)
    return BuildingModel(storeys=(), walls=(south, east), spaces=(room,))


def test_near_a_face_fitted_tight_a_leaning_normal_is_the_walls_and_what_stands_out_is_furniture(rng):
    """The wall's points lie within 5 mm of its face. Where a desk touches it, their normals lean
    45 degrees: still the wall's. A cupboard's side against it, 4-15 cm out and 1.2 m high, called
    wall, is furniture; a pilaster as far out but up to the ceiling is the building's, and so is
    the other wall's face at the corner, and what lies outside the building."""
    face = _panel(rng, (0.0, 0.1), (1, 0), (0, 1), 6.0, 0.0, 3.0, n=4000)
    face[0][:, 1] += rng.normal(0.0, 0.005, len(face[0]))
    leaning = _panel(rng, (1.0, 0.1), (1, 0), (0.7071, 0.7071), 1.0, 0.7, 0.8)
    side = _panel(rng, (3.0, 0.14), (0, 1), (1, 0), 0.11, 0.0, 1.2)
    pilaster = _panel(rng, (4.5, 0.14), (0, 1), (1, 0), 0.11, 0.0, 3.0)
    corner = _panel(rng, (6.0, 0.15), (0, 1), (1, 0), 0.1, 0.0, 1.2)  # the east wall's face, 5-15 cm from the south's
    outside = _panel(rng, (2.0, -0.2), (0, 1), (1, 0), 0.1, 0.0, 1.2)  # beyond the exterior face: no room there
    parts = [face, leaning, side, pilaster, corner, outside]
    classes = [WALL, CLUTTER, WALL, WALL, WALL, WALL]
    cls, source, report = _label(_fitted(0.005), parts, classes)
    s = _slices(parts)
    names = np.asarray(SOURCES)[source]
    assert (cls[s[1]] == WALL).all() and (names[s[1]] == "wall_face").all()
    assert (cls[s[2]] == CLUTTER).mean() > 0.95 and (names[s[2]][cls[s[2]] == CLUTTER] == "in_front").all()
    for kept in (s[0], s[3], s[4], s[5]):
        assert (cls[kept] == WALL).all()
    assert report["storeys"]["0"]["in_front"] == {"wall": int((cls[s[2]] == CLUTTER).sum())}
    # a wall fitted loosely (5 cm of residual) says nothing of what stands 4-15 cm out
    cls, _, _ = _label(_fitted(0.05), parts, classes)
    assert (cls[s[2]] == WALL).all()
    # without columns to measure against the ceiling, nothing is taken out of a face
    cls, _, _ = _label(_fitted(0.005), parts, classes, column_cell=0.0)
    assert (cls[s[2]] == WALL).all() and (cls[s[1]] == WALL).all()
    # nor by a wall with no points of its own, nor with the rules off
    for model, overrides in ((_fitted(None), {}), (_fitted(0.005), {"face_lean": 0.0, "proud_fit": 0.0})):
        cls, source, _ = _label(model, parts, classes, **overrides)
        assert (cls[s[1]] == CLUTTER).all() and (cls[s[2]] == WALL).all()


def test_a_reveal_called_clutter_is_its_openings_but_the_doorways_floor_and_a_chair_before_it_are_not(rng):
    """A window at x 1.5-2.5 (sill 0.9, head 2.1) and a door at x 4-5 in the wall along y = 0."""
    window = Opening(wall="w0", kind="window", position=2.0, width=1.0, sill=0.9, head=2.1)
    door = Opening(wall="w0", kind="door", position=4.5, width=1.0, sill=0.0, head=2.1)
    model = _model()
    model = BuildingModel(storeys=(), walls=model.walls, spaces=model.spaces, openings=(window, door))
    reveal = _panel(rng, (1.5, -0.1), (0, 1), (1, 0), 0.2, 0.9, 2.1)  # the window's west jamb, across the wall
    sill = [np.column_stack([rng.uniform(1.5, 2.5, 200), rng.uniform(-0.1, 0.1, 200), np.full(200, 0.9)]),
            np.tile([0.0, 0.0, 1.0], (200, 1))]
    doorway = [np.column_stack([rng.uniform(4.0, 5.0, 200), rng.uniform(-0.1, 0.1, 200), np.zeros(200)]),
               np.tile([0.0, 0.0, 1.0], (200, 1))]
    chair = _panel(rng, (4.5, 0.3), (1, 0), (0, 1), 0.5, 0.4, 0.9)  # 20 cm before the door, in the room
    below = _panel(rng, (1.5, -0.1), (0, 1), (1, 0), 0.2, 0.2, 0.7)  # under the sill: no opening there
    parts = [reveal, sill, doorway, chair, below]
    classes = [CLUTTER, CLUTTER, int(PointClass.FLOOR), CLUTTER, CLUTTER]
    cls, source, report = _label(model, parts, classes)
    s = _slices(parts)
    names = np.asarray(SOURCES)[source]
    for made in (s[0], s[1]):
        assert (cls[made] == WALL).all() and (names[made] == "in_opening").all()
    assert (cls[s[2]] == int(PointClass.FLOOR)).all() and (cls[s[3]] == CLUTTER).all() and (cls[s[4]] == CLUTTER).all()
    assert report["storeys"]["0"]["in_opening"] == {"clutter": len(reveal[0]) + len(sill[0])}
    cls, _, _ = _label(model, parts, classes, reveals=False)
    assert (cls[s[0]] == CLUTTER).all()


def test_on_a_glass_partitions_face_what_stands_against_the_glass_stays_clutter(rng):
    """The wall along y = 0 is a glass partition: its frame (mullions, rails) is all the scan
    shows of it. A cabinet's back 1 cm out of its face, seen through the glass, called clutter,
    is no face of a wall; on an opaque wall, or one a short partition only abuts, it would be."""
    frame_xyz = np.column_stack([rng.uniform(0.0, 6.0, 3000), rng.uniform(-0.1, 0.1, 3000), rng.uniform(0, 3, 3000)])
    frame_part = (frame_xyz, np.tile([0.0, 1.0, 0.0], (3000, 1)))
    back = _panel(rng, (2.0, 0.11), (1, 0), (0, 1), 1.0, 0.0, 1.8)
    parts = [frame_part, back]
    xyz, normals = np.vstack([frame_xyz, back[0]]), np.vstack([frame_part[1], back[1]])
    cls = np.r_[np.full(3000, WALL), np.full(len(back[0]), CLUTTER)].astype(np.int8)
    s = _slices(parts)

    def label(frame):
        return label_points(_model(), xyz, normals, cls, np.zeros(len(cls), dtype=np.int16),
                            settings=settings(LabelPoints), frame=frame)[0]

    glazed = np.r_[np.ones(3000, dtype=bool), np.zeros(len(back[0]), dtype=bool)]
    assert (label(glazed)[s[1]] == CLUTTER).all()
    assert (label(None)[s[1]] == WALL).all()
    abutting = glazed & (xyz[:, 0] < 1.0)  # a partition's frame only where it meets the wall
    assert (label(abutting)[s[1]] == WALL).all()


def test_the_examples_in_the_docstrings_hold():
    import doctest

    import orthobim.labelling

    result = doctest.testmod(orthobim.labelling)
    assert result.attempted >= 7 and result.failed == 0
