"""Pictures a person would rather look at than read: scans, plans, confusion matrices, sweeps.

Every function takes plain arrays or tables and writes a PNG atomically (through
:func:`orthobim.io.atomic_path`); nothing here computes method results, and nothing calls
``plt.show()``. matplotlib runs on the non-interactive Agg backend.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")


def plot_spaces(points, graph, path, max_points: int = 200_000) -> None:
    """Top-down picture of the parsed spaces, one panel per storey, with the adjacency graph.

    Parameters
    ----------
    points : DataFrame
        Columns x, y, storey, space.
    graph : networkx.Graph
        Nodes are space ids with a ``storey`` attribute.
    path : path-like
        The PNG to write.
    max_points : int
        At most this many points are drawn (an even stride, so the picture is deterministic).
    """
    import matplotlib.pyplot as plt
    import numpy as np

    from orthobim.io import atomic_path

    storeys = sorted(int(s) for s in points["storey"].unique() if s >= 0)
    fig, axes = plt.subplots(1, max(len(storeys), 1), figsize=(7 * max(len(storeys), 1), 6), squeeze=False)
    stride = max(len(points) // max_points, 1)
    cmap = plt.get_cmap("tab20")
    for ax, storey in zip(axes[0], storeys):
        part = points.iloc[::stride]
        part = part[part["storey"] == storey]
        space = part["space"].to_numpy()
        colours = np.where(space[:, None] >= 0, cmap(np.mod(space, 20))[:, :3], 0.8)
        ax.scatter(part["x"], part["y"], s=0.2, c=colours, linewidths=0, rasterized=True)
        centres = {}
        for s in [n for n, d in graph.nodes(data=True) if d.get("storey") == storey]:
            mine = part[part["space"] == s]
            if len(mine):
                centres[s] = (float(mine["x"].median()), float(mine["y"].median()))
        for a, b in graph.edges:
            if a in centres and b in centres:
                (xa, ya), (xb, yb) = centres[a], centres[b]
                ax.plot([xa, xb], [ya, yb], color="black", linewidth=1.0, alpha=0.7)
        for s, (x, y) in centres.items():
            ax.annotate(str(s), (x, y), ha="center", va="center", fontsize=8,
                        bbox=dict(boxstyle="circle,pad=0.2", fc="white", ec="black", lw=0.6))
        ax.set_title(f"storey {storey}: {len(centres)} spaces")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def plot_confusion(confusion, class_names, path, title: str) -> None:
    """Row-normalised confusion matrices with their counts, side by side if several.

    Each cell is coloured by the fraction of its true class (its row) and shows that fraction
    and the count; a row with no points is left blank. Written atomically as a PNG.

    Parameters
    ----------
    confusion : array-like of int, shape (k, k); or mapping of str to such arrays; or None
        Counts, rows the true class and columns the predicted one (as in
        ``classification_metrics(...)["confusion"]["matrix"]``). A mapping draws one panel per
        entry, titled by its key, in order. ``None`` writes a picture that says there is
        nothing to score, so that a stage's declared output exists for a dataset with no
        ground truth.
    class_names : sequence of str, length k
        Row and column labels.
    path : path-like
        The PNG to write.
    title : str
        The figure's title.
    """
    from collections.abc import Mapping

    import numpy as np
    from matplotlib.figure import Figure

    from orthobim.io import atomic_path

    if confusion is None:
        fig = Figure(figsize=(5.0, 2.0))
        fig.text(0.5, 0.62, title, ha="center", va="center", fontsize=11)
        fig.text(0.5, 0.35, "no ground truth: nothing to score", ha="center", va="center", fontsize=10, color="0.35")
    else:
        panels = dict(confusion) if isinstance(confusion, Mapping) else {"": confusion}
        k = len(class_names)
        fig = Figure(figsize=(1.0 + 3.6 * len(panels), 4.2), layout="constrained")
        axes = fig.subplots(1, len(panels), squeeze=False)[0]
        image = None
        for ax, (label, matrix) in zip(axes, panels.items()):
            counts = np.asarray(matrix, dtype=np.int64)
            if counts.shape != (k, k):
                raise ValueError(f"confusion {label!r} has shape {counts.shape}, expected ({k}, {k}) for {k} class names")
            totals = counts.sum(axis=1, keepdims=True)
            fraction = np.divide(counts, totals, out=np.full(counts.shape, np.nan), where=totals > 0)
            image = ax.imshow(np.ma.masked_invalid(fraction), cmap="Blues", vmin=0.0, vmax=1.0)
            for i in range(k):
                for j in range(k):
                    if totals[i, 0] == 0:
                        continue
                    colour = "white" if fraction[i, j] > 0.6 else "black"
                    ax.text(j, i, f"{fraction[i, j]:.2f}\n{counts[i, j]:,}", ha="center", va="center", fontsize=7, color=colour)
            ax.set_xticks(range(k), class_names, rotation=30, ha="right")
            ax.set_yticks(range(k), class_names)
            ax.set_xlabel("predicted")
            ax.set_ylabel("true")
            if label:
                ax.set_title(label, fontsize=10)
        fig.colorbar(image, ax=list(axes), shrink=0.8, label="fraction of the true class")
        fig.suptitle(title, fontsize=11)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def plot_scan_truth(points, reference, path, max_points: int = 600_000, seed: int = 0) -> None:
    """Top-down picture of a simulated scan's ground truth, one panel per storey.

    Points are coloured by ``gt_class`` (ceilings drawn first, so the floor's shadows behind
    furniture show them through), with the reference's wall centre-lines, openings (doors in
    orange, windows in blue), scanner stations and space ids on top. Mixed-pixel outliers are
    drawn in the storey whose height range holds them; far blobs lie outside the panels.

    Parameters
    ----------
    points : DataFrame
        Columns x, y, z, gt_class, gt_storey (metres).
    reference : dict
        The simulator's reference model (:attr:`orthobim.synth.Scene.reference`), same frame.
    path : path-like
        The PNG to write.
    max_points : int
        At most this many points are drawn, a random subsample seeded with ``seed`` (so the
        picture is the same every run).
    seed : int
    """
    import numpy as np
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from shapely.geometry import Polygon

    from orthobim.io import atomic_path
    from orthobim.schema import CLASS_NAMES, PointClass

    colours = {
        PointClass.CEILING: "#9ecae1",
        PointClass.FLOOR: "#d8b27a",
        PointClass.CLUTTER: "#2ca02c",
        PointClass.WALL: "#303030",
        PointClass.OUTLIER: "#e7298a",
        PointClass.UNLABELLED: "#bbbbbb",
    }
    n = len(points)
    if n > max_points:
        keep = np.sort(np.random.default_rng(seed).choice(n, size=max_points, replace=False))
        sample = points.iloc[keep]
    else:
        sample = points
    x, y, z = (sample[c].to_numpy() for c in ("x", "y", "z"))
    cls = sample["gt_class"].to_numpy()
    storey_of = sample["gt_storey"].to_numpy()
    storeys = reference["storeys"]
    walls = reference["walls"]
    wall_by_id = {w["id"]: w for w in walls}
    xy_all = np.array([p for w in walls for p in w["footprint"]] or [[0.0, 0.0]])
    (x0, y0), (x1, y1) = xy_all.min(axis=0) - 1.0, xy_all.max(axis=0) + 1.0
    panel_w = 8.0
    panel_h = panel_w * (y1 - y0) / max(x1 - x0, 1e-9) + 1.2
    fig = Figure(figsize=(panel_w * len(storeys), panel_h + 0.6), layout="constrained")
    axes = fig.subplots(1, len(storeys), squeeze=False)[0]
    for ax, st in zip(axes, storeys):
        k = st["id"]
        outlier_here = (cls == PointClass.OUTLIER) & (z >= st["elevation"]) & (z < st["elevation"] + st["height"])
        mine = (storey_of == k) | outlier_here
        for c in (PointClass.CEILING, PointClass.FLOOR, PointClass.CLUTTER, PointClass.WALL, PointClass.OUTLIER):
            sel = mine & (cls == c)
            if sel.any():
                ax.scatter(x[sel], y[sel], s=0.4, c=colours[c], linewidths=0, rasterized=True)
        for w in (w for w in walls if w["storey"] == k):
            (ax_, ay_), (bx_, by_) = w["start"], w["end"]
            ax.plot([ax_, bx_], [ay_, by_], color="#d62728", linewidth=1.4 if w["exterior"] else 0.9)
        for o in (o for o in reference["openings"] if o["storey"] == k):
            w = wall_by_id[o["wall"]]
            d = np.subtract(w["end"], w["start"])
            d = d / np.linalg.norm(d) * o["width"] / 2
            c0, c1 = np.asarray(o["centre"]) - d, np.asarray(o["centre"]) + d
            window = o.get("kind") == "window"  # thinner, so the reveal points around it show
            ax.plot([c0[0], c1[0]], [c0[1], c1[1]], color="#1f77b4" if window else "#ff7f0e",
                    linewidth=2.0 if window else 3.0, solid_capstyle="butt")
        stations = np.array([s for s in reference["stations"]
                             if st["elevation"] <= s[2] < st["elevation"] + st["height"]]).reshape(-1, 3)
        ax.plot(stations[:, 0], stations[:, 1], "k+", markersize=7, markeredgewidth=1.2, zorder=5)
        spaces = [s for s in reference["spaces"] if s["storey"] == k]
        for s in spaces:
            p = Polygon(s["polygon"]).representative_point()
            ax.annotate(f"{s['id']}" + (" (corridor)" if s["kind"] == "corridor" else ""), (p.x, p.y),
                        ha="center", va="center", fontsize=8,
                        bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.3", lw=0.6, alpha=0.75), zorder=4)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_title(f"storey {k}: {int(mine.sum()):,} of {int(((points['gt_storey'] == k)).sum()):,} points drawn, "
                     f"{len(spaces)} spaces")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    counts = points["gt_class"].value_counts()
    handles = [Line2D([], [], linestyle="", marker="o", markersize=6, color=colours[c],
                      label=f"{CLASS_NAMES[int(c)]} ({int(counts.get(int(c), 0)):,})")
               for c in (PointClass.CEILING, PointClass.FLOOR, PointClass.WALL, PointClass.CLUTTER, PointClass.OUTLIER)]
    handles += [Line2D([], [], color="#d62728", label="wall centre-line"),
                Line2D([], [], color="#ff7f0e", linewidth=3, label="door"),
                Line2D([], [], color="#1f77b4", linewidth=2, label="window"),
                Line2D([], [], linestyle="", marker="+", color="k", label="station")]
    ncols = len(handles) if len(storeys) > 1 else (len(handles) + 1) // 2
    fig.legend(handles=handles, loc="outside lower center", ncols=ncols, fontsize=8, frameon=False)
    fig.suptitle(f"simulated scan, ground truth: {n:,} points", fontsize=11)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")


def plot_plan(points, model, path, max_points: int = 400_000) -> None:
    """Top-down picture of the fitted model over the wall points, one panel per storey.

    Walls are drawn as their boxes (centre-line, thickness), shared walls dark and exterior
    walls red, over the scan's wall points in grey, with the spaces' ids at their centres: what
    a person checks first when a plan looks wrong.

    Parameters
    ----------
    points : DataFrame
        Columns x, y, class, storey (scan coordinates).
    model : dict
        The fitted model (walls with start, end, thickness, storey, exterior; spaces with
        polygon, id, storey).
    path : path-like
        The PNG to write.
    """
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.patches import Polygon as PolygonPatch
    from shapely.geometry import LineString

    from orthobim.io import atomic_path
    from orthobim.schema import PointClass

    storeys = sorted({int(w["storey"]) for w in model["walls"]} | {int(s["storey"]) for s in model["spaces"]})
    n = max(len(storeys), 1)
    fig, axes = plt.subplots(1, n, figsize=(8 * n, 7), squeeze=False)
    walls_pts = points[points["class"] == PointClass.WALL]
    stride = max(len(walls_pts) // max_points, 1)
    for ax, storey in zip(axes[0], storeys):
        part = walls_pts.iloc[::stride]
        part = part[part["storey"] == storey]
        ax.scatter(part["x"], part["y"], s=0.15, c="0.6", linewidths=0, rasterized=True)
        for s in (s for s in model["spaces"] if s["storey"] == storey):
            ring = np.asarray(s["polygon"])
            ax.add_patch(PolygonPatch(ring, closed=True, fc=(0.3, 0.6, 0.9, 0.08), ec="none"))
            c = ring.mean(axis=0)
            ax.annotate(str(s["id"]), c, ha="center", va="center", fontsize=8)
        n_walls = 0
        for w in (w for w in model["walls"] if w["storey"] == storey):
            boxed = LineString([w["start"], w["end"]]).buffer(w["thickness"] / 2, cap_style="flat")
            if boxed.is_empty:
                continue
            colour = (0.8, 0.1, 0.1, 0.55) if w["exterior"] else (0.1, 0.1, 0.1, 0.55)
            ax.add_patch(PolygonPatch(np.asarray(boxed.exterior.coords), closed=True, fc=colour, ec="none"))
            n_walls += 1
        ax.set_title(f"storey {storey}: {n_walls} walls, {sum(s['storey'] == storey for s in model['spaces'])} spaces")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.ticklabel_format(useOffset=False, style="plain")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
