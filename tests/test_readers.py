"""Round trips of every scan format through tmp_path, label mapping, bad input, the ingest stage.

Each writer is the format's own library (plyfile, pypcd4, laspy, pye57/libE57, pandas), so a
test fails if the reader disagrees with how the format is really written. Coordinates are
georeferenced (690000.123, 5335000.456) and compared exactly: a float32 anywhere would lose
their centimetres.
"""

from __future__ import annotations

import doctest
import json
import logging
import math
import subprocess
import sys
import uuid
from pathlib import Path

import laspy
import numpy as np
import pandas as pd
import plyfile
import pye57
import pytest
from pye57 import libe57
from pypcd4 import Encoding, PointCloud

from orthobim import readers
from orthobim.errors import EmptyInputError, OrthobimError, ParamsError, ScanReadError, SchemaError
from orthobim.io import read_points
from orthobim.readers import (
    S3DIS_TO_CLASS,
    SCAN_SUFFIXES,
    ingest,
    read_scan,
    read_scan_dir,
    s3dis_to_class,
    scan_files,
)
from orthobim.schema import PointClass

REPO = Path(__file__).resolve().parents[1]
STAGE = REPO / "stages" / "ingest.py"
REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"

# --------------------------------------------------------------------------------------------
# the reference cloud: 13 points, one per S3DIS class

N = 13
GEO = np.column_stack([
    690000.123 + np.arange(N) * 0.731,
    5335000.456 - np.arange(N) * 1.5,
    10.0 + np.arange(N) * 0.0625,
])
# LAS stores integers: multiples of its scale, 2**-10 m, survive x = X * scale + offset exactly
LAS_SCALE = 2.0**-10
LAS_GEO = np.column_stack([
    690000.0 + np.arange(N) * 0.125 + 0.0009765625,
    5335000.0 + np.arange(N) * 1.5,
    10.0 + np.arange(N) * 0.0625,
])
INTENSITY = (np.arange(N) * 10.5).astype(np.float32)
RGB = np.column_stack([np.arange(N) * 19 % 256, 255 - np.arange(N) * 7, np.arange(N) * 3 + 100]).astype(np.uint8)
S3DIS_IDS = np.arange(N, dtype=np.uint8)  # 0..12
GT = np.array([0, 1, 2, 2, 2, 2, 2, 3, 3, 3, 3, 2, 3], dtype=np.int8)
INSTANCE = (np.arange(N) * 7).astype(np.int32)


def xyz(points: pd.DataFrame) -> np.ndarray:
    return points[["x", "y", "z"]].to_numpy()


def rgb(points: pd.DataFrame) -> np.ndarray:
    return points[["red", "green", "blue"]].to_numpy()


# --------------------------------------------------------------------------------------------
# writers


def write_ply(path: Path, fields: dict[str, np.ndarray], text: bool = False, byte_order: str = "<", before=(), after=()) -> Path:
    n = len(next(iter(fields.values())))
    vertex = np.empty(n, dtype=[(name, values.dtype) for name, values in fields.items()])
    for name, values in fields.items():
        vertex[name] = values
    elements = [*before, plyfile.PlyElement.describe(vertex, "vertex"), *after]
    plyfile.PlyData(elements, text=text, byte_order=byte_order).write(str(path))
    return path


def faces() -> plyfile.PlyElement:
    face = np.empty(2, dtype=[("vertex_indices", "O")])
    face["vertex_indices"] = [np.array([0, 1, 2], dtype=np.int32), np.array([2, 3, 4], dtype=np.int32)]
    return plyfile.PlyElement.describe(face, "face")


def reference_ply_fields() -> dict[str, np.ndarray]:
    return {
        "x": GEO[:, 0], "y": GEO[:, 1], "z": GEO[:, 2],
        "red": RGB[:, 0], "green": RGB[:, 1], "blue": RGB[:, 2],
        "scalar_Intensity": INTENSITY, "class": S3DIS_IDS, "instance": INSTANCE,
    }


def write_text(path: Path, rows: list[list], header: str | None = None, sep: str = " ", first: str | None = None) -> Path:
    lines = [first] if first is not None else []
    if header is not None:
        lines.append(header)
    lines += [sep.join(repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_las(path: Path, point_format: int = 3, colours16: bool = True, n: int = N) -> Path:
    header = laspy.LasHeader(point_format=point_format, version="1.2")
    header.scales = np.array([LAS_SCALE] * 3)
    header.offsets = np.array([690000.0, 5335000.0, 0.0])
    header.add_extra_dim(laspy.ExtraBytesParams(name="instance", type=np.int32))
    las = laspy.LasData(header)
    las.x, las.y, las.z = LAS_GEO[:n, 0], LAS_GEO[:n, 1], LAS_GEO[:n, 2]
    las.intensity = (np.arange(n) * 1000).astype(np.uint16)
    las.classification = S3DIS_IDS[:n]
    las.instance = INSTANCE[:n]
    if point_format in (2, 3, 5, 7, 8):
        scale = 256 if colours16 else 1
        las.red, las.green, las.blue = (RGB[:n, i].astype(np.uint16) * scale for i in range(3))
    las.write(str(path))
    return path


def write_e57(path: Path, scans: list[dict]) -> Path:
    """An E57 file written with libE57 directly: double coordinates, any colour range, poses,
    cartesian or spherical scans, invalid states (pye57's own writer stores float32 only)."""
    with pye57.E57(str(path), mode="w") as e57:
        imf = e57.image_file
        for index, scan in enumerate(scans):
            node = libe57.StructureNode(imf)
            node.set("guid", libe57.StringNode(imf, "{%s}" % uuid.uuid4()))
            node.set("name", libe57.StringNode(imf, f"scan {index}"))
            if "rotation" in scan:
                pose = libe57.StructureNode(imf)
                node.set("pose", pose)
                rotation = libe57.StructureNode(imf)
                for key, value in zip("wxyz", scan["rotation"]):
                    rotation.set(key, libe57.FloatNode(imf, float(value)))
                pose.set("rotation", rotation)
                translation = libe57.StructureNode(imf)
                for key, value in zip("xyz", scan["translation"]):
                    translation.set(key, libe57.FloatNode(imf, float(value)))
                pose.set("translation", translation)
            prototype = libe57.StructureNode(imf)
            data = {}
            coords = scan.get("coords", "cartesian")
            names = ("cartesianX", "cartesianY", "cartesianZ") if coords == "cartesian" else (
                "sphericalRange", "sphericalAzimuth", "sphericalElevation")
            for name, values in zip(names, np.asarray(scan["xyz"], dtype=np.float64).T):
                low, high = float(values.min()), float(values.max())
                prototype.set(name, libe57.FloatNode(imf, low, libe57.E57_DOUBLE, low, high))
                data[name] = np.ascontiguousarray(values)
            if "intensity" in scan:
                prototype.set("intensity", libe57.FloatNode(imf, 0.0, libe57.E57_SINGLE, 0.0, 1000.0))
                data["intensity"] = np.asarray(scan["intensity"], dtype=np.float32)
            if "rgb" in scan:
                top = scan.get("colour_max", 255)
                for i, name in enumerate(("colorRed", "colorGreen", "colorBlue")):
                    prototype.set(name, libe57.IntegerNode(imf, 0, 0, top))
                    data[name] = np.ascontiguousarray(np.asarray(scan["rgb"])[:, i], dtype=np.uint16)
            if "invalid" in scan:
                name = "cartesianInvalidState" if coords == "cartesian" else "sphericalInvalidState"
                prototype.set(name, libe57.IntegerNode(imf, 0, 0, 2))
                data[name] = np.asarray(scan["invalid"], dtype=np.int8)
            points = libe57.CompressedVectorNode(imf, prototype, libe57.VectorNode(imf, True))
            node.set("points", points)
            e57.data3d.append(node)
            buffers = libe57.VectorSourceDestBuffer()
            for name, values in data.items():
                buffers.append(libe57.SourceDestBuffer(imf, name, values, len(values), True, True))
            writer = points.writer(buffers)
            writer.write(len(data[names[0]]))
            writer.close()
    return path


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


ROWS_XYZ = [list(p) for p in GEO]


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
    with pytest.raises(ParamsError, match="labels must be one of none, s3dis"):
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


def test_docstring_examples():
    assert doctest.testmod(readers).failed == 0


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
