"""Stage evaluate_baseline: score the baseline's model [32] as evaluate scores ours (Table 12, side by side)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from orthobim.evaluate.headline import wall_headline
from orthobim.evaluate.model import model_scores
from orthobim.evaluate.settings import EvaluateBaseline
from orthobim.io import write_metrics
from orthobim.model import read_model
from orthobim.pipeline import run_stage

log = logging.getLogger("orthobim.evaluate_baseline")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--name", required=True, help="the dataset's name (as in params.yaml datasets)")
    parser.add_argument("model", help="the baseline's model (JSON from the baseline stage)")
    parser.add_argument("raw", help="the dataset's raw folder; its reference.json, if any, is the ground truth")
    parser.add_argument("out", help="the baseline's scores to write (JSON, as metrics/NAME/model.json)")
    parser.add_argument("--headline", help="and their headline (JSON: walls, matching per buffer, mean errors)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = EvaluateBaseline.from_params()
    trained_on = args.name in settings.training_datasets
    result = {"method": "baseline [32]", "trained_on": trained_on,
              **model_scores(read_model(args.model), Path(args.raw) / "reference.json", name=args.name, settings=settings)}
    if trained_on:
        result["warning"] = "the classifier that found the wall points was trained on this dataset: these scores are optimistic"
        log.warning("%s: %s", args.name, result["warning"])
    write_metrics(args.out, result)
    if args.headline:
        # what dvc metrics diff shows beside ours (metrics/NAME/headline.json): Table 12's columns
        write_metrics(args.headline, {"walls": result["n_walls"], **wall_headline(result, settings.buffers)})


if __name__ == "__main__":
    sys.exit(run_stage(main))
