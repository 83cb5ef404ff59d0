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

from pathlib import Path

from orthobim.evaluate.classification import (
    STRUCTURE_CLUTTER,
    classification_metrics,
    has_ground_truth,
    knows_classes,
    structure_clutter_metrics,
)
from orthobim.errors import ParamsError
from orthobim.evaluate.settings import Evaluate
from orthobim.evaluate.headline import headline
from orthobim.evaluate.model import model_scores
from orthobim.evaluate.openings import opening_scores
from orthobim.evaluate.spaces import space_metrics
from orthobim.io import read_json, read_points, write_metrics
from orthobim.model import read_model
from orthobim.pipeline import run_stage
from orthobim.plots import plot_confusion
from orthobim.schema import CLASSES

log = logging.getLogger("orthobim.evaluate")


@dataclass(frozen=True)
class Context:
    """What every section needs to know about the dataset."""

    name: str
    trained_on: bool  # the classifier was trained on samples of this dataset
    settings: Evaluate


# --- classification (section 4.3) -------------------------------------------------------------


def add_classification_arguments(parser):
    parser.add_argument("classified", help="classified point table (Parquet), with gt_class where known")
    parser.add_argument("classification_json", help="classification scores to write (JSON)")
    parser.add_argument("confusion_png", help="confusion matrix to write (PNG)")


def _score(value) -> str:
    """A score for the log: three decimals, or "undefined" (nothing to divide by)."""
    return "undefined" if value is None else f"{value:.3f}"


def _summary(metrics: dict) -> dict:
    """The accuracy and each class's F1 of a classification's scores."""
    accuracy = metrics.get("overall_accuracy", metrics.get("accuracy"))
    return {"overall_accuracy": accuracy, "f1": {k: v.get("f1") for k, v in metrics["per_class"].items()}}


def run_classification(args, context):
    points = read_points(args.classified, required=("x", "y", "z", "class"))
    result = {"dataset": context.name, "has_ground_truth": has_ground_truth(points), "trained_on": context.trained_on}
    if not result["has_ground_truth"]:
        log.info("%s: no ground truth in %s (%d points): nothing to score", context.name, args.classified, len(points))
        write_metrics(args.classification_json, result)
        plot_confusion(None, CLASSES, args.confusion_png, title=f"{context.name}: classification")
        return
    if context.trained_on:
        result["warning"] = "the classifier was trained on a sample of this dataset: these scores are optimistic"
        log.warning("%s: %s", context.name, result["warning"])
    gt, pred = points["gt_class"].to_numpy(), points["class"].to_numpy()
    binary = structure_clutter_metrics(gt, pred)
    # the classes as the classifier and the space parsing left them, before the model (label_points)
    before = points["class_before_model"].to_numpy() if "class_before_model" in points else None
    suffix = " (trained on)" if context.trained_on else ""
    if not knows_classes(points):
        # instance labels: clutter or not, and nothing about walls against ceilings
        result.update(scored="structure_vs_clutter", structure_vs_clutter=binary)
        if before is not None:
            result["before_model"] = _summary(structure_clutter_metrics(gt, before))
        write_metrics(args.classification_json, result)
        clutter = binary["per_class"]["clutter"]
        log.info(
            "%s: %d points scored as structure or clutter: accuracy %s, clutter precision %s, recall %s, F1 %s",
            context.name, binary["n_scored"], *(_score(v) for v in (binary["accuracy"], clutter["precision"],
                                                                    clutter["recall"], clutter["f1"])),
        )
        plot_confusion(binary["confusion"]["matrix"], STRUCTURE_CLUTTER, args.confusion_png,
                       title=f"{context.name}: structure or clutter, accuracy {binary['accuracy']:.2f}{suffix}")
        return
    metrics = classification_metrics(gt, pred)
    result.update(scored="four_classes", **metrics, structure_vs_clutter=binary)
    if before is not None:
        result["before_model"] = _summary(classification_metrics(gt, before))
        log.info("%s: overall accuracy %.3f before the model's labels", context.name,
                 result["before_model"]["overall_accuracy"])
    write_metrics(args.classification_json, result)
    log.info(
        "%s: %d points scored, %d ignored (%d outliers): overall accuracy %.3f, macro F1 %.3f",
        context.name, metrics["n_scored"], metrics["n_ignored"], metrics["n_outliers"],
        metrics["overall_accuracy"], metrics["macro_f1"],
    )
    title = f"{context.name}: classification, OA {metrics['overall_accuracy']:.2f}{suffix}"
    plot_confusion(metrics["confusion"]["matrix"], CLASSES, args.confusion_png, title=title)


# --- spaces (section 4.3, Table 7) -----------------------------------------------------------


def add_spaces_arguments(parser):
    parser.add_argument("--spaces-json", help="space parsing scores to write (JSON); needs space and gt_space")


def run_spaces(args, context):
    if not args.spaces_json:
        return
    points = read_points(args.classified, required=("x", "y", "z", "space"))
    result = {"dataset": context.name, "has_ground_truth": "gt_space" in points and bool((points["gt_space"] >= 0).any())}
    if result["has_ground_truth"]:
        result.update(space_metrics(points["gt_space"], points["space"], points.get("gt_storey"), points.get("storey")))
        log.info(
            "%s: %d spaces (truth %d), Rand Index %.4f, adjusted %.4f",
            context.name, result["n_spaces"], result["n_spaces_truth"], result["rand_index"], result["adjusted_rand_index"],
        )
    else:
        result["n_spaces"] = int(points.loc[points["space"] >= 0, "space"].nunique())
    write_metrics(args.spaces_json, result)


# --- the fitted model (section 4.4, Tables 9-11) ----------------------------------------------


def add_model_arguments(parser):
    parser.add_argument("--model", help="the fitted model (JSON from fit_model)")
    parser.add_argument("--raw", help="the dataset's raw folder; its reference.json, if any, is the ground truth")
    parser.add_argument("--model-json", help="model scores to write (JSON)")


def run_model(args, context):
    if not args.model_json:
        return
    reference = Path(args.raw) / "reference.json" if args.raw else None
    result = model_scores(read_model(args.model), reference, name=context.name, settings=context.settings)
    write_metrics(args.model_json, result)


# --- doors and windows ------------------------------------------------------------------------


def add_openings_arguments(parser):
    parser.add_argument("--openings-json", help="door and window scores to write (JSON); needs --model and --raw")


def run_openings(args, context):
    if not args.openings_json:
        return
    if not args.model:
        raise ParamsError("evaluate --openings-json needs --model too (see dvc.yaml)")
    reference = Path(args.raw) / "reference.json" if args.raw else None
    result = opening_scores(read_model(args.model), reference, name=context.name, settings=context.settings)
    for kind in ("door", "window"):
        if kind in result:
            r = result[kind]
            log.info("%s: %ss: %d of %d found (%d found in all), F1 %s, width %s, sill %s, head %s", context.name, kind,
                     r["n_matched"], r["n_reference"], r["n_result"], _score(r["f1"]),
                     *(_score(r[k]) for k in ("width", "sill", "head")))
    write_metrics(args.openings_json, result)


# --- the headline: the handful of numbers `dvc exp show` compares ----------------------------


def add_headline_arguments(parser):
    parser.add_argument("--headline", help="headline metrics to write (JSON); needs the three sections above")
    parser.add_argument("--ingest-json", help="the ingest stage's metrics (JSON): points read")
    parser.add_argument("--storeys", help="the storey table (JSON from separate_levels)")


def run_headline(args, context):
    if not args.headline:
        return
    missing = [flag for flag, value in (("--spaces-json", args.spaces_json), ("--model-json", args.model_json),
                                        ("--ingest-json", args.ingest_json), ("--storeys", args.storeys)) if not value]
    if missing:
        raise ParamsError(f"evaluate --headline needs {', '.join(missing)} too (see dvc.yaml)")
    result = headline(
        ingest=read_json(args.ingest_json),
        storeys=read_json(args.storeys),
        classification=read_json(args.classification_json),
        spaces=read_json(args.spaces_json),
        model=read_json(args.model_json),
        buffers=context.settings.buffers,
    )
    write_metrics(args.headline, result)


SECTIONS = (
    (add_classification_arguments, run_classification),
    (add_spaces_arguments, run_spaces),
    (add_model_arguments, run_model),
    (add_openings_arguments, run_openings),
    (add_headline_arguments, run_headline),
)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="the dataset's name (as in params.yaml datasets)")
    for add_arguments, _ in SECTIONS:
        add_arguments(parser)
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = Evaluate.from_params()
    context = Context(name=args.name, trained_on=args.name in settings.training_datasets, settings=settings)
    for _, run in SECTIONS:
        run(args, context)


if __name__ == "__main__":
    sys.exit(run_stage(main))
