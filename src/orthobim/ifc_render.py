"""An IFC file drawn as a viewer shows it: its elements' bodies triangulated by ifcopenshell.

:func:`ifc_meshes` asks ``ifcopenshell.geom`` (the geometry kernel IfcConvert and Bonsai use)
for the body of every element of the file, in the file's world coordinates and with every
opening cut out of the element it voids; the IfcOpeningElements themselves and the spaces are
not drawn, as a viewer hides them. :func:`storey_panels` groups the meshes by the storey that
contains them (IfcRelContainedInSpatialStructure) and leaves out each storey's ceilings and its
roof, so that the view looks into the rooms; :func:`draw_ifc` draws one axonometric panel per
storey; :func:`render_ifc_png` does all three and writes the PNG atomically. Unlike a picture
drawn from the building model, this shows what the file holds: a wall whose opening did not cut
it shows no hole, and a door that failed to triangulate is missing (and named).

How it is drawn
---------------
matplotlib draws each panel's 3D axes (limits, ticks, labels, in true proportions), and the
triangles are filled in with a depth buffer in those axes' own projection, as a viewer's GPU
fills them. matplotlib's own 3D collections sort whole polygons by their mean depth (the
painter's algorithm), which paints a window's sill over the window and the window over its
wall's lintel: exactly the places this picture is for. Faces turned away from the camera are
left out (every body is closed, so they are hidden anyway); faces are lit from above the
viewer's right, coloured by class (:data:`COLOURS`), with a dark line wherever one element's
face meets another face.

:class:`IfcPicture` is the ``export_ifc.picture`` params group: the camera's elevation and
azimuth, a panel's size and the resolution. matplotlib and ``ifcopenshell.geom`` are imported
inside the functions, so importing this module (as :mod:`orthobim.ifc` does, for the settings)
costs nothing.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orthobim.settings import Settings, number, numbers

__all__ = ["IfcPicture", "Mesh", "Panel", "ifc_meshes", "storey_panels", "draw_ifc", "render_ifc_png", "COLOURS"]


@dataclass(frozen=True)
class IfcPicture(Settings):
    """The ``export_ifc.picture`` params group: how the IFC file's picture is drawn.

    Parameters
    ----------
    elev, azim : float, degrees
        The camera's elevation above the horizon and its azimuth (matplotlib's: counter-clockwise
        from the x axis, seen from above); the view is orthographic (axonometric).
    panel_size : (float, float), inches
        Width and height of one storey's panel; panels are laid out in a grid of
        ``ceil(sqrt(n))`` columns.
    dpi : float, dots per inch
        Resolution of the PNG.
    """

    GROUP = "export_ifc.picture"

    elev: float = number(low=0, high=90, low_open=True, unit="deg")
    azim: float = number(low=-360, high=360, unit="deg")
    panel_size: tuple = numbers(size=2, low=1, unit="in")
    dpi: float = number(low=10, high=600, unit="dpi")


#: Face colour (RGB, 0..1) of each class drawn; a class not here is drawn in :data:`OTHER_COLOUR`.
COLOURS = {
    "IfcWall": (0.80, 0.80, 0.78),
    "IfcWallStandardCase": (0.80, 0.80, 0.78),
    "IfcSlab": (0.78, 0.62, 0.45),
    "IfcDoor": (0.80, 0.38, 0.10),
    "IfcWindow": (0.20, 0.55, 0.95),
    "IfcColumn": (0.45, 0.60, 0.50),
    "IfcBeam": (0.45, 0.60, 0.50),
    "IfcCovering": (0.90, 0.88, 0.75),
}
OTHER_COLOUR = (0.62, 0.55, 0.70)

#: What a storey's panel leaves out, (class, predefined type or None for any): what closes the
#: rooms from above, so the view looks in. The storey above has its own panel.
HIDDEN = (("IfcCovering", "CEILING"), ("IfcSlab", "ROOF"), ("IfcRoof", None))

#: Brightness of a face lit from behind it, and of one the light meets head on.
_AMBIENT, _DIFFUSE = 0.6, 0.4
#: Pixels rendered per image pixel along x and y (their mean is the pixel: antialiasing).
_SUPERSAMPLE = 2
#: Colour of the lines between faces (RGB).
_EDGE_COLOUR = (0.15, 0.15, 0.15)
#: The light's direction from the camera's: this far counter-clockwise (to the viewer's right) and higher, degrees.
_LIGHT_AZIM, _LIGHT_ELEV = 35.0, 10.0


@dataclass(frozen=True)
class Mesh:
    """One element's triangulated body.

    Attributes
    ----------
    step_id : int
        The element's ``#id`` in the file.
    ifc_class, name, predefined_type : str or None
        Its class (``"IfcWall"``), Name and predefined type (its type's, as IFC4 has it).
    storey, elevation : str or None, float or None
        Name and Elevation (metres) of the IfcBuildingStorey that contains it, directly or
        through an aggregate; None for an element on no storey.
    vertices : ndarray of shape (n, 3), metres
        In the file's world coordinates (the local engineering frame; IfcMapConversion is not
        applied).
    faces : ndarray of shape (m, 3) of int
        Triangles, indices into ``vertices``, counter-clockwise seen from outside.
    """

    step_id: int
    ifc_class: str
    name: str | None
    predefined_type: str | None
    storey: str | None
    elevation: float | None
    vertices: np.ndarray
    faces: np.ndarray

    @property
    def triangles(self) -> np.ndarray:
        """ndarray of shape (m, 3, 3): each triangle's corners, metres."""
        return self.vertices[self.faces]

    @property
    def volume(self) -> float:
        """The enclosed volume (m^3): the signed tetrahedra from the origin to every triangle.

        Positive for a closed mesh with outward faces; exact for any closed one.
        """
        t = self.triangles
        return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)

    @property
    def hidden(self) -> bool:
        """Whether a storey's panel leaves it out (a ceiling or a roof, see :data:`HIDDEN`)."""
        return any(self.ifc_class == c and (p is None or self.predefined_type == p) for c, p in HIDDEN)


def _open(ifc):
    import ifcopenshell

    return ifc if isinstance(ifc, ifcopenshell.file) else ifcopenshell.open(str(ifc))


def _drawable(f) -> list:
    """Every element with a representation that a viewer draws: no openings, no spaces."""
    return [e for e in f.by_type("IfcElement")
            if e.Representation is not None and not e.is_a("IfcFeatureElementSubtraction")]


def ifc_meshes(ifc, threads: int | None = None) -> tuple[list[Mesh], list[str]]:
    """Every drawable element's body, triangulated as a viewer would, its openings cut.

    Parameters
    ----------
    ifc : path-like or ifcopenshell.file
    threads : int, optional
        Threads of the geometry iterator; default ``multiprocessing.cpu_count()``.

    Returns
    -------
    meshes : list of Mesh
        In the order of the elements' step ids (the iterator's own order depends on the threads).
    failed : list of str
        ``"IfcDoor w0-6/door 0"`` for each element with a representation that ifcopenshell
        could not triangulate: what a viewer would not show.
    """
    import multiprocessing

    import ifcopenshell.geom
    import ifcopenshell.util.element
    import ifcopenshell.util.shape

    f = _open(ifc)
    wanted = _drawable(f)
    meshes: list[Mesh] = []
    if wanted:
        settings = ifcopenshell.geom.settings()
        settings.set("use-world-coords", True)  # vertices in the file's frame, placements applied
        iterator = ifcopenshell.geom.iterator(settings, f, threads or multiprocessing.cpu_count() or 1, include=wanted)
        if iterator.initialize():
            while True:
                shape = iterator.get()
                element = f.by_id(shape.id)
                storey = ifcopenshell.util.element.get_container(element, ifc_class="IfcBuildingStorey")
                meshes.append(Mesh(
                    step_id=element.id(), ifc_class=element.is_a(), name=element.Name,
                    predefined_type=ifcopenshell.util.element.get_predefined_type(element),
                    storey=None if storey is None else (storey.Name or f"#{storey.id()}"),
                    elevation=None if storey is None or storey.Elevation is None else float(storey.Elevation),
                    vertices=np.array(ifcopenshell.util.shape.get_vertices(shape.geometry), dtype=np.float64),
                    faces=np.array(ifcopenshell.util.shape.get_faces(shape.geometry), dtype=np.int64),
                ))
                if not iterator.next():
                    break
    meshes.sort(key=lambda m: m.step_id)
    done = {m.step_id for m in meshes if len(m.faces)}
    failed = [f"{e.is_a()} {e.Name or '#' + str(e.id())}" for e in wanted if e.id() not in done]
    return [m for m in meshes if len(m.faces)], failed


@dataclass(frozen=True)
class Panel:
    """One storey's picture: what it draws and what it leaves out."""

    title: str
    elevation: float | None
    meshes: list
    hidden: int


def storey_panels(meshes: Sequence[Mesh]) -> list[Panel]:
    """The meshes by storey, lowest storey first, each storey's ceilings and roof left out.

    Elements on no storey get a last panel of their own.

    >>> box = np.zeros((0, 3)), np.zeros((0, 3), dtype=int)
    >>> [p.title for p in storey_panels([Mesh(1, "IfcWall", "w", None, "Storey 1", 3.2, *box),
    ...                                   Mesh(2, "IfcCovering", "c", "CEILING", "Storey 0", -1e-4, *box),
    ...                                   Mesh(3, "IfcDoor", "d", "DOOR", "Storey 0", -1e-4, *box)])]
    ['Storey 0 at +0.00 m: 1 door', 'Storey 1 at +3.20 m: 1 wall']
    """
    by: dict = {}
    for m in meshes:
        by.setdefault((m.storey is None, m.elevation if m.elevation is not None else math.inf, m.storey), []).append(m)
    panels = []
    for (_, elevation, storey), items in sorted(by.items(), key=lambda kv: (kv[0][0], kv[0][1], str(kv[0][2]))):
        shown = [m for m in items if not m.hidden]
        counts = Counter(m.ifc_class.removesuffix("StandardCase") for m in shown)
        parts = [_plural(counts.pop(c), word) for c, word in _NAMED if c in counts]
        parts += [f"{n} {c.removeprefix('Ifc')}" for c, n in sorted(counts.items())]
        if storey is None:
            where = "not on a storey"
        elif elevation == math.inf:
            where = storey
        else:
            where = f"{storey} at {round(elevation, 2) + 0.0:+.2f} m"  # + 0.0: no "-0.00"
        panels.append(Panel(f"{where}: {', '.join(parts) or 'nothing'}", None if elevation == math.inf else elevation,
                            shown, len(items) - len(shown)))
    return panels


_NAMED = (("IfcWall", "wall"), ("IfcDoor", "door"), ("IfcWindow", "window"), ("IfcSlab", "slab"),
          ("IfcColumn", "column"))


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _direction(elev_deg: float, azim_deg: float) -> np.ndarray:
    """Unit vector toward a camera (or light) at this elevation and azimuth, as matplotlib places it."""
    e, a = math.radians(elev_deg), math.radians(azim_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def _shaded(triangles: np.ndarray, colour, eye: np.ndarray, light: np.ndarray):
    """The triangles that face the camera, their unit normals and their colours lit by ``light`` (RGB)."""
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(normals, axis=1)
    keep = length > 1e-12
    normals, triangles = normals[keep] / length[keep, None], triangles[keep]
    front = normals @ eye > 1e-9  # a closed body's back faces are hidden behind its front ones
    normals, triangles = normals[front], triangles[front]
    light_factor = _AMBIENT + _DIFFUSE * np.clip(normals @ light, 0.0, 1.0)
    rgb = np.clip(np.asarray(colour, dtype=np.float64)[None, :] * light_factor[:, None], 0.0, 1.0)
    return triangles, normals, rgb


def _rasterize(screen: np.ndarray, depth: np.ndarray, rgb: np.ndarray, faces: np.ndarray, size: tuple[int, int]):
    """Triangles filled into an image with a depth buffer: what a viewer's GPU does.

    Parameters
    ----------
    screen : ndarray of shape (n, 3, 2)
        Each triangle's corners in pixels (x right, y up), pixel (i, j) centred at (i + 0.5, j + 0.5).
    depth : ndarray of shape (n, 3)
        Each corner's depth, larger nearer the camera (linear on screen: the view is orthographic).
    rgb : ndarray of shape (n, 3)
    faces : ndarray of shape (n,) of int
        Which face each triangle belongs to (element and plane): an edge is drawn between faces.
    size : (width, height), pixels

    Returns
    -------
    colour : ndarray of shape (height, width, 3), row 0 at the bottom
    face : ndarray of shape (height, width) of int, -1 where nothing is drawn
    """
    width, height = size
    zbuf = np.full((height, width), -np.inf)
    colour = np.zeros((height, width, 3))
    face = np.full((height, width), -1, dtype=np.int64)
    lo = np.clip(np.floor(screen.min(axis=1) - 0.5).astype(int), 0, [width, height])
    hi = np.clip(np.ceil(screen.max(axis=1) + 0.5).astype(int), 0, [width, height])
    for k in range(len(screen)):
        (x0, y0), (x1, y1) = lo[k], hi[k]
        if x1 <= x0 or y1 <= y0:
            continue
        a, b, c = screen[k]
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(area) < 1e-12:
            continue
        px = np.arange(x0, x1) + 0.5
        py = (np.arange(y0, y1) + 0.5)[:, None]
        # barycentric weights of every pixel centre in the box; inside where all are >= 0
        w0 = ((b[0] - px) * (c[1] - py) - (b[1] - py) * (c[0] - px)) / area
        w1 = ((c[0] - px) * (a[1] - py) - (c[1] - py) * (a[0] - px)) / area
        w2 = 1.0 - w0 - w1
        inside = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
        if not inside.any():
            continue
        z = w0 * depth[k, 0] + w1 * depth[k, 1] + w2 * depth[k, 2]
        box = zbuf[y0:y1, x0:x1]
        nearer = inside & (z > box)
        box[nearer] = z[nearer]
        colour[y0:y1, x0:x1][nearer] = rgb[k]
        face[y0:y1, x0:x1][nearer] = faces[k]
    return colour, face


def _face_ids(mesh_index: int, normals: np.ndarray) -> np.ndarray:
    """One id per (element, plane orientation): the triangles of one flat face share it."""
    key = np.round(normals * 100).astype(np.int64) + 100  # 0..200 per component
    return ((mesh_index * 201 + key[:, 0]) * 201 + key[:, 1]) * 201 + key[:, 2]


def _panel_image(ax, meshes: Sequence[Mesh], eye, light, supersample: int):
    """The panel's meshes rendered in ``ax``'s projection: an RGBA image and its lower-left pixel."""
    from mpl_toolkits.mplot3d import proj3d

    tris, depth, rgb, faces = [], [], [], []
    for index, m in enumerate(meshes):
        t, normals, colours = _shaded(m.triangles, COLOURS.get(m.ifc_class, OTHER_COLOUR), eye, light)
        if not len(t):
            continue
        flat = t.reshape(-1, 3)
        xs, ys, _ = proj3d.proj_transform(flat[:, 0], flat[:, 1], flat[:, 2], ax.M)
        tris.append(ax.transData.transform(np.c_[xs, ys]).reshape(-1, 3, 2))
        depth.append((flat @ eye).reshape(-1, 3))  # true proportions: world depth is screen depth
        rgb.append(colours)
        faces.append(_face_ids(index, normals))
    if not tris:
        return None, (0, 0)
    tris = np.concatenate(tris)
    # the image covers what is drawn (it may reach past the axes' box), within the figure
    fig_w, fig_h = ax.figure.bbox.width, ax.figure.bbox.height
    x0, y0 = (max(int(math.floor(v)) - 1, 0) for v in tris.reshape(-1, 2).min(axis=0))
    x1, y1 = (min(int(math.ceil(v)) + 1, int(lim)) for v, lim in zip(tris.reshape(-1, 2).max(axis=0), (fig_w, fig_h)))
    width, height = max(x1 - x0, 1), max(y1 - y0, 1)
    colour, face = _rasterize((tris - (x0, y0)) * supersample, np.concatenate(depth), np.concatenate(rgb),
                              np.concatenate(faces), (width * supersample, height * supersample))
    drawn = face >= 0
    edge = np.zeros_like(drawn)
    edge[:, 1:] |= face[:, 1:] != face[:, :-1]
    edge[1:, :] |= face[1:, :] != face[:-1, :]
    rgba = np.zeros(drawn.shape + (4,))
    rgba[..., :3] = colour
    rgba[..., 3] = drawn
    rgba[edge] = (*_EDGE_COLOUR, 1.0)
    # average each supersample x supersample block: antialiased edges
    s = supersample
    rgba = rgba.reshape(height, s, width, s, 4).mean(axis=(1, 3))
    alpha = rgba[..., 3:]
    rgba[..., :3] = np.where(alpha > 0, rgba[..., :3] / np.maximum(alpha, 1e-12), 0.0)
    return rgba, (x0, y0)


def draw_ifc(panels: Sequence[Panel], settings: IfcPicture, title: str = ""):
    """A matplotlib Figure with one 3D axes per panel (``fig.axes[i]`` draws ``panels[i]``).

    The view is orthographic at ``settings.elev`` and ``settings.azim``; every panel has the same
    plan extent (all panels' meshes) and true proportions. matplotlib draws the axes, and the
    elements are filled in with a depth buffer (:func:`_rasterize`) in the axes' own projection:
    matplotlib's 3D collections sort whole polygons by their mean depth, which draws a wall's
    reveal over the window set in it. The figure has an Agg canvas, is not registered with
    pyplot, and must be saved at its own dpi.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = max(len(panels), 1)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    width, height = settings.panel_size
    top = 0.5 if title else 0.1  # inches above the panels, for the title
    fig = Figure(figsize=(width * cols, height * rows + top), dpi=settings.dpi)
    FigureCanvasAgg(fig)
    eye = _direction(settings.elev, settings.azim)
    light = _direction(min(settings.elev + _LIGHT_ELEV, 89.0), settings.azim + _LIGHT_AZIM)

    every = [m.vertices for p in panels for m in p.meshes]
    if every:
        points = np.concatenate(every)
        lo_all, hi_all = points.min(axis=0), points.max(axis=0)
    axes = []
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        ax.set_proj_type("ortho")
        if panel.meshes:
            zs = np.concatenate([m.vertices[:, 2] for m in panel.meshes])
            lo = np.array([lo_all[0], lo_all[1], zs.min()])
            hi = np.array([hi_all[0], hi_all[1], zs.max()])
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            ax.set_box_aspect(np.maximum(hi - lo, 1e-3))  # metres are metres on every axis
        ax.view_init(elev=settings.elev, azim=settings.azim)
        ax.zaxis.set_major_locator(_locator(3))
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel("y (m)", fontsize=8)
        ax.set_zlabel("z (m)", fontsize=8)
        ax.set_title(panel.title, fontsize=9)
        axes.append(ax)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.0, top=1.0 - top / (height * rows + top), wspace=0.0, hspace=0.05)
    fig.canvas.draw()  # fixes every axes' position and projection, which the images are drawn in
    for ax, panel in zip(axes, panels):
        image, (x0, y0) = _panel_image(ax, panel.meshes, eye, light, _SUPERSAMPLE)
        if image is not None:
            fig.figimage(image, xo=x0, yo=y0, origin="lower", zorder=2)
    return fig


def _locator(n: int):
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(n)


def render_ifc_png(ifc, path: str | os.PathLike, settings: IfcPicture, threads: int | None = None) -> dict:
    """Draw an IFC file as a viewer shows it (see the module docstring) and write the PNG atomically.

    Parameters
    ----------
    ifc : path-like or ifcopenshell.file
        The file to draw.
    path : path-like
        The PNG to write.
    settings : IfcPicture
        The camera and the image size (``ExportIfc.from_params().picture``).
    threads : int, optional
        Threads of the geometry iterator (default: every core).

    Returns
    -------
    dict
        ``panels`` (each storey's title, elevation, elements drawn by class and how many
        ceilings and roofs it left out) and ``failed``: the elements ifcopenshell could not
        triangulate, ``"IfcDoor name"``, which the picture lacks.
    """
    import ifcopenshell

    from orthobim.io import atomic_path

    f = _open(ifc)
    meshes, failed = ifc_meshes(f, threads=threads)
    panels = storey_panels(meshes)
    projects = f.by_type("IfcProject")
    name = (projects[0].Name if projects and projects[0].Name else None) or (
        "IFC" if isinstance(ifc, ifcopenshell.file) else Path(str(ifc)).name)
    title = (f"{name}, as ifcopenshell {ifcopenshell.version} triangulates it: openings cut, ceilings and roof "
             "not drawn" + (f"; {len(failed)} elements failed, see the log" if failed else ""))
    fig = draw_ifc(panels, settings, title=title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=fig.dpi)  # the images are in the figure's own pixels
    return {
        "panels": [{"title": p.title, "elevation": p.elevation, "hidden": p.hidden,
                    "elements": dict(Counter(m.ifc_class for m in p.meshes))} for p in panels],
        "failed": failed,
    }
