"""Stage separate_levels: storeys from major horizontal segments (section 3.2; params group
``separate_levels``).

Usage: ``python stages/separate_levels.py IN OUT STOREYS_JSON``
"""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.io import read_points, write_json, write_points
from orthobim.levels import SeparateLevels, separate_levels
from orthobim.pipeline import run_stage

log = logging.getLogger("orthobim.separate_levels")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", help="input point table (Parquet)")
    parser.add_argument("out", help="point table with a storey column (Parquet)")
    parser.add_argument("storeys", help="storey table, segments and warnings (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = SeparateLevels.from_params()
    points = read_points(args.points)
    log.info("%d points", len(points))
    out, report = separate_levels(points, settings=settings)
    log.info("%d major horizontal segments", len(report["segments"]))
    for s in report["storeys"]:
        log.info("storey %d: floor %.3f m, ceiling %.3f m, %d points", s["id"], s["floor"], s["ceiling"], s["n_points"])
    write_points(args.out, out)
    write_json(args.storeys, report)


if __name__ == "__main__":
    sys.exit(run_stage(main))
