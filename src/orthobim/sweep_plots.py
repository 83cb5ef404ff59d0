"""The sweep curves: each study's metrics against its parameter, the paper's values marked.

Kept apart from :mod:`orthobim.plots`, which most pipeline stages import: a picture of the
sweeps added there would make DVC rerun those stages for every dataset.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")


def plot_sweep(study, rows, path, dataset: str = "demo") -> None:
    """One panel per group of metrics (``study.panels``), the metric against the first axis.

    A second axis (the DBSCAN eps of the space-parsing study) draws one line per value. The
    committed run is ringed; the paper's reported values are red stars with their note.

    Parameters
    ----------
    study : orthobim.sweeps.Study
    rows : list of dict
        :func:`orthobim.sweeps.collect`'s rows.
    path : path-like
        The PNG to write.
    """
    import matplotlib.pyplot as plt

    from orthobim.io import atomic_path

    metrics = {m.name: m for m in study.metrics}
    panels = study.panels or tuple((m.name,) for m in study.metrics)
    x_axis = study.axes[0]
    series_axis = study.axes[1] if len(study.axes) > 1 else None
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.4), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        for name in panel:
            groups = sorted({r[series_axis.param] for r in rows}) if series_axis else [None]
            for g in groups:
                part = [r for r in rows if series_axis is None or r[series_axis.param] == g]
                part = sorted((r for r in part if r.get(name) is not None), key=lambda r: r[x_axis.param])
                if not part:
                    continue
                label = metrics[name].label.format(dataset=dataset)
                if series_axis:
                    label = f"{label}, {series_axis.label} {g:g}" if len(panel) > 1 else f"{series_axis.label} {g:g}"
                xs = [r[x_axis.param] for r in part]
                ys = [r[name] for r in part]
                ax.plot(xs, ys, marker="o", markersize=4, label=label)
                base = [r for r in part if r["experiment"] == "(commit)"]
                for r in base:
                    ax.plot([r[x_axis.param]], [r[name]], marker="o", markersize=11, mfc="none", mec="black", lw=0)
        for pv in study.paper:
            if pv.metric in panel:
                ax.plot([pv.at[0]], [pv.value], marker="*", markersize=14, color="red", lw=0)
                ax.annotate(pv.note, (pv.at[0], pv.value), textcoords="offset points", xytext=(6, -12),
                            fontsize=7.5, color="red")
        ax.set_xlabel(x_axis.label)
        if len(panel) == 1:
            ax.set_ylabel(metrics[panel[0]].label.format(dataset=dataset))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7.5, loc="best")
    n = len({tuple(r[a.param] for a in study.axes) for r in rows})
    fig.suptitle(f"{study.figure} ({dataset if '{dataset}' in study.target else 'training buildings'}; "
                 f"{n} of {len(study.points())} points run; ringed: params.yaml's value)", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
