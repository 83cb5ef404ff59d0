"""PCD (Point Cloud Library; ASCII, binary or binary compressed), read by pypcd4."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from orthobim.readers.failures import truncated, unreadable

SUFFIXES: tuple[str, ...] = (".pcd",)
#: What PCD calls the fields, for messages.
FIELD_KIND = "fields"

# pypcd4 names the padding fields written as "_" with this prefix and random letters
_PADDING = "#$%&~~"


def read(path: Path, labels: str) -> dict[str, np.ndarray]:
    """The fields of a PCD file, native-endian; PCL's packed ``rgb`` becomes ``red, green, blue``."""
    from pypcd4 import PointCloud

    try:
        cloud = PointCloud.from_path(path)
    except (ValueError, RuntimeError, KeyError, struct.error, OSError, EOFError) as exc:
        # ValueError covers pydantic's header errors, numpy's short buffers and UnicodeDecodeError
        raise unreadable(path, "PCD", exc) from exc
    data = cloud.pc_data
    if len(data) != cloud.points:
        raise truncated(path, cloud.points, len(data))
    fields = {}
    for name in data.dtype.names:
        if name.startswith(_PADDING):
            continue
        values = np.asarray(data[name])
        if name.lower() in ("rgb", "rgba") and values.dtype.itemsize == 4:
            # PCL packs 8-bit colours into the bits of one float32 (or uint32): 0x00RRGGBB
            rgb = PointCloud.decode_rgb(np.ascontiguousarray(values))
            fields.update(red=rgb[:, 0], green=rgb[:, 1], blue=rgb[:, 2])
            continue
        fields[name] = np.array(values, dtype=values.dtype.newbyteorder("="))
    return fields
