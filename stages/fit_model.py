"""Stage fit_model: the highly parameterised model (walls as boxes, slabs, spaces) fitted to the points."""

from __future__ import annotations

import argparse
import sys

from orthobim.fitting import FitModel, fit_model
from orthobim.io import read_json, read_points, write_metrics
from orthobim.model import assemble_model, read_floorplan, write_model, write_model_geojson
from orthobim.pipeline import run_stage
from orthobim.plots import plot_plan


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("points", help="point table with class, space and storey (Parquet)")
    parser.add_argument("floorplan", help="the parametric floor plan (GeoJSON from place_floorplan)")
    parser.add_argument("storeys", help="storey table (JSON from separate_levels)")
    parser.add_argument("--name", required=True, help="dataset name")
    parser.add_argument("out_model", help="the model with every parameter and its fit (JSON)")
    parser.add_argument("out_geojson", help="the model's walls and spaces (GeoJSON)")
    parser.add_argument("--picture", required=True, help="top-down picture of the model over the points (PNG)")
    parser.add_argument("--metrics", required=True,
                        help="what the fit chose on the scan's evidence: walls' thickness sources per storey (JSON)")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    settings = FitModel.from_params()
    points = read_points(args.points, required=("x", "y", "z", "class", "space", "storey"))
    frame, plans = read_floorplan(args.floorplan)
    storeys = read_json(args.storeys)
    storeys = storeys["storeys"] if isinstance(storeys, dict) else storeys
    walls, spaces, slabs, report = fit_model(
        plans,
        frame.to_local(points[["x", "y", "z"]].to_numpy()),
        points["class"].to_numpy(),
        points["space"].to_numpy(),
        points["storey"].to_numpy(),
        storeys,
        frame.origin[2],
        settings=settings,
    )
    model = assemble_model(args.name, frame, storeys, walls, spaces, slabs, report)
    write_model(args.out_model, model)
    write_model_geojson(args.out_geojson, model)
    write_metrics(args.metrics, report)
    plot_plan(points, model.to_dict(), args.picture)


if __name__ == "__main__":
    sys.exit(run_stage(main))
