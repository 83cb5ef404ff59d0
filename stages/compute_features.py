"""Stage compute_features: normals and geometric features per point (section 3.3.1; params group
``compute_features``).

Usage: ``python stages/compute_features.py IN STOREYS_JSON OUT``

Normals are oriented toward the viewpoint of each point's storey, read from STOREYS_JSON
(written by separate_levels).
"""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.errors import ScanReadError
from orthobim.features import ComputeFeatures, compute_features
from orthobim.io import read_json, read_points, write_points
from orthobim.pipeline import run_stage

log = logging.getLogger("orthobim.compute_features")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", help="point table with a storey column (Parquet)")
    parser.add_argument("storeys", help="storey table from separate_levels (JSON)")
    parser.add_argument("out", help="point table with normals and features (Parquet)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = ComputeFeatures.from_params()
    points = read_points(args.points, required=("x", "y", "z", "storey"))
    levels = read_json(args.storeys)
    if not isinstance(levels, dict) or "storeys" not in levels:
        raise ScanReadError(f"{args.storeys} has no storey table; rerun separate_levels")
    names = settings.feature_names
    log.info("%d points, %d storeys, radius %s m, features %s", len(points), len(levels["storeys"]), settings.radius,
             ", ".join(names))
    out = compute_features(points, settings=settings, storeys=levels["storeys"])
    log.info("wrote %d points with %d feature columns", len(out), len(names))
    write_points(args.out, out)


if __name__ == "__main__":
    sys.exit(run_stage(main))
