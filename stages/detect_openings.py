"""Stage detect_openings: the doors and windows of every fitted wall, written into the model; doors on the adjacency graph."""

from __future__ import annotations

import argparse
import sys

from orthobim.io import read_json, read_points, write_json, write_metrics
from orthobim.model import read_model, write_model
from orthobim.openings import DetectOpenings, detect_openings, evidence_points, mark_doors
from orthobim.openings_plots import plot_openings
from orthobim.pipeline import run_stage


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="point table with class and storey (Parquet)")
    parser.add_argument("fitted", help="the fitted model, without openings (JSON from fit_model)")
    parser.add_argument("adjacency", help="the room adjacency graph (JSON from parse_spaces)")
    parser.add_argument("out_model", help="the model with its doors and windows (JSON)")
    parser.add_argument("out_adjacency", help="the adjacency graph, its edges marked with the doors joining them (JSON)")
    parser.add_argument("--metrics", required=True, help="doors and windows found, per storey, and how their edges were (JSON)")
    parser.add_argument("--picture", help="each storey's plan with its openings and the walls' elevations (PNG)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = DetectOpenings.from_params()
    points = read_points(args.points, required=("x", "y", "z", "class", "storey"))
    fitted = read_model(args.fitted)
    graph = read_json(args.adjacency)
    xyz, cls, storey = points[["x", "y", "z"]].to_numpy(), points["class"].to_numpy(), points["storey"].to_numpy()
    model, report = detect_openings(fitted, xyz, cls, storey, settings=settings)
    write_model(args.out_model, model)
    write_json(args.out_adjacency, mark_doors(graph, model.openings))
    if args.picture:
        keep = evidence_points(cls, settings)
        plot_openings(model, xyz[keep], storey[keep], args.picture, picture=settings.picture,
                      margin=settings.margin, face_band=settings.face_search + settings.face_band)
    write_metrics(args.metrics, report)


if __name__ == "__main__":
    sys.exit(run_stage(main))
