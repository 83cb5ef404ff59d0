"""Stage baseline: the paper's comparison method [32] (section 5.1): RANSAC planes, DBSCAN faces, Manhattan wall boxes."""

from __future__ import annotations

import argparse
import sys

from orthobim.baseline import Baseline, baseline_model
from orthobim.io import read_json, read_points, write_metrics
from orthobim.model import write_model
from orthobim.pipeline import run_stage
from orthobim.plots import plot_plan


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="classified point table with normals and storey (Parquet)")
    parser.add_argument("storeys", help="storey table (JSON from separate_levels)")
    parser.add_argument("--name", required=True, help="dataset name")
    parser.add_argument("out_model", help="the baseline's model, walls only, in model.json's form (JSON)")
    parser.add_argument("--picture", required=True, help="top-down picture of its walls over the wall points (PNG)")
    parser.add_argument("--metrics", required=True, help="what it found per storey: planes, faces, walls (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = Baseline.from_params()
    points = read_points(args.points, required=("x", "y", "z", "nx", "ny", "nz", "class", "storey"))
    storeys = read_json(args.storeys)
    storeys = storeys["storeys"] if isinstance(storeys, dict) else storeys
    model = baseline_model(points, storeys, args.name, settings=settings)
    write_model(args.out_model, model)
    write_metrics(args.metrics, model.fit)
    plot_plan(points, model.to_dict(), args.picture)


if __name__ == "__main__":
    sys.exit(run_stage(main))
