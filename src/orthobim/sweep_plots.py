"""The sweep curves: each study's metrics against its parameter, the paper's values marked.

Kept apart from :mod:`orthobim.plots`, which most pipeline stages import: a picture of the
sweeps added there would make DVC rerun those stages for every dataset.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")


def plot_sweep(study, rows, path, dataset: str = "demo") -> None:
    """One panel per group of metrics (``study.panels``) and swept parameter.

    Each panel draws its metrics against one parameter, one line per value of the other (a
    two-parameter study gets each group twice, once against each). A metric with one value
    in every row (the true number of spaces) is a dashed line. The committed run is ringed;
    the paper's reported values are red stars with their note.

    Parameters
    ----------
    study : orthobim.sweeps.Study
    rows : list of dict
        :func:`orthobim.sweeps.collect`'s rows.
    path : path-like
        The PNG to write.
    dataset : str
        Named in the labels of per-dataset metrics.
    """
    import matplotlib.pyplot as plt

    from orthobim.io import atomic_path

    metrics = {m.name: m for m in study.metrics}
    groups = study.panels or tuple((m.name,) for m in study.metrics)
    panels = [(group, i) for group in groups for i in range(len(study.axes))]
    fig, axes = plt.subplots(1, len(panels), figsize=(max(5.6 * len(panels), 9.0), 4.6), squeeze=False)
    for ax, (group, i) in zip(axes[0], panels):
        x_axis = study.axes[i]
        other = study.axes[1 - i] if len(study.axes) == 2 else None
        for name in group:
            label = metrics[name].label.format(dataset=dataset)
            known = [r for r in rows if r.get(name) is not None]
            if known and len({r[name] for r in known}) == 1 and len(known) > 1:
                ax.axhline(known[0][name], color="grey", linestyle="--", linewidth=1, label=label)
                continue
            series = sorted({r[other.param] for r in known}) if other else [None]
            for g in series:
                part = sorted((r for r in known if other is None or r[other.param] == g), key=lambda r: r[x_axis.param])
                if not part:
                    continue
                text = label if other is None else (f"{other.label} {g:g}" if len(group) == 1 else f"{label}, {other.label} {g:g}")
                ax.plot([r[x_axis.param] for r in part], [r[name] for r in part], marker="o", markersize=4, label=text)
                for r in part:
                    if r["experiment"] == "(commit)":
                        ax.plot([r[x_axis.param]], [r[name]], marker="o", markersize=11, mfc="none", mec="black", lw=0)
        for pv in study.paper:
            if pv.metric in group:
                ax.plot([pv.at[i]], [pv.value], marker="*", markersize=14, color="red", lw=0)
                ax.annotate(pv.note, (pv.at[i], pv.value), textcoords="offset points", xytext=(6, -12),
                            fontsize=7.5, color="red")
        ax.set_xlabel(x_axis.label)
        if len(group) == 1:
            ax.set_ylabel(metrics[group[0]].label.format(dataset=dataset))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7.5, loc="best")
    n = len({tuple(r[a.param] for a in study.axes) for r in rows})
    scored = dataset if "{dataset}" in study.target else "training buildings' held-out part"
    fig.suptitle(f"{study.figure}\n({scored}; {n} of {len(study.points())} points run; ringed: params.yaml's value)",
                 fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
