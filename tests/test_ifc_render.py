"""The IFC picture: a tiny model written by the project's IFC writer, triangulated by ifcopenshell, drawn.

The model: one storey (floor top at z = 0), one exterior wall from (0, 0) to (6, 0), 0.30 m thick
and 3.0 m high, with a 0.9 x 2.1 m door centred 1.5 m along it and a 1.2 x 1.3 m window on a
0.9 m sill centred 4.0 m along it; the room behind it, [0, 6] x [0, 8], with its floor slab
(0.3 m) and its ceiling (2.8 .. 3.0 m). The file's frame is the model's (its plan starts at the
origin), so the expected coordinates below are the model's.
"""

from __future__ import annotations

import copy
import doctest

import numpy as np
import pytest

import orthobim.ifc_render
from conftest import settings
from orthobim.ifc import ExportIfc, write_ifc
from orthobim.ifc_render import COLOURS, draw_ifc, ifc_meshes, render_ifc_png, storey_panels

ifcopenshell = pytest.importorskip("ifcopenshell")

SETTINGS = settings(ExportIfc)  # the pipeline's, from params.yaml
PICTURE = SETTINGS.picture
LENGTH, THICKNESS, HEIGHT = 6.0, 0.3, 3.0
DOOR = {"centre": 1.5, "width": 0.9, "sill": 0.0, "height": 2.1}
WINDOW = {"centre": 4.0, "width": 1.2, "sill": 0.9, "height": 1.3}


def _rect(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def _model():
    return {
        "name": "one wall",
        "crs": None,
        "storeys": [{"id": 0, "elevation": 0.0, "height": 3.4}],
        "walls": [{"id": "w0", "storey": 0, "start": [0.0, 0.0], "end": [LENGTH, 0.0], "thickness": THICKNESS,
                   "height": HEIGHT, "base": 0.0, "spaces": [1, -1], "exterior": True}],
        "spaces": [{"id": 1, "storey": 0, "kind": "room", "polygon": _rect(0, 0, 6, 8), "floor": 0.0, "ceiling": 2.8,
                    "area": 48.0}],
        "slabs": [
            {"id": "floor", "storey": 0, "kind": "floor", "space": 1, "polygon": _rect(0, 0, 6, 8), "top": 0.0, "bottom": -0.3},
            {"id": "ceiling", "storey": 0, "kind": "ceiling", "space": 1, "polygon": _rect(0, 0, 6, 8), "top": 3.0, "bottom": 2.8},
        ],
        "openings": [{"wall": "w0", "centre": [o["centre"], 0.0], "width": o["width"], "height": o["height"],
                      "sill": o["sill"]} for o in (DOOR, WINDOW)],
    }


def _two_storeys():
    """The model and a copy of it 3.4 m up, as storey 1, with its own ids."""
    model = _model()
    upper = copy.deepcopy(model)
    model["storeys"].append({"id": 1, "elevation": 3.4, "height": 3.4})
    for w in upper["walls"]:
        w.update(id="w1", storey=1, base=3.4, spaces=[2, -1])
    for sp in upper["spaces"]:
        sp.update(id=2, storey=1, floor=3.4, ceiling=6.2)
    for sl in upper["slabs"]:
        sl.update(id=f"{sl['id']}-1", storey=1, space=2, top=sl["top"] + 3.4, bottom=sl["bottom"] + 3.4)
    for o in upper["openings"]:
        o["wall"] = "w1"
    for kind in ("walls", "spaces", "slabs", "openings"):
        model[kind] += upper[kind]
    return model


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    path = tmp_path_factory.mktemp("render") / "one_wall.ifc"
    write_ifc(_model(), path, "render-test", settings=SETTINGS)
    return path


@pytest.fixture(scope="module")
def meshes(written):
    found, failed = ifc_meshes(written)
    assert failed == []
    return found


def _only(meshes, ifc_class):
    (mesh,) = [m for m in meshes if m.ifc_class == ifc_class]
    return mesh


def test_every_element_is_triangulated_and_no_opening_or_space_is_drawn(meshes):
    assert sorted(m.ifc_class for m in meshes) == ["IfcCovering", "IfcDoor", "IfcSlab", "IfcWall", "IfcWindow"]
    assert {m.storey for m in meshes} == {"Storey 0"}
    assert _only(meshes, "IfcCovering").hidden and not any(m.hidden for m in meshes if m.ifc_class != "IfcCovering")


def test_the_voids_cut_the_wall(meshes):
    wall = _only(meshes, "IfcWall")
    openings = sum(o["width"] * o["height"] * THICKNESS for o in (DOOR, WINDOW))
    assert wall.volume == pytest.approx(LENGTH * THICKNESS * HEIGHT - openings, rel=1e-6)  # 5.4 - 0.567 - 0.468
    # the holes are inside the wall: its outline is the whole box
    assert wall.vertices.min(axis=0) == pytest.approx([0.0, -THICKNESS / 2, 0.0], abs=1e-9)
    assert wall.vertices.max(axis=0) == pytest.approx([LENGTH, THICKNESS / 2, HEIGHT], abs=1e-9)
    # the floor slab is a closed box too, 6 x 8 x 0.3
    assert _only(meshes, "IfcSlab").volume == pytest.approx(6 * 8 * 0.3, rel=1e-9)


@pytest.mark.parametrize("ifc_class, opening", [("IfcDoor", DOOR), ("IfcWindow", WINDOW)], ids=["door", "window"])
def test_door_and_window_have_the_model_s_size_in_the_middle_of_the_wall(meshes, ifc_class, opening):
    mesh = _only(meshes, ifc_class)
    depth = SETTINGS.filling_depth
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    c, w = opening["centre"], opening["width"]
    assert lo == pytest.approx([c - w / 2, -depth / 2, opening["sill"]], abs=1e-9)
    assert hi == pytest.approx([c + w / 2, depth / 2, opening["sill"] + opening["height"]], abs=1e-9)
    assert mesh.volume == pytest.approx(w * opening["height"] * depth, rel=1e-6)


def _pixel(fig, ax, point):
    """The drawn figure's RGB (0..1) where ``point`` (x, y, z, metres) lands, and that pixel (column, row)."""
    from mpl_toolkits.mplot3d import proj3d

    x, y, _ = proj3d.proj_transform(*([v] for v in point), ax.M)
    px, py = ax.transData.transform((x[0], y[0]))
    image = np.asarray(fig.canvas.buffer_rgba())
    col, row = int(px), image.shape[0] - 1 - int(py)
    return image[row, col, :3] / 255.0, (col, row)


def test_picture_shows_the_window_and_door_through_their_holes(tmp_path, meshes, written):
    fig = draw_ifc(storey_panels(meshes), PICTURE, title="one wall")
    fig.canvas.draw()
    ax = fig.axes[0]
    front = -THICKNESS / 2  # the wall's face towards the camera (azimuth -60: from -y)
    assert PICTURE.azim < 0
    depth = SETTINGS.filling_depth
    window, at_window = _pixel(fig, ax, (WINDOW["centre"], -depth / 2, WINDOW["sill"] + WINDOW["height"] / 2))
    door, at_door = _pixel(fig, ax, (DOOR["centre"], -depth / 2, DOOR["height"] / 2))
    wall, at_wall = _pixel(fig, ax, (2.75, front, 1.5))  # between the two holes
    floor, _ = _pixel(fig, ax, (3.0, 7.0, 0.0))  # seen over the wall; under the ceiling, which is not drawn
    blue, orange, grey = (np.asarray(COLOURS[k]) for k in ("IfcWindow", "IfcDoor", "IfcWall"))
    # shading scales a colour: compare hues, each pixel's colour divided by its brightest channel
    hue = lambda rgb: rgb / rgb.max()  # noqa: E731
    assert hue(wall) == pytest.approx(hue(grey), abs=0.03)
    assert hue(window) == pytest.approx(hue(blue), abs=0.03)
    assert hue(door) == pytest.approx(hue(orange), abs=0.03)
    assert hue(floor) == pytest.approx(hue(np.asarray(COLOURS["IfcSlab"])), abs=0.03)

    # the file written is that picture
    from matplotlib.image import imread

    path = tmp_path / "picture.png"
    drawn = render_ifc_png(written, path, PICTURE)
    png = imread(path)[..., :3]
    assert png.shape[:2] == np.asarray(fig.canvas.buffer_rgba()).shape[:2]
    for (col, row), rgb in ((at_window, window), (at_door, door), (at_wall, wall)):
        assert png[row, col] == pytest.approx(rgb, abs=2 / 255)
    assert drawn["failed"] == []
    assert drawn["panels"] == [{"title": "Storey 0 at +0.00 m: 1 wall, 1 door, 1 window, 1 slab", "elevation": 0.0,
                                "hidden": 1, "elements": {"IfcSlab": 1, "IfcWall": 1, "IfcDoor": 1, "IfcWindow": 1}}]


def test_two_storeys_give_a_panel_each_without_the_ceilings(tmp_path):
    path = tmp_path / "two.ifc"
    write_ifc(_two_storeys(), path, "render-test", settings=SETTINGS)
    found, failed = ifc_meshes(path)
    assert failed == []
    panels = storey_panels(found)
    assert [p.title for p in panels] == [f"Storey {k} at +{3.4 * k:.2f} m: 1 wall, 1 door, 1 window, 1 slab"
                                         for k in (0, 1)]
    assert [p.hidden for p in panels] == [1, 1]
    # each panel holds its storey's elements: from its floor slab's bottom to its wall's top
    for k, panel in enumerate(panels):
        zs = np.concatenate([m.vertices[:, 2] for m in panel.meshes])
        assert (zs.min(), zs.max()) == pytest.approx((3.4 * k - 0.3, 3.4 * k + HEIGHT), abs=1e-9)
    fig = draw_ifc(panels, PICTURE)
    assert len(fig.axes) == 2 and [ax.get_title() for ax in fig.axes] == [p.title for p in panels]


def test_an_element_that_does_not_triangulate_is_named(tmp_path, written):
    f = ifcopenshell.open(str(written))
    door = f.by_type("IfcDoor")[0]
    body = next(r for r in door.Representation.Representations if r.RepresentationIdentifier == "Body")
    body.Items[0].SweptArea.XDim = 1e-12  # a profile with no area: nothing to extrude
    meshes, failed = ifc_meshes(f)
    assert failed == [f"IfcDoor {door.Name}"]
    assert "IfcDoor" not in {m.ifc_class for m in meshes}


def test_doctests():
    assert doctest.testmod(orthobim.ifc_render).failed == 0
