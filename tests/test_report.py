"""The report page: self-contained (nothing from the network), pictures embedded, names escaped.

A tiny dataset in tmp_path: the demo building's committed metrics, a hand-written storey
table and adjacency graph, and four small PNGs with known bytes.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
from pathlib import Path

import pytest
import yaml

from orthobim.cli import main as cli
from orthobim.evaluate.headline import headline
from orthobim.pipeline import TIMES_DIR, log_stage_time
from orthobim.report import DATA_FILES, METRICS_FILES, ReportInputs, render_report

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "metrics" / "demo"
PICTURES = ("confusion.png", "spaces.png", "plan.png", "model_3d.png", "openings.png")
# the smallest valid PNG: 1 x 1 pixel; each picture gets its own last byte of text chunk
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="
)
EXTERNAL = re.compile(r"""(?:src|href|action|poster)\s*=\s*["']?\s*(?:https?:)?//|url\(\s*["']?(?:https?:)?//|@import""", re.I)


def _project(tmp_path: Path, name: str = "demo", truth: bool = True) -> Path:
    """metrics/NAME and data/NAME as the pipeline leaves them."""
    metrics, data = tmp_path / "metrics" / name, tmp_path / "data" / name
    metrics.mkdir(parents=True)
    data.mkdir(parents=True)
    for f in ("ingest", "subsample", "remove_noise", "classification", "parse_spaces", "spaces", "fit_model", "model",
              "detect_openings", "openings"):
        shutil.copy(DEMO / f"{f}.json", metrics / f"{f}.json")
    storeys = {"storeys": [{"id": 0, "floor": -0.0001, "ceiling": 2.92, "n_points": 600},
                           {"id": 1, "floor": 3.63, "ceiling": 6.46, "n_points": 500}]}
    (data / "storeys.json").write_text(json.dumps(storeys))
    graph = {"directed": False, "multigraph": False, "graph": {},
             "nodes": [{"id": 0, "storey": 0, "area": 20.0, "n_points": 100}, {"id": 1, "storey": 0, "area": 10.5, "n_points": 50},
                       {"id": 2, "storey": 1, "area": 30.0, "n_points": 70}],
             "edges": [{"source": 0, "target": 1, "wall_points": 321}]}
    (data / "adjacency.json").write_text(json.dumps(graph))
    for i, picture in enumerate(PICTURES):
        (data / picture).write_bytes(PNG + bytes([i]))  # trailing bytes after IEND: still shown, and told apart
    if not truth:
        for f in ("classification", "spaces", "model"):
            body = json.loads((metrics / f"{f}.json").read_text())
            keep = {"classification": ("trained_on",), "spaces": ("n_spaces",), "model": ("n_walls", "n_spaces")}[f]
            body = {k: body[k] for k in keep} | {"has_ground_truth": False, "has_reference": False}
            (metrics / f"{f}.json").write_text(json.dumps(body))
    files = {f: json.loads((metrics / f"{f}.json").read_text()) for f in ("ingest", "classification", "spaces", "model")}
    (metrics / "headline.json").write_text(json.dumps(headline(storeys=storeys, buffers=(0.05, 0.1, 0.2), **files)))
    return tmp_path


def _page(root, name="demo", **optional):
    return render_report(ReportInputs.for_dataset(name, root, **optional))


def test_the_page_loads_nothing_from_the_network_and_reads_on_a_phone(tmp_path):
    page = _page(_project(tmp_path))
    assert page.startswith("<!DOCTYPE html>")
    assert not EXTERNAL.search(page), EXTERNAL.search(page).group(0)
    assert "<script" not in page and "<link" not in page
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    assert "overflow-x:auto" in page and page.count('<div class="scroll">') >= 6  # every table scrolls in its box


def test_every_picture_is_embedded_with_its_own_bytes(tmp_path):
    page = _page(_project(tmp_path))
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert [base64.b64decode(e) for e in embedded] == [PNG + bytes([i]) for i in range(len(PICTURES))]


def test_the_page_shows_the_scores_it_was_given(tmp_path):
    page = _page(_project(tmp_path))
    assert "4,899,233" in page  # points read
    assert "22 of 22" in page  # spaces against the reference
    assert "0.985" in page and "0.9985" in page  # overall accuracy, Rand Index
    assert "<td>0.00 m</td>" in page and "-0.00" not in page  # a floor a hair below zero
    assert "<td>1</td><td>0</td><td>10.5 m²</td><td>50</td><td>0</td>" in page  # space 1, adjacent to 0
    assert "<td>2</td><td>1</td><td>30.0 m²</td><td>70</td><td>none</td>" in page
    walls = json.loads((DEMO / "model.json").read_text())["walls"]
    shown = f"{walls[0]['matching']:.3f} ({walls[0]['n_matched']}/{walls[0]['n_reference']})"
    assert shown in page and f"{100 * walls[0]['displacement']:.1f} cm" in page  # walls at each buffer, displacement
    openings = json.loads((DEMO / "openings.json").read_text())
    window = openings["window"]
    assert f"<p>{openings['n_doors']} doors and {openings['n_windows']} windows found.</p>" in page
    assert (f"<td>window</td><td>{window['n_matched']} of {window['n_reference']}</td>"
            f"<td>{window['precision']:.3f}</td><td>{window['recall']:.3f}</td><td>{window['f1']:.3f}</td>"
            f"<td>{100 * window['width']:.1f} cm</td>") in page


def test_names_and_sweep_cells_are_escaped(tmp_path):
    name = '<img src=x onerror="alert(1)">&'
    root = _project(tmp_path, name=name)
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    (sweeps / "depth.csv").write_text('max_depth,note\n6,"<script>alert(2)</script>"\n')
    page = _page(root, name, sweeps=sweeps)
    assert name not in page and "<script>" not in page
    assert html_escaped(name) in page
    assert "&lt;script&gt;alert(2)&lt;/script&gt;" in page


def html_escaped(text):
    import html

    return html.escape(text, quote=True)


def test_the_baseline_stands_beside_ours_or_says_not_run(tmp_path):
    root = _project(tmp_path)
    page = _page(root)
    assert page.count("not run") == 4  # one row per buffer, and the note
    baseline = json.loads((DEMO / "model.json").read_text())
    for row in baseline["walls"]:
        row.update(matching=0.5, n_matched=15, displacement=0.0456)
    (root / "baseline.json").write_text(json.dumps(baseline))
    page = _page(root, baseline=root / "baseline.json")
    assert page.count("0.500 (15/30)") == 3 and "4.6 cm" in page and "not run" not in page
    page = _page(root, baseline=root / "no_such.json")
    assert "its scores file is missing" in page


def test_sweep_curves_and_tables_are_shown_where_they_exist(tmp_path):
    root = _project(tmp_path)
    assert "no sweeps run" in _page(root)
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    assert "no sweep results in" in _page(root, sweeps=sweeps)
    (sweeps / "depth.png").write_bytes(PNG + b"depth")
    (sweeps / "depth.csv").write_text("max_depth,overall_accuracy\n" + "".join(f"{d},0.{d:02d}\n" for d in range(1, 71)))
    page = _page(root, sweeps=sweeps)
    assert base64.b64encode(PNG + b"depth").decode() in page
    assert "<td>6</td><td>0.06</td>" in page and "<td>61</td>" not in page  # the first 60 rows
    assert "first 60 of 70 rows" in page


def test_a_scan_without_ground_truth_says_what_is_not_scored(tmp_path):
    page = _page(_project(tmp_path, truth=False))
    assert "no ground truth in this scan" in page and "walls are not scored" in page
    assert "22 spaces" in page and "70 walls" in page


def test_a_half_built_dataset_gets_a_page_that_says_what_is_missing(tmp_path):
    (tmp_path / "metrics" / "new").mkdir(parents=True)
    page = _page(tmp_path, "new")
    assert "no headline.json" in page and "no spaces.png" in page and "no storey table yet" in page


def test_the_same_inputs_give_the_same_page_and_times_only_when_asked(tmp_path):
    root = _project(tmp_path)
    assert _page(root) == _page(root)
    assert "times not shown" in _page(root)
    times = root / TIMES_DIR
    log_stage_time(12.345, {"DVC_STAGE": "pipelines/demo/dvc.yaml:fit_model", "DVC_ROOT": str(root)})
    log_stage_time(3.0, {"DVC_STAGE": "pipelines/demo/dvc.yaml:ingest", "DVC_ROOT": str(root)})
    log_stage_time(99.0, {"DVC_STAGE": "pipelines/other/dvc.yaml:ingest", "DVC_ROOT": str(root)})
    page = _page(root, times=times)
    assert re.search(r"<td>ingest</td><td>3.0 s</td>.*<td>fit_model</td><td>12.3 s</td>.*15.3 s", page)
    assert "99.0 s" not in page


def test_a_stage_logs_its_time_only_when_dvc_runs_it(tmp_path):
    assert log_stage_time(1.0, {}) is None
    assert log_stage_time(1.0, {"DVC_STAGE": "ingest@demo"}) is None
    path = log_stage_time(1.5, {"DVC_STAGE": "pipelines/demo/dvc.yaml:ingest", "DVC_ROOT": str(tmp_path)})
    assert path == tmp_path / TIMES_DIR / "ingest@demo.json"  # a dataset's stage, by its folder
    assert json.loads(path.read_text())["seconds"] == 1.5
    path = log_stage_time(0.5, {"DVC_STAGE": "report@demo", "DVC_ROOT": str(tmp_path)})
    assert path == tmp_path / TIMES_DIR / "report@demo.json"


def test_the_cli_writes_the_page_with_the_projects_baseline_and_sweeps(tmp_path, capsys):
    root = _project(tmp_path)
    shutil.copy(DEMO / "model.json", root / "metrics" / "demo" / "baseline_scores.json")
    (root / "metrics" / "sweeps").mkdir()
    (root / "metrics" / "sweeps" / "grid.png").write_bytes(PNG + b"grid")
    assert cli(["report", "demo", "--project", str(root)]) == 0
    page = (root / "reports" / "demo.html").read_text()
    assert "not run" not in page and base64.b64encode(PNG + b"grid").decode() in page
    assert "wrote" in capsys.readouterr().out
    assert cli(["report", "nope", "--project", str(root)]) == 2


def test_the_report_stage_depends_on_every_file_the_page_reads():
    dvc = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    body = dvc["stages"]["report"]["do"]
    deps = set(body["deps"])
    assert {f"metrics/${{key}}/{f}" for f in METRICS_FILES} <= deps
    assert {f"data/${{key}}/{f}" for f in DATA_FILES} <= deps
    assert "--metrics metrics/${key} --data data/${key}" in body["cmd"]
    assert body["outs"] == ["data/${key}/report.html"]


@pytest.mark.parametrize("name", ["demo"])
def test_the_report_of_the_demos_committed_metrics_renders(name, tmp_path):
    page = render_report(ReportInputs.for_dataset(name, ROOT))  # data/ may be absent: then it says so
    assert "orthobim report: demo" in page and not EXTERNAL.search(page)
