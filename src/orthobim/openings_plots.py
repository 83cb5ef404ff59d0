"""The picture a person checks the doors and windows on: each storey's plan, and the walls' elevations.

A plan per storey shows the fitted walls over the wall points, every door (orange) and window
(blue) as a box across its wall; below, one elevation per wall, the wall's points seen
square-on (along it, and in height above its base) with the openings found drawn over them.
Points inside the wall's thickness (reveals, what is seen through an opening) are dark, those
on its faces light: a door shows as a gap in the light points from the floor up, framed by
dark jamb points. The walls with openings come first, then the longest others, up to
``max_walls``: a missed door is a gap with no box in a wall that has none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orthobim.model import BuildingModel
from orthobim.settings import Settings, integer, number

#: Colours (RGB, 0..1) of the openings: as export_ifc's model_3d.png draws IfcDoor and IfcWindow.
DOOR = (0.80, 0.38, 0.10)
WINDOW = (0.20, 0.55, 0.95)


@dataclass(frozen=True)
class OpeningsPicture(Settings):
    """The ``detect_openings.picture`` params group: how ``openings.png`` is drawn.

    Parameters
    ----------
    max_walls : int
        Elevations drawn at most: the walls with openings first, then the longest others.
    columns : int
        Elevations per row.
    max_points : int
        Points drawn at most per plan panel and per elevation (every k-th beyond it).
    dpi : float, dots per inch
        Resolution of the PNG.
    """

    GROUP = "detect_openings.picture"

    max_walls: int = integer(low=0)
    columns: int = integer(low=1)
    max_points: int = integer(low=100)
    dpi: float = number(low=10, high=600, unit="dpi")


def elevation_order(model: BuildingModel, max_walls: int) -> list:
    """The walls to draw in elevation: with openings first (storey, then id), then the longest others."""
    from orthobim.openings import wall_axes

    with_openings = {o.wall for o in model.openings}
    first = sorted((w for w in model.walls if w.id in with_openings), key=lambda w: (str(w.storey), str(w.id)))
    rest = sorted((w for w in model.walls if w.id not in with_openings), key=lambda w: -wall_axes(w)[3])
    return (first + rest)[:max_walls]


def plot_openings(model: BuildingModel, xyz: np.ndarray, storey: np.ndarray, path, *,
                  picture: OpeningsPicture, margin: float, face_band: float) -> None:
    """Write ``path`` (PNG): the plan of each storey with its openings, and the walls' elevations.

    Parameters
    ----------
    model : BuildingModel
        The model with its openings (world coordinates).
    xyz : ndarray of shape (n, 3), metres
        The points the openings were found in (world).
    storey : ndarray of shape (n,)
        Their storeys.
    path : path-like
    picture : OpeningsPicture
    margin, face_band : float, metres
        How far beyond a wall's faces its points are taken (as :func:`~orthobim.openings.select_wall_points`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as PolygonPatch
    from matplotlib.patches import Rectangle
    from shapely.geometry import LineString

    from orthobim.io import atomic_path
    from orthobim.openings import select_wall_points, side_rooms, wall_axes

    storeys = sorted({w.storey for w in model.walls}, key=str)
    walls = elevation_order(model, picture.max_walls)
    cols = picture.columns
    n_plans, rows = max(len(storeys), 1), -(-len(walls) // cols) if walls else 0
    plan_cols = min(n_plans, 2)
    plan_rows = -(-n_plans // plan_cols)
    fig = plt.figure(figsize=(4.0 * cols, 7.0 * plan_rows + 2.6 * rows))
    grid = fig.add_gridspec(plan_rows + rows, cols * plan_cols,
                            height_ratios=[7.0] * plan_rows + [2.6] * rows)
    by_wall: dict = {}
    for o in model.openings:
        by_wall.setdefault(o.wall, []).append(o)

    for k, s in enumerate(storeys):
        r, c = divmod(k, plan_cols)
        ax = fig.add_subplot(grid[r, c * cols:(c + 1) * cols])
        pts = xyz[storey == s]
        stride = max(len(pts) // picture.max_points, 1)
        ax.scatter(pts[::stride, 0], pts[::stride, 1], s=0.15, c="0.6", linewidths=0, rasterized=True)
        n_doors = n_windows = 0
        for w in (w for w in model.walls if w.storey == s):
            start, d, _, length = wall_axes(w)
            if length <= 0:
                continue
            box = LineString([w.start, w.end]).buffer(w.thickness / 2, cap_style="flat")
            ax.add_patch(PolygonPatch(np.asarray(box.exterior.coords), closed=True, fc=(0.1, 0.1, 0.1, 0.35), ec="none"))
            for o in by_wall.get(w.id, ()):
                a, b = start + (o.position - o.width / 2) * d, start + (o.position + o.width / 2) * d
                hole = LineString([a, b]).buffer(w.thickness / 2 + 0.08, cap_style="flat")
                colour = DOOR if o.kind == "door" else WINDOW
                ax.add_patch(PolygonPatch(np.asarray(hole.exterior.coords), closed=True, fc=colour, ec="none"))
                n_doors += o.kind == "door"
                n_windows += o.kind == "window"
        ax.set_title(f"storey {s}: {n_doors} doors (orange), {n_windows} windows (blue)")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.ticklabel_format(useOffset=False, style="plain")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")

    for k, w in enumerate(walls):
        r, c = divmod(k, cols)
        ax = fig.add_subplot(grid[plan_rows + r, c * plan_cols:(c + 1) * plan_cols])
        sel = storey == w.storey
        wp = select_wall_points(w, xyz[sel, :2], xyz[sel, 2], side_rooms(w, model.spaces),
                                margin=margin, face_band=face_band)
        inside = np.abs(wp.across) < w.thickness / 2 - 0.02
        stride = max(len(wp.along) // picture.max_points, 1)
        for mask, shade in ((~inside, "0.6"), (inside, "0.1")):
            ax.scatter(wp.along[mask][::stride], wp.h[mask][::stride], s=0.8, c=shade, linewidths=0, rasterized=True)
        ax.add_patch(Rectangle((0, 0), wp.length, w.height, fill=False, ec="0.3", lw=0.6))
        kinds = {"door": 0, "window": 0}
        for o in by_wall.get(w.id, ()):
            colour = DOOR if o.kind == "door" else WINDOW
            ax.add_patch(Rectangle((o.position - o.width / 2, o.sill), o.width, o.head - o.sill,
                                   fill=False, ec=colour, lw=1.6))
            kinds[o.kind] += 1
        ax.set_xlim(-0.2, wp.length + 0.2)
        ax.set_ylim(-0.1, max(wp.height, w.height) + 0.2)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
        side = "" if len(storeys) < 2 else f", storey {w.storey}"
        ax.set_title(f"{w.id}{side}: {w.length or wp.length:.2f} m, {kinds['door']} d, {kinds['window']} w", fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=picture.dpi, format="png")
    plt.close(fig)

