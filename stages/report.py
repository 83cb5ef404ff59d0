"""Stage report: one self-contained HTML page of a dataset's run (``orthobim.report``).

The cached page carries no times (they change run to run, and the same inputs must give the
same bytes); ``orthobim report NAME`` writes one with the times of the last ``dvc repro``,
the baseline's scores and the sweeps where they exist.
"""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.pipeline import run_stage
from orthobim.report import Report, ReportInputs, write_report

log = logging.getLogger("orthobim.report")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="the dataset's name (as in params.yaml datasets)")
    parser.add_argument("--metrics", required=True, help="the dataset's metrics folder (metrics/NAME)")
    parser.add_argument("--data", required=True, help="the dataset's data folder (data/NAME)")
    parser.add_argument("--baseline", help="the [32] baseline's scores (JSON like metrics/NAME/model.json)")
    parser.add_argument("--sweeps", help="a folder of sweep results (PNG and CSV) to show")
    parser.add_argument("out", help="the HTML page to write")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    Report.from_params()  # no settings; refuses a key put under report
    inputs = ReportInputs(name=args.name, metrics=args.metrics, data=args.data,
                          baseline=args.baseline, sweeps=args.sweeps)
    path = write_report(args.out, inputs)
    log.info("%s: %.1f kB", path, path.stat().st_size / 1000)


if __name__ == "__main__":
    sys.exit(run_stage(main))
