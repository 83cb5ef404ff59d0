"""One self-contained HTML page per dataset: what went in, what came out, and how good it is.

The page a user shares: the scan's counts and storeys, the time per stage, the classification
scores and confusion matrix, the spaces and their adjacency graph, the floor plan, the model
picture, the wall accuracy at each matching buffer with the [32] baseline beside it, and the
sensitivity sweeps where they were run. Every picture is embedded (base64 PNG), nothing is
loaded from the network, and the layout reflows to a phone's width (tables scroll sideways
within their own box).

The page is built from the files the pipeline already writes for dataset NAME, in its metrics
folder (``metrics/NAME/``) and its data folder (``data/NAME/``): :data:`METRICS_FILES` and
:data:`DATA_FILES` name them. A file that is missing is said so on the page, not an error, so a
report of a half-built dataset shows what there is. Three inputs are optional: the baseline's
scores (``baseline_scores.json``, in the format of the evaluation's ``model.json``), a folder of sweep
results (PNG and CSV files), and the folder of stage times
(:data:`orthobim.pipeline.TIMES_DIR`). The same inputs give the same bytes; only the times
change from run to run, which is why the ``report`` stage passes none.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from orthobim.evaluate.headline import WALL_ERRORS
from orthobim.settings import Settings

#: The files of ``metrics/NAME/`` the page reads (the ``report`` stage's deps in dvc.yaml).
METRICS_FILES = (
    "headline.json",
    "ingest.json",
    "subsample.json",
    "remove_noise.json",
    "classification.json",
    "parse_spaces.json",
    "spaces.json",
    "fit_model.json",
    "model.json",
    "detect_openings.json",
    "openings.json",
)
#: The files of ``data/NAME/`` the page reads.
DATA_FILES = ("storeys.json", "adjacency.json", "confusion.png", "spaces.png", "plan.png", "model_3d.png",
              "openings.png")
#: Rows of a sweep's CSV shown under its curve; a longer table says how many it left out.
MAX_CSV_ROWS = 60


@dataclass(frozen=True)
class Report(Settings):
    """Settings of the ``report`` stage: none (params group ``report: {}``).

    The page shows what the other stages wrote; nothing in it is tuned.
    """

    GROUP = "report"


@dataclass(frozen=True)
class ReportInputs:
    """Where one dataset's report reads from.

    Parameters
    ----------
    name : str
        The dataset.
    metrics : path
        Its metrics folder (``metrics/NAME``).
    data : path
        Its data folder (``data/NAME``).
    baseline : path or None
        The [32] baseline's scores (JSON like the evaluation's ``model.json``); None: not run.
    sweeps : path or None
        A folder of sweep results: every ``*.png`` is shown, with the ``*.csv`` of the same
        stem under it as a table (a CSV alone is shown as a table).
    times : path or None
        The folder of stage times (``logs/times``): its ``*@NAME.json`` and
        ``train_classifier.json`` files.
    """

    name: str
    metrics: Path
    data: Path
    baseline: Path | None = None
    sweeps: Path | None = None
    times: Path | None = None

    @classmethod
    def for_dataset(cls, name: str, root: str | os.PathLike = ".", **optional) -> "ReportInputs":
        """The pipeline's own layout under project folder ``root`` (see the README's table)."""
        root = Path(root)
        return cls(name=name, metrics=root / "metrics" / name, data=root / "data" / name, **optional)


# --- reading ---------------------------------------------------------------------------------


def _json(path: Path | None) -> Any:
    """The JSON at ``path``, or None if there is none (a stage not run yet)."""
    if path is None or not path.is_file():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def _png(path: Path) -> str | None:
    if not path.is_file():
        return None
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def read_times(folder: Path | None, name: str) -> dict[str, float]:
    """Seconds per stage of dataset ``name`` from :data:`orthobim.pipeline.TIMES_DIR`, in pipeline order."""
    if folder is None or not Path(folder).is_dir():
        return {}
    times = {}
    for path in sorted(Path(folder).glob("*.json")):
        stage, _, item = path.stem.partition("@")
        if item == name or (not item and stage == "train_classifier"):
            times[stage] = float(json.loads(path.read_text(encoding="utf-8"))["seconds"])
    order = {stage: i for i, stage in enumerate(PIPELINE_ORDER)}
    return dict(sorted(times.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))


PIPELINE_ORDER = (
    "synthesize", "ingest", "subsample", "remove_noise", "separate_levels", "compute_features",
    "train_classifier", "classify_points", "parse_spaces", "extract_footprints", "place_floorplan",
    "fit_model", "detect_openings", "export_ifc", "evaluate", "report",
)


# --- building blocks -------------------------------------------------------------------------


def esc(value: Any) -> str:
    """Text for HTML, quotes included."""
    return html.escape(str(value), quote=True)


def fmt(value: Any, digits: int = 3) -> str:
    """A number for a table: integers with thousands separators, floats to ``digits`` decimals; None is n/a."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return esc(value)


def cm(value: float | None) -> str:
    """Metres as centimetres, one decimal; None is n/a."""
    return "n/a" if value is None else f"{100 * value:.1f} cm"


def metres(value: float | None) -> str:
    """Metres to two decimals, with no "-0.00" for a floor a hair below zero.

    >>> metres(-0.0001), metres(2.9214), metres(None)
    ('0.00 m', '2.92 m', 'n/a')
    """
    return "n/a" if value is None else f"{round(value, 2) + 0.0:.2f} m"


def table(header: Sequence[str], rows: Sequence[Sequence[str]], caption: str = "") -> str:
    """A table in a box that scrolls sideways on a narrow screen. Cells are HTML already."""
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    cap = f'<p class="caption">{esc(caption)}</p>' if caption else ""
    return f'{cap}<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


def figure(src: str | None, alt: str, missing: str) -> str:
    if src is None:
        return f'<p class="missing">{esc(missing)}</p>'
    return f'<figure><img src="{src}" alt="{esc(alt)}"><figcaption>{esc(alt)}</figcaption></figure>'


def missing(text: str) -> str:
    return f'<p class="missing">{esc(text)}</p>'


# --- sections --------------------------------------------------------------------------------


def _section_summary(m: Mapping[str, Any]) -> str:
    h = m.get("headline")
    if h is None:
        return missing("no headline.json: run the evaluate stage (dvc repro evaluate@NAME)")
    cards = [
        ("points in", fmt(h.get("points_in"))),
        ("storeys", fmt(h.get("storeys"))),
        ("spaces", fmt(h.get("spaces")) + ("" if h.get("spaces_reference") is None else f" of {fmt(h['spaces_reference'])}")),
        ("walls", fmt(h.get("walls"))),
        ("overall accuracy", fmt(h.get("overall_accuracy"))),
        ("clutter F1", fmt(h.get("clutter_f1"))),
        ("Rand Index", fmt(h.get("rand_index"), 4)),
    ]
    cards += [(k.replace("wall_matching_", "walls at ").replace("_", "."), fmt(v)) for k, v in h.items()
              if k.startswith("wall_matching_")]
    return '<div class="cards">' + "".join(
        f'<div class="card"><span class="value">{v}</span><span class="label">{esc(k)}</span></div>' for k, v in cards
    ) + "</div>"


def _section_input(m: Mapping[str, Any], storeys: Any, times: Mapping[str, float], times_given: bool) -> str:
    parts = []
    ingest, sub, noise = m.get("ingest"), m.get("subsample"), m.get("remove_noise")
    rows = []
    if ingest:
        rows.append(["read from the scan", fmt(ingest.get("n_points")), esc(", ".join(ingest.get("files", [])))])
    if sub:
        rows.append([f"after grid subsampling ({fmt(sub.get('cell'), 2)} m)", fmt(sub.get("n_out")), ""])
    if noise:
        rows.append([f"after noise removal ({fmt(noise.get('n_dropped'))} dropped)", fmt(noise.get("n_out")), ""])
    parts.append(table(["points", "count", "files"], rows) if rows else missing("no ingest metrics yet"))
    if storeys:
        srows = [[fmt(s["id"]), metres(s["floor"]), metres(s["ceiling"]), fmt(s.get("n_points"))]
                 for s in storeys.get("storeys", [])]
        parts.append(table(["storey", "floor", "ceiling", "points"], srows, "storeys (separate_levels)"))
    else:
        parts.append(missing("no storey table yet (separate_levels)"))
    if times:
        trows = [[esc(stage), f"{seconds:.1f} s"] for stage, seconds in times.items()]
        trows.append(["<b>total</b>", f"<b>{sum(times.values()):.1f} s</b>"])
        parts.append(table(["stage", "time"], trows, "time per stage, last dvc run in this workspace"))
    elif times_given:
        parts.append(missing("no stage times logged for this dataset: they are logged when dvc repro runs a stage"))
    else:
        parts.append(missing("times not shown: they change run to run, so the cached page leaves them out; "
                             "`orthobim report NAME` adds those of the last dvc repro"))
    return "".join(parts)


def _section_classification(m: Mapping[str, Any], confusion_png: str | None) -> str:
    c = m.get("classification")
    if c is None:
        return missing("no classification.json yet (evaluate)")
    parts = []
    if c.get("warning"):
        parts.append(f'<p class="warning">{esc(c["warning"])}</p>')
    if not c.get("has_ground_truth"):
        parts.append(missing("no ground truth in this scan: the classification is not scored"))
        return "".join(parts)
    scored = c if c.get("scored") == "four_classes" else c.get("structure_vs_clutter", {})
    accuracy = scored.get("overall_accuracy", scored.get("accuracy"))
    parts.append(f"<p>{fmt(scored.get('n_scored'))} points scored; overall accuracy <b>{fmt(accuracy)}</b>"
                 + (f", macro F1 {fmt(scored['macro_f1'])}" if "macro_f1" in scored else "") + ".</p>")
    rows = [[esc(k), fmt(v.get("precision")), fmt(v.get("recall")), fmt(v.get("f1")), fmt(v.get("support"))]
            for k, v in scored.get("per_class", {}).items()]
    parts.append(table(["class", "precision", "recall", "F1", "support"], rows))
    conf = scored.get("confusion")
    if conf:
        classes = conf["classes"]
        crows = [[f"<b>{esc(t)}</b>"] + [fmt(int(x)) for x in row] for t, row in zip(classes, conf["matrix"])]
        parts.append(table(["true \\ predicted", *classes], crows, "confusion matrix (rows true, columns predicted)"))
    parts.append(figure(confusion_png, "confusion matrix", "no confusion.png"))
    return "".join(parts)


def _section_spaces(m: Mapping[str, Any], adjacency: Any, spaces_png: str | None) -> str:
    s, parse = m.get("spaces"), m.get("parse_spaces")
    parts = []
    if s is None:
        parts.append(missing("no spaces.json yet (evaluate)"))
    else:
        line = f"{fmt(s.get('n_spaces'))} spaces"
        if s.get("has_ground_truth"):
            line += (f" (reference {fmt(s.get('n_spaces_truth'))}); Rand Index <b>{fmt(s.get('rand_index'), 4)}</b>, "
                     f"adjusted {fmt(s.get('adjusted_rand_index'), 4)}")
        parts.append(f"<p>{line}.</p>")
    storeys = sorted(set((parse or {}).get("storeys", {})) | set((s or {}).get("storeys", {})), key=int)
    if storeys:
        rows = []
        for k in storeys:
            p, t = (parse or {}).get("storeys", {}).get(k, {}), (s or {}).get("storeys", {}).get(k, {})
            rows.append([esc(k), fmt(p.get("n_spaces", t.get("n_spaces"))), fmt(t.get("n_spaces_truth")),
                         fmt(t.get("rand_index"), 4), esc(p.get("space_source", "n/a")), fmt(p.get("ceiling_cover"))])
        parts.append(table(["storey", "spaces", "reference", "Rand Index", "found from", "ceiling cover"], rows))
    if adjacency:
        nodes = sorted(adjacency.get("nodes", []), key=lambda n: (n.get("storey", 0), n["id"]))
        edges = adjacency.get("edges", [])
        neighbours: dict[Any, list] = {n["id"]: [] for n in nodes}
        for e in edges:
            neighbours.setdefault(e["source"], []).append(e["target"])
            neighbours.setdefault(e["target"], []).append(e["source"])
        nrows = [[esc(n["id"]), esc(n.get("storey", "")), f"{n['area']:.1f} m²" if "area" in n else "n/a",
                  fmt(n.get("n_points")), esc(", ".join(str(k) for k in sorted(neighbours[n["id"]])) or "none")]
                 for n in nodes]
        parts.append(table(["space", "storey", "area", "points", "adjacent to"], nrows,
                           f"the adjacency graph: {len(nodes)} spaces, {len(edges)} adjacencies"))
    else:
        parts.append(missing("no adjacency.json yet (parse_spaces)"))
    parts.append(figure(spaces_png, "spaces and their adjacency graph, per storey", "no spaces.png"))
    return "".join(parts)


def _section_plan(m: Mapping[str, Any], plan_png: str | None) -> str:
    model = m.get("model") or {}
    parts = []
    sp = model.get("spaces")
    if sp:
        parts.append(f"<p>{fmt(sp.get('n_spaces'))} spaces against {fmt(sp.get('n_spaces_reference'))} reference rooms: "
                     f"rooms found {fmt(sp.get('rooms_found'))}, mean IoU {fmt(sp.get('mean_iou'))}, "
                     f"footprint IoU {fmt(sp.get('footprint_iou'))}.</p>")
    parts.append(figure(plan_png, "floor plan: fitted walls over the wall points", "no plan.png"))
    return "".join(parts)


def _section_model(m: Mapping[str, Any], model_png: str | None) -> str:
    fit, model = m.get("fit_model") or {}, m.get("model") or {}
    parts = []
    if model:
        parts.append(f"<p>{fmt(model.get('n_walls'))} walls, {fmt(model.get('n_spaces'))} spaces.</p>")
    sources = fit.get("thickness_sources")
    if sources:
        parts.append(table(["wall thickness from", "walls"], [[esc(k), fmt(v)] for k, v in sorted(sources.items())]))
    faces = model.get("exterior_faces")
    if faces:
        parts.append(f"<p>Exterior walls' interior faces: {fmt(faces.get('n_matched'))} of {fmt(faces.get('n_reference'))} "
                     f"matched, {fmt(faces.get('within'))} within {cm(faces.get('tolerance'))}, "
                     f"mean error {cm(faces.get('mean_error'))}.</p>")
    parts.append(figure(model_png, "the IFC model in 3D", "no model_3d.png"))
    return "".join(parts)


def _section_openings(m: Mapping[str, Any], openings_png: str | None) -> str:
    found, scores = m.get("detect_openings") or {}, m.get("openings") or {}
    parts = []
    if found:
        rows = [[esc(s), fmt(c.get("doors")), fmt(c.get("windows"))] for s, c in sorted((found.get("storeys") or {}).items())]
        parts.append(f"<p>{fmt(found.get('n_doors'))} doors and {fmt(found.get('n_windows'))} windows found.</p>")
        if rows:
            parts.append(table(["storey", "doors", "windows"], rows))
    if scores.get("has_reference"):
        rows = []
        for kind in ("door", "window"):
            k = scores.get(kind) or {}
            rows.append([kind, f"{fmt(k.get('n_matched'))} of {fmt(k.get('n_reference'))}", fmt(k.get("precision")),
                         fmt(k.get("recall")), fmt(k.get("f1")), cm(k.get("width")), cm(k.get("sill")), cm(k.get("head"))])
        parts.append(table(["kind", "matched", "precision", "recall", "F1", "width error", "sill error", "head error"],
                           rows, "against the reference: within 10 cm of centre and width, one to one"))
    parts.append(figure(openings_png, "doors (orange) and windows (blue): each storey's plan, then the walls' "
                        "elevations, their points seen square-on (dark: inside the wall)", "no openings.png"))
    return "".join(parts)


def _section_walls(m: Mapping[str, Any], baseline: Any, baseline_given: bool) -> str:
    ours = m.get("model")
    if ours is None:
        return missing("no model.json yet (evaluate)")
    if not ours.get("has_reference"):
        return missing("no reference model for this scan: the walls are not scored")
    theirs = {round(r["buffer"], 6): r for r in (baseline or {}).get("walls", [])}
    rows = []
    for r in ours.get("walls", []):
        b = theirs.get(round(r["buffer"], 6))
        rows.append([f"<b>{cm(r['buffer'])}</b> ours", f"{fmt(r['matching'])} ({r['n_matched']}/{r['n_reference']})",
                     *(cm(r.get(key)) for key in WALL_ERRORS)])
        if b is None:
            rows.append([f"{cm(r['buffer'])} [32]", "not run", *("" for _ in WALL_ERRORS)])
        else:
            rows.append([f"{cm(r['buffer'])} [32]", f"{fmt(b['matching'])} ({b['n_matched']}/{b['n_reference']})",
                         *(cm(b.get(key)) for key in WALL_ERRORS)])
    if baseline is not None:
        note = ""
    elif baseline_given:
        note = "baseline [32]: not run (its scores file is missing)"
    else:
        note = "baseline [32]: not run"
    return ("<p>Walls matched within each buffer of the reference centre-lines (matched of reference), and the "
            "mean errors of those matched, ours beside the baseline [32] (the paper's Tables 9-12).</p>"
            + table(["buffer", "matching", *WALL_ERRORS], rows) + (missing(note) if note else ""))


def _section_sweeps(folder: Path | None) -> str:
    if folder is None or not Path(folder).is_dir():
        return missing("no sweeps run: see the README's Sweeps")
    folder = Path(folder)
    pngs = {p.stem: p for p in sorted(folder.glob("*.png"))}
    csvs = {p.stem: p for p in sorted(folder.glob("*.csv"))}
    if not pngs and not csvs:
        return missing(f"no sweep results in {folder}")
    parts = []
    for stem in sorted(set(pngs) | set(csvs)):
        parts.append(f"<h3>{esc(stem)}</h3>")
        if stem in pngs:
            parts.append(figure(_png(pngs[stem]), stem, ""))
        if stem in csvs:
            parts.append(_csv_table(csvs[stem]))
    return "".join(parts)


def _csv_table(path: Path) -> str:
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    if not rows:
        return missing(f"{path.name} is empty")
    header, body = rows[0], rows[1:]
    shown = [[esc(c) for c in row] for row in body[:MAX_CSV_ROWS]]
    caption = path.name + (f" (first {MAX_CSV_ROWS} of {len(body)} rows)" if len(body) > MAX_CSV_ROWS else "")
    return table(header, shown, caption)


# --- the page --------------------------------------------------------------------------------

STYLE = """
*{box-sizing:border-box}
body{font:16px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1a1a1a;background:#fafafa}
main{max-width:1100px;margin:0 auto;padding:12px 16px 40px}
h1{font-size:1.6em;margin:.4em 0}
h2{font-size:1.25em;margin:1.6em 0 .5em;border-bottom:2px solid #ddd;padding-bottom:.2em}
h3{font-size:1.05em}
nav{display:flex;flex-wrap:wrap;gap:.2em .9em;font-size:.9em;margin:.6em 0}
nav a{white-space:nowrap}
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch;margin:.6em 0;max-width:100%}
table{border-collapse:collapse;font-size:.9em;background:#fff}
.caption{font-size:.9em;color:#555;margin:.8em 0 -.3em}
th,td{border:1px solid #ddd;padding:4px 8px;text-align:right;white-space:nowrap}
th:first-child,td:first-child{text-align:left}
th{background:#f0f0f0}
figure{margin:.8em 0}
img{max-width:100%;height:auto;display:block;border:1px solid #ddd;background:#fff}
figcaption{font-size:.85em;color:#555}
.cards{display:flex;flex-wrap:wrap;gap:8px;margin:.6em 0}
.card{flex:1 1 130px;background:#fff;border:1px solid #ddd;border-radius:6px;padding:8px 10px}
.card .value{display:block;font-size:1.3em;font-weight:600}
.card .label{font-size:.8em;color:#555}
.missing{color:#777;font-style:italic}
.warning{color:#8a4b00;background:#fff4e0;padding:6px 10px;border-radius:4px}
@media (max-width:600px){body{font-size:15px}main{padding:8px 10px 30px}}
"""

SECTIONS = (
    ("input", "What went in"),
    ("classification", "Classification"),
    ("spaces", "Spaces"),
    ("plan", "Floor plan"),
    ("model", "Model"),
    ("openings", "Doors and windows"),
    ("walls", "Wall accuracy"),
    ("sweeps", "Sweeps"),
)


def render_report(inputs: ReportInputs) -> str:
    """The report page of one dataset, as HTML text (self-contained: no external loads).

    Parameters
    ----------
    inputs : ReportInputs
        Where to read from; missing files are said so on the page.

    Returns
    -------
    str
        The page. The same files give the same text.
    """
    m = {Path(f).stem: _json(Path(inputs.metrics) / f) for f in METRICS_FILES}
    baseline_path = None if inputs.baseline is None else Path(inputs.baseline)
    d = Path(inputs.data)
    times = read_times(inputs.times, inputs.name)
    baseline = _json(baseline_path)
    body = {
        "input": _section_input(m, _json(d / "storeys.json"), times, inputs.times is not None),
        "classification": _section_classification(m, _png(d / "confusion.png")),
        "spaces": _section_spaces(m, _json(d / "adjacency.json"), _png(d / "spaces.png")),
        "plan": _section_plan(m, _png(d / "plan.png")),
        "model": _section_model(m, _png(d / "model_3d.png")),
        "openings": _section_openings(m, _png(d / "openings.png")),
        "walls": _section_walls(m, baseline, inputs.baseline is not None),
        "sweeps": _section_sweeps(inputs.sweeps),
    }
    nav = "".join(f'<a href="#{key}">{esc(title)}</a>' for key, title in SECTIONS)
    sections = "".join(f'<section id="{key}"><h2>{esc(title)}</h2>{body[key]}</section>' for key, title in SECTIONS)
    name = esc(inputs.name)
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>orthobim: {name}</title><style>{STYLE}</style></head>"
        f"<body><main><h1>orthobim report: {name}</h1>{_section_summary(m)}<nav>{nav}</nav>{sections}"
        "<p class=\"missing\">Made by <code>orthobim report</code> from the pipeline's metrics and pictures.</p>"
        "</main></body></html>\n"
    )


def write_report(path: str | os.PathLike, inputs: ReportInputs) -> Path:
    """Render ``inputs`` and write the page to ``path`` atomically; returns the path."""
    from orthobim.io import write_text

    write_text(path, render_report(inputs))
    return Path(path)
