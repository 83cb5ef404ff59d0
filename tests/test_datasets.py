"""orthobim add and the orthobim command: a user's scan becomes a dataset."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from plyfile import PlyData, PlyElement

from orthobim.cli import build_parser, main
from orthobim.datasets import add_dataset, dataset_stages, raw_dir, raw_dir_template, stage_address
from orthobim.errors import DatasetError, ScanReadError

ROOT = Path(__file__).resolve().parents[1]
DVC = str(Path(sys.executable).parent / "dvc")


@pytest.fixture
def project(tmp_path):
    """A bare project: this repo's dvc.yaml, params.yaml and pipeline template in a fresh git + DVC folder."""
    proj = tmp_path / "proj"
    (proj / "pipelines").mkdir(parents=True)
    shutil.copy(ROOT / "dvc.yaml", proj)
    shutil.copy(ROOT / "params.yaml", proj)
    shutil.copy(ROOT / "pipelines/dataset.yaml", proj / "pipelines")
    subprocess.run(["git", "init", "-q"], cwd=proj, check=True)
    subprocess.run([DVC, "init", "-q"], cwd=proj, check=True)
    return proj


def _ply(path, n=50):
    rng = np.random.default_rng(3)
    v = np.zeros(n, dtype=[("x", "f8"), ("y", "f8"), ("z", "f8"), ("intensity", "f4")])
    v["x"], v["y"], v["z"] = rng.uniform(0, 5, (3, n))
    v["intensity"] = 1.0
    PlyData([PlyElement.describe(v, "vertex")]).write(str(path))
    return path


def test_raw_dir_comes_from_the_ingest_stage():
    assert raw_dir_template(ROOT) == "data/raw/${key}"
    assert raw_dir("floor2", ROOT) == ROOT / "data/raw/floor2"


def test_a_stage_of_a_dataset_is_addressed_in_its_own_pipeline_and_its_report_in_the_project():
    assert stage_address("export_ifc", "floor_2", ROOT) == "pipelines/floor_2/dvc.yaml:export_ifc"
    assert stage_address("report", "floor_2", ROOT) == "report@floor_2"
    assert dataset_stages(ROOT)[0] == "ingest" and "report" not in dataset_stages(ROOT)


def test_add_copies_tracks_and_registers(project, tmp_path):
    scan = _ply(tmp_path / "floor.ply")
    added = add_dataset(scan, "floor_2", root=project, unit_scale=0.001)
    assert added.n_points == 50
    assert (project / "data/raw/floor_2/floor.ply").is_file()
    assert (project / "data/raw/floor_2.dvc").is_file()
    params_text = (project / "params.yaml").read_text()
    assert "# Seed of every random choice" in params_text  # comments survive
    params = yaml.safe_load(params_text)
    assert params["datasets"]["floor_2"] == {"unit_scale": 0.001, "labels": "none"}
    assert params["datasets"]["demo"] == {"unit_scale": 1.0, "labels": "none"}
    # its own pipeline: the template's stages for floor_2, to be committed with its scan
    assert "pipelines/floor_2/dvc.yaml" in added.to_commit
    pipeline = yaml.safe_load((project / "pipelines/floor_2/dvc.yaml").read_text())["stages"]
    assert list(pipeline) == dataset_stages(ROOT)
    assert pipeline["ingest"]["deps"][-1] == "data/raw/floor_2" and pipeline["ingest"]["wdir"] == "../.."
    assert "${" not in (project / "pipelines/floor_2/dvc.yaml").read_text()
    with pytest.raises(DatasetError, match="already exists"):
        add_dataset(scan, "floor_2", root=project)
    add_dataset(scan, "floor_2", root=project, force=True)


@pytest.mark.parametrize("name", ["Floor", "a b", "../x", "", "-x"])
def test_add_refuses_bad_names(project, tmp_path, name):
    with pytest.raises(DatasetError, match="cannot name a dataset"):
        add_dataset(_ply(tmp_path / "s.ply"), name, root=project)


def test_add_refuses_a_synthetic_building_name(project, tmp_path):
    with pytest.raises(DatasetError, match="synthetic building"):
        add_dataset(_ply(tmp_path / "s.ply"), "demo", root=project)


def test_add_refuses_a_corrupt_scan_and_copies_nothing(project, tmp_path):
    bad = tmp_path / "broken.las"
    bad.write_bytes(b"\x00garbage" * 10)
    with pytest.raises(ScanReadError):
        add_dataset(bad, "broken", root=project)
    assert not (project / "data/raw/broken").exists()
    assert "broken" not in yaml.safe_load((project / "params.yaml").read_text())["datasets"]


def test_add_command_prints_what_to_do_next(project, tmp_path, capsys, monkeypatch):
    scan = _ply(tmp_path / "floor.ply")
    assert main(["add", str(scan), "--name", "f3", "--project", str(project)]) == 0
    out = capsys.readouterr().out
    assert "50 points" in out and "dvc repro" in out and "data/raw/f3.dvc" in out


def test_command_errors_are_one_line(project, capsys):
    assert main(["add", "/nonexistent/scan.ply", "--name", "x", "--project", str(project)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("orthobim: error:") and "does not exist" in err[0]


@pytest.mark.parametrize("command", ["add", "synth", "ingest", "info", "datasets"])
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args([command, "--help"])
    assert exit_.value.code == 0
    assert "usage: orthobim" in capsys.readouterr().out


def test_ingest_and_info_commands(tmp_path, capsys):
    scan = _ply(tmp_path / "s.ply", n=20)
    out = tmp_path / "s.parquet"
    assert main(["ingest", str(scan), str(out)]) == 0
    assert main(["info", str(out)]) == 0
    assert "20 points" in capsys.readouterr().out


def test_datasets_command_lists_the_demo(capsys):
    assert main(["datasets", "--project", str(ROOT)]) == 0
    out = capsys.readouterr().out
    assert "demo" in out and "synthetic" in out


def test_synth_command_writes_a_raw_dataset_folder(tmp_path, capsys):
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["synthesize"]["scanner"]["angular_step"] = 2.0
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    out = tmp_path / "tiny"
    code = main(["synth", str(out), "--params", str(tmp_path / "params.yaml"), "--storeys", "1", "--rooms", "3",
                 "--size", "10", "8", "--seed", "5", "--rotation", "30", "--offset", "690000", "5335000", "0"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["reference.geojson", "reference.json", "scan.parquet"]
    from orthobim.io import read_json, read_points

    pts = read_points(out / "scan.parquet")
    inside = pts["gt_class"] != 4  # far-away blobs lie outside by design
    assert pts.loc[inside, "x"].between(689980, 690030).all()
    assert read_json(out / "reference.json")["transform"]["rotation"] == 30.0


def test_register_building_adds_the_building_and_its_dataset(tmp_path):
    from orthobim.datasets import register_building

    params_path = tmp_path / "params.yaml"
    params_path.write_text((ROOT / "params.yaml").read_text())
    building = {"seed": 7, "storeys": 1, "rooms": 4, "size": [12.0, 9.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
    with pytest.raises(DatasetError, match="no pipelines/dataset.yaml"):  # not a project: nothing written
        register_building("small", building, params_path)
    assert params_path.read_text() == (ROOT / "params.yaml").read_text()
    (tmp_path / "pipelines").mkdir()
    shutil.copy(ROOT / "pipelines/dataset.yaml", tmp_path / "pipelines")
    register_building("small", building, params_path)
    assert yaml.safe_load((tmp_path / "pipelines/small/dvc.yaml").read_text())["stages"]["ingest"]["deps"][-1] == "data/raw/small"
    params = yaml.safe_load(params_path.read_text())
    assert params["synthesize"]["buildings"]["small"] == building
    assert params["datasets"]["small"] == {"unit_scale": 1.0, "labels": "none"}
    assert "# Every scan the pipeline builds" in params_path.read_text()
    with pytest.raises(DatasetError, match="already exists"):
        register_building("small", building, params_path)
    with pytest.raises(DatasetError, match="cannot name a dataset"):
        register_building("Small One", building, params_path)


def test_remove_takes_out_what_add_put_in_and_leaves_the_others(project, tmp_path, capsys):
    scan = _ply(tmp_path / "floor.ply")
    add_dataset(scan, "floor_2", root=project)
    add_dataset(_ply(tmp_path / "other.ply"), "floor_3", root=project)
    for folder in ("data/floor_2", "metrics/floor_2"):  # what dvc repro would have made
        (project / folder).mkdir(parents=True)
        (project / folder / "x.json").write_text("{}")
    (project / "dvc.lock").write_text("schema: '2.0'\nstages:\n  report@floor_2:\n    cmd: r\n  report@floor_3:\n    cmd: s\n")
    assert main(["remove", "floor_2", "--project", str(project)]) == 0
    out = capsys.readouterr().out
    assert "removed dataset floor_2" in out and "git add -A params.yaml dvc.lock" in out
    params = yaml.safe_load((project / "params.yaml").read_text())
    assert "floor_2" not in params["datasets"] and "floor_3" in params["datasets"]
    assert "# Seed of every random choice" in (project / "params.yaml").read_text()  # comments survive
    for gone in ("pipelines/floor_2", "data/raw/floor_2", "data/raw/floor_2.dvc", "data/floor_2", "metrics/floor_2"):
        assert not (project / gone).exists(), gone
    assert (project / "pipelines/floor_3/dvc.yaml").is_file() and (project / "data/raw/floor_3.dvc").is_file()
    assert "/floor_2" not in (project / "data/raw/.gitignore").read_text().split()
    assert "/floor_3" in (project / "data/raw/.gitignore").read_text().split()
    assert list(yaml.safe_load((project / "dvc.lock").read_text())["stages"]) == ["report@floor_3"]
    assert scan.is_file()  # the scan it was copied from stays


def test_remove_refuses_an_unknown_dataset_and_one_the_classifier_trains_on(project):
    from orthobim.datasets import remove_dataset

    with pytest.raises(DatasetError, match="no dataset 'nope'"):
        remove_dataset("nope", project)
    with pytest.raises(DatasetError, match="the classifier trains on 'train_1'"):
        remove_dataset("train_1", project)
    assert "train_1" in yaml.safe_load((project / "params.yaml").read_text())["datasets"]  # nothing changed


def test_remove_takes_a_synthetic_building_out_of_the_simulator_too(project):
    from orthobim.datasets import register_building, remove_dataset

    building = {"seed": 7, "storeys": 1, "rooms": 4, "size": [12.0, 9.0], "rotation": 0.0, "offset": [0.0, 0.0, 0.0]}
    register_building("small", building, project / "params.yaml")
    removed = remove_dataset("small", project)
    params = yaml.safe_load((project / "params.yaml").read_text())
    assert "small" not in params["datasets"] and "small" not in params["synthesize"]["buildings"]
    assert removed.removed == ("pipelines/small",) and not (project / "pipelines/small").exists()
