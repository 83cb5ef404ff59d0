"""Round trips of every scan format through tmp_path: PLY, PCD, LAS/LAZ, E57, text, Parquet.

The files are written with each format's own library (see :mod:`scan_writers`) and read back
exactly.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pye57
import pytest
from pypcd4 import Encoding, PointCloud
from scan_writers import (
    GEO, GT, INSTANCE, INTENSITY, LAS_GEO, N, RGB, ROWS_XYZ, S3DIS_IDS,
    faces, reference_ply_fields, rgb, write_e57, write_las, write_ply, write_text, xyz,
)

from orthobim.errors import ScanReadError
from orthobim.readers import ingest, read_scan

# --------------------------------------------------------------------------------------------
# PLY


@pytest.mark.parametrize("text", [False, True], ids=["binary", "ascii"])
def test_ply_round_trip_with_extra_fields(tmp_path, text):
    path = write_ply(tmp_path / "room.ply", reference_ply_fields(), text=text)
    points = read_scan(path)
    np.testing.assert_array_equal(xyz(points), GEO)
    np.testing.assert_array_equal(rgb(points), RGB)
    np.testing.assert_array_equal(points["intensity"].to_numpy(), INTENSITY)
    assert points["intensity"].dtype == np.float32 and points["red"].dtype == np.uint8
    # a source field named like the pipeline's own `class` is kept under another name
    assert "class" not in points.columns
    np.testing.assert_array_equal(points["src_class"].to_numpy(), S3DIS_IDS)
    np.testing.assert_array_equal(points["instance"].to_numpy(), INSTANCE)
    assert "gt_class" not in points.columns


@pytest.mark.parametrize("text", [False, True], ids=["binary", "ascii"])
def test_ply_s3dis_labels(tmp_path, text):
    path = write_ply(tmp_path / "room.ply", reference_ply_fields(), text=text)
    points = read_scan(path, labels="s3dis")
    assert points["gt_class"].dtype == np.int8
    np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)
    assert list(points.columns[:8]) == ["x", "y", "z", "intensity", "red", "green", "blue", "gt_class"]


@pytest.mark.parametrize(
    "layout",
    ["binary_big_endian", "ascii_faces_after", "ascii_faces_before", "binary_faces_after"],
)
def test_ply_layouts_read_the_same(tmp_path, layout):
    """Big-endian, and meshes whose vertex element is not alone (the ASCII fast path and
    plyfile's reader must agree)."""
    fields = reference_ply_fields()
    if layout == "binary_big_endian":
        path = write_ply(tmp_path / "a.ply", fields, byte_order=">")
    else:
        where = {"before": [faces()], "after": []} if layout.endswith("before") else {"after": [faces()]}
        path = write_ply(tmp_path / "a.ply", fields, text=layout.startswith("ascii"), **where)
    points = read_scan(path, labels="s3dis")
    np.testing.assert_array_equal(xyz(points), GEO)
    np.testing.assert_array_equal(rgb(points), RGB)
    np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)


def test_ply_16bit_and_rgb_alias_colours(tmp_path):
    fields = {
        "X": GEO[:, 0].astype(np.float32), "Y": GEO[:, 1].astype(np.float32), "Z": GEO[:, 2].astype(np.float32),
        "r": RGB[:, 0].astype(np.uint16) * 257, "g": RGB[:, 1].astype(np.uint16) * 257, "b": RGB[:, 2].astype(np.uint16) * 257,
        "Intensity": INTENSITY,
    }
    points = read_scan(write_ply(tmp_path / "a.PLY", fields))
    np.testing.assert_array_equal(rgb(points), RGB)
    # float32 coordinates are widened, not re-rounded
    np.testing.assert_array_equal(xyz(points), GEO.astype(np.float32).astype(np.float64))
    assert points["x"].dtype == np.float64


def test_ply_float_colours_in_unit_range(tmp_path):
    fields = {"x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2],
              "red": RGB[:, 0] / 255.0, "green": RGB[:, 1] / 255.0, "blue": RGB[:, 2] / 255.0}
    points = read_scan(write_ply(tmp_path / "a.ply", fields))
    np.testing.assert_array_equal(rgb(points), RGB)


# --------------------------------------------------------------------------------------------
# PCD


@pytest.mark.parametrize("encoding", [Encoding.BINARY, Encoding.BINARY_COMPRESSED])
def test_pcd_round_trip(tmp_path, encoding):
    cloud = PointCloud.from_points(
        [GEO[:, 0], GEO[:, 1], GEO[:, 2], PointCloud.encode_rgb(RGB), INTENSITY, S3DIS_IDS.astype(np.uint32),
         np.linspace(0, 1, N).astype(np.float32)],
        ("x", "y", "z", "rgb", "intensity", "label", "curvature"),
        (np.float64, np.float64, np.float64, np.float32, np.float32, np.uint32, np.float32),
    )
    path = tmp_path / "scan.pcd"
    cloud.save(path, encoding=encoding)
    points = read_scan(path, labels="s3dis")
    np.testing.assert_array_equal(xyz(points), GEO)
    np.testing.assert_array_equal(rgb(points), RGB)
    np.testing.assert_array_equal(points["intensity"].to_numpy(), INTENSITY)
    np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)
    np.testing.assert_array_equal(points["label"].to_numpy(), S3DIS_IDS)
    np.testing.assert_array_equal(points["curvature"].to_numpy(), np.linspace(0, 1, N).astype(np.float32))


def test_pcd_ascii_float32(tmp_path):
    local = np.column_stack([np.arange(N) * 0.5, np.arange(N) * -1.25, np.full(N, 2.75)]).astype(np.float32)
    path = tmp_path / "scan.pcd"
    PointCloud.from_xyzi_points(np.column_stack([local, INTENSITY])).save(path, encoding=Encoding.ASCII)
    points = read_scan(path)
    np.testing.assert_array_equal(xyz(points), local.astype(np.float64))
    np.testing.assert_array_equal(points["intensity"].to_numpy(), INTENSITY)


# --------------------------------------------------------------------------------------------
# LAS / LAZ


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_round_trip(tmp_path, suffix):
    points = read_scan(write_las(tmp_path / f"scan{suffix}"))
    np.testing.assert_array_equal(xyz(points), LAS_GEO)
    assert points["x"].dtype == np.float64
    np.testing.assert_array_equal(rgb(points), RGB)  # 16-bit -> 8-bit
    np.testing.assert_array_equal(points["intensity"].to_numpy(), np.arange(N) * 1000.0)
    np.testing.assert_array_equal(points["las_class"].to_numpy(), S3DIS_IDS)
    np.testing.assert_array_equal(points["instance"].to_numpy(), INSTANCE)  # extra bytes


def test_las_without_colour_and_8bit_colours(tmp_path):
    plain = read_scan(write_las(tmp_path / "a.las", point_format=1))
    assert not {"red", "green", "blue"} & set(plain.columns)
    np.testing.assert_array_equal(xyz(plain), LAS_GEO)
    # some writers put 8-bit values in LAS's 16-bit fields: they are kept, not darkened
    eight = read_scan(write_las(tmp_path / "b.las", colours16=False))
    np.testing.assert_array_equal(rgb(eight), RGB)


def test_las_classification_as_s3dis_labels(tmp_path):
    points = read_scan(write_las(tmp_path / "a.laz"), labels="s3dis")
    np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)


# --------------------------------------------------------------------------------------------
# E57


def test_e57_two_scans_poses_applied(tmp_path):
    """Written with pye57's own writer; each scan's pose moves it to known world coordinates."""
    path = tmp_path / "site.e57"
    local0 = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [0.5, 0.25, -1.0]])
    local1 = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 1.0, 0.5]])
    quarter = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]  # 90 degrees about z
    with pye57.E57(str(path), mode="w") as e57:
        for local, rotation, translation, colour in [
            (local0, [1.0, 0.0, 0.0, 0.0], [690000.5, 5335000.25, 100.0], 10),
            (local1, quarter, [690010.0, 5335020.0, 101.5], 200),
        ]:
            e57.write_scan_raw(
                {"cartesianX": local[:, 0], "cartesianY": local[:, 1], "cartesianZ": local[:, 2],
                 "intensity": np.array([0.25, 0.5, 0.75]),
                 "colorRed": np.full(3, colour, np.uint8), "colorGreen": np.full(3, colour + 1, np.uint8),
                 "colorBlue": np.full(3, colour + 2, np.uint8)},
                rotation=np.array(rotation), translation=np.array(translation),
            )
    points = read_scan(path)
    world = np.array([
        [690000.5, 5335000.25, 100.0], [690001.5, 5335002.25, 103.0], [690001.0, 5335000.5, 99.0],
        [690010.0, 5335021.0, 101.5], [690008.0, 5335020.0, 101.5], [690009.0, 5335021.0, 102.0],
    ])
    np.testing.assert_array_equal(xyz(points)[:3], world[:3])  # identity rotation: exact
    np.testing.assert_allclose(xyz(points)[3:], world[3:], rtol=0, atol=1e-6)
    assert points["scan"].dtype == np.int16
    np.testing.assert_array_equal(points["scan"].to_numpy(), [0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(points["intensity"].to_numpy(), np.tile(np.float32([0.25, 0.5, 0.75]), 2))
    np.testing.assert_array_equal(rgb(points)[3], [200, 201, 202])


def test_e57_doubles_16bit_colours_invalid_and_spherical(tmp_path, caplog):
    path = write_e57(tmp_path / "geo.e57", [
        {"xyz": GEO[:4], "intensity": INTENSITY[:4], "rgb": RGB[:4].astype(np.uint16) * 257, "colour_max": 65535,
         "invalid": [0, 0, 2, 0]},
        {"xyz": [[2.0, 0.0, 0.0], [1.0, math.pi / 2, 0.0], [3.0, 0.0, math.pi / 2]], "coords": "spherical",
         "intensity": [1.0, 2.0, 3.0], "rgb": [[1, 2, 3]] * 3, "colour_max": 65535,
         "rotation": [1.0, 0.0, 0.0, 0.0], "translation": [690000.0, 5335000.0, 0.0]},
    ])
    with caplog.at_level(logging.WARNING, logger="orthobim.readers"):
        points, report = ingest_file(path)
    keep = [0, 1, 3]  # the point flagged invalid is dropped and counted
    np.testing.assert_array_equal(xyz(points)[:3], GEO[keep])
    np.testing.assert_array_equal(rgb(points)[:3], RGB[keep])
    np.testing.assert_array_equal(points["intensity"].to_numpy()[:3], INTENSITY[keep])
    np.testing.assert_allclose(
        xyz(points)[3:], [[690002.0, 5335000.0, 0.0], [690000.0, 5335001.0, 0.0], [690000.0, 5335000.0, 3.0]],
        rtol=0, atol=1e-9,
    )
    np.testing.assert_array_equal(points["scan"].to_numpy(), [0, 0, 0, 1, 1, 1])
    assert report["n_points_read"] == 7 and report["n_dropped_nonfinite"] == 1
    assert "geo.e57: dropped 1 of 7 points" in caplog.text


def ingest_file(path: Path, **kwargs):
    return ingest(path.parent, **kwargs)


# --------------------------------------------------------------------------------------------
# text




@pytest.mark.parametrize(
    "flavour, labels, has",
    [
        ("xyz", "none", set()),
        ("xyzi", "none", {"intensity"}),
        ("s3dis_rgb", "none", {"rgb"}),
        ("pts", "none", {"intensity", "rgb"}),
        ("s3dis_labels", "s3dis", {"rgb", "gt"}),
        ("csv_header", "s3dis", {"rgb", "intensity", "gt"}),
        ("cloudcompare_header", "none", {"rgb"}),
        ("csv_no_header", "none", {"rgb"}),
        ("tabs_crlf", "none", {"intensity"}),
    ],
)
def test_text_flavours(tmp_path, flavour, labels, has):
    rows = {
        "xyz": (ROWS_XYZ, {}),
        "xyzi": ([r + [i] for r, i in zip(ROWS_XYZ, INTENSITY)], {}),
        "s3dis_rgb": ([r + list(c) for r, c in zip(ROWS_XYZ, RGB)], {}),
        "pts": ([r + [i] + list(c) for r, c, i in zip(ROWS_XYZ, RGB, INTENSITY)], {"first": str(N)}),
        "s3dis_labels": ([r + list(c) + [k] for r, c, k in zip(ROWS_XYZ, RGB, S3DIS_IDS)], {}),
        "csv_header": ([r + list(c) + [i, k] for r, c, i, k in zip(ROWS_XYZ, RGB, INTENSITY, S3DIS_IDS)],
                       {"header": "X,Y,Z,Red,Green,Blue,Intensity,Label", "sep": ","}),
        "cloudcompare_header": ([r + list(c) for r, c in zip(ROWS_XYZ, RGB)], {"header": "//X Y Z R G B"}),
        "csv_no_header": ([r + list(c) for r, c in zip(ROWS_XYZ, RGB)], {"sep": ", "}),
        "tabs_crlf": ([r + [i] for r, i in zip(ROWS_XYZ, INTENSITY)], {"sep": "\t"}),
    }[flavour]
    suffix = {"pts": ".pts", "csv_header": ".csv", "csv_no_header": ".csv", "xyz": ".xyz"}.get(flavour, ".txt")
    path = write_text(tmp_path / f"scan{suffix}", rows[0], **rows[1])
    if flavour == "tabs_crlf":
        path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    points = read_scan(path, labels=labels)
    np.testing.assert_array_equal(xyz(points), GEO)
    assert ("intensity" in points.columns) == ("intensity" in has)
    if "intensity" in has:
        np.testing.assert_array_equal(points["intensity"].to_numpy(), INTENSITY)
    assert ("red" in points.columns) == ("rgb" in has)
    if "rgb" in has:
        np.testing.assert_array_equal(rgb(points), RGB)
    if "gt" in has:
        np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)
    assert len(points.columns) == 3 + len(has & {"intensity"}) + 3 * ("rgb" in has) + 2 * ("gt" in has)


def test_pts_with_several_scans(tmp_path):
    rows = [r + [i] + list(c) for r, c, i in zip(ROWS_XYZ, RGB, INTENSITY)]
    text = "\n".join([str(5), *(" ".join(map(str, r)) for r in rows[:5]), str(8), *(" ".join(map(str, r)) for r in rows[5:])])
    path = tmp_path / "two.pts"
    path.write_text(text + "\n")
    points = read_scan(path)
    np.testing.assert_array_equal(xyz(points), GEO)
    np.testing.assert_array_equal(rgb(points), RGB)


def test_pts_shorter_than_declared_is_truncated(tmp_path):
    path = write_text(tmp_path / "a.pts", [r + [1.0, 2, 3, 4] for r in ROWS_XYZ], first=str(N + 5))
    with pytest.raises(ScanReadError, match="truncated: its header declares 18 points but it holds 13"):
        read_scan(path)


def test_text_of_ten_thousand_rows_is_parsed_by_pandas(tmp_path):
    rng = np.random.default_rng(7)
    cloud = rng.random((10_000, 3)) * 100 + [690000, 5335000, 0]
    path = tmp_path / "big.xyz"
    np.savetxt(path, cloud, fmt="%.17g")
    np.testing.assert_array_equal(xyz(read_scan(path)), cloud)


# --------------------------------------------------------------------------------------------
# Parquet


def test_parquet_round_trip(tmp_path):
    frame = pd.DataFrame({
        "x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2], "intensity": INTENSITY,
        "red": RGB[:, 0], "green": RGB[:, 1], "blue": RGB[:, 2],
        "class": S3DIS_IDS, "instance": INSTANCE, "gt_space": np.arange(N, dtype=np.int32),
    })
    frame.to_parquet(tmp_path / "scan.parquet")
    points = read_scan(tmp_path / "scan.parquet", labels="s3dis")
    np.testing.assert_array_equal(xyz(points), GEO)
    np.testing.assert_array_equal(rgb(points), RGB)
    np.testing.assert_array_equal(points["gt_class"].to_numpy(), GT)
    np.testing.assert_array_equal(points["src_class"].to_numpy(), S3DIS_IDS)
    np.testing.assert_array_equal(points["gt_space"].to_numpy(), np.arange(N))  # ground truth is kept
    assert points["gt_space"].dtype == np.int32
