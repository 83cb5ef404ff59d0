"""E57 (ASTM E2807): every scan of the file, each moved by its pose into the file's coordinates.

Read through pye57's libE57 bindings with our own buffers rather than ``E57.read_scan``, which
reads colours into uint8 and fails on 16-bit colours. The pose is read here too: pye57's
``ScanHeader.rotation_matrix`` takes the quaternion's components in stored order rather than
by name, and its matrix (from pyquaternion) differs in the last bits from this one.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from orthobim.errors import EmptyInputError, ScanReadError
from orthobim.readers.failures import truncated, unreadable
from orthobim.readers.fields import colours_to_uint8
from orthobim.schema import COLOUR

log = logging.getLogger(__name__)

SUFFIXES: tuple[str, ...] = (".e57",)
#: What E57 calls the fields, for messages.
FIELD_KIND = "point fields"

_CARTESIAN = ("cartesianX", "cartesianY", "cartesianZ")
_SPHERICAL = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
_COLOURS = ("colorRed", "colorGreen", "colorBlue")


def read(path: Path, labels: str) -> dict[str, np.ndarray]:
    """The points of every scan, concatenated, with an int16 ``scan`` column (0, 1, ...).

    Fields that not every scan has are left out, with a warning naming them.
    """
    import pye57
    from pye57 import libe57

    try:
        with pye57.E57(str(path)) as e57:
            scans = [_read_scan(e57, index, path) for index in range(e57.scan_count)]
    except (libe57.E57Exception, ValueError, RuntimeError, OSError) as exc:
        raise unreadable(path, "E57", exc) from exc
    if not scans:
        raise EmptyInputError(f"{path.name} holds no scans (its data3D list is empty): export the point clouds into it")
    keys = [k for k in scans[0] if all(k in s for s in scans[1:])]
    left_out = sorted({k for s in scans for k in s} - set(keys))
    if left_out:
        log.warning("%s: %s not in every scan, left out", path.name, ", ".join(left_out))
    fields = {k: np.concatenate([s[k] for s in scans]) for k in keys}
    fields["scan"] = np.concatenate([np.full(len(s["x"]), i, dtype=np.int16) for i, s in enumerate(scans)])
    return fields


def _read_scan(e57, index: int, path: Path) -> dict[str, np.ndarray]:
    """One scan of an E57 file, in the file's coordinate system.

    Points flagged invalid are given NaN coordinates, so that they are dropped and counted
    like other non-finite points; intensities flagged invalid become NaN.
    """
    header = e57.get_header(index)
    coords, invalid = _coordinate_fields(header, path, index)
    arrays = _read_buffers(e57, header, _wanted(header, coords, invalid), path)
    xyz = _to_cartesian(arrays, coords)
    if invalid in arrays:
        xyz[arrays[invalid] != 0] = np.nan
    rotation, translation = _pose(header.node, path, index)
    # identity poses are skipped so that coordinates keep their exact bits
    if not np.array_equal(rotation, np.eye(3)):
        xyz = xyz @ rotation.T
    if translation.any():
        xyz = xyz + translation
    fields = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if "intensity" in arrays:
        intensity = arrays["intensity"]
        if "isIntensityInvalid" in arrays:
            intensity[arrays["isIntensityInvalid"] != 0] = np.nan
        fields["intensity"] = intensity
    if set(_COLOURS) <= set(arrays):
        fields.update(zip(COLOUR, _colours(header, arrays, path)))
    return fields


def _coordinate_fields(header, path: Path, index: int) -> tuple[tuple[str, ...], str]:
    """The scan's coordinate fields (cartesian preferred) and the name of their invalid flag."""
    available = set(header.point_fields)
    if set(_CARTESIAN) <= available:
        return _CARTESIAN, "cartesianInvalidState"
    if set(_SPHERICAL) <= available:
        return _SPHERICAL, "sphericalInvalidState"
    raise ScanReadError(
        f"{path.name}: scan {index} has neither cartesian nor spherical coordinates "
        f"(its point fields are: {', '.join(header.point_fields)})"
    )


def _wanted(header, coords: tuple[str, ...], invalid: str) -> list[tuple[str, type]]:
    """The point fields to read and the dtype of the buffer each is read into."""
    available = set(header.point_fields)
    wanted = [(c, np.float64) for c in coords]
    if "intensity" in available:
        wanted.append(("intensity", np.float32))
        if "isIntensityInvalid" in available:
            wanted.append(("isIntensityInvalid", np.int8))
    if set(_COLOURS) <= available:
        wanted += [(c, np.float64) for c in _COLOURS]
    if invalid in available:
        wanted.append((invalid, np.int8))
    return wanted


def _read_buffers(e57, header, wanted: list[tuple[str, type]], path: Path) -> dict[str, np.ndarray]:
    from pye57 import libe57

    n = header.point_count
    arrays = {name: np.zeros(n, dtype=dtype) for name, dtype in wanted}
    if n:  # libE57 refuses buffers of capacity 0
        buffers = libe57.VectorSourceDestBuffer()
        for name, array in arrays.items():
            buffers.append(libe57.SourceDestBuffer(e57.image_file, name, array, n, True, True))
        reader = header.points.reader(buffers)
        try:
            got = reader.read()
        finally:
            reader.close()
        if got != n:
            raise truncated(path, n, got)
    return arrays


def _to_cartesian(arrays: dict[str, np.ndarray], coords: tuple[str, ...]) -> np.ndarray:
    """Coordinates of shape (n, 3), metres, in the scan's own frame."""
    if coords is _SPHERICAL:
        r, azimuth, elevation = (arrays[c] for c in coords)
        return np.column_stack([
            r * np.cos(elevation) * np.cos(azimuth),
            r * np.cos(elevation) * np.sin(azimuth),
            r * np.sin(elevation),
        ])
    return np.column_stack([arrays[c] for c in coords])


def _colours(header, arrays: dict[str, np.ndarray], path: Path) -> list[np.ndarray]:
    """The colour channels as uint8, scaled from the range the prototype declares."""
    from pye57 import libe57

    prototype = libe57.StructureNode(header.points.prototype())
    top = max(_maximum(prototype[c]) for c in _COLOURS)
    channels = [arrays[c] for c in _COLOURS]
    if math.isfinite(top) and 0 < top < 2**32 and top != 255:
        # the prototype declares the colour range (0..65535, 0..4095, 0..1): scale it to 0..255
        channels = [np.clip(np.rint(c * (255.0 / top)), 0, 255).astype(np.uint8) for c in channels]
    return colours_to_uint8(channels, path.name)


def _maximum(node) -> float:
    from pye57 import libe57

    if isinstance(node, libe57.ScaledIntegerNode):
        return float(node.scaledMaximum())
    if isinstance(node, (libe57.IntegerNode, libe57.FloatNode)):
        return float(node.maximum())
    return math.nan


def _pose(node, path: Path, index: int) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrix (3, 3) and translation (3,), metres, of a scan's pose; identity if absent."""
    rotation, translation = np.eye(3), np.zeros(3)
    if not node.isDefined("pose"):
        return rotation, translation
    pose = node["pose"]
    if pose.isDefined("translation"):
        translation = np.array([pose["translation"][k].value() for k in "xyz"], dtype=np.float64)
    if pose.isDefined("rotation"):
        q = np.array([pose["rotation"][k].value() for k in "wxyz"], dtype=np.float64)
        norm = float(np.linalg.norm(q))
        if not math.isfinite(norm) or norm == 0:
            raise ScanReadError(f"{path.name}: scan {index} has an invalid pose rotation {q.tolist()}: fix its pose")
        if not np.array_equal(q, [1.0, 0.0, 0.0, 0.0]):
            rotation = _quaternion_matrix(*(q / norm))
    return rotation, translation


def _quaternion_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """The rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
