"""Read one dataset's raw scans into the canonical point table, and report what was read.

    python stages/ingest.py --name NAME RAW_DIR OUT_PARQUET REPORT_JSON

Reads params ``datasets.NAME`` (``unit_scale``, ``labels``); every file of RAW_DIR with a scan
suffix is read (see :func:`orthobim.readers.ingest`). Expected failures (a corrupt scan, no
points, a bad param) end with one line on stderr and exit code 2, and leave no output behind.
"""

from __future__ import annotations

import argparse
import sys

from orthobim.datasets import Ingest
from orthobim.io import write_metrics, write_points
from orthobim.pipeline import run_stage
from orthobim.readers import ingest


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--name", required=True, help="dataset name; its params are datasets.NAME")
    parser.add_argument("raw_dir", help="folder holding the dataset's scan files (data/raw/NAME)")
    parser.add_argument("out_points", help="point table to write (Parquet)")
    parser.add_argument("out_report", help="report to write (JSON)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    settings = Ingest.from_params(name=args.name)
    points, report = ingest(args.raw_dir, unit_scale=settings.unit_scale, labels=settings.labels)
    write_points(args.out_points, points)
    write_metrics(args.out_report, report)


if __name__ == "__main__":
    sys.exit(run_stage(main))
