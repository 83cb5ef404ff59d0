"""Stage parse_spaces: every point's space (Algorithm 1) and the room adjacency graph."""

from __future__ import annotations

import argparse
import sys

from orthobim.io import read_points, write_json, write_points
from orthobim.pipeline import run_stage, stage_params
from orthobim.plots import plot_spaces
from orthobim.spaces import graph_to_json, parse_spaces


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="classified point table (Parquet)")
    parser.add_argument("out_points", help="point table with space and space2 (Parquet)")
    parser.add_argument("out_graph", help="adjacency graph (JSON, networkx node-link)")
    parser.add_argument("out_picture", help="top-down picture of the spaces and the graph (PNG)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    p = stage_params("parse_spaces")
    points = read_points(args.points, required=("x", "y", "z", "class", "storey"))
    spaces, graph = parse_spaces(
        points,
        ceiling_wall_distance=p.ceiling_wall_distance,
        dbscan_eps=p.dbscan_eps,
        dbscan_min_samples=p.dbscan_min_samples,
        min_points=p.min_points,
        hole_gap=p.hole_gap,
        adjacency_distance=p.adjacency_distance,
        wall_min_verticality=p.wall_min_verticality,
        label_cell=p.label_cell,
        barrier_min_points=p.barrier_min_points,
        barrier_close=p.barrier_close,
        nearest_radius=p.nearest_radius,
        wall_min_neighbours=p.wall_min_neighbours,
        face_probe=p.face_probe,
        face_depth=p.face_depth,
    )
    write_points(args.out_points, spaces)
    write_json(args.out_graph, graph_to_json(graph))
    plot_spaces(spaces, graph, args.out_picture)


if __name__ == "__main__":
    sys.exit(run_stage(main))
