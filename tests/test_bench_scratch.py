"""benchmarks/scratch.py: the scratch project in which the benchmarks run `dvc repro`."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import scratch  # noqa: E402


def _git(cwd, *args):
    subprocess.run(["git", *scratch.GIT_ID, *args], cwd=cwd, check=True, capture_output=True)


def test_the_project_copy_holds_code_and_config_but_no_data_products():
    files = scratch.working_tree_files(ROOT)
    for needed in ("dvc.yaml", "dvc.lock", "params.yaml", ".dvc/config", "stages/evaluate.py",
                   "src/orthobim/datasets.py", "benchmarks/scratch.py"):
        assert needed in files
    # under data/ git holds only what DVC writes to keep its outputs out of git
    assert [f for f in files if f.startswith("data/") and not f.endswith((".gitignore", ".dvc"))] == []
    assert not any(f.startswith((".venv/", ".dvc/cache", ".dvc/tmp")) or "__pycache__" in f for f in files)


def test_working_tree_files_are_tracked_and_new_ones_less_ignored_and_deleted(tmp_path):
    root = tmp_path / "proj"
    for name, text in {
        "src/a.py": "a", "src/gone.py": "g", "data/demo/.gitignore": "/points.parquet\n",
        ".gitignore": "__pycache__/\n", ".dvc/config": "[core]\n", ".dvc/.gitignore": "/tmp\n",
    }.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    _git(root.parent, "init", "-q", str(root))
    _git(root, "add", "-A")
    _git(root, "commit", "-q", "-m", "start")
    (root / "src/new.py").write_text("uncommitted")  # new, not yet added: still code to run
    (root / "src/a.py").write_text("changed")
    (root / "src/gone.py").unlink()
    (root / "data/demo/points.parquet").write_text("a data product")
    (root / "src/__pycache__").mkdir()
    (root / "src/__pycache__/a.pyc").write_text("x")
    (root / ".dvc/tmp").mkdir()
    (root / ".dvc/tmp/lock").write_text("x")
    assert scratch.working_tree_files(root) == [
        ".dvc/.gitignore", ".dvc/config", ".gitignore", "data/demo/.gitignore", "src/a.py", "src/new.py",
    ]


def test_sync_copies_what_differs_removes_what_went_and_merges_the_lock(tmp_path):
    root, work = tmp_path / "proj", tmp_path / "work"
    (root / "src").mkdir(parents=True)
    (root / "src/a.py").write_text("a1")
    (root / "src/b.py").write_text("b")
    lock = {"schema": "2.0", "stages": {"train_classifier": {"cmd": "train v1"}}}
    (root / "dvc.lock").write_text(yaml.safe_dump(lock))
    files = ["dvc.lock", "src/a.py", "src/b.py"]
    assert scratch.sync_files(root, work, files) == files
    assert (work / "src/a.py").read_text() == "a1"
    # the scratch runs a benchmark dataset: dvc adds its entry to the scratch's lock
    scratch_lock = yaml.safe_load((work / "dvc.lock").read_text())
    scratch_lock["stages"]["ingest@bench_1"] = {"cmd": "ingest"}
    (work / "dvc.lock").write_text(yaml.safe_dump(scratch_lock))

    (root / "src/a.py").write_text("a2")
    (root / "src/b.py").unlink()
    lock["stages"]["train_classifier"] = {"cmd": "train v2"}
    (root / "dvc.lock").write_text(yaml.safe_dump(lock))
    assert scratch.sync_files(root, work, ["dvc.lock", "src/a.py"]) == ["dvc.lock", "src/a.py"]
    assert (work / "src/a.py").read_text() == "a2"
    assert not (work / "src/b.py").exists()
    assert yaml.safe_load((work / "dvc.lock").read_text())["stages"] == {
        "ingest@bench_1": {"cmd": "ingest"},  # the scratch's own run is kept...
        "train_classifier": {"cmd": "train v2"},  # ...the project's classifier wins
    }
    assert scratch.sync_files(root, work, ["dvc.lock", "src/a.py"]) == []  # nothing differs now
    # a dataset's own pipeline lock: copied into a folder the scratch does not have yet, then
    # merged the same way
    (root / "pipelines/demo").mkdir(parents=True)
    (root / "pipelines/demo/dvc.lock").write_text(yaml.safe_dump({"stages": {"ingest": {"cmd": "v1"}}}))
    assert scratch.sync_files(root, work, ["pipelines/demo/dvc.lock"]) == ["pipelines/demo/dvc.lock"]
    (work / "pipelines/demo/dvc.lock").write_text(yaml.safe_dump({"stages": {"fit_model": {"cmd": "mine"}}}))
    assert scratch.sync_files(root, work, ["pipelines/demo/dvc.lock"]) == ["pipelines/demo/dvc.lock"]
    assert yaml.safe_load((work / "pipelines/demo/dvc.lock").read_text())["stages"] == {
        "fit_model": {"cmd": "mine"}, "ingest": {"cmd": "v1"}}


def test_merge_lock_without_a_scratch_lock_is_the_project_lock():
    lock = {"schema": "2.0", "stages": {"a": {"cmd": "x"}}}
    assert scratch.merge_lock(lock, None) == lock


def test_a_benchmark_building_is_added_as_a_user_adds_one(tmp_path):
    (tmp_path / "params.yaml").write_text((ROOT / "params.yaml").read_text())
    (tmp_path / "pipelines").mkdir()
    shutil.copy(ROOT / "pipelines/dataset.yaml", tmp_path / "pipelines")
    building = {"seed": 1101, "storeys": 2, "rooms": 6, "size": [28.0, 16.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
    scratch.add_building(tmp_path, "bench_1101", building)
    assert (tmp_path / "pipelines/bench_1101/dvc.yaml").is_file()  # its own pipeline, as a user's
    text = (tmp_path / "params.yaml").read_text()
    assert "# The scanner simulator: makes data/raw/NAME/" in text  # comments survive
    assert "  bench_1101: {seed: 1101, storeys: 2, rooms: 6," in text  # one line, as the others
    params = yaml.safe_load(text)
    assert params["synthesize"]["buildings"]["bench_1101"] == building
    assert params["datasets"]["bench_1101"] == {"unit_scale": 1.0, "labels": "none"}
    assert list(params["datasets"])[:4] == ["demo", "train_1", "train_2", "train_3"]  # the classifier's stay
    scratch.add_building(tmp_path, "bench_1101", {**building, "rooms": 7})  # a kept scratch: replaced
    assert yaml.safe_load((tmp_path / "params.yaml").read_text())["synthesize"]["buildings"]["bench_1101"]["rooms"] == 7


def test_the_targets_are_every_per_dataset_stage(tmp_path):
    targets = scratch.dataset_targets(ROOT, "bench_1")
    assert targets[0] == "pipelines/bench_1/dvc.yaml:ingest" and targets[-1] == "report@bench_1"
    assert {"pipelines/bench_1/dvc.yaml:evaluate", "pipelines/bench_1/dvc.yaml:export_ifc"} <= set(targets)
    # the building's synthesize stage comes in as ingest's dependency; the classifier is shared
    assert not any(t.startswith(("synthesize@", "sample_training@", "train_classifier")) for t in targets)


def test_dvc_repro_lines_are_read_as_stage_outcomes_and_times():
    assert scratch.parse_repro_line("Running stage 'pipelines/bench_1/dvc.yaml:fit_model':") == ("fit_model@bench_1", "ran")
    assert scratch.parse_repro_line("Running stage 'report@bench_1':") == ("report@bench_1", "ran")
    assert scratch.parse_repro_line("Stage 'train_classifier' didn't change, skipping") == ("train_classifier", "unchanged")
    assert scratch.parse_repro_line(
        "Stage 'pipelines/bench_1/dvc.yaml:ingest' is cached - skipping run, checking out outputs"
    ) == ("ingest@bench_1", "restored")
    assert scratch.parse_repro_line("Updating lock file 'dvc.lock'") is None
    run = scratch.Repro(outcome={"train_classifier": "unchanged", "ingest@b": "restored", "subsample@b": "ran",
                                 "subsample@bb": "ran"},
                        seconds={"ingest@b": 0.5, "subsample@b": 2.0, "subsample@bb": 3.0})
    assert run.of("b") == {"subsample": 2.0}
    assert run.of("b", "restored") == ["ingest"]
    assert run.shared_reran == []


@pytest.fixture
def toy_project(tmp_path):
    """A two-stage DVC project: a shared `train_classifier` and a per-dataset `score`, run once."""
    root = tmp_path / "proj"
    (root / "src").mkdir(parents=True)
    (root / "src/model.py").write_text("WEIGHT = 2\n")
    (root / "dvc.yaml").write_text(textwrap.dedent("""\
        stages:
          train_classifier:
            cmd: python -c "import model; open('tree.txt', 'w').write(str(model.WEIGHT))"
            deps: [src/model.py]
            outs: [tree.txt]
          score:
            foreach: ${datasets}
            do:
              cmd: python -c "import sys; open('score_${key}.txt', 'w').write(open('tree.txt').read() + sys.argv[1])" ${item.x}
              deps: [tree.txt]
              params:
                - datasets.${key}
              outs:
                - score_${key}.txt
        """))
    (root / "params.yaml").write_text("datasets:\n  a: {x: '1'}\n")
    (root / ".gitignore").write_text("__pycache__/\n")
    _git(root.parent, "init", "-q", str(root))
    env = scratch.environment(root)
    for cmd in (["init", "-q"], ["repro", "-q"]):
        subprocess.run([scratch.DVC, *cmd], cwd=root, env=env, check=True, capture_output=True)
    _git(root, "add", "-A")
    _git(root, "commit", "-q", "-m", "trained")
    return root


@pytest.mark.slow
def test_the_scratch_takes_the_classifier_from_the_cache_and_dvc_runs_only_what_changed(toy_project, tmp_path):
    keep = tmp_path / "work"
    work = scratch.make_scratch(keep, root=toy_project)
    assert (work / "tree.txt").read_text() == "2"  # checked out, not retrained
    (work / "params.yaml").write_text("datasets:\n  a: {x: '1'}\n  b: {x: '5'}\n")  # a benchmark's dataset
    run = scratch.repro(work, ["score@b"], echo=lambda _: None)
    assert run.returncode == 0
    assert run.outcome == {"train_classifier": "unchanged", "score@b": "ran"}
    assert set(run.of("b")) == {"score"} and run.of("b")["score"] >= 0
    assert (work / "score_b.txt").read_text() == "25"
    rerun = scratch.repro(work, ["score@b"], echo=lambda _: None)
    assert rerun.outcome == {"train_classifier": "unchanged", "score@b": "unchanged"}

    # kept: the same folder again after a change the classifier depends on
    (toy_project / "src/model.py").write_text("WEIGHT = 3\n")
    with pytest.raises(scratch.ScratchError, match="changed what train_classifier depends on"):
        scratch.make_scratch(keep, root=toy_project)
    scratch.make_scratch(keep, root=toy_project, retrain=True)
    tracked = subprocess.run(["git", "ls-files"], cwd=work, capture_output=True, text=True, check=True).stdout.split()
    assert "src/model.py" in tracked and "score_b.txt" not in tracked  # a benchmark's products are DVC's, not git's
    (work / "params.yaml").write_text("datasets:\n  a: {x: '1'}\n  b: {x: '5'}\n")
    run = scratch.repro(work, ["score@b"], echo=lambda _: None)
    assert run.shared_reran == ["train_classifier"] and run.of("b", "ran").keys() == {"score"}
    assert (work / "score_b.txt").read_text() == "35"
    assert (toy_project / "tree.txt").read_text() == "2"  # the project's own workspace is untouched


def test_a_scratch_folder_must_be_outside_the_project_and_not_someone_elses(tmp_path):
    with pytest.raises(scratch.ScratchError, match="outside the project"):
        scratch.make_scratch(ROOT / "bench", root=ROOT)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(scratch.ScratchError, match="neither empty nor a scratch project"):
        scratch.make_scratch(other, root=ROOT)


def test_every_cell_of_the_robustness_matrix_is_a_building_the_simulator_accepts():
    import bench_matrix
    from orthobim.pipeline import load_params
    from orthobim.synth import Synthesize

    params = load_params()
    for name, cell in bench_matrix.CELLS.items():
        entry = bench_matrix.building(1301, cell)
        data = {**params, "synthesize": {**params["synthesize"], "buildings": {f"matrix_{name}": entry}}}
        built = Synthesize.from_dict(data, name=f"matrix_{name}")
        for group in ("layout", "scanner"):
            for key, value in cell.get(group, {}).items():
                assert getattr(getattr(built, group), key) == value, (name, group, key)
    # one condition per cell, the base's others kept; nested groups merge rather than replace
    assert bench_matrix.building(7, {"storeys": 3})["storeys"] == 3
    assert bench_matrix.building(7, {"storeys": 3})["rooms"] == bench_matrix.BASE["rooms"]
    both = bench_matrix.building(7, {"scanner": {"ceiling": "none"}})
    assert both["scanner"] == {"ceiling": "none"} and both["seed"] == 7
