"""The Manhattan frame: the building's dominant horizontal orientation, and moving into it.

In a Manhattan-world building every wall is parallel to one of two orthogonal axes. The
rotation ``Rz`` that aligns them with x and y is found from the horizontal directions of
the wall normals: folded modulo 90 degrees, they pile up at one angle. Geometry is then built
in a local frame (rotated by ``-Rz`` about a local origin near the scan), where walls are
axis-aligned and coordinates are small, and written back in the scan's coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from orthobim.errors import EmptyInputError, ModelError


def dominant_rotation(normals_xy: np.ndarray, bin_deg: float = 0.5, window_deg: float = 5.0) -> float:
    """The rotation (radians, in [-pi/4, pi/4)) that aligns the wall normals with x and y.

    Parameters
    ----------
    normals_xy : ndarray of shape (n, 2)
        Horizontal components of wall normals (any length, any sign).
    bin_deg : float
        Histogram bin width of the first, coarse estimate.
    window_deg : float
        Half-width of the window around the histogram peak used for the refined estimate.

    Returns
    -------
    float
        ``Rz`` such that rotating the scan by ``-Rz`` makes the walls axis-parallel.

    The estimate is the peak of a histogram of normal directions modulo 90 degrees, weighted by
    horizontal magnitude (so near-horizontal normals of floor-like noise count little), refined
    by the circular mean of the fourfold angles within ``window_deg`` of the peak. Clutter
    with other orientations only adds a flat background to the histogram.

    >>> import numpy as np
    >>> a = np.deg2rad(30.0)
    >>> n = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]] * 10)
    >>> round(float(np.rad2deg(dominant_rotation(n))), 6)
    30.0
    """
    normals_xy = np.asarray(normals_xy, dtype=np.float64)
    weight = np.hypot(normals_xy[:, 0], normals_xy[:, 1])
    ok = weight > 1e-6
    if ok.sum() == 0:
        raise EmptyInputError("no wall normals to find the building's orientation from: are there wall points?")
    theta = np.arctan2(normals_xy[ok, 1], normals_xy[ok, 0])
    weight = weight[ok]
    folded = np.mod(theta, np.pi / 2)  # [0, 90)
    n_bins = int(round(90.0 / bin_deg))
    hist, edges = np.histogram(folded, bins=n_bins, range=(0.0, np.pi / 2), weights=weight)
    # circular smoothing over three bins, so a peak split across a bin edge is not missed
    smooth = hist + np.roll(hist, 1) + np.roll(hist, -1)
    peak = 0.5 * (edges[np.argmax(smooth)] + edges[np.argmax(smooth) + 1])
    diff = np.angle(np.exp(4j * (folded - peak))) / 4  # signed distance to the peak, folded
    near = np.abs(diff) <= np.deg2rad(window_deg)
    refined = peak + np.angle(np.sum(weight[near] * np.exp(4j * diff[near]))) / 4
    return float(np.mod(refined + np.pi / 4, np.pi / 2) - np.pi / 4)


def rotate_xy(xy, angle: float) -> np.ndarray:
    """Turn points about the z axis through the origin by ``angle`` (radians, counter-clockwise).

    The one rotation of the project: the Manhattan frame, the IFC file's local frame, the
    simulator's final transform, its furniture and the evaluation all turn with it.

    Parameters
    ----------
    xy : array_like of shape (..., 2) or (..., 3), metres
        Points; a third column (z) is passed through unchanged.
    angle : float
        Radians, counter-clockwise seen from above.

    Returns
    -------
    ndarray of the same shape, float64

    ``x' = c x - s y`` and ``y' = s x + c y`` are written out, not a matrix product: a BLAS
    product may fuse a multiply and an add and so round differently from machine to machine,
    and georeferenced coordinates must come out the same bits everywhere. Turning by ``-a``
    undoes turning by ``a`` to rounding, since ``cos`` is even and ``sin`` odd bit for bit.

    Examples
    --------
    >>> rotate_xy([[1.0, 0.0]], np.pi / 2).round(12)
    array([[0., 1.]])
    >>> rotate_xy([2.0, 3.0, 4.0], 0.0)
    array([2., 3., 4.])
    """
    xy = np.asarray(xy, dtype=np.float64)
    c, s = math.cos(angle), math.sin(angle)
    x, y = xy[..., 0], xy[..., 1]
    out = xy.copy()
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    return out


@dataclass(frozen=True)
class Frame:
    """A local Manhattan frame: ``local = R(-rotation) @ (world - origin)``.

    Attributes
    ----------
    rotation : float
        ``Rz`` in radians: the building's axes are the world axes turned by this angle.
    origin : tuple of 3 floats
        World coordinates (x, y, z) of the local origin, metres.

    Points may be of shape (..., 2) or (..., 3); plan points use the origin's x and y only.
    """

    rotation: float
    origin: tuple[float, float, float]

    def to_local(self, xyz) -> np.ndarray:
        """World coordinates, shape (..., 2) or (..., 3), metres, to the local frame."""
        xyz = np.asarray(xyz, dtype=np.float64)
        return rotate_xy(xyz - np.asarray(self.origin[: xyz.shape[-1]]), -self.rotation)

    def to_world(self, xyz) -> np.ndarray:
        """Local coordinates, shape (..., 2) or (..., 3), metres, back to the world."""
        xyz = np.asarray(xyz, dtype=np.float64)
        return rotate_xy(xyz, self.rotation) + np.asarray(self.origin[: xyz.shape[-1]])

    def to_dict(self) -> dict:
        """The JSON form: ``rotation`` (radians), ``rotation_deg`` (for people), ``origin`` [x, y, z]."""
        return {"rotation": self.rotation, "rotation_deg": float(np.rad2deg(self.rotation)), "origin": list(self.origin)}

    @classmethod
    def from_dict(cls, data, where: str = "frame") -> "Frame":
        """Read :meth:`to_dict`'s form; ``rotation_deg`` is not read (``rotation`` rules).

        Raises
        ------
        ModelError
            If ``rotation`` or ``origin`` is missing, or not a finite angle and three finite numbers.
        """
        if not isinstance(data, Mapping):
            raise ModelError(f"{where} is a {type(data).__name__}, not an object with rotation and origin")
        for key in ("rotation", "origin"):
            if key not in data:
                raise ModelError(f"{where} has no {key!r}: rerun extract_footprints")
        rotation = data["rotation"]
        if isinstance(rotation, bool) or not isinstance(rotation, (int, float)) or not math.isfinite(rotation):
            raise ModelError(f"{where}.rotation is {rotation!r}: it must be a finite angle in radians")
        origin = data["origin"]
        if (not isinstance(origin, (list, tuple)) or len(origin) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
            raise ModelError(f"{where}.origin is {origin!r}: it must be [x, y, z], three finite numbers in metres")
        return cls(rotation=float(rotation), origin=tuple(float(v) for v in origin))


def manhattan_frame(xyz: np.ndarray, wall_normals_xy: np.ndarray) -> Frame:
    """The Manhattan frame of a scan: its dominant rotation, and an origin at a whole metre near its minimum.

    A whole-metre origin keeps local coordinates small (float-safe) and the numbers in the
    output readable; the same scan always gets the same origin.
    """
    if len(xyz) == 0:
        raise EmptyInputError("no points to place the building frame on")
    origin = np.floor(np.asarray(xyz, dtype=np.float64).min(axis=0))
    return Frame(rotation=dominant_rotation(wall_normals_xy), origin=tuple(float(v) for v in origin))
