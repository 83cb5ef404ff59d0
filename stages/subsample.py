"""Stage subsample: grid subsampling of a scan (section 3.2; params group ``subsample``).

Usage: ``python stages/subsample.py IN OUT REPORT_JSON``
"""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.io import read_points, write_metrics, write_points
from orthobim.pipeline import run_stage
from orthobim.preprocess import Subsample, subsample

log = logging.getLogger("orthobim.subsample")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", help="input point table (Parquet)")
    parser.add_argument("out", help="subsampled point table (Parquet)")
    parser.add_argument("report", help="counts (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = Subsample.from_params()
    points = read_points(args.points)
    log.info("%d points, grid of %s m", len(points), settings.cell)
    kept = subsample(points, settings=settings)
    log.info("kept %d points (%.1f%%)", len(kept), 100 * len(kept) / len(points))
    write_points(args.out, kept)
    write_metrics(args.report, {"n_in": len(points), "n_out": len(kept), "cell": settings.cell})


if __name__ == "__main__":
    sys.exit(run_stage(main))
