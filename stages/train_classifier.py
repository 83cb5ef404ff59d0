"""Stage train_classifier: fit the pipeline's decision trees on the training samples (Table 6's others: compare_classifiers)."""

from __future__ import annotations

import argparse
import logging
import sys

import numpy as np

from orthobim.classify import (
    MODELS, TrainClassifier, read_training_samples, save_classifier, train_ceiling_tree, train_classifiers,
)
from orthobim.io import write_metrics
from orthobim.pipeline import run_stage
from orthobim.plots import plot_confusion
from orthobim.schema import CLASSES

log = logging.getLogger("orthobim.train_classifier")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("training", help="folder of training samples, NAME.parquet per dataset (from sample_training)")
    parser.add_argument("model", help="the decision tree's model file to write (joblib)")
    parser.add_argument("report", help="training report to write (JSON): split, class counts, the trees' test scores")
    parser.add_argument("picture", help="confusion matrices on the test part to write (PNG)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = TrainClassifier.from_params()
    names = list(settings.datasets)
    table, features = read_training_samples(args.training, names)
    log.info("training on %d rows of %d datasets, features %s", len(table), len(names), ", ".join(features))
    rng = np.random.default_rng(settings.seed)
    # The ceiling tree first: with the seed's first draws it is the tree these datasets alone
    # always gave, so where a ceiling was seen nothing changes; then the tree of every dataset.
    if settings.ceiling_datasets:
        log.info("the ceiling tree: training on %s", ", ".join(settings.ceiling_datasets))
    ceiling_tree, ceiling_report = train_ceiling_tree(table, features, rng, settings=settings)
    if ceiling_tree is not None:
        log.info("the tree of every dataset: training on %s", ", ".join(names))
    models, report = train_classifiers(table, features, rng, settings=settings, models=("decision_tree",))
    if ceiling_tree is not None:
        report["ceiling_tree"] = ceiling_report
    save_classifier(args.model, models["decision_tree"], features, ceiling_model=ceiling_tree)
    write_metrics(args.report, report)
    panels = {
        f"{MODELS[key]}: OA {m['test']['overall_accuracy']:.2f}": m["test"]["confusion"]["matrix"]
        for key, m in report["models"].items()
    }
    if ceiling_tree is not None:
        test = report["ceiling_tree"]["test"]
        panels[f"decision tree, ceiling datasets: OA {test['overall_accuracy']:.2f}"] = test["confusion"]["matrix"]
    plot_confusion(panels, CLASSES, args.picture, title=f"held-out test part ({report['split']['n_test']:,} rows)")
    tree = report["models"]["decision_tree"]
    log.info(
        "wrote %s: depth %d, %d leaves, test overall accuracy %.3f",
        args.model, tree["depth"], tree["n_leaves"], tree["test"]["overall_accuracy"],
    )


if __name__ == "__main__":
    sys.exit(run_stage(main))
