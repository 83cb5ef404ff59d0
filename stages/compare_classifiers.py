"""Stage compare_classifiers: Table 6's naive Bayes and SVM, on the tree's training rows and held-out part."""

from __future__ import annotations

import argparse
import logging
import sys

import numpy as np

from orthobim.classify import COMPARED, MODELS, CompareClassifiers, draw_seeds, read_training_samples, train_classifiers
from orthobim.io import write_metrics
from orthobim.pipeline import run_stage
from orthobim.plots import plot_confusion
from orthobim.schema import CLASSES

log = logging.getLogger("orthobim.compare_classifiers")

def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("training", help="folder of training samples, NAME.parquet per dataset (from sample_training)")
    parser.add_argument("report", help="comparison report to write (JSON): the split and each model's test scores")
    parser.add_argument("picture", help="their confusion matrices on the test part to write (PNG)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = CompareClassifiers.from_params()
    table, features = read_training_samples(args.training, list(settings.datasets))
    rng = np.random.default_rng(settings.seed)
    if settings.ceiling_datasets:
        draw_seeds(rng)  # the ceiling tree's draws: split the rows as the tree of every dataset did
    log.info("%s: training on %d rows", " and ".join(MODELS[key] for key in COMPARED), len(table))
    _, report = train_classifiers(table, features, rng, settings=settings, models=COMPARED)
    write_metrics(args.report, report)
    panels = {
        f"{MODELS[key]}: OA {m['test']['overall_accuracy']:.2f}": m["test"]["confusion"]["matrix"]
        for key, m in report["models"].items()
    }
    plot_confusion(panels, CLASSES, args.picture, title=f"held-out test part ({report['split']['n_test']:,} rows)")
    log.info("wrote %s: %s", args.report, ", ".join(
        f"{MODELS[key]} OA {m['test']['overall_accuracy']:.3f}" for key, m in report["models"].items()))


if __name__ == "__main__":
    sys.exit(run_stage(main))
