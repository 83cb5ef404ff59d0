"""Doors and windows from the points of a fitted wall (orthobim.openings), on small hand-built scenes.

Each scene is one straight wall 6 m long along x, its centre-line on y = 0, 2.8 m high on a
floor at z = 0, with a room on each side (an interior wall) or a room on +y and the outside
on -y (an exterior wall). Its faces are sampled every 5 cm with 3 mm range noise, as the
pipeline's subsampled scans are, less the openings cut through it; the openings' jambs, head
and sill are sampled across the wall's thickness. Then each test adds what a real scan does:
a door leaf standing open in the room, outside points seen through a window, furniture
shadowing one face.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from orthobim.io import read_json, write_json, write_points
from orthobim.model import BuildingModel, Opening, Space, Storey, Wall, read_model, write_model
from orthobim.openings import DetectOpenings, detect_openings, mark_doors
from orthobim.schema import PointClass

SETTINGS = DetectOpenings.from_params()
LENGTH, HEIGHT, STEP, NOISE = 6.0, 2.8, 0.05, 0.003
WALL, CEILING, CLUTTER, FLOOR = (int(c) for c in (PointClass.WALL, PointClass.CEILING, PointClass.CLUTTER, PointClass.FLOOR))


def _model(thickness: float, exterior: bool) -> BuildingModel:
    half = thickness / 2.0
    spaces = [Space(id=1, storey=0, polygon=((0.0, half), (LENGTH, half), (LENGTH, 4.0), (0.0, 4.0)), floor=0.0,
                    ceiling=HEIGHT)]
    if not exterior:
        spaces.append(Space(id=2, storey=0, polygon=((0.0, -4.0), (LENGTH, -4.0), (LENGTH, -half), (0.0, -half)),
                            floor=0.0, ceiling=HEIGHT))
    wall = Wall(id="w0", storey=0, start=(0.0, 0.0), end=(LENGTH, 0.0), thickness=thickness, height=HEIGHT, base=0.0,
                spaces=(-1 if exterior else 2, 1), exterior=exterior)
    return BuildingModel(storeys=(Storey(id=0, elevation=0.0, ceiling=HEIGHT),), walls=(wall,), spaces=tuple(spaces))


class Scene:
    """The points of one wall with its openings (x0, x1, sill, head), and what is added to them."""

    def __init__(self, thickness=0.2, exterior=False, openings=(), seed=0):
        self.rng = np.random.default_rng(seed)
        self.t, self.exterior, self.openings = thickness, exterior, list(openings)
        self.model = _model(thickness, exterior)
        self.parts = []
        grid_x, grid_z = np.meshgrid(np.arange(0.0, LENGTH, STEP) + STEP / 2, np.arange(0.0, HEIGHT, STEP) + STEP / 2)
        x, z = grid_x.ravel(), grid_z.ravel()
        solid = np.ones(len(x), dtype=bool)
        for x0, x1, sill, head in self.openings:
            solid &= ~((x > x0) & (x < x1) & (z > sill) & (z < head))
        for side in ((1,) if exterior else (1, -1)):
            self.add(x[solid], np.full(solid.sum(), side * thickness / 2.0), z[solid], WALL)
        across = np.arange(-thickness / 2.0 + 0.025, thickness / 2.0, STEP)
        for x0, x1, sill, head in self.openings:
            for jamb in (x0, x1):  # jambs: one position along, across the thickness, over the height
                a, zz = np.meshgrid(across, np.arange(sill + 0.025, head, STEP))
                self.add(np.full(a.size, jamb), a.ravel(), zz.ravel(), WALL)
            for level, cls in ((head, CEILING), (sill, CLUTTER)):  # a head seen from below, a sill's edge
                if level == 0.0:
                    continue
                a, xx = np.meshgrid(across, np.arange(x0 + 0.025, x1, STEP))
                self.add(xx.ravel(), a.ravel(), np.full(a.size, level), cls)
        # the floor on both sides and under the doors: floor points, never faces
        fx, fy = np.meshgrid(np.arange(0.0, LENGTH, 0.1), np.arange(-1.0, 1.0, 0.1))
        self.add(fx.ravel(), fy.ravel(), np.zeros(fx.size), FLOOR)

    def add(self, x, y, z, cls):
        n = len(x)
        self.parts.append(pd.DataFrame({"x": np.asarray(x, float), "y": np.asarray(y, float) + self.rng.normal(0, NOISE, n),
                                        "z": np.asarray(z, float), "class": np.full(n, cls, dtype=np.int8)}))

    def shadow(self, side, x0, x1, z0, z1):
        """Take away one face's points in a box: what furniture in front of it hides."""
        for k, part in enumerate(self.parts):
            hit = ((np.sign(part["y"]) == side) & (np.abs(part["y"]) > self.t / 2 - 0.02) & (part["x"] > x0)
                   & (part["x"] < x1) & (part["z"] > z0) & (part["z"] < z1) & (part["class"] == WALL))
            self.parts[k] = part[~hit]

    def points(self) -> pd.DataFrame:
        pts = pd.concat(self.parts, ignore_index=True)
        pts["storey"] = np.zeros(len(pts), dtype=np.int16)
        return pts

    def detect(self, **overrides):
        pts = self.points()
        settings = DetectOpenings.from_params(**overrides) if overrides else SETTINGS
        model, report = detect_openings(self.model, pts[["x", "y", "z"]].to_numpy(), pts["class"].to_numpy(),
                                        pts["storey"].to_numpy(), settings=settings)
        return model.openings, report


def _check(opening, kind, x0, x1, sill, head, tol=0.01):
    assert opening.kind == kind
    assert opening.position == pytest.approx((x0 + x1) / 2, abs=tol)
    assert opening.width == pytest.approx(x1 - x0, abs=tol)
    assert opening.sill == pytest.approx(sill, abs=tol)
    assert opening.head == pytest.approx(head, abs=tol)


DOOR = (2.0, 2.9, 0.0, 2.1)
WINDOW = (1.5, 3.0, 0.9, 2.3)


def test_a_doorway_with_no_door_between_two_rooms():
    """An empty doorway in an interior wall: one door, its jambs and head where they are, the two rooms on its sides."""
    (door,), report = Scene(openings=[DOOR]).detect()
    _check(door, "door", *DOOR)
    assert door.extra["id"] == "w0/0"
    assert door.extra["spaces"] == [2, 1]
    assert {"left", "right", "head"} <= set(door.extra["evidence"]["reveals"])
    assert report["n_doors"] == 1 and report["n_windows"] == 0


def test_a_plain_wall_has_no_openings():
    openings, report = Scene().detect()
    assert openings == () and report["n_openings"] == 0


def test_a_door_standing_open_with_its_leaf_in_the_room():
    """The leaf (clutter, 4 cm thick, 0.9 m into the room, hinged just inside the jamb) and the face it hides
    beside the opening do not move the jambs."""
    scene = Scene(openings=[DOOR])
    x0 = DOOR[0]
    ly, lz = np.meshgrid(np.arange(0.1, 1.0, 0.03), np.arange(0.0, 2.08, 0.03))
    for dx in (0.0, 0.04):
        scene.add(np.full(ly.size, x0 + dx), ly.ravel(), lz.ravel(), CLUTTER)  # hinged inside the opening
    scene.shadow(1, 1.0, x0 - 0.01, 0.0, 2.1)  # the leaf hides the room's face beside the opening
    (door,), _ = scene.detect()
    _check(door, "door", *DOOR)


def test_a_door_standing_open_in_a_one_faced_wall_is_not_joined_to_the_shadow_beside_it():
    """As in the S3DIS room's doors: a wall seen from the room only, its door's leaf standing open into the room,
    hinged 5 cm inside the right jamb (its one side seen); the leaf hides the face beyond the jamb down to the floor,
    where a box stands against the wall. The leaf's edge is a line of face points over the door's height: the door
    stops there, and the shadow beyond (a gap with a low "sill", the box) is neither joined to it nor makes it a
    window (it was: a window 1.5 m wide, its sill 0.15 m)."""
    t = 0.3
    scene = Scene(thickness=t, exterior=True, openings=[DOOR])
    ly, lz = np.meshgrid(np.arange(t / 2 + 0.02, t / 2 + 0.9, 0.03), np.arange(0.0, 2.08, 0.03))
    scene.add(np.full(ly.size, DOOR[1] - 0.05), ly.ravel(), lz.ravel(), CLUTTER)
    scene.shadow(1, DOOR[1] + 0.01, 3.5, 0.0, 2.1)
    bx, bz = np.meshgrid(np.arange(3.05, 3.35, 0.03), np.arange(0.0, 0.15, 0.03))
    scene.add(bx.ravel(), np.full(bx.size, t / 2 + 0.03), bz.ravel(), CLUTTER)
    (door,), _ = scene.detect()
    _check(door, "door", *DOOR)


def _threshold_scene(floor_through_wall: str):
    """A door in a one-faced wall (0.3 m), a box against the wall in it 10 cm from its left jamb (0.85-1.0 m up):
    columns of the gap that start above the floor, as a mobile scan's grown jamb edge gives them. The floor is seen
    on both sides and, as ``floor_through_wall`` says, inside the wall under the door only ("door"), nowhere ("none") or
    all along it ("all": a wall fitted over the floor's edge)."""
    t = 0.3
    scene = Scene(thickness=t, exterior=True, openings=[DOOR])
    x0, x1 = DOOR[0], DOOR[1]
    keep = {"door": lambda x, y: (np.abs(y) >= t / 2) | ((x > x0) & (x < x1)), "none": lambda x, y: np.abs(y) >= t / 2,
            "all": lambda x, y: np.ones(len(x), dtype=bool)}[floor_through_wall]
    scene.parts = [p[(p["class"] != FLOOR) | keep(p["x"].to_numpy(), p["y"].to_numpy())] for p in scene.parts]
    if floor_through_wall == "door":  # the threshold, sampled as the subsampled scan is
        tx, ty = np.meshgrid(np.arange(x0 + 0.025, x1, STEP), np.arange(-t / 2 + 0.05, t / 2, STEP))
        scene.add(tx.ravel(), ty.ravel(), np.zeros(tx.size), FLOOR)
    bx, bz = np.meshgrid(np.arange(x0 + 0.1, x0 + 0.14, 0.02), np.arange(0.85, 1.0, 0.03))
    scene.add(bx.ravel(), np.full(bx.size, t / 2 + 0.02), bz.ravel(), CLUTTER)
    return scene


def test_the_floor_running_through_a_wall_under_a_gap_makes_it_a_door():
    """A gap whose columns mostly reach the floor, one of them starting higher: on a one-faced wall that reads as a
    window (a desk may shadow a window's wall below, down to the floor). The threshold, the floor seen inside the
    wall under it and not along the rest of the wall, says door; without it, or with the floor seen inside the
    wall all along, it stays a window."""
    (door,), _ = _threshold_scene("door").detect()
    _check(door, "door", *DOOR, tol=0.03)
    assert door.extra["evidence"]["threshold"] is True
    for floor in ("none", "all"):
        (window,), _ = _threshold_scene(floor).detect()
        assert window.kind == "window" and window.sill > 0.8


def test_a_window_with_outside_points_seen_through_it():
    """Outside points beyond an exterior wall (a tree, a façade across the street) neither close the window nor move it."""
    scene = Scene(thickness=0.35, exterior=True, openings=[WINDOW])
    ox, oz = np.meshgrid(np.arange(1.0, 3.5, 0.04), np.arange(0.5, 2.6, 0.04))
    for depth in (0.2, 0.4):  # just outside the wall's outer face, and a little farther
        scene.add(ox.ravel(), np.full(ox.size, -0.175 - depth), oz.ravel(), CLUTTER)
    (window,), _ = scene.detect()
    _check(window, "window", *WINDOW)
    assert window.extra["spaces"] == [-1, 1]
    assert window.extra["evidence"]["through"] > 0
    (window_alone,), _ = Scene(thickness=0.35, exterior=True, openings=[WINDOW]).detect()
    assert window_alone.extra["evidence"]["through"] == 0


def test_a_window_shadowed_below_by_a_desk_is_a_window_not_a_door():
    """A desk hides the wall under part of the window down to the floor: the sill's points still say window."""
    scene = Scene(thickness=0.35, exterior=True, openings=[WINDOW])
    scene.shadow(1, 1.2, 2.6, 0.0, 0.95)
    (window,), _ = scene.detect()
    _check(window, "window", *WINDOW)


def test_a_window_beside_a_column_takes_its_hidden_side_from_its_sill_and_head():
    """As in the robustness matrix's columns cell: a column stands against the wall right of the window and hides
    the face there over the wall's whole height, and the right jamb was not seen. Only the grid bounded that side
    (20 cm out); the sill and the head run from jamb to jamb, so the window ends where their points do."""
    scene = Scene(thickness=0.35, exterior=True, openings=[WINDOW])
    x1 = WINDOW[1]
    scene.shadow(1, x1 - 0.01, x1 + 0.8, 0.0, HEIGHT)
    scene.parts = [p[~((np.abs(p["x"] - x1) < 0.01) & (np.abs(p["y"]) < 0.17))] for p in scene.parts]  # no jamb
    (window,), _ = scene.detect()
    _check(window, "window", *WINDOW, tol=0.03)
    assert window.extra["evidence"]["reveals"] == ["head", "left", "sill"]


def test_a_window_crossed_by_an_unseen_strip_of_wall_stays_one_window():
    """As a mobile scanner's lines leave it: a strip 30 cm wide of the face unseen from the floor to 2.6 m, across
    the window. Its columns are gaps reaching higher than the window's head; they part the window's columns by less
    than a grown cell, and are what an unseen strip makes, not a jamb. It was a window 0.8 m wide, cut at the strip."""
    scene = Scene(thickness=0.35, exterior=True, openings=[WINDOW])
    scene.shadow(1, 2.1, 2.4, 0.0, 2.6)
    (window,), _ = scene.detect()
    _check(window, "window", *WINDOW)


def test_a_door_partly_occluded_on_one_face():
    """A cabinet hides one face beside the door and a third of its nearer jamb: the door keeps its width."""
    scene = Scene(openings=[DOOR])
    scene.shadow(-1, 2.9, 3.8, 0.0, 1.9)
    scene.parts = [p[~((np.abs(p["x"] - 2.9) < 0.01) & (p["y"] < -0.03) & (p["z"] < 0.7))] for p in scene.parts]
    (door,), _ = scene.detect()
    _check(door, "door", *DOOR)


@pytest.mark.parametrize("exterior", [False, True])
def test_a_shadow_of_furniture_is_no_opening(exterior):
    """A bookshelf's shadow on one face: on an interior wall the other face shows the wall; on an exterior wall
    nothing inside the wall (no jamb, head or sill) bounds it."""
    scene = Scene(thickness=0.3 if exterior else 0.2, exterior=exterior)
    scene.shadow(1, 1.0, 2.2, 0.0, 2.0)
    openings, _ = scene.detect()
    assert openings == ()


def test_two_openings_are_numbered_along_their_wall():
    scene = Scene(thickness=0.35, exterior=True, openings=[(0.5, 1.4, 0.0, 2.1), (3.0, 4.5, 0.9, 2.3)])
    door, window = scene.detect()[0]
    _check(door, "door", 0.5, 1.4, 0.0, 2.1)
    _check(window, "window", 3.0, 4.5, 0.9, 2.3)
    assert [door.extra["id"], window.extra["id"]] == ["w0/0", "w0/1"]


def test_a_gap_narrower_than_min_width_is_no_opening():
    narrow = (2.0, 2.6, 0.0, 2.1)
    (door,), _ = Scene(openings=[narrow]).detect()
    _check(door, "door", *narrow)
    openings, _ = Scene(openings=[narrow]).detect(min_width=0.7)
    assert openings == ()


def test_runs_of_columns_that_refine_to_one_opening_give_one():
    """A 0.4 m doorway loses most of its columns to the grown jambs; what is left is one door, not one per run."""
    slot = (2.0, 2.4, 0.0, 2.1)
    openings, _ = Scene(openings=[slot]).detect(min_width=0.3)
    assert len(openings) == 1
    assert openings[0].width == pytest.approx(0.4, abs=0.01)


def test_mark_doors_puts_each_door_on_its_edge_and_adds_a_missing_one():
    graph = {"directed": False, "multigraph": False, "graph": {}, "nodes": [{"id": 1}, {"id": 2}, {"id": 3}],
             "edges": [{"source": 1, "target": 2, "distance": 0.01}, {"source": 2, "target": 3}]}
    wall = "w0"
    doors = [Opening(wall=wall, kind="door", position=1.0, width=0.9, sill=0.0, head=2.1,
                     extra={"id": "w0/0", "spaces": [2, 1]}),
             Opening(wall=wall, kind="window", position=3.0, width=1.0, sill=0.9, head=2.2,
                     extra={"id": "w0/1", "spaces": [3, 1]}),
             Opening(wall=wall, kind="door", position=5.0, width=0.9, sill=0.0, head=2.1,
                     extra={"id": "w0/2", "spaces": [3, 1]}),
             Opening(wall=wall, kind="door", position=5.5, width=0.9, sill=0.0, head=2.1,
                     extra={"id": "w0/3", "spaces": [-1, 1]})]
    out = mark_doors(graph, doors)
    edges = {(e["source"], e["target"]): e for e in out["edges"]}
    assert edges[(1, 2)] == {"source": 1, "target": 2, "distance": 0.01, "door": True, "doors": ["w0/0"]}
    assert edges[(2, 3)]["door"] is False and edges[(2, 3)]["doors"] == []
    assert edges[(1, 3)] == {"source": 1, "target": 3, "added_by": "door", "door": True, "doors": ["w0/2"]}
    assert len(out["edges"]) == 3  # the entrance door (to the outside) is on no edge
    assert graph["edges"][0] == {"source": 1, "target": 2, "distance": 0.01}  # the input is left as it was


def test_the_stage_writes_the_model_with_its_openings_and_the_marked_graph(tmp_path, monkeypatch):
    """stages/detect_openings.py on the doorway scene: model.json carries the door, the graph's edge says so."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("detect_openings_stage", root / "stages" / "detect_openings.py")
    stage = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(stage)
    scene = Scene(openings=[DOOR])
    write_points(tmp_path / "spaces.parquet", scene.points())
    write_model(tmp_path / "fitted.json", scene.model)
    write_json(tmp_path / "adjacency.json", {"directed": False, "multigraph": False, "graph": {},
                                             "nodes": [{"id": 1}, {"id": 2}], "edges": [{"source": 1, "target": 2}]})
    monkeypatch.chdir(root)
    out = [str(tmp_path / f) for f in ("spaces.parquet", "fitted.json", "adjacency.json", "model.json", "doors.json")]
    stage.main(out + ["--metrics", str(tmp_path / "metrics.json"), "--picture", str(tmp_path / "openings.png")])
    (door,) = read_model(tmp_path / "model.json").openings
    _check(door, "door", *DOOR)
    assert read_json(tmp_path / "doors.json")["edges"] == [{"source": 1, "target": 2, "door": True, "doors": ["w0/0"]}]
    assert read_json(tmp_path / "metrics.json")["n_doors"] == 1
    assert (tmp_path / "openings.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _colour_pixels(path, rgb, tol=0.04) -> int:
    import matplotlib.image

    image = matplotlib.image.imread(str(path))[..., :3]
    return int((np.abs(image - np.asarray(rgb)).max(axis=-1) < tol).sum())


@pytest.mark.parametrize("openings, doors, windows", [([DOOR, (4.0, 5.2, 0.9, 2.3)], True, True), ([], False, False)])
def test_the_openings_picture_shows_the_doors_and_windows_found(tmp_path, openings, doors, windows):
    """openings.png: a door's orange and a window's blue where they were found, neither on a plain wall."""
    from orthobim.openings_plots import DOOR as DOOR_RGB, WINDOW as WINDOW_RGB, plot_openings

    scene = Scene(openings=openings)
    pts = scene.points()
    model, _ = detect_openings(scene.model, pts[["x", "y", "z"]].to_numpy(), pts["class"].to_numpy(),
                               pts["storey"].to_numpy(), settings=SETTINGS)
    assert [o.kind for o in model.openings] == ["door", "window"][:len(openings)]
    path = tmp_path / "openings.png"
    plot_openings(model, pts[["x", "y", "z"]].to_numpy(), pts["storey"].to_numpy(), path, picture=SETTINGS.picture,
                  margin=SETTINGS.margin, face_band=SETTINGS.face_search + SETTINGS.face_band)
    assert (_colour_pixels(path, DOOR_RGB) > 50) is doors
    assert (_colour_pixels(path, WINDOW_RGB) > 50) is windows


def test_elevations_show_the_walls_with_openings_first_then_the_longest():
    from orthobim.openings_plots import elevation_order

    walls = tuple(Wall(id=f"w{k}", storey=0, start=(0.0, float(k)), end=(length, float(k)), thickness=0.2, height=2.8)
                  for k, length in enumerate((2.0, 5.0, 3.0, 4.0)))
    model = BuildingModel(storeys=(Storey(id=0, elevation=0.0),), walls=walls, spaces=(),
                          openings=(Opening(wall="w2", kind="door", position=1.0, width=0.9, sill=0.0, head=2.1),))
    assert [w.id for w in elevation_order(model, 3)] == ["w2", "w1", "w3"]
    assert elevation_order(model, 0) == []


def test_a_gap_in_a_wall_scanned_in_streaks_is_no_opening():
    """A wall seen only in narrow strips (and along its top) is all gaps: even where a jamb shows, none says where a door is."""
    scene = Scene(openings=[DOOR])
    assert [o.kind for o in scene.detect()[0]] == ["door"]
    for k, part in enumerate(scene.parts):
        face = (part["class"] == WALL) & (np.abs(part["y"]) > scene.t / 2 - 0.02)
        strip = (np.mod(part["x"], 1.0) < 0.1) | (part["z"] > 2.5)
        scene.parts[k] = part[~face | strip]
    assert scene.detect()[0] == ()
    # what the wall beside it rules out: a "door" between two strips, half a metre from the real one
    (spurious,) = scene.detect(min_frame_cover=0.0)[0]
    assert abs(spurious.position - (DOOR[0] + DOOR[1]) / 2) > 0.5


def test_glass_in_a_wide_window_recess_is_seen_through_not_taken_for_the_face():
    """Two windows fill most of an exterior wall, their glass (or blinds) a plane 0.13 m behind
    the face, seen more densely than the face (a real S3DIS room's): both are windows."""
    first, second = (0.4, 2.8, 0.8, 2.5), (3.2, 5.6, 0.8, 2.5)
    scene = Scene(thickness=0.35, exterior=True, openings=[first, second])
    for x0, x1, sill, head in (first, second):
        gx, gz = np.meshgrid(np.arange(x0, x1, 0.02), np.arange(sill, head, 0.02))
        scene.add(gx.ravel(), np.full(gx.size, 0.175 - 0.13), gz.ravel(), WALL)
    found, _ = scene.detect()
    assert len(found) == 2
    _check(found[0], "window", *first, tol=0.03)
    _check(found[1], "window", *second, tol=0.03)
