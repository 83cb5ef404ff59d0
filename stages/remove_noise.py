"""Stage remove_noise: connected-component noise removal (section 3.2; params group ``remove_noise``).

Usage: ``python stages/remove_noise.py IN OUT REPORT_JSON``
"""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.io import read_points, write_metrics, write_points
from orthobim.pipeline import run_stage
from orthobim.preprocess import RemoveNoise, remove_noise

log = logging.getLogger("orthobim.remove_noise")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", help="input point table (Parquet)")
    parser.add_argument("out", help="point table without noise (Parquet)")
    parser.add_argument("report", help="component counts (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = RemoveNoise.from_params()
    points = read_points(args.points)
    log.info("%d points, linking distance %s m", len(points), settings.distance)
    kept, report = remove_noise(points, settings=settings)
    log.info(
        "%d components; kept %d of them (%d points), dropped %d points in %d components (largest %d)",
        report["n_components"], len(report["kept_sizes"]), report["n_out"],
        report["n_dropped"], report["n_dropped_components"], report["largest_dropped"],
    )
    write_points(args.out, kept)
    write_metrics(args.report, report)


if __name__ == "__main__":
    sys.exit(run_stage(main))
