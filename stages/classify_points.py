"""Stage classify_points: every point of a feature table becomes ceiling, floor, wall or clutter."""

from __future__ import annotations

import argparse
import logging
import sys

from orthobim.classify import (
    ClassifyPoints, class_counts, classify_points, feature_matrix, load_classifier, tree_choices, undefined_features,
)
from orthobim.io import read_points, write_metrics, write_points
from orthobim.pipeline import run_stage

log = logging.getLogger("orthobim.classify_points")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("features", help="feature table (Parquet)")
    parser.add_argument("model", help="classifier model file (joblib, from train_classifier)")
    parser.add_argument("out", help="the same table with a class column (Parquet)")
    parser.add_argument("metrics", help="which tree classified how many points, and the class counts (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = ClassifyPoints.from_params()
    bundle = load_classifier(args.model)
    points = read_points(args.features)
    classified, cover = classify_points(points, bundle, settings=settings)
    trees = tree_choices(cover, classified.get("storey"), settings.min_ceiling_cover, n=len(classified))
    if cover is not None:
        log.info(
            "%d of %d points under a seen ceiling (cover at least %s within %s m) took the ceiling tree",
            trees["ceiling"], len(points), settings.min_ceiling_cover, settings.cover_radius,
        )
    n_undefined = int(undefined_features(feature_matrix(classified, bundle["features"])).sum())
    counts = class_counts(classified["class"].to_numpy())
    log.info(
        "classified %d points: %s (%d with undefined features made clutter)",
        len(classified), ", ".join(f"{name} {n}" for name, n in counts.items()), n_undefined,
    )
    write_points(args.out, classified)
    write_metrics(args.metrics, {"points": len(classified), "trees": trees, "undefined_features": n_undefined, "classes": counts})

if __name__ == "__main__":
    sys.exit(run_stage(main))
