"""The reference cloud of the reader tests, and writers of every scan format.

Each writer is the format's own library (plyfile, pypcd4, laspy, pye57/libE57, pandas), so a
test fails if the reader disagrees with how the format is really written. Coordinates are
georeferenced (690000.123, 5335000.456) and compared exactly: a float32 anywhere would lose
their centimetres.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import laspy
import numpy as np
import pandas as pd
import plyfile
import pye57
from pye57 import libe57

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
ROWS_XYZ = [list(p) for p in GEO]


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
