"""Stage parse_spaces: every point's space (Algorithm 1, or the free space where the ceiling
is missing) and the room adjacency graph; per storey, how much ceiling was seen and where its
spaces came from."""

from __future__ import annotations

import argparse
import sys

from orthobim.io import read_points, write_json, write_metrics, write_points
from orthobim.pipeline import run_stage
from orthobim.plots import plot_spaces
from orthobim.spaces import ParseSpaces, graph_to_json, parse_spaces


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="classified point table (Parquet)")
    parser.add_argument("out_points", help="point table with space and space2 (Parquet)")
    parser.add_argument("out_graph", help="adjacency graph (JSON, networkx node-link)")
    parser.add_argument("out_picture", help="top-down picture of the spaces and the graph (PNG)")
    parser.add_argument("out_metrics", help="per storey: ceiling cover, space source, seeds and spaces (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = ParseSpaces.from_params()
    points = read_points(args.points, required=("x", "y", "z", "class", "storey"))
    spaces, graph = parse_spaces(points, settings=settings)
    write_points(args.out_points, spaces)
    write_json(args.out_graph, graph_to_json(graph))
    plot_spaces(spaces, graph, args.out_picture)
    storeys = graph.graph.get("storeys", {})
    write_metrics(args.out_metrics, {"n_spaces": graph.number_of_nodes(), "storeys": storeys})


if __name__ == "__main__":
    sys.exit(run_stage(main))
