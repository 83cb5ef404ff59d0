"""The whole DVC pipeline on a tiny synthetic building: every stage of dvc.yaml, as `make run` runs it."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from orthobim.datasets import write_pipeline

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_dvc_repro_builds_a_tiny_building_to_a_valid_ifc(tmp_path):
    proj = tmp_path / "proj"
    proj.mkdir()
    # what a clone holds that the stages read: the IDS export_ifc checks against, the committed
    # sweep results the report shows
    for name in ("dvc.yaml", "pipelines/dataset.yaml", "stages", "src", "ids", "metrics/sweeps"):
        src = ROOT / name
        (proj / name).parent.mkdir(parents=True, exist_ok=True)
        (shutil.copytree if src.is_dir() else shutil.copy)(src, proj / name)
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["synthesize"]["scanner"]["angular_step"] = 1.0
    params["synthesize"]["buildings"] = {
        "tiny": {"seed": 7, "storeys": 1, "rooms": 3, "size": [12.0, 9.0], "rotation": 20.0, "offset": [500000.0, 4000000.0, 100.0]}
    }
    params["datasets"] = {"tiny": {"unit_scale": 1.0, "labels": "none"}}
    params["sample_training"]["datasets"] = ["tiny"]
    params["sample_training"]["per_class"] = 5000
    params["compare_classifiers"]["svm_max_train"] = 2000
    params["train_classifier"]["ceiling_datasets"] = ["tiny"]  # both trees: the same building
    params["remove_noise"]["min_points"] = 5000
    params["separate_levels"]["min_segment_points"] = 2000
    (proj / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    write_pipeline("tiny", proj)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    subprocess.run(["git", "init", "-q"], cwd=proj, check=True)
    subprocess.run(["dvc", "init", "-q"], cwd=proj, check=True, env=env)
    run = subprocess.run(["dvc", "repro"], cwd=proj, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]

    metrics = proj / "metrics" / "tiny"
    classification = json.loads((metrics / "classification.json").read_text())
    assert classification["trained_on"] is True and classification["overall_accuracy"] > 0.9
    spaces = json.loads((metrics / "spaces.json").read_text())
    assert spaces["n_spaces"] == spaces["n_spaces_truth"]
    model = json.loads((metrics / "model.json").read_text())
    assert model["has_reference"] and model["walls"][1]["matching"] >= 0.5
    # what the stages chose on the scan's evidence: a full ceiling, walls measured or stated
    trees = json.loads((metrics / "classify_points.json").read_text())["trees"]
    assert trees["ceiling"] > 0.9 * (trees["ceiling"] + trees["every_dataset"])  # a full ceiling: its tree
    choices = json.loads((metrics / "parse_spaces.json").read_text())
    assert {s["space_source"] for s in choices["storeys"].values()} == {"ceiling"}
    fit = json.loads((metrics / "fit_model.json").read_text())
    assert sum(fit["thickness_sources"].values()) == sum(s["walls"] for s in fit["storeys"].values()) > 0
    from orthobim.ifc import validate_ifc

    assert validate_ifc(proj / "data/tiny/model.ifc", express_rules=False) == []
    for picture in ("scan_truth.png", "spaces.png", "plan.png", "model_3d.png", "confusion.png"):
        assert (proj / "data/tiny" / picture).stat().st_size > 1000
    # an unchanged tree reruns nothing
    again = subprocess.run(["dvc", "status"], cwd=proj, env=env, capture_output=True, text=True)
    assert "up to date" in again.stdout.lower()
