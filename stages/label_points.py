"""Stage label_points: every point's final class, from the model (a wall's face, an open door's leaf, furniture standing free)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from orthobim.io import read_points, write_metrics, write_points
from orthobim.labelling import SOURCES, LabelPoints, label_points
from orthobim.model import read_model
from orthobim.pipeline import run_stage


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="point table with class, storey and normals (Parquet from parse_spaces)")
    parser.add_argument("model", help="the model with its doors (JSON from detect_openings)")
    parser.add_argument("out_points", help="the points with their final class, the class before and what decided it (Parquet)")
    parser.add_argument("--metrics", required=True, help="per storey, the points each rule relabelled and the leaves found (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = LabelPoints.from_params()
    points = read_points(args.points, required=("x", "y", "z", "class", "storey", "nx", "ny", "nz"))
    cls, source, report = label_points(
        read_model(args.model),
        points[["x", "y", "z"]].to_numpy(),
        points[["nx", "ny", "nz"]].to_numpy(),
        points["class"].to_numpy(),
        points["storey"].to_numpy(),
        settings=settings,
        frame=points["frame"].to_numpy() if "frame" in points else None,
    )
    points["class_before_model"] = points["class"].to_numpy()
    points["class"] = cls
    points["label_source"] = np.asarray(SOURCES, dtype=object)[source]
    write_points(args.out_points, points)
    write_metrics(args.metrics, report)


if __name__ == "__main__":
    sys.exit(run_stage(main))
