"""The Manhattan frame: the building's dominant horizontal orientation, and moving into it.

In a Manhattan-world building every wall is parallel to one of two orthogonal axes. The
rotation ``Rz`` that aligns them with x and y is found from the horizontal directions of
the wall normals: folded modulo 90 degrees, they pile up at one angle. Geometry is then built
in a local frame (rotated by ``-Rz`` about a local origin near the scan), where walls are
axis-aligned and coordinates are small, and written back in the scan's coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orthobim.errors import EmptyInputError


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


@dataclass(frozen=True)
class Frame:
    """A local Manhattan frame: ``local = R(-rotation) @ (world - origin)``.

    Attributes
    ----------
    rotation : float
        ``Rz`` in radians: the building's axes are the world axes turned by this angle.
    origin : tuple of float
        World coordinates (x, y, z) of the local origin, metres.
    """

    rotation: float
    origin: tuple[float, float, float]

    def to_local(self, xyz: np.ndarray) -> np.ndarray:
        """World coordinates, shape (n, 2) or (n, 3), to the local frame."""
        xyz = np.asarray(xyz, dtype=np.float64)
        out = xyz - np.asarray(self.origin[: xyz.shape[1]])
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        x, y = out[:, 0].copy(), out[:, 1].copy()
        out[:, 0] = c * x + s * y
        out[:, 1] = -s * x + c * y
        return out

    def to_world(self, xyz: np.ndarray) -> np.ndarray:
        """Local coordinates, shape (n, 2) or (n, 3), back to the world."""
        xyz = np.asarray(xyz, dtype=np.float64)
        out = xyz.copy()
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        x, y = xyz[:, 0], xyz[:, 1]
        out[:, 0] = c * x - s * y
        out[:, 1] = s * x + c * y
        return out + np.asarray(self.origin[: xyz.shape[1]])

    def to_dict(self) -> dict:
        return {"rotation": self.rotation, "rotation_deg": float(np.rad2deg(self.rotation)), "origin": list(self.origin)}

    @classmethod
    def from_dict(cls, data) -> "Frame":
        return cls(rotation=float(data["rotation"]), origin=tuple(float(v) for v in data["origin"]))


def manhattan_frame(xyz: np.ndarray, wall_normals_xy: np.ndarray) -> Frame:
    """The Manhattan frame of a scan: its dominant rotation, and an origin at a whole metre near its minimum.

    A whole-metre origin keeps local coordinates small (float-safe) and the numbers in the
    output readable; the same scan always gets the same origin.
    """
    if len(xyz) == 0:
        raise EmptyInputError("no points to place the building frame on")
    origin = np.floor(np.asarray(xyz, dtype=np.float64).min(axis=0))
    return Frame(rotation=dominant_rotation(wall_normals_xy), origin=tuple(float(v) for v in origin))
