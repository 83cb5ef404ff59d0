"""The point-table schema, atomic writers and params access."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from orthobim.errors import ParamsError, ScanReadError, SchemaError
from orthobim.io import atomic_path, read_json, read_points, write_json, write_points
from orthobim.pipeline import stage_params
from orthobim.schema import CLASS_NAMES, PointClass, conform


def test_conform_casts_known_columns_and_keeps_extra_ones():
    df = pd.DataFrame({"x": [1, 2], "y": [3, 4], "z": [5, 6], "red": [255.0, 0.0], "gt_class": [2, 3], "extra": [1.5, 2.5]})
    out = conform(df)
    assert out["x"].dtype == np.float64
    assert out["red"].dtype == np.uint8 and out["red"].tolist() == [255, 0]
    assert out["gt_class"].dtype == np.int8
    assert out["extra"].tolist() == [1.5, 2.5]


def test_conform_names_the_missing_column():
    with pytest.raises(SchemaError, match="no column z"):
        conform(pd.DataFrame({"x": [1.0], "y": [2.0]}), name="scan.ply")


def test_conform_refuses_lossy_integer_casts():
    with pytest.raises(SchemaError, match="gt_class"):
        conform(pd.DataFrame({"x": [0.0], "y": [0.0], "z": [0.0], "gt_class": [2.5]}))


def test_class_names_cover_every_code():
    assert CLASS_NAMES[PointClass.WALL] == "wall"
    assert CLASS_NAMES[-1] == "unlabelled"


def test_point_table_round_trip_keeps_float64_georeferenced_coordinates(tmp_path):
    x = np.array([690000.123456789, 690001.987654321])
    df = pd.DataFrame({"x": x, "y": [5335000.000001, 5335000.5], "z": [512.25, 513.0], "gt_space": [3, -1]})
    path = tmp_path / "points.parquet"
    write_points(path, df)
    back = read_points(path)
    assert back["x"].to_numpy().tobytes() == x.tobytes()
    assert back["gt_space"].dtype == np.int32 and back["gt_space"].tolist() == [3, -1]


def test_read_points_names_a_missing_required_column(tmp_path):
    path = tmp_path / "p.parquet"
    write_points(path, pd.DataFrame({"x": [0.0], "y": [0.0], "z": [0.0]}))
    with pytest.raises(SchemaError, match="no column class"):
        read_points(path, required=("x", "y", "z", "class"))


def test_read_points_on_a_missing_or_corrupt_file(tmp_path):
    with pytest.raises(ScanReadError, match="does not exist"):
        read_points(tmp_path / "nope.parquet")
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not parquet at all")
    with pytest.raises(ScanReadError, match="not a readable Parquet"):
        read_points(bad)


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out" / "model.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_atomic_path_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "m.json"
    write_json(target, {"a": 1})
    with pytest.raises(ValueError):
        write_json(target, {"a": float("nan")})
    assert read_json(target) == {"a": 1}


def test_write_json_accepts_numpy_values(tmp_path):
    write_json(tmp_path / "m.json", {"n": np.int64(3), "f": np.float32(0.5), "a": np.arange(2)})
    assert read_json(tmp_path / "m.json") == {"n": 3, "f": 0.5, "a": [0, 1]}


def test_stage_params_reads_groups_and_fails_loudly(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("subsample:\n  cell: 0.05\ndatasets:\n  demo: {unit_scale: 1.0}\nseed: 7\n")
    p = stage_params("subsample", path)
    assert p.cell == 0.05 and p["cell"] == 0.05
    assert stage_params("datasets.demo", path).unit_scale == 1.0
    assert stage_params("seed", path) == 7
    with pytest.raises(ParamsError, match="subsample.radius"):
        p.radius
    with pytest.raises(ParamsError, match="no remove_noise"):
        stage_params("remove_noise", path)


def test_atomic_dir_replaces_the_folder_whole_or_not_at_all(tmp_path):
    from orthobim.io import atomic_dir

    target = tmp_path / "raw"
    target.mkdir()
    (target / "stale.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_dir(target) as fresh:
            (fresh / "new.txt").write_text("half")
            raise RuntimeError("interrupted")
    assert sorted(p.name for p in target.iterdir()) == ["stale.txt"]
    with atomic_dir(target) as fresh:
        (fresh / "new.txt").write_text("done")
    assert sorted(p.name for p in target.iterdir()) == ["new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["raw"]


def test_written_files_are_readable_by_others(tmp_path):
    write_json(tmp_path / "m.json", {"a": 1})
    assert (tmp_path / "m.json").stat().st_mode & 0o044 == 0o044
