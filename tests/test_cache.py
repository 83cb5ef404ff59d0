"""The cache tells the truth: a change to a file reruns exactly the stages that run it.

``scripts/stage_deps.py`` derives each stage's code deps from its script's imports; these tests
check the derivation on a hand-built package, that dvc.yaml and the template of every dataset's
stages hold what it derives and each dataset's pipeline is the template written out, that DVC
itself then reports exactly those stages after an edit, and that an experiment run in DVC's
temporary copy imports the library of that copy, not the workspace's editable install.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from orthobim.datasets import stage_address, stage_definitions, write_pipeline

ROOT = Path(__file__).resolve().parents[1]
DVC_BIN = Path(sys.executable).with_name("dvc")


def _load_stage_deps():
    spec = importlib.util.spec_from_file_location("stage_deps", ROOT / "scripts" / "stage_deps.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


stage_deps = _load_stage_deps()


def _write(root: Path, rel: str, text: str) -> None:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


@pytest.fixture
def mini_project(tmp_path):
    """A package with every kind of import a stage may reach its modules through."""
    _write(tmp_path, "src/orthobim/__init__.py", "")
    _write(tmp_path, "src/orthobim/errors.py", "")
    _write(tmp_path, "src/orthobim/io.py", "from orthobim.errors import X\n")
    _write(tmp_path, "src/orthobim/late.py", "")
    _write(tmp_path, "src/orthobim/unused.py", "import orthobim.late\n")
    _write(tmp_path, "src/orthobim/core.py", "import numpy\n\ndef f():\n    from orthobim import late  # only when called\n")
    _write(tmp_path, "src/orthobim/sub/__init__.py", "from .helper import g\n")
    _write(tmp_path, "src/orthobim/sub/helper.py", "from ..io import read\n")
    _write(tmp_path, "src/orthobim/sub/other.py", "")
    _write(tmp_path, "stages/a.py", "from orthobim.core import f\nfrom orthobim.sub import other\n")
    _write(tmp_path, "stages/b.py", "import orthobim.io as io\n")
    return tmp_path


def test_closure_follows_function_level_relative_and_submodule_imports(mini_project):
    assert stage_deps.code_closure("stages/a.py", mini_project) == [
        "stages/a.py",
        "src/orthobim/__init__.py",
        "src/orthobim/core.py",
        "src/orthobim/errors.py",
        "src/orthobim/io.py",
        "src/orthobim/late.py",
        "src/orthobim/sub/__init__.py",
        "src/orthobim/sub/helper.py",
        "src/orthobim/sub/other.py",
    ]
    assert stage_deps.code_closure("stages/b.py", mini_project) == [
        "stages/b.py",
        "src/orthobim/__init__.py",
        "src/orthobim/errors.py",
        "src/orthobim/io.py",
    ]


def test_check_reports_a_missing_and_an_unrun_module(mini_project):
    dvc = {"stages": {"b": {"cmd": "python stages/b.py in out", "deps": [
        "stages/b.py", "src/orthobim/__init__.py", "src/orthobim/io.py", "src/orthobim/late.py", "data/in"]}}}
    assert stage_deps.differences(dvc, mini_project) == [
        "b: missing ['src/orthobim/errors.py'], not run ['src/orthobim/late.py']"
    ]


def test_rewrite_keeps_data_deps_and_comments(mini_project):
    path = mini_project / "dvc.yaml"
    path.write_text(
        "stages:\n"
        "  # the b stage\n"
        "  b:\n"
        "    foreach: ${datasets}\n"
        "    do:\n"
        "      cmd: PYTHONPATH=src python stages/b.py data/${key}/in\n"
        "      deps:\n"
        "        - src/orthobim/late.py\n"
        "        - data/${key}/in\n"
    )
    assert stage_deps.rewrite(path, mini_project)
    text = path.read_text()
    assert "# the b stage" in text
    body = yaml.safe_load(text)["stages"]["b"]["do"]
    assert body["deps"] == ["stages/b.py", "src/orthobim/__init__.py", "src/orthobim/errors.py",
                            "src/orthobim/io.py", "data/${key}/in"]
    assert not stage_deps.rewrite(path, mini_project)  # a second run changes nothing


def test_dvc_yaml_code_deps_are_exactly_what_each_stage_imports():
    for name in stage_deps.STAGE_FILES:
        dvc = yaml.safe_load((ROOT / name).read_text())
        assert stage_deps.differences(dvc) == [], f"run `python scripts/stage_deps.py` to update {name}"


def test_every_dataset_has_the_template_written_out_as_its_pipeline():
    assert stage_deps.stale_pipelines() == [], "run `python scripts/stage_deps.py`"


def test_a_pipeline_that_differs_from_the_template_or_has_no_dataset_is_stale(tmp_path):
    for name in ("params.yaml", "dvc.yaml", "pipelines/dataset.yaml"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    for name in yaml.safe_load((ROOT / "params.yaml").read_text())["datasets"]:
        write_pipeline(name, tmp_path)
    assert stage_deps.stale_pipelines(tmp_path) == []
    demo = tmp_path / "pipelines/demo/dvc.yaml"
    demo.write_text(demo.read_text().replace("data/demo/points.parquet", "data/demo/other.parquet"))
    write_pipeline("gone", tmp_path)
    assert stage_deps.stale_pipelines(tmp_path) == [
        "pipelines/demo/dvc.yaml: not what pipelines/dataset.yaml gives for demo",
        "pipelines/gone/dvc.yaml: no dataset gone in params.yaml (remove the folder)",
    ]


def test_every_stage_imports_the_library_of_the_copy_it_runs_in():
    # An experiment runs in DVC's copy of the project; the editable install points at the
    # workspace, so only PYTHONPATH=src makes the copy's own library the one imported.
    for name, stage in stage_definitions(ROOT).items():
        cmd = " ".join(stage.get("do", stage)["cmd"].split())
        assert cmd.startswith("PYTHONPATH=src python stages/"), f"{name}: {cmd}"


def _copy_project(dest: Path) -> Path:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    for rel in filter(None, files.split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    return dest


def _env(tmp_path: Path) -> dict:
    env = dict(os.environ, DVC_NO_ANALYTICS="1", HOME=str(tmp_path / "home"),
               GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t", GIT_COMMITTER_EMAIL="t@t")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.pop("PYTHONPATH", None)
    return env


def _modified_code(project: Path, env: dict) -> dict[str, set[str]]:
    """Stage -> the code deps `dvc status` reports as modified against dvc.lock."""
    run = subprocess.run([str(DVC_BIN), "status", "--json"], cwd=project, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    out = {}
    for stage, changes in json.loads(run.stdout or "{}").items():
        for change in changes:
            if isinstance(change, dict):
                for path, state in change.get("changed deps", {}).items():
                    if state == "modified" and stage_deps.is_code(path):
                        out.setdefault(stage, set()).add(path)
    return out


@pytest.mark.slow
def test_dvc_status_names_exactly_the_stages_that_run_an_edited_module(tmp_path):
    project = _copy_project(tmp_path / "project")
    env = _env(tmp_path)
    before = _modified_code(project, env)
    assert before == {}, f"dvc.lock does not record the committed code: run `dvc repro` ({before})"
    dvc = {"stages": stage_definitions(project)}
    params = yaml.safe_load((project / "params.yaml").read_text())
    closures = stage_deps.expected_deps(dvc, project)
    for module in ("src/orthobim/io.py", "src/orthobim/preprocess.py", "src/orthobim/footprints.py", "src/orthobim/synth/scanner.py"):
        path = project / module
        original = path.read_text()
        path.write_text(original + "\n# an edit\n")
        try:
            touched = set(_modified_code(project, env))
        finally:
            path.write_text(original)
        expected = set()
        for name, stage in dvc["stages"].items():
            if module not in closures[name]:
                continue
            if "foreach" not in stage:
                expected.add(name)
                continue
            node = params
            for part in stage["foreach"].strip("${}").split("."):
                node = node[part]
            expected.update(stage_address(name, item, project) for item in node)
        assert expected, f"no stage runs {module}?"
        assert touched == expected, module


@pytest.mark.slow
def test_a_temporary_experiment_runs_the_code_it_was_started_with(tmp_path):
    project = _copy_project(tmp_path / "project")
    env = _env(tmp_path)
    (project / "data/raw/tiny").mkdir(parents=True)
    (project / "data/raw/tiny/scan.xyz").write_text("".join(f"{i * 0.1:.2f} {j * 0.1:.2f} 0.0\n" for i in range(20) for j in range(20)))
    text = (project / "params.yaml").read_text().replace("datasets:\n", "datasets:\n  tiny: {unit_scale: 1.0, labels: none}\n", 1)
    (project / "params.yaml").write_text(text)
    write_pipeline("tiny", project)
    subprocess.run(["git", "add", "-A"], cwd=project, env=env, check=True)
    subprocess.run(["git", "commit", "-qm", "project"], cwd=project, env=env, check=True)
    # the change under test, left uncommitted: an experiment takes the workspace as it is
    marker = tmp_path / "marker.txt"
    io_py = project / "src/orthobim/io.py"
    io_py.write_text(io_py.read_text() + f"\nimport pathlib as _p\n_p.Path({str(marker)!r}).write_text(__file__)\n")
    run = subprocess.run([str(DVC_BIN), "exp", "run", "--temp", "pipelines/tiny/dvc.yaml:ingest"], cwd=project, env=env,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    ran = Path(marker.read_text())
    assert ran.name == "io.py" and ".dvc/tmp/exps" in ran.as_posix(), ran
