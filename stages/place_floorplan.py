"""Stage place_floorplan: Nelder-Mead placement of the footprints and shared walls as middle lines."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from orthobim.floorplan import PlaceFloorplan, place_floorplan
from orthobim.io import read_json, read_points, write_metrics
from orthobim.model import read_footprints, write_floorplan
from orthobim.pipeline import run_stage
from orthobim.spaces import graph_from_json


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="point table with class and space (Parquet)")
    parser.add_argument("footprints", help="footprints (GeoJSON from extract_footprints)")
    parser.add_argument("graph", help="room adjacency graph (JSON from parse_spaces)")
    parser.add_argument("out", help="the parametric floor plan (GeoJSON)")
    parser.add_argument("report", help="optimisation report (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = PlaceFloorplan.from_params()
    rng = np.random.default_rng(settings.seed)
    points = read_points(args.points, required=("x", "y", "class", "space"))
    frame, footprints = read_footprints(args.footprints)
    graph = graph_from_json(read_json(args.graph))
    plans, report = place_floorplan(
        frame.to_local(points[["x", "y"]].to_numpy()),
        points["class"].to_numpy(),
        points["space"].to_numpy(),
        footprints,
        [(int(a), int(b)) for a, b in graph.edges],
        rng,
        settings=settings,
    )
    info = {int(n): {"floor": d.get("floor"), "ceiling": d.get("ceiling")} for n, d in graph.nodes(data=True)}
    write_floorplan(args.out, plans, frame, info)
    write_metrics(args.report, report)


if __name__ == "__main__":
    sys.exit(run_stage(main))
