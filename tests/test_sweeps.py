"""The sensitivity studies: what they queue, what they rerun, how their results are read back.

The rerun test asks DVC itself, on a copy of the real dvc.yaml files, params.yaml and dvc.lock
files, which stages a study's parameter changes (``dvc status``), and follows the locks' data edges from
there to the study's target: a sweep of the space parser must leave ingest .. classify_points
cached, one of the tree depth every stage but the training.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from orthobim.pipeline import stage_label
from orthobim.sweeps import (
    STUDIES,
    Axis,
    Metric,
    PaperValue,
    Study,
    SweepError,
    collect,
    experiment_name,
    format_value,
    queue_commands,
    write_table,
)

ROOT = Path(__file__).resolve().parents[1]
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())
DATASETS = list(PARAMS["datasets"])
TRAINING = PARAMS["sample_training"]["datasets"]


def test_values_are_written_as_the_shortest_exact_decimal():
    assert format_value(0.1 + 0.2) == "0.30000000000000004"  # what DVC's float range() gives ...
    assert format_value(0.3) == "0.3"  # ... and what a listed value gives
    assert [format_value(v) for v in (1, 0.25, 1.0, 2.0)] == ["1", "0.25", "1.0", "2.0"]
    with pytest.raises(SweepError, match="numbers"):
        format_value(True)


def test_every_study_lists_its_values_and_names_a_key_of_params_yaml():
    for study in STUDIES.values():
        for axis in study.axes:
            node = PARAMS
            for part in axis.param.split("."):
                node = node[part]
            assert type(node) in {type(v) for v in axis.values}, axis.param  # an int stays an int
            assert len(set(axis.values)) == len(axis.values) == len(sorted(axis.values))
    assert STUDIES["depth"].axes[0].values == tuple(range(1, 21))
    assert len(STUDIES["spaces"].points()) == 5 * 3


def test_queue_commands_skip_the_committed_value_and_target_one_stage():
    commands = queue_commands(STUDIES["grid"], PARAMS, dataset="demo")
    assert commands == [
        ["dvc", "exp", "run", "--queue", "pipelines/demo/dvc.yaml:evaluate", "-S", "extract_footprints.grid_size=0.5", "-n", "grid-0.5"],
        ["dvc", "exp", "run", "--queue", "pipelines/demo/dvc.yaml:evaluate", "-S", "extract_footprints.grid_size=1.0", "-n", "grid-1.0"],
        ["dvc", "queue", "start", "-j", "1"],
    ]
    spaces = queue_commands(STUDIES["spaces"], PARAMS, values=[(0.35, 0.35), (0.25, 0.45)])
    assert spaces[0][-2:] == ["-n", "spaces-0.25-0.45"] and len(spaces) == 2  # 0.35/0.35 is the commit
    assert spaces[0][5:9] == ["-S", "parse_spaces.ceiling_wall_distance=0.25", "-S", "parse_spaces.dbscan_eps=0.45"]
    depth = queue_commands(STUDIES["depth"], PARAMS)
    assert len(depth) == 20 and {c[4] for c in depth[:-1]} == {"train_classifier"}
    with pytest.raises(SweepError, match="no dataset 'nope'"):
        queue_commands(STUDIES["grid"], PARAMS, dataset="nope")
    with pytest.raises(SweepError, match="2 value"):
        queue_commands(STUDIES["spaces"], PARAMS, values=[(0.25,)])


def _toy_study():
    return Study(
        name="toy", figure="toy", target="evaluate@{dataset}",
        axes=(Axis("g.size", (0.25, 0.5, 1.0), "size (m)"),),
        metrics=(Metric("m5", "metrics/{dataset}/model.json", ("walls", ("buffer", 0.05), "matching"), "matched"),
                 Metric("ri", "metrics/{dataset}/spaces.json", ("rand_index",), "RI")),
        paper=(PaperValue("m5", (0.25,), 0.9, "paper"),),
    )


def _entry(rev, name, size, ts):
    return {"rev": rev, "name": name, "error": None,
            "data": {"rev": rev, "timestamp": ts, "params": {"params.yaml": {"data": {"g": {"size": size}}}}}}


def test_collect_reads_each_experiments_own_metrics_newest_first():
    exp_show = [
        {"rev": "workspace", "name": None, "data": {"rev": "workspace", "params": {}}},
        {**_entry("c" * 40, "main", 0.25, "2026-01-01T10:00:00"), "experiments": [
            {"name": "toy-0.5", "revs": [_entry("a" * 40, "toy-0.5", 0.5, "2026-01-01T11:00:00")]},
            {"name": "toy-0.5", "revs": [_entry("b" * 40, "toy-0.5", 0.5, "2026-01-01T12:00:00")]},  # rerun
            {"name": "toy-1.0", "revs": [_entry("d" * 40, "toy-1.0", 0.7, "2026-01-01T13:00:00")]},  # params differ
            {"name": "other", "revs": [_entry("e" * 40, "other", 1.0, "2026-01-01T14:00:00")]},
            {"name": "toy-1.0", "executor": {"state": "queued"},  # its commit has the baseline's metrics
             "revs": [_entry("f" * 40, "toy-1.0", 1.0, "2026-01-01T15:00:00")]},
        ]},
    ]
    files = {
        ("c" * 40, "metrics/demo/model.json"): {"walls": [{"buffer": 0.05, "matching": 0.8}, {"buffer": 0.1, "matching": 0.9}]},
        ("c" * 40, "metrics/demo/spaces.json"): {"rand_index": 0.99},
        ("a" * 40, "metrics/demo/model.json"): {"walls": [{"buffer": 0.05, "matching": 0.1}]},
        ("b" * 40, "metrics/demo/model.json"): {"walls": [{"buffer": 0.05, "matching": 0.6}]},
        ("f" * 40, "metrics/demo/model.json"): {"walls": [{"buffer": 0.05, "matching": 0.8}]},
    }
    rows = collect(_toy_study(), exp_show, lambda rev, f: files.get((rev, f)), dataset="demo")
    assert [(r["experiment"], r["rev"], r["g.size"], r["m5"], r["ri"]) for r in rows] == [
        ("(commit)", "ccccccc", 0.25, 0.8, 0.99),
        ("toy-0.5", "bbbbbbb", 0.5, 0.6, None),
    ]


def test_an_experiments_seconds_run_from_the_one_finished_before_it():
    from orthobim.sweeps import finish_times, run_seconds

    shown = [{"rev": "c", "experiments": [
        {"name": "a", "revs": [_entry("a" * 40, "a", 0.5, "2026-01-01T11:00:00")]},
        {"name": "b", "revs": [_entry("b" * 40, "b", 1.0, "2026-01-01T11:02:30")]},
        {"name": "q", "executor": {"state": "queued"}, "revs": [_entry("f" * 40, "q", 1.0, "2026-01-01T11:01:00")]}]}]
    finished = finish_times(shown)
    assert finished == ["2026-01-01T11:00:00", "2026-01-01T11:02:30"]
    assert run_seconds("2026-01-01T11:02:30", finished) == 150.0
    assert run_seconds("2026-01-01T11:00:00", finished) is None  # the first: nothing to measure from


def test_table_and_picture_are_written(tmp_path):
    from orthobim.sweep_plots import plot_sweep

    study = _toy_study()
    rows = [{"experiment": "(commit)", "rev": "c", "timestamp": "t", "g.size": 0.25, "m5": 0.8, "ri": 0.99},
            {"experiment": "toy-0.5", "rev": "b", "timestamp": "t", "g.size": 0.5, "m5": 0.6, "ri": None}]
    table = write_table(study, rows, tmp_path / "toy.csv")
    with open(table) as fh:
        read = list(csv.DictReader(fh))
    assert [(r["g.size"], r["m5"], r["ri"], r["experiment"]) for r in read] == [
        ("0.25", "0.8", "0.99", "(commit)"), ("0.5", "0.6", "", "toy-0.5")]
    plot_sweep(study, rows, tmp_path / "toy.png")
    assert (tmp_path / "toy.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- what a sweep reruns, asked of DVC on the real pipeline -----------------------------------

def _copy_project(dest: Path) -> Path:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    for rel in filter(None, files.split("\0")):
        if (ROOT / rel).is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, dest / rel)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    return dest


def _params_changed(project: Path) -> dict[str, set[str]]:
    """Stage (``STAGE@NAME``) -> the params.yaml entries `dvc status` reports as modified against the locks."""
    env = dict(os.environ, DVC_NO_ANALYTICS="1", HOME=str(project.parent / "home"))
    env.pop("PYTHONPATH", None)
    run = subprocess.run([str(Path(sys.executable).with_name("dvc")), "status", "--json"], cwd=project, env=env,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    out = {}
    for stage, changes in json.loads(run.stdout or "{}").items():
        for change in changes:
            if isinstance(change, dict):
                entries = change.get("changed deps", {}).get("params.yaml", {})
                if isinstance(entries, dict) and entries:
                    out.setdefault(stage_label(stage), set()).update(entries)
    return out


def _lock_graph(project: Path) -> dict[str, set[str]]:
    """Stage (``STAGE@NAME``) -> the stages whose outputs it reads, from the dvc.lock files' paths."""
    stages = dict(yaml.safe_load((project / "dvc.lock").read_text())["stages"])
    for lock in project.glob("pipelines/*/dvc.lock"):
        stages.update({stage_label(f"{lock.with_name('dvc.yaml').relative_to(project)}:{name}"): body
                       for name, body in yaml.safe_load(lock.read_text())["stages"].items()})
    outs = {name: [o["path"] for o in body.get("outs", [])] for name, body in stages.items()}

    def under(a, b):
        return a == b or a.startswith(b.rstrip("/") + "/")

    return {name: {other for other, paths in outs.items() if other != name and any(
        under(d["path"], p) or under(p, d["path"]) for d in body.get("deps", []) for p in paths)}
        for name, body in stages.items()}


def _reruns(changed: set[str], target: str, graph: dict[str, set[str]]) -> set[str]:
    """The stages `dvc exp run TARGET` runs: TARGET's upstream that changed, or reads a changed one."""
    upstream, todo = set(), [target]
    while todo:
        stage = todo.pop()
        if stage not in upstream:
            upstream.add(stage)
            todo.extend(graph[stage])
    rerun, grew = set(changed) & upstream, True
    while grew:
        more = {s for s in upstream - rerun if graph[s] & rerun}
        grew, rerun = bool(more), rerun | more
    return rerun


@pytest.mark.slow
def test_a_sweep_reruns_only_what_its_parameter_affects(tmp_path):
    project = _copy_project(tmp_path / "project")
    params = yaml.safe_load((project / "params.yaml").read_text())
    studies = [STUDIES[name] for name in ("depth", "radius", "spaces", "grid")]
    for study in studies:  # each study's first value that is not the committed one, all at once
        for axis, value in zip(study.axes, next(p for p in study.points() if p != tuple(
                _get(params, a.param) for a in study.axes))):
            _set(params, axis.param, value)
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    changed = _params_changed(project)
    by_group = {}
    for stage, entries in changed.items():
        for entry in entries:
            by_group.setdefault(entry.split(".")[0], set()).add(stage)
    assert by_group == {  # the four groups, each at exactly the stages that declare it
        "train_classifier": {"train_classifier"},
        "compute_features": {f"compute_features@{d}" for d in DATASETS},
        "parse_spaces": {f"parse_spaces@{d}" for d in DATASETS},
        "extract_footprints": {f"extract_footprints@{d}" for d in DATASETS},
    }
    graph = _lock_graph(project)
    chain = ["parse_spaces", "extract_footprints", "place_floorplan", "fit_model", "detect_openings", "label_points",
             "evaluate"]
    expected = {
        "depth": {"train_classifier"},
        "radius": {f"compute_features@{d}" for d in TRAINING} | {f"sample_training@{d}" for d in TRAINING}
        | {"train_classifier"},
        "spaces": {f"{s}@demo" for s in chain},
        "grid": {f"{s}@demo" for s in chain[1:]},
    }
    for study in studies:
        group = study.axes[0].param.split(".")[0]
        target = stage_label(study.target.format(dataset="demo"))
        assert _reruns(by_group[group], target, graph) == expected[study.name], study.name
    upstream_of_spaces = {f"{s}@demo" for s in ("ingest", "subsample", "remove_noise", "separate_levels",
                                                 "compute_features", "classify_points")} | {"train_classifier"}
    assert upstream_of_spaces <= set(graph) and not upstream_of_spaces & expected["spaces"]


def _get(params, dotted):
    for part in dotted.split("."):
        params = params[part]
    return params


def _set(params, dotted, value):
    *parents, last = dotted.split(".")
    for part in parents:
        params = params[part]
    params[last] = value


def test_experiment_names_are_valid_git_refs():
    for study in STUDIES.values():
        for point in study.points():
            name = experiment_name(study, point)
            run = subprocess.run(["git", "check-ref-format", f"refs/exps/{name}"], capture_output=True)
            assert run.returncode == 0, name


def test_a_dvc_call_returns_when_its_command_does_not_when_a_worker_it_left_does(tmp_path):
    """`dvc queue start` leaves a worker behind holding the call's output: the call must not wait for it."""
    import time

    from orthobim.sweeps import _dvc

    start = time.monotonic()
    run = _dvc(["sh", "-c", "sleep 30 & echo started"], tmp_path, lambda *a, **k: None)
    assert time.monotonic() - start < 15  # not the worker's 30 s
    assert run.stdout.strip() == "started"
