"""Stage extract_footprints: the Manhattan frame, and every space's footprint from a bounding-box grid."""

from __future__ import annotations

import argparse
import logging
import sys

import numpy as np

from orthobim.footprints import ExtractFootprints, extract_footprints
from orthobim.frame import manhattan_frame
from orthobim.io import read_points
from orthobim.model import write_footprints
from orthobim.pipeline import run_stage
from orthobim.schema import PointClass

log = logging.getLogger("orthobim.extract_footprints")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="point table with class, space, storey and normals (Parquet)")
    parser.add_argument("out", help="footprints (GeoJSON, scan coordinates)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = ExtractFootprints.from_params()
    points = read_points(args.points, required=("x", "y", "z", "nx", "ny", "nz", "class", "space", "storey"))
    xyz = points[["x", "y", "z"]].to_numpy()
    walls = points["class"].to_numpy() == PointClass.WALL
    frame = manhattan_frame(xyz, points.loc[walls, ["nx", "ny"]].to_numpy())
    log.info("building axes at %.2f degrees; local origin %s", np.rad2deg(frame.rotation), frame.origin)
    footprints = extract_footprints(
        frame.to_local(xyz[:, :2]),
        xyz[:, 2],
        points["class"].to_numpy(),
        points["space"].to_numpy(),
        points["storey"].to_numpy(),
        settings=settings,
        nz=points["nz"].to_numpy(),
        frame=points["frame"].to_numpy() if "frame" in points else None,
    )
    log.info("%d footprints at a %.2f m grid", len(footprints), settings.grid_size)
    write_footprints(args.out, footprints, frame)


if __name__ == "__main__":
    sys.exit(run_stage(main))
