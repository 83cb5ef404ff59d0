"""Stage evaluate: score one dataset's results against its ground truth (section 4).

One section per kind of result, each with its own arguments and outputs. Classification comes
first and takes positional arguments; a later section (spaces, the model) adds optional flags
(e.g. ``--spaces IN --spaces-json OUT``) and a ``run_...`` function to SECTIONS, and runs only
when its flags are given, so existing commands keep working.
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import dataclass

from orthobim.evaluate import classification_metrics, has_ground_truth
from orthobim.io import read_points, write_json
from orthobim.pipeline import run_stage, stage_params
from orthobim.plots import plot_confusion
from orthobim.schema import CLASSES

log = logging.getLogger("orthobim.evaluate")


@dataclass(frozen=True)
class Context:
    """What every section needs to know about the dataset."""

    name: str
    trained_on: bool  # the classifier was trained on samples of this dataset


# --- classification (section 4.3) -------------------------------------------------------------


def add_classification_arguments(parser):
    parser.add_argument("classified", help="classified point table (Parquet), with gt_class where known")
    parser.add_argument("classification_json", help="classification scores to write (JSON)")
    parser.add_argument("confusion_png", help="confusion matrix to write (PNG)")


def run_classification(args, context):
    points = read_points(args.classified, required=("x", "y", "z", "class"))
    result = {"dataset": context.name, "has_ground_truth": has_ground_truth(points), "trained_on": context.trained_on}
    if not result["has_ground_truth"]:
        log.info("%s: no ground truth in %s (%d points): nothing to score", context.name, args.classified, len(points))
        write_json(args.classification_json, result)
        plot_confusion(None, CLASSES, args.confusion_png, title=f"{context.name}: classification")
        return
    if context.trained_on:
        result["warning"] = "the classifier was trained on a sample of this dataset: these scores are optimistic"
        log.warning("%s: %s", context.name, result["warning"])
    metrics = classification_metrics(points["gt_class"].to_numpy(), points["class"].to_numpy())
    result.update(metrics)
    write_json(args.classification_json, result)
    log.info(
        "%s: %d points scored, %d ignored (%d outliers): overall accuracy %.3f, macro F1 %.3f",
        context.name, metrics["n_scored"], metrics["n_ignored"], metrics["n_outliers"],
        metrics["overall_accuracy"], metrics["macro_f1"],
    )
    title = f"{context.name}: classification, OA {metrics['overall_accuracy']:.2f}"
    if context.trained_on:
        title += " (trained on)"
    plot_confusion(metrics["confusion"]["matrix"], CLASSES, args.confusion_png, title=title)


SECTIONS = ((add_classification_arguments, run_classification),)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="the dataset's name (as in params.yaml datasets)")
    for add_arguments, _ in SECTIONS:
        add_arguments(parser)
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    training_datasets = stage_params("sample_training.datasets")
    context = Context(name=args.name, trained_on=args.name in training_datasets)
    for _, run in SECTIONS:
        run(args, context)


if __name__ == "__main__":
    sys.exit(run_stage(main))
