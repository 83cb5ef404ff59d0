"""Stage sample_training: a capped, seeded sample of one labelled dataset's points for training."""

from __future__ import annotations

import argparse
import logging
import sys
import zlib

import numpy as np

from orthobim.classify import SampleTraining, class_counts, sample_training
from orthobim.io import read_points, write_points
from orthobim.pipeline import run_stage

log = logging.getLogger("orthobim.sample_training")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--name", required=True, help="the dataset's name (as in params.yaml datasets)")
    parser.add_argument("features", help="the dataset's feature table (Parquet), with gt_class")
    parser.add_argument("out", help="its training sample (Parquet): x, y, z, features, gt_class, dataset")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = SampleTraining.from_params()
    per_class = settings.per_class
    points = read_points(args.features)
    # One stream per dataset, derived from the seed and the name: adding or removing a training
    # dataset leaves the samples of the others unchanged.
    rng = np.random.default_rng([settings.seed, zlib.crc32(args.name.encode("utf-8"))])
    sample = sample_training(points, rng, settings=settings, name=args.name)
    available = class_counts(points["gt_class"].to_numpy())
    taken = class_counts(sample["gt_class"].to_numpy())
    log.info(
        "%s: sampled %d of %d points (cap %d per class): %s",
        args.name, len(sample), len(points), per_class,
        ", ".join(f"{c} {taken[c]}/{available[c]}" for c in taken),
    )
    for name, n in taken.items():
        if n < per_class:
            log.warning(
                "%s: only %d %s points (fewer than the cap %d): this class weighs less in training",
                args.name, n, name, per_class,
            )
    write_points(args.out, sample.assign(dataset=args.name))


if __name__ == "__main__":
    sys.exit(run_stage(main))
