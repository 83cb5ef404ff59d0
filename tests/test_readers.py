"""What every reader does the same way: labels, unit_scale, bad input, dataset folders, the stage.

The round trip of each format is in test_readers_formats.py; the reference cloud and the
writers of every format in scan_writers.py.
"""

from __future__ import annotations

import doctest
import importlib
import json
import logging
import pkgutil
import subprocess
import sys
from pathlib import Path

import laspy
import numpy as np
import pandas as pd
import plyfile
import pytest
from pypcd4 import Encoding, PointCloud
from scan_writers import (
    GEO, GT, INSTANCE, INTENSITY, N, RGB, ROWS_XYZ,
    faces, reference_ply_fields, rgb, write_e57, write_las, write_ply, write_text, xyz,
)

from orthobim import readers
from orthobim.errors import EmptyInputError, OrthobimError, ParamsError, ScanReadError, SchemaError
from orthobim.io import read_points
from orthobim.readers import (
    S3DIS_TO_CLASS,
    SCAN_SUFFIXES,
    ingest,
    read_scan,
    read_scan_dir,
    navvis_to_class,
    s3dis_to_class,
    scan_files,
)
from orthobim.schema import PointClass

REPO = Path(__file__).resolve().parents[1]
STAGE = REPO / "stages" / "ingest.py"
REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"

# --------------------------------------------------------------------------------------------
# labels and unit_scale


def test_s3dis_mapping_is_the_papers():
    expected = {0: "CEILING", 1: "FLOOR", 2: "WALL", 3: "WALL", 4: "WALL", 5: "WALL", 6: "WALL",
                7: "CLUTTER", 8: "CLUTTER", 9: "CLUTTER", 10: "CLUTTER", 11: "WALL", 12: "CLUTTER"}
    assert {k: v.name for k, v in S3DIS_TO_CLASS.items()} == expected
    np.testing.assert_array_equal(s3dis_to_class(np.arange(13.0)), [int(PointClass[expected[i]]) for i in range(13)])


@pytest.mark.parametrize(
    "ids, phrase",
    [([0, 1, 13, 255, 13], "ids 13, 255 that are not S3DIS classes"), ([0, -1], "ids -1 that"),
     ([0.0, 2.5], "not whole numbers"), ([0.0, np.nan], "not whole numbers")],
)
def test_s3dis_unknown_ids_are_named(ids, phrase):
    with pytest.raises(SchemaError, match=phrase):
        s3dis_to_class(np.array(ids), "room.ply field class")


def test_s3dis_labels_on_a_file_without_them(tmp_path):
    path = write_ply(tmp_path / "a.ply", {"x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2], "instance": INSTANCE})
    with pytest.raises(SchemaError, match="labels is s3dis but a.ply has no class, label or classification field"):
        read_scan(path, labels="s3dis")
    text = write_text(tmp_path / "b.txt", [r + list(c) for r, c in zip(ROWS_XYZ, RGB)])
    with pytest.raises(SchemaError, match="has no class, label or classification"):
        read_scan(text, labels="s3dis")


def test_unknown_s3dis_ids_in_a_file(tmp_path):
    fields = reference_ply_fields()
    fields["class"] = np.full(N, 13, dtype=np.uint8)
    with pytest.raises(SchemaError, match="a.ply field class holds ids 13 that are not S3DIS classes"):
        read_scan(write_ply(tmp_path / "a.ply", fields), labels="s3dis")


def test_navvis_instances_are_clutter_and_the_background_structure(tmp_path):
    fields = {"x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2], "label": (np.arange(N) % 3).astype(np.uint32)}
    points = read_scan(write_ply(tmp_path / "a.ply", fields), labels="navvis")
    expected = np.where(np.arange(N) % 3 == 0, int(PointClass.STRUCTURE), int(PointClass.CLUTTER))
    np.testing.assert_array_equal(points["gt_class"], expected)
    assert points["gt_class"].dtype == np.int8 and "label" in points.columns  # the instances stay beside it
    with pytest.raises(SchemaError, match="labels is navvis but b.ply has no class, label"):
        read_scan(write_ply(tmp_path / "b.ply", {k: fields[k] for k in "xyz"}), labels="navvis")


@pytest.mark.parametrize("ids", [[0, -1], [0.0, 1.5], [0.0, np.nan]])
def test_navvis_ids_that_are_no_instances_are_refused(ids):
    with pytest.raises(SchemaError, match="room.pcd field label has 1 values that are not whole numbers >= 0"):
        navvis_to_class(np.array(ids), "room.pcd field label")


@pytest.mark.parametrize("scale", [0.001, 0.3048, 2])
def test_unit_scale_multiplies_coordinates(tmp_path, scale):
    path = write_text(tmp_path / "mm.xyz", ROWS_XYZ)
    np.testing.assert_array_equal(xyz(read_scan(path, unit_scale=scale)), GEO * scale)


@pytest.mark.parametrize("scale", [0, -1.0, float("nan"), float("inf"), "1e-3", None, True])
def test_invalid_unit_scale(tmp_path, scale):
    path = write_text(tmp_path / "a.xyz", ROWS_XYZ)
    with pytest.raises(ParamsError, match="unit_scale must be"):
        read_scan(path, unit_scale=scale)


def test_invalid_labels(tmp_path):
    with pytest.raises(ParamsError, match="labels must be one of none, s3dis, navvis"):
        read_scan(write_text(tmp_path / "a.xyz", ROWS_XYZ), labels="scannet")


# --------------------------------------------------------------------------------------------
# bad input: one clear error each


def _cut(path: Path, fraction: float = 0.5) -> Path:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])
    return path


def _random(path: Path) -> Path:
    path.write_bytes(np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    return path


def _big_ply(path: Path, text: bool) -> Path:
    n = 2000
    fields = {"x": np.arange(n, dtype=np.float64), "y": np.ones(n), "z": np.zeros(n)}
    return write_ply(path, fields, text=text)


def _las_cut_at_record(path: Path) -> Path:
    write_las(path)
    data = path.read_bytes()
    record = laspy.read(str(path)).point_format.size
    path.write_bytes(data[: len(data) - 5 * record])
    return path


def _pcd_cut_at_record(path: Path) -> Path:
    PointCloud.from_xyz_points(GEO.astype(np.float32)).save(path, encoding=Encoding.BINARY)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 3 * 12])
    return path


BAD_INPUTS = {
    "missing file": (lambda d: d / "nope.ply", ScanReadError, "nope.ply does not exist"),
    "unknown extension": (lambda d: _random(d / "scan.obj"), ScanReadError, r"unknown scan format \.obj; supported: \.ply, \.pcd"),
    "PLY cut in half": (lambda d: _cut(_big_ply(d / "a.ply", text=False)), ScanReadError, "a.ply is not a readable PLY file .*early end-of-file"),
    "ASCII PLY cut in half": (lambda d: _cut(_big_ply(d / "a.ply", text=True)), ScanReadError, "a.ply is truncated: its header declares 2,000 points"),
    "random bytes PLY": (lambda d: _random(d / "a.ply"), ScanReadError, "a.ply is not a readable PLY file"),
    "random bytes LAS": (lambda d: _random(d / "a.las"), ScanReadError, "a.las is not a readable LAS/LAZ file .*file signature"),
    "truncated LAZ": (lambda d: _cut(write_las(d / "a.laz")), ScanReadError, "a.laz is not a readable LAS/LAZ file"),
    "LAS cut at a record": (lambda d: _las_cut_at_record(d / "a.las"), ScanReadError, "a.las is truncated: its header declares 13 points but it holds 8"),
    "garbage E57": (lambda d: _random(d / "a.e57"), ScanReadError, "a.e57 is not a readable E57 file"),
    "truncated E57": (lambda d: _cut(write_e57(d / "a.e57", [{"xyz": GEO}])), ScanReadError, "a.e57 is not a readable E57 file"),
    "garbage PCD": (lambda d: _random(d / "a.pcd"), ScanReadError, "a.pcd is not a readable PCD file"),
    "PCD cut at a record": (lambda d: _pcd_cut_at_record(d / "a.pcd"), ScanReadError, "a.pcd is truncated: its header declares 13 points but it holds 10"),
    "non-numeric text row": (lambda d: _text(d / "a.txt", "1 2 3\n4 5 6\n7 abc 9\n"), ScanReadError, r"a.txt line 3 is not numeric \('7 abc 9'\)"),
    "ragged text rows": (lambda d: _text(d / "a.txt", "1 2 3\n4 5 6 7\n"), ScanReadError, "a.txt has rows of different lengths"),
    "binary named .txt": (lambda d: _random(d / "a.txt"), ScanReadError, "a.txt is not a text file"),
    "five columns without header": (lambda d: _text(d / "a.xyz", "1 2 3 4 5\n"), SchemaError, "a.xyz has 5 columns and no header line"),
    "header does not fit the rows": (lambda d: _text(d / "a.csv", "x,y,z\n1,2,3,4\n"), SchemaError, "its header names 3 columns"),
    "bad Parquet": (lambda d: _random(d / "a.parquet"), ScanReadError, "a.parquet is not a readable Parquet file"),
    "PLY without x y z": (lambda d: write_ply(d / "a.ply", {"a": np.ones(3), "b": np.ones(3), "c": np.ones(3)}), SchemaError, r"a.ply has no x, y, z \(its vertex properties are: a, b, c\)"),
    "PLY without vertices": (lambda d: write_ply_faces_only(d / "a.ply"), SchemaError, r"a.ply has no vertex element \(it has: face\)"),
    "PLY of 0 points": (lambda d: write_ply(d / "a.ply", {"x": np.ones(0), "y": np.ones(0), "z": np.ones(0)}), EmptyInputError, "a.ply holds no points"),
    "ASCII PLY of 0 points": (lambda d: write_ply(d / "a.ply", {"x": np.ones(0), "y": np.ones(0), "z": np.ones(0)}, text=True), EmptyInputError, "a.ply holds no points"),
    "empty text": (lambda d: _text(d / "a.xyz", ""), EmptyInputError, "a.xyz holds no points"),
    "header only CSV": (lambda d: _text(d / "a.csv", "x,y,z\n"), EmptyInputError, "a.csv holds no points"),
    "LAS of 0 points": (lambda d: write_las(d / "a.las", n=0), EmptyInputError, "a.las holds no points"),
    "Parquet of 0 points": (lambda d: _parquet(d / "a.parquet", pd.DataFrame({"x": [], "y": [], "z": []})), EmptyInputError, "a.parquet holds no points"),
    "all coordinates NaN or inf": (lambda d: _text(d / "a.xyz", "nan 1 2\n1 inf 2\n1 2 -inf\n"), EmptyInputError, "all 3 points of a.xyz have NaN or infinite coordinates"),
    "text colours missing in a row": (lambda d: _text(d / "a.txt", "1 2 3 10 20 30\n4 5 6 10 20\n"), SchemaError, "1 points have no valid colour"),
    "coordinate of 1e308": (lambda d: _text(d / "a.xyz", "1 2 3\n1e308 5 6\n"), ScanReadError, r"a.xyz: x reaches 1e\+308 m, beyond 1e\+08 m .*the file is corrupt"),
    "millimetre scan read as metres": (lambda d: write_text(d / "a.xyz", [list(p) for p in GEO * 1000]), ScanReadError, r"a.xyz: y reaches 5.335e\+09 m, .*--unit-scale 0.001"),
}


def _text(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _parquet(path: Path, frame: pd.DataFrame) -> Path:
    frame.to_parquet(path)
    return path


def write_ply_faces_only(path: Path) -> Path:
    plyfile.PlyData([faces()]).write(str(path))
    return path


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_gives_one_clear_error(tmp_path, case):
    make, error, phrase = BAD_INPUTS[case]
    path = make(tmp_path)
    with pytest.raises(error, match=phrase) as info:
        read_scan(path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 600
    assert isinstance(info.value, OrthobimError)


def test_folder_given_as_a_file(tmp_path):
    with pytest.raises(ScanReadError, match="is a folder, not a scan file"):
        read_scan(tmp_path)


def test_nonfinite_points_dropped_counted_and_logged(tmp_path, caplog):
    fields = reference_ply_fields()
    fields["x"] = fields["x"].copy()
    fields["z"] = fields["z"].copy()
    fields["x"][2] = np.nan
    fields["z"][5] = np.inf
    write_ply(tmp_path / "a.ply", fields)
    with caplog.at_level(logging.WARNING, logger="orthobim.readers"):
        points, report = ingest(tmp_path)
    keep = np.setdiff1d(np.arange(N), [2, 5])
    np.testing.assert_array_equal(xyz(points), GEO[keep])
    np.testing.assert_array_equal(rgb(points), RGB[keep])
    assert report["n_points_read"] == N and report["n_dropped_nonfinite"] == 2 and report["n_points"] == N - 2
    assert "a.ply: dropped 2 of 13 points with NaN or infinite coordinates" in caplog.text
    assert [r.levelno for r in caplog.records] == [logging.WARNING]


# --------------------------------------------------------------------------------------------
# dataset folders and the report


def test_scan_dir_ignores_what_is_not_a_scan(tmp_path):
    pd.DataFrame({"x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2], "gt_class": GT}).to_parquet(tmp_path / "scan.parquet")
    (tmp_path / "reference.json").write_text("{}")
    (tmp_path / "README.md").write_text("# a scan\n")
    (tmp_path / "README.txt").write_text("read me\n")
    (tmp_path / "plan.geojson").write_text("{}")
    (tmp_path / "view.png").write_bytes(b"\x89PNG")
    _random(tmp_path / ".hidden.ply")
    (tmp_path / "sub").mkdir()
    _random(tmp_path / "sub" / "other.ply")
    assert [p.name for p in scan_files(tmp_path)] == ["scan.parquet"]
    points, report = ingest(tmp_path)
    np.testing.assert_array_equal(xyz(points), GEO)
    assert report == {
        "n_points_read": N, "n_dropped_nonfinite": 0, "n_points": N, "files": ["scan.parquet"],
        "points_per_file": {"scan.parquet": N},
        "bbox": {"min": GEO.min(axis=0).tolist(), "max": GEO.max(axis=0).tolist()},
        "columns": ["x", "y", "z", "gt_class"], "has_ground_truth": True, "unit_scale": 1.0, "labels": "none",
    }
    json.dumps(report, allow_nan=False)


def test_scan_dir_concatenates_files_in_order(tmp_path, caplog):
    write_text(tmp_path / "b.XYZ", [r + [i] for r, i in zip(ROWS_XYZ[5:], INTENSITY[5:])])
    write_ply(tmp_path / "a.ply", {k: v[:5] for k, v in reference_ply_fields().items()})
    write_e57(tmp_path / "c.e57", [{"xyz": GEO[:2], "intensity": INTENSITY[:2]}, {"xyz": GEO[2:3], "intensity": INTENSITY[2:3]}])
    with caplog.at_level(logging.WARNING, logger="orthobim.readers"):
        points = read_scan_dir(tmp_path, unit_scale=0.5)
    np.testing.assert_array_equal(xyz(points), np.vstack([GEO[:5], GEO[5:], GEO[:3]]) * 0.5)
    np.testing.assert_array_equal(points["intensity"].to_numpy(), np.r_[INTENSITY[:5], INTENSITY[5:], INTENSITY[:3]])
    # a.ply is scan 0, b.XYZ scan 1, the two scans of c.e57 are 2 and 3
    np.testing.assert_array_equal(points["scan"].to_numpy(), [0] * 5 + [1] * 8 + [2, 2, 3])
    assert list(points.columns) == ["x", "y", "z", "intensity", "scan"]
    assert "columns blue, green, instance, red, src_class are not in every scan file" in caplog.text


@pytest.mark.parametrize("layout", ["missing", "empty", "no scans"])
def test_scan_dir_without_scans(tmp_path, layout):
    folder = tmp_path / "raw"
    if layout != "missing":
        folder.mkdir()
    if layout == "no scans":
        (folder / "reference.json").write_text("{}")
    phrase = {"missing": "raw does not exist", "empty": "holds no scan file \\(it is empty\\)",
              "no scans": "holds no scan file \\(it holds only: reference.json\\); supported: .ply"}[layout]
    with pytest.raises(ScanReadError, match=phrase):
        read_scan_dir(folder)


def test_suffixes_are_the_documented_ones():
    assert SCAN_SUFFIXES == (".ply", ".pcd", ".las", ".laz", ".e57", ".xyz", ".txt", ".csv", ".pts", ".parquet")


READER_MODULES = [importlib.import_module(f"orthobim.readers.{m.name}") for m in pkgutil.iter_modules(readers.__path__)]


@pytest.mark.parametrize("module", [readers, *READER_MODULES], ids=lambda m: m.__name__)
def test_docstring_examples(module):
    assert doctest.testmod(module).failed == 0


def test_docstring_examples_are_found():
    """The examples live in the submodules: a doctest run that finds none tests nothing."""
    assert doctest.testmod(readers.labels).attempted >= 1
    assert sum(doctest.testmod(m).attempted for m in READER_MODULES) >= 5


# --------------------------------------------------------------------------------------------
# the ingest stage


PARAMS = "datasets:\n  demo: {unit_scale: 1.0, labels: none}\n  mm: {unit_scale: 0.001, labels: s3dis}\n  bad: {unit_scale: 1e-3, labels: none}\n"


def run_ingest(tmp_path: Path, raw: Path, name: str = "demo") -> tuple[subprocess.CompletedProcess, Path]:
    work = tmp_path / "work"
    work.mkdir()
    (work / "params.yaml").write_text(PARAMS)
    proc = subprocess.run(
        [sys.executable, str(STAGE), "--name", name, str(raw), "out/points.parquet", "out/ingest.json"],
        cwd=work, capture_output=True, text=True, timeout=300,
    )
    return proc, work


def test_stage_writes_points_and_report(tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    write_ply(raw / "room.ply", reference_ply_fields())
    proc, work = run_ingest(tmp_path, raw, name="mm")
    assert proc.returncode == 0, proc.stderr
    points = read_points(work / "out" / "points.parquet")
    np.testing.assert_array_equal(xyz(points), GEO * 0.001)
    np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)
    report = json.loads((work / "out" / "ingest.json").read_text())
    assert report["n_points"] == N and report["files"] == ["room.ply"] and report["has_ground_truth"] is True
    assert report["labels"] == "s3dis" and report["unit_scale"] == 0.001


@pytest.mark.parametrize(
    "case, name, phrase",
    [
        ("PLY cut in half", "demo", "is not a readable PLY file"),
        ("all coordinates NaN or inf", "demo", "have NaN or infinite coordinates"),
        ("PLY without x y z", "demo", "has no x, y, z"),
        ("millimetre scan read as metres", "demo", "a.xyz: y reaches 5.335e+09 m"),
        ("no scans", "demo", "holds no scan file"),
        ("bad unit_scale", "bad", "datasets.bad.unit_scale = '1e-3': must be a number"),
        ("unknown dataset", "nosuch", "params.yaml has no datasets.nosuch"),
    ],
)
def test_stage_fails_with_one_line_and_no_output(tmp_path, case, name, phrase):
    raw = tmp_path / "raw"
    raw.mkdir()
    if case in BAD_INPUTS:
        BAD_INPUTS[case][0](raw)
    elif case != "no scans":
        write_ply(raw / "room.ply", reference_ply_fields())
    proc, work = run_ingest(tmp_path, raw, name=name)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("ingest: error: ") and phrase in lines[0]
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in work.rglob("*")) == ["params.yaml"]  # nothing left behind


# --------------------------------------------------------------------------------------------
# the real scans beside the checkout

real = pytest.mark.skipif(not REAL.is_dir(), reason=f"real scans not found at {REAL}")


@pytest.mark.real
@real
def test_real_s3dis_room():
    points = read_scan(REAL / "s3dis_room_labelled.ply", labels="s3dis")
    assert len(points) == 352_256
    assert set(np.unique(points["gt_class"])) == {0, 1, 2, 3}
    assert {"instance", "src_class"} <= set(points.columns)
    size = xyz(points).max(axis=0) - xyz(points).min(axis=0)
    np.testing.assert_allclose(size, [6.1, 6.4, 3.2], atol=0.1)


@pytest.mark.real
@real
def test_real_navvis_room():
    points = read_scan(REAL / "navvis_office_room.pcd", labels="navvis")
    assert len(points) == 123_692
    assert points["gt_class"].value_counts().to_dict() == {int(PointClass.CLUTTER): 64_369, int(PointClass.STRUCTURE): 59_323}
    # 13 object instances, ids 1..16 with gaps; the background is 0
    assert np.unique(points.loc[points["gt_class"] == PointClass.CLUTTER, "label"]).tolist() == [1, 2, 4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 16]
    assert set(points.loc[points["gt_class"] == PointClass.STRUCTURE, "label"]) == {0}


@pytest.mark.real
@real
@pytest.mark.parametrize(
    "name, n, intensity",
    [("sample1.ply", 76_738, True), ("sample2.ply", 137_623, True), ("registration_1.ply", 86_650, False)],
)
def test_real_floor_scans(name, n, intensity):
    points = read_scan(REAL / name)
    assert len(points) == n
    assert np.isfinite(xyz(points)).all() and points["x"].dtype == np.float64
    assert {"red", "green", "blue"} <= set(points.columns)
    assert ("intensity" in points.columns) == intensity
    assert rgb(points).max() > 200  # colours kept, not darkened
